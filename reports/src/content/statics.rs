//! The statics section: per sprag type at the design torque, pass/fail per constraint.

use super::*;

pub(super) fn statics_section(input: &ReportInput) -> Block {
    let rows = &input.statics;
    if rows.is_empty() {
        return section(
            "statics",
            "Statics per sprag type",
            vec![Block::Notice(vec![t("No statics were given.")])],
        );
    }
    let geometry = table(
        Some("Wedge angles and contact forces at the design torque"),
        &[
            "type",
            "Δ [mm]",
            "inner wedge angle [deg]",
            "outer wedge angle [deg]",
            "N_i [N]",
            "N_o [N]",
            "min long count",
        ],
        rows.iter()
            .map(|s| {
                vec![
                    s.type_name.clone().into(),
                    fmt::num(s.difference_mm, 3).into(),
                    fmt::num(s.inner_wedge_angle_deg, 4).into(),
                    fmt::num(s.outer_wedge_angle_deg, 4).into(),
                    fmt::num(s.inner_normal_force_n, 1).into(),
                    fmt::num(s.outer_normal_force_n, 1).into(),
                    s.min_long_count
                        .map_or_else(|| "—".to_owned(), |n| n.to_string())
                        .into(),
                ]
            })
            .collect(),
    );
    let stress = table(
        Some("Contact pressure, ring stress, lift and lift-off"),
        &[
            "type",
            "p0 inner [MPa]",
            "p0 outer [MPa]",
            "ring hoop stress [MPa]",
            "lift needed [mm]",
            "lift available [mm]",
            "PCE margin",
            "lift-off min [rad/s]",
            "lift-off max [rad/s]",
        ],
        rows.iter()
            .map(|s| {
                vec![
                    s.type_name.clone().into(),
                    fmt::num(s.p0_inner_mpa, 0).into(),
                    fmt::num(s.p0_outer_mpa, 0).into(),
                    fmt::num(s.ring_hoop_stress_mpa, 1).into(),
                    fmt::num(s.lift_needed_mm, 4).into(),
                    fmt::num(s.lift_available_mm, 4).into(),
                    margin_cell(s.pce_margin),
                    fmt::num(s.liftoff_rad_s_min, 1).into(),
                    fmt::num(s.liftoff_rad_s_max, 1).into(),
                ]
            })
            .collect(),
    );
    let mut names: Vec<String> = Vec::new();
    for s in rows {
        for c in &s.constraints {
            if !names.contains(&c.name) {
                names.push(c.name.clone());
            }
        }
    }
    let mut header: Vec<String> = vec!["type".into()];
    header.extend(names.iter().cloned());
    header.push("all".into());
    let check_rows: Vec<Vec<Cell>> = rows
        .iter()
        .map(|s| {
            let mut cells = vec![Cell::plain(s.type_name.clone())];
            for n in &names {
                cells.push(match s.constraints.iter().find(|c| c.name == *n) {
                    Some(c) => Cell::check(
                        format!(
                            "{} ({})",
                            if c.ok { "pass" } else { "FAIL" },
                            fmt::num(c.margin, 3)
                        ),
                        c.ok,
                    ),
                    None => Cell::plain("—"),
                });
            }
            let all = s.constraints.iter().all(|c| c.ok);
            cells.push(Cell::check(if all { "pass" } else { "FAIL" }, all));
            cells
        })
        .collect();
    let checks = Block::Table {
        caption: Some(
            "Design checks per type: pass/fail with the dimensionless margin (≥ 0 passes)".into(),
        ),
        header,
        rows: check_rows,
    };
    section(
        "statics",
        "Statics per sprag type",
        vec![
            Block::Para(vec![t(
                "Per sprag type at the design torque. The minimum long count is the smallest \
                 number of long sprags of that type that carry the torque alone without \
                 exceeding the limit attitude (computed, not looked up).",
            )]),
            geometry,
            stress,
            checks,
        ],
    )
}

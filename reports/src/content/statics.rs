//! The statics section: per sprag type at the design torque, pass/fail per constraint.

use super::*;
use crate::doc::Span;
use crate::schema::statics::TypeStaticsRow;

/// The section: the three tables and why a type that fails alone may still be used.
pub(super) fn statics_section(input: &ReportInput) -> Block {
    let rows = &input.statics;
    if rows.is_empty() {
        return section(
            "statics",
            "Statics per sprag type",
            vec![Block::Notice(vec![t("No statics were given.")])],
        );
    }
    section(
        "statics",
        "Statics per sprag type",
        vec![
            Block::Para(vec![t(
                "Per sprag type at the design torque. The minimum long count is the smallest \
                 number of long sprags of that type that carry the torque alone without \
                 exceeding the limit attitude (computed, not looked up).",
            )]),
            geometry_table(rows),
            stress_table(rows),
            checks_table(rows),
            Block::Para(single_type_note(input)),
        ],
    )
}

/// Wedge angles, contact forces and minimum long count per type.
fn geometry_table(rows: &[TypeStaticsRow]) -> Block {
    table(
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
                    s.name.clone().into(),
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
    )
}

/// Contact pressure, ring stress, lift and the run's lift-off band per type.
fn stress_table(rows: &[TypeStaticsRow]) -> Block {
    table(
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
                    s.name.clone().into(),
                    fmt::num(s.p0_inner_mpa, 0).into(),
                    fmt::num(s.p0_outer_mpa, 0).into(),
                    fmt::num(s.ring_hoop_stress_mpa, 1).into(),
                    fmt::num(s.lift_needed_mm, 4).into(),
                    fmt::num(s.lift_available_mm, 4).into(),
                    margin_cell(s.pce_margin),
                    fmt::num(s.run_liftoff_rad_s_min, 1).into(),
                    fmt::num(s.run_liftoff_rad_s_max, 1).into(),
                ]
            })
            .collect(),
    )
}

/// Each design check per type as a single-type clutch: pass/fail with its margin.
fn checks_table(rows: &[TypeStaticsRow]) -> Block {
    let mut names: Vec<String> = Vec::new();
    for s in rows {
        for name in s.constraints.keys() {
            if !names.contains(name) {
                names.push(name.clone());
            }
        }
    }
    let mut header: Vec<String> = vec!["type".into()];
    header.extend(names.iter().cloned());
    header.push("all".into());
    let check_rows: Vec<Vec<Cell>> = rows
        .iter()
        .map(|s| {
            let mut cells = vec![Cell::plain(s.name.clone())];
            for n in &names {
                cells.push(match s.constraints.get(n) {
                    Some(c) => Cell::check(
                        format!(
                            "{} ({})",
                            if c.ok { "pass" } else { "FAIL" },
                            fmt::num(c.margin.unwrap_or(f64::NAN), 3)
                        ),
                        c.ok,
                    ),
                    None => Cell::plain("—"),
                });
            }
            let all = s.constraints.values().all(|c| c.ok);
            cells.push(Cell::check(if all { "pass" } else { "FAIL" }, all));
            cells
        })
        .collect();
    Block::Table {
        caption: Some(
            "Design checks per type, each as a single-type clutch at the design torque: \
             pass/fail with the dimensionless margin (≥ 0 passes)"
                .into(),
        ),
        header,
        rows: check_rows,
    }
}

/// Why a type that fails alone can still be used in a mix, naming the recommendation's.
fn single_type_note(input: &ReportInput) -> Vec<Span> {
    let rows = &input.statics;
    // A long type that fails alone, and whether the recommendation uses it.
    let failing: Vec<&str> = rows
        .iter()
        .filter(|s| !s.constraints.values().all(|c| c.ok))
        .map(|s| s.name.as_str())
        .collect();
    let rec_types: Vec<String> = input
        .recommended_design()
        .and_then(|d| input.evaluations.iter().find(|r| r.design == d))
        .map(|r| r.types.split('+').map(str::to_owned).collect())
        .unwrap_or_default();
    let used_failing: Vec<&str> = failing
        .iter()
        .copied()
        .filter(|f| rec_types.iter().any(|t| t == f))
        .collect();
    let mut note = vec![t(
        "Configuration checked here: a single-type clutch, every sprag of the row's type, at \
         the design torque (the study's limit state). A design uses a long type in a few slots \
         beside short sprags that share the torque, and the search checks every design as its \
         own mixed set (lift and ring stress from the mixed set's load sharing, PCE and Hertz \
         pressure from its engagement run). So a type that fails here alone can still be used \
         in a mix; the designs' own margins are in the search and recommendation sections.",
    )];
    if !used_failing.is_empty() {
        note.push(t(format!(
            " The recommendation uses type {} — which fails alone — and passes as its mix: see \
             its margins.",
            used_failing.join(" and ")
        )));
    }
    note
}

//! `[space]`: the design space (long types, the Δ grid, long sprags per sector, the allowed
//! slots, the layout switches and the explicit `[[space.mixed]]` designs), read into a
//! [`SpaceSpec`] and checked against the clutch and the sprag types, with its size bounded.

use std::collections::BTreeSet;

use super::clutch::{Clutch, cannot_build};
use super::reader::{Reader, did_you_mean, join, nice};
use super::types::{SpragTypes, spec_name_ok};
use super::{DifferenceGrid, MAX_SPACE_DESIGNS, MixedSpec, SpaceSpec, schema};

impl SpaceSpec {
    /// Whether the space cannot be enumerated (`per_slot_types = true` or
    /// `sector_symmetry = false`): it is searched over its encoding instead.
    pub fn is_open(&self) -> bool {
        self.per_slot_types || !self.sector_symmetry
    }

    /// Reads `[space]` from the document root, recording every problem.
    pub(super) fn from_raw(
        r: &mut Reader,
        root: &toml::Table,
        clutch: &Clutch,
        st: &SpragTypes,
    ) -> SpaceSpec {
        let empty = toml::Table::new();
        let space_t = r.table(root, "", "space", true).unwrap_or(&empty);
        r.check_keys("space", space_t, schema::SPACE);
        let long_types = r
            .strings(space_t, "space", "long_types", false)
            .unwrap_or_default();
        r.no_duplicates("space.long_types", &long_types);
        let grid = difference_grid(r, space_t, clutch.centre_offset_axial_m);
        let slots_per_sector = clutch.slots_per_sector;
        let long_per_sector = r
            .usizes(space_t, "space", "long_per_sector", true)
            .unwrap_or_default();
        r.no_duplicates("space.long_per_sector", &long_per_sector);
        let allowed_slots = r
            .usizes(space_t, "space", "allowed_slots", true)
            .unwrap_or_default();
        r.no_duplicates("space.allowed_slots", &allowed_slots);
        for &s in &allowed_slots {
            if slots_per_sector > 0 && s >= slots_per_sector {
                r.bad(
                    "space.allowed_slots",
                    format!(
                        "slot {s} is outside a sector of {slots_per_sector} slots (0..={})",
                        slots_per_sector - 1
                    ),
                );
            }
        }
        let distinct_allowed = allowed_slots.iter().collect::<BTreeSet<_>>().len();
        if space_t.contains_key("allowed_slots")
            && allowed_slots.is_empty()
            && space_t
                .get("allowed_slots")
                .is_some_and(toml::Value::is_array)
            && (!long_types.is_empty() || grid.is_some())
        {
            r.bad(
                "space.allowed_slots",
                "lists no slot: long types need at least one allowed slot",
            );
        }
        if space_t
            .get("long_per_sector")
            .is_some_and(toml::Value::is_array)
            && long_per_sector.is_empty()
            && (!long_types.is_empty() || grid.is_some())
        {
            r.bad(
                "space.long_per_sector",
                "lists no count: give the long sprags per sector to consider (e.g. [1, 2])",
            );
        }
        for &c in &long_per_sector {
            if c == 0 || c > distinct_allowed {
                r.bad(
                    "space.long_per_sector",
                    format!(
                        "{c} long sprags per sector do not fit the {distinct_allowed} allowed slots (counts are 1..={distinct_allowed})"
                    ),
                );
            }
        }
        let sector_symmetry = r
            .boolean(space_t, "space", "sector_symmetry")
            .unwrap_or(true);
        let all_layouts = r.boolean(space_t, "space", "all_layouts").unwrap_or(true);
        let two_long_types = r
            .boolean(space_t, "space", "two_long_types")
            .unwrap_or(false);
        let per_slot_types = r
            .boolean(space_t, "space", "per_slot_types")
            .unwrap_or(false);
        // Spaces that cannot be enumerated are searched over their encoding, which knows every
        // layout: the "most uniform layout only" restriction does not apply there.
        let open_space = per_slot_types || !sector_symmetry;
        if open_space && !all_layouts {
            r.bad(
                if per_slot_types {
                    "space.per_slot_types"
                } else {
                    "space.sector_symmetry"
                },
                "a space searched over its encoding (per_slot_types = true or sector_symmetry = false) needs all_layouts = true",
            );
        }
        let mixed = mixed_designs(r, space_t, slots_per_sector, st);
        check_type_names(r, &long_types, grid, st);
        if long_types.is_empty() && grid.is_none() && mixed.is_empty() {
            r.bad(
                "space",
                "declares no long sprag: give long_types, a difference_grid_mm, or [[space.mixed]] designs",
            );
        }
        let space = SpaceSpec {
            long_types,
            difference_grid: grid,
            long_per_sector,
            allowed_slots,
            sector_symmetry,
            all_layouts,
            two_long_types,
            per_slot_types,
            mixed,
        };
        check_size(r, &space, distinct_allowed);
        space
    }
}

/// `space.difference_grid_mm`, when given and valid; `ey_m` is the clutch's axial
/// cam-centre offset when valid (the grid's stop must stay below it).
fn difference_grid(
    r: &mut Reader,
    space_t: &toml::Table,
    ey_m: Option<f64>,
) -> Option<DifferenceGrid> {
    let ey = ey_m;
    match space_t.get("difference_grid_mm") {
        None => None,
        Some(toml::Value::Table(g)) => {
            let k = "space.difference_grid_mm";
            r.check_keys(k, g, schema::GRID);
            let start = r.number(g, k, "start", true);
            let stop = r.number(g, k, "stop", true);
            let step = r.number(g, k, "step", true);
            match (start, stop, step) {
                (Some(a), Some(b), Some(s))
                    if s > 0.0
                        && b >= a
                        && a >= 0.0
                        && (b - a) / s < (DifferenceGrid::MAX_POINTS - 1) as f64 =>
                {
                    if let Some(ey) = ey
                        && b * 1e-3 >= ey
                    {
                        r.bad(&join(k, "stop"), cannot_build(b, ey));
                    }
                    Some(DifferenceGrid {
                        start_m: a * 1e-3,
                        stop_m: b * 1e-3,
                        step_m: s * 1e-3,
                    })
                }
                (Some(a), Some(b), Some(s)) => {
                    r.bad(
                        k,
                        format!(
                            "needs 0 <= start <= stop, step > 0 and at most {} points, got start = {}, stop = {}, step = {}",
                            DifferenceGrid::MAX_POINTS - 1,
                            nice(a),
                            nice(b),
                            nice(s)
                        ),
                    );
                    None
                }
                _ => None,
            }
        }
        Some(other) => {
            r.bad(
                "space.difference_grid_mm",
                format!(
                    "must be a table {{ start, stop, step }} in mm, got {}",
                    other.type_str()
                ),
            );
            None
        }
    }
}

/// The `[[space.mixed]]` designs.
fn mixed_designs(
    r: &mut Reader,
    space_t: &toml::Table,
    slots_per_sector: usize,
    st: &SpragTypes,
) -> Vec<MixedSpec> {
    let mut mixed: Vec<MixedSpec> = Vec::new();
    if let Some(v) = space_t.get("mixed") {
        match v {
            toml::Value::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    let key = format!("space.mixed[{i}]");
                    let Some(t) = item.as_table() else {
                        r.bad(&key, "must be a table ([[space.mixed]])");
                        continue;
                    };
                    let design = mixed_design(r, &key, t, slots_per_sector, st, &mixed);
                    mixed.push(design);
                }
            }
            other => r.bad(
                "space.mixed",
                format!(
                    "must be an array of tables ([[space.mixed]]), got {}",
                    other.type_str()
                ),
            ),
        }
    }
    mixed
}

/// One `[[space.mixed]]` table at `key` (`name` and `TYPE = [slots]`); `earlier` are the
/// designs before it (a name may be used once).
fn mixed_design(
    r: &mut Reader,
    key: &str,
    t: &toml::Table,
    slots_per_sector: usize,
    st: &SpragTypes,
    earlier: &[MixedSpec],
) -> MixedSpec {
    let (types, type_names, declared, types_ok) = (&st.types, st.names(), &st.declared, st.ok);
    let mixed = earlier;
    let name = r.string(t, key, "name", true).unwrap_or_default();
    let nkey = join(key, "name");
    if t.get("name").is_some_and(toml::Value::is_str) {
        if !spec_name_ok(&name) {
            r.bad(
                &nkey,
                format!(
                    "design name \"{name}\" must start with a letter and use only letters, digits, '_', '-' and '.'"
                ),
            );
        } else if name == "baseline" || type_names.contains(&name.as_str()) {
            r.bad(
                &nkey,
                format!(
                    "design name \"{name}\" is already the name of a sprag type or of the baseline"
                ),
            );
        } else if mixed.iter().any(|m| m.name == name) {
            r.bad(&nkey, format!("design name \"{name}\" is used twice"));
        }
    }
    let mut slots = Vec::new();
    for (tk, tv) in t {
        if tk == "name" {
            continue;
        }
        let k2 = join(key, tk);
        if !types.iter().any(|t| &t.name == tk) {
            if declared.contains(tk.as_str()) {
                continue; // the type itself is reported
            }
            let hint = if types_ok {
                did_you_mean(tk, &type_names)
            } else {
                String::new()
            };
            r.bad(
                &k2,
                format!(
                    "`{tk}` is not a sprag type{hint} (a [[space.mixed]] design holds `name` and `TYPE = [slots]`)"
                ),
            );
            continue;
        }
        if !tv.is_array() {
            r.bad(
                &k2,
                format!(
                    "must be an array of slots within a sector, got {}",
                    tv.type_str()
                ),
            );
            continue;
        }
        let Some(list) = r.usizes(t, key, tk, true) else {
            continue;
        };
        for &s in &list {
            if slots_per_sector > 0 && s >= slots_per_sector {
                r.bad(
                    &k2,
                    format!(
                        "slot {s} is outside a sector of {slots_per_sector} slots (0..={})",
                        slots_per_sector - 1
                    ),
                );
            }
        }
        if list.is_empty() {
            r.bad(&k2, "lists no slot");
        }
        slots.push((tk.clone(), list));
    }
    // File order is not kept by every TOML table: sort by type name.
    slots.sort();
    let mut seen = BTreeSet::new();
    for (_, list) in &slots {
        for s in list {
            if !seen.insert(*s) {
                r.bad(key, format!("slot {s} is given twice"));
            }
        }
    }
    if slots.is_empty() {
        r.bad(key, "names no long type with its slots (e.g. B = [1])");
    }
    MixedSpec { name, slots }
}

/// Every name in `space.long_types` is a defined type, and every type lies on the grid.
fn check_type_names(
    r: &mut Reader,
    long_types: &[String],
    grid: Option<DifferenceGrid>,
    st: &SpragTypes,
) {
    let (types, type_names, declared, types_ok) = (&st.types, st.names(), &st.declared, st.ok);
    if types_ok || !declared.is_empty() {
        for lt in long_types {
            if !type_names.contains(&lt.as_str()) && !declared.contains(lt.as_str()) {
                r.bad(
                    "space.long_types",
                    format!(
                        "`{lt}` is not a defined sprag type{}",
                        did_you_mean(lt, &type_names)
                    ),
                );
            }
        }
    }
    if let Some(g) = grid {
        for (i, t) in types.iter().enumerate() {
            if !g.contains(t.difference_m) {
                r.bad(
                    &format!("sprag_type[{i}].difference_mm"),
                    format!(
                        "Δ = {} mm of type \"{}\" is off the declared grid {}..={} mm step {} mm (space.difference_grid_mm)",
                        nice(t.difference_m * 1e3),
                        t.name,
                        nice(g.start_m * 1e3),
                        nice(g.stop_m * 1e3),
                        nice(g.step_m * 1e3)
                    ),
                );
            }
        }
    }
}

/// The size of the space, so that a run cannot set out on an endless enumeration (a space
/// searched over its encoding is never enumerated: any size).
fn check_size(r: &mut Reader, space: &SpaceSpec, distinct_allowed: usize) {
    let SpaceSpec {
        long_types,
        difference_grid: grid,
        long_per_sector,
        all_layouts,
        two_long_types,
        mixed,
        ..
    } = space;
    let (all_layouts, two_long_types) = (*all_layouts, *two_long_types);
    let open_space = space.is_open();
    let n_types = if !long_types.is_empty() {
        long_types.len()
    } else {
        grid.map(|g| g.points().len()).unwrap_or(0)
    } as f64;
    let a = distinct_allowed;
    let mut size = mixed.len() as f64 + 1.0;
    for &k in long_per_sector {
        if k == 0 || k > a {
            continue; // reported above
        }
        let layouts = if all_layouts { choose(a, k) } else { 1.0 };
        size += n_types * layouts;
        if two_long_types {
            let pairs = n_types * (n_types - 1.0) / 2.0;
            size += pairs * layouts * (2f64.powi(k.min(1000) as i32) - 2.0).max(0.0);
        }
    }
    if size > MAX_SPACE_DESIGNS && !open_space {
        r.bad(
            "space",
            format!(
                "holds about {size:.2e} candidate designs, more than {MAX_SPACE_DESIGNS:.0e}: narrow the types, long_per_sector or allowed_slots, or set all_layouts = false"
            ),
        );
    }
}

/// Number of k-subsets of n items, as f64 (saturates to infinity, never overflows).
fn choose(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    let k = k.min(n - k);
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

//! `[[sprag_type]]`: the named long sprag types, read into [`SpragTypeSpec`]s (SI).

use std::collections::BTreeSet;

use super::clutch::cannot_build;
use super::reader::{Reader, join, nice};
use super::{SpragTypeSpec, schema};

/// The `[[sprag_type]]` entries, read.
pub(super) struct SpragTypes {
    /// The types that passed their checks.
    pub types: Vec<SpragTypeSpec>,
    /// Every entry passed its checks (so a name not among them is truly undefined).
    pub ok: bool,
    /// Names declared, even by a type that failed its checks (not reported again elsewhere).
    pub declared: BTreeSet<String>,
}

impl SpragTypes {
    /// Reads every `[[sprag_type]]`; `ey_m` is the clutch's axial cam-centre offset when valid.
    pub(super) fn from_raw(r: &mut Reader, root: &toml::Table, ey_m: Option<f64>) -> SpragTypes {
        let mut types = Vec::new();
        let mut ok = true;
        match root.get("sprag_type") {
            Some(toml::Value::Array(items)) => {
                for (i, item) in items.iter().enumerate() {
                    let key = format!("sprag_type[{i}]");
                    let Some(t) = item.as_table() else {
                        r.bad(&key, "must be a table ([[sprag_type]])");
                        ok = false;
                        continue;
                    };
                    match sprag_type(r, &key, t, ey_m, &types) {
                        Some(ty) => types.push(ty),
                        None => ok = false,
                    }
                }
            }
            Some(_) => {
                r.bad("sprag_type", "must be an array of tables ([[sprag_type]])");
                ok = false;
            }
            None => {}
        }
        let declared = match root.get("sprag_type") {
            Some(toml::Value::Array(items)) => items
                .iter()
                .filter_map(|t| t.get("name").and_then(toml::Value::as_str))
                .map(str::to_string)
                .collect(),
            _ => BTreeSet::new(),
        };
        SpragTypes {
            types,
            ok,
            declared,
        }
    }

    /// The names of the types that passed their checks.
    pub(super) fn names(&self) -> Vec<&str> {
        self.types.iter().map(|t| t.name.as_str()).collect()
    }
}

/// One `[[sprag_type]]` table at `key`; `None` when its name or Δ is invalid (reported).
fn sprag_type(
    r: &mut Reader,
    key: &str,
    t: &toml::Table,
    ey_m: Option<f64>,
    earlier: &[SpragTypeSpec],
) -> Option<SpragTypeSpec> {
    r.check_keys(key, t, schema::SPRAG_TYPE);
    let name = r.string(t, key, "name", true);
    if let Some(n) = &name
        && !spec_name_ok(n)
    {
        r.bad(
            &join(key, "name"),
            format!(
                "type name \"{n}\" must start with a letter and use only letters, digits, '_', '-' and '.' (design SPECs such as 6{n} and {n}@1,6 name it)"
            ),
        );
    }
    let dkey = join(key, "difference_mm");
    let mut diff = r.number(t, key, "difference_mm", true);
    if let Some(d) = diff {
        if d <= 0.0 || d > 1.0 {
            r.bad(
                &dkey,
                format!(
                    "must be a length in (0, 1] mm, got {} (Δ = 0 is the baseline sprag)",
                    nice(d)
                ),
            );
            diff = None;
        } else if let Some(ey) = ey_m
            && d * 1e-3 >= ey
        {
            r.bad(&dkey, cannot_build(d, ey));
        }
    }
    let _ = r.positive(t, key, "middle_segment_mm", 1000.0, false);
    let e = r.positive(t, key, "centre_distance_mm", 1000.0, false);
    let corner = r.number(t, key, "centre_corner_deg", false);
    if let Some(c) = corner
        && c.abs() >= 90.0
    {
        r.bad(
            &join(key, "centre_corner_deg"),
            format!("must be an angle in (−90, 90)°, got {}", nice(c)),
        );
    }
    let (name, d) = (name?, diff?);
    if name == "baseline" {
        r.bad(
            &join(key, "name"),
            "\"baseline\" is reserved for the Δ = 0 sprag",
        );
    }
    if earlier.iter().any(|t| t.name == name) {
        r.bad(
            &join(key, "name"),
            format!("type \"{name}\" is defined twice"),
        );
    }
    Some(SpragTypeSpec {
        name,
        difference_m: d * 1e-3,
        printed_centre_distance_m: e.map(|v| v * 1e-3),
        printed_centre_corner_rad: corner.map(f64::to_radians),
    })
}

/// Whether a name can be written in a design SPEC (`6E`, `E@1,6`, `B@1+D@2`): a letter first,
/// then letters, digits, `_`, `-` or `.`.
pub(super) fn spec_name_ok(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

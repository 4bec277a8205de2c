//! `[uncertainty]`: the stated ranges of the assumed inputs and the calibrated unknowns that
//! the robustness, sensitivity and manufacturing-scatter analyses perturb, read into an
//! [`UncertaintySpec`].

use super::reader::{Reader, nice};
use super::{AssumptionSpec, Study, UncertaintySpec, schema};

impl UncertaintySpec {
    /// Reads `[uncertainty]` (optional: the defaults without it) from the document root,
    /// recording every problem.
    pub(super) fn from_raw(r: &mut Reader, root: &toml::Table) -> UncertaintySpec {
        let mut uncertainty = UncertaintySpec::default();
        if let Some(u_t) = r.table(root, "", "uncertainty", false) {
            r.check_keys("uncertainty", u_t, schema::UNCERTAINTY);
            if let Some(n) = r.count(u_t, "uncertainty", "bisection_steps", 0, 60, false) {
                uncertainty.bisection_steps = n;
            }
            if let Some(n) = r.count(u_t, "uncertainty", "scatter_builds", 0, 100_000, false) {
                uncertainty.scatter_builds = n;
            }
            if let Some(v) = r.number(u_t, "uncertainty", "scatter_tolerance_mm", false) {
                if v > 0.0 && v < 1.0 {
                    uncertainty.scatter_tolerance_m = v * 1e-3;
                } else {
                    r.bad(
                        "uncertainty.scatter_tolerance_mm",
                        format!("must be in (0, 1) mm, got {}", nice(v)),
                    );
                }
            }
            if u_t.contains_key("calibrated")
                && let Some(keys) = r.strings(u_t, "uncertainty", "calibrated", false)
            {
                for k in &keys {
                    if !assumption_key_ok(k) {
                        r.bad(
                            "uncertainty.calibrated",
                            format!(
                                "`{k}` is not a key of [engine], [model], [scenario] or [solver]"
                            ),
                        );
                    }
                }
                r.no_duplicates("uncertainty.calibrated", &keys);
                uncertainty.calibrated = keys;
            }
            match u_t.get("assumption") {
                None => {}
                Some(toml::Value::Array(items)) => {
                    for (i, item) in items.iter().enumerate() {
                        let sec = format!("uncertainty.assumption[{i}]");
                        let Some(at) = item.as_table() else {
                            r.bad(&sec, "must be a table ([[uncertainty.assumption]])");
                            continue;
                        };
                        r.check_keys(&sec, at, schema::ASSUMPTION);
                        let key = r.string(at, &sec, "key", true);
                        let low = r.number(at, &sec, "low", true);
                        let high = r.number(at, &sec, "high", true);
                        let source = r.string(at, &sec, "source", false).unwrap_or_default();
                        if let Some(k) = &key
                            && !(assumption_key_ok(k) || constraint_number_key(k))
                        {
                            r.bad(
                            &format!("{sec}.key"),
                            format!("`{k}` is not a numeric key of [constraints] nor a key of [engine], [model], [scenario] or [solver]"),
                        );
                        }
                        if let (Some(l), Some(h)) = (low, high)
                            && l >= h
                        {
                            r.bad(
                                &format!("{sec}.high"),
                                format!("must exceed low ({} ≥ {})", nice(l), nice(h)),
                            );
                        }
                        if let (Some(key), Some(low), Some(high)) = (key, low, high) {
                            uncertainty.assumptions.push(AssumptionSpec {
                                key,
                                low,
                                high,
                                source,
                            });
                        }
                    }
                    let keys: Vec<&str> = uncertainty
                        .assumptions
                        .iter()
                        .map(|a| a.key.as_str())
                        .collect();
                    r.no_duplicates("uncertainty.assumption", &keys);
                }
                Some(_) => r.bad(
                    "uncertainty.assumption",
                    "must be an array of tables ([[uncertainty.assumption]])",
                ),
            }
        }
        uncertainty
    }
}

/// Whether a dotted key names a value of a raw parameter section (`engine.contact_viscous_time_s`,
/// `model.liftoff.spring_preload_deflection_deg`): the section is checked here, the key itself
/// when the parameters are read.
fn assumption_key_ok(key: &str) -> bool {
    match key.split_once('.') {
        Some((section, rest)) => {
            Study::PARAMETER_SECTIONS.contains(&section)
                && !rest.is_empty()
                && rest.split('.').all(|p| !p.is_empty())
        }
        None => false,
    }
}

/// Whether a dotted key is a numeric key of `[constraints]`.
fn constraint_number_key(key: &str) -> bool {
    key.strip_prefix("constraints.")
        .is_some_and(|k| k != "enabled" && schema::CONSTRAINTS.contains(&k))
}

//! `[constraints]`: the enabled checks and their limits, read into a [`ConstraintSpec`] (SI).

use model::params::WearScope;

use super::reader::{Reader, did_you_mean, nice};
use super::{CONSTRAINT_NAMES, ConstraintSpec, schema};

impl ConstraintSpec {
    /// Reads `[constraints]` from the document root, recording every problem; `None` when a
    /// required limit is missing or invalid.
    pub(super) fn from_raw(r: &mut Reader, root: &toml::Table) -> Option<ConstraintSpec> {
        let empty = toml::Table::new();
        let cons_t = r.table(root, "", "constraints", true).unwrap_or(&empty);
        r.check_keys("constraints", cons_t, schema::CONSTRAINTS);
        let enabled = r
            .strings(cons_t, "constraints", "enabled", true)
            .unwrap_or_default();
        r.no_duplicates("constraints.enabled", &enabled);
        for c in &enabled {
            if !CONSTRAINT_NAMES.contains(&c.as_str()) {
                r.bad(
                    "constraints.enabled",
                    format!(
                        "unknown constraint `{c}`{}",
                        did_you_mean(c, &CONSTRAINT_NAMES)
                    ),
                );
            }
        }
        let friction = r.positive(cons_t, "constraints", "friction_coefficient", 1.0, true);
        let sf = r.positive(cons_t, "constraints", "grip_safety_factor", 10.0, true);
        let hertz = r.positive(cons_t, "constraints", "hertz_limit_mpa", 1e5, true);
        let ring = r.positive(cons_t, "constraints", "ring_stress_limit_mpa", 1e5, true);
        let pce = r.number(cons_t, "constraints", "pce_min_margin", true);
        let pce = match pce {
            Some(p) if !(0.0..1.0).contains(&p) => {
                r.bad(
                    "constraints.pce_min_margin",
                    format!("must be a fraction in [0, 1), got {}", nice(p)),
                );
                None
            }
            p => p,
        };
        let treq = r.positive(
            cons_t,
            "constraints",
            "required_engagement_torque_n_m",
            1e6,
            false,
        );
        let rated = r.positive(
            cons_t,
            "constraints",
            "rated_overrun_speed_rad_s",
            1e5,
            true,
        );
        let wear_scope = match r
            .string(cons_t, "constraints", "wear_applies_to", false)
            .as_deref()
        {
            None | Some("all") => WearScope::All,
            Some("short") => WearScope::Short,
            Some(other) => {
                r.bad(
                    "constraints.wear_applies_to",
                    format!("must be \"all\" or \"short\", got \"{other}\""),
                );
                WearScope::All
            }
        };
        Some(ConstraintSpec {
            enabled,
            friction_coefficient: friction?,
            grip_safety_factor: sf?,
            hertz_limit_pa: hertz? * 1e6,
            ring_stress_limit_pa: ring? * 1e6,
            pce_min_margin: pce?,
            required_engagement_torque_n_m: treq,
            rated_overrun_speed_rad_s: rated?,
            wear_scope,
        })
    }
}

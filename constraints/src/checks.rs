//! The design checks as small composable items.
//!
//! Each [`Constraint`] evaluates a [`DesignContext`] to a [`Check`]: `ok`, a relative margin
//! (`1 − demand/capacity`, ≥ 0 ok, compared with [`model::statics::MARGIN_TOLERANCE`]) and a
//! human reason (which says why when it fails).
//!
//! | name | demand vs capacity |
//! |---|---|
//! | `angle` | `tan V_lim` of every type present vs `μ_s/SF` |
//! | `lift` | clutch budget: global take-up of the total load + local approach at the *mean* sprag force (+ centrifugal) vs the smallest lift available of the types present |
//! | `pce` | overload of the most loaded sprag in the mixed load sharing: per loaded sprag, global + its local approach (+ centrifugal) vs its type's `H_lim − G` |
//! | `strength_hertz` | largest p0 over sprags and both contacts vs the *maximum* allowable (the check torque is a peak load); nominal margin in the detail |
//! | `strength_ring` | outer-ring bore Lamé hoop (total load) + bending (most loaded sprag) vs the ring allowable |
//! | `wear` | every type's lift-off band edge vs the rated overrun speed |
//! | `min_long_count` | all long sprags of the design counted together vs the largest computed minimum among the long types present |
//!
//! `lift` and `pce` coincide for a single-type clutch; in a mixed design `pce` is the stricter
//! (the long sprags are pre-compressed by their clearance lead and carry more). A long type
//! whose minimum count does not exist (no count carries `T_req`) fails `min_long_count`.

use std::collections::BTreeMap;

use model::statics::{Check, wear_check};

use crate::design::{ConstraintError, DesignContext};

/// A design check.
pub trait Constraint {
    /// Stable name (a key in reports).
    fn name(&self) -> &'static str;
    /// Evaluates the check on a design.
    fn evaluate(&self, ctx: &DesignContext) -> Result<Check, ConstraintError>;
}

/// Gripping angle: `tan V_lim ≤ μ_s/SF` for every type present.
#[derive(Debug, Clone, Copy, Default)]
pub struct Angle;

impl Constraint for Angle {
    fn name(&self) -> &'static str {
        "angle"
    }

    fn evaluate(&self, ctx: &DesignContext) -> Result<Check, ConstraintError> {
        let f = &ctx.clutch().params().friction;
        let grip = f.static_coefficient / f.grip_safety_factor;
        let (worst, tan_v) = ctx
            .types_present()
            .into_iter()
            .map(|t| (t, ctx.catalog().types()[t].tan_limit_inner_wedge_angle))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .ok_or_else(|| ConstraintError::BadDesign("no slots".into()))?;
        let name = &ctx.catalog().types()[worst].sprag.name;
        let c = Check::from_ratio(
            tan_v,
            grip,
            format!("type {name}: tan V_lim = {tan_v:.5} against μ_s/SF = {grip:.5}"),
        );
        Ok(if c.ok {
            c
        } else {
            Check {
                detail: format!("{}: the sprag would slip (cannot grip)", c.detail),
                ..c
            }
        })
    }
}

/// Clutch lift budget at the check torque (mean sprag force).
#[derive(Debug, Clone, Copy, Default)]
pub struct Lift;

impl Constraint for Lift {
    fn name(&self) -> &'static str {
        "lift"
    }

    fn evaluate(&self, ctx: &DesignContext) -> Result<Check, ConstraintError> {
        let r = ctx.load_sharing()?;
        let set = ctx.sprag_set();
        let n = set.len() as f64;
        let mean_force = r.forces_n.iter().sum::<f64>() / n;
        let mean_ratio = set.iter().map(|s| s.force_ratio).sum::<f64>() / n;
        let need = r.global_take_up_m
            + ctx
                .clutch()
                .chain()
                .local_approach_m(mean_force, mean_ratio)
            + ctx.centrifugal_take_up_m();
        let avail = ctx
            .types_present()
            .into_iter()
            .map(|t| ctx.catalog().types()[t].lift_available_m)
            .fold(f64::INFINITY, f64::min);
        let c = Check::from_ratio(
            need,
            avail,
            format!(
                "lift needed {:.4} mm (mean sprag) against available {:.4} mm at {:.3} N·m",
                need * 1e3,
                avail * 1e3,
                ctx.check_torque_n_m()
            ),
        );
        Ok(if c.ok {
            c
        } else {
            Check {
                detail: format!("{}: the clutch's lift budget is exhausted", c.detail),
                ..c
            }
        })
    }
}

/// Roll-over (PCE) margin of the most critical loaded sprag in the mixed load sharing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Pce;

impl Constraint for Pce {
    fn name(&self) -> &'static str {
        "pce"
    }

    fn evaluate(&self, ctx: &DesignContext) -> Result<Check, ConstraintError> {
        let r = ctx.load_sharing()?;
        let cf = ctx.centrifugal_take_up_m();
        let mut worst: Option<(usize, f64, f64, f64)> = None;
        for (slot, (&need, &loaded)) in r.lift_needed_m.iter().zip(&r.loaded).enumerate() {
            if !loaded {
                continue;
            }
            let need = need + cf;
            let Some(entry) = ctx.slot_type(slot) else {
                continue;
            };
            let avail = entry.lift_available_m;
            let m = if avail > 0.0 {
                1.0 - need / avail
            } else {
                -1.0
            };
            if worst.is_none_or(|w| m < w.1) {
                worst = Some((slot, m, need, avail));
            }
        }
        let Some((slot, margin, need, avail)) = worst else {
            return Ok(Check::not_applicable("no sprag is loaded (zero torque)"));
        };
        let name = ctx.slot_type(slot).map_or("?", |e| e.sprag.name.as_str());
        let detail = format!(
            "slot {slot} (type {name}, {:.0} N): lift needed {:.4} mm against available {:.4} mm at {:.3} N·m",
            r.forces_n[slot],
            need * 1e3,
            avail * 1e3,
            ctx.check_torque_n_m()
        );
        let c = Check::from_margin(margin, detail);
        Ok(if c.ok {
            c
        } else {
            Check {
                detail: format!("{}: passes its limit attitude (PCE / roll-over)", c.detail),
                ..c
            }
        })
    }
}

/// Hertz peak pressure of the most loaded contact vs the maximum allowable.
#[derive(Debug, Clone, Copy, Default)]
pub struct StrengthHertz;

impl Constraint for StrengthHertz {
    fn name(&self) -> &'static str {
        "strength_hertz"
    }

    fn evaluate(&self, ctx: &DesignContext) -> Result<Check, ConstraintError> {
        let r = ctx.load_sharing()?;
        let set = ctx.sprag_set();
        let chain = ctx.clutch().chain();
        let mut worst = (0usize, 0.0f64, "inner");
        for (k, (n, s)) in r.forces_n.iter().zip(&set).enumerate() {
            let pi = chain.inner_contact().peak_pressure_pa(*n);
            let po = chain.outer_contact().peak_pressure_pa(n * s.force_ratio);
            if pi > worst.1 {
                worst = (k, pi, "inner");
            }
            if po > worst.1 {
                worst = (k, po, "outer");
            }
        }
        let st = &ctx.clutch().params().strength;
        let (slot, p0, which) = worst;
        let c = Check::from_ratio(
            p0,
            st.hertz_max_pa,
            format!(
                "p0 = {:.0} MPa at the {which} contact of slot {slot} against max {:.0} MPa (nominal {:.0} MPa: margin {:.2} %) at {:.3} N·m",
                p0 / 1e6,
                st.hertz_max_pa / 1e6,
                st.hertz_nominal_pa / 1e6,
                100.0 * (1.0 - p0 / st.hertz_nominal_pa),
                ctx.check_torque_n_m()
            ),
        );
        Ok(if c.ok {
            c
        } else {
            Check {
                detail: format!("{}: contact overstressed", c.detail),
                ..c
            }
        })
    }
}

/// Outer-ring bore stress (Lamé hoop + bending) vs the ring allowable.
#[derive(Debug, Clone, Copy, Default)]
pub struct StrengthRing;

impl Constraint for StrengthRing {
    fn name(&self) -> &'static str {
        "strength_ring"
    }

    fn evaluate(&self, ctx: &DesignContext) -> Result<Check, ConstraintError> {
        let r = ctx.load_sharing()?;
        let set = ctx.sprag_set();
        let total: f64 = r.forces_n.iter().sum();
        let max = r.forces_n.iter().copied().fold(0.0, f64::max);
        let ratio = set.iter().map(|s| s.force_ratio).sum::<f64>() / set.len() as f64;
        let s = ctx
            .clutch()
            .chain()
            .ring_stress(total, max, ratio)
            .map_err(model::statics::StaticsError::from)?;
        let allow = ctx.clutch().params().strength.ring_allowable_pa;
        let c = Check::from_ratio(
            s.outer_total_pa,
            allow,
            format!(
                "outer-ring bore hoop {:.0} + bending {:.0} = {:.0} MPa against {:.0} MPa at {:.3} N·m",
                s.outer_hoop_pa / 1e6,
                s.outer_bending_pa / 1e6,
                s.outer_total_pa / 1e6,
                allow / 1e6,
                ctx.check_torque_n_m()
            ),
        );
        Ok(if c.ok {
            c
        } else {
            Check {
                detail: format!("{}: ring overstressed", c.detail),
                ..c
            }
        })
    }
}

/// Every type present (or, with `WearScope::Short`, the shortest type present) lifts off
/// below the rated overrun speed; the longer types that rub by design are named in the detail.
#[derive(Debug, Clone, Copy, Default)]
pub struct Wear;

impl Constraint for Wear {
    fn name(&self) -> &'static str {
        "wear"
    }

    fn evaluate(&self, ctx: &DesignContext) -> Result<Check, ConstraintError> {
        let params = ctx.clutch().params();
        let types = ctx.catalog().types();
        let present = ctx.types_present();
        let shortest = present
            .iter()
            .map(|&t| types[t].sprag.difference_m)
            .fold(f64::INFINITY, f64::min);
        let mut worst: Option<Check> = None;
        let mut rubbing = Vec::new();
        for &t in &present {
            let e = &types[t];
            let mut c = wear_check(&e.liftoff_band, params);
            let checked = params.liftoff.wear_scope == model::params::WearScope::All
                || e.sprag.difference_m <= shortest;
            if !checked {
                if !c.ok {
                    rubbing.push(e.sprag.name.clone());
                }
                continue;
            }
            c.detail = format!("type {}: {}", e.sprag.name, c.detail);
            if worst.as_ref().is_none_or(|w| c.margin < w.margin) {
                worst = Some(c);
            }
        }
        let mut w = worst.ok_or_else(|| ConstraintError::BadDesign("no slots".into()))?;
        if !rubbing.is_empty() {
            w.detail = format!(
                "{}; by the study's wear scope the longer type(s) {} keep inner-race contact at rated overrun (they rub, not checked)",
                w.detail,
                rubbing.join(", ")
            );
        }
        Ok(w)
    }
}

/// All long sprags together against the largest computed minimum of the long types present.
#[derive(Debug, Clone, Copy, Default)]
pub struct MinLongCount;

impl Constraint for MinLongCount {
    fn name(&self) -> &'static str {
        "min_long_count"
    }

    fn evaluate(&self, ctx: &DesignContext) -> Result<Check, ConstraintError> {
        let count = ctx.long_count();
        if count == 0 {
            return Ok(Check::not_applicable("no long sprags"));
        }
        let t_req = ctx.clutch().params().load.required_engagement_torque_n_m;
        let mut demand: (usize, &str) = (0, "");
        for t in ctx.types_present() {
            let e = &ctx.catalog().types()[t];
            if !e.is_long {
                continue;
            }
            match e.min_long_count {
                None => {
                    return Ok(Check::from_margin(
                        -1.0,
                        format!(
                            "type {}: no count of long sprags carries T_req = {t_req:.3} N·m alone",
                            e.sprag.name
                        ),
                    ));
                }
                Some(n) if n > demand.0 => demand = (n, &e.sprag.name),
                Some(_) => {}
            }
        }
        let (min, name) = demand;
        let c = Check::from_ratio(
            min as f64,
            count as f64,
            format!(
                "{count} long sprags against the minimum {min} (type {name}) to carry T_req = {t_req:.3} N·m alone"
            ),
        );
        Ok(if c.ok {
            c
        } else {
            Check {
                detail: format!(
                    "{}: too few long sprags, they would pass their limit",
                    c.detail
                ),
                ..c
            }
        })
    }
}

/// The standard list of checks, in report order.
pub fn standard_constraints() -> Vec<Box<dyn Constraint>> {
    vec![
        Box::new(Angle),
        Box::new(Lift),
        Box::new(Pce),
        Box::new(StrengthHertz),
        Box::new(StrengthRing),
        Box::new(Wear),
        Box::new(MinLongCount),
    ]
}

/// Evaluates every constraint; one that cannot be evaluated becomes a failed check with a NaN
/// margin and the reason (a failure is data, not a crash).
pub fn evaluate_all(
    constraints: &[Box<dyn Constraint>],
    ctx: &DesignContext,
) -> BTreeMap<String, Check> {
    constraints
        .iter()
        .map(|c| {
            let check = c.evaluate(ctx).unwrap_or_else(|e| Check {
                ok: false,
                margin: f64::NAN,
                detail: format!("could not evaluate: {e}"),
            });
            (c.name().to_string(), check)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::TypeCatalog;
    use model::params::ModelParams;
    use model::statics::InstalledClutch;

    fn catalog() -> TypeCatalog {
        let c = InstalledClutch::from_study(&ModelParams::default()).unwrap();
        let types = std::iter::once(("baseline", 0.0))
            .chain(model::params::STUDY_LONG_TYPES)
            .map(|(n, d)| c.sprag(n, d).unwrap())
            .collect();
        TypeCatalog::new(c, types, None).unwrap()
    }

    fn design(long_type: usize, long_slots: &[usize]) -> Vec<usize> {
        (0..15)
            .map(|i| {
                if long_slots.contains(&i) {
                    long_type
                } else {
                    0
                }
            })
            .collect()
    }

    #[test]
    fn baseline_at_design_torque_is_at_its_limit() {
        let cat = catalog();
        let td = cat.clutch().design_torque_n_m();
        let ctx = DesignContext::new(&cat, &design(0, &[]), td).unwrap();
        let all = evaluate_all(&standard_constraints(), &ctx);
        assert_eq!(all.len(), 7);
        for name in ["lift", "pce"] {
            assert!(all[name].ok, "{name}: {:?}", all[name]);
            assert!(all[name].margin.abs() < 1e-5, "{name}: {:?}", all[name]);
        }
        assert!(all["angle"].ok && all["strength_hertz"].ok && all["strength_ring"].ok);
        assert!(all["min_long_count"].ok && all["min_long_count"].margin == 1.0);
        assert!(all["wear"].ok);
    }

    #[test]
    fn mixed_design_long_sprags_govern_pce() {
        let cat = catalog();
        let td = cat.clutch().design_torque_n_m();
        let slots = design(5, &[0, 1, 5, 6, 10, 11]);
        let ctx = DesignContext::new(&cat, &slots, 0.8 * td).unwrap();
        let pce = Pce.evaluate(&ctx).unwrap();
        let lift = Lift.evaluate(&ctx).unwrap();
        assert!(pce.margin < lift.margin, "{pce:?} {lift:?}");
        assert!(pce.detail.contains("type E"), "{}", pce.detail);
        // Six E against a minimum of 5: ok, margin 1 − 5/6.
        let mlc = MinLongCount.evaluate(&ctx).unwrap();
        assert!(
            mlc.ok && (mlc.margin - (1.0 - 5.0 / 6.0)).abs() < 1e-12,
            "{mlc:?}"
        );
        // Three E: fails with a reason.
        let ctx3 = DesignContext::new(&cat, &design(5, &[0, 5, 10]), 0.8 * td).unwrap();
        let m3 = MinLongCount.evaluate(&ctx3).unwrap();
        assert!(!m3.ok && m3.detail.contains("too few"), "{m3:?}");
        // At T_d the mixed design's long sprags pass their limit.
        let ctx_td = DesignContext::new(&cat, &slots, td).unwrap();
        let p = Pce.evaluate(&ctx_td).unwrap();
        assert!(!p.ok && p.detail.contains("PCE"), "{p:?}");
    }

    #[test]
    fn mixed_b_and_d_count_together_against_the_most_demanding() {
        let cat = catalog();
        // Design J per sector: B at slots 1,3 and D at 2,4 (indices 0..4 per sector of 5).
        let mut slots = vec![0; 15];
        for s in 0..3 {
            slots[5 * s + 1] = 2;
            slots[5 * s + 3] = 2;
            slots[5 * s + 2] = 4;
            slots[5 * s + 4] = 4;
        }
        let ctx = DesignContext::new(&cat, &slots, 20.0).unwrap();
        let m = MinLongCount.evaluate(&ctx).unwrap();
        assert!(m.ok && m.detail.contains("type D"), "{m:?}");
        assert_eq!(ctx.long_count(), 12);
    }

    #[test]
    fn malformed_designs_are_errors() {
        let cat = catalog();
        assert!(DesignContext::new(&cat, &[0; 14], 1.0).is_err());
        assert!(DesignContext::new(&cat, &[9; 15], 1.0).is_err());
        assert!(DesignContext::new(&cat, &[0; 15], -1.0).is_err());
    }
}

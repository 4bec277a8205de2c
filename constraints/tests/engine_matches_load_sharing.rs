//! The engine's quasi-static load solve against the statics' convex load sharing: n long
//! sprags alone, equally spaced, wound up to their limit attitude in the engine (an undamped
//! impact at rest: no centrifugal growth, no motor or load torque), must need the take-up that
//! `constraints::load_sharing` computes for the torque they carry there, within 1 %. Two
//! different solvers of the same physics (local contact law + ring bending coupled between the
//! loaded sprags + Lamé growth): a check of the engine's coupled solve, not of it against itself.

use constraints::load_sharing::{equally_spaced, solve};
use model::engine::*;
use model::params::ModelParams;
use model::statics::InstalledClutch;

#[test]
fn n_long_sprags_at_their_limit_need_the_take_up_of_the_load_sharing_program() {
    let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
    let comp = ChainCompliance::new(&inst);
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let e = inst.sprag("E", 0.025e-3).unwrap();
    let p = EngineParams {
        motor_torque_n_m: 0.0,
        load_torque_n_m: 0.0,
        contact_damping_s_per_m: 0.0,
        contact_viscous_time_s: 0.0,
        ..EngineParams::default()
    };
    let sc = Scenario {
        max_engagement_s: 0.02,
        ..Scenario::default()
    };
    for n in [4usize, 6, 9, 15] {
        let lay = Layout::uniform(e.clone(), n);
        let r = impact(
            &clutch,
            &lay,
            &p,
            &sc,
            &SolverSettings::default(),
            300.0,
            0.0,
            true,
        )
        .unwrap();
        let limit = r
            .episodes
            .iter()
            .find(|x| x.kind == EpisodeKind::Limit)
            .unwrap_or_else(|| panic!("{n} E sprags reach their limit"));
        // The trace point of the limit event: every sprag at its limit attitude.
        let pts = &r.trace.as_ref().unwrap().points;
        let at = pts
            .iter()
            .find(|q| q.t_s == limit.time_s && q.state.iter().all(|s| *s != SpragState::Wedged))
            .expect("a trace point at the limit");
        let arm = inst.limit_torque_arm_m(&e);
        let torque: f64 = at.normal_force_n.iter().map(|f| f * arm).sum();
        let ls = solve(&equally_spaced(&inst, &e, n), torque, inst.chain()).unwrap();
        let need = ls.lift_needed_m[0];
        let avail = inst.lift_available_m(&e);
        eprintln!(
            "{n} E: torque at the limit {torque:.3} N·m; load sharing needs {:.3} µm, the engine's limit interference is {:.3} µm",
            need * 1e6,
            avail * 1e6
        );
        assert!(
            (need / avail - 1.0).abs() < 0.01,
            "{n} E: {need} vs {avail}"
        );
    }
}

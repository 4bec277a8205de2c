//! The engagement engine (speed-gated per-sprag states, coupled ring bending, per-contact
//! Hunt–Crossley damping, pop-over): checks that can fail. Calibrated defaults unless a test
//! says otherwise; these test the mechanics, not the study's long-sprag numbers.

use model::engine::*;
use model::params::ModelParams;
use model::statics::InstalledClutch;

fn setup() -> (InstalledClutch, ChainCompliance) {
    let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
    let comp = ChainCompliance::new(&inst);
    (inst, comp)
}

fn six_e(inst: &InstalledClutch) -> Layout {
    let e = inst.sprag("E", 0.025e-3).unwrap();
    Layout::two_type(inst.baseline().clone(), e, 15, &[1, 3, 6, 8, 11, 13])
}

#[test]
fn reruns_are_bit_identical_and_the_energy_balance_closes() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let lay = six_e(&inst);
    let p = EngineParams::default();
    let run = || {
        simulate(
            &clutch,
            &lay,
            &p,
            &Scenario::default(),
            &SolverSettings::default(),
            false,
        )
        .unwrap()
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b);
    let e = &a.energy;
    let dissipated = e.damping_dissipation_j + e.slip_dissipation_j;
    assert!(
        e.damping_dissipation_j >= 0.0 && e.slip_dissipation_j >= 0.0,
        "{e:?}"
    );
    assert!(dissipated > 0.0, "{e:?}");
    assert!(
        e.residual_j.abs() < 1e-4 * dissipated.max(1e-3),
        "energy residual {e:?}"
    );
    // The episodes are in time order and the long sprags engage at the first sync.
    assert!(a.episodes.windows(2).all(|w| w[0].time_s <= w[1].time_s));
    assert!(a.episodes.iter().any(|x| x.kind == EpisodeKind::FirstSync));
    let long_first: Vec<_> = a
        .sprags
        .iter()
        .filter(|s| s.difference_m > 0.0)
        .map(|s| s.first_load_time_s)
        .collect();
    assert!(long_first.iter().all(|t| t.is_some()), "{long_first:?}");
}

/// The run-scale lift-off balance of the baseline sprag (the engine's speed scale applied).
fn run_scale_lift(inst: &InstalledClutch, p: &EngineParams) -> model::liftoff::SpragLiftoff {
    let lift = inst.liftoff().sprag(inst.baseline()).unwrap();
    let scale = p.baseline_critical_speed_rad_s.powi(2) * lift.centrifugal_coefficient_kg_m2
        / lift.spring_moment_n_m;
    let mut run_lift = lift.clone();
    run_lift.spring_moment_n_m *= scale;
    run_lift
}

#[test]
fn lifted_sprags_return_one_by_one_at_their_own_gravity_phase() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let lay = Layout::uniform(inst.baseline().clone(), 15);
    let p = EngineParams::default();
    let r = simulate(
        &clutch,
        &lay,
        &p,
        &Scenario::default(),
        &SolverSettings::default(),
        false,
    )
    .unwrap();
    let m = &r.metrics;
    assert_eq!(
        m.lifted_at_sync, 15,
        "the baseline set is lifted at the sync"
    );
    let (t_s, w_s) = (m.sync_time_s.unwrap(), m.sync_speed_rad_s.unwrap());
    let rb = r
        .episodes
        .iter()
        .find(|e| e.kind == EpisodeKind::Rebond && e.time_s > t_s)
        .expect("a re-bond after the sync");
    // Free flight: constant torques, the cage riding with the outer ring, so
    // Δω = (T_m/I_i + T_L/(I_o + I_c))(t − t_s) and the outer ring decelerates at
    // T_L/(I_o + I_c).
    let a_o = p.load_torque_n_m / (p.outer_inertia_kg_m2 + p.cage_inertia_kg_m2);
    let a_rel = p.motor_torque_n_m / p.inner_inertia_kg_m2 + a_o;
    let dt = rb.time_s - t_s;
    let dw = rb.omega_inner_rad_s - rb.omega_outer_rad_s;
    assert!(
        (dw / (a_rel * dt) - 1.0).abs() < 1e-6,
        "{dw} vs {}",
        a_rel * dt
    );
    assert!((rb.omega_outer_rad_s - (w_s - a_o * dt)).abs() < 1e-6 * w_s);
    // The sprag returns where its own balance turns energising, at its own gravity phase
    // (slot angle plus cage angle): ω_c = sqrt((M_T + g_k M_G + M_E(−a_o)) / (m r_G L_c)).
    let lift = run_scale_lift(&inst, &p);
    let k = rb.slot.expect("a slot");
    let g = (2.0 * std::f64::consts::PI * k as f64 / 15.0 + rb.cage_angle_rad.unwrap()).cos();
    let w_c = lift.critical_speed_rad_s(g, -a_o);
    assert!(
        (rb.omega_outer_rad_s / w_c - 1.0).abs() < 1e-7,
        "slot {k} re-bonds at {} vs its closed form {w_c} (gravity factor {g})",
        rb.omega_outer_rad_s
    );
    // It is the gravity-favoured one: nothing is averaged over the set, so it returns above
    // the neutral threshold, and alone.
    assert!(rb.omega_outer_rad_s > lift.critical_speed_rad_s(0.0, -a_o));
    let together = r
        .episodes
        .iter()
        .filter(|e| e.kind == EpisodeKind::Rebond && e.time_s == rb.time_s)
        .count();
    assert!(together < 15, "{together} sprags returned at once");
}

#[test]
fn liftoff_test_releases_each_sprag_inside_its_closed_form_band() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let p = EngineParams::default();
    let test = LiftoffTest::default();
    let r = liftoff_test(
        &clutch,
        &Layout::uniform(inst.baseline().clone(), 15),
        &p,
        &test,
        &SolverSettings::default(),
    )
    .unwrap();
    let lift = run_scale_lift(&inst, &p);
    // The ramp drives the outer ring (and the cage riding with it) at test.ramp_rad_s2.
    let band = lift.band(test.ramp_rad_s2);
    // Each slot's last lift-off (above it the sprag stays lifted) is a located crossing of its
    // own balance. (An earlier one can graze: the balance dips below zero and back within one
    // step, and is then applied at the next event, a little late.)
    let mut checked = 0;
    for k in 0..15 {
        let e = r
            .episodes
            .iter()
            .rfind(|e| e.kind == EpisodeKind::Detach && e.slot == Some(k))
            .expect("every sprag lifts within the ramp");
        assert_eq!(Some(e.omega_outer_rad_s), r.releases[k].speed_rad_s);
        let g = (2.0 * std::f64::consts::PI * k as f64 / 15.0 + e.cage_angle_rad.unwrap()).cos();
        let w_c = lift.critical_speed_rad_s(g, test.ramp_rad_s2);
        assert!(
            (e.omega_outer_rad_s / w_c - 1.0).abs() < 1e-7,
            "slot {k} lifts at {} vs its closed form {w_c}",
            e.omega_outer_rad_s
        );
        assert!(
            e.omega_outer_rad_s >= band.min_rad_s * (1.0 - 1e-9)
                && e.omega_outer_rad_s <= band.max_rad_s * (1.0 + 1e-9),
            "slot {k} lifts at {} outside the band {band:?}",
            e.omega_outer_rad_s
        );
        checked += 1;
    }
    assert_eq!(checked, 15);
}

#[test]
fn the_lockup_readout_leaves_the_trajectory_unchanged() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let lay = six_e(&inst);
    let p = EngineParams::default();
    let run = |tol: f64, hold: f64| {
        let sc = Scenario {
            lockup_tolerance_rad_s: tol,
            lockup_hold_s: hold,
            ..Scenario::default()
        };
        simulate(&clutch, &lay, &p, &sc, &SolverSettings::default(), true).unwrap()
    };
    let nominal = run(0.5, 5e-3);
    for (tol, hold) in [(0.1, 5e-3), (2.0, 5e-3), (0.5, 1e-3), (0.5, 2e-2)] {
        let other = run(tol, hold);
        let (a, b) = (
            &nominal.trace.as_ref().unwrap().points,
            &other.trace.as_ref().unwrap().points,
        );
        let common = a.len().min(b.len());
        assert!(common > 100, "{common} common trace points");
        assert_eq!(
            a[..common],
            b[..common],
            "the trace differs at lock-up tolerance {tol} rad/s, hold {hold} s"
        );
        // Every episode but the read-out's lock-up is the same up to the shorter run's end.
        let t_end = a[common - 1].t_s;
        let physical = |r: &RunResult| -> Vec<Episode> {
            r.episodes
                .iter()
                .filter(|e| e.kind != EpisodeKind::LockUp && e.time_s <= t_end)
                .cloned()
                .collect()
        };
        assert_eq!(physical(&nominal), physical(&other));
    }
    // The read-out itself does move with its setting.
    let ro = &nominal.metrics.engagement_time_readout;
    let te = nominal.metrics.engagement_time_s.unwrap();
    assert!(ro.double_window_s.unwrap() <= te && te <= ro.half_window_s.unwrap());
}

/// Elastic energy of n equal baseline sprags, equally spaced, wound up to their limit, from
/// the compliance law alone (scalar solve per wind-up, Simpson's rule over the wind-up):
/// independent of the engine's load solve and integrator.
fn limit_energy(inst: &InstalledClutch, comp: &ChainCompliance, n: usize) -> f64 {
    let g = inst.baseline();
    let gap = inst.installed_gap_m();
    let th_t = g.attitude_in_gap(gap).unwrap();
    let k = g.race_rotation_per_attitude(th_t);
    let u_lim = k * (g.limit_attitude() - th_t);
    let bend: f64 = (0..n)
        .map(|j| {
            comp.ring_bending_influence_m_per_n(2.0 * std::f64::consts::PI * j as f64 / n as f64)
        })
        .sum::<f64>()
        + comp.global_compliance_m_per_n() * n as f64;
    let torque = |u: f64| {
        let th = th_t + u / k;
        let d = g.height(th) - gap;
        // Solve d = δ_loc(N) + bend N for N by bisection.
        let (mut lo, mut hi) = (0.0, 1e6);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if comp.local_approach_m(mid) + bend * mid > d {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        n as f64 * lo * g.lift_rate(th) / k
    };
    let m = 400;
    let h = u_lim / m as f64;
    let mut s = torque(0.0) + torque(u_lim);
    for i in 1..m {
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * torque(i as f64 * h);
    }
    s * h / 3.0
}

#[test]
fn pop_over_onset_without_damping_matches_the_energy_bound() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let lay = Layout::uniform(inst.baseline().clone(), 15);
    let p = EngineParams {
        motor_torque_n_m: 0.0,
        load_torque_n_m: 0.0,
        contact_damping_s_per_m: 0.0,
        contact_viscous_time_s: 0.0,
        ..EngineParams::default()
    };
    let i_red = p.inner_inertia_kg_m2 * p.outer_inertia_kg_m2
        / (p.inner_inertia_kg_m2 + p.outer_inertia_kg_m2);
    let u = limit_energy(&inst, &comp, 15);
    let dw_bound = (2.0 * u / i_red).sqrt();
    let sc = Scenario {
        max_engagement_s: 0.05,
        ..Scenario::default()
    };
    let limits = |f: f64| {
        let r = impact(
            &clutch,
            &lay,
            &p,
            &sc,
            &SolverSettings::default(),
            f * dw_bound,
            0.0,
            false,
        )
        .unwrap();
        r.solver.events.limit_reached
    };
    assert_eq!(
        limits(0.97),
        0,
        "below the bound (Δω {dw_bound:.2} rad/s) no sprag reaches its limit"
    );
    assert!(
        limits(1.03) > 0,
        "above the bound (Δω {dw_bound:.2} rad/s) the set reaches its limit"
    );
}

#[test]
fn the_liftoff_test_releases_long_sprags_later() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let r = liftoff_test(
        &clutch,
        &six_e(&inst),
        &EngineParams::default(),
        &LiftoffTest::default(),
        &SolverSettings::default(),
    )
    .unwrap();
    let speed = |name: &str| {
        r.releases
            .iter()
            .filter(|s| s.type_name == name)
            .map(|s| s.speed_rad_s.expect("released within the ramp"))
            .fold(0.0, f64::max)
    };
    let (base, long) = (speed("baseline"), speed("E"));
    assert!(long > base, "E {long} vs baseline {base}");
    assert_eq!(r.stages.len(), 15);
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[test]
fn the_calibrated_baseline_shows_the_documented_episode() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let lay = Layout::uniform(inst.baseline().clone(), 15);
    let r = simulate(
        &clutch,
        &lay,
        &EngineParams::default(),
        &Scenario::default(),
        &SolverSettings::default(),
        false,
    )
    .unwrap();
    assert!(r.engaged, "{:?}", r.reason);
    let kinds: Vec<EpisodeKind> = r.episodes.iter().map(|e| e.kind).collect();
    let pos = |k: EpisodeKind| kinds.iter().position(|&x| x == k);
    let sync = pos(EpisodeKind::FirstSync).expect("first sync");
    // Detached before and at the synchronisation; after it one gravity-favoured sprag
    // re-bonds alone, the cage then pushes the others onto the race while the rings still
    // slip (a second, all-at-once impact), then lock-up.
    assert!(pos(EpisodeKind::Detach).unwrap() < sync);
    let rebond = sync
        + kinds[sync..]
            .iter()
            .position(|&x| x == EpisodeKind::Rebond)
            .unwrap();
    let push = pos(EpisodeKind::PocketPush).expect("a pocket push");
    assert!(rebond < push && push < pos(EpisodeKind::LockUp).unwrap());
    let pushed = kinds
        .iter()
        .filter(|&&k| k == EpisodeKind::PocketPush)
        .count();
    assert_eq!(pushed, 14, "every other sprag is pushed in");
    let at_push = &r.episodes[push];
    assert!(at_push.omega_inner_rad_s - at_push.omega_outer_rad_s > 30.0);
    assert_eq!(r.metrics.lifted_at_sync, 15);
    // The calibration's re-bond residual is about +1 %.
    let rb = r.metrics.rebond_speed_rad_s.unwrap();
    assert!((rb / 1900.0 - 1.0).abs() < 0.02, "re-bond at {rb}");
    // The energy balance closes with the contact damping and the cage's losses.
    let e = &r.energy;
    assert!(
        e.damping_dissipation_j > 0.0 && e.slip_dissipation_j >= 0.0 && e.cage_dissipation_j >= 0.0,
        "{e:?}"
    );
    let dissipated = e.slip_dissipation_j + e.damping_dissipation_j + e.cage_dissipation_j;
    // Measured 9e-7 of the 5.9 J dissipated. (It was 1.9e-3 while a sprag pushed in joined
    // with the interference that the ring's deflection under the loaded sprag had already
    // closed at its slot: the jump in stored energy at the push; see `Engine::start_wedge`.)
    assert!(e.residual_j.abs() < 1e-3 * dissipated, "{e:?}");
}

#[test]
fn metrics_converge_when_tolerances_tighten() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    for layout in [Layout::uniform(inst.baseline().clone(), 15), six_e(&inst)] {
        let p = EngineParams::default();
        let go = |ss: &SolverSettings| {
            simulate(&clutch, &layout, &p, &Scenario::default(), ss, false)
                .unwrap()
                .metrics
        };
        let a = go(&SolverSettings::default());
        let b = go(&SolverSettings::default().tightened(0.1));
        for (x, y) in [
            (a.response_time_s.unwrap(), b.response_time_s.unwrap()),
            (a.engagement_time_s.unwrap(), b.engagement_time_s.unwrap()),
            (a.peak_outer_accel_rad_s2, b.peak_outer_accel_rad_s2),
            (a.max_speed_difference_rad_s, b.max_speed_difference_rad_s),
        ] {
            assert!(rel(x, y) < 0.01, "{x} vs {y}\n{a:?}\n{b:?}");
        }
    }
}

#[test]
fn sector_symmetric_layouts_give_sector_symmetric_histories() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let r = simulate(
        &clutch,
        &six_e(&inst),
        &EngineParams::default(),
        &Scenario::default(),
        &SolverSettings::default(),
        true,
    )
    .unwrap();
    // Loads: ring bending is rotation-invariant and the cage moves each type's set together,
    // so the loaded forces repeat every sector. (The spring-held force of a rubbing sprag, a
    // fraction of a newton, carries its own slot's gravity phase and does not.)
    for pt in &r.trace.as_ref().unwrap().points {
        let n = &pt.normal_force_n;
        let scale = n.iter().cloned().fold(1.0, f64::max);
        for k in 0..5 {
            for j in [k + 5, k + 10] {
                if n[k].max(n[j]) > 10.0 {
                    assert!(
                        (n[j] - n[k]).abs() <= 1e-7 * scale,
                        "slot {k} vs {j}: {} {}",
                        n[k],
                        n[j]
                    );
                }
            }
        }
    }
    // The long sprags carry the first torque (slow connect).
    let first = |k: usize| r.sprags[k].first_load_time_s;
    assert_eq!(first(1), Some(0.0));
    assert!(first(0).is_none_or(|t| t > 0.0));
}

#[test]
fn never_locking_run_is_a_failed_result_not_an_error() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    // Motor torque far above the load: the run never locks (the rings never synchronise).
    let p = EngineParams {
        motor_torque_n_m: 400.0,
        ..EngineParams::default()
    };
    let r = simulate(
        &clutch,
        &Layout::uniform(inst.baseline().clone(), 15),
        &p,
        &Scenario::default(),
        &SolverSettings::default(),
        false,
    )
    .unwrap();
    assert!(r.failed && !r.engaged);
    assert!(r.reason.is_some());
    assert_status_agrees(&r);
    let kind = r.status.failure();
    assert!(kind.is_some_and(|k| !k.is_numerical()), "{kind:?}");
}

/// `status` agrees with the older `failed` / `reason` / `engaged` fields.
fn assert_status_agrees(r: &RunResult) {
    assert_eq!(
        r.status.is_failed(),
        r.failed,
        "{:?} {:?}",
        r.status,
        r.reason
    );
    let has_reason = matches!(
        r.status,
        RunStatus::Failed { .. } | RunStatus::EngagedCutShort { .. }
    );
    assert_eq!(
        has_reason,
        r.reason.is_some(),
        "{:?} {:?}",
        r.status,
        r.reason
    );
    let engaged = matches!(
        r.status,
        RunStatus::Engaged | RunStatus::EngagedCutShort { .. }
    );
    assert_eq!(engaged, r.engaged, "{:?}", r.status);
}

#[test]
fn the_baseline_run_reports_engaged() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    for lay in [Layout::uniform(inst.baseline().clone(), 15), six_e(&inst)] {
        let r = simulate(
            &clutch,
            &lay,
            &EngineParams::default(),
            &Scenario::default(),
            &SolverSettings::default(),
            false,
        )
        .unwrap();
        assert_eq!(r.status, RunStatus::Engaged, "{:?}", r.reason);
        assert_status_agrees(&r);
    }
}

#[test]
fn known_failures_report_their_kind() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let lay = six_e(&inst);
    let (p, sc, ss) = (
        EngineParams::default(),
        Scenario::default(),
        SolverSettings::default(),
    );
    let cases = [
        (
            "a step budget far below a run's steps",
            p,
            sc,
            SolverSettings {
                max_steps: 10,
                ..ss
            },
            FailureKind::StepBudgetExhausted,
        ),
        (
            "a minimum step the first contact cannot step across",
            p,
            sc,
            SolverSettings {
                min_step_s: 0.5 * ss.max_step_s,
                ..ss
            },
            FailureKind::StepSizeUnderflow,
        ),
        (
            "a run time too short to reach the release speed",
            p,
            Scenario {
                max_time_s: 1e-3,
                ..sc
            },
            ss,
            FailureKind::NeverReleased,
        ),
        (
            "a load torque far above what the sprags carry at their limit",
            EngineParams {
                load_torque_n_m: 20.0 * p.load_torque_n_m,
                ..p
            },
            sc,
            ss,
            FailureKind::TorqueSaturated,
        ),
    ];
    for (what, p, sc, ss, kind) in cases {
        let r = simulate(&clutch, &lay, &p, &sc, &ss, false).unwrap();
        assert_eq!(
            r.status,
            RunStatus::Failed { kind },
            "{what}: {:?}",
            r.reason
        );
        assert_status_agrees(&r);
        // The integrator's failures, and only they, carry its message.
        let integrator = r
            .reason
            .as_deref()
            .is_some_and(|m| m.starts_with("integrator:"));
        assert_eq!(kind.is_numerical(), integrator, "{what}: {:?}", r.reason);
    }
}

#[test]
fn bad_inputs_are_errors_listing_every_problem() {
    let (inst, comp) = setup();
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let p = EngineParams {
        inner_inertia_kg_m2: -1.0,
        contact_damping_s_per_m: f64::NAN,
        baseline_critical_speed_rad_s: 0.0,
        ..EngineParams::default()
    };
    let sc = Scenario {
        release_ratio: 1.5,
        initial_outer_speed_rad_s: 3000.0,
        initial_outer_angle_rad: f64::INFINITY,
        start_angles: 0,
        ..Scenario::default()
    };
    let ss = SolverSettings {
        rtol: 0.0,
        ..SolverSettings::default()
    };
    let lay = Layout {
        types: vec![inst.baseline().clone()],
        slots: vec![0, 3],
    };
    match simulate(&clutch, &lay, &p, &sc, &ss, false) {
        Err(EngineError::Invalid(list)) => {
            let all = list.join("\n");
            for key in [
                "params.inner_inertia_kg_m2",
                "params.contact_damping_s_per_m",
                "params.baseline_critical_speed_rad_s",
                "scenario.release_ratio",
                "scenario.initial_outer_speed_rad_s",
                "scenario.initial_outer_angle_rad",
                "scenario.start_angles",
                "solver.rtol",
                "layout.slots[1]",
            ] {
                assert!(all.contains(key), "{key} missing in\n{all}");
            }
        }
        other => panic!("{other:?}"),
    }
}

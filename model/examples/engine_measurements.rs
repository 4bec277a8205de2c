//! Measurements behind the engine's modelling decisions (quasi-static sprags, explicit
//! integrator). `cargo run --release -p model --example engine_measurements`.

use model::engine::*;
use model::params::ModelParams;
use model::statics::InstalledClutch;

fn main() {
    let mp = ModelParams::default();
    let inst = InstalledClutch::from_study(&mp).unwrap();
    let comp = ChainCompliance::new(&inst);
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let b = inst.baseline().clone();
    let p = EngineParams::default();
    // Sprag body.
    let c = &mp.clutch;
    let rho = mp.materials.sprags.density_kg_m3;
    let m = rho * c.sprag_length_m * c.sprag_width_m * c.sprag_mean_thickness_m;
    let i_tilt = m * (c.sprag_length_m.powi(2) + c.sprag_mean_thickness_m.powi(2)) / 12.0;
    println!("sprag mass {m:.3e} kg, tilt inertia {i_tilt:.3e} kg m^2");
    // Contact (radial) mode of one sprag between its two contacts: ω² ≈ 4 k_loc / m.
    for n in [10.0, 100.0, 1000.0, 5900.0, 20000.0] {
        let d = comp.local_approach_m(n);
        let k = comp.local_stiffness_n_m(d);
        let f = (4.0 * k / m).sqrt() / (2.0 * std::f64::consts::PI);
        println!(
            "  N = {n:7.0} N: local approach {:.2} um, k_loc {k:.3e} N/m, sprag contact mode {:.0} kHz",
            d * 1e6,
            f / 1e3
        );
    }
    // Ring torsional mode from the static torque–twist curve (statics' loaded state).
    let ired = p.inner_inertia_kg_m2 * p.outer_inertia_kg_m2
        / (p.inner_inertia_kg_m2 + p.outer_inertia_kg_m2);
    let mut w_max: f64 = 0.0;
    for t in [2.0, 10.0, 25.0, 40.0, 44.0] {
        let dt = 0.01 * t;
        let a = inst
            .loaded_state(&b, t - dt, 1900.0)
            .unwrap()
            .unwrap()
            .attitude_rad;
        let bb = inst
            .loaded_state(&b, t + dt, 1900.0)
            .unwrap()
            .unwrap()
            .attitude_rad;
        let th = 0.5 * (a + bb);
        let dpsi = b.race_rotation_per_attitude(th) * (bb - a);
        let kt = 2.0 * dt / dpsi;
        let w = (kt / ired).sqrt();
        w_max = w_max.max(w);
        println!(
            "  T = {t:4.1} N m: torsional stiffness {kt:7.1} N m/rad, ring mode {:6.1} Hz",
            w / (2.0 * std::f64::consts::PI)
        );
    }
    // Baseline and 6E runs: neglected sprag inertia terms and step sizes vs the fastest mode.
    let th_inst = b.attitude_in_gap(inst.installed_gap_m()).unwrap();
    let k_roll = b.race_rotation_per_attitude(th_inst);
    let e = inst.sprag("E", 0.025e-3).unwrap();
    for (name, lay) in [
        ("baseline", Layout::uniform(b.clone(), 15)),
        (
            "6E",
            Layout::two_type(b.clone(), e, 15, &[1, 3, 6, 8, 11, 13]),
        ),
    ] {
        let r = simulate(
            &clutch,
            &lay,
            &p,
            &Scenario::default(),
            &SolverSettings::default(),
            true,
        )
        .unwrap();
        let tr = r.trace.unwrap();
        let ts = r.metrics.sync_time_s.unwrap();
        let pts: Vec<_> = tr.points.iter().filter(|q| q.t_s >= ts).collect();
        let (mut acc_max, mut hdd_max, mut n_max): (f64, f64, f64) = (0.0, 0.0, 0.0);
        let mut hs = Vec::new();
        for w in pts.windows(3) {
            let (a, bq, cq) = (w[0], w[1], w[2]);
            let (h1, h2) = (bq.t_s - a.t_s, cq.t_s - bq.t_s);
            if h1 < 1e-9 || h2 < 1e-9 {
                continue;
            }
            hs.push(h2);
            // A wedged sprag's attitude follows the relative rotation: θ = θ_t + ψ/K.
            let ad1 = (bq.relative_rotation_rad - a.relative_rotation_rad) / (k_roll * h1);
            let ad2 = (cq.relative_rotation_rad - bq.relative_rotation_rad) / (k_roll * h2);
            let add = 2.0 * (ad2 - ad1) / (h1 + h2);
            acc_max = acc_max.max(add.abs());
            let hgt = |q: &TracePoint| b.height(th_inst + q.relative_rotation_rad / k_roll);
            let hd1 = (hgt(bq) - hgt(a)) / h1;
            let hd2 = (hgt(cq) - hgt(bq)) / h2;
            hdd_max = hdd_max.max((2.0 * (hd2 - hd1) / (h1 + h2)).abs());
            n_max = n_max.max(bq.normal_force_n.iter().cloned().fold(0.0, f64::max));
        }
        hs.sort_by(|x, y| x.partial_cmp(y).unwrap());
        let med = hs[hs.len() / 2];
        let tilt_moment = i_tilt * acc_max;
        let contact_moment = n_max * b.centre_distance_m; // order of the contact moments (N · e)
        println!(
            "{name}: max |alpha''| {acc_max:.3e} rad/s^2 -> tilt inertia moment {tilt_moment:.2e} N m vs contact moment scale N_max e = {contact_moment:.2e} N m (ratio {:.1e}); sprag radial inertia m|H''| max {:.2e} N vs N_max {n_max:.0} N",
            tilt_moment / contact_moment,
            m * hdd_max
        );
        println!(
            "  steps after sync: {} (median {:.2e} s, min {:.2e} s); h_med * w_ring,max = {:.3} (DP5 real-axis stability limit ~3.3); stats {:?}",
            hs.len(),
            med,
            hs[0],
            med * w_max,
            r.solver
        );
        println!("  energy {:?}", r.energy);
    }
}

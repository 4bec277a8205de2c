//! Validation table: the calibrated baseline against the study's 20 two-type designs and
//! four B+D mixes (engine defaults, real compliance chain with coupled ring bending).
//! `cargo run --release -p model --example engine_validation [-- --tight] [--sprags]
//! [--episodes] [--only NAME]
//! [--set key=value,...] [--max-steps N]` (the last overrides engine parameters by key, for exploration
//! only).

use model::engine::*;
use model::params::ModelParams;
use model::statics::InstalledClutch;

/// Long-sprag slots per sector (slots 1–4 of a 5-slot sector) for 1–4 long sprags per sector.
fn sector_slots(per_sector: usize) -> &'static [usize] {
    match per_sector {
        1 => &[2],
        2 => &[1, 3],
        3 => &[1, 2, 3],
        _ => &[1, 2, 3, 4],
    }
}

fn expand(per_sector: &[usize]) -> Vec<usize> {
    (0..3)
        .flat_map(|s| per_sector.iter().map(move |k| 5 * s + k))
        .collect()
}

fn main() {
    let tight = std::env::args().any(|a| a == "--tight");
    let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
    let comp = ChainCompliance::new(&inst);
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let mut params = EngineParams::default();
    let args: Vec<String> = std::env::args().collect();
    apply_params_override(&args, &mut params);
    if args.iter().any(|a| a == "--liftoff") {
        liftoff_demo(&clutch, &inst, &params);
        return;
    }
    let only = args
        .iter()
        .position(|a| a == "--only")
        .map(|i| args[i + 1].clone());
    let scenario = Scenario::default();
    let mut settings = if tight {
        SolverSettings::default().tightened(0.1)
    } else {
        SolverSettings::default()
    };
    if let Some(i) = args.iter().position(|a| a == "--max-steps") {
        settings.max_steps = args[i + 1].parse().expect("a step count");
    }
    let designs = study_designs(&inst);
    print_header(&comp);
    let mut base_m: Option<Metrics> = None;
    for (name, lay) in &designs {
        if let Some(o) = &only
            && name != o
            && name != "baseline"
        {
            continue;
        }
        let t0 = std::time::Instant::now();
        let r = simulate(&clutch, lay, &params, &scenario, &settings, false).unwrap();
        let el = t0.elapsed().as_secs_f64() * 1e3;
        let m = r.metrics.clone();
        let bm = base_m.get_or_insert(m.clone()).clone();
        print_row(name, &r, &m, &bm, el);
        if std::env::args().any(|a| a == "--episodes") {
            print_episodes(&r, &m);
        }
        if std::env::args().any(|a| a == "--sprags") {
            print_sprag_types(&r);
        }
    }
}

/// `--set key=value,key=value` overrides engine parameters by their key (exploration only).
fn apply_params_override(args: &[String], params: &mut EngineParams) {
    if let Some(i) = args.iter().position(|a| a == "--set") {
        let mut v = serde_json::to_value(*params).unwrap();
        for kv in args[i + 1].split(',') {
            let (k, x) = kv.split_once('=').expect("key=value");
            v[k] = serde_json::json!(x.parse::<f64>().expect("a number"));
        }
        *params = serde_json::from_value(v).expect("known keys");
    }
}

/// `--liftoff`: the lift-off test of the uniform baseline clutch, its episodes and releases.
fn liftoff_demo(clutch: &ClutchModel<'_>, inst: &InstalledClutch, params: &EngineParams) {
    let lay = Layout::uniform(inst.baseline().clone(), 15);
    let t0 = std::time::Instant::now();
    let r = liftoff_test(
        clutch,
        &lay,
        params,
        &LiftoffTest::default(),
        &SolverSettings::default(),
    );
    println!("{:.1} ms", t0.elapsed().as_secs_f64() * 1e3);
    match r {
        Ok(r) => {
            println!("{} episodes", r.episodes.len());
            for e in r.episodes.iter().take(40) {
                println!(
                    "{:?} {:.6} {:?} {:.3}",
                    e.kind, e.time_s, e.slot, e.omega_outer_rad_s
                );
            }
            for s in &r.releases {
                println!("{s:?}");
            }
        }
        Err(e) => println!("{e}"),
    }
}

/// The baseline, the 20 two-type designs and the four B+D mixes of the study.
fn study_designs(inst: &InstalledClutch) -> Vec<(String, Layout)> {
    let base = inst.baseline().clone();
    let types = model::params::STUDY_LONG_TYPES;
    let mut designs: Vec<(String, Layout)> =
        vec![("baseline".into(), Layout::uniform(base.clone(), 15))];
    for (name, d) in &types {
        let long = inst.sprag(name, *d).unwrap();
        for per in 1..=4 {
            let slots = expand(sector_slots(per));
            designs.push((
                format!("{}{}", 3 * per, name),
                Layout::two_type(base.clone(), long.clone(), 15, &slots),
            ));
        }
    }
    let b = inst.sprag("B", 0.010e-3).unwrap();
    let d = inst.sprag("D", 0.020e-3).unwrap();
    for (name, bs, ds) in [
        ("G", vec![1], vec![2]),
        ("H", vec![1, 2], vec![3]),
        ("I", vec![1], vec![2, 3]),
        ("J", vec![1, 3], vec![2, 4]),
    ] {
        let mut slots = vec![0; 15];
        for s in expand(&bs) {
            slots[s] = 1;
        }
        for s in expand(&ds) {
            slots[s] = 2;
        }
        designs.push((
            format!("{name} (B+D)"),
            Layout {
                types: vec![base.clone(), b.clone(), d.clone()],
                slots,
            },
        ));
    }
    designs
}

/// The unit line and the column header of the table.
fn print_header(comp: &ChainCompliance) {
    println!(
        "unit reading: rad; engine {ENGINE_VERSION}; compliance: {}",
        comp.describe()
    );
    println!(
        "{:<10} {:>8} {:>8} {:>9} {:>8} {:>7} {:>7} {:>7} {:>7} {:>5} {:>8} {:>8} {:>6} {:>6} {:>7} {:>6}",
        "design",
        "t_r ms",
        "t_e ms",
        "peak",
        "dw_max",
        "d t_r",
        "d t_e",
        "d peak",
        "d dw",
        "sat",
        "T_pk",
        "N_pk",
        "steps",
        "rhs",
        "ms",
        "stage1"
    );
}

/// One table row: the design's metrics and their change against the baseline `bm`.
fn print_row(name: &str, r: &RunResult, m: &Metrics, bm: &Metrics, el: f64) {
    let rel = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => format!("{:+.1}%", 100.0 * (a / b - 1.0)),
        _ => "n/a".into(),
    };
    let ms = |x: Option<f64>| x.map(|v| format!("{:.2}", v * 1e3)).unwrap_or("--".into());
    let npk = r
        .sprags
        .iter()
        .map(|s| s.peak_normal_force_n)
        .fold(0.0, f64::max);
    println!(
        "{:<10} {:>8} {:>8} {:>9.1} {:>8.2} {:>7} {:>7} {:>7} {:>7} {:>5} {:>8.2} {:>8.0} {:>6} {:>6} {:>7.2} {:>6}{}",
        name,
        ms(m.response_time_s),
        ms(m.engagement_time_s),
        m.peak_outer_accel_rad_s2,
        m.max_speed_difference_rad_s,
        rel(m.response_time_s, bm.response_time_s),
        rel(m.engagement_time_s, bm.engagement_time_s),
        rel(
            Some(m.peak_outer_accel_rad_s2),
            Some(bm.peak_outer_accel_rad_s2)
        ),
        rel(
            Some(m.max_speed_difference_rad_s),
            Some(bm.max_speed_difference_rad_s)
        ),
        m.saturation_episodes,
        m.peak_clutch_torque_n_m,
        npk,
        r.solver.steps,
        r.solver.rhs_evaluations,
        el,
        m.first_stage_limit_margin
            .map(|v| format!("{v:.3}"))
            .unwrap_or("--".into()),
        r.reason
            .as_ref()
            .map(|x| format!("  FAILED: {x}"))
            .unwrap_or_default()
    );
}

/// `--episodes`: the run's rebond and energy summary and its episode list.
fn print_episodes(r: &RunResult, m: &Metrics) {
    println!(
        "    rebond speed {:?}, lifted at sync {}, first-stage margin {:?}, energy residual {:.2e} (dissipated {:.3} J)",
        m.rebond_speed_rad_s,
        m.lifted_at_sync,
        m.first_stage_limit_margin,
        r.energy.residual_j,
        r.energy.damping_dissipation_j + r.energy.slip_dissipation_j
    );
    for e in &r.episodes {
        println!(
            "    {:>9.3} ms {:<10} slot {:>4} w_i {:8.2} w_o {:8.2}",
            e.time_s * 1e3,
            format!("{:?}", e.kind),
            e.slot.map(|s| s.to_string()).unwrap_or("-".into()),
            e.omega_inner_rad_s,
            e.omega_outer_rad_s
        );
    }
}

/// `--sprags`: one line per sprag type of the run.
fn print_sprag_types(r: &RunResult) {
    let mut seen = std::collections::BTreeSet::new();
    for s in &r.sprags {
        if seen.insert(s.type_name.clone()) {
            println!(
                "    {:<9} w_c {:7.1} rad/s first load {:>7} ms  N_pk {:8.0}  p0 {:6.0} MPa  margin {:.3}  limit {} ({:.2} ms) rub {:.1} ms",
                s.type_name,
                s.critical_speed_rad_s,
                s.first_load_time_s
                    .map(|t| format!("{:.3}", t * 1e3))
                    .unwrap_or("--".into()),
                s.peak_normal_force_n,
                s.peak_pressure_pa / 1e6,
                s.min_limit_margin,
                s.limit_episodes,
                s.limit_time_s * 1e3,
                s.rubbing_time_s * 1e3
            );
        }
    }
}

//! Fits the engine's unknowns to the study's baseline engagement and per-type long-sprag
//! averages and prints the fit (exploration; `optimize calibrate` is the shipped path):
//! `cargo run --release -p model --example engine_calibration [-- --iters N] [--restarts N]
//! [--loto] [--set key=value,...] [--eval]` (`--set` moves the start, `--eval` only evaluates
//! the start).

use model::calibration::{CalibrationSetup, calibrate, evaluate_at};
use model::engine::*;
use model::params::ModelParams;
use model::statics::InstalledClutch;

fn main() {
    let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
    let comp = ChainCompliance::new(&inst);
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let mut setup = CalibrationSetup::study_default(&inst);
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .map(|i| args[i + 1].clone())
    };
    if let Some(v) = arg("--iters") {
        setup.max_iters = v.parse().unwrap();
    }
    if let Some(v) = arg("--restarts") {
        setup.restarts = v.parse().unwrap();
    }
    setup.leave_one_type_out = args.iter().any(|a| a == "--loto").then_some(60);
    if let Some(kv) = arg("--set") {
        let mut v = serde_json::to_value(setup.fixed).unwrap();
        for kv in kv.split(',') {
            let (k, x) = kv.split_once('=').expect("key=value");
            v[k] = serde_json::json!(x.parse::<f64>().expect("a number"));
        }
        setup.fixed = serde_json::from_value(v).expect("known keys");
        for f in setup.free.iter_mut() {
            let v = serde_json::to_value(setup.fixed).unwrap()[f.param.key()]
                .as_f64()
                .unwrap();
            if v > f.lower && v < f.upper {
                f.start = v;
            }
        }
    }
    let t0 = std::time::Instant::now();
    if args.iter().any(|a| a == "--eval") {
        let mut p = setup.fixed;
        for f in &setup.free {
            let mut v = serde_json::to_value(p).unwrap();
            v[f.param.key()] = serde_json::json!(f.start);
            p = serde_json::from_value(v).unwrap();
        }
        let (c, res) = evaluate_at(&clutch, &setup, &p).unwrap();
        println!("objective {c:.6} ({:.1} s)", t0.elapsed().as_secs_f64());
        for x in &res {
            println!(
                "  {:<36} target {:>10.4} model {:>10.4} residual {:+.4}",
                x.name, x.target, x.model, x.residual
            );
        }
        return;
    }
    let r = calibrate(&clutch, &setup).unwrap();
    println!(
        "engine calibration (unit reading {}), {:.1} s, {} iterations, {} runs, objective {:.6}, dof {}, accepted {}",
        r.unit_reading,
        t0.elapsed().as_secs_f64(),
        r.iterations,
        r.evaluations,
        r.objective,
        r.degrees_of_freedom,
        r.accepted
    );
    for x in &r.residuals {
        println!(
            "  {:<36} target {:>10.4} model {:>10.4} residual {:+.4}",
            x.name, x.target, x.model, x.residual
        );
    }
    for f in &r.fitted {
        println!(
            "  fitted {:<32} {:.6e} [{:e}, {:e}] at bound {:?} rel. std {:?}",
            f.name, f.value, f.lower, f.upper, f.at_bound, f.relative_std
        );
    }
    println!("  identifiability {:?}", r.identifiability);
    for l in &r.leave_one_type_out {
        println!("  leave out {}: objective {:.5}", l.type_name, l.objective);
        for x in &l.predicted {
            println!(
                "    {:<34} target {:>8.4} predicted {:>8.4} residual {:+.4}",
                x.name, x.target, x.model, x.residual
            );
        }
    }
    println!("{}", serde_json::to_string(&r.params).unwrap());
}

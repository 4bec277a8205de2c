//! Fits the engine's unknowns to the study's baseline engagement (baseline data only) and
//! prints the fit: `cargo run --release -p model --example engine_calibration`.

use model::calibration::{CalibrationSetup, calibrate};
use model::engine::*;
use model::params::ModelParams;
use model::statics::InstalledClutch;

fn main() {
    let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
    let comp = ChainCompliance::new(&inst);
    let clutch = ClutchModel::from_installed(&inst, &comp);
    let mut setup = CalibrationSetup::study_baseline();
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--iters") {
        setup.max_iters = args[i + 1].parse().unwrap();
    }
    if args.iter().any(|a| a == "--fast") {
        setup.robust_tightening = None;
    }
    let t0 = std::time::Instant::now();
    let r = calibrate(&clutch, 15, &setup).unwrap();
    println!(
        "engine calibration (unit reading {}), {:.1} s, {} iterations, {} runs, objective {:.6}, accepted {}",
        r.unit_reading,
        t0.elapsed().as_secs_f64(),
        r.iterations,
        r.evaluations,
        r.objective,
        r.accepted
    );
    for x in &r.residuals {
        println!(
            "  {:<28} target {:>10.4} model {:>10.4} ({:+.2} %)",
            x.name,
            x.target,
            x.model,
            100.0 * x.relative
        );
    }
    for (k, v) in &r.fitted {
        println!("  fitted {:<32} {v:.6e}", k.key());
    }
    println!("{:?}", r.params);
    let m = &r.baseline_run.metrics;
    println!(
        "  lifted at sync {}, re-bond {:?}, pop-over episodes {}",
        m.lifted_at_sync, m.rebond_speed_rad_s, m.saturation_episodes
    );
    for e in r
        .baseline_run
        .episodes
        .iter()
        .filter(|e| {
            !matches!(e.kind, EpisodeKind::Detach | EpisodeKind::Rebond)
                || e.time_s > m.sync_time_s.unwrap_or(0.0)
        })
        .take(40)
    {
        println!(
            "    {:>9.3} ms {:?} {:?} w_o {:.2} dw {:.2}",
            e.time_s * 1e3,
            e.kind,
            e.slot,
            e.omega_outer_rad_s,
            e.omega_inner_rad_s - e.omega_outer_rad_s
        );
    }
}

//! The engine's other scenarios on the same state machine as the engagement run: the
//! study's lift-off test (outer ring spun up in overrun, each slot's loss of inner-race
//! contact recorded) and an impact from a given relative speed (for the energy-bound and
//! re-contact checks).

use serde::{Deserialize, Serialize};

use super::params::{EngineError, EngineParams, Scenario, SolverSettings};
use super::result::{Episode, EpisodeKind, RunResult};
use super::run::{Start, run};
use super::{ClutchModel, Layout};

/// The lift-off test: the inner ring held at rest, the outer ring (with cage and sprags)
/// spun up along a ramp. Speeds on the run's scale (see [`EngineParams::baseline_critical_speed_rad_s`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LiftoffTest {
    /// Outer speed at the start (rad/s). Default 1500.
    pub start_speed_rad_s: f64,
    /// Ramp rate (rad/s²). Default 200 (the Euler moment is ≈ 0.5 % of the spring's).
    pub ramp_rad_s2: f64,
    /// Outer speed at the end (rad/s). Default 2400.
    pub end_speed_rad_s: f64,
}

impl Default for LiftoffTest {
    fn default() -> Self {
        Self {
            start_speed_rad_s: 1500.0,
            ramp_rad_s2: 200.0,
            end_speed_rad_s: 2400.0,
        }
    }
}

/// Release of one slot in the lift-off test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlotRelease {
    /// Slot index.
    pub slot: usize,
    /// Type name.
    #[serde(rename = "type")]
    pub type_name: String,
    /// Outer speed of the slot's last loss of contact (rad/s): above it the sprag stays
    /// lifted. None if it never lifted within the ramp.
    pub speed_rad_s: Option<f64>,
    /// Outer speed of its first loss of contact (rad/s; gravity-favoured phase).
    pub first_detach_rad_s: Option<f64>,
}

/// One step of a staged (segmented) release: after this speed, `lifted` sprags are off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReleaseStage {
    /// Outer speed (rad/s).
    pub speed_rad_s: f64,
    /// Sprags lifted for good at and above it.
    pub lifted: usize,
}

/// Result of the lift-off test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiftoffResult {
    /// Per slot, in slot order.
    pub releases: Vec<SlotRelease>,
    /// The release in speed order (one row per slot that lifted).
    pub stages: Vec<ReleaseStage>,
    /// Every contact change of the test.
    pub episodes: Vec<Episode>,
}

/// Runs the lift-off test for a layout.
pub fn liftoff_test(
    clutch: &ClutchModel<'_>,
    layout: &Layout,
    params: &EngineParams,
    test: &LiftoffTest,
    settings: &SolverSettings,
) -> Result<LiftoffResult, EngineError> {
    let mut problems = Vec::new();
    if !(test.start_speed_rad_s.is_finite() && test.start_speed_rad_s >= 0.0) {
        problems.push(format!(
            "liftoff.start_speed_rad_s: must be finite and ≥ 0, got {}",
            test.start_speed_rad_s
        ));
    }
    if !(test.ramp_rad_s2.is_finite() && test.ramp_rad_s2 > 0.0) {
        problems.push(format!(
            "liftoff.ramp_rad_s2: must be positive, got {}",
            test.ramp_rad_s2
        ));
    }
    if test.end_speed_rad_s.partial_cmp(&test.start_speed_rad_s)
        != Some(std::cmp::Ordering::Greater)
    {
        problems.push(format!(
            "liftoff.end_speed_rad_s: must exceed the start speed {}, got {}",
            test.start_speed_rad_s, test.end_speed_rad_s
        ));
    }
    if !problems.is_empty() {
        return Err(EngineError::Invalid(problems));
    }
    let duration = (test.end_speed_rad_s - test.start_speed_rad_s) / test.ramp_rad_s2;
    let scenario = Scenario {
        initial_outer_speed_rad_s: test.start_speed_rad_s,
        outer_speed_rad_s: test.end_speed_rad_s,
        outer_ramp_rad_s2: test.ramp_rad_s2,
        initial_inner_speed_rad_s: 0.0,
        max_time_s: 1.5 * duration + 1.0,
        ..Scenario::default()
    };
    let steps = (duration / settings.max_step_s) as u64 * 4 + 10_000;
    let settings = SolverSettings {
        max_steps: settings.max_steps.max(steps),
        ..*settings
    };
    let r = run(
        clutch,
        layout,
        params,
        &scenario,
        &settings,
        false,
        Start::Liftoff,
    )?;
    if let Some(reason) = r.reason {
        return Err(EngineError::Invalid(vec![format!(
            "liftoff: the test run failed: {reason}"
        )]));
    }
    let mut releases: Vec<SlotRelease> = layout
        .slots
        .iter()
        .enumerate()
        .map(|(slot, &t)| SlotRelease {
            slot,
            type_name: layout.types[t].name.clone(),
            speed_rad_s: None,
            first_detach_rad_s: None,
        })
        .collect();
    let mut on = vec![true; layout.slots.len()];
    for e in &r.episodes {
        let Some(slot) = e.slot else { continue };
        match e.kind {
            EpisodeKind::Detach => {
                let rel = &mut releases[slot];
                rel.first_detach_rad_s.get_or_insert(e.omega_outer_rad_s);
                rel.speed_rad_s = Some(e.omega_outer_rad_s);
                on[slot] = false;
            }
            EpisodeKind::Rebond => {
                on[slot] = true;
                releases[slot].speed_rad_s = None;
            }
            _ => {}
        }
    }
    // A slot that ended on the race never released for good.
    for (slot, rel) in releases.iter_mut().enumerate() {
        if on[slot] {
            rel.speed_rad_s = None;
        }
    }
    let mut speeds: Vec<f64> = releases.iter().filter_map(|r| r.speed_rad_s).collect();
    speeds.sort_by(f64::total_cmp);
    let stages = speeds
        .iter()
        .enumerate()
        .map(|(i, &s)| ReleaseStage {
            speed_rad_s: s,
            lifted: i + 1,
        })
        .collect();
    Ok(LiftoffResult {
        releases,
        stages,
        episodes: r.episodes,
    })
}

/// An impact: every sprag of `layout` touching the inner race at zero wind-up at t = 0, the
/// inner ring overtaking by `dw0_rad_s`, both rings near `speed_rad_s`, the outer ring free
/// (under `params`' load torque). Used by the checks of the energy bound and of re-contact;
/// the run ends at lock-up or at `scenario.max_engagement_s`. With `record_trace` the run
/// keeps its time history.
#[allow(clippy::too_many_arguments)]
pub fn impact(
    clutch: &ClutchModel<'_>,
    layout: &Layout,
    params: &EngineParams,
    scenario: &Scenario,
    settings: &SolverSettings,
    dw0_rad_s: f64,
    speed_rad_s: f64,
    record_trace: bool,
) -> Result<RunResult, EngineError> {
    if !(dw0_rad_s.is_finite() && dw0_rad_s > 0.0 && speed_rad_s.is_finite()) {
        return Err(EngineError::Invalid(vec![format!(
            "impact: need a positive, finite relative speed and a finite ring speed, got {dw0_rad_s}, {speed_rad_s}"
        )]));
    }
    run(
        clutch,
        layout,
        params,
        scenario,
        settings,
        record_trace,
        Start::Impact {
            dw0: dw0_rad_s,
            omega: speed_rad_s,
        },
    )
}

//! The driver: builds the system for a scenario, steps the integrator, handles events
//! (mode changes, in `events`), records episodes and collects the metrics.
//!
//! Somewhat over 800 lines on purpose: the run loop, its observers and the run end share the
//! private per-run `Track`, and splitting them further would only scatter one loop.

use super::compliance::SpragCompliance;
use super::dopri::{Dopri5, DopriSettings, StepFailure, StepOutcome};
use super::params::{EngineError, EngineParams, Problems, Scenario, SolverSettings};
use super::result::*;
use super::status::{FailureKind, RunStatus};
use super::system::*;
use super::{ClutchModel, ENGINE_VERSION, Layout};

mod events;
use events::handle_event;

#[derive(Debug, Clone, Default)]
struct SpragTrack {
    peak_n: f64,
    peak_p0: f64,
    peak_n_el: f64,
    peak_p0_el: f64,
    min_margin: f64,
    first_load: Option<f64>,
    limit_eps: u32,
    limit_time: f64,
    limit_since: Option<f64>,
    rub_time: f64,
    rub_since: Option<f64>,
    detach: u32,
    rebond: u32,
}

struct Track {
    release: Option<f64>,
    sync: Option<f64>,
    sync_speed: Option<f64>,
    rebond_speed: Option<f64>,
    lifted_at_sync: u32,
    dw_max: f64,
    dw_max_t: Option<f64>,
    peak_accel: f64,
    peak_torque: f64,
    sat_eps: u32,
    sat_time: f64,
    sat_since: Option<f64>,
    lock_entry: Option<f64>,
    /// When the first sprag took load after the first synchronisation.
    contact_time: Option<f64>,
    /// Δω after the first synchronisation, `(t, Δω)` at every accepted step end, at eight
    /// points inside every step (dense output) and at every event: the lock-up read-out's
    /// input (it reads the run; it never stops or shortens a step).
    samples: Vec<(f64, f64)>,
    /// Since when |Δω| has stayed inside the run's end window (half the lock-up window).
    end_since: Option<f64>,
    /// Samples already looked at by [`run_is_over`].
    end_checked: usize,
    events: EventCounts,
    sprags: Vec<SpragTrack>,
    episodes: Vec<Episode>,
    /// First stage: open until a sprag of the shortest type takes load.
    first_stage_open: bool,
    first_stage_margin: Option<f64>,
    e0_kin: f64,
    e0_el: f64,
    y0: [f64; N_STATE],
    peak_elastic: f64,
}

impl Track {
    fn episode(&mut self, kind: EpisodeKind, t: f64, slot: Option<usize>, y: &[f64]) {
        self.episodes.push(Episode {
            kind,
            time_s: t,
            slot,
            omega_inner_rad_s: y[WI],
            omega_outer_rad_s: w_outer(y),
            cage_angle_rad: Some(y[PHI]),
        });
    }
}

impl Track {
    /// Closes the limit, rubbing and saturation spans still open at the end of the run.
    fn close_open_spans(&mut self, t_end: f64) {
        for s in self.sprags.iter_mut() {
            if let Some(a) = s.limit_since.take() {
                s.limit_time += t_end - a;
            }
            if let Some(a) = s.rub_since.take() {
                s.rub_time += t_end - a;
            }
        }
        if let Some(s) = self.sat_since.take() {
            self.sat_time += t_end - s;
        }
    }

    /// A fresh track of a run with `n` slots.
    fn new(n: usize) -> Self {
        Track {
            release: None,
            sync: None,
            sync_speed: None,
            rebond_speed: None,
            lifted_at_sync: 0,
            dw_max: 0.0,
            dw_max_t: None,
            peak_accel: 0.0,
            peak_torque: 0.0,
            sat_eps: 0,
            sat_time: 0.0,
            sat_since: None,
            lock_entry: None,
            contact_time: None,
            samples: Vec::new(),
            end_since: None,
            end_checked: 0,
            events: EventCounts::default(),
            sprags: vec![
                SpragTrack {
                    min_margin: 1.0,
                    ..SpragTrack::default()
                };
                n
            ],
            episodes: Vec::new(),
            first_stage_open: false,
            first_stage_margin: None,
            e0_kin: 0.0,
            e0_el: 0.0,
            y0: [0.0; N_STATE],
            peak_elastic: 0.0,
        }
    }
}

/// How a run starts (the scenarios share one state machine).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Start {
    /// The study's engagement run: spin-up ramp, overrun, release, engagement.
    Engagement,
    /// Lift-off test: inner ring held at rest, the outer ring spun up along the ramp from
    /// `initial_outer_speed_rad_s` to `outer_speed_rad_s`; ends at the top of the ramp.
    Liftoff,
    /// Impact: every sprag touching at zero wind-up at t = 0 with relative speed `dw0`, the
    /// rings at speed `omega` (outer free): the energy-bound and re-contact checks.
    Impact { dw0: f64, omega: f64 },
}

/// Runs one engagement simulation (see the module docs of [`super`]).
pub fn simulate(
    clutch: &ClutchModel<'_>,
    layout: &Layout,
    params: &EngineParams,
    scenario: &Scenario,
    settings: &SolverSettings,
    record_trace: bool,
) -> Result<RunResult, EngineError> {
    run(
        clutch,
        layout,
        params,
        scenario,
        settings,
        record_trace,
        Start::Engagement,
    )
}

/// The run-scale lift-off data of every slot of `layout`.
pub(crate) fn sprag_data(
    clutch: &ClutchModel<'_>,
    layout: &Layout,
    params: &EngineParams,
) -> Result<Vec<SpragData>, EngineError> {
    let lm = clutch.liftoff;
    let err = |e: crate::liftoff::LiftoffError| EngineError::Invalid(vec![format!("liftoff: {e}")]);
    // One speed scale: the run's energising (spring) moment is the lift-off model's scaled so
    // that the baseline sprag's critical speed at rest is `baseline_critical_speed_rad_s`.
    let scale = lm
        .run_spring_scale(clutch.reference, params.baseline_critical_speed_rad_s)
        .map_err(err)?;
    let n = layout.slots.len();
    let mut out = Vec::with_capacity(n);
    for (slot, &ti) in layout.slots.iter().enumerate() {
        let geom = layout.types[ti].clone();
        let mut lift = lm.sprag(&geom).map_err(err)?;
        lift.spring_moment_n_m *= scale;
        let angle = 2.0 * std::f64::consts::PI * slot as f64 / n as f64;
        out.push(SpragData {
            slot,
            theta_lim: geom.limit_attitude(),
            geom,
            angle,
            angle_sin_cos: angle.sin_cos(),
            lift,
        });
    }
    Ok(out)
}

pub(crate) fn run(
    clutch: &ClutchModel<'_>,
    layout: &Layout,
    params: &EngineParams,
    scenario: &Scenario,
    settings: &SolverSettings,
    record_trace: bool,
    start: Start,
) -> Result<RunResult, EngineError> {
    let mut p = Problems::default();
    params.validate_into(&mut p);
    scenario.validate_into(&mut p);
    settings.validate_into(&mut p);
    layout.validate_into(clutch.reference, &mut p);
    clutch.validate_into(&mut p);
    p.finish()?;
    let sprags = sprag_data(clutch, layout, params)?;
    let compliance: &dyn SpragCompliance = clutch.compliance;
    let load_rtol = (settings.load_tolerance_factor * settings.rtol).max(1e-15);
    let r_i = clutch.reference.clutch.inner_race_radius_m;
    let mut eng = Engine::new(
        sprags,
        compliance,
        clutch.installed_gap_m,
        r_i,
        1.5 * params.contact_damping_s_per_m,
        *params,
        *scenario,
        load_rtol,
    );
    let min_diff = layout
        .slots
        .iter()
        .map(|&t| layout.types[t].difference_m)
        .fold(f64::INFINITY, f64::min);
    let mixed = layout
        .slots
        .iter()
        .any(|&t| layout.types[t].difference_m > min_diff);
    let shortest: Vec<bool> = eng
        .sprags
        .iter()
        .map(|s| s.geom.difference_m <= min_diff)
        .collect();
    let y0 = initial_state(&mut eng, start, scenario);

    let dopri_settings = dopri_settings(settings);
    let mut st = Dopri5::new(&mut eng, 0.0, y0, dopri_settings);
    let mut tr = start_tracking(&mut eng, &st, start, mixed);
    let mut trace = record_trace.then(Trace::default);
    if let Some(tc) = trace.as_mut() {
        let y = st.y.clone();
        push_trace(tc, &mut eng, st.t, &y);
    }
    let failure = integrate(
        &mut st, &mut eng, &mut tr, &mut trace, scenario, start, &shortest,
    );
    let t_end = st.t;
    let y_end = st.y.clone();
    tr.close_open_spans(t_end);
    let saturated_at_end = eng.mode.saturated;
    eng.invalidate();
    eng.evaluate(t_end, &y_end);
    let energy = energy_balance(&tr, &mut eng, &y_end);

    let readout_sensitivity = read_lock_up(&mut tr, scenario, t_end, &y_end);
    let engaged = tr.lock_entry.is_some();
    let end = RunEnd {
        start,
        engaged,
        contact_seen: eng.mode.contact_seen,
        saturated: saturated_at_end,
        t_end,
        dw_end: y_end[DW],
    };
    let (status, reason) = end.status(failure, &tr, scenario);
    let mut metrics = run_metrics(&tr, mixed, engaged, t_end);
    metrics.engagement_time_readout = readout_sensitivity;
    let sprags = sprag_results(&eng, &tr);
    let solver = solver_stats(&st, &eng, &tr);
    Ok(RunResult {
        unit_reading: "rad".to_string(),
        engine_version: ENGINE_VERSION.to_string(),
        engaged,
        failed: status.is_failed(),
        reason,
        status,
        metrics,
        sprags,
        solver,
        energy,
        episodes: tr.episodes,
        trace,
    })
}

/// The stepping loop of [`run`]: steps to the run's end (or its failure), observing the
/// engaged phase, handling events and recording the trace; the step failure, if any.
fn integrate(
    st: &mut Dopri5,
    eng: &mut Engine<'_>,
    tr: &mut Track,
    trace: &mut Option<Trace>,
    scenario: &Scenario,
    start: Start,
    shortest: &[bool],
) -> Option<StepFailure> {
    let mut ybuf = vec![0.0; N_STATE];
    loop {
        // The only stop time asked for: the read-out never shortens a step.
        let t_stop = hard_end(tr, scenario);
        let was_engaged = eng.mode.phase == Phase::Engaged;
        let outcome = st.step(eng, t_stop);
        if let StepOutcome::Failed(m) = outcome {
            return Some(m);
        }
        if was_engaged {
            observe_step(tr, eng, st, &mut ybuf);
            sample_step(tr, st, &mut ybuf);
        }
        let (t, y) = (st.t, st.y.clone());
        match outcome {
            StepOutcome::Step => {
                if let Some(tc) = trace.as_mut() {
                    push_trace(tc, eng, t, &y);
                }
                if run_is_over(tr, eng, t, scenario) {
                    break;
                }
            }
            StepOutcome::Event(i) => {
                handle_event(i, t, st, eng, tr, shortest);
                eng.invalidate();
                st.restart(eng);
                let y = st.y.clone();
                if eng.mode.phase == Phase::Engaged {
                    observe_point(tr, eng, t, &y);
                    tr.samples.push((t, y[DW]));
                }
                if let Some(tc) = trace.as_mut() {
                    push_trace(tc, eng, t, &y);
                }
                if start == Start::Liftoff && eng.mode.phase != Phase::Ramp {
                    break;
                }
            }
            StepOutcome::Stop => {
                if let Some(tc) = trace.as_mut() {
                    push_trace(tc, eng, t, &y);
                }
                if run_is_over(tr, eng, t, scenario) || t >= hard_end(tr, scenario) {
                    break;
                }
            }
            StepOutcome::Failed(_) => unreachable!(),
        }
    }
    None
}

/// The tracking state at t = 0: the sprags that start rubbing and, for a run that starts at
/// impact, synchronisation and first load at once; the energy origin set.
fn start_tracking(eng: &mut Engine<'_>, st: &Dopri5, start: Start, mixed: bool) -> Track {
    let n = eng.sprags.len();
    let mut tr = Track::new(n);
    for k in 0..n {
        if eng.mode.sprags[k].contact == Contact::Rubbing {
            tr.sprags[k].rub_since = Some(0.0);
        }
    }
    if let Start::Impact { .. } = start {
        tr.sync = Some(0.0);
        tr.sync_speed = Some(w_outer(&st.y));
        tr.dw_max = st.y[DW].max(0.0);
        tr.dw_max_t = Some(0.0);
        eng.mode.contact_seen = true;
        for s in tr.sprags.iter_mut() {
            s.first_load = Some(0.0);
            s.rub_since = None;
        }
        tr.first_stage_open = mixed;
    }
    set_energy_origin(&mut tr, eng, st.t, &st.y);
    tr
}

/// The lock-up read-out of a finished run: the entry into the lock-up window (recorded as a
/// lock-up episode in time order), the window's entries and leaves, and the read-out's
/// sensitivity to the window and hold, returned for the metrics.
fn read_lock_up(
    tr: &mut Track,
    scenario: &Scenario,
    t_end: f64,
    y_end: &[f64],
) -> EngagementReadout {
    let (lock_entry, entries, leaves, readout_sensitivity) = {
        let readout = Readout::of(tr, scenario, t_end);
        (
            readout.entry_in(lockup_window(scenario, tr.dw_max), scenario.lockup_hold_s),
            readout.entries,
            readout.leaves,
            readout.sensitivity(scenario, tr.sync),
        )
    };
    tr.lock_entry = lock_entry;
    tr.events.lock_window_enter = entries;
    tr.events.lock_window_leave = leaves;
    if let Some(t_lock) = tr.lock_entry {
        tr.events.lock_up += 1;
        let at = tr.episodes.partition_point(|e| e.time_s <= t_lock);
        let (wi, wo) = trace_speeds_at(tr, t_lock, y_end);
        tr.episodes.insert(
            at,
            Episode {
                kind: EpisodeKind::LockUp,
                time_s: t_lock,
                slot: None,
                omega_inner_rad_s: wi,
                omega_outer_rad_s: wo,
                cage_angle_rad: None,
            },
        );
    }
    readout_sensitivity
}

/// The state at t = 0 for `start`, with the engine's phase and every sprag's initial contact
/// set.
fn initial_state(eng: &mut Engine<'_>, start: Start, scenario: &Scenario) -> Vec<f64> {
    let n = eng.sprags.len();
    let mut y0 = vec![0.0; N_STATE];
    y0[PHI] = scenario.initial_outer_angle_rad;
    match start {
        Start::Engagement => {
            y0[WI] = scenario.initial_inner_speed_rad_s;
            y0[DW] = scenario.initial_inner_speed_rad_s - scenario.initial_outer_speed_rad_s;
            eng.mode.phase = if scenario.initial_outer_speed_rad_s < scenario.outer_speed_rad_s {
                Phase::Ramp
            } else {
                Phase::Driven
            };
        }
        Start::Liftoff => {
            y0[WI] = 0.0;
            y0[DW] = -scenario.initial_outer_speed_rad_s;
            eng.mode.phase = Phase::Ramp;
            eng.mode.inner_held = true;
        }
        Start::Impact { dw0, omega } => {
            y0[WI] = omega + dw0;
            y0[DW] = dw0;
            eng.mode.phase = Phase::Engaged;
        }
    }
    // Initial contact states from the moment balance (installed: on the inner race unless
    // the balance lifts the sprag already).
    // The cage moves each type's unloaded sprags as a set: start them all rubbing, then let
    // the set's mean balance decide.
    for k in 0..n {
        eng.mode.sprags[k].contact = Contact::Rubbing;
    }
    eng.invalidate();
    eng.evaluate(0.0, &y0);
    for k in 0..n {
        let on = matches!(start, Start::Impact { .. }) || eng.kin[k].moment >= 0.0;
        eng.mode.sprags[k].contact = if on {
            Contact::Rubbing
        } else {
            Contact::Lifted
        };
        if on && matches!(start, Start::Impact { .. }) {
            eng.start_wedge(k, 0.0, y0[WI], w_outer(&y0));
        }
    }
    eng.invalidate();
    y0
}

/// The ring-level metrics of a run that ended at `t_end` (`mixed`: a layout of several
/// types).
fn run_metrics(tr: &Track, mixed: bool, engaged: bool, t_end: f64) -> Metrics {
    let sync = tr.sync;
    Metrics {
        release_time_s: tr.release,
        sync_time_s: sync,
        sync_speed_rad_s: tr.sync_speed,
        rebond_speed_rad_s: tr.rebond_speed,
        lifted_at_sync: tr.lifted_at_sync,
        first_stage_limit_margin: if mixed {
            tr.first_stage_margin.or(Some(1.0))
        } else {
            None
        },
        response_time_s: match (sync, tr.dw_max_t) {
            (Some(s), Some(t)) => Some(t - s),
            _ => None,
        },
        engagement_time_s: match (sync, tr.lock_entry) {
            (Some(s), Some(t)) if engaged => Some(t - s),
            _ => None,
        },
        engagement_time_readout: EngagementReadout::default(),
        peak_outer_accel_rad_s2: tr.peak_accel,
        max_speed_difference_rad_s: tr.dw_max,
        peak_clutch_torque_n_m: tr.peak_torque,
        saturation_episodes: tr.sat_eps,
        saturation_time_s: tr.sat_time,
        end_time_s: t_end,
    }
}

/// The per-slot results.
fn sprag_results(eng: &Engine<'_>, tr: &Track) -> Vec<SpragResult> {
    let n = eng.sprags.len();
    let mut sprags = Vec::with_capacity(n);
    for (k, s) in eng.sprags.iter().enumerate() {
        let tt = &tr.sprags[k];
        sprags.push(SpragResult {
            slot: s.slot,
            type_name: s.geom.name.clone(),
            difference_m: s.geom.difference_m,
            critical_speed_rad_s: s.lift.critical_speed_rad_s(0.0, 0.0),
            rubbing_time_s: tt.rub_time,
            detach_count: tt.detach,
            rebond_count: tt.rebond,
            peak_normal_force_n: tt.peak_n,
            peak_pressure_pa: tt.peak_p0,
            peak_elastic_force_n: tt.peak_n_el,
            peak_elastic_pressure_pa: tt.peak_p0_el,
            min_limit_margin: tt.min_margin,
            first_load_time_s: tt.first_load,
            limit_episodes: tt.limit_eps,
            limit_time_s: tt.limit_time,
        });
    }
    sprags
}

/// The solver statistics.
fn solver_stats(st: &Dopri5, eng: &Engine<'_>, tr: &Track) -> SolverStats {
    SolverStats {
        steps: st.stats.steps,
        rejected_steps: st.stats.rejected,
        rhs_evaluations: st.stats.rhs,
        model_evaluations: eng.real_evals,
        load_solves: eng.load_solves,
        load_iterations: eng.load_iters,
        events: tr.events,
        min_step_s: if st.stats.min_step.is_finite() {
            st.stats.min_step
        } else {
            0.0
        },
        max_step_s: st.stats.max_step,
    }
}

/// The integrator's settings from the run's solver settings.
fn dopri_settings(settings: &SolverSettings) -> DopriSettings {
    DopriSettings {
        rtol: settings.rtol,
        atol: vec![
            settings.atol_angle_rad,
            settings.atol_speed_rad_s,
            settings.atol_speed_rad_s,
            settings.atol_angle_rad,
        ],
        h_init: settings.initial_step_s,
        h_max: settings.max_step_s,
        h_min: settings.min_step_s,
        max_steps: settings.max_steps,
        event_rtol: settings.event_time_rtol,
    }
}

/// The state of a run at its end that decides its status.
struct RunEnd {
    start: Start,
    engaged: bool,
    /// Some sprag took load after the first synchronisation.
    contact_seen: bool,
    /// Every loaded sprag at its limit at the end.
    saturated: bool,
    t_end: f64,
    /// Δω at the end (rad/s).
    dw_end: f64,
}

impl RunEnd {
    /// The run's status and its human reason. The lift-off test has no lock-up goal: only an
    /// integrator failure fails it. An engaged run is never failed, but keeps the integrator's
    /// message if the settle time after lock-up was cut short. Otherwise the first thing the
    /// run never reached names the failure.
    fn status(
        &self,
        failure: Option<StepFailure>,
        tr: &Track,
        scenario: &Scenario,
    ) -> (RunStatus, Option<String>) {
        if self.start == Start::Liftoff {
            return match failure {
                Some(f) => (RunStatus::Failed { kind: f.kind }, Some(f.message)),
                None => (RunStatus::Completed, None),
            };
        }
        if self.engaged {
            return match failure {
                Some(f) => (RunStatus::EngagedCutShort { kind: f.kind }, Some(f.message)),
                None => (RunStatus::Engaged, None),
            };
        }
        let (kind, message) = match failure {
            Some(f) => (f.kind, f.message),
            None => self.physical_failure(tr, scenario),
        };
        (RunStatus::Failed { kind }, Some(message))
    }

    /// Why a run that the integrator finished did not lock up.
    fn physical_failure(&self, tr: &Track, scenario: &Scenario) -> (FailureKind, String) {
        let since_sync = self.t_end - tr.sync.unwrap_or(0.0);
        if tr.release.is_none() {
            (
                FailureKind::NeverReleased,
                format!(
                    "the inner ring never reached the release speed within {} s",
                    scenario.max_time_s
                ),
            )
        } else if tr.sync.is_none() {
            (
                FailureKind::NeverSynchronised,
                format!(
                    "the ring speeds never synchronised within {} s",
                    scenario.max_time_s
                ),
            )
        } else if !self.contact_seen {
            (
                FailureKind::NoSpragLoaded,
                format!(
                    "no sprag took load within {since_sync:.4} s after synchronisation (every sprag stayed lifted)"
                ),
            )
        } else if self.saturated {
            (
                FailureKind::TorqueSaturated,
                "torque saturated: every loaded sprag slipped at its limit attitude and never locked"
                    .to_string(),
            )
        } else {
            (
                FailureKind::NoLockUp,
                format!(
                    "did not lock up within {since_sync:.4} s after synchronisation (|Δω| = {:.3} rad/s at the end{})",
                    self.dw_end.abs(),
                    if tr.sat_eps > 0 {
                        format!(", after {} pop-over episode(s)", tr.sat_eps)
                    } else {
                        String::new()
                    }
                ),
            )
        }
    }
}

/// The hard end of the run: `max_time_s`, or `max_engagement_s` after the first
/// synchronisation.
fn hard_end(tr: &Track, sc: &Scenario) -> f64 {
    let mut ts = sc.max_time_s;
    if let Some(s) = tr.sync {
        ts = ts.min(s + sc.max_engagement_s);
    }
    ts
}

/// After an accepted step ending at `t`: whether the run is over. It ends when, after a sprag
/// took load, |Δω| has stayed inside the end window (half the lock-up window, so the read-out
/// at half the tolerance is also available) for `lockup_hold_s + settle_s`. Tracked on the
/// recorded samples; only the length of the run depends on the read-out settings.
fn run_is_over(tr: &mut Track, eng: &Engine<'_>, t: f64, sc: &Scenario) -> bool {
    if eng.mode.phase != Phase::Engaged || !eng.mode.contact_seen {
        return false;
    }
    let t_c = tr.contact_time.unwrap_or(t);
    let window = END_WINDOW_SHARE * lockup_window(sc, tr.dw_max);
    for &(ts, dw) in &tr.samples[tr.end_checked..] {
        if ts < t_c {
            continue;
        }
        if dw.abs() >= window {
            tr.end_since = None;
        } else if tr.end_since.is_none() {
            tr.end_since = Some(ts);
        }
    }
    tr.end_checked = tr.samples.len();
    tr.end_since
        .is_some_and(|s| t >= s + sc.lockup_hold_s + sc.settle_s)
}

/// Share of the lock-up window the run's end waits for (see [`run_is_over`]).
const END_WINDOW_SHARE: f64 = 0.5;

/// The lock-up window (rad/s): `max(tolerance, relative · Δω_max)`.
fn lockup_window(sc: &Scenario, dw_max: f64) -> f64 {
    sc.lockup_tolerance_rad_s
        .max(sc.lockup_relative_tolerance * dw_max)
}

fn kinetic(eng: &Engine<'_>, y: &[f64]) -> f64 {
    eng.kinetic_energy(y)
}

fn set_energy_origin(tr: &mut Track, eng: &mut Engine<'_>, t: f64, y: &[f64]) {
    eng.evaluate(t, y);
    tr.e0_kin = kinetic(eng, y);
    tr.e0_el = eng.elastic_energy();
    tr.y0.copy_from_slice(&y[..N_STATE]);
    tr.peak_elastic = tr.e0_el;
}

fn energy_balance(tr: &Track, eng: &mut Engine<'_>, y: &[f64]) -> EnergyBalance {
    let d = |i: usize| y[i] - tr.y0[i];
    let kinetic_change_j = kinetic(eng, y) - tr.e0_kin;
    let elastic_change_j = eng.elastic_energy() - tr.e0_el;
    let motor = d(W_MOTOR);
    let load = d(W_LOAD);
    let drive = d(W_DRIVE);
    let damp = d(E_DAMP);
    let slip = d(E_SLIP);
    let cf = d(W_CF);
    let cage = d(E_CAGE);
    let residual =
        kinetic_change_j + elastic_change_j - (motor - load + drive - damp - slip - cage + cf);
    let scale =
        damp.abs() + slip.abs() + cage.abs() + elastic_change_j.abs() + tr.peak_elastic.abs();
    EnergyBalance {
        kinetic_change_j,
        elastic_change_j,
        motor_work_j: motor,
        load_work_j: load,
        drive_work_j: drive,
        damping_dissipation_j: damp,
        slip_dissipation_j: slip,
        cage_dissipation_j: cage,
        centrifugal_exchange_j: cf,
        residual_j: residual,
        relative_residual: if scale > 0.0 {
            residual.abs() / scale
        } else {
            residual.abs()
        },
    }
}

/// Ring-level and per-sprag peaks at one point (current mode).
fn observe_point(tr: &mut Track, eng: &mut Engine<'_>, t: f64, y: &[f64]) {
    let e = eng.evaluate(t, y);
    // The impact accelerates the output: the peak is the largest positive ω̇_o (the free
    // deceleration under the load before any sprag carries is not an impact).
    tr.peak_accel = tr.peak_accel.max(e.dw_o);
    tr.peak_torque = tr.peak_torque.max(e.torque);
    let dw = y[DW];
    if dw > tr.dw_max {
        tr.dw_max = dw;
        tr.dw_max_t = Some(t);
    }
    let u = eng.elastic_energy();
    tr.peak_elastic = tr.peak_elastic.max(u - tr.e0_el);
    let mut stage_margin = f64::INFINITY;
    for k in 0..eng.sprags.len() {
        if !eng.is_loaded(k) {
            continue;
        }
        let kin = eng.kin[k];
        let m = eng.mode.sprags[k];
        let tt = &mut tr.sprags[k];
        if kin.n_total > tt.peak_n {
            tt.peak_n = kin.n_total;
            tt.peak_p0 = eng.compliance.peak_pressure_pa(kin.n_total);
        }
        if kin.n_el > tt.peak_n_el {
            tt.peak_n_el = kin.n_el;
            tt.peak_p0_el = eng.compliance.peak_pressure_pa(kin.n_el);
        }
        let margin = if m.u_lim > 0.0 {
            1.0 - kin.u / m.u_lim
        } else {
            0.0
        };
        tt.min_margin = tt.min_margin.min(margin);
        stage_margin = stage_margin.min(margin);
    }
    if tr.first_stage_open && stage_margin.is_finite() {
        let v = tr.first_stage_margin.unwrap_or(1.0).min(stage_margin);
        tr.first_stage_margin = Some(v);
    }
}

/// Metrics over the last accepted step `[t0, t]` (pre-event mode).
fn observe_step(tr: &mut Track, eng: &mut Engine<'_>, st: &Dopri5, ybuf: &mut [f64]) {
    let h = st.h_last;
    if h <= 0.0 {
        return;
    }
    let th_end = ((st.t - st.t0) / h).clamp(0.0, 1.0);
    // Interior maximum of Δω: root of d(Δω)/dt on the dense output.
    let rate = |th: f64| st.dense_rate(th, DW);
    let (r0, r1) = (st.f_start[DW], rate(th_end));
    if r0 > 0.0 && r1 < 0.0 {
        let th = crate::roots::illinois(
            |c| -> Result<f64, std::convert::Infallible> { Ok(rate(c)) },
            |v| v < 0.0,
            (0.0, r0),
            (th_end, r1),
            1e-13,
            100,
        )
        .unwrap_or_else(|e| match e {})
        .mid();
        st.dense(th, ybuf);
        let dw = ybuf[DW];
        if dw > tr.dw_max {
            tr.dw_max = dw;
            tr.dw_max_t = Some(st.t0 + th * h);
        }
    }
    // Interior extremum of ω̇_o suggested by the dense output: parabola through the start,
    // the middle and the end; evaluate the right-hand side at its vertex.
    let a = st.f_start[WI] - st.f_start[DW];
    let mid = 0.5 * th_end;
    let b = st.dense_rate(mid, WI) - st.dense_rate(mid, DW);
    st.dense(th_end, ybuf);
    let y_end = ybuf.to_vec();
    let c = eng.evaluate(st.t, &y_end).dw_o;
    if b.abs() > a.abs().max(c.abs()) {
        let (x1, x2) = (mid, th_end);
        let denom = x1 * x2 * (x1 - x2);
        let ca = (x2 * (b - a) - x1 * (c - a)) / denom;
        let cb = (x1 * x1 * (c - a) - x2 * x2 * (b - a)) / denom;
        if ca != 0.0 {
            let xv = (-cb / (2.0 * ca)).clamp(0.0, th_end);
            st.dense(xv, ybuf);
            let yv = ybuf.to_vec();
            observe_point(tr, eng, st.t0 + xv * h, &yv);
        }
    }
    observe_point(tr, eng, st.t, &y_end);
}

/// Records Δω at eight points inside the last accepted step and at its end (dense output):
/// the lock-up read-out's samples.
fn sample_step(tr: &mut Track, st: &Dopri5, ybuf: &mut [f64]) {
    let h = st.h_last;
    if h <= 0.0 {
        return;
    }
    let th_end = ((st.t - st.t0) / h).clamp(0.0, 1.0);
    for j in 1..=8 {
        let th = th_end * j as f64 / 8.0;
        st.dense(th, ybuf);
        tr.samples.push((st.t0 + th * h, ybuf[DW]));
    }
}

/// Speeds at time `t` from the recorded samples' neighbourhood: the ring speeds are not
/// sampled, so the run's end speeds shifted by the Δω change stand in (for the lock-up
/// episode's speed columns only).
fn trace_speeds_at(tr: &Track, t: f64, y_end: &[f64]) -> (f64, f64) {
    let dw = Readout::interpolate(&tr.samples, t).unwrap_or(y_end[DW]);
    let w_o = w_outer(y_end);
    (w_o + dw, w_o)
}

/// The lock-up read-out over a finished run's Δω samples.
struct Readout<'a> {
    samples: &'a [(f64, f64)],
    contact: Option<f64>,
    t_end: f64,
    dw_max: f64,
    /// Crossings into and out of the nominal window after the first load.
    entries: u32,
    leaves: u32,
}

impl<'a> Readout<'a> {
    fn of(tr: &'a Track, sc: &Scenario, t_end: f64) -> Self {
        let mut r = Readout {
            samples: &tr.samples,
            contact: tr.contact_time,
            t_end,
            dw_max: tr.dw_max,
            entries: 0,
            leaves: 0,
        };
        let w = lockup_window(sc, tr.dw_max);
        let mut inside: Option<bool> = None;
        for &(t, dw) in r.samples {
            if r.contact.is_none_or(|c| t < c) {
                continue;
            }
            let now = dw.abs() < w;
            match inside {
                Some(was) if was != now => {
                    if now {
                        r.entries += 1;
                    } else {
                        r.leaves += 1;
                    }
                }
                None if now => r.entries += 1,
                _ => {}
            }
            inside = Some(now);
        }
        r
    }

    /// Δω at `t` by linear interpolation between the samples.
    fn interpolate(samples: &[(f64, f64)], t: f64) -> Option<f64> {
        let i = samples.partition_point(|s| s.0 < t);
        if i == 0 || i >= samples.len() {
            return samples.get(i).map(|s| s.1);
        }
        let (a, b) = (samples[i - 1], samples[i]);
        if b.0 <= a.0 {
            return Some(b.1);
        }
        Some(a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0))
    }

    /// Entry into the window `|Δω| < tolerance` (absolute, or relative to Δω_max as the
    /// scenario says) that lasted to the end of the run and at least `hold` (s), after the
    /// first load: the crossing located by linear interpolation between samples.
    fn entry_in(&self, window: f64, hold: f64) -> Option<f64> {
        let c = self.contact?;
        let mut entry = None;
        for w in self.samples.windows(2).rev() {
            let ((t0, d0), (t1, d1)) = (w[0], w[1]);
            if t1 < c {
                break;
            }
            if d1.abs() >= window {
                break;
            }
            if d0.abs() >= window || t0 < c {
                // Crossing inside [t0, t1]: |Δω| falls through the window's edge.
                entry = Some(if t0 < c {
                    c.max(t0)
                } else {
                    let (a0, a1) = (d0.abs() - window, d1.abs() - window);
                    t0 + (t1 - t0) * a0 / (a0 - a1)
                });
                break;
            }
            entry = Some(t0);
        }
        entry.filter(|&e| self.t_end - e >= hold)
    }

    /// The engagement time at half and double the window and at half and double the dwell.
    fn sensitivity(&self, sc: &Scenario, sync: Option<f64>) -> EngagementReadout {
        let w = lockup_window(sc, self.dw_max);
        let h = sc.lockup_hold_s;
        let te = |window: f64, hold: f64| self.entry_in(window, hold).zip(sync).map(|(e, s)| e - s);
        EngagementReadout {
            window_rad_s: w,
            hold_s: h,
            half_window_s: te(0.5 * w, h),
            double_window_s: te(2.0 * w, h),
            half_hold_s: te(w, 0.5 * h),
            double_hold_s: te(w, 2.0 * h),
        }
    }
}

fn sprag_state(eng: &Engine<'_>, k: usize) -> SpragState {
    match eng.mode.sprags[k].contact {
        Contact::Lifted => SpragState::Lifted,
        Contact::Rubbing => SpragState::Rubbing,
        Contact::Wedged => SpragState::Wedged,
        Contact::AtLimit if eng.mode.saturated => SpragState::PoppedOver,
        Contact::AtLimit => SpragState::AtLimit,
    }
}

fn push_trace(tc: &mut Trace, eng: &mut Engine<'_>, t: f64, y: &[f64]) {
    let e = eng.evaluate(t, y);
    let n = eng.sprags.len();
    let mut forces = vec![0.0; n];
    let mut elastic = vec![0.0; n];
    let mut states = vec![SpragState::Lifted; n];
    for k in 0..n {
        forces[k] = eng.kin[k].n_total;
        // As the strength check reads it (`observe_point`): loaded sprags only.
        if eng.is_loaded(k) {
            elastic[k] = eng.kin[k].n_el;
        }
        states[k] = sprag_state(eng, k);
    }
    tc.points.push(TracePoint {
        t_s: t,
        omega_inner_rad_s: y[WI],
        omega_outer_rad_s: w_outer(y),
        outer_accel_rad_s2: e.dw_o,
        relative_rotation_rad: y[PSI],
        clutch_torque_n_m: e.torque,
        normal_force_n: forces,
        elastic_force_n: elastic,
        state: states,
    });
}

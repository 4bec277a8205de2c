//! Single-design runs as typed answers: one engagement run ([`simulate`], what
//! `optimize simulate --json` prints), the lift-off test ([`liftoff`]), one evaluation through
//! the evaluator as an `optimize evaluate` answer ([`EvaluateAnswer`]) and a run's time history
//! as named columns ([`trace_columns`]). The command line prints these; the Python package
//! returns them.
//!
//! The JSON of each answer is its serde form through a `serde_json::Value` (keys sorted), so
//! the printed bytes do not depend on the field order here. Every answer also deserializes
//! from that JSON (a number printed as `null` because it was not finite reads back as NaN), so
//! a client in Rust, the end-to-end tests among them, reads the typed answer, not keys.

use std::collections::BTreeMap;

use model::engine::{
    EnergyBalance, EngagementReadout, Episode, LiftoffResult, LiftoffTest, ReleaseStage, RunResult,
    RunStatus, SlotRelease, SolverStats, SpragResult,
};
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::evaluator::{Record, Source};
use optimizer::problem::{Failure, Outcome, Problem};
use optimizer::study::UnitReading;
use serde::{Deserialize, Deserializer, Serialize};

use crate::shared::{speed_scale_note, units_note};
use crate::{Error, Result};

/// One engagement run of a design: what `optimize simulate --json` prints.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimulateReport {
    /// The design's short SPEC (`6E`).
    pub design: String,
    /// The same design slot by slot (`E@1,3,…`).
    pub explicit: String,
    /// Its long types, in name order.
    pub types: Vec<String>,
    /// Its long slots (0-based), in slot order.
    pub slots: Vec<usize>,
    /// The study's unit reading (`rad` | `deg`).
    pub unit_reading: UnitReading,
    /// The units sentence every output carries.
    pub units: String,
    /// The rings locked within the run.
    pub engaged: bool,
    /// No run was made, or the run failed.
    pub run_failed: bool,
    /// The engine's typed end of the run (`None`: no run was made — screened out or inputs
    /// rejected).
    pub run_status: Option<RunStatus>,
    /// Every constraint holds and the run did not fail.
    pub feasible: bool,
    /// `!feasible`.
    pub failed: bool,
    /// Why it is not feasible, in words: the run's failure, or the failing constraints with
    /// their margins and reasons.
    pub reason: Option<String>,
    /// Why the evaluation produced no result, typed (`kind`, its fields, `message`); `None`
    /// when the run did not fail (an infeasible design's constraints are in `constraints`).
    pub failure: Option<Failure>,
    /// The run's metrics (`None` without a run).
    pub metrics: Option<RunMetrics>,
    /// Every constraint: holds, relative margin (≥ 0 holds), reason.
    pub constraints: BTreeMap<String, ConstraintReport>,
    /// Per sprag (`None` without a run).
    pub sprags: Option<Vec<SpragResult>>,
    /// The integrator's counts.
    pub solver: Option<SolverStats>,
    /// The energy balance of the run.
    pub energy: Option<EnergyBalance>,
    /// Every contact change, in time order.
    pub episodes: Option<Vec<Episode>>,
    /// The speed-scale sentence.
    pub speed_scale: String,
    /// The engine version (part of the cache key).
    pub engine_version: String,
    /// Wall time of the run (ms).
    pub wall_time_ms: f64,
}

/// The metrics of an engagement run that `simulate` reports (SI; names carry the unit).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Response time (s).
    pub response_time_s: Option<f64>,
    /// Engagement time (s).
    pub engagement_time_s: Option<f64>,
    /// Peak outer-ring angular acceleration (rad/s²).
    #[serde(deserialize_with = "f64_or_nan")]
    pub peak_outer_accel_rad_s2: f64,
    /// Largest ring speed difference after the synchronisation (rad/s).
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_speed_difference_rad_s: f64,
    /// Peak clutch torque (N·m).
    #[serde(deserialize_with = "f64_or_nan")]
    pub peak_clutch_torque_n_m: f64,
    /// Time of the first synchronisation (s).
    pub sync_time_s: Option<f64>,
    /// Ring speed at the synchronisation (rad/s).
    pub sync_speed_rad_s: Option<f64>,
    /// Speed at which the short sprags re-bond (rad/s).
    pub rebond_speed_rad_s: Option<f64>,
    /// Sprags lifted at the synchronisation.
    pub lifted_at_sync: u32,
    /// Margin of the first stage to its limit attitude.
    pub first_stage_limit_margin: Option<f64>,
    /// Episodes at the limit attitude.
    pub saturation_episodes: u32,
    /// Time spent at the limit attitude (s).
    #[serde(deserialize_with = "f64_or_nan")]
    pub saturation_time_s: f64,
    /// The engagement time read out with half and double its window and its dwell (the
    /// read-out settings never change the run itself).
    pub engagement_time_readout: EngagementReadout,
}

impl RunMetrics {
    fn of(r: &RunResult) -> Self {
        let m = &r.metrics;
        Self {
            response_time_s: m.response_time_s,
            engagement_time_s: m.engagement_time_s,
            peak_outer_accel_rad_s2: m.peak_outer_accel_rad_s2,
            max_speed_difference_rad_s: m.max_speed_difference_rad_s,
            peak_clutch_torque_n_m: m.peak_clutch_torque_n_m,
            sync_time_s: m.sync_time_s,
            sync_speed_rad_s: m.sync_speed_rad_s,
            rebond_speed_rad_s: m.rebond_speed_rad_s,
            lifted_at_sync: m.lifted_at_sync,
            first_stage_limit_margin: m.first_stage_limit_margin,
            saturation_episodes: m.saturation_episodes,
            saturation_time_s: m.saturation_time_s,
            engagement_time_readout: m.engagement_time_readout,
        }
    }
}

/// One constraint of a design.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ConstraintReport {
    /// It holds.
    pub ok: bool,
    /// Relative margin (≥ 0 holds; `null` in JSON when not finite).
    #[serde(deserialize_with = "f64_or_nan")]
    pub margin: f64,
    /// Its reason in words (`null` when the check gave none).
    pub detail: Option<String>,
}

/// An engagement run with its report: the typed answer and, for a trace or a closer look, the
/// engine's whole result.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// What `simulate --json` prints.
    pub report: SimulateReport,
    /// The engine's result (`None`: no run was made).
    pub run: Option<RunResult>,
}

impl SimulateReport {
    /// The report of `outcome` (and its run) for `design`; `wall_ms` the run's wall time.
    pub fn new(
        problem: &ClutchProblem,
        design: &Design,
        outcome: &Outcome,
        run: Option<&RunResult>,
        wall_ms: f64,
    ) -> Self {
        let infeasible: Vec<String> = outcome
            .constraints
            .iter()
            .filter(|c| !c.ok)
            .map(|c| format!("{} (margin {:.4}): {}", c.name, c.margin, c.reason))
            .collect();
        let reason = match (&outcome.failure, infeasible.is_empty()) {
            (Some(f), _) => Some(f.message.clone()),
            (None, false) => Some(format!("infeasible: {}", infeasible.join("; "))),
            (None, true) => None,
        };
        let constraints = outcome
            .constraints
            .iter()
            .map(|c| {
                let report = ConstraintReport {
                    ok: c.ok,
                    margin: c.margin,
                    detail: (!c.reason.is_empty()).then(|| c.reason.clone()),
                };
                (c.name.clone(), report)
            })
            .collect();
        let reading = problem.setup.study.unit_reading;
        Self {
            design: problem.short_spec(design),
            explicit: design.explicit_spec(),
            types: design.long_types(),
            slots: design.long_slots(),
            unit_reading: reading,
            units: units_note(reading),
            engaged: run.is_some_and(|r| r.engaged),
            run_failed: run.is_none_or(|r| r.failed),
            run_status: run.map(|r| r.status),
            feasible: outcome.is_feasible(),
            failed: !outcome.is_feasible(),
            reason,
            failure: outcome.failure.clone(),
            metrics: run.map(RunMetrics::of),
            constraints,
            sprags: run.map(|r| r.sprags.clone()),
            solver: run.map(|r| r.solver),
            energy: run.map(|r| r.energy),
            episodes: run.map(|r| r.episodes.clone()),
            speed_scale: speed_scale_note(problem),
            engine_version: model::engine::ENGINE_VERSION.to_owned(),
            wall_time_ms: wall_ms,
        }
    }

    /// The JSON form (keys sorted).
    pub fn to_json(&self) -> serde_json::Value {
        to_json(self)
    }
}

/// One engagement run of `design` (with its time history when `trace`), checked against every
/// constraint. A run that fails is an answer (`report.reason`), not an error.
pub fn simulate(problem: &ClutchProblem, design: &Design, trace: bool) -> Simulated {
    let started = std::time::Instant::now();
    let (outcome, run) = problem.evaluate_run(design, trace);
    let wall_ms = started.elapsed().as_secs_f64() * 1e3;
    Simulated {
        report: SimulateReport::new(problem, design, &outcome, run.as_ref(), wall_ms),
        run,
    }
}

/// The lift-off test of a design: what `optimize simulate --scenario liftoff --json` prints.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LiftoffReport {
    /// The design's short SPEC.
    pub design: String,
    /// The same design slot by slot.
    pub explicit: String,
    /// Always `liftoff`.
    pub scenario: String,
    /// The ramp: inner ring held, outer ring spun from `start_speed_rad_s` to
    /// `end_speed_rad_s` at `ramp_rad_s2`.
    pub ramp: LiftoffTest,
    /// The study's unit reading (`rad` | `deg`).
    pub unit_reading: UnitReading,
    /// The speed-scale sentence.
    pub speed_scale: String,
    /// Per slot, in slot order: its release speed.
    pub releases: Vec<SlotRelease>,
    /// The release in speed order.
    pub stages: Vec<ReleaseStage>,
}

impl LiftoffReport {
    /// The JSON form (keys sorted).
    pub fn to_json(&self) -> serde_json::Value {
        to_json(self)
    }
}

/// The engine's lift-off test of `design` (inner ring held, outer ring spun up), each slot's
/// release speed, with the engine's whole result.
pub fn liftoff(problem: &ClutchProblem, design: &Design) -> Result<(LiftoffReport, LiftoffResult)> {
    let layout = problem
        .layout(design)
        .map_err(|e| Error::Spec(e.to_string()))?;
    let compliance = model::engine::ChainCompliance::new(problem.setup.clutch());
    let clutch = model::engine::ClutchModel::from_installed(problem.setup.clutch(), &compliance);
    let test = LiftoffTest::default();
    let r = model::engine::liftoff_test(&clutch, &layout, &problem.engine, &test, &problem.solver)
        .map_err(|e| Error::failed(problem.setup.study.file.display().to_string(), e))?;
    let report = LiftoffReport {
        design: problem.short_spec(design),
        explicit: design.explicit_spec(),
        scenario: "liftoff".into(),
        ramp: test,
        unit_reading: problem.setup.study.unit_reading,
        speed_scale: speed_scale_note(problem),
        releases: r.releases.clone(),
        stages: r.stages.clone(),
    };
    Ok((report, r))
}

/// The answer of `optimize evaluate` for one evaluated design.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvaluateAnswer {
    /// The input line (1-based).
    pub line: usize,
    /// The design's short SPEC.
    pub design: String,
    /// The same design slot by slot.
    pub explicit: String,
    /// `simulated` | `cache` | `screened`.
    pub source: Source,
    /// Every constraint holds and the run did not fail.
    pub feasible: bool,
    /// Why the evaluation produced no result (`kind`, its fields, `message`; `None` when it
    /// did not fail).
    pub failure: Option<Failure>,
    /// Objective name → value (`None` when there are none).
    pub objectives: Option<BTreeMap<String, f64>>,
    /// The engagement metrics of the run (name → value; `null` in JSON when not finite).
    #[serde(deserialize_with = "map_f64_or_nan")]
    pub metrics: BTreeMap<String, f64>,
    /// Constraint → holds and relative margin.
    pub margins: BTreeMap<String, MarginAnswer>,
    /// The study's unit reading (`rad` | `deg`).
    pub unit_reading: UnitReading,
}

/// One constraint of an [`EvaluateAnswer`].
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MarginAnswer {
    /// It holds.
    pub ok: bool,
    /// Relative margin (≥ 0 holds; `null` in JSON when not finite).
    #[serde(deserialize_with = "f64_or_nan")]
    pub margin: f64,
}

/// The answer of `optimize evaluate` for an input line that names no design.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluateError {
    /// The input line (1-based).
    pub line: usize,
    /// What is wrong with it.
    pub error: String,
}

/// One output line of `optimize evaluate`: an answer or an error, told apart by their keys.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum EvaluateLine {
    /// An evaluated design.
    Answer(Box<EvaluateAnswer>),
    /// A line that names no design.
    Error(EvaluateError),
}

impl EvaluateLine {
    /// The input line it answers.
    pub fn line(&self) -> usize {
        match self {
            Self::Answer(a) => a.line,
            Self::Error(e) => e.line,
        }
    }

    /// The JSON form (keys sorted).
    pub fn to_json(&self) -> serde_json::Value {
        to_json(self)
    }
}

impl EvaluateAnswer {
    /// The answer for the evaluator's record `r` of input line `line`.
    pub fn new(problem: &ClutchProblem, line: usize, r: &Record<Design>) -> Self {
        let o = &r.outcome;
        Self {
            line,
            design: problem.short_spec(&r.design),
            explicit: r.design.explicit_spec(),
            source: r.source,
            feasible: o.is_feasible(),
            failure: o.failure.clone(),
            objectives: o.objectives.as_ref().map(|v| {
                problem
                    .objective_names()
                    .into_iter()
                    .zip(v.iter().copied())
                    .collect()
            }),
            metrics: o.metrics.clone().into_iter().collect(),
            margins: o
                .constraints
                .iter()
                .map(|c| {
                    let m = MarginAnswer {
                        ok: c.ok,
                        margin: c.margin,
                    };
                    (c.name.clone(), m)
                })
                .collect(),
            unit_reading: problem.setup.study.unit_reading,
        }
    }

    /// The JSON form (keys sorted).
    pub fn to_json(&self) -> serde_json::Value {
        to_json(self)
    }
}

/// A run's time history as named columns (SI; names carry the unit): time, ring speeds and
/// the outer ring's acceleration, relative rotation, clutch torque, then per sprag its normal
/// force and its contact state code. Empty without a trace.
pub fn trace_columns(run: &RunResult) -> Vec<(String, Vec<f64>)> {
    let Some(trace) = &run.trace else {
        return Vec::new();
    };
    let p = &trace.points;
    let col = |f: &dyn Fn(&model::engine::TracePoint) -> f64| p.iter().map(f).collect::<Vec<f64>>();
    let mut cols = vec![
        ("t_s".to_string(), col(&|x| x.t_s)),
        (
            "inner_speed_rad_s".to_string(),
            col(&|x| x.omega_inner_rad_s),
        ),
        (
            "outer_speed_rad_s".to_string(),
            col(&|x| x.omega_outer_rad_s),
        ),
        (
            "outer_accel_rad_s2".to_string(),
            col(&|x| x.outer_accel_rad_s2),
        ),
        (
            "relative_rotation_rad".to_string(),
            col(&|x| x.relative_rotation_rad),
        ),
        (
            "clutch_torque_n_m".to_string(),
            col(&|x| x.clutch_torque_n_m),
        ),
    ];
    let n = p.first().map(|x| x.normal_force_n.len()).unwrap_or(0);
    for k in 0..n {
        cols.push((
            format!("sprag{k}_normal_force_n"),
            col(&|x| x.normal_force_n[k]),
        ));
        cols.push((format!("sprag{k}_state_code"), col(&|x| x.state[k].code())));
    }
    cols
}

/// A number that JSON may hold as `null` (serde_json prints a non-finite `f64` so): NaN.
fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A name → number map whose numbers JSON may hold as `null`: NaN for those.
fn map_f64_or_nan<'de, D: Deserializer<'de>>(
    d: D,
) -> std::result::Result<BTreeMap<String, f64>, D::Error> {
    let m = BTreeMap::<String, Option<f64>>::deserialize(d)?;
    Ok(m.into_iter()
        .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
        .collect())
}

/// The serde form of `x` as a JSON value (non-finite numbers become `null`).
fn to_json<T: Serialize>(x: &T) -> serde_json::Value {
    serde_json::to_value(x).unwrap_or(serde_json::Value::Null)
}

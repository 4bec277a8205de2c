//! The clutch design problem: one design = one engagement simulation plus the design checks.
//!
//! * `screen` (no simulation): gripping angle of every type present, wear (lift-off band of
//!   every type present against the rated overrun speed), the minimum long-sprag count
//!   (computed from the load sharing, `constraints::long_count`), `lift` (static lift needed by
//!   the design's mixed sprag set at the required engagement torque, from the convex load
//!   sharing, against each sprag's lift available) and `strength_ring` (ring stress of the
//!   mixed set at the design torque, the study's limit state).
//! * `evaluate`: the engagement run (`model::engine`), then the checks that need its loads:
//!   `pce` (the smallest margin to the limit attitude any sprag reached during the run, impact
//!   overshoot included, against `pce_min_margin`) and `strength_hertz` (the Hertz pressure at
//!   the run's peak *elastic* contact force against the limit). The calibrated Hunt–Crossley
//!   damping is heavy (1.5·χ·δ̇ ≈ 8 at impact: it lumps the drivetrain's dissipation into the
//!   contact law), so the total contact force of the run is not a contact pressure; both
//!   forces are reported, the elastic one is checked. Checking the damped force would fail
//!   every design, the baseline included, at 7–9 GPa — an artefact of the lumped damping.
//! * Objectives and metrics come from the run; a run that fails (never locks up, numerical
//!   failure) is recorded with its reason — data, not a penalty.

use std::collections::{BTreeMap, HashMap};
use std::sync::Mutex;

use constraints::checks::{Angle, Lift, MinLongCount, StrengthRing, Wear};
use constraints::{Constraint, DesignContext};
use model::engine::{
    self, ChainCompliance, ClutchModel, EngineParams, Layout, RunResult, Scenario, SolverSettings,
};

use crate::problem::{ConstraintMargin, FailureKind, Outcome, Problem};
use crate::study::{Problem as StudyProblem, StudyError, parameter_table};

use super::design::Design;
use super::setup::ClutchSetup;
use super::space::ClutchEncoding;

/// Start of the failure reason of a design whose inputs the engine rejects before running (see
/// [`ClutchProblem::rejected_inputs`]).
pub const ENGINE_REJECTED: &str = "the engine rejected the design: ";

/// The clutch problem of one study.
pub struct ClutchProblem {
    /// Model objects from the study.
    pub setup: ClutchSetup,
    compliance: ChainCompliance,
    /// Engine parameters (calibrated unknowns included).
    pub engine: EngineParams,
    /// Engagement scenario.
    pub scenario: Scenario,
    /// Solver settings.
    pub solver: SolverSettings,
    enabled: Vec<String>,
    objectives: Vec<String>,
    context: String,
    difference_scale_m: f64,
    /// Static checks of designs that passed [`Problem::screen`], by slot assignment, taken
    /// (removed) by the design's evaluation so that the checks run once per design.
    screened_checks: Mutex<HashMap<Vec<usize>, StaticChecks>>,
    /// The space's encoding ([`ClutchEncoding`]), offered to every search: the strategy
    /// decides whether to use it (`search.proposal = "encoding"`, the search setting
    /// [`SurrogateSettings::proposal`](crate::search::SurrogateSettings::proposal)).
    encoding: ClutchEncoding,
}

/// The static checks of one design: margin and detail of each enabled check.
type StaticChecks = Vec<(ConstraintMargin, String)>;

impl std::fmt::Debug for ClutchProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClutchProblem")
            .field("study", &self.setup.study.name)
            .finish_non_exhaustive()
    }
}

impl ClutchProblem {
    /// Builds the problem, listing every problem in the study's parameter sections.
    pub fn new(setup: ClutchSetup) -> Result<Self, StudyError> {
        let study = &setup.study;
        let mut problems: Vec<StudyProblem> = Vec::new();
        let engine: Option<EngineParams> = parameter_table(study, "engine", &mut problems);
        let scenario: Option<Scenario> = parameter_table(study, "scenario", &mut problems);
        let solver: Option<SolverSettings> = parameter_table(study, "solver", &mut problems);
        // Each table's problems are reported at that table's key.
        let mut engine_checks = Vec::new();
        if let Some(e) = &engine
            && let Err(err) = e.validate()
        {
            engine_checks.push(("engine", err.to_string()));
        }
        if let Some(s) = &scenario
            && let Err(err) = s.validate()
        {
            engine_checks.push(("scenario", err.to_string()));
        }
        if let Some(s) = &solver
            && let Err(err) = s.validate()
        {
            engine_checks.push(("solver", err.to_string()));
        }
        for (key, msg) in engine_checks {
            problems.push(study.problem_at(key, msg));
        }
        let (Some(engine), Some(scenario), Some(solver)) = (engine, scenario, solver) else {
            problems.sort();
            return Err(StudyError { problems });
        };
        if !problems.is_empty() {
            problems.sort();
            return Err(StudyError { problems });
        }
        let compliance = ChainCompliance::new(setup.clutch());
        let difference_scale_m = setup
            .catalog
            .types()
            .iter()
            .map(|t| t.sprag.difference_m)
            .fold(0.0, f64::max)
            .max(1e-6);
        let context = serde_json::json!({
            "engine_version": engine::ENGINE_VERSION,
            "checks_version": constraints::CHECKS_VERSION,
            "model_params": setup.params,
            "geometry": setup.geometry,
            "types": setup.catalog.types().iter().map(|t| (&t.sprag.name, t.sprag.difference_m)).collect::<Vec<_>>(),
            "engine": engine,
            "scenario": scenario,
            "solver": solver,
            "constraints": study.constraints,
            "objectives": study.objectives,
        })
        .to_string();
        let encoding = ClutchEncoding::new(study);
        Ok(Self {
            enabled: study.constraints.enabled.clone(),
            objectives: study.objectives.clone(),
            setup,
            compliance,
            engine,
            scenario,
            solver,
            context,
            difference_scale_m,
            screened_checks: Mutex::new(HashMap::new()),
            encoding,
        })
    }

    /// The study's published choice (`study.published_choice`) as a design of this problem;
    /// a SPEC the study cannot read is the study's problem at that key and line (the choice
    /// is only compared with, but a silently missing comparison would hide the typo). `None`:
    /// the study names none. Checked where a user's study is loaded, not in [`Self::new`]:
    /// the analyses' derived studies (one type per scattered sprag) cannot read it, and need
    /// not.
    pub fn published_choice(&self) -> Option<Result<Design, StudyProblem>> {
        let study = &self.setup.study;
        let spec = study.published_choice.as_ref()?;
        Some(self.parse_design(spec).map_err(|e| {
            study.problem_at(
                "study.published_choice",
                format!("`{spec}` is not a design of this study: {e}"),
            )
        }))
    }

    fn enabled(&self, name: &str) -> bool {
        self.enabled.iter().any(|e| e == name)
    }

    /// Type index per slot, or an error naming an unknown type.
    pub fn slot_indices(&self, design: &Design) -> Result<Vec<usize>, String> {
        if design.slot_types.len() != self.setup.study.clutch.sprag_count {
            return Err(format!(
                "design has {} slots, the clutch has {}",
                design.slot_types.len(),
                self.setup.study.clutch.sprag_count
            ));
        }
        design
            .slot_types
            .iter()
            .map(|t| {
                self.setup
                    .type_index
                    .get(t)
                    .copied()
                    .ok_or_else(|| format!("unknown sprag type `{t}`"))
            })
            .collect()
    }

    /// The engine layout of a design.
    pub fn layout(&self, design: &Design) -> Result<Layout, String> {
        let slots = self.slot_indices(design)?;
        Ok(Layout {
            types: self
                .setup
                .catalog
                .types()
                .iter()
                .map(|t| t.sprag.clone())
                .collect(),
            slots,
        })
    }

    /// One engagement run of a design at the scenario's start angle (with the time history
    /// when asked).
    pub fn simulate(&self, design: &Design, trace: bool) -> Result<RunResult, String> {
        self.simulate_in(design, trace, &self.scenario)
    }

    fn simulate_in(
        &self,
        design: &Design,
        trace: bool,
        scenario: &Scenario,
    ) -> Result<RunResult, String> {
        let layout = self.layout(design)?;
        let clutch = ClutchModel::from_installed(self.setup.clutch(), &self.compliance);
        engine::simulate(
            &clutch,
            &layout,
            &self.engine,
            scenario,
            &self.solver,
            trace,
        )
        .map_err(|e| e.to_string())
    }

    /// The start angles a design is judged over (rad): the scenario's angle alone for a layout
    /// that a turn of the ring by one sector leaves unchanged (gravity's phase cancels in each
    /// type's set), else `scenario.start_angles` angles evenly spaced over a revolution.
    pub fn start_angles(&self, design: &Design) -> Vec<f64> {
        let first = self.scenario.initial_outer_angle_rad;
        let n = design.slot_types.len();
        let per = self.setup.study.clutch.slots_per_sector();
        let turned_alike = per == 0
            || per >= n
            || (0..n).all(|s| design.slot_types[s] == design.slot_types[(s + per) % n]);
        let m = self.scenario.start_angles.max(1);
        if turned_alike || m == 1 {
            return vec![first];
        }
        (0..m)
            .map(|j| first + std::f64::consts::TAU * j as f64 / m as f64)
            .collect()
    }

    /// Evaluates a design and returns the run too (with its time history when `trace`). A
    /// design judged over several start angles ([`start_angles`](Self::start_angles)) is run
    /// at each: it fails if any run fails; else each objective (all are minimised) and each
    /// constraint margin is its worst over the angles, and the other metrics, the detail and
    /// the returned run are those of the governing angle, the one holding the most worst
    /// objective values (the first such). The detail lists every angle's objectives
    /// (`start_angles`).
    pub fn evaluate_run(&self, design: &Design, trace: bool) -> (Outcome, Option<RunResult>) {
        let slots = match self.slot_indices(design) {
            Ok(s) => s,
            Err(e) => return (Outcome::failed(FailureKind::Invalid, e), None),
        };
        // The static checks do not depend on the start angle: taken (or made) once.
        let taken = self
            .screened_checks
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&slots);
        let checks = taken.unwrap_or_else(|| self.static_checks(&slots));
        let angles = self.start_angles(design);
        if angles.len() == 1 {
            return self.evaluate_run_in(design, trace, &self.scenario, checks);
        }
        let mut runs: Vec<(Outcome, Option<RunResult>)> = Vec::with_capacity(angles.len());
        for &angle in &angles {
            let scenario = Scenario {
                initial_outer_angle_rad: angle,
                ..self.scenario
            };
            let (o, run) = self.evaluate_run_in(design, trace, &scenario, checks.clone());
            let failed = o.objectives.is_none();
            runs.push((o, run));
            if failed {
                break;
            }
        }
        worst_over_angles(&angles, &self.objectives, runs)
    }

    /// The engine's reason when it rejected a design's inputs before running (an outcome of
    /// this problem's [`Problem::evaluate`]); `None` for any run that started. Applied to the
    /// baseline clutch's outcome it says whether the engine accepts this clutch at all (e.g.
    /// not a free play the baseline sprag cannot take up).
    pub fn rejected_inputs(outcome: &Outcome) -> Option<&str> {
        let f = outcome
            .failure
            .as_ref()
            .filter(|f| f.kind == FailureKind::RejectedInputs)?;
        // The kind decides; the prefix only words the message for a reader.
        Some(
            f.message
                .strip_prefix(ENGINE_REJECTED)
                .unwrap_or(&f.message),
        )
    }

    /// Metrics every outcome carries, whatever happened.
    fn design_metrics(&self, design: &Design) -> BTreeMap<String, f64> {
        let mut m = BTreeMap::new();
        m.insert("long_count".into(), design.long_count() as f64);
        m.insert("layout_gap_spread".into(), design.layout_gap_spread());
        let dmax = design
            .long_types()
            .iter()
            .filter_map(|t| self.setup.sprag(t))
            .map(|s| s.difference_m)
            .fold(0.0, f64::max);
        m.insert("difference_mm".into(), dmax * 1e3);
        m.insert("long_type_count".into(), design.long_types().len() as f64);
        m
    }

    fn check_to_margin(name: &str, check: &model::statics::Check) -> ConstraintMargin {
        ConstraintMargin {
            name: name.to_string(),
            margin: check.margin,
            ok: check.ok && check.margin.is_finite(),
            reason: String::new(),
        }
    }

    /// Checks that need no simulation.
    fn static_checks(&self, slots: &[usize]) -> StaticChecks {
        let clutch = self.setup.clutch();
        let t_req = clutch.params().load.required_engagement_torque_n_m;
        let t_d = clutch.design_torque_n_m();
        let plan: [(&str, &dyn Constraint, f64, &str); 5] = [
            ("angle", &Angle, 0.0, ""),
            ("wear", &Wear, 0.0, ""),
            ("min_long_count", &MinLongCount, 0.0, ""),
            ("lift", &Lift, t_req, "at the required engagement torque"),
            ("strength_ring", &StrengthRing, t_d, "at the design torque"),
        ];
        let mut out = Vec::new();
        for (name, check, torque, at) in plan {
            if !self.enabled(name) {
                continue;
            }
            let result = DesignContext::new(&self.setup.catalog, slots, torque)
                .and_then(|ctx| check.evaluate(&ctx));
            out.push(match result {
                Ok(ch) => (
                    Self::check_to_margin(name, &ch),
                    if at.is_empty() {
                        ch.detail
                    } else {
                        format!("{at} {torque:.2} N·m: {}", ch.detail)
                    },
                ),
                Err(e) => (
                    ConstraintMargin {
                        name: name.to_string(),
                        margin: f64::NAN,
                        ok: false,
                        reason: String::new(),
                    },
                    format!("could not evaluate: {e}"),
                ),
            });
        }
        out
    }

    /// Checks that need the run's loads.
    fn dynamic_checks(&self, run: &RunResult) -> Vec<(ConstraintMargin, String)> {
        let mut out = Vec::new();
        let k = &self.setup.study.constraints;
        if self.enabled("pce") {
            let (slot, min) = run
                .sprags
                .iter()
                .map(|s| (s.slot, s.min_limit_margin))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::NAN));
            let margin = min - k.pce_min_margin;
            out.push((
                ConstraintMargin {
                    name: "pce".into(),
                    margin,
                    ok: margin >= -model::statics::MARGIN_TOLERANCE && margin.is_finite(),
                    reason: String::new(),
                },
                format!(
                    "smallest margin to the limit attitude during the run {min:.4} (slot {slot}), required {:.4}",
                    k.pce_min_margin
                ),
            ));
        }
        if self.enabled("strength_hertz") {
            let (slot, p, p_total) = run
                .sprags
                .iter()
                .map(|s| (s.slot, s.peak_elastic_pressure_pa, s.peak_pressure_pa))
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::NAN, f64::NAN));
            let margin = 1.0 - p / k.hertz_limit_pa;
            out.push((
                ConstraintMargin {
                    name: "strength_hertz".into(),
                    margin,
                    ok: margin >= 0.0,
                    reason: String::new(),
                },
                format!(
                    "peak Hertz pressure {:.0} MPa at the peak elastic force (slot {slot}; {:.0} MPa with the lumped damping force) against {:.0} MPa",
                    p * 1e-6,
                    p_total * 1e-6,
                    k.hertz_limit_pa * 1e-6
                ),
            ));
        }
        out
    }

    /// The study's minimum-count question asked dynamically (§2.2.4: "certain wedges could
    /// fully transmit torque near the limit angle"): the long sprags, carrying the torque alone
    /// in first engagement, must stay below their limit attitude until a short sprag joins
    /// (`Metrics::first_stage_limit_margin`). Folded into `min_long_count`, whose static screen
    /// (the long-only capacity at the required torque) stays: the margin is the smaller.
    fn add_first_stage_check(&self, checks: &mut [(ConstraintMargin, String)], run: &RunResult) {
        let Some(dynamic) = run.metrics.first_stage_limit_margin else {
            return;
        };
        if let Some((c, detail)) = checks.iter_mut().find(|(c, _)| c.name == "min_long_count") {
            *detail = format!(
                "{detail}; in the run the long sprags' smallest margin to their limit before a short sprag took load: {dynamic:.4}"
            );
            if dynamic < c.margin || !c.margin.is_finite() {
                c.margin = dynamic;
                c.ok = dynamic >= 0.0;
            }
        }
    }

    /// [`evaluate_run`](Self::evaluate_run) at one scenario (one start angle), with the
    /// design's static checks.
    fn evaluate_run_in(
        &self,
        design: &Design,
        trace: bool,
        scenario: &Scenario,
        mut checks: StaticChecks,
    ) -> (Outcome, Option<RunResult>) {
        let run = match self.simulate_in(design, trace, scenario) {
            Ok(r) => r,
            Err(e) => {
                let mut o =
                    Outcome::failed(FailureKind::RejectedInputs, format!("{ENGINE_REJECTED}{e}"));
                o.metrics = self.design_metrics(design);
                return (o, None);
            }
        };
        let mut metrics = self.design_metrics(design);
        let m = &run.metrics;
        for (k, v) in [
            ("peak_accel_rad_s2", Some(m.peak_outer_accel_rad_s2)),
            ("engagement_time_s", m.engagement_time_s),
            ("response_time_s", m.response_time_s),
            (
                "max_speed_difference_rad_s",
                Some(m.max_speed_difference_rad_s),
            ),
            ("peak_clutch_torque_n_m", Some(m.peak_clutch_torque_n_m)),
            ("saturation_time_s", Some(m.saturation_time_s)),
            ("saturation_episodes", Some(m.saturation_episodes as f64)),
            ("sync_speed_rad_s", m.sync_speed_rad_s),
            ("engine_steps", Some(run.solver.steps as f64)),
            (
                "energy_relative_residual",
                Some(run.energy.relative_residual),
            ),
        ] {
            if let Some(v) = v {
                metrics.insert(k.to_string(), v);
            }
        }
        let first_load: Vec<Option<f64>> = run.sprags.iter().map(|s| s.first_load_time_s).collect();
        let detail = serde_json::json!({
            "first_load_time_s": first_load,
            "min_limit_margin": run.sprags.iter().map(|s| s.min_limit_margin).collect::<Vec<_>>(),
            "peak_normal_force_n": run.sprags.iter().map(|s| s.peak_normal_force_n).collect::<Vec<_>>(),
            "limit_episodes": run.sprags.iter().map(|s| s.limit_episodes).collect::<Vec<_>>(),
            "unit_reading": run.unit_reading,
        });
        checks.extend(self.dynamic_checks(&run));
        self.add_first_stage_check(&mut checks, &run);
        if run.failed {
            let cause = match run.status {
                model::engine::RunStatus::Failed { kind, .. } => kind.name(),
                _ => "unknown",
            };
            let mut o = Outcome::failed(
                FailureKind::Run {
                    cause: cause.to_owned(),
                },
                run.reason
                    .clone()
                    .unwrap_or_else(|| "the run failed".to_string()),
            );
            o.constraints = with_reasons(&checks);
            o.metrics = metrics;
            o.detail = detail.clone();
            return (o, Some(run));
        }
        let objectives: Option<Vec<f64>> = self
            .objectives
            .iter()
            .map(|n| Self::metric_value(&run, n))
            .collect();
        let mut o = match objectives {
            Some(obj) => Outcome::new(obj, with_reasons(&checks)),
            None => {
                let mut o = Outcome::failed(
                    FailureKind::NoValue,
                    "the run produced no value for an objective (no lock-up or no synchronisation)",
                );
                o.constraints = with_reasons(&checks);
                o
            }
        };
        o.metrics = metrics;
        o.detail = detail;
        (o, Some(run))
    }

    /// Value of a named run metric.
    pub fn metric_value(run: &RunResult, name: &str) -> Option<f64> {
        let m = &run.metrics;
        match name {
            "peak_accel_rad_s2" => Some(m.peak_outer_accel_rad_s2),
            "engagement_time_s" => m.engagement_time_s,
            "response_time_s" => m.response_time_s,
            "max_speed_difference_rad_s" => Some(m.max_speed_difference_rad_s),
            _ => None,
        }
    }
}

/// One design's outcome over its start angles (see [`ClutchProblem::evaluate_run`]): `runs`
/// holds one evaluation per angle of `angles`, in order, up to and including the first that
/// failed.
fn worst_over_angles(
    angles: &[f64],
    objective_names: &[String],
    mut runs: Vec<(Outcome, Option<RunResult>)>,
) -> (Outcome, Option<RunResult>) {
    let listed: Vec<serde_json::Value> = runs
        .iter()
        .zip(angles)
        .map(|((o, _), a)| serde_json::json!({ "angle_rad": a, "objectives": o.objectives }))
        .collect();
    let with_angles = |o: &mut Outcome, governing: f64| {
        if !o.detail.is_object() {
            o.detail = serde_json::json!({});
        }
        o.detail["start_angles"] = serde_json::Value::Array(listed.clone());
        o.detail["governing_start_angle_rad"] = serde_json::json!(governing);
        o.metrics
            .insert("start_angles".to_owned(), angles.len() as f64);
    };
    if let Some(i) = runs.iter().position(|(o, _)| o.objectives.is_none()) {
        let (mut o, run) = runs.swap_remove(i);
        if let Some(f) = &mut o.failure {
            f.message = format!("{} (start angle {:.3} rad)", f.message, angles[i]);
        }
        with_angles(&mut o, angles[i]);
        return (o, run);
    }
    let objectives = |i: usize| runs[i].0.objectives.as_deref().unwrap_or(&[]);
    let k = objectives(0).len();
    let worst: Vec<f64> = (0..k)
        .map(|j| {
            (0..runs.len())
                .map(|i| objectives(i)[j])
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let holds = |i: usize| (0..k).filter(|&j| objectives(i)[j] == worst[j]).count();
    let governing = (0..runs.len()).fold(0, |g, i| if holds(i) > holds(g) { i } else { g });
    let mut constraints = runs[governing].0.constraints.clone();
    for (o, _) in &runs {
        for c in &mut constraints {
            if let Some(other) = o.constraints.iter().find(|x| x.name == c.name)
                && other.margin < c.margin
            {
                *c = other.clone();
            }
        }
    }
    let (mut o, run) = runs.swap_remove(governing);
    for (name, v) in objective_names.iter().zip(&worst) {
        o.metrics.insert(name.clone(), *v);
    }
    o.objectives = Some(worst);
    o.constraints = constraints;
    with_angles(&mut o, angles[governing]);
    (o, run)
}

/// The checks' margins, each with its reason in words.
fn with_reasons(checks: &[(ConstraintMargin, String)]) -> Vec<ConstraintMargin> {
    checks
        .iter()
        .map(|(c, why)| c.clone().with_reason(why.clone()))
        .collect()
}

impl Problem for ClutchProblem {
    type Design = Design;

    fn name(&self) -> &str {
        &self.setup.study.name
    }

    fn context_key(&self) -> String {
        self.context.clone()
    }

    fn objective_names(&self) -> Vec<String> {
        self.objectives.clone()
    }

    fn encoding(&self) -> Option<&dyn crate::surrogate::Encoding<Design>> {
        Some(&self.encoding)
    }

    fn features(&self, design: &Design) -> Vec<f64> {
        // Largest-Δ long type first, then the second; counts as fractions; layout spread.
        let n = design.slot_types.len().max(1) as f64;
        let mut per: Vec<(f64, f64)> = design
            .assignments()
            .iter()
            .map(|(t, s)| {
                let d = self.setup.sprag(t).map(|g| g.difference_m).unwrap_or(0.0);
                (d / self.difference_scale_m, s.len() as f64 / n)
            })
            .collect();
        per.sort_by(|a, b| b.0.total_cmp(&a.0));
        per.resize(2, (0.0, 0.0));
        vec![
            per[0].0,
            per[0].1,
            per[1].0,
            per[1].1,
            design.layout_gap_spread() / n,
        ]
    }

    fn screen(&self, design: &Design) -> Option<Outcome> {
        let slots = match self.slot_indices(design) {
            Ok(s) => s,
            Err(e) => return Some(Outcome::failed(FailureKind::Invalid, e)),
        };
        let checks = self.static_checks(&slots);
        if checks.iter().all(|(c, _)| c.ok) {
            self.screened_checks
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .insert(slots, checks);
            return None;
        }
        let mut o = Outcome::rejected(with_reasons(&checks));
        o.metrics = self.design_metrics(design);
        Some(o)
    }

    fn evaluate(&self, design: &Design) -> Outcome {
        self.evaluate_run(design, false).0
    }
}

/// The clutch problem with the run of each design kept, for the report's traces and the
/// strength check beside them: a design's outcome is [`ClutchProblem::evaluate_run`]'s with
/// the time history, its detail holding the governing [`RunResult`] (trace included) under
/// `"run"` (read it back with [`Traced::run`]). Through the evaluator, a traced run is cached like any other (a warm
/// run simulates nothing), and a panic is a failed evaluation.
///
/// No screening (a trace is asked for a design already chosen, such as the baseline, which
/// the screen may reject); its [`context_key`](Problem::context_key) differs from the
/// problem's (suffix `|traced`), so a traced entry, much larger, never stands in for a plain
/// one and vice versa.
#[derive(Debug)]
pub struct Traced<'a> {
    problem: &'a ClutchProblem,
    context: String,
}

impl<'a> Traced<'a> {
    /// Wraps `problem`.
    pub fn new(problem: &'a ClutchProblem) -> Self {
        Self {
            context: format!("{}|traced", problem.context),
            problem,
        }
    }

    /// The run an outcome of this problem carries (`None`: the run did not start, or the
    /// outcome is not a traced one).
    pub fn run(outcome: &Outcome) -> Option<RunResult> {
        let r = outcome.detail.get("run")?;
        serde_json::from_value(r.clone()).ok()
    }
}

impl Problem for Traced<'_> {
    type Design = Design;

    fn name(&self) -> &str {
        self.problem.name()
    }

    fn context_key(&self) -> String {
        self.context.clone()
    }

    fn objective_names(&self) -> Vec<String> {
        self.problem.objective_names()
    }

    fn features(&self, design: &Design) -> Vec<f64> {
        self.problem.features(design)
    }

    fn evaluate(&self, design: &Design) -> Outcome {
        let (mut o, run) = self.problem.evaluate_run(design, true);
        if let Some(run) = run {
            if !o.detail.is_object() {
                o.detail = serde_json::json!({});
            }
            o.detail["run"] = serde_json::to_value(run).unwrap_or(serde_json::Value::Null);
        }
        o
    }
}

/// The clutch problem whose "evaluation" of a design is the engine's lift-off test
/// ([`model::engine::liftoff_test`] at its default ramp), for the report's release table: the
/// outcome carries the [`LiftoffResult`](model::engine::LiftoffResult) in its detail under
/// `"liftoff"` (read it back with [`LiftoffTested::result`]) and no objectives, or the
/// engine's reason as its failure. Through the evaluator the test is cached like a run; no
/// screening, and a context key of its own (suffix `|liftoff`).
#[derive(Debug)]
pub struct LiftoffTested<'a> {
    problem: &'a ClutchProblem,
    context: String,
}

impl<'a> LiftoffTested<'a> {
    /// Wraps `problem`.
    pub fn new(problem: &'a ClutchProblem) -> Self {
        let test =
            serde_json::to_string(&model::engine::LiftoffTest::default()).unwrap_or_default();
        Self {
            context: format!("{}|liftoff{test}", problem.context),
            problem,
        }
    }

    /// The lift-off test an outcome of this problem carries (`None`: the test failed).
    pub fn result(outcome: &Outcome) -> Option<model::engine::LiftoffResult> {
        let r = outcome.detail.get("liftoff")?;
        serde_json::from_value(r.clone()).ok()
    }
}

impl Problem for LiftoffTested<'_> {
    type Design = Design;

    fn name(&self) -> &str {
        self.problem.name()
    }

    fn context_key(&self) -> String {
        self.context.clone()
    }

    fn objective_names(&self) -> Vec<String> {
        self.problem.objective_names()
    }

    fn features(&self, design: &Design) -> Vec<f64> {
        self.problem.features(design)
    }

    fn evaluate(&self, design: &Design) -> Outcome {
        let p = self.problem;
        let layout = match p.layout(design) {
            Ok(l) => l,
            Err(e) => return Outcome::failed(FailureKind::Invalid, e),
        };
        let clutch = ClutchModel::from_installed(p.setup.clutch(), &p.compliance);
        match engine::liftoff_test(
            &clutch,
            &layout,
            &p.engine,
            &model::engine::LiftoffTest::default(),
            &p.solver,
        ) {
            Ok(r) => {
                let mut o = Outcome::rejected(Vec::new());
                o.detail = serde_json::json!({ "liftoff": r });
                o
            }
            Err(e) => Outcome::failed(FailureKind::RejectedInputs, e.to_string()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clutch::setup;
    use crate::study;

    fn problem(file: &str) -> ClutchProblem {
        let s = study::bundled_study(file);
        ClutchProblem::new(setup::setup(&s).expect("setup")).expect("problem")
    }

    fn objectives(p: &ClutchProblem, spec: &str) -> Vec<f64> {
        let d = p.parse_design(spec).expect("spec");
        p.evaluate_run(&d, false).0.objectives.expect("simulated")
    }

    #[test]
    fn a_traced_outcome_carries_the_run_and_its_time_history_under_its_own_key() {
        let p = problem("slow_connect.toml");
        let d = p.parse_design("baseline").expect("spec");
        let traced = Traced::new(&p);
        let o = traced.evaluate(&d);
        let (plain, run) = p.evaluate_run(&d, true);
        let kept = Traced::run(&o).expect("a traced outcome keeps its run");
        assert!(kept.trace.is_some(), "with its time history");
        assert_eq!(Some(kept), run);
        assert_eq!(o.objectives, plain.objectives);
        assert!(Traced::run(&plain).is_none());
        assert_ne!(traced.context_key(), p.context_key());
        assert!(traced.screen(&d).is_none());
    }

    #[test]
    fn a_layout_a_sector_turn_leaves_unchanged_runs_at_one_start_angle() {
        let p = problem("asymmetric.toml");
        assert_eq!(p.scenario.start_angles, 6);
        for (spec, angles) in [
            ("baseline", 1),
            ("E@1,3,6,8,11,13", 1),
            ("A@4,6,7,8,9+C@2,3,11,12,13+E@1,14", 6),
            ("E@1,3,6,8,11", 6),
        ] {
            let d = p.parse_design(spec).unwrap();
            assert_eq!(p.start_angles(&d).len(), angles, "{spec}");
        }
    }

    #[test]
    fn a_layout_without_sector_symmetry_is_judged_at_its_worst_start_angle() {
        // Gravity's phase at the start changes this layout's engagement (engine v4: its peak
        // acceleration is 2160 rad/s² from angle 0 and 2296 rad/s² at its worst angle).
        let spec = "A@4,6,7,8,9+C@2,3,11,12,13+E@1,14";
        let mut p = problem("asymmetric.toml");
        let judged = objectives(&p, spec);
        let d = p.parse_design(spec).unwrap();
        let angles = p.start_angles(&d);
        p.scenario.start_angles = 1;
        let single: Vec<Vec<f64>> = angles
            .iter()
            .map(|&a| {
                p.scenario.initial_outer_angle_rad = a;
                objectives(&p, spec)
            })
            .collect();
        for j in 0..judged.len() {
            let worst = single
                .iter()
                .map(|o| o[j])
                .fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(judged[j], worst, "objective {j}");
        }
        assert!(
            (0..judged.len()).any(|j| single[0][j] < 0.95 * judged[j]),
            "at angle 0 alone: {:?}, judged {judged:?}",
            single[0]
        );
        // The same layout turned by one sector is judged alike (its angles are the same set).
        // Alike to rounding grown through the impacts, not bit for bit: the turn relabels the
        // sprags, so events that cross within the event tolerance of each other are taken in
        // another order, and the lock-up read-out amplifies that (engine-4.7: 7e-8 of the
        // peak, 9.4e-6 of the engagement time). The start angles' own effect is ≈ 6 %.
        p.scenario.start_angles = 6;
        p.scenario.initial_outer_angle_rad = 0.0;
        let turned = objectives(&p, "A@9,11,12,13,14+C@1,2,3,7,8+E@4,6");
        for (a, b) in judged.iter().zip(&turned) {
            assert!(
                (a - b).abs() <= 1e-4 * a.abs(),
                "{judged:?} against {turned:?}"
            );
        }
    }
}

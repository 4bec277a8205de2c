//! The report's input: plain serde data that the optimiser (or anything else) fills in. What
//! the report shares with `summary.json` is not repeated here: [`ReportInput::summary`]
//! carries it ([`crate::schema`]), and the report reads it from there.
//!
//! Nothing here knows how the numbers were produced; the types only carry them, each with
//! its unit in the field name (`_mm`, `_deg`, `_n` for newtons, `_mpa`, `_rad_s` for rad/s,
//! `_rad_s2` for rad/s², `_s`). Speeds and accelerations are in the unit reading stated in
//! [`StudyInfo::unit_reading`]; the report repeats that statement wherever they appear.
//!
//! Missing values are either `Option::None` or a non-finite `f64` (NaN): both are shown as
//! "n/a" in tables and skipped in plots, never turned into zeros.
//!
//! Constraint margins are dimensionless, as computed by the `constraints` crate: a margin
//! `>= 0` means the constraint holds, `< 0` means it is violated.

use serde::{Deserialize, Serialize};

/// Everything one report is made from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportInput {
    /// The study: name, file, unit reading, search settings, rule, assumptions, calibration.
    pub study: StudyInfo,
    /// Statics per sprag type (baseline first, then the long types), at the design torque:
    /// the types of `optimize statics --json` ([`crate::schema::statics`]). The report's
    /// lift-off bands are the engagement run's (`run_liftoff_rad_s_*`).
    pub statics: Vec<crate::schema::statics::TypeStaticsRow>,
    /// Rated overrun speed of the clutch, rad/s (the line the lift-off bands are compared
    /// with).
    pub rated_overrun_speed_rad_s: f64,
    /// Every design evaluated, feasible or not, failed or not. Row order in the written
    /// tables does not depend on the order here (see [`crate::tables`]).
    pub evaluations: Vec<EvaluationRow>,
    /// Indices into [`ReportInput::evaluations`] of the designs on the reported Pareto
    /// front (all simulated). Out-of-range or repeated indices are ignored and reported.
    pub pareto: Vec<usize>,
    /// Metrics of the baseline clutch (all sprags of the baseline type), if it was run.
    pub baseline: Option<RunSummary>,
    /// Metrics of the recommended design, if the rule picked one.
    pub recommended: Option<RunSummary>,
    /// The recommendation: what was chosen and why.
    pub recommendation: Option<Recommendation>,
    /// Time histories of engagement runs (typically the baseline and the recommended
    /// design). A trace is matched to a design by [`Trace::label`].
    pub traces: Vec<Trace>,
    /// The source study's published baseline figures against the model's.
    pub reference: Vec<ReferenceComparison>,
    /// The engine's lift-off test of some designs (typically the baseline and the recommended
    /// one): each slot's release speed on the engagement run's speed scale (empty: not run).
    #[serde(default)]
    pub liftoff_tests: Vec<LiftoffTestRow>,
    /// The source study's own designs as the model predicts them (empty: not run).
    #[serde(default)]
    pub study_designs: Vec<StudyDesignRow>,
    /// What decided the rule's choice and how finely the model tells designs apart (`None`:
    /// no recommendation).
    #[serde(default)]
    pub decision: Option<DecisionBasis>,
    /// The contact-strength check of the recommended design, per sprag (`None`: not run).
    #[serde(default)]
    pub strength: Option<StrengthCheck>,
    /// The run's machine-readable result ([`crate::schema`]), written (pretty-printed, keys
    /// sorted) as `summary.json`. The report reads the parts it shares with it from here (the
    /// evaluation counts, the hypervolume, the robustness, the sensitivity and the
    /// manufacturing scatter of the recommendation), so that the two cannot disagree.
    pub summary: crate::schema::Summary,
}

/// What decided the rule's choice, and the model's resolution the report compares
/// differences between designs with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecisionBasis {
    /// What settled the choice, one sentence from the rule's explanation.
    pub decided_by: String,
    /// The rule's relative tolerance (fraction): designs within it of the front are its
    /// candidates, and a lexicographic stage keeps designs within it of the best.
    pub tolerance_rel: f64,
    /// The objective the rule ranks by first (an objective key, `peak_accel_rad_s2`, …).
    pub ranking_objective: String,
    /// The study's objectives (keys), in the study's order.
    pub objectives: Vec<String>,
    /// The engine's relative integration tolerance (dimensionless).
    pub engine_rtol: f64,
    /// The largest relative calibration residual on the baseline's quantities (fraction), if
    /// the model was calibrated.
    pub calibration_residual_max: Option<f64>,
    /// The quantity of that residual, in words.
    pub calibration_residual_quantity: Option<String>,
    /// The recommended design's closest constraint: its name in words, margin and detail.
    pub closest_constraint: Option<ClosestConstraint>,
}

/// The constraint with the smallest margin, as the check states it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosestConstraint {
    /// Constraint key (`strength_hertz`).
    pub key: String,
    /// Its name in words.
    pub name: String,
    /// Dimensionless margin (≥ 0 holds).
    pub margin: f64,
    /// The check's own statement of the margin (values and limits).
    pub detail: String,
}

/// The Hertz contact-strength check of one design: per sprag the force it reads and the
/// pressure at that force.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrengthCheck {
    /// Design SPEC.
    pub design: String,
    /// The force the check reads, in words ("peak elastic (Hertz) normal force, damping
    /// excluded").
    pub force: String,
    /// Limit of the peak Hertz pressure, MPa.
    pub limit_mpa: f64,
    /// The check's margin, `1 − p0_max / limit` (dimensionless).
    pub margin: f64,
    /// Every sprag that carried load, by slot.
    pub sprags: Vec<SpragStrength>,
}

/// One sprag of a [`StrengthCheck`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpragStrength {
    /// Slot index (0–14).
    pub slot: usize,
    /// Type name.
    pub type_name: String,
    /// Peak of the force the check reads, N (the value the force plot marks).
    pub peak_force_n: f64,
    /// Peak Hertz pressure at that force, MPa.
    pub p0_mpa: f64,
    /// Peak of the total normal force (elastic plus contact damping), N, for comparison.
    pub peak_total_force_n: f64,
}

/// The lift-off test of one design: the release speed of each slot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiftoffTestRow {
    /// Design SPEC.
    pub design: String,
    /// Per slot: (slot, type name, release speed in rad/s or `None` if it never lifted).
    pub releases: Vec<(usize, String, Option<f64>)>,
}

/// One of the source study's designs, simulated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyDesignRow {
    /// Design SPEC (the study's name: `6E`, `G`, …).
    pub design: String,
    /// Explicit slots.
    pub explicit: String,
    /// Response time (s).
    pub response_time_s: Option<f64>,
    /// Engagement time (s).
    pub engagement_time_s: Option<f64>,
    /// Peak outer-ring acceleration (rad/s²).
    pub peak_accel_rad_s2: Option<f64>,
    /// Feasible under the study's constraints.
    pub feasible: bool,
    /// Why not, or other remarks.
    pub note: String,
}

/// What was studied and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyInfo {
    /// Study name (also used as the report title).
    pub name: String,
    /// One-paragraph description of the study.
    pub description: String,
    /// Path of the study file as given on the command line.
    pub file: String,
    /// The unit reading used for the source study's engagement figures, as text, e.g.
    /// "rad: the source study's engagement figures are read as rad/s and rad/s^2".
    pub unit_reading: String,
    /// Search strategy (`exhaustive`, `surrogate`, ...).
    pub strategy: String,
    /// Random seed of the search.
    pub seed: u64,
    /// The selection rule as declared in the study, as text.
    pub rule: String,
    /// Modelling assumptions, one sentence each.
    pub assumptions: Vec<String>,
    /// The calibration the model parameters came from, if any.
    pub calibration: Option<CalibrationInfo>,
}

/// How the model's unknown parameters were fitted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationInfo {
    /// The fit objective, as text.
    pub objective: String,
    /// The optimiser used for the fit, as text.
    pub optimiser: String,
    /// The fitted parameters.
    pub parameters: Vec<CalibrationParameter>,
    /// Residuals of the fit against the reference data.
    pub residuals: Vec<Residual>,
    /// Targets minus free parameters, where the fit reports it.
    #[serde(default)]
    pub degrees_of_freedom: Option<i64>,
    /// Identifiability at the optimum, in words (singular values, condition number).
    #[serde(default)]
    pub identifiability: Option<String>,
    /// Leave-one-type-out predictions (a refit without the type predicts its targets).
    #[serde(default)]
    pub leave_one_out: Vec<LeaveOneOutRow>,
}

/// One target of a leave-one-type-out check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LeaveOneOutRow {
    /// The target (`A.peak_outer_accel_rad_s2` …).
    pub name: String,
    /// The study's change against the baseline (fraction).
    pub study_change: f64,
    /// The change predicted by the fit without this type (fraction).
    pub predicted_change: f64,
}

/// One fitted model parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationParameter {
    /// Parameter name as in the parameter file.
    pub name: String,
    /// Fitted value, in `unit`.
    pub value: f64,
    /// Unit of `value`, as text (e.g. "N/m").
    pub unit: String,
    /// The fit's bounds, where it has them.
    #[serde(default)]
    pub bounds: Option<(f64, f64)>,
    /// "lower" or "upper" when the fitted value sits at that bound.
    #[serde(default)]
    pub at_bound: Option<String>,
    /// Estimated relative standard deviation from the fit's covariance.
    #[serde(default)]
    pub relative_std: Option<f64>,
}

/// One residual of a calibration fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Residual {
    /// Quantity name.
    pub name: String,
    /// Reference (target) value, in `unit`.
    pub target: f64,
    /// Model value after the fit, in `unit`.
    pub model: f64,
    /// Unit of `target` and `model`.
    pub unit: String,
    /// Residual, dimensionless: (model − target) / target for a value, model change − target
    /// change for a change against the baseline.
    pub relative: f64,
}

/// A constraint margin of a design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Margin {
    /// Constraint name; becomes the table column `margin_<name>`.
    pub constraint: String,
    /// Dimensionless margin (≥ 0 holds).
    pub margin: f64,
}

/// The three objectives of one simulated design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Objectives {
    /// Peak outer-ring angular acceleration (the impact), rad/s².
    pub peak_accel_rad_s2: f64,
    /// Engagement time t_e, s.
    pub engagement_time_s: f64,
    /// Response time t_r, s.
    pub response_time_s: f64,
}

/// Where an evaluation's numbers came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvaluationSource {
    /// Simulated in this run.
    Simulated,
    /// Simulated in an earlier run, read back from the evaluation cache.
    Cache,
    /// Screened out by the surrogate: not simulated, so it carries no reported objectives.
    Screened,
}

impl EvaluationSource {
    /// The lower-case name used in tables ("simulated", "cache", "screened").
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Simulated => "simulated",
            Self::Cache => "cache",
            Self::Screened => "screened",
        }
    }
}

/// One evaluated design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluationRow {
    /// Design in SPEC form: "baseline", "6E", "E@0,1,5,6,10,11", "B@0,5,10+D@1,6,11".
    pub design: String,
    /// Long sprag types used, e.g. "E" or "B+D".
    pub types: String,
    /// Slot indices (0–14) holding long sprags, e.g. "0,1,5,6,10,11".
    pub slots: String,
    /// Number of long sprags.
    pub long_count: u32,
    /// Largest wedge difference Δ among the long sprags, mm.
    pub difference_mm: f64,
    /// All constraints hold (and the simulation did not fail).
    pub feasible: bool,
    /// The simulation failed (slip, roll-over, solver failure, ...); see `reason`.
    pub failed: bool,
    /// Why the design is infeasible or failed, as text.
    pub reason: Option<String>,
    /// The constraint with the smallest margin.
    pub binding_constraint: Option<String>,
    /// Where the numbers came from.
    pub source: EvaluationSource,
    /// On the reported Pareto front (informative; [`ReportInput::pareto`] decides
    /// `pareto.csv`).
    pub on_front: bool,
    /// The objectives, if the design was simulated successfully.
    pub objectives: Option<Objectives>,
    /// Maximum ring speed difference Δω_max during engagement, rad/s.
    pub max_speed_difference_rad_s: Option<f64>,
    /// Constraint margins; one table column per constraint name found in any row.
    pub margins: Vec<Margin>,
}

/// Ring-level metrics of one run (baseline or recommended).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Design in SPEC form ("baseline", "6E", ...).
    pub design: String,
    /// Long sprag types used ("" for the baseline).
    pub types: String,
    /// Long sprag slots ("" for the baseline).
    pub slots: String,
    /// Objectives of the run, if it succeeded.
    pub objectives: Option<Objectives>,
    /// Maximum ring speed difference, rad/s.
    pub max_speed_difference_rad_s: Option<f64>,
}

/// The recommended design and why the rule chose it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recommendation {
    /// Design in SPEC form.
    pub design: String,
    /// Reasons, one sentence each (from the rule's evaluation, not hand-written).
    pub why: Vec<String>,
    /// The design's constraint margins.
    pub margins: Vec<Margin>,
}

/// Time history of one engagement run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// Design SPEC of the run ("baseline", "6E", ...); matched against
    /// [`RunSummary::design`] / [`Recommendation::design`].
    pub label: String,
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// Inner ring speed per sample, rad/s.
    pub inner_speed_rad_s: Vec<f64>,
    /// Outer ring speed per sample, rad/s.
    pub outer_speed_rad_s: Vec<f64>,
    /// Outer ring angular acceleration per sample, rad/s².
    pub outer_accel_rad_s2: Vec<f64>,
    /// Normal contact force per sprag (outer index: slot 0–14), per sample, N: the force the
    /// strength check reads (see [`Trace::force`]).
    pub sprag_normal_force_n: Vec<Vec<f64>>,
    /// Which force `sprag_normal_force_n` is, in words (empty: not stated).
    #[serde(default)]
    pub force: String,
    /// Per sprag: the peak of that force as the engine recorded it over the whole run (every
    /// integration point, not only the samples above), N; empty if not given.
    #[serde(default)]
    pub sprag_peak_force_n: Vec<f64>,
    /// Type name per sprag slot ("baseline", "E", ...).
    pub sprag_types: Vec<String>,
    /// Whether each sprag slot holds a long sprag.
    pub sprag_long: Vec<bool>,
}

/// One published figure of the source study against the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceComparison {
    /// Quantity, e.g. "baseline engagement time".
    pub quantity: String,
    /// Value printed in the study, in `unit` (under the stated unit reading).
    pub study_value: f64,
    /// Model value, in `unit`, if computed.
    pub model_value: Option<f64>,
    /// Unit of both values.
    pub unit: String,
    /// Caveats (unit reading, known inconsistencies).
    pub note: String,
}

impl ReportInput {
    /// The evaluation rows on the Pareto front, in [`ReportInput::pareto`] order, skipping
    /// out-of-range and repeated indices.
    pub fn pareto_rows(&self) -> Vec<usize> {
        let mut seen = std::collections::BTreeSet::new();
        self.pareto
            .iter()
            .copied()
            .filter(|&i| i < self.evaluations.len() && seen.insert(i))
            .collect()
    }

    /// The indices in [`ReportInput::pareto`] that were out of range or repeated.
    pub fn bad_pareto_indices(&self) -> Vec<usize> {
        let mut seen = std::collections::BTreeSet::new();
        self.pareto
            .iter()
            .copied()
            .filter(|&i| i >= self.evaluations.len() || !seen.insert(i))
            .collect()
    }

    /// The SPEC of the recommended design, from the recommendation or the recommended run.
    pub fn recommended_design(&self) -> Option<&str> {
        self.recommendation
            .as_ref()
            .map(|r| r.design.as_str())
            .or(self.recommended.as_ref().map(|r| r.design.as_str()))
    }

    /// The short SPEC of the runner-up, the rule's pick among the feasible designs of another
    /// sprag type or count (from [`ReportInput::summary`]).
    pub fn runner_up(&self) -> Option<&str> {
        self.summary.recommended.as_ref()?.runner_up.as_deref()
    }

    /// The trace of the recommended design, if there is one.
    pub fn recommended_trace(&self) -> Option<&Trace> {
        let design = self.recommended_design()?;
        self.traces.iter().find(|t| t.label == design)
    }

    /// The trace of the baseline run, if there is one.
    pub fn baseline_trace(&self) -> Option<&Trace> {
        let design = self
            .baseline
            .as_ref()
            .map_or("baseline", |b| b.design.as_str());
        self.traces.iter().find(|t| t.label == design)
    }
}

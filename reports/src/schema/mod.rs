//! The output schema: the typed content of a run's `summary.json` ([`Summary`]: study,
//! strategy, recommendation, baseline, Pareto front, hypervolume, evaluation counts, rule,
//! robustness, sensitivity, manufacturing scatter and the analyses' search counts), owned here
//! once. The main job (`workflow::job`) fills it once; the report ([`crate::ReportInput`])
//! carries it and reads its sections from it, and `summary.json` is its serde form, so that
//! anyone reading `summary.json` can deserialise it back into these types. [`statics`] holds
//! the statics of a study's sprag types, which `optimize statics --json` prints and the
//! report's statics tables read.
//!
//! Units are SI unless a field's name or doc says otherwise; objectives are keyed by the
//! study's declared objective names, which carry their unit (`peak_accel_rad_s2`,
//! `engagement_time_s`, `max_speed_difference_rad_s`, …). A value that is absent or not finite
//! is `None` and written as `null`. The file's keys come out sorted alphabetically
//! ([`Summary::to_json_pretty`] goes through a `serde_json::Value`, whose maps are sorted),
//! whatever the order of the fields here.

pub mod statics;

use std::collections::BTreeMap;

use optimizer::rule::SelectionRule;
use optimizer::search::{Proposal, Termination};
use optimizer::study::UnitReading;
use optimizer::surrogate::Acquisition;
use serde::{Deserialize, Serialize};

/// `Some(v)` for a finite `v`, else `None` (written as `null`).
pub fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The whole of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The study's name.
    pub study: String,
    /// The study file, as given on the command line.
    pub study_file: String,
    /// The unit convention in words (SI inside, printed units per key).
    pub units: String,
    /// How the source study's engagement figures are read (`"rad"` or `"deg"`).
    pub unit_reading: UnitReading,
    /// The engine version of every simulation (part of the cache key).
    pub engine_version: String,
    /// The study's declared objectives (`[objectives] minimise`), in its order: the keys of
    /// every [`Objectives`] below, and the order of the hypervolume's reference point and of
    /// the sensitivity's objective lists.
    pub objectives: Vec<String>,
    /// The search strategy and its settings.
    pub strategy: StrategySummary,
    /// The recommendation (`None`: no feasible design).
    pub recommended: Option<Recommended>,
    /// The baseline design's result (`None`: the search did not hold it).
    pub baseline: Option<Baseline>,
    /// The strict Pareto front, in the search's order.
    pub pareto: Vec<ParetoEntry>,
    /// The front's hypervolume (`None`: no feasible design).
    pub hypervolume: Option<Hypervolume>,
    /// What the search did with its candidates.
    pub evaluations: EvaluationCounts,
    /// Why the search stopped (`{"reason": "exhausted"}`, `{"reason": "budget_reached",
    /// "budget": 40}`, …).
    pub termination: Termination,
    /// The study's selection rule, as parsed and checked against the objectives (its flat
    /// serde form: `kind`, the criterion's fields, `tie_break`, `tolerance_rel`, …).
    pub rule: SelectionRule,
    /// Global robustness of the recommendation (`None`: not run).
    pub robustness: Option<Robustness>,
    /// One-at-a-time sensitivity, one row per uncertain input (empty: not run).
    pub sensitivity: Vec<Sensitivity>,
    /// Manufacturing scatter of the recommendation and the runner-up (`None`: not run).
    pub scatter: Option<Scatter>,
    /// Searches and simulations of the analyses (robustness, sensitivity, scatter).
    pub analysis_searches: AnalysisSearches,
    /// Where the source study's published choice (`study.published_choice`) stands against
    /// the recommendation (absent: the study names none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub published_choice: Option<PublishedChoice>,
}

impl Summary {
    /// The summary as `summary.json` holds it: pretty-printed, keys sorted, no trailing newline.
    pub fn to_json_pretty(&self) -> serde_json::Result<String> {
        serde_json::to_string_pretty(&serde_json::to_value(self)?)
    }
}

/// The search strategy: its kind and, for the surrogate, its settings.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StrategySummary {
    /// Every candidate evaluated.
    Exhaustive,
    /// Surrogate-guided search.
    Surrogate {
        /// Evaluation budget (designs simulated at most).
        budget: usize,
        /// Designs of the initial batch.
        initial: usize,
        /// Designs proposed per iteration.
        batch: usize,
        /// Seed of the strategy's random choices.
        seed: u64,
        /// The acquisition (`ehvi` or `parego`).
        acquisition: Acquisition,
        /// How designs are proposed (`list`: scoring the candidate list; `encoding`:
        /// maximising over the problem's encoding).
        proposal: Proposal,
    },
}

/// The values of the study's declared objectives for one outcome, keyed by objective name
/// (each in the unit its name carries; `None`: the metric was not produced or not finite).
/// Written as a JSON object, `{"engagement_time_s": 0.027, "peak_accel_rad_s2": 2057.3}`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Objectives(pub BTreeMap<String, Option<f64>>);

impl Objectives {
    /// The value of objective `name` (`None`: not declared, not produced or not finite).
    pub fn value(&self, name: &str) -> Option<f64> {
        self.0.get(name).copied().flatten()
    }

    /// The values of `names`, in that order (`None` where [`Objectives::value`] is).
    pub fn values(&self, names: &[String]) -> Vec<Option<f64>> {
        names.iter().map(|n| self.value(n)).collect()
    }
}

/// The recommended design and its reasons.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recommended {
    /// Short SPEC ("9A").
    pub design: String,
    /// Explicit SPEC, every long slot named ("A@1,2,4,…").
    pub explicit: String,
    /// Long sprag types, in order.
    pub types: Vec<String>,
    /// Long slots (1-based).
    pub slots: Vec<usize>,
    /// Number of long sprags.
    pub long_count: usize,
    /// Objective values.
    pub objectives: Objectives,
    /// Every constraint's relative margin (≥ 0 ok; `None`: not finite), by constraint name.
    pub margins: BTreeMap<String, Option<f64>>,
    /// The `why` sentences.
    pub why: Vec<String>,
    /// The runner-up's short SPEC (the rule's pick among other types or counts).
    pub runner_up: Option<String>,
    /// Layout twins: same types and counts, identical results (short SPECs).
    pub equivalents: Vec<String>,
    /// Whether the recommendation lies on the strict Pareto front.
    pub on_strict_front: bool,
    /// The same rule applied to the strict front (`None`: it picks nothing).
    pub strict_front_pick: Option<StrictFrontPick>,
}

/// The source study's published choice against the rule's pick: its rank under the declared
/// rule and its distance to the pick in each objective, beside the model's resolution there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PublishedChoice {
    /// The SPEC as the study declares it ("6E").
    pub design: String,
    /// Explicit SPEC, every long slot named.
    pub explicit: String,
    /// Whether it is feasible under the study's constraints and was simulated.
    pub feasible: bool,
    /// Why not (the binding constraint or the failure), when it is not feasible.
    pub reason: Option<String>,
    /// The recommendation's short SPEC (the rule's pick, rank 1).
    pub pick: String,
    /// Feasible, simulated designs the ranks count among (the published choice included).
    pub ranked_among: usize,
    /// Its place (1-based) when the declared rule is applied again and again to the feasible
    /// designs, each pick removed (the rule's pick first); `None` when it is not feasible.
    pub rank_under_rule: Option<usize>,
    /// The strict answer beside it: the rule with its relative tolerance at zero, applied the
    /// same way to the feasible designs from the start (its first is the strict pick).
    pub rank_under_strict_rule: Option<usize>,
    /// Per objective, in the study's order.
    pub objectives: Vec<PublishedObjective>,
}

/// One objective of a [`PublishedChoice`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PublishedObjective {
    /// Objective key (`peak_accel_rad_s2`).
    pub objective: String,
    /// The published choice's value (`None`: not simulated or not finite).
    pub value: Option<f64>,
    /// The pick's value.
    pub pick_value: Option<f64>,
    /// `value / pick_value − 1` (fraction).
    pub relative_to_pick: Option<f64>,
    /// `(value − pick_value) / baseline value` (fraction of the baseline clutch's value: the
    /// scale the calibration's long-type residuals are on; `None` without a baseline).
    pub baseline_share_of_gap: Option<f64>,
    /// Feasible designs strictly better on this objective alone.
    pub strictly_better: usize,
    /// The model's resolution here: the largest |calibration residual| of this objective's
    /// change against the baseline among the long types of the two designs (fraction of the
    /// baseline value; `None`: no calibration sidecar or no such residual).
    pub calibration_residual: Option<f64>,
}

/// The rule's pick on the strict Pareto front, against the model's resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrictFrontPick {
    /// Short SPEC.
    pub design: String,
    /// Objective values.
    pub objectives: Objectives,
    /// The recommendation's difference from it per objective, % (`None`: not finite).
    pub difference_percent: BTreeMap<String, Option<f64>>,
    /// The engine's relative integration tolerance (dimensionless).
    pub engine_rtol: f64,
    /// The largest calibration residual (`None`: no calibration sidecar).
    pub calibration_residual_max: Option<ResidualMax>,
}

/// The largest relative residual of the calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualMax {
    /// |model / target − 1| (dimensionless).
    pub relative: f64,
    /// The calibrated quantity it belongs to.
    pub quantity: String,
}

/// The baseline design's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// Always "baseline".
    pub design: String,
    /// Objective values.
    pub objectives: Objectives,
    /// Whether it passes every constraint.
    pub feasible: bool,
}

/// One design of the strict Pareto front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParetoEntry {
    /// Short SPEC.
    pub design: String,
    /// Long sprag types, in order.
    pub types: Vec<String>,
    /// Long slots (1-based).
    pub slots: Vec<usize>,
    /// Objective values.
    pub objectives: Objectives,
}

/// The hypervolume of the front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hypervolume {
    /// Hypervolume, in the product of the objectives' units.
    pub value: f64,
    /// The reference point, in the objectives' units and order.
    pub reference_point: Vec<f64>,
    /// Whether the study declared the reference point (otherwise derived from the results).
    pub declared: bool,
}

/// What the search did with its candidates (numbers of designs).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EvaluationCounts {
    /// Candidates of the design space.
    pub candidates: usize,
    /// Simulated in this run.
    pub simulated: usize,
    /// Read from the cache.
    pub from_cache: usize,
    /// Skipped by the surrogate's screening.
    pub screened_by_surrogate: usize,
    /// Rejected by the static constraint screen.
    pub screened_by_constraints: usize,
    /// Simulated but violating a constraint.
    pub infeasible: usize,
    /// Simulations that failed.
    pub failed: usize,
}

/// Global robustness: the whole search re-run with the uncertain inputs drawn together.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robustness {
    /// The nominal recommendation's short SPEC.
    pub nominal: Option<String>,
    /// Valid samples (each a whole search).
    pub samples: usize,
    /// Samples asked for.
    pub requested: usize,
    /// Draws describing no valid clutch, drawn again.
    pub resampled: usize,
    /// Reasons of the resampled draws, with how often each came up.
    pub resample_reasons: BTreeMap<String, usize>,
    /// Share of samples recommending the nominal design (0–1; `None`: no samples).
    pub same_share: Option<f64>,
    /// The inputs drawn (dotted study keys).
    pub inputs: Vec<String>,
    /// Other answers, most frequent first.
    pub alternatives: Vec<RobustnessAlternative>,
    /// How the samples were drawn, in words.
    pub method: String,
}

/// Another answer of the robustness samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustnessAlternative {
    /// Short SPEC (`None`: no feasible design).
    pub design: Option<String>,
    /// Share of the samples (0–1; `None`: no samples).
    pub share: Option<f64>,
    /// Number of samples.
    pub count: usize,
    /// Another layout of the recommendation's sprag types and count (`None`: no design).
    pub same_types_and_count: Option<bool>,
}

impl RobustnessAlternative {
    /// The samples' answer: the design, or no feasible design.
    pub fn answer(&self) -> Answer {
        Answer::from_design(self.design.clone())
    }
}

/// One uncertain input at both ends of its range, the rest nominal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    /// Dotted study key.
    pub parameter: String,
    /// Unit of the values below (file units, from the key's suffix; empty: dimensionless).
    pub unit: String,
    /// Nominal value, in `unit`.
    pub nominal: f64,
    /// Low end of the range, in `unit`.
    pub low: f64,
    /// High end of the range, in `unit`.
    pub high: f64,
    /// Where the range comes from.
    pub source: String,
    /// A calibrated unknown (range = nominal ± spread) rather than an assumed input.
    pub calibrated: bool,
    /// The rule's answer at the low end.
    pub answer_at_low: Answer,
    /// The rule's answer at the high end.
    pub answer_at_high: Answer,
    /// The value nearest the nominal where the answer changes, in `unit` (`None`: none found).
    pub flips_at: Option<f64>,
    /// The answer beyond `flips_at` (`None`: no flip found).
    pub flips_to: Option<Answer>,
    /// The nominal recommendation's objectives at the low end, in the study's order.
    pub objectives_at_low: Option<Vec<f64>>,
    /// The nominal recommendation's objectives at the high end, in the study's order.
    pub objectives_at_high: Option<Vec<f64>>,
}

/// An analysis' answer under one setting of its inputs (a sensitivity end, the answer beyond a
/// flip): the rule's design, or why there is none. Written as an object tagged by `kind`:
/// `{"kind": "design", "design": "6E"}`, `{"kind": "no_feasible_design"}` or
/// `{"kind": "no_valid_clutch", "reason": "…"}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Answer {
    /// The rule picks this design.
    Design {
        /// Short SPEC ("6E").
        design: String,
    },
    /// The search found no feasible design.
    NoFeasibleDesign,
    /// The inputs describe no clutch (the search did not run).
    NoValidClutch {
        /// Why, as the model rejected the inputs.
        reason: String,
    },
}

impl Answer {
    /// The answer of a search that ran: the design's short SPEC, or `None` for no feasible
    /// design.
    pub fn from_design(design: Option<String>) -> Self {
        design.map_or(Answer::NoFeasibleDesign, |design| Answer::Design { design })
    }

    /// The design's short SPEC, if the answer is one.
    pub fn design(&self) -> Option<&str> {
        match self {
            Answer::Design { design } => Some(design),
            _ => None,
        }
    }

    /// The answer as a table cell or plot label: the SPEC, "no feasible design" or "no valid
    /// clutch" (the reason left out; [`Display`](std::fmt::Display) gives it).
    pub fn short(&self) -> String {
        match self {
            Answer::Design { design } => design.clone(),
            Answer::NoFeasibleDesign => "no feasible design".to_owned(),
            Answer::NoValidClutch { .. } => "no valid clutch".to_owned(),
        }
    }
}

impl std::fmt::Display for Answer {
    /// The answer in words, with the reason of a "no valid clutch".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Answer::NoValidClutch { reason } => write!(f, "no valid clutch ({reason})"),
            other => f.write_str(&other.short()),
        }
    }
}

/// Manufacturing scatter of the recommendation, with the runner-up's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scatter {
    /// The recommendation's scatter (its fields sit at the top level of `scatter`).
    #[serde(flatten)]
    pub recommended: ScatterEntry,
    /// Half-width of each long sprag's Δ scatter, mm.
    pub tolerance_mm: f64,
    /// How the builds were drawn, in words.
    pub distribution: String,
    /// The runner-up's scatter (`None`: no runner-up).
    pub runner_up: Option<ScatterEntry>,
}

/// The scatter of one design's builds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScatterEntry {
    /// Short SPEC.
    pub design: String,
    /// Builds simulated or attempted.
    pub builds: usize,
    /// Share of builds passing every constraint (0–1; `None`: no builds).
    pub pass_share: Option<f64>,
    /// The design's own values of the objectives, unscattered (as the search evaluated it),
    /// against which the builds' spread is read. Absent from files written before it was added.
    #[serde(default)]
    pub nominal: Objectives,
    /// Per objective name: percentiles of the builds' values.
    pub objectives: BTreeMap<String, Percentiles>,
    /// Constraints failed, with how many builds failed each.
    pub failures: BTreeMap<String, usize>,
}

/// Percentiles of one objective over the builds, in the objective's unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    /// 5th percentile (`None`: not finite).
    pub p5: Option<f64>,
    /// Median (`None`: not finite).
    pub p50: Option<f64>,
    /// 95th percentile (`None`: not finite).
    pub p95: Option<f64>,
    /// Number of builds that produced a value.
    pub values: usize,
    /// Those builds' values, ascending, in the objective's unit (the report's histogram); a
    /// value that is not finite is left out (JSON has no NaN). Absent from files written
    /// before it was added.
    #[serde(default)]
    pub build_values: Vec<f64>,
}

/// Searches and simulations of the analyses.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct AnalysisSearches {
    /// Whole searches run.
    pub searches: usize,
    /// Designs simulated by them.
    pub simulated: usize,
    /// Designs they read from the cache.
    pub from_cache: usize,
    /// Their simulations that failed (each counts as not feasible in its search; the run's
    /// warnings name the first of every search).
    #[serde(default)]
    pub failed_simulations: usize,
    /// Scatter builds simulated (buildable ones).
    pub scatter_builds_simulated: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn objectives(k: f64) -> Objectives {
        Objectives(
            [
                ("peak_accel_rad_s2".to_string(), Some(1400.0 + k)),
                ("engagement_time_s".to_string(), Some(0.02 * k)),
                ("max_speed_difference_rad_s".to_string(), None),
            ]
            .into(),
        )
    }

    fn entry(design: &str) -> ScatterEntry {
        ScatterEntry {
            design: design.into(),
            builds: 16,
            pass_share: Some(0.75),
            nominal: objectives(0.5),
            objectives: [(
                "peak_accel_rad_s2".to_string(),
                Percentiles {
                    p5: Some(1.0),
                    p50: None,
                    p95: Some(3.0),
                    values: 3,
                    build_values: vec![1.0, 2.5, 3.0],
                },
            )]
            .into(),
            failures: [("wear".to_string(), 4)].into(),
        }
    }

    fn sample() -> Summary {
        let rule: SelectionRule = serde_json::from_str(
            r#"{"kind": "lexicographic", "order": ["peak_accel_rad_s2"], "tolerance_rel": 0.02}"#,
        )
        .expect("a valid rule");
        Summary {
            study: "s".into(),
            study_file: "studies/s.toml".into(),
            units: "SI".into(),
            unit_reading: UnitReading::Rad,
            engine_version: "engine-3".into(),
            objectives: vec![
                "peak_accel_rad_s2".into(),
                "engagement_time_s".into(),
                "max_speed_difference_rad_s".into(),
            ],
            strategy: StrategySummary::Surrogate {
                budget: 40,
                initial: 8,
                batch: 4,
                seed: 7,
                acquisition: Acquisition::Parego,
                proposal: Proposal::Encoding,
            },
            recommended: Some(Recommended {
                design: "9A".into(),
                explicit: "A@1,2".into(),
                types: vec!["A".into()],
                slots: vec![1, 2],
                long_count: 2,
                objectives: objectives(1.0),
                margins: [("wear".to_string(), Some(0.1)), ("pce".to_string(), None)].into(),
                why: vec!["because".into()],
                runner_up: None,
                equivalents: vec!["A@2,3".into()],
                on_strict_front: false,
                strict_front_pick: Some(StrictFrontPick {
                    design: "A@2,3".into(),
                    objectives: objectives(2.0),
                    difference_percent: [("engagement_time_s".to_string(), Some(-0.5))].into(),
                    engine_rtol: 1e-6,
                    calibration_residual_max: Some(ResidualMax {
                        relative: 2e-4,
                        quantity: "response_time_s".into(),
                    }),
                }),
            }),
            baseline: Some(Baseline {
                design: "baseline".into(),
                objectives: objectives(3.0),
                feasible: true,
            }),
            pareto: vec![ParetoEntry {
                design: "9A".into(),
                types: vec!["A".into()],
                slots: vec![1, 2],
                objectives: objectives(1.0),
            }],
            hypervolume: Some(Hypervolume {
                value: 4.5,
                reference_point: vec![1.0, 2.0],
                declared: false,
            }),
            evaluations: EvaluationCounts {
                candidates: 10,
                simulated: 6,
                from_cache: 1,
                screened_by_surrogate: 1,
                screened_by_constraints: 2,
                infeasible: 1,
                failed: 0,
            },
            termination: Termination::BudgetReached { budget: 40 },
            rule,
            robustness: Some(Robustness {
                nominal: Some("9A".into()),
                samples: 8,
                requested: 9,
                resampled: 1,
                resample_reasons: [("no clutch".to_string(), 1)].into(),
                same_share: Some(0.5),
                inputs: vec!["constraints.friction_coefficient".into()],
                alternatives: vec![RobustnessAlternative {
                    design: None,
                    share: Some(0.5),
                    count: 4,
                    same_types_and_count: None,
                }],
                method: "m".into(),
            }),
            sensitivity: vec![Sensitivity {
                parameter: "constraints.friction_coefficient".into(),
                unit: String::new(),
                nominal: 0.1,
                low: 0.08,
                high: 0.11,
                source: "handbook".into(),
                calibrated: false,
                answer_at_low: Answer::Design {
                    design: "9A".into(),
                },
                answer_at_high: Answer::NoFeasibleDesign,
                flips_at: Some(0.105),
                flips_to: Some(Answer::NoValidClutch {
                    reason: "no installed gap".into(),
                }),
                objectives_at_low: Some(vec![1.0, 2.0]),
                objectives_at_high: None,
            }],
            scatter: Some(Scatter {
                recommended: entry("9A"),
                tolerance_mm: 0.0025,
                distribution: "uniform".into(),
                runner_up: Some(entry("9B")),
            }),
            analysis_searches: AnalysisSearches {
                searches: 3,
                simulated: 20,
                from_cache: 4,
                failed_simulations: 0,
                scatter_builds_simulated: 32,
            },
            published_choice: None,
        }
    }

    #[test]
    fn keys_are_sorted_and_absent_values_null() {
        let text = sample().to_json_pretty().unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
        let mut sorted = keys.clone();
        sorted.sort();
        assert_eq!(keys, sorted);
        // Top-level keys in the text's order are sorted too (not only in the parsed map).
        let first = text.find("\"analysis_searches\"").unwrap();
        let last = text.find("\"unit_reading\"").unwrap();
        assert!(first < last);
        assert_eq!(v["strategy"]["kind"], "surrogate");
        assert_eq!(v["strategy"]["acquisition"], "parego");
        assert_eq!(v["strategy"]["proposal"], "encoding");
        assert_eq!(v["termination"]["reason"], "budget_reached");
        assert_eq!(v["termination"]["budget"], 40);
        assert_eq!(v["unit_reading"], "rad");
        assert_eq!(v["rule"]["kind"], "lexicographic");
        assert_eq!(v["rule"]["order"][0], "peak_accel_rad_s2");
        // A declared objective beyond the three of the bundled study is keyed by its name.
        assert!(v["recommended"]["objectives"]["max_speed_difference_rad_s"].is_null());
        assert_eq!(v["recommended"]["objectives"]["peak_accel_rad_s2"], 1401.0);
        assert!(v["recommended"]["margins"]["pce"].is_null());
        assert_eq!(v["sensitivity"][0]["answer_at_low"]["kind"], "design");
        assert_eq!(v["sensitivity"][0]["answer_at_low"]["design"], "9A");
        assert_eq!(
            v["sensitivity"][0]["answer_at_high"],
            serde_json::json!({"kind": "no_feasible_design"})
        );
        assert_eq!(
            v["sensitivity"][0]["flips_to"]["reason"],
            "no installed gap"
        );
        assert_eq!(v["scatter"]["design"], "9A");
        assert_eq!(v["scatter"]["runner_up"]["design"], "9B");
        assert_eq!(v["scatter"]["nominal"]["peak_accel_rad_s2"], 1400.5);
        let build_values = &v["scatter"]["objectives"]["peak_accel_rad_s2"]["build_values"];
        assert_eq!(build_values[1], 2.5);
    }

    #[test]
    fn reads_back_as_written() {
        let summary = sample();
        let text = summary.to_json_pretty().unwrap();
        let back: Summary = serde_json::from_str(&text).unwrap();
        assert_eq!(back, summary);
        let o = &back.recommended.as_ref().unwrap().objectives;
        assert_eq!(o.value("peak_accel_rad_s2"), Some(1401.0));
        assert_eq!(o.value("max_speed_difference_rad_s"), None);
        let names = ["engagement_time_s".to_string(), "nope".to_string()];
        assert_eq!(o.values(&names), vec![Some(0.02), None]);
    }

    #[test]
    fn finite_drops_non_finite() {
        assert_eq!(finite(1.5), Some(1.5));
        assert_eq!(finite(f64::NAN), None);
        assert_eq!(finite(f64::INFINITY), None);
    }
}

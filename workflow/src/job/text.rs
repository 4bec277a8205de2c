//! The main job's words: the rule, values with their units, shares, the answers of the
//! analyses and what settled the rule's choice, as text; the metric and constraint names are
//! the report's ([`reports::labels`]).

use optimizer::clutch::problem::ClutchProblem;
use optimizer::rule::SelectionRule;

use crate::decision::Answer;

// The keys' words are the report's (`reports::labels`), so that a key reads alike in the `why`
// sentences and the report's tables and plots.
pub(super) use reports::labels::{constraint_label, metric_label};

/// The relative change from `old` to `new`, in percent with its sign.
pub(super) fn pct(new: f64, old: f64) -> String {
    format!("{:+.1} %", 100.0 * (new / old - 1.0))
}

/// The search strategy in words ("exhaustive: every candidate simulated", or the surrogate's
/// budget, batches and seed).
pub fn strategy_text(s: &reports::schema::StrategySummary) -> String {
    use reports::schema::StrategySummary;
    match s {
        StrategySummary::Exhaustive => {
            "exhaustive (every candidate of the design space; none skipped by a surrogate)"
                .to_string()
        }
        StrategySummary::Surrogate {
            budget,
            initial,
            batch,
            seed,
            ..
        } => format!(
            "surrogate-guided (at most {budget} simulations: {initial} in the initial batch, then {batch} per iteration; seed {seed})"
        ),
    }
}

/// The rule in words.
pub fn rule_text(rule: &SelectionRule) -> String {
    use optimizer::rule::{Criterion, Prefer};
    let ties: Vec<String> = rule
        .tie_break
        .iter()
        .map(|t| {
            format!(
                "{} {}",
                match t.prefer {
                    Prefer::Min => "lowest",
                    Prefer::Max => "highest",
                },
                metric_label(&t.metric)
            )
        })
        .collect();
    let crit = match &rule.criterion {
        Criterion::Lexicographic {
            order,
            tolerance_rel,
        } => format!(
            "lexicographic: {}, each within {:.1} % of the best before the next decides",
            order
                .iter()
                .map(|o| metric_label(o))
                .collect::<Vec<_>>()
                .join(", then "),
            100.0 * tolerance_rel
        ),
        Criterion::WeightedSum { weights, normalise } => format!(
            "weighted sum of the normalised objectives ({}; normalised {})",
            weights
                .iter()
                .map(|(k, w)| format!("{} × {w}", metric_label(k)))
                .collect::<Vec<_>>()
                .join(", "),
            format!("{normalise:?}").to_lowercase()
        ),
        Criterion::Knee => "the knee of the Pareto front".to_string(),
        Criterion::MinObjective { objective } => {
            format!("the lowest {}", metric_label(objective))
        }
    };
    if ties.is_empty() {
        crit
    } else {
        format!("{crit}; ties go to the {}", ties.join(", then the "))
    }
}

/// `s` with its first letter upper-case.
pub(super) fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

/// A metric value with its unit.
pub(super) fn value_text(name: &str, v: f64) -> String {
    if name.ends_with("_rad_s2") {
        format!("{v:.1} rad/s²")
    } else if name.ends_with("_rad_s") {
        format!("{v:.2} rad/s")
    } else if name.ends_with("_s") {
        format!("{:.3} ms", v * 1e3)
    } else {
        fmt_value(v)
    }
}

/// A number with 4 significant digits.
pub(super) fn fmt_value(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

/// `n` of `of` as a percentage text.
pub(super) fn share_text(n: usize, of: usize) -> String {
    if of == 0 {
        "n/a".into()
    } else {
        format!("{:.0} %", 100.0 * n as f64 / of as f64)
    }
}

/// What settled the rule's choice, as a sentence.
pub(super) fn decision_sentence(d: &optimizer::rule::Decision, next: Option<&str>) -> String {
    use optimizer::rule::{Decision, Prefer};
    let next = next.unwrap_or("the next candidate");
    match d {
        Decision::OnlyCandidate => {
            "It was the only candidate within the rule's tolerance of the front.".into()
        }
        Decision::Score => format!("It scores best under the rule's criterion; {next} is next."),
        Decision::LexicographicStage { objective } => format!(
            "{next}, the next candidate, drops out on {}.",
            metric_label(objective)
        ),
        Decision::TieBreak {
            metric,
            prefer,
            chosen_value,
            runner_up_value,
        } => format!(
            "The candidates left are within the tolerance of each other; the tie-break on {} ({} preferred) decides: {} against {} for {next}.",
            metric_label(metric),
            match prefer {
                Prefer::Min => "lower",
                Prefer::Max => "higher",
            },
            chosen_value.map(fmt_value).unwrap_or_else(|| "n/a".into()),
            runner_up_value
                .map(fmt_value)
                .unwrap_or_else(|| "n/a".into()),
        ),
        Decision::LowestId => format!(
            "It and {next} are tied under the rule (each criterion within its tolerance, every tie-break equal); the first in the candidate list is reported."
        ),
    }
}

/// An analysis' answer as summary.json and the report carry it (the design as a short SPEC);
/// its [`short`](reports::schema::Answer::short) form words table cells and lists.
pub(super) fn answer(problem: &ClutchProblem, a: &Answer) -> reports::schema::Answer {
    match a {
        Answer::Design(d) => reports::schema::Answer::Design {
            design: problem.short_spec(d),
        },
        Answer::NoFeasible => reports::schema::Answer::NoFeasibleDesign,
        Answer::Invalid(reason) => reports::schema::Answer::NoValidClutch {
            reason: reason.clone(),
        },
    }
}

/// `n` of `of` as a fraction (NaN when `of` is 0).
pub(super) fn share(n: usize, of: usize) -> f64 {
    if of > 0 {
        n as f64 / of as f64
    } else {
        f64::NAN
    }
}

//! The source study's published choice against the rule's pick (summary.json's
//! `published_choice`): its rank under the declared rule and with zero tolerance, and per
//! objective its distance to the pick beside the model's resolution there (the calibration's
//! residual on that objective for the two designs' long types). Shown in the section of the
//! source study's designs and as one row of the verdict.

use super::*;
use crate::doc::{Span, strong};
use crate::schema::{PublishedChoice, PublishedObjective};

/// Whether a gap (fraction of the baseline value) is within the calibration's residual.
fn within(o: &PublishedObjective) -> Option<bool> {
    Some(o.baseline_share_of_gap?.abs() <= o.calibration_residual?)
}

/// 1st, 2nd, 3rd, 4th, …, 11th, 12th, 13th, 21st, …
fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

/// "31st of 60 under the rule (24th with its tolerance at zero)", or why there is no rank.
fn rank_words(p: &PublishedChoice) -> String {
    match (p.rank_under_rule, p.rank_under_strict_rule) {
        (Some(r), Some(s)) if r == s => {
            format!("{} of {} under the rule", ordinal(r), p.ranked_among)
        }
        (Some(r), Some(s)) => format!(
            "{} of {} under the rule ({} with its tolerance at zero)",
            ordinal(r),
            p.ranked_among,
            ordinal(s)
        ),
        (Some(r), None) => format!("{} of {} under the rule", ordinal(r), p.ranked_among),
        _ => format!(
            "not ranked: {}",
            p.reason
                .as_deref()
                .unwrap_or("not a feasible, simulated design")
        ),
    }
}

/// The blocks of the section on the source study's designs: a paragraph and a table, or
/// nothing when the study names no published choice.
pub(super) fn published_blocks(input: &ReportInput) -> Vec<Block> {
    let Some(p) = &input.summary.published_choice else {
        return Vec::new();
    };
    let mut blocks = vec![Block::Para(vec![
        t("The source study's published choice, "),
        strong(p.design.clone()),
        t(format!(
            " ({}), against the rule's pick {}: {}. The rank is the place at which the rule \
             would choose it if the designs it prefers were removed one by one (the pick \
             first). The model's resolution is the calibration's largest residual on that \
             objective's change against the baseline among the two designs' long types, in \
             the same unit as the gap: a fraction of the baseline clutch's value. A residual \
             the two types share moves both designs alike, so a gap within it means that the \
             calibration does not confirm the ranking, not that the ranking is wrong.",
            p.explicit,
            p.pick,
            rank_words(p)
        )),
    ])];
    blocks.push(table(
        Some("The published choice against the pick, per objective"),
        &[
            "objective",
            "published",
            "pick",
            "vs pick",
            "gap, share of the baseline",
            "model's resolution",
            "designs strictly better",
        ],
        p.objectives
            .iter()
            .map(|o| {
                let unit = crate::labels::unit_of_key(&o.objective);
                let label = format!("{} [{unit}]", crate::labels::metric_label(&o.objective));
                let value = |v: Option<f64>| v.map_or_else(|| NA.to_owned(), fmt::sig);
                let resolution = match (o.calibration_residual, within(o)) {
                    (Some(c), Some(true)) => format!("{}: the gap is within it", fmt::pct(c)),
                    (Some(c), Some(false)) => format!("{}: the gap is beyond it", fmt::pct(c)),
                    (Some(c), None) => fmt::pct(c),
                    (None, _) => NA.to_owned(),
                };
                vec![
                    label.into(),
                    value(o.value).into(),
                    value(o.pick_value).into(),
                    fmt::signed_pct(o.relative_to_pick).into(),
                    fmt::signed_pct(o.baseline_share_of_gap).into(),
                    resolution.into(),
                    o.strictly_better.to_string().into(),
                ]
            })
            .collect(),
    ));
    blocks
}

/// The verdict's row on the published choice (`None`: the study names none).
pub(super) fn published_row_text(input: &ReportInput) -> Option<Vec<Span>> {
    let p = input.summary.published_choice.as_ref()?;
    let mut text = vec![strong(p.design.clone()), t(format!(": {}", rank_words(p)))];
    let gaps: Vec<String> = p
        .objectives
        .iter()
        .filter_map(|o| {
            let rel = o.relative_to_pick?;
            // The resolution is compared with the gap as a share of the baseline's value
            // (the calibration's unit), so that share is said beside it.
            let resolution = match (within(o), o.baseline_share_of_gap, o.calibration_residual) {
                (Some(inside), Some(share), Some(c)) => format!(
                    " ({} of the baseline's value, {} the model's resolution of {})",
                    fmt::signed_pct(Some(share)),
                    if inside { "within" } else { "beyond" },
                    fmt::pct(c)
                ),
                _ => String::new(),
            };
            Some(format!(
                "{} {}{resolution}",
                crate::labels::metric_label(&o.objective),
                fmt::signed_pct(Some(rel))
            ))
        })
        .collect();
    if !gaps.is_empty() {
        text.push(t(format!("; against {}: {}.", p.pick, gaps.join("; "))));
    } else {
        text.push(t("."));
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row_text(input: &ReportInput) -> String {
        published_row_text(input)
            .expect("the example names a published choice")
            .iter()
            .map(|s| match s {
                Span::Text(x) | Span::Code(x) | Span::Strong(x) | Span::Link(x, _) => x.as_str(),
            })
            .collect()
    }

    #[test]
    fn the_verdict_judges_the_gap_as_a_share_of_the_baseline_and_says_so() {
        let mut input = ReportInput::example();
        let p = input.summary.published_choice.as_mut().unwrap();
        let peak = &mut p.objectives[0];
        // A gap of 30 % against the pick that is 4 % of the baseline's value lies within a
        // residual of 10 %: the share decides, and both figures are printed.
        peak.relative_to_pick = Some(0.30);
        peak.baseline_share_of_gap = Some(0.04);
        peak.calibration_residual = Some(0.10);
        let text = row_text(&input);
        assert!(
            text.contains(
                "+30.0 % (+4.0 % of the baseline's value, within the model's resolution of 10.0 %)"
            ),
            "{text}"
        );
        let peak = &mut input.summary.published_choice.as_mut().unwrap().objectives[0];
        peak.baseline_share_of_gap = Some(0.12);
        let text = row_text(&input);
        assert!(
            text.contains("beyond the model's resolution of 10.0 %"),
            "{text}"
        );
        // Without a residual nothing is judged.
        let peak = &mut input.summary.published_choice.as_mut().unwrap().objectives[0];
        peak.calibration_residual = None;
        assert!(
            !row_text(&input).contains("+30.0 % ("),
            "{}",
            row_text(&input)
        );
    }
}

//! The comparison of the model with the source study's published baseline values.

use super::*;

pub(super) fn reference_section(input: &ReportInput) -> Block {
    if input.reference.is_empty() {
        return section(
            "reference",
            "Comparison with the source study's published baseline",
            vec![Block::Para(vec![t("No reference figures were given.")])],
        );
    }
    let rows = input
        .reference
        .iter()
        .map(|r| {
            vec![
                r.quantity.clone().into(),
                fmt::sig_trim(r.study_value, 6).into(),
                r.model_value
                    .map_or_else(|| NA.to_owned(), |v| fmt::sig_trim(v, 6))
                    .into(),
                fmt::signed_pct_with(
                    r.model_value
                        .and_then(|m| fmt::rel_change(r.study_value, m)),
                    2,
                )
                .into(),
                r.unit.clone().into(),
                r.note.clone().into(),
            ]
        })
        .collect();
    section(
        "reference",
        "Comparison with the source study's published baseline",
        vec![
            Block::Para(vec![t(format!(
                "The source study's published baseline figures against the model's, under the \
                 unit reading stated above ({}). Difference = (model − study) / study.",
                input.study.unit_reading
            ))]),
            table(
                None,
                &["quantity", "study", "model", "difference", "unit", "note"],
                rows,
            ),
        ],
    )
}

//! Search strategies, compared for real: the bundled study (its own strategy is exhaustive)
//! against a copy whose own strategy is the surrogate (`search.strategy = "surrogate"`, seed 1).
//!
//! * The study's declared strategy is the one that runs: the surrogate study's summary says
//!   `surrogate`, and it gives exactly what the command-line override `--strategy surrogate
//!   --seed 1` gives on the exhaustive study (front, recommendation, evaluation counts), so
//!   the declaration and the override are one path.
//! * The surrogate search recommends the same long type and count as exhaustive enumeration,
//!   reports only simulated designs on its front (their objectives are the exhaustive run's,
//!   bit for bit), and simulates fewer designs.

use std::collections::BTreeMap;

use crate::common::*;

fn recommended(s: &reports::schema::Summary) -> (String, Vec<String>, usize) {
    let r = s.recommended.as_ref().expect("a recommendation");
    (r.design.clone(), r.types.clone(), r.long_count)
}

/// The strategy's kind and, for the surrogate, its seed.
fn strategy(s: &reports::schema::Summary) -> (&'static str, Option<u64>) {
    match s.strategy {
        reports::schema::StrategySummary::Exhaustive => ("exhaustive", None),
        reports::schema::StrategySummary::Surrogate { seed, .. } => ("surrogate", Some(seed)),
    }
}

#[test]
fn surrogate_study_against_exhaustive() {
    let dir = work_dir("strategies");
    let declared: toml::Table = study_text().parse().unwrap();
    assert_eq!(
        declared["search"]["strategy"].as_str(),
        Some("exhaustive"),
        "the bundled study's own strategy (the surrogate copy below changes exactly this)"
    );
    // The analyses are off in all three runs (they re-run the search dozens of times and are
    // tested on their own); what is compared here is the search.
    let exhaustive_study = write_study(&dir, "exhaustive.toml", &search_only_text());
    let surrogate_text =
        search_only_text().replacen("strategy = \"exhaustive\"", "strategy = \"surrogate\"", 1);
    let surrogate_declared: toml::Table = surrogate_text.parse().unwrap();
    assert_eq!(
        surrogate_declared["search"]["strategy"].as_str(),
        Some("surrogate")
    );
    assert_eq!(surrogate_declared["search"]["seed"].as_integer(), Some(1));
    let surrogate_study = write_study(&dir, "surrogate.toml", &surrogate_text);

    // The surrogate study with its own strategy (no override).
    let (a, out_a) = main_job(
        &dir,
        &surrogate_study,
        "own-surrogate",
        &dir.join("cache-own"),
        &["--quiet"],
    );
    a.expect_code(0);
    // The bundled study, exhaustive (its own strategy, stated explicitly).
    let (b, out_b) = main_job(
        &dir,
        &exhaustive_study,
        "exhaustive",
        &dir.join("cache-exhaustive"),
        &["--quiet", "--strategy", "exhaustive"],
    );
    b.expect_code(0);
    // The bundled study with the surrogate by override.
    let (c, out_c) = main_job(
        &dir,
        &exhaustive_study,
        "surrogate",
        &dir.join("cache-surrogate"),
        &["--quiet", "--strategy", "surrogate", "--seed", "1"],
    );
    c.expect_code(0);
    let (sa, sb, sc) = (summary(&out_a), summary(&out_b), summary(&out_c));

    assert_eq!(strategy(&sb), ("exhaustive", None));
    assert_eq!(strategy(&sa), ("surrogate", Some(1)));
    assert_eq!(strategy(&sc), ("surrogate", Some(1)));

    // The study's declared surrogate is the override's surrogate.
    let names = declared_objectives(&study());
    let (ta, tc) = (typed_summary(&out_a), typed_summary(&out_c));
    assert_eq!(front_set(&ta, &names), front_set(&tc, &names), "same front");
    assert_eq!(recommended(&sa), recommended(&sc), "same recommendation");
    assert_eq!(
        sa.recommended.as_ref().map(|r| &r.objectives),
        sc.recommended.as_ref().map(|r| &r.objectives),
        "same recommended objectives"
    );
    assert_eq!(sa.evaluations, sc.evaluations, "same evaluation counts");
    assert_eq!(
        sb.evaluations.screened_by_surrogate as u64, 0,
        "exhaustive skips nothing"
    );

    // The surrogate search.
    let (ed, et, en) = recommended(&sb);
    let (sd, st, sn) = recommended(&sc);
    eprintln!(
        "exhaustive: {ed}, {} simulated; surrogate (seed 1): {sd}, {} simulated, {} screened by the surrogate, termination {:?}",
        sb.evaluations.simulated as u64,
        sc.evaluations.simulated as u64,
        sc.evaluations.screened_by_surrogate as u64,
        sc.termination
    );
    assert_eq!(
        (&st, sn),
        (&et, en),
        "surrogate: same type(s) and long count"
    );
    assert!(
        (sc.evaluations.simulated as u64) < sb.evaluations.simulated as u64,
        "the surrogate saves simulations"
    );
    assert_eq!(
        sc.evaluations.simulated as u64 + sc.evaluations.screened_by_surrogate as u64,
        sb.evaluations.simulated as u64,
        "every unscreened candidate is either simulated or skipped by the surrogate"
    );
    // Its front holds simulated results only: every point has the exhaustive run's exact
    // objective values for that design (no predictions), and it is a subset of the
    // evaluations it made.
    let exhaustive_rows = Csv::read(&out_b.join("evaluations.csv"));
    let truth: BTreeMap<&str, [u64; 2]> = exhaustive_rows
        .column("design")
        .into_iter()
        .zip(
            exhaustive_rows
                .column("peak_accel_rad_s2")
                .into_iter()
                .zip(exhaustive_rows.column("engagement_time_s")),
        )
        .filter(|(_, (p, _))| !p.is_empty())
        .map(|(d, (p, e))| {
            (
                d,
                [
                    p.parse::<f64>().unwrap().to_bits(),
                    e.parse::<f64>().unwrap().to_bits(),
                ],
            )
        })
        .collect();
    let surrogate_rows = Csv::read(&out_c.join("evaluations.csv"));
    let sources: BTreeMap<&str, &str> = surrogate_rows
        .column("design")
        .into_iter()
        .zip(surrogate_rows.column("source"))
        .collect();
    for (d, bits) in front_set(&tc, &names) {
        assert_eq!(
            truth.get(d.as_str()),
            Some(&[bits[0], bits[1]]),
            "surrogate front point {d} has its simulated objectives"
        );
        assert_eq!(
            sources.get(d.as_str()),
            Some(&"simulated"),
            "{d} was simulated"
        );
    }
    let rec_bits: Vec<u64> = objectives(
        &tc.recommended
            .as_ref()
            .expect("a recommendation")
            .objectives,
        &names,
    )
    .into_iter()
    .map(f64::to_bits)
    .collect();
    assert_eq!(truth.get(sd.as_str()), Some(&[rec_bits[0], rec_bits[1]]));
}

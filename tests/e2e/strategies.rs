//! Search strategies agree: `--strategy exhaustive` and the study's own strategy give the same
//! front (designs and objective values, bit for bit) and the same recommendation; the surrogate
//! search (`--strategy surrogate --seed 1`) recommends the same long type and count, reports
//! only simulated designs on its front, and simulates fewer designs than exhaustive enumeration.

mod common;

use std::collections::BTreeMap;

use common::*;

fn recommended(s: &serde_json::Value) -> (String, serde_json::Value, u64) {
    let r = &s["recommended"];
    (
        r["design"].as_str().expect("a recommendation").to_string(),
        r["types"].clone(),
        r["long_count"].as_u64().expect("long_count"),
    )
}

#[test]
fn exhaustive_and_study_strategy_agree_and_surrogate_finds_the_same_type_and_count() {
    let dir = work_dir("strategies");
    let declared: toml::Table = study_text().parse().unwrap();
    let own = declared["search"]["strategy"].as_str().unwrap().to_string();

    let (a, out_a) = main_job(&dir, &study(), "own", &dir.join("cache-own"), &["--quiet"]);
    a.expect_code(0);
    let (b, out_b) = main_job(
        &dir,
        &study(),
        "exhaustive",
        &dir.join("cache-exhaustive"),
        &["--quiet", "--strategy", "exhaustive"],
    );
    b.expect_code(0);
    let (c, out_c) = main_job(
        &dir,
        &study(),
        "surrogate",
        &dir.join("cache-surrogate"),
        &["--quiet", "--strategy", "surrogate", "--seed", "1"],
    );
    c.expect_code(0);
    let (sa, sb, sc) = (summary(&out_a), summary(&out_b), summary(&out_c));

    assert_eq!(sb["strategy"]["kind"].as_str(), Some("exhaustive"));
    assert_eq!(sa["strategy"]["kind"].as_str(), Some(own.as_str()));
    assert_eq!(sc["strategy"]["kind"].as_str(), Some("surrogate"));
    assert_eq!(sc["strategy"]["seed"].as_u64(), Some(1));

    // Exhaustive vs the study's strategy.
    assert_eq!(front_set(&sa), front_set(&sb), "same front");
    assert_eq!(recommended(&sa), recommended(&sb), "same recommendation");
    assert_eq!(
        sa["recommended"]["objectives"], sb["recommended"]["objectives"],
        "same recommended objectives"
    );
    assert_eq!(
        count(&sb, "screened_by_surrogate"),
        0,
        "exhaustive skips nothing"
    );

    // The surrogate search.
    let (ed, et, en) = recommended(&sb);
    let (sd, st, sn) = recommended(&sc);
    eprintln!(
        "exhaustive: {ed}, {} simulated; surrogate (seed 1): {sd}, {} simulated, {} screened by the surrogate, termination {}",
        count(&sb, "simulated"),
        count(&sc, "simulated"),
        count(&sc, "screened_by_surrogate"),
        sc["termination"]
    );
    assert_eq!(
        (&st, sn),
        (&et, en),
        "surrogate: same type(s) and long count"
    );
    assert!(
        count(&sc, "simulated") < count(&sb, "simulated"),
        "the surrogate saves simulations"
    );
    assert_eq!(
        count(&sc, "simulated") + count(&sc, "screened_by_surrogate"),
        count(&sb, "simulated"),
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
    for (d, bits) in front_set(&sc) {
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
    let rec_bits = objectives(&sc["recommended"]).map(f64::to_bits);
    assert_eq!(truth.get(sd.as_str()), Some(&[rec_bits[0], rec_bits[1]]));
}

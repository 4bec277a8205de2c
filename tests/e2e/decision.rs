//! The recommendation an engineer can defend: global robustness, sensitivity and the decision
//! shown honestly, on copies of the bundled study whose `[uncertainty]` section is replaced.
//!
//! * One assumption (the required engagement torque) with a range wide enough to change the
//!   answer: the sensitivity table names it with the value where the recommendation flips, and
//!   the main job run with the torque set just inside and just beyond that value recommends
//!   what the table says (the nominal design, then the other answer); robustness counts the
//!   samples that keep the recommendation and gives every alternative its share.
//! * One assumption with a range too narrow to change anything: 100 % of the samples keep the
//!   recommendation, with the sample count, and nothing flips.
//! * Nothing here names an expected design: every check compares the tool with itself (the
//!   declared rule re-run by the main job) or with the summary's own numbers.

use std::path::{Path, PathBuf};

use reports::schema::{Answer, Summary};

use crate::common::*;

const SAMPLES: usize = 6;
const STEPS: usize = 4;

/// The bundled study with its own `[uncertainty]` section replaced by `uncertainty` (no
/// manufacturing scatter), `samples` robustness samples and no perturbation of the calibrated
/// unknowns (spread 0), so that the one assumption given is the only input that moves.
fn study_with(dir: &Path, file: &str, samples: usize, uncertainty: &str, extra: &str) -> PathBuf {
    let text = study_text();
    let cut = text
        .find("\n[uncertainty]")
        .expect("the bundled study has an [uncertainty] section");
    // The required torque declared at the value in effect (the bundled study leaves it to the
    // ring equations), so it can be an assumption with a range and be set by `extra`.
    let mut text = with_required_torque(&text[..cut], required_torque(dir, &study()));
    text = replace_key(
        &text,
        "robustness_samples",
        &format!("robustness_samples = {samples}"),
    );
    text = replace_key(&text, "robustness_spread", "robustness_spread = 0.0");
    for (key, line) in extra
        .lines()
        .filter_map(|l| Some((l.split_once('=')?.0.trim(), l)))
    {
        text = replace_key(&text, key, line);
    }
    text.push_str(&format!(
        "\n[uncertainty]\nbisection_steps = {STEPS}\n{uncertainty}\n"
    ));
    write_study(dir, file, &text)
}

/// The required engagement torque in effect for the bundled study (N·m).
fn treq_nominal(dir: &Path) -> f64 {
    required_torque(dir, &study())
}

fn run_ok(dir: &Path, study: &Path, tag: &str, cache: &Path) -> Summary {
    let (run, out) = main_job(dir, study, tag, cache, &["--quiet"]);
    assert!(
        run.code == Some(0) || run.code == Some(1),
        "main job on {tag}: {:?}\n{}",
        run.code,
        run.stderr
    );
    summary(&out)
}

/// The recommended SPEC, `None` when nothing feasible was found.
fn recommended(s: &Summary) -> Option<String> {
    s.recommended.as_ref().map(|r| r.design.clone())
}

#[test]
fn an_assumption_that_flips_the_answer_is_named_with_its_flip_value() {
    let dir = work_dir("decision_flip");
    let cache = dir.join("cache");
    let nominal = treq_nominal(&dir);
    let high = 200.0;
    let unc = format!(
        "[[uncertainty.assumption]]\nkey = \"constraints.required_engagement_torque_n_m\"\nlow = {nominal:?}\nhigh = {high:?}\nsource = \"test range\"\n"
    );
    let study = study_with(&dir, "flip.toml", SAMPLES, &unc, "");
    let s = run_ok(&dir, &study, "flip", &cache);
    let rec = recommended(&s).expect("the bundled study has a recommendation");

    let sens = &s.sensitivity;
    assert_eq!(sens.len(), 1, "{sens:#?}");
    let row = &sens[0];
    assert_eq!(row.parameter, "constraints.required_engagement_torque_n_m");
    assert_eq!(row.unit, "N·m");
    assert_eq!(row.nominal, nominal);
    assert_eq!(row.answer_at_low.design(), Some(rec.as_str()));
    assert_ne!(
        row.answer_at_high.design(),
        Some(rec.as_str()),
        "no clutch carries {high} N·m the same way: {row:#?}"
    );
    let flip = row
        .flips_at
        .unwrap_or_else(|| panic!("a flip value: {row:#?}"));
    assert!(nominal < flip && flip < high, "{flip}");

    // The main job with the torque just inside and just beyond the flip: the final bisection
    // bracket is (high − nominal) / 2^steps wide, centred on flips_at.
    let half = (high - nominal) / f64::from(1u32 << STEPS) / 2.0;
    let at = |t: f64, tag: &str| {
        let study = study_with(
            &dir,
            &format!("{tag}.toml"),
            0,
            "",
            &format!("required_engagement_torque_n_m = {t:?}"),
        );
        recommended(&run_ok(&dir, &study, tag, &cache))
    };
    assert_eq!(at(flip - half, "inside").as_deref(), Some(rec.as_str()));
    let beyond = at(flip + half, "beyond");
    let flips_to = row.flips_to.as_ref().expect("flips_to");
    match &beyond {
        Some(d) => assert_eq!(flips_to.design(), Some(d.as_str()), "{flips_to:?}"),
        None => assert_eq!(flips_to, &Answer::NoFeasibleDesign),
    }

    // Robustness: the torque drawn over the range; every sample accounted for.
    let r = s.robustness.as_ref().expect("robustness assessed");
    assert_eq!(r.samples, SAMPLES, "{r:#?}");
    assert_eq!(r.requested, SAMPLES);
    let same = r.same_share.expect("a share of valid samples");
    let alts = &r.alternatives;
    let alt_total: f64 = alts.iter().map(|a| a.share.unwrap()).sum();
    assert!((same + alt_total - 1.0).abs() < 1e-9, "{r:#?}");
    // Uniform draws over [nominal, 200] N·m: the flip is at `flip`, so a sample beyond it is
    // all but certain with these many samples unless the flip is near the top.
    if (high - flip) / (high - nominal) > 0.5 {
        assert!(same < 1.0 && !alts.is_empty(), "{r:#?}");
    }
    for a in alts {
        assert_ne!(a.design.as_deref(), Some(rec.as_str()));
        assert!(a.share.unwrap() > 0.0);
    }

    // The decision shown honestly.
    let d = s.recommended.as_ref().expect("a recommendation");
    let strict = d.strict_front_pick.as_ref().expect("strict_front_pick");
    assert!(
        s.pareto.iter().any(|p| p.design == strict.design),
        "the strict pick is on the front"
    );
    for n in declared_objectives(&study) {
        let x = d.objectives.value(&n).unwrap();
        let y = strict.objectives.value(&n).unwrap();
        let pct = strict.difference_percent[&n].unwrap();
        assert!((pct - 100.0 * (x / y - 1.0)).abs() < 1e-9, "{n}");
    }
    if let Some(runner) = d.runner_up.as_deref() {
        let spec = |design: &str| -> (Vec<String>, u64) {
            let v = simulate_json(&dir, &study, design);
            (v.types, v.slots.len() as u64)
        };
        assert_ne!(
            spec(runner),
            spec(&rec),
            "the runner-up differs in type or count"
        );
    }
    for w in &d.why {
        assert!(
            !w.contains("LowestId") && !w.contains("Decided by") && !w.contains("TieBreak"),
            "{w}"
        );
    }
}

#[test]
fn an_assumption_that_changes_nothing_keeps_the_answer_in_every_sample() {
    let dir = work_dir("decision_steady");
    let cache = dir.join("cache");
    let t: toml::Table = study_text().parse().unwrap();
    let mu = t["constraints"]["friction_coefficient"].as_float().unwrap();
    let unc = format!(
        "[[uncertainty.assumption]]\nkey = \"constraints.friction_coefficient\"\nlow = {:?}\nhigh = {:?}\n",
        mu * (1.0 - 1e-9),
        mu * (1.0 + 1e-9)
    );
    let study = study_with(&dir, "steady.toml", SAMPLES, &unc, "");
    let s = run_ok(&dir, &study, "steady", &cache);
    let rec = recommended(&s).expect("a recommendation");
    let r = s.robustness.as_ref().expect("robustness assessed");
    assert_eq!(r.samples, SAMPLES, "{r:#?}");
    assert_eq!(r.same_share, Some(1.0), "{r:#?}");
    assert!(r.alternatives.is_empty());
    let row = &s.sensitivity[0];
    assert_eq!(row.answer_at_low.design(), Some(rec.as_str()));
    assert_eq!(row.answer_at_high.design(), Some(rec.as_str()));
    assert!(row.flips_at.is_none(), "{row:#?}");
    let line = s
        .recommended
        .as_ref()
        .expect("a recommendation")
        .why
        .iter()
        .find(|w| w.starts_with("Robustness:"))
        .expect("a robustness sentence");
    assert!(
        line.contains(&format!("in {SAMPLES} of {SAMPLES} samples (100 %)")),
        "{line}"
    );
}

/// Simulations that fail inside an analysis search are counted and named, not dropped: the
/// solver's step budget as an assumption whose low end (20 steps) fails every run, so that
/// end's search finds nothing feasible, `analysis_searches.failed_simulations` counts the
/// failures, a warning names the inputs and the first failed design, and the report says so.
#[test]
fn failed_simulations_in_an_analysis_search_are_counted_and_named() {
    let dir = work_dir("analysis_failures");
    let study = study_with(
        &dir,
        "budget.toml",
        0,
        // The key left at its default (the study has no [solver]): its integral ends must be
        // set as integers, or the setup rejects them as floats.
        "[[uncertainty.assumption]]\nkey = \"solver.max_steps\"\nlow = 20\nhigh = 200000\nsource = \"test: a budget too small to engage\"\n",
        "",
    );
    let (run, out) = main_job(&dir, &study, "out", &dir.join("cache"), &["--quiet"]);
    run.expect_code(0);
    let s = typed_summary(&out);
    let row = s
        .sensitivity
        .iter()
        .find(|r| r.parameter == "solver.max_steps")
        .expect("the assumption has a sensitivity row");
    assert_eq!(row.answer_at_low, Answer::NoFeasibleDesign, "{row:?}");
    // The key is an integer: every bisection point is one, so no midpoint is rejected as a
    // float and taken for the answer beyond the flip.
    assert!(
        !matches!(row.flips_to, Some(Answer::NoValidClutch { .. })),
        "{row:?}"
    );
    let flip = row
        .flips_at
        .expect("the low end's answer differs, so a flip is located");
    assert_eq!((2.0 * flip).fract(), 0.0, "{row:?}");
    assert!(
        s.analysis_searches.failed_simulations > 0,
        "{:?}",
        s.analysis_searches
    );
    assert!(
        run.stderr
            .contains("failed in an analysis search (solver.max_steps = 20)"),
        "{}",
        run.stderr
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains(&format!(
            "{} of the robustness and sensitivity searches' simulations failed",
            s.analysis_searches.failed_simulations
        )),
        "the report names the failures"
    );
}

//! Search at scale (issue 12): the studies whose spaces cannot be enumerated
//! (studies/graded.toml: every long slot its own Δ; studies/asymmetric.toml: no sector
//! symmetry) run the main job to completion through the surrogate's encoding search, with a
//! small budget here so the test stays short. Checked: a recommendation under the declared
//! rule, a front made of simulated designs only, designs the old list could not hold (more
//! than two long types; sectors that differ), a budget that bounds the simulations,
//! bit-identical reruns, exhaustive search refused, and bad `proposal` input named by file,
//! key and line.

use std::collections::BTreeSet;

use crate::common::*;

/// The study with a smaller budget (the real one is measured by bench/, not here) and its
/// analyses cut to one assumption and four scatter builds: each sensitivity end is another whole
/// search, and at the study's seven assumptions they were most of the test's time, while what is
/// under test here is the search of a space that cannot be listed (the analyses' code over such
/// a space still runs, once).
fn small(dir: &std::path::Path, file: &str, budget: usize) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo().join("studies").join(file)).unwrap();
    let text = match text.contains("[[uncertainty.assumption]]") {
        true => analyses_cut_to(&text, 1, 4),
        false => search_only(&text),
    };
    let text = replace_key(&text, "budget", &format!("budget = {budget}"));
    let text = replace_key(&text, "initial", "initial = 12");
    write_study(dir, file, &text)
}

/// Rows of evaluations.csv as (design, source, on_front, feasible).
fn rows(out: &std::path::Path) -> Vec<(String, String, bool, bool)> {
    let text = std::fs::read_to_string(out.join("evaluations.csv")).unwrap();
    let mut r = csv_rows(&text);
    let header = r.remove(0);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (d, s, f, ok) = (
        col("design"),
        col("source"),
        col("on_front"),
        col("feasible"),
    );
    r.into_iter()
        .map(|row| {
            (
                row[d].clone(),
                row[s].clone(),
                row[f] == "true",
                row[ok] == "true",
            )
        })
        .collect()
}

/// A minimal CSV reader (quoted fields, no embedded newlines).
fn csv_rows(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .map(|line| {
            let mut out = Vec::new();
            let mut cur = String::new();
            let mut quoted = false;
            let mut chars = line.chars().peekable();
            while let Some(c) = chars.next() {
                match c {
                    '"' if quoted && chars.peek() == Some(&'"') => {
                        cur.push('"');
                        chars.next();
                    }
                    '"' => quoted = !quoted,
                    ',' if !quoted => out.push(std::mem::take(&mut cur)),
                    c => cur.push(c),
                }
            }
            out.push(cur);
            out
        })
        .collect()
}

/// Long types of an explicit design (`d3@0,5+d7@1` → {d3, d7}).
fn types_of(design: &str) -> BTreeSet<String> {
    design
        .split('+')
        .filter_map(|p| p.split_once('@').map(|(t, _)| t.to_string()))
        .collect()
}

/// Slots of an explicit design, per type, reduced to their slot within a sector.
fn sector_patterns(design: &str, per: usize, sectors: usize) -> Vec<BTreeSet<(String, usize)>> {
    let mut out = vec![BTreeSet::new(); sectors];
    for part in design.split('+') {
        if let Some((t, slots)) = part.split_once('@') {
            for s in slots.split(',').filter_map(|s| s.parse::<usize>().ok()) {
                out[s / per].insert((t.to_string(), s % per));
            }
        }
    }
    out
}

fn check_main_job(dir: &std::path::Path, study: &std::path::Path, budget: u64) -> Vec<String> {
    let (run, out) = main_job(dir, study, "run", &dir.join("cache"), &[]);
    run.expect_code(0);
    // Progress is shown (not --quiet).
    assert!(run.stderr.contains("designs to evaluate"), "{}", run.stderr);
    let s = summary(&out);
    let rec = s.recommended.as_ref().expect("a recommendation");
    assert!(
        (s.evaluations.simulated as u64) <= budget,
        "{:?}",
        s.evaluations
    );
    assert!(s.evaluations.simulated as u64 > 0);
    let rows = rows(&out);
    let front: Vec<_> = rows.iter().filter(|r| r.2).collect();
    assert!(!front.is_empty());
    for r in &front {
        assert_eq!(r.1, "simulated", "front design {} not simulated", r.0);
        assert!(r.3, "front design {} infeasible", r.0);
    }
    let recommended = rec.explicit.clone();
    assert!(
        front.iter().any(|r| r.0 == recommended) || rows.iter().any(|r| r.0 == recommended),
        "recommended {recommended} not evaluated"
    );
    // A rerun with the same seed is identical.
    let (again, out2) = main_job(dir, study, "again", &dir.join("cache2"), &["--quiet"]);
    again.expect_code(0);
    assert_json_eq(
        &without_provenance(&s),
        &without_provenance(&summary(&out2)),
        "rerun",
    );
    assert_same_bytes(&out.join("evaluations.csv"), &out2.join("evaluations.csv"));
    // Exhaustive search of this space is refused with a reason.
    let ex = optimize(
        dir,
        main_args(
            study,
            &dir.join("ex"),
            &dir.join("cache"),
            &["--quiet", "--strategy", "exhaustive"],
        ),
    );
    assert_ne!(ex.code, Some(0));
    assert!(ex.stderr.contains("cannot be enumerated"), "{}", ex.stderr);
    rows.into_iter().map(|r| r.0).collect()
}

#[test]
fn graded_space_is_searched_over_its_encoding() {
    let dir = work_dir("scale-graded");
    let study = small(&dir, "graded.toml", 28);
    let designs = check_main_job(&dir, &study, 28);
    // Designs with three or more long types exist only in the per-slot space.
    assert!(
        designs.iter().any(|d| types_of(d).len() >= 3),
        "no design with three or more long types among {designs:?}"
    );
}

#[test]
fn asymmetric_space_is_searched_over_its_encoding() {
    let dir = work_dir("scale-asymmetric");
    let study = small(&dir, "asymmetric.toml", 28);
    // Three start angles instead of six (the least a sector turn maps onto itself) halve the
    // job's engine runs; the judgement over angles is the same code.
    let text = std::fs::read_to_string(&study).unwrap();
    let study = write_study(
        &dir,
        "asymmetric.toml",
        &replace_key(&text, "start_angles", "start_angles = 3"),
    );
    let designs = check_main_job(&dir, &study, 28);
    // Sectors that differ exist only without sector symmetry.
    assert!(
        designs.iter().any(|d| {
            let p = sector_patterns(d, 5, 3);
            p[0] != p[1] || p[1] != p[2]
        }),
        "every design is sector-symmetric: {designs:?}"
    );
}

#[test]
fn bad_proposal_is_named_by_file_key_and_line() {
    let dir = work_dir("scale-bad-proposal");
    let text = std::fs::read_to_string(repo().join("studies/graded.toml")).unwrap();
    // The valid study first (this copies the calibration it includes).
    write_study(&dir, "graded.toml", &text);
    for (line, expect) in [
        ("proposal = \"list\"", "cannot be enumerated"),
        ("proposal = \"grid\"", "must be \"list\" or \"encoding\""),
    ] {
        let bad = replace_key(&text, "proposal", line);
        let path = dir.join("bad.toml");
        std::fs::write(&path, &bad).unwrap();
        let want_line = bad.lines().position(|l| l.starts_with("proposal")).unwrap() + 1;
        let run = optimize(&dir, ["check".to_string(), path.display().to_string()]);
        assert_ne!(run.code, Some(0));
        assert!(run.stderr.contains("search.proposal"), "{}", run.stderr);
        assert!(run.stderr.contains(expect), "{}", run.stderr);
        assert!(
            run.stderr.contains(&format!("bad.toml:{want_line}")),
            "{}",
            run.stderr
        );
    }
}

/// `optimize check` states the size of a space it cannot list instead of calling its starting
/// designs "candidate designs" (asymmetric: 1295³ ≈ 2.17e9), and still counts the candidate
/// list of a space it can list.
#[test]
fn check_states_the_size_of_a_space_it_cannot_list() {
    let dir = work_dir("scale-check-size");
    let text = std::fs::read_to_string(repo().join("studies/asymmetric.toml")).unwrap();
    let path = write_study(&dir, "asymmetric.toml", &text);
    let run = optimize(&dir, ["check".to_string(), path.display().to_string()]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(
        run.stdout.contains("2.172e9 designs, too many to list"),
        "{}",
        run.stdout
    );
    assert!(!run.stdout.contains("candidate designs"), "{}", run.stdout);
    let run = optimize(&dir, ["check".to_string(), study().display().to_string()]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(run.stdout.contains(" candidate designs"), "{}", run.stdout);
}

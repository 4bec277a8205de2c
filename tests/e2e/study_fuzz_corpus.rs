//! The study fuzz target's oracles on stable, without the fuzzer: every input of
//! `fuzz/seeds/study_load/`, `fuzz/regressions/study_load/` (inputs that once crashed) and, when
//! someone ran the fuzzer locally, `fuzz/corpus/study_load/`, plus a few thousand deterministic
//! mutants of the bundled study, go through `optimizer::study::load_bytes`.
//!
//! Oracles (the same as `fuzz/fuzz_targets/study_load.rs`): no panic; a rejection lists at least
//! one problem, each with a message; an accepted study writes back with `to_toml` to text that
//! loads again to the same content.

use std::path::{Path, PathBuf};

use optimizer::study;

const STUDY: &str = include_str!("../../studies/slow_connect.toml");
const INCLUDE: &str = include_str!("../../studies/calibration/baseline_fit.toml");

/// The virtual study path, in a folder laid out like the fuzz target's.
fn study_path() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("study_fuzz_corpus");
    let cal = dir.join("calibration");
    std::fs::create_dir_all(&cal).expect("create the folder");
    std::fs::write(cal.join("baseline_fit.toml"), INCLUDE).expect("write the include");
    std::fs::write(
        cal.join("engine.toml"),
        "[engine]\ncontact_damping = 0.2\n[clutch]\nsprag_count = 15\n",
    )
    .expect("write the include");
    dir.join("study.toml")
}

/// Runs one input through the oracles; `Ok(accepted)` or the failed oracle.
fn check_one(data: &[u8], path: &Path) -> Result<bool, String> {
    let outcome = std::panic::catch_unwind(|| study::load_bytes(data, path))
        .map_err(|_| "load_bytes panicked".to_string())?;
    match outcome {
        Err(e) => {
            if e.problems.is_empty() {
                return Err("a rejection without a problem".into());
            }
            if let Some(p) = e.problems.iter().find(|p| p.message.is_empty()) {
                return Err(format!("a problem without a message: {p:?}"));
            }
            let _ = e.to_string();
            Ok(false)
        }
        Ok(s) => {
            let text = study::to_toml(&s);
            let back = study::load_str(&text, path)
                .map_err(|e| format!("to_toml output does not load: {e}\n{text}"))?;
            let same = back.name == s.name
                && back.description == s.description
                && back.unit_reading == s.unit_reading
                && back.clutch == s.clutch
                && back.types == s.types
                && back.space == s.space
                && back.constraints == s.constraints
                && back.objectives == s.objectives
                && back.search == s.search
                && back.rule == s.rule
                && back.selection_rule == s.selection_rule
                && back.uncertainty == s.uncertainty
                && back.parameter_sections == s.parameter_sections;
            if same {
                Ok(true)
            } else {
                Err(format!("to_toml round trip changed the study:\n{text}"))
            }
        }
    }
}

fn corpus_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

#[test]
fn study_fuzz_seeds_regressions_and_corpus_replay() {
    let path = study_path();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let seeds = corpus_files(&root.join("seeds/study_load"));
    assert!(
        seeds.len() >= 20,
        "the seed corpus is missing: {}",
        root.display()
    );
    let mut files = seeds;
    files.extend(corpus_files(&root.join("regressions/study_load")));
    files.extend(corpus_files(&root.join("corpus/study_load")));
    let mut failures = Vec::new();
    let mut accepted = 0;
    for f in &files {
        // A running fuzzer may delete corpus files meanwhile.
        let Ok(data) = std::fs::read(f) else {
            continue;
        };
        match check_one(&data, &path) {
            Ok(ok) => accepted += usize::from(ok),
            Err(why) => failures.push(format!("{}: {why}", f.display())),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    // The seeds hold valid studies too, so the round-trip oracle is exercised.
    assert!(accepted >= 5, "only {accepted} inputs were accepted");
}

/// A small deterministic generator (SplitMix64): no dependency, same mutants every run.
struct Mix(u64);

impl Mix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Tokens that matter to the parser and the checks, spliced into mutants.
const TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e300",
    "-1",
    "0",
    "1e-300",
    "\"",
    "[",
    "]",
    "{",
    "}",
    "=",
    ",",
    "\n",
    "[[sprag_type]]\n",
    "[[space.mixed]]\n",
    "include = \"calibration/engine.toml\"\n",
    "9223372036854775807",
    "-9223372036854775808",
    "\u{0}",
    "\u{feff}",
    "'''",
    "\"\"\"",
    "\\u0000",
    "true",
    "1979-05-27T07:32:00Z",
    "_mm",
    "_m",
    "_deg",
    "strut_length_m = 6.1\n",
];

fn mutate(rng: &mut Mix, base: &[u8]) -> Vec<u8> {
    let mut v = base.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len() + 1);
        match rng.below(7) {
            0 if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] ^= 1 << rng.below(8);
            }
            1 => {
                let end = (at + rng.below(64)).min(v.len());
                v.drain(at..end);
            }
            2 => {
                let t = TOKENS[rng.below(TOKENS.len())];
                v.splice(at..at, t.bytes());
            }
            3 if !v.is_empty() => {
                let start = rng.below(v.len());
                let end = (start + rng.below(200)).min(v.len());
                let chunk = v[start..end].to_vec();
                v.splice(at..at, chunk);
            }
            4 => v.truncate(at),
            5 => {
                let b = rng.next() as u8;
                v.insert(at, b);
            }
            _ => {
                // Replace a number-looking run after an `=` with a token.
                if let Some(eq) = v[at..].iter().position(|&b| b == b'=') {
                    let s = at + eq + 1;
                    let end = v[s..]
                        .iter()
                        .position(|&b| b == b'\n' || b == b'#')
                        .map_or(v.len(), |e| s + e);
                    let t = TOKENS[rng.below(TOKENS.len())];
                    v.splice(s..end, format!(" {t}").into_bytes());
                }
            }
        }
    }
    v
}

#[test]
fn study_mutants_of_the_bundled_study_hold_the_fuzz_oracles() {
    let path = study_path();
    let mut rng = Mix(0x5EED_F00D_57D1);
    let mut failures = Vec::new();
    let (mut accepted, n) = (0, 20_000);
    for i in 0..n {
        let data = mutate(&mut rng, STUDY.as_bytes());
        match check_one(&data, &path) {
            Ok(ok) => accepted += usize::from(ok),
            Err(why) => {
                let out = path.with_file_name(format!("failing_mutant_{i}.toml"));
                let _ = std::fs::write(&out, &data);
                failures.push(format!("mutant {i} (saved as {}): {why}", out.display()));
            }
        }
        if failures.len() > 5 {
            break;
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(accepted > 0 && accepted < n, "{accepted} of {n} accepted");
}

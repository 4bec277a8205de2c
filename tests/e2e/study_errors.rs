//! `optimize check` on broken studies: one test per error class.
//!
//! Each test writes a modified copy of `studies/slow_connect.toml` (and of its include
//! `calibration/baseline_fit.toml`) into its own folder under the target's temp dir, runs the
//! real binary, and asserts exit code 2 and that stderr names the file, the key and the line.
//! Expected lines are computed from the modified text, never hard-coded.
//!
//! Over 800 lines because it holds one test per error class of the loader (each a few dozen
//! lines of study text and expected keys); splitting them by class would scatter one catalogue.

use std::path::{Path, PathBuf};
use std::process::Command;

const STUDY: &str = include_str!("../../studies/slow_connect.toml");
const INCLUDE: &str = include_str!("../../studies/calibration/baseline_fit.toml");
const STUDY_FILE: &str = "slow_connect.toml";
const INCLUDE_FILE: &str = "baseline_fit.toml";

/// A fresh folder for one case.
fn case_dir(case: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("study_errors")
        .join(case);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("calibration")).expect("create the case folder");
    dir
}

/// Output of `optimize check` on a study written as bytes.
struct Checked {
    code: Option<i32>,
    stderr: String,
    stdout: String,
}

impl Checked {
    /// Exit 2, no panic, and a problem line `FILE:LINE: key `KEY`:` mentioning every `words`.
    #[track_caller]
    fn expect(&self, file: &str, line: usize, key: &str, words: &[&str]) -> &Self {
        self.expect_failed();
        let head = if line == 0 {
            format!("{file}: key `{key}`:")
        } else {
            format!("{file}:{line}: key `{key}`:")
        };
        let found = self
            .stderr
            .lines()
            .find(|l| l.contains(&head) && words.iter().all(|w| l.contains(w)));
        assert!(
            found.is_some(),
            "expected a problem `{head} …{words:?}` in stderr:\n{}",
            self.stderr
        );
        self
    }

    /// Exit 2 and no panic.
    #[track_caller]
    fn expect_failed(&self) -> &Self {
        assert_eq!(
            self.code,
            Some(2),
            "exit code; stdout:\n{}\nstderr:\n{}",
            self.stdout,
            self.stderr
        );
        assert!(
            !self.stderr.contains("panicked"),
            "the checker panicked:\n{}",
            self.stderr
        );
        self
    }

    /// Exit 2 and a stderr line mentioning every one of `words`.
    #[track_caller]
    fn expect_words(&self, words: &[&str]) -> &Self {
        self.expect_failed();
        assert!(
            self.stderr
                .lines()
                .any(|l| words.iter().all(|w| l.contains(w))),
            "expected a stderr line with {words:?}:\n{}",
            self.stderr
        );
        self
    }

    /// The number of problems the summary line announces.
    fn problem_count(&self) -> usize {
        self.stderr
            .lines()
            .find_map(|l| {
                let l = l.trim_start_matches("optimize: ");
                let (n, rest) = l.split_once(' ')?;
                rest.starts_with("problem").then(|| n.parse().ok())?
            })
            .unwrap_or(0)
    }
}

fn run(dir: &Path, study: &[u8], include: Option<&[u8]>) -> Checked {
    let path = dir.join(STUDY_FILE);
    std::fs::write(&path, study).expect("write the study");
    if let Some(inc) = include {
        std::fs::write(dir.join("calibration").join(INCLUDE_FILE), inc).expect("write include");
    }
    check_path(&path)
}

fn check_path(path: &Path) -> Checked {
    let out = Command::new(env!("CARGO_BIN_EXE_optimize"))
        .arg("check")
        .arg(path)
        .output()
        .expect("run optimize");
    Checked {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
    }
}

/// `optimize check PATH`, killed (and the test failed) if it has not ended within `limit`:
/// a checker that blocks on its input must fail the test, not hang it.
fn check_path_within(path: &Path, limit: std::time::Duration) -> Checked {
    let mut child = Command::new(env!("CARGO_BIN_EXE_optimize"))
        .arg("check")
        .arg(path)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run optimize");
    let start = std::time::Instant::now();
    while child.try_wait().expect("wait for optimize").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "`optimize check {}` still running after {limit:?}",
                path.display()
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let out = child.wait_with_output().expect("collect the output");
    Checked {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
    }
}

/// Runs `optimize check` on `study` with the bundled include beside it.
fn check(case: &str, study: &str) -> Checked {
    let dir = case_dir(case);
    run(&dir, study.as_bytes(), Some(INCLUDE.as_bytes()))
}

/// 1-based line of the first line of `text` that starts with `prefix` (after indentation).
#[track_caller]
fn line_of(text: &str, prefix: &str) -> usize {
    line_of_nth(text, prefix, 0)
}

/// 1-based line of the `n`-th (0-based) line that starts with `prefix`.
#[track_caller]
fn line_of_nth(text: &str, prefix: &str, n: usize) -> usize {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim_start().starts_with(prefix))
        .nth(n)
        .map(|(i, _)| i + 1)
        .unwrap_or_else(|| panic!("no line {n} starting with {prefix:?}"))
}

/// `text` with the first line starting with `prefix` replaced by `new` (which may hold
/// several lines, or none when empty).
#[track_caller]
fn replace_line(text: &str, prefix: &str, new: &str) -> String {
    replace_nth_line(text, prefix, 0, new)
}

#[track_caller]
fn replace_nth_line(text: &str, prefix: &str, n: usize, new: &str) -> String {
    let target = line_of_nth(text, prefix, n);
    let mut out = String::new();
    for (i, l) in text.lines().enumerate() {
        if i + 1 == target {
            if !new.is_empty() {
                out.push_str(new);
                out.push('\n');
            }
        } else {
            out.push_str(l);
            out.push('\n');
        }
    }
    assert_ne!(out, text, "the edit changed nothing");
    out
}

/// `text` with `new` inserted as a line right after the first line starting with `prefix`.
#[track_caller]
fn insert_after(text: &str, prefix: &str, new: &str) -> String {
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starting with {prefix:?}"));
    replace_line(text, prefix, &format!("{line}\n{new}"))
}

// ---------------------------------------------------------------------------------------------

#[test]
fn study_bundled_passes() {
    let c = check_path(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/slow_connect.toml"
    )));
    assert_eq!(c.code, Some(0), "stderr:\n{}", c.stderr);
    assert!(c.stdout.contains("is valid"), "{}", c.stdout);
    // And an unmodified copy with its include, as every case below starts from.
    let c = check("bundled_copy", STUDY);
    assert_eq!(c.code, Some(0), "stderr:\n{}", c.stderr);
}

#[test]
fn unknown_key() {
    let s = insert_after(STUDY, "[clutch]", "colour = \"red\"");
    check("unknown_key", &s).expect(
        STUDY_FILE,
        line_of(&s, "colour"),
        "clutch.colour",
        &["unknown key in [clutch]"],
    );
}

#[test]
fn published_choice_that_is_no_design_of_the_study() {
    // Only compared with, but a typo must not silently drop the comparison.
    let s = replace_line(STUDY, "published_choice", "published_choice = \"6Q\"");
    check("published_choice_no_design", &s).expect(
        STUDY_FILE,
        line_of(&s, "published_choice"),
        "study.published_choice",
        &["`6Q` is not a design of this study"],
    );
    let s = replace_line(STUDY, "published_choice", "published_choice = \" \"");
    check("published_choice_empty", &s).expect(
        STUDY_FILE,
        line_of(&s, "published_choice"),
        "study.published_choice",
        &["must not be empty"],
    );
}

#[test]
fn unknown_section_with_did_you_mean() {
    let s = replace_line(STUDY, "[constraints]", "[constraint]");
    check("unknown_section", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "[constraint]"),
            "constraint",
            &[
                "unknown key at the top level",
                "did you mean `constraints`?",
            ],
        )
        .expect(
            STUDY_FILE,
            0,
            "constraints",
            &["missing section [constraints]"],
        );
}

#[test]
fn misspelled_key_with_did_you_mean() {
    let s = replace_line(STUDY, "sprag_width_mm", "sprag_widht_mm = 4.540");
    check("misspelled_key", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "sprag_widht_mm"),
            "clutch.sprag_widht_mm",
            &["unknown key", "did you mean `sprag_width_mm`?"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "[clutch]"),
            "clutch.sprag_width_mm",
            &["missing required key", "sprag_widht_mm"],
        );
}

#[test]
fn misspelled_name_in_a_list_with_did_you_mean() {
    let s = replace_line(
        STUDY,
        "minimise",
        "minimise = [\"peak_acel_rad_s2\", \"engagement_time_s\"]",
    );
    check("misspelled_objective", &s).expect(
        STUDY_FILE,
        line_of(&s, "minimise"),
        "objectives.minimise",
        &[
            "unknown objective `peak_acel_rad_s2`",
            "did you mean `peak_accel_rad_s2`?",
        ],
    );
}

#[test]
fn missing_required_key() {
    let s = replace_line(STUDY, "design_tangential_force_n", "");
    check("missing_key", &s).expect(
        STUDY_FILE,
        line_of(&s, "[clutch]"),
        "clutch.design_tangential_force_n",
        &["missing required key"],
    );
}

#[test]
fn missing_required_section() {
    let s = replace_line(STUDY, "[objectives]", "");
    let s = replace_line(&s, "minimise =", "");
    check("missing_section", &s).expect(
        STUDY_FILE,
        0,
        "objectives",
        &["missing section [objectives]"],
    );
}

#[test]
fn wrong_unit_key() {
    let s = replace_line(STUDY, "strut_length_mm", "strut_length_m = 0.0061");
    let s = replace_line(
        &s,
        "rated_overrun_speed_rad_s",
        "rated_overrun_speed_rpm = 19100",
    );
    let s = replace_line(&s, "sprag_width_mm", "sprag_width = 4.54");
    let c = check("wrong_unit_key", &s);
    c.expect(
        STUDY_FILE,
        line_of(&s, "strut_length_m ="),
        "clutch.strut_length_m",
        &[
            "the schema has `strut_length_mm`",
            "every physical key names its unit",
        ],
    )
    .expect(
        STUDY_FILE,
        line_of(&s, "rated_overrun_speed_rpm"),
        "constraints.rated_overrun_speed_rpm",
        &["the schema has `rated_overrun_speed_rad_s`", "unit"],
    )
    .expect(
        STUDY_FILE,
        line_of(&s, "sprag_width ="),
        "clutch.sprag_width",
        &["the schema has `sprag_width_mm`", "unit"],
    )
    // The required key is reported missing, pointing at the wrongly named one.
    .expect(
        STUDY_FILE,
        line_of(&s, "[clutch]"),
        "clutch.strut_length_mm",
        &[
            "missing required key",
            &format!(
                "`strut_length_m` on line {}",
                line_of(&s, "strut_length_m =")
            ),
        ],
    );
}

#[test]
fn wrong_type() {
    let s = replace_line(STUDY, "sprag_count", "sprag_count = \"15\"");
    let s = replace_line(&s, "sector_symmetry", "sector_symmetry = \"yes\"");
    let s = replace_line(&s, "allowed_slots", "allowed_slots = 1");
    let s = replace_line(&s, "budget", "budget = 40.5");
    check("wrong_type", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "sprag_count"),
            "clutch.sprag_count",
            &["must be an integer, got string"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "sector_symmetry"),
            "space.sector_symmetry",
            &["must be true or false, got string"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "allowed_slots"),
            "space.allowed_slots",
            &["must be an array, got integer"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "budget"),
            "search.budget",
            &["must be an integer, got float"],
        );
}

#[test]
fn nan_value() {
    let s = replace_line(STUDY, "sprag_width_mm", "sprag_width_mm = nan");
    check("nan", &s).expect(
        STUDY_FILE,
        line_of(&s, "sprag_width_mm"),
        "clutch.sprag_width_mm",
        &["must be finite", "NaN"],
    );
}

/// A parameter section the bundled include does not set (the include is rewritten by
/// `optimize calibrate`, so its contents are read, not assumed).
fn section_not_in_include() -> &'static str {
    ["solver", "scenario", "model", "engine"]
        .into_iter()
        .find(|s| !INCLUDE.lines().any(|l| l.trim() == format!("[{s}]")))
        .expect("the include sets every parameter section")
}

/// The first `[section]` of the include and its first key, if it has any.
fn first_key_of_include() -> Option<(String, String)> {
    let mut section = None;
    for l in INCLUDE.lines().map(str::trim) {
        if let Some(name) = l.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            section = Some(name.to_string());
        } else if let (Some(sec), Some((key, _))) = (&section, l.split_once('='))
            && !l.starts_with('#')
        {
            return Some((sec.clone(), key.trim().to_string()));
        }
    }
    None
}

#[test]
fn nan_in_a_parameter_section_of_the_include() {
    let section = section_not_in_include();
    let inc = format!("{INCLUDE}\n[{section}]\ncontact_damping = nan\n");
    let dir = case_dir("nan_in_include");
    let c = run(&dir, STUDY.as_bytes(), Some(inc.as_bytes()));
    c.expect(
        INCLUDE_FILE,
        // The whole line: the include's own `[engine]` has `contact_damping_s_per_m`.
        line_of(&inc, "contact_damping = nan"),
        &format!("{section}.contact_damping"),
        &["must be finite"],
    );
}

#[test]
fn scenario_value_out_of_range_is_reported_at_the_scenario_table() {
    // Parsed fine, rejected by the scenario's validate(): named at its own table, not at the
    // include's [engine].
    let s = format!("{STUDY}\n[scenario]\nstart_angles = 0\n");
    check("scenario_range", &s).expect(
        STUDY_FILE,
        line_of(&s, "[scenario]"),
        "scenario",
        &["scenario.start_angles", "at least 1"],
    );
}

#[test]
fn infinite_value() {
    let s = replace_line(STUDY, "strut_length_mm", "strut_length_mm = inf");
    let s = replace_line(&s, "friction_coefficient", "friction_coefficient = -inf");
    check("inf", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "strut_length_mm"),
            "clutch.strut_length_mm",
            &["must be finite", "inf"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "friction_coefficient"),
            "constraints.friction_coefficient",
            &["must be finite", "-inf"],
        );
}

#[test]
fn absurd_value() {
    let s = replace_line(
        STUDY,
        "design_tangential_force_n",
        "design_tangential_force_n = 1e300",
    );
    let s = replace_line(&s, "hertz_limit_mpa", "hertz_limit_mpa = 4.2e9");
    check("absurd", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "design_tangential_force_n"),
            "clutch.design_tangential_force_n",
            &["absurd magnitude", "1e300"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "hertz_limit_mpa"),
            "constraints.hertz_limit_mpa",
            &["physically implausible", "check the unit"],
        );
}

#[test]
fn negative_length() {
    let s = replace_line(STUDY, "sprag_width_mm", "sprag_width_mm = -4.54");
    let s = replace_line(
        &s,
        "centre_offset_lateral_mm",
        "centre_offset_lateral_mm = -0.3213",
    );
    let s = replace_nth_line(&s, "centre_distance_mm", 1, "centre_distance_mm = -0.3228");
    let s = replace_nth_line(&s, "difference_mm", 3, "difference_mm = -0.020");
    check("negative_length", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "sprag_width_mm"),
            "clutch.sprag_width_mm",
            &["must be positive, got -4.54"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "centre_offset_lateral_mm"),
            "clutch.centre_offset_lateral_mm",
            &["must be positive"],
        )
        .expect(
            STUDY_FILE,
            line_of_nth(&s, "centre_distance_mm", 1),
            "sprag_type[1].centre_distance_mm",
            &["must be positive"],
        )
        .expect(
            STUDY_FILE,
            line_of_nth(&s, "difference_mm", 3),
            "sprag_type[3].difference_mm",
            &["must be a length in (0, 1] mm, got -0.02"],
        );
}

#[test]
fn outer_wedge_angle_not_below_inner() {
    let s = replace_line(
        STUDY,
        "limit_outer_wedge_angle_deg",
        "limit_outer_wedge_angle_deg = 3.7",
    );
    check("w_ge_v", &s).expect(
        STUDY_FILE,
        line_of(&s, "limit_outer_wedge_angle_deg"),
        "clutch.limit_outer_wedge_angle_deg",
        &["must be smaller than the inner one"],
    );
    let s = replace_line(
        STUDY,
        "limit_outer_wedge_angle_deg",
        "limit_outer_wedge_angle_deg = 3.6308",
    );
    check("w_eq_v", &s).expect(
        STUDY_FILE,
        line_of(&s, "limit_outer_wedge_angle_deg"),
        "clutch.limit_outer_wedge_angle_deg",
        &["W = 3.6308°", "V = 3.6308°"],
    );
}

#[test]
fn long_sprag_that_cannot_be_built() {
    // Δ of type E beyond the axial cam-centre offset e_y0 = 0.0416 mm.
    let s = replace_nth_line(STUDY, "difference_mm", 4, "difference_mm = 0.045");
    let s = replace_line(
        &s,
        "difference_grid_mm",
        "difference_grid_mm = { start = 0.005, stop = 0.045, step = 0.005 }",
    );
    check("cannot_be_built", &s)
        .expect(
            STUDY_FILE,
            line_of_nth(&s, "difference_mm", 4),
            "sprag_type[4].difference_mm",
            &["Δ = 0.045 mm", "0.0416 mm", "cannot be built"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "difference_grid_mm"),
            "space.difference_grid_mm.stop",
            &["Δ = 0.045 mm", "cannot be built"],
        );
    // The same from the other side: a smaller axial offset makes D and E unbuildable.
    let s = replace_line(
        STUDY,
        "centre_offset_axial_mm",
        "centre_offset_axial_mm = 0.018",
    );
    let c = check("cannot_be_built_offset", &s);
    for (n, delta) in [(3, "0.02"), (4, "0.025")] {
        c.expect(
            STUDY_FILE,
            line_of_nth(&s, "difference_mm", n),
            &format!("sprag_type[{n}].difference_mm"),
            &[&format!("Δ = {delta} mm"), "0.018 mm", "cannot be built"],
        );
    }
    assert!(
        !c.stderr.contains("sprag_type[2].difference_mm"),
        "C (0.015 mm) can be built:\n{}",
        c.stderr
    );
}

#[test]
fn delta_off_the_grid() {
    let s = replace_nth_line(STUDY, "difference_mm", 2, "difference_mm = 0.0175");
    check("off_grid", &s).expect(
        STUDY_FILE,
        line_of_nth(&s, "difference_mm", 2),
        "sprag_type[2].difference_mm",
        &["Δ = 0.0175 mm", "\"C\"", "off the declared grid"],
    );
}

#[test]
fn slot_outside_a_sector() {
    let s = replace_line(STUDY, "allowed_slots", "allowed_slots = [1, 2, 3, 5]");
    let s = replace_nth_line(&s, "D = ", 3, "D = [2, 7]");
    check("slot_outside", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "allowed_slots"),
            "space.allowed_slots",
            &["slot 5 is outside a sector of 5 slots"],
        )
        .expect(
            STUDY_FILE,
            line_of_nth(&s, "D = ", 3),
            "space.mixed[3].D",
            &["slot 7 is outside a sector of 5 slots"],
        );
}

#[test]
fn sectors_that_do_not_divide_the_sprag_count() {
    let s = replace_line(STUDY, "sectors", "sectors = 4");
    check("sectors", &s).expect(
        STUDY_FILE,
        line_of(&s, "sectors"),
        "clutch.sectors",
        &["15 sprags cannot form 4 identical sectors"],
    );
}

#[test]
fn toml_syntax_error() {
    let s = replace_line(STUDY, "sectors", "sectors = = 3");
    let c = check("syntax", &s);
    c.expect_words(&[
        &format!("{STUDY_FILE}:{}:", line_of(&s, "sectors")),
        "TOML syntax error",
    ]);
}

#[test]
fn a_toml_syntax_error_is_the_only_problem_listed() {
    // Two syntax errors: the first is reported at its line and parsing stops there (after an
    // unclosed bracket every later "error" is the parser's recovery, not the user's).
    let s = replace_line(STUDY, "sectors", "sectors = = 3");
    let s = replace_line(&s, "batch", "batch = 4 4");
    let c = check("syntax_two", &s);
    c.expect(
        STUDY_FILE,
        line_of(&s, "sectors"),
        "clutch.sectors",
        &["TOML syntax error"],
    );
    assert_eq!(c.problem_count(), 1, "{}", c.stderr);
}

#[test]
fn unclosed_bracket_names_the_line_it_was_opened_on() {
    let s = replace_line(
        STUDY,
        "long_types",
        "long_types = [\"A\", \"B\", \"C\", \"D\", \"E\"",
    );
    let opened = line_of(&s, "long_types");
    let c = check("unclosed_bracket", &s);
    c.expect_words(&[
        "TOML syntax error",
        &format!("the `[` opened on line {opened} is never closed"),
        "key `space.long_types`",
    ]);
    assert_eq!(c.problem_count(), 1, "no cascade of errors:\n{}", c.stderr);
}

#[test]
fn duplicate_key_is_named() {
    let s = insert_after(STUDY, "sectors", "sectors = 5");
    let twice = line_of_nth(&s, "sectors", 1);
    check("duplicate_key", &s).expect(
        STUDY_FILE,
        twice,
        "clutch.sectors",
        &["duplicate key `sectors`"],
    );
}

#[test]
fn number_out_of_range_names_its_key() {
    let s = replace_line(STUDY, "strut_length_mm", "strut_length_mm = 1e400");
    check("float_out_of_range", &s).expect(
        STUDY_FILE,
        line_of(&s, "strut_length_mm"),
        "clutch.strut_length_mm",
        &["1e400"],
    );
    let s = replace_line(STUDY, "sprag_count", "sprag_count = 99999999999999999999");
    check("integer_out_of_range", &s).expect(
        STUDY_FILE,
        line_of(&s, "sprag_count"),
        "clutch.sprag_count",
        &["99999999999999999999"],
    );
}

#[test]
fn empty_file() {
    let dir = case_dir("empty");
    run(&dir, b"", None).expect_words(&[STUDY_FILE, "the file is empty"]);
    run(&dir, b" \n\n\t\n", None).expect_words(&[STUDY_FILE, "the file is empty"]);
    run(&dir, b"# only a comment\n", None).expect_words(&[STUDY_FILE, "holds no keys"]);
}

#[test]
fn truncated_file() {
    // Cut in the middle of the third [[sprag_type]] header.
    let at = STUDY
        .match_indices("[[sprag_type]]")
        .nth(2)
        .map(|(i, _)| i + 5)
        .unwrap();
    let s = &STUDY[..at];
    let c = check("truncated_header", s);
    c.expect_words(&[
        &format!("{STUDY_FILE}:{}:", s.lines().count()),
        "TOML syntax error",
        "truncated",
    ]);
    // Cut inside a number: still TOML, but every later section is missing.
    let at = STUDY.find("strut_length_mm = 6.1").unwrap() + "strut_length_mm = 6".len();
    let s = &STUDY[..at];
    let c = check("truncated_number", s);
    c.expect_words(&[
        &format!("{STUDY_FILE}:{}:", s.lines().count()),
        "may be truncated",
    ])
    .expect(STUDY_FILE, 0, "space", &["missing section [space]"])
    .expect(STUDY_FILE, 0, "search", &["missing section [search]"]);
}

#[test]
fn binary_file() {
    let dir = case_dir("binary");
    let mut bytes = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec();
    bytes.extend((0..=255u8).cycle().take(4096));
    run(&dir, &bytes, None).expect_words(&[STUDY_FILE, "binary"]);
    // UTF-16 (as some editors save) is called what it is.
    let utf16: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(STUDY.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    run(&dir, &utf16, None).expect_words(&[STUDY_FILE, "UTF-16"]);
}

#[test]
fn non_utf8_file() {
    // "Unequal-length" with a Latin-1 e-acute in the description.
    let line = line_of(STUDY, "description");
    let mut bytes = Vec::new();
    for (i, l) in STUDY.lines().enumerate() {
        if i + 1 == line {
            bytes.extend_from_slice(b"description = \"caf\xE9 study\"");
        } else {
            bytes.extend_from_slice(l.as_bytes());
        }
        bytes.push(b'\n');
    }
    let dir = case_dir("non_utf8");
    run(&dir, &bytes, Some(INCLUDE.as_bytes())).expect_words(&[
        &format!("{STUDY_FILE}:{line}:"),
        "not UTF-8",
        "0xE9",
    ]);
}

#[test]
fn missing_include() {
    let s = replace_line(
        STUDY,
        "include",
        "include = [\"calibration/missing_fit.toml\"]",
    );
    check("missing_include", &s).expect(
        STUDY_FILE,
        line_of(&s, "include"),
        "study.include",
        &["included file `calibration/missing_fit.toml` does not exist"],
    );
}

#[test]
fn bad_includes() {
    let s = replace_line(STUDY, "include", "include = 3");
    check("include_type", &s).expect(
        STUDY_FILE,
        line_of(&s, "include"),
        "study.include",
        &["must be a file path"],
    );
    let s = replace_line(
        STUDY,
        "include",
        "include = [\"calibration/baseline_fit.toml\", \"calibration/baseline_fit.toml\", \"calibration\", \"/dev/zero\"]",
    );
    check("include_twice", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "include"),
            "study.include",
            &["is included twice"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "include"),
            "study.include",
            &["`calibration`", "is a directory"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "include"),
            "study.include",
            &["`/dev/zero`", "must be a regular file"],
        );
    // A syntax error inside the include is reported with the include's line.
    let inc = format!(
        "{INCLUDE}\n[{}]\nstiffness = = 1\n",
        section_not_in_include()
    );
    let dir = case_dir("include_syntax");
    run(&dir, STUDY.as_bytes(), Some(inc.as_bytes())).expect(
        STUDY_FILE,
        line_of(STUDY, "include"),
        "study.include",
        &[
            &format!("{INCLUDE_FILE}:{}", line_of(&inc, "stiffness")),
            "TOML syntax error",
        ],
    );
}

#[test]
fn key_set_in_the_study_and_in_its_include() {
    let inc = format!("{INCLUDE}\n[clutch]\nsprag_count = 15\n");
    let dir = case_dir("set_twice");
    let c = run(&dir, STUDY.as_bytes(), Some(inc.as_bytes()));
    c.expect(
        INCLUDE_FILE,
        line_of(&inc, "sprag_count"),
        "clutch.sprag_count",
        &[
            "set both here and in",
            &format!("{STUDY_FILE}:{}", line_of(STUDY, "sprag_count")),
        ],
    );
    // The same for a parameter the include sets (or, if it sets none, one added to it).
    let (inc, section, key) = match first_key_of_include() {
        Some((section, key)) => (INCLUDE.to_string(), section, key),
        None => (
            format!("{INCLUDE}\n[engine]\ncontact_damping = 0.3\n"),
            "engine".to_string(),
            "contact_damping".to_string(),
        ),
    };
    let s = format!("{STUDY}\n[{section}]\n{key} = 0.2\n");
    let c = run(&dir, s.as_bytes(), Some(inc.as_bytes()));
    c.expect(
        INCLUDE_FILE,
        line_of(&inc, &format!("{key} =")),
        &format!("{section}.{key}"),
        &[
            "set both here and in",
            &format!("{STUDY_FILE}:{}", line_of(&s, &format!("{key} ="))),
        ],
    );
}

#[test]
fn mixed_design_with_an_unknown_type_and_a_doubled_slot() {
    let s = replace_nth_line(STUDY, "D = ", 0, "Dd = [2]");
    let s = replace_nth_line(&s, "B = ", 1, "B = [1, 2, 2]");
    check("mixed", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "Dd = "),
            "space.mixed[0].Dd",
            &["`Dd` is not a sprag type", "did you mean `D`?"],
        )
        .expect(
            STUDY_FILE,
            line_of_nth(&s, "[[space.mixed]]", 1),
            "space.mixed[1]",
            &["slot 2 is given twice"],
        );
}

#[test]
fn grid_with_too_many_points_and_a_rule_error() {
    let s = replace_line(
        STUDY,
        "difference_grid_mm",
        "difference_grid_mm = { start = 0.0, stop = 0.04, step = 1e-6 }",
    );
    let s = replace_line(
        &s,
        "order",
        "order = [\"peak_accel_rad_s2\", \"response_time_s\"]",
    );
    check("grid_rule", &s)
        .expect(
            STUDY_FILE,
            line_of(&s, "difference_grid_mm"),
            "space.difference_grid_mm",
            &["at most 10000 points"],
        )
        .expect(
            STUDY_FILE,
            line_of(&s, "order"),
            "rule.order",
            &["unknown objective 'response_time_s'"],
        );
}

#[test]
fn several_problems_are_all_listed() {
    let mut s = STUDY.to_string();
    s = replace_line(&s, "sprag_count", "sprag_count = 0");
    s = replace_line(&s, "strut_length_mm", "strut_length_m = 6.1");
    s = replace_nth_line(&s, "difference_mm", 1, "difference_mm = nan");
    s = replace_line(&s, "allowed_slots", "allowed_slots = [1, 2, 3, 4, 4]");
    s = replace_line(&s, "pce_min_margin", "pce_min_margin = 1.5");
    s = replace_line(&s, "strategy", "strategy = \"exhaustve\"");
    s = insert_after(&s, "[rule]", "colour = 1");
    let c = check("several", &s);
    c.expect(
        STUDY_FILE,
        line_of(&s, "sprag_count"),
        "clutch.sprag_count",
        &["must be an integer in 1..=200, got 0"],
    )
    .expect(
        STUDY_FILE,
        line_of(&s, "strut_length_m ="),
        "clutch.strut_length_m",
        &["the schema has `strut_length_mm`"],
    )
    .expect(
        STUDY_FILE,
        line_of(&s, "[clutch]"),
        "clutch.strut_length_mm",
        &["missing required key"],
    )
    .expect(
        STUDY_FILE,
        line_of_nth(&s, "difference_mm", 1),
        "sprag_type[1].difference_mm",
        &["must be finite"],
    )
    .expect(
        STUDY_FILE,
        line_of(&s, "allowed_slots"),
        "space.allowed_slots",
        &["lists `4` twice"],
    )
    .expect(
        STUDY_FILE,
        line_of(&s, "pce_min_margin"),
        "constraints.pce_min_margin",
        &["must be a fraction in [0, 1), got 1.5"],
    )
    .expect(
        STUDY_FILE,
        line_of(&s, "strategy"),
        "search.strategy",
        &["must be \"exhaustive\" or \"surrogate\""],
    )
    .expect(
        STUDY_FILE,
        line_of(&s, "colour"),
        "rule.colour",
        &["invalid selection rule", "colour"],
    );
    assert!(c.problem_count() >= 8, "{}", c.stderr);
    // Sorted by line: the listing reads top to bottom.
    let lines: Vec<usize> = c
        .stderr
        .lines()
        .filter_map(|l| {
            let rest = l.trim().strip_prefix(&format!(
                "{}:",
                case_dir_path("several").join(STUDY_FILE).display()
            ))?;
            rest.split(':').next()?.parse().ok()
        })
        .collect();
    assert!(lines.len() >= 8, "{}", c.stderr);
    assert!(lines.windows(2).all(|w| w[0] <= w[1]), "{lines:?}");
}

/// The folder `case_dir` made (without clearing it).
fn case_dir_path(case: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("study_errors")
        .join(case)
}

#[test]
fn missing_study_file_and_a_directory() {
    let dir = case_dir("missing_file");
    check_path(&dir.join("nope.toml")).expect_words(&["nope.toml", "does not exist"]);
    check_path(&dir).expect_words(&["is a directory", "not a regular file"]);
}

#[cfg(unix)]
#[test]
fn a_fifo_or_a_device_is_refused_at_once() {
    let dir = case_dir("fifo");
    let fifo = dir.join("study.toml");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("run mkfifo");
    assert!(made.success(), "mkfifo failed");
    for path in [fifo.as_path(), Path::new("/dev/zero")] {
        let c = check_path_within(path, std::time::Duration::from_secs(60));
        c.expect_words(&[&path.display().to_string(), "not a regular file"]);
    }
}

//! Study files: the TOML schema, parsed raw and then validated into a checked [`Study`].
//!
//! Validation runs in stages so that one pass lists *every* problem, each naming the file, the
//! key and its line:
//!
//! 1. the bytes: an empty file, a binary file (NUL bytes, UTF-16), text that is not UTF-8 or a
//!    file too large to be a study ([`MAX_FILE_BYTES`]) is rejected with that reason;
//! 2. TOML syntax, with recovery, so several syntax errors are reported at once (a file that
//!    ends without a newline is flagged as possibly truncated);
//! 3. includes: every `study.include` must name a regular file; its keys merge into the study
//!    and a key set in both places is an error;
//! 4. the key walk: unknown keys (with a did-you-mean, or the schema key with the right unit
//!    suffix: `strut_length_m` → `strut_length_mm`), missing keys, wrong types;
//! 5. value checks: NaN, infinities, absurd magnitudes, non-positive lengths and angles,
//!    wedge angles with W ≥ V, sectors that do not divide the sprag count, slots outside a
//!    sector or listed twice, Δ off the declared grid, a long type whose Δ reaches the axial
//!    cam-centre offset (e_y0 − Δ ≤ 0: the sprag cannot be built), names the design SPECs
//!    could not address, a design space too large to enumerate, and the selection rule
//!    (checked by [`crate::rule::SelectionRule`] against the declared objectives).
//!
//! Nothing here panics on hostile input; `fuzz/` at the repository root holds a cargo-fuzz
//! target for [`load_bytes`] and `tests/study_fuzz_corpus.rs` replays its corpus on stable.
//!
//! Units: every physical key carries its unit in its name (`difference_mm`,
//! `outer_speed_rad_s`); values are converted to SI on the way in. Sections that configure
//! model, engine, scenario and solver parameters are kept as raw tables here (their schemas
//! belong to the `model` crate) together with the line of every key, so later checks can still
//! point at a line; this module only rejects non-finite or absurd numbers in them. A study may
//! `include` parameter files (for example the calibrated engine parameters written by
//! `optimize calibrate`); their keys merge into the study, and a key set in both places is an
//! error. [`to_toml`] writes a study back as one self-contained file (includes merged).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};

use model::params::WearScope;
use toml::de::{DeTable, DeValue};

/// One problem found in a study file.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Problem {
    /// File the problem is in.
    pub file: PathBuf,
    /// 1-based line (0 when the problem has no place, e.g. a missing section).
    pub line: usize,
    /// Dotted key path (`clutch.sprag_count`), or empty for file-level problems.
    pub key: String,
    /// What is wrong, in words.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = self.file.display();
        match (self.line, self.key.is_empty()) {
            (0, true) => write!(f, "{file}: {}", self.message),
            (0, false) => write!(f, "{file}: key `{}`: {}", self.key, self.message),
            (l, true) => write!(f, "{file}:{l}: {}", self.message),
            (l, false) => write!(f, "{file}:{l}: key `{}`: {}", self.key, self.message),
        }
    }
}

/// Every problem found in a study (never only the first).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct StudyError {
    /// The problems, sorted by file and line.
    pub problems: Vec<Problem>,
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.problems.len();
        writeln!(
            f,
            "{n} problem{} in the study:",
            if n == 1 { "" } else { "s" }
        )?;
        for p in &self.problems {
            writeln!(f, "  {p}")?;
        }
        Ok(())
    }
}

/// How the source study's engagement figures are read (PHYSICS.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UnitReading {
    /// Printed "rad/s" and "rad/s²" are taken literally.
    Rad,
    /// Printed values are really deg/s and deg/s² (a plotting-unit slip).
    Deg,
}

impl UnitReading {
    /// Short tag used in every output (`"rad"` / `"deg"`).
    pub fn tag(self) -> &'static str {
        match self {
            UnitReading::Rad => "rad",
            UnitReading::Deg => "deg",
        }
    }

    /// A sentence for reports.
    pub fn describe(self) -> &'static str {
        match self {
            UnitReading::Rad => {
                "rad: the source study's engagement figures (speeds, speed differences, accelerations) are read as printed, in rad/s and rad/s^2"
            }
            UnitReading::Deg => {
                "deg: the source study's engagement figures are read as deg/s and deg/s^2 and converted to rad"
            }
        }
    }
}

/// A named sprag type of the study (SI).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SpragTypeSpec {
    /// Type name ("A", …, or a generated "d0.013" on a grid).
    pub name: String,
    /// Wedge difference Δ (m).
    pub difference_m: f64,
    /// Optional printed check values from the study's Table 1 (e (m), centre corner (rad)),
    /// compared with the derived geometry by the clutch problem.
    pub printed_centre_distance_m: Option<f64>,
    /// Printed centre corner (rad), if given.
    pub printed_centre_corner_rad: Option<f64>,
}

/// The clutch definition (SI).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ClutchSpec {
    /// Number of sprags n.
    pub sprag_count: usize,
    /// Number of identical sectors.
    pub sectors: usize,
    /// Axial contact length of a sprag (m).
    pub sprag_width_m: f64,
    /// Baseline static table: inner wedge angle at the limit (rad).
    pub limit_inner_wedge_angle_rad: f64,
    /// Baseline static table: outer wedge angle at the limit (rad).
    pub limit_outer_wedge_angle_rad: f64,
    /// Sprag length taken as the strut |AB| (m).
    pub strut_length_m: f64,
    /// Lateral cam-centre offset e_x (m).
    pub centre_offset_lateral_m: f64,
    /// Baseline axial cam-centre offset e_y0 (m).
    pub centre_offset_axial_m: f64,
    /// Inner tangential force per sprag at the design torque (N): defines T_d = n R_i F_t.
    pub design_tangential_force_n: f64,
}

impl ClutchSpec {
    /// Slots per sector.
    pub fn slots_per_sector(&self) -> usize {
        // A validated study has sectors ≥ 1; a hand-built spec with 0 sectors has no slots.
        self.sprag_count.checked_div(self.sectors).unwrap_or(0)
    }
}

/// A Δ grid (m): start, stop, step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DifferenceGrid {
    /// First grid value (m).
    pub start_m: f64,
    /// Last grid value (m), inclusive.
    pub stop_m: f64,
    /// Step (m).
    pub step_m: f64,
}

impl DifferenceGrid {
    /// Most points [`DifferenceGrid::points`] returns (a validated study's grid has fewer).
    pub const MAX_POINTS: usize = 10_001;

    /// All grid points (m), `start + i·step` for `i = 0..=⌊(stop − start)/step⌋`.
    ///
    /// Never panics and never allocates without bound: an empty, inverted or non-finite grid
    /// gives no points, and at most [`DifferenceGrid::MAX_POINTS`] are returned.
    pub fn points(&self) -> Vec<f64> {
        let (a, b, s) = (self.start_m, self.stop_m, self.step_m);
        if !(a.is_finite() && b.is_finite() && s.is_finite() && s > 0.0 && b >= a) {
            return Vec::new();
        }
        let span = ((b - a) / s + 1e-6).floor();
        let n = if span.is_finite() && span < (Self::MAX_POINTS - 1) as f64 {
            span as usize
        } else {
            Self::MAX_POINTS - 1
        };
        (0..=n).map(|i| a + i as f64 * s).collect()
    }

    /// Whether `value_m` lies on the grid (to 1e-6 of a step).
    pub fn contains(&self, value_m: f64) -> bool {
        let k = (value_m - self.start_m) / self.step_m;
        k.is_finite()
            && self.stop_m.is_finite()
            && k > -1e-9
            && value_m <= self.stop_m + 1e-9 * self.step_m
            && (k - k.round()).abs() < 1e-6
    }
}

/// An explicit mixed design of the study (e.g. "G": B in slot 1, D in slot 2 of each sector).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MixedSpec {
    /// Name given in the study.
    pub name: String,
    /// (type name, slots within each sector).
    pub slots: Vec<(String, Vec<usize>)>,
}

/// The design space.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SpaceSpec {
    /// Long types that may be used (names of `sprag_type`s); empty with a grid means "every grid value".
    pub long_types: Vec<String>,
    /// The Δ grid; every named type must lie on it.
    pub difference_grid: Option<DifferenceGrid>,
    /// Long sprags per sector to consider.
    pub long_per_sector: Vec<usize>,
    /// Slots (0-based, within a sector) that may hold a long sprag.
    pub allowed_slots: Vec<usize>,
    /// Every sector alike.
    pub sector_symmetry: bool,
    /// `true`: every slot pattern is a candidate; `false`: only the most uniform pattern per count.
    pub all_layouts: bool,
    /// Also consider clutches with two long types (every pair of allowed types, every assignment).
    pub two_long_types: bool,
    /// Every long slot carries its own type (its own Δ on the grid): any number of long types
    /// per clutch. Such a space cannot be enumerated; the surrogate searches its encoding.
    pub per_slot_types: bool,
    /// Explicit mixed designs.
    pub mixed: Vec<MixedSpec>,
}

/// Search strategy as declared.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SearchSpec {
    /// "exhaustive" or "surrogate".
    pub strategy: String,
    /// Maximum simulations for the surrogate strategy.
    pub budget: usize,
    /// Initial space-filling sample size.
    pub initial: usize,
    /// Designs simulated per surrogate iteration.
    pub batch: usize,
    /// Seed for every random choice.
    pub seed: u64,
    /// "parego" or "ehvi".
    pub acquisition: String,
    /// How the surrogate proposes designs: "list" (scores the enumerated candidates) or
    /// "encoding" (optimises its acquisition over the space's encoding, never listing it).
    /// Default "encoding" for a space that cannot be enumerated, else "list".
    pub proposal: String,
    /// Hypervolume reference point, in objective units, if declared.
    pub hypervolume_reference: Option<Vec<f64>>,
    /// Robustness samples (0 disables).
    pub robustness_samples: usize,
    /// Relative spread of the robustness perturbations.
    pub robustness_spread: f64,
}

/// Constraint limits and switches (SI).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ConstraintSpec {
    /// Names of enabled constraints.
    pub enabled: Vec<String>,
    /// Static friction coefficient at the inner contact.
    pub friction_coefficient: f64,
    /// Safety factor on gripping: tan V ≤ μ / SF.
    pub grip_safety_factor: f64,
    /// Hertz peak pressure limit (Pa).
    pub hertz_limit_pa: f64,
    /// Ring stress allowable (Pa).
    pub ring_stress_limit_pa: f64,
    /// Minimum PCE (limit attitude) margin during engagement (fraction of the lift).
    pub pce_min_margin: f64,
    /// Torque the long sprags must carry alone in first engagement (N·m). When the study does
    /// not declare it, the clutch setup takes the ring equations' locked clutch torque
    /// (`model::engine::locked_clutch_torque_n_m`) of the study's engine parameters.
    pub required_engagement_torque_n_m: Option<f64>,
    /// Rated overrun speed for the wear check (rad/s).
    pub rated_overrun_speed_rad_s: f64,
    /// Which sprags the wear check applies to (`wear_applies_to`: "all", the default, or
    /// "short").
    pub wear_scope: WearScope,
}

/// One assumed input with its stated range: the key it sets in the study (dotted, file units of
/// the schema, e.g. `constraints.hertz_limit_mpa` or `scenario.lockup_tolerance_rad_s`), and the
/// low and high ends of the range in those units.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AssumptionSpec {
    /// Dotted study key (`constraints.*`, or a key of `[model]`, `[engine]`, `[scenario]`,
    /// `[solver]`, sub-tables included).
    pub key: String,
    /// Low end of the stated range (file units of the key).
    pub low: f64,
    /// High end of the stated range (file units of the key).
    pub high: f64,
    /// Where the range comes from (shown in the report), may be empty.
    pub source: String,
}

/// The `[uncertainty]` section: the stated ranges of the assumed inputs and calibrated
/// unknowns that the robustness, sensitivity and manufacturing-scatter analyses use.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct UncertaintySpec {
    /// Assumed inputs with their stated ranges.
    pub assumptions: Vec<AssumptionSpec>,
    /// Calibrated unknowns (dotted keys, e.g. `engine.restitution`), perturbed by the relative
    /// spread `search.robustness_spread` about their value. Empty: the fitted parameters named
    /// by the calibration sidecar of the included parameter file.
    pub calibrated: Vec<String>,
    /// Bisection steps when locating the value where the recommendation flips. Default 6.
    pub bisection_steps: usize,
    /// Manufacturing-scatter builds per design (0 disables). Default 0.
    pub scatter_builds: usize,
    /// Half-width of the uniform scatter of each long sprag's Δ (m). Default 0.0025 mm (half an
    /// IT4 step of 0.005 mm).
    pub scatter_tolerance_m: f64,
}

impl Default for UncertaintySpec {
    fn default() -> Self {
        Self {
            assumptions: Vec::new(),
            calibrated: Vec::new(),
            bisection_steps: 6,
            scatter_builds: 0,
            scatter_tolerance_m: 0.0025e-3,
        }
    }
}

/// A validated study.
#[derive(Debug, Clone)]
pub struct Study {
    /// File the study came from.
    pub file: PathBuf,
    /// Study name (used for the default output folder).
    pub name: String,
    /// Description.
    pub description: String,
    /// Unit reading of the source study.
    pub unit_reading: UnitReading,
    /// Files included (resolved paths).
    pub includes: Vec<PathBuf>,
    /// The clutch.
    pub clutch: ClutchSpec,
    /// Sprag types.
    pub types: Vec<SpragTypeSpec>,
    /// Design space.
    pub space: SpaceSpec,
    /// Constraints.
    pub constraints: ConstraintSpec,
    /// Objective names (minimised).
    pub objectives: Vec<String>,
    /// Search settings.
    pub search: SearchSpec,
    /// The selection rule (raw table, deserialised by the search machinery).
    pub rule: toml::Table,
    /// Stated ranges of the assumptions (robustness, sensitivity, manufacturing scatter).
    pub uncertainty: UncertaintySpec,
    /// Raw parameter sections owned by the model (`model`, `engine`, `scenario`, `solver`).
    pub parameter_sections: BTreeMap<String, toml::Table>,
    /// Where every key came from: dotted path → (file, line).
    pub key_lines: BTreeMap<String, (PathBuf, usize)>,
    /// The merged document as a TOML table (canonical text goes into cache keys).
    pub document: toml::Table,
}

impl Study {
    /// A [`Problem`] at a key, using the recorded line.
    pub fn problem_at(&self, key: &str, message: impl Into<String>) -> Problem {
        let (file, line) = self
            .key_lines
            .get(key)
            .cloned()
            .unwrap_or_else(|| (self.file.clone(), 0));
        Problem {
            file,
            line,
            key: key.to_string(),
            message: message.into(),
        }
    }

    /// Names of the parameter sections the model owns.
    pub const PARAMETER_SECTIONS: [&'static str; 4] = ["model", "engine", "scenario", "solver"];
}

/// Known constraint names.
pub const CONSTRAINT_NAMES: [&str; 7] = [
    "angle",
    "lift",
    "pce",
    "strength_hertz",
    "strength_ring",
    "wear",
    "min_long_count",
];

/// Known objective / metric names.
pub const OBJECTIVE_NAMES: [&str; 4] = [
    "peak_accel_rad_s2",
    "engagement_time_s",
    "response_time_s",
    "max_speed_difference_rad_s",
];

/// Largest study or include file read (bytes): anything larger is not a study.
pub const MAX_FILE_BYTES: u64 = 4 << 20;

/// Designs a study's space may hold before `check` calls it too large to enumerate.
pub const MAX_SPACE_DESIGNS: f64 = 1e7;

/// Reads and validates a study file, listing every problem.
pub fn load(path: &Path) -> Result<Study, StudyError> {
    let mut loader = Loader::default();
    match loader.read_file(path, false) {
        Some(bytes) => loader.load_bytes(&bytes, path),
        None => Err(loader.into_error()),
    }
}

/// Validates study text as if it were the file `virtual_path` (used in every message and to
/// resolve `study.include` paths, which are read from disk relative to its folder).
pub fn load_str(text: &str, virtual_path: &Path) -> Result<Study, StudyError> {
    load_bytes(text.as_bytes(), virtual_path)
}

/// Validates raw file contents as if they were the file `virtual_path`: the entry point of
/// [`load`] after reading, and of the fuzz target. Never panics.
pub fn load_bytes(bytes: &[u8], virtual_path: &Path) -> Result<Study, StudyError> {
    Loader::default().load_bytes(bytes, virtual_path)
}

/// A parsed document: the value tree plus the file and line of every key.
struct Document {
    table: toml::Table,
    lines: BTreeMap<String, (PathBuf, usize)>,
    /// The text does not end with a newline (a hint that the file was cut short).
    unterminated: Option<usize>,
}

impl Document {
    fn line_of(&self, key: &str) -> usize {
        self.lines.get(key).map(|(_, l)| *l).unwrap_or(0)
    }
}

#[derive(Default)]
struct Loader {
    problems: Vec<Problem>,
}

fn line_starts(text: &str) -> Vec<usize> {
    std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .collect()
}

fn line_at(starts: &[usize], offset: usize) -> usize {
    match starts.binary_search(&offset) {
        Ok(i) => i + 1,
        Err(i) => i.max(1),
    }
}

fn record_lines(
    file: &Path,
    starts: &[usize],
    prefix: &str,
    table: &DeTable<'_>,
    out: &mut BTreeMap<String, (PathBuf, usize)>,
) {
    for (k, v) in table.iter() {
        let path = join(prefix, k.get_ref());
        out.insert(
            path.clone(),
            (file.to_path_buf(), line_at(starts, k.span().start)),
        );
        match v.get_ref() {
            DeValue::Table(t) => record_lines(file, starts, &path, t, out),
            DeValue::Array(a) => {
                for (i, item) in a.iter().enumerate() {
                    if let DeValue::Table(t) = item.get_ref() {
                        let ipath = format!("{path}[{i}]");
                        out.insert(
                            ipath.clone(),
                            (file.to_path_buf(), line_at(starts, item.span().start)),
                        );
                        record_lines(file, starts, &ipath, t, out);
                    }
                }
            }
            _ => {}
        }
    }
}

/// A number for messages: at most 10 significant digits, no representation noise
/// (`0.015`, not `0.015000000000000001`).
fn nice(v: f64) -> String {
    let rounded = format!("{v:.9e}").parse::<f64>().unwrap_or(v);
    if rounded != 0.0 && rounded.is_finite() && !(1e-4..1e15).contains(&rounded.abs()) {
        format!("{rounded:e}")
    } else {
        format!("{rounded}")
    }
}

impl Loader {
    fn push(&mut self, file: &Path, line: usize, key: &str, message: impl Into<String>) {
        self.problems.push(Problem {
            file: file.to_path_buf(),
            line,
            key: key.to_string(),
            message: message.into(),
        });
    }

    fn into_error(mut self) -> StudyError {
        self.problems.sort();
        self.problems.dedup();
        if self.problems.is_empty() {
            // Never an error without a reason.
            self.problems.push(Problem {
                file: PathBuf::new(),
                line: 0,
                key: String::new(),
                message: "the study is invalid".to_string(),
            });
        }
        StudyError {
            problems: self.problems,
        }
    }

    /// Reads at most [`MAX_FILE_BYTES`] of a file. An include must be a regular file (a study
    /// may be read from a pipe, an include never: `/dev/stdin` or a FIFO would block).
    fn read_file(&mut self, path: &Path, include: bool) -> Option<Vec<u8>> {
        let what = if include { "included file" } else { "file" };
        match std::fs::metadata(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                self.push(path, 0, "", format!("the {what} does not exist"));
                return None;
            }
            Err(e) => {
                self.push(path, 0, "", format!("cannot read the {what}: {e}"));
                return None;
            }
            Ok(m) if m.is_dir() => {
                self.push(
                    path,
                    0,
                    "",
                    format!("the {what} is a directory, not a TOML file"),
                );
                return None;
            }
            Ok(m) if include && !m.is_file() => {
                self.push(path, 0, "", "an included file must be a regular file");
                return None;
            }
            Ok(m) if m.is_file() && m.len() > MAX_FILE_BYTES => {
                self.push(path, 0, "", too_large(m.len()));
                return None;
            }
            Ok(_) => {}
        }
        let mut bytes = Vec::new();
        let read = std::fs::File::open(path)
            .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes));
        match read {
            Err(e) => {
                self.push(path, 0, "", format!("cannot read the {what}: {e}"));
                None
            }
            Ok(n) if n as u64 > MAX_FILE_BYTES => {
                self.push(path, 0, "", too_large(n as u64));
                None
            }
            Ok(_) => Some(bytes),
        }
    }

    /// The bytes as TOML text, or a problem saying why they are not.
    fn decode<'b>(&mut self, bytes: &'b [u8], path: &Path, include: bool) -> Option<&'b str> {
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        // An included parameter file may be empty; a study may not.
        if !include && bytes.iter().all(|b| b.is_ascii_whitespace()) {
            self.push(
                path,
                0,
                "",
                "the file is empty: a study needs at least [study], [clutch], [space], [constraints], [objectives], [search] and [rule]",
            );
            return None;
        }
        if bytes.starts_with(b"\xFF\xFE") || bytes.starts_with(b"\xFE\xFF") {
            self.push(
                path,
                0,
                "",
                "the file is UTF-16 text: save it as UTF-8 (TOML files are UTF-8)",
            );
            return None;
        }
        if let Some(at) = bytes.iter().position(|&b| b == 0) {
            let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
            self.push(
                path,
                line,
                "",
                "the file is binary (contains NUL bytes), not a TOML study",
            );
            return None;
        }
        match std::str::from_utf8(bytes) {
            Ok(t) => Some(t),
            Err(e) => {
                let at = e.valid_up_to();
                let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
                let byte = bytes.get(at).copied().unwrap_or(0);
                self.push(
                    path,
                    line,
                    "",
                    format!(
                        "the file is not UTF-8 text (invalid byte 0x{byte:02X} at offset {at}), not a TOML study"
                    ),
                );
                None
            }
        }
    }

    /// Parses TOML text, reporting every syntax error.
    fn parse(&mut self, text: &str, path: &Path) -> Option<Document> {
        let starts = line_starts(text);
        let last_line = starts.len();
        let unterminated = (!text.is_empty() && !text.ends_with('\n')).then_some(last_line);
        let (de, errors) = DeTable::parse_recoverable(text);
        if !errors.is_empty() {
            // One error per line (the parser's follow-on complaints about the same line add
            // nothing), and no endless cascade after an unclosed bracket.
            const MAX_SYNTAX_ERRORS: usize = 20;
            let mut lines_seen = BTreeSet::new();
            let total = errors.len();
            for e in errors {
                let line = e.span().map(|s| line_at(&starts, s.start)).unwrap_or(0);
                if !lines_seen.insert(line) {
                    continue;
                }
                if lines_seen.len() > MAX_SYNTAX_ERRORS {
                    self.push(
                        path,
                        line,
                        "",
                        format!(
                            "further TOML syntax errors not listed ({total} in all): fix the first ones"
                        ),
                    );
                    break;
                }
                let hint = if unterminated == Some(line) {
                    " (the file ends here without a newline: is it truncated?)"
                } else {
                    ""
                };
                self.push(
                    path,
                    line,
                    "",
                    format!("TOML syntax error: {}{hint}", e.message().trim()),
                );
            }
            return None;
        }
        let mut lines = BTreeMap::new();
        record_lines(path, &starts, "", de.get_ref(), &mut lines);
        let table: toml::Table = match toml::from_str(text) {
            Ok(t) => t,
            Err(e) => {
                let line = e.span().map(|s| line_at(&starts, s.start)).unwrap_or(0);
                self.push(
                    path,
                    line,
                    "",
                    format!("TOML error: {}", e.message().trim()),
                );
                return None;
            }
        };
        Some(Document {
            table,
            lines,
            unterminated,
        })
    }

    fn load_bytes(mut self, bytes: &[u8], path: &Path) -> Result<Study, StudyError> {
        let Some(text) = self.decode(bytes, path, false) else {
            return Err(self.into_error());
        };
        let Some(mut doc) = self.parse(text, path) else {
            return Err(self.into_error());
        };
        if doc.table.is_empty() {
            self.push(
                path,
                0,
                "",
                "the file holds no keys (only comments or blank lines): a study needs at least [study], [clutch], [space], [constraints], [objectives], [search] and [rule]",
            );
            return Err(self.into_error());
        }
        let includes = self.includes(path, &mut doc);
        let study = self.build(path, &doc, includes);
        match study {
            Some(s) if self.problems.is_empty() => Ok(s),
            _ => {
                if let Some(line) = doc.unterminated {
                    self.push(
                        path,
                        line,
                        "",
                        "the file does not end with a newline: it may be truncated (cut short)",
                    );
                }
                Err(self.into_error())
            }
        }
    }

    /// Resolves and merges `study.include` files; returns the resolved paths.
    fn includes(&mut self, path: &Path, doc: &mut Document) -> Vec<PathBuf> {
        let key = "study.include";
        let Some(list) = doc
            .table
            .get("study")
            .and_then(|s| s.as_table())
            .and_then(|s| s.get("include"))
            .cloned()
        else {
            return Vec::new();
        };
        let line = doc.line_of(key);
        let file = doc
            .lines
            .get(key)
            .map(|(f, _)| f.clone())
            .unwrap_or_else(|| path.to_path_buf());
        let names: Vec<String> = match list {
            toml::Value::String(s) => vec![s],
            toml::Value::Array(a) => {
                let mut names = Vec::new();
                for v in a {
                    match v {
                        toml::Value::String(s) => names.push(s),
                        other => self.push(
                            &file,
                            line,
                            key,
                            format!("must hold file paths (strings), found {}", other.type_str()),
                        ),
                    }
                }
                names
            }
            other => {
                self.push(
                    &file,
                    line,
                    key,
                    format!(
                        "must be a file path or an array of file paths, got {}",
                        other.type_str()
                    ),
                );
                Vec::new()
            }
        };
        let base = path.parent().unwrap_or(Path::new("."));
        let me = std::fs::canonicalize(path).ok();
        let mut seen = BTreeSet::new();
        let mut includes = Vec::new();
        for name in names {
            if name.trim().is_empty() {
                self.push(&file, line, key, "an include path is empty");
                continue;
            }
            if name.contains('\0') {
                self.push(&file, line, key, "an include path contains a NUL character");
                continue;
            }
            let inc_path = base.join(&name);
            let canonical = std::fs::canonicalize(&inc_path).ok();
            if canonical.is_some() && canonical == me {
                self.push(
                    &file,
                    line,
                    key,
                    format!("`{name}` includes the study itself"),
                );
                continue;
            }
            if !seen.insert(canonical.clone().unwrap_or_else(|| inc_path.clone())) {
                self.push(&file, line, key, format!("`{name}` is included twice"));
                continue;
            }
            includes.push(inc_path.clone());
            // Problems reading an include are reported at the include key of the study.
            let mut sub = Loader::default();
            let inc = sub.read_file(&inc_path, true).and_then(|bytes| {
                let text = sub.decode(&bytes, &inc_path, true)?.to_string();
                sub.parse(&text, &inc_path)
            });
            for p in sub.problems {
                let where_ = if p.line > 0 {
                    format!("{}:{}", inc_path.display(), p.line)
                } else {
                    inc_path.display().to_string()
                };
                let message = if p.message.contains("does not exist") {
                    format!(
                        "included file `{name}` does not exist (looked for {})",
                        inc_path.display()
                    )
                } else {
                    format!("included file `{name}` ({where_}): {}", p.message)
                };
                self.push(&file, line, key, message);
            }
            if let Some(inc) = inc {
                self.merge(doc, inc);
            }
        }
        includes
    }

    /// Merges an included document into the study document; a key present in both is an error.
    fn merge(&mut self, into: &mut Document, inc: Document) {
        fn walk(
            loader: &mut Loader,
            into: &mut toml::Table,
            from: toml::Table,
            prefix: &str,
            lines_into: &BTreeMap<String, (PathBuf, usize)>,
            lines_from: &BTreeMap<String, (PathBuf, usize)>,
        ) {
            for (k, v) in from {
                let path = join(prefix, &k);
                match (into.get_mut(&k), v) {
                    (Some(toml::Value::Table(a)), toml::Value::Table(b)) => {
                        walk(loader, a, b, &path, lines_into, lines_from)
                    }
                    (Some(_), _) => {
                        let (f, l) = lines_from.get(&path).cloned().unwrap_or_default();
                        let (f0, l0) = lines_into.get(&path).cloned().unwrap_or_default();
                        loader.push(
                            &f,
                            l,
                            &path,
                            format!(
                                "set both here and in {}:{l0}; a key may be set in one place only",
                                f0.display()
                            ),
                        );
                    }
                    (None, v) => {
                        into.insert(k, v);
                    }
                }
            }
        }
        let lines_into = into.lines.clone();
        walk(
            self,
            &mut into.table,
            inc.table,
            "",
            &lines_into,
            &inc.lines,
        );
        for (k, v) in inc.lines {
            into.lines.entry(k).or_insert(v);
        }
    }
}

fn too_large(len: u64) -> String {
    format!(
        "the file is too large to be a study ({len} bytes or more; the limit is {MAX_FILE_BYTES})"
    )
}

/// Keys of each schema section (the key walk's reference).
mod schema {
    pub const ROOT: &[&str] = &[
        "study",
        "clutch",
        "sprag_type",
        "space",
        "constraints",
        "objectives",
        "search",
        "rule",
        "uncertainty",
        "model",
        "engine",
        "scenario",
        "solver",
    ];
    pub const STUDY: &[&str] = &["name", "description", "unit_reading", "include"];
    pub const CLUTCH: &[&str] = &[
        "sprag_count",
        "sectors",
        "sprag_width_mm",
        "limit_inner_wedge_angle_deg",
        "limit_outer_wedge_angle_deg",
        "strut_length_mm",
        "centre_offset_lateral_mm",
        "centre_offset_axial_mm",
        "design_tangential_force_n",
    ];
    pub const SPRAG_TYPE: &[&str] = &[
        "name",
        "difference_mm",
        "middle_segment_mm",
        "centre_distance_mm",
        "centre_corner_deg",
    ];
    pub const SPACE: &[&str] = &[
        "long_types",
        "difference_grid_mm",
        "long_per_sector",
        "allowed_slots",
        "sector_symmetry",
        "all_layouts",
        "two_long_types",
        "per_slot_types",
        "mixed",
    ];
    pub const GRID: &[&str] = &["start", "stop", "step"];
    pub const CONSTRAINTS: &[&str] = &[
        "enabled",
        "friction_coefficient",
        "grip_safety_factor",
        "hertz_limit_mpa",
        "ring_stress_limit_mpa",
        "pce_min_margin",
        "required_engagement_torque_n_m",
        "rated_overrun_speed_rad_s",
        "wear_applies_to",
    ];
    pub const OBJECTIVES: &[&str] = &["minimise"];
    pub const SEARCH: &[&str] = &[
        "strategy",
        "budget",
        "initial",
        "batch",
        "seed",
        "acquisition",
        "proposal",
        "hypervolume_reference",
        "robustness_samples",
        "robustness_spread",
    ];
    pub const UNCERTAINTY: &[&str] = &[
        "assumption",
        "calibrated",
        "bisection_steps",
        "scatter_builds",
        "scatter_tolerance_mm",
    ];
    pub const ASSUMPTION: &[&str] = &["key", "low", "high", "source"];
}

/// Whether a name can be written in a design SPEC (`6E`, `E@1,6`, `B@1+D@2`): a letter first,
/// then letters, digits, `_`, `-` or `.`.
fn spec_name_ok(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

/// Number of k-subsets of n items, as f64 (saturates to infinity, never overflows).
fn choose(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    let k = k.min(n - k);
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

impl Loader {
    fn build(&mut self, path: &Path, doc: &Document, includes: Vec<PathBuf>) -> Option<Study> {
        let mut r = Reader {
            loader: self,
            file: path.to_path_buf(),
            lines: &doc.lines,
            skipped: BTreeSet::new(),
        };
        let root = &doc.table;
        r.check_keys("", root, schema::ROOT);
        let empty = toml::Table::new();

        // [study]
        let study_t = r.table(root, "", "study", true).unwrap_or(&empty);
        r.check_keys("study", study_t, schema::STUDY);
        let name = r.string(study_t, "study", "name", true).unwrap_or_default();
        if study_t.get("name").is_some_and(toml::Value::is_str) {
            if name.trim().is_empty() {
                r.bad(
                    "study.name",
                    "must not be empty (it names the output folder)",
                );
            } else if name.len() > 100
                || !name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                r.bad(
                    "study.name",
                    "must use only letters, digits, '_' and '-', at most 100 (it names the output folder)",
                );
            }
        }
        let description = r
            .string(study_t, "study", "description", false)
            .unwrap_or_default();
        let unit_reading = match r.string(study_t, "study", "unit_reading", true).as_deref() {
            Some("rad") => Some(UnitReading::Rad),
            Some("deg") => Some(UnitReading::Deg),
            Some(other) => {
                r.bad(
                    "study.unit_reading",
                    format!("must be \"rad\" or \"deg\", got \"{other}\""),
                );
                None
            }
            None => None,
        };

        // [clutch]
        let clutch_t = r.table(root, "", "clutch", true).unwrap_or(&empty);
        r.check_keys("clutch", clutch_t, schema::CLUTCH);
        let sprag_count = r.count(clutch_t, "clutch", "sprag_count", 1, 200, true);
        let sectors = r.count(clutch_t, "clutch", "sectors", 1, 200, true);
        if let (Some(n), Some(s)) = (sprag_count, sectors)
            && n % s != 0
        {
            r.bad(
                "clutch.sectors",
                format!("{n} sprags cannot form {s} identical sectors ({s} does not divide {n})"),
            );
        }
        let deg = |r: &mut Reader, k: &str| {
            r.positive(clutch_t, "clutch", k, 90.0, true)
                .map(f64::to_radians)
        };
        let mm = |r: &mut Reader, k: &str| {
            r.positive(clutch_t, "clutch", k, 1000.0, true)
                .map(|v| v * 1e-3)
        };
        let sprag_width = mm(&mut r, "sprag_width_mm");
        let v_lim = deg(&mut r, "limit_inner_wedge_angle_deg");
        let w_lim = deg(&mut r, "limit_outer_wedge_angle_deg");
        if let (Some(v), Some(w)) = (v_lim, w_lim)
            && w >= v
        {
            r.bad(
                "clutch.limit_outer_wedge_angle_deg",
                format!(
                    "the outer wedge angle W = {}° must be smaller than the inner one V = {}° (V − W = φ > 0 always)",
                    nice(w.to_degrees()),
                    nice(v.to_degrees())
                ),
            );
        }
        let strut = mm(&mut r, "strut_length_mm");
        let ex = mm(&mut r, "centre_offset_lateral_mm");
        let ey = mm(&mut r, "centre_offset_axial_mm");
        let ft = r.positive(clutch_t, "clutch", "design_tangential_force_n", 1e7, true);
        let clutch = match (
            sprag_count,
            sectors,
            sprag_width,
            v_lim,
            w_lim,
            strut,
            ex,
            ey,
            ft,
        ) {
            (
                Some(n),
                Some(s),
                Some(b),
                Some(v),
                Some(w),
                Some(l),
                Some(ex),
                Some(ey),
                Some(ft),
            ) => Some(ClutchSpec {
                sprag_count: n,
                sectors: s,
                sprag_width_m: b,
                limit_inner_wedge_angle_rad: v,
                limit_outer_wedge_angle_rad: w,
                strut_length_m: l,
                centre_offset_lateral_m: ex,
                centre_offset_axial_m: ey,
                design_tangential_force_n: ft,
            }),
            _ => None,
        };
        let cannot_build = |d_mm: f64, ey_m: f64| {
            format!(
                "Δ = {} mm is not below the axial cam-centre offset clutch.centre_offset_axial_mm = {} mm: \
                 the long sprag's axial offset e_y0 − Δ would be ≤ 0, so the sprag cannot be built",
                nice(d_mm),
                nice(ey_m * 1e3)
            )
        };

        // [[sprag_type]]
        let mut types = Vec::new();
        let mut types_ok = true;
        match root.get("sprag_type") {
            Some(toml::Value::Array(items)) => {
                for (i, item) in items.iter().enumerate() {
                    let key = format!("sprag_type[{i}]");
                    let Some(t) = item.as_table() else {
                        r.bad(&key, "must be a table ([[sprag_type]])");
                        types_ok = false;
                        continue;
                    };
                    r.check_keys(&key, t, schema::SPRAG_TYPE);
                    let name = r.string(t, &key, "name", true);
                    if let Some(n) = &name
                        && !spec_name_ok(n)
                    {
                        r.bad(
                            &join(&key, "name"),
                            format!(
                                "type name \"{n}\" must start with a letter and use only letters, digits, '_', '-' and '.' (design SPECs such as 6{n} and {n}@1,6 name it)"
                            ),
                        );
                    }
                    let dkey = join(&key, "difference_mm");
                    let mut diff = r.number(t, &key, "difference_mm", true);
                    if let Some(d) = diff {
                        if d <= 0.0 || d > 1.0 {
                            r.bad(
                                &dkey,
                                format!(
                                    "must be a length in (0, 1] mm, got {} (Δ = 0 is the baseline sprag)",
                                    nice(d)
                                ),
                            );
                            diff = None;
                        } else if let Some(ey) = ey
                            && d * 1e-3 >= ey
                        {
                            r.bad(&dkey, cannot_build(d, ey));
                        }
                    }
                    let _ = r.positive(t, &key, "middle_segment_mm", 1000.0, false);
                    let e = r.positive(t, &key, "centre_distance_mm", 1000.0, false);
                    let corner = r.number(t, &key, "centre_corner_deg", false);
                    if let Some(c) = corner
                        && c.abs() >= 90.0
                    {
                        r.bad(
                            &join(&key, "centre_corner_deg"),
                            format!("must be an angle in (−90, 90)°, got {}", nice(c)),
                        );
                    }
                    match (name, diff) {
                        (Some(name), Some(d)) => {
                            if name == "baseline" {
                                r.bad(
                                    &join(&key, "name"),
                                    "\"baseline\" is reserved for the Δ = 0 sprag",
                                );
                            }
                            if types.iter().any(|t: &SpragTypeSpec| t.name == name) {
                                r.bad(
                                    &join(&key, "name"),
                                    format!("type \"{name}\" is defined twice"),
                                );
                            }
                            types.push(SpragTypeSpec {
                                name,
                                difference_m: d * 1e-3,
                                printed_centre_distance_m: e.map(|v| v * 1e-3),
                                printed_centre_corner_rad: corner.map(f64::to_radians),
                            });
                        }
                        _ => types_ok = false,
                    }
                }
            }
            Some(_) => {
                r.bad("sprag_type", "must be an array of tables ([[sprag_type]])");
                types_ok = false;
            }
            None => {}
        }
        let type_names: Vec<&str> = types.iter().map(|t| t.name.as_str()).collect();
        // Names declared, even by a type that failed its checks (not reported again below).
        let declared: BTreeSet<&str> = match root.get("sprag_type") {
            Some(toml::Value::Array(items)) => items
                .iter()
                .filter_map(|t| t.get("name").and_then(toml::Value::as_str))
                .collect(),
            _ => BTreeSet::new(),
        };

        // [space]
        let space_t = r.table(root, "", "space", true).unwrap_or(&empty);
        r.check_keys("space", space_t, schema::SPACE);
        let long_types = r
            .strings(space_t, "space", "long_types", false)
            .unwrap_or_default();
        r.no_duplicates("space.long_types", &long_types);
        let grid = match space_t.get("difference_grid_mm") {
            None => None,
            Some(toml::Value::Table(g)) => {
                let k = "space.difference_grid_mm";
                r.check_keys(k, g, schema::GRID);
                let start = r.number(g, k, "start", true);
                let stop = r.number(g, k, "stop", true);
                let step = r.number(g, k, "step", true);
                match (start, stop, step) {
                    (Some(a), Some(b), Some(s))
                        if s > 0.0
                            && b >= a
                            && a >= 0.0
                            && (b - a) / s < (DifferenceGrid::MAX_POINTS - 1) as f64 =>
                    {
                        if let Some(ey) = ey
                            && b * 1e-3 >= ey
                        {
                            r.bad(&join(k, "stop"), cannot_build(b, ey));
                        }
                        Some(DifferenceGrid {
                            start_m: a * 1e-3,
                            stop_m: b * 1e-3,
                            step_m: s * 1e-3,
                        })
                    }
                    (Some(a), Some(b), Some(s)) => {
                        r.bad(
                            k,
                            format!(
                                "needs 0 <= start <= stop, step > 0 and at most {} points, got start = {}, stop = {}, step = {}",
                                DifferenceGrid::MAX_POINTS - 1,
                                nice(a),
                                nice(b),
                                nice(s)
                            ),
                        );
                        None
                    }
                    _ => None,
                }
            }
            Some(other) => {
                r.bad(
                    "space.difference_grid_mm",
                    format!(
                        "must be a table {{ start, stop, step }} in mm, got {}",
                        other.type_str()
                    ),
                );
                None
            }
        };
        let slots_per_sector = match (sprag_count, sectors) {
            (Some(n), Some(s)) if s > 0 && n % s == 0 => n / s,
            _ => 0,
        };
        let long_per_sector = r
            .usizes(space_t, "space", "long_per_sector", true)
            .unwrap_or_default();
        r.no_duplicates("space.long_per_sector", &long_per_sector);
        let allowed_slots = r
            .usizes(space_t, "space", "allowed_slots", true)
            .unwrap_or_default();
        r.no_duplicates("space.allowed_slots", &allowed_slots);
        for &s in &allowed_slots {
            if slots_per_sector > 0 && s >= slots_per_sector {
                r.bad(
                    "space.allowed_slots",
                    format!(
                        "slot {s} is outside a sector of {slots_per_sector} slots (0..={})",
                        slots_per_sector - 1
                    ),
                );
            }
        }
        let distinct_allowed = allowed_slots.iter().collect::<BTreeSet<_>>().len();
        if space_t.contains_key("allowed_slots")
            && allowed_slots.is_empty()
            && space_t
                .get("allowed_slots")
                .is_some_and(toml::Value::is_array)
            && (!long_types.is_empty() || grid.is_some())
        {
            r.bad(
                "space.allowed_slots",
                "lists no slot: long types need at least one allowed slot",
            );
        }
        if space_t
            .get("long_per_sector")
            .is_some_and(toml::Value::is_array)
            && long_per_sector.is_empty()
            && (!long_types.is_empty() || grid.is_some())
        {
            r.bad(
                "space.long_per_sector",
                "lists no count: give the long sprags per sector to consider (e.g. [1, 2])",
            );
        }
        for &c in &long_per_sector {
            if c == 0 || c > distinct_allowed {
                r.bad(
                    "space.long_per_sector",
                    format!(
                        "{c} long sprags per sector do not fit the {distinct_allowed} allowed slots (counts are 1..={distinct_allowed})"
                    ),
                );
            }
        }
        let sector_symmetry = r
            .boolean(space_t, "space", "sector_symmetry")
            .unwrap_or(true);
        let all_layouts = r.boolean(space_t, "space", "all_layouts").unwrap_or(true);
        let two_long_types = r
            .boolean(space_t, "space", "two_long_types")
            .unwrap_or(false);
        let per_slot_types = r
            .boolean(space_t, "space", "per_slot_types")
            .unwrap_or(false);
        // Spaces that cannot be enumerated are searched over their encoding, which knows every
        // layout: the "most uniform layout only" restriction does not apply there.
        let open_space = per_slot_types || !sector_symmetry;
        if open_space && !all_layouts {
            r.bad(
                if per_slot_types {
                    "space.per_slot_types"
                } else {
                    "space.sector_symmetry"
                },
                "a space searched over its encoding (per_slot_types = true or sector_symmetry = false) needs all_layouts = true",
            );
        }
        let mut mixed: Vec<MixedSpec> = Vec::new();
        if let Some(v) = space_t.get("mixed") {
            match v {
                toml::Value::Array(items) => {
                    for (i, item) in items.iter().enumerate() {
                        let key = format!("space.mixed[{i}]");
                        let Some(t) = item.as_table() else {
                            r.bad(&key, "must be a table ([[space.mixed]])");
                            continue;
                        };
                        let name = r.string(t, &key, "name", true).unwrap_or_default();
                        let nkey = join(&key, "name");
                        if t.get("name").is_some_and(toml::Value::is_str) {
                            if !spec_name_ok(&name) {
                                r.bad(
                                    &nkey,
                                    format!(
                                        "design name \"{name}\" must start with a letter and use only letters, digits, '_', '-' and '.'"
                                    ),
                                );
                            } else if name == "baseline" || type_names.contains(&name.as_str()) {
                                r.bad(
                                    &nkey,
                                    format!(
                                        "design name \"{name}\" is already the name of a sprag type or of the baseline"
                                    ),
                                );
                            } else if mixed.iter().any(|m| m.name == name) {
                                r.bad(&nkey, format!("design name \"{name}\" is used twice"));
                            }
                        }
                        let mut slots = Vec::new();
                        for (tk, tv) in t {
                            if tk == "name" {
                                continue;
                            }
                            let k2 = join(&key, tk);
                            if !types.iter().any(|t| &t.name == tk) {
                                if declared.contains(tk.as_str()) {
                                    continue; // the type itself is reported
                                }
                                let hint = if types_ok {
                                    did_you_mean(tk, &type_names)
                                } else {
                                    String::new()
                                };
                                r.bad(
                                    &k2,
                                    format!(
                                        "`{tk}` is not a sprag type{hint} (a [[space.mixed]] design holds `name` and `TYPE = [slots]`)"
                                    ),
                                );
                                continue;
                            }
                            if !tv.is_array() {
                                r.bad(
                                    &k2,
                                    format!(
                                        "must be an array of slots within a sector, got {}",
                                        tv.type_str()
                                    ),
                                );
                                continue;
                            }
                            let Some(list) = r.usizes(t, &key, tk, true) else {
                                continue;
                            };
                            for &s in &list {
                                if slots_per_sector > 0 && s >= slots_per_sector {
                                    r.bad(
                                        &k2,
                                        format!(
                                            "slot {s} is outside a sector of {slots_per_sector} slots (0..={})",
                                            slots_per_sector - 1
                                        ),
                                    );
                                }
                            }
                            if list.is_empty() {
                                r.bad(&k2, "lists no slot");
                            }
                            slots.push((tk.clone(), list));
                        }
                        // File order is not kept by every TOML table: sort by type name.
                        slots.sort();
                        let mut seen = BTreeSet::new();
                        for (_, list) in &slots {
                            for s in list {
                                if !seen.insert(*s) {
                                    r.bad(&key, format!("slot {s} is given twice"));
                                }
                            }
                        }
                        if slots.is_empty() {
                            r.bad(&key, "names no long type with its slots (e.g. B = [1])");
                        }
                        mixed.push(MixedSpec { name, slots });
                    }
                }
                other => r.bad(
                    "space.mixed",
                    format!(
                        "must be an array of tables ([[space.mixed]]), got {}",
                        other.type_str()
                    ),
                ),
            }
        }
        if types_ok || !declared.is_empty() {
            for lt in &long_types {
                if !type_names.contains(&lt.as_str()) && !declared.contains(lt.as_str()) {
                    r.bad(
                        "space.long_types",
                        format!(
                            "`{lt}` is not a defined sprag type{}",
                            did_you_mean(lt, &type_names)
                        ),
                    );
                }
            }
        }
        if let Some(g) = grid {
            for (i, t) in types.iter().enumerate() {
                if !g.contains(t.difference_m) {
                    r.bad(
                        &format!("sprag_type[{i}].difference_mm"),
                        format!(
                            "Δ = {} mm of type \"{}\" is off the declared grid {}..={} mm step {} mm (space.difference_grid_mm)",
                            nice(t.difference_m * 1e3),
                            t.name,
                            nice(g.start_m * 1e3),
                            nice(g.stop_m * 1e3),
                            nice(g.step_m * 1e3)
                        ),
                    );
                }
            }
        }
        if long_types.is_empty() && grid.is_none() && mixed.is_empty() {
            r.bad(
                "space",
                "declares no long sprag: give long_types, a difference_grid_mm, or [[space.mixed]] designs",
            );
        }
        // The size of the space, so that a run cannot set out on an endless enumeration.
        {
            let n_types = if !long_types.is_empty() {
                long_types.len()
            } else {
                grid.map(|g| g.points().len()).unwrap_or(0)
            } as f64;
            let a = distinct_allowed;
            let mut size = mixed.len() as f64 + 1.0;
            for &k in &long_per_sector {
                if k == 0 || k > a {
                    continue; // reported above
                }
                let layouts = if all_layouts { choose(a, k) } else { 1.0 };
                size += n_types * layouts;
                if two_long_types {
                    let pairs = n_types * (n_types - 1.0) / 2.0;
                    size += pairs * layouts * (2f64.powi(k.min(1000) as i32) - 2.0).max(0.0);
                }
            }
            if size > MAX_SPACE_DESIGNS && !open_space {
                r.bad(
                    "space",
                    format!(
                        "holds about {size:.2e} candidate designs, more than {MAX_SPACE_DESIGNS:.0e}: narrow the types, long_per_sector or allowed_slots, or set all_layouts = false"
                    ),
                );
            }
        }

        // [constraints]
        let cons_t = r.table(root, "", "constraints", true).unwrap_or(&empty);
        r.check_keys("constraints", cons_t, schema::CONSTRAINTS);
        let enabled = r
            .strings(cons_t, "constraints", "enabled", true)
            .unwrap_or_default();
        r.no_duplicates("constraints.enabled", &enabled);
        for c in &enabled {
            if !CONSTRAINT_NAMES.contains(&c.as_str()) {
                r.bad(
                    "constraints.enabled",
                    format!(
                        "unknown constraint `{c}`{}",
                        did_you_mean(c, &CONSTRAINT_NAMES)
                    ),
                );
            }
        }
        let friction = r.positive(cons_t, "constraints", "friction_coefficient", 1.0, true);
        let sf = r.positive(cons_t, "constraints", "grip_safety_factor", 10.0, true);
        let hertz = r.positive(cons_t, "constraints", "hertz_limit_mpa", 1e5, true);
        let ring = r.positive(cons_t, "constraints", "ring_stress_limit_mpa", 1e5, true);
        let pce = r.number(cons_t, "constraints", "pce_min_margin", true);
        let pce = match pce {
            Some(p) if !(0.0..1.0).contains(&p) => {
                r.bad(
                    "constraints.pce_min_margin",
                    format!("must be a fraction in [0, 1), got {}", nice(p)),
                );
                None
            }
            p => p,
        };
        let treq = r.positive(
            cons_t,
            "constraints",
            "required_engagement_torque_n_m",
            1e6,
            false,
        );
        let rated = r.positive(
            cons_t,
            "constraints",
            "rated_overrun_speed_rad_s",
            1e5,
            true,
        );
        let wear_scope = match r
            .string(cons_t, "constraints", "wear_applies_to", false)
            .as_deref()
        {
            None | Some("all") => WearScope::All,
            Some("short") => WearScope::Short,
            Some(other) => {
                r.bad(
                    "constraints.wear_applies_to",
                    format!("must be \"all\" or \"short\", got \"{other}\""),
                );
                WearScope::All
            }
        };

        // [objectives]
        let obj_t = r.table(root, "", "objectives", true).unwrap_or(&empty);
        r.check_keys("objectives", obj_t, schema::OBJECTIVES);
        let objectives = r
            .strings(obj_t, "objectives", "minimise", true)
            .unwrap_or_default();
        r.no_duplicates("objectives.minimise", &objectives);
        let mut objectives_ok = obj_t.get("minimise").is_some_and(toml::Value::is_array);
        for o in &objectives {
            if !OBJECTIVE_NAMES.contains(&o.as_str()) {
                objectives_ok = false;
                r.bad(
                    "objectives.minimise",
                    format!(
                        "unknown objective `{o}`{}",
                        did_you_mean(o, &OBJECTIVE_NAMES)
                    ),
                );
            }
        }
        if objectives.is_empty() && obj_t.get("minimise").is_some_and(toml::Value::is_array) {
            objectives_ok = false;
            r.bad("objectives.minimise", "needs at least one objective");
        }

        // [search]
        let search_t = r.table(root, "", "search", true).unwrap_or(&empty);
        r.check_keys("search", search_t, schema::SEARCH);
        let strategy = r
            .string(search_t, "search", "strategy", true)
            .unwrap_or_default();
        if search_t.get("strategy").is_some_and(toml::Value::is_str)
            && strategy != "exhaustive"
            && strategy != "surrogate"
        {
            r.bad(
                "search.strategy",
                format!("must be \"exhaustive\" or \"surrogate\", got \"{strategy}\""),
            );
        }
        let budget = r
            .count(search_t, "search", "budget", 1, 10_000_000, true)
            .unwrap_or(0);
        let initial = r
            .count(search_t, "search", "initial", 1, 10_000_000, true)
            .unwrap_or(0);
        let batch = r
            .count(search_t, "search", "batch", 1, 10_000, true)
            .unwrap_or(1);
        let seed = r
            .count(search_t, "search", "seed", 0, i64::MAX as usize, true)
            .unwrap_or(0) as u64;
        let acquisition = r
            .string(search_t, "search", "acquisition", false)
            .unwrap_or_else(|| "parego".to_string());
        if acquisition != "parego" && acquisition != "ehvi" {
            r.bad(
                "search.acquisition",
                format!("must be \"parego\" or \"ehvi\", got \"{acquisition}\""),
            );
        }
        let proposal = r
            .string(search_t, "search", "proposal", false)
            .unwrap_or_else(|| if open_space { "encoding" } else { "list" }.to_string());
        if proposal != "list" && proposal != "encoding" {
            r.bad(
                "search.proposal",
                format!("must be \"list\" or \"encoding\", got \"{proposal}\""),
            );
        } else if open_space && proposal == "list" {
            r.bad(
                "search.proposal",
                "this space cannot be enumerated (per_slot_types = true or sector_symmetry = false): the surrogate must search its encoding (proposal = \"encoding\")",
            );
        }
        if open_space && strategy == "exhaustive" {
            r.bad(
                "search.strategy",
                "this space cannot be enumerated (per_slot_types = true or sector_symmetry = false): use strategy = \"surrogate\"",
            );
        }
        let hv_ref = match search_t.get("hypervolume_reference") {
            None => None,
            Some(_) => r.numbers(search_t, "search", "hypervolume_reference"),
        };
        if let Some(h) = &hv_ref
            && objectives_ok
            && h.len() != objectives.len()
        {
            r.bad(
                "search.hypervolume_reference",
                format!("has {} values for {} objectives", h.len(), objectives.len()),
            );
        }
        let robustness_samples = r
            .count(search_t, "search", "robustness_samples", 0, 100_000, false)
            .unwrap_or(0);
        let robustness_spread = r
            .number(search_t, "search", "robustness_spread", false)
            .unwrap_or(0.1);
        if !(0.0..0.9).contains(&robustness_spread) {
            r.bad(
                "search.robustness_spread",
                format!(
                    "must be a fraction in [0, 0.9), got {}",
                    nice(robustness_spread)
                ),
            );
        }
        if strategy == "surrogate" && initial > budget && budget > 0 {
            r.bad(
                "search.initial",
                format!("initial sample {initial} exceeds the budget {budget}"),
            );
        }

        // [rule]: declared here, interpreted by the search machinery; checked now so that
        // `optimize check` lists its problems too.
        let rule = r.table(root, "", "rule", true).cloned().unwrap_or_default();
        if root.get("rule").is_some_and(toml::Value::is_table) {
            r.raw_numbers("rule", &rule);
            r.check_rule(&rule, &objectives, objectives_ok);
        }
        // [uncertainty]
        let mut uncertainty = UncertaintySpec::default();
        if let Some(u_t) = r.table(root, "", "uncertainty", false) {
            r.check_keys("uncertainty", u_t, schema::UNCERTAINTY);
            if let Some(n) = r.count(u_t, "uncertainty", "bisection_steps", 0, 60, false) {
                uncertainty.bisection_steps = n;
            }
            if let Some(n) = r.count(u_t, "uncertainty", "scatter_builds", 0, 100_000, false) {
                uncertainty.scatter_builds = n;
            }
            if let Some(v) = r.number(u_t, "uncertainty", "scatter_tolerance_mm", false) {
                if v > 0.0 && v < 1.0 {
                    uncertainty.scatter_tolerance_m = v * 1e-3;
                } else {
                    r.bad(
                        "uncertainty.scatter_tolerance_mm",
                        format!("must be in (0, 1) mm, got {}", nice(v)),
                    );
                }
            }
            if u_t.contains_key("calibrated")
                && let Some(keys) = r.strings(u_t, "uncertainty", "calibrated", false)
            {
                for k in &keys {
                    if !assumption_key_ok(k) {
                        r.bad(
                            "uncertainty.calibrated",
                            format!(
                                "`{k}` is not a key of [engine], [model], [scenario] or [solver]"
                            ),
                        );
                    }
                }
                r.no_duplicates("uncertainty.calibrated", &keys);
                uncertainty.calibrated = keys;
            }
            match u_t.get("assumption") {
                None => {}
                Some(toml::Value::Array(items)) => {
                    for (i, item) in items.iter().enumerate() {
                        let sec = format!("uncertainty.assumption[{i}]");
                        let Some(at) = item.as_table() else {
                            r.bad(&sec, "must be a table ([[uncertainty.assumption]])");
                            continue;
                        };
                        r.check_keys(&sec, at, schema::ASSUMPTION);
                        let key = r.string(at, &sec, "key", true);
                        let low = r.number(at, &sec, "low", true);
                        let high = r.number(at, &sec, "high", true);
                        let source = r.string(at, &sec, "source", false).unwrap_or_default();
                        if let Some(k) = &key
                            && !(assumption_key_ok(k) || constraint_number_key(k))
                        {
                            r.bad(
                                &format!("{sec}.key"),
                                format!("`{k}` is not a numeric key of [constraints] nor a key of [engine], [model], [scenario] or [solver]"),
                            );
                        }
                        if let (Some(l), Some(h)) = (low, high)
                            && l >= h
                        {
                            r.bad(
                                &format!("{sec}.high"),
                                format!("must exceed low ({} ≥ {})", nice(l), nice(h)),
                            );
                        }
                        if let (Some(key), Some(low), Some(high)) = (key, low, high) {
                            uncertainty.assumptions.push(AssumptionSpec {
                                key,
                                low,
                                high,
                                source,
                            });
                        }
                    }
                    let keys: Vec<&str> = uncertainty
                        .assumptions
                        .iter()
                        .map(|a| a.key.as_str())
                        .collect();
                    r.no_duplicates("uncertainty.assumption", &keys);
                }
                Some(_) => r.bad(
                    "uncertainty.assumption",
                    "must be an array of tables ([[uncertainty.assumption]])",
                ),
            }
        }
        let mut parameter_sections = BTreeMap::new();
        for s in Study::PARAMETER_SECTIONS {
            if let Some(t) = r.table(root, "", s, false) {
                r.raw_numbers(s, t);
                parameter_sections.insert(s.to_string(), t.clone());
            }
        }

        let study = Study {
            file: path.to_path_buf(),
            name,
            description,
            unit_reading: unit_reading?,
            includes,
            clutch: clutch?,
            types,
            space: SpaceSpec {
                long_types,
                difference_grid: grid,
                long_per_sector,
                allowed_slots,
                sector_symmetry,
                all_layouts,
                two_long_types,
                per_slot_types,
                mixed,
            },
            constraints: ConstraintSpec {
                enabled,
                friction_coefficient: friction?,
                grip_safety_factor: sf?,
                hertz_limit_pa: hertz? * 1e6,
                ring_stress_limit_pa: ring? * 1e6,
                pce_min_margin: pce?,
                required_engagement_torque_n_m: treq,
                rated_overrun_speed_rad_s: rated?,
                wear_scope,
            },
            objectives,
            search: SearchSpec {
                strategy,
                budget,
                initial,
                batch,
                seed,
                acquisition,
                proposal,
                hypervolume_reference: hv_ref,
                robustness_samples,
                robustness_spread,
            },
            rule,
            uncertainty,
            parameter_sections,
            key_lines: doc.lines.clone(),
            document: doc.table.clone(),
        };
        Some(study)
    }
}

/// Whether a dotted key names a value of a raw parameter section (`engine.restitution`,
/// `model.liftoff.spring_preload_deflection_deg`): the section is checked here, the key itself
/// when the parameters are read.
fn assumption_key_ok(key: &str) -> bool {
    match key.split_once('.') {
        Some((section, rest)) => {
            Study::PARAMETER_SECTIONS.contains(&section)
                && !rest.is_empty()
                && rest.split('.').all(|p| !p.is_empty())
        }
        None => false,
    }
}

/// Whether a dotted key is a numeric key of `[constraints]`.
fn constraint_number_key(key: &str) -> bool {
    key.strip_prefix("constraints.")
        .is_some_and(|k| k != "enabled" && schema::CONSTRAINTS.contains(&k))
}

/// " (did you mean `x`?)" when a known name is close, else "".
pub fn did_you_mean(word: &str, known: &[&str]) -> String {
    let best = known
        .iter()
        .map(|k| (strsim::jaro_winkler(word, k), *k))
        .filter(|(s, _)| *s > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0));
    match best {
        Some((_, k)) => format!(" (did you mean `{k}`?)"),
        None => String::new(),
    }
}

/// Key-walk helper: reads typed values and records problems with their lines.
struct Reader<'a> {
    loader: &'a mut Loader,
    file: PathBuf,
    lines: &'a BTreeMap<String, (PathBuf, usize)>,
    /// Sections reported missing or malformed: their keys are not reported one by one.
    skipped: BTreeSet<String>,
}

fn join(section: &str, key: &str) -> String {
    if section.is_empty() {
        key.to_string()
    } else {
        format!("{section}.{key}")
    }
}

/// Largest magnitude accepted in the raw parameter sections (SI): beyond it a number is a
/// typo or a unit slip, whatever the parameter.
const RAW_ABSURD: f64 = 1e30;

impl Reader<'_> {
    fn bad(&mut self, key: &str, message: impl Into<String>) {
        let (file, line) = self.place(key);
        self.loader.push(&file, line, key, message);
    }

    /// File and line of a key; for a missing key, those of its section (or the nearest
    /// enclosing one that has a line).
    fn place(&self, key: &str) -> (PathBuf, usize) {
        let mut k = key;
        loop {
            if let Some(p) = self.lines.get(k) {
                return p.clone();
            }
            match k.rsplit_once('.') {
                Some((section, _)) => k = section,
                None => return (self.file.clone(), 0),
            }
        }
    }

    fn line(&self, key: &str) -> usize {
        self.lines.get(key).map(|(_, l)| *l).unwrap_or(0)
    }

    fn check_keys(&mut self, section: &str, table: &toml::Table, known: &[&str]) {
        for k in table.keys() {
            if !known.contains(&k.as_str()) {
                // A known key with another (or no) unit suffix beats a spelling hint: it says
                // what is really wrong.
                let unit_hint = unit_suffix_hint(k, known);
                let hint = if unit_hint.is_empty() {
                    did_you_mean(k, known)
                } else {
                    unit_hint
                };
                let where_ = if section.is_empty() {
                    "at the top level".to_string()
                } else {
                    format!("in [{section}]")
                };
                self.bad(&join(section, k), format!("unknown key {where_}{hint}"));
            }
        }
    }

    /// No entry of a list twice.
    fn no_duplicates<T: Ord + fmt::Display>(&mut self, key: &str, items: &[T]) {
        let mut seen = BTreeSet::new();
        for x in items {
            if !seen.insert(x) {
                self.bad(key, format!("lists `{x}` twice"));
            }
        }
    }

    fn table<'t>(
        &mut self,
        parent: &'t toml::Table,
        section: &str,
        key: &str,
        required: bool,
    ) -> Option<&'t toml::Table> {
        match parent.get(key) {
            Some(toml::Value::Table(t)) => Some(t),
            Some(other) => {
                self.skipped.insert(join(section, key));
                self.bad(
                    &join(section, key),
                    format!("must be a table, got {}", other.type_str()),
                );
                None
            }
            None => {
                self.skipped.insert(join(section, key));
                if required {
                    let hint = self.missing_hint(parent, section, key);
                    self.bad(
                        &join(section, key),
                        format!("missing section [{}]{hint}", join(section, key)),
                    );
                }
                None
            }
        }
    }

    /// For a missing key: " (`x` on line N looks like it: …)" when the table holds a key with
    /// the same stem (another unit) or a close spelling.
    fn missing_hint(&self, t: &toml::Table, section: &str, key: &str) -> String {
        let stem_k = unit_stem(key);
        let candidate = t
            .keys()
            .find(|k| k.as_str() != key && unit_stem(k) == stem_k)
            .map(|k| (k, true))
            .or_else(|| {
                t.keys()
                    .filter(|k| k.as_str() != key)
                    .map(|k| (strsim::jaro_winkler(k, key), k))
                    .filter(|(s, _)| *s > 0.9)
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|(_, k)| (k, false))
            });
        match candidate {
            None => String::new(),
            Some((k, unit)) => {
                let at = match self.line(&join(section, k)) {
                    0 => String::new(),
                    l => format!(" on line {l}"),
                };
                if unit {
                    format!(
                        " (found `{k}`{at}: the schema has `{key}`, and every physical key names its unit)"
                    )
                } else {
                    format!(" (found `{k}`{at}: a misspelling of `{key}`?)")
                }
            }
        }
    }

    fn value<'t>(
        &mut self,
        t: &'t toml::Table,
        section: &str,
        key: &str,
        required: bool,
    ) -> Option<&'t toml::Value> {
        let v = t.get(key);
        if v.is_none() && required && !self.skipped.contains(section) {
            let hint = self.missing_hint(t, section, key);
            self.bad(&join(section, key), format!("missing required key{hint}"));
        }
        v
    }

    fn string(
        &mut self,
        t: &toml::Table,
        section: &str,
        key: &str,
        required: bool,
    ) -> Option<String> {
        match self.value(t, section, key, required)? {
            toml::Value::String(s) => Some(s.clone()),
            other => {
                self.bad(
                    &join(section, key),
                    format!("must be a string, got {}", other.type_str()),
                );
                None
            }
        }
    }

    fn boolean(&mut self, t: &toml::Table, section: &str, key: &str) -> Option<bool> {
        match self.value(t, section, key, false)? {
            toml::Value::Boolean(b) => Some(*b),
            other => {
                self.bad(
                    &join(section, key),
                    format!("must be true or false, got {}", other.type_str()),
                );
                None
            }
        }
    }

    fn number(&mut self, t: &toml::Table, section: &str, key: &str, required: bool) -> Option<f64> {
        let k = join(section, key);
        let v = match self.value(t, section, key, required)? {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            other => {
                self.bad(&k, format!("must be a number, got {}", other.type_str()));
                return None;
            }
        };
        if !v.is_finite() {
            self.bad(&k, format!("must be finite, got {v}"));
            return None;
        }
        if v.abs() > 1e12 || (v != 0.0 && v.abs() < 1e-12) {
            self.bad(
                &k,
                format!("absurd magnitude {v:e}: check the unit in the key name"),
            );
            return None;
        }
        Some(v)
    }

    fn positive(
        &mut self,
        t: &toml::Table,
        section: &str,
        key: &str,
        max: f64,
        required: bool,
    ) -> Option<f64> {
        let v = self.number(t, section, key, required)?;
        if v <= 0.0 {
            self.bad(
                &join(section, key),
                format!("must be positive, got {}", nice(v)),
            );
            return None;
        }
        if v > max {
            self.bad(
                &join(section, key),
                format!(
                    "{} is physically implausible here (limit {}): check the unit in the key name",
                    nice(v),
                    nice(max)
                ),
            );
            return None;
        }
        Some(v)
    }

    fn count(
        &mut self,
        t: &toml::Table,
        section: &str,
        key: &str,
        min: usize,
        max: usize,
        required: bool,
    ) -> Option<usize> {
        let k = join(section, key);
        match self.value(t, section, key, required)? {
            toml::Value::Integer(i)
                if i128::from(*i) >= min as i128 && i128::from(*i) <= max as i128 =>
            {
                usize::try_from(*i).ok()
            }
            toml::Value::Integer(i) => {
                self.bad(&k, format!("must be an integer in {min}..={max}, got {i}"));
                None
            }
            other => {
                self.bad(&k, format!("must be an integer, got {}", other.type_str()));
                None
            }
        }
    }

    fn array<'t>(
        &mut self,
        t: &'t toml::Table,
        section: &str,
        key: &str,
        required: bool,
    ) -> Option<&'t Vec<toml::Value>> {
        match self.value(t, section, key, required)? {
            toml::Value::Array(a) => Some(a),
            other => {
                self.bad(
                    &join(section, key),
                    format!("must be an array, got {}", other.type_str()),
                );
                None
            }
        }
    }

    fn strings(
        &mut self,
        t: &toml::Table,
        section: &str,
        key: &str,
        required: bool,
    ) -> Option<Vec<String>> {
        let a = self.array(t, section, key, required)?;
        let mut out = Vec::new();
        for v in a {
            match v.as_str() {
                Some(s) => out.push(s.to_string()),
                None => {
                    self.bad(
                        &join(section, key),
                        format!("must hold strings, found {}", v.type_str()),
                    );
                    return None;
                }
            }
        }
        Some(out)
    }

    fn usizes(
        &mut self,
        t: &toml::Table,
        section: &str,
        key: &str,
        required: bool,
    ) -> Option<Vec<usize>> {
        let a = self.array(t, section, key, required)?;
        let mut out = Vec::new();
        for v in a {
            match v.as_integer() {
                Some(i) if (0..=10_000).contains(&i) => out.push(i as usize),
                _ => {
                    self.bad(
                        &join(section, key),
                        format!("must hold integers in 0..=10000, found {}", short_value(v)),
                    );
                    return None;
                }
            }
        }
        Some(out)
    }

    fn numbers(&mut self, t: &toml::Table, section: &str, key: &str) -> Option<Vec<f64>> {
        let a = self.array(t, section, key, true)?;
        let mut out = Vec::new();
        for v in a {
            match v {
                toml::Value::Float(f) if f.is_finite() && f.abs() <= 1e12 => out.push(*f),
                toml::Value::Integer(i) if i.unsigned_abs() <= 1_000_000_000_000 => {
                    out.push(*i as f64)
                }
                _ => {
                    self.bad(
                        &join(section, key),
                        format!(
                            "must hold finite numbers of sane magnitude, found {}",
                            short_value(v)
                        ),
                    );
                    return None;
                }
            }
        }
        Some(out)
    }

    /// A raw section (owned by another crate's schema): no NaN, no infinity, nothing absurd.
    fn raw_numbers(&mut self, section: &str, table: &toml::Table) {
        fn walk(r: &mut Reader<'_>, key: &str, v: &toml::Value, depth: usize) {
            match v {
                toml::Value::Float(f) if !f.is_finite() => {
                    r.bad(key, format!("must be finite, got {f}"))
                }
                toml::Value::Float(f) if f.abs() > RAW_ABSURD => r.bad(
                    key,
                    format!("absurd magnitude {f:e}: check the unit in the key name"),
                ),
                toml::Value::Table(t) if depth < 1000 => {
                    for (k, v) in t {
                        walk(r, &join(key, k), v, depth + 1);
                    }
                }
                toml::Value::Array(a) if depth < 1000 => {
                    for v in a {
                        walk(r, key, v, depth + 1);
                    }
                }
                _ => {}
            }
        }
        for (k, v) in table {
            walk(self, &join(section, k), v, 0);
        }
    }

    /// The selection rule as the search machinery reads it, against the declared objectives.
    fn check_rule(&mut self, rule: &toml::Table, objectives: &[String], objectives_ok: bool) {
        match toml::Value::Table(rule.clone()).try_into::<crate::rule::SelectionRule>() {
            Ok(parsed) => {
                if !objectives_ok {
                    return; // reported under [objectives]; the rule cannot be checked against them
                }
                if let Err(e) = parsed.validate(objectives) {
                    match e {
                        crate::rule::RuleError::Invalid(list) => {
                            for p in list {
                                let key = self.rule_key(rule, &p);
                                self.bad(&key, p);
                            }
                        }
                        other => self.bad("rule", other.to_string()),
                    }
                }
            }
            Err(e) => {
                let msg = e.message().trim().to_string();
                let key = self.rule_key(rule, &msg);
                self.bad(&key, format!("invalid selection rule: {msg}"));
            }
        }
    }

    /// The rule key a message is about (`rule.order`), else `rule`.
    fn rule_key(&self, rule: &toml::Table, message: &str) -> String {
        if let Some(rest) = message.strip_prefix("unknown field `")
            && let Some((field, _)) = rest.split_once('`')
            && rule.contains_key(field)
        {
            return join("rule", field);
        }
        rule.keys()
            .find(|k| {
                message.contains(&format!("'{k}'"))
                    || message.contains(&format!("`{k}`"))
                    || message.contains(&format!("{k}:"))
            })
            .map(|k| join("rule", k))
            .unwrap_or_else(|| "rule".to_string())
    }
}

/// A value for a message, cut short.
fn short_value(v: &toml::Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 {
        let cut: String = s.chars().take(40).collect();
        format!("{cut}…")
    } else {
        s
    }
}

/// Unit suffixes recognised in key names (`_rad_s2` before `_s`: the longest match wins).
const UNIT_SUFFIXES: [&str; 34] = [
    "_mm", "_m", "_um", "_cm", "_in", "_deg", "_rad", "_rad_s", "_rad_s2", "_deg_s", "_deg_s2",
    "_rpm", "_n", "_kn", "_n_m", "_nm", "_knm", "_pa", "_kpa", "_mpa", "_gpa", "_psi", "_s", "_ms",
    "_us", "_min", "_h", "_kg", "_g", "_kg_m2", "_n_m_s", "_j", "_w", "_hz",
];

/// A key without its unit suffix (`strut_length_mm` → `strut_length`).
fn unit_stem(key: &str) -> &str {
    UNIT_SUFFIXES
        .iter()
        .filter_map(|u| key.strip_suffix(u))
        .min_by_key(|s| s.len())
        .filter(|s| !s.is_empty())
        .unwrap_or(key)
}

/// A hint when a key looks like a known one with another (or no) unit suffix.
fn unit_suffix_hint(key: &str, known: &[&str]) -> String {
    let ks = unit_stem(key);
    match known.iter().find(|k| unit_stem(k) == ks && **k != key) {
        Some(k) => format!(" (the schema has `{k}`: every physical key names its unit)"),
        None => String::new(),
    }
}

/// Free-function form used by the clutch problem: checks a parameter table against the keys of
/// a default-constructed parameter struct and deserialises it, reporting problems with lines.
pub fn parameter_table<T>(study: &Study, section: &str, problems: &mut Vec<Problem>) -> Option<T>
where
    T: serde::de::DeserializeOwned + serde::Serialize + Default,
{
    let Some(table) = study.parameter_sections.get(section) else {
        return Some(T::default());
    };
    let known: Vec<String> = match toml::Value::try_from(T::default()) {
        Ok(toml::Value::Table(t)) => t.keys().cloned().collect(),
        _ => Vec::new(),
    };
    let known_refs: Vec<&str> = known.iter().map(String::as_str).collect();
    let mut ok = true;
    for k in table.keys() {
        if !known.contains(k) {
            ok = false;
            let hint = unit_suffix_hint(k, &known_refs);
            let hint = if hint.is_empty() {
                did_you_mean(k, &known_refs)
            } else {
                hint
            };
            problems.push(study.problem_at(
                &format!("{section}.{k}"),
                format!("unknown key in [{section}]{hint}"),
            ));
        }
    }
    for (k, v) in table {
        if let toml::Value::Float(f) = v
            && !f.is_finite()
        {
            ok = false;
            problems.push(study.problem_at(
                &format!("{section}.{k}"),
                format!("must be finite, got {f}"),
            ));
        }
    }
    if !ok {
        return None;
    }
    // Start from the defaults so a section may override only some keys.
    let mut merged = match toml::Value::try_from(T::default()) {
        Ok(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    for (k, v) in table {
        merged.insert(k.clone(), v.clone());
    }
    match toml::Value::Table(merged).try_into::<T>() {
        Ok(v) => Some(v),
        Err(e) => {
            let msg = e.message().trim().to_string();
            let key = known
                .iter()
                .find(|k| msg.contains(&format!("`{k}`")) || msg.contains(k.as_str()))
                .map(|k| format!("{section}.{k}"))
                .unwrap_or_else(|| section.to_string());
            problems.push(study.problem_at(&key, msg));
            None
        }
    }
}

/// The file-unit value `v` with `forward(v) == x` (exactly) and the shortest decimal form,
/// searched within a few ulps of `guess`; `guess` itself when no such value is near.
///
/// This inverts the SI conversion of [`load`] bit for bit whenever `x` came from a file, so
/// that `load_str(&to_toml(s))` gives back exactly `s`.
fn unscale(x: f64, guess: f64, forward: impl Fn(f64) -> f64) -> f64 {
    if !guess.is_finite() {
        return guess;
    }
    let mut candidates = vec![guess];
    let (mut up, mut down) = (guess, guess);
    for _ in 0..8 {
        up = up.next_up();
        down = down.next_down();
        candidates.push(up);
        candidates.push(down);
    }
    candidates
        .into_iter()
        .filter(|&c| forward(c) == x)
        .min_by_key(|c| format!("{c}").len())
        .unwrap_or(guess)
}

fn to_mm(x: f64) -> toml::Value {
    toml::Value::Float(unscale(x, x * 1e3, |v| v * 1e-3))
}

fn to_deg(x: f64) -> toml::Value {
    toml::Value::Float(unscale(x, x.to_degrees(), f64::to_radians))
}

fn to_mpa(x: f64) -> toml::Value {
    toml::Value::Float(unscale(x, x / 1e6, |v| v * 1e6))
}

fn int(n: usize) -> toml::Value {
    toml::Value::Integer(i64::try_from(n).unwrap_or(i64::MAX))
}

fn strs(items: &[String]) -> toml::Value {
    toml::Value::Array(items.iter().cloned().map(toml::Value::String).collect())
}

fn ints(items: &[usize]) -> toml::Value {
    toml::Value::Array(items.iter().map(|&n| int(n)).collect())
}

/// The study as one self-contained TOML document (SI values written back in the file units of
/// the schema; included files merged in, so no `include`).
///
/// Round trip: for a study `s` that [`load`] accepted, `load_str(&to_toml(&s), path)` gives
/// a study equal to `s` in every field but `file`, `includes`, `key_lines` and `document`
/// (keys the study does not keep, such as `middle_segment_mm`, are not written).
pub fn to_toml_table(study: &Study) -> toml::Table {
    use toml::Value as V;
    let mut root = toml::Table::new();

    let mut s = toml::Table::new();
    s.insert("name".into(), V::String(study.name.clone()));
    s.insert("description".into(), V::String(study.description.clone()));
    s.insert(
        "unit_reading".into(),
        V::String(study.unit_reading.tag().into()),
    );
    root.insert("study".into(), V::Table(s));

    let c = &study.clutch;
    let mut t = toml::Table::new();
    t.insert("sprag_count".into(), int(c.sprag_count));
    t.insert("sectors".into(), int(c.sectors));
    t.insert("sprag_width_mm".into(), to_mm(c.sprag_width_m));
    t.insert(
        "limit_inner_wedge_angle_deg".into(),
        to_deg(c.limit_inner_wedge_angle_rad),
    );
    t.insert(
        "limit_outer_wedge_angle_deg".into(),
        to_deg(c.limit_outer_wedge_angle_rad),
    );
    t.insert("strut_length_mm".into(), to_mm(c.strut_length_m));
    t.insert(
        "centre_offset_lateral_mm".into(),
        to_mm(c.centre_offset_lateral_m),
    );
    t.insert(
        "centre_offset_axial_mm".into(),
        to_mm(c.centre_offset_axial_m),
    );
    t.insert(
        "design_tangential_force_n".into(),
        V::Float(c.design_tangential_force_n),
    );
    root.insert("clutch".into(), V::Table(t));

    if !study.types.is_empty() {
        let types = study
            .types
            .iter()
            .map(|ty| {
                let mut t = toml::Table::new();
                t.insert("name".into(), V::String(ty.name.clone()));
                t.insert("difference_mm".into(), to_mm(ty.difference_m));
                if let Some(e) = ty.printed_centre_distance_m {
                    t.insert("centre_distance_mm".into(), to_mm(e));
                }
                if let Some(a) = ty.printed_centre_corner_rad {
                    t.insert("centre_corner_deg".into(), to_deg(a));
                }
                V::Table(t)
            })
            .collect();
        root.insert("sprag_type".into(), V::Array(types));
    }

    let sp = &study.space;
    let mut t = toml::Table::new();
    t.insert("long_types".into(), strs(&sp.long_types));
    if let Some(g) = sp.difference_grid {
        let mut gt = toml::Table::new();
        gt.insert("start".into(), to_mm(g.start_m));
        gt.insert("stop".into(), to_mm(g.stop_m));
        gt.insert("step".into(), to_mm(g.step_m));
        t.insert("difference_grid_mm".into(), V::Table(gt));
    }
    t.insert("long_per_sector".into(), ints(&sp.long_per_sector));
    t.insert("allowed_slots".into(), ints(&sp.allowed_slots));
    t.insert("sector_symmetry".into(), V::Boolean(sp.sector_symmetry));
    t.insert("all_layouts".into(), V::Boolean(sp.all_layouts));
    t.insert("two_long_types".into(), V::Boolean(sp.two_long_types));
    t.insert("per_slot_types".into(), V::Boolean(sp.per_slot_types));
    if !sp.mixed.is_empty() {
        let mixed = sp
            .mixed
            .iter()
            .map(|m| {
                let mut mt = toml::Table::new();
                mt.insert("name".into(), V::String(m.name.clone()));
                for (ty, slots) in &m.slots {
                    mt.insert(ty.clone(), ints(slots));
                }
                V::Table(mt)
            })
            .collect();
        t.insert("mixed".into(), V::Array(mixed));
    }
    root.insert("space".into(), V::Table(t));

    let k = &study.constraints;
    let mut t = toml::Table::new();
    t.insert("enabled".into(), strs(&k.enabled));
    t.insert(
        "friction_coefficient".into(),
        V::Float(k.friction_coefficient),
    );
    t.insert("grip_safety_factor".into(), V::Float(k.grip_safety_factor));
    t.insert("hertz_limit_mpa".into(), to_mpa(k.hertz_limit_pa));
    t.insert(
        "ring_stress_limit_mpa".into(),
        to_mpa(k.ring_stress_limit_pa),
    );
    t.insert("pce_min_margin".into(), V::Float(k.pce_min_margin));
    if let Some(v) = k.required_engagement_torque_n_m {
        t.insert("required_engagement_torque_n_m".into(), V::Float(v));
    }
    t.insert(
        "rated_overrun_speed_rad_s".into(),
        V::Float(k.rated_overrun_speed_rad_s),
    );
    if k.wear_scope == WearScope::Short {
        t.insert("wear_applies_to".into(), V::String("short".into()));
    }
    root.insert("constraints".into(), V::Table(t));

    let mut t = toml::Table::new();
    t.insert("minimise".into(), strs(&study.objectives));
    root.insert("objectives".into(), V::Table(t));

    let se = &study.search;
    let mut t = toml::Table::new();
    t.insert("strategy".into(), V::String(se.strategy.clone()));
    t.insert("budget".into(), int(se.budget));
    t.insert("initial".into(), int(se.initial));
    t.insert("batch".into(), int(se.batch));
    t.insert(
        "seed".into(),
        V::Integer(i64::try_from(se.seed).unwrap_or(i64::MAX)),
    );
    t.insert("acquisition".into(), V::String(se.acquisition.clone()));
    t.insert("proposal".into(), V::String(se.proposal.clone()));
    if let Some(h) = &se.hypervolume_reference {
        t.insert(
            "hypervolume_reference".into(),
            V::Array(h.iter().map(|&x| V::Float(x)).collect()),
        );
    }
    t.insert("robustness_samples".into(), int(se.robustness_samples));
    t.insert("robustness_spread".into(), V::Float(se.robustness_spread));
    root.insert("search".into(), V::Table(t));

    root.insert("rule".into(), V::Table(study.rule.clone()));
    let u = &study.uncertainty;
    if *u != UncertaintySpec::default() {
        let mut t = toml::Table::new();
        let d = UncertaintySpec::default();
        if u.bisection_steps != d.bisection_steps {
            t.insert("bisection_steps".into(), int(u.bisection_steps));
        }
        if u.scatter_builds != d.scatter_builds {
            t.insert("scatter_builds".into(), int(u.scatter_builds));
        }
        if u.scatter_tolerance_m != d.scatter_tolerance_m {
            t.insert("scatter_tolerance_mm".into(), to_mm(u.scatter_tolerance_m));
        }
        if !u.calibrated.is_empty() {
            t.insert("calibrated".into(), strs(&u.calibrated));
        }
        if !u.assumptions.is_empty() {
            let items = u
                .assumptions
                .iter()
                .map(|a| {
                    let mut at = toml::Table::new();
                    at.insert("key".into(), V::String(a.key.clone()));
                    at.insert("low".into(), V::Float(a.low));
                    at.insert("high".into(), V::Float(a.high));
                    if !a.source.is_empty() {
                        at.insert("source".into(), V::String(a.source.clone()));
                    }
                    V::Table(at)
                })
                .collect();
            t.insert("assumption".into(), V::Array(items));
        }
        root.insert("uncertainty".into(), V::Table(t));
    }
    for (name, section) in &study.parameter_sections {
        root.insert(name.clone(), V::Table(section.clone()));
    }
    root
}

/// [`to_toml_table`] as TOML text, with a header naming where the study came from.
pub fn to_toml(study: &Study) -> String {
    let table = to_toml_table(study);
    let header = format!(
        "# Study `{}` written by optimizer::study::to_toml from {} (includes merged).\n",
        study.name.replace(['\n', '\r'], " "),
        study.file.display().to_string().replace(['\n', '\r'], " ")
    );
    match toml::to_string(&table) {
        Ok(text) => header + &text,
        // Unreachable for a table of plain values; say so in the text rather than panic.
        Err(e) => format!("{header}# cannot serialise the study: {e}\n"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn bundled_path() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies/slow_connect.toml")
    }

    fn bundled() -> Study {
        load(&bundled_path()).unwrap_or_else(|e| panic!("bundled study: {e}"))
    }

    /// Every field that `to_toml` writes.
    fn assert_same_content(a: &Study, b: &Study) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.description, b.description);
        assert_eq!(a.unit_reading, b.unit_reading);
        assert_eq!(a.clutch, b.clutch);
        assert_eq!(a.types, b.types);
        assert_eq!(a.space, b.space);
        assert_eq!(a.constraints, b.constraints);
        assert_eq!(a.objectives, b.objectives);
        assert_eq!(a.search, b.search);
        assert_eq!(a.rule, b.rule);
        assert_eq!(a.uncertainty, b.uncertainty);
        assert_eq!(a.parameter_sections, b.parameter_sections);
    }

    #[test]
    fn study_uncertainty_section_is_read_and_checked() {
        let s = bundled();
        assert!(!s.uncertainty.assumptions.is_empty());
        let a = &s.uncertainty.assumptions[0];
        assert!(a.low < a.high, "{a:?}");
        let text = to_toml(&s).replace(
            "[uncertainty]",
            "[uncertainty]\nbogus = 1\nscatter_tolerance_mm = 2.0",
        );
        let text = text.replacen("key = \"constraints.", "key = \"nowhere.", 1);
        let e = load_str(&text, &s.file).expect_err("bad uncertainty keys");
        let keys: Vec<&str> = e.problems.iter().map(|p| p.key.as_str()).collect();
        assert!(keys.contains(&"uncertainty.bogus"), "{keys:?}");
        assert!(
            keys.contains(&"uncertainty.scatter_tolerance_mm"),
            "{keys:?}"
        );
        assert!(keys.contains(&"uncertainty.assumption[0].key"), "{keys:?}");
    }

    #[test]
    fn study_bundled_loads_with_its_include() {
        let s = bundled();
        assert_eq!(s.name, "slow_connect");
        assert_eq!(s.types.len(), 5);
        assert_eq!(s.includes.len(), 1);
        assert_eq!(s.clutch.slots_per_sector(), 5);
        assert!((s.clutch.centre_offset_axial_m - 0.0416e-3).abs() < 1e-15);
        assert_eq!(s.space.mixed.len(), 4);
        let g = s.space.difference_grid.unwrap();
        assert_eq!(g.points().len(), 5);
        for t in &s.types {
            assert!(g.contains(t.difference_m), "{}", t.name);
        }
    }

    #[test]
    fn study_bundled_round_trips_through_to_toml_exactly() {
        let s = bundled();
        let text = to_toml(&s);
        let back = load_str(&text, &s.file).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_same_content(&s, &back);
        assert!(back.includes.is_empty(), "to_toml merges includes");
        // Values written in file units are the file's own (4.54, not 4.540000000000001).
        let original = std::fs::read_to_string(bundled_path()).unwrap();
        let value_of = |text: &str, key: &str| -> f64 {
            let line = text
                .lines()
                .find(|l| l.starts_with(&format!("{key} =")))
                .unwrap_or_else(|| panic!("no {key} in\n{text}"));
            let v = line.split('=').nth(1).unwrap().split('#').next().unwrap();
            v.trim().parse().unwrap()
        };
        for key in [
            "sprag_width_mm",
            "limit_inner_wedge_angle_deg",
            "centre_offset_axial_mm",
            "hertz_limit_mpa",
            "ring_stress_limit_mpa",
        ] {
            assert_eq!(value_of(&text, key), value_of(&original, key), "{key}");
        }
        assert_eq!(to_toml(&back), text, "to_toml is a fixed point");
    }

    #[test]
    fn study_grid_points_never_explode() {
        let g = |a: f64, b: f64, s: f64| DifferenceGrid {
            start_m: a,
            stop_m: b,
            step_m: s,
        };
        assert_eq!(g(1e-5, 2.5e-5, 5e-6).points().len(), 4);
        assert_eq!(g(0.0, 0.0, 1e-6).points(), vec![0.0]);
        for bad in [
            g(0.0, 1.0, 0.0),
            g(0.0, 1.0, -1.0),
            g(1.0, 0.0, 0.1),
            g(f64::NAN, 1.0, 0.1),
            g(0.0, f64::INFINITY, 0.1),
            g(0.0, 1.0, f64::NAN),
        ] {
            assert!(bad.points().is_empty(), "{bad:?}");
            assert!(!bad.contains(0.5), "{bad:?}");
        }
        for huge in [
            g(0.0, 1e300, 1e-300),
            g(-1e308, 1e308, 1e-308),
            g(0.0, 1.0, 1e-12),
        ] {
            assert_eq!(huge.points().len(), DifferenceGrid::MAX_POINTS, "{huge:?}");
        }
        let spec = ClutchSpec {
            sprag_count: 15,
            sectors: 0,
            sprag_width_m: 1.0,
            limit_inner_wedge_angle_rad: 0.1,
            limit_outer_wedge_angle_rad: 0.05,
            strut_length_m: 1.0,
            centre_offset_lateral_m: 1.0,
            centre_offset_axial_m: 1.0,
            design_tangential_force_n: 1.0,
        };
        assert_eq!(spec.slots_per_sector(), 0);
    }

    #[test]
    fn study_unit_stems_and_hints() {
        assert_eq!(unit_stem("strut_length_mm"), "strut_length");
        assert_eq!(unit_stem("strut_length_m"), "strut_length");
        assert_eq!(
            unit_stem("rated_overrun_speed_rad_s"),
            "rated_overrun_speed"
        );
        assert_eq!(unit_stem("rated_overrun_speed_rpm"), "rated_overrun_speed");
        assert_eq!(
            unit_stem("required_engagement_torque_n_m"),
            "required_engagement_torque"
        );
        assert_eq!(unit_stem("hertz_limit_mpa"), "hertz_limit");
        assert_eq!(unit_stem("sprag_count"), "sprag_count");
        assert_eq!(unit_stem("_mm"), "_mm");
        let hint = unit_suffix_hint("strut_length_m", schema::CLUTCH);
        assert!(
            hint.contains("`strut_length_mm`") && hint.contains("names its unit"),
            "{hint}"
        );
        assert_eq!(unit_suffix_hint("sprag_count", schema::CLUTCH), "");
        assert!(did_you_mean("sprag_widht_mm", schema::CLUTCH).contains("sprag_width_mm"));
        assert_eq!(did_you_mean("zzz", schema::CLUTCH), "");
    }

    #[test]
    fn study_numbers_in_messages_are_short() {
        assert_eq!(nice(0.015000000000000001), "0.015");
        assert_eq!(nice(-4.54), "-4.54");
        assert_eq!(nice(1e-300), "1e-300");
        assert_eq!(nice(0.0), "0");
        assert_eq!(nice(f64::NAN), "NaN");
    }

    fn expect_problems(text: &[u8], dir: &Path) -> Vec<Problem> {
        let path = dir.join("hostile.toml");
        match load_bytes(text, &path) {
            Ok(_) => Vec::new(),
            Err(e) => {
                assert!(!e.problems.is_empty());
                for p in &e.problems {
                    assert!(!p.message.is_empty(), "{p:?}");
                }
                e.problems
            }
        }
    }

    #[test]
    fn study_hostile_inputs_are_rejected_without_panicking() {
        let dir = bundled_path().parent().unwrap().to_path_buf();
        let hostile: &[&[u8]] = &[
            b"",
            b"\0",
            b"\xEF\xBB\xBF",
            b"\xFF\xFE[\0",
            b"[",
            b"[[",
            b"a=",
            b"a = [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",
            b"a = 1\na = 2\n",
            b"[study]\ninclude = \"/dev/zero\"\n",
            b"[study]\ninclude = \"/dev/stdin\"\n",
            b"[study]\ninclude = \"\"\n",
            b"[study]\ninclude = [\"hostile.toml\"]\n",
            b"[study]\ninclude = [1, {a = 2}, []]\n",
            b"[study]\ninclude = \"calibration/../../../../../../../../etc/passwd\"\n",
            b"[study]\ninclude = \".\"\n",
            b"study = 1\nclutch = []\nsprag_type = 5\nspace = \"x\"\nrule = []\nengine = 3\n",
            b"sprag_type = [1, 2, [3]]\n[space]\nmixed = 3\n",
            b"[clutch]\nsprag_count = 9223372036854775807\nsectors = -9223372036854775808\n",
            b"[clutch]\nsprag_count = 0\nsectors = 0\n",
            b"[clutch]\nsprag_count = 7\nsectors = 200\n[space]\nallowed_slots = [10000, 0, 9999]\nlong_per_sector = [10000]\n",
            b"[space]\ndifference_grid_mm = { start = 0, stop = 1e308, step = 1e-308 }\n",
            b"[space]\ndifference_grid_mm = { start = -1e308, stop = 1e308, step = 5e-324 }\n",
            b"[space]\ndifference_grid_mm = { start = nan, stop = inf, step = -inf }\n",
            b"[space]\ndifference_grid_mm = 3\nlong_types = [1]\n",
            b"[[space.mixed]]\nname = 1\nA = [1e300]\nB = \"x\"\n[[space.mixed]]\n",
            b"[[sprag_type]]\nname = \"\"\ndifference_mm = 1e-320\n[[sprag_type]]\nname = \"6A@1\"\ndifference_mm = 0.5\n",
            b"[rule]\nkind = 5\n",
            b"[rule]\nkind = \"weighted_sum\"\nweights = { x = nan }\n",
            b"[search]\nhypervolume_reference = [nan, 1e300, \"a\"]\nseed = -1\nbudget = 1e3\n",
            b"[search]\nstrategy = \"surrogate\"\nbudget = 1\ninitial = 10000000\nrobustness_spread = nan\n",
            b"[engine]\na = nan\nb = { c = [inf, -inf] }\nd = 1e300\n",
            b"[objectives]\nminimise = []\n[rule]\nkind = \"knee\"\n",
            b"[\"study\"]\n\"name\" = \"a\\u0000b\"\n",
            b"[study]\nname = \"../../etc\"\nunit_reading = \"kelvin\"\n",
            b"x = 1\r\ny = \r\n",
            b"\x80\x81\x82",
            "[study]\nname = \"caf\u{e9}\"\n# \u{1F600}\n".as_bytes(),
        ];
        for text in hostile {
            let problems = expect_problems(text, &dir);
            assert!(
                !problems.is_empty(),
                "accepted: {:?}",
                String::from_utf8_lossy(text)
            );
        }
    }

    #[test]
    fn study_mutants_of_the_bundled_study_never_panic() {
        // Every line deleted, every line doubled, and the file cut at many points: each
        // variant either loads or lists at least one problem with a message.
        let path = bundled_path();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let dir = path.parent().unwrap().to_path_buf();
        let mut variants: Vec<String> = Vec::new();
        for i in 0..lines.len() {
            let mut del = lines.clone();
            del.remove(i);
            variants.push(del.join("\n") + "\n");
            let mut dup = lines.clone();
            dup.insert(i, lines[i]);
            variants.push(dup.join("\n") + "\n");
        }
        let mut at = 0;
        while at < text.len() {
            if text.is_char_boundary(at) {
                variants.push(text[..at].to_string());
            }
            at += 37;
        }
        for v in &variants {
            match load_str(v, &dir.join("variant.toml")) {
                Ok(s) => assert_eq!(s.name, "slow_connect"),
                Err(e) => {
                    assert!(!e.problems.is_empty());
                    assert!(e.to_string().contains("problem"));
                }
            }
        }
    }

    // ---- Round trip of random valid studies ----------------------------------------------

    /// Draws from proptest-generated pools, so that every choice below stays valid.
    struct Pick<'a> {
        u: &'a [u32],
        f: &'a [f64],
        i: usize,
        j: usize,
    }

    impl Pick<'_> {
        fn int(&mut self, lo: usize, hi: usize) -> usize {
            let v = self.u[self.i % self.u.len()] as usize;
            self.i += 1;
            lo + v % (hi - lo + 1)
        }
        fn frac(&mut self) -> f64 {
            let v = self.f[self.j % self.f.len()];
            self.j += 1;
            v
        }
        fn bool(&mut self) -> bool {
            self.int(0, 1) == 1
        }
        /// A value in [lo, hi): a round one (3 decimals) or an arbitrary one.
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            let x = lo + (hi - lo) * self.frac();
            if self.bool() {
                let r = (x * 1000.0).round() / 1000.0;
                if r >= lo && r < hi { r } else { x }
            } else {
                x
            }
        }
        /// A random-order subset of at least `min` items.
        fn subset<T: Clone>(&mut self, items: &[T], min: usize) -> Vec<T> {
            let mut pool: Vec<T> = items.to_vec();
            let n = self.int(min.min(pool.len()), pool.len());
            let mut out = Vec::new();
            for _ in 0..n {
                let k = self.int(0, pool.len() - 1);
                out.push(pool.remove(k));
            }
            out
        }
    }

    const TYPE_POOL: [&str; 8] = ["A", "B", "C", "D", "E", "Fx", "G_2", "H-1.5"];
    const MIX_POOL: [&str; 4] = ["M1", "Mix", "N.b", "Z"];

    fn random_study(u: &[u32], f: &[f64], description: &str) -> Study {
        let mut p = Pick { u, f, i: 0, j: 0 };
        let mm = |v: f64| v * 1e-3;

        let sectors = p.int(1, 4);
        let per = p.int(1, 8);
        let has_grid = p.bool();
        // Grid in whole micrometres (types must lie on it), e_y0 above its stop.
        let (grid_um, e_y0_mm) = if has_grid {
            let step = p.int(1, 5);
            let start = p.int(0, 3) * step;
            let points = p.int(if start == 0 { 2 } else { 1 }, 10);
            let stop = start + (points - 1) * step;
            let e_y0 = (stop + 1 + p.int(0, 900)) as f64 / 1000.0;
            (Some((start, stop, step)), e_y0)
        } else {
            (None, p.range(0.05, 1.0))
        };
        let v_deg = p.range(1.0, 89.0);
        let w_deg = v_deg * (0.05 + 0.9 * p.frac());
        let clutch = ClutchSpec {
            sprag_count: sectors * per,
            sectors,
            sprag_width_m: mm(p.range(0.1, 100.0)),
            limit_inner_wedge_angle_rad: v_deg.to_radians(),
            limit_outer_wedge_angle_rad: w_deg.to_radians(),
            strut_length_m: mm(p.range(0.1, 1000.0)),
            centre_offset_lateral_m: mm(p.range(0.01, 10.0)),
            centre_offset_axial_m: mm(e_y0_mm),
            design_tangential_force_n: p.range(0.1, 1e6),
        };

        let n_types = if has_grid { p.int(0, 5) } else { p.int(1, 5) };
        let names = p.subset(&TYPE_POOL, n_types);
        let names: Vec<String> = names.iter().take(n_types).map(|s| s.to_string()).collect();
        let types: Vec<SpragTypeSpec> = names
            .iter()
            .map(|name| {
                let d_mm = match grid_um {
                    Some((start, stop, step)) => {
                        let first = if start == 0 { 1 } else { 0 };
                        let n = (stop - start) / step;
                        let k = p.int(first.min(n), n);
                        let um = start + k * step;
                        if um == 0 {
                            step as f64 / 1000.0
                        } else {
                            um as f64 / 1000.0
                        }
                    }
                    None => e_y0_mm * (0.01 + 0.98 * p.frac()),
                };
                SpragTypeSpec {
                    name: name.clone(),
                    difference_m: mm(d_mm),
                    printed_centre_distance_m: p.bool().then(|| mm(p.range(0.01, 10.0))),
                    printed_centre_corner_rad: p.bool().then(|| p.range(-80.0, 80.0).to_radians()),
                }
            })
            .collect();

        let slots: Vec<usize> = (0..per).collect();
        let allowed_slots = p.subset(&slots, 1);
        let counts: Vec<usize> = (1..=allowed_slots.len()).collect();
        let long_per_sector = p.subset(&counts, 1);
        let long_types = p.subset(&names, if grid_um.is_some() { 0 } else { 1 });
        let mut mixed = Vec::new();
        if !names.is_empty() {
            let mix_names = p.subset(&MIX_POOL, 0);
            for m in mix_names.iter().take(2) {
                let k = p.int(1, names.len().min(2).min(per));
                let chosen = p.subset(&names, k);
                let chosen = &chosen[..k];
                let mut free = p.subset(&slots, k);
                let mut slot_lists = Vec::new();
                for (n, t) in chosen.iter().enumerate() {
                    let take = if n + 1 == chosen.len() {
                        free.len()
                    } else {
                        p.int(1, free.len() - (chosen.len() - n - 1))
                    };
                    let rest = free.split_off(take);
                    slot_lists.push((t.clone(), free));
                    free = rest;
                }
                slot_lists.sort();
                mixed.push(MixedSpec {
                    name: m.to_string(),
                    slots: slot_lists,
                });
            }
        }
        let space = SpaceSpec {
            long_types,
            difference_grid: grid_um.map(|(a, b, s)| DifferenceGrid {
                start_m: mm(a as f64 / 1000.0),
                stop_m: mm(b as f64 / 1000.0),
                step_m: mm(s as f64 / 1000.0),
            }),
            long_per_sector,
            allowed_slots,
            sector_symmetry: true,
            all_layouts: p.bool(),
            two_long_types: p.bool(),
            per_slot_types: false,
            mixed,
        };

        let constraints = ConstraintSpec {
            enabled: p
                .subset(&CONSTRAINT_NAMES, 0)
                .into_iter()
                .map(String::from)
                .collect(),
            friction_coefficient: p.range(0.01, 1.0),
            grip_safety_factor: p.range(0.5, 10.0),
            hertz_limit_pa: p.range(1.0, 1e5) * 1e6,
            ring_stress_limit_pa: p.range(1.0, 1e5) * 1e6,
            pce_min_margin: p.range(0.0, 0.99),
            required_engagement_torque_n_m: if p.bool() {
                Some(p.range(0.01, 1e6))
            } else {
                None
            },
            rated_overrun_speed_rad_s: p.range(1.0, 1e5),
            wear_scope: if p.bool() {
                WearScope::Short
            } else {
                WearScope::All
            },
        };
        let objectives: Vec<String> = p
            .subset(&OBJECTIVE_NAMES, 1)
            .into_iter()
            .map(String::from)
            .collect();
        let strategy = if p.bool() { "exhaustive" } else { "surrogate" };
        let budget = p.int(1, 1000);
        let search = SearchSpec {
            strategy: strategy.to_string(),
            budget,
            initial: p.int(1, budget),
            batch: p.int(1, 100),
            seed: ((p.int(0, u32::MAX as usize) as u64) << 31) ^ p.int(0, u32::MAX as usize) as u64,
            acquisition: if p.bool() { "parego" } else { "ehvi" }.to_string(),
            proposal: if p.bool() { "list" } else { "encoding" }.to_string(),
            hypervolume_reference: p
                .bool()
                .then(|| objectives.iter().map(|_| p.range(0.1, 1e6)).collect()),
            robustness_samples: p.int(0, 100),
            robustness_spread: p.range(0.0, 0.89),
        };

        let mut rule = toml::Table::new();
        let v = toml::Value::String;
        match p.int(0, 3) {
            0 => {
                rule.insert("kind".into(), v("min_objective".into()));
                let k = p.int(0, objectives.len() - 1);
                rule.insert("objective".into(), v(objectives[k].clone()));
            }
            1 => {
                rule.insert("kind".into(), v("lexicographic".into()));
                let order = p.subset(&objectives, 1);
                rule.insert(
                    "order".into(),
                    toml::Value::Array(order.into_iter().map(v).collect()),
                );
                rule.insert(
                    "tolerance_rel".into(),
                    toml::Value::Float(p.range(0.0, 0.1)),
                );
            }
            2 if objectives.len() >= 2 => {
                rule.insert("kind".into(), v("knee".into()));
            }
            _ => {
                rule.insert("kind".into(), v("weighted_sum".into()));
                let weights: toml::Table = objectives
                    .iter()
                    .map(|o| (o.clone(), toml::Value::Float(p.range(0.01, 1.0))))
                    .collect();
                rule.insert("weights".into(), toml::Value::Table(weights));
            }
        }
        let ties = p.subset(&["long_count", "layout_gap_spread"], 0);
        if !ties.is_empty() {
            let list = ties
                .into_iter()
                .map(|m| {
                    let mut t = toml::Table::new();
                    t.insert("metric".into(), v(m.into()));
                    let prefer = if p.bool() { "min" } else { "max" };
                    t.insert("prefer".into(), v(prefer.into()));
                    toml::Value::Table(t)
                })
                .collect();
            rule.insert("tie_break".into(), toml::Value::Array(list));
        }

        let mut parameter_sections = BTreeMap::new();
        for section in p.subset(&Study::PARAMETER_SECTIONS, 0) {
            let mut t = toml::Table::new();
            for k in 0..p.int(0, 4) {
                let value = match p.int(0, 4) {
                    0 => toml::Value::Float(p.range(-1e6, 1e6)),
                    1 => toml::Value::Integer(p.int(0, 1 << 30) as i64 - (1 << 29)),
                    2 => toml::Value::Boolean(p.bool()),
                    3 => toml::Value::String(description.chars().rev().collect()),
                    _ => toml::Value::Array(
                        (0..p.int(0, 3))
                            .map(|_| toml::Value::Float(p.range(-1.0, 1.0)))
                            .collect(),
                    ),
                };
                t.insert(format!("p{k}"), value);
            }
            parameter_sections.insert(section.to_string(), t);
        }

        let name: String = (0..p.int(1, 20))
            .map(|_| {
                let alphabet = b"abcXYZ019_-";
                alphabet[p.int(0, alphabet.len() - 1)] as char
            })
            .collect();
        Study {
            file: PathBuf::from("/nonexistent/generated/study.toml"),
            name,
            description: description.to_string(),
            unit_reading: if p.bool() {
                UnitReading::Rad
            } else {
                UnitReading::Deg
            },
            includes: Vec::new(),
            clutch,
            types,
            space,
            constraints,
            objectives,
            search,
            rule,
            uncertainty: UncertaintySpec::default(),
            parameter_sections,
            key_lines: BTreeMap::new(),
            document: toml::Table::new(),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1000))]

        /// Random valid studies: to TOML text and back, equal field by field (bit for bit).
        #[test]
        fn study_random_valid_studies_round_trip(
            u in proptest::collection::vec(any::<u32>(), 64),
            f in proptest::collection::vec(0.0f64..1.0, 64),
            description in "\\PC{0,40}",
        ) {
            let s = random_study(&u, &f, &description);
            let text = to_toml(&s);
            let back = match load_str(&text, &s.file) {
                Ok(b) => b,
                Err(e) => return Err(TestCaseError::fail(format!("{e}\n{text}"))),
            };
            prop_assert_eq!(&back.name, &s.name);
            prop_assert_eq!(&back.description, &s.description);
            prop_assert_eq!(back.unit_reading, s.unit_reading);
            prop_assert_eq!(&back.clutch, &s.clutch);
            prop_assert_eq!(&back.types, &s.types);
            prop_assert_eq!(&back.space, &s.space);
            prop_assert_eq!(&back.constraints, &s.constraints);
            prop_assert_eq!(&back.objectives, &s.objectives);
            prop_assert_eq!(&back.search, &s.search);
            prop_assert_eq!(&back.rule, &s.rule);
            prop_assert_eq!(&back.parameter_sections, &s.parameter_sections);
            prop_assert_eq!(&back.document, &to_toml_table(&s));
            prop_assert!(back.includes.is_empty());
            // Every key of the text has a line.
            for key in ["clutch.sprag_count", "search.seed", "rule.kind", "space.allowed_slots"] {
                prop_assert!(back.key_lines.get(key).is_some_and(|(_, l)| *l > 0), "{}", key);
            }
            prop_assert_eq!(to_toml(&back), text);
        }
    }
}

//! Study files: the TOML schema, parsed raw and then validated into a checked [`Study`].
//!
//! Validation runs in stages so that one pass lists *every* problem, each naming the file, the
//! key and its line:
//!
//! 1. the bytes: an empty file, a binary file (NUL bytes, UTF-16), text that is not UTF-8 or a
//!    file too large to be a study ([`MAX_FILE_BYTES`]) is rejected with that reason;
//! 2. TOML syntax: the first syntax error only, at its line and key (after an unclosed bracket
//!    the parser's later complaints are its own recovery, so they are not listed; the line the
//!    bracket opened on is named), a duplicate key by name, a number out of range at its key (a
//!    file that ends without a newline is flagged as possibly truncated);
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
//!
//! The flow, file by file: `document` reads the bytes, parses the TOML (with line
//! numbers) and merges the includes; `build` then reads each section with its own constructor
//! (`header`, `clutch`, `types`, `space`, `constraints`, `objectives`, `search`, `rule`,
//! `uncertainty`, `parameters`), each taking the typed key readers of `reader` and recording
//! every problem at its file, line and key, and checks what spans sections. `toml_out` writes
//! a study back ([`to_toml`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use model::params::WearScope;

use crate::rule::SelectionRule;
use crate::surrogate::Acquisition;

mod build;
mod clutch;
mod constraints;
mod document;
mod header;
mod objectives;
mod parameters;
mod reader;
mod rule;
mod schema;
mod search;
mod space;
mod syntax;
mod toml_out;
mod types;
mod uncertainty;

#[cfg(test)]
mod tests;

use document::Loader;
pub use document::{Problem, StudyError};
pub use parameters::parameter_table;
pub use reader::did_you_mean;
pub use toml_out::{to_toml, to_toml_table};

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

/// `search.strategy` (and the command line's `--strategy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StrategyKind {
    /// Screen and simulate every candidate.
    Exhaustive,
    /// Surrogate-guided search under a simulation budget.
    Surrogate,
}

impl StrategyKind {
    /// Every kind, in the order the messages name them.
    pub const ALL: [StrategyKind; 2] = [StrategyKind::Exhaustive, StrategyKind::Surrogate];

    /// The spelling in a study file and on the command line.
    pub fn tag(self) -> &'static str {
        match self {
            StrategyKind::Exhaustive => "exhaustive",
            StrategyKind::Surrogate => "surrogate",
        }
    }
}

impl std::str::FromStr for StrategyKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|k| k.tag() == s)
            .ok_or_else(|| format!("must be \"exhaustive\" or \"surrogate\", got \"{s}\""))
    }
}

/// `search.proposal`: how the surrogate proposes designs (the search crate's setting
/// [`SurrogateSettings::proposal`](crate::search::SurrogateSettings::proposal)).
pub use crate::search::Proposal;

/// The spelling of an acquisition function in a study file (`search.acquisition`).
pub fn acquisition_tag(acquisition: Acquisition) -> &'static str {
    match acquisition {
        Acquisition::Parego => "parego",
        Acquisition::Ehvi => "ehvi",
    }
}

/// Search strategy as declared.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SearchSpec {
    /// Exhaustive or surrogate.
    pub strategy: StrategyKind,
    /// Maximum simulations for the surrogate strategy.
    pub budget: usize,
    /// Initial space-filling sample size.
    pub initial: usize,
    /// Designs simulated per surrogate iteration.
    pub batch: usize,
    /// Seed for every random choice.
    pub seed: u64,
    /// ParEGO (the default) or EHVI.
    pub acquisition: Acquisition,
    /// How the surrogate proposes designs: [`Proposal::List`] (scores the enumerated
    /// candidates) or [`Proposal::Encoding`] (optimises its acquisition over the space's
    /// encoding, never listing it). Default encoding for a space that cannot be enumerated,
    /// else list.
    pub proposal: Proposal,
    /// Hypervolume reference point, in objective units, if declared.
    pub hypervolume_reference: Option<Vec<f64>>,
    /// Slots of each EHVI batch of the encoded search given to the two ends of the front
    /// (0-2; [`SurrogateSettings::end_slots`](crate::search::SurrogateSettings::end_slots)).
    /// Default 0.
    pub end_slots: usize,
    /// Robustness samples (0 disables).
    pub robustness_samples: usize,
    /// Relative spread of the calibrated unknowns' robustness perturbations where the
    /// calibration gives no uncertainty estimate (those with one range over ±2σ of the fit's
    /// covariance); 0 keeps every calibrated unknown at its fitted value.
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
    /// Calibrated unknowns (dotted keys, e.g. `engine.contact_viscous_time_s`), perturbed by the relative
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
    /// The design the source study recommends (`study.published_choice`, a design SPEC such
    /// as `6E`), if it names one. Only compared with: the report and `summary.json` show where
    /// it stands against the rule's pick; the search and the rule never read it.
    pub published_choice: Option<String>,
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
    /// The selection rule as declared (the raw table: written back by [`to_toml`] and into
    /// summary.json as it was given).
    pub rule: toml::Table,
    /// The selection rule, parsed once by the loader and checked against the objectives.
    pub selection_rule: SelectionRule,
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

/// A study of the repository's `studies/` folder, loaded (tests only; panics with the study's
/// problems).
#[cfg(test)]
pub(crate) fn bundled_study(file: &str) -> Study {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../studies")
        .join(file);
    load(&path).unwrap_or_else(|e| panic!("{e}"))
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

//! The keys of each schema section: the key walk's reference (an unknown key is reported with
//! the closest of these).

/// Keys of the top level.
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

/// Keys of `[study]`.
pub const STUDY: &[&str] = &[
    "name",
    "description",
    "unit_reading",
    "include",
    "published_choice",
];

/// Keys of `[clutch]`.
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

/// Keys of each `[[sprag_type]]`.
pub const SPRAG_TYPE: &[&str] = &[
    "name",
    "difference_mm",
    "middle_segment_mm",
    "centre_distance_mm",
    "centre_corner_deg",
];

/// Keys of `[space]`.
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

/// Keys of `space.difference_grid_mm`.
pub const GRID: &[&str] = &["start", "stop", "step"];

/// Keys of `[constraints]`.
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

/// Keys of `[objectives]`.
pub const OBJECTIVES: &[&str] = &["minimise"];

/// Keys of `[search]`.
pub const SEARCH: &[&str] = &[
    "strategy",
    "budget",
    "initial",
    "batch",
    "seed",
    "acquisition",
    "proposal",
    "hypervolume_reference",
    "end_slots",
    "robustness_samples",
    "robustness_spread",
];

/// Keys of `[uncertainty]`.
pub const UNCERTAINTY: &[&str] = &[
    "assumption",
    "calibrated",
    "bisection_steps",
    "scatter_builds",
    "scatter_tolerance_mm",
];

/// Keys of each `[[uncertainty.assumption]]`.
pub const ASSUMPTION: &[&str] = &["key", "low", "high", "source"];

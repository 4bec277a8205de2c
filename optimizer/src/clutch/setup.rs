//! From a validated study to the model objects: parameters, geometry, the installed clutch
//! and the catalogue of sprag types (index 0 is always the baseline).
//!
//! The study's `[clutch]` and `[constraints]` sections are authoritative for the quantities
//! they name (sprag count and width, design force, required torque, friction, limits, rated
//! overrun speed); `[model]` may override the remaining model parameters (ring sizes,
//! materials, lift-off assumptions) but not those — a key in both places is reported.

use std::collections::BTreeMap;

use constraints::TypeCatalog;
use model::geometry::{ClutchGeometry, ReferenceGeometry, SpragGeometry};
use model::params::{ModelParams, WearBasis};
use model::statics::InstalledClutch;

use crate::study::{Problem, Study, StudyError, parameter_table};

use super::design::BASELINE;
use super::space;

/// Everything the clutch problem needs that follows from the study alone.
#[derive(Debug, Clone)]
pub struct ClutchSetup {
    /// The study.
    pub study: Study,
    /// Model parameters after the study's overrides.
    pub params: ModelParams,
    /// Derived clutch geometry.
    pub geometry: ClutchGeometry,
    /// Installed clutch and per-type data; type 0 is the baseline.
    pub catalog: TypeCatalog,
    /// Type name → catalogue index.
    pub type_index: BTreeMap<String, usize>,
}

impl ClutchSetup {
    /// Sprag geometry of a type by name.
    pub fn sprag(&self, name: &str) -> Option<&SpragGeometry> {
        self.type_index
            .get(name)
            .map(|&i| &self.catalog.types()[i].sprag)
    }

    /// The installed clutch.
    pub fn clutch(&self) -> &InstalledClutch {
        self.catalog.clutch()
    }

    /// Long type names known to the catalogue (not the baseline), in catalogue order.
    pub fn long_type_names(&self) -> Vec<String> {
        self.catalog
            .types()
            .iter()
            .skip(1)
            .map(|t| t.sprag.name.clone())
            .collect()
    }
}

/// Model-parameter keys the study sets in `[clutch]` / `[constraints]`, which `[model]` must not repeat.
const OWNED_BY_STUDY: [(&str, &str); 10] = [
    ("clutch.sprag_count", "clutch.sprag_count"),
    ("clutch.sprag_width_m", "clutch.sprag_width_mm"),
    (
        "load.design_inner_tangential_force_n",
        "clutch.design_tangential_force_n",
    ),
    (
        "load.required_engagement_torque_n_m",
        "constraints.required_engagement_torque_n_m",
    ),
    (
        "friction.static_coefficient",
        "constraints.friction_coefficient",
    ),
    (
        "friction.grip_safety_factor",
        "constraints.grip_safety_factor",
    ),
    ("strength.hertz_max_pa", "constraints.hertz_limit_mpa"),
    (
        "strength.ring_allowable_pa",
        "constraints.ring_stress_limit_mpa",
    ),
    (
        "liftoff.rated_overrun_speed_rad_s",
        "constraints.rated_overrun_speed_rad_s",
    ),
    ("liftoff.wear_scope", "constraints.wear_applies_to"),
];

/// Builds the setup, listing every problem (with lines) when the study describes a clutch
/// that cannot exist.
pub fn setup(study: &Study) -> Result<ClutchSetup, StudyError> {
    let mut problems: Vec<Problem> = Vec::new();
    check_owned_by_study(study, &mut problems);
    let (params, engine) = model_params(study, &mut problems);
    let Some(geometry) = derived_geometry(study, &mut problems) else {
        return Err(sorted(problems));
    };
    // Types: baseline, the study's named types, then unnamed grid types of the space.
    let names = type_list(study);
    let sprags = build_sprags(study, &geometry, names, &mut problems);
    if !problems.is_empty() {
        return Err(sorted(problems));
    }
    let clutch = match InstalledClutch::new(&geometry, &params) {
        Ok(c) => c,
        Err(e) => {
            problems
                .push(study.problem_at("clutch", format!("the clutch cannot be installed: {e}")));
            return Err(sorted(problems));
        }
    };
    // Every type must fit the installed gap.
    check_gap_fit(study, &clutch, &sprags, &mut problems);
    if !problems.is_empty() {
        return Err(sorted(problems));
    }
    let type_index = sprags
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.clone(), i))
        .collect();
    let run_scale =
        Some(engine.baseline_critical_speed_rad_s).filter(|w| w.is_finite() && *w > 0.0);
    let catalog = TypeCatalog::new(clutch, sprags, run_scale).map_err(|e| {
        sorted(vec![
            study.problem_at("clutch", format!("statics failed: {e}")),
        ])
    })?;
    Ok(ClutchSetup {
        study: study.clone(),
        params,
        geometry,
        catalog,
        type_index,
    })
}

/// Model parameters the study sets itself must not also be set in its `[model]` table.
fn check_owned_by_study(study: &Study, problems: &mut Vec<Problem>) {
    if let Some(model_t) = study.parameter_sections.get("model") {
        for (param_key, study_key) in OWNED_BY_STUDY {
            let (section, key) = param_key.split_once('.').unwrap_or(("", param_key));
            if model_t
                .get(section)
                .and_then(|t| t.as_table())
                .is_some_and(|t| t.contains_key(key))
            {
                problems.push(study.problem_at(
                    &format!("model.{param_key}"),
                    format!("is set by `{study_key}` in the study; set it there only"),
                ));
            }
        }
    }
}

/// The model parameters after the study's overrides, and the engine parameters.
fn model_params(
    study: &Study,
    problems: &mut Vec<Problem>,
) -> (ModelParams, model::engine::EngineParams) {
    let mut params: ModelParams = parameter_table(study, "model", problems).unwrap_or_default();
    let c = &study.clutch;
    let k = &study.constraints;
    params.clutch.sprag_count = c.sprag_count;
    params.clutch.sprag_width_m = c.sprag_width_m;
    params.load.design_inner_tangential_force_n = c.design_tangential_force_n;
    // The engine parameters give the run's speed scale (wear check) and, unless the study
    // declares one, the required engagement torque (the ring equations' locked torque).
    // Their problems are reported by the clutch problem, which reads the same section.
    let engine: model::engine::EngineParams =
        parameter_table(study, "engine", &mut Vec::new()).unwrap_or_default();
    params.load.required_engagement_torque_n_m = k
        .required_engagement_torque_n_m
        .unwrap_or_else(|| model::engine::locked_clutch_torque_n_m(&engine));
    params.friction.static_coefficient = k.friction_coefficient;
    params.friction.grip_safety_factor = k.grip_safety_factor;
    params.strength.hertz_max_pa = k.hertz_limit_pa;
    params.strength.hertz_nominal_pa = params.strength.hertz_nominal_pa.min(k.hertz_limit_pa);
    params.strength.ring_allowable_pa = k.ring_stress_limit_pa;
    params.liftoff.rated_overrun_speed_rad_s = k.rated_overrun_speed_rad_s;
    // No rubbing at all in overrun: the whole gravity band must lie below the rated speed.
    params.liftoff.wear_basis = WearBasis::BandMax;
    params.liftoff.wear_scope = k.wear_scope;
    if let Err(e) = params.validate() {
        for p in e.problems {
            problems.push(study.problem_at(&format!("model.{}", p.key), p.message));
        }
    }
    (params, engine)
}

/// The clutch geometry derived from the study's reference geometry, or `None` (with a
/// problem) when it is impossible.
fn derived_geometry(study: &Study, problems: &mut Vec<Problem>) -> Option<ClutchGeometry> {
    let c = &study.clutch;
    let reference = ReferenceGeometry {
        limit_inner_wedge_angle_rad: c.limit_inner_wedge_angle_rad,
        limit_outer_wedge_angle_rad: c.limit_outer_wedge_angle_rad,
        strut_length_m: c.strut_length_m,
        centre_offset_lateral_m: c.centre_offset_lateral_m,
        centre_offset_axial_m: c.centre_offset_axial_m,
    };
    match ClutchGeometry::from_reference(&reference) {
        Ok(g) => Some(g),
        Err(e) => {
            problems.push(study.problem_at("clutch", format!("impossible geometry: {e}")));
            None
        }
    }
}

/// A sprag type to build: name, difference (m), study key for its problems, printed centre
/// distance (m) and printed centre corner (rad) to cross-check.
type TypeEntry = (String, f64, String, Option<f64>, Option<f64>);

/// The types to build: baseline, the study's named types, then unnamed grid types.
fn type_list(study: &Study) -> Vec<TypeEntry> {
    let mut names = vec![(
        BASELINE.to_string(),
        0.0,
        String::from("clutch"),
        None,
        None,
    )];
    for (i, t) in study.types.iter().enumerate() {
        names.push((
            t.name.clone(),
            t.difference_m,
            format!("sprag_type[{i}]"),
            t.printed_centre_distance_m,
            t.printed_centre_corner_rad,
        ));
    }
    for lt in space::long_types(study) {
        if !names.iter().any(|n| n.0 == lt.name) {
            names.push((
                lt.name,
                lt.difference_m,
                "space.difference_grid_mm".into(),
                None,
                None,
            ));
        }
    }
    names
}

/// Builds each type's geometry, cross-checking printed values against the derived ones.
fn build_sprags(
    study: &Study,
    geometry: &ClutchGeometry,
    names: Vec<TypeEntry>,
    problems: &mut Vec<Problem>,
) -> Vec<SpragGeometry> {
    let mut sprags = Vec::new();
    for (name, diff, key, e_printed, corner_printed) in names {
        match geometry.sprag(&name, diff) {
            Ok(s) => {
                if let Some(e) = e_printed
                    && (s.centre_distance_m - e).abs() > 2e-7
                {
                    problems.push(study.problem_at(
                        &format!("{key}.centre_distance_mm"),
                        format!(
                            "printed e = {:.4} mm disagrees with the derived {:.5} mm (Δ = {} mm)",
                            e * 1e3,
                            s.centre_distance_m * 1e3,
                            diff * 1e3
                        ),
                    ));
                }
                if let Some(g) = corner_printed
                    && (s.centre_corner_rad - g).abs() > 0.02_f64.to_radians()
                {
                    problems.push(study.problem_at(
                        &format!("{key}.centre_corner_deg"),
                        format!(
                            "printed centre corner {:.2}° disagrees with the derived {:.3}°",
                            g.to_degrees(),
                            s.centre_corner_rad.to_degrees()
                        ),
                    ));
                }
                sprags.push(s);
            }
            Err(e) => problems.push(study.problem_at(
                &format!("{key}.difference_mm"),
                format!("type `{name}` cannot be built: {e}"),
            )),
        }
    }
    sprags
}

/// Every type must fit the installed gap of `clutch`.
fn check_gap_fit(
    study: &Study,
    clutch: &InstalledClutch,
    sprags: &[SpragGeometry],
    problems: &mut Vec<Problem>,
) {
    let gap = clutch.installed_gap_m();
    for s in sprags {
        if let Err(e) = s.attitude_in_gap(gap) {
            let key = study
                .types
                .iter()
                .position(|t| t.name == s.name)
                .map(|i| format!("sprag_type[{i}].difference_mm"))
                .unwrap_or_else(|| "clutch".into());
            problems.push(study.problem_at(&key, format!("impossible geometry: {e}")));
        }
    }
}

fn sorted(mut problems: Vec<Problem>) -> StudyError {
    problems.sort();
    problems.dedup();
    StudyError { problems }
}

//! Perturbed copies of a study's clutch problem, for the robustness, sensitivity and
//! manufacturing-scatter analyses of the main job.
//!
//! * An assumption or calibrated unknown is a dotted study key in the file units of the schema
//!   (`constraints.hertz_limit_mpa`, `engine.contact_viscous_time_s`,
//!   `model.liftoff.spring_preload_deflection_deg`, `scenario.lockup_tolerance_rad_s`).
//!   [`perturbed_problem`] writes the study back as one TOML document
//!   ([`crate::study::to_toml_table`]), sets the keys, and reads it again through the study
//!   loader and [`setup`](super::setup::setup): a perturbed value goes through every check a
//!   value in the study file would, and a draw that describes no clutch is reported (with the
//!   loader's or the engine's reason), never run.
//! * [`scattered_problem`] gives every long sprag of a design its own type with its own wedge
//!   difference Δ (the engine's layout takes one type per slot, so per-sprag Δ needs no engine
//!   support beyond what exists); the baseline sprags stay the reference the Δ are measured
//!   against.

use std::collections::BTreeMap;

use constraints::TypeCatalog;

use crate::study::{self, Study};

use super::design::{BASELINE, Design};
use super::problem::ClutchProblem;
use super::setup::{self, ClutchSetup};

/// The value at a dotted key of a TOML table.
fn get_path<'t>(table: &'t toml::Table, key: &str) -> Option<&'t toml::Value> {
    let mut parts = key.split('.');
    let mut cur = table.get(parts.next()?)?;
    for p in parts {
        cur = cur.as_table()?.get(p)?;
    }
    Some(cur)
}

fn as_number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Sets a dotted key, creating the tables on the way.
fn set_path(table: &mut toml::Table, key: &str, value: f64) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let (last, dirs) = parts.split_last().ok_or("empty key")?;
    let mut cur = table;
    for d in dirs {
        let entry = cur
            .entry((*d).to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{key}`: `{d}` is not a table"))?;
    }
    // An integral value for a key the study leaves at its default is written as an integer:
    // the key may be an integer parameter (`solver.max_steps`), and a float key reads an
    // integer as well.
    let v = match cur.get(*last) {
        Some(toml::Value::Integer(_)) | None if value.fract() == 0.0 && value.abs() < 9.0e15 => {
            toml::Value::Integer(value as i64)
        }
        Some(toml::Value::Float(_) | toml::Value::Integer(_)) | None => toml::Value::Float(value),
        Some(other) => {
            return Err(format!(
                "`{key}` holds a {}, not a number",
                other.type_str()
            ));
        }
    };
    cur.insert((*last).to_string(), v);
    Ok(())
}

/// The value a dotted key has in the problem as run (file units of the schema): the study's own
/// value, else the parameter's default (e.g. `scenario.lockup_tolerance_rad_s` when the study
/// leaves the scenario at its defaults). `None` if the key names no number.
pub fn nominal_value(problem: &ClutchProblem, key: &str) -> Option<f64> {
    nominal_number(problem, key).map(|(v, _)| v)
}

/// [`nominal_value`] and whether the key holds an integer (`solver.max_steps`): such a key
/// takes integral values only, which the analyses must respect (a non-integral value is
/// rejected by the study loader).
pub fn nominal_number(problem: &ClutchProblem, key: &str) -> Option<(f64, bool)> {
    let number = |v: &toml::Value| as_number(v).map(|x| (x, matches!(v, toml::Value::Integer(_))));
    let table = study::to_toml_table(&problem.setup.study);
    if let Some(v) = get_path(&table, key) {
        return number(v);
    }
    let (section, rest) = key.split_once('.')?;
    let defaults = match section {
        "model" => toml::Value::try_from(problem.setup.params),
        "engine" => toml::Value::try_from(problem.engine),
        "scenario" => toml::Value::try_from(problem.scenario),
        "solver" => toml::Value::try_from(problem.solver),
        _ => return None,
    }
    .ok()?;
    get_path(defaults.as_table()?, rest).and_then(number)
}

/// The study with the keys set (dotted, file units), read again through the study loader.
pub fn perturbed_study(study: &Study, overrides: &[(String, f64)]) -> Result<Study, String> {
    let mut table = study::to_toml_table(study);
    for (k, v) in overrides {
        set_path(&mut table, k, *v)?;
    }
    let text = toml::to_string(&table).map_err(|e| e.to_string())?;
    study::load_str(&text, &study.file).map_err(flatten)
}

/// The problems of a study error on one line (`key: message; …`).
fn flatten(e: study::StudyError) -> String {
    e.problems
        .iter()
        .map(|p| format!("{}: {}", p.key, p.message))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The clutch problem of the study with the keys set. `Err(reason)` if the values describe no
/// clutch: the study loader, the setup or the problem rejects them. (Whether the engine accepts
/// the clutch shows in the baseline's outcome: [`ClutchProblem::rejected_inputs`].)
pub fn perturbed_problem(
    study: &Study,
    overrides: &[(String, f64)],
) -> Result<ClutchProblem, String> {
    let s = perturbed_study(study, overrides)?;
    let setup = setup::setup(&s).map_err(flatten)?;
    ClutchProblem::new(setup).map_err(flatten)
}

/// A design whose long sprags each have their own wedge difference: `differences_m[i]` is the Δ
/// (m) of the `i`-th long slot of `design` (ascending slot order). Every such sprag becomes its
/// own type (`E~3`: type E's sprag in slot 3); the baseline sprags keep Δ = 0.
pub fn scattered_problem(
    base: &ClutchSetup,
    design: &Design,
    differences_m: &[f64],
) -> Result<(ClutchProblem, Design), String> {
    let slots = design.long_slots();
    if slots.len() != differences_m.len() {
        return Err(format!(
            "{} differences for {} long sprags",
            differences_m.len(),
            slots.len()
        ));
    }
    let baseline = base
        .sprag(BASELINE)
        .ok_or("the catalogue has no baseline type")?
        .clone();
    let gap = base.clutch().installed_gap_m();
    let mut sprags = vec![baseline];
    let mut scattered = design.clone();
    for (&slot, &d) in slots.iter().zip(differences_m) {
        let name = format!("{}~{slot}", design.slot_types[slot]);
        let s = base
            .geometry
            .sprag(&name, d)
            .map_err(|e| format!("sprag {name} with Δ = {:.4} mm: {e}", d * 1e3))?;
        s.attitude_in_gap(gap)
            .map_err(|e| format!("sprag {name} with Δ = {:.4} mm: {e}", d * 1e3))?;
        sprags.push(s);
        scattered.slot_types[slot] = name;
    }
    let type_index: BTreeMap<String, usize> = sprags
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.clone(), i))
        .collect();
    let catalog = TypeCatalog::new(
        base.clutch().clone(),
        sprags,
        base.catalog.run_critical_speed_rad_s(),
    )
    .map_err(|e| e.to_string())?;
    let setup = ClutchSetup {
        study: base.study.clone(),
        params: base.params,
        geometry: base.geometry,
        catalog,
        type_index,
    };
    let problem = ClutchProblem::new(setup).map_err(flatten)?;
    Ok((problem, scattered))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bundled() -> ClutchProblem {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join("studies")
            .join("slow_connect.toml");
        let s = study::load(&path).expect("bundled study loads");
        ClutchProblem::new(setup::setup(&s).expect("setup")).expect("problem")
    }

    #[test]
    fn unperturbed_copy_has_the_same_context() {
        let p = bundled();
        let q = perturbed_problem(&p.setup.study, &[]).expect("valid");
        use crate::problem::Problem;
        assert_eq!(p.context_key(), q.context_key());
    }

    #[test]
    fn overrides_reach_the_problem_and_bad_values_are_reported() {
        let p = bundled();
        let hertz = nominal_value(&p, "constraints.hertz_limit_mpa").expect("a number");
        assert_eq!(hertz * 1e6, p.setup.study.constraints.hertz_limit_pa);
        let lockup = nominal_value(&p, "scenario.lockup_tolerance_rad_s").expect("default");
        assert_eq!(lockup, p.scenario.lockup_tolerance_rad_s);
        let q = perturbed_problem(
            &p.setup.study,
            &[("scenario.lockup_tolerance_rad_s".into(), 2.0 * lockup)],
        )
        .expect("valid");
        assert_eq!(q.scenario.lockup_tolerance_rad_s, 2.0 * lockup);
        assert!(
            perturbed_problem(
                &p.setup.study,
                &[("constraints.friction_coefficient".into(), -1.0)]
            )
            .is_err()
        );
        assert!(nominal_value(&p, "constraints.no_such_key").is_none());
    }

    #[test]
    fn scattered_design_gives_each_long_sprag_its_own_type() {
        let p = bundled();
        let d = Design::from_assignments(15, &[("E".into(), vec![1, 6, 11])]);
        let e = p.setup.sprag("E").unwrap().difference_m;
        let (q, sd) = scattered_problem(&p.setup, &d, &[e, e + 1e-6, e - 1e-6]).expect("valid");
        assert_eq!(sd.long_slots(), d.long_slots());
        assert_eq!(sd.long_types().len(), 3);
        assert!((q.setup.sprag("E~6").unwrap().difference_m - e - 1e-6).abs() < 1e-15);
    }
}

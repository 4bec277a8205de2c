//! The parameter sections the model owns (`[model]`, `[engine]`, `[scenario]`, `[solver]`):
//! kept raw by the loader (only non-finite or absurd numbers are rejected there) with the line
//! of every key, and checked against their parameter structs by [`parameter_table`] when the
//! clutch problem is set up.

use std::collections::BTreeMap;

use super::reader::{Reader, did_you_mean, unit_suffix_hint};
use super::{Problem, Study};

/// The raw parameter sections present in the document, their numbers checked.
pub(super) fn sections_from_raw(
    r: &mut Reader,
    root: &toml::Table,
) -> BTreeMap<String, toml::Table> {
    let mut parameter_sections = BTreeMap::new();
    for s in Study::PARAMETER_SECTIONS {
        if let Some(t) = r.table(root, "", s, false) {
            r.raw_numbers(s, t);
            parameter_sections.insert(s.to_string(), t.clone());
        }
    }
    parameter_sections
}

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

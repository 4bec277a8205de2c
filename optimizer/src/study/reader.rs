//! The typed key readers every section is read with ([`Reader`]): a missing key, a wrong type,
//! a non-finite, absurd or out-of-range number, an unknown key (with a did-you-mean or the
//! schema key with the right unit suffix) is recorded as a problem at the key's file and line,
//! and the reader returns `None` for it so that the walk goes on and lists every problem.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::PathBuf;

use super::document::Loader;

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
pub(super) struct Reader<'a> {
    loader: &'a mut Loader,
    file: PathBuf,
    lines: &'a BTreeMap<String, (PathBuf, usize)>,
    /// Sections reported missing or malformed: their keys are not reported one by one.
    skipped: BTreeSet<String>,
}

/// `section.key` (just `key` at the top level).
pub(super) fn join(section: &str, key: &str) -> String {
    if section.is_empty() {
        key.to_string()
    } else {
        format!("{section}.{key}")
    }
}

/// Largest magnitude accepted in the raw parameter sections (SI): beyond it a number is a
/// typo or a unit slip, whatever the parameter.
const RAW_ABSURD: f64 = 1e30;

impl<'a> Reader<'a> {
    /// A reader of the study `file` whose keys were found at `lines`.
    pub(super) fn new(
        loader: &'a mut Loader,
        file: PathBuf,
        lines: &'a BTreeMap<String, (PathBuf, usize)>,
    ) -> Self {
        Self {
            loader,
            file,
            lines,
            skipped: BTreeSet::new(),
        }
    }

    /// Records a problem at `key` (its line, or its section's when it has none).
    pub(super) fn bad(&mut self, key: &str, message: impl Into<String>) {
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

    pub(super) fn line(&self, key: &str) -> usize {
        self.lines.get(key).map(|(_, l)| *l).unwrap_or(0)
    }

    /// An "unknown key" problem for every key of `table` not in `known`.
    pub(super) fn check_keys(&mut self, section: &str, table: &toml::Table, known: &[&str]) {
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
    pub(super) fn no_duplicates<T: Ord + fmt::Display>(&mut self, key: &str, items: &[T]) {
        let mut seen = BTreeSet::new();
        for x in items {
            if !seen.insert(x) {
                self.bad(key, format!("lists `{x}` twice"));
            }
        }
    }

    /// A sub-table; a missing (`required`) or malformed one is reported and its keys are
    /// not reported one by one.
    pub(super) fn table<'t>(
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

    /// A key's raw value; a missing `required` key is reported (unless its section was).
    pub(super) fn value<'t>(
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

    /// A string value.
    pub(super) fn string(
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

    /// A boolean value.
    pub(super) fn boolean(&mut self, t: &toml::Table, section: &str, key: &str) -> Option<bool> {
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

    /// A finite number of sane magnitude.
    pub(super) fn number(
        &mut self,
        t: &toml::Table,
        section: &str,
        key: &str,
        required: bool,
    ) -> Option<f64> {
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

    /// A number in (0, max].
    pub(super) fn positive(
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

    /// An integer in min..=max.
    pub(super) fn count(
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

    /// An array value.
    pub(super) fn array<'t>(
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

    /// An array of strings.
    pub(super) fn strings(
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

    /// An array of integers in 0..=10000.
    pub(super) fn usizes(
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

    /// A required array of finite numbers of sane magnitude.
    pub(super) fn numbers(
        &mut self,
        t: &toml::Table,
        section: &str,
        key: &str,
    ) -> Option<Vec<f64>> {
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
    pub(super) fn raw_numbers(&mut self, section: &str, table: &toml::Table) {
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
pub(super) fn unit_suffix_hint(key: &str, known: &[&str]) -> String {
    let ks = unit_stem(key);
    match known.iter().find(|k| unit_stem(k) == ks && **k != key) {
        Some(k) => format!(" (the schema has `{k}`: every physical key names its unit)"),
        None => String::new(),
    }
}

/// A number for messages: at most 10 significant digits, no representation noise
/// (`0.015`, not `0.015000000000000001`).
pub(super) fn nice(v: f64) -> String {
    let rounded = format!("{v:.9e}").parse::<f64>().unwrap_or(v);
    if rounded != 0.0 && rounded.is_finite() && !(1e-4..1e15).contains(&rounded.abs()) {
        format!("{rounded:e}")
    } else {
        format!("{rounded}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::schema;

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
}

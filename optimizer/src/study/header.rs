//! `[study]`: the study's name (it names the output folder), description, unit reading and
//! the source study's published choice.
//! (`study.include` is resolved while the document is read, see `document`.)

use super::reader::Reader;
use super::{UnitReading, schema};

/// The `[study]` section, read.
pub(super) struct Header {
    /// `study.name` (empty when missing: reported).
    pub name: String,
    /// `study.description` (may be empty).
    pub description: String,
    /// `study.unit_reading`, `None` when missing or invalid (reported).
    pub unit_reading: Option<UnitReading>,
    /// `study.published_choice` (a design SPEC, checked against the types once the clutch
    /// problem exists), `None` when not given.
    pub published_choice: Option<String>,
}

impl Header {
    /// Reads `[study]` from the document root, recording every problem.
    pub(super) fn from_raw(r: &mut Reader, root: &toml::Table) -> Header {
        let empty = toml::Table::new();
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
        let published_choice = r.string(study_t, "study", "published_choice", false);
        if published_choice
            .as_deref()
            .is_some_and(|spec| spec.trim().is_empty())
        {
            r.bad(
                "study.published_choice",
                "must not be empty (a design SPEC such as \"6E\"; leave the key out when the source study names none)",
            );
        }
        Header {
            name,
            description,
            unit_reading,
            published_choice,
        }
    }
}

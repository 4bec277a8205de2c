//! `[objectives]`: the metrics to minimise (names of [`OBJECTIVE_NAMES`]).

use super::reader::{Reader, did_you_mean};
use super::{OBJECTIVE_NAMES, schema};

/// The `[objectives]` section, read.
pub(super) struct Objectives {
    /// `objectives.minimise`, as listed (unknown names included: reported).
    pub names: Vec<String>,
    /// The list is present, non-empty and names only known objectives: the rule and the
    /// hypervolume reference can be checked against it.
    pub ok: bool,
}

impl Objectives {
    /// Reads `[objectives]` from the document root, recording every problem.
    pub(super) fn from_raw(r: &mut Reader, root: &toml::Table) -> Objectives {
        let empty = toml::Table::new();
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
        Objectives {
            names: objectives,
            ok: objectives_ok,
        }
    }
}

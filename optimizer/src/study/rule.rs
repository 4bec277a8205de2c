//! `[rule]`: the selection rule, parsed once here into a [`SelectionRule`] and checked
//! against the declared objectives, so that `optimize check` lists its problems too and the
//! search machinery receives it typed. Each problem names the rule key it is about
//! (`rule.order`), else `rule`.

use crate::rule::{RuleError, SelectionRule};

use super::objectives::Objectives;
use super::reader::{Reader, join};

/// The `[rule]` section, read.
pub(super) struct Rule {
    /// The table as declared (kept for summary.json and [`super::to_toml`]).
    pub declared: toml::Table,
    /// The parsed rule; `None` when it is missing or invalid (reported).
    pub parsed: Option<SelectionRule>,
}

impl Rule {
    /// Reads `[rule]` from the document root, recording every problem.
    pub(super) fn from_raw(r: &mut Reader, root: &toml::Table, objectives: &Objectives) -> Rule {
        let declared = r.table(root, "", "rule", true).cloned().unwrap_or_default();
        let parsed = if root.get("rule").is_some_and(toml::Value::is_table) {
            r.raw_numbers("rule", &declared);
            parse(r, &declared, objectives)
        } else {
            None
        };
        Rule { declared, parsed }
    }
}

/// The selection rule as the search machinery reads it, against the declared objectives
/// (not checked against them when they are invalid: reported under `[objectives]`).
fn parse(r: &mut Reader, rule: &toml::Table, objectives: &Objectives) -> Option<SelectionRule> {
    match toml::Value::Table(rule.clone()).try_into::<SelectionRule>() {
        Ok(parsed) => {
            if !objectives.ok {
                return Some(parsed);
            }
            match parsed.validate(&objectives.names) {
                Ok(()) => Some(parsed),
                Err(RuleError::Invalid(list)) => {
                    for p in list {
                        // At the key the problem is about; at `rule` when that key is absent
                        // (a required key missing).
                        let key = if rule.contains_key(&p.key) {
                            join("rule", &p.key)
                        } else {
                            "rule".to_owned()
                        };
                        r.bad(&key, p.message);
                    }
                    None
                }
                Err(other) => {
                    r.bad("rule", other.to_string());
                    None
                }
            }
        }
        Err(e) => {
            let msg = e.message().trim().to_string();
            let key = rule_key(rule, &msg);
            r.bad(&key, format!("invalid selection rule: {msg}"));
            None
        }
    }
}

/// The rule key a serde message is about (`rule.order`), else `rule`: toml's deserialisation
/// errors are text only.
fn rule_key(rule: &toml::Table, message: &str) -> String {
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

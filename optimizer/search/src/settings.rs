//! [`SettingProblem`]: an invalid setting of the search or of its surrogate, with the key of
//! the setting it is about, so that a caller can place it (a study loader at the file's key and
//! line) without reading the message.

/// One invalid search setting: the setting it is about and what is wrong, in words.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct SettingProblem {
    /// The setting, as a dotted key within the search settings (`budget`, `gp.nugget`,
    /// `proposal`, `reference_point`, `strategy`), for a caller to place it (a study file's
    /// `[search]` key and line).
    pub key: String,
    /// What is wrong, a sentence that names the setting (`budget must be at least 1`).
    pub message: String,
}

impl SettingProblem {
    /// A problem of setting `key`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// The messages of `problems`, joined by `; `.
pub(crate) fn joined(problems: &[SettingProblem]) -> String {
    problems
        .iter()
        .map(|p| p.message.as_str())
        .collect::<Vec<_>>()
        .join("; ")
}

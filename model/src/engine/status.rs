//! Typed outcome of one run: how it ended ([`RunStatus`]) and, for a failure, which of the
//! engine's failure sites stopped it ([`FailureKind`]).
//!
//! The human reason ([`super::RunResult::reason`]) stays the message a user reads; the kind is
//! what code branches on (the robustness sweep groups failures by it), so nobody parses the
//! message. Like a solver status kept apart from its error text, the kind never carries the
//! numbers of the message: those are in the run's metrics (`end_time_s`, `sync_time_s`, …).

use serde::{Deserialize, Serialize};

/// Why a run failed: one variant per distinct failure site of the engine.
///
/// The first two come from the integrator (numerical), the others from the engagement run's
/// state at its end (physical: the design or scenario did not engage in the allotted time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// The integrator used up its step budget (`SolverSettings::max_steps`, accepted plus
    /// rejected steps).
    StepBudgetExhausted,
    /// The integrator's step size fell below `SolverSettings::min_step_s` away from a stop
    /// time (a stiff or discontinuous right-hand side it could not step across).
    StepSizeUnderflow,
    /// The inner ring never reached the release speed within `Scenario::max_time_s`.
    NeverReleased,
    /// Released, but the ring speeds never synchronised within `Scenario::max_time_s`.
    NeverSynchronised,
    /// Synchronised, but no sprag took load: every sprag stayed lifted.
    NoSpragLoaded,
    /// At the end every loaded sprag slipped at its limit attitude (saturated torque) and the
    /// clutch never locked.
    TorqueSaturated,
    /// Synchronised and loaded, but no lock-up was confirmed before the run's time ran out.
    NoLockUp,
}

impl FailureKind {
    /// Every kind, in declaration order (for tables that list each kind).
    pub const ALL: [FailureKind; 7] = [
        FailureKind::StepBudgetExhausted,
        FailureKind::StepSizeUnderflow,
        FailureKind::NeverReleased,
        FailureKind::NeverSynchronised,
        FailureKind::NoSpragLoaded,
        FailureKind::TorqueSaturated,
        FailureKind::NoLockUp,
    ];

    /// The snake_case name, as serialised (`"no_lock_up"`, …).
    pub fn name(self) -> &'static str {
        match self {
            FailureKind::StepBudgetExhausted => "step_budget_exhausted",
            FailureKind::StepSizeUnderflow => "step_size_underflow",
            FailureKind::NeverReleased => "never_released",
            FailureKind::NeverSynchronised => "never_synchronised",
            FailureKind::NoSpragLoaded => "no_sprag_loaded",
            FailureKind::TorqueSaturated => "torque_saturated",
            FailureKind::NoLockUp => "no_lock_up",
        }
    }

    /// Whether the integrator stopped the run (a numerical failure) rather than the physics.
    pub fn is_numerical(self) -> bool {
        matches!(
            self,
            FailureKind::StepBudgetExhausted | FailureKind::StepSizeUnderflow
        )
    }
}

impl std::fmt::Display for FailureKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How a run ended.
///
/// Agrees with the older fields of [`super::RunResult`]: `failed` is true exactly for
/// [`RunStatus::Failed`], and `reason` is set exactly for [`RunStatus::Failed`] and
/// [`RunStatus::EngagedCutShort`]. Serialised internally tagged, e.g.
/// `{"outcome": "failed", "kind": "no_lock_up"}` or `{"outcome": "engaged"}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum RunStatus {
    /// Lock-up reached and confirmed (and, with a settle time, the run settled after it).
    Engaged,
    /// Lock-up was confirmed, then the integrator failed during the settle time after it: the
    /// engagement metrics hold, the run ended early. Not a failed run.
    EngagedCutShort {
        /// What stopped the integrator (always numerical).
        kind: FailureKind,
    },
    /// A run without a lock-up goal (the lift-off test) reached its planned end.
    Completed,
    /// The run failed.
    Failed {
        /// Which failure site stopped it.
        kind: FailureKind,
    },
}

impl RunStatus {
    /// The run failed ([`RunStatus::Failed`]).
    pub fn is_failed(&self) -> bool {
        matches!(self, RunStatus::Failed { .. })
    }

    /// The failure kind of a failed or cut-short run.
    pub fn failure(&self) -> Option<FailureKind> {
        match self {
            RunStatus::Failed { kind } | RunStatus::EngagedCutShort { kind } => Some(*kind),
            RunStatus::Engaged | RunStatus::Completed => None,
        }
    }

    /// A short text for summaries: `engaged`, `completed`, `failed (no_lock_up)`,
    /// `engaged, cut short (step_budget_exhausted)`.
    pub fn label(&self) -> String {
        match self {
            RunStatus::Engaged => "engaged".to_string(),
            RunStatus::EngagedCutShort { kind } => format!("engaged, cut short ({kind})"),
            RunStatus::Completed => "completed".to_string(),
            RunStatus::Failed { kind } => format!("failed ({kind})"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_serialised_forms() {
        for k in FailureKind::ALL {
            assert_eq!(
                serde_json::to_value(k).unwrap(),
                serde_json::Value::String(k.name().to_string())
            );
        }
    }

    #[test]
    fn status_serialises_tagged_and_round_trips() {
        let s = RunStatus::Failed {
            kind: FailureKind::NoLockUp,
        };
        let v = serde_json::to_value(s).unwrap();
        assert_eq!(v["outcome"], "failed");
        assert_eq!(v["kind"], FailureKind::NoLockUp.name());
        assert_eq!(serde_json::from_value::<RunStatus>(v).unwrap(), s);
        let e = serde_json::to_value(RunStatus::Engaged).unwrap();
        assert_eq!(e, serde_json::json!({"outcome": "engaged"}));
    }

    #[test]
    fn only_failed_is_failed_and_only_goal_less_runs_lack_a_kind() {
        let k = FailureKind::StepSizeUnderflow;
        assert!(RunStatus::Failed { kind: k }.is_failed());
        assert!(!RunStatus::EngagedCutShort { kind: k }.is_failed());
        assert_eq!(RunStatus::EngagedCutShort { kind: k }.failure(), Some(k));
        assert_eq!(RunStatus::Engaged.failure(), None);
        assert_eq!(RunStatus::Completed.failure(), None);
    }
}

//! Design checks of a slow-connect sprag clutch (PHYSICS §3) and the load sharing of mixed
//! sprag sets under unilateral contact.
//!
//! - [`load_sharing`]: minimum complementary energy of a set of sprags of different heights,
//!   a convex conic program solved with clarabel (power cones for the Palmgren N^1.9 energy,
//!   ring bending coupled between the loaded sprags), certified by its optimality conditions
//!   evaluated with the exact chain.
//! - [`long_count`]: the minimum long-sprag count, computed through the same load sharing,
//!   and the long-only capacity table.
//! - [`design`]: a design (type index per slot) at a check torque, with the per-type data
//!   cached in a [`design::TypeCatalog`].
//! - [`checks`]: the [`checks::Constraint`] trait and the checks angle, lift, pce,
//!   strength_hertz, strength_ring, wear and min_long_count.
//! - [`statics`]: the full per-type statics (model statics + minimum long count).
//!
//! SI units throughout. Margins are relative (`1 − demand/capacity`, ≥ 0 ok).

#![warn(missing_docs)]

/// Version of the checks' physics; bump when a check gives a different result for the same
/// inputs. It goes into evaluation-cache keys with the engine version, so a cache written by
/// an older model is not reused. `checks-2`: ring bending coupled between the loaded sprags;
/// `checks-3`: wear on the engagement run's speed scale with a declared scope, the dynamic
/// first-stage margin in `min_long_count`, the required torque from the ring equations;
/// `checks-4`: the load sharing solved on one period of a cyclically symmetric set and its
/// race rotation λ taken from the primal forces (agrees with the dual to about 1e-7, which
/// was the dual's accuracy).
pub const CHECKS_VERSION: &str = "checks-4";

pub mod checks;
pub mod design;
pub mod load_sharing;
pub mod long_count;
pub mod statics;

pub use checks::{Constraint, evaluate_all, standard_constraints};
pub use design::{ConstraintError, DesignContext, TypeCatalog};
pub use load_sharing::{LoadSharing, LoadSharingError, SolveStatus, SpragInSet, solve};
pub use model::statics::Check;

//! The sprag clutch design problem: designs (which sprag type sits in which slot), the design
//! space a study declares, and the evaluation of a design through the model's statics,
//! constraints and dynamic engine. This is the only module of the crate that knows about
//! clutches; it plugs into the generic search through [`crate::problem::Problem`].

pub mod design;
pub mod naming;
pub mod plan;
pub mod problem;
pub mod setup;
pub mod space;
pub mod uncertainty;

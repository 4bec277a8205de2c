//! The subcommands of `optimize`, one module each; `main` parses the command line and calls
//! the `run`-like entry point of one of them.

pub mod calibrate;
pub mod check;
pub mod cluster;
pub mod evaluate;
pub mod main_job;
pub mod simulate;
pub mod statics;

//! The end-to-end tests of `optimize`, one test binary (one link on a 2-core machine instead
//! of one per file): every module runs the real binary (`CARGO_BIN_EXE_optimize`) or the
//! study loader on files, each test in its own folder under the target's temp dir.
//!
//! | module | what it checks |
//! | --- | --- |
//! | `main_job` | the mission: the recommendation is the declared rule's pick, re-derived from `evaluations.csv` |
//! | `rule_is_real` | the rule with a type removed picks what the rule says |
//! | `strategies` | exhaustive vs a study whose own strategy is the surrogate |
//! | `search_scale` | the main job on the studies too large to enumerate (encoding search) |
//! | `determinism` | outputs identical across `--jobs` |
//! | `interrupt` | SIGINT and SIGKILL mid-run, then resume |
//! | `cache` | cache corruption and sharing |
//! | `cluster_cli` | `--scheduler` without Python, the package or dask: the error names what is missing |
//! | `infeasible` | studies without a feasible design |
//! | `decision` | robustness, sensitivity and scatter in summary.json |
//! | `golden` | the main job on a small study writes exactly the reviewed `tests/golden/summary.json` |
//! | `simulate_evaluate`, `evaluate_stream` | `optimize simulate` and `optimize evaluate` |
//! | `statics_regression` | regression checks of the statics (inputs reproduced) and its physics |
//! | `results_whole` | a results set written whole: unwritable `--out` found first, a failed re-run (EFBIG) leaves the old set, SIGTERM/SIGHUP as SIGINT, file modes |
//! | `readme_table` | the README's headline tables are what the binary gives (and the command that prints them) |
//! | `report_render` | the real report in headless Chromium (fails when Chromium is missing) |
//! | `study_errors`, `study_fuzz_corpus` | every class of bad study file; the fuzz corpus |

mod common;

mod cache;
mod cluster_cli;
mod decision;
mod determinism;
mod evaluate_stream;
mod golden;
mod infeasible;
mod interrupt;
mod main_job;
mod readme_table;
mod report_render;
mod results_whole;
mod rule_is_real;
mod search_scale;
mod simulate_evaluate;
mod statics_regression;
mod strategies;
mod study_errors;
mod study_fuzz_corpus;

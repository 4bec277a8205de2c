//! `optimize calibrate FILE`: the calibration ([`workflow::calibrate::run`]), then its report
//! printed.

use std::path::Path;

use anyhow::Result;

/// Fits, writes the parameter file and its sidecar, prints the fit.
pub fn calibrate(path: &Path) -> Result<u8> {
    let report = workflow::calibrate::run(path)?;
    print!("{}", report.text());
    Ok(0)
}

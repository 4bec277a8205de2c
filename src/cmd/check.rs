//! `optimize check STUDY`: validates a study file and the clutch it describes.

use std::path::Path;

use anyhow::Result;
use optimizer::clutch::space::{self, ClutchEncoding};
use optimizer::surrogate::Encoding as _;

use crate::shared;

/// `optimize check STUDY`: the file (schema, values) and then the clutch it describes
/// (geometry that can be built and installed, parameter sections, the rule), every problem listed.
pub fn check(path: &Path) -> Result<u8> {
    let problem = shared::problem(path)?;
    let s = &problem.setup.study;
    crate::selection::rule(&problem)?;
    let encoding = ClutchEncoding::new(s);
    // A space too large to list yields only its starting designs as candidates (the
    // baseline and the named mixes); count the space itself then, not that list.
    let designs = if encoding.enumerable() {
        format!("{} candidate designs", space::candidates(s).len())
    } else {
        format!(
            "{:.3e} designs, too many to list: the surrogate searches its encoding from {} starting designs",
            encoding.size(),
            space::candidates(s).len()
        )
    };
    println!(
        "{}: study `{}` is valid ({} sprag types, {designs}, unit reading: {})",
        path.display(),
        s.name,
        s.types.len(),
        s.unit_reading.tag()
    );
    Ok(0)
}

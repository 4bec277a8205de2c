//! `optimize check STUDY`: validates a study file and the clutch it describes.

use std::path::Path;

use anyhow::Result;
use optimizer::clutch::space;

use workflow::shared;

/// `optimize check STUDY`: the file (schema, values) and then the clutch it describes
/// (geometry that can be built and installed, parameter sections, the rule), every problem listed.
pub fn check(path: &Path) -> Result<u8> {
    let problem = shared::problem(path)?;
    let s = &problem.setup.study;
    workflow::selection::rule(&problem)?;
    let designs = space::size_in_words(s, space::candidates(s).len());
    println!(
        "{}: study `{}` is valid ({} sprag types, {designs}, unit reading: {})",
        path.display(),
        s.name,
        s.types.len(),
        s.unit_reading.tag()
    );
    Ok(0)
}

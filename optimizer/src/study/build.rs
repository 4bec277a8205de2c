//! The merged document → a [`Study`]: each section read by its own constructor, then the checks
//! that span sections. Every constructor records every problem it finds, so the study fails
//! only after all sections have been read; the `Option`s below are `None` only where a problem
//! was recorded.

use std::path::{Path, PathBuf};

use super::clutch::Clutch;
use super::document::{Document, Loader};
use super::header::Header;
use super::objectives::Objectives;
use super::reader::Reader;
use super::rule::Rule;
use super::types::SpragTypes;
use super::{ConstraintSpec, SearchSpec, SpaceSpec, Study, UncertaintySpec, parameters, schema};

impl Loader {
    /// Reads every section of the merged document `doc` of the study `path`.
    pub(super) fn build(
        &mut self,
        path: &Path,
        doc: &Document,
        includes: Vec<PathBuf>,
    ) -> Option<Study> {
        let mut r = Reader::new(self, path.to_path_buf(), &doc.lines);
        let root = &doc.table;
        r.check_keys("", root, schema::ROOT);
        let header = Header::from_raw(&mut r, root);
        let clutch = Clutch::from_raw(&mut r, root);
        let types = SpragTypes::from_raw(&mut r, root, clutch.centre_offset_axial_m);
        let space = SpaceSpec::from_raw(&mut r, root, &clutch, &types);
        let constraints = ConstraintSpec::from_raw(&mut r, root);
        let objectives = Objectives::from_raw(&mut r, root);
        let search = SearchSpec::from_raw(&mut r, root, space.is_open(), &objectives);
        let rule = Rule::from_raw(&mut r, root, &objectives);
        let uncertainty = UncertaintySpec::from_raw(&mut r, root);
        let parameter_sections = parameters::sections_from_raw(&mut r, root);
        Some(Study {
            file: path.to_path_buf(),
            name: header.name,
            description: header.description,
            unit_reading: header.unit_reading?,
            published_choice: header.published_choice,
            includes,
            clutch: clutch.spec?,
            types: types.types,
            space,
            constraints: constraints?,
            objectives: objectives.names,
            search: search?,
            rule: rule.declared,
            selection_rule: rule.parsed?,
            uncertainty,
            parameter_sections,
            key_lines: doc.lines.clone(),
            document: doc.table.clone(),
        })
    }
}

//! SPECs of a clutch problem's designs, in the context of its study: parsing a SPEC
//! (`baseline`, `6E`, `E@1,3,6,8,11,13`, `B@1,6,11+D@2,7,12`, a named mix) into a design and
//! writing a design back as its shortest SPEC.

use super::design::{Design, SpecContext, SpecError, parse_spec};
use super::problem::ClutchProblem;
use super::space;

impl ClutchProblem {
    /// Parses a design SPEC against this problem's study (its slot count, long type names,
    /// allowed slots and named mixes).
    pub fn parse_design(&self, spec: &str) -> Result<Design, SpecError> {
        let study = &self.setup.study;
        let names = self.setup.long_type_names();
        let allowed = space::allowed_global_slots(study);
        let named = space::named_designs(study);
        let ctx = SpecContext {
            sprag_count: study.clutch.sprag_count,
            type_names: &names,
            allowed_slots: &allowed,
            named: &named,
        };
        parse_spec(spec, &ctx)
    }

    /// The short SPEC of a design: `6E` when it is the default layout of its count, else the
    /// study's name of the mix, else the explicit SPEC.
    pub fn short_spec(&self, design: &Design) -> String {
        let types = design.long_types();
        if types.len() == 1 {
            let short = format!("{}{}", design.long_count(), types[0]);
            if self.parse_design(&short).ok().as_ref() == Some(design) {
                return short;
            }
        }
        if let Some((name, _)) = space::named_designs(&self.setup.study)
            .into_iter()
            .find(|(_, d)| d == design)
        {
            return name;
        }
        design.explicit_spec()
    }
}

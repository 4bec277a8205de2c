//! `[search]`: the strategy, its budget and seed, the surrogate's acquisition, proposal and
//! end slots, the hypervolume reference and the robustness settings, read into a
//! [`SearchSpec`].

use crate::surrogate::Acquisition;

use super::objectives::Objectives;
use super::reader::{Reader, nice};
use super::{Proposal, SearchSpec, StrategyKind, acquisition_tag, schema};

impl SearchSpec {
    /// Reads `[search]` from the document root, recording every problem; `open_space`: the
    /// space cannot be enumerated (it needs the surrogate over its encoding). `None` when the
    /// strategy is missing or invalid.
    pub(super) fn from_raw(
        r: &mut Reader,
        root: &toml::Table,
        open_space: bool,
        objectives: &Objectives,
    ) -> Option<SearchSpec> {
        let empty = toml::Table::new();
        let search_t = r.table(root, "", "search", true).unwrap_or(&empty);
        r.check_keys("search", search_t, schema::SEARCH);
        let strategy = match r.string(search_t, "search", "strategy", true) {
            Some(s) => match s.parse::<StrategyKind>() {
                Ok(k) => Some(k),
                Err(message) => {
                    r.bad("search.strategy", message);
                    None
                }
            },
            None => None,
        };
        let budget = r
            .count(search_t, "search", "budget", 1, 10_000_000, true)
            .unwrap_or(0);
        let initial = r
            .count(search_t, "search", "initial", 1, 10_000_000, true)
            .unwrap_or(0);
        let batch = r
            .count(search_t, "search", "batch", 1, 10_000, true)
            .unwrap_or(1);
        let seed = r
            .count(search_t, "search", "seed", 0, i64::MAX as usize, true)
            .unwrap_or(0) as u64;
        let acquisition = acquisition(r, search_t);
        let end_slots = r
            .count(search_t, "search", "end_slots", 0, 2, false)
            .unwrap_or(0);
        let proposal = proposal(r, search_t, open_space);
        if open_space && strategy == Some(StrategyKind::Exhaustive) {
            r.bad(
                "search.strategy",
                "this space cannot be enumerated (per_slot_types = true or sector_symmetry = false): use strategy = \"surrogate\"",
            );
        }
        let hv_ref = match search_t.get("hypervolume_reference") {
            None => None,
            Some(_) => r.numbers(search_t, "search", "hypervolume_reference"),
        };
        if let Some(h) = &hv_ref
            && objectives.ok
            && h.len() != objectives.names.len()
        {
            r.bad(
                "search.hypervolume_reference",
                format!(
                    "has {} values for {} objectives",
                    h.len(),
                    objectives.names.len()
                ),
            );
        }
        let robustness_samples = r
            .count(search_t, "search", "robustness_samples", 0, 100_000, false)
            .unwrap_or(0);
        let robustness_spread = r
            .number(search_t, "search", "robustness_spread", false)
            .unwrap_or(0.1);
        if !(0.0..0.9).contains(&robustness_spread) {
            r.bad(
                "search.robustness_spread",
                format!(
                    "must be a fraction in [0, 0.9), got {}",
                    nice(robustness_spread)
                ),
            );
        }
        if strategy == Some(StrategyKind::Surrogate) && initial > budget && budget > 0 {
            r.bad(
                "search.initial",
                format!("initial sample {initial} exceeds the budget {budget}"),
            );
        }
        Some(SearchSpec {
            strategy: strategy?,
            budget,
            initial,
            batch,
            seed,
            acquisition,
            proposal,
            hypervolume_reference: hv_ref,
            end_slots,
            robustness_samples,
            robustness_spread,
        })
    }
}

/// `search.acquisition`, default ParEGO (an invalid one is reported and read as the default).
fn acquisition(r: &mut Reader, search_t: &toml::Table) -> Acquisition {
    let Some(name) = r.string(search_t, "search", "acquisition", false) else {
        return Acquisition::Parego;
    };
    [Acquisition::Parego, Acquisition::Ehvi]
        .into_iter()
        .find(|a| acquisition_tag(*a) == name)
        .unwrap_or_else(|| {
            r.bad(
                "search.acquisition",
                format!("must be \"parego\" or \"ehvi\", got \"{name}\""),
            );
            Acquisition::Parego
        })
}

/// `search.proposal`, default encoding for a space that cannot be enumerated, else list (an
/// invalid one is reported and read as the default; a list over an open space is reported).
fn proposal(r: &mut Reader, search_t: &toml::Table, open_space: bool) -> Proposal {
    let default = if open_space {
        Proposal::Encoding
    } else {
        Proposal::List
    };
    let Some(name) = r.string(search_t, "search", "proposal", false) else {
        return default;
    };
    let Some(proposal) = Proposal::ALL.into_iter().find(|p| p.tag() == name) else {
        r.bad(
            "search.proposal",
            format!("must be \"list\" or \"encoding\", got \"{name}\""),
        );
        return default;
    };
    if open_space && proposal == Proposal::List {
        r.bad(
            "search.proposal",
            "this space cannot be enumerated (per_slot_types = true or sector_symmetry = false): the surrogate must search its encoding (proposal = \"encoding\")",
        );
    }
    proposal
}

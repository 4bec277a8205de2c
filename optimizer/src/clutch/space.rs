//! The design space a study declares, enumerated as a finite, deterministic candidate list.
//!
//! Sector symmetry: a candidate chooses a pattern of long sprags for one sector (which of the
//! allowed slots hold which long type) and repeats it in every sector. With `all_layouts` every
//! pattern is a candidate; otherwise only the most uniform pattern per count. Named mixes of
//! the study are added as given; the baseline clutch is always the first candidate (it is the
//! reference every objective is compared with).
//!
//! Spaces that cannot be enumerated (`per_slot_types`: every long slot its own Δ on the grid;
//! `sector_symmetry = false`: every sector its own pattern) yield only the baseline and the
//! named mixes as candidates; the surrogate searches them through [`ClutchEncoding`], the
//! mixed-integer encoding (one variable per allowed slot: 0 = short, `j` = the `j`-th long
//! type by ascending Δ), which every space has.

use std::collections::HashMap;

use crate::rng::SplitMix64;
use crate::study::{SpragTypeSpec, Study};
use crate::surrogate::{Encoding, Point};

use super::design::{BASELINE, Design, gap_spread};

/// The size of a study's space in words: the length of its candidate list when the space can
/// be listed, else the number of designs it holds and the starting designs the surrogate's
/// encoding search begins from (the only candidates such a space lists).
/// `listed` is the length of [`candidates`] (the caller has the list already).
pub fn size_in_words(study: &Study, listed: usize) -> String {
    let encoding = ClutchEncoding::new(study);
    if encoding.enumerable() {
        format!("{listed} candidate designs")
    } else {
        format!(
            "{:.3e} designs, too many to list: the surrogate searches its encoding from {listed} starting designs",
            encoding.size()
        )
    }
}

/// A long type available to the space: its name and Δ (m).
#[derive(Debug, Clone, PartialEq)]
pub struct LongType {
    /// Type name (study name, or `d<µm>` for grid points without a name).
    pub name: String,
    /// Wedge difference (m).
    pub difference_m: f64,
}

/// The long types of a study's space: named types, plus unnamed grid points when the space
/// lists no types but declares a grid.
pub fn long_types(study: &Study) -> Vec<LongType> {
    let named = |n: &str| study.types.iter().find(|t| t.name == n);
    if !study.space.long_types.is_empty() {
        return study
            .space
            .long_types
            .iter()
            .filter_map(|n| named(n))
            .map(|t: &SpragTypeSpec| LongType {
                name: t.name.clone(),
                difference_m: t.difference_m,
            })
            .collect();
    }
    match &study.space.difference_grid {
        Some(g) => g
            .points()
            .into_iter()
            .filter(|d| *d > 0.0)
            .map(|d| {
                let existing = study
                    .types
                    .iter()
                    .find(|t| (t.difference_m - d).abs() < 1e-12);
                LongType {
                    name: existing
                        .map(|t| t.name.clone())
                        .unwrap_or_else(|| grid_type_name(d)),
                    difference_m: d,
                }
            })
            .collect(),
        None => Vec::new(),
    }
}

/// Name of an unnamed grid type: `d` + Δ in whole micrometres (`d13` for 0.013 mm).
pub fn grid_type_name(difference_m: f64) -> String {
    format!("d{}", (difference_m * 1e6).round() as i64)
}

/// Every k-subset of `items`, in lexicographic order.
fn subsets(items: &[usize], k: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    fn rec(
        items: &[usize],
        k: usize,
        start: usize,
        cur: &mut Vec<usize>,
        out: &mut Vec<Vec<usize>>,
    ) {
        if cur.len() == k {
            out.push(cur.clone());
            return;
        }
        for i in start..items.len() {
            cur.push(items[i]);
            rec(items, k, i + 1, cur, out);
            cur.pop();
        }
    }
    rec(items, k, 0, &mut cur, &mut out);
    out
}

/// Repeats a per-sector pattern of (type, slot-in-sector) in every sector.
fn repeat(study: &Study, pattern: &[(String, Vec<usize>)]) -> Design {
    let per = study.clutch.slots_per_sector();
    let assignments: Vec<(String, Vec<usize>)> = pattern
        .iter()
        .map(|(t, slots)| {
            let all = (0..study.clutch.sectors)
                .flat_map(|k| slots.iter().map(move |s| k * per + s))
                .collect();
            (t.clone(), all)
        })
        .collect();
    Design::from_assignments(study.clutch.sprag_count, &assignments)
}

/// The study's named mixes as designs.
pub fn named_designs(study: &Study) -> Vec<(String, Design)> {
    study
        .space
        .mixed
        .iter()
        .map(|m| (m.name.clone(), repeat(study, &m.slots)))
        .collect()
}

/// Global slot indices where long sprags may sit.
pub fn allowed_global_slots(study: &Study) -> Vec<usize> {
    let per = study.clutch.slots_per_sector();
    let mut v: Vec<usize> = (0..study.clutch.sectors)
        .flat_map(|k| study.space.allowed_slots.iter().map(move |s| k * per + s))
        .collect();
    v.sort_unstable();
    v
}

/// Whether the study's space can be listed (neither `per_slot_types` nor sector asymmetry).
pub fn enumerable(study: &Study) -> bool {
    study.space.sector_symmetry && !study.space.per_slot_types
}

/// All candidate designs of the study, deduplicated, in a deterministic order (baseline first).
/// For a space that cannot be enumerated ([`enumerable`]), only the baseline and the named
/// mixes: the surrogate searches the rest through [`ClutchEncoding`].
pub fn candidates(study: &Study) -> Vec<Design> {
    if !enumerable(study) {
        let mut out = vec![Design::baseline(study.clutch.sprag_count)];
        for (_, d) in named_designs(study) {
            if !out.contains(&d) {
                out.push(d);
            }
        }
        return out;
    }
    let types = long_types(study);
    let allowed = &study.space.allowed_slots;
    let per = study.clutch.slots_per_sector();
    let mut out = vec![Design::baseline(study.clutch.sprag_count)];
    let patterns_for = |c: usize| -> Vec<Vec<usize>> {
        if study.space.all_layouts {
            subsets(allowed, c)
        } else {
            // Most uniform over the whole ring, restricted to sector-symmetric patterns.
            let all = subsets(allowed, c);
            let best = all
                .iter()
                .map(|p| {
                    let d = repeat(study, &[("x".to_string(), p.clone())]);
                    (d.layout_gap_spread(), p.clone())
                })
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            best.map(|(_, p)| vec![p]).unwrap_or_default()
        }
    };
    for t in &types {
        for &c in &study.space.long_per_sector {
            for p in patterns_for(c) {
                out.push(repeat(study, &[(t.name.clone(), p)]));
            }
        }
    }
    if study.space.two_long_types {
        // Every pair of types, every assignment of the allowed slots to {short, first, second}
        // with both long types present and a total long count per sector in long_per_sector.
        for (i, a) in types.iter().enumerate() {
            for b in types.iter().skip(i + 1) {
                let k = allowed.len();
                let mut code = vec![0u8; k];
                loop {
                    let na = code.iter().filter(|&&c| c == 1).count();
                    let nb = code.iter().filter(|&&c| c == 2).count();
                    if na > 0 && nb > 0 && study.space.long_per_sector.contains(&(na + nb)) {
                        let sa: Vec<usize> = (0..k)
                            .filter(|&j| code[j] == 1)
                            .map(|j| allowed[j])
                            .collect();
                        let sb: Vec<usize> = (0..k)
                            .filter(|&j| code[j] == 2)
                            .map(|j| allowed[j])
                            .collect();
                        out.push(repeat(study, &[(a.name.clone(), sa), (b.name.clone(), sb)]));
                    }
                    // Next base-3 code.
                    let mut j = 0;
                    while j < k && code[j] == 2 {
                        code[j] = 0;
                        j += 1;
                    }
                    if j == k {
                        break;
                    }
                    code[j] += 1;
                }
            }
        }
    }
    for (_, d) in named_designs(study) {
        out.push(d);
    }
    let _ = per;
    let mut seen = std::collections::BTreeSet::new();
    out.retain(|d| seen.insert(d.clone()));
    out
}

/// True when `name` is the short type.
pub fn is_baseline(name: &str) -> bool {
    name == BASELINE
}

/// The study's space as a mixed-integer encoding (see the module docs).
///
/// Variables: with sector symmetry one per allowed slot of a sector (the pattern repeats), else
/// one per allowed slot of the ring (sector-major). Level 0 is the short sprag, level `j ≥ 1`
/// the `j`-th long type by ascending Δ. A point is valid when every sector holds a count of
/// long sprags listed in `long_per_sector` and, unless `per_slot_types`, at most one (two with
/// `two_long_types`) distinct long types. Features: the variables' Δ sorted in descending
/// order (relative to the largest Δ), then the layout's gap spread (relative to the slot
/// count): the first are blind to where a type sits, the last sees the layout.
#[derive(Debug, Clone)]
pub struct ClutchEncoding {
    sprag_count: usize,
    sectors: usize,
    per: usize,
    allowed: Vec<usize>,
    symmetric: bool,
    types: Vec<LongType>,
    level_of: HashMap<String, u16>,
    long_per_sector: Vec<usize>,
    max_types: Option<usize>,
    delta_max: f64,
    seeds: Vec<Design>,
    enumerable: bool,
}

impl ClutchEncoding {
    /// The encoding of a study's space.
    pub fn new(study: &Study) -> Self {
        let mut types = long_types(study);
        types.sort_by(|a, b| {
            a.difference_m
                .total_cmp(&b.difference_m)
                .then(a.name.cmp(&b.name))
        });
        let level_of = types
            .iter()
            .enumerate()
            .map(|(i, t)| (t.name.clone(), (i + 1) as u16))
            .collect();
        let mut allowed = study.space.allowed_slots.clone();
        allowed.sort_unstable();
        allowed.dedup();
        let mut seeds = vec![Design::baseline(study.clutch.sprag_count)];
        seeds.extend(named_designs(study).into_iter().map(|(_, d)| d));
        Self {
            sprag_count: study.clutch.sprag_count,
            sectors: study.clutch.sectors,
            per: study.clutch.slots_per_sector(),
            allowed,
            symmetric: study.space.sector_symmetry,
            delta_max: types
                .iter()
                .map(|t| t.difference_m)
                .fold(0.0, f64::max)
                .max(1e-9),
            types,
            level_of,
            long_per_sector: study.space.long_per_sector.clone(),
            max_types: if study.space.per_slot_types {
                None
            } else if study.space.two_long_types {
                Some(2)
            } else {
                Some(1)
            },
            seeds,
            enumerable: enumerable(study),
        }
    }

    fn vars(&self) -> usize {
        if self.symmetric {
            self.allowed.len()
        } else {
            self.allowed.len() * self.sectors
        }
    }

    /// Global slots of variable `v` (all sectors with symmetry).
    fn slots_of(&self, v: usize) -> Vec<usize> {
        let a = self.allowed.len();
        if self.symmetric {
            (0..self.sectors)
                .map(|k| k * self.per + self.allowed[v])
                .collect()
        } else {
            vec![(v / a) * self.per + self.allowed[v % a]]
        }
    }

    /// Long sprags per sector of a point.
    fn sector_counts(&self, x: &[u16]) -> Vec<usize> {
        let a = self.allowed.len();
        x.chunks(a.max(1))
            .map(|c| c.iter().filter(|&&v| v > 0).count())
            .collect()
    }

    /// Features of a point of a space without sector symmetry, where the count of long
    /// sprags ranges over the whole ring (3-12 on studies/asymmetric.toml). What a long sprag
    /// is and how long it is are kept apart, because they act apart: the long count and where
    /// the long sprags sit set the engagement (there, twelve long sprags of one type engage
    /// within 0.7 rad/s² and 0.25 ms of each other whichever type it is), and the Δ mix
    /// changes it less. With one sorted Δ list, as the symmetric spaces use, the step from
    /// short to the smallest Δ and the steps between types share a length-scale: the GP
    /// fitted a short one and saw the mixes of one layout as far apart (up to 20 rad/s²
    /// uncertain), and about half the model's simulations went to twelve-long mixes
    /// (docs/search-benchmarks.md, "Features for a ring without sector symmetry"). In order:
    /// - each variable's excess over the smallest long Δ, `(w − w_min)/(1 − w_min)` with
    ///   `w = Δ/Δmax` (0 when short), sorted descending;
    /// - the share of variables holding a long sprag;
    /// - the gap spread of the long slots, over the ring's slot count;
    /// - the layout of the long sprags, types ignored: each sector's long share (long
    ///   variables over its allowed slots), sorted descending, and the magnitudes of the first
    ///   three circular harmonics of the long mask round the ring, `|Σ_s u_s e^{i m 2π s/N}|
    ///   / N` (u = 1 on a long slot). Both are unchanged by turning the ring by a sector, as
    ///   the judged outcome is (a layout without sector symmetry is judged at its worst start
    ///   angle);
    /// - the share of the variables holding each long type, and the spread of `w` among the
    ///   long sprags (max − min): a mix of very different Δ engages in stages.
    fn ring_features(&self, x: &[u16], weights: &[f64]) -> Vec<f64> {
        let smallest = self
            .types
            .iter()
            .map(|t| t.difference_m / self.delta_max)
            .fold(f64::INFINITY, f64::min);
        let span = (1.0 - smallest).max(1e-12);
        let mut f: Vec<f64> = weights
            .iter()
            .map(|&w| if w > 0.0 { (w - smallest) / span } else { 0.0 })
            .collect();
        f.sort_by(|a, b| b.total_cmp(a));
        let mask: Vec<f64> = weights
            .iter()
            .map(|&w| if w > 0.0 { 1.0 } else { 0.0 })
            .collect();
        f.push(mask.iter().sum::<f64>() / mask.len().max(1) as f64);
        f.push(gap_spread(&self.long_slots(x), self.sprag_count) / self.sprag_count.max(1) as f64);
        f.extend(self.layout_features(&mask));
        let vars = x.len().max(1) as f64;
        f.extend(
            (1..=self.types.len() as u16)
                .map(|level| x.iter().filter(|&&l| l == level).count() as f64 / vars),
        );
        let long: Vec<f64> = weights.iter().copied().filter(|&w| w > 0.0).collect();
        let spread = long.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - long.iter().copied().fold(f64::INFINITY, f64::min);
        f.push(if long.is_empty() { 0.0 } else { spread });
        f
    }

    /// Each sector's share of `mask` (its sum over the sector's variables, divided by its
    /// allowed slots), sorted descending, then the magnitudes of the first three circular
    /// harmonics of `mask` round the ring. `mask` holds one value per variable.
    fn layout_features(&self, mask: &[f64]) -> Vec<f64> {
        let a = self.allowed.len().max(1);
        let mut loads: Vec<f64> = mask
            .chunks(a)
            .map(|c| c.iter().sum::<f64>() / a as f64)
            .collect();
        loads.sort_by(|p, q| q.total_cmp(p));
        let n = self.sprag_count.max(1) as f64;
        let slots: Vec<Vec<usize>> = (0..mask.len()).map(|v| self.slots_of(v)).collect();
        loads.extend((1..=3).map(|m| {
            let (mut re, mut im) = (0.0, 0.0);
            for (&u, slots_of_v) in mask.iter().zip(&slots) {
                for &s in slots_of_v {
                    let phase = std::f64::consts::TAU * (m * s) as f64 / n;
                    re += u * phase.cos();
                    im += u * phase.sin();
                }
            }
            re.hypot(im) / n
        }));
        loads
    }

    /// Global slots holding long sprags, ascending.
    fn long_slots(&self, x: &[u16]) -> Vec<usize> {
        let mut s: Vec<usize> = (0..x.len())
            .filter(|&v| x[v] > 0)
            .flat_map(|v| self.slots_of(v))
            .collect();
        s.sort_unstable();
        s
    }
}

impl Encoding<Design> for ClutchEncoding {
    fn levels(&self) -> Vec<u16> {
        vec![(self.types.len() + 1) as u16; self.vars()]
    }

    fn is_valid(&self, x: &[u16]) -> bool {
        if x.len() != self.vars() || x.iter().any(|&v| v as usize > self.types.len()) {
            return false;
        }
        if !self
            .sector_counts(x)
            .iter()
            .all(|c| self.long_per_sector.contains(c))
        {
            return false;
        }
        match self.max_types {
            None => true,
            Some(m) => {
                let mut t: Vec<u16> = x.iter().copied().filter(|&v| v > 0).collect();
                t.sort_unstable();
                t.dedup();
                t.len() <= m
            }
        }
    }

    fn decode(&self, x: &[u16]) -> Design {
        let mut d = Design::baseline(self.sprag_count);
        for (v, &l) in x.iter().enumerate() {
            if l > 0 {
                for s in self.slots_of(v) {
                    d.slot_types[s] = self.types[l as usize - 1].name.clone();
                }
            }
        }
        d
    }

    fn encode(&self, design: &Design) -> Option<Point> {
        if design.slot_types.len() != self.sprag_count {
            return None;
        }
        let level = |t: &String| -> Option<u16> {
            if is_baseline(t) {
                Some(0)
            } else {
                self.level_of.get(t).copied()
            }
        };
        let x: Point = (0..self.vars())
            .map(|v| level(&design.slot_types[self.slots_of(v)[0]]))
            .collect::<Option<_>>()?;
        // The point must reproduce the design exactly (no long sprag outside the allowed
        // slots, every sector alike under symmetry).
        (self.is_valid(&x) && self.decode(&x) == *design).then_some(x)
    }

    /// With sector symmetry: the variables' `Δ/Δmax` (0 when short), sorted descending, and
    /// the gap spread of the long slots over the ring's slot count. Without it:
    /// [`ring_features`](Self::ring_features).
    fn features(&self, x: &[u16]) -> Vec<f64> {
        let weights: Vec<f64> = x
            .iter()
            .map(|&l| {
                if l == 0 {
                    0.0
                } else {
                    self.types[l as usize - 1].difference_m / self.delta_max
                }
            })
            .collect();
        if !self.symmetric {
            return self.ring_features(x, &weights);
        }
        let mut f = weights;
        f.sort_by(|a, b| b.total_cmp(a));
        f.push(gap_spread(&self.long_slots(x), self.sprag_count) / self.sprag_count.max(1) as f64);
        f
    }

    fn enumerable(&self) -> bool {
        self.enumerable
    }

    fn size(&self) -> f64 {
        let a = self.allowed.len();
        let t = self.types.len() as f64;
        let choose = |n: usize, k: usize| -> f64 {
            (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
        };
        let per_sector: f64 = self
            .long_per_sector
            .iter()
            .filter(|&&c| c <= a)
            .map(|&c| {
                let layouts = choose(a, c);
                match self.max_types {
                    None => layouts * t.powi(c as i32),
                    Some(1) => layouts * t,
                    Some(_) => {
                        layouts * (t + t * (t - 1.0) / 2.0 * (2f64.powi(c as i32) - 2.0).max(0.0))
                    }
                }
            })
            .sum();
        if self.symmetric {
            per_sector
        } else {
            per_sector.powi(self.sectors as i32)
        }
    }

    fn seeds(&self) -> Vec<Point> {
        self.seeds.iter().filter_map(|d| self.encode(d)).collect()
    }

    fn sample(&self, rng: &mut SplitMix64) -> Option<Point> {
        let a = self.allowed.len();
        let t = self.types.len();
        if a == 0 || t == 0 || self.long_per_sector.is_empty() {
            return None;
        }
        let palette: Vec<u16> = match self.max_types {
            None => Vec::new(),
            Some(m) => {
                let mut all: Vec<u16> = (1..=t as u16).collect();
                rng.shuffle(&mut all);
                all.truncate(m.min(t));
                all
            }
        };
        let sectors = if self.symmetric { 1 } else { self.sectors };
        let mut x: Point = vec![0; a * sectors];
        for k in 0..sectors {
            let c = self.long_per_sector[rng.below(self.long_per_sector.len())];
            let mut idx: Vec<usize> = (0..a).collect();
            rng.shuffle(&mut idx);
            for &j in idx.iter().take(c.min(a)) {
                x[k * a + j] = if palette.is_empty() {
                    1 + rng.below(t) as u16
                } else {
                    palette[rng.below(palette.len())]
                };
            }
        }
        self.is_valid(&x).then_some(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surrogate::Encoding;

    fn load(file: &str) -> Study {
        crate::study::bundled_study(file)
    }

    #[test]
    fn encoding_of_an_enumerable_space_holds_exactly_its_candidates() {
        let study = load("extended.toml");
        let enc = ClutchEncoding::new(&study);
        assert!(enc.enumerable());
        let list = candidates(&study);
        // Every listed candidate but the baseline (no long sprag: outside long_per_sector)
        // encodes, and decodes back to itself.
        let mut encoded = 0usize;
        for d in &list {
            match enc.encode(d) {
                Some(x) => {
                    assert!(enc.is_valid(&x));
                    assert_eq!(&enc.decode(&x), d);
                    encoded += 1;
                }
                None => assert_eq!(d.long_count(), 0, "{d}"),
            }
        }
        assert_eq!(encoded, list.len() - 1);
        // The encoding's count matches the list (less the baseline).
        assert_eq!(enc.size().round() as usize, list.len() - 1);
        // Random points are valid, in the list, and never a third long type.
        let set: std::collections::HashSet<&Design> = list.iter().collect();
        let mut rng = SplitMix64::new(9);
        for _ in 0..300 {
            let x = enc.sample(&mut rng).unwrap();
            assert!(set.contains(&enc.decode(&x)));
            for n in enc.neighbours(&x) {
                assert!(set.contains(&enc.decode(&n)), "{:?}", enc.decode(&n));
            }
        }
    }

    #[test]
    fn open_spaces_list_only_their_named_designs_and_encode_the_rest() {
        let graded = load("graded.toml");
        assert!(!enumerable(&graded));
        let list = candidates(&graded);
        assert_eq!(list.len(), 1 + graded.space.mixed.len());
        let enc = ClutchEncoding::new(&graded);
        // 31^5 - 1 patterns (every slot short or one of 30 Δ, at least one long).
        assert_eq!(enc.size(), 31f64.powi(5) - 1.0);
        // The named mixes (three levels: short, B, D) are seeds of the search.
        assert_eq!(enc.seeds().len(), graded.space.mixed.len());
        let mut rng = SplitMix64::new(3);
        let many_types = (0..200)
            .filter_map(|_| enc.sample(&mut rng))
            .filter(|x| enc.decode(x).long_types().len() >= 3)
            .count();
        assert!(many_types > 0);

        let asym = load("asymmetric.toml");
        let enc = ClutchEncoding::new(&asym);
        assert_eq!(enc.levels().len(), 12);
        assert_eq!(enc.size(), 1295f64.powi(3));
        let mut rng = SplitMix64::new(5);
        let x = (0..100)
            .filter_map(|_| enc.sample(&mut rng))
            .find(|x| x[0..4] != x[4..8])
            .expect("a point whose sectors differ");
        let d = enc.decode(&x);
        assert_eq!(enc.encode(&d), Some(x.clone()));
        // Slot 0 of every sector stays short; a sector without a long sprag is invalid.
        assert!((0..3).all(|k| d.slot_types[k * 5] == BASELINE));
        let mut empty = x.clone();
        empty[0..4].fill(0);
        assert!(!enc.is_valid(&empty));
    }

    #[test]
    fn ring_features_keep_the_long_layout_apart_from_the_types() {
        let enc = ClutchEncoding::new(&load("asymmetric.toml"));
        // Levels 1-5 are A-E by Δ. Features 0-11: excess over A's Δ, sorted; 12: long
        // share; 13: gap spread; 14-16: sector long shares; 17-19: harmonics of the mask.
        let layout = 12..20;
        let all_a = vec![1u16; 12];
        let all_e = vec![5u16; 12];
        let mix: Vec<u16> = (0..12).map(|v| 1 + (v % 5) as u16).collect();
        let (fa, fe, fm) = (
            enc.features(&all_a),
            enc.features(&all_e),
            enc.features(&mix),
        );
        // The same long slots give the same layout features whatever the types.
        assert_eq!(fa[layout.clone()], fe[layout.clone()]);
        assert_eq!(fa[layout.clone()], fm[layout.clone()]);
        // The smallest type has no excess, the largest the whole span.
        assert!(fa[..12].iter().all(|&v| v == 0.0));
        assert!(fe[..12].iter().all(|&v| v == 1.0));
        // Making one A short changes the long share and the layout, not the excess list.
        let mut fewer = all_a.clone();
        fewer[3] = 0;
        let ff = enc.features(&fewer);
        assert_eq!(ff[..12], fa[..12]);
        assert!((fa[12] - ff[12] - 1.0 / 12.0).abs() < 1e-12);
        assert_ne!(ff[13..20], fa[13..20]);
        // Turning the ring by a sector leaves every feature unchanged.
        let mut rng = SplitMix64::new(11);
        for _ in 0..50 {
            let x = enc.sample(&mut rng).unwrap();
            let turned: Vec<u16> = x[4..].iter().chain(&x[..4]).copied().collect();
            let (f, g) = (enc.features(&x), enc.features(&turned));
            assert_eq!(f.len(), g.len());
            assert!(
                f.iter().zip(&g).all(|(a, b)| (a - b).abs() < 1e-12),
                "{x:?}"
            );
        }
    }
}

//! Mixed-integer encodings of design spaces too large to list, and the maximiser that finds
//! the design an acquisition likes best without scoring the whole space.
//!
//! An [`Encoding`] describes a space as a vector of small integers (one per variable: a slot's
//! sprag type, a Δ step on the grid, …), says which vectors lie in the declared space
//! ([`is_valid`](Encoding::is_valid)), draws valid points at random, lists a point's
//! neighbours and maps points to designs and to surrogate features. Nothing here knows about
//! clutches.
//!
//! [`Maximiser`] optimises an acquisition over an encoding: it scores a seeded random pool plus
//! the neighbours of the incumbents (the points the search already knows are good), then
//! climbs from the best few of them by best-improvement over the neighbours until no neighbour
//! is better. The number of points scored is bounded by its settings, not by the size of the
//! space, so memory and time grow with the evaluations, never with the space.

use std::collections::HashSet;

use crate::rng::SplitMix64;

/// An encoded design: one level per variable.
pub type Point = Vec<u16>;

/// A design space as a mixed-integer encoding (see the module docs).
///
/// Implementations must be deterministic: the same point always decodes to the same design
/// and has the same features and neighbours in the same order.
pub trait Encoding<D>: Send + Sync {
    /// Number of levels of every variable (variable `i` takes `0..levels()[i]`).
    fn levels(&self) -> Vec<u16>;

    /// Whether a point lies in the declared space.
    fn is_valid(&self, x: &[u16]) -> bool;

    /// The design of a (valid) point.
    fn decode(&self, x: &[u16]) -> D;

    /// The point of a design, `None` if the design is not in the space.
    fn encode(&self, design: &D) -> Option<Point>;

    /// Numeric features of a point for the surrogate (fixed length, roughly in `[0, 1]`).
    fn features(&self, x: &[u16]) -> Vec<f64>;

    /// Whether the space is small enough that the caller's candidate list holds all of it
    /// (exhaustive search possible); `false` for spaces that cannot be enumerated.
    fn enumerable(&self) -> bool;

    /// Approximate number of designs in the space (for messages).
    fn size(&self) -> f64;

    /// Points the space names explicitly (e.g. a baseline), evaluated first; default none.
    fn seeds(&self) -> Vec<Point> {
        Vec::new()
    }

    /// A seeded random valid point; `None` if none was found. Default: uniform levels, up to
    /// 1000 tries (override for spaces where valid points are rare).
    fn sample(&self, rng: &mut SplitMix64) -> Option<Point> {
        let levels = self.levels();
        for _ in 0..1000 {
            let x: Point = levels
                .iter()
                .map(|&l| rng.below(l.max(1) as usize) as u16)
                .collect();
            if self.is_valid(&x) {
                return Some(x);
            }
        }
        None
    }

    /// The valid neighbours of a point, in a fixed order. Default moves: each variable one and
    /// three levels up and down, to 0 and to every level another variable holds; every swap of
    /// two variables with different levels; every occurrence of a non-zero level one up or down
    /// together (a change of type that keeps the layout).
    fn neighbours(&self, x: &[u16]) -> Vec<Point> {
        let levels = self.levels();
        let mut out: Vec<Point> = Vec::new();
        let mut seen: HashSet<Point> = HashSet::new();
        seen.insert(x.to_vec());
        let mut push = |p: Point, out: &mut Vec<Point>| {
            if self.is_valid(&p) && seen.insert(p.clone()) {
                out.push(p);
            }
        };
        let mut present: Vec<u16> = x.to_vec();
        present.sort_unstable();
        present.dedup();
        for i in 0..x.len() {
            let top = levels[i] as i64;
            let mut targets: Vec<i64> = vec![0];
            for d in [-3i64, -1, 1, 3] {
                targets.push(x[i] as i64 + d);
            }
            targets.extend(present.iter().map(|&v| v as i64));
            for t in targets {
                if (0..top).contains(&t) && t != x[i] as i64 {
                    let mut p = x.to_vec();
                    p[i] = t as u16;
                    push(p, &mut out);
                }
            }
        }
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                if x[i] != x[j] {
                    let mut p = x.to_vec();
                    p.swap(i, j);
                    push(p, &mut out);
                }
            }
        }
        for &v in present.iter().filter(|&&v| v > 0) {
            for d in [-1i64, 1] {
                let w = v as i64 + d;
                if w > 0
                    && x.iter()
                        .zip(&levels)
                        .all(|(&xi, &l)| xi != v || w < l as i64)
                {
                    let p: Point = x
                        .iter()
                        .map(|&xi| if xi == v { w as u16 } else { xi })
                        .collect();
                    push(p, &mut out);
                }
            }
        }
        out
    }
}

/// Settings of the acquisition maximiser (documented defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Maximiser {
    /// Hill climbs, from the best points of the pool. Default 6.
    pub starts: usize,
    /// Steps per hill climb. Default 12.
    pub max_steps: usize,
}

impl Default for Maximiser {
    fn default() -> Self {
        Self {
            starts: 6,
            max_steps: 12,
        }
    }
}

impl Maximiser {
    /// The best point found and its score: `pool` (e.g. seeded random points) and the
    /// neighbours of `incumbents` are scored, then hill climbs start from the best of them.
    /// Points for which `excluded` is true are never returned or scored. `score` scores a
    /// batch of points (pure: the same points give the same scores, so a caller may score in
    /// parallel and memoise). Ties go to the point met first.
    pub fn maximise<D, E: Encoding<D> + ?Sized>(
        &self,
        encoding: &E,
        pool: &[Point],
        incumbents: &[Point],
        excluded: &dyn Fn(&[u16]) -> bool,
        score: &mut dyn FnMut(&[Point]) -> Vec<f64>,
    ) -> Option<(f64, Point)> {
        let mut seen: HashSet<Point> = HashSet::new();
        let mut first: Vec<Point> = Vec::new();
        let keep = |p: &Point, seen: &mut HashSet<Point>, out: &mut Vec<Point>| {
            if !excluded(p) && seen.insert(p.clone()) {
                out.push(p.clone());
            }
        };
        for p in pool {
            keep(p, &mut seen, &mut first);
        }
        for inc in incumbents {
            keep(inc, &mut seen, &mut first);
            for p in encoding.neighbours(inc) {
                keep(&p, &mut seen, &mut first);
            }
        }
        if first.is_empty() {
            return None;
        }
        let scores = score(&first);
        let mut order: Vec<usize> = (0..first.len()).collect();
        order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
        let mut best: Option<(f64, Point)> = None;
        let better =
            |v: f64, best: &Option<(f64, Point)>| best.as_ref().is_none_or(|(b, _)| v > *b);
        for &i in &order[..self.starts.min(order.len())] {
            let (mut cur_v, mut cur) = (scores[i], first[i].clone());
            for _ in 0..self.max_steps {
                let nb: Vec<Point> = encoding
                    .neighbours(&cur)
                    .into_iter()
                    .filter(|p| !excluded(p))
                    .collect();
                if nb.is_empty() {
                    break;
                }
                let s = score(&nb);
                let mut step: Option<(f64, usize)> = None;
                for (j, &v) in s.iter().enumerate() {
                    if v > cur_v && step.is_none_or(|(b, _)| v > b) {
                        step = Some((v, j));
                    }
                }
                match step {
                    Some((v, j)) => {
                        cur_v = v;
                        cur = nb[j].clone();
                    }
                    None => break,
                }
            }
            if better(cur_v, &best) {
                best = Some((cur_v, cur));
            }
        }
        // The pool's best is a start, so `best` is at least as good as every pooled point.
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four variables of 20 levels; valid when at most three are non-zero.
    struct Toy;

    impl Encoding<Vec<u16>> for Toy {
        fn levels(&self) -> Vec<u16> {
            vec![20; 4]
        }
        fn is_valid(&self, x: &[u16]) -> bool {
            x.len() == 4 && x.iter().all(|&v| v < 20) && x.iter().filter(|&&v| v > 0).count() <= 3
        }
        fn decode(&self, x: &[u16]) -> Vec<u16> {
            x.to_vec()
        }
        fn encode(&self, d: &Vec<u16>) -> Option<Point> {
            self.is_valid(d).then(|| d.clone())
        }
        fn features(&self, x: &[u16]) -> Vec<f64> {
            x.iter().map(|&v| v as f64 / 19.0).collect()
        }
        fn enumerable(&self) -> bool {
            false
        }
        fn size(&self) -> f64 {
            20f64.powi(4)
        }
    }

    #[test]
    fn neighbours_are_valid_distinct_and_exclude_the_point() {
        let x = vec![3, 0, 7, 7];
        let nb = Toy.neighbours(&x);
        assert!(!nb.is_empty());
        assert!(nb.iter().all(|p| Toy.is_valid(p) && p != &x));
        let set: HashSet<_> = nb.iter().cloned().collect();
        assert_eq!(set.len(), nb.len());
        // A swap, a relabel of both 7s, and no fourth long variable.
        assert!(set.contains(&vec![0, 3, 7, 7]));
        assert!(set.contains(&vec![3, 0, 8, 8]));
        assert!(!set.contains(&vec![3, 1, 7, 7]));
    }

    #[test]
    fn maximiser_finds_the_optimum_of_a_smooth_score_without_listing_the_space() {
        // Peak at (12, 0, 5, 17); the space has 160 000 points.
        let target = [12.0, 0.0, 5.0, 17.0];
        // Minus the squared distance to the target.
        let closeness = |pts: &[Point]| -> Vec<f64> {
            pts.iter()
                .map(|p| {
                    -p.iter()
                        .zip(&target)
                        .map(|(&v, t)| (v as f64 - t).powi(2))
                        .sum::<f64>()
                })
                .collect()
        };
        let mut scored = 0usize;
        let mut score = |pts: &[Point]| {
            scored += pts.len();
            closeness(pts)
        };
        let mut rng = SplitMix64::new(4);
        let pool: Vec<Point> = (0..50).filter_map(|_| Toy.sample(&mut rng)).collect();
        let (v, p) = Maximiser::default()
            .maximise(&Toy, &pool, &[], &|_| false, &mut score)
            .unwrap();
        assert_eq!(p, vec![12, 0, 5, 17]);
        assert_eq!(v, 0.0);
        assert!(scored < 20_000, "scored {scored}");
        // Excluding the optimum gives the best of the rest, never the excluded point.
        let (v2, p2) = Maximiser::default()
            .maximise(&Toy, &pool, &[], &|q| q == [12, 0, 5, 17], &mut |pts| {
                closeness(pts)
            })
            .unwrap();
        assert_ne!(p2, vec![12, 0, 5, 17]);
        assert_eq!(v2, -1.0);
        // Everything excluded: nothing.
        assert!(
            Maximiser::default()
                .maximise(&Toy, &pool, &[], &|_| true, &mut |p| vec![0.0; p.len()])
                .is_none()
        );
    }
}

//! Pareto dominance, constrained non-dominated sorting, crowding distance and hypervolume.
//!
//! All objectives are minimised. Constraint handling follows Deb's rules: a feasible design
//! ranks before every infeasible one; infeasible designs with objectives are ordered by total
//! constraint violation, and failed or screened designs (no objectives) come last. Only
//! feasible designs can be on the front ([`Ranking::front`]).
//!
//! Hypervolume: [`hypervolume`] is exact in any dimension: a sweep in 2-D (`O(n log n)`) and
//! recursive slicing (HSO) above that, `O(n^(k-1))`, meant for the small fronts of this tool
//! (tens of points, two or three objectives). Points that do not strictly dominate the
//! reference point contribute nothing.

use serde::{Deserialize, Serialize};

use crate::problem::Outcome;

/// Errors of the Pareto tools.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParetoError {
    /// A point or reference point has the wrong number of objectives.
    #[error("point has {got} objectives, expected {expected}")]
    Dimension {
        /// Expected count.
        expected: usize,
        /// Actual count.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where.
        what: &'static str,
    },
    /// No point to derive a reference point from.
    #[error("cannot derive a reference point from an empty set")]
    Empty,
}

/// `a` dominates `b`: no worse in every objective and better in at least one.
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        better |= x < y;
    }
    better
}

/// Non-dominated sort of `points`; returns the fronts, each a list of indices in ascending
/// order. Every index appears in exactly one front.
///
/// Memory is `O(n)` (Deb's fast sort keeps every dominance pair, ~n²/2 of them, which does not
/// fit for tens of thousands of designs). Points are taken in lexicographic order, so every
/// dominator of a point comes before it, and a point's front is one past the deepest front of
/// its dominators. Two objectives: each front keeps its smallest second objective so far
/// (non-decreasing from front to front), and a binary search finds the first front that does
/// not dominate the point, `O(n log n)`. More objectives: the dominators are found by a scan
/// of the earlier points, `O(n²)` time.
pub fn non_dominated_sort(points: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let n = points.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        points[a]
            .iter()
            .zip(&points[b])
            .map(|(x, y)| x.total_cmp(y))
            .find(|c| c.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    let mut rank = vec![0usize; n];
    let mut fronts: Vec<Vec<usize>> = Vec::new();
    if points.first().is_some_and(|p| p.len() == 2) {
        // tails[r] = (smallest f2 in front r, smallest f1 among the members with that f2).
        let mut tails: Vec<(f64, f64)> = Vec::new();
        for &i in &order {
            let (f1, f2) = (points[i][0], points[i][1]);
            // Front r dominates i iff a member has f2 < f2_i, or f2 = f2_i with f1 < f1_i
            // (every earlier member has f1 ≤ f1_i); monotone in r, so binary search.
            let r = tails.partition_point(|&(t2, t1)| t2 < f2 || (t2 == f2 && t1 < f1));
            if r == tails.len() {
                tails.push((f2, f1));
                fronts.push(Vec::new());
            } else if f2 < tails[r].0 {
                tails[r] = (f2, f1);
            }
            rank[i] = r;
            fronts[r].push(i);
        }
    } else {
        for (pos, &i) in order.iter().enumerate() {
            let r = order[..pos]
                .iter()
                .filter(|&&j| dominates(&points[j], &points[i]))
                .map(|&j| rank[j] + 1)
                .max()
                .unwrap_or(0);
            rank[i] = r;
            if r == fronts.len() {
                fronts.push(Vec::new());
            }
            fronts[r].push(i);
        }
    }
    for f in &mut fronts {
        f.sort_unstable();
    }
    fronts
}

/// Indices (ascending) of the non-dominated points.
pub fn pareto_front(points: &[Vec<f64>]) -> Vec<usize> {
    non_dominated_sort(points)
        .into_iter()
        .next()
        .unwrap_or_default()
}

/// Indices (ascending) of the designs within `eps` (relative, in every objective) of some member
/// of `front` (indices into `objectives`; `None` = no objectives, never in the pool): the
/// ε-approximate Pareto set a tolerant rule chooses from. Differences below the tolerance are
/// treated as indistinguishable, so a design marginally dominated by a front member stays a
/// candidate; with `eps = 0` this is the front itself (a design no worse than a non-dominated one
/// in every objective has the same objectives).
pub fn near_front(objectives: &[Option<Vec<f64>>], front: &[usize], eps: f64) -> Vec<usize> {
    (0..objectives.len())
        .filter(|&i| {
            let Some(x) = &objectives[i] else {
                return false;
            };
            front.iter().any(|&f| {
                objectives[f]
                    .as_ref()
                    .is_some_and(|fv| x.iter().zip(fv).all(|(xj, fj)| *xj <= fj + eps * fj.abs()))
            })
        })
        .collect()
}

/// NSGA-II crowding distance of each member of one front (indices into `points`); boundary
/// points get `f64::INFINITY`. Returned in the order of `front`.
#[allow(clippy::needless_range_loop)] // `obj` indexes every point of the front
pub fn crowding_distance(points: &[Vec<f64>], front: &[usize]) -> Vec<f64> {
    let m = front.len();
    let mut dist = vec![0.0; m];
    if m <= 2 {
        return vec![f64::INFINITY; m];
    }
    let k = points[front[0]].len();
    for obj in 0..k {
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&a, &b| {
            points[front[a]][obj]
                .total_cmp(&points[front[b]][obj])
                .then(a.cmp(&b))
        });
        let lo = points[front[order[0]]][obj];
        let hi = points[front[order[m - 1]]][obj];
        dist[order[0]] = f64::INFINITY;
        dist[order[m - 1]] = f64::INFINITY;
        let range = hi - lo;
        if range <= 0.0 {
            continue;
        }
        for w in 1..m - 1 {
            let prev = points[front[order[w - 1]]][obj];
            let next = points[front[order[w + 1]]][obj];
            dist[order[w]] += (next - prev) / range;
        }
    }
    dist
}

/// Rank information for a set of outcomes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ranking {
    /// Rank of each outcome (0 = best). Feasible designs take ranks `0..feasible_fronts`;
    /// infeasible designs with objectives follow in order of total violation (equal violations
    /// share a rank); designs without objectives (failed, screened) share the last rank.
    pub rank: Vec<usize>,
    /// Crowding distance of each outcome within its rank (infinite at a front's boundary;
    /// 0 for infeasible designs).
    pub crowding: Vec<f64>,
    /// Fronts of feasible designs, best first, indices ascending.
    pub feasible_fronts: Vec<Vec<usize>>,
}

impl Ranking {
    /// The first front (indices of feasible non-dominated outcomes); empty when nothing is
    /// feasible.
    pub fn front(&self) -> &[usize] {
        self.feasible_fronts.first().map_or(&[], Vec::as_slice)
    }
}

/// Constrained ranking of outcomes (Deb's rules, see the module docs).
pub fn rank_outcomes(outcomes: &[&Outcome]) -> Ranking {
    let n = outcomes.len();
    let feasible: Vec<usize> = (0..n).filter(|&i| outcomes[i].is_feasible()).collect();
    let points: Vec<Vec<f64>> = feasible
        .iter()
        .map(|&i| outcomes[i].objectives.clone().unwrap_or_default())
        .collect();
    let local_fronts = non_dominated_sort(&points);
    let mut rank = vec![0usize; n];
    let mut crowding = vec![0.0; n];
    let mut feasible_fronts = Vec::with_capacity(local_fronts.len());
    for (r, front) in local_fronts.iter().enumerate() {
        let cd = crowding_distance(&points, front);
        let mut global: Vec<usize> = front.iter().map(|&l| feasible[l]).collect();
        for (&l, d) in front.iter().zip(cd) {
            rank[feasible[l]] = r;
            crowding[feasible[l]] = d;
        }
        global.sort_unstable();
        feasible_fronts.push(global);
    }
    let mut next = local_fronts.len();
    let mut infeasible: Vec<(f64, usize)> = (0..n)
        .filter(|&i| !outcomes[i].is_feasible() && outcomes[i].objectives.is_some())
        .map(|i| (outcomes[i].total_violation(), i))
        .collect();
    infeasible.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut last_violation = None;
    for (v, i) in infeasible {
        if last_violation.is_some_and(|lv| lv != v) {
            next += 1;
        }
        last_violation = Some(v);
        rank[i] = next;
    }
    if last_violation.is_some() {
        next += 1;
    }
    for (i, o) in outcomes.iter().enumerate() {
        if o.objectives.is_none() {
            rank[i] = next;
        }
    }
    Ranking {
        rank,
        crowding,
        feasible_fronts,
    }
}

/// A hypervolume reference point (one finite value per objective; the region counted is
/// between the front and this point).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ReferencePoint(Vec<f64>);

impl ReferencePoint {
    /// Relative margin used by [`from_points`](Self::from_points).
    pub const DEFAULT_MARGIN: f64 = 0.1;

    /// A reference point from explicit values (e.g. declared in the study).
    pub fn new(values: Vec<f64>) -> Result<Self, ParetoError> {
        if values.iter().any(|v| !v.is_finite()) {
            return Err(ParetoError::NonFinite {
                what: "reference point",
            });
        }
        Ok(Self(values))
    }

    /// Derives a reference point from a set of (feasible) points: per objective, the worst value
    /// `w` plus `margin · max(|w|, w − b)` where `b` is the best value; for positive objectives
    /// whose spread is below their magnitude this is `w · (1 + margin)` (the usual "worst × 1.1"
    /// with the default margin). If that offset is zero (all values 0), 1 is added instead.
    pub fn from_points(points: &[Vec<f64>], margin: f64) -> Result<Self, ParetoError> {
        let first = points.first().ok_or(ParetoError::Empty)?;
        let k = first.len();
        let mut values = Vec::with_capacity(k);
        for obj in 0..k {
            let mut best = f64::INFINITY;
            let mut worst = f64::NEG_INFINITY;
            for p in points {
                if p.len() != k {
                    return Err(ParetoError::Dimension {
                        expected: k,
                        got: p.len(),
                    });
                }
                best = best.min(p[obj]);
                worst = worst.max(p[obj]);
            }
            let offset = margin * worst.abs().max(worst - best);
            values.push(if offset > 0.0 {
                worst + offset
            } else {
                worst + 1.0
            });
        }
        Self::new(values)
    }

    /// The values.
    pub fn values(&self) -> &[f64] {
        &self.0
    }

    /// Number of objectives.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether it has no objectives.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Exact hypervolume dominated by `points` and bounded by `reference` (minimisation).
pub fn hypervolume(points: &[Vec<f64>], reference: &ReferencePoint) -> Result<f64, ParetoError> {
    let k = reference.len();
    let r = reference.values();
    let mut inside = Vec::with_capacity(points.len());
    for p in points {
        if p.len() != k {
            return Err(ParetoError::Dimension {
                expected: k,
                got: p.len(),
            });
        }
        if p.iter().any(|v| !v.is_finite()) {
            return Err(ParetoError::NonFinite { what: "point" });
        }
        if p.iter().zip(r).all(|(x, y)| x < y) {
            inside.push(p.clone());
        }
    }
    Ok(match k {
        0 => 0.0,
        1 => inside.iter().map(|p| r[0] - p[0]).fold(0.0, f64::max),
        _ => hv_recursive(inside, r),
    })
}

/// Exact 2-D hypervolume of points that all strictly dominate `r`.
fn hv_2d(mut pts: Vec<Vec<f64>>, r: &[f64]) -> f64 {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut area = 0.0;
    let mut best_y = r[1];
    for p in &pts {
        if p[1] < best_y {
            area += (r[0] - p[0]) * (best_y - p[1]);
            best_y = p[1];
        }
    }
    area
}

/// HSO: slice along the last objective; each slab's cross-section is the (k−1)-D hypervolume of
/// the points below it.
fn hv_recursive(mut pts: Vec<Vec<f64>>, r: &[f64]) -> f64 {
    let k = r.len();
    if pts.is_empty() {
        return 0.0;
    }
    if k == 2 {
        return hv_2d(pts, r);
    }
    pts.sort_by(|a, b| a[k - 1].total_cmp(&b[k - 1]));
    let mut volume = 0.0;
    for i in 0..pts.len() {
        let top = if i + 1 < pts.len() {
            pts[i + 1][k - 1]
        } else {
            r[k - 1]
        };
        let depth = top - pts[i][k - 1];
        if depth <= 0.0 {
            continue;
        }
        let slice: Vec<Vec<f64>> = pts[..=i].iter().map(|p| p[..k - 1].to_vec()).collect();
        let front: Vec<Vec<f64>> = pareto_front(&slice)
            .into_iter()
            .map(|j| slice[j].clone())
            .collect();
        volume += depth * hv_recursive(front, &r[..k - 1]);
    }
    volume
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::ConstraintMargin;
    use proptest::prelude::*;

    fn rp(v: &[f64]) -> ReferencePoint {
        ReferencePoint::new(v.to_vec()).unwrap()
    }

    #[test]
    fn near_front_is_the_front_at_zero_and_widens_with_eps() {
        let objs = vec![
            Some(vec![1.0, 4.0]),
            Some(vec![1.01, 4.01]), // dominated, within 1 % of the first
            Some(vec![4.0, 1.0]),
            None,
            Some(vec![2.0, 5.0]), // dominated, far
        ];
        let points: Vec<Vec<f64>> = objs.iter().flatten().cloned().collect();
        let front: Vec<usize> = pareto_front(&points)
            .into_iter()
            .map(|k| [0, 1, 2, 4][k])
            .collect();
        assert_eq!(front, vec![0, 2]);
        assert_eq!(near_front(&objs, &front, 0.0), vec![0, 2]);
        assert_eq!(near_front(&objs, &front, 0.02), vec![0, 1, 2]);
        assert_eq!(near_front(&objs, &front, 1.0), vec![0, 1, 2, 4]);
    }

    #[test]
    fn dominance() {
        assert!(dominates(&[1.0, 2.0], &[1.0, 3.0]));
        assert!(!dominates(&[1.0, 2.0], &[1.0, 2.0]));
        assert!(!dominates(&[1.0, 3.0], &[2.0, 2.0]));
    }

    #[test]
    fn sort_into_fronts() {
        let pts = vec![
            vec![1.0, 5.0],
            vec![2.0, 2.0],
            vec![5.0, 1.0],
            vec![3.0, 3.0],
            vec![6.0, 6.0],
            vec![2.0, 2.0],
        ];
        let fronts = non_dominated_sort(&pts);
        assert_eq!(fronts, vec![vec![0, 1, 2, 5], vec![3], vec![4]]);
        assert_eq!(pareto_front(&pts), vec![0, 1, 2, 5]);
        let cd = crowding_distance(&pts, &fronts[0]);
        assert!(cd[0].is_infinite() && cd[2].is_infinite());
        assert!(cd[1].is_finite());
    }

    #[test]
    fn constrained_ranking() {
        let ok = |a: f64, b: f64| Outcome::new(vec![a, b], vec![ConstraintMargin::new("c", 1.0)]);
        let bad = |a: f64, m: f64| Outcome::new(vec![a, a], vec![ConstraintMargin::new("c", m)]);
        let outcomes = [
            ok(1.0, 2.0),
            bad(0.0, -0.5), // dominates everything but infeasible
            ok(2.0, 1.0),
            Outcome::failed(crate::problem::FailureKind::NoValue, "x"),
            ok(3.0, 3.0),
            bad(0.0, -0.1),
        ];
        let refs: Vec<&Outcome> = outcomes.iter().collect();
        let r = rank_outcomes(&refs);
        assert_eq!(r.front(), &[0, 2]);
        assert_eq!(r.rank, vec![0, 3, 0, 4, 1, 2]);
        let none = rank_outcomes(&[&outcomes[1], &outcomes[3]]);
        assert!(none.front().is_empty());
    }

    #[test]
    fn hypervolume_2d_by_hand() {
        let pts = vec![
            vec![1.0, 3.0],
            vec![2.0, 2.0],
            vec![3.0, 1.0],
            vec![3.5, 3.5],
        ];
        // Staircase under (4, 4): 3·1 + 2·1 + 1·1 = 6.
        assert_eq!(hypervolume(&pts, &rp(&[4.0, 4.0])).unwrap(), 6.0);
        // A point outside the reference box contributes nothing.
        assert_eq!(
            hypervolume(&[vec![5.0, 0.0]], &rp(&[4.0, 4.0])).unwrap(),
            0.0
        );
        assert!(hypervolume(&[vec![1.0]], &rp(&[4.0, 4.0])).is_err());
    }

    #[test]
    fn hypervolume_3d_by_hand() {
        // Two unit-overlapping boxes: [0,2]^3 ∪ ([1,2]x[1,2]x... ) against reference (2,2,2).
        let pts = vec![vec![0.0, 1.0, 1.0], vec![1.0, 0.0, 0.0]];
        // Box A = 2·1·1 = 2, box B = 1·2·2 = 4, overlap = [1,2]x[1,2]x[1,2] = 1 → 5.
        assert_eq!(hypervolume(&pts, &rp(&[2.0, 2.0, 2.0])).unwrap(), 5.0);
        // A single point: product of its box sides.
        assert_eq!(
            hypervolume(&[vec![0.5, 0.5, 0.5, 0.5]], &rp(&[1.0; 4])).unwrap(),
            0.0625
        );
    }

    #[test]
    fn reference_point_rule() {
        let pts = vec![vec![10.0, 1.0], vec![20.0, 0.5]];
        let r = ReferencePoint::from_points(&pts, 0.1).unwrap();
        assert_eq!(r.values(), &[22.0, 1.1]);
        let zero = ReferencePoint::from_points(&[vec![0.0]], 0.1).unwrap();
        assert_eq!(zero.values(), &[1.0]);
        let neg = ReferencePoint::from_points(&[vec![-1.0], vec![-3.0]], 0.1).unwrap();
        assert!(neg.values()[0] > -1.0);
        assert!(ReferencePoint::from_points(&[], 0.1).is_err());
        assert!(ReferencePoint::new(vec![f64::NAN]).is_err());
    }

    fn point_set(k: usize) -> impl Strategy<Value = Vec<Vec<f64>>> {
        prop::collection::vec(prop::collection::vec(0u8..20, k), 1..25).prop_map(|v| {
            v.into_iter()
                .map(|p| p.into_iter().map(f64::from).collect())
                .collect()
        })
    }

    proptest! {
        #[test]
        fn sort_matches_peeling_by_definition(pts in point_set(2), pts3 in point_set(3)) {
            // Reference: repeatedly remove the points no remaining point dominates.
            fn peel(pts: &[Vec<f64>]) -> Vec<Vec<usize>> {
                let mut left: Vec<usize> = (0..pts.len()).collect();
                let mut fronts = Vec::new();
                while !left.is_empty() {
                    let front: Vec<usize> = left
                        .iter()
                        .copied()
                        .filter(|&i| !left.iter().any(|&j| dominates(&pts[j], &pts[i])))
                        .collect();
                    left.retain(|i| !front.contains(i));
                    fronts.push(front);
                }
                fronts
            }
            prop_assert_eq!(non_dominated_sort(&pts), peel(&pts));
            prop_assert_eq!(non_dominated_sort(&pts3), peel(&pts3));
        }

        #[test]
        fn front_is_non_dominated_and_dominates_the_rest(pts in point_set(2)) {
            let front = pareto_front(&pts);
            for &i in &front {
                prop_assert!(!pts.iter().any(|q| dominates(q, &pts[i])));
            }
            for i in (0..pts.len()).filter(|i| !front.contains(i)) {
                prop_assert!(front.iter().any(|&f| dominates(&pts[f], &pts[i])));
            }
            prop_assert_eq!(&non_dominated_sort(&pts)[0], &front);
        }

        #[test]
        fn constrained_front_only_feasible(pts in point_set(2), flags in prop::collection::vec(0u8..3, 25)) {
            let outcomes: Vec<Outcome> = pts.iter().zip(&flags).map(|(p, f)| match f {
                0 => Outcome::new(p.clone(), vec![ConstraintMargin::new("c", 0.5)]),
                1 => Outcome::new(p.clone(), vec![ConstraintMargin::new("c", -0.5)]),
                _ => Outcome::failed(crate::problem::FailureKind::NoValue, "x"),
            }).collect();
            let refs: Vec<&Outcome> = outcomes.iter().collect();
            let r = rank_outcomes(&refs);
            for &i in r.front() {
                prop_assert!(outcomes[i].is_feasible());
                let pi = outcomes[i].objectives.as_ref().unwrap();
                for o in outcomes.iter().filter(|o| o.is_feasible()) {
                    prop_assert!(!dominates(o.objectives.as_ref().unwrap(), pi));
                }
            }
            for (i, o) in outcomes.iter().enumerate() {
                if o.is_feasible() && !r.front().contains(&i) {
                    let pi = o.objectives.as_ref().unwrap();
                    prop_assert!(r.front().iter().any(|&f| dominates(outcomes[f].objectives.as_ref().unwrap(), pi)));
                }
                if !o.is_feasible() {
                    prop_assert!(r.rank[i] >= r.feasible_fronts.len());
                }
            }
        }

        #[test]
        fn hypervolume_monotone_2d(pts in point_set(2), extra in prop::collection::vec(0u8..20, 2)) {
            let r = rp(&[21.0, 21.0]);
            let base = hypervolume(&pts, &r).unwrap();
            let mut more = pts.clone();
            more.push(extra.into_iter().map(f64::from).collect());
            prop_assert!(hypervolume(&more, &r).unwrap() >= base);
            // Only the front matters.
            let front: Vec<Vec<f64>> = pareto_front(&pts).into_iter().map(|i| pts[i].clone()).collect();
            prop_assert_eq!(hypervolume(&front, &r).unwrap(), base);
        }

        #[test]
        fn hypervolume_3d_monotone_and_matches_2d_extrusion(pts in point_set(3), extra in prop::collection::vec(0u8..20, 3)) {
            let r = rp(&[21.0, 21.0, 21.0]);
            let base = hypervolume(&pts, &r).unwrap();
            let mut more = pts.clone();
            more.push(extra.into_iter().map(f64::from).collect());
            prop_assert!(hypervolume(&more, &r).unwrap() >= base - 1e-9);
            // Fixing the third objective at 0 extrudes the 2-D area by 21.
            let flat: Vec<Vec<f64>> = pts.iter().map(|p| vec![p[0], p[1], 0.0]).collect();
            let two: Vec<Vec<f64>> = pts.iter().map(|p| vec![p[0], p[1]]).collect();
            let a = hypervolume(&flat, &r).unwrap();
            let b = 21.0 * hypervolume(&two, &rp(&[21.0, 21.0])).unwrap();
            prop_assert!((a - b).abs() < 1e-9 * b.max(1.0));
        }
    }
}

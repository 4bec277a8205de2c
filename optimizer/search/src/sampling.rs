//! Latin-hypercube sampling, the one stratified sampler of the workspace (the robustness
//! factors and the engine sweep bench both draw from it).

use crate::rng::SplitMix64;

/// One dimension of a Latin hypercube of `n` points in `[0, 1)`: the range cut into `n` equal
/// strata, each holding exactly one point at a uniform position inside it, the strata in the
/// order of a seeded permutation. Draws from `rng` in a fixed order (the shuffle, then one
/// uniform per point in point order), so a sequence is reproducible from the generator's state.
pub fn stratified_column(n: usize, rng: &mut SplitMix64) -> Vec<f64> {
    let mut strata: Vec<usize> = (0..n).collect();
    rng.shuffle(&mut strata);
    strata
        .into_iter()
        .map(|s| (s as f64 + rng.next_f64()) / n as f64)
        .collect()
}

/// A Latin-hypercube sample of `n` points in `[0, 1)^dims`: every dimension a
/// [`stratified_column`], drawn from its own generator derived from `seed` (so dimensions are
/// independent and adding one does not change the others).
pub fn latin_hypercube(n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut points = vec![vec![0.0; dims]; n];
    for d in 0..dims {
        let mut rng = SplitMix64::derive(seed, 0x4c48_5300 + d as u64);
        for (p, u) in points.iter_mut().zip(stratified_column(n, &mut rng)) {
            p[d] = u;
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_has_one_point_per_stratum() {
        let n = 37;
        let pts = latin_hypercube(n, 4, 9);
        assert_eq!(pts.len(), n);
        for d in 0..4 {
            let mut strata: Vec<usize> = pts.iter().map(|p| (p[d] * n as f64) as usize).collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..n).collect::<Vec<_>>());
        }
        assert_eq!(pts, latin_hypercube(n, 4, 9));
        assert_ne!(pts, latin_hypercube(n, 4, 10));
    }
}

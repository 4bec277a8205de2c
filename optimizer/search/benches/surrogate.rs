//! The surrogate search's own costs on a synthetic five-feature problem (the clutch problem's
//! feature count): GP hyperparameter fit, prediction over a candidate list, EHVI, and the
//! Pareto ranking of an evaluated set. `cargo bench -p search`.
//!
//! They scale as O(n³) per likelihood evaluation of the fit, O(n²) per predicted candidate and
//! O(n²) for the ranking (n = training points / evaluated designs); the
//! `optimize bench surrogate` table shows what they add up to in a whole search.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use search::pareto::non_dominated_sort;
use search::rng::SplitMix64;
use search::surrogate::{Gp, GpSettings, ehvi_2d};

/// `n` seeded points in `[0, 1]^5` with two smooth, conflicting responses.
fn data(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<[f64; 2]>) {
    let mut rng = SplitMix64::new(seed);
    let x: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..5).map(|_| rng.next_f64()).collect())
        .collect();
    let y = x
        .iter()
        .map(|v| {
            let a = (3.0 * v[0]).sin() + v[1] * v[1] + 0.3 * v[2] + 0.05 * v[4];
            let b = (1.0 - v[0]).powi(2) + 0.5 * (2.0 * v[1]).cos() + 0.2 * v[3];
            [a, b]
        })
        .collect();
    (x, y)
}

fn bench(c: &mut Criterion) {
    let settings = GpSettings::default();
    let mut g = c.benchmark_group("surrogate");
    g.sample_size(10);
    for n in [50usize, 200] {
        let (x, y) = data(n, 1);
        let y0: Vec<f64> = y.iter().map(|v| v[0]).collect();
        g.bench_function(format!("gp_fit_n{n}"), |b| {
            b.iter(|| {
                let mut rng = SplitMix64::new(7);
                Gp::fit(black_box(&x), &y0, &settings, &mut rng, None).unwrap()
            })
        });
    }
    let (x, y) = data(200, 1);
    let y0: Vec<f64> = y.iter().map(|v| v[0]).collect();
    let y1: Vec<f64> = y.iter().map(|v| v[1]).collect();
    let mut rng = SplitMix64::new(7);
    let gp0 = Gp::fit(&x, &y0, &settings, &mut rng, None).unwrap();
    let gp1 = Gp::fit(&x, &y1, &settings, &mut rng, None).unwrap();
    let (candidates, _) = data(10_000, 2);
    g.bench_function("gp_predict_n200_10k_candidates", |b| {
        b.iter(|| {
            candidates
                .iter()
                .map(|c| gp0.predict(black_box(c)).mean)
                .sum::<f64>()
        })
    });
    let front: Vec<[f64; 2]> = {
        let pts: Vec<Vec<f64>> = y.iter().map(|v| v.to_vec()).collect();
        non_dominated_sort(&pts)[0].iter().map(|&i| y[i]).collect()
    };
    let preds: Vec<_> = candidates
        .iter()
        .map(|c| [gp0.predict(c), gp1.predict(c)])
        .collect();
    g.bench_function("ehvi_10k_candidates", |b| {
        b.iter(|| {
            preds
                .iter()
                .map(|p| ehvi_2d(black_box(&front), [3.0, 3.0], *p))
                .sum::<f64>()
        })
    });
    let (_, many) = data(2_000, 3);
    let many: Vec<Vec<f64>> = many.iter().map(|v| v.to_vec()).collect();
    g.bench_function("non_dominated_sort_2k", |b| {
        b.iter(|| non_dominated_sort(black_box(&many)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! Test fixtures: a toy two-objective problem on a grid (compiled for tests only).
//!
//! Design `(i, j)` on an `n × n` grid maps to `x = (i, j) / (n − 1)`. Objectives (minimised):
//! `f1 = |x − a|²`, `f2 = |x − b|² + 0.05 sin(6 x1)` with `a = (0.2·u0, 0.3)`, `b = (0.8, 0.7)`,
//! so the front runs along the segment between `a` and `b`. Designs with `x1 + x2 > 1.7` are
//! screened out; designs within 0.06 of `(0.5, 0.5)` "fail" (a hole in the middle of the front);
//! designs with `x2 < 0.1·u1` violate a constraint after simulation.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use serde::{Deserialize, Serialize};

use crate::problem::{ConstraintMargin, Outcome, Problem};

/// A toy design; `hostile` 1 panics, 2 returns NaN (for evaluator tests).
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ToyDesign {
    pub i: u32,
    pub j: u32,
    pub hostile: u8,
}

/// All designs of an `n × n` grid, row-major.
pub fn grid(n: u32) -> Vec<ToyDesign> {
    (0..n)
        .flat_map(|i| (0..n).map(move |j| ToyDesign { i, j, hostile: 0 }))
        .collect()
}

/// The toy problem.
#[derive(Debug)]
pub struct Toy {
    n: u32,
    unknowns: [f64; 2],
    calls: AtomicUsize,
    screens: AtomicUsize,
    interrupt: Option<(usize, Arc<AtomicBool>)>,
}

impl Toy {
    pub fn new(n: u32) -> Self {
        Self {
            n,
            unknowns: [1.0, 1.0],
            calls: AtomicUsize::new(0),
            screens: AtomicUsize::new(0),
            interrupt: None,
        }
    }

    /// Raises `flag` after `after` simulations (simulates a Ctrl-C).
    pub fn interrupt_after(mut self, after: usize, flag: Arc<AtomicBool>) -> Self {
        self.interrupt = Some((after, flag));
        self
    }

    pub fn calls(&self) -> usize {
        self.calls.load(Ordering::SeqCst)
    }

    /// Number of `screen` calls so far.
    pub fn screens(&self) -> usize {
        self.screens.load(Ordering::SeqCst)
    }

    fn x(&self, d: &ToyDesign) -> [f64; 2] {
        let s = f64::from(self.n - 1);
        [f64::from(d.i) / s, f64::from(d.j) / s]
    }

    /// Objectives without any bookkeeping (for tests that need the truth).
    pub fn objectives(&self, d: &ToyDesign) -> [f64; 2] {
        let [x1, x2] = self.x(d);
        let a = [0.2 * self.unknowns[0], 0.3];
        let f1 = (x1 - a[0]).powi(2) + (x2 - a[1]).powi(2);
        let f2 = (x1 - 0.8).powi(2) + (x2 - 0.7).powi(2) + 0.05 * (6.0 * x1).sin();
        [f1, f2]
    }
}

impl Problem for Toy {
    type Design = ToyDesign;

    fn name(&self) -> &str {
        "toy"
    }

    fn context_key(&self) -> String {
        format!("toy v1 n={} u={:?}", self.n, self.unknowns)
    }

    fn objective_names(&self) -> Vec<String> {
        vec!["f1".into(), "f2".into()]
    }

    fn features(&self, d: &ToyDesign) -> Vec<f64> {
        self.x(d).to_vec()
    }

    fn screen(&self, d: &ToyDesign) -> Option<Outcome> {
        self.screens.fetch_add(1, Ordering::SeqCst);
        let [x1, x2] = self.x(d);
        (x1 + x2 > 1.7).then(|| {
            Outcome::rejected(vec![ConstraintMargin::new(
                "corner",
                (1.7 - (x1 + x2)) / 1.7,
            )])
        })
    }

    fn evaluate(&self, d: &ToyDesign) -> Outcome {
        let n = self.calls.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some((after, flag)) = &self.interrupt
            && n >= *after
        {
            flag.store(true, Ordering::SeqCst);
        }
        match d.hostile {
            1 => panic!("hostile design"),
            2 => return Outcome::new(vec![f64::NAN, 0.0], vec![]),
            _ => {}
        }
        let [x1, x2] = self.x(d);
        if (x1 - 0.5).powi(2) + (x2 - 0.5).powi(2) < 0.06f64.powi(2) {
            return Outcome::failed(
                crate::problem::FailureKind::Run {
                    cause: "diverged".into(),
                },
                "toy simulation diverged",
            );
        }
        let limit = 0.1 * self.unknowns[1];
        let [f1, f2] = self.objectives(d);
        Outcome::new(
            vec![f1, f2],
            vec![ConstraintMargin::new("x2_min", (x2 - limit) / limit)],
        )
        .with_metric("long_count", f64::from(d.i % 3))
    }
}

/// A toy design of [`TwinToy`]: a grid point and a `twin` level that changes nothing.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TwinDesign {
    pub i: u16,
    pub j: u16,
    pub twin: u16,
}

/// The toy problem on an `n × n` grid searched over an [`Encoding`](crate::surrogate::Encoding)
/// `(i, j, twin)` with four `twin` levels that neither the objectives nor the features see:
/// every design has three twins the surrogate cannot tell from it (as a clutch design has
/// layouts that behave alike), and the space is declared too large to list.
#[derive(Debug)]
pub struct TwinToy {
    toy: Toy,
    n: u16,
}

impl TwinToy {
    pub fn new(n: u16) -> Self {
        Self {
            toy: Toy::new(u32::from(n)),
            n,
        }
    }

    fn grid_point(d: &TwinDesign) -> ToyDesign {
        ToyDesign {
            i: u32::from(d.i),
            j: u32::from(d.j),
            hostile: 0,
        }
    }
}

impl Problem for TwinToy {
    type Design = TwinDesign;

    fn name(&self) -> &str {
        "twin toy"
    }

    fn context_key(&self) -> String {
        format!("twin toy v1 n={}", self.n)
    }

    fn objective_names(&self) -> Vec<String> {
        self.toy.objective_names()
    }

    fn features(&self, d: &TwinDesign) -> Vec<f64> {
        self.toy.features(&Self::grid_point(d))
    }

    fn evaluate(&self, d: &TwinDesign) -> Outcome {
        let [f1, f2] = self.toy.objectives(&Self::grid_point(d));
        Outcome::new(vec![f1, f2], vec![])
    }

    fn encoding(&self) -> Option<&dyn crate::surrogate::Encoding<TwinDesign>> {
        Some(self)
    }
}

impl crate::surrogate::Encoding<TwinDesign> for TwinToy {
    fn levels(&self) -> Vec<u16> {
        vec![self.n, self.n, 4]
    }
    fn is_valid(&self, x: &[u16]) -> bool {
        x.len() == 3 && x[0] < self.n && x[1] < self.n && x[2] < 4
    }
    fn decode(&self, x: &[u16]) -> TwinDesign {
        TwinDesign {
            i: x[0],
            j: x[1],
            twin: x[2],
        }
    }
    fn encode(&self, d: &TwinDesign) -> Option<crate::surrogate::Point> {
        let x = vec![d.i, d.j, d.twin];
        self.is_valid(&x).then_some(x)
    }
    fn features(&self, x: &[u16]) -> Vec<f64> {
        Problem::features(self, &self.decode(x))
    }
    fn enumerable(&self) -> bool {
        false
    }
    fn size(&self) -> f64 {
        f64::from(self.n) * f64::from(self.n) * 4.0
    }
}

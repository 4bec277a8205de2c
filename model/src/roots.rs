//! Bracketed scalar root finding (Illinois variant of regula falsi), shared by the engine's
//! event location and Δω-peak search and by the long-sprag capacity search of `constraints`.

/// Final bracket of [`illinois`]: `before` is the last point on the "before" side, `after`
/// the last point found on the "after" side (the root lies between them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bracket {
    /// Last point on the "before" side.
    pub before: f64,
    /// Last point on the "after" side.
    pub after: f64,
}

impl Bracket {
    /// Midpoint of the bracket.
    pub fn mid(&self) -> f64 {
        0.5 * (self.before + self.after)
    }
}

/// Illinois regula falsi on `[a, b]`: `a` (value `fa`) lies on the "before" side, `b` (value
/// `fb`) on the "after" side of the root, `is_after` tells the side of a value of `f`, and `fa`,
/// `fb` have opposite signs. Each step takes the regula-falsi point (the midpoint when it falls
/// outside the bracket; a point closer than `x_tol/2` to an end is moved to that distance), and
/// halves the retained end's value when the same end moves twice in a row (Illinois), so the
/// bracket shrinks superlinearly from both sides. Stops when
/// `b − a ≤ x_tol` or after `max_evals` evaluations. A NaN value of `f` (the caller's function
/// undefined there) moves the "after" end to the midpoint without a value. Errors of `f` are
/// returned as they are.
pub fn illinois<E>(
    mut f: impl FnMut(f64) -> Result<f64, E>,
    is_after: impl Fn(f64) -> bool,
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    x_tol: f64,
    max_evals: usize,
) -> Result<Bracket, E> {
    let mut side = 0i8;
    // Whether the last point was an end's secant point moved in by half the tolerance.
    let mut nudged = false;
    for _ in 0..max_evals {
        if b - a <= x_tol {
            break;
        }
        let secant = if fb != fa {
            b - fb * (b - a) / (fb - fa)
        } else {
            f64::NAN
        };
        // A secant point on an end (that end's value is exactly 0: the root is there) or
        // within half the tolerance of one moves to that distance from it, so a root next to
        // an end closes the bracket at the next evaluation (CVODE's root finder does the
        // same). Without it a converged secant point keeps landing on the end and the bracket
        // only halves, each halving a full evaluation. A move that did not close the bracket
        // is followed by a midpoint (never two moves in a row), so a run of zero or tiny values
        // cannot creep by half tolerances.
        let half = 0.5 * x_tol;
        let mid = 0.5 * (a + b);
        let near_end = secant - a < half || b - secant < half;
        let c = if !(secant >= a && secant <= b) || (nudged && near_end) {
            nudged = false;
            mid
        } else if secant - a < half {
            nudged = true;
            a + half
        } else if b - secant < half {
            nudged = true;
            b - half
        } else {
            nudged = false;
            secant
        };
        let fc = f(c)?;
        if fc.is_nan() {
            b = 0.5 * (a + b);
            continue;
        }
        if is_after(fc) {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        } else {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        }
    }
    Ok(Bracket {
        before: a,
        after: b,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::convert::Infallible;

    #[test]
    fn finds_roots_from_either_orientation() {
        // Increasing function, after = value ≥ 0.
        let mut evals = 0;
        let r = illinois(
            |x: f64| -> Result<f64, Infallible> {
                evals += 1;
                Ok(x.powi(3) - 2.0)
            },
            |v| v >= 0.0,
            (0.0, -2.0),
            (2.0, 6.0),
            1e-14,
            200,
        )
        .unwrap();
        assert!((r.mid() - 2f64.cbrt()).abs() < 1e-13, "{r:?}");
        assert!(r.before <= 2f64.cbrt() && 2f64.cbrt() <= r.after);
        // Superlinear: far fewer evaluations than bisection's ~47.
        assert!(evals < 20, "{evals}");
        // Decreasing function (a peak of a rate), after = value < 0.
        let r = illinois(
            |x: f64| -> Result<f64, Infallible> { Ok((x - 0.3).cos() - 0.9) },
            |v| v < 0.0,
            (0.3, 0.1),
            (1.5, (1.2f64).cos() - 0.9),
            1e-14,
            200,
        )
        .unwrap();
        assert!((r.mid() - (0.3 + 0.9f64.acos())).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn a_root_next_to_an_end_closes_the_bracket_in_one_more_evaluation() {
        // A linear function: the first secant point is the root to rounding, so every later
        // one lands on it too; moved in by half the tolerance, the next point closes it.
        let root = 0.224_591_490_048_983;
        let mut evals = 0;
        let r = illinois(
            |x: f64| -> Result<f64, Infallible> {
                evals += 1;
                Ok(x - root)
            },
            |v| v > 0.0,
            (0.0, -root),
            (1.0, 1.0 - root),
            2e-12,
            200,
        )
        .unwrap();
        assert!(
            r.before <= root && root <= r.after && r.after - r.before <= 2e-12,
            "{r:?}"
        );
        assert!(evals <= 4, "{evals} evaluations");
        // The root exactly at the before end (value 0, which is "before" here).
        let mut evals = 0;
        let r = illinois(
            |x: f64| -> Result<f64, Infallible> {
                evals += 1;
                Ok(x - 0.25)
            },
            |v| v > 0.0,
            (0.25, 0.0),
            (1.0, 0.75),
            1e-12,
            200,
        )
        .unwrap();
        assert!(r.after - 0.25 <= 1e-12, "{r:?}");
        assert!(evals <= 2, "{evals} evaluations");
    }

    #[test]
    fn a_run_of_zero_values_on_the_before_side_still_converges() {
        // Zero (before) on [0, 0.6], so the secant keeps landing on the before end: moves by
        // half the tolerance alternate with midpoints, about twice bisection's count.
        let mut evals = 0;
        let r = illinois(
            |x: f64| -> Result<f64, Infallible> {
                evals += 1;
                Ok((x - 0.6).max(0.0))
            },
            |v| v > 0.0,
            (0.0, 0.0),
            (1.0, 0.4),
            1e-12,
            200,
        )
        .unwrap();
        assert!(
            r.before <= 0.6 && 0.6 <= r.after && r.after - r.before <= 1e-12,
            "{r:?}"
        );
        assert!(evals <= 100, "{evals} evaluations");
    }

    #[test]
    fn errors_pass_through_and_nan_bisects() {
        let r: Result<Bracket, &str> = illinois(
            |_| Err("no"),
            |v| v >= 0.0,
            (0.0, -1.0),
            (1.0, 1.0),
            1e-12,
            10,
        );
        assert_eq!(r, Err("no"));
        // NaN right of 0.5: the after end walks down by bisection, the root at 0.25 is kept.
        let r = illinois(
            |x: f64| -> Result<f64, Infallible> { Ok(if x > 0.5 { f64::NAN } else { x - 0.25 }) },
            |v| v >= 0.0,
            (0.0, -0.25),
            (1.0, 0.75),
            1e-12,
            200,
        )
        .unwrap();
        assert!((r.mid() - 0.25).abs() < 1e-11, "{r:?}");
    }
}

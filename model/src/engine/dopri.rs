//! Dormand–Prince 5(4) with Hairer's PI step-size control, 5th-order-consistent dense
//! output (DOPRI5 `contd5`) and event location on the dense output.
//!
//! The stepper works diffsol-style: [`Dopri5::step`] advances by one accepted step and
//! returns why it stopped ([`StepOutcome`]): an ordinary internal step, a located event
//! (the solver state is then *at* the event: `t*` is the right end of the final root
//! bracket, so every event function is already on its new side), the requested stop time,
//! or a numerical failure. Mode changes are made by the caller between steps, never inside a
//! stage evaluation; after changing the system's mode the caller calls [`Dopri5::restart`],
//! which re-evaluates the derivative and the event functions in the new mode.
//!
//! Event functions follow one convention: `Up` fires when `g` goes from `< 0` to `≥ 0`,
//! `Down` when `g` goes from `≥ 0` to `< 0`; an inactive event returns NaN. Roots are found
//! with the Illinois variant of regula falsi on the dense output of the accepted step.

use super::status::FailureKind;
use crate::roots::Bracket;

/// The ODE system with its event functions. Implementations may cache evaluations.
pub(crate) trait OdeSystem {
    /// Right-hand side `dy = f(t, y)`.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]);
    /// Number of event functions.
    fn n_events(&self) -> usize;
    /// Value of event function `i` at `(t, y)`; NaN when inactive.
    fn event(&mut self, i: usize, t: f64, y: &[f64]) -> f64;
    /// Direction of event `i`.
    fn event_direction(&self, i: usize) -> Direction;
}

/// Crossing direction of an event function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Direction {
    /// `< 0` to `≥ 0`.
    Up,
    /// `≥ 0` to `< 0`.
    Down,
}

impl Direction {
    /// Maps a value so that the crossing is always "from negative to non-negative".
    fn oriented(self, g: f64) -> f64 {
        match self {
            Direction::Up => g,
            // g ≥ 0 → −g ≤ 0 ... we need: before < 0, after ≥ 0. Before: g ≥ 0; after g < 0.
            // Use h = −g − 0 with the tie on the "before" side: h ≤ 0 before, h > 0 after.
            Direction::Down => -g,
        }
    }

    fn crossed(self, g0: f64, g1: f64) -> bool {
        match self {
            Direction::Up => g0 < 0.0 && g1 >= 0.0,
            Direction::Down => g0 >= 0.0 && g1 < 0.0,
        }
    }

    /// Whether the event function is on its "after" side (Up: g ≥ 0, Down: g < 0), given
    /// `v = oriented(g)`.
    fn after_oriented(self, v: f64) -> bool {
        match self {
            Direction::Up => v >= 0.0,
            Direction::Down => v > 0.0,
        }
    }
}

/// Why [`Dopri5::step`] returned.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum StepOutcome {
    /// One internal step accepted; the state is at its end.
    Step,
    /// Event `index` located; the state is at the event (caller must [`Dopri5::restart`]).
    Event(usize),
    /// The requested stop time was reached exactly.
    Stop,
    /// Step size underflow or step budget exhausted.
    Failed(StepFailure),
}

/// Why the integrator gave up: the kind and the message (it names the time) for the run's
/// reason. The solver state stays at the last accepted step.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StepFailure {
    /// [`FailureKind::StepBudgetExhausted`] or [`FailureKind::StepSizeUnderflow`].
    pub kind: FailureKind,
    /// The human reason (the run's `reason`).
    pub message: String,
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct DopriStats {
    pub steps: u64,
    pub rejected: u64,
    pub rhs: u64,
    pub event_evals: u64,
    pub min_step: f64,
    pub max_step: f64,
}

// Dormand–Prince coefficients.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Step-size controller constants (Hairer & Wanner, DOPRI5 defaults).
const SAFE: f64 = 0.9;
const FAC_MIN_INV: f64 = 5.0; // h_new ≥ h / 5
const FAC_MAX_INV: f64 = 0.1; // h_new ≤ 10 h
const BETA: f64 = 0.04;

/// Settings of the stepper.
#[derive(Debug, Clone)]
pub(crate) struct DopriSettings {
    pub rtol: f64,
    /// Absolute tolerance of each component in the error norm (only the first
    /// `atol.len()` components are error-controlled; the rest are quadratures).
    pub atol: Vec<f64>,
    pub h_init: f64,
    pub h_max: f64,
    pub h_min: f64,
    pub max_steps: u64,
    pub event_rtol: f64,
}

/// The DP5(4) stepper.
pub(crate) struct Dopri5 {
    n: usize,
    s: DopriSettings,
    /// Current time.
    pub t: f64,
    /// Current state.
    pub y: Vec<f64>,
    f: Vec<f64>,
    h: f64,
    facold: f64,
    reject_last: bool,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    k5: Vec<f64>,
    k6: Vec<f64>,
    y1: Vec<f64>,
    f1: Vec<f64>,
    yt: Vec<f64>,
    /// Dense output of the last accepted step: start time, length, coefficients.
    pub t0: f64,
    /// Length of the last accepted step.
    pub h_last: f64,
    r: [Vec<f64>; 5],
    /// Derivative at the start of the last accepted step.
    pub f_start: Vec<f64>,
    g0: Vec<f64>,
    g1: Vec<f64>,
    /// Crossed events of the last step with their secant estimates (reused buffer).
    crossed: Vec<(f64, usize)>,
    /// Dense-output state at an event test point (reused buffer).
    y_event: Vec<f64>,
    /// Counters.
    pub stats: DopriStats,
}

impl Dopri5 {
    /// A stepper at `(t, y)`; evaluates the derivative and events there.
    pub fn new<S: OdeSystem>(sys: &mut S, t: f64, y: Vec<f64>, settings: DopriSettings) -> Self {
        let n = y.len();
        let ne = sys.n_events();
        let z = vec![0.0; n];
        let mut me = Self {
            n,
            h: settings.h_init.min(settings.h_max),
            s: settings,
            t,
            y,
            f: z.clone(),
            facold: 1e-4,
            reject_last: false,
            k2: z.clone(),
            k3: z.clone(),
            k4: z.clone(),
            k5: z.clone(),
            k6: z.clone(),
            y1: z.clone(),
            f1: z.clone(),
            yt: z.clone(),
            t0: t,
            h_last: 0.0,
            r: [z.clone(), z.clone(), z.clone(), z.clone(), z.clone()],
            f_start: z,
            g0: vec![f64::NAN; ne],
            g1: vec![f64::NAN; ne],
            crossed: Vec::new(),
            y_event: vec![0.0; n],
            stats: DopriStats {
                min_step: f64::INFINITY,
                ..DopriStats::default()
            },
        };
        me.restart(sys);
        me
    }

    /// Re-evaluates the derivative and the event functions at the current state (after the
    /// caller changed the system's mode or the state).
    pub fn restart<S: OdeSystem>(&mut self, sys: &mut S) {
        sys.rhs(self.t, &self.y, &mut self.f);
        self.stats.rhs += 1;
        for i in 0..self.g0.len() {
            self.g0[i] = sys.event(i, self.t, &self.y);
        }
        self.stats.event_evals += self.g0.len() as u64;
    }

    /// Dense output at `θ ∈ [0, 1]` of the last accepted step into `out`.
    pub fn dense(&self, theta: f64, out: &mut [f64]) {
        let th1 = 1.0 - theta;
        for (i, o) in out.iter_mut().enumerate().take(self.n) {
            *o = self.r[0][i]
                + theta
                    * (self.r[1][i]
                        + th1 * (self.r[2][i] + theta * (self.r[3][i] + th1 * self.r[4][i])));
        }
    }

    /// Time derivative of the dense output of component `i` at `θ`.
    pub fn dense_rate(&self, theta: f64, i: usize) -> f64 {
        let u = theta;
        let d = self.r[1][i]
            + (1.0 - 2.0 * u) * self.r[2][i]
            + u * (2.0 - 3.0 * u) * self.r[3][i]
            + 2.0 * u * (1.0 - u) * (1.0 - 2.0 * u) * self.r[4][i];
        d / self.h_last
    }

    fn error_norm(&self, y0: &[f64], y1: &[f64], err: &[f64]) -> f64 {
        let m = self.s.atol.len();
        let mut sum = 0.0;
        for i in 0..m {
            let sk = self.s.atol[i] + self.s.rtol * y0[i].abs().max(y1[i].abs());
            let e = err[i] / sk;
            sum += e * e;
        }
        (sum / m as f64).sqrt()
    }

    /// Advances by one accepted step, stopping at `t_stop` or at the first located event.
    pub fn step<S: OdeSystem>(&mut self, sys: &mut S, t_stop: f64) -> StepOutcome {
        loop {
            let (h, clipped) = match self.trial_step(t_stop) {
                Ok(hc) => hc,
                Err(outcome) => return outcome,
            };
            let t = self.t;
            let t1 = if clipped { t_stop } else { t + h };
            self.stages(sys, h, t1);
            let en = self.error_estimate(h);
            let en = if en.is_finite() { en } else { 1e10 };
            let expo1 = 0.2 - BETA * 0.75;
            let fac11 = en.powf(expo1);
            if en <= 1.0 {
                let fac = (fac11 / self.facold.powf(BETA) / SAFE).clamp(FAC_MAX_INV, FAC_MIN_INV);
                let mut h_new = h / fac;
                self.facold = en.max(1e-4);
                if self.reject_last {
                    h_new = h_new.min(h);
                }
                self.reject_last = false;
                // Accept: build dense output.
                self.build_dense(h);
                self.t0 = t;
                self.h_last = t1 - t;
                self.f_start.copy_from_slice(&self.f);
                self.stats.steps += 1;
                self.stats.min_step = self.stats.min_step.min(self.h_last);
                self.stats.max_step = self.stats.max_step.max(self.h_last);
                self.h = h_new;
                // Events at the step end.
                let best = self.first_event(sys, t1);
                if let Some((te, i)) = best {
                    if te < t1 {
                        let theta = ((te - t) / self.h_last).clamp(0.0, 1.0);
                        let mut ye = std::mem::take(&mut self.yt);
                        self.dense(theta, &mut ye);
                        self.y.copy_from_slice(&ye);
                        self.yt = ye;
                    } else {
                        self.y.copy_from_slice(&self.y1);
                    }
                    self.t = te.min(t1);
                    return StepOutcome::Event(i);
                }
                std::mem::swap(&mut self.y, &mut self.y1);
                std::mem::swap(&mut self.f, &mut self.f1);
                std::mem::swap(&mut self.g0, &mut self.g1);
                self.t = t1;
                return if clipped {
                    StepOutcome::Stop
                } else {
                    StepOutcome::Step
                };
            } else {
                self.h = h / FAC_MIN_INV.min(fac11 / SAFE);
                self.reject_last = true;
                self.stats.rejected += 1;
            }
        }
    }

    /// The size of the next trial step and whether it was clipped to `t_stop`; `Err` with the
    /// outcome when the step budget is spent, the stop time is reached or the step underflows.
    fn trial_step(&mut self, t_stop: f64) -> Result<(f64, bool), StepOutcome> {
        if self.stats.steps + self.stats.rejected >= self.s.max_steps {
            return Err(StepOutcome::Failed(StepFailure {
                kind: FailureKind::StepBudgetExhausted,
                message: format!(
                    "integrator: step budget of {} steps exhausted at t = {:.6e} s",
                    self.s.max_steps, self.t
                ),
            }));
        }
        let remaining = t_stop - self.t;
        if remaining <= 0.0 {
            return Err(StepOutcome::Stop);
        }
        let mut h = self.h.min(self.s.h_max);
        let mut clipped = false;
        if h >= remaining * (1.0 - 1e-12) {
            h = remaining;
            clipped = true;
        }
        if h < self.s.h_min {
            if clipped {
                // A sliver before the stop time: accept the stop.
                self.t = t_stop;
                return Err(StepOutcome::Stop);
            }
            return Err(StepOutcome::Failed(StepFailure {
                kind: FailureKind::StepSizeUnderflow,
                message: format!(
                    "integrator: step size {h:.3e} s below the minimum at t = {:.9e} s",
                    self.t
                ),
            }));
        }
        Ok((h, clipped))
    }

    /// The six stages of a trial step of size `h` ending at `t1`: fills `k2..k6`, `y1`, `f1`.
    fn stages<S: OdeSystem>(&mut self, sys: &mut S, h: f64, t1: f64) {
        let n = self.n;
        let (t, y) = (self.t, &self.y);
        let f = &self.f;
        for i in 0..n {
            self.yt[i] = y[i] + h * A21 * f[i];
        }
        sys.rhs(t + C2 * h, &self.yt, &mut self.k2);
        for i in 0..n {
            self.yt[i] = y[i] + h * (A31 * f[i] + A32 * self.k2[i]);
        }
        sys.rhs(t + C3 * h, &self.yt, &mut self.k3);
        for i in 0..n {
            self.yt[i] = y[i] + h * (A41 * f[i] + A42 * self.k2[i] + A43 * self.k3[i]);
        }
        sys.rhs(t + C4 * h, &self.yt, &mut self.k4);
        for i in 0..n {
            self.yt[i] =
                y[i] + h * (A51 * f[i] + A52 * self.k2[i] + A53 * self.k3[i] + A54 * self.k4[i]);
        }
        sys.rhs(t + C5 * h, &self.yt, &mut self.k5);
        for i in 0..n {
            self.yt[i] = y[i]
                + h * (A61 * f[i]
                    + A62 * self.k2[i]
                    + A63 * self.k3[i]
                    + A64 * self.k4[i]
                    + A65 * self.k5[i]);
        }
        sys.rhs(t1, &self.yt, &mut self.k6);
        for i in 0..n {
            self.y1[i] = y[i]
                + h * (A71 * f[i]
                    + A73 * self.k3[i]
                    + A74 * self.k4[i]
                    + A75 * self.k5[i]
                    + A76 * self.k6[i]);
        }
        sys.rhs(t1, &self.y1, &mut self.f1);
        self.stats.rhs += 6;
    }

    /// Error norm of the trial step of size `h` (embedded fourth-order estimate, k7 = f1).
    fn error_estimate(&mut self, h: f64) -> f64 {
        let n = self.n;
        let (y, f) = (&self.y, &self.f);
        let mut err = std::mem::take(&mut self.yt);
        for (i, e) in err.iter_mut().enumerate().take(n) {
            *e = h
                * (E1 * f[i]
                    + E3 * self.k3[i]
                    + E4 * self.k4[i]
                    + E5 * self.k5[i]
                    + E6 * self.k6[i]
                    + E7 * self.f1[i]);
        }
        let en = self.error_norm(y, &self.y1, &err);
        self.yt = err;
        en
    }

    /// Dense-output coefficients of the accepted step of size `h`.
    fn build_dense(&mut self, h: f64) {
        let n = self.n;
        for i in 0..n {
            let y0 = self.y[i];
            let ydiff = self.y1[i] - y0;
            let bspl = h * self.f[i] - ydiff;
            self.r[0][i] = y0;
            self.r[1][i] = ydiff;
            self.r[2][i] = bspl;
            self.r[3][i] = ydiff - h * self.f1[i] - bspl;
            self.r[4][i] = h
                * (D1 * self.f[i]
                    + D3 * self.k3[i]
                    + D4 * self.k4[i]
                    + D5 * self.k5[i]
                    + D6 * self.k6[i]
                    + D7 * self.f1[i]);
        }
    }

    /// Evaluates the events at the end `t1` of the accepted step and locates the earliest
    /// crossing: `(time, event index)`.
    ///
    /// Only the earliest crossing is located in full. The crossed events are taken in the
    /// order of their secant estimates; the first is located on the whole step, every other
    /// one is first tested at the ends of the current earliest bracket:
    /// - on its "before" side at the bracket's after end, it crosses later: skipped;
    /// - on its "before" side at the bracket's before end (or that end is the step start), it
    ///   crosses inside that bracket, a tie within the event tolerance: the bracket found
    ///   first is kept;
    /// - on its "after" side there, it crosses earlier: it is located on `[0, before]` and
    ///   becomes the earliest.
    ///
    /// A test point that several events share costs one model evaluation, since the system
    /// memoises its last point. A NaN value at a test point falls back to a full location.
    /// Before engine-4.7 every crossed event was located in full: a step in which k sprags
    /// change state cost k locations of ≈ 8 evaluations each.
    fn first_event<S: OdeSystem>(&mut self, sys: &mut S, t1: f64) -> Option<(f64, usize)> {
        let ne = self.g0.len();
        for i in 0..ne {
            self.g1[i] = sys.event(i, t1, &self.y1);
        }
        self.stats.event_evals += ne as u64;
        let mut crossed = std::mem::take(&mut self.crossed);
        crossed.clear();
        for i in 0..ne {
            let (a, b) = (self.g0[i], self.g1[i]);
            if a.is_nan() || b.is_nan() {
                continue;
            }
            let dir = sys.event_direction(i);
            if dir.crossed(a, b) {
                let (va, vb) = (dir.oriented(a), dir.oriented(b));
                let estimate = va / (va - vb);
                crossed.push((if estimate.is_finite() { estimate } else { 0.5 }, i));
            }
        }
        crossed.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let mut best: Option<(Bracket, usize)> = None;
        for &(_, i) in &crossed {
            let dir = sys.event_direction(i);
            let start = (0.0, dir.oriented(self.g0[i]));
            let whole = (1.0, dir.oriented(self.g1[i]));
            let Some((b, _)) = best else {
                best = Some((self.locate(sys, i, dir, start, whole), i));
                continue;
            };
            let at_after = self.oriented_event_at(sys, i, dir, b.after);
            let earlier = if at_after.is_nan() {
                Some(self.locate(sys, i, dir, start, whole))
            } else if !dir.after_oriented(at_after) || b.before <= 0.0 {
                None
            } else {
                let at_before = self.oriented_event_at(sys, i, dir, b.before);
                if at_before.is_nan() {
                    Some(self.locate(sys, i, dir, start, whole))
                } else if dir.after_oriented(at_before) {
                    Some(self.locate(sys, i, dir, start, (b.before, at_before)))
                } else {
                    None
                }
            };
            if let Some(e) = earlier
                && e.after < b.after
            {
                best = Some((e, i));
            }
        }
        self.crossed = crossed;
        best.map(|(b, i)| (self.t0 + b.after * self.h_last, i))
    }

    /// Oriented value of event `i` at step fraction `c` of the last accepted step.
    fn oriented_event_at<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        i: usize,
        dir: Direction,
        c: f64,
    ) -> f64 {
        let mut yb = std::mem::take(&mut self.y_event);
        self.dense(c, &mut yb);
        let g = sys.event(i, self.t0 + c * self.h_last, &yb);
        self.y_event = yb;
        self.stats.event_evals += 1;
        dir.oriented(g)
    }

    /// Illinois root location of event `i` between step fractions `before` (on the event's
    /// "before" side) and `after` (on its "after" side), each with its oriented value, in the
    /// last accepted step; `after` of the result is the first point found on the after side.
    fn locate<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        i: usize,
        dir: Direction,
        before: (f64, f64),
        after: (f64, f64),
    ) -> Bracket {
        let tb = self.t0 + self.h_last;
        let tol = self.s.event_rtol * tb.abs().max(1e-3) / self.h_last.max(1e-300);
        // In step fractions θ ∈ [0, 1]; a NaN event value (should not happen: the mode is
        // unchanged within the step) bisects.
        crate::roots::illinois(
            |c| -> Result<f64, std::convert::Infallible> {
                Ok(self.oriented_event_at(sys, i, dir, c))
            },
            |v| dir.after_oriented(v),
            before,
            after,
            tol,
            200,
        )
        .unwrap_or_else(|e| match e {})
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `y' = 1` from `y = 0` (so `y = t`), with one "Up" event per function of `y`; counts the
    /// event evaluations (it memoises nothing, so every test point costs one).
    struct Clock {
        events: Vec<Box<dyn Fn(f64) -> f64>>,
        evaluations: u64,
    }

    impl OdeSystem for Clock {
        fn rhs(&mut self, _t: f64, _y: &[f64], dy: &mut [f64]) {
            dy[0] = 1.0;
        }
        fn n_events(&self) -> usize {
            self.events.len()
        }
        fn event(&mut self, i: usize, _t: f64, y: &[f64]) -> f64 {
            self.evaluations += 1;
            (self.events[i])(y[0])
        }
        fn event_direction(&self, _i: usize) -> Direction {
            Direction::Up
        }
    }

    /// One step over `[0, 1]` (exact for `y' = 1`): the event it stops at, the time, and the
    /// event evaluations of the step (the start's evaluations excluded).
    fn first_step(events: Vec<Box<dyn Fn(f64) -> f64>>) -> (usize, f64, u64) {
        let mut clock = Clock {
            events,
            evaluations: 0,
        };
        let settings = DopriSettings {
            rtol: 1e-9,
            atol: vec![1e-12],
            h_init: 1.0,
            h_max: 1.0,
            h_min: 1e-12,
            max_steps: 100,
            event_rtol: 1e-12,
        };
        let mut stepper = Dopri5::new(&mut clock, 0.0, vec![0.0], settings);
        let at_start = clock.evaluations;
        let StepOutcome::Event(i) = stepper.step(&mut clock, 1.0) else {
            panic!("no event in the step");
        };
        (i, stepper.t, clock.evaluations - at_start)
    }

    fn cubic(root: f64) -> Box<dyn Fn(f64) -> f64> {
        Box::new(move |y| y * y * y - root * root * root)
    }

    #[test]
    fn only_the_earliest_of_several_crossings_is_located_in_full() {
        let roots = [0.3, 0.45, 0.6, 0.75, 0.9];
        let (i, t, all) = first_step(roots.iter().map(|&r| cubic(r)).collect());
        let (_, t_alone, alone) = first_step(vec![cubic(0.3)]);
        assert_eq!(i, 0);
        assert!((t - 0.3).abs() < 1e-9, "event at {t}");
        assert_eq!(
            t, t_alone,
            "the earliest event's bracket is the one found alone"
        );
        // Each later event costs its step-end value and one test at the earliest bracket;
        // locating each in full (before engine-4.7) cost ≈ 8 evaluations per event.
        let others = (roots.len() - 1) as u64;
        assert!(
            all <= alone + 2 * others,
            "{all} evaluations for five events, {alone} for the earliest alone"
        );
    }

    #[test]
    fn an_earlier_crossing_behind_a_late_secant_estimate_is_still_found() {
        // Root 0.2, but its secant estimate over the step is ≈ 1 (the function is flat near
        // the root's left and steep far from it); the linear event's estimate is 0.5.
        let steep: Box<dyn Fn(f64) -> f64> = Box::new(|y| 1.0 - (-50.0 * (y - 0.2)).exp());
        let linear: Box<dyn Fn(f64) -> f64> = Box::new(|y| y - 0.5);
        let (i, t, _) = first_step(vec![linear, steep]);
        assert_eq!(i, 1, "the steep event crosses first");
        assert!((t - 0.2).abs() < 1e-9, "event at {t}");
    }

    #[test]
    fn a_tie_within_the_tolerance_goes_to_the_lower_index() {
        let a: Box<dyn Fn(f64) -> f64> = Box::new(|y| y - 0.4);
        let b: Box<dyn Fn(f64) -> f64> = Box::new(|y| 2.0 * (y - 0.4));
        let (i, t, _) = first_step(vec![a, b]);
        assert_eq!(i, 0);
        assert!((t - 0.4).abs() < 1e-9, "event at {t}");
    }
}

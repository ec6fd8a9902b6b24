//! Explicit Runge–Kutta integration of one segment to an exact end point.
//!
//! Two methods: fixed-step classical RK4 (the source thesis' method, kept for
//! comparison) and the adaptive Dormand–Prince 5(4) pair. A system may have *modes*
//! with a smooth right-hand side each (e.g. the two sides of a min()); a mode ends where
//! its switching function crosses zero, and that crossing is located inside the step by
//! re-stepping from the step's start (Illinois iteration on the step length), so a kink of
//! the right-hand side never sits inside a step and the method keeps its order.
//!
//! An adaptive run records its accepted step grid as fractions of the interval; replaying
//! that grid ([`Stepping::Replay`]) gives a discretisation that is a smooth function of
//! the initial state and of both end points, which is what a finite-difference Jacobian
//! of a shooting map needs.

use super::dual::Scalar;
use super::events;
use std::fmt::Debug;
use steps::{dp5_step_no_error, dp5_with_error, rk4_step};

mod steps;

/// A system of `N` first-order ODEs with optional modes, over the scalar `T`: `f64`, or
/// a [`Dual`](super::dual::Dual) whose integration carries the derivatives of the discrete
/// map along (the steps' lengths too, where they depend on the end points).
pub trait OdeSystem<const N: usize, T: Scalar = f64> {
    /// The smooth pieces of a piecewise-smooth right-hand side.
    type Mode: Copy + PartialEq + Debug;
    /// dy/dt in the given mode.
    fn rhs(&self, mode: Self::Mode, t: T, y: &[T; N]) -> [T; N];
    /// Switching function of `mode`: non-negative while the mode holds; `None` if the mode
    /// never ends.
    fn switching(&self, _mode: Self::Mode, _y: &[T; N]) -> Option<T> {
        None
    }
    /// The mode that follows `mode` after its switching function crossed zero.
    fn next_mode(&self, mode: Self::Mode) -> Self::Mode {
        mode
    }
    /// For a right-hand side continuous across its switches (a kink, as of a min(),
    /// rather than a jump): the change of the switching function over the step that holds
    /// a switch below which the switch is *grazed*, and a derivative leaves it where it
    /// is. Where the right-hand side is continuous, the switch's place changes the
    /// solution only through the discretisation; moved with the state (dh* = −dg/(∂g/∂h))
    /// a grazed switch would amplify that term by 1/(∂g/∂h), a derivative true only for
    /// perturbations far below any tolerance. `None` (the default): every switch moves.
    fn grazing(&self) -> Option<f64> {
        None
    }
}

/// Error tolerances of the adaptive method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
}

/// How to step.
#[derive(Debug, Clone, Copy)]
pub enum Stepping<'a> {
    /// Classical RK4 with this many equal steps over the interval.
    Rk4 {
        /// Number of steps.
        steps: usize,
    },
    /// Dormand–Prince 5(4) with error control.
    Adaptive(Tolerances),
    /// Dormand–Prince 5 steps on a recorded grid (fractions of the interval, increasing,
    /// ending at 1), without error control; each step's error estimate against these
    /// tolerances is measured all the same ([`Segment::max_error`]).
    Replay(&'a [f64], Tolerances),
}

/// One stored point of a trajectory.
#[derive(Debug, Clone, Copy)]
pub struct Node<const N: usize, M, T = f64> {
    /// Independent variable.
    pub t: T,
    /// State.
    pub y: [T; N],
    /// Mode in force from this point on.
    pub mode: M,
}

/// Work counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OdeStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
    /// Located mode switches.
    pub switches: usize,
}

/// Result of integrating one segment.
#[derive(Debug, Clone)]
pub struct Segment<const N: usize, M, T = f64> {
    /// State at the end point.
    pub end: [T; N],
    /// Mode at the end point.
    pub mode: M,
    /// Work done.
    pub stats: OdeStats,
    /// Accepted step grid as fractions of the interval (for [`Stepping::Replay`]).
    pub grid: Vec<f64>,
    /// Every accepted node, if requested.
    pub nodes: Option<Vec<Node<N, M, T>>>,
    /// The largest scaled error estimate of a step (RMS of error / (atol + rtol |y|)):
    /// at most 1 where every step would have passed the adaptive method's test (always,
    /// for the adaptive method itself), 0 for RK4, which estimates none.
    pub max_error: f64,
}

/// Why an integration failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum OdeError {
    /// The state or its derivative stopped being finite.
    #[error("state became non-finite at t = {t}")]
    NonFinite {
        /// Where.
        t: f64,
    },
    /// The adaptive step size fell below what double precision can resolve.
    #[error("step size underflow at t = {t}")]
    StepTooSmall {
        /// Where.
        t: f64,
    },
    /// More steps than allowed.
    #[error("more than {max} steps")]
    TooManySteps {
        /// The limit.
        max: usize,
    },
}

/// Upper bound on the steps an integration takes beyond those it was given (a fixed-step
/// or replayed integration takes its own steps plus one per mode switch; an adaptive one
/// chooses them all): a hang guard, far above any sane need.
pub const MAX_STEPS: usize = 200_000;

/// Integrate `sys` from (`t0`, `y0`) in `mode` to exactly `t1` (> `t0`).
///
/// Over a [`Dual`](super::dual::Dual) scalar the result's derivatives are those of the
/// discrete map: the steps are fixed fractions of the interval (a replayed grid, RK4's
/// equal steps, or the adaptive method's accepted ones), so their lengths follow the end
/// points, and a located mode switch moves with the state (its derivative by the
/// implicit function theorem on the switching function). Step sizes, error estimates
/// and switches are chosen on the values alone.
pub fn integrate<const N: usize, T: Scalar, S: OdeSystem<N, T>>(
    sys: &S,
    mode: S::Mode,
    t0: T,
    y0: [T; N],
    t1: T,
    stepping: Stepping<'_>,
    keep_nodes: bool,
) -> Result<Segment<N, S::Mode, T>, OdeError> {
    integrate_at_most(sys, mode, t0, y0, t1, stepping, keep_nodes, MAX_STEPS)
}

/// [`integrate`] with at most `max_steps` steps beyond those it was given (instead of
/// [`MAX_STEPS`]): a caller whose guesses may be far off bounds the work one costs.
#[allow(clippy::too_many_arguments)]
pub fn integrate_at_most<const N: usize, T: Scalar, S: OdeSystem<N, T>>(
    sys: &S,
    mode: S::Mode,
    t0: T,
    y0: [T; N],
    t1: T,
    stepping: Stepping<'_>,
    keep_nodes: bool,
    max_steps: usize,
) -> Result<Segment<N, S::Mode, T>, OdeError> {
    let mut run = Run {
        sys,
        t: t0,
        y: y0,
        mode,
        stats: OdeStats::default(),
        grid: Vec::new(),
        nodes: keep_nodes.then(|| {
            // A replay knows its steps (switches add a few).
            let steps = match stepping {
                Stepping::Replay(grid, _) => grid.len() + 4,
                _ => 64,
            };
            let mut nodes = Vec::with_capacity(steps + 1);
            nodes.push(Node { t: t0, y: y0, mode });
            nodes
        }),
        t0,
        span: t1 - t0,
        max_error: 0.0,
        max_steps: max_steps
            + match stepping {
                Stepping::Rk4 { steps } => steps,
                Stepping::Replay(grid, _) => grid.len(),
                Stepping::Adaptive(_) => 0,
            },
    };
    if !(run.span.re() > 0.0) {
        return Ok(run.finish());
    }
    check_finite(&y0, t0.re())?;
    match stepping {
        Stepping::Rk4 { steps } => {
            let steps = steps.max(1);
            for k in 1..=steps {
                let target = if k == steps {
                    t1
                } else {
                    t0 + run.span * k as f64 / steps as f64
                };
                run.fixed_step(target, rk4_step)?;
            }
        }
        Stepping::Replay(grid, tol) => {
            let mut k1 = None;
            for &fraction in grid {
                let target = if fraction >= 1.0 {
                    t1
                } else {
                    t0 + run.span * fraction
                };
                run.replay_step(target, tol, &mut k1)?;
            }
            if run.t.re() < t1.re() {
                run.replay_step(t1, tol, &mut k1)?;
            }
        }
        Stepping::Adaptive(tol) => run.adaptive(t1, tol)?,
    }
    Ok(run.finish())
}

struct Run<'s, const N: usize, T: Scalar, S: OdeSystem<N, T>> {
    sys: &'s S,
    t: T,
    y: [T; N],
    mode: S::Mode,
    stats: OdeStats,
    grid: Vec<f64>,
    nodes: Option<Vec<Node<N, S::Mode, T>>>,
    t0: T,
    span: T,
    max_error: f64,
    /// The hang guard: [`MAX_STEPS`] beyond the steps given.
    max_steps: usize,
}

type StepFn<const N: usize, T, S> =
    fn(&S, <S as OdeSystem<N, T>>::Mode, T, &[T; N], T, &mut usize) -> [T; N];

impl<const N: usize, T: Scalar, S: OdeSystem<N, T>> Run<'_, N, T, S> {
    fn finish(self) -> Segment<N, S::Mode, T> {
        Segment {
            end: self.y,
            mode: self.mode,
            stats: self.stats,
            grid: self.grid,
            nodes: self.nodes,
            max_error: self.max_error,
        }
    }

    /// Accept the step to `t`. A located switch (`on_grid` false) is no point of the
    /// grid: a replay locates it again inside the step that holds it, so the replayed map
    /// stays smooth as the switch moves, and is the adaptive run's (were the switch a grid
    /// point, a moved switch would land just before or just after it, on a step of
    /// rounding length).
    fn accept_step(&mut self, t: T, y: [T; N], on_grid: bool) -> Result<(), OdeError> {
        check_finite(&y, t.re())?;
        self.t = t;
        self.y = y;
        self.stats.steps += 1;
        if self.stats.steps > self.max_steps {
            return Err(OdeError::TooManySteps {
                max: self.max_steps,
            });
        }
        if on_grid {
            self.grid
                .push(((t.re() - self.t0.re()) / self.span.re()).min(1.0));
        }
        if let Some(nodes) = &mut self.nodes {
            nodes.push(Node {
                t,
                y,
                mode: self.mode,
            });
        }
        Ok(())
    }

    /// Step to `target`, splitting the step at mode switches.
    fn fixed_step(&mut self, target: T, step: StepFn<N, T, S>) -> Result<(), OdeError> {
        self.split_step(target, step, |run, h| {
            step(
                run.sys,
                run.mode,
                run.t,
                &run.y,
                h,
                &mut run.stats.evaluations,
            )
        })
        .map(|_| ())
    }

    /// Step to `target`, splitting the step at mode switches: `advance` takes the state a
    /// step `h` on from the current one, and `locate` steps within it to find a switch.
    /// Returns whether the step ended at `target` by `advance` (not at a switch).
    fn split_step(
        &mut self,
        target: T,
        locate: StepFn<N, T, S>,
        mut advance: impl FnMut(&mut Self, T) -> [T; N],
    ) -> Result<bool, OdeError> {
        loop {
            let h = target - self.t;
            let y1 = advance(self, h);
            match self.locate_switch(&y1, h, locate) {
                None => return self.accept_step(target, y1, true).map(|_| true),
                Some((h_event, y_event)) => {
                    self.switch_at(h_event, y_event)?;
                    if self.t.re() >= target.re() {
                        return Ok(false);
                    }
                }
            }
        }
    }

    /// Accept the located switch `h_event` into the step, at state `y_event`, and change
    /// mode there.
    fn switch_at(&mut self, h_event: T, y_event: [T; N]) -> Result<(), OdeError> {
        self.accept_step(self.t + h_event, y_event, false)?;
        self.mode = self.sys.next_mode(self.mode);
        self.stats.switches += 1;
        Ok(())
    }

    /// One replayed DP5 step to `target` with its error estimate (`k1`: f at the step's
    /// start where the last step ended there, first same as last), split at a mode
    /// switch located inside it. Each piece taken is judged: the piece up to the switch
    /// (the adaptive run took it as the accepted part of a step it judged), then the rest.
    fn replay_step(
        &mut self,
        target: T,
        tol: Tolerances,
        k1: &mut Option<[T; N]>,
    ) -> Result<(), OdeError> {
        let judged = |e: f64| if e.is_finite() { e } else { f64::INFINITY };
        loop {
            let h = target - self.t;
            let start = match k1.take() {
                Some(k) => k,
                None => {
                    self.stats.evaluations += 1;
                    self.sys.rhs(self.mode, self.t, &self.y)
                }
            };
            let (y1, k7, err) = dp5_with_error(
                self.sys,
                self.mode,
                self.t,
                &self.y,
                &start,
                h,
                tol,
                &mut self.stats.evaluations,
            );
            let Some((h_event, y_event)) = self.locate_switch(&y1, h, dp5_step_no_error) else {
                self.max_error = self.max_error.max(judged(err));
                *k1 = Some(k7);
                return self.accept_step(target, y1, true);
            };
            let (_, _, piece) = dp5_with_error(
                self.sys,
                self.mode,
                self.t,
                &self.y,
                &start,
                h_event,
                tol,
                &mut self.stats.evaluations,
            );
            self.max_error = self.max_error.max(judged(piece));
            self.switch_at(h_event, y_event)?;
            if self.t.re() >= target.re() {
                return Ok(());
            }
        }
    }

    /// If the mode's switching function goes negative over the step of length `h` that
    /// ends in `y1`, find the crossing: the shortest step length whose end is past it.
    fn locate_switch(&mut self, y1: &[T; N], h: T, step: StepFn<N, T, S>) -> Option<(T, [T; N])> {
        let g0 = self.sys.switching(self.mode, &self.y)?.re().max(0.0);
        let g1 = self.sys.switching(self.mode, y1)?.re();
        if g1 >= 0.0 {
            return None;
        }
        // Illinois on g(step(h')) over [0, h], down to rounding of the step length. (Over
        // a dual scalar the trial steps carry derivatives too: a switch is located once
        // per shot, a few percent of its work.)
        let width = 4.0 * f64::EPSILON * (self.t.re().abs() + h.re().abs());
        let (sys, mode, t, y) = (self.sys, self.mode, self.t, self.y);
        let evaluations = &mut self.stats.evaluations;
        let (bracket, _) = events::illinois(
            (0.0, g0),
            (h.re(), g1),
            60,
            |c| {
                let yc = step(sys, mode, t, &y, T::constant(c), evaluations);
                match sys.switching(mode, &yc) {
                    Some(g) if g.re().is_finite() => Ok((g.re(), yc)),
                    // The end past the crossing found so far stands.
                    _ => Err(()),
                }
            },
            |b| b.width() <= width || b.b.1 == 0.0,
        );
        let h_event = bracket.b.0;
        if !T::DERIVATIVES {
            return Some((T::constant(h_event), bracket.b_data.unwrap_or(*y1)));
        }
        // The switch moves with the state: g(step(h*)) = 0 gives dh* = −dg / (∂g/∂h),
        // with dg the derivative of g at the fixed step h*, and ∂g/∂h the switching
        // function's rate along the step's end (of the discrete step, by a central
        // difference of its value: it enters only through the switch's place).
        let at = |c: T, evaluations: &mut usize| step(sys, mode, t, &y, c, evaluations);
        let y_fixed = if h_event == h.re() {
            *y1
        } else {
            at(T::constant(h_event), evaluations)
        };
        let g_fixed = sys.switching(mode, &y_fixed)?;
        let dh = 1e-6 * h_event.abs().max(f64::EPSILON);
        let g_plus = sys
            .switching(mode, &at(T::constant(h_event + dh), evaluations))?
            .re();
        let g_minus = sys
            .switching(mode, &at(T::constant(h_event - dh), evaluations))?
            .re();
        let rate = (g_plus - g_minus) / (2.0 * dh);
        let grazed = sys
            .grazing()
            .is_some_and(|least| (rate * h.re()).abs() < least);
        if !(rate.is_finite() && rate != 0.0) || grazed {
            return Some((T::constant(h_event), y_fixed));
        }
        // h* as a dual: its value, and the derivatives of −(g − g(h*)) / rate.
        let moved = (g_fixed - g_fixed.re()) * (-1.0 / rate) + h_event;
        Some((moved, at(moved, evaluations)))
    }

    fn adaptive(&mut self, t1: T, tol: Tolerances) -> Result<(), OdeError> {
        // Step lengths are chosen on the values; each accepted step is the fraction of
        // the interval it covers (as a replay of the grid steps it), so over a dual
        // scalar its length follows the end points.
        let span = self.span.re();
        let mut h = initial_step(span);
        let mut k1 = self.sys.rhs(self.mode, self.t, &self.y);
        self.stats.evaluations += 1;
        // A step rejected as the last one is retried shorter, not snapped back to the end:
        // near the end a shrunk step still lands within the snapping window, and the
        // same step would be rejected for ever.
        let mut retry_short = false;
        while self.t.re() < t1.re() {
            let snaps = self.t.re() + h >= t1.re() - 1e-12 * span;
            let last = snaps && !(retry_short && self.t.re() + h < t1.re());
            let h_try = match (last, T::DERIVATIVES) {
                (true, _) => t1 - self.t,
                (false, false) => T::constant(h),
                // The step's end as the fraction of the interval it reaches, which is what
                // a replay of the grid steps to: the step's value h (as on f64), its
                // derivatives those of t₀ + fraction × span − t.
                (false, true) => {
                    let fraction = (self.t.re() + h - self.t0.re()) / span;
                    (self.t0 + self.span * fraction - self.t).with_value(h)
                }
            };
            let (y1, k7, err) = dp5_with_error(
                self.sys,
                self.mode,
                self.t,
                &self.y,
                &k1,
                h_try,
                tol,
                &mut self.stats.evaluations,
            );
            if !err.is_finite() || err > 1.0 {
                self.stats.rejected += 1;
                if self.stats.rejected > self.max_steps {
                    return Err(OdeError::TooManySteps {
                        max: self.max_steps,
                    });
                }
                retry_short = last;
                let shrink = if err.is_finite() {
                    (0.9 * err.powf(-0.2)).clamp(0.1, 0.9)
                } else {
                    0.1
                };
                h = h_try.re() * shrink;
                if h < 1e-14 * (1.0 + self.t.re().abs()) {
                    return Err(OdeError::StepTooSmall { t: self.t.re() });
                }
                continue;
            }
            retry_short = false;
            let target = if last { t1 } else { self.t + h_try };
            match self.locate_switch(&y1, h_try, dp5_step_no_error) {
                None => {
                    self.accept_step(target, y1, true)?;
                    k1 = k7;
                }
                Some((h_event, y_event)) => {
                    self.switch_at(h_event, y_event)?;
                    k1 = self.sys.rhs(self.mode, self.t, &self.y);
                    self.stats.evaluations += 1;
                    if last && h_event.re() >= h_try.re() {
                        break;
                    }
                }
            }
            let grow = if err > 0.0 {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            } else {
                5.0
            };
            h = h_try.re() * grow;
        }
        Ok(())
    }
}

fn initial_step(span: f64) -> f64 {
    1e-3 * span
}

fn check_finite<const N: usize, T: Scalar>(y: &[T; N], t: f64) -> Result<(), OdeError> {
    if y.iter().all(|v| v.re().is_finite()) {
        Ok(())
    } else {
        Err(OdeError::NonFinite { t })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y' = -y + |t - 1|-type kink via modes: y' = a y, with a switching at y = 0.5.
    struct Decay;
    impl OdeSystem<2> for Decay {
        type Mode = bool; // true: fast decay while y > 0.5
        fn rhs(&self, fast: bool, t: f64, y: &[f64; 2]) -> [f64; 2] {
            let rate = if fast { -2.0 } else { -1.0 };
            [rate * y[0], t.cos()]
        }
        fn switching(&self, fast: bool, y: &[f64; 2]) -> Option<f64> {
            fast.then(|| y[0] - 0.5)
        }
        fn next_mode(&self, _: bool) -> bool {
            false
        }
    }

    fn exact(t: f64) -> f64 {
        // e^{-2t} until t* = ln 2 / 2, then 0.5 e^{-(t - t*)}.
        let ts = 0.5 * 2f64.ln();
        if t < ts {
            (-2.0 * t).exp()
        } else {
            0.5 * (-(t - ts)).exp()
        }
    }

    #[test]
    fn rk4_keeps_order_four_across_a_located_switch() {
        let err = |n| {
            let s = integrate(
                &Decay,
                true,
                0.0,
                [1.0, 0.0],
                2.0,
                Stepping::Rk4 { steps: n },
                false,
            )
            .unwrap();
            assert_eq!(s.stats.switches, 1);
            (s.end[0] - exact(2.0)).abs()
        };
        let order = (err(20) / err(40)).log2();
        assert!((order - 4.0).abs() < 0.2, "observed order {order}");
    }

    /// dy/dt = 1/√(1 − t): singular at the end t = 1, where y(1) = 2.
    struct SingularEnd;
    impl OdeSystem<1> for SingularEnd {
        type Mode = ();
        fn rhs(&self, _: (), t: f64, _: &[f64; 1]) -> [f64; 1] {
            [1.0 / (1.0 - t).sqrt()]
        }
    }

    /// A last step rejected (here: at the singular end itself) is retried shorter; it once
    /// snapped back to the same last step and was rejected for ever.
    #[test]
    fn a_rejected_last_step_is_retried_shorter_not_for_ever() {
        let tol = Tolerances {
            rtol: 1e-10,
            atol: 1e-10,
        };
        let r = integrate(
            &SingularEnd,
            (),
            0.0,
            [0.0],
            1.0,
            Stepping::Adaptive(tol),
            false,
        );
        match r {
            // The end is not reached (every step onto it is rejected), and that is said.
            Err(OdeError::StepTooSmall { t }) => assert!(t > 1.0 - 1e-12 && t < 1.0, "{t}"),
            other => panic!("{other:?}"),
        }
    }

    /// The hang guard bounds the steps an integration adds, not those it is given: RK4 at
    /// the guard's own count, with a switch (one step more), integrates.
    #[test]
    fn rk4_takes_every_step_it_is_given_and_its_switch() {
        let s = integrate(
            &Decay,
            true,
            0.0,
            [1.0, 0.0],
            2.0,
            Stepping::Rk4 { steps: MAX_STEPS },
            false,
        )
        .unwrap();
        assert_eq!(s.stats.switches, 1);
        assert_eq!(s.stats.steps, MAX_STEPS + 1);
        assert!((s.end[0] - exact(2.0)).abs() < 1e-12);
    }

    #[test]
    fn adaptive_error_falls_with_tolerance_and_replay_matches() {
        let mut last = f64::INFINITY;
        for rtol in [1e-4, 1e-7, 1e-10] {
            let tol = Tolerances { rtol, atol: rtol };
            let s = integrate(
                &Decay,
                true,
                0.0,
                [1.0, 0.0],
                2.0,
                Stepping::Adaptive(tol),
                false,
            )
            .unwrap();
            let e = (s.end[0] - exact(2.0))
                .abs()
                .max((s.end[1] - 2f64.sin()).abs());
            assert!(e < 50.0 * rtol && e < last, "rtol {rtol}: error {e}");
            last = e;
            let r = integrate(
                &Decay,
                true,
                0.0,
                [1.0, 0.0],
                2.0,
                Stepping::Replay(&s.grid, tol),
                false,
            )
            .unwrap();
            assert!((r.end[0] - s.end[0]).abs() < 1e-3 * rtol);
            // Replayed, the adaptive grid passes its own error test, and fails a far
            // tighter one.
            assert!(r.max_error <= 1.0, "rtol {rtol}: {}", r.max_error);
            let tighter = Tolerances {
                rtol: 1e-3 * rtol,
                atol: 1e-3 * rtol,
            };
            let t = integrate(
                &Decay,
                true,
                0.0,
                [1.0, 0.0],
                2.0,
                Stepping::Replay(&s.grid, tighter),
                false,
            )
            .unwrap();
            assert!(t.max_error > 1.0, "rtol {rtol}: {}", t.max_error);
            assert_eq!(t.end, r.end);
        }
    }
}

#[cfg(test)]
mod sensitivity_tests {
    use super::*;
    use crate::numerics::dual::{Dual, Scalar};

    /// y' = −2y (fast) while y > c, then y' = −y + sin t: a kink at the switch, which
    /// depends on the state and on c.
    struct Kinked<T> {
        c: T,
    }
    impl<T: Scalar> OdeSystem<1, T> for Kinked<T> {
        type Mode = bool;
        fn rhs(&self, fast: bool, t: T, y: &[T; 1]) -> [T; 1] {
            if fast {
                [y[0] * -2.0]
            } else {
                [-y[0] + t.sin() * 0.1 + self.c * 0.3]
            }
        }
        fn switching(&self, fast: bool, y: &[T; 1]) -> Option<T> {
            fast.then(|| y[0] - self.c)
        }
        fn next_mode(&self, _: bool) -> bool {
            false
        }
    }

    #[test]
    fn a_switch_moves_with_the_state_in_the_derivative() {
        for stepping in [
            Stepping::Rk4 { steps: 7 },
            Stepping::Adaptive(Tolerances {
                rtol: 1e-4,
                atol: 1e-4,
            }),
        ] {
            let run = |y0: Dual<2>, c: Dual<2>, s: Stepping<'_>| {
                integrate(
                    &Kinked { c },
                    true,
                    Dual::constant(0.0),
                    [y0],
                    Dual::constant(2.0),
                    s,
                    false,
                )
                .unwrap()
            };
            let seg = run(Dual::variable(1.0, 0), Dual::variable(0.4, 1), stepping);
            assert_eq!(seg.stats.switches, 1);
            let replay = match stepping {
                Stepping::Adaptive(tol) => Stepping::Replay(&seg.grid, tol),
                s => s,
            };
            let plain = |y0: f64, c: f64| {
                integrate(&Kinked { c }, true, 0.0, [y0], 2.0, replay, false)
                    .unwrap()
                    .end[0]
            };
            let h = 1e-5;
            let d_y0 = (plain(1.0 + h, 0.4) - plain(1.0 - h, 0.4)) / (2.0 * h);
            let d_c = (plain(1.0, 0.4 + h) - plain(1.0, 0.4 - h)) / (2.0 * h);
            let exact = seg.end[0].derivatives;
            // Both methods' steps are fixed fractions of the interval (the adaptive run's
            // as its replay takes them, the switch off the grid): the derivative is the
            // map's to rounding.
            assert!((exact[0] - d_y0).abs() < 1e-8, "{exact:?} {d_y0}");
            assert!((exact[1] - d_c).abs() < 1e-8, "{exact:?} {d_c}");
        }
    }
}

//! The walk: from a start, point by point (predictor, corrector, events, marks, step
//! control) to a bound of the parameter, a terminal event, or a stop short of them.

use super::branch::{Branch, BranchPoint, ContinuationError, Event, Stop};
use super::landing::{marks_at_start, Passed};
use super::settings::ContinuationSettings;
use super::step_control::{progress_check, step_factor};
use super::walker::{Tangents, Walker};
use crate::numerics::error::{Error, Result};
use crate::numerics::problem::ContinuationProblem;
use nalgebra::DVector;

/// Unwrap, or end the walk with [`Stop::Failed`] at the last point (keeping the branch).
macro_rules! or_stop {
    ($walk:lifetime, $e:expr, $p:expr) => {
        match $e {
            Ok(v) => v,
            Err(error) => break $walk Stop::Failed { p: $p, error },
        }
    };
}

/// Where a branch starts: a solution x at p, and the direction it leaves in.
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    /// The solution's unknowns.
    pub x: DVector<f64>,
    /// Its parameter.
    pub p: f64,
    /// The initial tangent (x, p), where given (a singular start, such as a branch
    /// leaving a fold, needs it); otherwise the null vector of [F_x | F_p] there.
    pub tangent: Option<DVector<f64>>,
    /// The sign of dp/ds the computed tangent is oriented by (+1: increasing p).
    pub direction: f64,
}

impl Start {
    /// The solution `x` at `p`, leaving towards increasing p.
    pub fn new(x: DVector<f64>, p: f64) -> Self {
        Start {
            x,
            p,
            tangent: None,
            direction: 1.0,
        }
    }
    /// Leaving towards decreasing p.
    pub fn decreasing(mut self) -> Self {
        self.direction = -1.0;
        self
    }
    /// Leaving towards `p` (increasing where it is the start's own).
    pub fn towards(mut self, p: f64) -> Self {
        self.direction = if p >= self.p { 1.0 } else { -1.0 };
        self
    }
    /// Leaving along `tangent` (x, p), which need not be normalised.
    pub fn tangent(mut self, tangent: DVector<f64>) -> Self {
        self.tangent = Some(tangent);
        self
    }
}

/// Observes a walk: told of each accepted point (e.g. a progress display, or to collect
/// points as they come), and asked before each step whether to stop. Every method has a
/// default that does nothing; `()` observes nothing, and a closure `FnMut(&BranchPoint)`
/// observes the points.
pub trait Observer {
    /// A point was accepted.
    fn point(&mut self, _point: &BranchPoint) {}
    /// Whether the walk is to stop before its next step (its caller was interrupted): it
    /// then ends with [`Stop::Cancelled`], keeping the points found.
    fn cancelled(&mut self) -> bool {
        false
    }
}

impl Observer for () {}

impl<F: FnMut(&BranchPoint)> Observer for F {
    fn point(&mut self, point: &BranchPoint) {
        self(point)
    }
}

impl Walker<'_> {
    /// The next point from `last` at arclength `ds`. A step that would reach or cross a
    /// bound of the parameter lands on it directly: the problem need not be defined
    /// beyond it (e.g. a parameter ending at 0).
    fn step(&mut self, last: &BranchPoint, ds: f64) -> Result<BranchPoint> {
        let n = self.problem.dim();
        let predicted_p = last.p + ds * last.tangent[n];
        let crossed = [self.settings.p_min(), self.settings.p_max()]
            .into_iter()
            .find(|&bound| (predicted_p - bound) * (last.p - bound) <= 0.0 && last.p != bound);
        if let Some(bound) = crossed {
            let predicted = BranchPoint {
                x: &last.x + last.tangent.rows(0, n) * ds,
                p: predicted_p,
                tangent: last.tangent.clone(),
                iterations: 0,
                jacobian: None,
            };
            if let Ok(end) = self.land(last, &predicted, bound) {
                return Ok(end);
            }
        }
        self.correct(last, ds, None, Tangents::Chord)
    }

    /// The initial unit tangent: the start's, or the null vector of [F_x | F_p] oriented
    /// by its direction.
    fn initial_tangent(&mut self, start: &Start) -> Result<DVector<f64>> {
        let n = self.problem.dim();
        match &start.tangent {
            Some(t) => self
                .metric
                .normalize(t.clone())
                .ok_or(Error::Input("the initial tangent is zero")),
            None => {
                let jac = self.refresh(
                    super::corrector::Equations::Problem(self.problem),
                    &start.x,
                    start.p,
                    0.0,
                )?;
                let mut hint = DVector::zeros(n + 1);
                hint[n] = start.direction.signum();
                self.tangent(&jac, &hint)
                    .ok_or(Error::Singular("start: give the initial tangent"))
            }
        }
    }
}

/// The branch of `problem` from `start`, within the settings' parameter bounds
/// ([`super::SettingsBuilder::p_min`], [`super::SettingsBuilder::p_max`]): complete
/// where it reached a bound, a terminal event or an asymptote, and otherwise
/// [`ContinuationError::Short`] with the branch as far as it got. `observer` is told of
/// each accepted point (the start and a landed end are the branch's first and last
/// points, not observed). A problem behind `&dyn ContinuationProblem` will do.
pub fn continuation(
    problem: &dyn ContinuationProblem,
    start: Start,
    settings: &ContinuationSettings,
    observer: &mut dyn Observer,
) -> std::result::Result<Branch, ContinuationError> {
    let n = problem.dim();
    if start.x.len() != n || start.tangent.as_ref().is_some_and(|t| t.len() != n + 1) {
        return Err(ContinuationError::Start(Error::Input(
            "the start's state has not the problem's dimension, or its tangent not one more",
        )));
    }
    if !(start.p >= settings.p_min() && start.p <= settings.p_max()) {
        return Err(ContinuationError::Start(Error::Input(
            "the start's parameter lies outside [p_min, p_max]",
        )));
    }
    let mut walker = Walker::new(problem, settings);
    let metric = walker.metric;
    let tangent = walker
        .initial_tangent(&start)
        .map_err(ContinuationError::Start)?;
    let (p0, direction) = (start.p, start.direction);
    let start = BranchPoint {
        x: start.x,
        p: start.p,
        tangent,
        iterations: 0,
        jacobian: None,
    };
    // A start on a bound that heads out of [p_min, p_max] has arrived already.
    let outward = |bound: f64, sign: f64| start.p == bound && sign * start.tangent[n] > 0.0;
    if outward(settings.p_max(), 1.0) || outward(settings.p_min(), -1.0) {
        return Ok(Branch {
            marks: marks_at_start(settings, &start),
            points: vec![start],
            events: Vec::new(),
            stop: Stop::Reached,
            work: walker.work,
        });
    }
    let mut monitors_prev = walker
        .monitor_values(&start.x, start.p)
        .map_err(ContinuationError::Start)?;
    let mut marks = marks_at_start(settings, &start);
    let mut points = vec![start];
    // Arclength from the start at each point.
    let mut arcs = vec![0.0];
    let mut events = Vec::new();
    let mut ds = settings.ds();
    // The parameter's span the branch is headed across: to the bound it heads for, or
    // the other, or the start's own size where it is unbounded.
    let bound_ahead = if direction > 0.0 {
        settings.p_max()
    } else {
        settings.p_min()
    };
    let span = [bound_ahead, settings.p_min(), settings.p_max()]
        .into_iter()
        .map(|b| (b - p0).abs())
        .find(|d| d.is_finite() && *d > 0.0)
        .unwrap_or(1.0 + p0.abs());
    let stop = 'walk: loop {
        if points.len() >= settings.max_points() {
            break Stop::TooManyPoints;
        }
        let last = points.last().expect("branch has a start").clone();
        if problem.out_of_work() {
            break Stop::OutOfWork { p: last.p };
        }
        if observer.cancelled() {
            break Stop::Cancelled { p: last.p };
        }
        let next = match walker.step(&last, ds) {
            Ok(p) => p,
            Err(error) => match walker.reject(&mut ds, last.p, error) {
                Some(stop) => break stop,
                None => continue,
            },
        };
        let (mut last, mut next) = (last, next);
        let accepted_as = or_stop!('walk, walker.confirm_tangents(&mut last, &mut next), last.p);
        if let Some(stored) = points.last_mut() {
            // The branch keeps the confirmed tangent, not the one it was accepted with.
            stored.tangent.clone_from(&last.tangent);
        }
        // A tangent accepted with the wrong sign: a fold on the step before `last` (the
        // start has none before it; a start's tangent may be the caller's).
        let step_before = accepted_as
            .and_then(|_| points.len().checked_sub(2))
            .map(|k| points[k].clone());
        walker.predictor.probe(&metric, &last, &next);
        let monitors_next = or_stop!('walk, walker.monitor_values(&next.x, next.p), last.p);
        // A start outside the region a terminal monitor bounds, whose first step stays
        // outside and heads no nearer, is no branch in that region: it ends at its start.
        // (A start on the boundary that steps inside, like the free sphere's point
        // contact, goes on, and so does one that heads inside.)
        if points.len() == 1 {
            let outside = (0..monitors_prev.len()).find(|&i| {
                let (before, after) = (monitors_prev[i], monitors_next[i]);
                walker.monitors[i].terminal && before <= 0.0 && after <= before
            });
            if let Some(i) = outside {
                events.push(Event {
                    kind: walker.monitor_event(i),
                    point: last.clone(),
                    terminal: true,
                    converged: true,
                    bracket: (last.p, last.p),
                });
                break Stop::Terminal(walker.monitor_event(i));
            }
        }
        let found = or_stop!(
            'walk,
            walker.events_between(&last, &next, (&monitors_prev, &monitors_next), step_before.as_ref()),
            last.p
        );
        let terminal = found.iter().position(|(_, e)| e.terminal);
        // End value and marks passed before any terminal event.
        let passed = Passed {
            last: &last,
            next: &next,
            limit: terminal.map_or(f64::INFINITY, |k| found[k].0),
            metric,
        };
        or_stop!('walk, walker.land_marks(&passed, &mut marks), last.p);
        // A bound passed before any terminal event (`passed` stops at the first) ends the
        // branch there: events beyond it are outside [p_min, p_max] and not kept.
        let bound = [settings.p_min(), settings.p_max()]
            .into_iter()
            .find(|&b| b != last.p && passed.contains(b));
        if let Some(bound) = bound {
            let at = passed.arclength_of(bound);
            events.extend(
                found
                    .iter()
                    .filter(|(s, _)| *s <= at)
                    .map(|(_, e)| e.clone()),
            );
            let end = if next.p == bound {
                next
            } else {
                or_stop!('walk, walker.land(&last, &next, bound), last.p)
            };
            points.push(end);
            break Stop::Reached;
        }
        let before_terminal = terminal.map_or(found.len(), |k| k + 1);
        events.extend(found.iter().take(before_terminal).map(|(_, e)| e.clone()));
        if let Some(k) = terminal {
            let point = found[k].1.point.clone();
            if point != last {
                points.push(point);
            }
            break Stop::Terminal(found[k].1.kind);
        }
        monitors_prev = monitors_next;
        if let Some(restarted) = walker.predictor.accept(&metric, &last, &next) {
            // Nor does the chord Jacobian extrapolate from before a break.
            walker.chord.forget_before(restarted);
        }
        // (A residual floor is judged from the new point afresh.)
        walker.floor_from = None;
        observer.point(&next);
        ds = (ds * step_factor(next.iterations, settings))
            .clamp(settings.ds_min(), settings.ds_max());
        points.push(next);
        arcs.push(walker.predictor.arc);
        if let Some(stop) = progress_check(&points, &arcs, span, settings.stall_window()) {
            break stop;
        }
    };
    marks.sort_by_key(|(i, _)| *i);
    let branch = Branch {
        points,
        events,
        marks,
        stop,
        work: walker.work,
    };
    if branch.stop.is_complete() {
        Ok(branch)
    } else {
        Err(ContinuationError::Short(Box::new(branch)))
    }
}

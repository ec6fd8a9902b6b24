//! The walk: predictor, corrector, events, marks and step control, point by point.

use super::branch::{Branch, BranchPoint, ContinuationWork, Event, EventKind, Stop};
use super::corrector::Anchor;
use super::landing::{marks_at_start, Passed};
use super::predictor::{Metric, HISTORY};
use super::settings::ContinuationSettings;
use super::step_control::{progress_check, step_factor};
use crate::numerics::linalg::append;
use crate::numerics::newton::LuCache;
use crate::numerics::problem::ContinuationProblem;
use nalgebra::{DMatrix, DVector};

/// Unwrap, or end the walk with [`Stop::Failed`] at the last point (keeping the branch).
macro_rules! or_stop {
    ($walk:lifetime, $e:expr, $p:expr) => {
        match $e {
            Ok(v) => v,
            Err(reason) => break $walk Stop::Failed { p: $p, reason },
        }
    };
}

/// Driver state for one branch.
pub(super) struct Walker<'a> {
    pub(super) problem: &'a dyn ContinuationProblem,
    pub(super) settings: &'a ContinuationSettings,
    pub(super) metric: Metric,
    pub(super) work: ContinuationWork,
    /// [F_x | F_p] of an earlier point: the next corrector's chord Jacobian
    /// (Broyden-updated along the way where the settings ask for it).
    pub(super) jacobian: Option<DMatrix<f64>>,
    /// The factorisation of the last bordered matrix, shared by correctors and tangents.
    pub(super) lu: LuCache,
    /// Set when the last corrector stopped at the residual's rounding floor.
    pub(super) floor: Option<f64>,
    /// The branch's curvature vector dt/ds at the last accepted point (z, dt/ds), from
    /// the tangents at its two ends: the predictor's second-order term.
    pub(super) bend: Option<(DVector<f64>, DVector<f64>)>,
    /// The last accepted points with their arclength from the start, oldest first.
    pub(super) history: Vec<(f64, DVector<f64>)>,
    /// Points solved beyond the last accepted one, with their arclength: the step's next
    /// point and an event location's iterates. Landings and locations interpolate
    /// between them and the history (cleared when a point is accepted).
    pub(super) probes: Vec<(f64, DVector<f64>)>,
    /// The monitor events located on the current step, by arclength and point: the
    /// branch may have a kink there, so a landing interpolates on its own side of each,
    /// and the prediction after the step starts again from the last.
    pub(super) breaks: Vec<(f64, DVector<f64>)>,
    /// Arclength of the last accepted point from the start.
    pub(super) arc: f64,
    /// Compute every tangent from a fresh Jacobian (while a fold is located: its test
    /// function is the tangent itself).
    pub(super) exact_tangents: bool,
    /// The last two freshly computed Jacobians with the arclength where they were taken:
    /// between refreshes the chord Jacobian is their linear extrapolation, so its error
    /// grows with the square of the distance instead of linearly.
    pub(super) anchors: Vec<Anchor>,
}

impl<'a> Walker<'a> {
    pub(super) fn new<P: ContinuationProblem>(
        problem: &'a P,
        settings: &'a ContinuationSettings,
    ) -> Self {
        Walker {
            problem: problem as &dyn ContinuationProblem,
            settings,
            metric: Metric {
                n: problem.dim(),
                theta: settings.theta(),
            },
            work: ContinuationWork::default(),
            jacobian: None,
            lu: LuCache::default(),
            floor: None,
            bend: None,
            history: Vec::new(),
            probes: Vec::new(),
            breaks: Vec::new(),
            arc: 0.0,
            exact_tangents: false,
            anchors: Vec::new(),
        }
    }

    /// `next` is accepted after `last`: the arclength walked, and the curvature the next
    /// predictor bends by.
    pub(super) fn accept(&mut self, last: &BranchPoint, next: &BranchPoint) {
        let step = self.metric.along(last, next);
        let z_last = append(&last.x, last.p);
        if self.history.last().map(|(_, z)| z) != Some(&z_last) {
            self.history.clear();
            self.history.push((self.arc, z_last));
        }
        self.probes.clear();
        // An event located on the step may be a kink: the prediction then starts again
        // from it, so that neither the polynomial nor the bend runs across the jump in
        // slope (until the history is full again, along the tangent at `next`).
        let restart = std::mem::take(&mut self.breaks)
            .into_iter()
            .max_by(|a, b| a.0.total_cmp(&b.0));
        self.arc += step;
        if let Some(event) = restart {
            // Nor does the chord Jacobian extrapolate from before it.
            self.anchors.retain(|a| a.arc >= event.0);
            self.history.clear();
            self.history.push(event);
        }
        self.history.push((self.arc, append(&next.x, next.p)));
        if self.history.len() > HISTORY {
            self.history.remove(0);
        }
        self.bend = (step > 0.0 && self.history.len() > 2).then(|| {
            let bend = (&next.tangent - &last.tangent) / step;
            (append(&next.x, next.p), bend)
        });
    }
}

impl Walker<'_> {
    /// The next point from `last` at arclength `ds`. A step that would reach or cross the
    /// end value lands on it directly: the problem need not be defined beyond the end
    /// (e.g. a parameter ending at 0).
    pub(super) fn step(
        &mut self,
        last: &BranchPoint,
        ds: f64,
        p_end: f64,
    ) -> Result<BranchPoint, String> {
        let n = self.problem.dim();
        let predicted_p = last.p + ds * last.tangent[n];
        if (predicted_p - p_end) * (last.p - p_end) <= 0.0 && last.p != p_end {
            let predicted = BranchPoint {
                x: &last.x + last.tangent.rows(0, n) * ds,
                p: predicted_p,
                tangent: last.tangent.clone(),
                iterations: 0,
                jacobian: None,
            };
            if let Ok(end) = self.land(last, &predicted, p_end) {
                return Ok(end);
            }
        }
        self.correct(last, ds)
    }
}

/// The initial unit tangent: `tangent0`, or the null vector of [F_x | F_p] oriented
/// towards `p_end`.
fn initial_tangent(
    walker: &mut Walker<'_>,
    x0: &DVector<f64>,
    p0: f64,
    p_end: f64,
    tangent0: Option<DVector<f64>>,
) -> Result<DVector<f64>, String> {
    let n = walker.problem.dim();
    match tangent0 {
        Some(t) => walker
            .metric
            .normalize(t)
            .ok_or_else(|| "the initial tangent is zero".to_string()),
        None => {
            let jac = walker.refresh(walker.problem, x0, p0, 0.0)?;
            let mut hint = DVector::zeros(n + 1);
            hint[n] = (p_end - p0).signum();
            Ok(walker
                .tangent(&jac, &hint)
                .ok_or("singular start: give the initial tangent")?)
        }
    }
}

/// Continue from the solution `x0` at `p0` towards `p_end`. `tangent0` is the initial
/// tangent (x, p), or `None` to take the null vector of [F_x | F_p] oriented towards
/// `p_end` (a singular start, such as a branch leaving a fold, needs it given).
/// `on_point` observes each accepted point (progress display).
pub fn continuation<P: ContinuationProblem>(
    problem: &P,
    x0: DVector<f64>,
    p0: f64,
    p_end: f64,
    tangent0: Option<DVector<f64>>,
    settings: &ContinuationSettings,
    on_point: &dyn Fn(&BranchPoint),
) -> Result<Branch, String> {
    let mut walker = Walker::new(problem, settings);
    let metric = walker.metric;
    let tangent = initial_tangent(&mut walker, &x0, p0, p_end, tangent0)?;
    let start = BranchPoint {
        x: x0,
        p: p0,
        tangent,
        iterations: 0,
        jacobian: None,
    };
    let mut monitors_prev = problem.monitors(&start.x, start.p)?;
    let mut marks = marks_at_start(settings, &start);
    let mut points = vec![start];
    // Arclength from the start at each point.
    let mut arcs = vec![0.0];
    let mut events = Vec::new();
    let mut ds = settings.ds();
    let stop = 'walk: loop {
        if points.len() >= settings.max_points() {
            break Stop::TooManyPoints;
        }
        let last = points.last().expect("branch has a start").clone();
        if problem.out_of_work() {
            break Stop::OutOfWork { p: last.p };
        }
        let next = match walker.step(&last, ds, p_end) {
            Ok(p) => p,
            Err(reason) => match walker.reject(&mut ds, last.p, reason) {
                Some(stop) => break stop,
                None => continue,
            },
        };
        let (mut last, mut next) = (last, next);
        or_stop!('walk, walker.confirm_tangents(&mut last, &mut next), last.p);
        walker.probe(&last, &next);
        let monitors_next = or_stop!('walk, problem.monitors(&next.x, next.p), last.p);
        // A start outside the region a terminal monitor bounds, whose first step stays
        // outside and heads no nearer, is no branch in that region: it ends at its start.
        // (A start on the boundary that steps inside, like the free sphere's point
        // contact, goes on, and so does one that heads inside.)
        if points.len() == 1 {
            let outside = (0..monitors_prev.len()).find(|&i| {
                let (before, after) = (monitors_prev[i], monitors_next[i]);
                problem.monitor_is_terminal(i) && before <= 0.0 && after <= before
            });
            if let Some(i) = outside {
                events.push(Event {
                    kind: EventKind::Monitor(i),
                    point: last.clone(),
                    terminal: true,
                    converged: true,
                    bracket: (last.p, last.p),
                });
                break Stop::Terminal(EventKind::Monitor(i));
            }
        }
        let found = or_stop!(
            'walk,
            walker.events_between(&last, &next, &monitors_prev, &monitors_next),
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
        let reaches_end = passed.contains(p_end);
        let before_terminal = terminal.map_or(found.len(), |k| k + 1);
        events.extend(found.iter().take(before_terminal).map(|(_, e)| e.clone()));
        if let Some(k) = terminal {
            let point = found[k].1.point.clone();
            if point != last {
                points.push(point);
            }
            break Stop::Terminal(found[k].1.kind);
        }
        if reaches_end {
            let end = if next.p == p_end {
                next
            } else {
                or_stop!('walk, walker.land(&last, &next, p_end), last.p)
            };
            points.push(end);
            break Stop::Reached;
        }
        monitors_prev = monitors_next;
        walker.accept(&last, &next);
        on_point(&next);
        ds = (ds * step_factor(next.iterations, settings))
            .clamp(settings.ds_min(), settings.ds_max());
        points.push(next);
        arcs.push(walker.arc);
        if let Some(stop) = progress_check(&points, &arcs, (p_end - p0).abs()) {
            break stop;
        }
    };
    marks.sort_by_key(|(i, _)| *i);
    Ok(Branch {
        points,
        events,
        marks,
        stop,
        work: walker.work,
    })
}

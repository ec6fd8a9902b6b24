//! What a walk computes: branch points, located events, why it ended, its work.

use crate::format::Exact;
use crate::numerics::error::Error;
use nalgebra::{DMatrix, DVector};

/// A point on the branch.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchPoint {
    /// Unknowns.
    pub x: DVector<f64>,
    /// Parameter.
    pub p: f64,
    /// Unit tangent (x, p) with the branch's orientation.
    pub tangent: DVector<f64>,
    /// Corrector iterations spent on it.
    pub iterations: u64,
    /// The engine's [F_x | F_p] at (or, for a located monitor event, the corrector's chord
    /// Jacobian near) the point, for points that leave the walk (marks, events, the end)
    /// where the settings keep them ([`super::SettingsBuilder::keep_jacobians`]): a
    /// later solve at or near them can start from it instead of differentiating.
    pub jacobian: Option<DMatrix<f64>>,
}

/// What happened at an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// Monitor `index` changed sign.
    Monitor(usize),
    /// The parameter component of the tangent changed sign.
    Fold,
    /// The state's size ‖x‖∞ reached the settings' bound (terminal).
    StateBound,
}

impl std::fmt::Display for EventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EventKind::Monitor(i) => write!(f, "a sign change of monitor {i}"),
            EventKind::Fold => f.write_str("a fold"),
            EventKind::StateBound => f.write_str("the state bound"),
        }
    }
}

/// A located event.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Kind.
    pub kind: EventKind,
    /// The point on the branch where it happens.
    pub point: BranchPoint,
    /// Whether it ended the branch.
    pub terminal: bool,
    /// Whether the location converged (the bracket shrank to the event tolerance, a
    /// fold's refinement met the Newton tolerance, or an affine monitor's corrector on
    /// its hyperplane converged). A terminal event that could not be located at all is
    /// reported at the last admissible point with `false`.
    pub converged: bool,
    /// The parameter values at the ends of the final bracket (the point's own, twice,
    /// where an affine monitor was located on its hyperplane).
    pub bracket: (f64, f64),
}

/// Why the branch ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// Reached a bound of the parameter ([`super::SettingsBuilder::p_min`],
    /// [`super::SettingsBuilder::p_max`]), landing on it exactly.
    Reached,
    /// A terminal event.
    Terminal(EventKind),
    /// The step size fell below `ds_min`.
    StepTooSmall {
        /// Last parameter value reached.
        p: f64,
        /// Why the last corrector failed.
        error: Error,
    },
    /// `max_points` reached.
    TooManyPoints,
    /// The corrector cannot lower the residual below `residual`, above the tolerance,
    /// and its increments are already of rounding size: the equations' rounding floor.
    ResidualFloor {
        /// Last parameter value reached.
        p: f64,
        /// The floor reached.
        residual: f64,
    },
    /// The parameter stalled while unknown `unknown` ran off: over the last points p moved
    /// by a negligible part of the arclength while the unknown grew from `from` to `to`.
    Runaway {
        /// Last parameter value reached (the value p approaches).
        p: f64,
        /// Index of the unknown that runs off.
        unknown: usize,
        /// Its value at the start of the window.
        from: f64,
        /// Its value at the end.
        to: f64,
    },
    /// No progress: over the last `points` points p moved by only `moved`.
    Stalled {
        /// Last parameter value reached.
        p: f64,
        /// How far p moved over the window.
        moved: f64,
        /// The window's points.
        points: usize,
    },
    /// The problem's work budget was spent ([`crate::numerics::problem::ContinuationProblem::out_of_work`]).
    OutOfWork {
        /// Last parameter value reached.
        p: f64,
    },
    /// A solve past the last point failed (event location, landing, monitors).
    Failed {
        /// Last parameter value reached.
        p: f64,
        /// What failed.
        error: Error,
    },
    /// Its observer asked it to stop ([`super::Observer::cancelled`]).
    Cancelled {
        /// Last parameter value reached.
        p: f64,
    },
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Reached => f.write_str("reached the end value"),
            Stop::Terminal(kind) => write!(f, "ended at {kind}"),
            Stop::StepTooSmall { p, error } => {
                write!(f, "the step fell below ds_min at p = {} ({error})", Exact(*p))
            }
            Stop::TooManyPoints => f.write_str("the point limit was reached"),
            Stop::ResidualFloor { p, residual } => write!(
                f,
                "the residual cannot be lowered below {residual:.2e} at p = {p} (its rounding floor)"
            ),
            Stop::Runaway {
                p,
                unknown,
                from,
                to,
            } => write!(
                f,
                "unknown {unknown} runs off (from {from:.3e} to {to:.3e}) while p approaches {p}"
            ),
            Stop::Stalled { p, moved, points } => write!(
                f,
                "no progress: p moved by {moved:.2e} over the last {points} points, at p = {p}"
            ),
            Stop::OutOfWork { p } => {
                write!(f, "the work budget was spent at p = {}", Exact(*p))
            }
            Stop::Failed { p, error } => {
                write!(f, "a solve failed after p = {}: {error}", Exact(*p))
            }
            Stop::Cancelled { p } => write!(f, "stopped on request at p = {}", Exact(*p)),
        }
    }
}

/// Work counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ContinuationWork {
    /// Corrector (and landing) Newton iterations.
    pub newton_iterations: u64,
    /// Residual evaluations.
    pub residual_evaluations: u64,
    /// Jacobian evaluations.
    pub jacobian_evaluations: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
    /// LU factorisations of the corrector's bordered matrix.
    pub factorisations: u64,
}

/// A computed branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Points in order of arclength.
    pub points: Vec<BranchPoint>,
    /// Located events in order.
    pub events: Vec<Event>,
    /// Points exactly at the marks, with the mark's index in the settings.
    pub marks: Vec<(usize, BranchPoint)>,
    /// Why it ended.
    pub stop: Stop,
    /// Work.
    pub work: ContinuationWork,
}

impl Stop {
    /// Whether the branch ended where it ends (a parameter bound, a terminal event, an
    /// asymptote it runs off along), rather than stopping short of that.
    pub fn is_complete(&self) -> bool {
        matches!(
            self,
            Stop::Reached | Stop::Terminal(_) | Stop::Runaway { .. }
        )
    }
}

impl Branch {
    /// The located folds, in order.
    pub fn folds(&self) -> impl Iterator<Item = &Event> {
        self.events_of(EventKind::Fold)
    }

    /// The located events of one kind, in order.
    pub fn events_of(&self, kind: EventKind) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(move |e| e.kind == kind)
    }

    /// The last point.
    pub fn last(&self) -> &BranchPoint {
        self.points.last().expect("a branch has its start")
    }
}

/// Why a continuation returned no complete branch.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContinuationError {
    /// It could not start (the start's tangent or monitors).
    #[error("{0}")]
    Start(Error),
    /// It stopped short: the branch as far as it got, with [`Branch::stop`] saying why
    /// (never [`Stop::is_complete`]).
    #[error("{}", .0.stop)]
    Short(Box<Branch>),
}

impl ContinuationError {
    /// The branch as far as it got, or why it could not start: for a caller that reads a
    /// short branch's stop itself (`continuation(..).or_else(ContinuationError::into_branch)`).
    pub fn into_branch(self) -> Result<Branch, Error> {
        match self {
            ContinuationError::Start(e) => Err(e),
            ContinuationError::Short(b) => Ok(*b),
        }
    }

    /// The branch as far as it got, where it started.
    pub fn branch(&self) -> Option<&Branch> {
        match self {
            ContinuationError::Start(_) => None,
            ContinuationError::Short(b) => Some(b),
        }
    }
}

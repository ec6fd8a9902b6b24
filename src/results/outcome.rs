//! How a branch ended.

use crate::cell::observables::Violation;
use crate::format::Exact;
use crate::model::Swept;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A place on a branch: the swept group at a value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct At {
    /// What is swept.
    pub param: Swept,
    /// Its value.
    pub value: f64,
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}", self.param, Exact(self.value))
    }
}

/// A boundary of the admissible region at which a branch stops by design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Boundary {
    /// A validity condition of MODEL.md §7 fails beyond it.
    Invalid(Violation),
    /// The contact shrinks to a point the residual no longer resolves.
    ContactVanished,
    /// The groups leave the model's domain: P0 reaches 0.
    OutsideDomain,
    /// With bending: the contact has shrunk far inside the boundary layer (MODEL.md §11),
    /// where its radius falls exponentially along the branch and the pieces no longer
    /// resolve it.
    SmallContact {
        /// ū_c at the last point.
        contact_radius: f64,
        /// ℓ there.
        boundary_layer: f64,
    },
    /// The swept group approaches a limit while an unknown of the solution grows without
    /// bound.
    Runaway {
        /// The unknown, in words.
        unknown: &'static str,
        /// Its value when the runaway was first seen (50 points earlier).
        from: f64,
        /// Its value where the branch stopped.
        to: f64,
    },
}

impl fmt::Display for Boundary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Boundary::Invalid(v) => write!(f, "{v} ({})", v.name()),
            Boundary::ContactVanished => f.write_str(
                "the contact vanishes: the residual no longer resolves the contact angle",
            ),
            Boundary::OutsideDomain => f.write_str(
                "the groups leave the model's domain: P0 reaches 0 (r0^2 (1 - zeta) = 4), \
                 where the sphere is no longer inflated",
            ),
            Boundary::SmallContact {
                contact_radius,
                boundary_layer,
            } => write!(
                f,
                "the contact became too small: its radius is down to \
                 {contact_radius:.3e}, a tenth of the bending boundary layer's width \
                 {boundary_layer:.3e} (or less), and shrinks exponentially from here"
            ),
            Boundary::Runaway { unknown, from, to } => write!(
                f,
                "the solution runs off: {unknown} went from {from:.4} to {to:.4} over the last \
                 50 points while the parameter hardly moved (it approaches the value above)"
            ),
        }
    }
}

/// Why a branch could not go on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Failure {
    /// The branch could not be started (its start solution, or the event it tracks, was
    /// not found).
    Start(String),
    /// The arclength step fell below its minimum.
    StepTooSmall {
        /// The minimum step.
        ds_min: f64,
        /// Why the last corrector failed.
        reason: String,
    },
    /// The point limit was reached.
    MaxPoints(usize),
    /// The branch made no progress: over the last `points` points the swept group moved
    /// by only `moved`.
    Stalled {
        /// How far it moved.
        moved: f64,
        /// Over this many points.
        points: usize,
    },
    /// The residual cannot be lowered to the tolerance: its rounding floor lies above it.
    ResidualFloor {
        /// The floor reached.
        residual: f64,
        /// The tolerance asked for.
        tol: f64,
    },
    /// A solve past the last point failed (event location, landing, monitors).
    Solve(String),
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Start(why) => write!(f, "the branch could not start: {why}"),
            Failure::StepTooSmall { ds_min, reason } => {
                write!(f, "the step fell below ds_min = {} ({reason})", Exact(*ds_min))
            }
            Failure::MaxPoints(n) => write!(f, "max_points = {n} reached"),
            Failure::Stalled { moved, points } => write!(
                f,
                "no progress: the swept group moved by {moved:.2e} over the last {points} points"
            ),
            Failure::ResidualFloor { residual, tol } => write!(
                f,
                "the residual cannot be lowered below {residual:.2e}, above the tolerance {tol:.0e}: \
                 that is its rounding floor (loosen the tolerance)"
            ),
            Failure::Solve(why) => write!(f, "a solve failed: {why}"),
        }
    }
}

/// How a branch ended. Serialised as its sentence.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// It reached its end value.
    Reached,
    /// It stopped at a boundary of the admissible region.
    Stopped {
        /// Where.
        at: At,
        /// Which boundary.
        why: Boundary,
    },
    /// It failed for a numerical reason.
    Failed {
        /// The last place reached (none if it never started).
        at: Option<At>,
        /// Why.
        why: Failure,
    },
}

impl Outcome {
    /// Whether the branch failed for a numerical reason (neither reached its end nor
    /// stopped at a boundary).
    pub fn is_failure(&self) -> bool {
        matches!(self, Outcome::Failed { .. })
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Reached => f.write_str("reached"),
            Outcome::Stopped { at, why } => write!(f, "stopped at {at}: {why}"),
            Outcome::Failed { at: Some(at), why } => write!(f, "failed after {at}: {why}"),
            Outcome::Failed { at: None, why } => write!(f, "failed: {why}"),
        }
    }
}

impl Serialize for Outcome {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

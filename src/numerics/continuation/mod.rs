//! Pseudo-arclength continuation over a [`ContinuationProblem`], with step control,
//! exact landing on marks (at every crossing) and on the end value, and events: sign
//! changes of the problem's monitor functions and folds (sign changes of the tangent's
//! parameter component), each located on the branch; folds are then refined on the
//! minimally augmented system.
//!
//! A branch goes from a [`Start`] to a bound of the parameter ([`SettingsBuilder::p_min`],
//! [`SettingsBuilder::p_max`]) or a terminal monitor's boundary; one that stops short of
//! both is an error ([`ContinuationError::Short`]) that still holds the branch.
//!
//! The modules, one job each: [`settings`](SettingsBuilder) and the branch types
//! (`branch`); the `predictor` (metric, polynomial prediction, interpolation); the
//! `corrector`'s parts and the `walker` that drives it (a chord iteration on an earlier
//! Jacobian, through [`crate::numerics::newton`]); `landing` on parameter values;
//! `location` of events and folds; `step_control`; the `refiner` for drawing; the
//! `walk` loop itself.

mod branch;
mod corrector;
mod landing;
mod location;
mod predictor;
mod refiner;
mod settings;
mod step_control;
mod walk;
mod walker;

#[cfg(test)]
mod tests;

pub use crate::numerics::error::SettingsError;
pub use crate::numerics::problem::{forward_differences, ContinuationProblem, Monitor};
pub use branch::{
    Branch, BranchPoint, ContinuationError, ContinuationWork, Event, EventKind, Stop,
};
pub use refiner::Refiner;
pub use settings::{ContinuationSettings, SettingsBuilder};
pub use walk::{continuation, Observer, Start};

//! Pseudo-arclength continuation over a [`ContinuationProblem`], with step control,
//! exact landing on marks (at every crossing) and on the end value, and events: sign
//! changes of the problem's monitor functions and folds (sign changes of the tangent's
//! parameter component), each located on the branch; folds are then refined on the
//! minimally augmented system.
//!
//! The corrector solves the bordered system [F(x, p); ⟨t, z − z_pred⟩_θ] = 0 with the
//! argmin-based Newton of [`super::newton`], as a chord iteration on the Jacobian of an
//! earlier point (Broyden-updated where [`NewtonSettings::broyden`] asks for it) that is
//! refreshed only when the chord stalls or converges slowly. The tangent comes from the
//! same bordered matrix, so a chord point costs one LU factorisation at most.

mod branch;
mod corrector;
mod landing;
mod location;
mod predictor;
mod refiner;
mod settings;
mod step_control;
mod walk;

#[cfg(test)]
mod tests;

pub use crate::numerics::problem::{forward_differences, ContinuationProblem};
pub use branch::{Branch, BranchPoint, ContinuationWork, Event, EventKind, Stop};
pub use refiner::Refiner;
pub use settings::{ContinuationSettings, SettingsBuilder, SettingsError};
pub use walk::continuation;

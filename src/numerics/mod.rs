//! Numerical methods that know nothing about cells: integrators, Newton solves through
//! argmin, pseudo-arclength continuation, root bracketing and event location.

pub mod bifurcation;
pub mod continuation;
pub mod dual;
pub mod error;
pub mod events;
pub mod linalg;
pub mod newton;
pub mod ode;
pub mod problem;

pub use error::{Error, Result};

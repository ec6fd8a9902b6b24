//! Numerical methods that know nothing about cells: integrators, Newton solves through
//! argmin, pseudo-arclength continuation, root bracketing and event location.

pub mod continuation;
pub mod events;
pub mod newton;
pub mod ode;
pub mod tracking;

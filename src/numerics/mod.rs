//! Numerical methods that know nothing about cells: integrators, Newton solves through
//! argmin, pseudo-arclength continuation and event location.

pub mod continuation;
pub mod newton;
pub mod ode;
pub mod tracking;

//! The physics of the adhesion model (MODEL.md §1–§5) and nothing numerical.
//!
//! Everything here is a pure function of the dimensionless groups and the local
//! membrane state; integrators, shooting and continuation live elsewhere.

pub mod binding;
pub mod equations;
pub mod membrane;
pub mod params;

pub use params::{ParamName, Params, ParamsError};

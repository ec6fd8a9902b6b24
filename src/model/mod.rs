//! The physics of the adhesion model (MODEL.md §1–§5, and §11: bending) and nothing numerical.
//!
//! Everything here is a pure function of the dimensionless groups and the local
//! membrane state (and `units`, the SI inputs and scales of §10); integrators, shooting and continuation live elsewhere.

pub mod bending;
pub mod binding;
pub mod equations;
pub mod membrane;
pub mod params;
pub mod units;

pub use params::{Groups, ParamName, Params, ParamsError, ORIGINAL_GAMMA};
pub use units::{Scales, SiAxis, SiError, SiName, SiParams, Swept};

//! cellad-cont: continuation and bifurcation tracking for the receptor–ligand adhesion
//! of an inflated cell (see `MODEL.md`).
//!
//! Data flows one way: scene → [`model::Params`] → [`cell`] problem →
//! [`numerics`] (shooting, Newton, continuation) → branch → reports.

// `!(a > b)` is how numeric code here says "not (a > b), NaN included": keep it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over small fixed-size state arrays read like the formulas they implement.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod cell;
pub mod cli;
pub mod model;
pub mod numerics;
pub mod report;
pub mod run;
pub mod scene;

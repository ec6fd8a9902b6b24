//! cellad-cont: continuation and bifurcation tracking for the receptor–ligand adhesion
//! of an inflated cell (see `MODEL.md`).
//!
//! Data flows one way: scene → [`plan`] (jobs) → [`cell`] problem → [`numerics`]
//! (shooting, Newton, continuation, events) → [`run`] → [`results`] → [`output`].
//! Without the default `cli` feature the crate is the model and the numerics alone:
//! [`model`], [`numerics`] and [`cell`].

// `!(a > b)` is how numeric code here says "not (a > b), NaN included": keep it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over small fixed-size state arrays read like the formulas they implement.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod cell;
pub mod format;
pub mod input;
pub mod model;
pub mod numerics;

#[cfg(feature = "cli")]
pub mod output;
#[cfg(feature = "cli")]
pub mod plan;
#[cfg(feature = "cli")]
pub mod results;
#[cfg(feature = "cli")]
pub mod run;
#[cfg(feature = "cli")]
pub mod scene;

//! cellad-cont: continuation and bifurcation tracking for the receptor–ligand adhesion
//! of an inflated cell (see `MODEL.md`).
//!
//! Data flows one way: scene → [`plan`] (jobs) → [`cell`] problem → [`numerics`]
//! (shooting, Newton, continuation, events) → [`run`] → [`results`] → [`output`].
//! Without the default `cli` feature the crate is the model and the numerics alone:
//! [`model`], [`numerics`] and [`cell`].
//!
//! One solution, at the original state with half the saturating ligand density:
//!
//! ```
//! use cellad::cell::solve::sphere_guess;
//! use cellad::cell::{solve, SolverSettings};
//! use cellad::model::{ParamName, Params};
//!
//! let p = Params::default().with(ParamName::RhoL, 0.5);
//! let s = solve(&p, &sphere_guess(&p), &SolverSettings::default()).unwrap();
//! // Every identity holds to the accuracy asked for, and the cell is 8.9 % lower.
//! assert!(s.is_valid());
//! assert!((s.observables.height - 0.9115).abs() < 1e-4);
//! println!("F_ad = {:.6}, p_f = {:.6}", s.observables.f_ad, s.observables.p_f);
//! ```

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
pub mod cli;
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

//! cellad-cont: continuation and bifurcation tracking for the receptor–ligand adhesion
//! of an inflated cell (see `MODEL.md`).
//!
//! Data flows one way: scene → [`model::Params`] → [`cell`] problem →
//! [`numerics`] (shooting, Newton, continuation) → branch → reports.

pub mod cell;
pub mod model;
pub mod numerics;

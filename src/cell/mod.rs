//! The adhesion model as a numerical problem: the two-segment shooting map with its
//! eight unknowns, observables and identities of a solution, and the continuation problems.

pub mod bending;
pub mod error;
pub mod observables;
pub mod problem;
pub mod quantity;
pub mod sensitivity;
pub mod shooting;
pub mod solve;

pub use observables::{Observables, ProfileRow, Violation};
pub use quantity::{Curve, Profile, Quantity};
pub use shooting::{Method, MethodError, Shooting, Unknowns};
pub use solve::{solve, Solution, SolveError, SolverSettings};

//! The adhesion model as a numerical problem: the two-segment shooting map with its
//! eight unknowns, observables and identities of a solution, and the continuation problems.

pub mod observables;
pub mod problem;
pub mod shooting;
pub mod solve;

pub use observables::{Observables, ProfileRow, Violation};
pub use shooting::{Method, Shooting, Unknowns};
pub use solve::{solve, Solution, SolveError, SolverSettings};

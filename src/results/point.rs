//! One solution as `solve` gives it: the fluid model's with its route, the free sphere
//! asked for with bending, or a solution with bending beside the fluid one.

use crate::cell::bending::BendingSolution;
use crate::cell::{Solution, Violation};

/// A solution as `solve` gives it.
#[derive(Debug, Clone)]
pub enum Point {
    /// The fluid model's solution, with the route that reached it.
    Fluid {
        /// The solution.
        solution: Box<Solution>,
        /// How it was reached, in words.
        route: String,
    },
    /// Bending asked for where there is no binding: the free sphere solves the shape
    /// equation for every κ̄_b, with a point contact.
    FreeSphere {
        /// The free sphere.
        sphere: Box<Solution>,
        /// The κ̄_b asked for.
        kappa_b: f64,
    },
    /// With bending, beside the fluid model's solution at the same groups.
    Bending {
        /// With bending.
        bending: Box<BendingSolution>,
        /// The fluid model's.
        fluid: Box<Solution>,
        /// Its violated validity conditions, judged on its profile.
        violations: Vec<Violation>,
        /// The integrator's tolerance it was judged at.
        tol: f64,
    },
}

/// The route's words for a free sphere asked for with bending.
pub const FREE_SPHERE_ROUTE: &str =
    "the free sphere: without binding it solves the shape equation for every kappa_b \
     (C = 4, G = 0), with a point contact and no edge";

impl Point {
    /// The violated validity conditions.
    pub fn violations(&self) -> &[Violation] {
        match self {
            Point::Fluid { solution, .. } => &solution.violations,
            Point::FreeSphere { sphere, .. } => &sphere.violations,
            Point::Bending { violations, .. } => violations,
        }
    }
}

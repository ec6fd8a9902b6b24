//! Points between two computed ones, for a finer polyline where a branch is drawn.

use super::branch::{BranchPoint, ContinuationWork};
use super::predictor::Predictor;
use super::settings::ContinuationSettings;
use super::walker::{Tangents, Walker};
use crate::numerics::error::{Error, Result};
use crate::numerics::linalg::append;
use crate::numerics::problem::ContinuationProblem;

/// Points on a computed branch between two consecutive ones, for a finer polyline where
/// the branch is drawn (its steps follow the corrector, not the curves a chart shows).
/// Each is solved on the hyperplane halfway along the first point's tangent, from the
/// cubic Hermite guess through both, by the walk's own frozen-grid chord corrector; the
/// chord Jacobian (Broyden-updated) carries over from one to the next.
pub struct Refiner<'a> {
    walker: Walker<'a>,
}

impl<'a> Refiner<'a> {
    /// A refiner of branches of `problem` computed with `settings`.
    pub fn new(problem: &'a dyn ContinuationProblem, settings: &'a ContinuationSettings) -> Self {
        Refiner {
            walker: Walker::new(problem, settings),
        }
    }

    /// The branch point halfway (in arclength) between the consecutive points `a` and `b`.
    pub fn between(&mut self, a: &BranchPoint, b: &BranchPoint) -> Result<BranchPoint> {
        let w = &mut self.walker;
        let span = w.metric.along(a, b);
        if !(span > 0.0) {
            return Err(Error::Input(
                "the points are not in order along the first one's tangent",
            ));
        }
        // Each solve stands alone: no history, bend or anchors of another segment (the
        // chord Jacobian carries over).
        w.predictor = Predictor::new(w.settings.predictor_nodes());
        w.chord.anchors.clear();
        if w.chord.jacobian.is_none() {
            let solver = w.settings.newton().linear_solver();
            w.chord.jacobian = a.jacobian.clone().map(|j| solver.store(j));
        }
        let (za, zb) = (append(&a.x, a.p), append(&b.x, b.p));
        let guess = (&za + &zb) * 0.5 + (&a.tangent - &b.tangent) * (span / 8.0);
        w.correct(a, 0.5 * span, Some(guess), Tangents::Chord)
    }

    /// The work of the solves so far.
    pub fn work(&self) -> &ContinuationWork {
        &self.walker.work
    }
}

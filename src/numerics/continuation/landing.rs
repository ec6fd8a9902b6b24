//! Landing: the branch point at a given parameter value (a mark, the end value).

use super::branch::BranchPoint;
use super::corrector::{Constraint, Equations};
use super::predictor::Metric;
use super::settings::ContinuationSettings;
use super::walker::Walker;
use crate::format::Exact;
use crate::numerics::error::{Error, Result};

impl Walker<'_> {
    /// The branch point at parameter `p`, from a guess between two neighbours (`a` the
    /// last accepted point): where the polynomial through the nearest solved points
    /// reaches `p`, or linear between `a` and `b`.
    pub(super) fn land(&mut self, a: &BranchPoint, b: &BranchPoint, p: f64) -> Result<BranchPoint> {
        let w = if b.p != a.p {
            (p - a.p) / (b.p - a.p)
        } else {
            0.5
        };
        let span = self.metric.along(a, b);
        let arc = self.predictor.arc + w * span;
        let guess = self
            .predictor
            .at_parameter(a, p, w * span, self.settings.event_tol())
            .unwrap_or_else(|| &a.x * (1.0 - w) + &b.x * w);
        // A fresh Jacobian, where the chord needs one, is taken at the guess: `a` may be
        // a singular point (the free sphere, whose contact-angle column vanishes), and the
        // guess is nearer the landing anyway.
        let (report, failures) = self
            .chord_solve((&guess, p, arc), &guess, Constraint::Parameter(p))
            .map_err(|e| e.context(format!("landing at p = {}", Exact(p))))?;
        let jac = match &self.chord.jacobian {
            Some(j) if report.iterations + 3 * failures <= self.settings.target_iterations() => {
                j.clone()
            }
            _ => self.refresh(Equations::Problem(self.problem), &report.x, p, arc)?,
        };
        let previous = (&a.tangent * (1.0 - w) + &b.tangent * w).normalize();
        let tangent = self
            .tangent(&jac, &previous)
            .ok_or(Error::Singular("tangent system"))?;
        Ok(BranchPoint {
            x: report.x,
            p,
            tangent,
            iterations: report.iterations,
            jacobian: self.settings.keep_jacobians().then(|| jac.to_dense()),
        })
    }

    /// Land on every mark the step passes (at every crossing).
    pub(super) fn land_marks(
        &mut self,
        passed: &Passed<'_>,
        marks: &mut Vec<(usize, BranchPoint)>,
    ) -> Result<()> {
        for (i, &m) in self.settings.marks().iter().enumerate() {
            if m != passed.last.p && passed.contains(m) {
                marks.push((i, self.land(passed.last, passed.next, m)?));
            }
        }
        Ok(())
    }
}

/// The parameter values one step passes: those between `last` and `next` (`next`
/// included, `last` excluded), and not beyond arclength `limit` from `last` (a terminal
/// event).
pub(super) struct Passed<'a> {
    pub(super) last: &'a BranchPoint,
    pub(super) next: &'a BranchPoint,
    pub(super) limit: f64,
    pub(super) metric: Metric,
}

impl Passed<'_> {
    pub(super) fn contains(&self, p: f64) -> bool {
        let (last, next) = (self.last, self.next);
        let crossing = (last.p - p) * (next.p - p) <= 0.0 && next.p != p || next.p == p;
        crossing && self.arclength_of(p) <= self.limit
    }

    /// The arclength from `last` of parameter value `p`, linearly between the two points.
    pub(super) fn arclength_of(&self, p: f64) -> f64 {
        let (last, next) = (self.last, self.next);
        let w = if next.p != last.p {
            (p - last.p) / (next.p - last.p)
        } else {
            0.0
        };
        w * self.metric.along(last, next)
    }
}

/// Marks at the start value: the start point itself.
pub(super) fn marks_at_start(
    settings: &ContinuationSettings,
    start: &BranchPoint,
) -> Vec<(usize, BranchPoint)> {
    (settings.marks().iter().enumerate())
        .filter(|(_, &m)| m == start.p)
        .map(|(i, _)| (i, start.clone()))
        .collect()
}

//! Event location: sign changes of monitors (bracketed by Illinois iteration, or one
//! corrector on an affine monitor's hyperplane) and folds (the tangent's parameter
//! component), each located on the branch; folds are refined on the minimally augmented
//! system.

use super::branch::{BranchPoint, Event, EventKind};
use super::predictor::{interpolate_among, secant_along};
use super::walker::{Tangents, Walker};
use crate::numerics::bifurcation::refine_fold;
use crate::numerics::error::{Error, Result};
use crate::numerics::events::{self, Status};
use crate::numerics::linalg::append;
use nalgebra::DVector;

/// A located event: the point, whether the location converged, and the final bracket's
/// parameter values.
pub(super) struct Located {
    pub(super) point: BranchPoint,
    pub(super) converged: bool,
    pub(super) bracket: (f64, f64),
}

impl Walker<'_> {
    /// Locate the zero of `g` between `a` (g_a) and `b` (g_b) by Illinois iteration on the
    /// arclength from `a` (which works through folds, where p is not monotone). Converged
    /// when the bracket is narrower than `event_tol` in arclength (at a fold p is
    /// stationary, so a test on p alone would leave the state loose), or g vanishes.
    pub(super) fn locate(
        &mut self,
        a: &BranchPoint,
        b: &BranchPoint,
        g: &dyn Fn(&Walker<'_>, &BranchPoint) -> Result<f64>,
        ga: f64,
        gb: f64,
        tangents: Tangents,
    ) -> Result<Located> {
        let total = self.metric.along(a, b);
        let event_tol = self.settings.event_tol();
        let mut iterates: Vec<(f64, DVector<f64>, bool)> = Vec::new();
        let (bracket, status) = events::illinois(
            (0.0, ga),
            (total, gb),
            60,
            |s| {
                // From the solved points nearest to s, on the side of g's sign of the
                // nearest one: the branch may itself have a kink where g vanishes (the
                // saturation kink does), and a polynomial across it would miss by the
                // jump in slope. Where that side has one point only, from the history.
                let arc = self.predictor.arc + s;
                let mut known: Vec<(f64, DVector<f64>, bool)> = self
                    .predictor
                    .accepted(a)
                    .into_iter()
                    .map(|(at, z)| (at, z, ga > 0.0))
                    .chain(iterates.iter().cloned())
                    .collect();
                known.push((self.predictor.arc + total, append(&b.x, b.p), gb > 0.0));
                let side = known
                    .iter()
                    .min_by(|u, v| (u.0 - arc).abs().total_cmp(&(v.0 - arc).abs()))
                    .map(|k| k.2);
                let nodes = known
                    .into_iter()
                    .filter(|k| Some(k.2) == side)
                    .map(|(at, z, _)| (at, z))
                    .collect();
                let guess = interpolate_among(nodes, arc, self.settings.predictor_nodes());
                let point = self.correct(a, s, guess, tangents)?;
                let gs = g(self, &point)?;
                let z = append(&point.x, point.p);
                self.predictor.probes.push((arc, z.clone()));
                iterates.push((arc, z, gs > 0.0));
                Ok((gs, point))
            },
            |bracket| {
                bracket.width() <= event_tol || bracket.latest.as_ref().is_some_and(|l| l.g == 0.0)
            },
        );
        let ends = (
            bracket.a_data.as_ref().map_or(a.p, |pt| pt.p),
            bracket.b_data.as_ref().map_or(b.p, |pt| pt.p),
        );
        match status {
            Status::Failed(e) => Err(e),
            Status::Converged | Status::IterationLimit => Ok(Located {
                point: bracket.latest.map_or_else(|| b.clone(), |l| l.data),
                converged: status == Status::Converged,
                bracket: (ends.0.min(ends.1), ends.0.max(ends.1)),
            }),
        }
    }

    /// Locate the zero of an affine monitor g(z) = rowᵀz + c between `a` (g_a) and `b`
    /// (g_b) by one corrector on the hyperplane g = 0, from where the polynomial through
    /// the accepted points on `a`'s side reaches it. The branch may have a kink there (the
    /// saturation kink is one), but F restricted to the hyperplane is smooth, and a
    /// Jacobian from either side is exact along it. `None` where that corrector fails or
    /// its point lies off the step: bracketing then locates the event.
    pub(super) fn locate_affine(
        &mut self,
        a: &BranchPoint,
        b: &BranchPoint,
        row: &DVector<f64>,
        ga: f64,
        gb: f64,
    ) -> Option<Located> {
        let total = self.metric.along(a, b);
        let za = append(&a.x, a.p);
        let norm2 = row.norm_squared();
        if !(norm2 > 0.0 && total > 0.0) {
            return None;
        }
        // g(z) = rowᵀ(z − anchor): the hyperplane through the point of the line from a
        // along the row where g vanishes.
        let anchor = &za - row * (ga / norm2);
        let g = |z: &DVector<f64>| row.dot(&(z - &anchor));
        let nodes = self.predictor.accepted(a);
        let arc = self.predictor.arc;
        let count = self.settings.predictor_nodes();
        let on_polynomial =
            |s: f64| interpolate_among(nodes.clone(), arc + s, count).map(|z| (g(&z), z));
        // The zero of g along the polynomial, from `a` and the linear estimate between
        // the step's ends.
        let (s, miss, guess) = secant_along(on_polynomial, 0.0, total * ga / (ga - gb))?;
        // Onto the hyperplane along the row.
        let guess = &guess - row * (miss / norm2);
        let point = self
            .correct_on(a, s, (row, &anchor), guess, Tangents::Chord)
            .ok()?;
        let z = append(&point.x, point.p);
        let s = self.metric.along(a, &point);
        let slack = 1e-8 * total;
        if !(-slack..=total + slack).contains(&s) {
            return None;
        }
        self.predictor.probes.push((arc + s, z));
        let p = point.p;
        Some(Located {
            point,
            converged: true,
            bracket: (p, p),
        })
    }

    /// Where the chord tangents of `last` and `next`, or the step between them, suggest a
    /// fold (dp/ds changes sign), replace both tangents by exact ones oriented along the
    /// step: a chord tangent may flip early, late or not at all, and both the fold test
    /// and the branch's orientation must rest on exact ones. Returns dp/ds of `last`'s
    /// tangent as it was accepted, where the exact one has the other sign: the fold then
    /// lies on the step before, and the fold test of this step counts from it (see
    /// [`Walker::events_between`]).
    pub(super) fn confirm_tangents(
        &mut self,
        last: &mut BranchPoint,
        next: &mut BranchPoint,
    ) -> Result<Option<f64>> {
        let n = self.problem.dim();
        let (ta, tb, dp) = (last.tangent[n], next.tangent[n], next.p - last.p);
        // Suspect a fold where the tangents disagree in dp/ds, or where the step itself
        // moved p against either of them, or where `next`'s chord tangent disagrees with
        // the one the step suggests: the secant's dp/ds is about the mean of its ends',
        // so 2 secant − t_last estimates t_next without the chord Jacobian (which, stale
        // after a step over a fold's tip, may keep the sign of the side it came from).
        let step = append(&next.x, next.p) - append(&last.x, last.p);
        let secant_dp = self
            .metric
            .normalize(step.clone())
            .map_or(0.0, |unit| unit[n]);
        let differ = |a: f64, b: f64| a != 0.0 && b != 0.0 && (a > 0.0) != (b > 0.0);
        let suspect =
            differ(ta, tb) || differ(ta, dp) || differ(tb, dp) || differ(tb, 2.0 * secant_dp - ta);
        // Near a fold dp/ds is small, and a chord tangent's error can have flipped its
        // sign: there the tangent is computed exactly.
        let near_fold = tb.abs() * (1.0 - self.settings.theta()).sqrt() < self.settings.near_fold();
        if !self.settings.detect_folds() || !(suspect || near_fold) {
            return Ok(None);
        }
        let mut accepted_as = None;
        if suspect {
            last.tangent = self.exact_tangent(last, &step)?;
            accepted_as = differ(ta, last.tangent[n]).then_some(ta);
        }
        next.tangent = self.exact_tangent(next, &step)?;
        Ok(accepted_as)
    }

    /// A fold located by the tangent's sign change, refined on the minimally augmented
    /// system so that its state, not only its parameter, meets the Newton tolerance.
    pub(super) fn refine_fold(&mut self, located: Located) -> Located {
        let point = &located.point;
        let refined = refine_fold(self.problem, &point.x, point.p, self.settings.newton())
            .and_then(|(x, p)| {
                let jac = self.exact_jacobian(&x, p)?;
                let tangent = self
                    .tangent(&jac, &point.tangent)
                    .ok_or(Error::Singular("tangent system at the fold"))?;
                Ok(BranchPoint {
                    x,
                    p,
                    tangent,
                    iterations: point.iterations,
                    jacobian: self.settings.keep_jacobians().then(|| jac.to_dense()),
                })
            });
        // Where the refinement does not converge (its fold condition may have a noise
        // floor from differenced Jacobians) the located point stands, as located.
        match refined {
            Ok(point) => Located {
                bracket: match located.converged {
                    true => located.bracket,
                    false => (point.p, point.p),
                },
                point,
                converged: true,
            },
            Err(_) => located,
        }
    }

    /// The events between `last` and `next` (monitors `g_last` and `g_next` there), located,
    /// in order of arclength from `last`. `step_before` is the point before `last` where
    /// `last`'s exact tangent turned out to have the other sign than the one it was
    /// accepted with: a fold on the step between them, which that step could not see,
    /// refined from `last`.
    pub(super) fn events_between(
        &mut self,
        last: &BranchPoint,
        next: &BranchPoint,
        (g_last, g_next): (&[f64], &[f64]),
        step_before: Option<&BranchPoint>,
    ) -> Result<Vec<(f64, Event)>> {
        let n = self.problem.dim();
        let metric = self.metric;
        let arclength = |pt: &BranchPoint| metric.along(last, pt);
        let event = |kind, located: Located, terminal| Event {
            kind,
            point: located.point,
            terminal,
            converged: located.converged,
            bracket: located.bracket,
        };
        let mut found: Vec<(f64, Event)> = Vec::new();
        for (i, (&ga, &gb)) in g_last.iter().zip(g_next).enumerate() {
            // Terminal monitors bound an admissible region (positive inside): only leaving
            // it counts. Others count in either direction.
            let declared = &self.monitors[i];
            let terminal = declared.terminal;
            // The branch may have a kink at a nonsmooth monitor's event, and beyond a
            // terminal one it leaves its admissible region: predictions and
            // interpolations stay on the near side of both.
            let breaks = declared.nonsmooth || terminal;
            let row = declared.row.clone();
            let crossed = if terminal {
                ga > 0.0 && gb <= 0.0
            } else {
                ga != 0.0 && (ga > 0.0) != (gb > 0.0)
            };
            if !crossed {
                continue;
            }
            let g = move |w: &Walker<'_>, pt: &BranchPoint| -> Result<f64> {
                Ok(w.monitor_values(&pt.x, pt.p)?[i])
            };
            let direct = row.and_then(|row| self.locate_affine(last, next, &row, ga, gb));
            let located = match direct
                .map_or_else(|| self.locate(last, next, &g, ga, gb, Tangents::Chord), Ok)
            {
                Ok(located) => located,
                // A boundary where the problem degenerates may not be locatable: the
                // branch then ends at its last admissible point, flagged unconverged.
                Err(_) if terminal => Located {
                    point: last.clone(),
                    converged: false,
                    bracket: (last.p.min(next.p), last.p.max(next.p)),
                },
                Err(reason) => return Err(reason),
            };
            let mut located = located;
            if self.settings.keep_jacobians() {
                located.point.jacobian = self.chord.jacobian.as_ref().map(|j| j.to_dense());
            }
            let s = arclength(&located.point);
            if breaks {
                let z = append(&located.point.x, located.point.p);
                self.predictor.breaks.push((self.predictor.arc + s, z));
            }
            found.push((s, event(self.monitor_event(i), located, terminal)));
        }
        let (ta, tb) = (last.tangent[n], next.tangent[n]);
        let differ = |a: f64, b: f64| a != 0.0 && b != 0.0 && (a > 0.0) != (b > 0.0);
        if let (true, Some(before)) = (self.settings.detect_folds(), step_before) {
            // A fold on the step before, which that step could not see (`last` was
            // accepted with a tangent of the other sign): no sign change of the exact
            // tangents lies on this step to bracket it, so it is refined from `last`. The
            // refinement goes to the nearest fold; one it finds ahead of `last` is this
            // step's (found below by its sign change), so the fold behind is then
            // reported unconverged at `last`, bracketed by the step before.
            let at_last = || Located {
                point: last.clone(),
                converged: false,
                bracket: (before.p.min(last.p), before.p.max(last.p)),
            };
            let refined = self.refine_fold(at_last());
            let behind = refined.converged && arclength(&refined.point) < 0.0;
            let located = if behind { refined } else { at_last() };
            found.push((
                arclength(&located.point),
                event(EventKind::Fold, located, false),
            ));
        }
        if self.settings.detect_folds() && differ(ta, tb) {
            let g = |_: &Walker<'_>, pt: &BranchPoint| Ok(pt.tangent[n]);
            let located = self.locate(last, next, &g, ta, tb, Tangents::Exact)?;
            let located = self.refine_fold(located);
            let s = arclength(&located.point);
            found.push((s, event(EventKind::Fold, located, false)));
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(found)
    }
}

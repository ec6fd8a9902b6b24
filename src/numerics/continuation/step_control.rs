//! Step control: the next step from the last corrector's work, halving on failure, and
//! the checks that end a branch that no longer makes progress.

use super::branch::{BranchPoint, Stop};
use super::settings::ContinuationSettings;
use super::walk::Walker;

impl Walker<'_> {
    /// A step from `last_p` failed: halve it, or say why the branch ends (a residual
    /// floor does not move with the step; a step below ds_min ends the branch).
    pub(super) fn reject(&mut self, ds: &mut f64, last_p: f64, reason: String) -> Option<Stop> {
        if let Some(residual) = self.floor.take() {
            return Some(Stop::ResidualFloor {
                p: last_p,
                residual,
            });
        }
        self.work.rejected_steps += 1;
        *ds *= 0.5;
        (*ds < self.settings.ds_min()).then_some(Stop::StepTooSmall { p: last_p, reason })
    }
}

/// Points over which a branch's progress is judged for runaways and stalls.
pub(super) const STALL_WINDOW: usize = 50;

/// A runaway or a stall at the end of `points`: over the last [`STALL_WINDOW`] points
/// (with arclengths `arcs`), p moved by less than 1e-3 of the arclength while the unknown
/// that moved most grew in size at every point (the state runs off at a limit of p), or
/// p moved by less than 1e-9 of the branch's span (a crawl).
pub(super) fn progress_check(points: &[BranchPoint], arcs: &[f64], span: f64) -> Option<Stop> {
    let k = points.len().checked_sub(STALL_WINDOW + 1)?;
    let (old, new) = (&points[k], points.last()?);
    let moved = (new.p - old.p).abs();
    let arc = arcs.last()? - arcs[k];
    if moved <= 1e-9 * span.max(1e-300) {
        return Some(Stop::Stalled {
            p: new.p,
            moved,
            points: STALL_WINDOW,
        });
    }
    if moved <= 1e-3 * arc {
        // The unknown that moved most, if it grew in size at every point of the window:
        // the branch climbs an asymptote in p.
        let change = |i: usize| (new.x[i] - old.x[i]).abs();
        let unknown = (0..new.x.len()).max_by(|&a, &b| change(a).total_cmp(&change(b)))?;
        let growing = points[k..]
            .windows(2)
            .all(|w| w[1].x[unknown].abs() > w[0].x[unknown].abs());
        if growing {
            return Some(Stop::Runaway {
                p: new.p,
                unknown,
                from: old.x[unknown],
                to: new.x[unknown],
            });
        }
    }
    None
}

/// Step control: the factor on the next step after a point that took `iterations`
/// corrector iterations: target / iterations, within [shrink, growth].
pub(super) fn step_factor(iterations: u64, settings: &ContinuationSettings) -> f64 {
    let ratio = settings.target_iterations() as f64 / iterations.max(1) as f64;
    ratio.clamp(settings.shrink(), settings.growth())
}

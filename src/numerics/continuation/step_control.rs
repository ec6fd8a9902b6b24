//! Step control: the next step from the last corrector's work, halving on failure, and
//! the checks that end a branch that no longer makes progress.

use super::branch::{BranchPoint, Stop};
use super::settings::ContinuationSettings;
use super::walker::Walker;
use crate::numerics::error::Error;

impl Walker<'_> {
    /// A step from `last_p` failed with `error`: halve it, or say why the branch ends (a
    /// corrector at the residual's rounding floor a second time from the same point, the
    /// last accepted one: a floor does not move with the step, while one failed line
    /// search may be the step's own; a step below ds_min ends the branch).
    pub(super) fn reject(&mut self, ds: &mut f64, last_p: f64, error: Error) -> Option<Stop> {
        let floor = match error.root() {
            Error::NotConverged {
                residual_floor: Some(residual),
                ..
            } => Some(*residual),
            _ => None,
        };
        if let Some(residual) = floor {
            if self.floor_from == Some(last_p) {
                return Some(Stop::ResidualFloor {
                    p: last_p,
                    residual,
                });
            }
            self.floor_from = Some(last_p);
        }
        self.work.rejected_steps += 1;
        *ds *= 0.5;
        (*ds < self.settings.ds_min()).then_some(Stop::StepTooSmall { p: last_p, error })
    }
}

/// A runaway or a stall at the end of `points`: over the last `window` points
/// (with arclengths `arcs`), p moved by less than 1e-3 of the arclength while the unknown
/// that moved most grew in size at every point (the state runs off at a limit of p), or
/// p moved by less than 1e-9 of the branch's span (a crawl).
pub(super) fn progress_check(
    points: &[BranchPoint],
    arcs: &[f64],
    span: f64,
    window: usize,
) -> Option<Stop> {
    let k = points.len().checked_sub(window + 1)?;
    let (old, new) = (&points[k], points.last()?);
    let moved = (new.p - old.p).abs();
    let arc = arcs.last()? - arcs[k];
    if moved <= 1e-9 * span.max(1e-300) {
        return Some(Stop::Stalled {
            p: new.p,
            moved,
            points: window,
        });
    }
    if moved <= 1e-3 * arc {
        // The unknown that moved most, if it grew in size at every point of the window
        // while p moved one way only, ever more slowly: the branch climbs an asymptote in
        // p. (Where p turned, or speeds up, the window passed a fold of a problem whose
        // state is large beside p.)
        let change = |i: usize| (new.x[i] - old.x[i]).abs();
        let unknown = (0..new.x.len()).max_by(|&a, &b| change(a).total_cmp(&change(b)))?;
        let window = &points[k..];
        let growing = window
            .windows(2)
            .all(|w| w[1].x[unknown].abs() > w[0].x[unknown].abs());
        let one_way = window.windows(2).all(|w| w[1].p >= w[0].p)
            || window.windows(2).all(|w| w[1].p <= w[0].p);
        let middle = &window[window.len() / 2];
        let slowing = (new.p - middle.p).abs() <= (middle.p - old.p).abs();
        if growing && one_way && slowing {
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

//! Walks of a cell family: the continuation to a value and its end solution, the walk
//! from the free sphere, the corrector settings they take, and what a walk that stopped
//! short says of itself, in the cell's terms.

use super::watch::JobWatch;
use crate::cell::problem::{CellFamily, CellMonitor, Sweep, Watch};
use crate::cell::solve::corrector_newton;
use crate::cell::{Method, Unknowns};
use crate::format::Exact;
use crate::model::{ParamName, Params};
use crate::numerics;
use crate::numerics::continuation::{
    self, BranchPoint, ContinuationSettings, ContinuationWork, SettingsError, Stop,
};
use crate::numerics::continuation::{ContinuationError, ContinuationProblem, Observer, Start};
use crate::results::{At, Boundary, BranchTiming, Failure, Outcome};
use crate::scene::BranchSpec;
use nalgebra::DVector;

/// Why a walk of a cell family failed, by kind; its text is the sentence the outputs
/// show.
#[derive(Debug, thiserror::Error)]
pub enum WalkError {
    /// The engine could not walk: a start or settings it refused.
    #[error(transparent)]
    Numerics(#[from] numerics::Error),
    /// The branch's continuation settings were refused.
    #[error("settings of branch {branch}: {source}")]
    Settings {
        /// The branch.
        branch: String,
        /// The value refused.
        #[source]
        source: SettingsError,
    },
    /// The walk stopped short of its end: how, in the cell's terms.
    #[error("{0}")]
    Stopped(Outcome),
    /// The walk spent its work budget: where, and whether it had stalled there.
    #[error("{0}")]
    OutOfWork(OutOfWork),
    /// The walk of ρ̄_l from the free sphere to `to` failed.
    #[error("continuing rho_l from the free sphere to {}: {source}", Exact(*to))]
    FromFreeSphere {
        /// The ρ̄_l it was to reach.
        to: f64,
        /// Why it failed.
        #[source]
        source: Box<WalkError>,
    },
}

/// A walk that spent its work budget at `value` of the swept group `name`, on its way
/// from `from` to `to`.
#[derive(Debug, Clone, PartialEq)]
pub struct OutOfWork {
    /// The swept group or SI input.
    pub name: String,
    /// Its value where the budget ran out.
    pub value: f64,
    /// The budget, in integration steps.
    pub budget: u64,
    /// The walk's ends.
    pub from: f64,
    /// The walk's ends.
    pub to: f64,
    /// Where it had stalled: the group moved by this over the last this many points
    /// (less than 1e-3 of the way).
    pub stalled: Option<(f64, usize)>,
}

impl std::fmt::Display for OutOfWork {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (name, budget) = (&self.name, self.budget);
        match self.stalled {
            Some((moved, over)) => write!(
                f,
                "the continuation of {name} stalled at {name} = {}: it spent its work budget ({budget} integration steps) while {name} moved by {moved:.2e} over its last {over} points",
                Exact(self.value)
            ),
            None => write!(
                f,
                "the continuation of {name} spent its work budget ({budget} integration steps) at {name} = {}, {:.0}% of the way from {} to {}, still moving",
                Exact(self.value),
                100.0 * ((self.value - self.from) / (self.to - self.from)).clamp(0.0, 1.0),
                Exact(self.from),
                Exact(self.to)
            ),
        }
    }
}

/// Default continuation settings with the corrector's Newton tolerance in force for
/// `method` (see [`corrector_newton`]).
pub fn corrector_settings(
    method: Method,
    newton_tol: f64,
) -> Result<ContinuationSettings, SettingsError> {
    ContinuationSettings::builder()
        .newton(corrector_newton(newton_tol, method))
        .build()
}

/// The branch's own settings with `marks` (continuation coordinates) and fold detection.
pub(super) fn settings_for(
    branch: &BranchSpec,
    marks: Vec<f64>,
    detect_folds: bool,
) -> Result<ContinuationSettings, WalkError> {
    branch
        .solver
        .continuation
        .to_builder()
        .marks(marks)
        .detect_folds(detect_folds)
        .build()
        .map_err(|source| WalkError::Settings {
            branch: branch.name.clone(),
            source,
        })
}

pub(super) fn add_work(t: &mut BranchTiming, w: &ContinuationWork) {
    t.newton_iterations += w.newton_iterations;
    t.rejected_steps += w.rejected_steps;
}

/// The solution at ρ̄_l = `rho_l` (other groups from `params`), by continuation from the
/// free sphere, with the work. The walk's shooting integrations are added to
/// `integrations`, whether it arrives or not.
pub fn walk_from_free_sphere(
    params: &Params,
    rho_l: f64,
    method: Method,
    settings: &ContinuationSettings,
    watch: &JobWatch<'_>,
    integrations: &mut u64,
) -> Result<(Unknowns, ContinuationWork), WalkError> {
    let mut steps = 0;
    walk_from_free_sphere_within(
        params,
        rho_l,
        method,
        settings,
        watch,
        integrations,
        &mut steps,
        None,
    )
}

/// [`walk_from_free_sphere`] taking at most `budget` integration steps (where one is
/// given; see [`CellFamily::budget`]), adding the steps it took to `steps`.
#[allow(clippy::too_many_arguments)]
pub(super) fn walk_from_free_sphere_within(
    params: &Params,
    rho_l: f64,
    method: Method,
    settings: &ContinuationSettings,
    watch: &JobWatch<'_>,
    integrations: &mut u64,
    steps: &mut u64,
    budget: Option<u64>,
) -> Result<(Unknowns, ContinuationWork), WalkError> {
    let base = params.with(ParamName::RhoL, 0.0);
    let sphere = Unknowns::free_sphere(&base);
    if rho_l == 0.0 {
        return Ok((sphere, Default::default()));
    }
    let mut sweep = Sweep::new(base, ParamName::RhoL, false);
    sweep.pin(rho_l);
    let mut family = CellFamily::new(sweep, method).watching(Watch::NOTHING);
    family.budget = budget;
    let walked = walk(
        &family,
        sphere,
        0.0,
        rho_l,
        Some(Unknowns::free_sphere_tangent()),
        settings,
        watch,
    );
    *integrations += family.integrations();
    *steps += family.steps();
    walked.map_err(|e| WalkError::FromFreeSphere {
        to: rho_l,
        source: Box::new(e),
    })
}

/// The branch of `problem` from `x0` at coordinate `from` to the bound `to`, complete or
/// stopped short (its stop says which); `Err` where it could not start.
pub(super) fn branch_to<P: ContinuationProblem>(
    problem: &P,
    x0: DVector<f64>,
    (from, to): (f64, f64),
    tangent0: Option<DVector<f64>>,
    settings: &ContinuationSettings,
    observer: &mut dyn Observer,
) -> numerics::Result<continuation::Branch> {
    // The cell keeps the Jacobians of marks and events: its error estimates there start
    // from them.
    let settings = settings
        .to_builder()
        .ending_at(from, to)
        .keep_jacobians(true)
        .build()?;
    let mut start = Start::new(x0, from).towards(to);
    start.tangent = tangent0;
    continuation::continuation(problem, start, &settings, observer)
        .or_else(ContinuationError::into_branch)
}

/// Continue `family` from `x0` at `from` to `to` (values) and return the end solution;
/// `watch` sees the swept group's value at each point. A walk that spends the
/// family's work budget ([`CellFamily::budget`]) fails saying where, and whether it had
/// stalled there.
pub fn walk(
    family: &CellFamily,
    x0: Unknowns,
    from: f64,
    to: f64,
    tangent0: Option<DVector<f64>>,
    settings: &ContinuationSettings,
    watch: &JobWatch<'_>,
) -> Result<(Unknowns, ContinuationWork), WalkError> {
    let b = branch_to(
        family,
        x0.to_vector(),
        (family.coordinate(from), family.coordinate(to)),
        tangent0,
        settings,
        &mut watch.observer(|p| family.value(p)),
    )?;
    match (&b.stop, b.points.last()) {
        (Stop::Reached, Some(end)) => Ok((Unknowns::from_slice(end.x.as_slice()), b.work)),
        (Stop::OutOfWork { p }, _) => Err(WalkError::OutOfWork(out_of_work(
            family,
            &b.points,
            *p,
            (from, to),
            settings.stall_window(),
        ))),
        _ => Err(WalkError::Stopped(outcome(family, &b, settings))),
    }
}

/// What a walk from `from` to `to` that spent its work budget at coordinate `p` did: it
/// stalled there (over its last `window` points the group moved by less than 1e-3 of the
/// way), or it was still moving.
fn out_of_work(
    family: &CellFamily,
    points: &[BranchPoint],
    p: f64,
    (from, to): (f64, f64),
    window: usize,
) -> OutOfWork {
    let value = family.value(p);
    let k = points.len().saturating_sub(window + 1);
    let over = points.len() - 1 - k;
    let moved = points.get(k).map_or(0.0, |old| value - family.value(old.p));
    let way = (to - from).abs();
    OutOfWork {
        name: family.sweep.swept().to_string(),
        value,
        budget: family.budget.unwrap_or(family.steps()),
        from,
        to,
        stalled: (over > 0 && moved.abs() < 1e-3 * way).then_some((moved, over)),
    }
}

/// Binding at the contact, γ̄ f̄_b(h̄ = 0, ρ̄_rl = 1)/P0 (the contact pressure it adds, in
/// units of the inflation pressure), below which a ρ̄_l branch that cannot leave the free
/// sphere is told that binding is weak; about 1.5 in the original state.
const WEAK_BINDING: f64 = 1e-2;

/// Binding at the contact (as for [`WEAK_BINDING`]) above which a branch that cannot leave
/// the free sphere is told that binding is too strong for its shots.
const STRONG_BINDING: f64 = 1e6;

/// Receptor drift at the contact, γ₃ f̄_b(h̄ = 0, ρ̄_rl = 1) (the rate ρ̄'/ρ̄ there), above
/// which the drift is named as the cause; about 4e-3 in the original state.
const STRONG_DRIFT: f64 = 1e3;

/// Why a ρ̄_l branch at `params` could not take its first step from the free sphere, where
/// the groups tell: a gap so small that the binding force at the contact overflows,
/// receptor drift or binding so strong that a shot with any contact breaks down, or
/// binding so weak that the contact grows very slowly with ρ̄_l. `None` where none fits.
fn stuck_at_free_sphere(params: &Params) -> Option<String> {
    let force = crate::model::binding::force_per_bond(params.kappa, params.h0, 0.0);
    let binding = params.gamma * force / params.p0();
    let drift = params.gamma3 * force;
    let g = |v: f64| format!("{v:.2e}");
    if !force.is_finite() {
        // 1/h0^5 overflows below h0 ≈ 1e-61; otherwise the shielding's factors in kappa.
        return Some(if params.h0.powi(5) < 1e-300 {
            format!(
                "the gap h0 = {} is so small that the binding force at the contact, which grows like 1/h0^5, is not a finite number",
                Exact(params.h0)
            )
        } else {
            format!(
                "the Debye length is so short (kappa = {}) that the binding force at the contact is not a finite number",
                Exact(params.kappa)
            )
        });
    }
    if drift > STRONG_DRIFT {
        return Some(format!(
            "receptor drift is so strong (gamma3 times the binding force at the contact is {}, against about 4e-3 in the original state; gamma3 = {}) that the receptor density grows beyond any finite number as soon as a contact forms",
            g(drift),
            Exact(params.gamma3)
        ));
    }
    if binding > STRONG_BINDING {
        return Some(format!(
            "binding is so strong (gamma times the binding force at the contact over P0 is {}, against about 1.5 in the original state; gamma = {}, h0 = {}, kappa = {}) that a shot with any contact breaks down",
            g(binding),
            Exact(params.gamma),
            Exact(params.h0),
            Exact(params.kappa)
        ));
    }
    (binding < WEAK_BINDING).then(|| format!(
        "binding is so weak (gamma times the binding force at the contact over P0 is {}, against about 1.5 in the original state: a short Debye length, a wide gap, a small gamma) that the contact grows very slowly with rho_l: sweep rho_l down from the end instead, and the branch stops where the contact vanishes",
        g(binding)
    ))
}

/// Whether the groups a hair beyond a branch's last point, in its direction, leave the
/// model's domain (P0 ≤ 0): steps that crowd against that edge until they are too small
/// have found it.
fn leaves_domain(family: &CellFamily, b: &continuation::Branch) -> bool {
    let Some(last) = b.points.last() else {
        return false;
    };
    let direction = last.tangent[last.tangent.len() - 1].signum();
    let beyond = last.p + direction * 1e-6 * last.p.abs().max(1.0);
    matches!(
        family.params_at(beyond).validate(),
        Err(crate::model::ParamsError::NotInflated { .. })
    )
}

/// How a continuation of `family` ended, in the model's terms.
pub(super) fn outcome(
    family: &CellFamily,
    b: &continuation::Branch,
    settings: &ContinuationSettings,
) -> Outcome {
    let at = |p: f64| At {
        param: family.sweep.swept(),
        value: family.value(p),
    };
    let last = b.points.last().map(|pt| at(pt.p));
    match &b.stop {
        Stop::Reached => Outcome::Reached,
        Stop::Terminal(kind) => {
            let boundary = match kind {
                continuation::EventKind::Monitor(i) => match family.monitor(*i) {
                    Some(CellMonitor::Validity(v)) => Some(Boundary::Invalid(v)),
                    Some(CellMonitor::ContactVanishing) => Some(Boundary::ContactVanished),
                    Some(CellMonitor::Kink) | None => None,
                },
                // (The cell's walks set no state bound.)
                continuation::EventKind::Fold | continuation::EventKind::StateBound => None,
            };
            match (boundary, last) {
                (Some(why), Some(at)) => Outcome::Stopped { at, why },
                _ => Outcome::Failed {
                    at: last,
                    why: Failure::Solve(format!("{kind} ended the branch unexpectedly")),
                },
            }
        }
        Stop::StepTooSmall { p, .. } if leaves_domain(family, b) => Outcome::Stopped {
            at: at(*p),
            why: Boundary::OutsideDomain,
        },
        Stop::StepTooSmall { p, error } => Outcome::Failed {
            at: Some(at(*p)),
            why: Failure::StepTooSmall {
                ds_min: settings.ds_min(),
                reason: match b.points.as_slice() {
                    // No step taken from the free sphere: say why, where the groups tell.
                    [start] if start.x[Unknowns::CONTACT_ANGLE] == 0.0 => {
                        match stuck_at_free_sphere(&family.params_at(start.p)) {
                            Some(why) => format!(
                                "{error}; the branch could not leave the free sphere: {why}"
                            ),
                            None => format!("{error}; the branch could not leave the free sphere"),
                        }
                    }
                    _ => error.to_string(),
                },
            },
        },
        _ => engine_outcome(b, settings, &at, &|unknown| {
            Unknowns::NAMES
                .get(unknown)
                .copied()
                .unwrap_or("an unknown")
        }),
    }
}

/// How a continuation ended where the stop says it all, whatever the problem: the
/// engine's own stops, with `at` giving the swept value at a coordinate and
/// `unknown_name` naming an unknown. (The problem's own monitors and its start are its
/// caller's to tell.)
pub(super) fn engine_outcome(
    b: &continuation::Branch,
    settings: &ContinuationSettings,
    at: &dyn Fn(f64) -> At,
    unknown_name: &dyn Fn(usize) -> &'static str,
) -> Outcome {
    let last = b.points.last().map(|pt| at(pt.p));
    match &b.stop {
        Stop::Reached => Outcome::Reached,
        Stop::Terminal(kind) => Outcome::Failed {
            at: last,
            why: Failure::Solve(format!("{kind} ended the branch unexpectedly")),
        },
        Stop::StepTooSmall { p, error } => Outcome::Failed {
            at: Some(at(*p)),
            why: Failure::StepTooSmall {
                ds_min: settings.ds_min(),
                reason: error.to_string(),
            },
        },
        Stop::TooManyPoints => Outcome::Failed {
            at: last,
            why: Failure::MaxPoints(settings.max_points()),
        },
        Stop::Runaway {
            p,
            unknown,
            from,
            to,
        } => Outcome::Stopped {
            at: at(*p),
            why: Boundary::Runaway {
                unknown: unknown_name(*unknown),
                from: *from,
                to: *to,
            },
        },
        Stop::Stalled { p, moved, points } => Outcome::Failed {
            at: Some(at(*p)),
            why: Failure::Stalled {
                moved: at(*p).value - at(*p - *moved).value,
                points: *points,
            },
        },
        Stop::ResidualFloor { p, residual } => Outcome::Failed {
            at: Some(at(*p)),
            why: Failure::ResidualFloor {
                residual: *residual,
                tol: settings.newton().tol(),
            },
        },
        Stop::Failed { p, error } => Outcome::Failed {
            at: Some(at(*p)),
            why: Failure::Solve(error.to_string()),
        },
        // (A run discards a job it stopped: this is never reported.)
        Stop::Cancelled { p } => Outcome::Failed {
            at: Some(at(*p)),
            why: Failure::Solve(b.stop.to_string()),
        },
        // (Only walks with a budget end so, and [`walk`] says so itself.)
        Stop::OutOfWork { p } => Outcome::Failed {
            at: Some(at(*p)),
            why: Failure::Solve(b.stop.to_string()),
        },
    }
}

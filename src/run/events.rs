//! Finding the event a tracked branch starts from (the saturation kink, a fold), the
//! one-sided slopes of F̄_ad at a kink, and error estimates at marks.

use super::error::StageError;
use super::start::{from_free_sphere, reach_otherwise};
use super::walk::{add_work, branch_to, settings_for, WalkError};
use crate::cell::problem::{CellFamily, CellMonitor, Sweep, Watch};
use crate::cell::sensitivity;
use crate::cell::solve::solve_near;
use crate::cell::solve::{Solution, SolveError};
use crate::cell::{Method, SolverSettings, Unknowns};
use crate::format::Exact;
use crate::model::binding::Supply;
use crate::model::{ParamName, Params};
use crate::numerics::continuation::{self, BranchPoint, EventKind, Stop};
use crate::numerics::newton::NewtonSettings;
use crate::results::{BranchTiming, ErrorEstimate};
use crate::scene::BranchSpec;
use nalgebra::{DMatrix, DVector};

/// The first event that `is_wanted` picks on the branch of `family` from `x0` at `from`
/// to `to`: its unknowns and coordinate, or the branch's stop if there is none.
#[allow(clippy::too_many_arguments)]
fn first_event(
    family: &CellFamily,
    x0: Unknowns,
    from: f64,
    to: f64,
    tangent0: Option<DVector<f64>>,
    settings: &continuation::ContinuationSettings,
    is_wanted: impl Fn(&CellFamily, &EventKind) -> bool,
    timing: &mut BranchTiming,
) -> Result<Result<(Unknowns, f64), Stop>, StageError> {
    let b = branch_to(
        family,
        x0.to_vector(),
        (from, to),
        tangent0,
        settings,
        &mut (),
    )
    .map_err(WalkError::from)?;
    add_work(timing, &b.work);
    timing.shooting_integrations += family.integrations();
    Ok(match b.events.iter().find(|e| is_wanted(family, &e.kind)) {
        Some(e) => Ok((Unknowns::from_slice(e.point.x.as_slice()), e.point.p)),
        None => Err(b.stop),
    })
}

/// The saturation kink on the ρ̄_l branch from the free sphere at `params`: (x, ρ̄_l*).
/// Where that walk stops before finding it (below about 1 nm Debye length its first step
/// fails), the kink is looked for down from ρ̄_l = 10, reached as `solve` reaches a point.
pub(super) fn find_kink(
    params: &Params,
    branch: &BranchSpec,
    timing: &mut BranchTiming,
) -> Result<(Unknowns, f64), StageError> {
    const SEARCH_TO: f64 = 10.0;
    let base = params.with(ParamName::RhoL, 0.0);
    // A family of its own for each walk: a family counts its shots from its making.
    let family = || {
        CellFamily::new(
            Sweep::new(base, ParamName::RhoL, false),
            branch.solver.method,
        )
        .watching(Watch::KINK)
    };
    let settings = settings_for(branch, Vec::new(), false)?;
    let is_kink = |family: &CellFamily, k: &EventKind| matches!(k, EventKind::Monitor(i) if family.monitor(*i) == Some(CellMonitor::Kink));
    let upward = first_event(
        &family(),
        Unknowns::free_sphere(&base),
        0.0,
        SEARCH_TO,
        Some(Unknowns::free_sphere_tangent()),
        &settings,
        is_kink,
        timing,
    )?;
    let up_stop = match upward {
        Ok(found) => return Ok(found),
        // Only a search that went the whole way may say there is none.
        Err(Stop::Reached) => {
            return Err(StageError::NoKink {
                search_to: SEARCH_TO,
                params: *params,
            })
        }
        Err(stop) => stop,
    };
    let failed = |down: StageError| StageError::KinkSearchStopped {
        search_to: SEARCH_TO,
        params: *params,
        up: Box::new(up_stop.clone()),
        down: Box::new(down),
    };
    let top = reach_otherwise(&base.with(ParamName::RhoL, SEARCH_TO), branch, timing)
        .map_err(|e| failed(e.context(format!("nor at rho_l = {SEARCH_TO}"))))?;
    let downward = first_event(
        &family(),
        top,
        SEARCH_TO,
        0.0,
        None,
        &settings,
        is_kink,
        timing,
    )?;
    downward.map_err(|stop| match stop {
        Stop::Reached => StageError::NoKink {
            search_to: SEARCH_TO,
            params: *params,
        },
        other => failed(
            StageError::Stopped(Box::new(other)).context(format!("down from rho_l = {SEARCH_TO}")),
        ),
    })
}

/// A fold of the branch in `a` from its value in `params` to `a_to` (solution reached from
/// the free sphere): (x, a*).
pub(super) fn find_fold(
    params: &Params,
    a: ParamName,
    a_to: f64,
    branch: &BranchSpec,
    timing: &mut BranchTiming,
) -> Result<(Unknowns, f64), StageError> {
    let x0 = from_free_sphere(params, params.rho_l, branch, timing)?;
    let mut sweep = Sweep::new(*params, a, false);
    sweep.pin(a_to);
    let family = CellFamily::new(sweep, branch.solver.method).watching(Watch::VALIDITY);
    let settings = settings_for(branch, Vec::new(), true)?;
    let from = params.get(a);
    first_event(
        &family,
        x0,
        from,
        a_to,
        None,
        &settings,
        |_, k| *k == EventKind::Fold,
        timing,
    )?
    .map_err(|stop| StageError::NoFold {
        param: a,
        from,
        to: a_to,
        stop: Box::new(stop),
    })
}

/// The solution re-solved with the method tightened (tol / 100, or twice the RK4 steps),
/// with the integrations spent.
fn tighter_solve(
    s: &Solution,
    jacobian: Option<&DMatrix<f64>>,
) -> Result<(Solution, u64), StageError> {
    let tighter = match s.method {
        Method::Adaptive { tol } => Method::Adaptive {
            tol: (tol / 100.0).max(1e-14),
        },
        Method::Rk4 { steps } => Method::Rk4 { steps: 2 * steps },
    };
    let settings = SolverSettings {
        method: tighter,
        // The floor an adaptive solve reaches: replayed and re-adapted grids agree to
        // about 1e-13.
        newton: NewtonSettings::default().with_tol(1e-12),
    };
    let tight = solve_near(&s.params, &s.unknowns, &settings, jacobian)
        .map_err(|e| StageError::from(e).context(format!("error estimate at {}", s.params)))?;
    let integrations = tight.work.shooting_integrations;
    Ok((tight, integrations))
}

/// What residuals of size `residual` (the located solve's and the tighter one's, each
/// met only to the Newton tolerance) may move ρ̄_B by, to first order: |e_ρBᵀ F_x⁻¹|₁ times
/// the residual, from the Jacobian [F_x | F_p] at the kink. Where the integration error
/// has fallen to this noise (RK4 at 400 steps and more), the change under the tighter
/// solve no longer measures the error, and this term bounds what it misses.
fn residual_noise(jacobian: &DMatrix<f64>, residual: f64) -> f64 {
    let n = jacobian.nrows();
    let jx = jacobian.columns(0, n).transpose();
    let mut e = DVector::zeros(n);
    e[Unknowns::DENSITY_BOTTOM] = 1.0;
    jx.lu()
        .solve(&e)
        .map_or(0.0, |w| w.iter().map(|v| v.abs()).sum::<f64>() * residual)
}

/// Slowest convergence in the method's setting assumed for the tighter solve's own
/// error: errors fall at least as (tol)^½ for the adaptive method (the ligand kink's
/// measured 0.8 … 1.2 per decade of tol, 1e-5 … 1e-11), and as steps^−3 for RK4: its
/// order is 4 asymptotically, but at 100 to 250 steps the ligand kink's error was
/// 0.99 to 1.02 of the order-4 estimate, with no margin.
const ADAPTIVE_ORDER_IN_TOL: f64 = 0.5;
const RK4_ORDER: f64 = 3.0;

/// 1 / (1 − r^−α): how much larger than its change under a tightening by r (from `coarse`
/// to `tight`) an error falling as r^−α can be. 2 where the tighter method is no tighter
/// (the adaptive tolerance at its floor): the change then measures noise alone.
fn tightening_factor(coarse: Method, tight: Method) -> f64 {
    let reduction = match (coarse, tight) {
        (Method::Adaptive { tol: a }, Method::Adaptive { tol: b }) => {
            (a / b).powf(ADAPTIVE_ORDER_IN_TOL)
        }
        (Method::Rk4 { steps: a }, Method::Rk4 { steps: b }) => {
            (b as f64 / a as f64).powf(RK4_ORDER)
        }
        _ => 1.0,
    };
    if reduction > 1.0 {
        1.0 / (1.0 - 1.0 / reduction)
    } else {
        2.0
    }
}

/// Re-solve a solution with the method tightened and compare (and the integrations spent).
pub(super) fn error_estimate(
    s: &Solution,
    jacobian: Option<&DMatrix<f64>>,
) -> Result<(ErrorEstimate, u64), StageError> {
    let (tight, integrations) = tighter_solve(s, jacobian)?;
    let (o, t) = (&s.observables, &tight.observables);
    Ok((
        ErrorEstimate {
            f_ad: (o.f_ad - t.f_ad).abs(),
            height: (o.height - t.height).abs(),
            p_f: (o.p_f - t.p_f).abs(),
        },
        integrations,
    ))
}

/// What is measured at a kink besides its place.
pub(super) struct KinkNumbers {
    /// dF̄_ad/d(value) just below.
    pub slope_below: f64,
    /// dF̄_ad/d(value) just above.
    pub slope_above: f64,
    /// How far the kink may lie from its located value (see
    /// [`crate::results::CellEvent::Kink`]).
    pub uncertainty: Option<f64>,
    /// Plain integrations spent.
    pub integrations: u64,
    /// Integrations with sensitivities spent.
    pub sensitivity_integrations: u64,
}

/// The kink's one-sided slopes from the exact sensitivities on each side, no side solves:
/// [(dF̄_ad/dv, dg/dv) below, the same above] and the integrations with sensitivities
/// spent, with g = ρ̄_B − ρ̄_l and v the swept value. The receptor-limited side (g < 0)
/// lies below where g grows with v. None where the sides cannot be told apart (g's slopes
/// differ in sign: a fold at the kink) or the sensitivities fail (a singular Jacobian).
///
/// Each side's slope is the limit at the kink. On the ligand-limited side a band of the
/// free membrane next to the contact, where ρ̄ > ρ̄_l still, grows as √|g| (ρ̄ is largest at
/// the contact front), so F̄_ad there moves as a + b Δv + c |Δv|^{3/2}: a difference over a
/// finite step Δv (the earlier versions' 1e-4 relative) misses the limit b by O(√Δv).
fn exact_kink_slopes(sweep: &Sweep, at: &Solution, p: f64) -> Option<([(f64, f64); 2], u64)> {
    let path = |c: f64| sweep.params_at(c);
    let dv_dp = sensitivity::rate_of(&|c| sweep.value(c), p);
    let side = |supply: Supply| -> Option<((f64, f64), u64)> {
        let d = sensitivity::along_paths(at, &[(p, &path)], Some(supply)).ok()?;
        let g = d.unknowns[0][Unknowns::DENSITY_BOTTOM] - d.groups[0][ParamName::RhoL.index()];
        Some(((d.observables[0][0] / dv_dp, g / dv_dp), d.integrations))
    };
    let (receptor, ligand) = rayon::join(
        || side(Supply::ReceptorLimited),
        || side(Supply::LigandLimited),
    );
    let ((receptor, n_receptor), (ligand, n_ligand)) = (receptor?, ligand?);
    // Transversal: g crosses zero the same way on both sides.
    if !(receptor.1 * ligand.1 > 0.0 && dv_dp.is_finite() && dv_dp != 0.0) {
        return None;
    }
    let slopes = if receptor.1 > 0.0 {
        [receptor, ligand]
    } else {
        [ligand, receptor]
    };
    Some((slopes, n_receptor + n_ligand))
}

/// The kink's one-sided slopes by differences, where [`exact_kink_slopes`] has none:
/// second-order one-sided differences from solves at two points on each side, over a
/// relative 1e-4 of the value; [(dF̄_ad/dv, dg/dv) below, the same above] and the
/// integrations spent.
fn difference_slopes(
    family: &CellFamily,
    at: &Solution,
    p: f64,
    jacobian: Option<&DMatrix<f64>>,
    neighbours: [Option<&BranchPoint>; 2],
) -> Result<([(f64, f64); 2], u64), StageError> {
    let v = family.value(p);
    // Relative to the value, with a floor near 0 in the sweep's own units (1 for a group,
    // the base value of an SI input).
    let eps = 1e-4 * v.abs().max(1e-3 * family.sweep.unit_value());
    let settings = SolverSettings {
        method: family.method,
        ..Default::default()
    };
    // Each side's two solves in turn: the first from the line through the kink and the
    // branch point nearest it on that side (where there is one), the second from the line
    // through the kink and the first, which misses it by O(ε²) instead of O(ε). The sides
    // run in parallel (the sweep, unlike the family with its caches, is shared freely).
    let sweep = &family.sweep;
    let solve_at = |value: f64, guess: &Unknowns| {
        solve_near(
            &sweep.params_at(sweep.coordinate(value)),
            guess,
            &settings,
            jacobian,
        )
    };
    let failed = |value: f64| {
        move |e: SolveError| {
            StageError::from(e).context(format!("kink slope at {} = {}", sweep.param, Exact(value)))
        }
    };
    let [below, above] = neighbours.map(|nb| nb.map(|pt| (family.value(pt.p), &pt.x)));
    let xk = at.unknowns.to_vector();
    let along = |to: &DVector<f64>, over: f64, by: f64| {
        Unknowns::from_slice((&xk + (to - &xk) * (by / over)).as_slice())
    };
    let side = |d: f64,
                neighbour: Option<(f64, &DVector<f64>)>|
     -> Result<[(f64, f64, u64); 2], StageError> {
        let from_neighbour = neighbour.map(|(value, x)| solve_at(v + d, &along(x, value - v, d)));
        // A neighbour that misleads (past a fold, say): from the kink itself, with the
        // attempt's integrations counted.
        let (near, spent) = match from_neighbour {
            Some(Ok(s)) => (s, 0),
            other => {
                let spent = match other {
                    Some(Err(SolveError::NotConverged {
                        shooting_integrations,
                        ..
                    })) => shooting_integrations,
                    _ => 0,
                };
                (solve_at(v + d, &at.unknowns).map_err(failed(v + d))?, spent)
            }
        };
        let far = solve_at(v + 2.0 * d, &along(&near.unknowns.to_vector(), d, 2.0 * d))
            .map_err(failed(v + 2.0 * d))?;
        let near_integrations = near.work.shooting_integrations + spent;
        Ok([
            (&near, near_integrations),
            (&far, far.work.shooting_integrations),
        ]
        .map(|(s, n)| (s.observables.f_ad, kink_test(s), n)))
    };
    let (below, above) = rayon::join(|| side(-eps, below), || side(eps, above));
    let (below, above) = (below?, above?);
    let integrations = below.iter().chain(&above).map(|(_, _, n)| n).sum();
    let at_kink = (at.observables.f_ad, kink_test(at));
    let below = (
        (3.0 * at_kink.0 - 4.0 * below[0].0 + below[1].0) / (2.0 * eps),
        (3.0 * at_kink.1 - 4.0 * below[0].1 + below[1].1) / (2.0 * eps),
    );
    let above = (
        (-3.0 * at_kink.0 + 4.0 * above[0].0 - above[1].0) / (2.0 * eps),
        (-3.0 * at_kink.1 + 4.0 * above[0].1 - above[1].1) / (2.0 * eps),
    );
    Ok(([below, above], integrations))
}

/// The kink's test function g = ρ̄_B − ρ̄_l.
fn kink_test(s: &Solution) -> f64 {
    s.unknowns.density_bottom - s.params.rho_l
}

/// At a kink at coordinate `p`: the one-sided slopes of F_ad and of the test function
/// g = ρ̄_B − ρ̄_l, exact from the sensitivities on each side ([`exact_kink_slopes`]; by
/// differences of side solves where they fail), and the kink's uncertainty, g's error over
/// its smaller slope. g's error is its value at the located point plus its change under a
/// tighter integration.
pub(super) fn kink_numbers(
    family: &CellFamily,
    at: &Solution,
    p: f64,
    jacobian: Option<&DMatrix<f64>>,
    neighbours: [Option<&BranchPoint>; 2],
) -> Result<KinkNumbers, StageError> {
    let sweep = &family.sweep;
    let (exact, tight) = rayon::join(
        || exact_kink_slopes(sweep, at, p),
        || tighter_solve(at, jacobian),
    );
    let (slopes, mut integrations, sensitivity_integrations) = match exact {
        Some((slopes, n)) => (slopes, 0, n),
        None => {
            let (slopes, n) = difference_slopes(family, at, p, jacobian, neighbours)?;
            (slopes, n, 0)
        }
    };
    let [(slope_below, g_below), (slope_above, g_above)] = slopes;
    let g0 = kink_test(at);
    let uncertainty = tight.ok().and_then(|(t, n)| {
        integrations += n;
        // The tighter solve has an error of its own: where errors fall as (tol)^α, the
        // located value's is at most |Δg| / (1 − r^−α) for a tightening by r.
        let error = g0.abs()
            + (kink_test(&t) - g0).abs() * tightening_factor(at.method, t.method)
            + jacobian.map_or(0.0, |j| {
                residual_noise(j, at.observables.residual + t.observables.residual)
            });
        let slope = g_below.abs().min(g_above.abs());
        let u = error / slope;
        u.is_finite().then_some(u)
    });
    Ok(KinkNumbers {
        slope_below,
        slope_above,
        uncertainty,
        integrations,
        sensitivity_integrations,
    })
}

//! CellFamily: the cell as a ContinuationProblem, with every point's kept shot, its
//! solution evaluated on demand, its monitors declared to the engine, and its frozen grids.

use super::{CellMonitor, EvaluationError, FrozenGrid, Sweep, Watch};
use crate::cell::observables::{profile, ProfileRow, Violation, PROFILE_CONTACT_SAMPLES};
use crate::cell::shooting::{Discretisation, Method, ParamPath, Shooting, Tally};
use crate::cell::shooting::{Shot, ShotEnd, Unknowns, UNKNOWNS};
use crate::cell::solve::{evaluate_shot, Solution};
use crate::model::SiName;
use crate::model::{ParamName, Params};
use crate::numerics;
use crate::numerics::problem::{ContinuationProblem, Freezable, Frozen, Monitor};
use nalgebra::{DMatrix, DVector};
use std::cell::{OnceCell, RefCell};
use std::collections::HashMap;

/// An evaluated point: its solution and the adaptive shot there, with its trajectories
/// (for a Jacobian at the point, whose base shot is then known, and for a profile).
#[derive(Debug, Clone)]
struct Judged {
    shot: Shot,
    /// Evaluated from the shot when first asked for (most shot points are iterates that
    /// no record looks at).
    solution: OnceCell<Solution>,
}

/// Key of a point (x, parameters) for caches: the exact bits.
fn key(x: &DVector<f64>, params: &Params) -> Vec<u64> {
    x.iter()
        .copied()
        .chain(ParamName::ALL.iter().map(|n| params.get(*n)))
        .map(f64::to_bits)
        .collect()
}

/// Contact angles above this are resolvable whatever the tolerance (checked cheaply).
const RESOLVED_CONTACT: f64 = 1e-3;

/// A one-parameter family of cell problems.
#[derive(Debug)]
pub struct CellFamily {
    /// The swept group and how the coordinate maps to the groups.
    pub sweep: Sweep,
    /// Integration method.
    pub method: Method,
    /// The monitors, in order (see [`CellFamily::watching`]).
    monitors: Vec<CellMonitor>,
    /// The shooting integrations made (residuals, Jacobian columns, evaluations) and
    /// their steps (a replay its grid's, an adaptive shot those it took): the work, which
    /// the time follows. The shooting counts them where it integrates.
    tally: Tally,
    /// Solutions evaluated for the monitors, by point: the branch's records reuse them,
    /// and [`CellFamily::forget_evaluations`] empties it once they are recorded.
    evaluated: RefCell<HashMap<Vec<u64>, Judged>>,
    /// Newton tolerance the branch is solved to, max(1e-10, 2 tol) for the adaptive method
    /// (for the contact-resolution monitor).
    pub tol: f64,
    /// The most integration steps a walk of the family may take: once
    /// [`CellFamily::steps`] reaches it, a continuation ends with `Stop::OutOfWork`.
    /// `None` (the default): no bound but the walk's own.
    pub budget: Option<u64>,
}

impl CellFamily {
    /// A family along `sweep` with the kink and all validity monitors.
    pub fn new(sweep: Sweep, method: Method) -> Self {
        let mut monitors = vec![CellMonitor::Kink];
        monitors.extend(Violation::ALL.map(CellMonitor::Validity));
        monitors.push(CellMonitor::ContactVanishing);
        CellFamily {
            sweep,
            method,
            monitors,
            evaluated: Default::default(),
            tally: Tally::new(),
            budget: None,
            tol: crate::cell::solve::effective_tol(
                crate::numerics::newton::NewtonSettings::default().tol(),
                method,
            ),
        }
    }

    /// The family watching only the monitors `watch` names (all by default).
    pub fn watching(mut self, watch: Watch) -> Self {
        self.monitors.retain(|m| match m {
            CellMonitor::Kink => watch.kink,
            CellMonitor::Validity(_) | CellMonitor::ContactVanishing => watch.validity,
        });
        self
    }

    /// Monitor `index` of the family's, as declared to the engine.
    pub fn monitor(&self, index: usize) -> Option<CellMonitor> {
        self.monitors.get(index).copied()
    }

    /// The swept group.
    pub fn param(&self) -> ParamName {
        self.sweep.param
    }

    /// Parameter value at continuation coordinate `p`.
    pub fn value(&self, p: f64) -> f64 {
        self.sweep.value(p)
    }

    /// Continuation coordinate of a parameter value.
    pub fn coordinate(&self, value: f64) -> f64 {
        self.sweep.coordinate(value)
    }

    /// The seven groups at coordinate `p`.
    pub fn params_at(&self, p: f64) -> Params {
        self.sweep.params_at(p)
    }
}

impl CellFamily {
    /// Shooting integrations made so far (counted by the shooting where it makes them).
    pub fn integrations(&self) -> u64 {
        self.tally.integrations()
    }

    /// Integrations with sensitivities made so far (exact Jacobians: tangents near
    /// folds, fold refinement).
    pub fn sensitivity_integrations(&self) -> u64 {
        self.tally.sensitivity_integrations()
    }

    /// Integration steps taken so far (see [`CellFamily::budget`]).
    pub fn steps(&self) -> u64 {
        self.tally.steps()
    }

    /// Drop the solutions kept for the records (once the branch is recorded).
    pub fn forget_evaluations(&self) {
        self.evaluated.borrow_mut().clear();
    }

    fn checked(&self, params: &Params) -> Result<Shooting<'_>, EvaluationError> {
        params.validate()?;
        Ok(Shooting::counted(*params, self.method, &self.tally))
    }

    /// The checked solution at unknowns `x` and coordinate `p`; see [`CellFamily::evaluate_at`].
    pub fn evaluate(&self, x: &DVector<f64>, p: f64) -> Result<Solution, EvaluationError> {
        self.evaluate_at(&self.params_at(p), x)
    }

    /// The checked solution (observables, margins, validity) at `params` and `x`. Cached, so
    /// the monitors and the branch's records share one evaluation per point.
    pub fn evaluate_at(
        &self,
        params: &Params,
        x: &DVector<f64>,
    ) -> Result<Solution, EvaluationError> {
        self.shoot_at(params, x)?;
        let evaluated = self.evaluated.borrow();
        let j = evaluated.get(&key(x, params)).expect("shot above");
        let unknowns = Unknowns::from_slice(x.as_slice());
        let solution = j
            .solution
            .get_or_init(|| evaluate_shot(params, &unknowns, self.method, &j.shot));
        Ok(solution.clone())
    }

    /// The adaptive shot (with trajectories) at `params` and `x`, made once and kept.
    fn shoot_at(&self, params: &Params, x: &DVector<f64>) -> Result<(), EvaluationError> {
        let k = key(x, params);
        if self.evaluated.borrow().contains_key(&k) {
            return Ok(());
        }
        // Outside the model's domain nothing is evaluated (a chord corrector, which needs
        // no Jacobian, would otherwise converge there).
        let shooting = self.checked(params)?;
        let unknowns = Unknowns::from_slice(x.as_slice());
        let shot = shooting.shoot(&unknowns, true)?;
        self.keep(k, shot);
        Ok(())
    }

    /// Keep `shot` as the evaluation of the point with key `k` (a point's first stands).
    fn keep(&self, k: Vec<u64>, shot: Shot) {
        self.evaluated
            .borrow_mut()
            .entry(k)
            .or_insert_with(|| Judged {
                shot,
                solution: OnceCell::new(),
            });
    }

    /// The adaptive grid and shot end at an evaluated point (adaptive method only).
    fn adapted_at(&self, params: &Params, x: &DVector<f64>) -> Option<(Vec<f64>, ShotEnd)> {
        if !self.method.replays() {
            return None;
        }
        let evaluated = self.evaluated.borrow();
        let j = evaluated.get(&key(x, params))?;
        (!j.shot.grid.is_empty()).then(|| (j.shot.grid.clone(), j.shot.end()))
    }

    /// The profile of an evaluated solution from the shot kept for it (`None` where the
    /// solution was not evaluated here, or its records were dropped).
    pub fn kept_profile(&self, s: &Solution) -> Option<Vec<ProfileRow>> {
        let evaluated = self.evaluated.borrow();
        let j = evaluated.get(&key(&s.unknowns.to_vector(), &s.params))?;
        Some(profile(
            &s.params,
            &s.unknowns,
            &j.shot,
            PROFILE_CONTACT_SAMPLES,
        ))
    }

    /// The residual at `params` and `x`, on a frozen grid if given.
    pub(super) fn residual_on(
        &self,
        params: &Params,
        x: &DVector<f64>,
        frozen: Option<&FrozenGrid>,
    ) -> Result<DVector<f64>, EvaluationError> {
        match frozen {
            Some(f) if f.params == *params && &f.x == x => return Ok(f.residual.clone()),
            Some(f) => return self.replayed(params, x, f),
            // Off a frozen grid an adaptive residual is a corrector's final judgement,
            // made where the monitors and the records look next: one evaluation serves
            // all three.
            None if self.method.replays() => {
                let s = self.evaluate_at(params, x)?;
                return Ok(DVector::from_column_slice(&s.residual));
            }
            None => {}
        }
        let shooting = self.checked(params)?;
        let unknowns = Unknowns::from_slice(x.as_slice());
        let r = shooting.residual_on(&unknowns, frozen.map(|f| f.grid.as_slice()))?;
        Ok(DVector::from_column_slice(&r))
    }

    /// The residual at `params` and `x` on the frozen grid of `frozen`. Where every replayed
    /// step passes the adaptive method's own error test, the grid is as fine as the
    /// method would choose there, and the shot is the point's evaluation: a judgement at
    /// the point (the corrector's, when this is its last iterate) finds it made.
    fn replayed(
        &self,
        params: &Params,
        x: &DVector<f64>,
        frozen: &FrozenGrid,
    ) -> Result<DVector<f64>, EvaluationError> {
        let shooting = self.checked(params)?;
        let unknowns = Unknowns::from_slice(x.as_slice());
        let shot = shooting.shoot_with(&unknowns, Discretisation::Replay(&frozen.grid), true)?;
        let residual = DVector::from_column_slice(&shot.residual);
        if shot.passes_error_test() {
            self.keep(key(x, params), shot);
        }
        Ok(residual)
    }

    /// Residual and [F_x | one column per path] at `params` and `x`, on a frozen grid if
    /// given.
    pub(super) fn jacobian_on(
        &self,
        params: &Params,
        x: &DVector<f64>,
        paths: &[ParamPath<'_>],
        frozen: Option<&FrozenGrid>,
    ) -> Result<(DVector<f64>, DMatrix<f64>), EvaluationError> {
        // Without a frozen grid the Jacobian starts from an adaptive shot at x: where x
        // was judged already, that shot is at hand.
        let shooting = self.checked(params)?;
        let unknowns = Unknowns::from_slice(x.as_slice());
        if let (None, Some((grid, base))) = (frozen, self.adapted_at(params, x)) {
            let jac = shooting.jacobian_adapted(&unknowns, paths, &grid, &base)?;
            return Ok((DVector::from_column_slice(&base.residual), jac));
        }
        let (shot, jac) =
            shooting.jacobian_on(&unknowns, paths, frozen.map(|f| f.grid.as_slice()))?;
        Ok((DVector::from_column_slice(&shot.residual), jac))
    }

    /// Residual and the exact [F_x | one column per path] at `params` and `x` (see
    /// [`Shooting::exact_jacobian_on`]), on a frozen grid if given.
    pub(super) fn exact_jacobian_on(
        &self,
        params: &Params,
        x: &DVector<f64>,
        paths: &[ParamPath<'_>],
        frozen: Option<&FrozenGrid>,
    ) -> Result<(DVector<f64>, DMatrix<f64>), EvaluationError> {
        let shooting = self.checked(params)?;
        let unknowns = Unknowns::from_slice(x.as_slice());
        let (shot, jac) =
            shooting.exact_jacobian_on(&unknowns, paths, frozen.map(|f| f.grid.as_slice()))?;
        Ok((DVector::from_column_slice(&shot.residual), jac))
    }

    /// The step grid adapted at `params` and `x`, frozen (`None` for RK4, whose grid is
    /// fixed, and where `x` cannot be shot). The adaptive shot there is the point's
    /// evaluation: where the corrector converges at its start (or a later round starts
    /// there), the judgement and the records find it made.
    pub(super) fn frozen_at(&self, params: &Params, x: &DVector<f64>) -> Option<FrozenGrid> {
        if !self.method.replays() {
            return None;
        }
        self.shoot_at(params, x).ok()?;
        let (grid, end) = self.adapted_at(params, x)?;
        Some(FrozenGrid {
            grid,
            x: x.clone(),
            params: *params,
            residual: DVector::from_column_slice(&end.residual),
        })
    }

    /// The monitor values at `params` and `x`, in the order of [`CellFamily::monitors`].
    pub fn monitor_values_at(
        &self,
        params: &Params,
        x: &DVector<f64>,
    ) -> Result<Vec<f64>, EvaluationError> {
        let unknowns = Unknowns::from_slice(x.as_slice());
        let needs_margins = self
            .monitors
            .iter()
            .any(|m| matches!(m, CellMonitor::Validity(_)));
        let margins = if needs_margins {
            Some(self.evaluate_at(params, x)?.margins)
        } else {
            None
        };
        Ok(self
            .monitors
            .iter()
            .map(|m| match m {
                CellMonitor::Kink => unknowns.density_bottom - params.rho_l,
                CellMonitor::ContactVanishing => self.contact_resolution(params, &unknowns),
                CellMonitor::Validity(v) => {
                    let k = Violation::ALL.iter().position(|w| w == v).expect("listed");
                    let value = margins.expect("computed above").values()[k];
                    // The contact may shrink to a point (δ = 0) but not beyond: watch δ
                    // crossing zero from above, with the point contact itself admissible.
                    if *v == Violation::ContactBeyondPole && value == 0.0 {
                        f64::MIN_POSITIVE
                    } else {
                        value
                    }
                }
            })
            .collect())
    }

    /// Where monitor `index` is affine in z = (x, p) along this sweep, its row (see
    /// [`Monitor::row`]): the kink's ρ̄_B − ρ̄_l is, where ρ̄_l is fixed
    /// or moves linearly with a linear coordinate (the group swept or its companion, or
    /// the SI ligand density, whose coordinate is ρ̄_l). In log coordinates, and along
    /// the receptor density ρ_r0 (ρ̄_l = ρ_l/ρ_r0), it is not.
    pub fn affine_monitor(&self, index: usize) -> Option<DVector<f64>> {
        let sweep = &self.sweep;
        if self.monitors.get(index)? != &CellMonitor::Kink || sweep.log {
            return None;
        }
        // dρ̄_l/dp.
        let rate = match (&sweep.si, sweep.companion) {
            (Some(axis), _) => match axis.name {
                SiName::RhoL => 1.0,
                SiName::RhoR0 => return None,
                _ => 0.0,
            },
            (None, _) if sweep.param == ParamName::RhoL => 1.0,
            (None, Some(c)) if c.param == ParamName::RhoL => c.ratio,
            (None, _) => 0.0,
        };
        let mut row = DVector::zeros(UNKNOWNS + 1);
        row[Unknowns::DENSITY_BOTTOM] = 1.0;
        row[UNKNOWNS] = -rate;
        Some(row)
    }

    /// Whether monitor `index` bounds the admissible region.
    pub fn is_terminal(&self, index: usize) -> bool {
        matches!(
            self.monitors[index],
            CellMonitor::Validity(_) | CellMonitor::ContactVanishing
        )
    }

    /// The [`CellMonitor::ContactVanishing`] value at a solution.
    fn contact_resolution(&self, params: &Params, x: &Unknowns) -> f64 {
        let delta = x.contact_angle;
        if delta >= RESOLVED_CONTACT {
            return 1.0;
        }
        if delta <= 0.0 {
            return f64::NEG_INFINITY;
        }
        let shooting = Shooting::counted(*params, self.method, &self.tally);
        // The grid the point was evaluated on, kept with its shot; adapted afresh only
        // where there is none (RK4 has a fixed grid and needs none).
        let grid = match self.adapted_at(params, &x.to_vector()) {
            Some((grid, _)) => Some(grid),
            None if self.method.replays() => shooting.grid_at(x),
            None => None,
        };
        let h = 1e-3 * delta;
        let mut moved = *x;
        moved.contact_angle += h;
        match (
            shooting.residual_on(x, grid.as_deref()),
            shooting.residual_on(&moved, grid.as_deref()),
        ) {
            (Ok(a), Ok(b)) => {
                let slope = a
                    .iter()
                    .zip(&b)
                    .fold(0.0f64, |m, (a, b)| m.max((b - a).abs()))
                    / h;
                (slope * delta / (10.0 * self.tol)).log10()
            }
            _ => f64::NEG_INFINITY,
        }
    }
}

impl CellFamily {
    /// The monitors declared to the engine, in the order of [`CellFamily::monitor_values`].
    pub(super) fn declared(&self) -> Vec<Monitor> {
        (self.monitors.iter().enumerate())
            .map(|(i, m)| {
                let declared = Monitor::new(m.to_string());
                let declared = match m {
                    CellMonitor::Kink => declared.nonsmooth(),
                    CellMonitor::Validity(_) | CellMonitor::ContactVanishing => declared.terminal(),
                };
                match self.affine_monitor(i) {
                    Some(row) => declared.affine(row),
                    None => declared,
                }
            })
            .collect()
    }
}

impl ContinuationProblem for CellFamily {
    fn dim(&self) -> usize {
        UNKNOWNS
    }

    fn residual(&self, x: &DVector<f64>, p: f64) -> numerics::Result<DVector<f64>> {
        Ok(self.residual_on(&self.params_at(p), x, None)?)
    }

    fn jacobian(&self, x: &DVector<f64>, p: f64) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        let sweep = &self.sweep;
        let path = |q: f64| sweep.params_at(q);
        Ok(self.jacobian_on(&self.params_at(p), x, &[(p, &path)], None)?)
    }

    fn exact_jacobian(
        &self,
        x: &DVector<f64>,
        p: f64,
    ) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        let sweep = &self.sweep;
        let path = |q: f64| sweep.params_at(q);
        Ok(self.exact_jacobian_on(&self.params_at(p), x, &[(p, &path)], None)?)
    }

    fn monitors(&self) -> Vec<Monitor> {
        self.declared()
    }

    fn monitor_values(&self, x: &DVector<f64>, p: f64) -> numerics::Result<Vec<f64>> {
        Ok(self.monitor_values_at(&self.params_at(p), x)?)
    }

    fn freezable(&self) -> Option<&dyn Freezable> {
        self.method.replays().then_some(self as &dyn Freezable)
    }

    fn out_of_work(&self) -> bool {
        self.budget.is_some_and(|most| self.steps() >= most)
    }
}

impl Freezable for CellFamily {
    fn freeze(&self, x: &DVector<f64>, p: f64) -> Option<Box<dyn Frozen + '_>> {
        let grid = self.frozen_at(&self.params_at(p), x)?;
        Some(Box::new(FamilyOnGrid { family: self, grid }))
    }
}

/// A [`CellFamily`] on a step grid frozen at one point: a smooth map for the corrector.
struct FamilyOnGrid<'a> {
    family: &'a CellFamily,
    grid: FrozenGrid,
}

impl Frozen for FamilyOnGrid<'_> {
    fn residual(&self, x: &DVector<f64>, p: f64) -> numerics::Result<DVector<f64>> {
        let f = self.family;
        Ok(f.residual_on(&f.params_at(p), x, Some(&self.grid))?)
    }

    fn jacobian(&self, x: &DVector<f64>, p: f64) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        let f = self.family;
        let sweep = &f.sweep;
        let path = |q: f64| sweep.params_at(q);
        Ok(f.jacobian_on(&f.params_at(p), x, &[(p, &path)], Some(&self.grid))?)
    }

    fn residual_at_freeze(&self) -> Option<DVector<f64>> {
        // The frozen residual at its own point is the shot the grid came from.
        Some(self.grid.residual.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::cell::solve::{solve, sphere_guess};
    use std::f64::consts::PI;

    /// A residual on a frozen grid whose every replayed step passes the adaptive method's
    /// error test is the point's evaluation: evaluating there afterwards integrates
    /// nothing more. A grid adapted to a far looser tolerance fails the test, and the
    /// evaluation is an adaptive shot of its own.
    #[test]
    fn a_replay_that_passes_the_error_test_is_the_points_evaluation() {
        let base = Params::default().with(ParamName::Gamma, 2.0 * PI * 1e-4);
        let family = CellFamily::new(Sweep::new(base, ParamName::RhoL, false), Method::default());
        let p = 0.5;
        let params = family.params_at(p);
        let s = solve(&params, &sphere_guess(&params), &Default::default()).unwrap();
        let x = s.unknowns.to_vector();
        let frozen = family.frozen_at(&params, &x).unwrap();
        let mut moved = x.clone();
        moved[Unknowns::DENSITY_BOTTOM] += 1e-7;
        let before = family.integrations();
        let r = family.residual_on(&params, &moved, Some(&frozen)).unwrap();
        let evaluated = family.evaluate(&moved, p).unwrap();
        assert_eq!(family.integrations(), before + 1);
        assert_eq!(evaluated.residual.as_slice(), r.as_slice());

        let loose = Shooting::new(params, Method::Adaptive { tol: 1e-6 });
        let coarse = FrozenGrid {
            grid: loose.grid_at(&s.unknowns).unwrap(),
            ..frozen
        };
        moved[Unknowns::DENSITY_BOTTOM] += 1e-7;
        family.residual_on(&params, &moved, Some(&coarse)).unwrap();
        family.evaluate(&moved, p).unwrap();
        assert_eq!(family.integrations(), before + 3);
    }

    /// At a point contact the residual moves as δ² (times a logarithm), here and with
    /// binding (ρ̄_l > 0): its δ column is zero, and the Jacobian says so rather than
    /// differencing the closed-form pole against an integrated contact front.
    #[test]
    fn the_contact_angle_column_vanishes_at_a_point_contact() {
        let base = Params::default().with(ParamName::Gamma, 2.0 * PI * 1e-4);
        let family = CellFamily::new(Sweep::new(base, ParamName::RhoL, false), Method::default());
        for p in [0.0, 0.5] {
            let x = Unknowns::free_sphere(&family.params_at(p)).to_vector();
            let residual = |delta: f64| {
                let mut moved = x.clone();
                moved[Unknowns::CONTACT_ANGLE] = delta;
                family.residual(&moved, p).unwrap()
            };
            let r0 = residual(0.0);
            let change = |h: f64| (residual(h) - &r0).amax();
            // Doubling δ multiplies the change by about 4 (3.6 with the logarithm): no
            // linear term.
            let ratio = change(2e-3) / change(1e-3);
            assert!((3.2..4.2).contains(&ratio), "at rho_l = {p}: ratio {ratio}");
            let (_, jac) = family.jacobian(&x, p).unwrap();
            assert!(jac
                .column(Unknowns::CONTACT_ANGLE)
                .iter()
                .all(|v| *v == 0.0));
            assert!(jac.column(Unknowns::STRETCH_BOTTOM).amax() > 1.0);
        }
    }
}

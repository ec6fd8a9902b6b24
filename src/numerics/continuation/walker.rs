//! The walker: the state one branch is walked with (its problem, settings, metric, work,
//! predictor and chord Jacobian), and the corrector that solves each point.
//!
//! The corrector solves the bordered system [F(x, p); ⟨t, z − z_pred⟩_θ] = 0 with the
//! argmin-based Newton of [`crate::numerics::newton`], as a chord iteration on the
//! Jacobian of an earlier point that is refreshed only when the chord stalls or converges
//! slowly. The tangent comes from the same bordered matrix, so a chord point costs one LU
//! factorisation at most.

use super::branch::{BranchPoint, ContinuationWork};
use super::corrector::{secant_update, Chord, Constraint, Corrector, Equations};
use super::predictor::{Metric, Predictor};
use super::settings::ContinuationSettings;
use crate::numerics::error::{Error, Result};
use crate::numerics::linalg::{append, StoredMatrix};
use crate::numerics::newton::{self, NewtonReport, Round, SquareSystem};
use crate::numerics::problem::{ContinuationProblem, Monitor};
use nalgebra::DVector;

/// Where a corrected point's tangent comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Tangents {
    /// The chord Jacobian's null vector, where the corrector was quick (its Jacobian is
    /// refreshed where it was slow).
    Chord,
    /// A fresh Jacobian's, always (while a fold is located: its test function is the
    /// tangent itself).
    Exact,
}

/// The state one branch is walked with.
pub(super) struct Walker<'a> {
    pub(super) problem: &'a dyn ContinuationProblem,
    pub(super) settings: &'a ContinuationSettings,
    pub(super) metric: Metric,
    pub(super) work: ContinuationWork,
    /// The problem's declared monitors, then the state bound's where one is set.
    pub(super) monitors: Vec<Monitor>,
    pub(super) predictor: Predictor,
    pub(super) chord: Chord,
    /// The point a step last failed from at the residual's rounding floor (step control:
    /// a second such failure from it ends the branch).
    pub(super) floor_from: Option<f64>,
}

impl<'a> Walker<'a> {
    pub(super) fn new(
        problem: &'a dyn ContinuationProblem,
        settings: &'a ContinuationSettings,
    ) -> Self {
        Walker {
            problem,
            settings,
            metric: Metric {
                n: problem.dim(),
                theta: settings.theta(),
            },
            work: ContinuationWork::default(),
            monitors: {
                let mut monitors = problem.monitors();
                if settings.state_bound().is_some() {
                    monitors.push(Monitor::new("the state bound").terminal());
                }
                monitors
            },
            predictor: Predictor::new(settings.predictor_nodes()),
            chord: Chord::new(settings.newton().linear_solver()),
            floor_from: None,
        }
    }
}

impl Walker<'_> {
    /// The values of [`Walker::monitors`] at (x, p): the problem's, then the state
    /// bound's, bound − ‖x‖∞.
    pub(super) fn monitor_values(&self, x: &DVector<f64>, p: f64) -> Result<Vec<f64>> {
        let mut values = self.problem.monitor_values(x, p)?;
        let declared = self.monitors.len() - usize::from(self.settings.state_bound().is_some());
        if values.len() != declared {
            return Err(Error::Input(
                "monitor_values gave another number of values than monitors() declares",
            ));
        }
        if let Some(bound) = self.settings.state_bound() {
            values.push(bound - x.amax());
        }
        Ok(values)
    }

    /// The event kind of a sign change of monitor `index`.
    pub(super) fn monitor_event(&self, index: usize) -> super::branch::EventKind {
        match self.settings.state_bound() {
            Some(_) if index + 1 == self.monitors.len() => super::branch::EventKind::StateBound,
            _ => super::branch::EventKind::Monitor(index),
        }
    }

    /// Add a Newton report's work.
    fn count(&mut self, r: &NewtonReport) {
        self.work.newton_iterations += r.iterations;
        self.work.residual_evaluations += r.residual_evaluations;
        self.work.jacobian_evaluations += r.jacobian_evaluations;
    }

    /// A fresh [F_x | F_p] of `equations` at a point, which also becomes the chord
    /// Jacobian.
    pub(super) fn refresh(
        &mut self,
        equations: Equations<'_>,
        x: &DVector<f64>,
        p: f64,
        arc: f64,
    ) -> Result<StoredMatrix> {
        let (_, jac) = equations.jacobian(x, p)?;
        self.work.jacobian_evaluations += 1;
        let jac = self.settings.newton().linear_solver().store(jac);
        self.chord.fresh(&jac, x, p, arc);
        Ok(jac)
    }

    /// The unit tangent at a point with Jacobian `jac`: the null vector of [F_x | F_p],
    /// oriented along `previous`. The bordered matrix is the corrector's when the Jacobian
    /// did not change, so its factorisation is reused.
    pub(super) fn tangent(
        &self,
        jac: &StoredMatrix,
        previous: &DVector<f64>,
    ) -> Option<DVector<f64>> {
        let n = self.problem.dim();
        let m = jac.bordered(&self.metric.weighted(previous));
        let mut rhs = DVector::zeros(n + 1);
        rhs[n] = 1.0;
        self.metric.normalize(self.chord.lu.solve(&m, &rhs)?)
    }

    /// The problem's exact [F_x | F_p] at (x, p) ([`ContinuationProblem::exact_jacobian`]),
    /// stored for the linear solver (and, unlike [`Walker::refresh`]'s, not made the chord
    /// Jacobian).
    pub(super) fn exact_jacobian(&mut self, x: &DVector<f64>, p: f64) -> Result<StoredMatrix> {
        let (f, jac) = self.problem.exact_jacobian(x, p)?;
        super::corrector::checked_shape(x.len(), &f, Some(&jac))?;
        self.work.jacobian_evaluations += 1;
        Ok(self.settings.newton().linear_solver().store(jac))
    }

    /// The tangent at a branch point from a fresh Jacobian, oriented along `direction`.
    pub(super) fn exact_tangent(
        &mut self,
        point: &BranchPoint,
        direction: &DVector<f64>,
    ) -> Result<DVector<f64>> {
        let jac = self.exact_jacobian(&point.x, point.p)?;
        self.tangent(&jac, direction)
            .ok_or(Error::Singular("tangent system"))
    }

    /// Solve F = 0 with `constraint` from `start` in frozen-discretisation rounds (see
    /// [`newton::solve_in_rounds`]); in each round by chord iterations with the cached
    /// Jacobian, then with one refreshed at (`x`, `p`) (at arclength `arc`), then by full
    /// Newton. Returns the report and the number of failed attempts; a solve that does
    /// not converge is [`Error::NotConverged`], with the residual floor where it
    /// stagnated at one.
    pub(super) fn chord_solve(
        &mut self,
        (x, p, arc): (&DVector<f64>, f64, f64),
        start: &DVector<f64>,
        constraint: Constraint<'_>,
    ) -> Result<(NewtonReport, u64)> {
        let n = self.problem.dim();
        let tol = self.settings.newton().tol();
        // On a frozen discretisation Newton goes to tol/2, leaving room for the thawed
        // judgement; without one the judgement is the solve itself.
        let inner = |frozen: bool| {
            let newton = *self.settings.newton();
            if frozen {
                newton.judged_afterwards(0.5 * tol)
            } else {
                newton
            }
        };
        let problem = self.problem;
        let mut failures = 0;
        let report = newton::solve_in_rounds(
            start.clone(),
            tol,
            |z| {
                let (at_x, at_p) = constraint.point(z, n);
                let frozen = problem.freezable().and_then(|d| d.freeze(&at_x, at_p));
                if let Some(own) = frozen.as_deref().and_then(|f| f.residual_at_freeze()) {
                    // Frozen at z, the problem has its own residual there: where it meets
                    // the frozen solve's own target, tol/2, z is converged without a step.
                    let r = constraint.residual(own, z).amax();
                    if r <= 0.5 * tol {
                        return Ok(Round {
                            report: NewtonReport::converged_at_start(z.clone(), r),
                            frozen: true,
                        });
                    }
                }
                let on = match frozen.as_deref() {
                    Some(f) => Equations::Frozen(f),
                    None => Equations::Problem(problem),
                };
                let mut tried: Option<NewtonReport> = None;
                let mut chord: Option<StoredMatrix> = None;
                for attempt in 0..3 {
                    let jac = match attempt {
                        0 => match self.chord.jacobian.clone() {
                            Some(j) => Some(j),
                            None => continue,
                        },
                        // The Jacobian fresh at (x, p): the last anchor's where it was
                        // taken there and the chord that failed was not it (an
                        // extrapolation or a Broyden update of it).
                        1 => match self.chord.anchors.last() {
                            Some(a)
                                if a.at == append(x, p) && chord.as_ref() != Some(&a.jacobian) =>
                            {
                                Some(a.jacobian.clone())
                            }
                            _ => Some(self.refresh(on, x, p, arc)?),
                        },
                        _ => None,
                    };
                    chord.clone_from(&jac);
                    let system = Corrector::new(on, n, constraint, jac.as_ref());
                    let settings = inner(frozen.is_some());
                    let mut r = newton::solve_with(&system, z.clone(), &settings, &self.chord.lu);
                    if let Some(t) = &tried {
                        r.add_work(t);
                    }
                    let converged = r.converged;
                    if let (true, Some(square)) = (converged, r.jacobian.take()) {
                        self.chord.adopt(square, constraint, n);
                    }
                    tried = Some(r);
                    if converged {
                        break;
                    }
                    failures += 1;
                }
                Ok(Round {
                    report: tried.expect("the full Newton attempt always runs"),
                    frozen: frozen.is_some(),
                })
            },
            |z| {
                Ok(
                    Corrector::new(Equations::Problem(problem), n, constraint, None)
                        .residual(z)?
                        .amax(),
                )
            },
        );
        self.count(&report);
        self.work.factorisations = self.chord.lu.factorisations();
        if report.converged {
            Ok((report, failures))
        } else {
            Err(Error::NotConverged {
                solve: "corrector",
                residual_floor: report.stagnated.then_some(report.residual_inf),
                reason: report.stop_reason,
            })
        }
    }

    /// The branch point at arclength `s` from `from` along its direction, from `guess`
    /// (moved onto the constraint's hyperplane) where one is given, or the predictor's.
    pub(super) fn correct(
        &mut self,
        from: &BranchPoint,
        s: f64,
        guess: Option<DVector<f64>>,
        tangents: Tangents,
    ) -> Result<BranchPoint> {
        let z0 = append(&from.x, from.p);
        let anchor = &z0 + &from.tangent * s;
        let row = self.metric.weighted(&from.tangent);
        if let Some(j) = self.chord.expected(self.predictor.arc + s) {
            self.chord.jacobian = Some(j);
        }
        let start = self.predictor.start(&self.metric, from, s, &anchor, guess);
        self.correct_on(from, s, (&row, &anchor), start, tangents)
    }

    /// The branch point on the hyperplane rowᵀ(z − anchor) = 0, which meets the branch
    /// near arclength `s` from `from`, by the chord corrector from `start`; its tangent
    /// is oriented along `from`'s.
    pub(super) fn correct_on(
        &mut self,
        from: &BranchPoint,
        s: f64,
        (row, anchor): (&DVector<f64>, &DVector<f64>),
        start: DVector<f64>,
        tangents: Tangents,
    ) -> Result<BranchPoint> {
        let n = self.problem.dim();
        let z0 = append(&from.x, from.p);
        let constraint = Constraint::Arclength { row, anchor };
        let arc = self.predictor.arc;
        let (report, failures) = self.chord_solve((&from.x, from.p, arc), &start, constraint)?;
        let z = report.x;
        let x: DVector<f64> = z.rows(0, n).into();
        let p = z[n];
        // A stalled chord means the step outran the Jacobian: count it as hard work.
        let iterations = report.iterations + 3 * failures;
        // A slow corrector means the chord Jacobian is stale: refresh it here, where it
        // also gives the exact tangent.
        let quick = iterations <= self.settings.target_iterations();
        let jac = match self.chord.jacobian.take() {
            Some(j) if quick && tangents == Tangents::Chord => {
                let j = if self.settings.newton().broyden() {
                    secant_update(j, &(&z - &z0))
                } else {
                    j
                };
                self.chord.jacobian = Some(j.clone());
                j
            }
            _ => self.refresh(Equations::Problem(self.problem), &x, p, arc + s)?,
        };
        let tangent = self
            .tangent(&jac, &from.tangent)
            .ok_or(Error::Singular("tangent system"))?;
        Ok(BranchPoint {
            x,
            p,
            tangent,
            iterations,
            jacobian: None,
        })
    }
}

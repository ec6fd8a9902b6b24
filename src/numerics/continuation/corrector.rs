//! The corrector: Newton on the bordered system [F(x, p); constraint] = 0, as a chord
//! iteration on an earlier point's Jacobian (extrapolated from the last two fresh ones,
//! Broyden-updated where asked), refreshed only when the chord stalls or is slow.

use super::branch::BranchPoint;
use super::walk::Walker;
use crate::numerics::linalg::{append, bordered};
use crate::numerics::newton::{self, NewtonSettings, Round, SquareSystem};
use crate::numerics::problem::ContinuationProblem;
use nalgebra::{DMatrix, DVector};

/// What a corrector solves for besides F = 0.
#[derive(Clone, Copy)]
pub(super) enum Constraint<'a> {
    /// The pseudo-arclength condition ⟨t, z − anchor⟩_θ = rowᵀ(z − anchor) = 0 in
    /// z = (x, p), with `row` the θ-weighted tangent.
    Arclength {
        row: &'a DVector<f64>,
        anchor: &'a DVector<f64>,
    },
    /// A fixed parameter: F(·, p) = 0 in x alone (landing on a value).
    Parameter(f64),
}

/// The corrector's square system on a problem (frozen or not). With a `chord` Jacobian it
/// is a chord iteration: a cached [F_x | F_p], bordered, instead of differentiating at
/// every iterate.
pub(super) struct Corrector<'a> {
    pub(super) problem: &'a dyn ContinuationProblem,
    pub(super) constraint: Constraint<'a>,
    pub(super) chord: Option<DMatrix<f64>>,
}

impl<'a> Corrector<'a> {
    fn new(
        problem: &'a dyn ContinuationProblem,
        constraint: Constraint<'a>,
        jacobian: Option<DMatrix<f64>>,
    ) -> Self {
        let chord = jacobian.map(|j| constraint.square(j, problem.dim()));
        Corrector {
            problem,
            constraint,
            chord,
        }
    }
}

impl Constraint<'_> {
    /// [F_x | F_p] made square: bordered by tᵀ, or F_x alone.
    fn square(&self, j: DMatrix<f64>, n: usize) -> DMatrix<f64> {
        match self {
            Constraint::Arclength { row, .. } => bordered(j, row),
            Constraint::Parameter(_) => j.columns(0, n).into(),
        }
    }
}

impl SquareSystem for Corrector<'_> {
    fn residual(&self, z: &DVector<f64>) -> Result<DVector<f64>, String> {
        let n = self.problem.dim();
        match self.constraint {
            Constraint::Arclength { row, anchor } => {
                let f = self.problem.residual(&z.rows(0, n).into(), z[n])?;
                Ok(append(&f, row.dot(&(z - anchor))))
            }
            Constraint::Parameter(p) => self.problem.residual(z, p),
        }
    }
    fn jacobian(&self, z: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>), String> {
        let n = self.problem.dim();
        match self.constraint {
            Constraint::Arclength { row, anchor } => {
                let (f, j) = self.problem.jacobian(&z.rows(0, n).into(), z[n])?;
                Ok((append(&f, row.dot(&(z - anchor))), bordered(j, row)))
            }
            Constraint::Parameter(p) => {
                let (f, j) = self.problem.jacobian(z, p)?;
                Ok((f, self.constraint.square(j, n)))
            }
        }
    }
    fn frozen_jacobian(&self) -> Option<&DMatrix<f64>> {
        self.chord.as_ref()
    }
}

/// A freshly computed Jacobian: the arclength and the point (x, p) it was taken at.
pub(super) struct Anchor {
    pub(super) arc: f64,
    pub(super) at: DVector<f64>,
    pub(super) jacobian: DMatrix<f64>,
}

impl Walker<'_> {
    pub(super) fn count(&mut self, r: &newton::NewtonReport) {
        self.work.newton_iterations += r.iterations;
        self.work.residual_evaluations += r.residual_evaluations;
        self.work.jacobian_evaluations += r.jacobian_evaluations;
    }

    /// A fresh [F_x | F_p] of `problem` at a point, which also becomes the cached chord
    /// Jacobian.
    pub(super) fn refresh(
        &mut self,
        problem: &dyn ContinuationProblem,
        x: &DVector<f64>,
        p: f64,
        arc: f64,
    ) -> Result<DMatrix<f64>, String> {
        let (_, jac) = problem.jacobian(x, p)?;
        self.work.jacobian_evaluations += 1;
        self.jacobian = Some(jac.clone());
        if self.anchors.len() == 2 {
            self.anchors.remove(0);
        }
        self.anchors.retain(|a| a.arc != arc);
        self.anchors.push(Anchor {
            arc,
            at: append(x, p),
            jacobian: jac.clone(),
        });
        Ok(jac)
    }

    /// The chord Jacobian expected at arclength `arc`: the linear extrapolation of the
    /// last two fresh Jacobians (the last one alone while there is one).
    pub(super) fn expected_jacobian(&self, arc: f64) -> Option<DMatrix<f64>> {
        match self.anchors.as_slice() {
            [] => None,
            [a] => Some(a.jacobian.clone()),
            [.., a, b] => {
                let (sa, ja, sb, jb) = (&a.arc, &a.jacobian, &b.arc, &b.jacobian);
                let w = (arc - sa) / (sb - sa);
                Some(ja + (jb - ja) * w)
            }
        }
    }

    /// Take a corrector's Broyden-updated square matrix back as the chord Jacobian.
    pub(super) fn adopt(&mut self, square: DMatrix<f64>, constraint: Constraint<'_>) {
        let n = self.problem.dim();
        match constraint {
            Constraint::Arclength { .. } => self.jacobian = Some(square.rows(0, n).into()),
            Constraint::Parameter(_) => {
                if let Some(j) = &mut self.jacobian {
                    j.columns_mut(0, n).copy_from(&square);
                }
            }
        }
    }

    /// The unit tangent at a point with Jacobian `jac`: the null vector of [F_x | F_p],
    /// oriented along `previous`. The bordered matrix is the corrector's when the Jacobian
    /// did not change, so its factorisation is reused.
    pub(super) fn tangent(
        &self,
        jac: &DMatrix<f64>,
        previous: &DVector<f64>,
    ) -> Option<DVector<f64>> {
        let n = self.problem.dim();
        let m = bordered(jac.clone(), &self.metric.weighted(previous));
        let mut rhs = DVector::zeros(n + 1);
        rhs[n] = 1.0;
        self.metric.normalize(self.lu.solve(&m, &rhs)?)
    }

    /// Solve F = 0 with `constraint` from `start` in frozen-discretisation rounds (see
    /// [`newton::solve_in_rounds`]); in each round by chord iterations with the cached
    /// Jacobian, then with one refreshed at (`x`, `p`) (at arclength `arc`), then by full
    /// Newton.
    /// Returns the report and the number of failed attempts.
    pub(super) fn chord_solve(
        &mut self,
        (x, p, arc): (&DVector<f64>, f64, f64),
        start: &DVector<f64>,
        constraint: Constraint<'_>,
    ) -> Result<(newton::NewtonReport, u64), String> {
        let n = self.problem.dim();
        let tol = self.settings.newton().tol;
        // On a frozen discretisation Newton goes to tol/2, leaving room for the thawed
        // judgement; without one the judgement is the solve itself.
        let inner = |frozen: bool| NewtonSettings {
            tol: if frozen { 0.5 * tol } else { tol },
            judged: frozen,
            ..*self.settings.newton()
        };
        let problem = self.problem;
        let mut failures = 0;
        let report = newton::solve_in_rounds(
            start.clone(),
            tol,
            |z| {
                // The system's unknowns are (x, p), or x alone at a fixed parameter.
                let at_p = match constraint {
                    Constraint::Parameter(p) => p,
                    Constraint::Arclength { .. } => z[n],
                };
                let frozen = problem.freeze(&z.rows(0, n).into(), at_p);
                if let Some(at_z) = frozen.as_deref().filter(|f| f.residual_known_at_freeze()) {
                    // Frozen at z, the problem has its own residual there: where it meets
                    // the frozen solve's own target, tol/2, z is converged without a step.
                    let own = Corrector::new(at_z, constraint, None).residual(z);
                    if let Some(r) = own.ok().map(|r| r.amax()).filter(|r| *r <= 0.5 * tol) {
                        return Ok(Round {
                            report: newton::NewtonReport::converged_at_start(z.clone(), r),
                            frozen: true,
                        });
                    }
                }
                let on: &dyn ContinuationProblem = frozen.as_deref().unwrap_or(problem);
                let mut tried: Option<newton::NewtonReport> = None;
                let mut chord: Option<DMatrix<f64>> = None;
                for attempt in 0..3 {
                    let jac = match attempt {
                        0 => match self.jacobian.clone() {
                            Some(j) => Some(j),
                            None => continue,
                        },
                        // The Jacobian fresh at (x, p): the last anchor's where it was
                        // taken there and the chord that failed was not it (an
                        // extrapolation or a Broyden update of it).
                        1 => match self.anchors.last() {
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
                    let system = Corrector::new(on, constraint, jac);
                    let settings = inner(frozen.is_some());
                    let mut r = newton::solve_with(&system, z.clone(), &settings, &self.lu);
                    if let Some(t) = &tried {
                        r.iterations += t.iterations;
                        r.residual_evaluations += t.residual_evaluations;
                        r.jacobian_evaluations += t.jacobian_evaluations;
                    }
                    let converged = r.converged;
                    if let (true, Some(square)) = (converged, r.jacobian.take()) {
                        self.adopt(square, constraint);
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
                Ok(Corrector::new(problem, constraint, None)
                    .residual(z)?
                    .amax())
            },
        );
        self.count(&report);
        self.work.factorisations = self.lu.factorisations();
        if report.converged {
            Ok((report, failures))
        } else {
            if report.stagnated {
                self.floor = Some(report.residual_inf);
            }
            Err(format!("corrector: {}", report.stop_reason))
        }
    }

    /// The branch point at arclength `s` from `from` along its direction.
    pub(super) fn correct(&mut self, from: &BranchPoint, s: f64) -> Result<BranchPoint, String> {
        self.correct_from(from, s, None)
    }

    /// [`Walker::correct`] from `guess` (moved onto the constraint's hyperplane) where one
    /// is given.
    pub(super) fn correct_from(
        &mut self,
        from: &BranchPoint,
        s: f64,
        guess: Option<DVector<f64>>,
    ) -> Result<BranchPoint, String> {
        let z0 = append(&from.x, from.p);
        let anchor = &z0 + &from.tangent * s;
        let row = self.metric.weighted(&from.tangent);
        if let Some(j) = self.expected_jacobian(self.arc + s) {
            self.jacobian = Some(j);
        }
        // Predict by the cubic through the last four accepted points (or from `guess`),
        // moved onto the constraint's hyperplane (its error is O(s⁴) and, unlike the
        // tangents', free of the chord Jacobian's error); until there are four, along the
        // tangent bent by the curvature of the last step.
        let start = match (
            guess.or_else(|| self.extrapolate(&z0, self.arc + s)),
            &self.bend,
        ) {
            (Some(e), _) => {
                let off = s - self.metric.dot(&(&e - &z0), &from.tangent);
                e + &from.tangent * off
            }
            (None, Some((at, bend))) if *at == z0 => &anchor + bend * (0.5 * s * s),
            _ => anchor.clone(),
        };
        self.correct_on(from, s, (&row, &anchor), start)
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
    ) -> Result<BranchPoint, String> {
        let n = self.problem.dim();
        let z0 = append(&from.x, from.p);
        let constraint = Constraint::Arclength { row, anchor };
        let (report, failures) =
            self.chord_solve((&from.x, from.p, self.arc), &start, constraint)?;
        let z = report.x;
        let x: DVector<f64> = z.rows(0, n).into();
        let p = z[n];
        // A stalled chord means the step outran the Jacobian: count it as hard work.
        let iterations = report.iterations + 3 * failures;
        // A slow corrector means the chord Jacobian is stale: refresh it here, where it
        // also gives the exact tangent.
        let jac = match self.jacobian.take() {
            Some(j) if iterations <= self.settings.target_iterations() && !self.exact_tangents => {
                let j = if self.settings.newton().broyden {
                    secant_update(j, &(&z - &z0))
                } else {
                    j
                };
                self.jacobian = Some(j.clone());
                j
            }
            _ => self.refresh(self.problem, &x, p, self.arc + s)?,
        };
        let tangent = self
            .tangent(&jac, &from.tangent)
            .ok_or("singular tangent system")?;
        Ok(BranchPoint {
            x,
            p,
            tangent,
            iterations,
            jacobian: None,
        })
    }
}

/// The Broyden update of [F_x | F_p] along the step `dz` between two branch points, where
/// F vanishes at both ends: J += (0 − J dz) dzᵀ / dzᵀdz. Corrector steps are orthogonal to
/// the tangent, so without it the Jacobian would never learn the branch's direction, and
/// its null vector, the tangent, would go stale.
pub(super) fn secant_update(mut j: DMatrix<f64>, dz: &DVector<f64>) -> DMatrix<f64> {
    let norm2 = dz.norm_squared();
    if norm2 > 0.0 {
        let update = -(&j * dz) / norm2;
        j += update * dz.transpose();
    }
    j
}

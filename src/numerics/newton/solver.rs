//! [`NewtonLu`], Newton's method as an argmin solver.

use super::*;

/// Newton's method as an argmin solver: LU step, Armijo backtracking on ½‖F‖², and the
/// increment test. Its cost is ‖F‖∞.
#[derive(Debug, Clone)]
pub struct NewtonLu {
    /// Armijo constant of the sufficient-decrease test.
    pub(super) armijo: f64,
    /// Smallest damping factor tried.
    pub(super) min_damping: f64,
    /// Relative increment below which the iteration has converged (0: off).
    pub(super) step_tol: f64,
    /// The line search found no decrease at increments of rounding size, after the
    /// residual had already fallen far below its starting value.
    pub(super) stagnated: bool,
    /// The line search found no decrease at all: the iteration stops.
    pub(super) stuck: bool,
    /// ‖F‖∞ at the start.
    pub(super) initial: f64,
    /// The increment test was met.
    pub(super) small_increment: bool,
    /// The tolerance the iteration is run to.
    pub(super) tol: f64,
    /// Take the last iterate on the contraction, unevaluated (a solve judged afterwards, `NewtonSettings::judged_afterwards`).
    pub(super) predict: bool,
    /// The predicted iterate, its estimated ‖F‖∞, and the last evaluated iterate.
    pub(super) predicted: Option<Prediction>,
    /// A chord iteration (constant Jacobian): it stops once a step above `tol` contracts
    /// ‖F‖∞ by less than `chord_contraction`, or does not decrease it at all, for its
    /// Jacobian is then stale and a fresh one is cheaper than more chord steps.
    pub(super) chord: bool,
    /// See [`NewtonSettings::chord_contraction`].
    pub(super) chord_contraction: f64,
    /// See [`NewtonSettings::predict_contraction`].
    pub(super) predict_contraction: f64,
    /// The chord converged too slowly.
    pub(super) slow: bool,
}

/// An iterate taken without evaluating its residual: where the observed contraction
/// Θ = ‖F_{k+1}‖/‖F_k‖ of a full step puts the next residual, Θ ‖F_{k+1}‖, below the
/// tolerance with room to spare.
#[derive(Debug, Clone)]
pub(super) struct Prediction {
    pub(super) x: DVector<f64>,
    pub(super) residual_inf: f64,
    pub(super) from: DVector<f64>,
}

impl NewtonLu {
    /// A solver to `tol` with the increment test at `step_tol` (relative to 1 + ‖x‖∞).
    pub fn new(step_tol: f64, tol: f64) -> Self {
        NewtonLu {
            armijo: 1e-4,
            min_damping: 1.0 / 1024.0,
            step_tol,
            stagnated: false,
            stuck: false,
            initial: f64::INFINITY,
            small_increment: false,
            tol,
            predict: false,
            predicted: None,
            chord: false,
            chord_contraction: 0.5,
            predict_contraction: 0.25,
            slow: false,
        }
    }

    /// Also take the last iterate unevaluated once the contraction (at most `limit`)
    /// predicts that it meets the tolerance (see [`NewtonSettings::predict_contraction`]).
    pub fn predicting(mut self, limit: f64) -> Self {
        self.predict = true;
        self.predict_contraction = limit;
        self
    }

    /// A chord iteration: stopped once a step contracts by less than `limit` (see
    /// [`NewtonSettings::chord_contraction`]).
    pub fn as_chord(mut self, limit: f64) -> Self {
        self.chord = true;
        self.chord_contraction = limit;
        self
    }
}

pub(super) type NewtonState = IterState<DVector<f64>, (), DMatrix<f64>, (), DVector<f64>, f64>;

impl<O> Solver<O, NewtonState> for NewtonLu
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>> + NewtonStep,
{
    fn name(&self) -> &str {
        "Newton (LU, Armijo)"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: NewtonState,
    ) -> Result<(NewtonState, Option<KV>), ArgminError> {
        let x = state
            .get_param()
            .ok_or_else(|| ArgminError::msg("Newton: no initial point"))?
            .clone();
        let r = problem.apply(&x)?;
        let cost = r.amax();
        self.initial = cost;
        Ok((state.residuals(r).cost(cost), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        mut state: NewtonState,
    ) -> Result<(NewtonState, Option<KV>), ArgminError> {
        let x = state
            .take_param()
            .ok_or_else(|| ArgminError::msg("Newton: no point"))?;
        let r = match state.get_residuals() {
            Some(r) => r.clone(),
            None => problem.apply(&x)?,
        };
        let step = problem.problem("Newton step", |p| p.newton_step(&x, &r))?;
        let scale = 1.0 + x.amax();
        if step.amax() <= self.step_tol * scale {
            // The increment test is on the step itself, before any decrease is asked
            // for: at a residual's rounding floor no step decreases it, yet the point is
            // determined to the step's size.
            let trial = &x + &step;
            self.small_increment = true;
            let rt = problem.apply(&trial)?;
            let (x, r) = if rt.amax() <= r.amax() {
                (trial, rt)
            } else {
                (x, r)
            };
            let cost = r.amax();
            return Ok((state.param(x).residuals(r).cost(cost), None));
        }
        let f0 = r.norm_squared();
        let mut damping = 1.0;
        loop {
            let trial = &x + &step * damping;
            let rt = problem.apply(&trial)?;
            if rt.norm_squared() <= (1.0 - 2.0 * self.armijo * damping) * f0 {
                let cost = rt.amax();
                let contraction = cost / r.amax();
                if self.chord && cost > self.tol && contraction > self.chord_contraction {
                    self.slow = true;
                }
                if self.predict
                    && damping == 1.0
                    && cost > self.tol
                    && contraction <= self.predict_contraction
                    && contraction * cost <= self.tol
                {
                    let next = problem.problem("Newton step", |p| p.newton_step(&trial, &rt))?;
                    self.predicted = Some(Prediction {
                        x: &trial + next,
                        residual_inf: contraction * cost,
                        from: trial.clone(),
                    });
                }
                return Ok((state.param(trial).residuals(rt).cost(cost), None));
            }
            if self.chord {
                // A chord step that does not decrease the residual is stale, not short:
                // backtracking along it would only spend evaluations.
                self.slow = true;
                return Ok((state.param(x).residuals(r), None));
            }
            damping *= 0.5;
            if damping < self.min_damping {
                // No decrease along the Newton direction. A rounding floor if the step is
                // of rounding size and Newton had already brought the residual far down;
                // otherwise a poor direction (a stale chord, a singular Jacobian).
                self.stuck = true;
                self.stagnated =
                    step.amax() <= 1e-8 * (1.0 + x.amax()) && r.amax() <= 1e-4 * self.initial;
                return Ok((state.param(x).residuals(r), None));
            }
        }
    }

    fn terminate(&mut self, _state: &NewtonState) -> TerminationStatus {
        if self.slow {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                "the chord Jacobian is stale: the residual contracts slowly".into(),
            ));
        }
        if self.predicted.is_some() {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                "the contraction predicts the last iterate below the tolerance".into(),
            ));
        }
        if self.small_increment {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                "the Newton increment fell below step_tol".into(),
            ));
        }
        if self.stuck {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                "no decrease of the residual along the Newton direction".into(),
            ));
        }
        TerminationStatus::NotTerminated
    }
}

//! Newton settings, checked when built.

use super::*;

/// Settings of a Newton solve, checked when built: every value of this type is usable
/// (the fields are private; [`NewtonSettings::builder`] checks them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    pub(super) tol: f64,
    pub(super) step_tol: f64,
    pub(super) max_iters: u64,
    pub(super) max_trust_iters: u64,
    pub(super) broyden: bool,
    pub(super) linear_solver: LinearSolver,
    pub(super) chord_contraction: f64,
    pub(super) predict_contraction: f64,
    /// The result is judged by an evaluation of its own afterwards (a frozen round's
    /// thawed residual): once the observed contraction predicts that the next iterate
    /// meets `tol` with room to spare, it is taken without evaluating the residual there.
    pub(super) judged_afterwards: bool,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tol: 1e-10,
            step_tol: 1e-12,
            max_iters: 25,
            max_trust_iters: 60,
            broyden: false,
            linear_solver: LinearSolver::Dense,
            chord_contraction: 0.5,
            predict_contraction: 0.25,
            judged_afterwards: false,
        }
    }
}

impl NewtonSettings {
    /// A builder starting from the defaults.
    pub fn builder() -> NewtonBuilder {
        NewtonBuilder(NewtonSettings::default())
    }
    /// A builder starting from these settings.
    pub fn to_builder(&self) -> NewtonBuilder {
        NewtonBuilder(*self)
    }
    /// Converged when ‖F‖∞ ≤ tol.
    pub fn tol(&self) -> f64 {
        self.tol
    }
    /// A Newton step ‖Δx‖∞ ≤ step_tol (1 + ‖x‖∞) ends the iteration: the unknowns are
    /// then determined to that size. The point is accepted only where ‖F‖∞ meets `tol`.
    /// 0 switches it off.
    pub fn step_tol(&self) -> f64 {
        self.step_tol
    }
    /// Iteration limit of each Newton phase.
    pub fn max_iters(&self) -> u64 {
        self.max_iters
    }
    /// Iteration limit of the trust-region fallback (0: none).
    pub fn max_trust_iters(&self) -> u64 {
        self.max_trust_iters
    }
    /// Whether a chord Jacobian is kept current by Broyden updates (secant corrections
    /// from the residuals the iteration evaluates anyway).
    pub fn broyden(&self) -> bool {
        self.broyden
    }
    /// The defaults of a continuation's corrector: at most 10 iterations and no trust
    /// region (a step that does not converge quickly is better shortened).
    pub fn corrector() -> Self {
        NewtonSettings {
            max_iters: 10,
            max_trust_iters: 0,
            ..NewtonSettings::default()
        }
    }
    /// How the Newton systems (and a continuation's bordered systems) are factorised.
    pub fn linear_solver(&self) -> LinearSolver {
        self.linear_solver
    }
    /// The largest contraction Θ = ‖F_{k+1}‖∞/‖F_k‖∞ a chord step above `tol` may have
    /// and go on: a slower chord's Jacobian is stale, and a fresh one is cheaper than
    /// more chord steps.
    pub fn chord_contraction(&self) -> f64 {
        self.chord_contraction
    }
    /// In a solve judged afterwards (a frozen round's), the largest contraction at which
    /// the next iterate is taken unevaluated where Θ‖F‖∞ meets `tol`.
    pub fn predict_contraction(&self) -> f64 {
        self.predict_contraction
    }
    /// These settings at tolerance `tol` (unchecked: for values derived from checked ones).
    pub(crate) fn with_tol(mut self, tol: f64) -> Self {
        self.tol = tol;
        self
    }
    /// These settings with Broyden updates of a chord Jacobian on or off.
    pub(crate) fn with_broyden(mut self, broyden: bool) -> Self {
        self.broyden = broyden;
        self
    }
    /// These settings without the trust-region fallback.
    pub(crate) fn without_trust_region(mut self) -> Self {
        self.max_trust_iters = 0;
        self
    }
    /// These settings to `tol` for a solve whose result is judged by an evaluation of
    /// its own afterwards (a frozen round's thawed residual): once the observed
    /// contraction predicts that the next iterate meets `tol` with room to spare, it is
    /// taken without evaluating the residual there.
    pub(crate) fn judged_afterwards(mut self, tol: f64) -> Self {
        self.tol = tol;
        self.judged_afterwards = true;
        self
    }
}

/// Builds [`NewtonSettings`]; [`NewtonBuilder::build`] checks every value.
#[derive(Debug, Clone)]
pub struct NewtonBuilder(NewtonSettings);

impl NewtonBuilder {
    /// Converged when ‖F‖∞ ≤ tol (finite, > 0).
    pub fn tol(mut self, v: f64) -> Self {
        self.0.tol = v;
        self
    }
    /// Increment test (finite, ≥ 0; 0 switches it off).
    pub fn step_tol(mut self, v: f64) -> Self {
        self.0.step_tol = v;
        self
    }
    /// Iteration limit of each Newton phase (≥ 1).
    pub fn max_iters(mut self, v: u64) -> Self {
        self.0.max_iters = v;
        self
    }
    /// Iteration limit of the trust-region fallback (0: none).
    pub fn max_trust_iters(mut self, v: u64) -> Self {
        self.0.max_trust_iters = v;
        self
    }
    /// Keep a chord Jacobian current by Broyden updates.
    pub fn broyden(mut self, v: bool) -> Self {
        self.0.broyden = v;
        self
    }
    /// Factorise with `v` (dense LU by default; [`LinearSolver::Sparse`] for sparse
    /// Jacobians).
    pub fn linear_solver(mut self, v: LinearSolver) -> Self {
        self.0.linear_solver = v;
        self
    }
    /// Chord contraction limit (0.5 by default), in (0, 1).
    pub fn chord_contraction(mut self, v: f64) -> Self {
        self.0.chord_contraction = v;
        self
    }
    /// Contraction limit of a predicted last iterate (0.25 by default), in [0, 1): 0
    /// evaluates every iterate.
    pub fn predict_contraction(mut self, v: f64) -> Self {
        self.0.predict_contraction = v;
        self
    }
    /// The settings unchecked (for a caller that checks them itself, as the continuation
    /// settings' builder does).
    pub(crate) fn build_unchecked(self) -> NewtonSettings {
        self.0
    }
    /// The settings, or the first value outside its range.
    pub fn build(self) -> Result<NewtonSettings, SettingsError> {
        let s = self.0;
        let out = |name, value: f64, allowed: &str| SettingsError {
            name,
            value,
            allowed: allowed.to_string(),
        };
        if !(s.tol.is_finite() && s.tol > 0.0) {
            return Err(out("newton.tol", s.tol, "finite, > 0"));
        }
        if !(s.step_tol >= 0.0 && s.step_tol.is_finite()) {
            return Err(out("newton.step_tol", s.step_tol, "finite, >= 0"));
        }
        if s.max_iters == 0 {
            return Err(out("newton.max_iters", 0.0, ">= 1"));
        }
        if !(s.chord_contraction > 0.0 && s.chord_contraction < 1.0) {
            return Err(out(
                "newton.chord_contraction",
                s.chord_contraction,
                "(0, 1)",
            ));
        }
        if !(s.predict_contraction >= 0.0 && s.predict_contraction < 1.0) {
            return Err(out(
                "newton.predict_contraction",
                s.predict_contraction,
                "[0, 1)",
            ));
        }
        Ok(s)
    }
}

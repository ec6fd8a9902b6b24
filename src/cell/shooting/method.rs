//! The integration method of a shot: RK4 on a fixed grid or adaptive Dormand–Prince.

use crate::format::Exact;

/// Integration method of the shooting map.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", tag = "method", deny_unknown_fields)]
pub enum Method {
    /// Classical RK4 with `steps` equal steps in ln ψ on the bottom segment (the top is
    /// the exact cap).
    Rk4 {
        /// Steps per segment.
        steps: usize,
    },
    /// Dormand–Prince 5(4) with relative and absolute tolerance `tol`.
    Adaptive {
        /// rtol = atol.
        tol: f64,
    },
}

impl Default for Method {
    fn default() -> Self {
        Method::Adaptive {
            tol: Method::DEFAULT_TOL,
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Method::Rk4 { steps } => write!(f, "rk4 with {steps} steps"),
            Method::Adaptive { tol } => write!(f, "adaptive with tol {tol:e}"),
        }
    }
}

/// A method setting outside its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MethodError {
    /// Not a method name.
    #[error("method = {0:?}: allowed are \"adaptive\", \"rk4\"")]
    Unknown(String),
    /// Adaptive tolerance out of range.
    #[error(
        "tol = {}: allowed range is [{}, {}] (coarser, a branch cannot leave the free sphere: \
         the ligand sweep stops after a few points at 5e-5)",
        Exact(*.0),
        Exact(Method::MIN_TOL),
        Exact(Method::MAX_TOL)
    )]
    Tol(f64),
    /// RK4 steps out of range.
    #[error(
        "steps = {0}: allowed range is [{min}, {max}] (fewer miss RK4's accuracy on the \
         ligand sweep; more only add rounding and time)",
        min = Method::MIN_RK4_STEPS,
        max = Method::MAX_RK4_STEPS
    )]
    Steps(usize),
}

impl Method {
    /// Whether the method adapts its step grid, which a frozen discretisation then
    /// replays (the adaptive one; RK4's grid is fixed).
    pub fn replays(&self) -> bool {
        matches!(self, Method::Adaptive { .. })
    }

    /// Default adaptive tolerance (rtol = atol), chosen from the `accuracy` report.
    pub const DEFAULT_TOL: f64 = 1e-11;
    /// A valid solution's estimated error ([`crate::cell::Observables::estimated_error`])
    /// is at most this multiple of the accuracy its method delivers
    /// ([`Method::accuracy`]). Measured (original state, h̄₀ = 0.05 with γ̄ = 6e-3,
    /// γ̄ = 1e-2, ρ̄_l = 1e-3 and 0.5; tol 1e-3 … 1e-12, RK4 10 … 2000 steps; from the
    /// free sphere and from guesses 1 % and 10 % off): at most 2.5.
    pub const IDENTITY_FACTOR: f64 = 5.0;
    /// The accuracy an RK4 solution is held to (RK4 has no tolerance of its own): that of
    /// the adaptive method at tol 1e-7.
    pub const RK4_ACCURACY: f64 = 1e-7;
    /// Below this tolerance the Newton tolerance every solve and corrector converges to
    /// (1e-10, twice this), not the integration, sets the residual.
    pub const ACCURACY_FLOOR: f64 = 5e-11;

    /// The accuracy the method delivers: its tolerance (no finer than
    /// [`Method::ACCURACY_FLOOR`]) for the adaptive method, [`Method::RK4_ACCURACY`] for
    /// RK4.
    pub fn accuracy(&self) -> f64 {
        match self {
            Method::Adaptive { tol } => tol.max(Method::ACCURACY_FLOOR),
            Method::Rk4 { .. } => Method::RK4_ACCURACY,
        }
    }

    /// The bound a valid solution's estimated error meets:
    /// [`Method::IDENTITY_FACTOR`] × [`Method::accuracy`].
    pub fn identity_bound(&self) -> f64 {
        Method::IDENTITY_FACTOR * self.accuracy()
    }
    /// Default RK4 steps on the bottom segment.
    pub const DEFAULT_RK4_STEPS: usize = 400;
    /// The finest adaptive tolerance accepted.
    pub const MIN_TOL: f64 = 1e-15;
    /// The coarsest adaptive tolerance accepted: the ligand sweep (sweeps/ligand.json)
    /// reaches its end, every point valid, at 1e-5 and 2e-5, and cannot leave the free
    /// sphere at 5e-5 and 1e-4.
    pub const MAX_TOL: f64 = 1e-5;
    /// The fewest RK4 steps accepted: the ligand sweep has invalid points (estimated
    /// error above 5e-7) at 10, 20, 40 and 60 steps, none at 80, 100 and 200.
    pub const MIN_RK4_STEPS: usize = 100;
    /// The most RK4 steps accepted: RK4's errors reach rounding (1e-13) by 2000 steps;
    /// more add only time, and from 10000 a solve from the free-sphere guess spends the
    /// work budget of one Newton solve (`run::reach::SOLVE_BUDGET`) before it converges.
    pub const MAX_RK4_STEPS: usize = 5_000;

    /// The method called `name` ("adaptive" or "rk4") with its setting (`tol` for the
    /// adaptive method, `steps` for RK4; the other one is not used), defaults filled in and
    /// ranges checked. The one parser of methods, for the CLI and scene files alike.
    pub fn parse(name: &str, steps: Option<usize>, tol: Option<f64>) -> Result<Self, MethodError> {
        match name {
            "adaptive" => {
                let tol = tol.unwrap_or(Method::DEFAULT_TOL);
                if !(tol.is_finite() && (Method::MIN_TOL..=Method::MAX_TOL).contains(&tol)) {
                    return Err(MethodError::Tol(tol));
                }
                Ok(Method::Adaptive { tol })
            }
            "rk4" => {
                let steps = steps.unwrap_or(Method::DEFAULT_RK4_STEPS);
                if !(Method::MIN_RK4_STEPS..=Method::MAX_RK4_STEPS).contains(&steps) {
                    return Err(MethodError::Steps(steps));
                }
                Ok(Method::Rk4 { steps })
            }
            other => Err(MethodError::Unknown(other.to_string())),
        }
    }
}

//! Continuation settings, checked when built.

use crate::format::Exact;
use crate::numerics::error::SettingsError;
use crate::numerics::linalg::LinearSolver;
use crate::numerics::newton::NewtonSettings;

/// Continuation settings, checked when built: every value of this type is usable (the
/// fields are private; [`ContinuationSettings::builder`] checks them).
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuationSettings {
    ds: f64,
    ds_min: f64,
    ds_max: f64,
    max_points: usize,
    newton: NewtonSettings,
    marks: Vec<f64>,
    p_min: f64,
    p_max: f64,
    state_bound: Option<f64>,
    keep_jacobians: bool,
    detect_folds: bool,
    event_tol: f64,
    theta: f64,
    target_iterations: u64,
    growth: f64,
    shrink: f64,
    predictor_nodes: usize,
    near_fold: f64,
    stall_window: usize,
}

impl Default for ContinuationSettings {
    fn default() -> Self {
        ContinuationSettings {
            ds: 0.02,
            ds_min: 1e-7,
            ds_max: 0.1,
            max_points: 2000,
            newton: NewtonSettings::corrector(),
            marks: Vec::new(),
            p_min: f64::NEG_INFINITY,
            p_max: f64::INFINITY,
            state_bound: None,
            keep_jacobians: false,
            detect_folds: true,
            event_tol: 1e-10,
            theta: 0.5,
            target_iterations: 4,
            growth: 1.8,
            shrink: 0.5,
            // A cubic: its error is O(s⁴), and on the cell's shipped scenes it takes 5 %
            // fewer integrations than the quadratic through three.
            predictor_nodes: 4,
            near_fold: 0.1,
            stall_window: 50,
        }
    }
}

impl ContinuationSettings {
    /// A builder starting from the defaults.
    pub fn builder() -> SettingsBuilder {
        SettingsBuilder(ContinuationSettings::default())
    }
    /// A builder starting from these settings.
    pub fn to_builder(&self) -> SettingsBuilder {
        SettingsBuilder(self.clone())
    }
    /// First arclength step.
    pub fn ds(&self) -> f64 {
        self.ds
    }
    /// Smallest step before giving up.
    pub fn ds_min(&self) -> f64 {
        self.ds_min
    }
    /// Largest step.
    pub fn ds_max(&self) -> f64 {
        self.ds_max
    }
    /// Upper bound on branch points (a hang guard).
    pub fn max_points(&self) -> usize {
        self.max_points
    }
    /// Corrector settings.
    pub fn newton(&self) -> &NewtonSettings {
        &self.newton
    }
    /// Parameter values to land on exactly.
    pub fn marks(&self) -> &[f64] {
        &self.marks
    }
    /// The parameter's lower bound: a branch that reaches it ends there, landed exactly.
    pub fn p_min(&self) -> f64 {
        self.p_min
    }
    /// The parameter's upper bound: a branch that reaches it ends there, landed exactly.
    pub fn p_max(&self) -> f64 {
        self.p_max
    }
    /// The bound on the state's size ‖x‖∞, where one is set: a branch ends where it
    /// reaches it (a terminal event, [`super::EventKind::StateBound`]).
    pub fn state_bound(&self) -> Option<f64> {
        self.state_bound
    }
    /// Whether the points that leave the walk (marks, events, the end) keep the engine's
    /// [F_x | F_p] there ([`super::BranchPoint::jacobian`]).
    pub fn keep_jacobians(&self) -> bool {
        self.keep_jacobians
    }
    /// Whether folds are detected.
    pub fn detect_folds(&self) -> bool {
        self.detect_folds
    }
    /// Events are located to |Δp| ≤ this.
    pub fn event_tol(&self) -> f64 {
        self.event_tol
    }
    /// Weight of the state in the arclength norm: ‖(x, p)‖² = θ ‖x‖²/n + (1 − θ) p².
    pub fn theta(&self) -> f64 {
        self.theta
    }
    /// Corrector iterations the step control aims at.
    pub fn target_iterations(&self) -> u64 {
        self.target_iterations
    }
    /// Largest factor by which a step grows after an easy point.
    pub fn growth(&self) -> f64 {
        self.growth
    }
    /// Smallest factor by which a step shrinks after a hard point (failed steps halve).
    pub fn shrink(&self) -> f64 {
        self.shrink
    }
    /// Accepted points the predictor's polynomial passes through (and the nodes of the
    /// interpolations that start landings and event locations).
    pub fn predictor_nodes(&self) -> usize {
        self.predictor_nodes
    }
    /// The weighted parameter part of the unit tangent, |dp/ds| √(1 − θ), below which a
    /// branch is near a fold and its tangents come from fresh Jacobians.
    pub fn near_fold(&self) -> f64 {
        self.near_fold
    }
    /// Points over which a branch's progress is judged for runaways and stalls.
    pub fn stall_window(&self) -> usize {
        self.stall_window
    }
}

/// Builds [`ContinuationSettings`]; [`SettingsBuilder::build`] checks every value.
#[derive(Debug, Clone)]
pub struct SettingsBuilder(ContinuationSettings);

impl SettingsBuilder {
    /// First arclength step.
    pub fn ds(mut self, v: f64) -> Self {
        self.0.ds = v;
        self
    }
    /// Smallest step before giving up.
    pub fn ds_min(mut self, v: f64) -> Self {
        self.0.ds_min = v;
        self
    }
    /// Largest step.
    pub fn ds_max(mut self, v: f64) -> Self {
        self.0.ds_max = v;
        self
    }
    /// Upper bound on branch points.
    pub fn max_points(mut self, v: usize) -> Self {
        self.0.max_points = v;
        self
    }
    /// Corrector settings.
    pub fn newton(mut self, v: NewtonSettings) -> Self {
        self.0.newton = v;
        self
    }
    /// The corrector's tolerance on ‖F‖∞.
    pub fn newton_tol(mut self, v: f64) -> Self {
        self.0.newton = self.0.newton.with_tol(v);
        self
    }
    /// Factorise the corrector's systems with `v` (see [`LinearSolver`]).
    pub fn linear_solver(mut self, v: LinearSolver) -> Self {
        self.0.newton = self
            .0
            .newton
            .to_builder()
            .linear_solver(v)
            .build_unchecked();
        self
    }
    /// Parameter values to land on exactly.
    pub fn marks(mut self, v: Vec<f64>) -> Self {
        self.0.marks = v;
        self
    }
    /// The parameter's lower bound (−∞ by default): a branch that reaches it ends there.
    pub fn p_min(mut self, v: f64) -> Self {
        self.0.p_min = v;
        self
    }
    /// The parameter's upper bound (+∞ by default): a branch that reaches it ends there.
    pub fn p_max(mut self, v: f64) -> Self {
        self.0.p_max = v;
        self
    }
    /// The bounds for a walk from `from` that ends at `to`: `to` bounds the parameter on
    /// its side of `from`, and the other side is unbounded.
    pub fn ending_at(self, from: f64, to: f64) -> Self {
        if to >= from {
            self.p_min(f64::NEG_INFINITY).p_max(to)
        } else {
            self.p_min(to).p_max(f64::INFINITY)
        }
    }
    /// Bound the state's size: the branch ends where ‖x‖∞ reaches `v` (finite, > 0).
    pub fn state_bound(mut self, v: f64) -> Self {
        self.0.state_bound = Some(v);
        self
    }
    /// Keep the engine's [F_x | F_p] at the points that leave the walk (marks, events,
    /// the end), for a later solve at or near them (off by default: n × (n + 1) numbers
    /// a point).
    pub fn keep_jacobians(mut self, v: bool) -> Self {
        self.0.keep_jacobians = v;
        self
    }
    /// Detect folds.
    pub fn detect_folds(mut self, v: bool) -> Self {
        self.0.detect_folds = v;
        self
    }
    /// Locate events to |Δp| ≤ this.
    pub fn event_tol(mut self, v: f64) -> Self {
        self.0.event_tol = v;
        self
    }
    /// Weight of the state in the arclength norm, in (0, 1).
    pub fn theta(mut self, v: f64) -> Self {
        self.0.theta = v;
        self
    }
    /// Corrector iterations the step control aims at (≥ 1).
    pub fn target_iterations(mut self, v: u64) -> Self {
        self.0.target_iterations = v;
        self
    }
    /// Largest step growth factor (≥ 1).
    pub fn growth(mut self, v: f64) -> Self {
        self.0.growth = v;
        self
    }
    /// Smallest step shrink factor, in (0, 1].
    pub fn shrink(mut self, v: f64) -> Self {
        self.0.shrink = v;
        self
    }
    /// Accepted points the predictor passes through, 2 (a secant) to 8 (4 by default).
    pub fn predictor_nodes(mut self, v: usize) -> Self {
        self.0.predictor_nodes = v;
        self
    }
    /// The weighted dp/ds below which tangents are exact (0.1 by default), in (0, 1).
    pub fn near_fold(mut self, v: f64) -> Self {
        self.0.near_fold = v;
        self
    }
    /// Points over which runaways and stalls are judged (50 by default), ≥ 4.
    pub fn stall_window(mut self, v: usize) -> Self {
        self.0.stall_window = v;
        self
    }
    /// The settings, or the first value outside its range.
    pub fn build(self) -> Result<ContinuationSettings, SettingsError> {
        let s = self.0;
        let out = |name, value: f64, allowed: &str| SettingsError {
            name,
            value,
            allowed: allowed.to_string(),
        };
        for (name, v) in [("ds_min", s.ds_min), ("ds_max", s.ds_max)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(out(name, v, "finite, > 0"));
            }
        }
        if !(s.ds_min <= s.ds_max) {
            return Err(out(
                "ds_min",
                s.ds_min,
                &format!("<= ds_max = {}", Exact(s.ds_max)),
            ));
        }
        if !(s.ds >= s.ds_min && s.ds <= s.ds_max) {
            let range = format!(
                "[ds_min, ds_max] = [{}, {}]",
                Exact(s.ds_min),
                Exact(s.ds_max)
            );
            return Err(out("ds", s.ds, &range));
        }
        if s.max_points < 2 {
            return Err(out("max_points", s.max_points as f64, ">= 2"));
        }
        // The corrector's settings, by their own builder's checks (`newton_tol` sets the
        // tolerance unchecked).
        s.newton.to_builder().build()?;
        if !(s.event_tol.is_finite() && s.event_tol > 0.0) {
            return Err(out("event_tol", s.event_tol, "finite, > 0"));
        }
        if s.p_min.is_nan() || s.p_min == f64::INFINITY {
            return Err(out("p_min", s.p_min, "a number < +inf"));
        }
        if !(s.p_max > s.p_min) {
            return Err(out(
                "p_max",
                s.p_max,
                &format!("> p_min = {}", Exact(s.p_min)),
            ));
        }
        if let Some(v) = s.state_bound.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(out("state_bound", v, "finite, > 0"));
        }
        if let Some(m) = s.marks.iter().find(|m| !m.is_finite()) {
            return Err(out("marks", *m, "finite"));
        }
        if !(s.theta > 0.0 && s.theta < 1.0) {
            return Err(out("theta", s.theta, "(0, 1)"));
        }
        if s.target_iterations == 0 {
            return Err(out("target_iterations", 0.0, ">= 1"));
        }
        if !(s.growth >= 1.0 && s.growth.is_finite()) {
            return Err(out("growth", s.growth, "finite, >= 1"));
        }
        if !(s.shrink > 0.0 && s.shrink <= 1.0) {
            return Err(out("shrink", s.shrink, "(0, 1]"));
        }
        if !(2..=8).contains(&s.predictor_nodes) {
            return Err(out("predictor_nodes", s.predictor_nodes as f64, "2 to 8"));
        }
        if !(s.near_fold > 0.0 && s.near_fold < 1.0) {
            return Err(out("near_fold", s.near_fold, "(0, 1)"));
        }
        if s.stall_window < 4 {
            return Err(out("stall_window", s.stall_window as f64, ">= 4"));
        }
        Ok(s)
    }
}

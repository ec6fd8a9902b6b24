//! Pseudo-arclength continuation over a [`ContinuationProblem`], with step control,
//! exact landing on marks (at every crossing) and on the end value, and events: sign
//! changes of the problem's monitor functions and folds (sign changes of the tangent's
//! parameter component), each located on the branch; folds are then refined on the
//! minimally augmented system.
//!
//! The corrector solves the bordered system [F(x, p); ⟨t, z − z_pred⟩_θ] = 0 with the
//! argmin-based Newton of [`super::newton`], as a chord iteration on the Jacobian of an
//! earlier point (Broyden-updated where [`NewtonSettings::broyden`] asks for it) that is
//! refreshed only when the chord stalls or converges slowly. The tangent comes from the
//! same bordered matrix, so a chord point costs one LU factorisation at most.

use super::events::{self, Status};
use super::newton::{self, LuCache, NewtonSettings, Round, SquareSystem};
use crate::format::Exact;
use nalgebra::{DMatrix, DVector};

/// A problem F(x, p) = 0 with n unknowns x and one parameter p.
pub trait ContinuationProblem {
    /// Number of unknowns n.
    fn dim(&self) -> usize;
    /// F(x, p); `Err` where it cannot be evaluated.
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>, String>;
    /// F and [F_x | F_p] (n × (n + 1)). The default takes forward differences of the
    /// residual (step √ε max(|v|, 1) per component), so a problem needs only its residual.
    fn jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>), String> {
        forward_differences(x, p, |x, p| self.residual(x, p))
    }
    /// Monitored test functions at a solution point; an event is a sign change.
    fn monitors(&self, _x: &DVector<f64>, _p: f64) -> Result<Vec<f64>, String> {
        Ok(Vec::new())
    }
    /// Whether monitor `index` bounds an admissible region (positive inside): the branch
    /// ends where it turns non-positive (e.g. a validity bound). Others are events only.
    fn monitor_is_terminal(&self, _index: usize) -> bool {
        false
    }
    /// Where monitor `index` is affine in z = (x, p), g(z) = rowᵀz + c on the whole branch,
    /// its row. Its events are then located by one corrector on the hyperplane g = 0
    /// instead of by bracketing: g vanishes there to rounding, and F to the Newton
    /// tolerance. `None` (the default) for a monitor that is not, or not known to be.
    fn monitor_row(&self, _index: usize) -> Option<DVector<f64>> {
        None
    }
    /// The problem on the discretisation adapted at (x, p), frozen, as a value: a smooth
    /// map for the corrector's Newton iterations (e.g. an adaptive integrator's step grid
    /// replayed). A corrector accepts a point only once the residual of the problem itself
    /// meets the tolerance; it asks for that residual at the freezing point first, which
    /// a problem should have at hand from freezing. `None` (the default) where the
    /// discretisation does not depend on the point.
    fn freeze(&self, _x: &DVector<f64>, _p: f64) -> Option<Box<dyn ContinuationProblem + '_>> {
        None
    }
    /// On a frozen problem: whether its residual at the point it was frozen at is the
    /// problem's own there, and known without evaluating anything (the cell's is the
    /// adaptive shot the grid came from). The corrector then accepts that point without a
    /// step where it meets the frozen target, tol/2. `false` by default.
    fn residual_known_at_freeze(&self) -> bool {
        false
    }
    /// Whether the work the problem allows is spent (a budget of evaluations it counts
    /// itself): a walk then ends before its next step with [`Stop::OutOfWork`]. A bound
    /// on work, not on time, so that where a walk ends does not depend on the machine.
    /// `false` by default.
    fn out_of_work(&self) -> bool {
        false
    }
}

/// F and [F_x | F_p] by forward differences of `residual` at (x, p).
pub fn forward_differences(
    x: &DVector<f64>,
    p: f64,
    residual: impl Fn(&DVector<f64>, f64) -> Result<DVector<f64>, String>,
) -> Result<(DVector<f64>, DMatrix<f64>), String> {
    let f = residual(x, p)?;
    let n = x.len();
    let step = |v: f64| f64::EPSILON.sqrt() * v.abs().max(1.0);
    let mut jac = DMatrix::zeros(f.len(), n + 1);
    let mut moved = x.clone();
    for k in 0..n {
        let h = step(x[k]);
        moved[k] = x[k] + h;
        let column = (residual(&moved, p)? - &f) / h;
        jac.set_column(k, &column);
        moved[k] = x[k];
    }
    let h = step(p);
    jac.set_column(n, &((residual(x, p + h)? - &f) / h));
    Ok((f, jac))
}

/// A setting outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{name} = {value}: allowed range is {allowed}", value = Exact(*value))]
pub struct SettingsError {
    /// The setting.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// The allowed range in words.
    pub allowed: String,
}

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
    detect_folds: bool,
    event_tol: f64,
    theta: f64,
    target_iterations: u64,
    growth: f64,
    shrink: f64,
}

impl Default for ContinuationSettings {
    fn default() -> Self {
        ContinuationSettings {
            ds: 0.02,
            ds_min: 1e-7,
            ds_max: 0.1,
            max_points: 2000,
            newton: NewtonSettings {
                max_iters: 10,
                max_trust_iters: 0,
                ..NewtonSettings::default()
            },
            marks: Vec::new(),
            detect_folds: true,
            event_tol: 1e-10,
            theta: 0.5,
            target_iterations: 4,
            growth: 1.8,
            shrink: 0.5,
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
        self.0.newton.tol = v;
        self
    }
    /// Parameter values to land on exactly.
    pub fn marks(mut self, v: Vec<f64>) -> Self {
        self.0.marks = v;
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
        for (name, v) in [("newton.tol", s.newton.tol), ("event_tol", s.event_tol)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(out(name, v, "finite, > 0"));
            }
        }
        if s.newton.max_iters == 0 {
            return Err(out("newton.max_iters", 0.0, ">= 1"));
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
        if !(s.newton.step_tol >= 0.0 && s.newton.step_tol.is_finite()) {
            return Err(out("newton.step_tol", s.newton.step_tol, "finite, >= 0"));
        }
        Ok(s)
    }
}

/// A point on the branch.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchPoint {
    /// Unknowns.
    pub x: DVector<f64>,
    /// Parameter.
    pub p: f64,
    /// Unit tangent (x, p) with the branch's orientation.
    pub tangent: DVector<f64>,
    /// Corrector iterations spent on it.
    pub iterations: u64,
    /// The engine's [F_x | F_p] there, for points that leave the walk (marks, events):
    /// a later solve at or near them can start from it instead of differentiating.
    pub jacobian: Option<DMatrix<f64>>,
}

/// What happened at an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// Monitor `index` changed sign.
    Monitor(usize),
    /// The parameter component of the tangent changed sign.
    Fold,
}

impl std::fmt::Display for EventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EventKind::Monitor(i) => write!(f, "a sign change of monitor {i}"),
            EventKind::Fold => f.write_str("a fold"),
        }
    }
}

/// A located event.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Kind.
    pub kind: EventKind,
    /// The point on the branch where it happens.
    pub point: BranchPoint,
    /// Whether it ended the branch.
    pub terminal: bool,
    /// Whether the location converged (the bracket shrank to the event tolerance, a
    /// fold's refinement met the Newton tolerance, or an affine monitor's corrector on
    /// its hyperplane converged). A terminal event that could not be located at all is
    /// reported at the last admissible point with `false`.
    pub converged: bool,
    /// The parameter values at the ends of the final bracket (the point's own, twice,
    /// where an affine monitor was located on its hyperplane).
    pub bracket: (f64, f64),
}

/// Why the branch ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// Reached the end value.
    Reached,
    /// A terminal event.
    Terminal(EventKind),
    /// The step size fell below `ds_min`.
    StepTooSmall {
        /// Last parameter value reached.
        p: f64,
        /// Why the last corrector failed.
        reason: String,
    },
    /// `max_points` reached.
    TooManyPoints,
    /// The corrector cannot lower the residual below `residual`, above the tolerance,
    /// and its increments are already of rounding size: the equations' rounding floor.
    ResidualFloor {
        /// Last parameter value reached.
        p: f64,
        /// The floor reached.
        residual: f64,
    },
    /// The parameter stalled while unknown `unknown` ran off: over the last points p moved
    /// by a negligible part of the arclength while the unknown grew from `from` to `to`.
    Runaway {
        /// Last parameter value reached (the value p approaches).
        p: f64,
        /// Index of the unknown that runs off.
        unknown: usize,
        /// Its value at the start of the window.
        from: f64,
        /// Its value at the end.
        to: f64,
    },
    /// No progress: over the last `points` points p moved by only `moved`.
    Stalled {
        /// Last parameter value reached.
        p: f64,
        /// How far p moved over the window.
        moved: f64,
        /// The window's points.
        points: usize,
    },
    /// The problem's work budget was spent ([`ContinuationProblem::out_of_work`]).
    OutOfWork {
        /// Last parameter value reached.
        p: f64,
    },
    /// A solve past the last point failed (event location, landing, monitors).
    Failed {
        /// Last parameter value reached.
        p: f64,
        /// What failed.
        reason: String,
    },
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Reached => f.write_str("reached the end value"),
            Stop::Terminal(kind) => write!(f, "ended at {kind}"),
            Stop::StepTooSmall { p, reason } => {
                write!(f, "the step fell below ds_min at p = {} ({reason})", Exact(*p))
            }
            Stop::TooManyPoints => f.write_str("the point limit was reached"),
            Stop::ResidualFloor { p, residual } => write!(
                f,
                "the residual cannot be lowered below {residual:.2e} at p = {p} (its rounding floor)"
            ),
            Stop::Runaway {
                p,
                unknown,
                from,
                to,
            } => write!(
                f,
                "unknown {unknown} runs off (from {from:.3e} to {to:.3e}) while p approaches {p}"
            ),
            Stop::Stalled { p, moved, points } => write!(
                f,
                "no progress: p moved by {moved:.2e} over the last {points} points, at p = {p}"
            ),
            Stop::OutOfWork { p } => {
                write!(f, "the work budget was spent at p = {}", Exact(*p))
            }
            Stop::Failed { p, reason } => {
                write!(f, "a solve failed after p = {}: {reason}", Exact(*p))
            }
        }
    }
}

/// Unwrap, or end the walk with [`Stop::Failed`] at the last point (keeping the branch).
macro_rules! or_stop {
    ($walk:lifetime, $e:expr, $p:expr) => {
        match $e {
            Ok(v) => v,
            Err(reason) => break $walk Stop::Failed { p: $p, reason },
        }
    };
}

/// Work counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ContinuationWork {
    /// Corrector (and landing) Newton iterations.
    pub newton_iterations: u64,
    /// Residual evaluations.
    pub residual_evaluations: u64,
    /// Jacobian evaluations.
    pub jacobian_evaluations: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
    /// LU factorisations of the corrector's bordered matrix.
    pub factorisations: u64,
}

/// A computed branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Points in order of arclength.
    pub points: Vec<BranchPoint>,
    /// Located events in order.
    pub events: Vec<Event>,
    /// Points exactly at the marks, with the mark's index in the settings.
    pub marks: Vec<(usize, BranchPoint)>,
    /// Why it ended.
    pub stop: Stop,
    /// Work.
    pub work: ContinuationWork,
}

/// What a corrector solves for besides F = 0.
#[derive(Clone, Copy)]
enum Constraint<'a> {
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
struct Corrector<'a> {
    problem: &'a dyn ContinuationProblem,
    constraint: Constraint<'a>,
    chord: Option<DMatrix<f64>>,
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

/// (v, last): a vector with one more component, e.g. a point (x, p) of the branch.
pub(crate) fn append(v: &DVector<f64>, last: f64) -> DVector<f64> {
    let n = v.len();
    v.clone().insert_row(n, last)
}

/// [J; rowᵀ]: [F_x | F_p] bordered by a row.
fn bordered(j: DMatrix<f64>, row: &DVector<f64>) -> DMatrix<f64> {
    let n = j.nrows();
    let mut full = j.insert_row(n, 0.0);
    full.row_mut(n).copy_from(&row.transpose());
    full
}

/// The θ-weighted geometry of (x, p) space: ⟨a, b⟩ = θ aₓ·bₓ/n + (1 − θ) a_p b_p.
#[derive(Debug, Clone, Copy)]
struct Metric {
    n: usize,
    theta: f64,
}

impl Metric {
    /// W a, so that ⟨a, b⟩ = (W a)·b.
    fn weighted(&self, a: &DVector<f64>) -> DVector<f64> {
        let mut w = a * (self.theta / self.n as f64);
        w[self.n] = (1.0 - self.theta) * a[self.n];
        w
    }
    fn dot(&self, a: &DVector<f64>, b: &DVector<f64>) -> f64 {
        self.weighted(a).dot(b)
    }
    fn normalize(&self, a: DVector<f64>) -> Option<DVector<f64>> {
        let norm = self.dot(&a, &a).sqrt();
        (norm.is_finite() && norm > 0.0).then(|| a / norm)
    }
    /// The arclength of `to` from `from`, along `from`'s tangent.
    fn along(&self, from: &BranchPoint, to: &BranchPoint) -> f64 {
        self.dot(
            &(append(&to.x, to.p) - append(&from.x, from.p)),
            &from.tangent,
        )
    }
}

/// Accepted points the predictor extrapolates through: four, a cubic in arclength (its
/// error is O(s⁴); on the shipped scenes it takes 5 % fewer integrations than the
/// quadratic through three).
const HISTORY: usize = 4;

/// Driver state for one branch.
struct Walker<'a> {
    problem: &'a dyn ContinuationProblem,
    settings: &'a ContinuationSettings,
    metric: Metric,
    work: ContinuationWork,
    /// [F_x | F_p] of an earlier point: the next corrector's chord Jacobian
    /// (Broyden-updated along the way where the settings ask for it).
    jacobian: Option<DMatrix<f64>>,
    /// The factorisation of the last bordered matrix, shared by correctors and tangents.
    lu: LuCache,
    /// Set when the last corrector stopped at the residual's rounding floor.
    floor: Option<f64>,
    /// The branch's curvature vector dt/ds at the last accepted point (z, dt/ds), from
    /// the tangents at its two ends: the predictor's second-order term.
    bend: Option<(DVector<f64>, DVector<f64>)>,
    /// The last accepted points with their arclength from the start, oldest first.
    history: Vec<(f64, DVector<f64>)>,
    /// Points solved beyond the last accepted one, with their arclength: the step's next
    /// point and an event location's iterates. Landings and locations interpolate
    /// between them and the history (cleared when a point is accepted).
    probes: Vec<(f64, DVector<f64>)>,
    /// The monitor events located on the current step, by arclength and point: the
    /// branch may have a kink there, so a landing interpolates on its own side of each,
    /// and the prediction after the step starts again from the last.
    breaks: Vec<(f64, DVector<f64>)>,
    /// Arclength of the last accepted point from the start.
    arc: f64,
    /// Compute every tangent from a fresh Jacobian (while a fold is located: its test
    /// function is the tangent itself).
    exact_tangents: bool,
    /// The last two freshly computed Jacobians with the arclength where they were taken:
    /// between refreshes the chord Jacobian is their linear extrapolation, so its error
    /// grows with the square of the distance instead of linearly.
    anchors: Vec<Anchor>,
}

/// A freshly computed Jacobian: the arclength and the point (x, p) it was taken at.
struct Anchor {
    arc: f64,
    at: DVector<f64>,
    jacobian: DMatrix<f64>,
}

/// A located event: the point, whether the location converged, and the final bracket's
/// parameter values.
struct Located {
    point: BranchPoint,
    converged: bool,
    bracket: (f64, f64),
}

impl Walker<'_> {
    fn count(&mut self, r: &newton::NewtonReport) {
        self.work.newton_iterations += r.iterations;
        self.work.residual_evaluations += r.residual_evaluations;
        self.work.jacobian_evaluations += r.jacobian_evaluations;
    }

    /// A fresh [F_x | F_p] of `problem` at a point, which also becomes the cached chord
    /// Jacobian.
    fn refresh(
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
    fn expected_jacobian(&self, arc: f64) -> Option<DMatrix<f64>> {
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

    /// The step from `last` to `next` was solved: `next` becomes a probe.
    fn probe(&mut self, last: &BranchPoint, next: &BranchPoint) {
        let step = self.metric.along(last, next);
        self.probes.clear();
        self.probes.push((self.arc + step, append(&next.x, next.p)));
    }

    /// The accepted points up to `last`, with their arclength from the start: the history
    /// ending at `last`, or `last` alone.
    fn accepted(&self, last: &BranchPoint) -> Vec<(f64, DVector<f64>)> {
        let z_last = append(&last.x, last.p);
        match self.history.last() {
            Some((_, z)) if *z == z_last => self.history.clone(),
            _ => vec![(self.arc, z_last)],
        }
    }

    /// The solved points near the last accepted point `last`: the accepted ones, then the
    /// probes.
    fn known(&self, last: &BranchPoint) -> Vec<(f64, DVector<f64>)> {
        let mut known = self.accepted(last);
        known.extend(self.probes.iter().cloned());
        known
    }

    /// The state where the polynomial through the solved points reaches parameter `p`,
    /// by secant iteration on the arclength from `last` starting at `s`. Points beyond a
    /// located event from the estimate `s` are left out (see [`Walker::breaks`]); those
    /// located at it are kept.
    fn at_parameter(&self, last: &BranchPoint, p: f64, s: f64) -> Option<DVector<f64>> {
        let n = self.problem.dim();
        let target = self.arc + s;
        // Located iterates lie within the event tolerance of their event.
        let scale = self.settings.event_tol.max(1e-8 * s.abs());
        let known: Vec<(f64, DVector<f64>)> = self
            .known(last)
            .into_iter()
            .filter(|(at, _)| {
                self.breaks
                    .iter()
                    .all(|(b, _)| (at - b).abs() <= scale || (at - b) * (target - b) >= 0.0)
            })
            .collect();
        let miss = |s: f64| interpolate_among(known.clone(), self.arc + s).map(|z| (z[n] - p, z));
        let (_, f1, z) = secant_along(miss, s, s * (1.0 + 1e-3) + 1e-12)?;
        let x: DVector<f64> = z.rows(0, n).into();
        (f1.abs() <= 1e-12 * (1.0 + p.abs()) && x.iter().all(|v| v.is_finite())).then_some(x)
    }

    /// The polynomial through the last accepted points at arclength `arc`, where the
    /// history is full and ends at `z0` (the point the step starts from).
    fn extrapolate(&self, z0: &DVector<f64>, arc: f64) -> Option<DVector<f64>> {
        let h = &self.history;
        (h.len() == HISTORY && h.last().is_some_and(|(_, z)| z == z0)).then(|| lagrange(h, arc))
    }

    /// Take a corrector's Broyden-updated square matrix back as the chord Jacobian.
    fn adopt(&mut self, square: DMatrix<f64>, constraint: Constraint<'_>) {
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
    fn tangent(&self, jac: &DMatrix<f64>, previous: &DVector<f64>) -> Option<DVector<f64>> {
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
    fn chord_solve(
        &mut self,
        (x, p, arc): (&DVector<f64>, f64, f64),
        start: &DVector<f64>,
        constraint: Constraint<'_>,
    ) -> Result<(newton::NewtonReport, u64), String> {
        let n = self.problem.dim();
        let tol = self.settings.newton.tol;
        // On a frozen discretisation Newton goes to tol/2, leaving room for the thawed
        // judgement; without one the judgement is the solve itself.
        let inner = |frozen: bool| NewtonSettings {
            tol: if frozen { 0.5 * tol } else { tol },
            judged: frozen,
            ..self.settings.newton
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
    fn correct(&mut self, from: &BranchPoint, s: f64) -> Result<BranchPoint, String> {
        self.correct_from(from, s, None)
    }

    /// [`Walker::correct`] from `guess` (moved onto the constraint's hyperplane) where one
    /// is given.
    fn correct_from(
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
    fn correct_on(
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
            Some(j) if iterations <= self.settings.target_iterations && !self.exact_tangents => {
                let j = if self.settings.newton.broyden {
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

    /// The branch point at parameter `p`, from a guess between two neighbours (`a` the
    /// last accepted point): where the polynomial through the nearest solved points
    /// reaches `p`, or linear between `a` and `b`.
    fn land(&mut self, a: &BranchPoint, b: &BranchPoint, p: f64) -> Result<BranchPoint, String> {
        let w = if b.p != a.p {
            (p - a.p) / (b.p - a.p)
        } else {
            0.5
        };
        let span = self.metric.along(a, b);
        let guess = self
            .at_parameter(a, p, w * span)
            .unwrap_or_else(|| &a.x * (1.0 - w) + &b.x * w);
        // A fresh Jacobian, where the chord needs one, is taken at the guess: `a` may be
        // a singular point (the free sphere, whose contact-angle column vanishes), and the
        // guess is nearer the landing anyway.
        let (report, failures) = self
            .chord_solve(
                (&guess, p, self.arc + w * span),
                &guess,
                Constraint::Parameter(p),
            )
            .map_err(|e| format!("landing at p = {}: {e}", Exact(p)))?;
        let jac = match &self.jacobian {
            Some(j) if report.iterations + 3 * failures <= self.settings.target_iterations => {
                j.clone()
            }
            _ => self.refresh(self.problem, &report.x, p, self.arc + w * span)?,
        };
        let previous = (&a.tangent * (1.0 - w) + &b.tangent * w).normalize();
        let tangent = self
            .tangent(&jac, &previous)
            .ok_or("singular tangent system")?;
        Ok(BranchPoint {
            x: report.x,
            p,
            tangent,
            iterations: report.iterations,
            jacobian: Some(jac),
        })
    }

    /// Locate the zero of `g` between `a` (g_a) and `b` (g_b) by Illinois iteration on the
    /// arclength from `a` (which works through folds, where p is not monotone). Converged
    /// when the bracket is narrower than `event_tol` in arclength (at a fold p is
    /// stationary, so a test on p alone would leave the state loose), or g vanishes.
    fn locate(
        &mut self,
        a: &BranchPoint,
        b: &BranchPoint,
        g: &dyn Fn(&dyn ContinuationProblem, &BranchPoint) -> Result<f64, String>,
        ga: f64,
        gb: f64,
    ) -> Result<Located, String> {
        let total = self.metric.along(a, b);
        let event_tol = self.settings.event_tol;
        let mut iterates: Vec<(f64, DVector<f64>, bool)> = Vec::new();
        let (bracket, status) = events::illinois(
            (0.0, ga),
            (total, gb),
            60,
            |s| {
                // From the solved points nearest to s, on the side of g's sign of the
                // nearest one: the branch may itself have a kink where g vanishes (the
                // saturation kink does), and a polynomial across it would miss by the
                // jump in slope. Where that side has one point only, from the history.
                let arc = self.arc + s;
                let mut known: Vec<(f64, DVector<f64>, bool)> = self
                    .accepted(a)
                    .into_iter()
                    .map(|(at, z)| (at, z, ga > 0.0))
                    .chain(iterates.iter().cloned())
                    .collect();
                known.push((self.arc + total, append(&b.x, b.p), gb > 0.0));
                let side = known
                    .iter()
                    .min_by(|u, v| (u.0 - arc).abs().total_cmp(&(v.0 - arc).abs()))
                    .map(|k| k.2);
                let nodes = known
                    .into_iter()
                    .filter(|k| Some(k.2) == side)
                    .map(|(at, z, _)| (at, z))
                    .collect();
                let guess = interpolate_among(nodes, arc);
                let point = self.correct_from(a, s, guess)?;
                let gs = g(self.problem, &point)?;
                let z = append(&point.x, point.p);
                self.probes.push((arc, z.clone()));
                iterates.push((arc, z, gs > 0.0));
                Ok((gs, point))
            },
            |bracket| {
                bracket.width() <= event_tol || bracket.latest.as_ref().is_some_and(|l| l.g == 0.0)
            },
        );
        let ends = (
            bracket.a_data.as_ref().map_or(a.p, |pt| pt.p),
            bracket.b_data.as_ref().map_or(b.p, |pt| pt.p),
        );
        match status {
            Status::Failed(e) => Err(e),
            Status::Converged | Status::IterationLimit => Ok(Located {
                point: bracket.latest.map_or_else(|| b.clone(), |l| l.data),
                converged: status == Status::Converged,
                bracket: (ends.0.min(ends.1), ends.0.max(ends.1)),
            }),
        }
    }

    /// Locate the zero of an affine monitor g(z) = rowᵀz + c between `a` (g_a) and `b`
    /// (g_b) by one corrector on the hyperplane g = 0, from where the polynomial through
    /// the accepted points on `a`'s side reaches it. The branch may have a kink there (the
    /// saturation kink is one), but F restricted to the hyperplane is smooth, and a
    /// Jacobian from either side is exact along it. `None` where that corrector fails or
    /// its point lies off the step: bracketing then locates the event.
    fn locate_affine(
        &mut self,
        a: &BranchPoint,
        b: &BranchPoint,
        row: &DVector<f64>,
        ga: f64,
        gb: f64,
    ) -> Option<Located> {
        let total = self.metric.along(a, b);
        let za = append(&a.x, a.p);
        let norm2 = row.norm_squared();
        if !(norm2 > 0.0 && total > 0.0) {
            return None;
        }
        // g(z) = rowᵀ(z − anchor): the hyperplane through the point of the line from a
        // along the row where g vanishes.
        let anchor = &za - row * (ga / norm2);
        let g = |z: &DVector<f64>| row.dot(&(z - &anchor));
        let nodes = self.accepted(a);
        let on_polynomial =
            |s: f64| interpolate_among(nodes.clone(), self.arc + s).map(|z| (g(&z), z));
        // The zero of g along the polynomial, from `a` and the linear estimate between
        // the step's ends.
        let (s, miss, guess) = secant_along(on_polynomial, 0.0, total * ga / (ga - gb))?;
        // Onto the hyperplane along the row.
        let guess = &guess - row * (miss / norm2);
        let point = self.correct_on(a, s, (row, &anchor), guess).ok()?;
        let z = append(&point.x, point.p);
        let s = self.metric.along(a, &point);
        let slack = 1e-8 * total;
        if !(-slack..=total + slack).contains(&s) {
            return None;
        }
        self.probes.push((self.arc + s, z));
        let p = point.p;
        Some(Located {
            point,
            converged: true,
            bracket: (p, p),
        })
    }

    /// The tangent at a branch point from a fresh Jacobian, oriented along `direction`.
    fn exact_tangent(
        &mut self,
        point: &BranchPoint,
        direction: &DVector<f64>,
    ) -> Result<DVector<f64>, String> {
        let (_, jac) = self.problem.jacobian(&point.x, point.p)?;
        self.work.jacobian_evaluations += 1;
        self.tangent(&jac, direction)
            .ok_or_else(|| "singular tangent system".to_string())
    }

    /// Where the chord tangents of `last` and `next`, or the step between them, suggest a
    /// fold (dp/ds changes sign), replace both tangents by exact ones oriented along the
    /// step: a chord tangent may flip early, late or not at all, and both the fold test
    /// and the branch's orientation must rest on exact ones.
    fn confirm_tangents(
        &mut self,
        last: &mut BranchPoint,
        next: &mut BranchPoint,
    ) -> Result<(), String> {
        let n = self.problem.dim();
        let (ta, tb, dp) = (last.tangent[n], next.tangent[n], next.p - last.p);
        // Suspect a fold where the tangents disagree in dp/ds, or where the step itself
        // moved p against either of them.
        let differ = |a: f64, b: f64| a != 0.0 && b != 0.0 && (a > 0.0) != (b > 0.0);
        let suspect = differ(ta, tb) || differ(ta, dp) || differ(tb, dp);
        // Near a fold dp/ds is small, and a chord tangent's error can have flipped its
        // sign: there the tangent is computed exactly.
        let near_fold = tb.abs() * (1.0 - self.settings.theta).sqrt() < NEAR_FOLD;
        if !self.settings.detect_folds || !(suspect || near_fold) {
            return Ok(());
        }
        let step = append(&next.x, next.p) - append(&last.x, last.p);
        if suspect {
            last.tangent = self.exact_tangent(last, &step)?;
        }
        next.tangent = self.exact_tangent(next, &step)?;
        Ok(())
    }

    /// A fold located by the tangent's sign change, refined on the minimally augmented
    /// system so that its state, not only its parameter, meets the Newton tolerance.
    fn refine_fold(&mut self, located: Located) -> Located {
        let point = &located.point;
        let refined =
            super::tracking::refine_fold(self.problem, &point.x, point.p, &self.settings.newton)
                .and_then(|(x, p)| {
                    let (_, jac) = self.problem.jacobian(&x, p)?;
                    self.work.jacobian_evaluations += 1;
                    let tangent = self
                        .tangent(&jac, &point.tangent)
                        .ok_or("singular tangent system at the fold")?;
                    Ok(BranchPoint {
                        x,
                        p,
                        tangent,
                        iterations: point.iterations,
                        jacobian: Some(jac),
                    })
                });
        // Where the refinement does not converge (its fold condition may have a noise
        // floor from differenced Jacobians) the located point stands, as located.
        match refined {
            Ok(point) => Located {
                point,
                converged: true,
                bracket: located.bracket,
            },
            Err(_) => located,
        }
    }
}

impl<'a> Walker<'a> {
    fn new<P: ContinuationProblem>(problem: &'a P, settings: &'a ContinuationSettings) -> Self {
        Walker {
            problem: problem as &dyn ContinuationProblem,
            settings,
            metric: Metric {
                n: problem.dim(),
                theta: settings.theta,
            },
            work: ContinuationWork::default(),
            jacobian: None,
            lu: LuCache::default(),
            floor: None,
            bend: None,
            history: Vec::new(),
            probes: Vec::new(),
            breaks: Vec::new(),
            arc: 0.0,
            exact_tangents: false,
            anchors: Vec::new(),
        }
    }

    /// A step from `last_p` failed: halve it, or say why the branch ends (a residual
    /// floor does not move with the step; a step below ds_min ends the branch).
    fn reject(&mut self, ds: &mut f64, last_p: f64, reason: String) -> Option<Stop> {
        if let Some(residual) = self.floor.take() {
            return Some(Stop::ResidualFloor {
                p: last_p,
                residual,
            });
        }
        self.work.rejected_steps += 1;
        *ds *= 0.5;
        (*ds < self.settings.ds_min).then_some(Stop::StepTooSmall { p: last_p, reason })
    }

    /// `next` is accepted after `last`: the arclength walked, and the curvature the next
    /// predictor bends by.
    fn accept(&mut self, last: &BranchPoint, next: &BranchPoint) {
        let step = self.metric.along(last, next);
        let z_last = append(&last.x, last.p);
        if self.history.last().map(|(_, z)| z) != Some(&z_last) {
            self.history.clear();
            self.history.push((self.arc, z_last));
        }
        self.probes.clear();
        // An event located on the step may be a kink: the prediction then starts again
        // from it, so that neither the polynomial nor the bend runs across the jump in
        // slope (until the history is full again, along the tangent at `next`).
        let restart = std::mem::take(&mut self.breaks)
            .into_iter()
            .max_by(|a, b| a.0.total_cmp(&b.0));
        self.arc += step;
        if let Some(event) = restart {
            // Nor does the chord Jacobian extrapolate from before it.
            self.anchors.retain(|a| a.arc >= event.0);
            self.history.clear();
            self.history.push(event);
        }
        self.history.push((self.arc, append(&next.x, next.p)));
        if self.history.len() > HISTORY {
            self.history.remove(0);
        }
        self.bend = (step > 0.0 && self.history.len() > 2).then(|| {
            let bend = (&next.tangent - &last.tangent) / step;
            (append(&next.x, next.p), bend)
        });
    }
}

impl Walker<'_> {
    /// The next point from `last` at arclength `ds`. A step that would reach or cross the
    /// end value lands on it directly: the problem need not be defined beyond the end
    /// (e.g. a parameter ending at 0).
    fn step(&mut self, last: &BranchPoint, ds: f64, p_end: f64) -> Result<BranchPoint, String> {
        let n = self.problem.dim();
        let predicted_p = last.p + ds * last.tangent[n];
        if (predicted_p - p_end) * (last.p - p_end) <= 0.0 && last.p != p_end {
            let predicted = BranchPoint {
                x: &last.x + last.tangent.rows(0, n) * ds,
                p: predicted_p,
                tangent: last.tangent.clone(),
                iterations: 0,
                jacobian: None,
            };
            if let Ok(end) = self.land(last, &predicted, p_end) {
                return Ok(end);
            }
        }
        self.correct(last, ds)
    }

    /// The events between `last` and `next` (monitors `g_last` and `g_next` there), located,
    /// in order of arclength from `last`.
    fn events_between(
        &mut self,
        last: &BranchPoint,
        next: &BranchPoint,
        g_last: &[f64],
        g_next: &[f64],
    ) -> Result<Vec<(f64, Event)>, String> {
        let n = self.problem.dim();
        let problem = self.problem;
        let metric = self.metric;
        let arclength = |pt: &BranchPoint| metric.along(last, pt);
        let event = |kind, located: Located, terminal| Event {
            kind,
            point: located.point,
            terminal,
            converged: located.converged,
            bracket: located.bracket,
        };
        let mut found: Vec<(f64, Event)> = Vec::new();
        for (i, (&ga, &gb)) in g_last.iter().zip(g_next).enumerate() {
            // Terminal monitors bound an admissible region (positive inside): only leaving
            // it counts. Others count in either direction.
            let terminal = problem.monitor_is_terminal(i);
            let crossed = if terminal {
                ga > 0.0 && gb <= 0.0
            } else {
                ga != 0.0 && (ga > 0.0) != (gb > 0.0)
            };
            if !crossed {
                continue;
            }
            let g = move |pr: &dyn ContinuationProblem, pt: &BranchPoint| -> Result<f64, String> {
                Ok(pr.monitors(&pt.x, pt.p)?[i])
            };
            let direct = problem
                .monitor_row(i)
                .and_then(|row| self.locate_affine(last, next, &row, ga, gb));
            let located = match direct.map_or_else(|| self.locate(last, next, &g, ga, gb), Ok) {
                Ok(located) => located,
                // A boundary where the problem degenerates may not be locatable: the
                // branch then ends at its last admissible point, flagged unconverged.
                Err(_) if terminal => Located {
                    point: last.clone(),
                    converged: false,
                    bracket: (last.p.min(next.p), last.p.max(next.p)),
                },
                Err(reason) => return Err(reason),
            };
            let mut located = located;
            located.point.jacobian = self.jacobian.clone();
            let s = arclength(&located.point);
            let z = append(&located.point.x, located.point.p);
            self.breaks.push((self.arc + s, z));
            found.push((s, event(EventKind::Monitor(i), located, terminal)));
        }
        let (ta, tb) = (last.tangent[n], next.tangent[n]);
        if self.settings.detect_folds && ta != 0.0 && (ta > 0.0) != (tb > 0.0) {
            self.exact_tangents = true;
            let g = |_: &dyn ContinuationProblem, pt: &BranchPoint| Ok(pt.tangent[n]);
            let located = self.locate(last, next, &g, ta, tb);
            self.exact_tangents = false;
            let located = self.refine_fold(located?);
            let s = arclength(&located.point);
            found.push((s, event(EventKind::Fold, located, false)));
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(found)
    }

    /// Land on every mark the step passes (at every crossing).
    fn land_marks(
        &mut self,
        passed: &Passed<'_>,
        marks: &mut Vec<(usize, BranchPoint)>,
    ) -> Result<(), String> {
        for (i, &m) in self.settings.marks.iter().enumerate() {
            if m != passed.last.p && passed.contains(m) {
                marks.push((i, self.land(passed.last, passed.next, m)?));
            }
        }
        Ok(())
    }
}

/// Secant iteration (at most eight steps) from arclengths `s0` and `s1` for a zero of `f`,
/// which gives a scalar and the point it was taken at: the last arclength, with f and the
/// point there.
fn secant_along(
    f: impl Fn(f64) -> Option<(f64, DVector<f64>)>,
    mut s0: f64,
    mut s1: f64,
) -> Option<(f64, f64, DVector<f64>)> {
    let ((mut f0, _), (mut f1, mut z)) = (f(s0)?, f(s1)?);
    for _ in 0..8 {
        if f1 == 0.0 || f1 == f0 {
            break;
        }
        let s2 = s1 - f1 * (s1 - s0) / (f1 - f0);
        (s0, f0) = (s1, f1);
        s1 = s2;
        (f1, z) = f(s1)?;
    }
    Some((s1, f1, z))
}

/// The polynomial through the [`HISTORY`] points of `known` (arclength, z) nearest to
/// `arc`, each kept only if it is not much closer to a point already taken than to `arc`
/// (nearly coincident nodes would amplify the points' own solve error); `None` with fewer
/// than two.
fn interpolate_among(mut known: Vec<(f64, DVector<f64>)>, arc: f64) -> Option<DVector<f64>> {
    known.sort_by(|a, b| (a.0 - arc).abs().total_cmp(&(b.0 - arc).abs()));
    let mut nodes: Vec<(f64, DVector<f64>)> = Vec::with_capacity(HISTORY);
    for (a, z) in known {
        let distance = (a - arc).abs();
        if nodes
            .iter()
            .all(|(b, _)| (a - b).abs() > 0.0 && (a - b).abs() >= 0.1 * distance)
        {
            nodes.push((a, z));
            if nodes.len() == HISTORY {
                break;
            }
        }
    }
    (nodes.len() >= 2).then(|| lagrange(&nodes, arc))
}

/// The Lagrange polynomial through `points` (arclength, z) at arclength `arc`.
fn lagrange(points: &[(f64, DVector<f64>)], arc: f64) -> DVector<f64> {
    let mut out = DVector::zeros(points[0].1.len());
    for (i, (ai, zi)) in points.iter().enumerate() {
        let w: f64 = points
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, (aj, _))| (arc - aj) / (ai - aj))
            .product();
        out += zi * w;
    }
    out
}

/// The Broyden update of [F_x | F_p] along the step `dz` between two branch points, where
/// F vanishes at both ends: J += (0 − J dz) dzᵀ / dzᵀdz. Corrector steps are orthogonal to
/// the tangent, so without it the Jacobian would never learn the branch's direction, and
/// its null vector, the tangent, would go stale.
fn secant_update(mut j: DMatrix<f64>, dz: &DVector<f64>) -> DMatrix<f64> {
    let norm2 = dz.norm_squared();
    if norm2 > 0.0 {
        let update = -(&j * dz) / norm2;
        j += update * dz.transpose();
    }
    j
}

/// Points over which a branch's progress is judged for runaways and stalls.
const STALL_WINDOW: usize = 50;

/// A runaway or a stall at the end of `points`: over the last [`STALL_WINDOW`] points
/// (with arclengths `arcs`), p moved by less than 1e-3 of the arclength while the unknown
/// that moved most grew in size at every point (the state runs off at a limit of p), or
/// p moved by less than 1e-9 of the branch's span (a crawl).
fn progress_check(points: &[BranchPoint], arcs: &[f64], span: f64) -> Option<Stop> {
    let k = points.len().checked_sub(STALL_WINDOW + 1)?;
    let (old, new) = (&points[k], points.last()?);
    let moved = (new.p - old.p).abs();
    let arc = arcs.last()? - arcs[k];
    if moved <= 1e-9 * span.max(1e-300) {
        return Some(Stop::Stalled {
            p: new.p,
            moved,
            points: STALL_WINDOW,
        });
    }
    if moved <= 1e-3 * arc {
        // The unknown that moved most, if it grew in size at every point of the window:
        // the branch climbs an asymptote in p.
        let change = |i: usize| (new.x[i] - old.x[i]).abs();
        let unknown = (0..new.x.len()).max_by(|&a, &b| change(a).total_cmp(&change(b)))?;
        let growing = points[k..]
            .windows(2)
            .all(|w| w[1].x[unknown].abs() > w[0].x[unknown].abs());
        if growing {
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

/// The p-part of the unit tangent below which a branch is near a fold and its tangents
/// are computed from fresh Jacobians.
const NEAR_FOLD: f64 = 0.1;

/// Step control: the factor on the next step after a point that took `iterations`
/// corrector iterations: target / iterations, within [shrink, growth].
fn step_factor(iterations: u64, settings: &ContinuationSettings) -> f64 {
    let ratio = settings.target_iterations as f64 / iterations.max(1) as f64;
    ratio.clamp(settings.shrink, settings.growth)
}

/// The parameter values one step passes: those between `last` and `next` (`next`
/// included, `last` excluded), and not beyond arclength `limit` from `last` (a terminal
/// event).
struct Passed<'a> {
    last: &'a BranchPoint,
    next: &'a BranchPoint,
    limit: f64,
    metric: Metric,
}

impl Passed<'_> {
    fn contains(&self, p: f64) -> bool {
        let (last, next) = (self.last, self.next);
        let crossing = (last.p - p) * (next.p - p) <= 0.0 && next.p != p || next.p == p;
        // Arclength of a parameter value, linearly between the two points.
        let w = if next.p != last.p {
            (p - last.p) / (next.p - last.p)
        } else {
            0.0
        };
        crossing && w * self.metric.along(last, next) <= self.limit
    }
}

/// Marks at the start value: the start point itself.
fn marks_at_start(
    settings: &ContinuationSettings,
    start: &BranchPoint,
) -> Vec<(usize, BranchPoint)> {
    (settings.marks.iter().enumerate())
        .filter(|(_, &m)| m == start.p)
        .map(|(i, _)| (i, start.clone()))
        .collect()
}

/// The initial unit tangent: `tangent0`, or the null vector of [F_x | F_p] oriented
/// towards `p_end`.
fn initial_tangent(
    walker: &mut Walker<'_>,
    x0: &DVector<f64>,
    p0: f64,
    p_end: f64,
    tangent0: Option<DVector<f64>>,
) -> Result<DVector<f64>, String> {
    let n = walker.problem.dim();
    match tangent0 {
        Some(t) => walker
            .metric
            .normalize(t)
            .ok_or_else(|| "the initial tangent is zero".to_string()),
        None => {
            let jac = walker.refresh(walker.problem, x0, p0, 0.0)?;
            let mut hint = DVector::zeros(n + 1);
            hint[n] = (p_end - p0).signum();
            Ok(walker
                .tangent(&jac, &hint)
                .ok_or("singular start: give the initial tangent")?)
        }
    }
}

/// Points on a computed branch between two consecutive ones, for a finer polyline where
/// the branch is drawn (its steps follow the corrector, not the curves a chart shows).
/// Each is solved on the hyperplane halfway along the first point's tangent, from the
/// cubic Hermite guess through both, by the walk's own frozen-grid chord corrector; the
/// chord Jacobian (Broyden-updated) carries over from one to the next.
pub struct Refiner<'a> {
    walker: Walker<'a>,
}

impl<'a> Refiner<'a> {
    /// A refiner of branches of `problem` computed with `settings`.
    pub fn new<P: ContinuationProblem>(problem: &'a P, settings: &'a ContinuationSettings) -> Self {
        Refiner {
            walker: Walker::new(problem, settings),
        }
    }

    /// The branch point halfway (in arclength) between the consecutive points `a` and `b`.
    pub fn between(&mut self, a: &BranchPoint, b: &BranchPoint) -> Result<BranchPoint, String> {
        let w = &mut self.walker;
        let span = w.metric.along(a, b);
        if !(span > 0.0) {
            return Err("the points are not in order along the first one's tangent".into());
        }
        // Each solve stands alone: no history, bend or anchors of another segment.
        w.history.clear();
        w.probes.clear();
        w.breaks.clear();
        w.anchors.clear();
        w.bend = None;
        w.arc = 0.0;
        if w.jacobian.is_none() {
            w.jacobian.clone_from(&a.jacobian);
        }
        let (za, zb) = (append(&a.x, a.p), append(&b.x, b.p));
        let guess = (&za + &zb) * 0.5 + (&a.tangent - &b.tangent) * (span / 8.0);
        w.correct_from(a, 0.5 * span, Some(guess))
    }

    /// The work of the solves so far.
    pub fn work(&self) -> &ContinuationWork {
        &self.walker.work
    }
}

/// Continue from the solution `x0` at `p0` towards `p_end`. `tangent0` is the initial
/// tangent (x, p), or `None` to take the null vector of [F_x | F_p] oriented towards
/// `p_end` (a singular start, such as a branch leaving a fold, needs it given).
/// `on_point` observes each accepted point (progress display).
pub fn continuation<P: ContinuationProblem>(
    problem: &P,
    x0: DVector<f64>,
    p0: f64,
    p_end: f64,
    tangent0: Option<DVector<f64>>,
    settings: &ContinuationSettings,
    on_point: &dyn Fn(&BranchPoint),
) -> Result<Branch, String> {
    let mut walker = Walker::new(problem, settings);
    let metric = walker.metric;
    let tangent = initial_tangent(&mut walker, &x0, p0, p_end, tangent0)?;
    let start = BranchPoint {
        x: x0,
        p: p0,
        tangent,
        iterations: 0,
        jacobian: None,
    };
    let mut monitors_prev = problem.monitors(&start.x, start.p)?;
    let mut marks = marks_at_start(settings, &start);
    let mut points = vec![start];
    // Arclength from the start at each point.
    let mut arcs = vec![0.0];
    let mut events = Vec::new();
    let mut ds = settings.ds;
    let stop = 'walk: loop {
        if points.len() >= settings.max_points {
            break Stop::TooManyPoints;
        }
        let last = points.last().expect("branch has a start").clone();
        if problem.out_of_work() {
            break Stop::OutOfWork { p: last.p };
        }
        let next = match walker.step(&last, ds, p_end) {
            Ok(p) => p,
            Err(reason) => match walker.reject(&mut ds, last.p, reason) {
                Some(stop) => break stop,
                None => continue,
            },
        };
        let (mut last, mut next) = (last, next);
        or_stop!('walk, walker.confirm_tangents(&mut last, &mut next), last.p);
        walker.probe(&last, &next);
        let monitors_next = or_stop!('walk, problem.monitors(&next.x, next.p), last.p);
        // A start outside the region a terminal monitor bounds, whose first step stays
        // outside and heads no nearer, is no branch in that region: it ends at its start.
        // (A start on the boundary that steps inside, like the free sphere's point
        // contact, goes on, and so does one that heads inside.)
        if points.len() == 1 {
            let outside = (0..monitors_prev.len()).find(|&i| {
                let (before, after) = (monitors_prev[i], monitors_next[i]);
                problem.monitor_is_terminal(i) && before <= 0.0 && after <= before
            });
            if let Some(i) = outside {
                events.push(Event {
                    kind: EventKind::Monitor(i),
                    point: last.clone(),
                    terminal: true,
                    converged: true,
                    bracket: (last.p, last.p),
                });
                break Stop::Terminal(EventKind::Monitor(i));
            }
        }
        let found = or_stop!(
            'walk,
            walker.events_between(&last, &next, &monitors_prev, &monitors_next),
            last.p
        );
        let terminal = found.iter().position(|(_, e)| e.terminal);
        // End value and marks passed before any terminal event.
        let passed = Passed {
            last: &last,
            next: &next,
            limit: terminal.map_or(f64::INFINITY, |k| found[k].0),
            metric,
        };
        or_stop!('walk, walker.land_marks(&passed, &mut marks), last.p);
        let reaches_end = passed.contains(p_end);
        let before_terminal = terminal.map_or(found.len(), |k| k + 1);
        events.extend(found.iter().take(before_terminal).map(|(_, e)| e.clone()));
        if let Some(k) = terminal {
            let point = found[k].1.point.clone();
            if point != last {
                points.push(point);
            }
            break Stop::Terminal(found[k].1.kind);
        }
        if reaches_end {
            let end = if next.p == p_end {
                next
            } else {
                or_stop!('walk, walker.land(&last, &next, p_end), last.p)
            };
            points.push(end);
            break Stop::Reached;
        }
        monitors_prev = monitors_next;
        walker.accept(&last, &next);
        on_point(&next);
        ds = (ds * step_factor(next.iterations, settings)).clamp(settings.ds_min, settings.ds_max);
        points.push(next);
        arcs.push(walker.arc);
        if let Some(stop) = progress_check(&points, &arcs, (p_end - p0).abs()) {
            break stop;
        }
    };
    marks.sort_by_key(|(i, _)| *i);
    Ok(Branch {
        points,
        events,
        marks,
        stop,
        work: walker.work,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x0² + p − 1 = 0, x1 − x0 = 0: a turning point at x = 0, p = 1.
    struct Parabola;
    impl ContinuationProblem for Parabola {
        fn dim(&self) -> usize {
            2
        }
        fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>, String> {
            Ok(DVector::from_vec(vec![x[0] * x[0] + p - 1.0, x[1] - x[0]]))
        }
        fn jacobian(
            &self,
            x: &DVector<f64>,
            p: f64,
        ) -> Result<(DVector<f64>, DMatrix<f64>), String> {
            let j = DMatrix::from_row_slice(2, 3, &[2.0 * x[0], 0.0, 1.0, -1.0, 1.0, 0.0]);
            Ok((self.residual(x, p)?, j))
        }
        fn monitors(&self, x: &DVector<f64>, _p: f64) -> Result<Vec<f64>, String> {
            Ok(vec![x[0] - 0.5]) // crosses at p = 0.75 after the fold
        }
    }

    /// A problem whose work is spent ends its walk at the last point reached, before the
    /// next step, with the work it was allowed and no more than one step's beyond.
    #[test]
    fn a_walk_ends_where_its_problem_runs_out_of_work() {
        struct Counted {
            residuals: std::cell::Cell<u64>,
            most: u64,
        }
        impl ContinuationProblem for Counted {
            fn dim(&self) -> usize {
                1
            }
            fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>, String> {
                self.residuals.set(self.residuals.get() + 1);
                Ok(DVector::from_vec(vec![x[0] - p * p]))
            }
            fn out_of_work(&self) -> bool {
                self.residuals.get() >= self.most
            }
        }
        let problem = Counted {
            residuals: Default::default(),
            most: 40,
        };
        let settings = ContinuationSettings::default();
        let b = continuation(
            &problem,
            DVector::from_vec(vec![0.0]),
            0.0,
            10.0,
            None,
            &settings,
            &|_| {},
        )
        .unwrap();
        let last = b.points.last().unwrap().p;
        assert_eq!(b.stop, Stop::OutOfWork { p: last });
        assert!(last > 0.0 && last < 10.0, "{last}");
        assert!(problem.residuals.get() >= 40, "{}", problem.residuals.get());
        assert!(
            b.stop.to_string().contains("work budget was spent"),
            "{}",
            b.stop
        );
    }

    /// The predictor's polynomial: through four points it reproduces a cubic exactly,
    /// and between or beyond them it is the interpolant.
    #[test]
    fn the_predictor_extrapolates_a_cubic_exactly() {
        let curve = |a: f64| DVector::from_vec(vec![a * a * a - 1.0, 2.0 * a + 1.0, a * a]);
        let points: Vec<(f64, DVector<f64>)> = [0.1, 0.25, 0.3, 0.32]
            .iter()
            .map(|&a| (a, curve(a)))
            .collect();
        for a in [0.3, 0.35, 0.5, 1.0] {
            let e = lagrange(&points, a);
            // Far beyond the nodes the weights grow (to ~1e3 at a = 1), and rounding with
            // them.
            assert!(
                (&e - curve(a)).amax() < 1e-12 * 1e3,
                "at {a}: {}",
                (e - curve(a)).amax()
            );
        }
    }

    /// Landings and event locations interpolate through the solved points nearest to
    /// the target, but not through two nearly coincident ones: the points carry their
    /// solves' errors, which such a pair would amplify.
    #[test]
    fn interpolation_takes_the_nearest_well_separated_points() {
        let curve = |a: f64| DVector::from_vec(vec![a * a * a - a, 1.0 - a * a]);
        let mut known: Vec<(f64, DVector<f64>)> = [0.0, 0.1, 0.2, 0.3, 0.5]
            .iter()
            .map(|&a| (a, curve(a)))
            .collect();
        // An event location's last iterate, 1e-10 from the point before it and solved to
        // 1e-11.
        known.push((0.3 + 1e-10, curve(0.3 + 1e-10).add_scalar(1e-11)));
        let target = 0.31;
        let z = interpolate_among(known.clone(), target).unwrap();
        assert!(
            (&z - curve(target)).amax() < 1e-10,
            "{}",
            (z - curve(target)).amax()
        );
        // Taking the pair as nodes would miss by far more.
        let pair: Vec<_> = [&known[2], &known[3], &known[5], &known[4]]
            .iter()
            .map(|k| (*k).clone())
            .collect();
        assert!((lagrange(&pair, target) - curve(target)).amax() > 1e-6);
        // Fewer than two points: nothing to interpolate.
        assert!(interpolate_among(known[..1].to_vec(), target).is_none());
    }

    /// A landing starts where the polynomial through the solved points around it
    /// reaches the mark: on the parabola x0 = −√(1 − p), x1 = x0, far closer than the
    /// straight line between the neighbours.
    #[test]
    fn a_landing_starts_from_the_interpolated_branch() {
        let settings = ContinuationSettings::default();
        let mut walker = Walker::new(&Parabola, &settings);
        let point = |p: f64| {
            let x = -(1.0 - p).sqrt();
            DVector::from_vec(vec![x, x, p])
        };
        // Accepted points at p = 0, 0.1, 0.2, 0.3 (arclength: p, for the test's purpose)
        // and the step's next point at p = 0.4.
        walker.history = [0.0, 0.1, 0.2, 0.3].map(|p| (p, point(p))).to_vec();
        walker.arc = 0.3;
        walker.probes = vec![(0.4, point(0.4))];
        let z = point(0.3);
        let last = BranchPoint {
            x: z.rows(0, 2).into(),
            p: 0.3,
            tangent: DVector::from_vec(vec![0.0, 0.0, 1.0]),
            iterations: 0,
            jacobian: None,
        };
        let mark = 0.37;
        let guess = walker.at_parameter(&last, mark, 0.07).unwrap();
        let exact = point(mark);
        let error = (guess[0] - exact[0]).abs();
        let linear = (0.3 * point(0.3)[0] + 0.7 * point(0.4)[0] - exact[0]).abs();
        assert!(error < 0.05 * linear, "{error:e} (linear {linear:e})");
        // A located event between the mark and the farther points leaves them out: the
        // polynomial then runs through the points on the mark's side only.
        walker.breaks = vec![(0.35, point(0.35))];
        let guess = walker.at_parameter(&last, mark, 0.07);
        assert!(
            guess.is_none(),
            "one point beyond the event: nothing to interpolate"
        );
    }

    /// From x = -1 at p = 0 towards p = 2: the branch turns at p = 1 and comes back
    /// through x > 0; it is stopped when it returns to p = 0.
    fn parabola_branch(settings: &ContinuationSettings) -> Branch {
        continuation(
            &Parabola,
            DVector::from_vec(vec![-1.0, -1.0]),
            0.0,
            2.0,
            None,
            settings,
            &|_| {},
        )
        .unwrap()
    }

    #[test]
    fn follows_a_fold_locates_it_and_lands_on_marks() {
        let settings = ContinuationSettings {
            ds: 0.1,
            ds_max: 0.2,
            marks: vec![0.5, 0.9],
            ..Default::default()
        };
        let b = parabola_branch(&ContinuationSettings {
            max_points: 60,
            ..settings
        });
        let fold = b
            .events
            .iter()
            .find(|e| e.kind == EventKind::Fold)
            .expect("fold found");
        assert!(
            (fold.point.p - 1.0).abs() < 1e-9,
            "fold at p = {}",
            fold.point.p
        );
        // Refined on the minimally augmented system: the state at the fold is exact too
        // (x0 = 0), not only its parameter.
        assert!(fold.converged);
        assert!(
            fold.point.x[0].abs() < 1e-9,
            "x0 at the fold = {}",
            fold.point.x[0]
        );
        // After the fold the branch continues on the other side (x > 0).
        assert!(b.points.iter().any(|pt| pt.x[0] > 0.5));
        let monitor = b
            .events
            .iter()
            .find(|e| e.kind == EventKind::Monitor(0))
            .unwrap();
        assert!((monitor.point.p - 0.75).abs() < 1e-9, "{}", monitor.point.p);
        // Marks are landed exactly at every crossing: before the fold (x < 0) and after
        // it (x > 0), in the order of the marks, each in order of arclength.
        let sides: Vec<(usize, bool)> = b.marks.iter().map(|(i, pt)| (*i, pt.x[0] > 0.0)).collect();
        assert_eq!(sides, [(0, false), (0, true), (1, false), (1, true)]);
        for (i, pt) in &b.marks {
            assert_eq!(pt.p, [0.5, 0.9][*i]);
            assert!((pt.x[0] * pt.x[0] + pt.p - 1.0).abs() < 1e-10);
        }
    }

    /// The parabola with a terminal monitor: the branch must stop exactly where x0 = -0.5
    /// (p = 0.75), before reaching the end value.
    struct Bounded;
    impl ContinuationProblem for Bounded {
        fn dim(&self) -> usize {
            2
        }
        fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>, String> {
            Parabola.residual(x, p)
        }
        fn jacobian(
            &self,
            x: &DVector<f64>,
            p: f64,
        ) -> Result<(DVector<f64>, DMatrix<f64>), String> {
            Parabola.jacobian(x, p)
        }
        fn monitors(&self, x: &DVector<f64>, _p: f64) -> Result<Vec<f64>, String> {
            Ok(vec![-0.5 - x[0]])
        }
        fn monitor_is_terminal(&self, _: usize) -> bool {
            true
        }
    }

    #[test]
    fn a_terminal_monitor_stops_the_branch_at_its_boundary() {
        let b = continuation(
            &Bounded,
            DVector::from_vec(vec![-1.0, -1.0]),
            0.0,
            0.9,
            None,
            &ContinuationSettings {
                marks: vec![0.5, 0.8],
                ..Default::default()
            },
            &|_| {},
        )
        .unwrap();
        assert_eq!(b.stop, Stop::Terminal(EventKind::Monitor(0)));
        let end = b.points.last().unwrap();
        assert!((end.p - 0.75).abs() < 1e-9, "stopped at {}", end.p);
        assert!(b.events[0].terminal);
        // The mark before the boundary is landed, the one beyond it is not.
        assert_eq!(b.marks.len(), 1);
        assert_eq!(b.marks[0].1.p, 0.5);
    }

    /// A branch that starts outside the region a terminal monitor bounds ends at its
    /// start where its first step heads no nearer the region, and goes on into it where
    /// the step does.
    #[test]
    fn a_start_outside_a_terminal_monitors_region_ends_there_unless_it_heads_inside() {
        let at = |p: f64| {
            let x = -(1.0f64 - p).sqrt();
            DVector::from_vec(vec![x, x])
        };
        let from_outside = |to: f64| {
            continuation(
                &Bounded,
                at(0.8),
                0.8,
                to,
                None,
                &Default::default(),
                &|_| {},
            )
            .unwrap()
        };
        // Away from the region (p grows, x0 rises above −0.5).
        let b = from_outside(0.9);
        assert_eq!(b.stop, Stop::Terminal(EventKind::Monitor(0)));
        assert_eq!(b.points.len(), 1);
        assert_eq!(b.events[0].point.p, 0.8);
        // Into it: the branch reaches its end.
        let b = from_outside(0.5);
        assert_eq!(b.stop, Stop::Reached);
        assert_eq!(b.points.last().unwrap().p, 0.5);
    }

    #[test]
    fn settings_that_cannot_work_are_rejected_not_panicked_on() {
        let b = ContinuationSettings::builder;
        let rejected = |r: Result<ContinuationSettings, SettingsError>| r.unwrap_err().name;
        assert_eq!(rejected(b().ds_min(0.5).ds_max(0.1).build()), "ds_min");
        assert_eq!(rejected(b().ds(1.0).build()), "ds");
        assert_eq!(rejected(b().ds_min(f64::NAN).build()), "ds_min");
        assert_eq!(rejected(b().newton_tol(0.0).build()), "newton.tol");
        assert_eq!(rejected(b().event_tol(-1.0).build()), "event_tol");
        assert_eq!(rejected(b().max_points(1).build()), "max_points");
        assert_eq!(rejected(b().marks(vec![f64::INFINITY]).build()), "marks");
        let s = b().ds(0.05).ds_max(0.5).build().unwrap();
        assert_eq!((s.ds(), s.ds_max()), (0.05, 0.5));
        // A rebuilt copy is checked again.
        assert!(s.to_builder().ds_min(1.0).build().is_err());
    }

    /// x (1 − p) = 1: x = 1/(1 − p) runs off as p → 1.
    struct Asymptote;
    impl ContinuationProblem for Asymptote {
        fn dim(&self) -> usize {
            1
        }
        fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>, String> {
            Ok(DVector::from_element(1, x[0] * (1.0 - p) - 1.0))
        }
    }

    #[test]
    fn a_branch_climbing_an_asymptote_stops_as_a_runaway_within_bounded_points() {
        let b = continuation(
            &Asymptote,
            DVector::from_element(1, 1.0),
            0.0,
            2.0,
            None,
            &ContinuationSettings::default(),
            &|_| {},
        )
        .unwrap();
        match b.stop {
            Stop::Runaway {
                p,
                unknown,
                from,
                to,
            } => {
                assert_eq!(unknown, 0);
                assert!(p < 1.0 && p > 0.95, "p = {p}");
                assert!(to > from && to > 20.0, "{from} -> {to}");
            }
            other => panic!("{other}"),
        }
        assert!(b.points.len() < 500, "{} points", b.points.len());
    }

    #[test]
    fn after_a_kink_the_prediction_starts_again_from_it() {
        // x0 = sin 2p up to the kink at p = 0.6, then a straight line: no polynomial or
        // Jacobian from below the kink predicts above it; the kink point and the points
        // beyond it do, exactly.
        let b = Kinked {
            watch: Watch::Parameter,
        }
        .branch();
        assert_eq!(b.stop, Stop::Reached);
        assert!((b.events[0].point.p - 0.6).abs() < 1e-9);
        let beyond: Vec<u64> = b
            .points
            .iter()
            .filter(|pt| pt.p > 0.6)
            .map(|pt| pt.iterations)
            .collect();
        // The first point beyond was predicted from below (its step found the kink);
        // every later one is predicted from the kink's own side: from the kink point
        // along the tangent, then from the points on the line (predicted across the
        // kink, the second one took 5 iterations).
        assert!(beyond.len() >= 4, "{beyond:?}");
        assert!(
            beyond[1..].iter().all(|&i| i <= 1),
            "iterations beyond the kink: {beyond:?}"
        );
    }

    /// x0 = sin 2p up to a kink at p = 0.6, a line beyond.
    struct Kinked {
        watch: Watch,
    }
    /// What [`Kinked`]'s monitor watches.
    enum Watch {
        /// p − 0.6.
        Parameter,
        /// The state's own g = x0 − sin 1.2 (affine, like the cell's ρ̄_B − ρ̄_l), told to
        /// the engine as affine or not.
        State { affine: bool },
    }
    impl Kinked {
        fn settings() -> ContinuationSettings {
            ContinuationSettings {
                ds: 0.05,
                ds_max: 0.1,
                ..Default::default()
            }
        }
        /// The branch from p = 0 to 1.5.
        fn branch(&self) -> Branch {
            let start = DVector::from_vec(vec![0.0, 0.0]);
            continuation(self, start, 0.0, 1.5, None, &Self::settings(), &|_| {}).unwrap()
        }
    }
    impl ContinuationProblem for Kinked {
        fn dim(&self) -> usize {
            2
        }
        fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>, String> {
            let f = if p < 0.6 {
                (2.0 * p).sin()
            } else {
                1.2f64.sin() + 0.3 * (p - 0.6)
            };
            Ok(DVector::from_vec(vec![x[0] - f, x[1] - 2.0 * x[0]]))
        }
        fn monitors(&self, x: &DVector<f64>, p: f64) -> Result<Vec<f64>, String> {
            Ok(vec![match self.watch {
                Watch::Parameter => p - 0.6,
                Watch::State { .. } => x[0] - 1.2f64.sin(),
            }])
        }
        fn monitor_row(&self, _: usize) -> Option<DVector<f64>> {
            matches!(self.watch, Watch::State { affine: true })
                .then(|| DVector::from_vec(vec![1.0, 0.0, 0.0]))
        }
    }

    /// An affine monitor's event is located by one corrector on its hyperplane: exactly
    /// (g vanishes to rounding, p to the Newton tolerance, although the branch has a kink
    /// there), with a bracket of the point itself, and with fewer evaluations than
    /// bracketing, which finds the same point only to its tolerance.
    #[test]
    fn an_affine_monitor_is_located_on_its_hyperplane() {
        let settings = Kinked::settings();
        let run = |affine: bool| {
            Kinked {
                watch: Watch::State { affine },
            }
            .branch()
        };
        let (direct, bracketed) = (run(true), run(false));
        let kink = |b: &Branch| b.events[0].clone();
        let (d, k) = (kink(&direct), kink(&bracketed));
        assert!(d.converged && k.converged);
        assert!(
            (d.point.x[0] - 1.2f64.sin()).abs() < 1e-15,
            "g = {}",
            d.point.x[0] - 1.2f64.sin()
        );
        // |F| ≤ tol with dF/dp = −2 cos 1.2 below the kink.
        let p_tol = settings.newton.tol / (2.0 * 1.2f64.cos());
        assert!((d.point.p - 0.6).abs() <= p_tol, "p = {}", d.point.p);
        assert_eq!(d.bracket, (d.point.p, d.point.p));
        // Bracketing stops on the bracket's width, event_tol in arclength.
        assert!((k.point.p - 0.6).abs() < 10.0 * settings.event_tol);
        // It leaves g at its own tolerance instead (here about 1e-10).
        assert!((k.point.x[0] - 1.2f64.sin()).abs() > 1e3 * (d.point.x[0] - 1.2f64.sin()).abs());
        assert!(
            direct.work.residual_evaluations < bracketed.work.residual_evaluations,
            "{} against {}",
            direct.work.residual_evaluations,
            bracketed.work.residual_evaluations
        );
    }

    #[test]
    fn a_point_between_two_lies_on_the_branch_halfway() {
        // Through the fold of the parabola x0² + p = 1: between each pair of consecutive
        // points, a solution halfway along the arclength, near the fold as well.
        let settings = ContinuationSettings {
            ds: 0.2,
            ds_max: 0.4,
            max_points: 30,
            ..Default::default()
        };
        let b = parabola_branch(&settings);
        let mut refiner = Refiner::new(&Parabola, &settings);
        let metric = Metric {
            n: 2,
            theta: settings.theta,
        };
        for w in b.points.windows(2) {
            let mid = refiner.between(&w[0], &w[1]).unwrap();
            let r = Parabola.residual(&mid.x, mid.p).unwrap();
            assert!(r.amax() <= 1e-10, "residual {}", r.amax());
            let (whole, half) = (metric.along(&w[0], &w[1]), metric.along(&w[0], &mid));
            assert!((half / whole - 0.5).abs() < 1e-12, "{half} of {whole}");
        }
        assert!(refiner.work().newton_iterations > 0);
    }

    #[test]
    fn ends_exactly_at_the_end_value() {
        let b = continuation(
            &Parabola,
            DVector::from_vec(vec![-1.0, -1.0]),
            0.0,
            0.6,
            None,
            &ContinuationSettings::default(),
            &|_| {},
        )
        .unwrap();
        assert_eq!(b.stop, Stop::Reached);
        assert_eq!(b.points.last().unwrap().p, 0.6);
    }
}

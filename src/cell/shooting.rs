//! Unknowns → residual: the two-segment shooting problem of MODEL.md §6.
//!
//! The top segment runs from the top pole to the shielding front φ_s; it is shielded, so
//! it is the exact spherical cap of [`ShieldedCap`] and needs no integration. The bottom
//! segment runs from the contact front φ_c up to
//! φ_s in ψ = π − φ (exposed). The segments meet at φ_s, where the five membrane states
//! must be continuous; continuity there is equivalent to continuity at π/2, and neither
//! segment then contains the shielding discontinuity. The ligand/receptor switch of
//! min() is a located mode change of the bottom segment.

use crate::format::Exact;
use crate::model::binding::Supply;
use crate::model::equations::{idx, ContactRegion, FreeMembrane, ShieldedCap, Side, STATE_DIM};
use crate::model::Params;
use crate::numerics::ode::{self, Node, OdeError, OdeStats, OdeSystem, Stepping, Tolerances};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::atomic::{AtomicU64, Ordering};

/// Number of unknowns and residuals.
pub const UNKNOWNS: usize = 8;

/// The eight unknowns. Internally the contact front is carried as δ = π − φ_c and the
/// fluid pressure as P0 p̄_f: both stay well conditioned where φ_c → π and P0 → 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unknowns {
    /// λ_B, stretch at the bottom pole (contact).
    pub stretch_bottom: f64,
    /// ρ̄_B, receptor density on the contact.
    pub density_bottom: f64,
    /// h̄_T, height of the top pole.
    pub height_top: f64,
    /// λ_T, stretch at the top pole.
    pub stretch_top: f64,
    /// ρ̄_T, receptor density at the top pole.
    pub density_top: f64,
    /// δ = π − φ_c, the contact front measured from the bottom pole (0: point contact).
    pub contact_angle: f64,
    /// P0 p̄_f, fluid pressure in units of K_m/R.
    pub pressure_km: f64,
    /// φ_s, the shielding front.
    pub shielding_front: f64,
}

impl Unknowns {
    /// Index of λ_B in the unknowns' vector.
    pub const STRETCH_BOTTOM: usize = 0;
    /// Index of ρ̄_B.
    pub const DENSITY_BOTTOM: usize = 1;
    /// Index of h̄_T.
    pub const HEIGHT_TOP: usize = 2;
    /// Index of λ_T.
    pub const STRETCH_TOP: usize = 3;
    /// Index of ρ̄_T.
    pub const DENSITY_TOP: usize = 4;
    /// Index of δ = π − φ_c.
    pub const CONTACT_ANGLE: usize = 5;
    /// Index of P0 p̄_f.
    pub const PRESSURE_KM: usize = 6;
    /// Index of φ_s.
    pub const SHIELDING_FRONT: usize = 7;

    /// The unknowns' names with their symbols, in the order of their indices.
    pub const NAMES: [&'static str; UNKNOWNS] = [
        "the stretch at the bottom pole λ_B",
        "the receptor density on the contact ρ̄_B",
        "the height h̄_T",
        "the stretch at the top pole λ_T",
        "the receptor density at the top ρ̄_T",
        "the contact angle δ",
        "the pressure P0 p̄_f",
        "the shielding front φ_s",
    ];

    /// The free inflated sphere: λ ≡ r̄₀/2, ρ̄ ≡ 1, p̄_f = 1, h̄_T = 1, φ_c = π, φ_s = π/2.
    pub fn free_sphere(p: &Params) -> Self {
        Unknowns {
            stretch_bottom: p.r0 / 2.0,
            density_bottom: 1.0,
            height_top: 1.0,
            stretch_top: p.r0 / 2.0,
            density_top: 1.0,
            contact_angle: 0.0,
            pressure_km: p.p0(),
            shielding_front: FRAC_PI_2,
        }
    }

    /// As a vector (order of the fields).
    pub fn to_vector(&self) -> DVector<f64> {
        DVector::from_column_slice(&self.to_array())
    }

    /// As an array (order of the fields).
    pub fn to_array(&self) -> [f64; UNKNOWNS] {
        let mut a = [0.0; UNKNOWNS];
        a[Self::STRETCH_BOTTOM] = self.stretch_bottom;
        a[Self::DENSITY_BOTTOM] = self.density_bottom;
        a[Self::HEIGHT_TOP] = self.height_top;
        a[Self::STRETCH_TOP] = self.stretch_top;
        a[Self::DENSITY_TOP] = self.density_top;
        a[Self::CONTACT_ANGLE] = self.contact_angle;
        a[Self::PRESSURE_KM] = self.pressure_km;
        a[Self::SHIELDING_FRONT] = self.shielding_front;
        a
    }

    /// From a vector or slice (order of the fields).
    pub fn from_slice(x: &[f64]) -> Self {
        Unknowns {
            stretch_bottom: x[Self::STRETCH_BOTTOM],
            density_bottom: x[Self::DENSITY_BOTTOM],
            height_top: x[Self::HEIGHT_TOP],
            stretch_top: x[Self::STRETCH_TOP],
            density_top: x[Self::DENSITY_TOP],
            contact_angle: x[Self::CONTACT_ANGLE],
            pressure_km: x[Self::PRESSURE_KM],
            shielding_front: x[Self::SHIELDING_FRONT],
        }
    }

    /// The direction in which the solution leaves the free sphere as ρ̄_l grows from 0, as
    /// a tangent (x, ρ̄_l): the sphere's null vector, along the contact angle δ alone
    /// (π − φ_c ∝ √ρ̄_l, a fold-like start with dρ̄_l/ds = 0).
    pub fn free_sphere_tangent() -> DVector<f64> {
        let mut t = DVector::zeros(UNKNOWNS + 1);
        t[Self::CONTACT_ANGLE] = 1.0;
        t
    }

    /// The saturation-kink test function ρ̄_B − ρ̄_l at unknowns `x` (MODEL.md §7): it
    /// changes sign where the supply switches from ligand- to receptor-limited.
    pub fn kink_test(x: &DVector<f64>, rho_l: f64) -> f64 {
        x[Self::DENSITY_BOTTOM] - rho_l
    }

    /// The contact region these unknowns describe.
    pub fn contact(&self) -> ContactRegion {
        ContactRegion {
            stretch: self.stretch_bottom,
            density: self.density_bottom,
            angle: self.contact_angle,
        }
    }
}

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

/// Why the shooting map could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShootError {
    /// The unknowns leave the domain where the segments are defined.
    #[error("unknowns out of domain: {0}")]
    Domain(&'static str),
    /// An integration failed.
    #[error("{side} segment: {source}")]
    Integration {
        /// Which segment.
        side: Side,
        /// The integrator's error.
        source: OdeError,
    },
}

/// The bottom segment as an ODE system in s = ln ψ, with the min() switch as its modes.
///
/// The bottom pole ψ = 0 is a regular singular point (terms in 1/sin ψ); explicit
/// Runge–Kutta steps that are not small against ψ lose order there. In s = ln ψ the
/// system dy/ds = ψ f(ψ, y) is regular, so RK4 keeps order 4 for any contact size and
/// the boundary layer of width δ at the contact front is resolved by construction.
struct SegmentSystem(FreeMembrane);

impl OdeSystem<STATE_DIM> for SegmentSystem {
    type Mode = Supply;
    fn rhs(&self, mode: Supply, s: f64, y: &[f64; STATE_DIM]) -> [f64; STATE_DIM] {
        let psi = s.exp();
        let mut d = self.0.rhs(mode, psi, y);
        for v in &mut d {
            *v *= psi;
        }
        d
    }
    fn switching(&self, mode: Supply, y: &[f64; STATE_DIM]) -> Option<f64> {
        if self.0.side == Side::Top {
            return None; // shielded: no binding, the switch is irrelevant
        }
        let excess = y[idx::DENSITY] - self.0.params.rho_l;
        Some(match mode {
            Supply::LigandLimited => excess,
            Supply::ReceptorLimited => -excess,
        })
    }
    fn next_mode(&self, mode: Supply) -> Supply {
        match mode {
            Supply::LigandLimited => Supply::ReceptorLimited,
            Supply::ReceptorLimited => Supply::LigandLimited,
        }
    }
}

/// A trajectory node of the cell ODE.
pub type CellNode = Node<STATE_DIM, Supply>;

/// The result of one shot: residual, end states and optionally the trajectories.
#[derive(Debug, Clone)]
pub struct Shot {
    /// The eight residuals.
    pub residual: [f64; UNKNOWNS],
    /// Top segment end state at φ_s.
    pub top_end: [f64; STATE_DIM],
    /// Bottom segment end state at φ_s.
    pub bottom_end: [f64; STATE_DIM],
    /// Supply mode in force at the bottom segment's end.
    pub bottom_mode: Supply,
    /// Step grid of the bottom segment, for replay.
    pub grid: Vec<f64>,
    /// Trajectories (top cap sampled from φ = 0, bottom from ψ = δ), if kept.
    pub nodes: Option<(Vec<CellNode>, Vec<CellNode>)>,
    /// Integration work (the top cap is closed-form).
    pub stats: OdeStats,
    /// The bottom segment's largest scaled step error estimate ([`ode::Segment::max_error`]):
    /// a replayed grid with at most 1 is as fine as the adaptive method would accept.
    pub max_error: f64,
}

impl Shot {
    /// Whether every step passed the adaptive method's own error test
    /// ([`Shot::max_error`] at most 1): a replayed grid that does is as fine as the
    /// adaptive method would choose at this point, so its shot may stand as the point's
    /// evaluation.
    pub fn passes_error_test(&self) -> bool {
        self.max_error <= 1.0
    }

    /// What Jacobian columns are differenced against.
    pub fn end(&self) -> ShotEnd {
        ShotEnd {
            residual: self.residual,
            bottom: self.bottom_end,
            mode: self.bottom_mode,
        }
    }
}

/// A shot's residual and the bottom segment's end (state and supply mode): what a
/// Jacobian's columns are differenced against. The columns of the unknowns the bottom
/// segment does not depend on need nothing else.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotEnd {
    /// The eight residuals.
    pub residual: [f64; UNKNOWNS],
    /// Bottom segment end state at φ_s.
    pub bottom: [f64; STATE_DIM],
    /// Supply mode in force there.
    pub mode: Supply,
}

/// The unknowns the bottom segment's integration depends on (its start and its
/// equations): λ_B, ρ̄_B, δ and the pressure. The top cap is closed-form, and φ_s only
/// moves the integration's end, where the state's rate is known; so a Jacobian integrates
/// once per one of these and once per parameter path.
pub const INTEGRATED_UNKNOWNS: [usize; 4] = [
    Unknowns::STRETCH_BOTTOM,
    Unknowns::DENSITY_BOTTOM,
    Unknowns::CONTACT_ANGLE,
    Unknowns::PRESSURE_KM,
];

/// A forward difference quotient of two residuals.
fn difference(moved: &[f64; UNKNOWNS], base: &[f64; UNKNOWNS], step: f64) -> [f64; UNKNOWNS] {
    std::array::from_fn(|i| (moved[i] - base[i]) / step)
}

impl Shooting<'_> {
    /// Whether the bottom segment at `x` is a closed-form cap for any λ_B, ρ̄_B and
    /// pressure: at a point contact without any binding force.
    fn closed_bottom(&self, x: &Unknowns) -> bool {
        x.contact_angle == 0.0 && self.params.gamma * self.params.rho_l == 0.0
    }
}

/// The integrations a shooting map makes and their steps, counted where it makes them
/// (atomically: a Jacobian's columns are integrated in parallel). A replay or an RK4 shot
/// counts its grid's steps, an adaptive shot the steps it took and rejected (all it was
/// allowed where it ran out of them, one where it broke down).
#[derive(Debug, Default)]
pub struct Tally {
    integrations: AtomicU64,
    steps: AtomicU64,
}

impl Tally {
    /// Nothing counted yet.
    pub const fn new() -> Self {
        Tally {
            integrations: AtomicU64::new(0),
            steps: AtomicU64::new(0),
        }
    }
    /// Integrations made.
    pub fn integrations(&self) -> u64 {
        self.integrations.load(Ordering::Relaxed)
    }
    /// Their integration steps.
    pub fn steps(&self) -> u64 {
        self.steps.load(Ordering::Relaxed)
    }
    fn record(&self, steps: usize) {
        self.integrations.fetch_add(1, Ordering::Relaxed);
        self.steps.fetch_add(steps as u64, Ordering::Relaxed);
    }
}

/// Where an uncounted shooting map counts.
static UNCOUNTED: Tally = Tally::new();

/// The shooting map at fixed parameters, counting its integrations in a [`Tally`].
#[derive(Debug, Clone, Copy)]
pub struct Shooting<'t> {
    /// The seven groups.
    pub params: Params,
    /// Integration method.
    pub method: Method,
    tally: &'t Tally,
}

impl Shooting<'static> {
    /// The map at `params` with `method`, its integrations not counted.
    pub fn new(params: Params, method: Method) -> Self {
        Shooting {
            params,
            method,
            tally: &UNCOUNTED,
        }
    }
}

impl<'t> Shooting<'t> {
    /// The map at `params` with `method`, counting its integrations in `tally`.
    pub fn counted(params: Params, method: Method, tally: &'t Tally) -> Self {
        Shooting {
            params,
            method,
            tally,
        }
    }
}

impl Shooting<'_> {
    /// Evaluate the shooting map: the top cap in closed form, the bottom segment
    /// integrated (or, for a point contact without any binding force, the exact cap too).
    pub fn shoot(&self, x: &Unknowns, keep_nodes: bool) -> Result<Shot, ShootError> {
        self.shoot_with(x, Discretisation::Best, keep_nodes)
    }

    /// [`Shooting::shoot`] with the bottom segment's discretisation chosen.
    pub fn shoot_with(
        &self,
        x: &Unknowns,
        discretisation: Discretisation<'_>,
        keep_nodes: bool,
    ) -> Result<Shot, ShootError> {
        let p = &self.params;
        check_domain(x)?;
        let bottom_sys = SegmentSystem(FreeMembrane {
            params: *p,
            pressure_km: x.pressure_km,
            side: Side::Bottom,
        });
        let method = self.method;
        fn stepping(method: Method, grid: Option<&[f64]>) -> Stepping<'_> {
            let tol = match method {
                Method::Rk4 { steps } => return Stepping::Rk4 { steps },
                Method::Adaptive { tol } => Tolerances {
                    rtol: tol,
                    atol: tol,
                },
            };
            match grid {
                Some(g) => Stepping::Replay(g, tol),
                None => Stepping::Adaptive(tol),
            }
        }

        let (cap, top_end) = self.top_cap(x)?;

        if self.closed_bottom(x) && discretisation == Discretisation::Best {
            return self.two_caps(x, cap, top_end, keep_nodes);
        }
        let replay = match discretisation {
            Discretisation::Replay(grid) => Some(grid),
            _ => None,
        };
        let (psi0, start) = x.contact().start(p, x.pressure_km);
        if !(PI - x.shielding_front > psi0) {
            return Err(ShootError::Domain(
                "shielding front at or below the contact front",
            ));
        }
        let integrated = ode::integrate(
            &bottom_sys,
            Supply::at(x.density_bottom, p.rho_l),
            psi0.ln(),
            start,
            (PI - x.shielding_front).ln(),
            stepping(method, replay),
            keep_nodes,
        );
        self.tally.record(match (replay, method, &integrated) {
            (Some(grid), _, _) => grid.len().saturating_sub(1).max(1),
            (None, Method::Rk4 { steps }, _) => steps,
            (None, Method::Adaptive { .. }, Ok(b)) => b.stats.steps + b.stats.rejected,
            (None, Method::Adaptive { .. }, Err(OdeError::TooManySteps { max })) => *max,
            (None, Method::Adaptive { .. }, Err(_)) => 1,
        });
        let mut bottom = integrated.map_err(|source| ShootError::Integration {
            side: Side::Bottom,
            source,
        })?;
        // Hand out nodes in ψ, pinned exactly at both ends.
        if let Some(nodes) = &mut bottom.nodes {
            for n in nodes.iter_mut() {
                n.t = n.t.exp();
            }
            if let Some(first) = nodes.first_mut() {
                first.t = psi0;
            }
            if let Some(last) = nodes.last_mut() {
                last.t = PI - x.shielding_front;
            }
        }

        let residual = matching_residual(&top_end, &bottom.end);
        let nodes = bottom
            .nodes
            .map(|b| (cap_nodes(&cap, x.shielding_front, false), b));
        Ok(Shot {
            residual,
            top_end,
            bottom_end: bottom.end,
            bottom_mode: bottom.mode,
            grid: bottom.grid,
            nodes,
            stats: bottom.stats,
            max_error: bottom.max_error,
        })
    }

    /// The closed-form top cap of `x` and its state at the shielding front.
    fn top_cap(&self, x: &Unknowns) -> Result<(ShieldedCap, [f64; STATE_DIM]), ShootError> {
        let cap = ShieldedCap::new(
            &self.params,
            x.height_top,
            x.stretch_top,
            x.density_top,
            x.pressure_km,
        )
        .ok_or(ShootError::Domain(
            "no shielded cap: tension or pressure not positive",
        ))?;
        let end = cap.state(x.shielding_front).ok_or(ShootError::Domain(
            "shielding front beyond the end of the cap",
        ))?;
        Ok((cap, end))
    }

    /// Point contact without binding: the bottom obeys the shielded equations too, so it
    /// is a cap from the bottom pole (mirrored in height).
    fn two_caps(
        &self,
        x: &Unknowns,
        top: ShieldedCap,
        top_end: [f64; STATE_DIM],
        keep_nodes: bool,
    ) -> Result<Shot, ShootError> {
        let bottom = ShieldedCap::new(
            &self.params,
            0.0,
            x.stretch_bottom,
            x.density_bottom,
            x.pressure_km,
        )
        .ok_or(ShootError::Domain(
            "no bottom cap: tension or pressure not positive",
        ))?;
        let psi_end = PI - x.shielding_front;
        let mut bottom_end = bottom.state(psi_end).ok_or(ShootError::Domain(
            "shielding front beyond the end of the bottom cap",
        ))?;
        bottom_end[idx::HEIGHT] = -bottom_end[idx::HEIGHT];
        let nodes = keep_nodes.then(|| {
            (
                cap_nodes(&top, x.shielding_front, false),
                cap_nodes(&bottom, psi_end, true),
            )
        });
        Ok(Shot {
            residual: matching_residual(&top_end, &bottom_end),
            top_end,
            bottom_end,
            bottom_mode: Supply::ReceptorLimited,
            grid: Vec::new(),
            nodes,
            stats: OdeStats::default(),
            max_error: 0.0,
        })
    }

    /// Residual and forward-difference Jacobian with respect to the unknowns, followed by
    /// one column per parameter path: the derivative of the residual along each path at its
    /// value. The perturbed shots replay the base shot's step grid, so the differences see
    /// a smooth discretisation.
    pub fn jacobian(
        &self,
        x: &Unknowns,
        paths: &[ParamPath<'_>],
    ) -> Result<(Shot, DMatrix<f64>), ShootError> {
        self.jacobian_on(x, paths, None)
    }

    /// [`Shooting::jacobian`] on a given (frozen) step grid, or on the base shot's own.
    pub fn jacobian_on(
        &self,
        x: &Unknowns,
        paths: &[ParamPath<'_>],
        frozen: Option<&[f64]>,
    ) -> Result<(Shot, DMatrix<f64>), ShootError> {
        let base = match self.replayable(frozen) {
            Some(g) => self.shoot_with(x, Discretisation::Replay(g), false)?,
            None => self.shoot_with(x, Discretisation::Integrated, false)?,
        };
        let grid = frozen.unwrap_or(base.grid.as_slice());
        let jac = self.jacobian_adapted(x, paths, grid, &base.end())?;
        Ok((base, jac))
    }

    /// The Jacobian columns of [`Shooting::jacobian_on`] against the shot `base` at `x`,
    /// on `grid` replayed. With the adaptive shot at `x` made already, its residual and
    /// grid give what `jacobian_on(x, paths, None)` computes, without shooting again.
    /// (Replaying the grid reproduces the adaptive residual to about 1e-14, not to the
    /// bit.)
    ///
    /// Only the columns of [`INTEGRATED_UNKNOWNS`] and of the paths integrate. The top
    /// cap's unknowns move the closed-form cap alone, against the base's bottom end. φ_s
    /// moves the cap's end and the integration's end t₁ = ln(π − φ_s), where the bottom
    /// state moves at its rate dy/dt₁ (to the integration's accuracy, far inside the
    /// forward difference's O(√ε)).
    pub fn jacobian_adapted(
        &self,
        x: &Unknowns,
        paths: &[ParamPath<'_>],
        grid: &[f64],
        base: &ShotEnd,
    ) -> Result<DMatrix<f64>, ShootError> {
        let xa = x.to_array();
        let columns = UNKNOWNS + paths.len();
        // At the free sphere the bottom columns difference the closed-form caps, against
        // the base's own closed form: the integrated base differs from it by the
        // integration's error, which a difference quotient would amplify.
        let closed_base = match self.closed_bottom(x) {
            true => Some(self.shoot_with(x, Discretisation::Best, false)?.residual),
            false => None,
        };
        let point_contact = x.contact_angle == 0.0;
        let column = |j: usize| -> Result<[f64; UNKNOWNS], ShootError> {
            if !INTEGRATED_UNKNOWNS.contains(&j) && j < UNKNOWNS {
                return self.free_column(j, x, base);
            }
            if j == Unknowns::CONTACT_ANGLE && point_contact {
                // At a point contact (the free sphere's) the residual moves with the
                // contact angle as δ² log δ, so its δ column is zero; a continuation leaves
                // there along δ through its bordering row. A forward difference would
                // measure instead the closed-form pole against an integrated contact
                // front, about 1e-9 apart over a step of 1e-9.
                return Ok([0.0; UNKNOWNS]);
            }
            let (residual, against, step) = if j >= UNKNOWNS {
                let (value, path) = &paths[j - UNKNOWNS];
                let step = fd_step(*value);
                let shooting = Shooting::counted(path(value + step), self.method, self.tally);
                (shooting.integrated(x, grid)?, &base.residual, step)
            } else {
                let step = fd_step(xa[j]);
                let mut moved = xa;
                moved[j] += step;
                let moved = Unknowns::from_slice(&moved);
                match &closed_base {
                    Some(closed) => (
                        self.shoot_with(&moved, Discretisation::Best, false)?
                            .residual,
                        closed,
                        step,
                    ),
                    None => (self.integrated(&moved, grid)?, &base.residual, step),
                }
            };
            Ok(difference(&residual, against, step))
        };
        let cols: Vec<Result<[f64; UNKNOWNS], ShootError>> =
            (0..columns).into_par_iter().map(column).collect();
        let mut jac = DMatrix::zeros(UNKNOWNS, columns);
        for (j, col) in cols.into_iter().enumerate() {
            let col = col?;
            for i in 0..UNKNOWNS {
                jac[(i, j)] = col[i];
            }
        }
        Ok(jac)
    }

    /// The column of unknown `j` (not one of [`INTEGRATED_UNKNOWNS`]) against the shot `base` at `x`: the
    /// top cap's unknowns move the closed-form cap alone; φ_s moves the cap's end and the
    /// integration's end t₁ = ln(π − φ_s), where the bottom state moves at its rate.
    fn free_column(
        &self,
        j: usize,
        x: &Unknowns,
        base: &ShotEnd,
    ) -> Result<[f64; UNKNOWNS], ShootError> {
        let xa = x.to_array();
        let step = fd_step(xa[j]);
        let mut moved = xa;
        moved[j] += step;
        let moved = Unknowns::from_slice(&moved);
        check_domain(&moved)?;
        let (_, top) = self.top_cap(&moved)?;
        let mut bottom = base.bottom;
        if j == Unknowns::SHIELDING_FRONT {
            let psi_end = PI - x.shielding_front;
            let bottom_sys = SegmentSystem(FreeMembrane {
                params: self.params,
                pressure_km: x.pressure_km,
                side: Side::Bottom,
            });
            // dt₁/dφ_s = −1/ψ_end.
            let rate = bottom_sys.rhs(base.mode, psi_end.ln(), &base.bottom);
            for (b, r) in bottom.iter_mut().zip(rate) {
                *b -= step * r / psi_end;
            }
        }
        Ok(difference(
            &matching_residual(&top, &bottom),
            &base.residual,
            step,
        ))
    }

    /// The residual of a Jacobian column's shot: on `grid` replayed for the adaptive
    /// method, RK4's own steps otherwise.
    fn integrated(&self, x: &Unknowns, grid: &[f64]) -> Result<[f64; UNKNOWNS], ShootError> {
        let discretisation = match self.method {
            Method::Adaptive { .. } => Discretisation::Replay(grid),
            Method::Rk4 { .. } => Discretisation::Integrated,
        };
        Ok(self.shoot_with(x, discretisation, false)?.residual)
    }
}

impl Shooting<'_> {
    /// The adaptive step grid at `x`, to freeze the discretisation of the solves that
    /// follow (`None` for RK4, whose grid is fixed anyway, and where `x` cannot be shot).
    pub fn grid_at(&self, x: &Unknowns) -> Option<Vec<f64>> {
        match self.method {
            Method::Rk4 { .. } => None,
            Method::Adaptive { .. } => self
                .shoot_with(x, Discretisation::Integrated, false)
                .ok()
                .map(|s| s.grid)
                .filter(|g| !g.is_empty()),
        }
    }

    /// A frozen grid this method can replay.
    fn replayable<'g>(&self, frozen: Option<&'g [f64]>) -> Option<&'g [f64]> {
        frozen.filter(|g| self.method.replays() && !g.is_empty())
    }

    /// Residual on a frozen grid (or the adaptive one where there is none).
    pub fn residual_on(
        &self,
        x: &Unknowns,
        frozen: Option<&[f64]>,
    ) -> Result<[f64; UNKNOWNS], ShootError> {
        let d = match self.replayable(frozen) {
            Some(g) => Discretisation::Replay(g),
            None => Discretisation::Best,
        };
        Ok(self.shoot_with(x, d, false)?.residual)
    }
}

/// Points at which the closed-form cap is sampled for profiles.
const CAP_SAMPLES: usize = 48;

fn cap_nodes(cap: &ShieldedCap, end: f64, mirrored: bool) -> Vec<CellNode> {
    (0..=CAP_SAMPLES)
        .filter_map(|k| {
            let t = end * k as f64 / CAP_SAMPLES as f64;
            cap.state(t).map(|mut y| {
                if mirrored {
                    y[idx::HEIGHT] = -y[idx::HEIGHT];
                }
                Node {
                    t,
                    y,
                    mode: Supply::ReceptorLimited,
                }
            })
        })
        .collect()
}

/// Forward-difference step: √ε relative, with a floor for values near zero.
fn fd_step(value: f64) -> f64 {
    1e-7 * value.abs().max(1e-2)
}

/// A parameter path for a Jacobian column: the current value and the groups at a value.
pub type ParamPath<'a> = (f64, &'a (dyn Fn(f64) -> Params + Sync));

/// Discretisation of the bottom segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Discretisation<'a> {
    /// Closed form where exact, otherwise the method's own stepping.
    Best,
    /// Always integrate with the method's own stepping.
    Integrated,
    /// Replay a recorded step grid (adaptive method only).
    Replay(&'a [f64]),
}

/// The eight residuals of MODEL.md §6 from the two segment end states at φ_s.
fn matching_residual(t: &[f64; STATE_DIM], b: &[f64; STATE_DIM]) -> [f64; UNKNOWNS] {
    [
        t[idx::RADIUS] - b[idx::RADIUS],
        t[idx::HEIGHT] - b[idx::HEIGHT],
        t[idx::STRETCH] - b[idx::STRETCH],
        t[idx::ANGLE] - (PI - b[idx::ANGLE]),
        t[idx::DENSITY] - b[idx::DENSITY],
        (t[idx::VOLUME] + b[idx::VOLUME]) / (PI / 6.0) - 1.0,
        t[idx::RECEPTORS] + b[idx::RECEPTORS] - 1.0,
        t[idx::ANGLE] - FRAC_PI_2,
    ]
}

fn check_domain(x: &Unknowns) -> Result<(), ShootError> {
    if !x.to_array().iter().all(|v| v.is_finite()) {
        return Err(ShootError::Domain("non-finite unknown"));
    }
    if x.contact_angle < 0.0 {
        return Err(ShootError::Domain("contact front beyond the bottom pole"));
    }
    if !(x.shielding_front > 0.0 && x.shielding_front < PI - x.contact_angle) {
        return Err(ShootError::Domain("shielding front outside (0, φ_c)"));
    }
    if x.stretch_bottom <= 0.0 || x.stretch_top <= 0.0 {
        return Err(ShootError::Domain("non-positive pole stretch"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ParamName;

    /// The solution at `p` from the sphere guess, and the shooting map there.
    fn solved(p: Params) -> (Unknowns, Shooting<'static>) {
        let s = crate::cell::solve(
            &p,
            &crate::cell::solve::sphere_guess(&p),
            &Default::default(),
        )
        .unwrap();
        let shooting = Shooting::new(p, Method::default());
        (s.unknowns, shooting)
    }

    /// The ranges parse states are the ones it accepts, both ends included, and the
    /// largest RK4 step count shoots (the integrator's hang guard does not cut it short,
    /// though a ligand-limited solution adds a switch to its steps).
    #[test]
    fn method_ranges_are_honoured_at_both_ends_or_refused() {
        for steps in [Method::MIN_RK4_STEPS, Method::MAX_RK4_STEPS] {
            assert_eq!(
                Method::parse("rk4", Some(steps), None),
                Ok(Method::Rk4 { steps })
            );
        }
        for tol in [Method::MIN_TOL, Method::MAX_TOL] {
            assert_eq!(
                Method::parse("adaptive", None, Some(tol)),
                Ok(Method::Adaptive { tol })
            );
        }
        let range = "allowed range is [100, 5000]";
        for steps in [Method::MIN_RK4_STEPS - 1, Method::MAX_RK4_STEPS + 1] {
            let e = Method::parse("rk4", Some(steps), None).unwrap_err();
            assert!(e.to_string().contains(range), "{e}");
        }
        for tol in [2e-5, 1e-3, 1e-16] {
            let e = Method::parse("adaptive", None, Some(tol)).unwrap_err();
            assert!(
                e.to_string().contains("allowed range is [1e-15, 1e-5]"),
                "{e}"
            );
        }
        // Just below the kink (0.98866): ligand-limited at the contact, receptor-limited
        // before the shielding front.
        let p = Params::default().with(ParamName::RhoL, 0.988);
        let (x, _) = solved(p);
        let shooting = Shooting::new(
            p,
            Method::parse("rk4", Some(Method::MAX_RK4_STEPS), None).unwrap(),
        );
        let shot = shooting.shoot(&x, false).unwrap();
        assert!(shot.stats.switches >= 1 && shot.stats.steps > Method::MAX_RK4_STEPS);
        assert!(
            shot.residual.iter().all(|r| r.abs() < 1e-9),
            "{:?}",
            shot.residual
        );
    }

    /// Replaying a shot's own adaptive grid reproduces its residual to rounding, so a
    /// frozen problem may take the adaptive residual at its own point, and a Jacobian
    /// without a frozen grid the adaptive shot's residual as its base. (The grid is kept
    /// as fractions of the interval, so replayed nodes sit a few ulps off the adaptive
    /// ones: residuals built from angles of order π agree to some tens of ulps.)
    #[test]
    fn replaying_its_own_grid_reproduces_an_adaptive_shot() {
        let p = Params::default().with(ParamName::Gamma, 2.0 * PI * 1e-4);
        for rho_l in [0.3, 1.0, 2.0] {
            let (x, shooting) = solved(p.with(ParamName::RhoL, rho_l));
            let adaptive = shooting.shoot(&x, false).unwrap();
            let replayed = shooting
                .shoot_with(&x, Discretisation::Replay(&adaptive.grid), false)
                .unwrap();
            for i in 0..UNKNOWNS {
                let d = (adaptive.residual[i] - replayed.residual[i]).abs();
                assert!(d < 1e-13, "rho_l = {rho_l}, residual {i} differs by {d:e}");
            }
        }
    }

    /// The columns that integrate nothing (the cap's unknowns against the base's bottom
    /// end, φ_s by the bottom state's rate at the end) against forward differences of
    /// whole shots replaying the same grid: they agree to the differences' own rounding.
    #[test]
    fn the_columns_that_skip_the_integration_match_whole_shots() {
        let (x, shooting) = solved(
            Params::default()
                .with(ParamName::Gamma, 2.0 * PI * 1e-4)
                .with(ParamName::RhoL, 0.5),
        );
        let base = shooting
            .shoot_with(&x, Discretisation::Integrated, false)
            .unwrap();
        let jac = shooting
            .jacobian_adapted(&x, &[], &base.grid, &base.end())
            .unwrap();
        let free = (0..UNKNOWNS).filter(|j| !INTEGRATED_UNKNOWNS.contains(j));
        columns_match_replayed_shots(&shooting, &x, &base, &jac, free);
    }

    /// At the free sphere the Jacobian integrates its parameter column alone: the bottom
    /// columns difference closed-form caps (a point contact without binding is one for
    /// any λ_B, ρ̄_B and pressure), the δ column is zero, and the columns agree with
    /// forward differences of integrated shots on the base's grid.
    #[test]
    fn at_the_free_sphere_the_jacobian_integrates_only_its_parameter_column() {
        let p = Params::default()
            .with(ParamName::Gamma, 2.0 * PI * 1e-4)
            .with(ParamName::RhoL, 0.0);
        let x = Unknowns::free_sphere(&p);
        let path = |q: f64| p.with(ParamName::RhoL, q);
        // Integrations measured where they are made, by a tally: the free sphere's shot
        // integrates nothing (two closed-form caps), and its Jacobian its integrated base
        // and the parameter's column alone.
        let measured = |p: Params, x: &Unknowns, jacobian: bool| {
            let tally = Tally::new();
            let shooting = Shooting::counted(p, Method::default(), &tally);
            if jacobian {
                let path = |q: f64| p.with(ParamName::RhoL, q);
                shooting.jacobian(x, &[(p.rho_l, &path)]).unwrap();
            } else {
                shooting.shoot(x, false).unwrap();
            }
            tally.integrations()
        };
        assert_eq!(measured(p, &x, false), 0);
        assert_eq!(measured(p, &x, true), 1 + 1);
        // With a contact every integrated column integrates; a point contact with binding
        // skips its zero δ column only.
        let (bound, bound_shooting) = solved(p.with(ParamName::RhoL, 0.5));
        assert_eq!(measured(bound_shooting.params, &bound, false), 1);
        assert_eq!(measured(bound_shooting.params, &bound, true), 1 + 5);
        let point = Unknowns::free_sphere(&bound_shooting.params);
        assert_eq!(measured(bound_shooting.params, &point, true), 1 + 4);
        let shooting = Shooting::new(p, Method::default());
        let (base, jac) = shooting.jacobian(&x, &[(0.0, &path)]).unwrap();
        assert!(jac
            .column(Unknowns::CONTACT_ANGLE)
            .iter()
            .all(|&v| v == 0.0));
        let bottom = [
            Unknowns::STRETCH_BOTTOM,
            Unknowns::DENSITY_BOTTOM,
            Unknowns::PRESSURE_KM,
        ];
        columns_match_replayed_shots(&shooting, &x, &base, &jac, bottom.into_iter());
    }

    /// Each of `columns` of `jac` at `x` against forward differences of whole shots
    /// replaying `base`'s grid: they agree to the differences' own rounding.
    fn columns_match_replayed_shots(
        shooting: &Shooting,
        x: &Unknowns,
        base: &Shot,
        jac: &DMatrix<f64>,
        columns: impl Iterator<Item = usize>,
    ) {
        let xa = x.to_array();
        for j in columns {
            let step = fd_step(xa[j]);
            let mut moved = xa;
            moved[j] += step;
            let shot = shooting
                .shoot_with(
                    &Unknowns::from_slice(&moved),
                    Discretisation::Replay(&base.grid),
                    false,
                )
                .unwrap();
            let scale = (0..UNKNOWNS)
                .map(|i| jac[(i, j)].abs())
                .fold(1e-3, f64::max);
            for i in 0..UNKNOWNS {
                let whole = (shot.residual[i] - base.residual[i]) / step;
                assert!(
                    (whole - jac[(i, j)]).abs() < 1e-6 * scale,
                    "J[{i},{j}]: {} from the Jacobian, {whole} from whole shots",
                    jac[(i, j)]
                );
            }
        }
    }

    /// The forward-difference Jacobian on the replayed grid against central differences
    /// with a larger step on independently adapted grids (tight tolerance): they agree to
    /// the forward difference's O(√ε) accuracy, column by column.
    #[test]
    fn replayed_forward_jacobian_matches_central_differences() {
        let p = Params::default().with(ParamName::Gamma, 2.0 * PI * 1e-4);
        let s = crate::cell::solve(
            &p,
            &crate::cell::solve::sphere_guess(&p),
            &Default::default(),
        )
        .unwrap();
        let x = s.unknowns;
        let shooting = Shooting::new(p, Method::Adaptive { tol: 1e-13 });
        let (_, jac) = shooting.jacobian(&x, &[]).unwrap();
        let xa = x.to_array();
        for j in 0..UNKNOWNS {
            let h = 1e-5 * xa[j].abs().max(1e-2);
            let at = |d: f64| {
                let mut xp = xa;
                xp[j] += d;
                shooting
                    .shoot(&Unknowns::from_slice(&xp), false)
                    .unwrap()
                    .residual
            };
            let (plus, minus) = (at(h), at(-h));
            let scale = (0..UNKNOWNS)
                .map(|i| jac[(i, j)].abs())
                .fold(1e-3, f64::max);
            for i in 0..UNKNOWNS {
                let central = (plus[i] - minus[i]) / (2.0 * h);
                assert!(
                    (central - jac[(i, j)]).abs() < 1e-5 * scale,
                    "J[{i},{j}]: forward {} vs central {central}",
                    jac[(i, j)]
                );
            }
        }
    }
}

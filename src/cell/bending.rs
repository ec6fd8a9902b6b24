//! The adhesion problem with bending stiffness (MODEL.md §11) as a multiple-shooting
//! problem, and the path to its first solution from the fluid model's.
//!
//! **Unknowns** (10 + 7 per interior node): λ_B, ρ̄_B, h̄_T, λ_T, ρ̄_T, φ_c, P0 p̄_f, φ_s,
//! C_T and G_c, then the seven matched states (ū, h̄, λ, τ, ρ̄, C, G) at every interior
//! node. The free membrane [φ₀, φ_c] is cut into pieces: `top` pieces between equal
//! fractions of φ_s (shielded; the first from φ₀) and `bottom` equal pieces of
//! [φ_s, φ_c], so the shielding front is a node and the right-hand side's jump there
//! falls between pieces. φ₀ is the top pole's series start ([`TopPole::start`]).
//!
//! **Residuals**: each piece's end state minus the next node's (the last piece's: the
//! contact edge, [`edge_state`]), G's weighted by ℓ (G ~ C/ℓ in the layer); the volume
//! and the receptor number; τ = π/2 at the node φ_s.
//!
//! **Why pieces.** The linearised shape equation has modes growing as exp(s̄/ℓ), with
//! ℓ = √(κ̄_b/σ̄): over a shot of arclength L a perturbation grows by exp(L/ℓ), and two
//! segments stall at a residual of 1e-9 at κ̄_b = 1e-3 (MODEL.md §11). Pieces of at most [`PIECE_LENGTHS`] ℓ of
//! arclength keep every shot's growth below exp(2).
//!
//! **The first solution** ([`solve_from_fluid`]): the fluid solution at the same groups,
//! with C from its Laplace law, solves the bending problem nearly, but with the fluid
//! edge's curvature C_out = r̄₀ P0 p̄_c/σ̄ instead of the obstacle problem's C = 0. So the
//! edge curvature C_e is a homotopy: solved first at C_e = C_out, then stepped to 0
//! (halving a step that fails). Every member of the homotopy keeps the force balance.

use crate::cell::observables::{BendingTerms, Observables, ProfileRow, Violation};
use crate::cell::shooting::Method;
use crate::cell::solve::Solution;
use crate::model::bending::{bidx, edge_state, BendingMembrane, TopPole, BENDING_DIM, MATCHED};
use crate::model::binding::{binding_force, Supply};
use crate::model::membrane::{hoop_stretch, Dilation};
use crate::model::{Groups, Params};
use crate::numerics;
use crate::numerics::newton::{self, NewtonSettings, SquareSystem};
use crate::numerics::ode::{integrate_at_most, Segment, Stepping, Tolerances};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;
use std::sync::{RwLock, RwLockReadGuard};

/// Index of λ_B among the unknowns.
pub const STRETCH_BOTTOM: usize = 0;
/// Index of ρ̄_B.
pub const DENSITY_BOTTOM: usize = 1;
/// Index of h̄_T.
pub const HEIGHT_TOP: usize = 2;
/// Index of λ_T.
pub const STRETCH_TOP: usize = 3;
/// Index of ρ̄_T.
pub const DENSITY_TOP: usize = 4;
/// Index of φ_c, the contact edge.
pub const CONTACT_FRONT: usize = 5;
/// Index of P0 p̄_f.
pub const PRESSURE_KM: usize = 6;
/// Index of φ_s, the shielding front.
pub const SHIELDING_FRONT: usize = 7;
/// Index of C_T, the curvature at the top pole.
pub const CURVATURE_TOP: usize = 8;
/// Index of G_c = dC/ds̄ at the contact edge.
pub const EDGE_RATE: usize = 9;
/// The unknowns besides the nodes'.
pub const GLOBALS: usize = 10;

/// The unknowns' names, in words: the globals, then a node's state (for all of its
/// seven).
pub const UNKNOWN_NAMES: [&str; GLOBALS + 1] = [
    "the stretch at the bottom lambda_B",
    "the receptor density on the contact rho_B",
    "the height h_T",
    "the stretch at the top lambda_T",
    "the receptor density at the top rho_T",
    "the contact edge phi_c",
    "the fluid pressure P0 p_f",
    "the shielding front phi_s",
    "the curvature at the top C_T",
    "the curvature rate at the edge G_c",
    "a matching node's state",
];

/// The name of unknown `i` (see [`UNKNOWN_NAMES`]).
pub fn unknown_name(i: usize) -> &'static str {
    UNKNOWN_NAMES[i.min(GLOBALS)]
}

/// The longest piece, in boundary-layer widths ℓ of arclength.
pub const PIECE_LENGTHS: f64 = 2.0;
/// The most pieces a problem may have: below the κ̄_b that needs more, the layer is not
/// resolved and the solve says so.
pub const MAX_PIECES: usize = 400;
/// The series start's distance from the top pole, in ℓ of arclength (at most 1e-3): its
/// first neglected term is about (s̄₀/ℓ)⁴/600 of the bending mode's size there.
const START_IN_LAYERS: f64 = 0.02;

/// How the free membrane is cut: the series start φ₀ and the numbers of pieces above and
/// below the shielding front.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Layout {
    /// φ₀, where the top pole's series hands over to the integration.
    pub start: f64,
    /// Pieces of [φ₀, φ_s].
    pub top: usize,
    /// Pieces of [φ_s, φ_c].
    pub bottom: usize,
}

impl Layout {
    /// All pieces.
    pub fn pieces(&self) -> usize {
        self.top + self.bottom
    }
    /// The number of unknowns (and residuals).
    pub fn dim(&self) -> usize {
        GLOBALS + MATCHED * (self.pieces() - 1)
    }
    /// Piece `i`'s interval in φ at these fronts.
    pub fn interval(&self, i: usize, shielding_front: f64, contact_front: f64) -> (f64, f64) {
        if i < self.top {
            // Nodes at equal fractions of φ_s, wherever the series start is: moving the
            // start moves the first piece's beginning alone.
            let w = shielding_front / self.top as f64;
            let b = if i + 1 == self.top {
                shielding_front
            } else {
                w * (i + 1) as f64
            };
            (if i == 0 { self.start } else { w * i as f64 }, b)
        } else {
            let j = i - self.top;
            let w = (contact_front - shielding_front) / self.bottom as f64;
            let b = if j + 1 == self.bottom {
                contact_front
            } else {
                shielding_front + w * (j + 1) as f64
            };
            (shielding_front + w * j as f64, b)
        }
    }
}

/// Why a bending solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct BendingError(pub String);

/// The bending problem at fixed groups, κ̄_b and edge curvature, on a layout.
pub struct BendingProblem {
    /// The seven groups.
    pub params: Params,
    groups: Groups<f64>,
    /// κ̄_b > 0.
    pub kappa_b: f64,
    /// C at the contact edge: 0 for the obstacle problem, another value along the
    /// homotopy from the fluid solution.
    pub edge_curvature: f64,
    /// The pieces.
    pub layout: Layout,
    /// ℓ, the weight of G's residuals.
    pub layer: f64,
    /// The integrator's tolerance.
    pub tol: f64,
    /// Step grids of the pieces, frozen for a Newton round (`None`: adaptive).
    grids: RwLock<Option<Vec<Vec<f64>>>>,
    /// Classical RK4 with this many equal steps on every piece instead of the adaptive
    /// method (for the order of accuracy, `accuracy`); `None`: adaptive at `tol`.
    pub rk4_steps: Option<usize>,
}

impl BendingProblem {
    /// The problem; `layer` is ℓ (the weight of G's residuals).
    pub fn new(
        params: Params,
        kappa_b: f64,
        edge_curvature: f64,
        layout: Layout,
        layer: f64,
        tol: f64,
    ) -> Self {
        BendingProblem {
            groups: params.groups(),
            params,
            kappa_b,
            edge_curvature,
            layout,
            layer,
            tol,
            grids: RwLock::new(None),
            rk4_steps: None,
        }
    }

    /// The problem integrated by RK4 with `steps` equal steps on every piece.
    pub fn with_rk4(mut self, steps: usize) -> Self {
        self.rk4_steps = Some(steps);
        self
    }

    /// Integration steps over all pieces on the grids the last
    /// [`BendingProblem::adapt`] froze (RK4: its steps on every piece).
    pub fn steps(&self) -> usize {
        match self.rk4_steps {
            Some(n) => n * self.layout.pieces(),
            None => self
                .frozen()
                .as_ref()
                .map_or(0, |g| g.iter().map(Vec::len).sum()),
        }
    }

    /// The frozen grids (a poisoned lock still holds them: grids are replaced whole).
    fn frozen(&self) -> RwLockReadGuard<'_, Option<Vec<Vec<f64>>>> {
        self.grids.read().unwrap_or_else(|e| e.into_inner())
    }

    /// The grids frozen by the last [`BendingProblem::adapt`] (`None`: none).
    pub fn grids(&self) -> Option<Vec<Vec<f64>>> {
        self.frozen().clone()
    }

    /// Freeze these grids (one per piece), or none.
    pub fn set_grids(&self, grids: Option<Vec<Vec<f64>>>) {
        *self.grids.write().unwrap_or_else(|e| e.into_inner()) = grids;
    }

    fn tolerances(&self) -> Tolerances {
        Tolerances {
            rtol: self.tol,
            atol: self.tol,
        }
    }

    /// The seven matched states at interior node `j` (the start of piece j + 1).
    fn node(x: &DVector<f64>, j: usize) -> [f64; MATCHED] {
        std::array::from_fn(|k| x[GLOBALS + MATCHED * j + k])
    }

    /// The contact edge's matched state at `x`.
    /// ū_c and ℓ at `x`, in closed form (the edge's state, σ̄ at the top pole).
    pub fn contact_and_layer(&self, x: &DVector<f64>) -> (f64, f64) {
        let g = &self.groups;
        let tension =
            Dilation::new(g.zeta, x[STRETCH_TOP], x[STRETCH_TOP], x[DENSITY_TOP]).tension();
        (self.edge(x)[bidx::RADIUS], (self.kappa_b / tension).sqrt())
    }

    fn edge(&self, x: &DVector<f64>) -> [f64; MATCHED] {
        edge_state(
            &self.groups,
            x[STRETCH_BOTTOM],
            x[DENSITY_BOTTOM],
            x[CONTACT_FRONT],
            self.edge_curvature,
            x[EDGE_RATE],
        )
    }

    /// Piece `i`'s membrane, start state and interval at `x`.
    fn piece_start(
        &self,
        x: &DVector<f64>,
        i: usize,
    ) -> (BendingMembrane, [f64; BENDING_DIM], (f64, f64)) {
        let membrane = BendingMembrane {
            groups: self.groups,
            kappa_b: self.kappa_b,
            pressure_km: x[PRESSURE_KM],
            shielded: i < self.layout.top,
        };
        let interval = self
            .layout
            .interval(i, x[SHIELDING_FRONT], x[CONTACT_FRONT]);
        let y0 = if i == 0 {
            TopPole {
                height: x[HEIGHT_TOP],
                stretch: x[STRETCH_TOP],
                density: x[DENSITY_TOP],
                curvature: x[CURVATURE_TOP],
            }
            .start(
                &self.groups,
                self.kappa_b,
                x[PRESSURE_KM],
                self.layout.start,
            )
        } else {
            let node = Self::node(x, i - 1);
            std::array::from_fn(|k| if k < MATCHED { node[k] } else { 0.0 })
        };
        (membrane, y0, interval)
    }

    /// Integrate piece `i` at `x`: on its frozen grid where one is set, adaptively
    /// otherwise.
    fn piece(
        &self,
        x: &DVector<f64>,
        i: usize,
        grid: Option<&[f64]>,
        keep: bool,
    ) -> Result<Segment<BENDING_DIM, Supply>, BendingError> {
        let (membrane, y0, (a, b)) = self.piece_start(x, i);
        if !(a < b) {
            return Err(BendingError(format!(
                "piece {i} is empty: φ from {a} to {b} (the fronts crossed)"
            )));
        }
        if y0.iter().any(|v| !v.is_finite()) {
            return Err(BendingError(format!(
                "piece {i} starts from a non-finite state"
            )));
        }
        let mode = if membrane.shielded {
            Supply::ReceptorLimited
        } else {
            Supply::at(y0[bidx::DENSITY], self.groups.rho_l)
        };
        let stepping = match (self.rk4_steps, grid) {
            (Some(steps), _) => Stepping::Rk4 { steps },
            (None, Some(g)) => Stepping::Replay(g, self.tolerances()),
            (None, None) => Stepping::Adaptive(self.tolerances()),
        };
        integrate_at_most(&membrane, mode, a, y0, b, stepping, keep, PIECE_STEPS)
            .map_err(|e| BendingError(format!("piece {i}: {e}")))
    }

    /// Every piece's end state at `x` (on the frozen grids where set).
    fn ends(&self, x: &DVector<f64>) -> Result<Vec<[f64; BENDING_DIM]>, BendingError> {
        let grids = self.frozen();
        (0..self.layout.pieces())
            .into_par_iter()
            .map(|i| {
                let grid = grids.as_ref().map(|g| g[i].as_slice());
                self.piece(x, i, grid, false).map(|s| s.end)
            })
            .collect()
    }

    /// Adapt every piece's grid at `x` and freeze them; the adaptive residual there.
    pub fn adapt(&self, x: &DVector<f64>) -> Result<DVector<f64>, BendingError> {
        self.adapted(x).map(|a| a.residual)
    }

    /// [`BendingProblem::adapt`], keeping the pieces' adaptive end states too (a
    /// solution's observables are sums of their quadratures).
    pub fn adapted(&self, x: &DVector<f64>) -> Result<Adapted, BendingError> {
        self.set_grids(None);
        let segments: Vec<Segment<BENDING_DIM, Supply>> = (0..self.layout.pieces())
            .into_par_iter()
            .map(|i| self.piece(x, i, None, false))
            .collect::<Result<_, _>>()?;
        let ends: Vec<_> = segments.iter().map(|s| s.end).collect();
        self.set_grids(Some(segments.into_iter().map(|s| s.grid).collect()));
        Ok(Adapted {
            residual: self.assemble(x, &ends),
            ends,
        })
    }

    /// The residual from the pieces' ends.
    fn assemble(&self, x: &DVector<f64>, ends: &[[f64; BENDING_DIM]]) -> DVector<f64> {
        let pieces = self.layout.pieces();
        let mut r = DVector::zeros(self.layout.dim());
        let weight = |k: usize| {
            if k == bidx::CURVATURE_RATE {
                self.layer
            } else {
                1.0
            }
        };
        for (i, end) in ends.iter().enumerate() {
            let target = if i + 1 < pieces {
                Self::node(x, i)
            } else {
                self.edge(x)
            };
            for k in 0..MATCHED {
                r[MATCHED * i + k] = (end[k] - target[k]) * weight(k);
            }
        }
        let m = MATCHED * pieces;
        let volume: f64 = ends.iter().map(|e| e[bidx::VOLUME]).sum();
        let u_c = self.edge(x)[bidx::RADIUS];
        let receptors: f64 =
            ends.iter().map(|e| e[bidx::RECEPTORS]).sum::<f64>() + x[DENSITY_BOTTOM] * u_c * u_c;
        r[m] = volume / (PI / 6.0) - 1.0;
        r[m + 1] = receptors - 1.0;
        r[m + 2] = Self::node(x, self.layout.top - 1)[bidx::ANGLE] - 0.5 * PI;
        r
    }

    /// Which pieces unknown `k` moves.
    fn moved_by(&self, k: usize) -> std::ops::Range<usize> {
        let pieces = self.layout.pieces();
        match k {
            STRETCH_BOTTOM | DENSITY_BOTTOM | EDGE_RATE => 0..0,
            HEIGHT_TOP | STRETCH_TOP | DENSITY_TOP | CURVATURE_TOP => 0..1,
            CONTACT_FRONT => self.layout.top..pieces,
            PRESSURE_KM | SHIELDING_FRONT => 0..pieces,
            node => {
                let j = (node - GLOBALS) / MATCHED;
                j + 1..j + 2
            }
        }
    }
}

impl SquareSystem for BendingProblem {
    fn residual(&self, x: &DVector<f64>) -> numerics::Result<DVector<f64>> {
        let ends = self.ends(x).map_err(numerics::problem::evaluation)?;
        Ok(self.assemble(x, &ends))
    }

    /// Forward differences, integrating only the pieces each unknown moves (on the
    /// frozen grids: the replayed map is smooth).
    fn jacobian(&self, x: &DVector<f64>) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        let ends = self.ends(x).map_err(numerics::problem::evaluation)?;
        let base = self.assemble(x, &ends);
        let n = self.layout.dim();
        let grids = self.frozen();
        let columns: Vec<Result<DVector<f64>, BendingError>> = (0..n)
            .into_par_iter()
            .map(|k| {
                let h = f64::EPSILON.sqrt() * x[k].abs().max(1.0);
                let mut moved = x.clone();
                moved[k] += h;
                let mut moved_ends = ends.clone();
                for i in self.moved_by(k) {
                    let grid = grids.as_ref().map(|g| g[i].as_slice());
                    moved_ends[i] = self.piece(&moved, i, grid, false)?.end;
                }
                Ok((self.assemble(&moved, &moved_ends) - &base) / h)
            })
            .collect();
        let mut jac = DMatrix::zeros(n, n);
        for (k, column) in columns.into_iter().enumerate() {
            jac.set_column(k, &column.map_err(numerics::problem::evaluation)?);
        }
        Ok((base, jac))
    }
}

/// The most adaptive steps one piece may take: a piece of at most two layer widths
/// needs some tens at tol 1e-10; a guess far off that needs thousands is refused fast.
const PIECE_STEPS: usize = 5_000;

/// Newton iterations per phase of a bending solve.
const NEWTON_ITERATIONS: u64 = 20;

/// Consecutive halvings of a continuation's step before it gives up.
const MAX_HALVINGS: usize = 6;

/// The smallest step of the edge curvature's homotopy, relative to where it starts.
const MIN_HOMOTOPY_STEP: f64 = 1e-3;

/// A point's adaptive evaluation: the residual and every piece's end state.
#[derive(Debug, Clone)]
pub struct Adapted {
    /// The residual on the adapted grids.
    pub residual: DVector<f64>,
    /// Every piece's end state (membrane states and quadratures) there.
    pub ends: Vec<[f64; BENDING_DIM]>,
}

/// Newton solves on frozen grids before the adaptive residual is judged.
const ROUNDS: usize = 4;

/// Solve the problem from `x0`: Newton on the grids adapted at the round's start, until
/// the adaptive residual meets `tol`. The solution, its adaptive evaluation and the
/// Newton iterations.
pub fn solve_problem(
    problem: &BendingProblem,
    x0: DVector<f64>,
    tol: f64,
) -> Result<(DVector<f64>, Adapted, u64), BendingError> {
    // A step of a homotopy or a continuation that does not converge quickly is better
    // shortened: few iterations, no trust region.
    let settings = NewtonSettings::corrector()
        .to_builder()
        .max_iters(NEWTON_ITERATIONS)
        .build()
        .expect("valid settings")
        .with_tol(0.5 * tol);
    let mut x = x0;
    let mut iterations = 0;
    for _ in 0..ROUNDS {
        let adaptive = problem.adapted(&x)?;
        if adaptive.residual.amax() <= tol {
            return Ok((x, adaptive, iterations));
        }
        let report = newton::solve(problem, x.clone(), &settings);
        iterations += report.iterations;
        if !report.converged {
            return Err(BendingError(format!(
                "the bending solve did not converge: residual {:.2e} ({})",
                report.residual_inf, report.stop_reason
            )));
        }
        x = report.x;
    }
    let adaptive = problem.adapted(&x)?;
    if adaptive.residual.amax() <= tol {
        Ok((x, adaptive, iterations))
    } else {
        Err(BendingError(format!(
            "the bending solve's adaptive residual stayed at {:.2e} (tolerance {tol:e})",
            adaptive.residual.amax()
        )))
    }
}

/// What a solution with bending needs to be taken up again at known groups (a map row
/// from its column's mark): its unknowns on its layout.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct BendingStart {
    /// The unknowns.
    pub unknowns: Vec<f64>,
    /// The pieces they are on.
    pub layout: Layout,
}

impl BendingStart {
    /// The solution at `params` from these unknowns, judged at `tol` (where they solve
    /// the problem there; else the reason).
    pub fn solution(&self, params: &Params, tol: f64) -> Result<BendingSolution, BendingError> {
        let x = DVector::from_vec(self.unknowns.clone());
        let probe = BendingProblem::new(*params, params.kappa_b, 0.0, self.layout, 1.0, tol);
        let (_, layer) = probe.contact_and_layer(&x);
        let problem = BendingProblem::new(*params, params.kappa_b, 0.0, self.layout, layer, tol);
        let (x, adapted, iterations) = solve_problem(&problem, x, tol)?;
        BendingSolution::of(&problem, x, &adapted, iterations)
    }
}

/// A solution with bending, its observables and identities.
#[derive(Debug, Clone, Serialize)]
pub struct BendingSolution {
    /// The groups.
    #[serde(skip)]
    pub params: Params,
    /// κ̄_b.
    pub kappa_b: f64,
    /// The pieces.
    pub layout: Layout,
    /// The unknowns.
    #[serde(skip)]
    pub unknowns: DVector<f64>,
    /// Observables and identities, as the fluid model's (its names, its force balance
    /// error in F̄_ad's units), with the bending terms.
    pub observables: Observables,
    /// Newton iterations, the homotopy's included.
    pub newton_iterations: u64,
}

impl BendingSolution {
    /// The solution `x` of `problem` (its adaptive evaluation `adapted`), with its
    /// observables.
    pub fn of(
        problem: &BendingProblem,
        x: DVector<f64>,
        adapted: &Adapted,
        iterations: u64,
    ) -> Result<Self, BendingError> {
        let p = &problem.params;
        let g = &problem.groups;
        let p0 = p.p0();
        let Adapted { residual, ends } = adapted;
        let edge = problem.edge(&x);
        let u_c = edge[bidx::RADIUS];
        let contact_binding = binding_force(g.kappa, g.h0, 0.0, x[DENSITY_BOTTOM].min(g.rho_l));
        let p_f = x[PRESSURE_KM] / p0;
        let p_c = p_f + g.gamma * contact_binding / p0;
        let edge_reaction = -problem.kappa_b * x[EDGE_RATE];
        let f_ad = p_c * PI * u_c * u_c + 2.0 * PI * u_c * edge_reaction / (g.r0 * p0);
        let f_ad_km = f_ad * p0;
        let binding: f64 = ends.iter().map(|e| e[bidx::BINDING]).sum::<f64>()
            + g.gamma * contact_binding * PI * u_c * u_c;
        let volume: f64 = ends.iter().map(|e| e[bidx::VOLUME]).sum();
        let receptors: f64 =
            ends.iter().map(|e| e[bidx::RECEPTORS]).sum::<f64>() + x[DENSITY_BOTTOM] * u_c * u_c;
        let tension =
            Dilation::new(g.zeta, x[STRETCH_TOP], x[STRETCH_TOP], x[DENSITY_TOP]).tension();
        // σ̄ is a first integral: its spread over the pieces' ends (the nodes and the edge).
        let tension_at = |phi: f64, y: &[f64; BENDING_DIM]| {
            let hoop = hoop_stretch(g.r0, y[bidx::RADIUS], phi.sin());
            Dilation::new(g.zeta, y[bidx::STRETCH], hoop, y[bidx::DENSITY]).tension()
        };
        let tension_spread = ends
            .iter()
            .enumerate()
            .map(|(i, end)| {
                let (_, phi) = problem
                    .layout
                    .interval(i, x[SHIELDING_FRONT], x[CONTACT_FRONT]);
                (tension_at(phi, end) - tension).abs()
            })
            .fold(0.0, f64::max);
        Ok(BendingSolution {
            params: *p,
            kappa_b: problem.kappa_b,
            layout: problem.layout,
            observables: Observables {
                f_ad,
                f_ad_km,
                p_f,
                p_c,
                p_m: tension,
                height: x[HEIGHT_TOP],
                u_c,
                phi_c: x[CONTACT_FRONT],
                phi_s: x[SHIELDING_FRONT],
                rho_b: x[DENSITY_BOTTOM],
                rho_t: x[DENSITY_TOP],
                lambda_b: x[STRETCH_BOTTOM],
                lambda_t: x[STRETCH_TOP],
                residual: residual.amax(),
                // In F̄_ad's units, as the fluid model's.
                force_balance_error: (f_ad_km - binding).abs() / p0,
                volume_error: (volume / (PI / 6.0) - 1.0).abs(),
                receptor_error: (receptors - 1.0).abs(),
                tension_spread,
                bending: Some(BendingTerms {
                    edge_reaction,
                    edge_curvature_rate: x[EDGE_RATE],
                    top_curvature: x[CURVATURE_TOP],
                    bending_energy: ends.iter().map(|e| e[bidx::ENERGY]).sum(),
                    boundary_layer: (problem.kappa_b / tension).sqrt(),
                }),
            },
            unknowns: x,
            newton_iterations: iterations,
        })
    }

    /// What takes this solution up again ([`BendingStart`]).
    pub fn start(&self) -> BendingStart {
        BendingStart {
            unknowns: self.unknowns.as_slice().to_vec(),
            layout: self.layout,
        }
    }

    /// What only bending has: the line reaction, the curvatures, the energy, ℓ.
    pub fn terms(&self) -> BendingTerms {
        self.observables
            .bending
            .expect("a bending solution's observables have bending terms")
    }

    /// The solution's estimated error, as the fluid model's
    /// ([`Observables::estimated_error`]).
    pub fn estimated_error(&self) -> f64 {
        self.observables.estimated_error(self.params.p0())
    }

    /// The bound its estimated error meets at the integrator's tolerance `tol`, as the
    /// fluid model's ([`Method::identity_bound`]).
    pub fn error_bound(tol: f64) -> f64 {
        Method::Adaptive { tol }.identity_bound()
    }

    /// The problem this solves (at C_e = 0), to re-integrate or continue from.
    pub fn problem(&self, tol: f64) -> BendingProblem {
        BendingProblem::new(
            self.params,
            self.kappa_b,
            0.0,
            self.layout,
            self.terms().boundary_layer,
            tol,
        )
    }

    /// The solution at `target` (κ̄_b > 0), continued from this one: the groups move
    /// linearly and κ̄_b geometrically, in steps halved where a solve fails and doubled
    /// after one that succeeds. Each step starts from the last solution interpolated onto
    /// the layout of its own κ̄_b.
    pub fn continue_to(&self, target: &Params, tol: f64) -> Result<BendingSolution, BendingError> {
        if !(target.kappa_b.is_finite() && target.kappa_b > 0.0) {
            return Err(BendingError(format!(
                "kappa_b = {}: a bending solve needs a finite kappa_b > 0",
                target.kappa_b
            )));
        }
        let from = self.params;
        let at = |t: f64| {
            let mut p = from;
            for name in crate::model::ParamName::ALL {
                let (a, b) = (from.get(name), target.get(name));
                p.set(name, if t >= 1.0 { b } else { a + t * (b - a) });
            }
            p.kappa_b = if t >= 1.0 {
                target.kappa_b
            } else {
                from.kappa_b * (target.kappa_b / from.kappa_b).powf(t)
            };
            p
        };
        let mut current = self.clone();
        let (mut t, mut dt) = (0.0f64, 1.0f64);
        let mut iterations = self.newton_iterations;
        let mut failures = 0;
        while t < 1.0 {
            let next = (t + dt).min(1.0);
            match current.step_to(&at(next), tol) {
                Ok(s) => {
                    iterations += s.newton_iterations;
                    (current, t, failures) = (s, next, 0);
                    dt *= 2.0;
                }
                Err(e) => {
                    dt /= 2.0;
                    failures += 1;
                    if failures > MAX_HALVINGS || dt < MIN_HOMOTOPY_STEP {
                        let o = &current.observables;
                        return Err(BendingError(format!(
                            "the continuation to {target} stalled at {}, where the contact \
                             radius is {:.3e} (boundary layer {:.3e}): {e}",
                            current.params,
                            o.u_c,
                            current.terms().boundary_layer
                        )));
                    }
                }
            }
        }
        current.newton_iterations = iterations;
        Ok(current)
    }

    /// One solve at `params` from this solution, interpolated onto the layout for the
    /// boundary layer there.
    fn step_to(&self, params: &Params, tol: f64) -> Result<BendingSolution, BendingError> {
        let layer = (params.kappa_b / self.observables.p_m).sqrt();
        self.step_on(params, layer, tol)
    }

    /// This solution solved again on the layout for a boundary layer of width `layer`
    /// (a branch going towards a thinner layer lays its pieces out for the thinnest).
    pub fn on_layer(&self, layer: f64, tol: f64) -> Result<BendingSolution, BendingError> {
        self.step_on(&self.params, layer, tol)
    }

    /// One solve at `params` from this solution, interpolated onto the layout for a
    /// boundary layer of width `layer`.
    fn step_on(
        &self,
        params: &Params,
        layer: f64,
        tol: f64,
    ) -> Result<BendingSolution, BendingError> {
        let g: Groups<f64> = params.groups();
        let rows = self.profile(tol)?;
        let samples = Samples::of(
            rows.iter()
                .map(|r| (&r.membrane, r.curvature, r.curvature_rate)),
        );
        let x = &self.unknowns;
        let layout = samples.layout(
            g.r0,
            (x[SHIELDING_FRONT], x[CONTACT_FRONT]),
            layer,
            x[STRETCH_TOP],
        )?;
        let mut globals: [f64; GLOBALS] = std::array::from_fn(|k| x[k]);
        // G_c goes as κ̄_b^(−1/2) (the layer's width).
        globals[EDGE_RATE] *= (self.kappa_b / params.kappa_b).sqrt();
        let guess = samples.unknowns(layout, globals);
        let problem = BendingProblem::new(*params, params.kappa_b, 0.0, layout, layer, tol);
        let (x, adapted, iterations) = solve_problem(&problem, guess, tol)?;
        BendingSolution::of(&problem, x, &adapted, iterations)
    }

    /// The validity conditions of MODEL.md §7 with the edge reaction of §11, judged on
    /// `rows` (this solution's profile), and the identities against the bound of the
    /// adaptive method at `tol`.
    pub fn violations(&self, rows: &[BendingRow], tol: f64) -> Vec<Violation> {
        let o = &self.observables;
        let zeta = self.params.zeta;
        // Next to the edge h̄ rises as the cube of the distance (C = 0 there): a row a
        // rounding error below the substrate is not a violation.
        let floor = -tol;
        let free = rows.iter().map(|r| &r.membrane).filter(|r| r.phi < o.phi_c);
        let mut v = Vec::new();
        if !(o.p_m > 0.0) {
            v.push(Violation::TensionNotPositive);
        }
        if free.clone().any(|r| r.h < floor) {
            v.push(Violation::MembraneBelowSubstrate);
        }
        if free.clone().any(|r| r.u <= 0.0) {
            v.push(Violation::RadiusNotPositive);
        }
        if rows
            .iter()
            .any(|r| 1.0 - zeta * r.membrane.j_e * r.membrane.rho <= 0.0)
        {
            v.push(Violation::ReceptorDilationSaturated);
        }
        if o.phi_s >= o.phi_c {
            v.push(Violation::ShieldingFrontBelowContact);
        }
        if o.phi_c > PI {
            v.push(Violation::ContactBeyondPole);
        }
        if self.terms().edge_reaction < 0.0 {
            v.push(Violation::EdgeReactionNegative);
        }
        let bound = Method::Adaptive { tol }.identity_bound();
        let worst = [self.estimated_error(), o.volume_error, o.receptor_error]
            .into_iter()
            .fold(0.0, f64::max);
        if !(worst <= bound) {
            v.push(Violation::AccuracyNotMet);
        }
        v
    }

    /// The profile along φ, free membrane only (adaptive nodes of every piece).
    pub fn profile(&self, tol: f64) -> Result<Vec<BendingRow>, BendingError> {
        let problem = self.problem(tol);
        let x = &self.unknowns;
        let mut rows = Vec::new();
        // The binding force of the pieces before this one (the cap has none).
        let mut binding_before = 0.0;
        for i in 0..self.layout.pieces() {
            let (membrane, _, _) = problem.piece_start(x, i);
            let segment = problem.piece(x, i, None, true)?;
            let r0 = membrane.groups.r0;
            for node in segment.nodes.unwrap_or_default() {
                let l = membrane.local(node.mode, node.t, &node.y);
                let u = node.y[bidx::RADIUS];
                // The load carried across the parallel circle, integrated from the pole:
                // the pressure on the disc of radius ū less the binding force above it.
                let carried_load =
                    r0 * (binding_before + node.y[bidx::BINDING] - x[PRESSURE_KM] * PI * u * u);
                rows.push(BendingRow {
                    membrane: ProfileRow {
                        phi: node.t,
                        u,
                        h: node.y[bidx::HEIGHT],
                        lambda: node.y[bidx::STRETCH],
                        mu: l.hoop,
                        tau: node.y[bidx::ANGLE],
                        rho: node.y[bidx::DENSITY],
                        f_b: l.binding,
                        j: l.dilation.total,
                        j_sp: l.dilation.spontaneous,
                        j_e: l.dilation.elastic,
                    },
                    tension: l.tension,
                    curvature: node.y[bidx::CURVATURE],
                    c_s: l.meridional,
                    c_phi: l.circumferential,
                    curvature_rate: node.y[bidx::CURVATURE_RATE],
                    carried_force: membrane.carried_force(&l, &node.y),
                    carried_load,
                });
            }
            binding_before += segment.end[bidx::BINDING];
        }
        Ok(rows)
    }
}

/// One row of a bending profile: the fluid profile's columns, and bending's own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct BendingRow {
    /// φ, the state, f̄_b and the dilations, as a fluid profile has them.
    #[serde(flatten)]
    pub membrane: ProfileRow,
    /// σ̄ (uniform on a solution).
    pub tension: f64,
    /// C = c_s + c_φ.
    pub curvature: f64,
    /// c_s.
    pub c_s: f64,
    /// c_φ.
    pub c_phi: f64,
    /// G = dC/ds̄.
    pub curvature_rate: f64,
    /// The vertical force carried across the parallel circle, from the local state.
    pub carried_force: f64,
    /// The load it carries, integrated from the pole: they agree on a solution.
    pub carried_load: f64,
}

/// A membrane sampled along φ: the seven matched states at increasing φ (a fluid
/// profile with C and G from its Laplace law, or a bending profile), what a guess on
/// another layout is interpolated from.
struct Samples(Vec<(f64, [f64; MATCHED])>);

impl Samples {
    /// From a profile's rows with C and G beside each, at increasing φ (a φ repeated
    /// where two pieces meet, once).
    fn of<'a>(rows: impl Iterator<Item = (&'a ProfileRow, f64, f64)>) -> Samples {
        let mut samples = Samples(
            rows.map(|(r, c, g)| (r.phi, [r.u, r.h, r.lambda, r.tau, r.rho, c, g]))
                .collect(),
        );
        samples.0.dedup_by(|a, b| a.0 == b.0);
        samples
    }

    /// Linear interpolation at φ (clamped to the samples' range).
    fn at(&self, phi: f64) -> [f64; MATCHED] {
        let rows = &self.0;
        let k = rows.partition_point(|r| r.0 < phi).clamp(1, rows.len() - 1);
        let ((pa, a), (pb, b)) = (&rows[k - 1], &rows[k]);
        let w = if pb > pa {
            ((phi - pa) / (pb - pa)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        std::array::from_fn(|i| a[i] + w * (b[i] - a[i]))
    }

    /// The arclength between φ = `from` and `to`.
    fn arclength(&self, r0: f64, from: f64, to: f64) -> f64 {
        self.0
            .windows(2)
            .filter(|w| w[0].0 >= from && w[1].0 <= to)
            .map(|w| 0.5 * (w[0].1[bidx::STRETCH] + w[1].1[bidx::STRETCH]) / r0 * (w[1].0 - w[0].0))
            .sum()
    }

    /// The pieces for a boundary layer of width `layer` between these fronts: at most
    /// [`PIECE_LENGTHS`] ℓ of arclength each.
    fn layout(
        &self,
        r0: f64,
        fronts: (f64, f64),
        layer: f64,
        stretch_top: f64,
    ) -> Result<Layout, BendingError> {
        // Counted in floating point: a vanishing layer needs more pieces than a usize holds.
        let count = |length: f64| (length / (PIECE_LENGTHS * layer)).ceil().max(1.0);
        let (top, bottom) = (
            count(self.arclength(r0, 0.0, fronts.0)),
            count(self.arclength(r0, fronts.0, fronts.1)),
        );
        if !(top + bottom <= MAX_PIECES as f64) {
            return Err(BendingError(format!(
                "kappa_b too small to resolve: its boundary layer (width {layer:.2e}) needs {:.3e} pieces, more than {MAX_PIECES}",
                top + bottom
            )));
        }
        let (top, bottom) = (top as usize, bottom as usize);
        let start = (START_IN_LAYERS * layer).min(1e-3) * r0 / stretch_top;
        Ok(Layout { start, top, bottom })
    }

    /// The unknowns on `layout` with these globals (the nodes interpolated).
    fn unknowns(&self, layout: Layout, globals: [f64; GLOBALS]) -> DVector<f64> {
        let mut x = DVector::zeros(layout.dim());
        for (k, g) in globals.iter().enumerate() {
            x[k] = *g;
        }
        for i in 1..layout.pieces() {
            let (a, _) = layout.interval(i, globals[SHIELDING_FRONT], globals[CONTACT_FRONT]);
            let mut node = self.at(a);
            if i <= layout.top {
                // Shielded nodes: the sphere's C is uniform there to the guess's accuracy.
                node[bidx::CURVATURE_RATE] = 0.0;
            }
            for (k, v) in node.iter().enumerate() {
                x[GLOBALS + MATCHED * (i - 1) + k] = *v;
            }
        }
        x
    }
}

/// Step the edge curvature from `from` to 0, halving a step that fails; the last
/// problem, its solution and adaptive evaluation.
fn homotopy(
    make: &dyn Fn(f64) -> BendingProblem,
    x: DVector<f64>,
    from: f64,
    tol: f64,
) -> Result<(BendingProblem, DVector<f64>, Adapted, u64), BendingError> {
    let mut problem = make(from);
    let (mut x, mut residual, mut iterations) = solve_problem(&problem, x, tol)?;
    let (mut edge, mut step, mut halvings) = (from, from / 2.0, 0);
    while edge > 0.0 {
        let next = (edge - step).max(0.0);
        let candidate = make(next);
        match solve_problem(&candidate, x.clone(), tol) {
            Ok((y, r, its)) => {
                iterations += its;
                (problem, x, residual, edge, halvings) = (candidate, y, r, next, 0);
            }
            Err(e) => {
                halvings += 1;
                // The family in C_e may turn back (a fold): a step that keeps shrinking
                // after successes creeps towards it and is stopped.
                if halvings > MAX_HALVINGS || step < MIN_HOMOTOPY_STEP * from {
                    return Err(BendingError(format!(
                        "the homotopy from the fluid edge curvature {from:.4} stalled at C(φ_c) = {edge:.4}: {e}"
                    )));
                }
                step /= 2.0;
            }
        }
    }
    Ok((problem, x, residual, iterations))
}

/// The solution with bending κ̄_b at the fluid solution's groups, through the homotopy in
/// the edge curvature from C_out to 0 (see the module's documentation). `tol` is the
/// integrator's and Newton's tolerance.
pub fn solve_from_fluid(
    fluid: &Solution,
    kappa_b: f64,
    tol: f64,
) -> Result<BendingSolution, BendingError> {
    if !(kappa_b.is_finite() && kappa_b > 0.0) {
        return Err(BendingError(format!(
            "kappa_b = {kappa_b}: a bending solve needs a finite kappa_b > 0"
        )));
    }
    let u = &fluid.unknowns;
    if u.contact_angle <= 0.0 {
        return Err(BendingError(
            "the fluid solution has a point contact: a bending solve needs a finite contact".into(),
        ));
    }
    let p = Params {
        kappa_b,
        ..fluid.params
    };
    let g: Groups<f64> = p.groups();
    let mut rows = fluid
        .profile()
        .map_err(|e| BendingError(format!("the fluid profile: {e}")))?;
    let phi_c = PI - u.contact_angle;
    rows.retain(|r| r.phi <= phi_c);
    rows.sort_by(|a, b| a.phi.total_cmp(&b.phi));
    let tension = fluid.observables.p_m;
    // C from the fluid Laplace law, σ̄ C = r̄₀ (P0 p̄_f − γ̄ f̄_b cos τ); G, below, by a
    // difference of it along the arclength.
    let curvature =
        |r: &ProfileRow| g.r0 * (u.pressure_km - g.gamma * r.f_b * r.tau.cos()) / tension;
    let mut samples = Samples::of(rows.iter().map(|r| (r, curvature(r), 0.0)));
    let rate_at = |phi: f64| {
        let (a, b) = ((phi - 1e-4).max(0.0), (phi + 1e-4).min(phi_c));
        let c = |q: f64| samples.at(q)[bidx::CURVATURE];
        (c(b) - c(a)) / (b - a) / (samples.at(phi)[bidx::STRETCH] / g.r0)
    };
    let rates: Vec<f64> = samples.0.iter().map(|(phi, _)| rate_at(*phi)).collect();
    for (row, rate) in samples.0.iter_mut().zip(rates) {
        row.1[bidx::CURVATURE_RATE] = rate;
    }
    let layer = (kappa_b / tension).sqrt();
    let layout = samples.layout(g.r0, (u.shielding_front, phi_c), layer, u.stretch_top)?;
    let c_out = g.r0 * fluid.observables.p_c * p.p0() / tension;
    let x = samples.unknowns(
        layout,
        [
            u.stretch_bottom,
            u.density_bottom,
            u.height_top,
            u.stretch_top,
            u.density_top,
            phi_c,
            u.pressure_km,
            u.shielding_front,
            g.r0 * u.pressure_km / tension,
            samples.at(phi_c)[bidx::CURVATURE_RATE],
        ],
    );
    let make = |edge: f64| BendingProblem::new(p, kappa_b, edge, layout, layer, tol);
    let (problem, x, adapted, iterations) = homotopy(&make, x, c_out, tol)?;
    BendingSolution::of(&problem, x, &adapted, iterations)
}

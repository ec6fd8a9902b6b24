//! The bending problem along one parameter, for the continuation engine: a group or
//! κ̄_b (in its logarithm where asked) swept on a fixed layout, the saturation kink
//! ρ̄_B − ρ̄_l as a monitor, and the line reaction q̄ ≥ 0 as a terminal one.

use crate::cell::bending::{
    BendingProblem, BendingSolution, Layout, DENSITY_BOTTOM, EDGE_RATE, GLOBALS,
};
use crate::cell::problem::Sweep;
use crate::model::bending::{bidx, MATCHED};
use crate::model::{ParamName, Params};
use crate::numerics;
use crate::numerics::continuation::Branch;
use crate::numerics::newton::SquareSystem;
use crate::numerics::problem::{evaluation, ContinuationProblem, Freezable, Frozen, Monitor};
use nalgebra::{DMatrix, DVector};

/// A contact below this fraction of the boundary layer's width is small: see
/// [`BendingFamily::small_contact`].
pub const SMALL_CONTACT: f64 = 0.1;

/// The fraction of the layout's boundary layer below which a branch is laid out afresh:
/// see [`BendingFamily::LAYOUT_LIMIT`]. (A tracked kink in ζ̄ at 20 k_BT, where ℓ falls
/// from 0.10 to 0.03, stalled at the residual's floor on its first layout.)
pub const THIN_LAYER: f64 = 0.7;

/// Where a branch ended at the small-contact limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmallContact {
    /// The swept parameter's value at the last point.
    pub value: f64,
    /// ū_c there.
    pub contact_radius: f64,
    /// ℓ there.
    pub boundary_layer: f64,
}

impl std::fmt::Display for SmallContact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the contact became too small at {} (contact radius {:.3e}, boundary layer {:.3e})",
            self.value, self.contact_radius, self.boundary_layer
        )
    }
}

/// A family of bending problems along one parameter on one layout.
pub struct BendingFamily {
    /// The swept parameter (a group, κ̄_b, or an SI input) and the groups (κ̄_b
    /// included) away from it. Walk κ̄_b in its logarithm: on a linear coordinate the
    /// engine takes G_c's fast growth (as κ̄_b^(−1/2) and faster as the contact shrinks)
    /// for a runaway, and a branch from 1e-3 at the original state stopped at 0.0168,
    /// "unknown 9 runs off", where the logarithmic one goes on to 0.0232 (found by a
    /// review).
    pub sweep: Sweep,
    /// The pieces, fixed along the branch: choose them for its smallest boundary layer.
    pub layout: Layout,
    /// ℓ, the weight of G's residuals.
    pub layer: f64,
    /// The integrator's tolerance.
    pub tol: f64,
    /// Whether the family is the saturation kink's curve: ρ̄_l is left free and set to
    /// ρ̄_B (the unknowns' own), so that every point has ρ̄_B = ρ̄_l (MODEL.md §7). There
    /// min(ρ̄_B, ρ̄_l) = ρ̄_B on the contact, and the system stays square and smooth.
    pub on_kink: bool,
}

impl BendingFamily {
    /// Index of the kink among the family's monitors.
    pub const KINK: usize = 0;
    /// Index of the line reaction's sign among them (terminal).
    pub const EDGE_REACTION: usize = 1;
    /// Index of the small-contact limit ū_c = [`SMALL_CONTACT`] ℓ among them (terminal):
    /// past it the contact shrinks exponentially and the steps with it, so the branch
    /// stops there rather than crawl on.
    pub const SMALL_CONTACT_LIMIT: usize = 2;
    /// Index of the layout's limit among them (terminal): the boundary layer has thinned
    /// to [`THIN_LAYER`] of the width the pieces were laid out for, and the branch must
    /// be laid out afresh to go on (its caller does so).
    pub const LAYOUT_LIMIT: usize = 3;

    /// The groups at coordinate `p` (on the kink's curve, ρ̄_l is a point's own: see
    /// [`BendingFamily::params_for`]).
    pub fn params_at(&self, p: f64) -> Params {
        self.sweep.params_at(p)
    }

    /// The groups at a point `x` at coordinate `p`: on the kink's curve with ρ̄_l = ρ̄_B.
    pub fn params_for(&self, x: &DVector<f64>, p: f64) -> Params {
        let params = self.params_at(p);
        match self.on_kink {
            true => params.with(ParamName::RhoL, x[DENSITY_BOTTOM]),
            false => params,
        }
    }

    /// The coordinate of a value of the parameter.
    pub fn coordinate(&self, value: f64) -> f64 {
        self.sweep.coordinate(value)
    }

    /// The parameter's value at coordinate `p`.
    pub fn value(&self, p: f64) -> f64 {
        self.sweep.value(p)
    }

    /// The problem for point `x` at coordinate `p` (C = 0 at the edge; on the kink's
    /// curve, at ρ̄_l = ρ̄_B of `x`).
    pub fn problem_for(&self, x: &DVector<f64>, p: f64) -> BendingProblem {
        self.problem_with(self.params_for(x, p))
    }

    /// The problem at `params` on the family's layout.
    fn problem_with(&self, params: Params) -> BendingProblem {
        BendingProblem::new(
            params,
            params.kappa_b,
            0.0,
            self.layout,
            self.layer,
            self.tol,
        )
    }

    /// How a branch of this family ended, if it ended at the small-contact limit: it
    /// stopped short of its end (the corrector at the residual's floor, or its step
    /// below the least), at a point whose contact is far inside the boundary layer
    /// (ū_c < [`SMALL_CONTACT`] ℓ), where the contact's size is set by the logarithm of
    /// ℓ/ū_c (MODEL.md §11) and shrinks exponentially along the branch.
    pub fn small_contact(&self, branch: &Branch) -> Option<SmallContact> {
        use crate::numerics::continuation::{EventKind, Stop};
        if !matches!(
            branch.stop,
            Stop::StepTooSmall { .. }
                | Stop::ResidualFloor { .. }
                | Stop::Terminal(EventKind::Monitor(Self::SMALL_CONTACT_LIMIT))
        ) {
            return None;
        }
        let last = branch.points.last()?;
        let s = self.solution_at(&last.x, last.p).ok()?;
        let (o, layer) = (s.observables, s.terms().boundary_layer);
        // (At the terminal event ū_c = 0.1 ℓ to the event's tolerance.)
        (o.u_c < (1.0 + 1e-6) * SMALL_CONTACT * layer).then_some(SmallContact {
            value: self.value(last.p),
            contact_radius: o.u_c,
            boundary_layer: layer,
        })
    }

    /// The solution at a branch point `z` (see [`BendingFamily::state`]), with its
    /// observables (adapted there).
    pub fn solution_at(&self, z: &DVector<f64>, p: f64) -> Result<BendingSolution, String> {
        let x = self.state(z);
        let problem = self.problem_for(&x, p);
        let adapted = problem.adapted(&x).map_err(|e| e.0)?;
        BendingSolution::of(&problem, x, &adapted, 0).map_err(|e| e.0)
    }

    /// Each unknown's scale in the engine's coordinates: G's (the edge's G_c and every
    /// node's) times ℓ, the rest 1. G grows as 1/ℓ (and faster as the contact shrinks),
    /// and unscaled it ruled the arclength norm: a branch in κ̄_b from 1e-5 took 148
    /// points for its first half-decade.
    fn scale(&self) -> DVector<f64> {
        let mut scale = DVector::from_element(self.dim(), 1.0);
        scale[EDGE_RATE] = self.layer;
        for j in 0..self.layout.pieces() - 1 {
            scale[GLOBALS + MATCHED * j + bidx::CURVATURE_RATE] = self.layer;
        }
        scale
    }

    /// The engine's point of unknowns `x` (G scaled by ℓ): what a branch starts from.
    pub fn point(&self, x: &DVector<f64>) -> DVector<f64> {
        x.component_mul(&self.scale())
    }

    /// The unknowns at the engine's point `z` (the inverse of [`BendingFamily::point`]).
    pub fn state(&self, z: &DVector<f64>) -> DVector<f64> {
        z.component_div(&self.scale())
    }

    /// A Jacobian [F_x | F_p] as the engine's [F_z | F_p].
    fn in_engine_coordinates(
        &self,
        (f, mut j): (DVector<f64>, DMatrix<f64>),
    ) -> (DVector<f64>, DMatrix<f64>) {
        for (k, s) in self.scale().iter().enumerate() {
            if *s != 1.0 {
                let mut column = j.column_mut(k);
                column /= *s;
            }
        }
        (f, j)
    }
}

impl ContinuationProblem for BendingFamily {
    fn dim(&self) -> usize {
        self.layout.dim()
    }

    fn residual(&self, z: &DVector<f64>, p: f64) -> numerics::Result<DVector<f64>> {
        let x = self.state(z);
        self.problem_for(&x, p).adapt(&x).map_err(evaluation)
    }

    fn jacobian(&self, z: &DVector<f64>, p: f64) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        let frozen = self.frozen(z, p)?;
        frozen.jacobian(z, p)
    }

    fn monitors(&self) -> Vec<Monitor> {
        // ρ̄_B − ρ̄_l is affine in (x, p) unless p is ln ρ̄_l (or an SI input, or moves
        // a companion).
        let n = self.dim();
        let kink = Monitor::new("the saturation kink rho_B - rho_l").nonsmooth();
        let sweep = &self.sweep;
        let plain = sweep.si.is_none() && sweep.companion.is_none();
        let kink = match (sweep.param, sweep.log, plain) {
            (ParamName::RhoL, true, _) | (_, _, false) => kink,
            (param, _, true) => {
                let mut row = DVector::zeros(n + 1);
                row[DENSITY_BOTTOM] = 1.0;
                if param == ParamName::RhoL {
                    row[n] = -1.0;
                }
                kink.affine(row)
            }
        };
        vec![
            kink,
            Monitor::new("the line reaction q = -kappa_b G_c").terminal(),
            Monitor::new("the small-contact limit u_c = 0.1 l").terminal(),
            Monitor::new("the layout's limit: l at 0.7 of the laid-out width").terminal(),
        ]
    }

    fn monitor_values(&self, z: &DVector<f64>, p: f64) -> numerics::Result<Vec<f64>> {
        let x = &self.state(z);
        let params = self.params_for(x, p);
        let (u_c, layer) = self.problem_with(params).contact_and_layer(x);
        Ok(vec![
            // (On the kink's curve it is 0 throughout: a constant that never changes sign.)
            if self.on_kink {
                1.0
            } else {
                x[DENSITY_BOTTOM] - params.rho_l
            },
            -params.kappa_b * x[EDGE_RATE],
            u_c / layer - SMALL_CONTACT,
            layer / self.layer - THIN_LAYER,
        ])
    }

    fn freezable(&self) -> Option<&dyn Freezable> {
        Some(self)
    }
}

impl BendingFamily {
    fn frozen(&self, z: &DVector<f64>, p: f64) -> numerics::Result<OnGrids<'_>> {
        let x = self.state(z);
        let problem = self.problem_for(&x, p);
        let residual = problem.adapt(&x).map_err(evaluation)?;
        let grids = problem
            .grids()
            .ok_or(numerics::Error::Input("no grids to freeze"))?;
        Ok(OnGrids {
            family: self,
            grids,
            residual,
        })
    }
}

impl Freezable for BendingFamily {
    fn freeze(&self, x: &DVector<f64>, p: f64) -> Option<Box<dyn Frozen + '_>> {
        self.frozen(x, p)
            .ok()
            .map(|f| Box::new(f) as Box<dyn Frozen>)
    }
}

/// The family on the grids adapted at one point.
struct OnGrids<'a> {
    family: &'a BendingFamily,
    grids: Vec<Vec<f64>>,
    residual: DVector<f64>,
}

impl OnGrids<'_> {
    fn problem(&self, params: Params) -> BendingProblem {
        let problem = self.family.problem_with(params);
        problem.set_grids(Some(self.grids.clone()));
        problem
    }
}

impl Frozen for OnGrids<'_> {
    fn residual(&self, z: &DVector<f64>, p: f64) -> numerics::Result<DVector<f64>> {
        let x = &self.family.state(z);
        self.problem(self.family.params_for(x, p)).residual(x)
    }

    /// [F_x | F_p]: the problem's own Jacobian, and a forward difference in p; on the
    /// kink's curve ρ̄_l follows ρ̄_B, so ρ̄_B's column gains F's forward difference in
    /// ρ̄_l.
    fn jacobian(&self, z: &DVector<f64>, p: f64) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        let x = &self.family.state(z);
        let params = self.family.params_for(x, p);
        let (f, mut jx) = self.problem(params).jacobian(x)?;
        let h = f64::EPSILON.sqrt() * p.abs().max(1.0);
        let fp = (self.problem(self.family.params_for(x, p + h)).residual(x)? - &f) / h;
        if self.family.on_kink {
            let rho_l = params.rho_l;
            let h = f64::EPSILON.sqrt() * rho_l.abs().max(1.0);
            let moved = self.problem(params.with(ParamName::RhoL, rho_l + h));
            let f_rho = (moved.residual(x)? - &f) / h;
            let mut column = jx.column_mut(DENSITY_BOTTOM);
            column += f_rho;
        }
        let n = f.len();
        let mut j = DMatrix::zeros(n, n + 1);
        j.columns_mut(0, n).copy_from(&jx);
        j.set_column(n, &fp);
        Ok(self.family.in_engine_coordinates((f, j)))
    }

    fn residual_at_freeze(&self) -> Option<DVector<f64>> {
        Some(self.residual.clone())
    }
}

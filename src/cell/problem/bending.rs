//! The bending problem along one parameter, for the continuation engine: a group or
//! κ̄_b (in its logarithm where asked) swept on a fixed layout, the saturation kink
//! ρ̄_B − ρ̄_l as a monitor, and the line reaction q̄ ≥ 0 as a terminal one.

use crate::cell::bending::{BendingProblem, BendingSolution, Layout, DENSITY_BOTTOM, EDGE_RATE};
use crate::model::{ParamName, Params};
use crate::numerics;
use crate::numerics::newton::SquareSystem;
use crate::numerics::problem::{evaluation, ContinuationProblem, Freezable, Frozen, Monitor};
use nalgebra::{DMatrix, DVector};

/// A family of bending problems along `param` on one layout.
pub struct BendingFamily {
    /// The groups (κ̄_b included) away from the swept one.
    pub base: Params,
    /// The swept parameter (a group, or κ̄_b).
    pub param: ParamName,
    /// Whether the coordinate is the parameter's natural logarithm. Walk κ̄_b in its
    /// logarithm: on a linear coordinate the engine takes G_c's fast growth (as
    /// κ̄_b^(−1/2) and faster as the contact shrinks) for a runaway, and a branch from
    /// 1e-3 at the original state stopped at 0.0168, "unknown 9 runs off", where the
    /// logarithmic one goes on to 0.0232 (found by a review).
    pub log: bool,
    /// The pieces, fixed along the branch: choose them for its smallest boundary layer.
    pub layout: Layout,
    /// ℓ, the weight of G's residuals.
    pub layer: f64,
    /// The integrator's tolerance.
    pub tol: f64,
}

impl BendingFamily {
    /// Index of the kink among the family's monitors.
    pub const KINK: usize = 0;
    /// Index of the line reaction's sign among them (terminal).
    pub const EDGE_REACTION: usize = 1;

    /// The groups at coordinate `p`.
    pub fn params_at(&self, p: f64) -> Params {
        let value = if self.log { p.exp() } else { p };
        self.base.with(self.param, value)
    }

    /// The coordinate of a value of the parameter.
    pub fn coordinate(&self, value: f64) -> f64 {
        if self.log {
            value.ln()
        } else {
            value
        }
    }

    /// The problem at coordinate `p` (C = 0 at the edge).
    pub fn problem_at(&self, p: f64) -> BendingProblem {
        let params = self.params_at(p);
        BendingProblem::new(
            params,
            params.kappa_b,
            0.0,
            self.layout,
            self.layer,
            self.tol,
        )
    }

    /// The solution at a branch point, with its observables (adapted there).
    pub fn solution_at(&self, x: &DVector<f64>, p: f64) -> Result<BendingSolution, String> {
        let problem = self.problem_at(p);
        let residual = problem.adapt(x).map_err(|e| e.0)?;
        BendingSolution::of(&problem, x.clone(), &residual, 0).map_err(|e| e.0)
    }
}

impl ContinuationProblem for BendingFamily {
    fn dim(&self) -> usize {
        self.layout.dim()
    }

    fn residual(&self, x: &DVector<f64>, p: f64) -> numerics::Result<DVector<f64>> {
        self.problem_at(p).adapt(x).map_err(evaluation)
    }

    fn jacobian(&self, x: &DVector<f64>, p: f64) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        let frozen = self.frozen(x, p)?;
        frozen.jacobian(x, p)
    }

    fn monitors(&self) -> Vec<Monitor> {
        // ρ̄_B − ρ̄_l is affine in (x, p) unless p is ln ρ̄_l.
        let n = self.dim();
        let kink = Monitor::new("the saturation kink rho_B - rho_l").nonsmooth();
        let kink = match (self.param, self.log) {
            (ParamName::RhoL, true) => kink,
            (param, _) => {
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
        ]
    }

    fn monitor_values(&self, x: &DVector<f64>, p: f64) -> numerics::Result<Vec<f64>> {
        let params = self.params_at(p);
        Ok(vec![
            x[DENSITY_BOTTOM] - params.rho_l,
            -params.kappa_b * x[EDGE_RATE],
        ])
    }

    fn freezable(&self) -> Option<&dyn Freezable> {
        Some(self)
    }
}

impl BendingFamily {
    fn frozen(&self, x: &DVector<f64>, p: f64) -> numerics::Result<OnGrids<'_>> {
        let problem = self.problem_at(p);
        let residual = problem.adapt(x).map_err(evaluation)?;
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
    fn problem(&self, p: f64) -> BendingProblem {
        let problem = self.family.problem_at(p);
        problem.set_grids(Some(self.grids.clone()));
        problem
    }
}

impl Frozen for OnGrids<'_> {
    fn residual(&self, x: &DVector<f64>, p: f64) -> numerics::Result<DVector<f64>> {
        self.problem(p).residual(x)
    }

    /// [F_x | F_p]: the problem's own Jacobian, and a forward difference in p.
    fn jacobian(&self, x: &DVector<f64>, p: f64) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        let (f, jx) = self.problem(p).jacobian(x)?;
        let h = f64::EPSILON.sqrt() * p.abs().max(1.0);
        let fp = (self.problem(p + h).residual(x)? - &f) / h;
        let n = f.len();
        let mut j = DMatrix::zeros(n, n + 1);
        j.columns_mut(0, n).copy_from(&jx);
        j.set_column(n, &fp);
        Ok((f, j))
    }

    fn residual_at_freeze(&self) -> Option<DVector<f64>> {
        Some(self.residual.clone())
    }
}

//! The bending problem along one parameter, for the continuation engine: a group or
//! κ̄_b (in its logarithm where asked) swept on a fixed layout, the saturation kink
//! ρ̄_B − ρ̄_l as a monitor, and the line reaction q̄ ≥ 0 as a terminal one.

use crate::cell::bending::{BendingProblem, BendingSolution, Layout, DENSITY_BOTTOM, EDGE_RATE};
use crate::model::{ParamName, Params};
use crate::numerics;
use crate::numerics::continuation::Branch;
use crate::numerics::newton::SquareSystem;
use crate::numerics::problem::{evaluation, ContinuationProblem, Freezable, Frozen, Monitor};
use nalgebra::{DMatrix, DVector};

/// A contact below this fraction of the boundary layer's width is small: see
/// [`BendingFamily::small_contact`].
pub const SMALL_CONTACT: f64 = 0.1;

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
            "the contact became too small to resolve at {} (contact radius {:.3e}, boundary layer {:.3e})",
            self.value, self.contact_radius, self.boundary_layer
        )
    }
}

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

    /// How a branch of this family ended, if it ended at the small-contact limit: it
    /// stopped short of its end (the corrector at the residual's floor, or its step
    /// below the least), at a point whose contact is far inside the boundary layer
    /// (ū_c < [`SMALL_CONTACT`] ℓ), where the contact's size is set by the logarithm of
    /// ℓ/ū_c (MODEL.md §11) and shrinks exponentially along the branch.
    pub fn small_contact(&self, branch: &Branch) -> Option<SmallContact> {
        use crate::numerics::continuation::Stop;
        if !matches!(
            branch.stop,
            Stop::StepTooSmall { .. } | Stop::ResidualFloor { .. }
        ) {
            return None;
        }
        let last = branch.points.last()?;
        let o = self.solution_at(&last.x, last.p).ok()?.observables;
        (o.u_c < SMALL_CONTACT * o.boundary_layer).then_some(SmallContact {
            value: if self.log { last.p.exp() } else { last.p },
            contact_radius: o.u_c,
            boundary_layer: o.boundary_layer,
        })
    }

    /// The solution at a branch point, with its observables (adapted there).
    pub fn solution_at(&self, x: &DVector<f64>, p: f64) -> Result<BendingSolution, String> {
        let problem = self.problem_at(p);
        let adapted = problem.adapted(x).map_err(|e| e.0)?;
        BendingSolution::of(&problem, x.clone(), &adapted, 0).map_err(|e| e.0)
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

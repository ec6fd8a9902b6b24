//! CellPlane: the cell in two parameters (a TwoParameterProblem), for tracked kinks and
//! folds.

use super::{CellFamily, EvaluationError, FrozenGrid};
use crate::cell::shooting::ParamPath;
use crate::cell::shooting::UNKNOWNS;
use crate::model::{ParamName, Params};
use crate::numerics;
use crate::numerics::bifurcation::{FreezablePlane, FrozenPlane, TwoParameterProblem};
use crate::numerics::problem::Monitor;
use nalgebra::{DMatrix, DVector};

/// The cell with a second free group `a` (linear) besides the family's swept group `b` (the
/// family's coordinate): the [`TwoParameterProblem`] on which kinks and folds are tracked.
/// It shares the family's evaluation cache, monitors and shot count.
#[derive(Debug)]
pub struct CellPlane {
    /// The family in the tracking parameter b (its monitors watch the tracked curve).
    pub family: CellFamily,
    /// The free group a.
    pub a: ParamName,
}

impl CellPlane {
    /// The seven groups at a and at coordinate b.
    pub fn params_at(&self, a: f64, b: f64) -> Params {
        self.family.params_at(b).with(self.a, a)
    }

    fn jacobian_on(
        &self,
        x: &DVector<f64>,
        a: f64,
        b: f64,
        frozen: Option<&FrozenGrid>,
    ) -> Result<(DVector<f64>, DMatrix<f64>), EvaluationError> {
        let (sweep, free) = (&self.family.sweep, self.a);
        let along_a = |q: f64| sweep.params_at(b).with(free, q);
        let along_b = |q: f64| sweep.params_at(q).with(free, a);
        let paths: [ParamPath<'_>; 2] = [(a, &along_a), (b, &along_b)];
        self.family
            .exact_jacobian_on(&self.params_at(a, b), x, &paths, frozen)
    }
}

impl TwoParameterProblem for CellPlane {
    fn dim(&self) -> usize {
        UNKNOWNS
    }
    fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> numerics::Result<DVector<f64>> {
        Ok(self.family.residual_on(&self.params_at(a, b), x, None)?)
    }
    fn jacobian(
        &self,
        x: &DVector<f64>,
        a: f64,
        b: f64,
    ) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        Ok(self.jacobian_on(x, a, b, None)?)
    }
    fn monitors(&self) -> Vec<Monitor> {
        self.family.declared()
    }
    fn monitor_values(&self, x: &DVector<f64>, a: f64, b: f64) -> numerics::Result<Vec<f64>> {
        Ok(self.family.monitor_values_at(&self.params_at(a, b), x)?)
    }
    fn freezable(&self) -> Option<&dyn FreezablePlane> {
        self.family
            .method
            .replays()
            .then_some(self as &dyn FreezablePlane)
    }
}

impl FreezablePlane for CellPlane {
    fn freeze(&self, x: &DVector<f64>, a: f64, b: f64) -> Option<Box<dyn FrozenPlane + '_>> {
        let grid = self.family.frozen_at(&self.params_at(a, b), x)?;
        Some(Box::new(PlaneOnGrid { plane: self, grid }))
    }
}

/// A [`CellPlane`] on a step grid frozen at one point.
struct PlaneOnGrid<'a> {
    plane: &'a CellPlane,
    grid: FrozenGrid,
}

impl FrozenPlane for PlaneOnGrid<'_> {
    fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> numerics::Result<DVector<f64>> {
        let p = self.plane;
        Ok(p.family
            .residual_on(&p.params_at(a, b), x, Some(&self.grid))?)
    }
    fn jacobian(
        &self,
        x: &DVector<f64>,
        a: f64,
        b: f64,
    ) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        Ok(self.plane.jacobian_on(x, a, b, Some(&self.grid))?)
    }
    fn residual_at_freeze(&self) -> Option<DVector<f64>> {
        Some(self.grid.residual.clone())
    }
}

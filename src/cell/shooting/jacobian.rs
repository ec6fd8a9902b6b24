//! The shooting map's Jacobian by forward differences: integrated columns replay the
//! base shot's step grid, the cap's unknowns and φ_s need no integration.

use super::{
    check_domain, matching_residual, Discretisation, Method, SegmentSystem, ShootError, Shooting,
    Shot, ShotEnd, Unknowns, UNKNOWNS,
};
use crate::model::equations::{FreeMembrane, Side};
use crate::model::Params;
use crate::numerics::ode::OdeSystem;
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::f64::consts::PI;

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
    pub(super) fn closed_bottom(&self, x: &Unknowns) -> bool {
        x.contact_angle == 0.0 && self.params.gamma * self.params.rho_l == 0.0
    }
}

impl Shooting<'_> {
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

/// Forward-difference step: √ε relative, with a floor for values near zero.
pub(super) fn fd_step(value: f64) -> f64 {
    1e-7 * value.abs().max(1e-2)
}

/// A parameter path for a Jacobian column: the current value and the groups at a value.
pub type ParamPath<'a> = (f64, &'a (dyn Fn(f64) -> Params + Sync));

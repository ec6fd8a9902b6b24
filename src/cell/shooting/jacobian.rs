//! The shooting map's Jacobian by forward differences: integrated columns replay the
//! base shot's step grid, the cap's unknowns and φ_s need no integration.

use super::{
    check_domain, matching_residual, Discretisation, Method, SegmentSystem, ShootError, Shooting,
    Shot, ShotEnd, Unknowns, UNKNOWNS,
};
use crate::model::equations::{FreeMembrane, Side};
use crate::model::{Groups, ParamName, Params};
use crate::numerics::dual::{Dual, Scalar};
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
    /// (The engine still uses these differences; [`Shooting::exact_jacobian_on`] gives the
    /// exact Jacobian of the same map.)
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
        let (_, top) = self.top_cap(&moved, &self.params.groups())?;
        let mut bottom = base.bottom;
        if j == Unknowns::SHIELDING_FRONT {
            let psi_end = PI - x.shielding_front;
            let bottom_sys =
                SegmentSystem::new(FreeMembrane::at(&self.params, x.pressure_km, Side::Bottom));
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

/// The directions of an exact Jacobian's dual numbers in the bottom segment's shot: the
/// unknowns the integration depends on (λ_B, ρ̄_B and δ through its start, the pressure
/// through its equations, φ_s through its end), then the parameter paths. The top cap's
/// own unknowns (h̄_T, λ_T, ρ̄_T) enter only the closed-form cap and are differentiated
/// there, apart.
const BOTTOM_DIRECTIONS: [usize; 5] = [
    Unknowns::STRETCH_BOTTOM,
    Unknowns::DENSITY_BOTTOM,
    Unknowns::CONTACT_ANGLE,
    Unknowns::PRESSURE_KM,
    Unknowns::SHIELDING_FRONT,
];

/// The top cap's own unknowns, differentiated in the closed form alone.
const TOP_DIRECTIONS: [usize; 3] = [
    Unknowns::HEIGHT_TOP,
    Unknowns::STRETCH_TOP,
    Unknowns::DENSITY_TOP,
];

/// The most parameter paths one integration with sensitivities carries: more are taken
/// two by two (each pass integrating again). Every width is a copy of the integrator, so
/// the widths are few.
const PATHS_PER_PASS: usize = 2;

/// The most directions of one pass.
const WIDEST: usize = BOTTOM_DIRECTIONS.len() + PATHS_PER_PASS;

/// The groups' derivatives along a parameter path at its value, in the order of
/// [`ParamName::ALL`]: a fourth-order central difference of the path (the paths are closed
/// forms: linear, exponential, power laws of SI inputs), with an error near 1e-12
/// relative.
pub fn path_rate((value, path): &ParamPath<'_>) -> [f64; 7] {
    central_rate(*value, |v| {
        let p = path(v);
        ParamName::ALL.map(|name| p.get(name))
    })
}

/// The derivative of each of the `N` components of a closed form `f` at `value` (a
/// coordinate of order one): a fourth-order central difference with the step
/// 1e-3 max(|value|, 1e-2), good to about 1e-12 relative.
pub fn central_rate<const N: usize>(value: f64, f: impl Fn(f64) -> [f64; N]) -> [f64; N] {
    let h = 1e-3 * value.abs().max(1e-2);
    let (a, b, c, d) = (
        f(value + 2.0 * h),
        f(value + h),
        f(value - h),
        f(value - 2.0 * h),
    );
    std::array::from_fn(|i| (-a[i] + 8.0 * b[i] - 8.0 * c[i] + d[i]) / (12.0 * h))
}

impl Shooting<'_> {
    /// Residual and exact Jacobian with respect to the unknowns, followed by one column per
    /// parameter path, on a given (frozen) step grid or on the base shot's own: the
    /// derivative of the same discrete map that [`Shooting::jacobian_on`] differences
    /// (steps as fixed fractions of the interval, a mode switch moving with the state), by
    /// integrating the state with its sensitivities in dual numbers. One integration
    /// (two paths at a time), instead of one per integrated column.
    pub fn exact_jacobian_on(
        &self,
        x: &Unknowns,
        paths: &[ParamPath<'_>],
        frozen: Option<&[f64]>,
    ) -> Result<(Shot, DMatrix<f64>), ShootError> {
        let discretisation = match self.replayable(frozen) {
            Some(g) => Discretisation::Replay(g),
            None => Discretisation::Integrated,
        };
        self.exact_jacobian_with(x, paths, discretisation)
    }

    /// [`Shooting::exact_jacobian_on`] on the shot `discretisation` gives; at a point
    /// contact without binding the columns differentiate the closed-form caps (as the
    /// differences do), the base shot is integrated all the same.
    fn exact_jacobian_with(
        &self,
        x: &Unknowns,
        paths: &[ParamPath<'_>],
        discretisation: Discretisation<'_>,
    ) -> Result<(Shot, DMatrix<f64>), ShootError> {
        let columns = UNKNOWNS + paths.len();
        let mut jac = DMatrix::zeros(UNKNOWNS, columns);
        // At a point contact without binding the bottom is a closed-form cap for any λ_B,
        // ρ̄_B and pressure: the unknowns' columns differentiate it (as the differences
        // do), the paths' the integrated shot (binding switched on by a path is not in
        // the closed form).
        let closed = self.closed_bottom(x);
        if closed {
            let (_, derivatives) = self.sensitivities::<5>(x, &[], Discretisation::Best)?;
            for (i, row) in derivatives.iter().enumerate() {
                for (k, &j) in BOTTOM_DIRECTIONS.iter().enumerate() {
                    jac[(i, j)] = row[k];
                }
            }
        }
        let mut base = None;
        let chunks: Vec<&[ParamPath<'_>]> = if paths.is_empty() {
            vec![&[]]
        } else {
            paths.chunks(PATHS_PER_PASS).collect()
        };
        for (c, chunk) in chunks.iter().enumerate() {
            let (shot, derivatives) = match chunk.len() {
                0 => self.sensitivities::<5>(x, chunk, discretisation)?,
                1 => self.sensitivities::<6>(x, chunk, discretisation)?,
                _ => self.sensitivities::<7>(x, chunk, discretisation)?,
            };
            for (i, row) in derivatives.iter().enumerate() {
                if c == 0 && !closed {
                    for (k, &j) in BOTTOM_DIRECTIONS.iter().enumerate() {
                        jac[(i, j)] = row[k];
                    }
                }
                for k in 0..chunk.len() {
                    jac[(i, UNKNOWNS + c * PATHS_PER_PASS + k)] = row[BOTTOM_DIRECTIONS.len() + k];
                }
            }
            base.get_or_insert(shot);
        }
        let base = base.expect("one pass at least");
        // The top cap's own unknowns, in its closed form against the bottom's end.
        let bottom = base.bottom_end.map(Dual::<3>::constant);
        let mut seeded = x.to_array().map(Dual::<3>::constant);
        for (k, &j) in TOP_DIRECTIONS.iter().enumerate() {
            seeded[j] = Dual::variable(seeded[j].value, k);
        }
        let (_, top) = self.top_cap(&Unknowns::from_array(seeded), &self.params.groups())?;
        let residual = matching_residual(&top, &bottom);
        for (i, r) in residual.iter().enumerate() {
            for (k, &j) in TOP_DIRECTIONS.iter().enumerate() {
                jac[(i, j)] = r.derivatives[k];
            }
        }
        // At a point contact the residual moves with δ as δ² log δ: its column is zero
        // (the series start does not depend on δ, nor do the closed-form caps).
        if !jac.iter().all(|v| v.is_finite()) {
            // Finite values, derivatives overflowing (γ₃ = 1e300, say).
            return Err(ShootError::Domain("derivatives of the residual not finite"));
        }
        Ok((base, jac))
    }

    /// One shot with sensitivities along [`BOTTOM_DIRECTIONS`] and the paths `paths`
    /// (`K` = 5 + their number): the shot's values and, per residual, its derivatives.
    fn sensitivities<const K: usize>(
        &self,
        x: &Unknowns,
        paths: &[ParamPath<'_>],
        discretisation: Discretisation<'_>,
    ) -> Result<(Shot, [[f64; WIDEST]; UNKNOWNS]), ShootError> {
        let mut seeded = x.to_array().map(Dual::<K>::constant);
        for (k, &j) in BOTTOM_DIRECTIONS.iter().enumerate() {
            seeded[j] = Dual::variable(seeded[j].value, k);
        }
        let rates: Vec<[f64; 7]> = paths.iter().map(path_rate).collect();
        let groups = Groups::from_fn(|name| {
            let i = name.index();
            let mut group = Dual::constant(self.params.get(name));
            for (k, rate) in rates.iter().enumerate() {
                group.derivatives[BOTTOM_DIRECTIONS.len() + k] = rate[i];
            }
            group
        });
        let shot = self.shoot_over(
            &Unknowns::from_array(seeded),
            &groups,
            discretisation,
            false,
        )?;
        let derivatives = shot.residual.map(|r| {
            let mut row = [0.0; WIDEST];
            row[..K].copy_from_slice(&r.derivatives);
            row
        });
        let value = |a: [Dual<K>; UNKNOWNS]| a.map(|v| v.value);
        Ok((
            Shot {
                residual: value(shot.residual),
                top_end: value(shot.top_end),
                bottom_end: value(shot.bottom_end),
                bottom_mode: shot.bottom_mode,
                grid: shot.grid,
                nodes: None,
                stats: shot.stats,
                max_error: shot.max_error,
            },
            derivatives,
        ))
    }
}

//! The argmin adapter: a square system as argmin's operator, cost, gradient and
//! Hessian, with its residual and Jacobian caches, the chord and Broyden updates, and
//! the Newton step.

use super::*;

/// A Broyden chord Jacobian with the point and residual it was last updated at.
type Secant = (DVector<f64>, DVector<f64>, StoredMatrix);

/// Residuals the adapter keeps, by point.
pub(super) const KEPT_RESIDUALS: usize = 8;

/// Residual returned where F cannot be evaluated: large, so that line searches back off.
pub(super) const UNEVALUABLE: f64 = 1e8;

/// argmin adapter: caches the last residual and Jacobian (argmin asks for both at the same
/// point), counts evaluations, and keeps the Broyden-updated chord Jacobian.
pub(super) struct Adapter<'a, S: SquareSystem + ?Sized> {
    pub(super) system: &'a S,
    pub(super) dim: usize,
    pub(super) broyden: bool,
    pub(super) lu: &'a LuCache,
    pub(super) last_residuals: RefCell<Vec<(DVector<f64>, DVector<f64>)>>,
    pub(super) last_jacobian: RefCell<Option<(DVector<f64>, DMatrix<f64>)>>,
    /// The chord Jacobian and the point and residual it was last updated at.
    pub(super) secant: RefCell<Option<Secant>>,
    pub(super) residuals: Cell<u64>,
    pub(super) jacobians: Cell<u64>,
}

impl<'a, S: SquareSystem + ?Sized> Adapter<'a, S> {
    pub(super) fn new(system: &'a S, dim: usize, broyden: bool, lu: &'a LuCache) -> Self {
        Adapter {
            system,
            dim,
            broyden,
            lu,
            last_residuals: RefCell::new(Vec::with_capacity(KEPT_RESIDUALS)),
            last_jacobian: RefCell::new(None),
            secant: RefCell::new(None),
            residuals: Cell::new(0),
            jacobians: Cell::new(0),
        }
    }

    pub(super) fn residual(&self, x: &DVector<f64>) -> DVector<f64> {
        if let Some((_, r)) = self.last_residuals.borrow().iter().find(|(at, _)| at == x) {
            return r.clone();
        }
        self.residuals.set(self.residuals.get() + 1);
        let r = match self.system.residual(x) {
            Ok(r) if r.iter().all(|v| v.is_finite()) => r,
            _ => DVector::from_element(self.dim, UNEVALUABLE),
        };
        self.remember(x, &r);
        r
    }

    /// Keep (x, F(x)) among the last few residuals: the solve compares its start, its
    /// best point and the last iterate, and none of them should be evaluated twice.
    pub(super) fn remember(&self, x: &DVector<f64>, r: &DVector<f64>) {
        let mut kept = self.last_residuals.borrow_mut();
        if kept.len() == KEPT_RESIDUALS {
            kept.remove(0);
        }
        kept.push((x.clone(), r.clone()));
    }

    /// The chord Jacobian at `x`: the system's constant one, Broyden-updated along the
    /// iterates when asked.
    pub(super) fn chord(&self, frozen: &StoredMatrix, x: &DVector<f64>) -> StoredMatrix {
        if !self.broyden {
            return frozen.clone();
        }
        let r = self.residual(x);
        let mut secant = self.secant.borrow_mut();
        let j = match secant.take() {
            None => frozen.clone(),
            Some((at, _, j)) if &at == x => j,
            Some((at, r_at, j)) => {
                // Good Broyden: J += (ΔF − J Δx) Δxᵀ / ΔxᵀΔx.
                let dx = x - &at;
                let norm2 = dx.norm_squared();
                let evaluable = r.iter().chain(r_at.iter()).all(|v| v.abs() < UNEVALUABLE);
                if norm2 > 0.0 && evaluable {
                    let update = (&r - &r_at - j.mul_vec(&dx)) / norm2;
                    j.rank_one_update(&update, &dx)
                } else {
                    j
                }
            }
        };
        *secant = Some((x.clone(), r, j.clone()));
        j
    }

    /// The Jacobian at `x`: the chord where the system has one, else a fresh one.
    pub(super) fn jacobian(&self, x: &DVector<f64>) -> Result<StoredMatrix, ArgminError> {
        if let Some(j) = self.system.frozen_jacobian() {
            return Ok(self.chord(j, x));
        }
        if let Some((at, j)) = &*self.last_jacobian.borrow() {
            if at == x {
                return Ok(StoredMatrix::Dense(j.clone()));
            }
        }
        self.jacobians.set(self.jacobians.get() + 1);
        let (r, j) = self
            .system
            .jacobian(x)
            .map_err(|e| ArgminError::msg(format!("Jacobian failed: {e}")))?;
        if !j.iter().all(|v| v.is_finite()) {
            return Err(ArgminError::msg("Jacobian is not finite"));
        }
        self.remember(x, &r);
        *self.last_jacobian.borrow_mut() = Some((x.clone(), j.clone()));
        Ok(StoredMatrix::Dense(j))
    }

    /// The Broyden-updated chord Jacobian at the solution `x`, if there is one.
    pub(super) fn final_chord(&self, x: &DVector<f64>) -> Option<StoredMatrix> {
        let frozen = self.system.frozen_jacobian()?;
        self.broyden.then(|| self.chord(frozen, x))
    }
}

impl<S: SquareSystem + ?Sized> Operator for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, x: &Self::Param) -> Result<Self::Output, ArgminError> {
        Ok(self.residual(x))
    }
}

impl<S: SquareSystem + ?Sized> Jacobian for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, x: &Self::Param) -> Result<Self::Jacobian, ArgminError> {
        Ok(Adapter::jacobian(self, x)?.to_dense())
    }
}

impl<S: SquareSystem + ?Sized> CostFunction for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        Ok(0.5 * self.residual(x).norm_squared())
    }
}

impl<S: SquareSystem + ?Sized> Gradient for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, x: &Self::Param) -> Result<Self::Gradient, ArgminError> {
        let j = Adapter::jacobian(self, x)?.to_dense();
        Ok(j.transpose() * self.residual(x))
    }
}

impl<S: SquareSystem + ?Sized> Hessian for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Hessian = DMatrix<f64>;
    fn hessian(&self, x: &Self::Param) -> Result<Self::Hessian, ArgminError> {
        let j = Adapter::jacobian(self, x)?.to_dense();
        Ok(j.transpose() * j)
    }
}

/// The most sweeps an SVD may take (nalgebra's default is unbounded): far above the few
/// dozen a matrix of finite entries needs.
pub(crate) const SVD_ITERATIONS: usize = 10_000;

/// The Newton step −J⁻¹F by LU with partial pivoting (through `cache`); where J is singular (or the LU
/// step is not finite), the minimum-norm least-squares step by SVD.
pub fn newton_step(j: &StoredMatrix, r: &DVector<f64>, cache: &LuCache) -> Option<DVector<f64>> {
    if let Some(step) = cache.solve(j, r) {
        return Some(-step);
    }
    // nalgebra's SVD iterates for ever on a matrix with a NaN: bounded, and refused.
    let dense = j.to_dense();
    if !dense.iter().chain(r.iter()).all(|v| v.is_finite()) {
        return None;
    }
    let svd = dense.try_svd(true, true, f64::EPSILON, SVD_ITERATIONS)?;
    let largest = svd.singular_values.max();
    let step = svd.solve(r, 1e-14 * largest).ok()?;
    step.iter().all(|v| v.is_finite()).then(|| -step)
}

/// What [`NewtonLu`] needs of a problem besides its residual: the Newton step at a point
/// (the problem chooses the Jacobian, fresh, chord or Broyden, and the linear solve).
pub trait NewtonStep {
    /// −J(x)⁻¹ r at x, where r = F(x).
    fn newton_step(&self, x: &DVector<f64>, r: &DVector<f64>) -> Result<DVector<f64>, ArgminError>;
}

impl<S: SquareSystem + ?Sized> NewtonStep for AdapterRef<'_, '_, S> {
    fn newton_step(&self, x: &DVector<f64>, r: &DVector<f64>) -> Result<DVector<f64>, ArgminError> {
        let step = match self.0.system.frozen_jacobian() {
            // A plain chord step needs no copy of the frozen Jacobian.
            Some(frozen) if !self.0.broyden => newton_step(frozen, r, self.0.lu),
            _ => newton_step(&Adapter::jacobian(self.0, x)?, r, self.0.lu),
        };
        step.ok_or_else(|| ArgminError::msg("no Newton step"))
    }
}

/// argmin takes problems by value; this lends it the adapter.
pub(super) struct AdapterRef<'r, 'a, S: SquareSystem + ?Sized>(pub(super) &'r Adapter<'a, S>);

impl<S: SquareSystem + ?Sized> Operator for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, x: &Self::Param) -> Result<Self::Output, ArgminError> {
        self.0.apply(x)
    }
}
impl<S: SquareSystem + ?Sized> Jacobian for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, x: &Self::Param) -> Result<Self::Jacobian, ArgminError> {
        Ok(Adapter::jacobian(self.0, x)?.to_dense())
    }
}
impl<S: SquareSystem + ?Sized> CostFunction for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        self.0.cost(x)
    }
}
impl<S: SquareSystem + ?Sized> Gradient for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, x: &Self::Param) -> Result<Self::Gradient, ArgminError> {
        self.0.gradient(x)
    }
}
impl<S: SquareSystem + ?Sized> Hessian for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Hessian = DMatrix<f64>;
    fn hessian(&self, x: &Self::Param) -> Result<Self::Hessian, ArgminError> {
        self.0.hessian(x)
    }
}

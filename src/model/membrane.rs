//! Constitutive law of the fluid-like membrane with receptor-induced dilation (MODEL.md §2).
//!
//! Written over [`Scalar`], so that the same law gives values (`f64`) or values with
//! their derivatives (a dual number).

use crate::numerics::dual::Scalar;

/// Local kinematics and tension derived from the stretches and the receptor density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dilation<T = f64> {
    /// Total areal dilation J = λ μ (reference → spatial).
    pub total: T,
    /// Spontaneous dilation caused by receptors, J_sp = 1 + ζ̄ J ρ̄.
    pub spontaneous: T,
    /// Elastic dilation J_e = J / J_sp.
    pub elastic: T,
}

impl<T: Scalar> Dilation<T> {
    /// Dilations from meridional stretch λ, hoop stretch μ and density ρ̄.
    pub fn new(zeta: T, lambda: T, mu: T, rho: T) -> Self {
        let total = lambda * mu;
        let spontaneous = zeta * total * rho + 1.0;
        Dilation {
            total,
            spontaneous,
            elastic: total / spontaneous,
        }
    }

    /// Isotropic membrane tension σ̄ = dψ̄/dJ_e = 2 (J_e − 1) (the "membrane pressure" p̄_m).
    pub fn tension(&self) -> T {
        tension(self.elastic)
    }
}

/// σ̄ = 2 (J_e − 1) for the strain energy ψ̄ = (J_e − 1)².
pub fn tension<T: Scalar>(elastic_dilation: T) -> T {
    (elastic_dilation - 1.0) * 2.0
}

/// Hoop stretch μ = r̄₀ ū / sin φ away from the poles.
pub fn hoop_stretch<T: Scalar>(r0: T, u: T, sin_pole_distance: T) -> T {
    r0 * u / sin_pole_distance
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_tension_matches_pressure_scale() {
        // Free sphere: λ = μ = r0/2, ρ = 1; Laplace: P0 = 4 σ / r0.
        let p = crate::model::Params::default();
        let d = Dilation::new(p.zeta, p.r0 / 2.0, p.r0 / 2.0, 1.0);
        assert!((d.elastic - p.sphere_elastic_dilation()).abs() < 1e-15);
        assert!((4.0 * d.tension() / p.r0 - p.p0()).abs() < 1e-14);
    }
}

//! Constitutive law of the fluid-like membrane with receptor-induced dilation (MODEL.md §2).

/// Local kinematics and tension derived from the stretches and the receptor density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dilation {
    /// Total areal dilation J = λ μ (reference → spatial).
    pub total: f64,
    /// Spontaneous dilation caused by receptors, J_sp = 1 + ζ̄ J ρ̄.
    pub spontaneous: f64,
    /// Elastic dilation J_e = J / J_sp.
    pub elastic: f64,
}

impl Dilation {
    /// Dilations from meridional stretch λ, hoop stretch μ and density ρ̄.
    pub fn new(zeta: f64, lambda: f64, mu: f64, rho: f64) -> Self {
        let total = lambda * mu;
        let spontaneous = 1.0 + zeta * total * rho;
        Dilation {
            total,
            spontaneous,
            elastic: total / spontaneous,
        }
    }

    /// Isotropic membrane tension σ̄ = dψ̄/dJ_e = 2 (J_e − 1) (the "membrane pressure" p̄_m).
    pub fn tension(&self) -> f64 {
        tension(self.elastic)
    }
}

/// σ̄ = 2 (J_e − 1) for the strain energy ψ̄ = (J_e − 1)².
pub fn tension(elastic_dilation: f64) -> f64 {
    2.0 * (elastic_dilation - 1.0)
}

/// Hoop stretch μ = r̄₀ ū / sin φ away from the poles.
pub fn hoop_stretch(r0: f64, u: f64, sin_pole_distance: f64) -> f64 {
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

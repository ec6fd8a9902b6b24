//! Charge–induced-dipole binding force with Debye shielding (MODEL.md §3).

use crate::numerics::dual::Scalar;
use serde::{Deserialize, Serialize};

/// Which side of ρ̄_rl = min(ρ̄, ρ̄_l) is active: the switch between them is the saturation kink.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Supply {
    /// ρ̄ ≤ ρ̄_l: every receptor finds a ligand, the force follows the receptors.
    ReceptorLimited,
    /// ρ̄ > ρ̄_l: the ligands are all taken, the force follows the ligands.
    LigandLimited,
}

impl Supply {
    /// Its name in output files.
    pub fn name(self) -> &'static str {
        match self {
            Supply::ReceptorLimited => "receptor_limited",
            Supply::LigandLimited => "ligand_limited",
        }
    }

    /// The side of min() that holds at density `rho` (ties are receptor-limited).
    pub fn at(rho: f64, rho_l: f64) -> Supply {
        if rho > rho_l {
            Supply::LigandLimited
        } else {
            Supply::ReceptorLimited
        }
    }

    /// Bound density ρ̄_rl on this side of the switch (each side continued smoothly past it).
    pub fn bound_density<T: Scalar>(self, rho: T, rho_l: T) -> T {
        match self {
            Supply::ReceptorLimited => rho,
            Supply::LigandLimited => rho_l,
        }
    }
}

/// f̄_b per unit bound density at height h̄ above the contact plane:
/// (K̄r̄ + 1)((K̄r̄ + 1)² + 1) e^{−2K̄r̄} / r̄⁵ with r̄ = h̄ + h̄₀.
pub fn force_per_bond<T: Scalar>(kappa: T, h0: T, h: T) -> T {
    let r = h + h0;
    let kr1 = kappa * r + 1.0;
    let r2 = r * r;
    kr1 * (kr1 * kr1 + 1.0) * (kappa * -2.0 * r).exp() / (r2 * r2 * r)
}

/// f̄_b at height h̄ for bound density ρ̄_rl.
pub fn binding_force<T: Scalar>(kappa: T, h0: T, h: T, bound_density: T) -> T {
    bound_density * force_per_bond(kappa, h0, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unshielded_limit_is_two_over_r5() {
        // K̄ = 0: (1)(2)/r⁵.
        let f = force_per_bond(0.0, 0.35, 0.15);
        assert!((f - 2.0 / 0.5f64.powi(5)).abs() < 1e-12);
    }

    #[test]
    fn min_switch_is_continuous() {
        let a = Supply::ReceptorLimited.bound_density(0.7, 0.7);
        let b = Supply::LigandLimited.bound_density(0.7, 0.7);
        assert_eq!(a, b);
        assert_eq!(Supply::at(0.8, 0.7), Supply::LigandLimited);
    }
}

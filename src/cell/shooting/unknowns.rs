//! The eight unknowns of the shooting problem (MODEL.md §6), by name.

use crate::model::equations::ContactRegion;
use crate::model::Params;
use crate::numerics::dual::Scalar;
use nalgebra::DVector;
use std::f64::consts::FRAC_PI_2;

/// Number of unknowns and residuals.
pub const UNKNOWNS: usize = 8;

/// The eight unknowns. Internally the contact front is carried as δ = π − φ_c and the
/// fluid pressure as P0 p̄_f: both stay well conditioned where φ_c → π and P0 → 0.
///
/// Over a dual scalar they carry the directions a sensitivity is taken along.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unknowns<T = f64> {
    /// λ_B, stretch at the bottom pole (contact).
    pub stretch_bottom: T,
    /// ρ̄_B, receptor density on the contact.
    pub density_bottom: T,
    /// h̄_T, height of the top pole.
    pub height_top: T,
    /// λ_T, stretch at the top pole.
    pub stretch_top: T,
    /// ρ̄_T, receptor density at the top pole.
    pub density_top: T,
    /// δ = π − φ_c, the contact front measured from the bottom pole (0: point contact).
    pub contact_angle: T,
    /// P0 p̄_f, fluid pressure in units of K_m/R.
    pub pressure_km: T,
    /// φ_s, the shielding front.
    pub shielding_front: T,
}

impl<T: Scalar> Unknowns<T> {
    /// The contact region these unknowns describe, over their scalar.
    pub fn contact_of(&self) -> ContactRegion<T> {
        ContactRegion {
            stretch: self.stretch_bottom,
            density: self.density_bottom,
            angle: self.contact_angle,
            supply: None,
        }
    }

    /// The values alone.
    pub fn values(&self) -> Unknowns {
        Unknowns::from_array(self.to_array().map(T::re))
    }

    /// As an array (order of the indices).
    pub fn to_array(&self) -> [T; UNKNOWNS] {
        let mut a = [self.stretch_bottom; UNKNOWNS];
        a[Unknowns::DENSITY_BOTTOM] = self.density_bottom;
        a[Unknowns::HEIGHT_TOP] = self.height_top;
        a[Unknowns::STRETCH_TOP] = self.stretch_top;
        a[Unknowns::DENSITY_TOP] = self.density_top;
        a[Unknowns::CONTACT_ANGLE] = self.contact_angle;
        a[Unknowns::PRESSURE_KM] = self.pressure_km;
        a[Unknowns::SHIELDING_FRONT] = self.shielding_front;
        a
    }

    /// From an array in the order of the indices.
    pub fn from_array(x: [T; UNKNOWNS]) -> Self {
        Unknowns {
            stretch_bottom: x[Unknowns::STRETCH_BOTTOM],
            density_bottom: x[Unknowns::DENSITY_BOTTOM],
            height_top: x[Unknowns::HEIGHT_TOP],
            stretch_top: x[Unknowns::STRETCH_TOP],
            density_top: x[Unknowns::DENSITY_TOP],
            contact_angle: x[Unknowns::CONTACT_ANGLE],
            pressure_km: x[Unknowns::PRESSURE_KM],
            shielding_front: x[Unknowns::SHIELDING_FRONT],
        }
    }
}

impl Unknowns {
    /// Index of λ_B in the unknowns' vector.
    pub const STRETCH_BOTTOM: usize = 0;
    /// Index of ρ̄_B.
    pub const DENSITY_BOTTOM: usize = 1;
    /// Index of h̄_T.
    pub const HEIGHT_TOP: usize = 2;
    /// Index of λ_T.
    pub const STRETCH_TOP: usize = 3;
    /// Index of ρ̄_T.
    pub const DENSITY_TOP: usize = 4;
    /// Index of δ = π − φ_c.
    pub const CONTACT_ANGLE: usize = 5;
    /// Index of P0 p̄_f.
    pub const PRESSURE_KM: usize = 6;
    /// Index of φ_s.
    pub const SHIELDING_FRONT: usize = 7;

    /// The unknowns' names with their symbols, in the order of their indices.
    pub const NAMES: [&'static str; UNKNOWNS] = [
        "the stretch at the bottom pole λ_B",
        "the receptor density on the contact ρ̄_B",
        "the height h̄_T",
        "the stretch at the top pole λ_T",
        "the receptor density at the top ρ̄_T",
        "the contact angle δ",
        "the pressure P0 p̄_f",
        "the shielding front φ_s",
    ];

    /// The free inflated sphere: λ ≡ r̄₀/2, ρ̄ ≡ 1, p̄_f = 1, h̄_T = 1, φ_c = π, φ_s = π/2.
    pub fn free_sphere(p: &Params) -> Self {
        Unknowns {
            stretch_bottom: p.r0 / 2.0,
            density_bottom: 1.0,
            height_top: 1.0,
            stretch_top: p.r0 / 2.0,
            density_top: 1.0,
            contact_angle: 0.0,
            pressure_km: p.p0(),
            shielding_front: FRAC_PI_2,
        }
    }

    /// As a vector (order of the fields).
    pub fn to_vector(&self) -> DVector<f64> {
        DVector::from_column_slice(&self.to_array())
    }

    /// From a vector or slice (order of the fields; a longer one's first eight).
    pub fn from_slice(x: &[f64]) -> Self {
        Unknowns::from_array(std::array::from_fn(|i| x[i]))
    }

    /// The direction in which the solution leaves the free sphere as ρ̄_l grows from 0, as
    /// a tangent (x, ρ̄_l): the sphere's null vector, along the contact angle δ alone
    /// (π − φ_c ∝ √ρ̄_l, a fold-like start with dρ̄_l/ds = 0).
    pub fn free_sphere_tangent() -> DVector<f64> {
        let mut t = DVector::zeros(UNKNOWNS + 1);
        t[Self::CONTACT_ANGLE] = 1.0;
        t
    }

    /// The saturation-kink test function ρ̄_B − ρ̄_l at unknowns `x` (MODEL.md §7): it
    /// changes sign where the supply switches from ligand- to receptor-limited.
    pub fn kink_test(x: &DVector<f64>, rho_l: f64) -> f64 {
        x[Self::DENSITY_BOTTOM] - rho_l
    }

    /// The contact region these unknowns describe.
    pub fn contact(&self) -> ContactRegion {
        self.contact_of()
    }
}

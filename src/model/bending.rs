//! The membrane with bending stiffness (MODEL.md §11): the shape equation in place of the
//! Laplace law, the curvature states C and G, the top pole's series start and the contact
//! edge with its line reaction.
//!
//! The whole free membrane is written in the polar angle φ from the top pole, with the
//! tangent angle τ from 0 (top) to π (contact). Unlike the fluid model's two segments,
//! which start at their poles, the bending problem is integrated in pieces between
//! matching nodes (the boundary layer of width ℓ = √(κ̄_b/σ̄) at the contact's edge makes
//! long shots ill-conditioned), so every piece runs forward in φ and none starts at the
//! bottom pole: the contact edge is an end, at a finite contact radius.

use super::binding::{binding_force, Supply};
use super::membrane::{hoop_stretch, Dilation};
use super::params::Groups;
use crate::numerics::ode::OdeSystem;
use std::f64::consts::PI;

/// Length of the bending state: seven membrane states and four quadratures.
pub const BENDING_DIM: usize = 11;

/// The membrane states that are matched at a node (ū, h̄, λ, τ, ρ̄, C, G).
pub const MATCHED: usize = 7;

/// Indices into the bending state.
pub mod bidx {
    /// ū, radius.
    pub const RADIUS: usize = 0;
    /// h̄, height above the substrate.
    pub const HEIGHT: usize = 1;
    /// λ, meridional stretch.
    pub const STRETCH: usize = 2;
    /// τ, tangent angle (0 at the top pole, π on the contact).
    pub const ANGLE: usize = 3;
    /// ρ̄, spatial receptor density.
    pub const DENSITY: usize = 4;
    /// C = c_s + c_φ, the mean curvature's double.
    pub const CURVATURE: usize = 5;
    /// G = dC/ds̄.
    pub const CURVATURE_RATE: usize = 6;
    /// Enclosed volume V̄ swept so far.
    pub const VOLUME: usize = 7;
    /// Receptor number N so far.
    pub const RECEPTORS: usize = 8;
    /// Vertical binding force ∫ γ̄ f̄_b cos²τ dā so far, in units of (K_m/R)(2r₀)².
    pub const BINDING: usize = 9;
    /// Bending energy ∫ (κ̄_b/2) C² dā so far, in units of K_m (2r₀)².
    pub const ENERGY: usize = 10;
}

/// The free membrane with bending, on one side of the shielding front.
#[derive(Debug, Clone, Copy)]
pub struct BendingMembrane {
    /// The seven groups.
    pub groups: Groups<f64>,
    /// κ̄_b > 0.
    pub kappa_b: f64,
    /// Fluid pressure P0 p̄_f in units of K_m/R.
    pub pressure_km: f64,
    /// Above the shielding front: no binding force.
    pub shielded: bool,
}

/// What the equations need at one point besides the state: the derived quantities.
#[derive(Debug, Clone, Copy)]
pub struct BendingLocal {
    /// Hoop stretch μ.
    pub hoop: f64,
    /// J, J_sp, J_e.
    pub dilation: Dilation<f64>,
    /// Tension σ̄ (uniform on a solution).
    pub tension: f64,
    /// Binding force f̄_b (zero where shielded).
    pub binding: f64,
    /// Meridional curvature c_s = C − c_φ.
    pub meridional: f64,
    /// Circumferential curvature c_φ = sin τ / ū.
    pub circumferential: f64,
}

impl BendingMembrane {
    /// The derived quantities at φ in `supply`.
    pub fn local(&self, supply: Supply, phi: f64, y: &[f64; BENDING_DIM]) -> BendingLocal {
        let p = &self.groups;
        let stretch = y[bidx::STRETCH];
        let hoop = hoop_stretch(p.r0, y[bidx::RADIUS], phi.sin());
        let dilation = Dilation::new(p.zeta, stretch, hoop, y[bidx::DENSITY]);
        let binding = if self.shielded {
            0.0
        } else {
            binding_force(
                p.kappa,
                p.h0,
                y[bidx::HEIGHT],
                supply.bound_density(y[bidx::DENSITY], p.rho_l),
            )
        };
        let circumferential = y[bidx::ANGLE].sin() / y[bidx::RADIUS];
        BendingLocal {
            hoop,
            dilation,
            tension: dilation.tension(),
            binding,
            meridional: y[bidx::CURVATURE] - circumferential,
            circumferential,
        }
    }

    /// dy/dφ.
    pub fn rates(&self, supply: Supply, phi: f64, y: &[f64; BENDING_DIM]) -> [f64; BENDING_DIM] {
        let p = &self.groups;
        let l = self.local(supply, phi, y);
        let (sin_phi, cos_phi) = phi.sin_cos();
        let (sin_t, cos_t) = y[bidx::ANGLE].sin_cos();
        let radius = y[bidx::RADIUS];
        let stretch = y[bidx::STRETCH];
        let density = y[bidx::DENSITY];
        let curvature = y[bidx::CURVATURE];
        let rate = y[bidx::CURVATURE_RATE];
        let arc = stretch / p.r0; // ds̄/dφ
                                  // The normal load r̄₀ (P0 p̄_f − γ̄ f̄_b cos τ): pressure and the binding force's normal
                                  // component, in the units of σ̄ C.
        let load = p.r0 * (self.pressure_km - p.gamma * l.binding * cos_t);
        let density_rate = p.gamma3 * stretch * l.binding * sin_t;
        let hoop_rate = (stretch * cos_t - l.hoop * cos_phi) / sin_phi;
        let total = l.dilation.total;
        let stretch_rate = (p.zeta * total * total * density_rate - stretch * hoop_rate) / l.hoop;
        let split = l.meridional - l.circumferential;
        // The shape equation σ̄ C − κ̄_b [Δ_s C + ½ C (c_s − c_φ)²] = load, with
        // Δ_s C = dG/ds̄ + (cos τ / ū) G.
        let rate_rate = (l.tension * curvature - load) / self.kappa_b
            - 0.5 * curvature * split * split
            - cos_t / radius * rate;
        let area = 2.0 * PI * radius * arc; // dā/dφ
        [
            arc * cos_t,
            -arc * sin_t,
            stretch_rate,
            arc * l.meridional,
            density_rate,
            arc * rate,
            arc * rate_rate,
            PI * radius * radius * arc * sin_t,
            2.0 / p.r0 * density * radius * stretch,
            p.gamma * l.binding * cos_t * cos_t * area,
            0.5 * self.kappa_b * curvature * curvature * area,
        ]
    }

    /// N_s = σ̄ + (κ̄_b/2)(c_φ² − c_s²), the meridional stress resultant.
    pub fn meridional_stress(&self, l: &BendingLocal) -> f64 {
        l.tension
            + 0.5
                * self.kappa_b
                * (l.circumferential * l.circumferential - l.meridional * l.meridional)
    }

    /// The vertical force carried across the parallel circle at a state,
    /// 2π ū (−N_s sin τ + κ̄_b G cos τ) (MODEL.md §11), in units of K_m (2r₀).
    pub fn carried_force(&self, l: &BendingLocal, y: &[f64; BENDING_DIM]) -> f64 {
        let (sin_t, cos_t) = y[bidx::ANGLE].sin_cos();
        2.0 * PI
            * y[bidx::RADIUS]
            * (-self.meridional_stress(l) * sin_t + self.kappa_b * y[bidx::CURVATURE_RATE] * cos_t)
    }
}

impl OdeSystem<BENDING_DIM> for BendingMembrane {
    type Mode = Supply;
    fn rhs(&self, mode: Supply, t: f64, y: &[f64; BENDING_DIM]) -> [f64; BENDING_DIM] {
        self.rates(mode, t, y)
    }
    fn switching(&self, mode: Supply, y: &[f64; BENDING_DIM]) -> Option<f64> {
        if self.shielded {
            return None;
        }
        let excess = y[bidx::DENSITY] - self.groups.rho_l;
        Some(match mode {
            Supply::LigandLimited => excess,
            Supply::ReceptorLimited => -excess,
        })
    }
    fn next_mode(&self, mode: Supply) -> Supply {
        match mode {
            Supply::LigandLimited => Supply::ReceptorLimited,
            Supply::ReceptorLimited => Supply::LigandLimited,
        }
    }
}

/// The regular top pole: its unknowns and the series that starts the integration off it.
#[derive(Debug, Clone, Copy)]
pub struct TopPole {
    /// h̄_T.
    pub height: f64,
    /// λ_T.
    pub stretch: f64,
    /// ρ̄_T.
    pub density: f64,
    /// C_T = 2 k₁, the curvature at the pole.
    pub curvature: f64,
}

impl TopPole {
    /// The state at polar angle `phi` (small) from the pole's series, and the
    /// quadratures of the cap [0, φ] (MODEL.md §11, carried one order further).
    ///
    /// In the arclength s̄ from the pole, with k₁ = C_T/2 and the shielded membrane's
    /// σ̄ and ρ̄ = ρ̄_T uniform (so J = λ μ = λ_T² throughout the cap):
    /// - C = C_T + c₂ s̄² + c₄ s̄⁴ and G = 2c₂ s̄ + 4c₄ s̄³, with
    ///   c₂ = (σ̄ C_T − r̄₀ P0 p̄_f)/(4κ̄_b) (half the naive value: −(cos τ/ū)G → −2c₂ at
    ///   the pole) and, from the s̄² terms of the G equation with cos τ/ū = (1 − k₁²s̄²/3)/s̄,
    ///   c₄ = c₂ (σ̄/κ̄_b + 2k₁²/3)/16. Its next term is smaller by about (s̄/ℓ)²/36:
    ///   the start is placed where that is far below the tolerance.
    /// - τ = k₁ s̄ + (c₂/4) s̄³ (c_s + c_φ = C to that order), ū = s̄ − k₁² s̄³/6,
    ///   h̄ = h̄_T − k₁ s̄²/2 − (c₂/4 − k₁³/6) s̄⁴/4.
    /// - φ(s̄) = b s̄ (1 + ε s̄²) with b = r̄₀/λ_T and ε = (b² − k₁²)/24, from
    ///   dφ/ds̄ = r̄₀/λ = b² ū / sin φ; inverted here for s̄(φ). λ = λ_T² sin φ/(r̄₀ ū)
    ///   exactly (J uniform).
    pub fn start(
        &self,
        groups: &Groups<f64>,
        kappa_b: f64,
        pressure_km: f64,
        phi: f64,
    ) -> [f64; BENDING_DIM] {
        let k1 = 0.5 * self.curvature;
        let b = groups.r0 / self.stretch;
        let eps = (b * b - k1 * k1) / 24.0;
        let s0 = phi / b;
        let s = s0 * (1.0 - eps * s0 * s0);
        let tension =
            Dilation::new(groups.zeta, self.stretch, self.stretch, self.density).tension();
        let c2 = (tension * self.curvature - groups.r0 * pressure_km) / (4.0 * kappa_b);
        let c4 = c2 * (tension / kappa_b + 2.0 * k1 * k1 / 3.0) / 16.0;
        let (s2, s3) = (s * s, s * s * s);
        let radius = s - k1 * k1 * s3 / 6.0;
        let angle = k1 * s + 0.25 * c2 * s3;
        let height = self.height - 0.5 * k1 * s2 - (0.25 * c2 - k1 * k1 * k1 / 6.0) * s2 * s2 / 4.0;
        let stretch = self.stretch * self.stretch * phi.sin() / (groups.r0 * radius);
        let curvature = self.curvature + c2 * s2 + c4 * s2 * s2;
        let rate = 2.0 * c2 * s + 4.0 * c4 * s3;
        // The cap's quadratures: V̄ = π ∫ ū² sin τ ds̄ ≈ π k₁ s̄⁴/4, N = 2 ∫ ρ̄ ū ds̄ =
        // ρ̄_T (s̄² − k₁² s̄⁴/12), the bending energy (κ̄_b/2) C_T² π s̄²; no binding.
        let volume = PI * k1 * s2 * s2 / 4.0;
        let receptors = self.density * (s2 - k1 * k1 * s2 * s2 / 12.0);
        let energy = 0.5 * kappa_b * self.curvature * self.curvature * PI * s2;
        [
            radius,
            height,
            stretch,
            angle,
            self.density,
            curvature,
            rate,
            volume,
            receptors,
            0.0,
            energy,
        ]
    }
}

/// The contact edge at φ_c: the flat contact region's closed form (MODEL.md §5) met with
/// C = `edge_curvature` (0: the C² edge of the obstacle problem) and G = G_c.
pub fn edge_state(
    groups: &Groups<f64>,
    stretch_bottom: f64,
    density_bottom: f64,
    contact_front: f64,
    edge_curvature: f64,
    edge_rate: f64,
) -> [f64; MATCHED] {
    [
        2.0 * stretch_bottom / groups.r0 * (0.5 * contact_front).cos(),
        0.0,
        stretch_bottom * (0.5 * contact_front).sin(),
        PI,
        density_bottom,
        edge_curvature,
        edge_rate,
    ]
}

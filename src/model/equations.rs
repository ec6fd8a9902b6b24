//! Equations of the free membrane (MODEL.md §4), their pole limits, and the contact
//! region in closed form (§5).
//!
//! Both shooting segments are written from their own pole outwards: the top segment in
//! the polar angle φ from the top pole, the bottom segment in ψ = π − φ from the bottom
//! pole, with the tangent angle measured so that it starts at 0 (τ on top, θ = π − τ at
//! the bottom). Then the trigonometry near either pole is exact to rounding, and one
//! right-hand side serves both sides with a sign.
//!
//! Pressures and forces are carried in the finite units K_m/R (`pressure_km` = P0 p̄_f),
//! which stay well conditioned as P0 → 0 (MODEL.md §5).

//!
//! Everything here is written over [`Scalar`]: with `f64` it computes values, with a dual
//! number their exact derivatives too (branches are taken on the values).

use super::binding::{binding_force, Supply};
use super::membrane::{hoop_stretch, Dilation};
use super::params::{Groups, Params};
use crate::numerics::dual::Scalar;
use std::f64::consts::PI;

/// Length of the integrated state vector.
pub const STATE_DIM: usize = 8;

/// Indices into the integrated state: five membrane states and three quadratures.
pub mod idx {
    /// ū, radius.
    pub const RADIUS: usize = 0;
    /// h̄, height above the substrate.
    pub const HEIGHT: usize = 1;
    /// λ, meridional stretch.
    pub const STRETCH: usize = 2;
    /// Tangent angle from the segment's pole: τ on top, θ = π − τ at the bottom.
    pub const ANGLE: usize = 3;
    /// ρ̄, spatial receptor density.
    pub const DENSITY: usize = 4;
    /// Enclosed volume V̄ swept so far.
    pub const VOLUME: usize = 5;
    /// Receptor number N so far.
    pub const RECEPTORS: usize = 6;
    /// Vertical binding force ∫ γ̄ f̄_b cos²τ dā so far, in units of (K_m/R)(2r₀)².
    pub const BINDING: usize = 7;
}

/// Below this pole distance the 0/0 forms are replaced by their limits.
const POLE_EPS: f64 = 1e-13;

/// Which shooting segment a state belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// From the top pole φ = 0 down to the shielding front; shielded, no binding force.
    Top,
    /// From the contact front up to the shielding front; exposed to the substrate.
    Bottom,
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Side::Top => "top",
            Side::Bottom => "bottom",
        })
    }
}

impl Side {
    /// +1 on top, −1 at the bottom: the sign that maps the bottom's (ψ, θ) to (φ, τ).
    fn sign(self) -> f64 {
        match self {
            Side::Top => 1.0,
            Side::Bottom => -1.0,
        }
    }
}

/// The free membrane of one segment at fixed parameters and fluid pressure.
#[derive(Debug, Clone, Copy)]
pub struct FreeMembrane<T = f64> {
    /// The seven groups.
    pub groups: Groups<T>,
    /// Fluid pressure P0 p̄_f in units of K_m/R.
    pub pressure_km: T,
    /// Which segment.
    pub side: Side,
}

/// Derived quantities at one point of the free membrane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Local<T = f64> {
    /// Hoop stretch μ.
    pub hoop: T,
    /// J, J_sp, J_e.
    pub dilation: Dilation<T>,
    /// Tension σ̄.
    pub tension: T,
    /// Binding force f̄_b (zero where shielded).
    pub binding: T,
}

impl FreeMembrane {
    /// The membrane at `params` (values).
    pub fn at(params: &Params, pressure_km: f64, side: Side) -> Self {
        FreeMembrane {
            groups: params.groups(),
            pressure_km,
            side,
        }
    }
}

impl<T: Scalar> FreeMembrane<T> {
    /// Local quantities at pole distance `q` on the given side of the min() switch.
    pub fn local(&self, supply: Supply, q: T, y: &[T; STATE_DIM]) -> Local<T> {
        self.local_at(supply, q.sin(), y)
    }

    /// [`FreeMembrane::local`] with sin q given (the right-hand side has it already).
    fn local_at(&self, supply: Supply, sin_q: T, y: &[T; STATE_DIM]) -> Local<T> {
        let p = &self.groups;
        let stretch = y[idx::STRETCH];
        let hoop = if sin_q.re() < POLE_EPS {
            stretch // μ → λ at a pole
        } else {
            hoop_stretch(p.r0, y[idx::RADIUS], sin_q)
        };
        let dilation = Dilation::new(p.zeta, stretch, hoop, y[idx::DENSITY]);
        let binding = match self.side {
            Side::Top => T::constant(0.0),
            Side::Bottom => binding_force(
                p.kappa,
                p.h0,
                y[idx::HEIGHT],
                supply.bound_density(y[idx::DENSITY], p.rho_l),
            ),
        };
        Local {
            hoop,
            dilation,
            tension: dilation.tension(),
            binding,
        }
    }

    /// d y / d q, with q the distance from this segment's pole.
    pub fn rhs(&self, supply: Supply, q: T, y: &[T; STATE_DIM]) -> [T; STATE_DIM] {
        let p = &self.groups;
        let s = self.side.sign();
        let (sin_q, cos_q) = q.sin_cos();
        let Local {
            hoop,
            dilation,
            tension,
            binding,
        } = self.local_at(supply, sin_q, y);
        let (sin_t, cos_t) = y[idx::ANGLE].sin_cos();
        let radius = y[idx::RADIUS];
        let stretch = y[idx::STRETCH];
        let density = y[idx::DENSITY];

        // Normal load: fluid pressure and the normal component −f̄_b cos τ of the binding force.
        // (Constants multiply from the right, in the order of the f64 code before: the
        // values are bit for bit what they were.)
        let normal_load = self.pressure_km - p.gamma * s * binding * cos_t;
        let density_rate = p.gamma3 * s * stretch * binding * sin_t;
        let (angle_rate, hoop_rate) = if sin_q.re() < POLE_EPS {
            // sin τ / sin φ → τ'(0) and μ' → 0 at a pole (even in q).
            (stretch * normal_load / (tension * 2.0), T::constant(0.0))
        } else {
            let hoop_curvature = sin_t / sin_q;
            (
                stretch / (hoop * tension) * (hoop * normal_load - tension * hoop_curvature),
                (stretch * cos_t - hoop * cos_q) / sin_q,
            )
        };
        let total = dilation.total;
        let stretch_rate = (p.zeta * total * total * density_rate - stretch * hoop_rate) / hoop;
        let arc = stretch / p.r0; // d(arc length)/dq
        [
            arc * cos_t,
            arc * -s * sin_t,
            stretch_rate,
            angle_rate,
            density_rate,
            radius * PI * radius * arc * sin_t,
            p.r0.recip_times(2.0) * density * radius * stretch,
            p.gamma * binding * cos_t * cos_t * 2.0 * PI * radius * arc,
        ]
    }
}

/// The flat contact region φ ∈ [φ_c, π] in closed form (MODEL.md §5).
#[derive(Debug, Clone, Copy)]
pub struct ContactRegion<T = f64> {
    /// Stretch at the bottom pole λ_B (J_B = λ_B²).
    pub stretch: T,
    /// Uniform receptor density ρ̄_B.
    pub density: T,
    /// Contact angle δ = π − φ_c, measured from the bottom pole.
    pub angle: T,
    /// The side of min(ρ̄_B, ρ̄_l) the contact's binding takes: `None` for the side its
    /// values are on; a side, to differentiate one side of the kink ρ̄_B = ρ̄_l (each
    /// side's law continued smoothly past it).
    pub supply: Option<Supply>,
}

impl ContactRegion {
    /// Radius of the contact ū_c = (2λ_B/r̄₀) cos(φ_c/2) = (2λ_B/r̄₀) sin(δ/2).
    pub fn radius(&self, p: &Params) -> f64 {
        self.radius_of(&p.groups())
    }

    /// Binding force on the contact, f̄_b(h̄ = 0, min(ρ̄_B, ρ̄_l)).
    pub fn binding(&self, p: &Params) -> f64 {
        self.binding_of(&p.groups())
    }

    /// Contact pressure in units of K_m/R: P0 p̄_c = P0 p̄_f + γ̄ f̄_b(0, ρ̄_B).
    pub fn pressure_km(&self, p: &Params, fluid_pressure_km: f64) -> f64 {
        fluid_pressure_km + p.gamma * self.binding(p)
    }

    /// State at the contact front, the start of the bottom segment, including the
    /// contact's share of receptor number (ρ̄_B ū_c²) and of the binding force.
    pub fn edge_state(&self, p: &Params) -> [f64; STATE_DIM] {
        self.edge_state_of(&p.groups())
    }

    /// Start of the bottom segment: see [`ContactRegion::start_of`].
    pub fn start(&self, p: &Params, pressure_km: f64) -> (f64, [f64; STATE_DIM]) {
        self.start_of(&p.groups(), pressure_km)
    }
}

impl<T: Scalar> ContactRegion<T> {
    /// [`ContactRegion::radius`] over any scalar.
    pub fn radius_of(&self, p: &Groups<T>) -> T {
        self.stretch * 2.0 / p.r0 * (self.angle * 0.5).sin()
    }

    /// The side of min(ρ̄_B, ρ̄_l) the contact is on: [`ContactRegion::supply`] where it is
    /// set, else the values' side (ties are receptor-limited).
    pub fn supply_of(&self, p: &Groups<T>) -> Supply {
        self.supply
            .unwrap_or_else(|| Supply::at(self.density.re(), p.rho_l.re()))
    }

    /// [`ContactRegion::binding`] over any scalar, on the side [`ContactRegion::supply_of`]
    /// gives.
    pub fn binding_of(&self, p: &Groups<T>) -> T {
        let bound = self.supply_of(p).bound_density(self.density, p.rho_l);
        binding_force(p.kappa, p.h0, T::constant(0.0), bound)
    }

    /// [`ContactRegion::edge_state`] over any scalar.
    pub fn edge_state_of(&self, p: &Groups<T>) -> [T; STATE_DIM] {
        let radius = self.radius_of(p);
        let area = radius * PI * radius;
        let mut y = [T::constant(0.0); STATE_DIM];
        y[idx::RADIUS] = radius;
        y[idx::HEIGHT] = T::constant(0.0);
        y[idx::STRETCH] = self.stretch * (self.angle * 0.5).cos();
        y[idx::ANGLE] = T::constant(0.0);
        y[idx::DENSITY] = self.density;
        y[idx::VOLUME] = T::constant(0.0);
        y[idx::RECEPTORS] = self.density * radius * radius;
        y[idx::BINDING] = p.gamma * self.binding_of(p) * area;
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere_state(p: &Params, phi: f64) -> [f64; STATE_DIM] {
        let mut y = [0.0; STATE_DIM];
        y[idx::RADIUS] = 0.5 * phi.sin();
        y[idx::HEIGHT] = 0.5 * (1.0 + phi.cos());
        y[idx::STRETCH] = p.r0 / 2.0;
        y[idx::ANGLE] = phi;
        y[idx::DENSITY] = 1.0;
        y
    }

    #[test]
    fn sphere_is_a_fixed_shape_of_the_rhs() {
        let p = Params::default().with(crate::model::ParamName::RhoL, 0.0);
        let m = FreeMembrane {
            groups: p.groups(),
            pressure_km: p.p0(),
            side: Side::Top,
        };
        for phi in [0.0, 0.3, 1.0, 1.5] {
            let y = sphere_state(&p, phi);
            let d = m.rhs(Supply::ReceptorLimited, phi, &y);
            assert!((d[idx::RADIUS] - 0.5 * phi.cos()).abs() < 1e-14);
            assert!((d[idx::HEIGHT] + 0.5 * phi.sin()).abs() < 1e-14);
            assert!(d[idx::STRETCH].abs() < 1e-13);
            assert!((d[idx::ANGLE] - 1.0).abs() < 1e-13, "{}", d[idx::ANGLE]);
        }
    }

    /// The closed-form cap solves the top equations: integrate them from φ = 0.2 (where the
    /// cap gives the start) with a tight RK4 and compare at φ = 1.4.
    #[test]
    fn shielded_cap_solves_the_top_equations() {
        let p = Params::default();
        let pressure = 0.9 * p.p0();
        let cap = ShieldedCap::new(&p, 0.97, 1.52, 0.98, pressure).unwrap();
        let m = FreeMembrane {
            groups: p.groups(),
            pressure_km: pressure,
            side: Side::Top,
        };
        let (a, b, n) = (0.2, 1.4, 2000);
        let mut y = cap.state(a).unwrap();
        let h = (b - a) / n as f64;
        for k in 0..n {
            let q = a + k as f64 * h;
            let f = |q: f64, y: &[f64; STATE_DIM]| m.rhs(Supply::ReceptorLimited, q, y);
            let add = |y: &[f64; STATE_DIM], k: &[f64; STATE_DIM], s: f64| {
                let mut o = *y;
                for i in 0..STATE_DIM {
                    o[i] += s * k[i];
                }
                o
            };
            let k1 = f(q, &y);
            let k2 = f(q + h / 2.0, &add(&y, &k1, h / 2.0));
            let k3 = f(q + h / 2.0, &add(&y, &k2, h / 2.0));
            let k4 = f(q + h, &add(&y, &k3, h));
            for i in 0..STATE_DIM {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        let exact = cap.state(b).unwrap();
        for i in 0..STATE_DIM {
            assert!(
                (y[i] - exact[i]).abs() < 1e-11,
                "component {i}: {} vs {}",
                y[i],
                exact[i]
            );
        }
    }

    #[test]
    fn contact_edge_continues_the_closed_form() {
        let p = Params::default();
        let c = ContactRegion {
            stretch: 1.6,
            density: 1.2,
            angle: 0.3,
            supply: None,
        };
        let y = c.edge_state(&p);
        // μ from the edge state equals λ_B / sin(φ_c/2), so J = λ_B² there.
        let phi_c = PI - 0.3;
        let mu = p.r0 * y[idx::RADIUS] / phi_c.sin();
        assert!((mu - 1.6 / (phi_c / 2.0).sin()).abs() < 1e-13);
        assert!((mu * y[idx::STRETCH] - 1.6 * 1.6).abs() < 1e-13);
    }
}

/// The shielded top segment in closed form. With f̄_b = 0, ρ̄ is constant (ρ̄' = 0) and so,
/// σ̄ being a first integral, J = λ_T² is uniform; uniform tension and pressure make the
/// cap spherical (Laplace), of radius R_c = 2σ̄ / (r̄₀ P0 p̄_f), and equal area elements
/// map φ to τ by 1 − cos τ = J (1 − cos φ) / (r̄₀ R_c)². This is the exact solution of the
/// top equations from the pole, so no 0/0 start is integrated at all.
#[derive(Debug, Clone, Copy)]
pub struct ShieldedCap<T = f64> {
    /// h̄_T.
    pub height_top: T,
    /// λ_T.
    pub stretch_top: T,
    /// ρ̄_T.
    pub density: T,
    /// Uniform J = λ_T².
    pub dilation: T,
    /// Cap radius R_c.
    pub radius: T,
    /// r̄₀.
    r0: T,
}

impl ShieldedCap {
    /// The cap for given top-pole unknowns; `None` where σ̄ ≤ 0 or P0 p̄_f ≤ 0 (no cap).
    pub fn new(
        p: &Params,
        height_top: f64,
        stretch_top: f64,
        density: f64,
        pressure_km: f64,
    ) -> Option<Self> {
        Self::of(&p.groups(), height_top, stretch_top, density, pressure_km)
    }
}

impl<T: Scalar> ShieldedCap<T> {
    /// [`ShieldedCap::new`] over any scalar.
    pub fn of(
        p: &Groups<T>,
        height_top: T,
        stretch_top: T,
        density: T,
        pressure_km: T,
    ) -> Option<Self> {
        let dilation = stretch_top * stretch_top;
        let tension = Dilation::new(p.zeta, stretch_top, stretch_top, density).tension();
        if !(tension.re() > 0.0 && pressure_km.re() > 0.0) {
            return None;
        }
        Some(ShieldedCap {
            height_top,
            stretch_top,
            density,
            dilation,
            radius: tension * 2.0 / (p.r0 * pressure_km),
            r0: p.r0,
        })
    }

    /// State (with quadratures from the pole) at polar angle φ; `None` past the cap's end.
    pub fn state(&self, phi: T) -> Option<[T; STATE_DIM]> {
        let rc = self.radius;
        let half = (phi * 0.5).sin();
        // w = 1 − cos τ, computed without cancellation.
        let w = self.dilation * 2.0 * half * half / (self.r0 * rc).powi(2);
        if !(w.re() <= 2.0) {
            return None;
        }
        let sin_t = (w * w.rsub(2.0)).sqrt();
        let cos_t = w.rsub(1.0);
        let u = rc * sin_t;
        let stretch = if phi.re() == 0.0 {
            self.stretch_top
        } else {
            self.dilation * phi.sin() / (self.r0 * u)
        };
        let mut y = [T::constant(0.0); STATE_DIM];
        y[idx::RADIUS] = u;
        y[idx::HEIGHT] = self.height_top - rc * w;
        y[idx::STRETCH] = stretch;
        y[idx::ANGLE] = sin_t.atan2(cos_t);
        y[idx::DENSITY] = self.density;
        y[idx::VOLUME] = rc.powi(3) * PI * w * w * (w / 3.0).rsub(1.0);
        y[idx::RECEPTORS] = self.density * 2.0 * rc * rc * w;
        y[idx::BINDING] = T::constant(0.0);
        Some(y)
    }
}

/// Pole distance at which a point-contact bottom segment (δ = 0) starts from its series.
pub const BOTTOM_SERIES_START: f64 = 1e-7;

impl<T: Scalar> ContactRegion<T> {
    /// Start of the bottom segment: (ψ, state). For a finite contact this is the contact
    /// front in closed form; for a point contact (δ = 0) it is the two-term series of the
    /// regular solution at ψ = [`BOTTOM_SERIES_START`] (neglected terms O(ψ²) relative in λ
    /// and ρ̄, O(ψ³) in the others), so no step ever starts on the 0/0 pole.
    pub fn start_of(&self, p: &Groups<T>, pressure_km: T) -> (T, [T; STATE_DIM]) {
        if self.angle.re() > 0.0 {
            return (self.angle, self.edge_state_of(p));
        }
        let psi = BOTTOM_SERIES_START;
        let (lb, rho) = (self.stretch, self.density);
        let tension = Dilation::new(p.zeta, lb, lb, rho).tension();
        let f0 = self.binding_of(p);
        let curvature = lb * (pressure_km + p.gamma * f0) / (tension * 2.0);
        let slope = lb / p.r0;
        let mut y = [T::constant(0.0); STATE_DIM];
        y[idx::RADIUS] = slope * psi;
        y[idx::HEIGHT] = slope * 0.5 * curvature * psi * psi;
        y[idx::STRETCH] = lb;
        y[idx::ANGLE] = curvature * psi;
        y[idx::DENSITY] = rho - p.gamma3 * 0.5 * lb * f0 * curvature * psi * psi;
        y[idx::VOLUME] = slope.powi(3) * (0.25 * PI) * curvature * psi.powi(4);
        y[idx::RECEPTORS] = rho * slope * slope * psi * psi;
        y[idx::BINDING] = p.gamma * PI * f0 * slope * slope * psi * psi;
        (T::constant(psi), y)
    }
}

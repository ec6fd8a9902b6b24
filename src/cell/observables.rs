//! What a shooting solution means: the observables of MODEL.md §8, the identities every
//! correct solution satisfies (force balance, volume, receptor number, constant tension),
//! the validity conditions of §7 as signed margins, and the profiles along φ.

use super::shooting::{CellNode, Shot, Unknowns};
use crate::model::binding::{binding_force, Supply};
use crate::model::equations::{idx, ContactRegion, FreeMembrane, Side};
use crate::model::membrane::Dilation;
use crate::model::{Groups, Params};
use crate::numerics::dual::Scalar;
use serde::Serialize;
use std::f64::consts::PI;

/// Observables and identities of one solution (serialised by [`super::quantity::Quantity`]
/// names).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observables {
    /// F̄_ad, adhesion force in units of p_f0 (2r₀)².
    pub f_ad: f64,
    /// F̄_ad P0, adhesion force in units of (K_m/R)(2r₀)².
    pub f_ad_km: f64,
    /// p̄_f, fluid pressure in units of p_f0.
    pub p_f: f64,
    /// p̄_c, contact pressure in units of p_f0.
    pub p_c: f64,
    /// p̄_m = σ̄, membrane tension.
    pub p_m: f64,
    /// h̄_T, cell height.
    pub height: f64,
    /// ū_c, contact radius.
    pub u_c: f64,
    /// φ_c, contact front.
    pub phi_c: f64,
    /// φ_s, shielding front.
    pub phi_s: f64,
    /// ρ̄_B, receptor density on the contact.
    pub rho_b: f64,
    /// ρ̄_T, receptor density at the top.
    pub rho_t: f64,
    /// λ_B, stretch at the bottom pole.
    pub lambda_b: f64,
    /// λ_T, stretch at the top pole.
    pub lambda_t: f64,
    /// ‖residual‖∞.
    pub residual: f64,
    /// |F̄_ad − (γ̄/P0) ∫ f̄_b cos²τ dā| (global vertical equilibrium).
    pub force_balance_error: f64,
    /// |V̄/(π/6) − 1|.
    pub volume_error: f64,
    /// |N − 1|.
    pub receptor_error: f64,
    /// max |σ̄ − σ̄_B| along the membrane (σ̄ is a first integral).
    pub tension_spread: f64,
    /// What only a membrane with bending stiffness has (MODEL.md §11); `None` for the
    /// fluid model, whose records then read exactly as before.
    pub bending: Option<BendingTerms>,
}

/// The observables of a solution with bending beyond the fluid model's
/// ([`super::Quantity::BENDING`], in its order).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BendingTerms {
    /// q̄ = −κ̄_b G_c, the substrate's line reaction on the contact edge (units K_m;
    /// > 0 pushes the membrane up).
    pub edge_reaction: f64,
    /// G_c = dC/ds̄ at the edge.
    pub edge_curvature_rate: f64,
    /// C_T, the curvature at the top pole.
    pub top_curvature: f64,
    /// ∫ (κ̄_b/2) C² dā over the free membrane (units K_m (2r₀)²).
    pub bending_energy: f64,
    /// ℓ = √(κ̄_b/σ̄), the bending boundary layer's width (units 2r₀).
    pub boundary_layer: f64,
}

impl Observables {
    /// The solution's estimated error: the largest violation of its identities, each on
    /// the scale the integrator's tolerance (rtol = atol) applies to. The residual ‖r‖∞
    /// (continuity, volume and receptor number: O(1) quantities) as it is; the force
    /// balance error in the finite units of F̄_ad·P0, relative to 1 + |F̄_ad·P0|.
    pub fn estimated_error(&self, p0: f64) -> f64 {
        let force_km = self.force_balance_error * p0;
        self.residual.max(force_km / (1.0 + self.f_ad_km.abs()))
    }
}

/// A violated validity condition of MODEL.md §7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Violation {
    /// σ̄ ≤ 0: the membrane would be in compression.
    TensionNotPositive,
    /// h̄ ≤ 0 off the contact: the membrane would pass through the substrate.
    MembraneBelowSubstrate,
    /// ū ≤ 0 inside (0, π).
    RadiusNotPositive,
    /// 1 − ζ̄ J_e ρ̄ ≤ 0: receptors would need more than all of the area.
    ReceptorDilationSaturated,
    /// φ_s ≥ φ_c.
    ShieldingFrontBelowContact,
    /// φ_c > π.
    ContactBeyondPole,
    /// The identities (residual, volume, receptor number, force balance) miss the accuracy
    /// the method was asked for: the solution's estimated error exceeds its bound
    /// ([`super::Method::identity_bound`]). Reported on a solution; not a boundary that
    /// stops a branch. (Summaries of earlier versions call it `force_balance_unresolved`.)
    #[serde(alias = "force_balance_unresolved")]
    AccuracyNotMet,
    /// With bending (MODEL.md §11): the substrate's line reaction on the contact edge
    /// pulls (q̄ < 0), so the membrane next to the edge would pass through the substrate.
    EdgeReactionNegative,
}

impl std::fmt::Display for Violation {
    /// What fails, in words.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Violation::TensionNotPositive => "the membrane tension is no longer positive",
            Violation::MembraneBelowSubstrate => "the membrane reaches below the substrate",
            Violation::RadiusNotPositive => "the membrane radius is no longer positive",
            Violation::ReceptorDilationSaturated => {
                "the receptors would need more than all of the membrane area"
            }
            Violation::ShieldingFrontBelowContact => "the shielding front passes the contact front",
            Violation::ContactBeyondPole => "the contact front passes the bottom pole",
            Violation::AccuracyNotMet => {
                "the identities miss the requested accuracy: the estimated error exceeds its bound"
            }
            Violation::EdgeReactionNegative => {
                "the line reaction at the contact edge pulls the membrane down"
            }
        })
    }
}

impl Violation {
    /// Snake-case name, as in output files.
    pub fn name(self) -> &'static str {
        match self {
            Violation::TensionNotPositive => "tension_not_positive",
            Violation::MembraneBelowSubstrate => "membrane_below_substrate",
            Violation::RadiusNotPositive => "radius_not_positive",
            Violation::ReceptorDilationSaturated => "receptor_dilation_saturated",
            Violation::ShieldingFrontBelowContact => "shielding_front_below_contact",
            Violation::ContactBeyondPole => "contact_beyond_pole",
            Violation::AccuracyNotMet => "accuracy_not_met",
            Violation::EdgeReactionNegative => "edge_reaction_negative",
        }
    }

    /// The validity conditions of MODEL.md §7, in the order of [`Margins::values`] (the
    /// boundaries a branch stops at; [`Violation::AccuracyNotMet`] is not one).
    pub const ALL: [Violation; 6] = [
        Violation::TensionNotPositive,
        Violation::MembraneBelowSubstrate,
        Violation::RadiusNotPositive,
        Violation::ReceptorDilationSaturated,
        Violation::ShieldingFrontBelowContact,
        Violation::ContactBeyondPole,
    ];
}

/// Signed distances to each validity boundary: positive means valid (δ ≥ 0 for the
/// contact, where zero is the admissible point contact).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Margins {
    /// min σ̄.
    pub tension: f64,
    /// min h̄ off the contact (over the trajectory nodes).
    pub height: f64,
    /// min ū inside (0, π).
    pub radius: f64,
    /// min (1 − ζ̄ J_e ρ̄).
    pub receptor_room: f64,
    /// φ_c − φ_s.
    pub shielding_gap: f64,
    /// δ = π − φ_c.
    pub contact_angle: f64,
}

impl Margins {
    /// The margins in the order of [`Violation::ALL`].
    pub fn values(&self) -> [f64; 6] {
        [
            self.tension,
            self.height,
            self.radius,
            self.receptor_room,
            self.shielding_gap,
            self.contact_angle,
        ]
    }

    /// The violated conditions.
    pub fn violations(&self) -> Vec<Violation> {
        Violation::ALL
            .into_iter()
            .zip(self.values())
            .filter(|(v, m)| match v {
                Violation::ContactBeyondPole => *m < 0.0,
                _ => *m <= 0.0,
            })
            .map(|(v, _)| v)
            .collect()
    }
}

/// One row of a profile along φ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct ProfileRow {
    /// φ.
    pub phi: f64,
    /// ū.
    pub u: f64,
    /// h̄.
    pub h: f64,
    /// λ.
    pub lambda: f64,
    /// μ.
    pub mu: f64,
    /// τ.
    pub tau: f64,
    /// ρ̄.
    pub rho: f64,
    /// f̄_b.
    pub f_b: f64,
    /// J.
    pub j: f64,
    /// J_sp.
    pub j_sp: f64,
    /// J_e.
    pub j_e: f64,
}

impl ProfileRow {
    /// Column names for CSV output.
    pub const HEADER: &'static str = "phi,u,h,lambda,mu,tau,rho,f_b,J,J_sp,J_e";
}

/// The number of physical observables, [`super::Quantity::OBSERVABLES`].
pub const PHYSICAL: usize = 13;

/// The physical observables, in the order of [`super::Quantity::OBSERVABLES`], as the
/// closed forms of the unknowns and the groups they are, over any scalar: over a dual one
/// they carry their derivatives along the directions `x` and `groups` are seeded with.
/// `supply` holds the contact's binding on one side of min(ρ̄_B, ρ̄_l) (`None`: its values'
/// side).
pub fn physical<T: Scalar>(
    groups: &Groups<T>,
    x: &Unknowns<T>,
    supply: Option<Supply>,
) -> [T; PHYSICAL] {
    let g = groups;
    let r2 = g.r0 * g.r0;
    // P0 = p_f0 R / K_m, as Params::p0 computes it.
    let p0 = g.r0.recip_times(8.0) * (r2 / (g.zeta * r2 + 4.0) - 1.0);
    let contact = ContactRegion {
        supply,
        ..x.contact_of()
    };
    let u_c = contact.radius_of(g);
    let p_c_km = x.pressure_km + g.gamma * contact.binding_of(g);
    let f_ad_km = p_c_km * PI * u_c * u_c;
    let tension =
        Dilation::new(g.zeta, x.stretch_bottom, x.stretch_bottom, x.density_bottom).tension();
    [
        f_ad_km / p0,
        f_ad_km,
        x.pressure_km / p0,
        p_c_km / p0,
        tension,
        x.height_top,
        u_c,
        x.contact_angle.rsub(PI),
        x.shielding_front,
        x.density_bottom,
        x.density_top,
        x.stretch_bottom,
        x.stretch_top,
    ]
}

/// Observables of a converged shot (taken with nodes).
pub fn observables(p: &Params, x: &Unknowns, shot: &Shot) -> Observables {
    let p0 = p.p0();
    let [f_ad, f_ad_km, p_f, p_c, p_m, height, u_c, phi_c, phi_s, rho_b, rho_t, lambda_b, lambda_t] =
        physical(&p.groups(), x, None);
    let binding_km = shot.top_end[idx::BINDING] + shot.bottom_end[idx::BINDING];
    let tension_spread = shot.nodes.as_ref().map_or(0.0, |(top, bottom)| {
        nodes_with_side(top, bottom)
            .map(|(side, n)| (local(p, x, side, n).1.tension() - p_m).abs())
            .fold(0.0, f64::max)
    });
    Observables {
        f_ad,
        f_ad_km,
        p_f,
        p_c,
        p_m,
        height,
        u_c,
        phi_c,
        phi_s,
        rho_b,
        rho_t,
        lambda_b,
        lambda_t,
        residual: shot.residual.iter().fold(0.0, |m, r| m.max(r.abs())),
        force_balance_error: (f_ad_km - binding_km).abs() / p0,
        volume_error: shot.residual[5].abs(),
        receptor_error: shot.residual[6].abs(),
        tension_spread,
        bending: None,
    }
}

fn nodes_with_side<'a>(
    top: &'a [CellNode],
    bottom: &'a [CellNode],
) -> impl Iterator<Item = (Side, &'a CellNode)> {
    top.iter()
        .map(|n| (Side::Top, n))
        .chain(bottom.iter().map(|n| (Side::Bottom, n)))
}

fn local(p: &Params, x: &Unknowns, side: Side, n: &CellNode) -> (f64, Dilation) {
    let m = FreeMembrane::at(p, x.pressure_km, side);
    let l = m.local(n.mode, n.t, &n.y);
    (l.hoop, l.dilation)
}

/// Validity margins of a shot taken with nodes.
pub fn margins(p: &Params, x: &Unknowns, shot: &Shot) -> Margins {
    let mut m = Margins {
        tension: f64::INFINITY,
        height: f64::INFINITY,
        radius: f64::INFINITY,
        receptor_room: f64::INFINITY,
        shielding_gap: PI - x.contact_angle - x.shielding_front,
        contact_angle: x.contact_angle,
    };
    if let Some((top, bottom)) = &shot.nodes {
        for (k, (side, n)) in nodes_with_side(top, bottom).enumerate() {
            let (_, dil) = local(p, x, side, n);
            m.tension = m.tension.min(dil.tension());
            m.receptor_room = m
                .receptor_room
                .min(1.0 - p.zeta * dil.elastic * n.y[idx::DENSITY]);
            let at_pole = n.t == 0.0;
            let at_contact = side == Side::Bottom && k == top.len();
            if !at_pole {
                m.radius = m.radius.min(n.y[idx::RADIUS]);
            }
            if !at_contact {
                m.height = m.height.min(n.y[idx::HEIGHT]);
            }
        }
    }
    m
}

/// Samples of the contact region in a solution's profile.
pub const PROFILE_CONTACT_SAMPLES: usize = 24;

/// The profile along φ from the top pole to the bottom pole, contact included.
pub fn profile(p: &Params, x: &Unknowns, shot: &Shot, contact_samples: usize) -> Vec<ProfileRow> {
    let mut rows = Vec::new();
    let Some((top, bottom)) = &shot.nodes else {
        return rows;
    };
    let row = |side: Side, n: &CellNode| {
        let (hoop, dil) = local(p, x, side, n);
        let (phi, tau) = match side {
            Side::Top => (n.t, n.y[idx::ANGLE]),
            Side::Bottom => (PI - n.t, PI - n.y[idx::ANGLE]),
        };
        // Report f̄_b with the true min(), whatever mode the node was integrated in.
        let f_b = match side {
            Side::Top => 0.0,
            Side::Bottom => binding_force(
                p.kappa,
                p.h0,
                n.y[idx::HEIGHT],
                n.y[idx::DENSITY].min(p.rho_l),
            ),
        };
        ProfileRow {
            phi,
            u: n.y[idx::RADIUS],
            h: n.y[idx::HEIGHT],
            lambda: n.y[idx::STRETCH],
            mu: hoop,
            tau,
            rho: n.y[idx::DENSITY],
            f_b,
            j: dil.total,
            j_sp: dil.spontaneous,
            j_e: dil.elastic,
        }
    };
    rows.extend(top.iter().map(|n| row(Side::Top, n)));
    // Skip the bottom's end node: it duplicates the top's end at φ_s.
    rows.extend(bottom.iter().rev().skip(1).map(|n| row(Side::Bottom, n)));
    let c = x.contact();
    let dil = Dilation::new(p.zeta, c.stretch, c.stretch, c.density);
    let phi_c = PI - x.contact_angle;
    for k in 1..=contact_samples {
        let phi = phi_c + (PI - phi_c) * k as f64 / contact_samples as f64;
        let half_sin = (0.5 * phi).sin();
        rows.push(ProfileRow {
            phi,
            u: 2.0 * c.stretch / p.r0 * (0.5 * phi).cos().max(0.0),
            h: 0.0,
            lambda: c.stretch * half_sin,
            mu: c.stretch / half_sin,
            tau: PI,
            rho: c.density,
            f_b: c.binding(p),
            j: dil.total,
            j_sp: dil.spontaneous,
            j_e: dil.elastic,
        });
    }
    rows
}

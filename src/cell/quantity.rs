//! The names of what a solution reports, as types: every CSV header, JSON key, chart
//! label and scene keyword for an observable comes from here, and nowhere else.

use super::observables::{Observables, ProfileRow};
use crate::model::{ParamName, Params, Scales, SiParams};
use serde::{Deserialize, Serialize};

/// An observable or identity check of one solution (MODEL.md §7–§8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// F̄_ad in p_f0 (2r₀)².
    FAd,
    /// F̄_ad P0 in (K_m/R)(2r₀)².
    FAdKm,
    /// p̄_f.
    PF,
    /// p̄_c.
    PC,
    /// p̄_m = σ̄.
    PM,
    /// h̄_T.
    Height,
    /// ū_c.
    UC,
    /// φ_c.
    PhiC,
    /// φ_s.
    PhiS,
    /// ρ̄_B.
    RhoB,
    /// ρ̄_T.
    RhoT,
    /// λ_B.
    LambdaB,
    /// λ_T.
    LambdaT,
    /// ‖residual‖∞.
    Residual,
    /// Force balance error.
    ForceBalanceError,
    /// Volume error.
    VolumeError,
    /// Receptor number error.
    ReceptorError,
    /// Spread of the constant tension along the membrane.
    TensionSpread,
    /// q̄, the line reaction at the contact edge (bending only).
    EdgeReaction,
    /// G_c, the curvature's rate at the edge (bending only).
    EdgeCurvatureRate,
    /// C_T, the curvature at the top pole (bending only).
    TopCurvature,
    /// The bending energy (bending only).
    BendingEnergy,
    /// ℓ, the boundary layer's width (bending only).
    BoundaryLayer,
}

impl Quantity {
    /// All, in the order of JSON objects: the observables, then the checks.
    pub const ALL: [Quantity; 18] = [
        Quantity::FAd,
        Quantity::FAdKm,
        Quantity::PF,
        Quantity::PC,
        Quantity::PM,
        Quantity::Height,
        Quantity::UC,
        Quantity::PhiC,
        Quantity::PhiS,
        Quantity::RhoB,
        Quantity::RhoT,
        Quantity::LambdaB,
        Quantity::LambdaT,
        Quantity::Residual,
        Quantity::ForceBalanceError,
        Quantity::VolumeError,
        Quantity::ReceptorError,
        Quantity::TensionSpread,
    ];

    /// The physical observables (the first thirteen of [`Quantity::ALL`]).
    pub const OBSERVABLES: &'static [Quantity] =
        Quantity::ALL.split_at(super::observables::PHYSICAL).0;

    /// The identity checks every correct solution satisfies.
    pub const CHECKS: &'static [Quantity] = Quantity::ALL.split_at(super::observables::PHYSICAL).1;

    /// What only a solution with bending has ([`super::observables::BendingTerms`]): in
    /// records after [`Quantity::ALL`], and only where the solution has bending.
    pub const BENDING: [Quantity; 5] = [
        Quantity::EdgeReaction,
        Quantity::EdgeCurvatureRate,
        Quantity::TopCurvature,
        Quantity::BendingEnergy,
        Quantity::BoundaryLayer,
    ];

    /// The columns of a branch's CSV: all but the tension spread, an integrator
    /// diagnostic that the JSON records carry.
    pub const TABULATED: &'static [Quantity] = Quantity::ALL.split_at(17).0;

    /// The name in files, scenes and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::FAd => "F_ad",
            Quantity::FAdKm => "F_ad_km",
            Quantity::PF => "p_f",
            Quantity::PC => "p_c",
            Quantity::PM => "p_m",
            Quantity::Height => "height",
            Quantity::UC => "u_c",
            Quantity::PhiC => "phi_c",
            Quantity::PhiS => "phi_s",
            Quantity::RhoB => "rho_B",
            Quantity::RhoT => "rho_T",
            Quantity::LambdaB => "lambda_B",
            Quantity::LambdaT => "lambda_T",
            Quantity::Residual => "residual",
            Quantity::ForceBalanceError => "force_balance_error",
            Quantity::VolumeError => "volume_error",
            Quantity::ReceptorError => "receptor_error",
            Quantity::TensionSpread => "tension_spread",
            Quantity::EdgeReaction => "edge_reaction",
            Quantity::EdgeCurvatureRate => "edge_curvature_rate",
            Quantity::TopCurvature => "top_curvature",
            Quantity::BendingEnergy => "bending_energy",
            Quantity::BoundaryLayer => "boundary_layer",
        }
    }

    /// What it is, with its symbol and unit, for axis titles and tables.
    pub fn title(self) -> &'static str {
        match self {
            Quantity::FAd => "adhesion force F̄_ad [p_f0 (2r₀)²]",
            Quantity::FAdKm => "adhesion force F̄_ad·P0 [(K_m/R)(2r₀)²]",
            Quantity::PF => "fluid pressure p̄_f [p_f0]",
            Quantity::PC => "contact pressure p̄_c [p_f0]",
            Quantity::PM => "membrane tension p̄_m = σ̄",
            Quantity::Height => "cell height h̄_T",
            Quantity::UC => "contact radius ū_c [2r₀]",
            Quantity::PhiC => "contact front φ_c [rad]",
            Quantity::PhiS => "shielding front φ_s [rad]",
            Quantity::RhoB => "receptor density on the contact ρ̄_B",
            Quantity::RhoT => "receptor density at the top ρ̄_T",
            Quantity::LambdaB => "stretch at the bottom pole λ_B",
            Quantity::LambdaT => "stretch at the top pole λ_T",
            Quantity::Residual => "residual ‖r‖∞",
            Quantity::ForceBalanceError => "force balance error",
            Quantity::VolumeError => "volume error |V̄/(π/6) − 1|",
            Quantity::ReceptorError => "receptor number error |N − 1|",
            Quantity::TensionSpread => "tension spread max |σ̄ − σ̄_B|",
            Quantity::EdgeReaction => "line reaction at the edge q̄ [K_m]",
            Quantity::EdgeCurvatureRate => "curvature rate at the edge G_c [1/(2r₀)²]",
            Quantity::TopCurvature => "curvature at the top pole C_T [1/(2r₀)]",
            Quantity::BendingEnergy => "bending energy [K_m (2r₀)²]",
            Quantity::BoundaryLayer => "boundary layer ℓ = √(κ̄_b/σ̄) [2r₀]",
        }
    }

    /// The quantities with an SI value (MODEL.md §10), in the order of `solve --json`'s
    /// `"si"` object.
    pub const SI: [Quantity; 8] = [
        Quantity::FAd,
        Quantity::PF,
        Quantity::PC,
        Quantity::PM,
        Quantity::Height,
        Quantity::UC,
        Quantity::RhoB,
        Quantity::RhoT,
    ];

    /// Its SI unit, for those in [`Quantity::SI`].
    pub fn si_unit(self) -> Option<&'static str> {
        Some(match self {
            Quantity::FAd => "N",
            Quantity::PF | Quantity::PC => "Pa",
            Quantity::PM => "N/m",
            Quantity::Height | Quantity::UC => "m",
            Quantity::RhoB | Quantity::RhoT => "m⁻²",
            Quantity::EdgeReaction => "N/m",
            Quantity::EdgeCurvatureRate => "m⁻²",
            Quantity::TopCurvature => "m⁻¹",
            Quantity::BendingEnergy => "J",
            Quantity::BoundaryLayer => "m",
            _ => return None,
        })
    }

    /// The factor from its dimensionless value to SI at inputs `si`, whose scales are
    /// `scales` (MODEL.md §10).
    pub fn si_scale(self, si: &SiParams, scales: &Scales) -> Option<f64> {
        Some(match self {
            Quantity::FAd => scales.force,
            Quantity::PF | Quantity::PC => scales.pressure,
            Quantity::PM => si.k_m,
            Quantity::Height | Quantity::UC => scales.length,
            Quantity::RhoB | Quantity::RhoT => si.rho_r0,
            // q̄ is in K_m; the energy in K_m (2r₀)²; C and G in powers of 1/(2r₀).
            Quantity::EdgeReaction => si.k_m,
            Quantity::EdgeCurvatureRate => scales.length.powi(-2),
            Quantity::TopCurvature => scales.length.recip(),
            Quantity::BendingEnergy => si.k_m * scales.length.powi(2),
            Quantity::BoundaryLayer => scales.length,
            _ => return None,
        })
    }

    /// Its value in `o` (NaN for a bending quantity of a fluid solution, which has none).
    pub fn of(self, o: &Observables) -> f64 {
        let mut o = *o;
        self.slot(&mut o).map_or(f64::NAN, |v| *v)
    }

    /// Its field in `o`, where `o` has it.
    fn slot(self, o: &mut Observables) -> Option<&mut f64> {
        if let Some(b) = o.bending.as_mut() {
            match self {
                Quantity::EdgeReaction => return Some(&mut b.edge_reaction),
                Quantity::EdgeCurvatureRate => return Some(&mut b.edge_curvature_rate),
                Quantity::TopCurvature => return Some(&mut b.top_curvature),
                Quantity::BendingEnergy => return Some(&mut b.bending_energy),
                Quantity::BoundaryLayer => return Some(&mut b.boundary_layer),
                _ => {}
            }
        }
        Some(match self {
            Quantity::FAd => &mut o.f_ad,
            Quantity::FAdKm => &mut o.f_ad_km,
            Quantity::PF => &mut o.p_f,
            Quantity::PC => &mut o.p_c,
            Quantity::PM => &mut o.p_m,
            Quantity::Height => &mut o.height,
            Quantity::UC => &mut o.u_c,
            Quantity::PhiC => &mut o.phi_c,
            Quantity::PhiS => &mut o.phi_s,
            Quantity::RhoB => &mut o.rho_b,
            Quantity::RhoT => &mut o.rho_t,
            Quantity::LambdaB => &mut o.lambda_b,
            Quantity::LambdaT => &mut o.lambda_t,
            Quantity::Residual => &mut o.residual,
            Quantity::ForceBalanceError => &mut o.force_balance_error,
            Quantity::VolumeError => &mut o.volume_error,
            Quantity::ReceptorError => &mut o.receptor_error,
            Quantity::TensionSpread => &mut o.tension_spread,
            Quantity::EdgeReaction
            | Quantity::EdgeCurvatureRate
            | Quantity::TopCurvature
            | Quantity::BendingEnergy
            | Quantity::BoundaryLayer => return None,
        })
    }

    /// The quantity called `name`.
    pub fn parse(name: &str) -> Option<Quantity> {
        Quantity::ALL
            .into_iter()
            .chain(Quantity::BENDING)
            .find(|q| q.name() == name)
    }
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Serialises a name as a string and parses it back, with the allowed names listed in
/// the error.
macro_rules! named_serde {
    ($t:ty, $all:expr) => {
        impl Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }
        impl<'de> Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let name = String::deserialize(d)?;
                Self::parse(&name).ok_or_else(|| {
                    let allowed: Vec<&str> = $all.iter().map(|q| q.name()).collect();
                    serde::de::Error::custom(format!(
                        "{name:?}: allowed are {}",
                        allowed.join(", ")
                    ))
                })
            }
        }
    };
}

/// Every quantity's name, for the error that lists them.
const QUANTITY_NAMES: [Quantity; 23] = {
    let mut all = [Quantity::FAd; 23];
    let mut k = 0;
    while k < 23 {
        all[k] = if k < 18 {
            Quantity::ALL[k]
        } else {
            Quantity::BENDING[k - 18]
        };
        k += 1;
    }
    all
};

named_serde!(Quantity, QUANTITY_NAMES);

/// What a response curve or a map shows: a quantity of the solution, or the ligand
/// density (which a tracked kink leaves free: there it is ρ̄_l*).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Curve {
    /// A quantity of the solution.
    Of(Quantity),
    /// ρ̄_l.
    LigandDensity,
}

impl Curve {
    /// Its SI unit, if it has one (ρ̄_l: that of ρ_l).
    pub fn si_unit(self) -> Option<&'static str> {
        match self {
            Curve::Of(q) => q.si_unit(),
            Curve::LigandDensity => Some("m⁻²"),
        }
    }

    /// Every curve, in the order of [`Quantity::ALL`], then ρ̄_l, then
    /// [`Quantity::BENDING`] (drawn where a solution has bending).
    pub const ALL: [Curve; 24] = {
        let mut all = [Curve::LigandDensity; 24];
        let mut k = 0;
        while k < 18 {
            all[k] = Curve::Of(Quantity::ALL[k]);
            k += 1;
        }
        while k < 23 {
            all[k + 1] = Curve::Of(Quantity::BENDING[k - 18]);
            k += 1;
        }
        all
    };

    /// The name in scenes and file names.
    pub fn name(self) -> &'static str {
        match self {
            Curve::Of(q) => q.name(),
            Curve::LigandDensity => ParamName::RhoL.as_str(),
        }
    }

    /// Axis title.
    pub fn title(self) -> &'static str {
        match self {
            Curve::Of(q) => q.title(),
            Curve::LigandDensity => "ligand density ρ̄_l (at a tracked kink: ρ̄_l*)",
        }
    }

    /// The curve called `name`.
    pub fn parse(name: &str) -> Option<Curve> {
        Curve::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Its value at a solution.
    pub fn of(self, params: &Params, o: &Observables) -> f64 {
        match self {
            Curve::Of(q) => q.of(o),
            Curve::LigandDensity => params.rho_l,
        }
    }
}

impl std::fmt::Display for Curve {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

named_serde!(Curve, Curve::ALL);

/// A quantity along the membrane, drawn at the marks of a branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Profile {
    /// The cell's shape: h̄ against ±ū, at equal scale.
    Shape,
    /// Receptor density ρ̄.
    Rho,
    /// Binding force density f̄_b.
    FB,
    /// Areal dilation J.
    J,
    /// Spontaneous dilation J_sp.
    JSp,
}

impl Profile {
    /// All, in the order scenes list them in the documentation.
    pub const ALL: [Profile; 5] = [
        Profile::Shape,
        Profile::Rho,
        Profile::FB,
        Profile::J,
        Profile::JSp,
    ];

    /// The name in scenes and file names.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Shape => "shape",
            Profile::Rho => "rho",
            Profile::FB => "f_b",
            Profile::J => "J",
            Profile::JSp => "J_sp",
        }
    }

    /// Axis title.
    pub fn title(self) -> &'static str {
        match self {
            Profile::Shape => "cell shape",
            Profile::Rho => "receptor density ρ̄",
            Profile::FB => "binding force f̄_b",
            Profile::J => "areal dilation J",
            Profile::JSp => "spontaneous dilation J_sp",
        }
    }

    /// The profile called `name`.
    pub fn parse(name: &str) -> Option<Profile> {
        Profile::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Its value in a profile row (the shape has none: it is the row's position).
    pub fn of(self, r: &ProfileRow) -> Option<f64> {
        match self {
            Profile::Shape => None,
            Profile::Rho => Some(r.rho),
            Profile::FB => Some(r.f_b),
            Profile::J => Some(r.j),
            Profile::JSp => Some(r.j_sp),
        }
    }
}

impl std::fmt::Display for Profile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

named_serde!(Profile, Profile::ALL);

impl Serialize for Observables {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let bending: &[Quantity] = match self.bending {
            Some(_) => &Quantity::BENDING,
            None => &[],
        };
        let mut map = s.serialize_map(Some(Quantity::ALL.len() + bending.len()))?;
        for q in Quantity::ALL.iter().chain(bending) {
            map.serialize_entry(q.name(), &q.of(self))?;
        }
        map.end()
    }
}

/// Read back from the names [`Quantity`] gives: every quantity of [`Quantity::ALL`] must
/// be present, and those of [`Quantity::BENDING`] all or none; other keys are skipped.
impl<'de> Deserialize<'de> for Observables {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Observables;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a map of the observables by name")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Observables, A::Error> {
                let mut o = Observables {
                    bending: Some(Default::default()),
                    ..Default::default()
                };
                let names: Vec<Quantity> =
                    Quantity::ALL.into_iter().chain(Quantity::BENDING).collect();
                let mut seen = vec![false; names.len()];
                while let Some(key) = map.next_key::<String>()? {
                    match names.iter().position(|q| q.name() == key) {
                        Some(i) => {
                            let value = map.next_value()?;
                            if let Some(slot) = names[i].slot(&mut o) {
                                *slot = value;
                            }
                            seen[i] = true;
                        }
                        None => {
                            map.next_value::<serde::de::IgnoredAny>()?;
                        }
                    }
                }
                let (fluid, bending) = seen.split_at(Quantity::ALL.len());
                if let Some(i) = fluid.iter().position(|s| !s) {
                    return Err(serde::de::Error::missing_field(Quantity::ALL[i].name()));
                }
                match (bending.iter().all(|s| *s), bending.iter().any(|s| *s)) {
                    (true, _) => Ok(o),
                    (false, false) => Ok(Observables { bending: None, ..o }),
                    (false, true) => {
                        let i = bending.iter().position(|s| !s).expect("one is missing");
                        Err(serde::de::Error::missing_field(Quantity::BENDING[i].name()))
                    }
                }
            }
        }
        d.deserialize_map(Visitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_unique() {
        for q in Quantity::ALL {
            assert_eq!(Quantity::parse(q.name()), Some(q));
        }
        for c in Curve::ALL {
            assert_eq!(Curve::parse(c.name()), Some(c));
        }
        for p in Profile::ALL {
            assert_eq!(Profile::parse(p.name()), Some(p));
        }
        let mut names: Vec<&str> = Curve::ALL.iter().map(|c| c.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), Curve::ALL.len());
        for q in Quantity::BENDING {
            assert_eq!(Quantity::parse(q.name()), Some(q));
            assert!(!Quantity::ALL.contains(&q) && q.si_unit().is_some());
        }
        assert_eq!(Quantity::OBSERVABLES.len() + Quantity::CHECKS.len(), 18);
        assert!(!Quantity::TABULATED.contains(&Quantity::TensionSpread));
    }

    #[test]
    fn an_unknown_name_lists_the_allowed_ones() {
        let e = serde_json::from_str::<Curve>("\"F_adh\"").unwrap_err();
        assert!(e.to_string().contains("allowed are F_ad, F_ad_km"), "{e}");
    }
}

/// The SI values of a solution's observables ([`Quantity::SI`]), written as an object
/// keyed by their names.
#[derive(Debug, Clone, PartialEq)]
pub struct SiValues(pub Vec<(Quantity, f64)>);

impl Serialize for SiValues {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (q, v) in &self.0 {
            map.serialize_entry(q.name(), v)?;
        }
        map.end()
    }
}

/// Read back in the order written (that of [`Quantity::SI`]).
impl<'de> Deserialize<'de> for SiValues {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = SiValues;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a map of SI values by quantity name")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<SiValues, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry::<Quantity, f64>()? {
                    out.push(entry);
                }
                Ok(SiValues(out))
            }
        }
        d.deserialize_map(Visitor)
    }
}

impl SiValues {
    /// The SI values of `o` at inputs `si`.
    pub fn of(o: &Observables, si: &SiParams) -> SiValues {
        let scales = si.scales();
        let bending: &[Quantity] = match o.bending {
            Some(_) => &Quantity::BENDING,
            None => &[],
        };
        SiValues(
            Quantity::SI
                .iter()
                .chain(bending)
                .filter_map(|q| Some((*q, q.of(o) * q.si_scale(si, &scales)?)))
                .collect(),
        )
    }

    /// The value of `q`, if it has one.
    pub fn get(&self, q: Quantity) -> Option<f64> {
        self.0.iter().find(|(k, _)| *k == q).map(|(_, v)| *v)
    }
}

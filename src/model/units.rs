//! Physical (SI) inputs and outputs (MODEL.md §10): a cell's real properties, their
//! mapping to the seven groups, and the scales that turn dimensionless results back into
//! newtons, pascals and metres. Defaults are the thesis' chapter 3 physical state.

use super::params::{ParamName, Params, ParamsError};
use crate::format::{significant, Exact};
use serde::{Deserialize, Serialize};
use std::fmt;

/// An SI input, by its name in scenes and on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SiName {
    /// Radius of the reference (uninflated) sphere.
    #[serde(rename = "R")]
    R,
    /// Radius of the inflated sphere.
    #[serde(rename = "r0")]
    R0,
    /// Membrane–substrate gap at contact.
    #[serde(rename = "h0")]
    H0,
    /// Membrane dilation stiffness.
    #[serde(rename = "K_m")]
    KM,
    /// Charge–induced-dipole binding constant.
    #[serde(rename = "C")]
    C,
    /// Receptor density on the inflated membrane.
    #[serde(rename = "rho_r0")]
    RhoR0,
    /// Cross-section of one receptor (ζ).
    #[serde(rename = "receptor_area")]
    ReceptorArea,
    /// Debye length 1/K.
    #[serde(rename = "debye_length")]
    DebyeLength,
    /// Receptor diffusivity.
    #[serde(rename = "D")]
    D,
    /// Receptor mobility.
    #[serde(rename = "M")]
    M,
    /// Ligand density on the substrate.
    #[serde(rename = "rho_l")]
    RhoL,
    /// Bending modulus κ_b of the membrane (MODEL.md §11); 0, the default, is the fluid
    /// model. Not one of [`SiName::ALL`], the fluid model's eleven.
    #[serde(rename = "bending_modulus")]
    BendingModulus,
}

impl SiName {
    /// All, in the order of MODEL.md §10.
    pub const ALL: [SiName; 11] = [
        SiName::R,
        SiName::R0,
        SiName::H0,
        SiName::KM,
        SiName::C,
        SiName::RhoR0,
        SiName::ReceptorArea,
        SiName::DebyeLength,
        SiName::D,
        SiName::M,
        SiName::RhoL,
    ];

    /// Every SI input `--si` or a scene may name: the eleven and the bending modulus.
    pub const EVERY: [SiName; 12] = [
        SiName::R,
        SiName::R0,
        SiName::H0,
        SiName::KM,
        SiName::C,
        SiName::RhoR0,
        SiName::ReceptorArea,
        SiName::DebyeLength,
        SiName::D,
        SiName::M,
        SiName::RhoL,
        SiName::BendingModulus,
    ];

    /// The name in scenes and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            SiName::R => "R",
            SiName::R0 => "r0",
            SiName::H0 => "h0",
            SiName::KM => "K_m",
            SiName::C => "C",
            SiName::RhoR0 => "rho_r0",
            SiName::ReceptorArea => "receptor_area",
            SiName::DebyeLength => "debye_length",
            SiName::D => "D",
            SiName::M => "M",
            SiName::RhoL => "rho_l",
            SiName::BendingModulus => "bending_modulus",
        }
    }

    /// The SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            SiName::R | SiName::R0 | SiName::H0 | SiName::DebyeLength => "m",
            SiName::KM => "N/m",
            SiName::C => "N m⁵",
            SiName::RhoR0 | SiName::RhoL => "m⁻²",
            SiName::ReceptorArea => "m²",
            SiName::D => "m²/s",
            SiName::M => "m/(N s)",
            SiName::BendingModulus => "J",
        }
    }

    /// What it is, for axis titles and messages.
    pub fn description(self) -> &'static str {
        match self {
            SiName::R => "reference radius R",
            SiName::R0 => "inflated radius r₀",
            SiName::H0 => "contact gap h₀",
            SiName::KM => "dilation stiffness K_m",
            SiName::C => "binding constant C",
            SiName::RhoR0 => "receptor density ρ_r0",
            SiName::ReceptorArea => "receptor cross-section ζ",
            SiName::DebyeLength => "Debye length 1/K",
            SiName::D => "receptor diffusivity D",
            SiName::M => "receptor mobility M",
            SiName::RhoL => "ligand density ρ_l",
            SiName::BendingModulus => "bending modulus κ_b",
        }
    }

    /// The SI name called `name`.
    pub fn parse(name: &str) -> Option<SiName> {
        SiName::EVERY.into_iter().find(|n| n.as_str() == name)
    }

    /// The allowed range, in words.
    pub fn allowed(self) -> &'static str {
        match self {
            SiName::RhoL | SiName::BendingModulus => "finite and >= 0",
            _ => "finite and > 0",
        }
    }

    /// The groups it enters (MODEL.md §10).
    pub fn groups(self) -> &'static [ParamName] {
        use ParamName as G;
        match self {
            SiName::R => &[G::R0, G::Gamma, G::Gamma3],
            SiName::R0 => &[G::R0, G::Kappa, G::H0, G::Gamma, G::Gamma3, G::KappaB],
            SiName::H0 => &[G::H0],
            SiName::KM => &[G::Gamma, G::KappaB],
            SiName::C => &[G::Gamma, G::Gamma3],
            SiName::RhoR0 => &[G::Zeta, G::Gamma, G::RhoL],
            SiName::ReceptorArea => &[G::Zeta],
            SiName::DebyeLength => &[G::Kappa],
            SiName::D => &[G::Gamma3],
            SiName::M => &[G::Gamma3],
            SiName::RhoL => &[G::RhoL],
            SiName::BendingModulus => &[G::KappaB],
        }
    }
}

impl fmt::Display for SiName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A cell's physical properties in SI units.
#[derive(Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SiParams {
    /// Reference radius R (m).
    #[serde(rename = "R")]
    pub big_r: f64,
    /// Inflated radius r₀ (m).
    pub r0: f64,
    /// Contact gap h₀ (m).
    pub h0: f64,
    /// Dilation stiffness K_m (N/m).
    #[serde(rename = "K_m")]
    pub k_m: f64,
    /// Binding constant C (N m⁵).
    #[serde(rename = "C")]
    pub c: f64,
    /// Receptor density ρ_r0 (m⁻²).
    pub rho_r0: f64,
    /// Receptor cross-section ζ (m²).
    pub receptor_area: f64,
    /// Debye length (m).
    pub debye_length: f64,
    /// Receptor diffusivity D (m²/s).
    #[serde(rename = "D")]
    pub d: f64,
    /// Receptor mobility M (m/(N s)).
    #[serde(rename = "M")]
    pub m: f64,
    /// Ligand density ρ_l (m⁻²).
    pub rho_l: f64,
    /// Bending modulus κ_b (J); 0 (the fluid model) is left out of output, so that files
    /// of fluid runs are as they were.
    #[serde(skip_serializing_if = "is_zero")]
    pub bending_modulus: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl fmt::Debug for SiParams {
    /// As derived, but without the bending modulus where it is 0: an SI scene's
    /// fingerprint hashes its debug form.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut d = f.debug_struct("SiParams");
        d.field("big_r", &self.big_r)
            .field("r0", &self.r0)
            .field("h0", &self.h0)
            .field("k_m", &self.k_m)
            .field("c", &self.c)
            .field("rho_r0", &self.rho_r0)
            .field("receptor_area", &self.receptor_area)
            .field("debye_length", &self.debye_length)
            .field("d", &self.d)
            .field("m", &self.m)
            .field("rho_l", &self.rho_l);
        if self.bending_modulus != 0.0 {
            d.field("bending_modulus", &self.bending_modulus);
        }
        d.finish()
    }
}

impl Default for SiParams {
    /// The thesis' chapter 3 physical state.
    fn default() -> Self {
        SiParams {
            big_r: 12.5e-9 / 1.5,
            r0: 12.5e-9,
            h0: 9e-9,
            k_m: 0.1,
            c: 1.17e-52,
            rho_r0: 1e17,
            receptor_area: 5e-18,
            debye_length: 1e-6,
            d: 1e-14,
            m: 1e3,
            rho_l: 1e17,
            bending_modulus: 0.0,
        }
    }
}

/// SI inputs that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SiError {
    /// A value outside its range.
    #[error("SI input {name} = {value} [{unit}]: allowed range is {allowed}", value = Exact(*value), unit = name.unit(), allowed = name.allowed())]
    OutOfRange {
        /// The input.
        name: SiName,
        /// Its value.
        value: f64,
    },
    /// The sphere is not inflated (P0 ≤ 0).
    #[error(
        "the cell is not inflated (P0 = {p0} <= 0): it needs (2 r0/R)^2 (1 - receptor_area rho_r0) > 4, \
         but r0 = {r0} m, R = {big_r} m, receptor_area = {receptor_area} m², rho_r0 = {rho_r0} m⁻² give {lhs}; {remedy}",
        p0 = significant(*p0, 4, 1e-3), r0 = Exact(*r0), big_r = Exact(*big_r),
        receptor_area = Exact(*receptor_area), rho_r0 = Exact(*rho_r0), lhs = significant(*lhs, 4, 1e-3)
    )]
    NotInflated {
        /// P0.
        p0: f64,
        /// r₀.
        r0: f64,
        /// R.
        big_r: f64,
        /// ζ.
        receptor_area: f64,
        /// ρ_r0.
        rho_r0: f64,
        /// (2r₀/R)²(1 − ζρ_r0).
        lhs: f64,
        /// What would inflate it, in words: the bounds on r₀ and ζ at the other inputs.
        remedy: String,
    },
    /// The groups are out of their ranges for another reason.
    #[error("these SI inputs give groups the model does not take: {0}{from}", from = made_of(.0))]
    Groups(ParamsError),
}

/// The SI inputs a group out of range is made of, in words (MODEL.md §10), so that the
/// message names what to change.
fn made_of(e: &ParamsError) -> &'static str {
    match e {
        ParamsError::OutOfRange { name, .. } => match name {
            ParamName::R0 => " (r0 = 2 r0/R: from r0 and R)",
            ParamName::Zeta => " (zeta = receptor_area rho_r0)",
            ParamName::Kappa => " (kappa = 2 r0/debye_length)",
            ParamName::Gamma => " (gamma = R C rho_r0/(K_m (2 r0)^5): from R, C, rho_r0, K_m, r0)",
            ParamName::Gamma3 => " (gamma3 = M R C/(D (2 r0)^5): from M, R, C, D, r0)",
            ParamName::H0 => " (h0 = h0/(2 r0): from h0 and r0)",
            ParamName::RhoL => " (rho_l = rho_l/rho_r0)",
            ParamName::KappaB => " (kappa_b = bending_modulus/(K_m (2 r0)^2))",
        },
        _ => "",
    }
}

/// Scales that turn dimensionless results into SI (MODEL.md §10).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scales {
    /// d = 2r₀ (m).
    pub length: f64,
    /// p_f0 = (K_m/R) P0 (Pa).
    pub pressure: f64,
    /// p_f0 d² (N).
    pub force: f64,
    /// γ₂ = C ρ_r0 / d⁵ (N/m²): the scale of the binding force density f̄_b.
    pub binding: f64,
}

/// d⁵ by multiplication: `powi` may round differently where it is folded at compile
/// time, and the groups must be the same bits for the same inputs.
fn fifth_power(d: f64) -> f64 {
    let d2 = d * d;
    d2 * d2 * d
}

impl SiParams {
    /// The value of `name`.
    pub fn get(&self, name: SiName) -> f64 {
        let mut s = *self;
        *s.slot(name)
    }

    /// Set `name` to `value`.
    pub fn set(&mut self, name: SiName, value: f64) {
        *self.slot(name) = value;
    }

    /// A copy with `name` set to `value`.
    pub fn with(mut self, name: SiName, value: f64) -> Self {
        self.set(name, value);
        self
    }

    fn slot(&mut self, name: SiName) -> &mut f64 {
        match name {
            SiName::R => &mut self.big_r,
            SiName::R0 => &mut self.r0,
            SiName::H0 => &mut self.h0,
            SiName::KM => &mut self.k_m,
            SiName::C => &mut self.c,
            SiName::RhoR0 => &mut self.rho_r0,
            SiName::ReceptorArea => &mut self.receptor_area,
            SiName::DebyeLength => &mut self.debye_length,
            SiName::D => &mut self.d,
            SiName::M => &mut self.m,
            SiName::RhoL => &mut self.rho_l,
            SiName::BendingModulus => &mut self.bending_modulus,
        }
    }

    /// d = 2r₀.
    pub fn diameter(&self) -> f64 {
        2.0 * self.r0
    }

    /// The seven groups (MODEL.md §10, thesis 2.152–2.169), unchecked.
    pub fn groups(&self) -> Params {
        let d = self.diameter();
        let d5 = fifth_power(d);
        Params {
            r0: d / self.big_r,
            zeta: self.receptor_area * self.rho_r0,
            kappa: d / self.debye_length,
            gamma: self.big_r * self.c * self.rho_r0 / (self.k_m * d5),
            gamma3: self.m * self.big_r * self.c / (self.d * d5),
            h0: self.h0 / d,
            rho_l: self.rho_l / self.rho_r0,
            kappa_b: self.bending_modulus / (self.k_m * d * d),
        }
    }

    /// The SI inputs with `groups`, keeping R, K_m, ρ_r0 and D of `self` (the groups fix
    /// the other seven inputs given these four).
    pub fn with_groups(&self, groups: &Params) -> SiParams {
        let big_r = self.big_r;
        let r0 = groups.r0 * big_r / 2.0;
        let d = 2.0 * r0;
        let d5 = fifth_power(d);
        let c = groups.gamma * self.k_m * d5 / (big_r * self.rho_r0);
        SiParams {
            big_r,
            r0,
            h0: groups.h0 * d,
            k_m: self.k_m,
            c,
            rho_r0: self.rho_r0,
            receptor_area: groups.zeta / self.rho_r0,
            debye_length: d / groups.kappa,
            d: self.d,
            m: groups.gamma3 * self.d * d5 / (big_r * c),
            rho_l: groups.rho_l * self.rho_r0,
            bending_modulus: groups.kappa_b * self.k_m * d * d,
        }
    }

    /// Check the inputs (finite, positive; ρ_l ≥ 0), P0 > 0 in their terms, and the
    /// groups they give; return the groups.
    pub fn checked_groups(&self) -> Result<Params, SiError> {
        for name in SiName::EVERY {
            let value = self.get(name);
            let ok = value.is_finite()
                && if matches!(name, SiName::RhoL | SiName::BendingModulus) {
                    value >= 0.0
                } else {
                    value > 0.0
                };
            if !ok {
                return Err(SiError::OutOfRange { name, value });
            }
        }
        let groups = self.groups();
        if groups.p0() <= 0.0 || groups.zeta >= 1.0 {
            let area = self.receptor_area * self.rho_r0;
            let ratio = self.diameter() / self.big_r;
            let bound = 1.0 - 4.0 / (ratio * ratio);
            return Err(SiError::NotInflated {
                p0: groups.p0(),
                r0: self.r0,
                big_r: self.big_r,
                receptor_area: self.receptor_area,
                rho_r0: self.rho_r0,
                lhs: ratio * ratio * (1.0 - area),
                remedy: {
                    let area_bound = if bound > 0.0 {
                        format!(
                            "at these r0 and R receptor_area must be below {} m²",
                            significant(bound / self.rho_r0, 4, 1e-3)
                        )
                    } else {
                        "no receptor area inflates a cell with 2 r0 <= 2 R".into()
                    };
                    if area < 1.0 {
                        format!(
                            "at these R and receptor_area rho_r0, r0 must exceed {} m, and {area_bound}",
                            significant(self.big_r / (1.0 - area).sqrt(), 4, 1e-3)
                        )
                    } else {
                        format!(
                            "receptor_area rho_r0 = {} >= 1 (the receptors would cover more than the whole membrane): no r0 makes up for that, and {area_bound}",
                            significant(area, 4, 1e-3)
                        )
                    }
                },
            });
        }
        groups.validate().map_err(SiError::Groups)?;
        Ok(groups)
    }

    /// The scales back to SI at these inputs.
    pub fn scales(&self) -> Scales {
        let groups = self.groups();
        let d = self.diameter();
        let pressure = self.k_m / self.big_r * groups.p0();
        Scales {
            length: d,
            pressure,
            force: pressure * d * d,
            binding: self.c * self.rho_r0 / fifth_power(d),
        }
    }
}

impl fmt::Display for SiParams {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = SiName::EVERY
            .iter()
            .filter(|n| **n != SiName::BendingModulus || self.bending_modulus != 0.0)
            .map(|n| format!("{n} = {} {}", Exact(self.get(*n)), n.unit()))
            .collect();
        f.write_str(&parts.join(", "))
    }
}

/// What a branch sweeps: a group, or an SI input (which may move several groups).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Swept {
    /// A dimensionless group.
    Group(ParamName),
    /// An SI input.
    Si(SiName),
}

impl Swept {
    /// Its name in scenes and files.
    pub fn as_str(self) -> &'static str {
        match self {
            Swept::Group(p) => p.as_str(),
            Swept::Si(n) => n.as_str(),
        }
    }

    /// What it is, for axis titles: the group's description, or the SI input's with its
    /// unit.
    pub fn title(self) -> String {
        match self {
            Swept::Group(p) => p.description().to_string(),
            Swept::Si(n) => format!("{} [{}]", n.description(), n.unit()),
        }
    }

    /// The group, if it is one.
    pub fn group(self) -> Option<ParamName> {
        match self {
            Swept::Group(p) => Some(p),
            Swept::Si(_) => None,
        }
    }

    /// Serialise as its name alone (summary.json's `param`).
    pub fn serialize_name<S: serde::Serializer>(swept: &Swept, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(swept.as_str())
    }
}

impl fmt::Display for Swept {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl From<ParamName> for Swept {
    fn from(p: ParamName) -> Self {
        Swept::Group(p)
    }
}

/// An SI input swept from a base state: the groups at each of its values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiAxis {
    /// The input swept.
    pub name: SiName,
    /// The other inputs.
    pub base: SiParams,
}

impl SiAxis {
    /// The SI inputs with the swept one at `value`.
    pub fn inputs_at(&self, value: f64) -> SiParams {
        self.base.with(self.name, value)
    }

    /// The groups with the swept input at `value`.
    pub fn groups_at(&self, value: f64) -> Params {
        self.inputs_at(value).groups()
    }

    /// The SI value that a linear continuation coordinate of 1 stands for: ρ_r0 for the
    /// ligand density (so that the coordinate is ρ̄_l itself), else the base value. The
    /// continuation's steps and norm then see numbers of order one, not 1e17.
    pub fn unit_value(&self) -> f64 {
        match self.name {
            SiName::RhoL => self.base.rho_r0,
            n => self.base.get(n),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-14 * a.abs().max(b.abs())
    }

    #[test]
    fn the_defaults_give_the_thesis_groups() {
        let g = SiParams::default().checked_groups().unwrap();
        assert!(close(g.r0, 3.0), "{}", g.r0);
        assert!(close(g.zeta, 0.5));
        assert!(close(g.kappa, 0.025));
        assert!(close(g.h0, 0.36));
        assert!(close(g.rho_l, 1.0));
        assert!((g.gamma - 9.984e-5).abs() < 1e-18, "{}", g.gamma);
        assert!((g.gamma3 - 9.984e-6).abs() < 1e-19, "{}", g.gamma3);
    }

    #[test]
    fn every_group_follows_its_formula() {
        let s = SiParams {
            big_r: 7e-9,
            r0: 11e-9,
            h0: 3e-9,
            k_m: 0.3,
            c: 2e-52,
            rho_r0: 2e17,
            receptor_area: 2e-18,
            debye_length: 5e-7,
            d: 3e-14,
            m: 2e3,
            rho_l: 5e16,
            bending_modulus: 4e-20,
        };
        let g = s.groups();
        let d = 22e-9;
        assert!(close(g.kappa_b, 4e-20 / (0.3 * d * d)));
        assert!(close(g.r0, d / 7e-9));
        assert!(close(g.zeta, 2e-18 * 2e17));
        assert!(close(g.kappa, d / 5e-7));
        assert!(close(g.h0, 3e-9 / d));
        assert!(close(g.rho_l, 5e16 / 2e17));
        assert!(close(g.gamma, 7e-9 * 2e-52 * 2e17 / (0.3 * fifth_power(d))));
        assert!(close(
            g.gamma3,
            2e3 * 7e-9 * 2e-52 / (3e-14 * fifth_power(d))
        ));
        // The scales.
        let sc = s.scales();
        assert!(close(sc.length, d));
        assert!(close(sc.pressure, 0.3 / 7e-9 * g.p0()));
        assert!(close(sc.force, sc.pressure * d * d));
        assert!(close(sc.binding, 2e-52 * 2e17 / d.powi(5)));
    }

    #[test]
    fn the_fluid_inputs_are_every_input_but_the_bending_modulus() {
        assert_eq!(SiName::ALL, SiName::EVERY[..11]);
        assert_eq!(SiName::EVERY[11], SiName::BendingModulus);
    }

    #[test]
    fn si_to_groups_to_si_round_trips() {
        let s = SiParams::default()
            .with(SiName::RhoL, 3e16)
            .with(SiName::BendingModulus, 8e-20);
        let back = s.with_groups(&s.groups());
        for n in SiName::EVERY {
            assert!(
                (back.get(n) - s.get(n)).abs() <= 1e-14 * s.get(n).abs(),
                "{n}: {} -> {}",
                s.get(n),
                back.get(n)
            );
        }
        // And groups → SI → groups.
        let g = Params::default().with(ParamName::KappaB, 1e-3);
        let again = SiParams::default().with_groups(&g).groups();
        for n in ParamName::EVERY {
            assert!(
                (again.get(n) - g.get(n)).abs() <= 1e-14 * g.get(n).abs(),
                "{n}"
            );
        }
    }

    #[test]
    fn each_input_moves_exactly_the_groups_it_enters() {
        let s = SiParams::default().with(SiName::BendingModulus, 8e-20);
        let g = s.groups();
        for n in SiName::EVERY {
            let moved = s.with(n, s.get(n) * 1.1).groups();
            for p in ParamName::EVERY {
                let changed = moved.get(p) != g.get(p);
                assert_eq!(
                    changed,
                    n.groups().contains(&p),
                    "{n} and {p}: {} {}",
                    moved.get(p),
                    g.get(p)
                );
            }
        }
    }

    #[test]
    fn bad_inputs_name_the_input_and_uninflated_cells_the_si_causes() {
        for n in SiName::EVERY {
            let bad = if matches!(n, SiName::RhoL | SiName::BendingModulus) {
                -1.0
            } else {
                0.0
            };
            let e = SiParams::default()
                .with(n, bad)
                .checked_groups()
                .unwrap_err();
            assert_eq!(
                e,
                SiError::OutOfRange {
                    name: n,
                    value: bad
                }
            );
            assert!(e.to_string().contains(n.as_str()));
        }
        assert!(SiParams::default()
            .with(SiName::RhoL, 0.0)
            .checked_groups()
            .is_ok());
        // r0 = R: 2r0/R = 2, never inflated.
        let e = SiParams::default()
            .with(SiName::R0, 12.5e-9 / 1.5)
            .checked_groups()
            .unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, SiError::NotInflated { .. }), "{text}");
        for word in ["r0", "R", "receptor_area", "rho_r0"] {
            assert!(text.contains(word), "{text}");
        }
    }
}

//! The seven dimensionless groups, their defaults ("original state"), validation and P0.

use crate::format::Exact;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Name of one of the seven dimensionless groups, as spelled in scenes and on the CLI.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum ParamName {
    /// r̄₀: diameter of the inflated sphere over the reference radius.
    R0,
    /// ζ̄: spontaneous areal dilation per receptor.
    Zeta,
    /// K̄: inverse Debye length.
    Kappa,
    /// γ̄: binding strength over membrane stiffness.
    Gamma,
    /// γ₃: receptor drift over diffusion.
    Gamma3,
    /// h̄₀: gap between membrane and substrate at contact.
    H0,
    /// ρ̄_l: ligand density on the substrate.
    RhoL,
    /// κ̄_b: bending stiffness (MODEL.md §11); 0, the default, is the fluid model. Not one
    /// of [`ParamName::ALL`], the fluid model's seven.
    KappaB,
}

impl ParamName {
    /// All seven, in the order of MODEL.md §1.
    pub const ALL: [ParamName; 7] = [
        ParamName::R0,
        ParamName::Zeta,
        ParamName::Kappa,
        ParamName::Gamma,
        ParamName::Gamma3,
        ParamName::H0,
        ParamName::RhoL,
    ];

    /// Every parameter a scene or `--set` may name: the seven groups and κ̄_b.
    pub const EVERY: [ParamName; 8] = [
        ParamName::R0,
        ParamName::Zeta,
        ParamName::Kappa,
        ParamName::Gamma,
        ParamName::Gamma3,
        ParamName::H0,
        ParamName::RhoL,
        ParamName::KappaB,
    ];

    /// Its place in [`ParamName::EVERY`] (in [`ParamName::ALL`], for the seven groups).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The name used in scene files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            ParamName::R0 => "r0",
            ParamName::Zeta => "zeta",
            ParamName::Kappa => "kappa",
            ParamName::Gamma => "gamma",
            ParamName::Gamma3 => "gamma3",
            ParamName::H0 => "h0",
            ParamName::RhoL => "rho_l",
            ParamName::KappaB => "kappa_b",
        }
    }

    /// The symbol and what it is, for axis titles.
    pub fn description(self) -> &'static str {
        match self {
            ParamName::R0 => "inflation r̄₀",
            ParamName::Zeta => "receptor dilation ζ̄",
            ParamName::Kappa => "inverse Debye length K̄",
            ParamName::Gamma => "binding strength γ̄",
            ParamName::Gamma3 => "receptor drift γ₃",
            ParamName::H0 => "contact gap h̄₀",
            ParamName::RhoL => "ligand density ρ̄_l",
            ParamName::KappaB => "bending stiffness κ̄_b",
        }
    }

    /// Parse a CLI / scene name.
    pub fn parse(name: &str) -> Option<ParamName> {
        ParamName::EVERY.into_iter().find(|p| p.as_str() == name)
    }

    /// The allowed range in words, for error messages.
    pub fn allowed(self) -> &'static str {
        match self {
            ParamName::R0 => "finite, > 0, with r0^2 (1 - zeta) > 4 so that P0 > 0",
            ParamName::Zeta => "finite, >= 0, with zeta < 1 - 4/r0^2 so that P0 > 0",
            ParamName::H0 => "finite, > 0",
            _ => "finite, >= 0",
        }
    }
}

impl fmt::Display for ParamName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A rejected parameter set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    /// One group outside its own range.
    #[error("parameter {name} = {value}: allowed range is {allowed}", value = Exact(*value))]
    OutOfRange {
        /// The offending group.
        name: ParamName,
        /// Its value.
        value: f64,
        /// The allowed range in words.
        allowed: &'static str,
    },
    /// r̄₀ and ζ̄ together leave the sphere uninflated (P0 ≤ 0): both are named, with the
    /// bound each would have to meet at the other's value.
    #[error(
        "r0 = {r0} with zeta = {zeta} gives P0 = {p0:.3e}, allowed is P0 > 0, that is \
         r0^2 (1 - zeta) > 4: at zeta = {zeta} r0 must exceed {r0_min}{zeta_bound}"
    )]
    NotInflated {
        /// r̄₀.
        r0: f64,
        /// ζ̄.
        zeta: f64,
        /// P0 there.
        p0: f64,
        /// The smallest r̄₀ at this ζ̄.
        r0_min: f64,
        /// ", and at r0 = … zeta must be below …", where some ζ̄ ≥ 0 works at this r̄₀.
        zeta_bound: String,
    },
}

/// The seven dimensionless groups of MODEL.md §1, and κ̄_b of §11.
#[derive(Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// r̄₀ = 2r₀/R.
    pub r0: f64,
    /// ζ̄ = ζ ρ_r0.
    pub zeta: f64,
    /// K̄ = 2 r₀ K.
    pub kappa: f64,
    /// γ̄ = R C ρ_r0 / (K_m (2r₀)⁵).
    pub gamma: f64,
    /// γ₃ = M R C / (D (2r₀)⁵).
    pub gamma3: f64,
    /// h̄₀ = h₀ / (2r₀).
    pub h0: f64,
    /// ρ̄_l = ρ_l / ρ_r0.
    pub rho_l: f64,
    /// κ̄_b = κ_b / (K_m (2r₀)²), the bending stiffness (MODEL.md §11). 0 is the fluid
    /// model, and is left out of output, so that files of fluid runs are as they were.
    #[serde(skip_serializing_if = "is_zero")]
    pub kappa_b: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl fmt::Debug for Params {
    /// As derived, but without κ̄_b where it is 0: a scene's fingerprint hashes its debug
    /// form, and a fluid scene's stays what it was before κ̄_b existed.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut d = f.debug_struct("Params");
        d.field("r0", &self.r0)
            .field("zeta", &self.zeta)
            .field("kappa", &self.kappa)
            .field("gamma", &self.gamma)
            .field("gamma3", &self.gamma3)
            .field("h0", &self.h0)
            .field("rho_l", &self.rho_l);
        if self.kappa_b != 0.0 {
            d.field("kappa_b", &self.kappa_b);
        }
        d.finish()
    }
}

/// The seven groups as numbers of type `T`: values (`f64`), or values with their
/// derivatives (a dual number seeded where a sensitivity is wanted). The equations are
/// written over these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Groups<T> {
    /// r̄₀.
    pub r0: T,
    /// ζ̄.
    pub zeta: T,
    /// K̄.
    pub kappa: T,
    /// γ̄.
    pub gamma: T,
    /// γ₃.
    pub gamma3: T,
    /// h̄₀.
    pub h0: T,
    /// ρ̄_l.
    pub rho_l: T,
}

impl<T> Groups<T> {
    /// Each group as `group(name)` gives it.
    pub fn from_fn(group: impl Fn(ParamName) -> T) -> Self {
        Groups {
            r0: group(ParamName::R0),
            zeta: group(ParamName::Zeta),
            kappa: group(ParamName::Kappa),
            gamma: group(ParamName::Gamma),
            gamma3: group(ParamName::Gamma3),
            h0: group(ParamName::H0),
            rho_l: group(ParamName::RhoL),
        }
    }
}

impl Params {
    /// The groups as constants of `T`.
    pub fn groups<T: crate::numerics::dual::Scalar>(&self) -> Groups<T> {
        Groups::from_fn(|name| T::constant(self.get(name)))
    }
}

impl fmt::Display for Params {
    /// "r0 = 3, zeta = 0.5, …": every group by its scene name, and κ̄_b where it is not 0.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, name) in ParamName::ALL.iter().enumerate() {
            let sep = if k == 0 { "" } else { ", " };
            write!(f, "{sep}{name} = {}", Exact(self.get(*name)))?;
        }
        if self.kappa_b != 0.0 {
            write!(f, ", kappa_b = {}", Exact(self.kappa_b))?;
        }
        Ok(())
    }
}

/// γ̄ of the original state: 2π × the printed 1e-4 (MODEL.md §9).
pub const ORIGINAL_GAMMA: f64 = 2.0 * std::f64::consts::PI * 1e-4;

impl Default for Params {
    /// The thesis' original state (MODEL.md §1) with γ̄ = 2π·1e-4, the value that
    /// reproduces its published curves (MODEL.md §9) and that every shipped scene uses;
    /// the printed γ̄ = 1e-4 is one setting away.
    fn default() -> Self {
        Params {
            r0: 3.0,
            zeta: 0.5,
            kappa: 0.025,
            gamma: ORIGINAL_GAMMA,
            gamma3: 1e-5,
            h0: 0.35,
            rho_l: 1.0,
            kappa_b: 0.0,
        }
    }
}

impl Params {
    /// Value of one group.
    pub fn get(&self, name: ParamName) -> f64 {
        match name {
            ParamName::R0 => self.r0,
            ParamName::Zeta => self.zeta,
            ParamName::Kappa => self.kappa,
            ParamName::Gamma => self.gamma,
            ParamName::Gamma3 => self.gamma3,
            ParamName::H0 => self.h0,
            ParamName::RhoL => self.rho_l,
            ParamName::KappaB => self.kappa_b,
        }
    }

    /// Set one group (unvalidated; call [`Params::validate`] afterwards).
    pub fn set(&mut self, name: ParamName, value: f64) {
        let slot = match name {
            ParamName::R0 => &mut self.r0,
            ParamName::Zeta => &mut self.zeta,
            ParamName::Kappa => &mut self.kappa,
            ParamName::Gamma => &mut self.gamma,
            ParamName::Gamma3 => &mut self.gamma3,
            ParamName::H0 => &mut self.h0,
            ParamName::RhoL => &mut self.rho_l,
            ParamName::KappaB => &mut self.kappa_b,
        };
        // −0 is 0: keep it out of output.
        *slot = if value == 0.0 { 0.0 } else { value };
    }

    /// A copy with one group changed.
    pub fn with(mut self, name: ParamName, value: f64) -> Self {
        self.set(name, value);
        self
    }

    /// The inflated-sphere pressure scale P0 = p_f0 R / K_m.
    pub fn p0(&self) -> f64 {
        let r2 = self.r0 * self.r0;
        8.0 / self.r0 * (r2 / (4.0 + self.zeta * r2) - 1.0)
    }

    /// Check every group against MODEL.md §1; the first violation is returned.
    pub fn validate(&self) -> Result<(), ParamsError> {
        for name in ParamName::EVERY {
            let value = self.get(name);
            let ok = value.is_finite()
                && match name {
                    ParamName::R0 | ParamName::H0 => value > 0.0,
                    _ => value >= 0.0,
                };
            if !ok {
                return Err(ParamsError::OutOfRange {
                    name,
                    value,
                    allowed: name.allowed(),
                });
            }
        }
        if self.zeta >= 1.0 {
            return Err(ParamsError::OutOfRange {
                name: ParamName::Zeta,
                value: self.zeta,
                allowed: "finite, >= 0 and < 1 (and < 1 - 4/r0^2 so that P0 > 0)",
            });
        }
        if self.p0() <= 0.0 {
            let zeta_max = 1.0 - 4.0 / (self.r0 * self.r0);
            return Err(ParamsError::NotInflated {
                r0: self.r0,
                zeta: self.zeta,
                p0: self.p0(),
                r0_min: 2.0 / (1.0 - self.zeta).sqrt(),
                zeta_bound: if zeta_max > 0.0 {
                    format!(
                        ", and at r0 = {} zeta must be below {zeta_max}",
                        Exact(self.r0)
                    )
                } else {
                    format!(
                        " (no zeta >= 0 inflates a sphere with r0 = {} <= 2)",
                        self.r0
                    )
                },
            });
        }
        Ok(())
    }

    /// The equilibrium elastic dilation of the free inflated sphere, r̄₀²/(4 + ζ̄ r̄₀²).
    pub fn sphere_elastic_dilation(&self) -> f64 {
        let r2 = self.r0 * self.r0;
        r2 / (4.0 + self.zeta * r2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_name_indexes_its_place_in_all() {
        for (k, name) in ParamName::EVERY.into_iter().enumerate() {
            assert_eq!(name.index(), k);
        }
        assert_eq!(ParamName::ALL, ParamName::EVERY[..7]);
    }

    #[test]
    fn default_is_valid_and_p0_positive() {
        let p = Params::default();
        p.validate().unwrap();
        // r0 = 3, zeta = 0.5: J_e = 9/8.5, P0 = 8/3 (9/8.5 - 1).
        assert!((p.p0() - 8.0 / 3.0 * (9.0 / 8.5 - 1.0)).abs() < 1e-15);
    }

    #[test]
    fn wrinkling_edge_is_rejected_naming_both_groups_and_their_bounds() {
        let p = Params::default().with(ParamName::Zeta, 5.0 / 9.0);
        match p.validate().unwrap_err() {
            ParamsError::NotInflated {
                r0, zeta, r0_min, ..
            } => {
                assert_eq!((r0, zeta), (3.0, 5.0 / 9.0));
                // r0² (1 − ζ) = 4 exactly at the edge: r0_min = 3.
                assert!((r0_min - 3.0).abs() < 1e-12);
            }
            other => panic!("{other}"),
        }
        let p = Params::default()
            .with(ParamName::Zeta, 0.0)
            .with(ParamName::R0, 2.0);
        let e = p.validate().unwrap_err().to_string();
        assert!(
            e.contains("r0 = 2 with zeta = 0") && e.contains("no zeta >= 0"),
            "{e}"
        );
    }

    #[test]
    fn non_finite_and_negative_are_rejected() {
        for name in ParamName::EVERY {
            for bad in [f64::NAN, f64::INFINITY, -1.0] {
                let err = Params::default().with(name, bad).validate().unwrap_err();
                assert!(
                    matches!(err, ParamsError::OutOfRange { name: n, .. } if n == name),
                    "{err}"
                );
            }
        }
        assert!(Params::default()
            .with(ParamName::H0, 0.0)
            .validate()
            .is_err());
    }
}

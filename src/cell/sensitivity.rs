//! Sensitivities of a solution: how every observable moves with every input (a group, or
//! an SI input). At a solution F(x, p) = 0 the unknowns move as dx/dp = −F_x⁻¹ F_p, with
//! F_x and F_p the exact Jacobian of the shooting map ([`Shooting::exact_jacobian_on`]);
//! the observables are closed forms of x and p ([`observables::physical`]), differentiated
//! along (dx/dp, dp) in dual numbers. One linear solve per point, no further solves.
//!
//! At the saturation kink ρ̄_B = ρ̄_l the derivatives are one-sided: [`sensitivities`] takes
//! a side of min(ρ̄_B, ρ̄_l) to differentiate.

use super::observables::{self, PHYSICAL};
use super::quantity::Quantity;
use super::shooting::{
    central_rate, path_rate, ParamPath, ShootError, Shooting, Tally, Unknowns, UNKNOWNS,
};
use super::solve::Solution;
use crate::model::binding::Supply;
use crate::model::{Groups, ParamName, Params, SiName, SiParams};
use crate::numerics::dual::Dual;
use serde::{Deserialize, Serialize};

/// An input a sensitivity is taken with respect to (in files `{"group": "rho_l"}` or
/// `{"si": "rho_l"}`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Input {
    /// One of the seven groups.
    Group(ParamName),
    /// One of the SI inputs (MODEL.md §10).
    Si(SiName),
}

impl Input {
    /// Its name in scenes and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Input::Group(g) => g.as_str(),
            Input::Si(s) => s.as_str(),
        }
    }
}

/// An input and its value at the solution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InputValue {
    /// The input.
    #[serde(flatten)]
    pub input: Input,
    /// Its value.
    pub value: f64,
}

/// One observable's sensitivities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObservableSensitivity {
    /// The observable.
    pub quantity: Quantity,
    /// Its value (in SI where the inputs are SI and it has an SI unit).
    pub value: f64,
    /// dy/dp for each input, in the order of [`Sensitivities::inputs`].
    pub derivatives: Vec<f64>,
    /// The elasticities ∂ln y/∂ln p = (p/y) dy/dp, where y and p are both nonzero.
    pub elasticities: Vec<Option<f64>>,
}

impl ObservableSensitivity {
    /// The elasticity with respect to input `k`, if it has one.
    pub fn elasticity(&self, k: usize) -> Option<f64> {
        self.elasticities.get(k).copied().flatten()
    }
}

/// Every physical observable's sensitivity to every input at one solution. In files:
/// `{"side", "inputs": [{"group": name, "value"}], "observables": [{"quantity", "value",
/// "derivatives": [per input], "elasticities": [per input, null where there is none]}]}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sensitivities {
    /// The side of the kink differentiated, where one was asked for (`null` off the kink).
    pub side: Option<Supply>,
    /// The inputs and their values.
    pub inputs: Vec<InputValue>,
    /// The observables of [`Quantity::OBSERVABLES`], in its order.
    pub observables: Vec<ObservableSensitivity>,
}

/// Sensitivities and the integrations with sensitivities they took.
pub type Counted<T> = Result<(T, u64), SensitivityError>;

impl Sensitivities {
    /// The sensitivities of `q`.
    pub fn of(&self, q: Quantity) -> Option<&ObservableSensitivity> {
        self.observables.iter().find(|o| o.quantity == q)
    }

    /// The index of `input` in [`Sensitivities::inputs`].
    pub fn input_index(&self, input: Input) -> Option<usize> {
        self.inputs.iter().position(|i| i.input == input)
    }
}

/// Why a solution has no sensitivities.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensitivityError {
    /// δ = 0: the residual moves with the contact angle as δ² log δ, so F_x is singular.
    #[error(
        "no sensitivities at a point contact: the contact angle grows as δ² log δ, so the \
         shooting Jacobian is singular there"
    )]
    PointContact,
    /// F_x is singular (a fold) or its solve is not finite.
    #[error("no sensitivities: the shooting Jacobian is singular here (a fold?)")]
    Singular,
    /// The shooting map failed at the solution.
    #[error("no sensitivities: {0}")]
    Shoot(#[from] ShootError),
}

/// The sensitivities of `solution` to the seven groups, or, with `si` (the SI inputs it
/// was solved at), to every SI input, with the observables that have SI units in SI.
/// `side` differentiates that side of min(ρ̄_B, ρ̄_l) at the contact (`None`: the side
/// its values are on). With the integrations with sensitivities spent.
pub fn sensitivities(
    solution: &Solution,
    si: Option<&SiParams>,
    side: Option<Supply>,
) -> Counted<Sensitivities> {
    let x = &solution.unknowns;
    let params = solution.params;
    // Each input is moved along a coordinate c of order one, the input being c times its
    // own value (or c itself where that is zero): SI inputs span fifty decades, and the
    // paths' rates are differences with steps relative to an O(1) coordinate.
    type Path = Box<dyn Fn(f64) -> Params + Sync>;
    let unit = |v: f64| if v != 0.0 { v } else { 1.0 };
    let (inputs, paths): (Vec<(Input, f64)>, Vec<Path>) = match si {
        None => ParamName::ALL
            .iter()
            .map(|&name| {
                let scale = unit(params.get(name));
                let path: Path = Box::new(move |c| params.with(name, c * scale));
                ((Input::Group(name), params.get(name)), path)
            })
            .unzip(),
        Some(si) => {
            let si = *si;
            SiName::ALL
                .iter()
                .map(|&name| {
                    let scale = unit(si.get(name));
                    let path: Path = Box::new(move |c| si.with(name, c * scale).groups());
                    ((Input::Si(name), si.get(name)), path)
                })
                .unzip()
        }
    };
    let coordinate = |value: f64| if value != 0.0 { 1.0 } else { 0.0 };
    let path_refs: Vec<ParamPath<'_>> = inputs
        .iter()
        .zip(&paths)
        .map(|((_, value), path)| (coordinate(*value), path.as_ref()))
        .collect();
    let along = along_paths(solution, &path_refs, side)?;
    // Per input, from per coordinate c: the input is c times its scale.
    let derivatives: Vec<[f64; PHYSICAL]> = along
        .observables
        .iter()
        .zip(&inputs)
        .map(|(d, (_, value))| d.map(|v| v / unit(*value)))
        .collect();
    let values = observables::physical(&params.groups(), x, side);
    let observables = Quantity::OBSERVABLES
        .iter()
        .enumerate()
        .map(|(q, &quantity)| {
            // In SI, y_SI = y s(inputs): dy_SI/dp = s dy/dp + y ds/dp.
            let (value, derivatives): (f64, Vec<f64>) = match si {
                Some(si) if quantity.si_scale(si, &si.scales()).is_some() => {
                    let scale = quantity.si_scale(si, &si.scales()).unwrap_or(0.0);
                    let scale_at = |input: Input, c: f64| match input {
                        Input::Si(name) => {
                            let moved = si.with(name, c * unit(si.get(name)));
                            quantity.si_scale(&moved, &moved.scales()).unwrap_or(0.0)
                        }
                        Input::Group(_) => 0.0,
                    };
                    let d = inputs
                        .iter()
                        .enumerate()
                        .map(|(k, &(input, v))| {
                            let scale_rate =
                                rate_of(&|c| scale_at(input, c), coordinate(v)) / unit(v);
                            scale * derivatives[k][q] + values[q] * scale_rate
                        })
                        .collect();
                    (values[q] * scale, d)
                }
                _ => (
                    values[q],
                    (0..inputs.len()).map(|k| derivatives[k][q]).collect(),
                ),
            };
            let elasticities = inputs
                .iter()
                .zip(&derivatives)
                .map(|(&(_, p), &d)| (value != 0.0 && p != 0.0).then(|| d * p / value))
                .collect();
            ObservableSensitivity {
                quantity,
                value,
                derivatives,
                elasticities,
            }
        })
        .collect();
    let sensitivities = Sensitivities {
        inputs: inputs
            .into_iter()
            .map(|(input, value)| InputValue { input, value })
            .collect(),
        observables,
        side,
    };
    Ok((sensitivities, along.integrations))
}

/// The derivatives of a solution along parameter paths: how the unknowns, the groups and
/// the physical observables move per unit of each path's coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct PathDerivatives {
    /// dx/dv = −F_x⁻¹ F_v, per path.
    pub unknowns: Vec<[f64; UNKNOWNS]>,
    /// The groups' rates along each path, in the order of [`ParamName::ALL`].
    pub groups: Vec<[f64; 7]>,
    /// dy/dv of the physical observables ([`Quantity::OBSERVABLES`]), per path.
    pub observables: Vec<[f64; PHYSICAL]>,
    /// Integrations with sensitivities spent.
    pub integrations: u64,
}

/// The derivatives of `solution` along `paths` (each a coordinate and the groups at a
/// coordinate, the solution's own groups at the given one), on side `side` of the kink
/// (`None`: the side its values are on): one exact Jacobian (two paths per integration)
/// and one linear solve.
pub fn along_paths(
    solution: &Solution,
    paths: &[ParamPath<'_>],
    side: Option<Supply>,
) -> Result<PathDerivatives, SensitivityError> {
    let x = &solution.unknowns;
    if x.contact_angle == 0.0 {
        return Err(SensitivityError::PointContact);
    }
    let params = solution.params;
    let tally = Tally::new();
    let mut shooting = Shooting::counted(params, solution.method, &tally);
    if let Some(side) = side {
        shooting = shooting.on_side(side);
    }
    let (_, jacobian) = shooting.exact_jacobian_on(x, paths, None)?;
    let f_x = jacobian.columns(0, UNKNOWNS).into_owned();
    let f_v = jacobian.columns(UNKNOWNS, paths.len()).into_owned();
    let dx_dv = -f_x
        .lu()
        .solve(&f_v)
        .filter(|m| m.iter().all(|v| v.is_finite()))
        .ok_or(SensitivityError::Singular)?;
    let xs = x.to_array();
    let mut out = PathDerivatives {
        unknowns: Vec::with_capacity(paths.len()),
        groups: Vec::with_capacity(paths.len()),
        observables: Vec::with_capacity(paths.len()),
        integrations: 0,
    };
    for (k, path) in paths.iter().enumerate() {
        // The observables are closed forms of x and the groups: differentiated along
        // (dx/dv, dgroups/dv) in one dual direction.
        let rates = path_rate(path);
        let seeded = std::array::from_fn(|i| Dual::<1>::new(xs[i], [dx_dv[(i, k)]]));
        let groups =
            Groups::from_fn(|name| Dual::<1>::new(params.get(name), [rates[name.index()]]));
        let y = observables::physical(&groups, &Unknowns::from_array(seeded), side);
        out.unknowns.push(std::array::from_fn(|i| dx_dv[(i, k)]));
        out.groups.push(rates);
        out.observables.push(y.map(|v| v.derivatives[0]));
    }
    out.integrations = tally.sensitivity_integrations();
    Ok(out)
}

/// The derivative of a closed form `f` at `value` (a coordinate of order one), by
/// [`central_rate`].
pub fn rate_of(f: &dyn Fn(f64) -> f64, value: f64) -> f64 {
    central_rate(value, |c| [f(c)])[0]
}

/// How close ρ̄_B must be to ρ̄_l, relative to max(1, ρ̄_l), for a solution to count as at
/// the kink: about what a solve to its tolerance can tell apart.
pub const AT_KINK: f64 = 1e-8;

/// Whether `solution` lies on the saturation kink ρ̄_B = ρ̄_l (to [`AT_KINK`]).
pub fn at_kink(solution: &Solution) -> bool {
    let (rho_b, rho_l) = (solution.unknowns.density_bottom, solution.params.rho_l);
    solution.params.gamma * rho_l != 0.0 && (rho_b - rho_l).abs() <= AT_KINK * rho_l.max(1.0)
}

/// Both one-sided sets at `solution`, a point of the kink: receptor-limited first.
pub fn both_sides(solution: &Solution, si: Option<&SiParams>) -> Counted<Vec<Sensitivities>> {
    let mut sets = Vec::with_capacity(2);
    let mut integrations = 0;
    for side in [Supply::ReceptorLimited, Supply::LigandLimited] {
        let (set, n) = sensitivities(solution, si, Some(side))?;
        sets.push(set);
        integrations += n;
    }
    Ok((sets, integrations))
}

/// The sensitivities at `solution`: off the kink one set, on its values' side; on the kink
/// ([`at_kink`]) both one-sided sets, receptor-limited (ρ̄_l above the kink's ρ̄_B) first.
pub fn sides(solution: &Solution, si: Option<&SiParams>) -> Counted<Vec<Sensitivities>> {
    if at_kink(solution) {
        both_sides(solution, si)
    } else {
        sensitivities(solution, si, None).map(|(set, n)| (vec![set], n))
    }
}

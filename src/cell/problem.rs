//! The cell as a [`ContinuationProblem`]: one swept group (optionally in its logarithm,
//! optionally with a companion group moving in proportion), the saturation kink
//! ρ̄_B − ρ̄_l as a monitor, and the validity margins of MODEL.md §7 as terminal monitors.

use super::observables::Violation;
use super::shooting::{Method, Shooting, Unknowns, UNKNOWNS};
use super::solve::evaluate;
use crate::model::{ParamName, Params};
use crate::numerics::continuation::ContinuationProblem;
use nalgebra::{DMatrix, DVector};
use std::sync::Mutex;

/// A group that moves in proportion to the swept one (value = ratio × swept value).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Companion {
    /// The companion group.
    pub param: ParamName,
    /// companion = ratio × swept.
    pub ratio: f64,
}

/// What a monitor of the cell branch watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Monitor {
    /// ρ̄_B − ρ̄_l: the saturation switch.
    Kink,
    /// A validity margin.
    Validity(Violation),
    /// Resolution of the contact: log10(‖∂r/∂δ‖∞ δ / (10 tol)). Positive while changing the
    /// contact angle by its own size changes the residual by more than ten times the Newton
    /// tolerance; as the contact shrinks to a point the residual depends on it only at
    /// O(δ²), the Jacobian turns singular (the free sphere's fold-like point contact), and
    /// below this bound δ is no longer determined by the equations.
    ContactVanishing,
}

/// Contact angles above this are resolvable whatever the tolerance (checked cheaply).
const RESOLVED_CONTACT: f64 = 1e-3;

/// A one-parameter family of cell problems.
#[derive(Debug)]
pub struct CellFamily {
    /// All groups but the swept one (and its companion).
    pub base: Params,
    /// The swept group.
    pub param: ParamName,
    /// Continue in ln(value).
    pub log: bool,
    /// A group moving in proportion.
    pub companion: Option<Companion>,
    /// Integration method.
    pub method: Method,
    /// The monitors, in order.
    pub monitors: Vec<Monitor>,
    /// A frozen step grid for the solves in progress (see [`ContinuationProblem::freeze`]).
    frozen: Mutex<Option<Vec<f64>>>,
    /// Newton tolerance the branch is solved to (for the contact-resolution monitor).
    pub tol: f64,
}

impl CellFamily {
    /// A family with the kink and all validity monitors.
    pub fn new(base: Params, param: ParamName, log: bool, method: Method) -> Self {
        let mut monitors = vec![Monitor::Kink];
        monitors.extend(Violation::ALL.map(Monitor::Validity));
        monitors.push(Monitor::ContactVanishing);
        CellFamily {
            base,
            param,
            log,
            companion: None,
            method,
            monitors,
            frozen: Mutex::new(None),
            tol: crate::numerics::newton::NewtonSettings::default().tol,
        }
    }

    /// Parameter value at continuation coordinate `p`.
    pub fn value(&self, p: f64) -> f64 {
        if self.log {
            p.exp()
        } else {
            p
        }
    }

    /// Continuation coordinate of a parameter value.
    pub fn coordinate(&self, value: f64) -> f64 {
        if self.log {
            value.ln()
        } else {
            value
        }
    }

    /// The seven groups at coordinate `p`.
    pub fn params_at(&self, p: f64) -> Params {
        let v = self.value(p);
        let mut params = self.base.with(self.param, v);
        if let Some(c) = self.companion {
            params.set(c.param, c.ratio * v);
        }
        params
    }

    fn shooting(&self, p: f64) -> Result<Shooting, String> {
        let params = self.params_at(p);
        params.validate().map_err(|e| e.to_string())?;
        Ok(Shooting {
            params,
            method: self.method,
        })
    }
}

impl CellFamily {
    /// The [`Monitor::ContactVanishing`] value at a solution.
    fn contact_resolution(&self, params: &Params, x: &Unknowns) -> f64 {
        let delta = x.contact_angle;
        if delta >= RESOLVED_CONTACT {
            return 1.0;
        }
        if delta <= 0.0 {
            return f64::NEG_INFINITY;
        }
        let shooting = Shooting {
            params: *params,
            method: self.method,
        };
        let grid = shooting.grid_at(x);
        let h = 1e-3 * delta;
        let mut moved = *x;
        moved.contact_angle += h;
        match (
            shooting.residual_on(x, grid.as_deref()),
            shooting.residual_on(&moved, grid.as_deref()),
        ) {
            (Ok(a), Ok(b)) => {
                let slope = a
                    .iter()
                    .zip(&b)
                    .fold(0.0f64, |m, (a, b)| m.max((b - a).abs()))
                    / h;
                (slope * delta / (10.0 * self.tol)).log10()
            }
            _ => f64::NEG_INFINITY,
        }
    }
}

impl ContinuationProblem for CellFamily {
    fn dim(&self) -> usize {
        UNKNOWNS
    }

    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>, String> {
        let frozen = self.frozen.lock().expect("grid lock");
        let r = self
            .shooting(p)?
            .residual_on(&Unknowns::from_slice(x.as_slice()), frozen.as_deref())
            .map_err(|e| e.to_string())?;
        Ok(DVector::from_column_slice(&r))
    }

    fn jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>), String> {
        let path = |q: f64| self.params_at(q);
        let frozen = self.frozen.lock().expect("grid lock").clone();
        let (shot, jac) = self
            .shooting(p)?
            .jacobian_on(
                &Unknowns::from_slice(x.as_slice()),
                Some((p, path)),
                frozen.as_deref(),
            )
            .map_err(|e| e.to_string())?;
        Ok((DVector::from_column_slice(&shot.residual), jac))
    }

    fn freeze(&self, x: &DVector<f64>, p: f64) {
        let grid = self
            .shooting(p)
            .ok()
            .and_then(|s| s.grid_at(&Unknowns::from_slice(x.as_slice())));
        *self.frozen.lock().expect("grid lock") = grid;
    }

    fn thaw(&self) {
        *self.frozen.lock().expect("grid lock") = None;
    }

    fn monitors(&self, x: &DVector<f64>, p: f64) -> Result<Vec<f64>, String> {
        let params = self.params_at(p);
        let unknowns = Unknowns::from_slice(x.as_slice());
        let needs_margins = self
            .monitors
            .iter()
            .any(|m| matches!(m, Monitor::Validity(_)));
        let margins = if needs_margins {
            Some(
                evaluate(&params, &unknowns, self.method)
                    .map_err(|e| e.to_string())?
                    .margins,
            )
        } else {
            None
        };
        Ok(self
            .monitors
            .iter()
            .map(|m| match m {
                Monitor::Kink => unknowns.density_bottom - params.rho_l,
                Monitor::ContactVanishing => self.contact_resolution(&params, &unknowns),
                Monitor::Validity(v) => {
                    let k = Violation::ALL.iter().position(|w| w == v).expect("listed");
                    let value = margins.expect("computed above").values()[k];
                    // The contact may shrink to a point (δ = 0) but not beyond: watch δ
                    // crossing zero from above, with the point contact itself admissible.
                    if *v == Violation::ContactBeyondPole && value == 0.0 {
                        f64::MIN_POSITIVE
                    } else {
                        value
                    }
                }
            })
            .collect())
    }

    fn monitor_is_terminal(&self, index: usize) -> bool {
        matches!(
            self.monitors[index],
            Monitor::Validity(_) | Monitor::ContactVanishing
        )
    }
}

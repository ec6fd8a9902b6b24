//! The cell as a [`ContinuationProblem`]: one swept group (optionally in its logarithm,
//! optionally with a companion group moving in proportion), the saturation kink
//! ρ̄_B − ρ̄_l as a monitor, and the validity margins of MODEL.md §7 as terminal monitors.

use super::observables::Violation;
use super::shooting::{Method, Shooting, Unknowns, UNKNOWNS};
use super::solve::{evaluate, Solution};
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

/// A frozen grid and the point (with its residual) it was adapted at.
#[derive(Debug)]
struct Frozen {
    grid: Vec<f64>,
    x: DVector<f64>,
    p: f64,
    residual: DVector<f64>,
}

/// Key of a point (x, p) for caches: the exact bits.
fn key(x: &DVector<f64>, p: f64) -> Vec<u64> {
    x.iter()
        .chain(std::iter::once(&p))
        .map(|v| v.to_bits())
        .collect()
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
    /// A frozen step grid for the solves in progress (see [`ContinuationProblem::freeze`]),
    /// with the residual of the shot that made it (the corrector's first evaluation).
    frozen: Mutex<Option<Frozen>>,
    /// Shooting integrations made (residuals, Jacobian columns, evaluations).
    shots: std::sync::atomic::AtomicU64,
    /// Solutions evaluated for the monitors, by point: the branch's records reuse them.
    evaluated: Mutex<std::collections::HashMap<Vec<u64>, Solution>>,
    /// Newton tolerance the branch is solved to (for the contact-resolution monitor).
    pub tol: f64,
    /// Values given by the user (from, to, marks): in log coordinates exp(ln v) need not
    /// round back to v, so these coordinates map back to their values exactly.
    pinned: Vec<(f64, f64)>,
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
            evaluated: Mutex::new(Default::default()),
            shots: Default::default(),
            tol: crate::numerics::newton::NewtonSettings::default().tol,
            pinned: Vec::new(),
        }
    }

    /// Make `value`'s coordinate map back to exactly `value`.
    pub fn pin(&mut self, value: f64) {
        self.pinned.push((self.coordinate(value), value));
    }

    /// Parameter value at continuation coordinate `p`.
    pub fn value(&self, p: f64) -> f64 {
        if let Some(&(_, v)) = self.pinned.iter().find(|(c, _)| *c == p) {
            return v;
        }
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
    fn count(&self, n: u64) {
        self.shots
            .fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    }

    /// Shooting integrations made so far.
    pub fn shots(&self) -> u64 {
        self.shots.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The checked solution at a point (x, p): observables, margins, validity. Cached, so
    /// the monitors and the branch's records share one evaluation per point.
    pub fn evaluate(&self, x: &DVector<f64>, p: f64) -> Result<Solution, String> {
        let k = key(x, p);
        if let Some(s) = self.evaluated.lock().expect("cache lock").get(&k) {
            return Ok(s.clone());
        }
        let s = evaluate(
            &self.params_at(p),
            &Unknowns::from_slice(x.as_slice()),
            self.method,
        )
        .map_err(|e| e.to_string())?;
        self.evaluated
            .lock()
            .expect("cache lock")
            .insert(k, s.clone());
        Ok(s)
    }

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
        self.count(3);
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
        if let Some(f) = frozen.as_ref() {
            if f.p == p && &f.x == x {
                return Ok(f.residual.clone());
            }
        }
        self.count(1);
        let r = self
            .shooting(p)?
            .residual_on(
                &Unknowns::from_slice(x.as_slice()),
                frozen.as_ref().map(|f| f.grid.as_slice()),
            )
            .map_err(|e| e.to_string())?;
        Ok(DVector::from_column_slice(&r))
    }

    fn jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>), String> {
        self.count(UNKNOWNS as u64 + 2);
        let path = |q: f64| self.params_at(q);
        let frozen = self
            .frozen
            .lock()
            .expect("grid lock")
            .as_ref()
            .map(|f| f.grid.clone());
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
        self.count(1);
        let frozen = self.shooting(p).ok().and_then(|s| {
            let shot = s
                .shoot_with(
                    &Unknowns::from_slice(x.as_slice()),
                    crate::cell::shooting::Discretisation::Integrated,
                    false,
                )
                .ok()?;
            (matches!(self.method, Method::Adaptive { .. }) && !shot.grid.is_empty()).then(|| {
                Frozen {
                    grid: shot.grid,
                    x: x.clone(),
                    p,
                    residual: DVector::from_column_slice(&shot.residual),
                }
            })
        });
        *self.frozen.lock().expect("grid lock") = frozen;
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

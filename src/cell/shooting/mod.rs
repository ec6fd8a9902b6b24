//! Unknowns → residual: the two-segment shooting problem of MODEL.md §6.
//!
//! The top segment runs from the top pole to the shielding front φ_s; it is shielded, so
//! it is the exact spherical cap of [`ShieldedCap`] and needs no integration. The bottom
//! segment runs from the contact front φ_c up to
//! φ_s in ψ = π − φ (exposed). The segments meet at φ_s, where the five membrane states
//! must be continuous; continuity there is equivalent to continuity at π/2, and neither
//! segment then contains the shielding discontinuity. The ligand/receptor switch of
//! min() is a located mode change of the bottom segment.

use crate::model::binding::Supply;
use crate::model::equations::{idx, ContactRegion, FreeMembrane, ShieldedCap, Side, STATE_DIM};
use crate::model::{Groups, Params};
use crate::numerics::dual::Scalar;
use crate::numerics::ode::{self, Node, OdeError, OdeStats, OdeSystem, Stepping, Tolerances};
use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::atomic::{AtomicU64, Ordering};

mod jacobian;
mod method;
mod unknowns;

pub use jacobian::{central_rate, path_rate, ParamPath, INTEGRATED_UNKNOWNS};
pub use method::{Method, MethodError};
pub use unknowns::{Unknowns, UNKNOWNS};

/// Why the shooting map could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShootError {
    /// The unknowns leave the domain where the segments are defined.
    #[error("unknowns out of domain: {0}")]
    Domain(&'static str),
    /// An integration failed.
    #[error("{side} segment: {source}")]
    Integration {
        /// Which segment.
        side: Side,
        /// The integrator's error.
        source: OdeError,
    },
}

/// The change of ρ̄ over the step holding a supply switch below which the switch is
/// grazed ([`OdeSystem::grazing`]), relative to max(1, ρ̄_l).
const GRAZED_DENSITY_CHANGE: f64 = 1e-6;

/// The bottom segment as an ODE system in s = ln ψ, with the min() switch as its modes.
///
/// The bottom pole ψ = 0 is a regular singular point (terms in 1/sin ψ); explicit
/// Runge–Kutta steps that are not small against ψ lose order there. In s = ln ψ the
/// system dy/ds = ψ f(ψ, y) is regular, so RK4 keeps order 4 for any contact size and
/// the boundary layer of width δ at the contact front is resolved by construction.
struct SegmentSystem<T = f64> {
    membrane: FreeMembrane<T>,
    /// Receptor-limited over the whole segment, whatever its density: the receptor-limited
    /// side of the kink, where ρ̄ ≤ ρ̄_B ≤ ρ̄_l everywhere (ρ̄ is largest at the contact
    /// front), continued to points just past it.
    receptor_limited: bool,
}

impl<T> SegmentSystem<T> {
    /// The segment with the min() switch as its modes.
    fn new(membrane: FreeMembrane<T>) -> Self {
        SegmentSystem {
            membrane,
            receptor_limited: false,
        }
    }
}

impl<T: Scalar> OdeSystem<STATE_DIM, T> for SegmentSystem<T> {
    type Mode = Supply;
    fn rhs(&self, mode: Supply, s: T, y: &[T; STATE_DIM]) -> [T; STATE_DIM] {
        let psi = s.exp();
        let mut d = self.membrane.rhs(mode, psi, y);
        for v in &mut d {
            *v = *v * psi;
        }
        d
    }
    fn switching(&self, mode: Supply, y: &[T; STATE_DIM]) -> Option<T> {
        if self.membrane.side == Side::Top || self.receptor_limited {
            // Shielded: no binding, the switch is irrelevant; or held receptor-limited.
            return None;
        }
        let excess = y[idx::DENSITY] - self.membrane.groups.rho_l;
        Some(match mode {
            Supply::LigandLimited => excess,
            Supply::ReceptorLimited => -excess,
        })
    }
    fn grazing(&self) -> Option<f64> {
        // min(ρ̄, ρ̄_l) is continuous: the binding force has a kink at the switch, no jump.
        // Near the kink ρ̄ leaves ρ̄_l only slowly (ρ̄ is largest at the contact front, and
        // with a weak drift it hardly varies): a switch where ρ̄ changes by less than
        // 1e-6 over the step moves by more than the step under a change of ρ̄_l of 1e-6
        // (a user's difference, a Newton step), and stays where it is in derivatives.
        // Moved, it adds RK4's local error times dh*/dρ̄_l: F̄_ad's ρ̄_l-derivative came out
        // −7e-3 instead of 2.6e-4 at γ₃ = 1e-8, where ρ̄ changes by 3e-8 a step.
        Some(GRAZED_DENSITY_CHANGE * self.membrane.groups.rho_l.re().max(1.0))
    }
    fn next_mode(&self, mode: Supply) -> Supply {
        match mode {
            Supply::LigandLimited => Supply::ReceptorLimited,
            Supply::ReceptorLimited => Supply::LigandLimited,
        }
    }
}

/// A trajectory node of the cell ODE.
pub type CellNode<T = f64> = Node<STATE_DIM, Supply, T>;

/// A shot's trajectories: the top cap's nodes and the bottom segment's.
pub type Trajectories<T = f64> = (Vec<CellNode<T>>, Vec<CellNode<T>>);

/// The result of one shot: residual, end states and optionally the trajectories (over a
/// dual scalar, with their derivatives).
#[derive(Debug, Clone)]
pub struct Shot<T = f64> {
    /// The eight residuals.
    pub residual: [T; UNKNOWNS],
    /// Top segment end state at φ_s.
    pub top_end: [T; STATE_DIM],
    /// Bottom segment end state at φ_s.
    pub bottom_end: [T; STATE_DIM],
    /// Supply mode in force at the bottom segment's end.
    pub bottom_mode: Supply,
    /// Step grid of the bottom segment, for replay.
    pub grid: Vec<f64>,
    /// Trajectories (top cap sampled from φ = 0, bottom from ψ = δ), if kept.
    pub nodes: Option<Trajectories<T>>,
    /// Integration work (the top cap is closed-form).
    pub stats: OdeStats,
    /// The bottom segment's largest scaled step error estimate ([`ode::Segment::max_error`]):
    /// a replayed grid with at most 1 is as fine as the adaptive method would accept.
    pub max_error: f64,
}

impl Shot {
    /// Whether every step passed the adaptive method's own error test
    /// ([`Shot::max_error`] at most 1): a replayed grid that does is as fine as the
    /// adaptive method would choose at this point, so its shot may stand as the point's
    /// evaluation.
    pub fn passes_error_test(&self) -> bool {
        self.max_error <= 1.0
    }

    /// What Jacobian columns are differenced against.
    pub fn end(&self) -> ShotEnd {
        ShotEnd {
            residual: self.residual,
            bottom: self.bottom_end,
            mode: self.bottom_mode,
        }
    }
}

/// A shot's residual and the bottom segment's end (state and supply mode): what a
/// Jacobian's columns are differenced against. The columns of the unknowns the bottom
/// segment does not depend on need nothing else.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotEnd {
    /// The eight residuals.
    pub residual: [f64; UNKNOWNS],
    /// Bottom segment end state at φ_s.
    pub bottom: [f64; STATE_DIM],
    /// Supply mode in force there.
    pub mode: Supply,
}

/// The integrations a shooting map makes and their steps, counted where it makes them
/// (atomically: a Jacobian's columns are integrated in parallel). A replay or an RK4 shot
/// counts its grid's steps, an adaptive shot the steps it took and rejected (all it was
/// allowed where it ran out of them, one where it broke down).
#[derive(Debug, Default)]
pub struct Tally {
    integrations: AtomicU64,
    sensitivity_integrations: AtomicU64,
    steps: AtomicU64,
}

impl Tally {
    /// Nothing counted yet.
    pub const fn new() -> Self {
        Tally {
            integrations: AtomicU64::new(0),
            sensitivity_integrations: AtomicU64::new(0),
            steps: AtomicU64::new(0),
        }
    }
    /// Integrations made of the state alone.
    pub fn integrations(&self) -> u64 {
        self.integrations.load(Ordering::Relaxed)
    }
    /// Integrations made of the state with its sensitivities (each costs a few plain
    /// ones: the benchmark measures how many).
    pub fn sensitivity_integrations(&self) -> u64 {
        self.sensitivity_integrations.load(Ordering::Relaxed)
    }
    /// Their integration steps.
    pub fn steps(&self) -> u64 {
        self.steps.load(Ordering::Relaxed)
    }
    fn record(&self, steps: usize, sensitivities: bool) {
        let counter = match sensitivities {
            true => &self.sensitivity_integrations,
            false => &self.integrations,
        };
        counter.fetch_add(1, Ordering::Relaxed);
        self.steps.fetch_add(steps as u64, Ordering::Relaxed);
    }
}

/// Where an uncounted shooting map counts.
static UNCOUNTED: Tally = Tally::new();

/// The shooting map at fixed parameters, counting its integrations in a [`Tally`].
#[derive(Debug, Clone, Copy)]
pub struct Shooting<'t> {
    /// The seven groups.
    pub params: Params,
    /// Integration method.
    pub method: Method,
    /// The side of min(ρ̄_B, ρ̄_l) the contact is held on (`None`: its values' side); see
    /// [`Shooting::on_side`].
    pub contact_supply: Option<Supply>,
    tally: &'t Tally,
}

impl Shooting<'static> {
    /// The map at `params` with `method`, its integrations not counted.
    pub fn new(params: Params, method: Method) -> Self {
        Shooting {
            params,
            method,
            contact_supply: None,
            tally: &UNCOUNTED,
        }
    }
}

impl<'t> Shooting<'t> {
    /// The map at `params` with `method`, counting its integrations in `tally`.
    pub fn counted(params: Params, method: Method, tally: &'t Tally) -> Self {
        Shooting {
            params,
            method,
            contact_supply: None,
            tally,
        }
    }

    /// The same map with the contact on side `supply` of min(ρ̄_B, ρ̄_l), whatever side its
    /// values are on: at the saturation kink ρ̄_B = ρ̄_l, each side's derivative. The
    /// contact's binding takes that side, and so does the bottom segment: receptor-limited
    /// throughout on that side (ρ̄ ≤ ρ̄_B everywhere), and on the ligand-limited side it
    /// starts ligand-limited and switches where ρ̄ falls below ρ̄_l (at once, at the kink
    /// itself). With a weak drift γ₃ the segment's density stays within O(γ₃) of ρ̄_B over
    /// its whole length, so the segment's side matters as much as the contact's.
    pub fn on_side(mut self, supply: Supply) -> Self {
        self.contact_supply = Some(supply);
        self
    }
}

impl Shooting<'_> {
    /// Evaluate the shooting map: the top cap in closed form, the bottom segment
    /// integrated (or, for a point contact without any binding force, the exact cap too).
    pub fn shoot(&self, x: &Unknowns, keep_nodes: bool) -> Result<Shot, ShootError> {
        self.shoot_with(x, Discretisation::Best, keep_nodes)
    }

    /// [`Shooting::shoot`] with the bottom segment's discretisation chosen.
    pub fn shoot_with(
        &self,
        x: &Unknowns,
        discretisation: Discretisation<'_>,
        keep_nodes: bool,
    ) -> Result<Shot, ShootError> {
        self.shoot_over(x, &self.params.groups(), discretisation, keep_nodes)
    }

    /// [`Shooting::shoot_with`] over any scalar: over a dual one the shot carries the
    /// derivatives of the discrete map along the directions `x` and `groups` are seeded
    /// with (its values are the `f64` shot's, bit for bit). `groups` are this map's
    /// parameters with their directions.
    pub fn shoot_over<T: Scalar>(
        &self,
        x: &Unknowns<T>,
        groups: &Groups<T>,
        discretisation: Discretisation<'_>,
        keep_nodes: bool,
    ) -> Result<Shot<T>, ShootError> {
        let p = groups;
        let values = x.values();
        check_domain(&values)?;
        let bottom_sys = SegmentSystem {
            membrane: FreeMembrane {
                groups: *groups,
                pressure_km: x.pressure_km,
                side: Side::Bottom,
            },
            receptor_limited: self.contact_supply == Some(Supply::ReceptorLimited),
        };
        let method = self.method;
        fn stepping(method: Method, grid: Option<&[f64]>) -> Stepping<'_> {
            let tol = match method {
                Method::Rk4 { steps } => return Stepping::Rk4 { steps },
                Method::Adaptive { tol } => Tolerances {
                    rtol: tol,
                    atol: tol,
                },
            };
            match grid {
                Some(g) => Stepping::Replay(g, tol),
                None => Stepping::Adaptive(tol),
            }
        }

        let (cap, top_end) = self.top_cap(x, groups)?;

        if self.closed_bottom(&values) && discretisation == Discretisation::Best {
            return self.two_caps(x, groups, cap, top_end, keep_nodes);
        }
        let replay = match discretisation {
            Discretisation::Replay(grid) => Some(grid),
            _ => None,
        };
        let contact = ContactRegion {
            supply: self.contact_supply,
            ..x.contact_of()
        };
        let (psi0, start) = contact.start_of(p, x.pressure_km);
        if !(PI - values.shielding_front > psi0.re()) {
            return Err(ShootError::Domain(
                "shielding front at or below the contact front",
            ));
        }
        let integrated = ode::integrate(
            &bottom_sys,
            contact.supply_of(p),
            psi0.ln(),
            start,
            x.shielding_front.rsub(PI).ln(),
            stepping(method, replay),
            keep_nodes,
        );
        let steps = match (replay, method, &integrated) {
            (Some(grid), _, _) => grid.len().saturating_sub(1).max(1),
            (None, Method::Rk4 { steps }, _) => steps,
            (None, Method::Adaptive { .. }, Ok(b)) => b.stats.steps + b.stats.rejected,
            (None, Method::Adaptive { .. }, Err(OdeError::TooManySteps { max })) => *max,
            (None, Method::Adaptive { .. }, Err(_)) => 1,
        };
        self.tally.record(steps, T::DERIVATIVES);
        let mut bottom = integrated.map_err(|source| ShootError::Integration {
            side: Side::Bottom,
            source,
        })?;
        // Hand out nodes in ψ, pinned exactly at both ends.
        if let Some(nodes) = &mut bottom.nodes {
            for n in nodes.iter_mut() {
                n.t = n.t.exp();
            }
            if let Some(first) = nodes.first_mut() {
                first.t = psi0;
            }
            if let Some(last) = nodes.last_mut() {
                last.t = x.shielding_front.rsub(PI);
            }
        }

        let residual = matching_residual(&top_end, &bottom.end);
        let nodes = bottom
            .nodes
            .map(|b| (cap_nodes(&cap, x.shielding_front, false), b));
        Ok(Shot {
            residual,
            top_end,
            bottom_end: bottom.end,
            bottom_mode: bottom.mode,
            grid: bottom.grid,
            nodes,
            stats: bottom.stats,
            max_error: bottom.max_error,
        })
    }

    /// The closed-form top cap of `x` and its state at the shielding front.
    fn top_cap<T: Scalar>(
        &self,
        x: &Unknowns<T>,
        groups: &Groups<T>,
    ) -> Result<(ShieldedCap<T>, [T; STATE_DIM]), ShootError> {
        let cap = ShieldedCap::of(
            groups,
            x.height_top,
            x.stretch_top,
            x.density_top,
            x.pressure_km,
        )
        .ok_or(ShootError::Domain(
            "no shielded cap: tension or pressure not positive",
        ))?;
        let end = cap.state(x.shielding_front).ok_or(ShootError::Domain(
            "shielding front beyond the end of the cap",
        ))?;
        Ok((cap, end))
    }

    /// Point contact without binding: the bottom obeys the shielded equations too, so it
    /// is a cap from the bottom pole (mirrored in height).
    fn two_caps<T: Scalar>(
        &self,
        x: &Unknowns<T>,
        groups: &Groups<T>,
        top: ShieldedCap<T>,
        top_end: [T; STATE_DIM],
        keep_nodes: bool,
    ) -> Result<Shot<T>, ShootError> {
        let bottom = ShieldedCap::of(
            groups,
            T::constant(0.0),
            x.stretch_bottom,
            x.density_bottom,
            x.pressure_km,
        )
        .ok_or(ShootError::Domain(
            "no bottom cap: tension or pressure not positive",
        ))?;
        let psi_end = x.shielding_front.rsub(PI);
        let mut bottom_end = bottom.state(psi_end).ok_or(ShootError::Domain(
            "shielding front beyond the end of the bottom cap",
        ))?;
        bottom_end[idx::HEIGHT] = -bottom_end[idx::HEIGHT];
        let nodes = keep_nodes.then(|| {
            (
                cap_nodes(&top, x.shielding_front, false),
                cap_nodes(&bottom, psi_end, true),
            )
        });
        Ok(Shot {
            residual: matching_residual(&top_end, &bottom_end),
            top_end,
            bottom_end,
            bottom_mode: Supply::ReceptorLimited,
            grid: Vec::new(),
            nodes,
            stats: OdeStats::default(),
            max_error: 0.0,
        })
    }
}

impl Shooting<'_> {
    /// The adaptive step grid at `x`, to freeze the discretisation of the solves that
    /// follow (`None` for RK4, whose grid is fixed anyway, and where `x` cannot be shot).
    pub fn grid_at(&self, x: &Unknowns) -> Option<Vec<f64>> {
        match self.method {
            Method::Rk4 { .. } => None,
            Method::Adaptive { .. } => self
                .shoot_with(x, Discretisation::Integrated, false)
                .ok()
                .map(|s| s.grid)
                .filter(|g| !g.is_empty()),
        }
    }

    /// A frozen grid this method can replay.
    fn replayable<'g>(&self, frozen: Option<&'g [f64]>) -> Option<&'g [f64]> {
        frozen.filter(|g| self.method.replays() && !g.is_empty())
    }

    /// Residual on a frozen grid (or the adaptive one where there is none).
    pub fn residual_on(
        &self,
        x: &Unknowns,
        frozen: Option<&[f64]>,
    ) -> Result<[f64; UNKNOWNS], ShootError> {
        let d = match self.replayable(frozen) {
            Some(g) => Discretisation::Replay(g),
            None => Discretisation::Best,
        };
        Ok(self.shoot_with(x, d, false)?.residual)
    }
}

/// Points at which the closed-form cap is sampled for profiles.
const CAP_SAMPLES: usize = 48;

fn cap_nodes<T: Scalar>(cap: &ShieldedCap<T>, end: T, mirrored: bool) -> Vec<CellNode<T>> {
    (0..=CAP_SAMPLES)
        .filter_map(|k| {
            let t = end * k as f64 / CAP_SAMPLES as f64;
            cap.state(t).map(|mut y| {
                if mirrored {
                    y[idx::HEIGHT] = -y[idx::HEIGHT];
                }
                Node {
                    t,
                    y,
                    mode: Supply::ReceptorLimited,
                }
            })
        })
        .collect()
}

/// Discretisation of the bottom segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Discretisation<'a> {
    /// Closed form where exact, otherwise the method's own stepping.
    Best,
    /// Always integrate with the method's own stepping.
    Integrated,
    /// Replay a recorded step grid (adaptive method only).
    Replay(&'a [f64]),
}

/// The eight residuals of MODEL.md §6 from the two segment end states at φ_s.
fn matching_residual<T: Scalar>(t: &[T; STATE_DIM], b: &[T; STATE_DIM]) -> [T; UNKNOWNS] {
    [
        t[idx::RADIUS] - b[idx::RADIUS],
        t[idx::HEIGHT] - b[idx::HEIGHT],
        t[idx::STRETCH] - b[idx::STRETCH],
        t[idx::ANGLE] - b[idx::ANGLE].rsub(PI),
        t[idx::DENSITY] - b[idx::DENSITY],
        (t[idx::VOLUME] + b[idx::VOLUME]) / (PI / 6.0) - 1.0,
        t[idx::RECEPTORS] + b[idx::RECEPTORS] - 1.0,
        t[idx::ANGLE] - FRAC_PI_2,
    ]
}

fn check_domain(x: &Unknowns) -> Result<(), ShootError> {
    if !x.to_array().iter().all(|v| v.is_finite()) {
        return Err(ShootError::Domain("non-finite unknown"));
    }
    if x.contact_angle < 0.0 {
        return Err(ShootError::Domain("contact front beyond the bottom pole"));
    }
    if !(x.shielding_front > 0.0 && x.shielding_front < PI - x.contact_angle) {
        return Err(ShootError::Domain("shielding front outside (0, φ_c)"));
    }
    if x.stretch_bottom <= 0.0 || x.stretch_top <= 0.0 {
        return Err(ShootError::Domain("non-positive pole stretch"));
    }
    Ok(())
}

#[cfg(test)]
mod tests;

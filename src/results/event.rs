//! Located events of a branch.

use super::SolutionRecord;
use crate::cell::observables::Violation;
use crate::format::Exact;
use crate::model::Swept;
use serde::{Deserialize, Serialize};
use std::fmt;

/// What happened at an event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CellEvent {
    /// The saturation kink ρ̄_B = ρ̄_l, with the one-sided slopes of F̄_ad there and how
    /// well the solution's accuracy determines its place.
    Kink {
        /// dF̄_ad/d(value) just below the kink.
        slope_below: f64,
        /// dF̄_ad/d(value) just above the kink.
        slope_above: f64,
        /// How far the kink may lie from the located value, in the value's units: the
        /// error of the test function ρ̄_B − ρ̄_l there (its value plus its change under
        /// a tighter integration, widened by the most the tighter one may still be off:
        /// × 1/(1 − 100^−½) for tol/100, × 16/15 for twice the RK4 steps) over its
        /// smaller one-sided slope. Where ρ̄_B − ρ̄_l
        /// barely changes along the branch this is far wider than the bracket. `None`
        /// where the slope vanishes or the tighter solve failed.
        uncertainty: Option<f64>,
    },
    /// A fold (turning point) in the swept group.
    Fold,
    /// A validity boundary of MODEL.md §7.
    Invalid {
        /// The condition that fails beyond it.
        condition: Violation,
    },
    /// The contact shrinks to a point the residual no longer resolves.
    ContactVanished,
    /// With bending: the contact has shrunk to a tenth of the boundary layer's width,
    /// past which it shrinks exponentially (MODEL.md §11) and a branch stops.
    SmallContact,
}

impl CellEvent {
    /// The name in files.
    pub fn name(&self) -> &'static str {
        match self {
            CellEvent::Kink { .. } => "kink",
            CellEvent::Fold => "fold",
            CellEvent::Invalid { .. } => "invalid",
            CellEvent::ContactVanished => "contact_vanished",
            CellEvent::SmallContact => "small_contact",
        }
    }
}

impl fmt::Display for CellEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CellEvent::Kink { .. } => f.write_str("saturation kink"),
            CellEvent::Fold => f.write_str("fold"),
            CellEvent::Invalid { condition } => write!(f, "validity boundary ({condition})"),
            CellEvent::ContactVanished => f.write_str("vanishing contact"),
            CellEvent::SmallContact => f.write_str("small-contact limit"),
        }
    }
}

/// A located event with the solution there.
#[derive(Debug, Clone)]
pub struct EventRecord {
    /// What happened.
    pub kind: CellEvent,
    /// What is swept.
    pub param: Swept,
    /// Its value at the event.
    pub value: f64,
    /// Whether the location converged (a terminal event that could not be located is
    /// reported at the last admissible point, unconverged).
    pub converged: bool,
    /// The swept group's values at the ends of the final bracket (ordered as values); the
    /// value itself, twice, for a kink located on its hyperplane ρ̄_B = ρ̄_l.
    pub bracket: [f64; 2],
    /// The solution there.
    pub solution: SolutionRecord,
    /// At a kink of a scene that asks for them, both one-sided sets of sensitivities.
    pub sensitivities: Option<super::SensitivityRecord>,
}

impl fmt::Display for EventRecord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at {} = {}", self.kind, self.param, Exact(self.value))
    }
}

/// The JSON form: kind, place, the kind's own fields, then the solution.
#[derive(Serialize)]
struct EventJson<'a> {
    kind: &'static str,
    #[serde(serialize_with = "Swept::serialize_name")]
    param: Swept,
    value: f64,
    converged: bool,
    bracket: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    condition: Option<Violation>,
    #[serde(skip_serializing_if = "Option::is_none")]
    slope_below: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    slope_above: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    uncertainty: Option<f64>,
    #[serde(flatten)]
    solution: &'a SolutionRecord,
    #[serde(skip_serializing_if = "Option::is_none")]
    sensitivities: Option<&'a super::SensitivityRecord>,
}

impl Serialize for EventRecord {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (condition, slopes, uncertainty) = match self.kind {
            CellEvent::Invalid { condition } => (Some(condition), None, None),
            CellEvent::Kink {
                slope_below,
                slope_above,
                uncertainty,
            } => (None, Some((slope_below, slope_above)), uncertainty),
            CellEvent::Fold | CellEvent::ContactVanished | CellEvent::SmallContact => {
                (None, None, None)
            }
        };
        EventJson {
            kind: self.kind.name(),
            param: self.param,
            value: self.value,
            converged: self.converged,
            bracket: self.bracket,
            condition,
            slope_below: slopes.map(|s| s.0),
            slope_above: slopes.map(|s| s.1),
            uncertainty,
            solution: &self.solution,
            sensitivities: self.sensitivities.as_ref(),
        }
        .serialize(s)
    }
}

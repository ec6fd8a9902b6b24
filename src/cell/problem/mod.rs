//! The cell as a [`ContinuationProblem`](crate::numerics::problem::ContinuationProblem): one swept group (optionally in its logarithm,
//! optionally with a companion group moving in proportion), the saturation kink
//! ρ̄_B − ρ̄_l as a monitor, and the validity margins of MODEL.md §7 as terminal monitors.

pub use super::error::EvaluationError;
use super::observables::Violation;
use crate::model::{ParamName, Params};
use nalgebra::DVector;

mod bending;
mod family;
mod plane;
mod sweep;

pub use bending::{BendingFamily, SmallContact, SMALL_CONTACT, THIN_LAYER};
pub use family::CellFamily;
pub use plane::CellPlane;
pub use sweep::Sweep;

/// Which of the cell's monitors a family watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Watch {
    /// The saturation kink (an event).
    pub kink: bool,
    /// The validity margins and the contact's resolution (the admissible region's bounds).
    pub validity: bool,
}

impl Watch {
    /// Every monitor.
    pub const ALL: Watch = Watch {
        kink: true,
        validity: true,
    };
    /// None: a walk that only has to arrive.
    pub const NOTHING: Watch = Watch {
        kink: false,
        validity: false,
    };
    /// The kink alone.
    pub const KINK: Watch = Watch {
        kink: true,
        validity: false,
    };
    /// The admissible region's bounds alone.
    pub const VALIDITY: Watch = Watch {
        kink: false,
        validity: true,
    };
}

/// A group that moves in proportion to the swept one (value = ratio × swept value).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Companion {
    /// The companion group.
    pub param: ParamName,
    /// companion = ratio × swept.
    pub ratio: f64,
}

/// What a monitor of the cell branch watches (declared to the engine as a
/// [`Monitor`](crate::numerics::problem::Monitor)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellMonitor {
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

impl std::fmt::Display for CellMonitor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CellMonitor::Kink => f.write_str("the saturation kink"),
            CellMonitor::Validity(v) => write!(f, "validity: {}", v.name()),
            CellMonitor::ContactVanishing => f.write_str("the contact's resolution"),
        }
    }
}

/// A frozen grid and the point (with its residual) it was adapted at.
#[derive(Debug, Clone)]
struct FrozenGrid {
    grid: Vec<f64>,
    x: DVector<f64>,
    params: Params,
    residual: DVector<f64>,
}

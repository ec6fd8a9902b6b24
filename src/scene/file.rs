//! The scene file's JSON schema as serde reads it: every key optional where the scene
//! may leave it out, unknown keys rejected. Validation turns it into a
//! [`super::Scene`].

use crate::cell::{Curve, Profile};
use crate::model::{ParamName, Params, SiParams};
use serde::Deserialize;

/// Solver settings a scene or branch may give.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverFile {
    /// "adaptive" (default) or "rk4".
    pub method: Option<String>,
    /// Adaptive tolerance.
    pub tol: Option<f64>,
    /// RK4 steps.
    pub steps: Option<usize>,
    /// First arclength step.
    pub ds: Option<f64>,
    /// Smallest arclength step.
    pub ds_min: Option<f64>,
    /// Largest arclength step.
    pub ds_max: Option<f64>,
    /// Most points on a branch.
    pub max_points: Option<usize>,
    /// Weight of the state in the arclength norm, in (0, 1).
    pub theta: Option<f64>,
    /// Corrector iterations the step control aims at.
    pub target_iterations: Option<u64>,
    /// Largest step growth factor after an easy point.
    pub growth: Option<f64>,
    /// Smallest step shrink factor after a hard point.
    pub shrink: Option<f64>,
}

/// Which events a branch searches for.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields, default)]
pub struct EventsFile {
    /// The saturation kink.
    pub kink: bool,
    /// Folds.
    pub fold: bool,
    /// Validity boundaries (stop there).
    pub invalid: bool,
}

impl Default for EventsFile {
    fn default() -> Self {
        EventsFile {
            kink: true,
            fold: true,
            invalid: true,
        }
    }
}

/// A companion group in a scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompanionFile {
    /// The group.
    pub param: ParamName,
    /// companion = ratio × swept value.
    pub ratio: f64,
}

/// One branch in a scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BranchFile {
    /// Name (default: the swept parameter).
    pub name: Option<String>,
    /// The swept group (in an SI scene: the swept SI input).
    pub param: String,
    /// Start value.
    pub from: f64,
    /// End value.
    pub to: f64,
    /// Continue in ln(value).
    #[serde(default)]
    pub log: bool,
    /// Values to land on exactly, with profiles.
    #[serde(default)]
    pub marks: Vec<f64>,
    /// A group moving in proportion.
    pub companion: Option<CompanionFile>,
    /// Solver settings (override the scene's).
    pub solver: Option<SolverFile>,
    /// Events to search for.
    #[serde(default)]
    pub events: EventsFile,
    /// Track an event instead of a solution: "kink" (the saturation kink, ρ̄_l free) or
    /// "fold" (a fold in `fold_param`, found on a branch from its scene value to `fold_to`).
    pub track: Option<TrackFile>,
    /// For "fold": the group in which the fold is a turning point.
    pub fold_param: Option<ParamName>,
    /// For "fold": where the search branch in `fold_param` ends.
    pub fold_to: Option<f64>,
    /// Start from a point of an earlier sweep instead of reaching the start from the free
    /// sphere.
    pub start: Option<StartFile>,
    /// The bending stiffness κ̄_b of this branch alone (default: the scene's), so that
    /// one scene can hold branches with and without bending.
    pub kappa_b: Option<f64>,
    /// In an SI scene: the bending modulus κ_b (J) of this branch alone (default: the
    /// scene's).
    pub bending_modulus: Option<f64>,
}

/// A value printed in the source, to draw on a response curve: points, a level, or the
/// percentage change of the curve over the branch.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceFile {
    /// The curve it belongs to (one of the scene's `curves`).
    pub curve: Curve,
    /// Printed points (swept value, curve value).
    #[serde(default)]
    pub points: Vec<[f64; 2]>,
    /// A printed level of the curve (a dashed line).
    pub level: Option<f64>,
    /// A printed percentage change of the curve over the branch: (max − min)/max × 100.
    pub change_percent: Option<f64>,
    /// Where the value is printed, in words.
    pub source: String,
}

/// A saved point to start a branch from.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartFile {
    /// The summary.json of the earlier sweep (relative to the working directory).
    pub from: std::path::PathBuf,
    /// The branch in it.
    pub branch: String,
    /// The point's index on that branch.
    pub point: usize,
}

/// What a branch may track.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackFile {
    /// The saturation kink ρ̄_l* = ρ̄_B.
    Kink,
    /// A fold.
    Fold,
}

/// A scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Scene name (output directory name).
    pub name: String,
    /// What the scene reproduces.
    #[serde(default)]
    pub description: String,
    /// Groups that differ from the original state.
    pub params: Option<Params>,
    /// Or: the cell's physical properties in SI units (MODEL.md §10) that differ from the
    /// thesis' physical state; branches then sweep SI inputs.
    pub si: Option<SiParams>,
    /// Solver settings for all branches.
    pub solver: Option<SolverFile>,
    /// The branches.
    pub branches: Vec<BranchFile>,
    /// Response curves to draw.
    #[serde(default)]
    pub curves: Vec<Curve>,
    /// Which of the `curves` are drawn on a logarithmic y axis.
    #[serde(default)]
    pub log_curves: Vec<Curve>,
    /// Profile charts to draw at the marks.
    #[serde(default)]
    pub profiles: Vec<Profile>,
    /// Parameter maps.
    #[serde(default)]
    pub maps: Vec<MapFile>,
    /// Values printed in the source (the thesis), drawn on the response curves for
    /// comparison.
    #[serde(default)]
    pub references: Vec<ReferenceFile>,
    /// Give every observable's sensitivity to every group (SI input in an SI scene) at
    /// the marks and kinks of the branches: in summary.json, a CSV and elasticity charts.
    #[serde(default)]
    pub sensitivities: bool,
}

/// One axis of a parameter map in a scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisFile {
    /// The group on this axis (in an SI scene: the SI input).
    pub param: String,
    /// First grid value.
    pub from: f64,
    /// Last grid value.
    pub to: f64,
    /// Number of grid values (2 ..= 64).
    pub n: usize,
    /// Geometric spacing (and a log axis).
    #[serde(default)]
    pub log: bool,
}

/// A parameter map in a scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapFile {
    /// Name (file name of the chart).
    pub name: String,
    /// "kink": the tracked saturation kink's quantities; "solution": the solution's at
    /// the scene's ρ̄_l.
    pub of: TrackFileOrSolution,
    /// The quantity mapped (e.g. "F_ad" or, for kinks, "rho_l").
    pub quantity: Curve,
    /// Horizontal axis: each row is a branch along it.
    pub x: AxisFile,
    /// Vertical axis: one row per value.
    pub y: AxisFile,
}

/// What a map shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackFileOrSolution {
    /// The saturation kink.
    Kink,
    /// The solution.
    Solution,
}

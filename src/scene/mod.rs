//! Scene files: the JSON schema (serde, unknown keys rejected), validation with key paths,
//! and the validated [`Scene`] the runner works from.
//!
//! A scene states only what differs from the original state.

use crate::cell::problem::Companion;
use crate::cell::{Curve, Method, Profile};
use crate::model::{ParamName, Params, SiAxis, SiName, SiParams, Swept};
use crate::numerics::continuation::ContinuationSettings;
use std::path::Path;

mod file;
pub mod saved;
mod validate;

pub use file::*;

/// A printed value to compare with, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// The curve.
    pub curve: Curve,
    /// What was printed.
    pub printed: Printed,
    /// Where.
    pub source: String,
}

/// What a reference gives.
#[derive(Debug, Clone, PartialEq)]
pub enum Printed {
    /// Points (swept value, curve value).
    Points(Vec<(f64, f64)>),
    /// A level of the curve.
    Level(f64),
    /// The percentage change of the curve over the branch.
    ChangePercent(f64),
}

/// What a validated branch follows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Track {
    /// The saturation kink, with ρ̄_l free.
    Kink,
    /// A fold in `param`, found on a branch from the scene value of `param` to `to`.
    Fold {
        /// The group in which the solution branch turns.
        param: ParamName,
        /// End of the search branch.
        to: f64,
    },
}

/// A validated map axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The group (for an SI axis: the first group its input enters).
    pub param: ParamName,
    /// The SI input on this axis, in an SI scene (its values are then in SI).
    pub si: Option<SiName>,
    /// Grid values in order.
    pub values: Vec<f64>,
    /// Log axis.
    pub log: bool,
}

/// A validated map.
#[derive(Debug, Clone)]
pub struct Map {
    /// Name.
    pub name: String,
    /// Kink or solution quantities.
    pub of_kink: bool,
    /// The quantity.
    pub quantity: Curve,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Solver settings of the row branches (the scene's).
    pub solver: BranchSolver,
    /// The SI inputs of an SI scene, whose axes are SI inputs.
    pub si: Option<SiParams>,
}

impl Axis {
    /// What the axis sweeps.
    pub fn swept(&self) -> Swept {
        match self.si {
            Some(n) => Swept::Si(n),
            None => Swept::Group(self.param),
        }
    }
}

/// Continuation and solver settings of a branch, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchSolver {
    /// Integration method.
    pub method: Method,
    /// Continuation settings (steps, point limit, the corrector's tolerance for `method`;
    /// no marks yet).
    pub continuation: ContinuationSettings,
}

/// A validated branch.
#[derive(Clone)]
pub struct BranchSpec {
    /// Unique name within the scene.
    pub name: String,
    /// Swept group (for an SI branch: the first group its SI input enters).
    pub param: ParamName,
    /// The swept SI input and the others, for a branch of an SI scene (values, marks and
    /// results are then in SI units).
    pub si: Option<SiAxis>,
    /// Start value.
    pub from: f64,
    /// End value.
    pub to: f64,
    /// Logarithmic continuation.
    pub log: bool,
    /// Marks, in the order given.
    pub marks: Vec<f64>,
    /// Companion.
    pub companion: Option<Companion>,
    /// Solver.
    pub solver: BranchSolver,
    /// Events.
    pub events: EventsFile,
    /// A tracked event instead of a solution branch.
    pub track: Option<Track>,
    /// Whether marks carry their profiles and error estimates (map rows need only the
    /// values).
    pub full_marks: bool,
    /// Whether marks and kinks carry their sensitivities (the scene's `sensitivities`;
    /// never for a map row).
    pub sensitivities: bool,
    /// The curves its charts draw (the scene's `curves`; none for a map row): the branch
    /// is sampled finely enough to draw them.
    pub drawn: Vec<Drawn>,
    /// A solution to start from instead of reaching the start from the free sphere (a map
    /// row warm-started from its column).
    pub start: Option<Start>,
    /// The branch's own κ̄_b, where it sets one (in an SI scene: from its own bending
    /// modulus, which its SI axis also carries).
    pub kappa_b: Option<f64>,
}

/// As derived, but `kappa_b` is left out where the branch sets none, so that the
/// fingerprints of scenes without bending stay what they were.
impl std::fmt::Debug for BranchSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("BranchSpec");
        d.field("name", &self.name)
            .field("param", &self.param)
            .field("si", &self.si)
            .field("from", &self.from)
            .field("to", &self.to)
            .field("log", &self.log)
            .field("marks", &self.marks)
            .field("companion", &self.companion)
            .field("solver", &self.solver)
            .field("events", &self.events)
            .field("track", &self.track)
            .field("full_marks", &self.full_marks)
            .field("sensitivities", &self.sensitivities)
            .field("drawn", &self.drawn)
            .field("start", &self.start);
        if let Some(k) = self.kappa_b {
            d.field("kappa_b", &k);
        }
        d.finish()
    }
}

/// A known solution at a branch's start values.
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    /// The summary.json it was read from (none: a map row's start, from its column).
    pub from: Option<std::path::PathBuf>,
    /// The unknowns there.
    pub unknowns: crate::cell::Unknowns,
    /// ρ̄_l there (for a tracked kink: ρ̄_l*, which the branch leaves free).
    pub rho_l: f64,
    /// With bending, the solution there (the fluid `unknowns` are then unused).
    pub bending: Option<crate::cell::bending::BendingStart>,
}

/// A curve as a chart draws it: against the swept value, on a linear or a logarithmic y
/// axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Drawn {
    /// The curve.
    pub curve: Curve,
    /// Whether its y axis is logarithmic.
    pub log: bool,
}

/// A validated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Base parameters (of an SI scene: its SI inputs' groups).
    pub params: Params,
    /// The SI inputs of an SI scene.
    pub si: Option<SiParams>,
    /// Branches.
    pub branches: Vec<BranchSpec>,
    /// Curves to draw.
    pub curves: Vec<Curve>,
    /// The curves drawn on a logarithmic y axis (some of `curves`).
    pub log_curves: Vec<Curve>,
    /// Profiles to draw.
    pub profiles: Vec<Profile>,
    /// Parameter maps.
    pub maps: Vec<Map>,
    /// Printed values to compare with.
    pub references: Vec<Reference>,
    /// Whether the branches' marks and kinks carry sensitivities.
    pub sensitivities: bool,
}

/// A rejected scene: one line naming the file, the key path and the problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct SceneError {
    /// The scene file.
    pub file: String,
    /// Key path, value and allowed range, or the parser's message with line:column.
    pub message: String,
}

/// Read and validate a scene file.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let err = |message: String| SceneError {
        file: file.clone(),
        message,
    };
    let text = crate::input::read_text(path, crate::input::MAX_SCENE_BYTES)
        .map_err(|e| err(e.to_string()))?;
    parse(&text, &file)
}

/// The most marks a branch may have: each carries its whole profile (in its CSV and the
/// journal), as many as a map axis has values.
pub const MAX_MARKS: usize = 64;

/// The most marks of a branch whose profiles are drawn: the charts' legends hold this
/// many.
pub const MAX_DRAWN_MARKS: usize = 16;

/// Parse and validate scene text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Scene, SceneError> {
    let err = |message: String| SceneError {
        file: file.to_string(),
        message,
    };
    let mut de = serde_json::Deserializer::from_str(text);
    let raw: SceneFile = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path.is_empty() || path == "." {
            err(inner.to_string())
        } else {
            err(format!("{path}: {inner}"))
        }
    })?;
    // One JSON value and nothing after it.
    de.end()
        .map_err(|e| err(format!("text after the scene: {e}")))?;
    validate::validate(raw).map_err(err)
}

impl BranchSpec {
    /// The groups it runs at, from the scene's `params`: with its own κ̄_b where it sets
    /// one.
    pub fn params(&self, params: &Params) -> Params {
        match self.kappa_b {
            Some(k) => params.with(ParamName::KappaB, k),
            None => *params,
        }
    }

    /// Whether it is a branch with bending (κ̄_b > 0 at its groups, or κ̄_b swept).
    pub fn bending(&self, params: &Params) -> bool {
        self.params(params).kappa_b > 0.0 || self.param == ParamName::KappaB
    }

    /// What it sweeps.
    pub fn swept(&self) -> Swept {
        match &self.si {
            Some(axis) => Swept::Si(axis.name),
            None => Swept::Group(self.param),
        }
    }
}

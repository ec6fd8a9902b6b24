//! Scene files: the JSON schema (serde, unknown keys rejected), validation with key paths,
//! and the validated [`Scene`] the runner works from.
//!
//! A scene states only what differs from the original state.

use crate::cell::problem::Companion;
use crate::cell::{Curve, Method, Profile};
use crate::format::Exact;
use crate::model::{ParamName, Params, ParamsError, SiAxis, SiName, SiParams, Swept};
use crate::numerics::continuation::ContinuationSettings;
use serde::Deserialize;
use std::path::Path;

pub mod saved;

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
#[derive(Debug, Clone)]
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
    /// The curves its charts draw (the scene's `curves`; none for a map row): the branch
    /// is sampled finely enough to draw them.
    pub drawn: Vec<Drawn>,
    /// A solution to start from instead of reaching the start from the free sphere (a map
    /// row warm-started from its column).
    pub start: Option<Start>,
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
    validate(raw).map_err(err)
}

fn validate(raw: SceneFile) -> Result<Scene, String> {
    check_name("name", &raw.name, true)?;
    let (params, si) = match (raw.params, raw.si) {
        (Some(_), Some(_)) => {
            return Err(
                "params and si: give the groups (params) or the SI inputs (si), not both".into(),
            )
        }
        (params, None) => (params.unwrap_or_default(), None),
        (None, Some(si)) => {
            let groups = si.checked_groups().map_err(|e| format!("si: {e}"))?;
            (groups, Some(si))
        }
    };
    params.validate().map_err(|e| match e {
        ParamsError::OutOfRange {
            name,
            value,
            allowed,
        } => format!(
            "params.{name} = {}: allowed range is {allowed}",
            Exact(value)
        ),
        e => format!("params: {e}"),
    })?;
    if raw.branches.is_empty() && raw.maps.is_empty() {
        return Err("branches: at least one branch (or map) is required".into());
    }
    let scene_solver = raw.solver.clone().unwrap_or_default();
    only_its_methods_setting(&scene_solver, None, "solver")?;
    let mut branches: Vec<BranchSpec> = Vec::new();
    for (i, b) in raw.branches.iter().enumerate() {
        let at = format!("branches[{i}]");
        let branch = match &si {
            None => validate_branch(&params, None, &scene_solver, b, &at)?,
            Some(si) => validate_branch(&params, Some(si), &scene_solver, b, &at)?,
        };
        if branches.iter().any(|x| x.name == branch.name) {
            return Err(format!(
                "branches[{i}].name = {:?}: branch names must be unique",
                branch.name
            ));
        }
        let most = if raw.profiles.is_empty() {
            MAX_MARKS
        } else {
            MAX_DRAWN_MARKS
        };
        if branch.marks.len() > most {
            return Err(format!(
                "branches[{i}].marks: {} marks, at most {most}{}",
                branch.marks.len(),
                if raw.profiles.is_empty() {
                    " (each carries its whole profile)"
                } else {
                    " where profiles are drawn (one legend entry each): give fewer, or no profiles"
                }
            ));
        }
        let drawn = raw
            .curves
            .iter()
            .map(|&curve| Drawn {
                curve,
                log: raw.log_curves.contains(&curve),
            })
            .collect();
        branches.push(BranchSpec { drawn, ..branch });
    }
    let mut maps: Vec<Map> = Vec::new();
    for (i, m) in raw.maps.iter().enumerate() {
        let at = format!("maps[{i}]");
        if maps.iter().any(|x| x.name == m.name) {
            return Err(format!(
                "{at}.name = {:?}: map names must be unique",
                m.name
            ));
        }
        maps.push(validate_map(&params, si.as_ref(), &scene_solver, m, &at)?);
    }
    for (i, c) in raw.log_curves.iter().enumerate() {
        if !raw.curves.contains(c) {
            return Err(format!(
                "log_curves[{i}] = {c}: not one of the scene's curves (curves draws it, log_curves puts its y axis on a log scale)"
            ));
        }
    }
    let references = raw
        .references
        .iter()
        .enumerate()
        .map(|(i, r)| validate_reference(r, &raw.curves, &format!("references[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Scene {
        name: raw.name,
        description: raw.description,
        params,
        si,
        branches,
        curves: raw.curves,
        log_curves: raw.log_curves,
        profiles: raw.profiles,
        maps,
        references,
    })
}

/// A printed value, checked: one of points, level or change_percent, finite, on a curve
/// the scene draws.
fn validate_reference(r: &ReferenceFile, curves: &[Curve], at: &str) -> Result<Reference, String> {
    if !curves.contains(&r.curve) {
        return Err(format!(
            "{at}.curve = {}: not one of the scene's curves",
            r.curve
        ));
    }
    let given = usize::from(!r.points.is_empty())
        + usize::from(r.level.is_some())
        + usize::from(r.change_percent.is_some());
    if given != 1 {
        return Err(format!(
            "{at}: give exactly one of points, level and change_percent"
        ));
    }
    let finite = |v: f64, key: &str| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("{at}.{key} = {}: must be finite", Exact(v)))
        }
    };
    let printed = if let Some(v) = r.level {
        Printed::Level(finite(v, "level")?)
    } else if let Some(v) = r.change_percent {
        Printed::ChangePercent(finite(v, "change_percent")?)
    } else {
        let mut points = Vec::new();
        for (k, p) in r.points.iter().enumerate() {
            points.push((
                finite(p[0], &format!("points[{k}][0]"))?,
                finite(p[1], &format!("points[{k}][1]"))?,
            ));
        }
        Printed::Points(points)
    };
    if r.source.trim().is_empty() {
        return Err(format!("{at}.source: say where the value is printed"));
    }
    Ok(Reference {
        curve: r.curve,
        printed,
        source: r.source.clone(),
    })
}

/// A name that becomes (part of) a file name: letters, digits, '-', '_' (and '.', not
/// leading, where `dots`).
fn check_name(key: &str, name: &str, dots: bool) -> Result<(), String> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_') || dots && c == '.';
    if name.is_empty() || !name.chars().all(allowed) || name.starts_with('.') {
        return Err(if dots {
            format!("{key} = {name:?}: allowed are letters, digits, '-', '_' and '.', not starting with '.'")
        } else {
            format!("{key} = {name:?}: allowed are letters, digits, '-' and '_'")
        });
    }
    Ok(())
}

/// One branch, checked; `at` is its key path.
fn validate_branch(
    params: &Params,
    si: Option<&SiParams>,
    scene_solver: &SolverFile,
    b: &BranchFile,
    at: &str,
) -> Result<BranchSpec, String> {
    let key = |k: &str| format!("{at}.{k}");
    let (param, si) = swept(si, &b.param, at)?;
    for (k, v) in [("from", b.from), ("to", b.to)] {
        if !v.is_finite() {
            return Err(format!("{} = {}: must be finite", key(k), Exact(v)));
        }
    }
    if b.from == b.to {
        return Err(format!(
            "{} = {}: must differ from from = {}",
            key("to"),
            b.to,
            b.from
        ));
    }
    if b.log && !(b.from > 0.0 && b.to > 0.0) {
        return Err(format!(
            "{}: a logarithmic branch needs from > 0 and to > 0 (from = {}, to = {})",
            key("log"),
            b.from,
            b.to
        ));
    }
    let companion = validate_companion(b, param, si.is_some(), at)?;
    let groups_at = |v: f64| match &si {
        Some(axis) => axis.groups_at(v),
        None => {
            let mut p = params.with(param, v);
            if let Some(c) = companion {
                p.set(c.param, c.ratio * v);
            }
            p
        }
    };
    for (k, v) in [("from", b.from), ("to", b.to)] {
        admissible(si.as_ref(), || groups_at(v), v)
            .map_err(|e| format!("{} = {}: gives {e}", key(k), Exact(v)))?;
    }
    let (lo, hi) = (b.from.min(b.to), b.from.max(b.to));
    for (k, &m) in b.marks.iter().enumerate() {
        if !(m >= lo && m <= hi) {
            return Err(format!(
                "{}[{k}] = {}: allowed range is [{}, {}] (between from and to)",
                key("marks"),
                Exact(m),
                Exact(lo),
                Exact(hi)
            ));
        }
    }
    if let Some(own) = &b.solver {
        only_its_methods_setting(own, scene_solver.method.as_deref(), &key("solver"))?;
    }
    let solver = merge_solver(scene_solver, b.solver.as_ref()).map_err(|e| {
        let prefix = if b.solver.is_some() {
            key("solver")
        } else {
            "solver".into()
        };
        format!("{prefix}.{e}")
    })?;
    let coordinate = |v: f64| match (&si, b.log) {
        (_, true) => v.ln(),
        (Some(axis), false) => v / axis.unit_value(),
        (None, false) => v,
    };
    let unit = match (&si, b.log) {
        (_, true) => format!("ln {}", b.param),
        (Some(axis), false) => {
            format!("{} / {:e} {}", b.param, axis.unit_value(), axis.name.unit())
        }
        (None, false) => b.param.clone(),
    };
    let length = (coordinate(b.to) - coordinate(b.from)).abs();
    let solver = fit_first_step(solver, b, scene_solver, at, length, &unit)?;
    let track = validate_track(params, b, param, companion, si.is_some(), at)?;
    let start = match &b.start {
        None => None,
        Some(file) => Some(saved_start(&groups_at(b.from), track, file, at)?),
    };
    let name = b.name.clone().unwrap_or_else(|| b.param.clone());
    check_name(&key("name"), &name, false)?;
    Ok(BranchSpec {
        name,
        param,
        si,
        from: b.from,
        to: b.to,
        log: b.log,
        marks: b.marks.clone(),
        companion,
        solver,
        events: b.events,
        track,
        full_marks: true,
        drawn: Vec::new(),
        start,
    })
}

/// What a branch or map axis named `name` sweeps: its group, or (in an SI scene) its SI
/// input with the scene's other inputs; the group is then the first one the input enters.
fn swept(
    si: Option<&SiParams>,
    name: &str,
    at: &str,
) -> Result<(ParamName, Option<SiAxis>), String> {
    match si {
        None => ParamName::parse(name).map(|p| (p, None)).ok_or_else(|| {
            let allowed: Vec<&str> = ParamName::ALL.iter().map(|p| p.as_str()).collect();
            format!(
                "{at}.param = {name:?}: allowed are {} (or give \"si\" and sweep an SI input)",
                allowed.join(", ")
            )
        }),
        Some(base) => SiName::parse(name)
            .map(|n| {
                (
                    n.groups()[0],
                    Some(SiAxis {
                        name: n,
                        base: *base,
                    }),
                )
            })
            .ok_or_else(|| {
                let allowed: Vec<&str> = SiName::ALL.iter().map(|n| n.as_str()).collect();
                format!(
                    "{at}.param = {name:?}: in an SI scene a branch sweeps an SI input: allowed are {}",
                    allowed.join(", ")
                )
            }),
    }
}

/// Whether the model takes the swept value `v`: an SI axis judges its SI inputs there
/// (so that a rejection names them), else the groups at `v` (from `groups`) are judged.
fn admissible(
    axis: Option<&SiAxis>,
    groups: impl FnOnce() -> Params,
    v: f64,
) -> Result<(), String> {
    match axis {
        Some(axis) => axis
            .inputs_at(v)
            .checked_groups()
            .map(|_| ())
            .map_err(|e| e.to_string()),
        None => groups().validate().map_err(|e| e.to_string()),
    }
}

impl BranchSpec {
    /// What it sweeps.
    pub fn swept(&self) -> Swept {
        match &self.si {
            Some(axis) => Swept::Si(axis.name),
            None => Swept::Group(self.param),
        }
    }
}

/// A branch's saved start: the point's groups must be the branch's groups at its start
/// (the group a tracked event leaves free excepted).
fn saved_start(
    expected: &Params,
    track: Option<Track>,
    file: &StartFile,
    at: &str,
) -> Result<Start, String> {
    let point = saved::load_point(&file.from, &file.branch, file.point)
        .map_err(|e| format!("{at}.start: {e}"))?;
    let (saved, unknowns) = (point.params, point.unknowns);
    let free = match track {
        Some(Track::Kink) => Some(ParamName::RhoL),
        Some(Track::Fold { param, .. }) => Some(param),
        None => None,
    };
    for name in ParamName::ALL.into_iter().filter(|n| Some(*n) != free) {
        let (a, e) = (saved.get(name), expected.get(name));
        if (a - e).abs() > 1e-12 * e.abs().max(1e-300) {
            return Err(format!(
                "{at}.start: point {} of branch {} in {} has {name} = {a}, but the branch starts at {name} = {e}",
                file.point,
                file.branch,
                file.from.display()
            ));
        }
    }
    Ok(Start {
        from: Some(file.from.clone()),
        unknowns,
        rho_l: saved.rho_l,
    })
}

/// The first step against the branch's length in its continuation coordinate: a `ds`
/// given longer than the branch is an error; the default is shortened to fit.
fn fit_first_step(
    solver: BranchSolver,
    b: &BranchFile,
    scene_solver: &SolverFile,
    at: &str,
    length: f64,
    unit: &str,
) -> Result<BranchSolver, String> {
    let c = &solver.continuation;
    if c.ds() <= length {
        return Ok(solver);
    }
    let key = if b.solver.as_ref().and_then(|s| s.ds).is_some() {
        Some(format!("{at}.solver.ds"))
    } else {
        scene_solver.ds.map(|_| "solver.ds".to_string())
    };
    if let Some(key) = key {
        return Err(format!(
            "{key} = {}: longer than {at} ({length} in {unit}); allowed range is (0, {length}]",
            c.ds()
        ));
    }
    let ds = length.max(c.ds_min());
    let continuation = c
        .to_builder()
        .ds(ds)
        .ds_max(c.ds_max().max(ds))
        .build()
        .map_err(|e| format!("{at}.solver.{e}"))?;
    Ok(BranchSolver {
        continuation,
        ..solver
    })
}

fn validate_companion(
    b: &BranchFile,
    param: ParamName,
    si: bool,
    at: &str,
) -> Result<Option<Companion>, String> {
    let Some(c) = &b.companion else {
        return Ok(None);
    };
    if si {
        return Err(format!(
            "{at}.companion: not available in an SI scene (an SI input moves every group it enters by itself)"
        ));
    }
    if c.param == param {
        return Err(format!(
            "{at}.companion.param = {}: must differ from the swept param",
            c.param
        ));
    }
    if !(c.ratio.is_finite() && c.ratio > 0.0) {
        return Err(format!(
            "{at}.companion.ratio = {}: allowed range is finite, > 0",
            c.ratio
        ));
    }
    Ok(Some(Companion {
        param: c.param,
        ratio: c.ratio,
    }))
}

fn validate_track(
    params: &Params,
    b: &BranchFile,
    param: ParamName,
    companion: Option<Companion>,
    si: bool,
    at: &str,
) -> Result<Option<Track>, String> {
    let fold_keys =
        |k: &str| format!("{at}.{k}: fold_param and fold_to go with \"track\": \"fold\"");
    match (b.track, b.fold_param, b.fold_to) {
        (None, None, None) => Ok(None),
        (None, _, _) => Err(fold_keys("fold_param")),
        (Some(TrackFile::Kink), None, None) => {
            if param == ParamName::RhoL || companion.is_some_and(|c| c.param == ParamName::RhoL) {
                return Err(format!(
                    "{at}.param = rho_l: a tracked kink has rho_l free; sweep another group"
                ));
            }
            Ok(Some(Track::Kink))
        }
        (Some(TrackFile::Kink), _, _) => Err(fold_keys("track")),
        (Some(TrackFile::Fold), Some(_), Some(_)) if si => Err(format!(
            "{at}.track: a tracked fold is not available in an SI scene yet (its fold_param is a group)"
        )),
        (Some(TrackFile::Fold), Some(fp), Some(to)) => {
            if fp == param || companion.is_some_and(|c| c.param == fp) {
                return Err(format!(
                    "{at}.fold_param = {fp}: must differ from the swept groups"
                ));
            }
            let start = params.get(fp);
            if !to.is_finite() || to == start {
                return Err(format!(
                    "{at}.fold_to = {to}: must be finite and differ from the scene value {fp} = {start}"
                ));
            }
            params
                .with(fp, to)
                .validate()
                .map_err(|e| format!("{at}.fold_to = {}: gives {e}", Exact(to)))?;
            Ok(Some(Track::Fold { param: fp, to }))
        }
        (Some(TrackFile::Fold), _, _) => Err(format!(
            "{at}.track: \"track\": \"fold\" needs fold_param and fold_to"
        )),
    }
}

/// One map, checked; `at` is its key path.
fn validate_map(
    params: &Params,
    si: Option<&SiParams>,
    scene_solver: &SolverFile,
    m: &MapFile,
    at: &str,
) -> Result<Map, String> {
    check_name(&format!("{at}.name"), &m.name, false)?;
    let of_kink = m.of == TrackFileOrSolution::Kink;
    if !of_kink && m.quantity == Curve::LigandDensity {
        return Err(format!(
            "{at}.quantity = \"rho_l\": a solution map has rho_l fixed (map a quantity of the solution, or the kink's rho_l)"
        ));
    }
    if m.x.param == m.y.param {
        return Err(format!(
            "{at}.y.param = {}: must differ from x.param",
            m.y.param
        ));
    }
    let x = validate_axis(params, si, &m.x, of_kink, &format!("{at}.x"))?;
    let y = validate_axis(params, si, &m.y, of_kink, &format!("{at}.y"))?;
    Ok(Map {
        name: m.name.clone(),
        of_kink,
        quantity: m.quantity,
        x,
        y,
        solver: merge_solver(scene_solver, None).map_err(|e| format!("solver.{e}"))?,
        si: si.copied(),
    })
}

fn validate_axis(
    params: &Params,
    si: Option<&SiParams>,
    a: &AxisFile,
    of_kink: bool,
    at: &str,
) -> Result<Axis, String> {
    let (param, axis) = swept(si, &a.param, at)?;
    if of_kink && param == ParamName::RhoL {
        return Err(format!(
            "{at}.param = {}: a kink map has rho_l free",
            a.param
        ));
    }
    if !(2..=64).contains(&a.n) {
        return Err(format!("{at}.n = {}: allowed range is [2, 64]", a.n));
    }
    if !(a.from.is_finite() && a.to.is_finite()) || a.from == a.to {
        return Err(format!(
            "{at}: from = {} and to = {} must be finite and differ",
            a.from, a.to
        ));
    }
    if a.log && !(a.from > 0.0 && a.to > 0.0) {
        return Err(format!("{at}.log: needs from > 0 and to > 0"));
    }
    for v in [a.from, a.to] {
        admissible(axis.as_ref(), || params.with(param, v), v)
            .map_err(|e| format!("{at} = {}: gives {e}", Exact(v)))?;
    }
    let values: Vec<f64> = (0..a.n)
        .map(|k| {
            let t = k as f64 / (a.n - 1) as f64;
            if k == 0 {
                a.from
            } else if k == a.n - 1 {
                a.to
            } else if a.log {
                a.from * (a.to / a.from).powf(t)
            } else {
                a.from + (a.to - a.from) * t
            }
        })
        .collect();
    Ok(Axis {
        param,
        si: axis.map(|a| a.name),
        values,
        log: a.log,
    })
}

/// A solver object (at `at`) that gives the other method's setting: RK4's `steps` where its
/// method (its own, else `inherited`, else adaptive) is adaptive, or the adaptive `tol`
/// where it is RK4. It would do nothing, so it is an error, not ignored.
fn only_its_methods_setting(
    file: &SolverFile,
    inherited: Option<&str>,
    at: &str,
) -> Result<(), String> {
    let method = file.method.as_deref().or(inherited).unwrap_or("adaptive");
    match (method, file.steps, file.tol) {
        ("adaptive", Some(steps), _) => Err(format!(
            "{at}.steps = {steps}: a setting of method rk4, but the method is adaptive (whose setting is tol)"
        )),
        ("rk4", _, Some(tol)) => Err(format!(
            "{at}.tol = {}: a setting of method adaptive, but the method is rk4 (whose setting is steps)",
            Exact(tol)
        )),
        _ => Ok(()),
    }
}

fn merge_solver(scene: &SolverFile, branch: Option<&SolverFile>) -> Result<BranchSolver, String> {
    let b = branch.cloned().unwrap_or_default();
    let method_name = b
        .method
        .clone()
        .or(scene.method.clone())
        .unwrap_or_else(|| "adaptive".into());
    // Each method takes its own setting only (a branch may change the scene's method and
    // leave its setting behind).
    let (steps, tol) = (b.steps.or(scene.steps), b.tol.or(scene.tol));
    let method = match method_name.as_str() {
        "rk4" => Method::parse(&method_name, steps, None),
        _ => Method::parse(&method_name, None, tol),
    }
    .map_err(|e| e.to_string())?;
    let defaults = ContinuationSettings::default();
    let ds = b.ds.or(scene.ds).unwrap_or(defaults.ds());
    let ds_min = b.ds_min.or(scene.ds_min).unwrap_or(defaults.ds_min());
    let ds_max = b.ds_max.or(scene.ds_max).unwrap_or(defaults.ds_max());
    // Scene-level bounds beyond what the engine itself requires.
    for (key, v) in [("ds", ds), ("ds_min", ds_min), ("ds_max", ds_max)] {
        if !(v.is_finite() && v > 0.0 && v <= 10.0) {
            return Err(format!("{key} = {}: allowed range is (0, 10]", Exact(v)));
        }
    }
    let max_points = b.max_points.or(scene.max_points).unwrap_or(2000);
    if !(2..=100_000).contains(&max_points) {
        return Err(format!(
            "max_points = {max_points}: allowed range is [2, 100000]"
        ));
    }
    let mut builder = ContinuationSettings::builder()
        .ds(ds)
        .ds_min(ds_min)
        .ds_max(ds_max)
        .max_points(max_points);
    if let Some(v) = b.theta.or(scene.theta) {
        builder = builder.theta(v);
    }
    if let Some(v) = b.target_iterations.or(scene.target_iterations) {
        builder = builder.target_iterations(v);
    }
    if let Some(v) = b.growth.or(scene.growth) {
        builder = builder.growth(v);
    }
    if let Some(v) = b.shrink.or(scene.shrink) {
        builder = builder.shrink(v);
    }
    let continuation = builder
        .newton(crate::cell::solve::corrector_newton(
            crate::numerics::newton::NewtonSettings::default().tol(),
            method,
        ))
        .build()
        .map_err(|e| e.to_string())?;
    Ok(BranchSolver {
        method,
        continuation,
    })
}

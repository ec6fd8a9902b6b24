//! Scene files: the JSON schema (serde, unknown keys rejected), validation with key paths,
//! and the validated [`Scene`] the runner works from.
//!
//! A scene states only what differs from the original state.

use crate::cell::problem::Companion;
use crate::cell::Method;
use crate::model::{ParamName, Params};
use serde::Deserialize;
use std::path::Path;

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
    /// The swept group.
    pub param: ParamName,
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
    #[serde(default)]
    pub params: Params,
    /// Solver settings for all branches.
    pub solver: Option<SolverFile>,
    /// The branches.
    pub branches: Vec<BranchFile>,
    /// Response curves to draw (observable names).
    #[serde(default)]
    pub curves: Vec<String>,
    /// Profile charts to draw at the marks.
    #[serde(default)]
    pub profiles: Vec<String>,
    /// Parameter maps.
    #[serde(default)]
    pub maps: Vec<MapFile>,
}

/// One axis of a parameter map in a scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisFile {
    /// The group on this axis.
    pub param: ParamName,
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
    /// The quantity mapped (a curve name, e.g. "F_ad" or, for kinks, "rho_l").
    pub quantity: String,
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
    /// The group.
    pub param: ParamName,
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
    pub quantity: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Solver settings of the row branches (the scene's).
    pub solver: BranchSolver,
}

/// Continuation and solver settings of a branch, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchSolver {
    /// Integration method.
    pub method: Method,
    /// First arclength step.
    pub ds: f64,
    /// Smallest step.
    pub ds_min: f64,
    /// Largest step.
    pub ds_max: f64,
    /// Most points.
    pub max_points: usize,
}

/// A validated branch.
#[derive(Debug, Clone)]
pub struct Branch {
    /// Unique name within the scene.
    pub name: String,
    /// Swept group.
    pub param: ParamName,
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
}

/// A validated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Base parameters.
    pub params: Params,
    /// Branches.
    pub branches: Vec<Branch>,
    /// Curves to draw.
    pub curves: Vec<String>,
    /// Profiles to draw.
    pub profiles: Vec<String>,
    /// Parameter maps.
    pub maps: Vec<Map>,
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

/// Observables a scene may ask to draw as curves.
pub const CURVES: [&str; 6] = ["F_ad", "F_ad_km", "p_f", "p_m", "height", "rho_l"];
/// Profile charts a scene may ask for.
pub const PROFILES: [&str; 5] = ["shape", "rho", "f_b", "J", "J_sp"];

/// Read and validate a scene file.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SceneError {
        file: file.clone(),
        message: format!("cannot read: {e}"),
    })?;
    parse(&text, &file)
}

/// Parse and validate scene text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Scene, SceneError> {
    let err = |message: String| SceneError {
        file: file.to_string(),
        message,
    };
    let de = &mut serde_json::Deserializer::from_str(text);
    let raw: SceneFile = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path.is_empty() || path == "." {
            err(inner.to_string())
        } else {
            err(format!("{path}: {inner}"))
        }
    })?;
    validate(raw).map_err(err)
}

fn validate(raw: SceneFile) -> Result<Scene, String> {
    if raw.name.is_empty()
        || !raw
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
        || raw.name.starts_with('.')
    {
        return Err(format!(
            "name = {:?}: allowed are letters, digits, '-', '_' and '.', not starting with '.'",
            raw.name
        ));
    }
    raw.params.validate().map_err(|e| {
        format!(
            "params.{} = {}: allowed range is {}",
            e.name, e.value, e.allowed
        )
    })?;
    if raw.branches.is_empty() && raw.maps.is_empty() {
        return Err("branches: at least one branch (or map) is required".into());
    }
    for (key, list, allowed) in [
        ("curves", &raw.curves, &CURVES[..]),
        ("profiles", &raw.profiles, &PROFILES[..]),
    ] {
        for (i, c) in list.iter().enumerate() {
            if !allowed.contains(&c.as_str()) {
                return Err(format!(
                    "{key}[{i}] = {c:?}: allowed are {}",
                    allowed.join(", ")
                ));
            }
        }
    }
    let scene_solver = raw.solver.clone().unwrap_or_default();
    let mut branches = Vec::new();
    for (i, b) in raw.branches.iter().enumerate() {
        let at = |key: &str| format!("branches[{i}].{key}");
        for (key, v) in [("from", b.from), ("to", b.to)] {
            if !v.is_finite() {
                return Err(format!("{} = {v}: must be finite", at(key)));
            }
        }
        if b.from == b.to {
            return Err(format!(
                "{} = {}: must differ from from = {}",
                at("to"),
                b.to,
                b.from
            ));
        }
        if b.log && !(b.from > 0.0 && b.to > 0.0) {
            return Err(format!(
                "{}: a logarithmic branch needs from > 0 and to > 0 (from = {}, to = {})",
                at("log"),
                b.from,
                b.to
            ));
        }
        let companion = match &b.companion {
            None => None,
            Some(c) => {
                if c.param == b.param {
                    return Err(format!(
                        "{} = {}: must differ from the swept param",
                        at("companion.param"),
                        c.param
                    ));
                }
                if !(c.ratio.is_finite() && c.ratio > 0.0) {
                    return Err(format!(
                        "{} = {}: allowed range is finite, > 0",
                        at("companion.ratio"),
                        c.ratio
                    ));
                }
                Some(Companion {
                    param: c.param,
                    ratio: c.ratio,
                })
            }
        };
        for (key, v) in [("from", b.from), ("to", b.to)] {
            let mut p = raw.params.with(b.param, v);
            if let Some(c) = companion {
                p.set(c.param, c.ratio * v);
            }
            p.validate()
                .map_err(|e| format!("{} = {v}: gives {e}", at(key)))?;
        }
        let (lo, hi) = (b.from.min(b.to), b.from.max(b.to));
        for (k, &m) in b.marks.iter().enumerate() {
            if !(m >= lo && m <= hi) {
                return Err(format!(
                    "{}[{k}] = {m}: allowed range is [{lo}, {hi}] (between from and to)",
                    at("marks")
                ));
            }
        }
        let solver = merge_solver(&scene_solver, b.solver.as_ref()).map_err(|e| {
            format!(
                "{}.{e}",
                if b.solver.is_some() {
                    at("solver")
                } else {
                    "solver".into()
                }
            )
        })?;
        let track = match (b.track, b.fold_param, b.fold_to) {
            (None, None, None) => None,
            (None, _, _) => {
                return Err(format!(
                    "{}: fold_param and fold_to go with \"track\": \"fold\"",
                    at("fold_param")
                ))
            }
            (Some(TrackFile::Kink), None, None) => {
                if b.param == ParamName::RhoL
                    || companion.is_some_and(|c| c.param == ParamName::RhoL)
                {
                    return Err(format!(
                        "{} = rho_l: a tracked kink has rho_l free; sweep another group",
                        at("param")
                    ));
                }
                Some(Track::Kink)
            }
            (Some(TrackFile::Kink), _, _) => {
                return Err(format!(
                    "{}: fold_param and fold_to go with \"track\": \"fold\"",
                    at("track")
                ))
            }
            (Some(TrackFile::Fold), Some(fp), Some(to)) => {
                if fp == b.param || companion.is_some_and(|c| c.param == fp) {
                    return Err(format!(
                        "{} = {fp}: must differ from the swept groups",
                        at("fold_param")
                    ));
                }
                let start = raw.params.get(fp);
                if !to.is_finite() || to == start {
                    return Err(format!(
                        "{} = {to}: must be finite and differ from the scene value {fp} = {start}",
                        at("fold_to")
                    ));
                }
                raw.params
                    .with(fp, to)
                    .validate()
                    .map_err(|e| format!("{} = {to}: gives {e}", at("fold_to")))?;
                Some(Track::Fold { param: fp, to })
            }
            (Some(TrackFile::Fold), _, _) => {
                return Err(format!(
                    "{}: \"track\": \"fold\" needs fold_param and fold_to",
                    at("track")
                ))
            }
        };
        let name = b
            .name
            .clone()
            .unwrap_or_else(|| b.param.as_str().to_string());
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_'))
        {
            return Err(format!(
                "{} = {name:?}: allowed are letters, digits, '-' and '_'",
                at("name")
            ));
        }
        if branches.iter().any(|x: &Branch| x.name == name) {
            return Err(format!(
                "{} = {name:?}: branch names must be unique",
                at("name")
            ));
        }
        branches.push(Branch {
            name,
            param: b.param,
            from: b.from,
            to: b.to,
            log: b.log,
            marks: b.marks.clone(),
            companion,
            solver,
            events: b.events,
            track,
        });
    }
    let mut maps = Vec::new();
    for (i, m) in raw.maps.iter().enumerate() {
        let at = |key: &str| format!("maps[{i}].{key}");
        let valid_name = !m.name.is_empty()
            && m.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_'));
        if !valid_name || maps.iter().any(|x: &Map| x.name == m.name) {
            return Err(format!(
                "{} = {:?}: letters, digits, '-' and '_', unique among maps",
                at("name"),
                m.name
            ));
        }
        let of_kink = m.of == TrackFileOrSolution::Kink;
        let mut allowed: Vec<&str> = CURVES.to_vec();
        if !of_kink {
            allowed.retain(|c| *c != "rho_l");
        }
        if !allowed.contains(&m.quantity.as_str()) {
            return Err(format!(
                "{} = {:?}: allowed are {}",
                at("quantity"),
                m.quantity,
                allowed.join(", ")
            ));
        }
        if m.x.param == m.y.param {
            return Err(format!(
                "{} = {}: must differ from x.param",
                at("y.param"),
                m.y.param
            ));
        }
        let mut axes = Vec::new();
        for (key, a) in [("x", &m.x), ("y", &m.y)] {
            if of_kink && a.param == ParamName::RhoL {
                return Err(format!(
                    "{}.param = rho_l: a kink map has rho_l free",
                    at(key)
                ));
            }
            if !(2..=64).contains(&a.n) {
                return Err(format!("{}.n = {}: allowed range is [2, 64]", at(key), a.n));
            }
            if !(a.from.is_finite() && a.to.is_finite()) || a.from == a.to {
                return Err(format!(
                    "{}: from = {} and to = {} must be finite and differ",
                    at(key),
                    a.from,
                    a.to
                ));
            }
            if a.log && !(a.from > 0.0 && a.to > 0.0) {
                return Err(format!("{}.log: needs from > 0 and to > 0", at(key)));
            }
            for v in [a.from, a.to] {
                raw.params
                    .with(a.param, v)
                    .validate()
                    .map_err(|e| format!("{} = {v}: gives {e}", at(key)))?;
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
            axes.push(Axis {
                param: a.param,
                values,
                log: a.log,
            });
        }
        let y = axes.pop().expect("two axes");
        let x = axes.pop().expect("two axes");
        maps.push(Map {
            name: m.name.clone(),
            of_kink,
            quantity: m.quantity.clone(),
            x,
            y,
            solver: merge_solver(&scene_solver, None).map_err(|e| format!("solver.{e}"))?,
        });
    }
    Ok(Scene {
        name: raw.name,
        description: raw.description,
        params: raw.params,
        branches,
        curves: raw.curves,
        profiles: raw.profiles,
        maps,
    })
}

fn merge_solver(scene: &SolverFile, branch: Option<&SolverFile>) -> Result<BranchSolver, String> {
    let b = branch.cloned().unwrap_or_default();
    let method_name = b
        .method
        .clone()
        .or(scene.method.clone())
        .unwrap_or_else(|| "adaptive".into());
    let tol = b.tol.or(scene.tol);
    let steps = b.steps.or(scene.steps);
    let method = match method_name.as_str() {
        "adaptive" => {
            let tol = tol.unwrap_or(1e-11);
            if !(tol.is_finite() && (1e-15..=1e-2).contains(&tol)) {
                return Err(format!("tol = {tol}: allowed range is [1e-15, 1e-2]"));
            }
            Method::Adaptive { tol }
        }
        "rk4" => {
            let steps = steps.unwrap_or(400);
            if !(4..=1_000_000).contains(&steps) {
                return Err(format!("steps = {steps}: allowed range is [4, 1000000]"));
            }
            Method::Rk4 { steps }
        }
        other => {
            return Err(format!(
                "method = {other:?}: allowed are \"adaptive\", \"rk4\""
            ))
        }
    };
    let defaults = crate::numerics::continuation::ContinuationSettings::default();
    let ds = b.ds.or(scene.ds).unwrap_or(defaults.ds);
    let ds_min = b.ds_min.or(scene.ds_min).unwrap_or(defaults.ds_min);
    let ds_max = b.ds_max.or(scene.ds_max).unwrap_or(defaults.ds_max);
    for (key, v) in [("ds", ds), ("ds_min", ds_min), ("ds_max", ds_max)] {
        if !(v.is_finite() && v > 0.0 && v <= 10.0) {
            return Err(format!("{key} = {v}: allowed range is (0, 10]"));
        }
    }
    if !(ds_min <= ds && ds <= ds_max) {
        return Err(format!(
            "ds = {ds}: must lie in [ds_min, ds_max] = [{ds_min}, {ds_max}]"
        ));
    }
    let max_points = b.max_points.or(scene.max_points).unwrap_or(2000);
    if !(2..=100_000).contains(&max_points) {
        return Err(format!(
            "max_points = {max_points}: allowed range is [2, 100000]"
        ));
    }
    Ok(BranchSolver {
        method,
        ds,
        ds_min,
        ds_max,
        max_points,
    })
}

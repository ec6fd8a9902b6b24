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
pub const CURVES: [&str; 5] = ["F_ad", "F_ad_km", "p_f", "p_m", "height"];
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
    if raw.branches.is_empty() {
        return Err("branches: at least one branch is required".into());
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
        });
    }
    Ok(Scene {
        name: raw.name,
        description: raw.description,
        params: raw.params,
        branches,
        curves: raw.curves,
        profiles: raw.profiles,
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

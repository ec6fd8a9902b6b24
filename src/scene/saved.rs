//! Points of earlier results as starting points: a point of a branch in a summary.json,
//! read back as its groups and the eight unknowns (which its observables determine).

use crate::cell::Unknowns;
use crate::input::ReadError;
use crate::model::{ParamName, Params, ParamsError, SiError, SiParams};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Why a saved point could not be read: the file, and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("{}: {problem}", file.display())]
pub struct SavedPointError {
    /// The summary.json.
    pub file: PathBuf,
    /// What is wrong.
    pub problem: Box<SavedPointProblem>,
}

/// What is wrong with a saved point's file.
#[derive(Debug, thiserror::Error)]
pub enum SavedPointProblem {
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// It is not JSON of a summary's shape.
    #[error("not a summary.json: {0}")]
    NotJson(#[from] serde_json::Error),
    /// It is JSON, but not a summary this program wrote (a scene file, say).
    #[error("not a summary.json of cellad-cont (it has no \"program\"; a scene file is not one: give the summary.json its sweep wrote)")]
    NotSummary,
    /// It has no branch of that name.
    #[error("no branch {branch:?} ({})", match names.is_empty() {
        true => "it has no branches, only maps".to_string(),
        false => format!("there are {}", names.join(", ")),
    })]
    NoBranch {
        /// The branch asked for.
        branch: String,
        /// The branches it has.
        names: Vec<String>,
    },
    /// The branch has no point of that index.
    #[error("branch {branch} has {points} points; point {index} is not one of 0 ..= {}", points.saturating_sub(1))]
    NoPoint {
        /// The branch.
        branch: String,
        /// Its points.
        points: usize,
        /// The index asked for.
        index: usize,
    },
    /// The point has bending (not taken as a start yet).
    #[error("point {index} of branch {branch} has kappa_b = {kappa_b}: starting from a point with bending is not supported yet; give its groups, kappa_b among them, without the point instead")]
    Bending {
        /// The point.
        index: usize,
        /// The branch.
        branch: String,
        /// Its κ̄_b.
        kappa_b: f64,
    },
    /// The point lacks a value it needs.
    #[error("point {index} of branch {branch} has no {key}")]
    Missing {
        /// The point.
        index: usize,
        /// Its branch.
        branch: String,
        /// The key.
        key: String,
    },
    /// Its groups are not an admissible set.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// Its SI inputs cannot be used.
    #[error("point {index} of branch {branch}: {source}")]
    Si {
        /// The point.
        index: usize,
        /// Its branch.
        branch: String,
        /// Why.
        #[source]
        source: SiError,
    },
    /// Its groups are not those of its SI inputs.
    #[error("point {index} of branch {branch}: its params are not the groups of its si.inputs")]
    NotOneState {
        /// The point.
        index: usize,
        /// Its branch.
        branch: String,
    },
}

/// A point of an earlier result.
#[derive(Debug, Clone, PartialEq)]
pub struct SavedPoint {
    /// Its groups.
    pub params: Params,
    /// Its SI inputs, where it was computed in SI.
    pub si: Option<SiParams>,
    /// Its unknowns.
    pub unknowns: Unknowns,
}

/// What a summary.json holds of its points: only the keys a saved point needs are read,
/// every other value is skipped without being kept (a summary may be large).
#[derive(serde::Deserialize)]
struct SummaryFile {
    /// The program that wrote it: a summary has one, a scene file has none.
    program: Option<serde::de::IgnoredAny>,
    #[serde(default)]
    branches: Vec<BranchEntry>,
}

#[derive(serde::Deserialize)]
struct BranchEntry {
    name: String,
    #[serde(default)]
    points: Vec<PointEntry>,
}

/// A point: its groups, the observables its unknowns follow from, its SI inputs.
#[derive(serde::Deserialize)]
#[allow(non_snake_case)]
struct PointEntry {
    #[serde(default)]
    params: std::collections::BTreeMap<String, f64>,
    lambda_B: Option<f64>,
    rho_B: Option<f64>,
    height: Option<f64>,
    lambda_T: Option<f64>,
    rho_T: Option<f64>,
    phi_c: Option<f64>,
    p_f: Option<f64>,
    phi_s: Option<f64>,
    si: Option<SiEntry>,
}

#[derive(serde::Deserialize)]
struct SiEntry {
    inputs: SiParams,
}

/// Point `index` of branch `branch` in the summary.json at `path`: its groups, SI
/// inputs (in an SI scene) and unknowns. Errors name the file and what is missing.
pub fn load_point(path: &Path, branch: &str, index: usize) -> Result<SavedPoint, SavedPointError> {
    read_point(path, branch, index).map_err(|problem| SavedPointError {
        file: path.to_path_buf(),
        problem: Box::new(problem),
    })
}

fn read_point(path: &Path, branch: &str, index: usize) -> Result<SavedPoint, SavedPointProblem> {
    let text = crate::input::read_text(path, crate::input::MAX_RESULT_BYTES)?;
    let summary: SummaryFile = serde_json::from_str(&text)?;
    if summary.program.is_none() {
        return Err(SavedPointProblem::NotSummary);
    }
    let branches = &summary.branches;
    let b =
        branches
            .iter()
            .find(|b| b.name == branch)
            .ok_or_else(|| SavedPointProblem::NoBranch {
                branch: branch.to_string(),
                names: branches.iter().map(|b| b.name.clone()).collect(),
            })?;
    let points = &b.points;
    let point = points
        .get(index)
        .ok_or_else(|| SavedPointProblem::NoPoint {
            branch: branch.to_string(),
            points: points.len(),
            index,
        })?;
    saved_of(point, branch, index)
}

/// A point given by itself, as JSON: a branch's point or mark of a summary.json, or a
/// `solve --json` record (its groups, the observables its unknowns follow from, and in
/// SI `si.inputs`). Its problems name it as point 0 of branch `label`.
pub fn point_of_record(text: &str, label: &str) -> Result<SavedPoint, SavedPointProblem> {
    let point: PointEntry = serde_json::from_str(text)?;
    saved_of(&point, label, 0)
}

/// The saved point of `point`, point `index` of branch `branch`.
fn saved_of(
    point: &PointEntry,
    branch: &str,
    index: usize,
) -> Result<SavedPoint, SavedPointProblem> {
    let missing = |key: &str| SavedPointProblem::Missing {
        index,
        branch: branch.to_string(),
        key: key.to_string(),
    };
    let number = |v: Option<f64>, key: &str| v.ok_or_else(|| missing(key));
    if let Some(&kappa_b) = point
        .params
        .get(ParamName::KappaB.as_str())
        .filter(|k| **k != 0.0)
    {
        return Err(SavedPointProblem::Bending {
            index,
            branch: branch.to_string(),
            kappa_b,
        });
    }
    let mut params = Params::default();
    for name in ParamName::ALL {
        let v = point.params.get(name.as_str()).copied();
        params.set(name, v.ok_or_else(|| missing(&format!("params.{name}")))?);
    }
    params.validate()?;
    let si = match &point.si {
        None => None,
        Some(SiEntry { inputs: si }) => {
            let groups = si
                .checked_groups()
                .map_err(|source| SavedPointProblem::Si {
                    index,
                    branch: branch.to_string(),
                    source,
                })?;
            let close = ParamName::ALL.iter().all(|&n| {
                let (a, b) = (groups.get(n), params.get(n));
                (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
            });
            if !close {
                // The groups must be the SI inputs' own, or the point is not one state.
                return Err(SavedPointProblem::NotOneState {
                    index,
                    branch: branch.to_string(),
                });
            }
            Some(*si)
        }
    };
    let unknowns = Unknowns {
        stretch_bottom: number(point.lambda_B, "lambda_B")?,
        density_bottom: number(point.rho_B, "rho_B")?,
        height_top: number(point.height, "height")?,
        stretch_top: number(point.lambda_T, "lambda_T")?,
        density_top: number(point.rho_T, "rho_T")?,
        contact_angle: PI - number(point.phi_c, "phi_c")?,
        pressure_km: number(point.p_f, "p_f")? * params.p0(),
        shielding_front: number(point.phi_s, "phi_s")?,
    };
    Ok(SavedPoint {
        params,
        si,
        unknowns,
    })
}

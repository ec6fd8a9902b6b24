//! Points of earlier results as starting points: a point of a branch in a summary.json,
//! read back as its groups and the eight unknowns (which its observables determine).

use crate::cell::Unknowns;
use crate::model::{ParamName, Params, SiParams};
use std::f64::consts::PI;
use std::path::Path;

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

/// Point `index` of branch `branch` in the summary.json at `path`: its groups, SI
/// inputs (in an SI scene) and unknowns. Errors name the file and what is missing.
pub fn load_point(path: &Path, branch: &str, index: usize) -> Result<SavedPoint, String> {
    let shown = path.display();
    let text = crate::input::read_text(path, crate::input::MAX_RESULT_BYTES)
        .map_err(|e| format!("{shown}: {e}"))?;
    let summary: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{shown}: not a summary.json: {e}"))?;
    let branches = summary["branches"]
        .as_array()
        .ok_or_else(|| format!("{shown}: not a summary.json (no branches)"))?;
    let b = branches
        .iter()
        .find(|b| b["name"] == branch)
        .ok_or_else(|| {
            let names: Vec<&str> = branches.iter().filter_map(|b| b["name"].as_str()).collect();
            format!(
                "{shown}: no branch {branch:?} (there are {})",
                names.join(", ")
            )
        })?;
    let points = b["points"].as_array().map_or(&[][..], |p| p.as_slice());
    let point = points.get(index).ok_or_else(|| {
        format!(
            "{shown}: branch {branch} has {} points; --point {index} is not one of 0 ..= {}",
            points.len(),
            points.len().saturating_sub(1)
        )
    })?;
    let number = |key: &str| {
        point[key]
            .as_f64()
            .ok_or_else(|| format!("{shown}: point {index} of branch {branch} has no {key}"))
    };
    let mut params = Params::default();
    for name in ParamName::ALL {
        let v = point["params"][name.as_str()].as_f64().ok_or_else(|| {
            format!("{shown}: point {index} of branch {branch} has no params.{name}")
        })?;
        params.set(name, v);
    }
    params.validate().map_err(|e| format!("{shown}: {e}"))?;
    let si = match point.get("si").map(|si| &si["inputs"]) {
        None => None,
        Some(inputs) => {
            let si: SiParams = serde_json::from_value(inputs.clone()).map_err(|e| {
                format!("{shown}: point {index} of branch {branch}: si.inputs: {e}")
            })?;
            let groups = si
                .checked_groups()
                .map_err(|e| format!("{shown}: point {index} of branch {branch}: {e}"))?;
            let close = ParamName::ALL.iter().all(|&n| {
                let (a, b) = (groups.get(n), params.get(n));
                (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
            });
            if !close {
                // The groups must be the SI inputs' own, or the point is not one state.
                return Err(format!(
                    "{shown}: point {index} of branch {branch}: its params are not the groups of its si.inputs"
                ));
            }
            Some(si)
        }
    };
    let unknowns = Unknowns {
        stretch_bottom: number("lambda_B")?,
        density_bottom: number("rho_B")?,
        height_top: number("height")?,
        stretch_top: number("lambda_T")?,
        density_top: number("rho_T")?,
        contact_angle: PI - number("phi_c")?,
        pressure_km: number("p_f")? * params.p0(),
        shielding_front: number("phi_s")?,
    };
    Ok(SavedPoint {
        params,
        si,
        unknowns,
    })
}

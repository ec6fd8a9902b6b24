//! The native half of the Python package `cellad`: the crate's own `solve`, `sweep` and
//! `groups`, each returning what the command line prints or writes (JSON text, parsed
//! on the Python side), so that none of the numerics is written twice and results are
//! bit-identical to the command line's. Every call releases the GIL.

use cellad::cell::{Method, SolverSettings};
use cellad::model::{ParamName, Params, ParamsError, SiName, SiParams};
use cellad::output::table::point_json;
use cellad::results::Point;
use cellad::run::point::{solve_point, PointError};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::path::Path;

create_exception!(
    _cellad,
    SceneError,
    PyValueError,
    "Bad input: a scene, a group or an SI input out of its range, with the key path."
);
create_exception!(
    _cellad,
    SolveError,
    PyRuntimeError,
    "No solution was found, or a run failed."
);

/// The groups from `groups` (names of [`ParamName::EVERY`]) on the defaults, checked.
fn groups_from(groups: &[(String, f64)]) -> Result<Params, String> {
    let mut p = Params::default();
    for (name, value) in groups {
        let n = ParamName::parse(name).ok_or_else(|| {
            let allowed: Vec<&str> = ParamName::EVERY.iter().map(|p| p.as_str()).collect();
            format!("{name}: not a group; allowed are {}", allowed.join(", "))
        })?;
        p.set(n, *value);
    }
    p.validate().map_err(|e| match e {
        ParamsError::OutOfRange {
            name,
            value,
            allowed,
        } => format!("{name} = {value}: allowed range is {allowed}"),
        e => e.to_string(),
    })?;
    Ok(p)
}

/// The SI inputs from `si` (names of [`SiName::EVERY`]) on the defaults, with their
/// groups, checked.
fn si_from(si: &[(String, f64)]) -> Result<(SiParams, Params), String> {
    let mut s = SiParams::default();
    for (name, value) in si {
        let n = SiName::parse(name).ok_or_else(|| {
            let allowed: Vec<&str> = SiName::EVERY.iter().map(|n| n.as_str()).collect();
            format!(
                "si.{name}: not an SI input; allowed are {}",
                allowed.join(", ")
            )
        })?;
        s.set(n, *value);
    }
    let groups = s.checked_groups().map_err(|e| format!("si: {e}"))?;
    Ok((s, groups))
}

/// Solve one point: the JSON `cellad-cont solve --json` prints, and the profile's rows
/// as JSON.
#[pyfunction]
#[pyo3(signature = (groups, si, method, tol=None, steps=None))]
fn solve(
    py: Python<'_>,
    groups: Vec<(String, f64)>,
    si: Option<Vec<(String, f64)>>,
    method: &str,
    tol: Option<f64>,
    steps: Option<usize>,
) -> PyResult<(String, String)> {
    let (params, si) = match &si {
        Some(si) => {
            if !groups.is_empty() {
                return Err(SceneError::new_err(
                    "give the groups or the SI inputs (si=...), not both",
                ));
            }
            let (si, groups) = si_from(si).map_err(SceneError::new_err)?;
            (groups, Some(si))
        }
        None => (groups_from(&groups).map_err(SceneError::new_err)?, None),
    };
    let method =
        Method::parse(method, steps, tol).map_err(|e| SceneError::new_err(e.to_string()))?;
    let settings = SolverSettings {
        method,
        ..Default::default()
    };
    py.allow_threads(|| {
        let point = solve_point(&params, &settings, None, &|_, _| {}).map_err(|e| match e {
            PointError::Input(why) => SceneError::new_err(why),
            PointError::Failed(why) => SolveError::new_err(why),
        })?;
        let json = point_json(&point, si.as_ref()).to_string();
        let profile = match &point {
            Point::Fluid { solution, .. }
            | Point::FreeSphere {
                sphere: solution, ..
            } => serde_json::to_string(
                &solution
                    .profile()
                    .map_err(|e| SolveError::new_err(e.to_string()))?,
            ),
            Point::Bending { bending, tol, .. } => serde_json::to_string(
                &bending
                    .profile(*tol)
                    .map_err(|e| SolveError::new_err(e.to_string()))?,
            ),
        }
        .expect("profiles serialise");
        Ok((json, profile))
    })
}

/// Run one scene (its JSON text; `file` names it in messages): its summary.json, after
/// writing the command line's files into `out` where given (each file whole, through a
/// temporary file and a rename, summary.json last).
#[pyfunction]
#[pyo3(signature = (text, file, out=None))]
fn sweep(py: Python<'_>, text: &str, file: &str, out: Option<&str>) -> PyResult<String> {
    let scene = cellad::scene::parse(text, file).map_err(|e| SceneError::new_err(e.to_string()))?;
    py.allow_threads(|| {
        let results = cellad::run::run_scenes(std::slice::from_ref(&scene), &cellad::run::Silent);
        let result = &results[0];
        let files =
            cellad::output::files(result).map_err(|e| SolveError::new_err(e.to_string()))?;
        if let Some(dir) = out {
            cellad::output::write_scene(Path::new(dir), &files)
                .map_err(|e| SolveError::new_err(format!("writing {dir}: {e}")))?;
        }
        let summary = files
            .into_iter()
            .find(|(name, _)| name == "summary.json")
            .map(|(_, text)| text)
            .expect("a run writes its summary");
        Ok(summary)
    })
}

/// The SI inputs (defaults changed by `si`), their groups and the scales, as
/// `cellad-cont groups --json` prints them.
#[pyfunction]
fn groups(si: Vec<(String, f64)>) -> PyResult<String> {
    let (si, _) = si_from(&si).map_err(SceneError::new_err)?;
    let mut v = serde_json::json!({});
    cellad::output::table::add_si(&mut v, &si, None);
    Ok(v.to_string())
}

/// The native module.
#[pymodule]
fn _cellad(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(groups, m)?)?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("SolveError", m.py().get_type::<SolveError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

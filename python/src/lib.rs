//! The native half of the Python package `cellad`: the crate's own `solve`, `sweep` and
//! `groups`, each returning what the command line prints or writes (JSON text, parsed
//! on the Python side), so that none of the numerics is written twice and results are
//! bit-identical to the command line's. Every call releases the GIL.

use cellad::cell::{Method, SolverSettings};
use cellad::model::{ParamName, Params, ParamsError, SiName, SiParams};
use cellad::output::table::point_json;
use cellad::results::Point;
use cellad::run::point::{solve_point, PointError};
use cellad::scene::saved::{point_of_record, SavedPoint};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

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

/// The groups `groups` (names of [`ParamName::EVERY`]) set on `base`, checked.
fn groups_on(base: Params, groups: &[(String, f64)]) -> Result<Params, String> {
    let mut p = base;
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

/// The SI inputs `si` (names of [`SiName::EVERY`]) set on `base`, with their groups,
/// checked.
fn si_on(base: SiParams, si: &[(String, f64)]) -> Result<(SiParams, Params), String> {
    let mut s = base;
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

/// The groups and SI inputs to solve at: from `start` (a point's record, its groups or
/// in SI its inputs) with `groups` or `si` changed on top, or from the defaults.
fn state(
    groups: &[(String, f64)],
    si: Option<&[(String, f64)]>,
    start: Option<&SavedPoint>,
) -> Result<(Params, Option<SiParams>), String> {
    match (start, si) {
        (Some(s), _) if s.si.is_some() && !groups.is_empty() => {
            Err("the start is in SI units: change it with si={...}".into())
        }
        (Some(s), si) if s.si.is_some() => {
            let (si, groups) = si_on(s.si.expect("in SI"), si.unwrap_or_default())?;
            Ok((groups, Some(si)))
        }
        (Some(_), Some(_)) => Err("the start is in groups: change it by name".into()),
        (Some(s), None) => Ok((groups_on(s.params, groups)?, None)),
        (None, Some(_)) if !groups.is_empty() => {
            Err("give the groups or the SI inputs (si=...), not both".into())
        }
        (None, Some(si)) => {
            let (si, groups) = si_on(SiParams::default(), si)?;
            Ok((groups, Some(si)))
        }
        (None, None) => Ok((groups_on(Params::default(), groups)?, None)),
    }
}

/// Solve one point: the JSON `cellad-cont solve --json` prints, and the profile's rows
/// as JSON. `start` (a point's record as JSON) is where Newton starts, as `--from`.
#[pyfunction]
#[pyo3(signature = (groups, si, method, tol=None, steps=None, start=None))]
fn solve(
    py: Python<'_>,
    groups: Vec<(String, f64)>,
    si: Option<Vec<(String, f64)>>,
    method: &str,
    tol: Option<f64>,
    steps: Option<usize>,
    start: Option<&str>,
) -> PyResult<(String, String)> {
    let start = start
        .map(|text| {
            point_of_record(text, "start").map_err(|e| SceneError::new_err(format!("start: {e}")))
        })
        .transpose()?;
    let (params, si) =
        state(&groups, si.as_deref(), start.as_ref()).map_err(SceneError::new_err)?;
    let method =
        Method::parse(method, steps, tol).map_err(|e| SceneError::new_err(e.to_string()))?;
    let settings = SolverSettings {
        method,
        ..Default::default()
    };
    py.allow_threads(|| {
        let saved = start.as_ref().map(|s| (&s.unknowns, "the start"));
        let point = solve_point(&params, &settings, saved, &|_, _| {}).map_err(|e| match e {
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

/// A sweep's progress, read while it runs: points found and jobs finished, of `jobs`.
#[pyclass(frozen)]
struct Progress {
    points: AtomicU64,
    finished: AtomicU64,
    stop: AtomicBool,
    #[pyo3(get)]
    jobs: u64,
}

#[pymethods]
impl Progress {
    /// Points found so far.
    #[getter]
    fn points(&self) -> u64 {
        self.points.load(Ordering::Relaxed)
    }
    /// Jobs (branches, map columns and rows) finished so far.
    #[getter]
    fn finished(&self) -> u64 {
        self.finished.load(Ordering::Relaxed)
    }
    /// Ask the run to stop: no job begins after this, and nothing is written.
    fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

impl cellad::run::Progress for Progress {
    fn point(&self, _: usize, _: f64) {
        self.points.fetch_add(1, Ordering::Relaxed);
    }
    fn finish(&self, _: usize, _: &cellad::results::BranchResult) {
        self.finished.fetch_add(1, Ordering::Relaxed);
    }
    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Check a scene (its JSON text; `file` names it in messages) and make the progress
/// counter its run reports to.
#[pyfunction]
fn prepare(text: &str, file: &str) -> PyResult<Progress> {
    let scene = cellad::scene::parse(text, file).map_err(|e| SceneError::new_err(e.to_string()))?;
    Ok(Progress {
        points: AtomicU64::new(0),
        finished: AtomicU64::new(0),
        stop: AtomicBool::new(false),
        jobs: cellad::plan::jobs(std::slice::from_ref(&scene)).len() as u64,
    })
}

/// Run one scene (its JSON text; `file` names it in messages), reporting to `progress`
/// where given: its summary.json, after writing the command line's files into `out`
/// where given (each file whole, through a temporary file and a rename, summary.json
/// last).
#[pyfunction]
#[pyo3(signature = (text, file, out=None, progress=None))]
fn sweep(
    py: Python<'_>,
    text: &str,
    file: &str,
    out: Option<&str>,
    progress: Option<Py<Progress>>,
) -> PyResult<String> {
    let scene = cellad::scene::parse(text, file).map_err(|e| SceneError::new_err(e.to_string()))?;
    py.allow_threads(|| {
        let scenes = std::slice::from_ref(&scene);
        let results = match &progress {
            Some(p) => cellad::run::run_scenes(scenes, p.get()),
            None => cellad::run::run_scenes(scenes, &cellad::run::Silent),
        };
        // A stopped run writes nothing: its jobs were left undone.
        if progress
            .as_ref()
            .is_some_and(|p| p.get().stop.load(Ordering::Relaxed))
        {
            return Err(SolveError::new_err(
                "the sweep was stopped; nothing was written",
            ));
        }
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
    let (si, _) = si_on(SiParams::default(), &si).map_err(SceneError::new_err)?;
    let mut v = serde_json::json!({});
    cellad::output::table::add_si(&mut v, &si, None);
    Ok(v.to_string())
}

/// The native module.
#[pymodule]
fn _cellad(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(prepare, m)?)?;
    m.add_class::<Progress>()?;
    m.add_function(wrap_pyfunction!(groups, m)?)?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("SolveError", m.py().get_type::<SolveError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

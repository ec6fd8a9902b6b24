//! The native half of the Python package `cellad`: the crate's own `solve`, `sweep` and
//! `groups`, each returning what the command line prints or writes (JSON text, parsed
//! on the Python side), so that none of the numerics is written twice and results are
//! bit-identical to the command line's. Every call releases the GIL and runs on a thread
//! pool of its own.

use cellad::cell::{Method, SolverSettings};
use cellad::cli::{durable_sweep, CliError, DurableSweep, Interrupts};
use cellad::model::{ParamName, Params, ParamsError, SiName, SiParams};
use cellad::output::table::point_json;
use cellad::output::{bending_profile_csv, profile_csv};
use cellad::results::Point;
use cellad::run::point::{solve_point, PointError};
use cellad::run::Progress as _;
use cellad::scene::saved::{point_of_record, SavedPoint};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

// Named as the package exports them, so that they pickle (a process pool sends them
// back) and print as `cellad.SceneError`.
create_exception!(
    cellad,
    SceneError,
    PyValueError,
    "Bad input: a scene, a group or an SI input out of its range, with the key path."
);
create_exception!(
    cellad,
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

/// Solve one point: the JSON `cellad-cont solve --json` prints, and the profile as the
/// command line's profile CSV. `start` (a point's record as JSON) is where Newton starts, as `--from`.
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
    let method = match (method, steps, tol) {
        ("rk4", _, Some(_)) => Err("tol applies to method=\"adaptive\", not \"rk4\"".into()),
        ("adaptive", Some(_), _) => Err("steps applies to method=\"rk4\", not \"adaptive\"".into()),
        _ => Method::parse(method, steps, tol).map_err(|e| e.to_string()),
    }
    .map_err(SceneError::new_err)?;
    let settings = SolverSettings {
        method,
        ..Default::default()
    };
    py.allow_threads(|| own_pool(|| solve_at(&params, si.as_ref(), &settings, start.as_ref()))?)
}

/// [`solve`] once its inputs are checked.
fn solve_at(
    params: &Params,
    si: Option<&SiParams>,
    settings: &SolverSettings,
    start: Option<&SavedPoint>,
) -> PyResult<(String, String)> {
    {
        let saved = start.map(|s| (&s.unknowns, "the start"));
        let point = solve_point(params, settings, saved, &|_, _| {}).map_err(|e| match e {
            PointError::Input(why) => SceneError::new_err(in_python_words(&why)),
            PointError::Failed(why) => SolveError::new_err(in_python_words(&why)),
        })?;
        let json = point_json(&point, si).to_string();
        // The profile as the data files hold it (with SI columns in SI), so that its
        // columns and numbers are the command line's.
        let failed = |e: &dyn std::fmt::Display| SolveError::new_err(e.to_string());
        let profile = match &point {
            Point::Fluid { solution, .. }
            | Point::FreeSphere {
                sphere: solution, ..
            } => profile_csv(&solution.profile().map_err(|e| failed(&e))?, si),
            Point::Bending { bending, tol, .. } => {
                bending_profile_csv(&bending.profile(*tol).map_err(|e| failed(&e))?, si)
            }
        };
        Ok((json, profile))
    }
}

/// A message of the library in the package's words: the command line's flags as the
/// keyword arguments that say the same (`--out` is `out=`, `--resume` `resume=True`).
fn in_python_words(why: &str) -> String {
    [
        (
            "choose a directory of its own with --out",
            "choose a directory of its own for out=",
        ),
        ("choose another --out", "choose another out="),
        ("run without --resume", "run without resume=True"),
        ("--method rk4:", "method=\"rk4\":"),
        ("(--method adaptive)", "(method=\"adaptive\")"),
    ]
    .iter()
    .fold(why.to_string(), |said, (flag, words)| {
        said.replace(flag, words)
    })
}

/// Run `work` on a thread pool of its own (as many threads as rayon's global pool would
/// have), dropped when it returns. Not the global pool: a process forked after a call
/// (`multiprocessing`) has that pool's registry but not its threads, and would wait on
/// them for ever; and a short solve does not queue behind a long sweep's jobs.
fn own_pool<T: Send>(work: impl FnOnce() -> T + Send) -> PyResult<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .thread_name(|i| format!("cellad-{i}"))
        .build()
        .map_err(|e| SolveError::new_err(format!("cannot start worker threads: {e}")))?;
    Ok(pool.install(work))
}

/// A sweep's progress, read while it runs: points found and jobs finished, of `jobs`.
#[pyclass(frozen, module = "cellad._cellad")]
struct Progress {
    points: AtomicU64,
    finished: AtomicU64,
    stop: AtomicBool,
    #[pyo3(get)]
    jobs: u64,
}

#[pymethods]
impl Progress {
    /// Continuation points found so far, over every job (a branch's table also holds
    /// the points its events and charts add: the ligand branch's 32 are 34 rows).
    #[getter]
    fn points(&self) -> u64 {
        self.points.load(Ordering::Relaxed)
    }
    /// Jobs (branches, map columns and rows) finished so far.
    #[getter]
    fn finished(&self) -> u64 {
        self.finished.load(Ordering::Relaxed)
    }
    /// Ask the run to stop: no job begins after this, and those running end before their
    /// next continuation step. Without an output directory nothing is written; with one,
    /// the jobs finished are on disk and the run can be resumed.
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

/// A scene file's text, read as the command line reads it (a regular file only, at most
/// `MAX_SCENE_BYTES`, UTF-8), and its name as messages give it.
#[pyfunction]
fn read_scene(path: PathBuf) -> PyResult<(String, String)> {
    let shown = path.display().to_string();
    let text = cellad::input::read_text(&path, cellad::input::MAX_SCENE_BYTES)
        .map_err(|e| SceneError::new_err(format!("{shown}: {e}")))?;
    Ok((text, shown))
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

/// Run one scene (its JSON text; `file` names it in messages), reporting to `progress`:
/// its summary.json, and the notes and warnings of the run. Without `out` nothing is
/// written. With `out` the run is the command line's durable sweep into that directory
/// (each finished job journaled and its files written as it finishes; `resume`
/// continues an interrupted run), `resume_hint` saying how to resume it.
#[pyfunction]
#[pyo3(signature = (text, file, progress, out=None, resume=false, resume_hint=""))]
fn sweep(
    py: Python<'_>,
    text: &str,
    file: &str,
    progress: Py<Progress>,
    out: Option<PathBuf>,
    resume: bool,
    resume_hint: &str,
) -> PyResult<(String, Vec<String>)> {
    let scene = cellad::scene::parse(text, file).map_err(|e| SceneError::new_err(e.to_string()))?;
    let progress = progress.get();
    py.allow_threads(|| {
        own_pool(|| match out {
            None => in_memory(&scene, progress).map(|summary| (summary, Vec::new())),
            Some(dir) => durable(scene, file, &dir, resume, resume_hint, progress),
        })?
    })
}

/// A sweep that writes nothing: its summary.json.
fn in_memory(scene: &cellad::scene::Scene, progress: &Progress) -> PyResult<String> {
    let results = cellad::run::run_scenes(std::slice::from_ref(scene), progress);
    // A stopped run gives nothing: its jobs were left undone.
    if progress.stopped() {
        return Err(SolveError::new_err(
            "the sweep was stopped; nothing was written",
        ));
    }
    let files =
        cellad::output::files(&results[0]).map_err(|e| SolveError::new_err(e.to_string()))?;
    Ok(files
        .into_iter()
        .find(|(name, _)| name == "summary.json")
        .map(|(_, text)| text)
        .expect("a run writes its summary"))
}

/// The command line's durable sweep of `scene` into `dir`: its summary.json, and its
/// notes.
fn durable(
    scene: cellad::scene::Scene,
    file: &str,
    dir: &Path,
    resume: bool,
    resume_hint: &str,
    progress: &Progress,
) -> PyResult<(String, Vec<String>)> {
    let notes = std::sync::Mutex::new(Vec::new());
    let note = |line: &str| notes.lock().expect("notes").push(line.to_string());
    let observer =
        |_: &[cellad::plan::Job]| -> Box<dyn cellad::run::Progress + '_> { Box::new(progress) };
    let report = durable_sweep(DurableSweep {
        scenes: vec![(PathBuf::from(file), scene)],
        out: Some(dir),
        resume,
        interrupts: Interrupts::Observer {
            resume: resume_hint.to_string(),
        },
        observer: &observer,
        note: &note,
    })
    .map_err(|e| match e {
        CliError::Input(why) => SceneError::new_err(in_python_words(&why)),
        e => SolveError::new_err(in_python_words(&e.to_string())),
    })?;
    let summary = report.summaries.into_iter().next().unwrap_or_default();
    Ok((summary, notes.into_inner().expect("notes")))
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

/// The SI units, as the data files name their columns: of the SI inputs, and of the
/// observables that have one.
#[pyfunction]
fn units() -> String {
    use cellad::cell::Quantity;
    let inputs: serde_json::Map<String, serde_json::Value> = SiName::EVERY
        .iter()
        .map(|n| (n.as_str().to_string(), n.unit().into()))
        .collect();
    let observables: serde_json::Map<String, serde_json::Value> = Quantity::ALL
        .iter()
        .chain(&Quantity::BENDING)
        .filter_map(|q| Some((q.name().to_string(), q.si_unit()?.into())))
        .collect();
    serde_json::json!({"inputs": inputs, "observables": observables}).to_string()
}

/// The native module.
#[pymodule]
fn _cellad(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(prepare, m)?)?;
    m.add_function(wrap_pyfunction!(read_scene, m)?)?;
    m.add_class::<Progress>()?;
    m.add_function(wrap_pyfunction!(groups, m)?)?;
    m.add_function(wrap_pyfunction!(units, m)?)?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("SolveError", m.py().get_type::<SolveError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

//! A run its caller stops (the Python package's Ctrl-C): running jobs end before their
//! next step and are not taken for finished; a durable sweep so stopped leaves its
//! directory consistent, and resumes to the bytes of a run never stopped.

use cellad::cli::{durable_sweep, CliError, DurableSweep, Interrupts};
use cellad::plan::Job;
use cellad::results::{BranchResult, Failure, Outcome};
use cellad::run::{Progress, Silent, NOT_BEGUN};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Stops the run once `points` points were found; counts the jobs it is told finished.
struct StopAfter {
    points: usize,
    seen: AtomicUsize,
    finished: Mutex<Vec<usize>>,
}

impl StopAfter {
    fn new(points: usize) -> Self {
        StopAfter {
            points,
            seen: AtomicUsize::new(0),
            finished: Mutex::new(Vec::new()),
        }
    }
}

impl Progress for StopAfter {
    fn point(&self, _: usize, _: f64) {
        self.seen.fetch_add(1, Ordering::Relaxed);
    }
    fn finish(&self, index: usize, _: &BranchResult) {
        self.finished.lock().unwrap().push(index);
    }
    fn stopped(&self) -> bool {
        self.seen.load(Ordering::Relaxed) >= self.points
    }
}

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sweeps")
        .join(format!("{name}.json"))
}

#[test]
fn a_job_stopped_while_it_runs_ends_at_once_and_is_not_reported_finished() {
    let scene = cellad::scene::load(&shipped("ligand")).unwrap();
    let whole = cellad::run::run_scenes(std::slice::from_ref(&scene), &Silent);
    let stop = StopAfter::new(5);
    let results = cellad::run::run_jobs(std::slice::from_ref(&scene), Vec::new(), &stop);
    // It stopped within a step of being asked: not the whole branch's points.
    let walked = stop.seen.load(Ordering::Relaxed);
    assert!(
        walked >= 5 && walked < whole[0].branches[0].points.len(),
        "{walked}"
    );
    assert!(stop.finished.lock().unwrap().is_empty());
    match &results[0].outcome {
        Outcome::Failed {
            why: Failure::Start(why),
            ..
        } => assert_eq!(why, NOT_BEGUN),
        other => panic!("{other}"),
    }
    assert!(results[0].points.is_empty());
}

/// The names and bytes of a sweep's files, timing.json (wall times) left out.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut f: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "timing.json")
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            (n, bytes)
        })
        .collect();
    f.sort();
    f
}

fn durable(out: &Path, resume: bool, progress: &dyn Progress) -> Result<String, CliError> {
    let path = shipped("kink-map");
    let scene = cellad::scene::load(&path).unwrap();
    let observer = |_: &[Job]| -> Box<dyn Progress + '_> { Box::new(progress) };
    let notes = Mutex::new(Vec::new());
    let note = |line: &str| notes.lock().unwrap().push(line.to_string());
    durable_sweep(DurableSweep {
        scenes: vec![(path, scene)],
        out: Some(out),
        resume,
        interrupts: Interrupts::Observer {
            resume: "again, resuming".into(),
        },
        observer: &observer,
        note: &note,
    })
    .map(|report| report.summaries.concat())
}

#[test]
fn a_durable_sweep_stopped_by_its_caller_resumes_to_the_bytes_of_one_never_stopped() {
    let tmp = tempfile::tempdir().unwrap();
    let (stopped, whole) = (tmp.path().join("stopped"), tmp.path().join("whole"));
    let summary = durable(&whole, false, &Silent).unwrap();
    let stop = StopAfter::new(400);
    match durable(&stopped, false, &stop) {
        Err(CliError::Stopped(why)) => {
            assert!(why.contains("jobs had finished and are on disk"), "{why}");
            assert!(why.ends_with("continue with again, resuming"), "{why}");
        }
        other => panic!("{:?}", other.map(|_| "completed")),
    }
    // Consistent: the finished jobs journaled, no lock, no temporary file.
    let left: Vec<String> = std::fs::read_dir(&stopped)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(left.iter().any(|n| n == ".cellad-cont.journal"), "{left:?}");
    assert!(!left.iter().any(|n| n == ".cellad-cont.lock"), "{left:?}");
    assert!(!left.iter().any(|n| n.contains("tmp")), "{left:?}");
    assert!(
        !stop.finished.lock().unwrap().is_empty(),
        "some jobs finished"
    );
    let resumed = durable(&stopped, true, &Silent).unwrap();
    assert_eq!(resumed, summary);
    assert_eq!(files(&stopped), files(&whole));
}

#[test]
fn an_empty_output_path_is_refused() {
    let (code, _, err) = crate::common::run(&["sweep", "sweeps/ligand.json", "--out", ""]);
    assert_eq!(code, 2, "{err}");
    match durable(Path::new(""), false, &Silent) {
        Err(CliError::Input(why)) => assert!(why.contains("an empty path"), "{why}"),
        other => panic!("{:?}", other.map(|_| "ran")),
    }
}

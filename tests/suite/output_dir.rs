//! The output directory belongs to the run: no writing into / or into someone else's
//! files, no earlier run's files left beside the new ones, one run at a time.

use std::path::Path;
use std::process::Command;

fn sweep(scene: &Path, out: &Path) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
        .args(["sweep", "--quiet"])
        .arg(scene)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

fn scene(dir: &Path, marks: &str) -> std::path::PathBuf {
    let path = dir.join(format!("scene{}.json", marks.len()));
    std::fs::write(
        &path,
        format!(
            r#"{{"name": "s", "branches": [{{"name": "b", "param": "rho_l", "from": 0, "to": 0.5, "marks": [{marks}]}}], "curves": ["F_ad"]}}"#
        ),
    )
    .unwrap();
    path
}

/// A refused run changes nothing: the directories it made on the way to its output
/// (here: a path whose leaf is too long a name) go again.
#[test]
fn a_refused_run_leaves_no_directory_it_made() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene(dir.path(), "0.1");
    let deep = dir.path().join("a").join("b").join("x".repeat(300));
    let (code, err) = sweep(&s, &deep);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("cannot create output directory"), "{err}");
    assert_eq!(
        names(dir.path()),
        [s.file_name().unwrap().to_str().unwrap()]
    );
}

#[test]
fn root_and_foreign_directories_are_refused_and_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene(dir.path(), "0.1");
    let (code, err) = sweep(&s, Path::new("/"));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("refusing to write into /"), "{err}");
    let foreign = dir.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.tex"), "mine").unwrap();
    let (code, err) = sweep(&s, &foreign);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("holds no earlier cellad-cont output"), "{err}");
    assert_eq!(names(&foreign), ["thesis.tex"]);
}

#[test]
fn a_rerun_leaves_no_file_of_the_earlier_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, err) = sweep(&scene(dir.path(), "0.1, 0.2, 0.3"), &out);
    assert_eq!(code, Some(0), "{err}");
    assert!(names(&out).contains(&"b-mark2.csv".to_string()));
    let (code, err) = sweep(&scene(dir.path(), "0.1"), &out);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        names(&out),
        [
            "F_ad.svg",
            "b-mark0.csv",
            "b.csv",
            "summary.json",
            "timing.json"
        ]
    );
}

#[test]
fn one_run_at_a_time_and_a_dead_runs_lock_is_taken_over() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let s = scene(dir.path(), "0.1");
    assert_eq!(sweep(&s, &out).0, Some(0));
    let lock = out.join(".cellad-cont.lock");
    // A live holder of the lock (this test, as a run would hold it): refused, and the
    // lock file is left as it was.
    let held = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(&lock)
        .unwrap();
    held.try_lock().unwrap();
    std::fs::write(&lock, "12345\n").unwrap();
    let (code, err) = sweep(&s, &out);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("another run (process 12345)"), "{err}");
    assert_eq!(std::fs::read_to_string(&lock).unwrap(), "12345\n");
    // Its holder gone, whatever the file names: taken over, and released at the end.
    drop(held);
    let (code, err) = sweep(&s, &out);
    assert_eq!(code, Some(0), "{err}");
    assert!(!lock.exists());
}

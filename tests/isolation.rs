//! No run can damage another: real processes against one output directory. A run is
//! held still (SIGSTOP) at a known moment while others try the same directory, so that
//! nothing depends on timing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_cellad-cont");

/// The 40 × 40 kink map: 41 jobs, long enough to be caught running.
fn map_scene() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/bench/map-kink-40.json")
}

fn sweep(scene: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(["sweep", "--quiet"])
        .arg(scene)
        .arg("--out")
        .arg(out);
    c.args(extra);
    c
}

fn run(mut c: Command) -> (Option<i32>, String) {
    let o = c.output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn signal(child: &Child, name: &str) {
    assert!(Command::new("kill")
        .arg(format!("-{name}"))
        .arg(child.id().to_string())
        .status()
        .unwrap()
        .success());
}

/// Start `c` and stop it (SIGSTOP) as soon as `ready` holds; panics if it ends first.
fn start_and_hold(mut c: Command, ready: impl Fn() -> bool) -> Child {
    let mut child = c
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !ready() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be held"
        );
        assert!(started.elapsed() < Duration::from_secs(60), "never ready");
        std::thread::sleep(Duration::from_micros(200));
    }
    signal(&child, "STOP");
    // A stop takes effect when the process next returns from the kernel: wait until it
    // has (state T), so that nothing it was writing still changes.
    let stat = format!("/proc/{}/stat", child.id());
    while !std::fs::read_to_string(&stat).is_ok_and(|s| {
        s.rsplit_once(") ")
            .is_some_and(|(_, rest)| rest.starts_with('T'))
    }) {
        assert!(child.try_wait().unwrap().is_none(), "ended before held");
        assert!(started.elapsed() < Duration::from_secs(60), "never stopped");
        std::thread::sleep(Duration::from_micros(200));
    }
    child
}

/// Let a held run go on and wait for it: its exit code and stderr.
fn release(mut child: Child) -> (Option<i32>, String) {
    signal(&child, "CONT");
    let status = child.wait().unwrap();
    let mut err = String::new();
    use std::io::Read as _;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status.code(), err)
}

/// Every file in `dir` (not below), by name, with its bytes; timing.json left out.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_file() && e.file_name() != "timing.json")
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// The summary's named files exist.
fn check_complete(dir: &Path) {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let listed = summary["files"]
        .as_array()
        .expect("summary lists its files");
    assert!(listed.len() > 2);
    for f in listed {
        let f = f.as_str().unwrap();
        assert!(dir.join(f).is_file(), "{f} is listed but missing");
    }
}

const LOCK: &str = ".cellad-cont.lock";

#[test]
fn a_refused_run_leaves_the_running_one_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("kC");
    let lock = out.join(LOCK);
    let journal = out.join(".cellad-cont.journal");
    let a = start_and_hold(sweep(&map_scene(), &out, &[]), || {
        journal.join("job-0.json").exists()
    });
    let owner = std::fs::read_to_string(&lock).unwrap();
    assert_eq!(owner.trim(), a.id().to_string());
    let before = files(&out);
    // B, C and a resume are refused while A holds the directory, and change nothing.
    for extra in [&[][..], &[], &["--resume"]] {
        let (code, err) = run(sweep(&map_scene(), &out, extra));
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains(&format!("another run (process {})", a.id())),
            "{err}"
        );
        assert_eq!(std::fs::read_to_string(&lock).unwrap(), owner);
        assert_eq!(files(&out), before);
    }
    let (code, err) = release(a);
    assert_eq!(code, Some(0), "{err}");
    assert!(!lock.exists() && !journal.exists());
    check_complete(&out);
}

#[test]
fn a_run_whose_files_vanish_under_it_fails() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("kC");
    let journal = out.join(".cellad-cont.journal");
    let a = start_and_hold(sweep(&map_scene(), &out, &[]), || {
        journal.join("job-1.json").exists() && out.join("summary.json").exists()
    });
    std::fs::remove_dir_all(&journal).unwrap();
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let (code, err) = release(a);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("changed under it"), "{err}");
    assert!(!err.contains("wrote "), "{err}");
}

#[test]
fn a_lock_is_taken_over_only_from_a_run_that_is_gone() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/ligand.json");
    std::fs::create_dir_all(&out).unwrap();
    // A lock file naming a live process that is not a run (PID 1), and one naming a
    // process that does not exist: neither holds the lock, both are taken over.
    for stale in ["1", "4000000000"] {
        std::fs::write(out.join(LOCK), stale).unwrap();
        let (code, err) = run(sweep(&scene, &out, &[]));
        assert_eq!(code, Some(0), "lock naming {stale}: {err}");
        assert!(!out.join(LOCK).exists());
    }
}

#[test]
fn files_the_program_did_not_write_are_kept_and_named() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/ligand.json");
    let (code, err) = run(sweep(&scene, &out, &[]));
    assert_eq!(code, Some(0), "{err}");
    let theirs = ["mydata.csv", "notes.json", "my.svg"];
    for name in theirs {
        std::fs::write(out.join(name), name).unwrap();
    }
    let (code, err) = run(sweep(&scene, &out, &[]));
    assert_eq!(code, Some(0), "{err}");
    for name in theirs {
        assert_eq!(std::fs::read_to_string(out.join(name)).unwrap(), name);
        assert!(err.contains(name), "{err}");
    }
    assert!(err.contains("did not write, kept"), "{err}");
    check_complete(&out);
    // A file of theirs that the run would overwrite: refused, nothing touched.
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let (code, err) = run(sweep(&scene, &out, &[]));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("not empty and holds no earlier"), "{err}");
    std::fs::write(
        out.join("summary.json"),
        r#"{"program": "cellad-cont 0.2.5", "scene": "ligand"}"#,
    )
    .unwrap();
    let (code, err) = run(sweep(&scene, &out, &[]));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("was not written by cellad-cont, and this run would overwrite it"),
        "{err}"
    );
    // A summary.json of someone else's, naming branches, is not taken for an older
    // output of this program: none of the files its names match is removed.
    let theirs = tmp.path().join("theirs");
    std::fs::create_dir(&theirs).unwrap();
    std::fs::write(
        theirs.join("summary.json"),
        r#"{"scene": "x", "branches": [{"name": "mydata"}]}"#,
    )
    .unwrap();
    std::fs::write(theirs.join("mydata.csv"), "mine").unwrap();
    let (code, err) = run(sweep(&scene, &theirs, &[]));
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(
        std::fs::read_to_string(theirs.join("mydata.csv")).unwrap(),
        "mine"
    );
}

#[test]
fn a_sweep_and_an_accuracy_report_do_not_share_a_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("acc");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("accuracy.json"), r#"{"methods": []}"#).unwrap();
    std::fs::write(out.join("accuracy.svg"), "<svg/>").unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/ligand.json");
    let (code, err) = run(sweep(&scene, &out, &[]));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("holds an accuracy report"), "{err}");
    assert!(out.join("accuracy.json").exists() && out.join("accuracy.svg").exists());
    // And an accuracy run into a sweep's output is refused the same way.
    let swept = tmp.path().join("swept");
    assert_eq!(run(sweep(&scene, &swept, &[])).0, Some(0));
    let mut c = Command::new(BIN);
    c.args(["accuracy", "--out"]).arg(&swept);
    let (code, err) = run(c);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("holds a sweep's output"), "{err}");
}

#[test]
fn journal_entries_are_checked_before_they_are_used() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("reference");
    let (code, err) = run(sweep(&map_scene(), &reference, &[]));
    assert_eq!(code, Some(0), "{err}");
    let out = tmp.path().join("out");
    let journal = out.join(".cellad-cont.journal");
    let entry = |i: usize| journal.join(format!("job-{i}.json"));
    let a = start_and_hold(sweep(&map_scene(), &out, &[]), || entry(4).exists());
    signal(&a, "KILL");
    let _ = release(a);
    // Two rows' entries swapped, one cut short, the scene file intact.
    let (two, three) = (
        std::fs::read(entry(2)).unwrap(),
        std::fs::read(entry(3)).unwrap(),
    );
    std::fs::write(entry(2), &three).unwrap();
    std::fs::write(entry(3), &two).unwrap();
    let one = std::fs::read(entry(1)).unwrap();
    std::fs::write(entry(1), &one[..one.len() / 3]).unwrap();
    let (code, err) = run(sweep(&map_scene(), &out, &["--resume"]));
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("job-2.json holds job 3 (row"), "{err}");
    assert!(err.contains("job-3.json holds job 2 (row"), "{err}");
    assert!(err.contains("job-1.json does not read whole"), "{err}");
    assert_eq!(files(&out), files(&reference), "rows in the wrong place");

    // A complete run whose data files were deleted is run again, not "nothing to resume".
    std::fs::remove_file(out.join("F_ad-zeta-kappa.csv")).unwrap();
    let (code, err) = run(sweep(&map_scene(), &out, &["--resume"]));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("F_ad-zeta-kappa.csv is missing: running it again"),
        "{err}"
    );
    assert_eq!(files(&out), files(&reference));

    // A journal whose scene file is garbage is corrupt, not another scene's.
    let a = start_and_hold(sweep(&map_scene(), &out, &[]), || entry(1).exists());
    signal(&a, "KILL");
    let _ = release(a);
    std::fs::write(journal.join("scene"), [0xff, 0x00, 0x12]).unwrap();
    let (code, err) = run(sweep(&map_scene(), &out, &["--resume"]));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("holds a corrupt journal"), "{err}");
}

/// A lock file that is a link (symbolic or hard) or a pipe is refused: the run never
/// writes through it (a planted link had the run truncate its target, /etc/passwd
/// included), and the target is untouched.
#[test]
fn a_planted_lock_is_refused_and_its_target_untouched() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/ligand.json");
    let out = tmp.path().join("out");
    assert_eq!(run(sweep(&scene, &out, &[])).0, Some(0));
    let victim = tmp.path().join("victim");
    std::fs::write(&victim, "precious").unwrap();
    let lock = out.join(LOCK);
    let plant: [(&str, &dyn Fn()); 3] = [
        ("a symbolic link", &|| {
            std::os::unix::fs::symlink(&victim, &lock).unwrap()
        }),
        ("a file with other names", &|| {
            std::fs::hard_link(&victim, &lock).unwrap()
        }),
        ("a special file", &|| {
            assert!(Command::new("mkfifo")
                .arg(&lock)
                .status()
                .unwrap()
                .success())
        }),
    ];
    for (what, planted) in plant {
        planted();
        let (code, err) = run(sweep(&scene, &out, &[]));
        assert_eq!(code, Some(2), "{what}: {err}");
        assert!(err.contains(&format!("is {what}")), "{err}");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        std::fs::remove_file(&lock).unwrap();
    }
}

/// Only this program's own temporaries (`.cellad-cont-PID.NAME.tmp`) are cleared: a
/// user's `.thesis.tmp-2026` is someone else's file.
#[test]
fn only_the_programs_own_temporaries_are_cleared() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/ligand.json");
    let out = tmp.path().join("out");
    assert_eq!(run(sweep(&scene, &out, &[])).0, Some(0));
    std::fs::write(out.join(".thesis.tmp-2026"), "mine").unwrap();
    std::fs::write(out.join(".cellad-cont-99.rho_l.csv.tmp"), "left by a kill").unwrap();
    let (code, err) = run(sweep(&scene, &out, &[]));
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join(".thesis.tmp-2026")).unwrap(),
        "mine"
    );
    assert!(!out.join(".cellad-cont-99.rho_l.csv.tmp").exists());
    // A directory holding only someone's such file is not empty.
    let theirs = tmp.path().join("theirs");
    std::fs::create_dir(&theirs).unwrap();
    std::fs::write(theirs.join(".draft.tmp-1"), "mine").unwrap();
    let (code, err) = run(sweep(&scene, &theirs, &[]));
    assert_eq!(code, Some(2), "{err}");
    assert!(theirs.join(".draft.tmp-1").exists());
}

/// A run checks before it writes that its lock file is the one it locked: removed by
/// hand while it runs, and another run in since, it writes nothing more there (not over
/// the other's files, not into its journal) and fails.
#[test]
fn a_run_whose_lock_is_removed_under_it_fails_and_writes_nothing_more() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("kC");
    let journal = out.join(".cellad-cont.journal");
    let a = start_and_hold(sweep(&map_scene(), &out, &[]), || {
        journal.join("job-1.json").exists()
    });
    std::fs::remove_file(out.join(LOCK)).unwrap();
    let ligand = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/ligand.json");
    let (code, err) = run(sweep(&ligand, &out, &[]));
    assert_eq!(code, Some(0), "{err}");
    let theirs = files(&out);
    let (code, err) = release(a);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("lock file") && err.contains("removed or replaced"),
        "{err}"
    );
    assert_eq!(
        files(&out),
        theirs,
        "the first run wrote over the second's files"
    );
    assert!(!journal.exists());
}

/// A branch may not start from a summary in the directory the run writes: the run
/// rewrites it, and a resume would read another file.
#[test]
fn a_start_inside_the_output_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = tmp.path().join("out");
    assert_eq!(
        run(sweep(&root.join("sweeps/ligand.json"), &out, &[])).0,
        Some(0)
    );
    let scene = tmp.path().join("self.json");
    // The branch starts at the point's own ρ̄_l, read back from the summary.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rho_l = summary["branches"][0]["points"][17]["params"]["rho_l"]
        .as_f64()
        .unwrap();
    std::fs::write(
        &scene,
        format!(
            r#"{{"name": "self", "params": {{"gamma": 6.283185307179586e-4, "rho_l": {rho_l:?}}},
               "branches": [{{"name": "b", "param": "gamma", "from": 6.283185307179586e-4, "to": 1e-3,
                 "start": {{"from": "{}", "branch": "rho_l", "point": 17}}}}]}}"#,
            out.join("summary.json").display()
        ),
    )
    .unwrap();
    let (code, err) = run(sweep(&scene, &out, &[]));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("which this run writes"), "{err}");
    let (code, err) = run(sweep(&scene, &tmp.path().join("elsewhere"), &[]));
    assert_eq!(code, Some(0), "{err}");
}

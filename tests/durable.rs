//! Nothing computed is lost: a sweep killed at random moments (SIGTERM, SIGINT, SIGKILL)
//! leaves a consistent directory, and `--resume` finishes it with the same bytes as a run
//! that was never interrupted.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_cellad-cont");

/// The scenes: a branch with marks, profiles and a kink, and a 40 × 40 kink map (41 jobs).
fn scenes() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    vec![
        root.join("sweeps/ligand.json"),
        root.join("sweeps/bench/map-kink-40.json"),
    ]
}

/// The scenes the kill-and-resume trials run: the ligand branch and a 20 × 20 kink map
/// (21 jobs), half the time of [`scenes`] for each of the trials.
fn kill_scenes() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    vec![
        root.join("sweeps/ligand.json"),
        root.join("tests/scenes/kink-map-20.json"),
    ]
}

fn sweep(out: &Path, resume: bool) -> Command {
    sweep_of(&scenes(), out, resume)
}

fn sweep_of(scenes: &[PathBuf], out: &Path, resume: bool) -> Command {
    let mut c = Command::new(BIN);
    c.arg("sweep")
        .arg("--quiet")
        .args(scenes)
        .arg("--out")
        .arg(out);
    if resume {
        c.arg("--resume");
    }
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

/// Every file under `dir`, by relative path, with its bytes (timing.json left out: its
/// wall times vary run to run).
fn data_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.file_name().unwrap() != "timing.json" {
                let name = path.strip_prefix(dir).unwrap().display().to_string();
                files.insert(name, std::fs::read(&path).unwrap());
            }
        }
    }
    files
}

/// Names of hidden files and directories (temporaries, locks, journals) under `dir`.
fn hidden(dir: &Path) -> Vec<String> {
    data_files(dir)
        .into_keys()
        .filter(|name| name.split('/').any(|part| part.starts_with('.')))
        .collect()
}

/// The directory is consistent: every summary parses, and every file it names exists.
fn check_consistent(dir: &Path, context: &str) {
    let Ok(scenes) = std::fs::read_dir(dir) else {
        return;
    };
    for scene in scenes {
        let scene = scene.unwrap().path();
        let Ok(text) = std::fs::read_to_string(scene.join("summary.json")) else {
            continue;
        };
        let summary: serde_json::Value = serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("{context}: {} does not parse: {e}", scene.display()));
        let mut named: Vec<String> = Vec::new();
        for b in summary["branches"].as_array().unwrap() {
            named.push(format!("{}.csv", b["name"].as_str().unwrap()));
            for m in b["marks"].as_array().unwrap() {
                named.push(m["profile_file"].as_str().unwrap().to_string());
            }
        }
        for m in summary["maps"].as_array().into_iter().flatten() {
            named.push(format!("{}.csv", m["name"].as_str().unwrap()));
            let rows = m["rows"].as_array().unwrap();
            let incomplete = summary.get("complete") == Some(&false.into());
            // A complete summary has every row; an interrupted one marks the missing.
            assert!(
                incomplete || rows.iter().all(|r| !r.is_null()),
                "{context}: a complete summary with rows missing"
            );
        }
        for name in named {
            assert!(
                scene.join(&name).is_file(),
                "{context}: {} names {name}, which does not exist",
                scene.display()
            );
        }
    }
}

/// A small deterministic generator for the kill times, seeded from CELLAD_SEED or the
/// clock (the seed is printed with any failure, so a failing schedule can be replayed:
/// `CELLAD_SEED=N cargo test --release --test durable`).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn killed_sweeps_resume_to_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("reference");
    let started = Instant::now();
    let status = sweep_of(&kill_scenes(), &reference, false)
        .status()
        .unwrap();
    let took = started.elapsed();
    assert!(status.success());
    let expected = data_files(&reference);
    assert!(hidden(&reference).is_empty(), "{:?}", hidden(&reference));

    // CELLAD_SEED replays a schedule; without it the seed comes from the clock, so that
    // each run tries new moments. Either way it is printed with any failure.
    let seed = std::env::var("CELLAD_SEED")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
        });
    eprintln!("kill schedule: CELLAD_SEED={seed}");
    let mut random = Lcg(seed);
    let signals = [libc_signal::TERM, libc_signal::KILL, libc_signal::INT];
    for trial in 0..9 {
        let signal = signals[trial % signals.len()];
        let out = tmp.path().join(format!("trial{trial}"));
        let context = format!("seed {seed}, trial {trial}, signal {signal}");
        // Interrupt once, or (every third trial) interrupt the resume too.
        let interruptions = if trial % 3 == 2 { 2 } else { 1 };
        for round in 0..interruptions {
            let mut child = sweep_of(&kill_scenes(), &out, round > 0).spawn().unwrap();
            let delay = took.mul_f64(0.05 + 0.9 * random.next());
            std::thread::sleep(delay);
            send(child.id(), signal);
            let status = child.wait().unwrap();
            let stderr = std::io::read_to_string(child.stderr.take().unwrap()).unwrap();
            let context = format!("{context}, round {round}, after {delay:?}: {stderr}");
            match status.code() {
                // Finished before the signal came.
                Some(0) => {}
                Some(code) if signal != libc_signal::KILL => {
                    assert_eq!(code, 128 + signal, "{context}");
                    assert!(stderr.contains("--resume"), "{context}");
                    // Caught: no temporary file and no lock left, only the journal.
                    let left: Vec<String> = hidden(&out)
                        .into_iter()
                        .filter(|n| !n.contains(".cellad-cont.journal/"))
                        .collect();
                    assert!(left.is_empty(), "{context}: left {left:?}");
                }
                None => assert_eq!(signal, libc_signal::KILL, "{context}"),
                Some(code) => panic!("{context}: exit code {code}"),
            }
            check_consistent(&out, &context);
        }
        let resumed = sweep_of(&kill_scenes(), &out, true).output().unwrap();
        assert!(
            resumed.status.success(),
            "{context}: resume failed: {}",
            String::from_utf8_lossy(&resumed.stderr)
        );
        assert!(hidden(&out).is_empty(), "{context}: {:?}", hidden(&out));
        let got = data_files(&out);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            expected.keys().collect::<Vec<_>>(),
            "{context}"
        );
        for (name, bytes) in &expected {
            assert!(
                got[name] == *bytes,
                "{context}: {name} differs after resume"
            );
        }
    }
}

#[test]
fn resume_says_what_it_cannot_do() {
    let tmp = tempfile::tempdir().unwrap();
    // Nothing there (killed before it recorded anything, or never run): it starts afresh.
    let out = tmp.path().join("never-ran");
    let o = sweep(&out, true).output().unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("starting it afresh"));

    // A complete run: nothing to do, nothing rewritten.
    let out = tmp.path().join("complete");
    assert!(sweep(&out, false).status().unwrap().success());
    let before = data_files(&out);
    let o = sweep(&out, true).output().unwrap();
    assert!(o.status.success());
    assert_eq!(data_files(&out), before);

    // A complete run of another scene is not taken for this one's.
    let other = tmp.path().join("other.json");
    std::fs::write(
        &other,
        r#"{"name": "map-kink-40", "branches": [{"name": "b", "param": "rho_l", "from": 0, "to": 0.5}]}"#,
    )
    .unwrap();
    let o = Command::new(BIN)
        .args(["sweep", "--quiet", "--resume"])
        .arg(&other)
        .arg("--out")
        .arg(out.join("map-kink-40"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("complete run of another scene"));

    // An interrupted run of a changed scene is not resumed.
    let scene = tmp.path().join("scene.json");
    let write = |to: f64| {
        std::fs::write(
            &scene,
            format!(r#"{{"name": "s", "branches": [{{"name": "b", "param": "rho_l", "from": 0, "to": {to}}}]}}"#),
        )
        .unwrap()
    };
    write(0.5);
    let out = tmp.path().join("changed");
    let run = |resume: bool| {
        let mut c = Command::new(BIN);
        c.args(["sweep", "--quiet"])
            .arg(&scene)
            .arg("--out")
            .arg(&out);
        if resume {
            c.arg("--resume");
        }
        c.output().unwrap()
    };
    assert!(run(false).status.success());
    // Mark it interrupted as a killed run would leave it: a journal of that scene.
    std::fs::create_dir(out.join(".cellad-cont.journal")).unwrap();
    std::fs::write(
        out.join(".cellad-cont.journal/scene"),
        "cellad-cont 0.0.0 scene s 0000000000000000\n",
    )
    .unwrap();
    write(0.6);
    let o = run(true);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("another scene"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );

    // Nor is a complete run of the scene before it was edited (same name, same branch
    // names, another end value) taken for a complete run of the edited one.
    std::fs::remove_dir_all(&out).unwrap();
    write(0.5);
    assert!(run(false).status.success());
    write(0.6);
    let o = run(true);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("complete run of another scene"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    write(0.5);
    assert!(run(true).status.success(), "the unedited scene is complete");
}

/// Signal numbers (Linux), and sending one with the system's `kill`.
mod libc_signal {
    pub const INT: i32 = 2;
    pub const KILL: i32 = 9;
    pub const TERM: i32 = 15;
}

fn send(pid: u32, signal: i32) {
    // A process that already exited is not an error here.
    let _ = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(pid.to_string())
        .status();
}

#[test]
fn long_maps_are_written_row_by_row() {
    // While the 40-row map runs, its CSV appears with rows filled in before the end.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rows");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/bench/map-kink-40.json");
    let mut child = Command::new(BIN)
        .args(["sweep", "--quiet"])
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut seen_partial = false;
    let deadline = Instant::now() + Duration::from_secs(60);
    while child.try_wait().unwrap().is_none() && Instant::now() < deadline {
        if let Ok(text) = std::fs::read_to_string(out.join("summary.json")) {
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            if v.get("complete") == Some(&false.into()) {
                let rows = v["maps"][0]["rows"].as_array().unwrap();
                let done = rows.iter().filter(|r| !r.is_null()).count();
                if done > 0 && done < rows.len() {
                    seen_partial = true;
                    send(child.id(), libc_signal::TERM);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let status = child.wait().unwrap();
    assert!(
        seen_partial,
        "no partial summary was seen while the map ran ({status:?})"
    );
    assert_eq!(status.code(), Some(128 + libc_signal::TERM));
    let csv = std::fs::read_to_string(out.join("F_ad-zeta-kappa.csv")).unwrap();
    let filled = csv.lines().skip(1).filter(|l| !l.ends_with(',')).count();
    assert!(filled > 0, "the map CSV has no values yet");
}

/// A run with the ligand scene alone into `out` (it is quick), optionally resuming; it
/// must succeed.
fn ligand_sweep(out: &Path, resume: bool) -> std::process::Output {
    let mut c = Command::new(BIN);
    c.args(["sweep", "--quiet"])
        .arg(&scenes()[0])
        .arg("--out")
        .arg(out);
    if resume {
        c.arg("--resume");
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// `dir` holds exactly the `expected` data files, and nothing hidden.
fn clean_with(dir: &Path, expected: &BTreeMap<String, Vec<u8>>) {
    assert!(hidden(dir).is_empty(), "{:?}", hidden(dir));
    assert!(data_files(dir) == *expected, "{} differs", dir.display());
}

#[test]
fn what_a_kill_leaves_of_a_journal_is_cleared() {
    // A SIGKILL while a finished scene's journal is being deleted, or while a fresh one is
    // being made, leaves a directory that is not a journal; no later run takes it for one.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ligand");
    ligand_sweep(&out, false);
    let expected = data_files(&out);
    let removed = out.join(".cellad-cont.journal.removed-4242");
    std::fs::create_dir(&removed).unwrap();
    std::fs::write(removed.join("job-3.json"), "{}").unwrap();
    let o = ligand_sweep(&out, true);
    assert!(String::from_utf8_lossy(&o.stdout).contains("nothing to resume"));
    assert!(!removed.exists());
    clean_with(&out, &expected);

    // A directory holding only a journal that was being made is no one else's output.
    let started = tmp.path().join("started");
    std::fs::create_dir_all(started.join(".cellad-cont.journal.new-4242")).unwrap();
    ligand_sweep(&started, false);
    clean_with(&started, &expected);
}

#[test]
fn a_half_cleared_earlier_output_with_a_journal_is_resumed_from_nothing() {
    // A fresh run over a complete output starts its journal before it removes the
    // earlier files (`begin` in cli/sweep/mod.rs), so a kill in between leaves this state:
    // the new run's empty journal beside an earlier summary that says complete, with
    // files missing. The resume computes the scene rather than trusting that summary.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ligand");
    ligand_sweep(&out, false);
    let expected = data_files(&out);
    let scene = cellad::scene::load(&scenes()[0]).unwrap();
    // The state at the kill: the new run's empty journal, and some earlier files gone.
    let owned: Vec<String> = expected.keys().cloned().collect();
    cellad::output::journal::Journal::start(&out, &scene, &owned).unwrap();
    let csv = expected
        .keys()
        .find(|n| n.ends_with(".csv"))
        .expect("a data file")
        .clone();
    std::fs::remove_file(out.join(&csv)).unwrap();
    let o = ligand_sweep(&out, true);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("resumed") && !said.contains("nothing to resume"),
        "{said}"
    );
    clean_with(&out, &expected);
}

#[test]
fn an_interrupt_leaves_no_lock_in_a_scene_found_complete() {
    // A resume of two scenes, one complete (nothing to do) and one running: interrupted,
    // it removes the complete scene's lock as well as the running one's.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("two");
    assert!(sweep(&out, false).status().unwrap().success());
    let map = cellad::scene::load(&scenes()[1]).unwrap();
    // The map's run as a fresh run leaves it just before its first job: a journal only.
    let owned = cellad::output::check_file_names(&map).unwrap();
    cellad::output::journal::Journal::start(&out.join("map-kink-40"), &map, &owned).unwrap();
    std::fs::remove_file(out.join("map-kink-40/summary.json")).unwrap();
    let mut child = sweep(&out, true).spawn().unwrap();
    // Until the running map's journal holds a finished job.
    let journal = out.join("map-kink-40/.cellad-cont.journal");
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline
        && !std::fs::read_dir(&journal)
            .map(|d| {
                d.flatten()
                    .any(|e| e.file_name().to_string_lossy().starts_with("job-"))
            })
            .unwrap_or(false)
    {
        std::thread::sleep(Duration::from_millis(2));
    }
    send(child.id(), libc_signal::TERM);
    // Sent after the first of 41 jobs, the signal comes long before the end.
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(128 + libc_signal::TERM));
    let left: Vec<String> = hidden(&out)
        .into_iter()
        .filter(|n| !n.contains(".cellad-cont.journal/"))
        .collect();
    assert!(left.is_empty(), "left {left:?}");
}

//! Hostile input: every kind of bad scene or value gets one clear line, exit code 2 and no
//! output; random scenes and parameter sets never panic, hang or produce NaN.

use cellad::cell::solve::sphere_guess;
use cellad::cell::{solve, SolverSettings};
use cellad::model::Params;
use std::process::Command;

use crate::common;

#[test]
fn malformed_overflowing_and_nonfinite_input_is_rejected_with_position() {
    let cases = [
        ("{\"name\": \"x\",\n \"branches\": [ {\"param\": \"rho_l\", \"from\": 0, \"to\": 1},\n ] }", "line 3 column 2"),
        (r#"{"name": "x", "branches": [{"param": "rho_l", "from": 0, "to": 1e999}]}"#, "number out of range"),
        (r#"{"name": "x", "branches": [{"param": "rho_l", "from": NaN, "to": 1}]}"#, "branches[0].from"),
        (r#"{"name": "x", "branches": [{"param": "rho_l", "from": 0, "to": Infinity}]}"#, "branches[0].to"),
        (r#"{"name": "x", "params": {"gamma": -1e-4}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#, "params.gamma = -0.0001"),
        (r#"{"name": "x", "params": {"zeta": 0.9}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#, "P0 > 0"),
        (r#"{"name": "x", "branches": [{"param": "gamma", "from": 1e-4, "to": 1e-4, "log": true}]}"#, "must differ"),
        (r#"{"name": "x", "branches": [{"param": "rho_l", "from": 0, "to": 1, "companion": {"param": "gamma3", "ratio": -1}}]}"#, "companion.ratio"),
        (r#"{"name": "x", "branches": [{"param": "rho_l", "from": 0, "to": 1}], "curves": ["F"]}"#, "curves[0]"),
        (r#"{"name": 5, "branches": []}"#, "name"),
        ("", "EOF"),
        ("[]", "expected struct"),
        (
            r#"{"name": "x", "branches": [{"param": "rho_l", "from": 0, "to": 1}]} {"name": "y"}"#,
            "text after the scene: trailing characters at line 1 column 69",
        ),
    ];
    for (text, expect) in cases {
        common::assert_rejected(text, expect);
    }
}

#[test]
fn unreadable_files_and_unwritable_output_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
            .args(args)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, err) = run(&["sweep", "--quiet", dir.path().to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("not a regular file"), "{err}");
    let (code, err) = run(&["sweep", "--quiet", "missing.json"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("missing.json"));
    // An output path below a regular file cannot be created.
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let out = file.join("out");
    let (code, err) = run(&[
        "sweep",
        "--quiet",
        "sweeps/ligand.json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("cannot create output directory"));
    let (code, err) = run(&["accuracy", "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
}

#[test]
fn solve_reaches_stress_cases_by_continuation() {
    // (γ̄ = 2π·1e-4 is the default.)
    for set in [
        "h0=0.1",
        "gamma=0.01",
        "zeta=0.54",
        "gamma3=0.01",
        "kappa=25",
        "rho_l=0.001",
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
            .args(["solve", "--json", "--set", set])
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{set}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["valid"], true, "{set}");
        assert!(v["residual"].as_f64().unwrap() <= 1e-10);
        assert!(
            v["force_balance_error"].as_f64().unwrap()
                <= 1e-9 * v["F_ad"].as_f64().unwrap().max(1.0)
        );
    }
}

/// The seed of the random cases below (CELLAD_SEED; every failure names its case).
fn seed() -> u64 {
    common::env_number("CELLAD_SEED", 20_261_217)
}

/// Arbitrary text never panics the scene parser.
#[test]
fn scene_parser_never_panics() {
    let seed = seed();
    for i in 0..256 {
        let text = common::SplitMix::case(seed, i).text(200);
        let parsed = std::panic::catch_unwind(|| cellad::scene::parse(&text, "random"));
        assert!(parsed.is_ok(), "case {i} of CELLAD_SEED={seed}: {text:?}");
    }
}

/// Structurally plausible scenes with random values: accepted scenes satisfy the rules.
#[test]
fn random_scenes_are_accepted_only_when_valid() {
    let params = [
        "r0", "zeta", "kappa", "gamma", "gamma3", "h0", "rho_l", "bogus",
    ];
    let seed = seed();
    for i in 0..256 {
        let mut r = common::SplitMix::case(seed, i);
        let param = params[(r.next() % params.len() as u64) as usize];
        let (from, to, log, mark) = (
            r.any_f64(),
            r.any_f64(),
            r.next().is_multiple_of(2),
            r.any_f64(),
        );
        let text = format!(
            r#"{{"name": "p", "branches": [{{"param": "{param}", "from": {from:e}, "to": {to:e}, "log": {log}, "marks": [{mark:e}]}}]}}"#
        );
        let case = format!("case {i} of CELLAD_SEED={seed}: {text}");
        if let Ok(scene) = cellad::scene::parse(&text, "random") {
            let b = &scene.branches[0];
            assert!(
                b.from.is_finite() && b.to.is_finite() && b.from != b.to,
                "{case}"
            );
            assert!(!b.log || (b.from > 0.0 && b.to > 0.0), "{case}");
            let (lo, hi) = (b.from.min(b.to), b.from.max(b.to));
            assert!(b.marks.iter().all(|m| *m >= lo && *m <= hi), "{case}");
            for v in [b.from, b.to] {
                assert!(scene.params.with(b.param, v).validate().is_ok(), "{case}");
            }
        }
    }
}

/// Random admissible parameter sets: a solve either converges with finite, checked
/// observables or fails with a reason; it never panics and never returns NaN.
#[test]
fn random_solves_never_panic_or_return_nan() {
    let seed = seed();
    for i in 0..48 {
        let mut r = common::SplitMix::case(seed, i);
        let r0 = r.uniform(2.9, 4.0);
        let zeta_max = 1.0 - 4.0 / (r0 * r0);
        let p = Params {
            r0,
            zeta: r.uniform(0.0, 0.99) * zeta_max,
            kappa: r.uniform(0.0, 100.0),
            gamma: 10f64.powf(r.uniform(-8.0, -2.0)),
            gamma3: 10f64.powf(r.uniform(-9.0, -2.0)),
            h0: r.uniform(0.05, 1.0),
            rho_l: r.uniform(0.0, 3.0),
            kappa_b: 0.0,
        };
        if p.validate().is_err() {
            continue;
        }
        if let Ok(s) = solve(&p, &sphere_guess(&p), &SolverSettings::default()) {
            let o = s.observables;
            for v in [
                o.f_ad, o.f_ad_km, o.p_f, o.p_c, o.p_m, o.height, o.u_c, o.phi_c, o.phi_s,
                o.residual,
            ] {
                assert!(v.is_finite(), "case {i} of CELLAD_SEED={seed} ({p}): {o:?}");
            }
            assert!(o.residual <= 1e-10, "case {i} of CELLAD_SEED={seed} ({p})");
        }
    }
}

#[test]
fn scene_paths_that_are_not_small_regular_files_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.json");
    std::fs::write(&big, vec![b' '; 2 << 20]).unwrap();
    let cases = [
        ("/dev/urandom".to_string(), "not a regular file"),
        (dir.path().display().to_string(), "not a regular file"),
        (
            big.display().to_string(),
            "larger than the 1048576 bytes such a file may have",
        ),
    ];
    for (path, expect) in cases {
        let out = dir.path().join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
            .args(["sweep", "--quiet", &path, "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{path}: {stderr}");
        assert!(stderr.contains(expect), "{path}: {stderr}");
        assert!(!out.exists());
    }
}

#[test]
fn a_closed_or_full_stdout_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = |stdout: std::process::Stdio| {
        Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
            .args(["sweep", "--quiet", "sweeps/ligand.json", "--out"])
            .arg(dir.path().join("out"))
            .stdout(stdout)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    // A reader that went away: the data are written, the exit is clean.
    let mut closed = sweep(std::process::Stdio::piped());
    drop(closed.stdout.take());
    let o = closed.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(dir.path().join("out/summary.json").exists());
    // A full device: one line and exit code 1.
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = sweep(full.into()).wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("writing to stdout") && !stderr.contains("panicked"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
}

/// A saved point or a scene's start that is a device or a pipe is refused at once: the
/// program never reads one (/dev/zero took 24 GB in 4 s).
#[test]
fn saved_points_that_are_not_small_regular_files_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let fifo = fifo.display().to_string();
    for (from, kind) in [
        ("/dev/zero", "a device"),
        ("/dev/urandom", "a device"),
        (fifo.as_str(), "a named pipe"),
    ] {
        let started = std::time::Instant::now();
        let o = common::bin()
            .args(["solve", "--from", from, "--branch", "b", "--point", "0"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{from}: {stderr}");
        assert!(
            stderr.contains(&format!("not a regular file ({kind})")),
            "{stderr}"
        );
        // (Not a timing test: a read of /dev/zero would never end, a pipe would block.)
        assert!(started.elapsed() < std::time::Duration::from_secs(30));
        common::assert_rejected(
            &format!(
                r#"{{"name": "x", "branches": [{{"name": "b", "param": "rho_l", "from": 1, "to": 2,
                    "start": {{"from": "{from}", "branch": "b", "point": 0}}}}]}}"#
            ),
            &format!("not a regular file ({kind})"),
        );
    }
}

/// `>&-` and `--help >/dev/full` lose the output: exit 1, not 0.
#[test]
fn output_that_is_lost_is_an_error() {
    let bin = env!("CARGO_BIN_EXE_cellad-cont");
    for command in [
        format!("exec {bin} solve --set rho_l=0.3 >&-"),
        format!("exec {bin} --help >&-"),
        format!("exec {bin} --help >/dev/full"),
        format!("exec {bin} groups >/dev/full"),
    ] {
        let o = Command::new("sh").args(["-c", &command]).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{command}: {stderr}");
        assert!(stderr.contains("writing to stdout"), "{command}: {stderr}");
    }
    // Output thrown away on purpose is not lost.
    let o = Command::new("sh")
        .args(["-c", &format!("exec {bin} --help >/dev/null")])
        .status()
        .unwrap();
    assert_eq!(o.code(), Some(0));
}

/// Values and names are quoted as given, and a key given twice is refused.
#[test]
fn messages_quote_what_was_given() {
    let cases: [(&[&str], &str); 5] = [
        (&["solve", "--set", "rho_l=1e309"], "'1e309' is not a finite number"),
        (&["solve", "--set", "rho_l=1", "--set", "rho_l=2"], "--set rho_l is given twice"),
        (&["solve", "--si", "rho_l=1e16", "--si", "rho_l=2e16"], "--si rho_l is given twice"),
        (
            &["solve", "--si", "receptor_area=1"],
            "receptor_area rho_r0 = 1e17 >= 1 (the receptors would cover more than the whole membrane)",
        ),
        (&["groups", "--si", "r0=8e-9"], "r0 must exceed 1.179e-8 m"),
    ];
    for (args, expect) in cases {
        let o = common::bin().args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
        assert!(
            !stderr.contains("= inf") && !stderr.contains("0000000"),
            "{stderr}"
        );
    }
}

/// A scene saved with a UTF-8 byte-order mark (as some editors do) reads as without.
#[test]
fn a_byte_order_mark_is_no_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bom.json");
    let text = "\u{feff}{\"name\": \"bom\", \"branches\": [{\"name\": \"b\", \"param\": \"rho_l\", \"from\": 0, \"to\": 0.2}]}";
    std::fs::write(&path, text).unwrap();
    let o = common::sweep(&path, &dir.path().join("out"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A branch name that makes a file name too long for the file system (with the
/// temporary name it is first written under) is refused before anything is computed.
#[test]
fn names_too_long_to_write_are_refused_up_front() {
    // The temporary name `.cellad-cont-PID.NAME.tmp` adds 28 bytes to `NAME.csv`.
    for length in [224, 240, 250] {
        let name = "b".repeat(length);
        common::assert_rejected(
            &format!(
                r#"{{"name": "x", "branches": [{{"name": "{name}", "param": "rho_l", "from": 0, "to": 0.2}}]}}"#
            ),
            "shorten the name",
        );
    }
    // The longest that can be written is written.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.json");
    let name = "b".repeat(223);
    std::fs::write(
        &path,
        format!(r#"{{"name": "x", "branches": [{{"name": "{name}", "param": "rho_l", "from": 0, "to": 0.2}}]}}"#),
    )
    .unwrap();
    let o = common::sweep(&path, &dir.path().join("out"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.path().join("out").join(format!("{name}.csv")).exists());
}

/// On a terminal the progress bars are cleared when the run is done: the summary starts
/// on a clean line, not glued to the last frame. (`script` gives the run a terminal.)
#[test]
fn terminal_progress_leaves_no_frame_behind() {
    if !Command::new("script")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
    {
        eprintln!("no `script` here: not checked");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let transcript = dir.path().join("typescript");
    let command = format!(
        "{} sweep {}/sweeps/ligand.json --out {}",
        env!("CARGO_BIN_EXE_cellad-cont"),
        env!("CARGO_MANIFEST_DIR"),
        dir.path().join("out").display()
    );
    let status = Command::new("script")
        .args(["-qfec", &command])
        .arg(&transcript)
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let text = String::from_utf8_lossy(&std::fs::read(&transcript).unwrap()).into_owned();
    let summary = text
        .find("ligand/rho_l: 34 points")
        .expect("the summary line");
    // The last frame was erased (ESC [2K) right before the summary, and none follows.
    assert!(
        text[..summary].ends_with("\u{1b}[2K") || text[..summary].ends_with('\n'),
        "{text:?}"
    );
    assert!(!text[summary..].contains(" points  rho_l ="), "{text:?}");
}

/// Marks carry whole profiles: their number is bounded up front, and where profiles are
/// drawn, by what their legends hold (500 marks used to compute everything and then fail
/// at the chart; 50000 grew to 5 GB).
#[test]
fn the_number_of_marks_is_bounded_up_front() {
    let marks = |n: usize| {
        (1..=n)
            .map(|i| format!("{}", i as f64 / n as f64))
            .collect::<Vec<_>>()
            .join(", ")
    };
    common::assert_rejected(
        &format!(
            r#"{{"name": "x", "branches": [{{"name": "b", "param": "rho_l", "from": 0, "to": 1, "marks": [{}]}}]}}"#,
            marks(65)
        ),
        "branches[0].marks: 65 marks, at most 64",
    );
    common::assert_rejected(
        &format!(
            r#"{{"name": "x", "branches": [{{"name": "b", "param": "rho_l", "from": 0, "to": 1, "marks": [{}]}}], "profiles": ["shape"]}}"#,
            marks(17)
        ),
        "branches[0].marks: 17 marks, at most 16 where profiles are drawn",
    );
}

/// A summary is read for the point it is asked for: a large one with keys of its own is
/// skipped through, not held (a 64 MiB summary took 2.4 GB), and a scene file given as a
/// summary is named as one.
#[test]
fn saved_points_are_read_without_holding_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let mut summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/output/ligand/summary.json"
        ))
        .unwrap(),
    )
    .unwrap();
    summary["junk"] = vec![0; 20_000_000].into();
    let big = dir.path().join("big.json");
    std::fs::write(&big, summary.to_string()).unwrap();
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1000000 && exec {} solve --from {} --branch rho_l --point 17",
            env!("CARGO_BIN_EXE_cellad-cont"),
            big.display()
        ))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/ligand.json");
    let o = common::bin()
        .args([
            "solve", "--from", scene, "--branch", "rho_l", "--point", "0",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a summary.json of cellad-cont"));
}

/// Groups so extreme that a point's observables overflow (a gap of 1e-300, where the
/// binding force 1/h0^5 is not a number; a Debye factor of 1e300): the sweep says what it
/// found and draws its charts, never panics (plotters refuses a NaN axis range).
#[test]
fn observables_that_overflow_are_charted_not_panicked_on() {
    let dir = tempfile::tempdir().unwrap();
    for (i, params) in [r#"{"h0": 1e-300}"#, r#"{"kappa": 1e300}"#]
        .iter()
        .enumerate()
    {
        let scene = dir.path().join(format!("s{i}.json"));
        std::fs::write(
            &scene,
            format!(
                r#"{{"name": "s{i}", "params": {params}, "branches": [{{"name": "b", "param": "rho_l", "from": 0, "to": 1}}], "curves": ["F_ad", "p_f"]}}"#
            ),
        )
        .unwrap();
        let out = dir.path().join(format!("out{i}"));
        let o = common::sweep(&scene, &out).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(matches!(o.status.code(), Some(0 | 1)), "{params}: {err}");
        assert!(!err.contains("panicked"), "{params}: {err}");
        assert!(out.join("F_ad.svg").is_file() && out.join("summary.json").is_file());
    }
}

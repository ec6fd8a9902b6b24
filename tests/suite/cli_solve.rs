//! `cellad-cont solve` through the binary: output schema and rejection of bad input.

use crate::common::run;

#[test]
fn json_has_the_documented_keys() {
    // MODEL.md §7's sanity value is at the printed γ̄ = 1e-4.
    let (code, stdout, _) = run(&[
        "solve",
        "--json",
        "--set",
        "rho_l=0.5",
        "--set",
        "gamma=1e-4",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    for key in [
        "params",
        "converged",
        "valid",
        "violations",
        "F_ad",
        "F_ad_km",
        "p_f",
        "p_c",
        "p_m",
        "height",
        "u_c",
        "phi_c",
        "phi_s",
        "rho_B",
        "rho_T",
        "lambda_B",
        "lambda_T",
        "residual",
        "force_balance_error",
        "volume_error",
        "receptor_error",
        "estimated_error",
        "error_bound",
        "newton_iterations",
        "wall_ms",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["params"]["rho_l"], 0.5);
    assert_eq!(v["converged"], true);
    assert!((v["height"].as_f64().unwrap() - 0.9762).abs() < 5e-5);
}

#[test]
fn table_and_rk4_work() {
    let (code, stdout, _) = run(&["solve", "--method", "rk4", "--steps", "100"]);
    assert_eq!(code, 0);
    assert!(stdout.contains("force_balance_error") && stdout.contains("valid"));
}

#[test]
fn bad_input_exits_2_with_one_line_and_no_stdout() {
    let cases: &[&[&str]] = &[
        &["solve", "--set", "foo=1"],
        &["solve", "--set", "gamma=abc"],
        &["solve", "--set", "gamma"],
        &["solve", "--set", "gamma=-1"],
        &["solve", "--set", "h0=0"],
        &["solve", "--set", "kappa=nan"],
        &["solve", "--set", "rho_l=inf"],
        &["solve", "--set", "zeta=0.56"],
        &["solve", "--set", "r0=2"],
        &["solve", "--method", "euler"],
        &["solve", "--method", "adaptive", "--steps", "10"],
        &["solve", "--tol", "0"],
        &["solve", "--method", "rk4", "--steps", "0"],
        &["solve", "--method", "rk4", "--steps", "5"],
        &["solve", "--tol", "1e-2"],
        &["solve", "--bogus"],
    ];
    for args in cases {
        let (code, stdout, stderr) = run(args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stdout.is_empty(), "{args:?} printed {stdout}");
        assert!(!stderr.trim().is_empty(), "{args:?} gave no message");
    }
    let (_, _, stderr) = run(&["solve", "--set", "zeta=0.56"]);
    assert!(
        stderr.contains("zeta") && stderr.contains("0.56"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
}

#[test]
fn an_uninflated_sphere_names_both_groups_and_their_bounds() {
    let (code, _, stderr) = run(&["solve", "--set", "r0=2.8284271"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("r0 = 2.8284271 with zeta = 0.5")
            && stderr.contains("r0 must exceed 2.828427124")
            && stderr.contains("zeta must be below 0.4999999"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1);
}

#[test]
fn a_solve_that_continues_internally_reports_all_its_work() {
    // h0 = 0.1 is not reached from the free-sphere guess: the route is a continuation, and
    // its iterations and time are part of the report (more than one solve can spend:
    // 25 + 60 + 25 iterations).
    let (code, stdout, stderr) = run(&["solve", "--set", "h0=0.1", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!(v["route"].as_str().unwrap().contains("continuation"), "{v}");
    assert!(v["newton_iterations"].as_u64().unwrap() > 110, "{v}");
    assert!(v["wall_ms"].as_f64().unwrap() > 1.0, "{v}");
}

#[test]
fn valid_means_the_identities_meet_the_requested_accuracy() {
    // RK4 at 100 steps (its fewest) near the free sphere (rho_l = 1e-4): its force balance
    // error is about 8e-7, above the 5e-7 RK4 is held to: printed, invalid, exit 1.
    let (code, stdout, stderr) = run(&[
        "solve",
        "--method",
        "rk4",
        "--steps",
        "100",
        "--set",
        "rho_l=1e-4",
        "--json",
    ]);
    assert_eq!(code, 1, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["valid"], false);
    assert_eq!(v["violations"], serde_json::json!(["accuracy_not_met"]));
    let (estimate, bound) = (
        v["estimated_error"].as_f64().unwrap(),
        v["error_bound"].as_f64().unwrap(),
    );
    assert_eq!(bound, 5e-7);
    assert!(estimate > bound, "{v}");
    assert!(stderr.contains("miss the requested accuracy"), "{stderr}");
    // The adaptive method's bound follows its tolerance, and each solution states its
    // estimated error within it.
    for tol in ["1e-5", "1e-7", "1e-9"] {
        let (code, stdout, stderr) = run(&["solve", "--tol", tol, "--set", "rho_l=1e-3", "--json"]);
        assert_eq!(code, 0, "{tol}: {stderr}");
        let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        let t: f64 = tol.parse().unwrap();
        assert_eq!(v["error_bound"].as_f64().unwrap(), 5.0 * t);
        let estimate = v["estimated_error"].as_f64().unwrap();
        assert!(estimate > 0.0 && estimate <= 5.0 * t, "{tol}: {v}");
        // The force balance error is part of the estimate (in F_ad P0 units).
        let p0 = v["F_ad_km"].as_f64().unwrap() / v["F_ad"].as_f64().unwrap();
        let force_km = v["force_balance_error"].as_f64().unwrap() * p0;
        assert!(estimate >= force_km / (1.0 + v["F_ad_km"].as_f64().unwrap()) * (1.0 - 1e-12));
    }
}

/// A sweep to h0 = 0.05, whose points later commands start from: (its summary, the index
/// of its last point).
fn h0_sweep(dir: &std::path::Path) -> (std::path::PathBuf, usize) {
    let out = dir.join("h0");
    let (code, _, stderr) = run(&[
        "sweep",
        "--quiet",
        "sweeps/extreme/h0.json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let summary = out.join("summary.json");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let last = v["branches"][0]["points"].as_array().unwrap().len() - 1;
    (summary, last)
}

#[test]
fn solve_and_accuracy_start_from_a_point_of_an_earlier_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let (summary, last) = h0_sweep(dir.path());
    let (file, point) = (summary.to_str().unwrap(), last.to_string());
    // The saved point's unknowns solve it as they are.
    let (code, stdout, stderr) = run(&[
        "solve", "--from", file, "--branch", "h0", "--point", &point, "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["params"]["h0"], 0.05);
    assert!(v["route"].as_str().unwrap().contains("point"), "{v}");
    assert!(v["newton_iterations"].as_u64().unwrap() <= 2, "{v}");
    // `--set` moves it on from there.
    let (code, stdout, stderr) = run(&[
        "solve", "--from", file, "--branch", "h0", "--point", &point, "--set", "h0=0.051", "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["params"]["h0"], 0.051);
    // The accuracy study at h0 = 0.05, out of reach from the free-sphere guess.
    let out = dir.path().join("accuracy");
    let (code, _, stderr) = run(&[
        "accuracy",
        "--from",
        file,
        "--branch",
        "h0",
        "--point",
        &point,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("accuracy.json")).unwrap()).unwrap();
    assert_eq!(report["reference"]["params"]["h0"], 0.05);
    // Wrong references: one line, exit 2.
    for (branch, point, expect) in [
        ("nope", "1", "no branch \"nope\""),
        ("h0", "9999", "is not one of 0 ..="),
    ] {
        let (code, _, stderr) = run(&[
            "solve", "--from", file, "--branch", branch, "--point", point,
        ]);
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains(expect), "{stderr}");
    }
}

/// One default everywhere: `solve` without `--set gamma` is at the γ̄ of every shipped
/// scene and of `accuracy`, 2π·1e-4, and `--help` says so.
#[test]
fn solve_defaults_to_the_gamma_of_the_shipped_scenes() {
    let (code, stdout, _) = run(&["solve", "--json", "--set", "rho_l=0.5"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let scene: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/ligand.json"))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(v["params"]["gamma"], scene["params"]["gamma"]);
    let (_, help, _) = run(&["solve", "--help"]);
    assert!(help.contains("gamma = 2 pi 1e-4"), "{help}");
}

/// A point of an SI scene gives SI output, and takes `--si` on top.
#[test]
fn a_saved_si_point_solves_in_si() {
    let summary = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/output/physical-ligand/summary.json"
    );
    let from = [
        "solve", "--json", "--from", summary, "--branch", "rho_l", "--point", "3",
    ];
    let (code, stdout, stderr) = run(&from);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!(v["si"]["F_ad"].as_f64().unwrap() > 0.0, "{stdout}");
    assert_eq!(v["inputs"]["debye_length"], 1e-6);
    let mut more = from.to_vec();
    more.extend(["--si", "debye_length=2e-9"]);
    let (code, stdout, stderr) = run(&more);
    assert_eq!(code, 0, "{stderr}");
    let w: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(w["inputs"]["debye_length"], 2e-9);
    assert_eq!(w["inputs"]["rho_l"], v["inputs"]["rho_l"]);
    // Groups on an SI point, and SI inputs on a point in groups, are refused.
    let mut groups = from.to_vec();
    groups.extend(["--set", "kappa=1"]);
    let (code, _, stderr) = run(&groups);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("is in SI units: change it with --si"),
        "{stderr}"
    );
    let ligand = concat!(env!("CARGO_MANIFEST_DIR"), "/output/ligand/summary.json");
    let (code, _, stderr) = run(&[
        "solve",
        "--from",
        ligand,
        "--branch",
        "rho_l",
        "--point",
        "3",
        "--si",
        "rho_l=1e16",
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("is in groups: change it with --set"),
        "{stderr}"
    );
}

/// The bounds of the methods' settings are honoured at both ends, not only parsed: a
/// solve at each end converges at the original state (RK4's most steps spent a Newton
/// solve's work budget at 10000).
#[test]
fn a_solve_at_either_end_of_the_working_ranges_converges() {
    for args in [
        ["--method", "rk4", "--steps", "100"],
        ["--method", "rk4", "--steps", "5000"],
        ["--method", "adaptive", "--tol", "1e-5"],
        ["--method", "adaptive", "--tol", "1e-15"],
    ] {
        let mut all = vec!["solve", "--json"];
        all.extend(args);
        let (code, stdout, stderr) = run(&all);
        assert_eq!(code, 0, "{args:?}: {stderr}");
        let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        assert_eq!(v["valid"], true, "{args:?}");
    }
}

//! What `valid` promises: every identity within the bound the method's accuracy sets, and
//! stated uncertainties that contain the true value.

use cellad::results::CellEvent;
use cellad::run::{run_scenes, Silent};

/// The ligand scene (sweeps/ligand.json) with `solver`.
fn ligand_with(solver: serde_json::Value) -> cellad::scene::Scene {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("sweeps/ligand.json").unwrap()).unwrap();
    v["solver"] = solver;
    cellad::scene::parse(&v.to_string(), "ligand.json").unwrap()
}

/// The kink of the ligand branch at `tol`: (its value, its stated uncertainty).
fn ligand_kink(tol: f64) -> (f64, f64) {
    kink_of(
        ligand_with(serde_json::json!({ "method": "adaptive", "tol": tol })),
        tol,
    )
}

/// The kink of the ligand branch of `scene` (`tol`: for messages).
fn kink_of(scene: cellad::scene::Scene, tol: f64) -> (f64, f64) {
    let r = run_scenes(&[scene], &Silent).pop().unwrap();
    let b = &r.branches[0];
    assert!(!b.outcome.is_failure(), "tol {tol}: {}", b.outcome);
    let kinks: Vec<_> = b
        .events
        .iter()
        .filter_map(|e| match e.kind {
            CellEvent::Kink { uncertainty, .. } => Some((e.value, uncertainty.unwrap())),
            _ => None,
        })
        .collect();
    assert_eq!(kinks.len(), 1, "tol {tol}");
    kinks[0]
}

#[test]
fn the_kinks_stated_uncertainty_contains_the_tight_value() {
    let (truth, truth_uncertainty) = ligand_kink(1e-13);
    assert!(truth_uncertainty < 1e-11, "{truth_uncertainty}");
    for tol in [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10] {
        let (kink, uncertainty) = ligand_kink(tol);
        let off = (kink - truth).abs();
        assert!(
            off <= uncertainty,
            "tol {tol}: kink {kink} is {off:e} from {truth}, stated uncertainty {uncertainty:e}"
        );
        // Not vacuous: the uncertainty is of the size of the error, not far above it.
        assert!(
            uncertainty < 10.0 * off.max(tol),
            "tol {tol}: {uncertainty:e}"
        );
    }
}

/// With RK4 too, from 100 steps (where the order-4 estimate had no margin) to 1000 (where
/// the integration error has fallen below the solves' own residual noise).
#[test]
fn the_rk4_kinks_stated_uncertainty_contains_the_tight_value() {
    let (truth, _) = ligand_kink(1e-13);
    for steps in [100, 170, 250, 500, 1000] {
        let scene = ligand_with(serde_json::json!({ "method": "rk4", "steps": steps }));
        let (kink, uncertainty) = kink_of(scene, steps as f64);
        let off = (kink - truth).abs();
        assert!(
            off <= uncertainty,
            "{steps} steps: kink {kink} is {off:e} from {truth}, stated uncertainty {uncertainty:e}"
        );
        assert!(uncertainty < 1e-9, "{steps} steps: {uncertainty:e}");
    }
}

/// A sweep whose points miss the requested accuracy (RK4 at its fewest steps, near the
/// free sphere where the binding force's gradient is steepest) writes its data, says
/// which branch and where, and exits 1; the same branch by the adaptive method exits 0.
#[test]
fn a_sweep_with_inaccurate_points_says_so_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = |solver: &str| {
        let scene = dir.path().join("weak.json");
        std::fs::write(
            &scene,
            format!(
                r#"{{"name": "weak", "params": {{"gamma": 6.283185307179586e-4}}, "solver": {solver},
                    "branches": [{{"param": "rho_l", "from": 0, "to": 0.001}}]}}"#
            ),
        )
        .unwrap();
        let out = dir.path().join("out");
        let o = crate::common::sweep(&scene, &out).output().unwrap();
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        (o, summary)
    };
    let (o, summary) = sweep(r#"{"method": "rk4", "steps": 100}"#);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("weak/rho_l:") && stderr.contains("miss the requested accuracy"),
        "{stderr}"
    );
    let points = summary["branches"][0]["points"].as_array().unwrap();
    let inaccurate = points
        .iter()
        .filter(|p| p["violations"] == serde_json::json!(["accuracy_not_met"]))
        .count();
    assert!(inaccurate > 0, "{points:?}");
    for p in points {
        let over = p["estimated_error"].as_f64().unwrap() > p["error_bound"].as_f64().unwrap();
        assert_eq!(p["valid"], !over, "{p}");
    }
    let (o, summary) = sweep(r#"{"method": "adaptive"}"#);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let points = summary["branches"][0]["points"].as_array().unwrap();
    assert!(points.iter().all(|p| p["valid"] == true));
}

//! What `valid` promises: every identity within the bound the method's accuracy sets, and
//! stated uncertainties that contain the true value.

use cellad::results::EventKind;
use cellad::run::{run_scenes, Silent};

/// The ligand scene (sweeps/ligand.json) with the adaptive method at `tol`.
fn ligand_at(tol: f64) -> cellad::scene::Scene {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("sweeps/ligand.json").unwrap()).unwrap();
    v["solver"] = serde_json::json!({ "method": "adaptive", "tol": tol });
    cellad::scene::parse(&v.to_string(), "ligand.json").unwrap()
}

/// The kink of the ligand branch at `tol`: (its value, its stated uncertainty).
fn ligand_kink(tol: f64) -> (f64, f64) {
    let r = run_scenes(&[ligand_at(tol)], &Silent).pop().unwrap();
    let b = &r.branches[0];
    assert!(!b.outcome.is_failure(), "tol {tol}: {}", b.outcome);
    let kinks: Vec<_> = b
        .events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::Kink { uncertainty, .. } => Some((e.value, uncertainty.unwrap())),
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

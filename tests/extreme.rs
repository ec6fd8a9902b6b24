//! The stress set: each parameter pushed to its edge from the original state. Every case
//! either reaches its edge with every identity within tolerance and valid, or stops with a
//! named diagnostic; never NaN, never a numerical failure.

use cellad::run::{run_scenes, Silent};

#[test]
fn every_stress_case_converges_or_stops_with_a_named_diagnostic() {
    let mut paths: Vec<_> = std::fs::read_dir("sweeps/extreme")
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    paths.sort();
    assert!(paths.len() >= 8, "stress scenes: {paths:?}");
    let scenes: Vec<_> = paths
        .iter()
        .map(|p| cellad::scene::load(p).unwrap())
        .collect();
    for r in run_scenes(&scenes, &Silent) {
        let b = &r.branches[0];
        assert!(!b.failed, "{}: {}", r.scene.name, b.stop);
        assert!(!b.points.is_empty());
        for pt in &b.points {
            let o = &pt.observables;
            let values = [
                o.f_ad, o.f_ad_km, o.p_f, o.p_c, o.p_m, o.height, o.u_c, o.phi_c, o.phi_s,
            ];
            assert!(
                values.iter().all(|v| v.is_finite()),
                "{}: non-finite {o:?}",
                r.scene.name
            );
            assert!(
                pt.valid,
                "{}: invalid point {:?}",
                r.scene.name, pt.violations
            );
            assert!(
                o.residual <= 1e-10,
                "{}: residual {}",
                r.scene.name,
                o.residual
            );
            // Force balance relative to the force itself (F_ad diverges as P0 → 0).
            let scale = o.f_ad.abs().max(1.0);
            assert!(
                o.force_balance_error <= 1e-9 * scale,
                "{}: force balance {} at F {}",
                r.scene.name,
                o.force_balance_error,
                o.f_ad
            );
            assert!(o.volume_error <= 1e-9 && o.receptor_error <= 1e-9);
        }
        let spec = &r.scene.branches[0];
        let last = b.points.last().unwrap().params.get(spec.param);
        if b.stop == "reached" {
            assert_eq!(last, spec.to, "{}", r.scene.name);
        } else {
            // A named stop: the event that ended the branch is in the record.
            let named = b
                .events
                .iter()
                .any(|e| e.kind == "invalid" || e.kind == "contact_vanished");
            assert!(
                named && b.stop.starts_with("stopped at"),
                "{}: {}",
                r.scene.name,
                b.stop
            );
        }
    }
}

//! The stress set: each parameter pushed to its edge from the original state. Every case
//! either reaches its edge with every identity within tolerance and valid, or stops with a
//! named diagnostic; never NaN, never a numerical failure.

use cellad::results::{Boundary, CellEvent, Failure, Outcome};
use cellad::run::{run_scenes, Silent};

#[test]
fn every_stress_case_converges_or_stops_with_a_named_diagnostic() {
    let results = crate::common::shipped_in("sweeps/extreme");
    assert!(results.len() >= 8, "stress scenes: {}", results.len());
    for r in results {
        let b = &r.branches[0];
        assert!(!b.outcome.is_failure(), "{}: {}", r.scene.name, b.outcome);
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
            // Valid: every identity within the bound the method's accuracy sets.
            assert!(
                pt.valid,
                "{}: invalid point {:?} (estimated error {} against {})",
                r.scene.name, pt.violations, pt.estimated_error, pt.error_bound
            );
            assert!(pt.estimated_error <= pt.error_bound);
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
        match &b.outcome {
            Outcome::Reached => assert_eq!(last, spec.to, "{}", r.scene.name),
            Outcome::Stopped {
                at,
                why: Boundary::Runaway { .. },
            } => {
                // A runaway is seen over the last points, not located as an event.
                assert_eq!(
                    (at.param, at.value),
                    (spec.swept(), last),
                    "{}",
                    r.scene.name
                );
            }
            Outcome::Stopped { at, why } => {
                // A named stop: the event that ended the branch is in the record, at the
                // place the branch stopped.
                let event = b.events.last().expect("the boundary event");
                let same = matches!(
                    (why, event.kind),
                    (Boundary::Invalid(v), CellEvent::Invalid { condition }) if *v == condition
                ) || matches!(
                    (why, event.kind),
                    (Boundary::ContactVanished, CellEvent::ContactVanished)
                );
                assert!(same, "{}: {} after {}", r.scene.name, b.outcome, event);
                assert_eq!(
                    (at.param, at.value),
                    (spec.swept(), last),
                    "{}",
                    r.scene.name
                );
            }
            Outcome::Failed { .. } => unreachable!("checked above"),
        }
    }
}

/// The guide's example scene (docs/guide.md) is shipped verbatim, and its runaway is
/// caught within a bounded number of points, naming the unknown and the value the
/// parameter approaches.
#[test]
fn the_guides_example_is_the_shipped_scene_and_stops_at_its_runaway() {
    let readme = std::fs::read_to_string("docs/guide.md").unwrap();
    let shipped = std::fs::read_to_string("sweeps/extreme/readme-example.json").unwrap();
    assert!(
        readme.contains(&format!("```json\n{shipped}```")),
        "docs/guide.md and scene differ"
    );
    let scene = cellad::scene::parse(&shipped, "readme-example").unwrap();
    let b = run_scenes(&[scene], &Silent).remove(0).branches.remove(0);
    assert!(b.points.len() < 300, "{} points", b.points.len());
    match &b.outcome {
        Outcome::Stopped {
            at,
            why: Boundary::Runaway { unknown, from, to },
        } => {
            assert!(unknown.contains("λ_B"), "{unknown}");
            assert!(to > from && *to > 10.0, "{from} -> {to}");
            assert!((0.32..0.331).contains(&at.value), "{at}");
        }
        other => panic!("{other}"),
    }
}

#[test]
fn a_branch_that_cannot_leave_the_free_sphere_says_what_to_do_instead() {
    // At K̄ = 28 the first step from the free sphere finds no solution; a branch from
    // ρ̄_l = 1 down (its start reached directly) is the stress case kappa-28.
    let text = r#"{"name": "r", "params": {"gamma": 6.283185307179586e-4, "kappa": 28},
        "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    let b = run_scenes(&[scene], &Silent).remove(0).branches.remove(0);
    assert!(
        matches!(&b.outcome, Outcome::Failed { why: Failure::StepTooSmall { reason, .. }, .. }
            if reason.contains("could not leave the free sphere") && reason.contains("sweep rho_l down from the end instead")),
        "{}",
        b.outcome
    );
}

#[test]
fn a_branch_that_starts_below_the_contacts_resolution_stops_there() {
    // Weak binding: at ρ̄_l = 0.01 the contact angle is 2.6e-6, and the residual does not
    // determine it. The branch walked on with δ falling to 3e-9 over six points, and
    // failed with the contact front pushed past the pole.
    let text = r#"{"name": "weak", "params": {"r0": 3.702389818383139, "zeta": 0.14396888244509326,
        "kappa": 17.162359572184634, "gamma": 1.9731697355452248e-5, "gamma3": 1.79625696595124e-5,
        "h0": 0.47857046478262466},
        "branches": [{"param": "rho_l", "from": 0.01, "to": 2}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    let b = run_scenes(&[scene], &Silent).remove(0).branches.remove(0);
    match &b.outcome {
        Outcome::Stopped {
            at,
            why: Boundary::ContactVanished,
        } => assert_eq!(at.value, 0.01),
        other => panic!("{other}"),
    }
    assert_eq!(b.points.len(), 1);
}

//! Tracking in two parameters: the saturation kink as a curve, folds, parameter maps.

use cellad::cell::{solve, SolverSettings, Unknowns};
use cellad::model::ParamName;
use cellad::output;
use cellad::results::{Failure, Outcome, Tracked};
use cellad::run::{run_scenes, Silent};
use std::path::Path;

fn unknowns(r: &cellad::results::SolutionRecord) -> Unknowns {
    let o = &r.observables;
    Unknowns {
        stretch_bottom: o.lambda_b,
        density_bottom: o.rho_b,
        height_top: o.height,
        stretch_top: o.lambda_t,
        density_top: o.rho_t,
        contact_angle: std::f64::consts::PI - o.phi_c,
        pressure_km: o.p_f * r.params.p0(),
        shielding_front: o.phi_s,
    }
}

#[test]
fn tracked_kink_equals_the_receptor_limited_density_along_zeta() {
    let scene = cellad::scene::load(Path::new("sweeps/kink-zeta.json")).unwrap();
    let r = run_scenes(std::slice::from_ref(&scene), &Silent).remove(0);
    let b = &r.branches[0];
    assert_eq!(b.outcome, Outcome::Reached);
    assert_eq!(b.track, Some(Tracked::Kink));
    assert_eq!(b.marks.len(), 4);
    for m in &b.marks {
        let kink = &m.solution;
        assert_eq!(kink.params.zeta, m.value);
        // ρ̄_B of the receptor-limited solution (ρ̄_l = ∞, here 10) at that ζ̄.
        let limited = solve(
            &kink.params.with(ParamName::RhoL, 10.0),
            &unknowns(kink),
            &SolverSettings::default(),
        )
        .unwrap();
        assert!(
            (kink.params.rho_l - limited.observables.rho_b).abs() < 1e-8,
            "zeta {}: rho_l* = {} vs rho_B = {}",
            m.value,
            kink.params.rho_l,
            limited.observables.rho_b
        );
        // The kink point's own density is ρ̄_l*: ρ̄_B = ρ̄_l.
        assert!((kink.observables.rho_b - kink.params.rho_l).abs() < 1e-10);
        assert!(kink.valid && kink.observables.residual <= 1e-10);
    }
    // At ζ̄ = 0.5 the kink is the ligand branch's: ρ̄_l* = 0.98866…
    assert!((b.marks[3].solution.params.rho_l - 0.9886604984).abs() < 1e-9);
}

#[test]
fn kink_maps_agree_with_tracked_branches_and_draw_every_cell() {
    let text = r#"{"name": "m", "params": {"gamma": 6.283185307179586e-4},
        "branches": [{"track": "kink", "param": "zeta", "from": 0.0, "to": 0.5, "marks": [0.25, 0.5]}],
        "maps": [{"name": "f", "of": "kink", "quantity": "F_ad",
                  "x": {"param": "zeta", "from": 0.0, "to": 0.5, "n": 3},
                  "y": {"param": "kappa", "from": 0.025, "to": 2.5, "n": 3, "log": true}}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    let r = run_scenes(&[scene], &Silent).remove(0);
    let map = &r.maps[0];
    assert_eq!(map.values.len(), 3);
    // Row κ̄ = 0.025 is the scene's state: its cells equal the tracked branch's marks.
    let branch = &r.branches[0];
    for (c, zeta) in [(1, 0.25), (2, 0.5)] {
        let mark = branch.marks.iter().find(|m| m.value == zeta).unwrap();
        let cell = map.values[0][c].expect("cell computed");
        assert!(
            (cell - mark.solution.observables.f_ad).abs() < 1e-9,
            "{cell} vs {}",
            mark.solution.observables.f_ad
        );
    }
    assert!(map
        .values
        .iter()
        .flatten()
        .all(|v| v.is_some_and(f64::is_finite)));
    let files = output::files(&r).unwrap();
    let svg = &files.iter().find(|(n, _)| n == "f.svg").unwrap().1;
    let doc = roxmltree::Document::parse(svg).unwrap();
    let filled = doc
        .descendants()
        .filter(|n| {
            n.tag_name().name() == "rect" && n.attribute("fill").is_some_and(|f| f != "#FFFFFF")
        })
        .count();
    assert!(
        filled >= 9 + 64,
        "{filled} filled rectangles: 9 cells and a 64-step colour bar"
    );
    let csv = &files.iter().find(|(n, _)| n == "f.csv").unwrap().1;
    assert_eq!(csv.lines().count(), 1 + 9);
    let summary = &files.iter().find(|(n, _)| n == "summary.json").unwrap().1;
    let summary: serde_json::Value = serde_json::from_str(summary).unwrap();
    assert_eq!(summary["maps"][0]["values"].as_array().unwrap().len(), 3);
}

#[test]
fn fold_tracking_on_the_cell_says_when_the_model_has_no_fold() {
    // The ligand-density branch at the original state saturates without turning: asking
    // to track its fold must fail with that reason, not with a fabricated curve.
    let text = r#"{"name": "f", "params": {"gamma": 6.283185307179586e-4, "rho_l": 0.5},
        "branches": [{"track": "fold", "fold_param": "rho_l", "fold_to": 1.5,
                      "param": "zeta", "from": 0.5, "to": 0.4}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    let r = run_scenes(&[scene], &Silent).remove(0);
    let b = &r.branches[0];
    // The message is the failure's own text: the type says it failed at the start.
    assert!(
        matches!(&b.outcome, Outcome::Failed { at: None, why: Failure::Start(why) }
            if why.contains("no fold of the branch in rho_l")),
        "{}",
        b.outcome
    );
}

#[test]
fn a_kink_at_a_short_debye_length_is_found_from_above() {
    // At K̄ = 28 (λ_D = 0.89 nm) the walk from the free sphere cannot take its first step,
    // and the kink search said there was no kink in [0, 10]. Found down from ρ̄_l = 10, it
    // lies where ρ̄_l* equals ρ̄_B, near the receptors' uniform density 1 (binding barely
    // draws them in).
    let text = r#"{"name": "k", "params": {"gamma": 6.283185307179586e-4, "kappa": 28},
        "branches": [{"track": "kink", "param": "kappa", "from": 28, "to": 26}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    let r = run_scenes(&[scene], &Silent).remove(0);
    let b = &r.branches[0];
    assert!(matches!(b.outcome, Outcome::Reached), "{}", b.outcome);
    for p in &b.points {
        let (rho_l, rho_b) = (p.params.rho_l, p.observables.rho_b);
        assert!((rho_l - rho_b).abs() <= 1e-10, "{rho_l} against {rho_b}");
        assert!((0.99..1.01).contains(&rho_l) && p.observables.f_ad > 0.0);
    }
}

#[test]
fn tracking_scenes_are_validated() {
    let bad = [
        (
            r#"{"name": "x", "branches": [{"track": "kink", "param": "rho_l", "from": 0, "to": 1}]}"#,
            "rho_l free",
        ),
        (
            r#"{"name": "x", "branches": [{"track": "fold", "param": "zeta", "from": 0, "to": 0.5}]}"#,
            "needs fold_param",
        ),
        (
            r#"{"name": "x", "branches": [{"param": "zeta", "from": 0, "to": 0.5, "fold_to": 1}]}"#,
            "go with",
        ),
        (
            r#"{"name": "x", "branches": [{"track": "hopf", "param": "zeta", "from": 0, "to": 0.5}]}"#,
            "unknown variant",
        ),
        (
            r#"{"name": "x", "branches": [], "maps": [{"name": "m", "of": "kink", "quantity": "F_ad",
            "x": {"param": "zeta", "from": 0, "to": 0.5, "n": 1}, "y": {"param": "kappa", "from": 1, "to": 2, "n": 2}}]}"#,
            "maps[0].x.n",
        ),
        (
            r#"{"name": "x", "branches": [], "maps": [{"name": "m", "of": "solution", "quantity": "rho_l",
            "x": {"param": "zeta", "from": 0, "to": 0.5, "n": 2}, "y": {"param": "kappa", "from": 1, "to": 2, "n": 2}}]}"#,
            "maps[0].quantity",
        ),
        (
            r#"{"name": "x", "branches": [], "maps": [{"name": "m", "of": "kink", "quantity": "F_ad",
            "x": {"param": "zeta", "from": 0, "to": 0.5, "n": 2}, "y": {"param": "zeta", "from": 0, "to": 0.2, "n": 2}}]}"#,
            "maps[0].y.param",
        ),
    ];
    for (text, expect) in bad {
        let err = cellad::scene::parse(text, "t").unwrap_err();
        assert!(err.to_string().contains(expect), "{text}: {err}");
    }
}

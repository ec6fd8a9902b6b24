//! Bending stiffness (MODEL.md §11): the shape equation, the pole series, the force
//! carried along the profile, the global force balance, the limit κ̄_b → 0 and its
//! rates, the monotone response, the Jacobian, and the command line.

use crate::common::run;
use cellad::cell::bending::{
    solve_from_fluid, solve_problem, BendingProblem, BendingSolution, Layout,
};
use cellad::cell::{Solution, SolverSettings};
use cellad::model::bending::{bidx, BendingMembrane, BENDING_DIM};
use cellad::model::binding::Supply;
use cellad::model::{ParamName, Params};
use cellad::numerics::newton::SquareSystem;
use nalgebra::DVector;
use std::f64::consts::PI;
use std::sync::OnceLock;

const TOL: f64 = 1e-10;

/// The fluid solution at the original state (ρ̄_l = 1), solved once.
fn fluid() -> &'static Solution {
    static FLUID: OnceLock<Solution> = OnceLock::new();
    FLUID.get_or_init(|| {
        cellad::run::reach::solve_reaching(&Params::default(), &SolverSettings::default())
            .unwrap()
            .0
    })
}

fn bending(kappa_b: f64) -> BendingSolution {
    solve_from_fluid(fluid(), kappa_b, TOL).unwrap_or_else(|e| panic!("kappa_b = {kappa_b}: {e}"))
}

/// The inflated sphere (ū = ½ sin φ, λ = r̄₀/2, τ = φ, C = 4, G = 0, p̄_f = 1) makes every
/// rate its own derivative, for every κ̄_b: the bending term vanishes on a sphere, and
/// σ̄ C = r̄₀ P0 is the Laplace law.
#[test]
fn the_free_sphere_solves_the_shape_equation_for_every_kappa_b() {
    let p = Params::default().with(ParamName::RhoL, 0.0);
    for kappa_b in [1e-6, 1e-3, 1.0, 1e3] {
        for shielded in [true, false] {
            let m = BendingMembrane {
                groups: p.groups(),
                kappa_b,
                pressure_km: p.p0(),
                shielded,
            };
            for phi in [0.1f64, 0.7, 1.5, 2.4, 3.0] {
                let mut y = [0.0; BENDING_DIM];
                y[bidx::RADIUS] = 0.5 * phi.sin();
                y[bidx::HEIGHT] = 0.5 * (1.0 + phi.cos());
                y[bidx::STRETCH] = 0.5 * p.r0;
                y[bidx::ANGLE] = phi;
                y[bidx::DENSITY] = 1.0;
                y[bidx::CURVATURE] = 4.0;
                // min(ρ̄, ρ̄_l) = 0: the ligand-limited side.
                let d = m.rates(Supply::at(1.0, p.rho_l), phi, &y);
                let expected = [0.5 * phi.cos(), -0.5 * phi.sin(), 0.0, 1.0, 0.0, 0.0, 0.0];
                for (k, e) in expected.iter().enumerate() {
                    // G's rate carries 1/κ̄_b times the Laplace law's rounding.
                    let slack = if k == bidx::CURVATURE_RATE {
                        1e-14 / kappa_b
                    } else {
                        1e-14
                    };
                    assert!(
                        (d[k] - e).abs() <= slack.max(1e-14),
                        "kappa_b = {kappa_b}, phi = {phi}, state {k}: {} against {e}",
                        d[k]
                    );
                }
            }
        }
    }
}

/// Every solution meets the global force balance of §7 with the line reaction in F̄_ad,
/// to solver precision, and its other identities; the edge is C² (C = 0 there) with a
/// line reaction that pushes (q̄ > 0), and the tension is uniform.
#[test]
fn force_balance_and_identities_hold_with_the_line_reaction() {
    for kappa_b in [1e-4, 1.3e-3, 1e-2] {
        let s = bending(kappa_b);
        let o = &s.observables;
        // Relative to 1 + |F̄_ad·P0|, in the finite units of F̄_ad·P0.
        let balance = o.force_balance_error * s.params.p0() / (1.0 + o.f_ad_km.abs());
        assert!(balance < 1e-10, "{kappa_b}: {o:?}");
        assert!(o.residual <= TOL, "{kappa_b}: {o:?}");
        assert!(o.volume_error < 1e-12 && o.receptor_error < 1e-12, "{o:?}");
        let edge_reaction = s.terms().edge_reaction;
        assert!(edge_reaction > 0.0, "{o:?}");
        // Without the line reaction F̄_ad would miss the balance by its whole share.
        let share = 2.0 * PI * o.u_c * edge_reaction / (s.params.r0 * s.params.p0());
        assert!(share > 1e3 * o.force_balance_error, "{share}");
        let rows = s.profile(TOL).unwrap();
        let edge = rows.last().unwrap();
        assert!(
            (edge.membrane.phi - o.phi_c).abs() < 1e-14 && edge.curvature.abs() < 1e-9,
            "{edge:?}"
        );
        let (lo, hi) = rows.iter().fold((f64::MAX, f64::MIN), |(lo, hi), r| {
            (lo.min(r.tension), hi.max(r.tension))
        });
        assert!(hi - lo < 1e-9, "tension spread {}", hi - lo);
        assert!(
            s.violations(&rows, TOL).is_empty(),
            "{:?}",
            s.violations(&rows, TOL)
        );
    }
}

/// The vertical force carried across every parallel circle, computed from the local
/// state (N_s, G), equals the load above it (the pressure on the disc less the binding
/// force), along the whole profile.
#[test]
fn the_force_carried_across_every_parallel_circle_matches_its_load() {
    for kappa_b in [1e-4, 1e-2] {
        let rows = bending(kappa_b).profile(TOL).unwrap();
        let scale = rows
            .iter()
            .map(|r| r.carried_load.abs())
            .fold(0.0, f64::max);
        for r in &rows {
            assert!(
                (r.carried_force - r.carried_load).abs() <= 1e-9 * scale,
                "kappa_b = {kappa_b} at phi = {}: {} against {}",
                r.membrane.phi,
                r.carried_force,
                r.carried_load
            );
        }
        assert!(rows.len() > 50);
    }
}

/// The top pole's series start does not limit the accuracy: moved threefold either way
/// (its first neglected term changing by 3⁶), the solution stays where it was to the
/// tolerance.
#[test]
fn moving_the_series_start_does_not_move_the_solution() {
    let s = bending(1.3e-3);
    for factor in [1.0 / 3.0, 3.0] {
        let layout = Layout {
            start: s.layout.start * factor,
            ..s.layout
        };
        let problem = BendingProblem::new(
            s.params,
            s.kappa_b,
            0.0,
            layout,
            s.terms().boundary_layer,
            TOL,
        );
        // At the old solution the residual is already within the tolerance.
        assert!(problem.adapt(&s.unknowns).unwrap().amax() < 10.0 * TOL);
        let (x, r, _) = solve_problem(&problem, s.unknowns.clone(), TOL).unwrap();
        assert!(r.residual.amax() <= TOL);
        let moved = (&x - &s.unknowns).amax();
        assert!(
            moved < 1e-9,
            "factor {factor}: the unknowns moved by {moved}"
        );
    }
}

/// As κ̄_b → 0 every observable tends to the fluid model's: F̄_ad and p̄_f at O(κ̄_b), the
/// contact radius at O(√κ̄_b) (ū_c ≈ ū_c⁰ − ℓ), the line reaction as √κ̄_b, and h̄_T
/// faster than MODEL.md §11 says. The rates are measured between κ̄_b = 1e-5 and 1e-4.
#[test]
fn the_fluid_model_is_the_limit_at_the_predicted_rates() {
    let f = &fluid().observables;
    let (a, b) = (bending(1e-5), bending(1e-4));
    let order = |fa: f64, fb: f64| (fb.abs() / fa.abs()).log10();
    let (oa, ob) = (&a.observables, &b.observables);
    let rates = [
        ("F_ad", order(oa.f_ad - f.f_ad, ob.f_ad - f.f_ad), 1.0),
        ("p_f", order(oa.p_f - f.p_f, ob.p_f - f.p_f), 1.0),
        ("u_c", order(oa.u_c - f.u_c, ob.u_c - f.u_c), 0.5),
        (
            "edge_reaction",
            order(a.terms().edge_reaction, b.terms().edge_reaction),
            0.5,
        ),
    ];
    for (name, measured, predicted) in rates {
        assert!(
            (measured - predicted).abs() < 0.1,
            "{name}: order {measured}, predicted {predicted}"
        );
    }
    // h̄_T moves at a higher order than MODEL.md §11 predicts (O(κ̄_b)): by 3.5e-6 at
    // 1e-5 and 2.6e-4 at 1e-4, local order 1.9 (2.6 between 3e-6 and 1e-5): an O(κ̄_b)
    // term, if any, is far smaller than the next (see docs/numerics.md).
    let h = order(oa.height - f.height, ob.height - f.height);
    assert!((1.5..3.0).contains(&h), "height: order {h}");
    // The contact shrinks by the layer's width.
    for s in [&a, &b] {
        let shrink = f.u_c - s.observables.u_c;
        let layer = s.terms().boundary_layer;
        assert!(
            (shrink / layer - 1.0).abs() < 0.1,
            "{shrink} against {layer}"
        );
    }
}

/// A stiffer membrane deforms less at the original state: from κ̄_b = 1e-5 on, h̄_T rises
/// towards 1 and ū_c and F̄_ad fall, monotonically. (Below κ̄_b = 2e-6 h̄_T first dips
/// below the fluid value, by less than 1e-7; at strong binding bending raises F̄_ad: see
/// docs/numerics.md.)
#[test]
fn a_stiffer_membrane_deforms_less() {
    let f = &fluid().observables;
    let mut last = (f.height, f.u_c, f.f_ad);
    for kappa_b in [1e-5, 1e-4, 1e-3, 3e-3, 1e-2] {
        let o = bending(kappa_b).observables;
        assert!(o.height > last.0 && o.height < 1.0, "{kappa_b}: {o:?}");
        assert!(o.u_c < last.1 && o.f_ad < last.2, "{kappa_b}: {o:?}");
        last = (o.height, o.u_c, o.f_ad);
    }
}

/// The Jacobian, which integrates only the pieces each unknown moves, equals central
/// differences of the whole residual on the same frozen grids.
#[test]
fn the_jacobian_is_that_of_the_whole_residual() {
    let s = bending(1.3e-3);
    let problem = s.problem(TOL);
    let x = s.unknowns.clone() + DVector::from_fn(s.unknowns.len(), |i, _| 1e-6 * (i as f64).sin());
    problem.adapt(&x).unwrap();
    let (_, jac) = problem.jacobian(&x).unwrap();
    let n = x.len();
    let mut worst: f64 = 0.0;
    for k in 0..n {
        let h = 1e-6 * x[k].abs().max(1.0);
        let (mut up, mut down) = (x.clone(), x.clone());
        up[k] += h;
        down[k] -= h;
        let column =
            (problem.residual(&up).unwrap() - problem.residual(&down).unwrap()) / (2.0 * h);
        let scale = column.amax().max(1.0);
        worst = worst.max((jac.column(k) - &column).amax() / scale);
    }
    // A missed dependency would leave a whole column wrong (a difference of order 1);
    // forward against central differences of an ill-conditioned map agree to 1e-5.
    assert!(worst < 1e-4, "worst column differs by {worst}");
}

#[test]
fn the_command_line_solves_with_bending_beside_the_fluid_model() {
    let (code, stdout, stderr) = run(&["solve", "--json", "--set", "kappa_b=1.3e-3"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["params"]["kappa_b"], 1.3e-3);
    assert_eq!(v["valid"], true);
    let (f_ad, fluid_f_ad) = (
        v["F_ad"].as_f64().unwrap(),
        v["fluid"]["F_ad"].as_f64().unwrap(),
    );
    assert!(
        f_ad < fluid_f_ad && v["edge_reaction"].as_f64().unwrap() > 0.0,
        "{v}"
    );
    // No binding: the free sphere, exactly, for any κ̄_b.
    let (code, stdout, _) = run(&[
        "solve",
        "--json",
        "--set",
        "kappa_b=0.5",
        "--set",
        "rho_l=0",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(
        (v["F_ad"].as_f64(), v["height"].as_f64()),
        (Some(0.0), Some(1.0))
    );
    // Bad input: one line naming it, exit 2.
    let (code, _, stderr) = run(&["solve", "--set", "kappa_b=-1"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("kappa_b") && stderr.contains(">= 0"),
        "{stderr}"
    );
}

/// 20 k_BT in SI is κ̄_b = κ_b/(K_m (2r₀)²) = 1.3696e-3 at the physical state, and the
/// solve with it is the solve with that group.
#[test]
fn the_bending_modulus_in_si_is_the_group_kappa_b() {
    let (code, stdout, stderr) = run(&["solve", "--json", "--si", "bending_modulus=8.56e-20"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let kappa_b = v["groups"]["kappa_b"].as_f64().unwrap();
    assert!(
        (kappa_b - 8.56e-20 / (0.1 * 25e-9 * 25e-9)).abs() < 1e-15,
        "{kappa_b}"
    );
    assert_eq!(v["params"]["kappa_b"].as_f64(), Some(kappa_b));
    assert_eq!(v["inputs"]["bending_modulus"], 8.56e-20);
    assert!(v["edge_reaction"].as_f64().unwrap() > 0.0);
    // Without it the SI inputs and groups are as they were: no bending_modulus, no kappa_b.
    let (_, stdout, _) = run(&["groups", "--json"]);
    assert!(
        !stdout.contains("bending_modulus") && !stdout.contains("kappa_b"),
        "{stdout}"
    );
}

/// What a scene with bending may not have yet, or may not have at all, is refused with
/// exit 2 and one line naming the key, before anything is written.
#[test]
fn what_scenes_with_bending_may_not_have_is_refused_by_key() {
    let dir = std::env::temp_dir().join(format!("cellad-bending-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = r#""maps": [{"name": "m", "of": "solution", "quantity": "F_ad", "x": {"param": "rho_l", "from": 0, "to": 1, "n": 3}, "y": {"param": "kappa", "from": 0.02, "to": 0.03, "n": 3}}]"#;
    for (scene, named) in [
        (
            format!(r#"{{"name": "b", "params": {{"kappa_b": 1e-3}}, "solver": {{"method": "rk4"}}, "branches": [], {map}}}"#),
            ["solver.method", "maps[0] has bending"],
        ),
        (
            r#"{"name": "b", "branches": [], "maps": [{"name": "m", "of": "solution", "quantity": "F_ad", "x": {"param": "rho_l", "from": 0, "to": 1, "n": 3}, "y": {"param": "kappa_b", "from": 1e-4, "to": 1e-3, "n": 3}}]}"#.into(),
            ["maps[0].y.log", "logarithmic"],
        ),
        (
            r#"{"name": "b", "branches": [{"name": "k", "param": "kappa_b", "from": 1e-6, "to": 1}]}"#.into(),
            ["branches[0].log", "logarithmic"],
        ),
        (
            r#"{"name": "b", "solver": {"method": "rk4"}, "branches": [{"name": "k", "param": "kappa_b", "from": 1e-6, "to": 1, "log": true}]}"#.into(),
            ["solver.method", "adaptive"],
        ),
        (
            r#"{"name": "b", "params": {"kappa_b": 1e-3}, "branches": [{"name": "k", "param": "kappa", "from": 0.02, "to": 0.03, "track": "fold", "fold_param": "gamma", "fold_to": 1}]}"#.into(),
            ["branches[0].track", "tracked folds are not supported with bending"],
        ),
        (
            r#"{"name": "b", "branches": [{"name": "k", "param": "kappa_b", "from": 1e-3, "to": 0.1, "log": true, "track": "kink", "marks": [0]}]}"#.into(),
            ["branches[0].marks", "kappa_b = 0"],
        ),
        (
            r#"{"name": "b", "sensitivities": true, "branches": [{"name": "r", "param": "rho_l", "from": 1, "to": 2, "kappa_b": 1e-3}]}"#.into(),
            ["sensitivities", "bending"],
        ),
        (
            r#"{"name": "b", "branches": [{"name": "r", "param": "rho_l", "from": 1, "to": 2, "bending_modulus": 1e-19}]}"#.into(),
            ["branches[0].bending_modulus", "SI"],
        ),
        (
            r#"{"name": "b", "si": {}, "branches": [{"name": "r", "param": "rho_l", "from": 1e16, "to": 2e17, "kappa_b": 1e-3}]}"#.into(),
            ["branches[0].kappa_b", "bending_modulus"],
        ),
        (
            r#"{"name": "b", "branches": [{"name": "r", "param": "rho_l", "from": 1, "to": 2, "kappa_b": -1}]}"#.into(),
            ["branches[0].kappa_b = -1", "allowed range"],
        ),
        (
            r#"{"name": "b", "branches": [{"name": "r", "param": "rho_l", "from": 0, "to": 1}], "curves": ["edge_reaction"]}"#.into(),
            ["curves[0] = edge_reaction", "does not have"],
        ),
        (
            r#"{"name": "b", "branches": [], "maps": [{"name": "m", "of": "solution", "quantity": "top_curvature", "x": {"param": "rho_l", "from": 0.5, "to": 1, "n": 3}, "y": {"param": "zeta", "from": 0.1, "to": 0.5, "n": 3}}]}"#.into(),
            ["maps[0].quantity = top_curvature", "does not have"],
        ),
        (
            r#"{"name": "b", "params": {"kappa_b": 1e-3}, "branches": [{"name": "r", "param": "rho_l", "from": 0, "to": 1}]}"#.into(),
            ["branches[0].from", "free sphere"],
        ),
        (
            r#"{"name": "b", "params": {"kappa_b": 1e-3, "rho_l": 0}, "branches": [{"name": "k", "param": "kappa", "from": 0.02, "to": 1}]}"#.into(),
            ["params.rho_l", "free sphere"],
        ),
        (
            r#"{"name": "b", "branches": [{"name": "k", "param": "kappa_b", "from": 1e-3, "to": 3e-3, "log": true, "kappa_b": 5e-2}]}"#.into(),
            ["branches[0].kappa_b", "cannot also fix its own"],
        ),
        (
            r#"{"name": "b", "branches": [{"name": "r", "param": "rho_l", "from": 0.1, "to": 0.5, "companion": {"param": "kappa_b", "ratio": 0.01}}]}"#.into(),
            ["companion.param", "not supported with bending"],
        ),
        (
            r#"{"name": "b", "branches": [{"name": "k", "param": "kappa", "from": 0.025, "to": 1, "track": "fold", "fold_param": "kappa_b", "fold_to": 0.01}]}"#.into(),
            ["fold_param", "not supported with bending"],
        ),
    ] {
        let path = dir.join("b.json");
        std::fs::write(&path, &scene).unwrap();
        let out = dir.join("out");
        let o = crate::common::sweep(&path, &out).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{scene}: {stderr}");
        assert!(
            named.iter().all(|n| stderr.contains(n)) && stderr.lines().count() == 1,
            "{scene}: {stderr}"
        );
        assert!(!out.join("b").exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The adaptive method's order holds with bending: against a solve at tol 1e-12, F̄_ad's
/// error falls by at least 5 per decade of tol (measured: about 17), and stays within
/// 10 tol of it, from tol 1e-6 to 1e-10.
#[test]
fn errors_fall_with_the_tolerance_at_the_adaptive_methods_order() {
    let reference = solve_from_fluid(fluid(), 1.3e-3, 1e-12)
        .unwrap()
        .observables;
    let mut last: Option<f64> = None;
    for tol in [1e-6, 1e-7, 1e-8, 1e-9, 1e-10] {
        let o = solve_from_fluid(fluid(), 1.3e-3, tol).unwrap().observables;
        let error = (o.f_ad - reference.f_ad).abs();
        assert!(error <= 10.0 * tol, "tol {tol:e}: error {error:e}");
        if let Some(before) = last {
            assert!(
                error * 5.0 <= before,
                "tol {tol:e}: {error:e} after {before:e}"
            );
        }
        last = Some(error);
    }
}

/// A walk of `family` from `solution` (at coordinate `from`) towards `to`, with the
/// engine's default settings; the branch however it stopped.
fn walk(
    family: &cellad::cell::problem::BendingFamily,
    solution: &BendingSolution,
    from: f64,
    to: f64,
) -> cellad::numerics::continuation::Branch {
    use cellad::numerics::continuation::{continuation, ContinuationSettings, Start};
    let settings = ContinuationSettings::builder()
        .ending_at(from, to)
        .build()
        .unwrap();
    let start = Start::new(family.point(&solution.unknowns), from).towards(to);
    continuation(family, start, &settings, &mut ())
        .or_else(|e| e.into_branch())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A branch in κ̄_b (in its logarithm) at ρ̄_l = 1, walked by the pseudo-arclength engine
/// on a fixed layout: the saturation kink is crossed and located (ρ̄_B = ρ̄_l there), F̄_ad
/// falls all along, and the branch ends at the small-contact limit (ū_c = 0.1 ℓ, a
/// terminal event), short of its end.
#[test]
fn a_branch_in_kappa_b_crosses_the_kink_and_ends_at_the_small_contact_limit() {
    use cellad::cell::problem::BendingFamily;
    let s = bending(1e-3);
    let family = BendingFamily {
        sweep: cellad::cell::problem::Sweep::new(s.params, ParamName::KappaB, true),
        layout: s.layout,
        layer: s.terms().boundary_layer,
        tol: TOL,
        on_kink: false,
    };
    let b = walk(
        &family,
        &s,
        family.coordinate(1e-3),
        family.coordinate(5e-2),
    );
    let kinks: Vec<_> = b
        .events
        .iter()
        .filter(|e| {
            e.kind == cellad::numerics::continuation::EventKind::Monitor(BendingFamily::KINK)
        })
        .collect();
    assert_eq!(kinks.len(), 1, "{:?}", b.events);
    let at = family
        .solution_at(&kinks[0].point.x, kinks[0].point.p)
        .unwrap();
    assert!(
        kinks[0].converged && (at.observables.rho_b - 1.0).abs() < 1e-9,
        "{:?}",
        at.observables
    );
    assert!((8e-3..1.2e-2).contains(&at.kappa_b), "{}", at.kappa_b);
    let forces: Vec<f64> = b
        .points
        .iter()
        .map(|pt| family.solution_at(&pt.x, pt.p).unwrap().observables.f_ad)
        .collect();
    assert!(forces.windows(2).all(|w| w[1] <= w[0] + 1e-12));
    let limit = cellad::numerics::continuation::Stop::Terminal(
        cellad::numerics::continuation::EventKind::Monitor(BendingFamily::SMALL_CONTACT_LIMIT),
    );
    assert_eq!(b.stop, limit, "{}", b.stop);
    let last = b.points.last().unwrap();
    let end = family.solution_at(&last.x, last.p).unwrap();
    // Past the kink, with the contact a tenth of the boundary layer.
    let ratio = end.observables.u_c / end.terms().boundary_layer;
    assert!(
        end.kappa_b > 0.0099 && (ratio - 0.1).abs() < 1e-6,
        "{:?}",
        end.observables
    );
    let named = family.small_contact(&b).expect("the small-contact limit");
    assert!(
        (named.value - end.kappa_b).abs() < 1e-15 * end.kappa_b,
        "{named}"
    );
    assert!(named.to_string().contains("too small"));
}

/// A branch down in ρ̄_l at 20 k_BT: its kink lies where the saturated solution's ρ̄_B is
/// (ρ̄_l* = ρ̄_B at ρ̄_l = ∞, MODEL.md §7, with bending too), with its F̄_ad, and the branch
/// ends at the small-contact limit below ρ̄_l = 0.2.
#[test]
fn a_ligand_branch_with_bending_has_its_kink_at_the_saturated_density() {
    use cellad::cell::problem::BendingFamily;
    let kappa_b = 1.3696e-3;
    let saturated = {
        let params = Params::default().with(ParamName::RhoL, 2.0);
        let fluid = cellad::run::reach::solve_reaching(&params, &SolverSettings::default())
            .unwrap()
            .0;
        solve_from_fluid(&fluid, kappa_b, TOL).unwrap()
    };
    let s = saturated
        .continue_to(
            &Params {
                rho_l: 1.2,
                ..saturated.params
            },
            TOL,
        )
        .unwrap();
    let family = BendingFamily {
        sweep: cellad::cell::problem::Sweep::new(s.params, ParamName::RhoL, false),
        layout: s.layout,
        layer: s.terms().boundary_layer,
        tol: TOL,
        on_kink: false,
    };
    let b = walk(&family, &s, 1.2, 0.02);
    let kink = b
        .events
        .iter()
        .find(|e| e.kind == cellad::numerics::continuation::EventKind::Monitor(BendingFamily::KINK))
        .expect("the kink");
    let at = family.solution_at(&kink.point.x, kink.point.p).unwrap();
    let o = &saturated.observables;
    assert!(
        (kink.point.p - o.rho_b).abs() < 1e-8,
        "{} against {}",
        kink.point.p,
        o.rho_b
    );
    assert!(
        (at.observables.f_ad - o.f_ad).abs() < 1e-8,
        "{:?}",
        at.observables
    );
    let limit = cellad::numerics::continuation::Stop::Terminal(
        cellad::numerics::continuation::EventKind::Monitor(BendingFamily::SMALL_CONTACT_LIMIT),
    );
    assert_eq!(b.stop, limit, "{}", b.stop);
    let last = b.points.last().unwrap();
    assert!(last.p < 0.2, "{}", last.p);
    let named = family.small_contact(&b).expect("the small-contact limit");
    assert_eq!(named.value, last.p);
    // A branch that reached its end did not end at the small contact.
    let short = walk(&family, &s, 1.2, 0.9);
    assert!(short.stop.is_complete() && family.small_contact(&short).is_none());
}

/// Where bending is not supported yet, the command line says so by name with exit 2:
/// RK4, and a saved point that has κ̄_b; a layer too thin to resolve fails with exit 1
/// and the number of pieces it would need.
#[test]
fn what_bending_does_not_support_yet_is_refused_by_name() {
    let (code, _, stderr) = run(&["solve", "--set", "kappa_b=1e-3", "--method", "rk4"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("rk4") && stderr.contains("bending"),
        "{stderr}"
    );
    let (code, _, stderr) = run(&["solve", "--set", "kappa_b=1e-300"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("too small to resolve") && stderr.contains("e149 pieces"),
        "{stderr}"
    );
    // A summary whose point carries κ̄_b (as a later version's would).
    let text = std::fs::read_to_string("output/ligand/summary.json").unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["branches"][0]["points"][5]["params"]["kappa_b"] = serde_json::json!(1e-3);
    let path =
        std::env::temp_dir().join(format!("cellad-bending-saved-{}.json", std::process::id()));
    std::fs::write(&path, v.to_string()).unwrap();
    let file = path.to_str().unwrap();
    let (code, _, stderr) = run(&["solve", "--from", file, "--branch", "rho_l", "--point", "5"]);
    std::fs::remove_file(&path).unwrap();
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("kappa_b = 0.001") && stderr.contains("not supported yet"),
        "{stderr}"
    );
}

/// Where the homotopy at κ̄_b itself fails (γ̄ = 0.1, κ̄_b = 3e-4: it stalls), the solve
/// goes through a softer membrane and continues in κ̄_b. There, at strong binding, bending
/// raises the adhesion force above the fluid model's and widens the contact.
#[test]
fn a_failed_homotopy_is_rescued_through_a_softer_membrane() {
    use cellad::run::bending::{solve_bending, BendingOutcome};
    let p = Params {
        kappa_b: 3e-4,
        ..Params::default().with(ParamName::Gamma, 0.1)
    };
    let fluid_params = Params { kappa_b: 0.0, ..p };
    let fluid = cellad::run::reach::solve_reaching(&fluid_params, &SolverSettings::default())
        .unwrap()
        .0;
    assert!(
        solve_from_fluid(&fluid, 3e-4, TOL).is_err(),
        "the homotopy alone fails here"
    );
    let Ok(BendingOutcome::Solved { bending, fluid }) =
        solve_bending(&p, &SolverSettings::default())
    else {
        panic!("no bending solution")
    };
    let (o, f) = (&bending.observables, &fluid.observables);
    assert_eq!(bending.kappa_b, 3e-4);
    assert!(bending.estimated_error() < 1e-9, "{o:?}");
    assert!(o.f_ad > f.f_ad && o.u_c > f.u_c, "{o:?} against {f:?}");
}

/// `solve --json` with bending at the shipped scenes' state (γ̄ = 2π·1e-4), which must
/// succeed: its JSON.
fn solved_at(kappa_b: f64, rho_l: f64) -> serde_json::Value {
    solved_with(kappa_b, "rho_l", rho_l)
}

/// [`solved_at`] with the group `name` at `value` instead of ρ̄_l's.
fn solved_with(kappa_b: f64, name: &str, value: f64) -> serde_json::Value {
    let (code, stdout, stderr) = run(&[
        "solve",
        "--json",
        "--set",
        "gamma=6.283185307179586e-4",
        "--set",
        &format!("kappa_b={kappa_b}"),
        "--set",
        &format!("{name}={value}"),
    ]);
    assert_eq!(code, 0, "{stderr}");
    serde_json::from_str(&stdout).unwrap()
}

/// `sweep` of a scene's text (written to a file of a fresh directory), which must
/// succeed: its summary.json.
fn sweep_text(text: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    std::fs::write(&scene, text).unwrap();
    summary_of(&scene, &dir.path().join("out"))
}

/// `sweep` of `scene` into `out`, which must succeed: its summary.json.
fn summary_of(scene: &std::path::Path, out: &std::path::Path) -> serde_json::Value {
    let o = crate::common::sweep(scene, out).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The shipped ligand scene with bending, through the command line: the bending branch
/// crosses the kink where `solve` puts the saturated ρ̄_B, its mark agrees with `solve`
/// at the same groups, every point balances its forces with the line reaction, its mark's
/// profile carries the load it must, and it ends at the named small-contact limit
/// (ū_c = 0.1 ℓ). The fluid branch beside it keeps the fluid columns.
#[test]
fn the_ligand_scene_with_bending_crosses_the_kink_and_ends_at_the_small_contact_limit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let summary = summary_of(std::path::Path::new("sweeps/bending-ligand.json"), &out);
    let branch = &summary["branches"][1];
    assert_eq!(branch["name"], "bending");
    let solved = |rho_l: f64| solved_at(1.3696e-3, rho_l);
    // Above the kink the solution is receptor-limited: ρ̄_l* is its ρ̄_B.
    let saturated = solved(2.0)["rho_B"].as_f64().unwrap();
    let kink = branch["events"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["kind"] == "kink")
        .expect("a kink");
    let at = kink["value"].as_f64().unwrap();
    assert!((at - saturated).abs() < 1e-8, "{at} against {saturated}");
    assert!(kink["uncertainty"].as_f64().unwrap() < 1e-8, "{kink}");
    assert!(kink["slope_below"].as_f64().unwrap() > 0.1);
    assert!(kink["slope_above"].as_f64().unwrap().abs() < 1e-6, "{kink}");
    let mark = &branch["marks"][0];
    let direct = solved(1.0);
    for key in ["F_ad", "height", "u_c", "edge_reaction"] {
        let (a, b) = (mark[key].as_f64().unwrap(), direct[key].as_f64().unwrap());
        assert!((a - b).abs() < 1e-8, "{key}: {a} against {b}");
    }
    for p in branch["points"].as_array().unwrap() {
        assert_eq!(p["valid"], true, "{p}");
        assert!(p["estimated_error"].as_f64().unwrap() < 1e-9, "{p}");
    }
    let last = branch["events"].as_array().unwrap().last().unwrap();
    assert_eq!(last["kind"], "small_contact");
    let ratio = last["u_c"].as_f64().unwrap() / last["boundary_layer"].as_f64().unwrap();
    assert!((ratio - 0.1).abs() < 1e-6, "{ratio}");
    assert!(
        branch["stop"].as_str().unwrap().contains("too small"),
        "{}",
        branch["stop"]
    );
    let profile = std::fs::read_to_string(out.join("bending-mark0.csv")).unwrap();
    let header: Vec<&str> = profile.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (force, load) = (column("carried_force"), column("carried_load"));
    for line in profile.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        assert!((v[force] - v[load]).abs() < 1e-8, "{line}");
    }
    let fluid = std::fs::read_to_string(out.join("fluid.csv")).unwrap();
    let ligand = std::fs::read_to_string("output/ligand/rho_l.csv").unwrap();
    assert_eq!(fluid.lines().next(), ligand.lines().next());
    let bending = std::fs::read_to_string(out.join("bending.csv")).unwrap();
    assert!(bending
        .lines()
        .next()
        .unwrap()
        .ends_with(",valid,kappa_b,edge_reaction,edge_curvature_rate,top_curvature,bending_energy,boundary_layer"));
}

/// A branch in κ̄_b (log) through a scene: larger κ̄_b resists deformation, h̄_T rising
/// and ū_c falling monotonically along the whole branch; the kink is crossed where the
/// direct branch puts it; a mark at κ̄_b = 0 is the fluid solution.
#[test]
fn a_scene_branch_in_kappa_b_is_monotone_and_marks_the_fluid_model_at_zero() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("k.json");
    std::fs::write(&scene, r#"{"name": "k", "params": {"gamma": 6.283185307179586e-4, "rho_l": 1.0},
            "branches": [{"name": "k", "param": "kappa_b", "from": 1e-3, "to": 1.0, "log": true, "marks": [0.0, 2e-3]}],
            "curves": ["height"]}"#).unwrap();
    let summary = summary_of(&scene, &dir.path().join("out"));
    let b = &summary["branches"][0];
    let points = b["points"].as_array().unwrap();
    let series =
        |key: &str| -> Vec<f64> { points.iter().map(|p| p[key].as_f64().unwrap()).collect() };
    let (height, u_c) = (series("height"), series("u_c"));
    assert!(points.len() > 10);
    assert!(height.windows(2).all(|w| w[1] > w[0]), "{height:?}");
    assert!(u_c.windows(2).all(|w| w[1] < w[0]), "{u_c:?}");
    let kink = b["events"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["kind"] == "kink")
        .expect("the kink");
    assert!(
        (kink["value"].as_f64().unwrap() - 9.8162e-3).abs() < 1e-6,
        "{kink}"
    );
    let fluid_mark = &b["marks"][0];
    assert_eq!(fluid_mark["value"], 0.0);
    assert!(fluid_mark.get("edge_reaction").is_none());
    let fluid = fluid();
    assert!((fluid_mark["F_ad"].as_f64().unwrap() - fluid.observables.f_ad).abs() < 1e-9);
    assert!(
        b["stop"].as_str().unwrap().contains("too small"),
        "{}",
        b["stop"]
    );
}

/// The kink tracked in κ̄_b: on its curve ρ̄_l* is the solution's own ρ̄_B, at 20 k_BT it
/// lies where `solve` puts the saturated ρ̄_B, and it passes ρ̄_l* = 1 where the κ̄_b
/// branch at ρ̄_l = 1 has its kink (9.816207e-3): three computations that agree.
#[test]
fn the_kink_tracked_in_kappa_b_agrees_with_the_branches_through_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("k.json");
    std::fs::write(&scene, r#"{"name": "k", "params": {"gamma": 6.283185307179586e-4},
            "branches": [{"name": "k", "track": "kink", "param": "kappa_b", "from": 1e-3, "to": 1.0, "log": true, "marks": [1.3696e-3, 0.009816207]}],
            "curves": ["rho_l"]}"#).unwrap();
    let summary = summary_of(&scene, &dir.path().join("out"));
    let b = &summary["branches"][0];
    assert_eq!(b["track"], "kink");
    let points = b["points"].as_array().unwrap();
    for p in points {
        let (rho_l, rho_b) = (
            p["params"]["rho_l"].as_f64().unwrap(),
            p["rho_B"].as_f64().unwrap(),
        );
        assert_eq!(rho_l, rho_b, "{p}");
        assert_eq!(p["valid"], true);
    }
    let saturated = solved_at(1.3696e-3, 2.0);
    let mark = &b["marks"][0];
    let (on_curve, direct) = (
        mark["params"]["rho_l"].as_f64().unwrap(),
        saturated["rho_B"].as_f64().unwrap(),
    );
    assert!(
        (on_curve - direct).abs() < 1e-8,
        "{on_curve} against {direct}"
    );
    let f_direct = saturated["F_ad"].as_f64().unwrap();
    assert!((mark["F_ad"].as_f64().unwrap() - f_direct).abs() < 1e-8);
    // At the κ̄_b branch's kink at ρ̄_l = 1 (κ̄_b* = 0.009816207 ± 1e-9), ρ̄_l* = 1.
    let at_kink = &b["marks"][1];
    let rho = at_kink["params"]["rho_l"].as_f64().unwrap();
    assert!((rho - 1.0).abs() < 1e-7, "{rho}");
}

/// A branch whose boundary layer thins (a kink tracked in ζ̄ at 20 k_BT: ℓ falls from
/// 0.10 to 0.03 as σ̄ grows) is laid out afresh on the way and reaches its end, every
/// point valid; on one layout it stalled at the residual's floor near ζ̄ = 0.124.
#[test]
fn a_branch_whose_layer_thins_is_laid_out_afresh_and_reaches_its_end() {
    let summary = sweep_text(
        r#"{"name": "z", "params": {"gamma": 6.283185307179586e-4, "kappa_b": 1.3696e-3},
            "branches": [{"name": "z", "track": "kink", "param": "zeta", "from": 0.5, "to": 0.1}],
            "curves": ["rho_l"]}"#,
    );
    let b = &summary["branches"][0];
    assert_eq!(b["stop"], "reached");
    let points = b["points"].as_array().unwrap();
    let layer = |p: &serde_json::Value| p["boundary_layer"].as_f64().unwrap();
    let (first, last) = (&points[0], points.last().unwrap());
    assert!(
        layer(first) > 3.0 * layer(last),
        "{} to {}",
        layer(first),
        layer(last)
    );
    assert_eq!(last["params"]["zeta"], 0.1);
    for p in points {
        assert_eq!(p["valid"], true, "{p}");
        assert_eq!(p["params"]["rho_l"], p["rho_B"]);
    }
}

/// A map over ρ̄_l × κ̄_b: every value agrees with `solve` at its groups, the rows at
/// large κ̄_b stop at the small-contact limit (their values left empty beyond it), and
/// the saturation line is the kink tracked in κ̄_b.
#[test]
fn a_map_over_rho_l_and_kappa_b_agrees_with_solve_and_ends_rows_at_the_small_contact() {
    let summary = sweep_text(
        r#"{"name": "m", "params": {"gamma": 6.283185307179586e-4}, "branches": [],
            "maps": [{"name": "f", "of": "solution", "quantity": "F_ad",
              "x": {"param": "rho_l", "from": 2.0, "to": 0.2, "n": 4},
              "y": {"param": "kappa_b", "from": 1e-3, "to": 1e-2, "n": 3, "log": true}}]}"#,
    );
    let map = &summary["maps"][0];
    let xs: Vec<f64> = serde_json::from_value(map["x"]["values"].clone()).unwrap();
    let ys: Vec<f64> = serde_json::from_value(map["y"]["values"].clone()).unwrap();
    let values: Vec<Vec<Option<f64>>> = serde_json::from_value(map["values"].clone()).unwrap();
    let solve = |rho_l: f64, kappa_b: f64| solved_at(kappa_b, rho_l)["F_ad"].as_f64().unwrap();
    for (r, &y) in ys.iter().enumerate() {
        for (c, &x) in xs.iter().enumerate() {
            if let Some(v) = values[r][c] {
                let direct = solve(x, y);
                assert!(
                    (v - direct).abs() < 1e-8,
                    "({x}, {y}): {v} against {direct}"
                );
            }
        }
    }
    // At κ̄_b = 1e-2 the contact at ρ̄_l = 0.2 is far below a tenth of ℓ.
    assert!(values[2][3].is_none() && values[0].iter().all(|v| v.is_some()));
    let cut = map["rows_cut_short"].as_array().unwrap();
    assert!(cut
        .iter()
        .any(|r| r["y"] == 1e-2 && r["stop"].as_str().unwrap().contains("too small")));
    let line = map["saturation"]["points"].as_array().unwrap();
    let at = |k: f64| -> f64 {
        line.iter()
            .find(|p| p[0].as_f64().unwrap() == k)
            .map(|p| p[1].as_f64().unwrap())
            .expect("the line at a mark")
    };
    // ρ̄_l* at κ̄_b = 1e-3: 0.99229 in the README's table (from the saturated solve).
    assert!((at(1e-3) - 0.99229).abs() < 1e-5, "{}", at(1e-3));
}

/// `accuracy` with bending: RK4 on every piece converges at its order (4 in the number of
/// steps: measured 4.17) and the adaptive method's error falls with its tolerance, each
/// against a reference at tol 1e-12 whose tolerance the table names.
#[test]
fn accuracy_with_bending_measures_both_methods_orders() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("acc");
    let (code, stdout, stderr) = run(&[
        "accuracy",
        "--set",
        "gamma=6.283185307179586e-4",
        "--set",
        "kappa_b=1.3696e-3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.starts_with("reference (adaptive, tol 1e-12)"),
        "{stdout}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("accuracy.json")).unwrap()).unwrap();
    assert!(report["reference"]["edge_reaction"].as_f64().unwrap() > 0.0);
    let method = |name: &str| {
        report["methods"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["method"] == name)
            .unwrap()
            .clone()
    };
    let rk4 = method("rk4")["observed_order"].as_f64().unwrap();
    assert!((3.7..4.6).contains(&rk4), "RK4 order {rk4}");
    let adaptive = method("adaptive");
    let error_at = |tol: f64| {
        adaptive["runs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["tol"].as_f64() == Some(tol))
            .map(|r| r["error_F_ad"].as_f64().unwrap())
            .unwrap()
    };
    let decades = (error_at(1e-5) / error_at(1e-10)).log10();
    assert!(
        decades > 0.7 * 5.0,
        "{decades} decades of error over 5 of tol"
    );
}

/// A branch in h̄₀ at κ̄_b = 1e-3 reaches h̄₀ = 0.15, where `solve` has valid solutions:
/// while the nodes' G ruled the arclength norm, the engine's runaway test took G_c's
/// growth for a runaway and stopped it at h̄₀ = 0.175 (found by a review).
#[test]
fn a_branch_in_the_gap_is_not_stopped_by_the_curvature_rates_growth() {
    let summary = sweep_text(
        r#"{"name": "h", "params": {"gamma": 6.283185307179586e-4, "kappa_b": 1e-3},
            "branches": [{"name": "h", "param": "h0", "from": 0.35, "to": 0.15, "marks": [0.17]}]}"#,
    );
    let b = &summary["branches"][0];
    assert_eq!(b["stop"], "reached");
    let direct = solved_with(1e-3, "h0", 0.17);
    let mark = &b["marks"][0];
    let (a, d) = (
        mark["F_ad"].as_f64().unwrap(),
        direct["F_ad"].as_f64().unwrap(),
    );
    assert!((a - d).abs() < 1e-8 * d, "{a} against {d}");
}

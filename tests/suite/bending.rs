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
        assert!(o.force_balance_error < 1e-10, "{kappa_b}: {o:?}");
        assert!(o.residual <= TOL, "{kappa_b}: {o:?}");
        assert!(o.volume_error < 1e-12 && o.receptor_error < 1e-12, "{o:?}");
        assert!(o.edge_reaction > 0.0, "{o:?}");
        // Without the line reaction F̄_ad would miss the balance by its whole share.
        let share = 2.0 * PI * o.u_c * o.edge_reaction / (s.params.r0 * s.params.p0());
        assert!(
            share > 1e3 * o.force_balance_error * (1.0 + o.f_ad_km),
            "{share}"
        );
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
            s.observables.boundary_layer,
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
            order(oa.edge_reaction, ob.edge_reaction),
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
        let layer = s.observables.boundary_layer;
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

#[test]
fn scenes_with_bending_are_refused_by_name_until_they_are_supported() {
    let dir = std::env::temp_dir().join(format!("cellad-bending-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (scene, named) in [
        (
            r#"{"name": "b", "params": {"kappa_b": 1e-3}, "branches": [{"name": "r", "param": "rho_l", "from": 0, "to": 1}]}"#,
            "params.kappa_b",
        ),
        (
            r#"{"name": "b", "branches": [{"name": "k", "param": "kappa_b", "from": 1e-6, "to": 1}]}"#,
            "kappa_b",
        ),
        (
            r#"{"name": "b", "si": {"bending_modulus": 8.56e-20}, "branches": [{"name": "r", "param": "rho_l", "from": 0, "to": 1e17}]}"#,
            "si.bending_modulus",
        ),
        (
            r#"{"name": "b", "si": {}, "branches": [{"name": "k", "param": "bending_modulus", "from": 1e-21, "to": 1e-19}]}"#,
            "bending_modulus",
        ),
        (
            r#"{"name": "b", "branches": [{"name": "r", "param": "rho_l", "from": 0.1, "to": 0.5, "companion": {"param": "kappa_b", "ratio": 0.01}}]}"#,
            "companion.param",
        ),
        (
            r#"{"name": "b", "branches": [{"name": "k", "param": "kappa", "from": 0.025, "to": 1, "track": "fold", "fold_param": "kappa_b", "fold_to": 0.01}]}"#,
            "fold_param",
        ),
    ] {
        let path = dir.join("b.json");
        std::fs::write(&path, scene).unwrap();
        let out = dir.join("out");
        let o = crate::common::sweep(&path, &out).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains(named) && stderr.contains("not supported yet"),
            "{stderr}"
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
    let start = Start::new(solution.unknowns.clone(), from).towards(to);
    continuation(family, start, &settings, &mut ())
        .or_else(|e| e.into_branch())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A branch in κ̄_b (in its logarithm) at ρ̄_l = 1, walked by the pseudo-arclength engine
/// on a fixed layout: the saturation kink is crossed and located (ρ̄_B = ρ̄_l there), F̄_ad
/// falls all along, and the branch ends where the contact becomes too small to resolve,
/// short of its end, with the contact a hundredth of the fluid one's.
#[test]
fn a_branch_in_kappa_b_crosses_the_kink_and_ends_at_the_small_contact_limit() {
    use cellad::cell::problem::BendingFamily;
    let s = bending(1e-3);
    let family = BendingFamily {
        base: s.params,
        param: ParamName::KappaB,
        log: true,
        layout: s.layout,
        layer: s.observables.boundary_layer,
        tol: TOL,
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
    assert!(!b.stop.is_complete(), "{}", b.stop);
    let last = b.points.last().unwrap();
    let end = family.solution_at(&last.x, last.p).unwrap();
    assert!(
        end.kappa_b > 0.02 && end.observables.u_c < 5e-3,
        "{:?}",
        end.observables
    );
    let named = family.small_contact(&b).expect("the small-contact limit");
    assert!(
        (named.value - end.kappa_b).abs() < 1e-15 * end.kappa_b,
        "{named}"
    );
    assert!(named.to_string().contains("too small to resolve"));
}

/// A branch down in ρ̄_l at 20 k_BT: its kink lies where the saturated solution's ρ̄_B is
/// (ρ̄_l* = ρ̄_B at ρ̄_l = ∞, MODEL.md §7, with bending too), with its F̄_ad, and the branch
/// ends at the small-contact limit below ρ̄_l = 0.1.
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
        base: s.params,
        param: ParamName::RhoL,
        log: false,
        layout: s.layout,
        layer: s.observables.boundary_layer,
        tol: TOL,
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
    assert!(!b.stop.is_complete(), "{}", b.stop);
    let last = b.points.last().unwrap();
    assert!(last.p < 0.1, "{}", last.p);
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
    assert!(o.force_balance_error < 1e-10 && o.residual < 1e-9, "{o:?}");
    assert!(o.f_ad > f.f_ad && o.u_c > f.u_c, "{o:?} against {f:?}");
}

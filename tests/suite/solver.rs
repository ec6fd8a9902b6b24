//! The solver core against the facts of MODEL.md §7.

use cellad::cell::solve::sphere_guess;
use cellad::cell::{solve, Method, Solution, SolverSettings};
use cellad::model::{ParamName, Params};

/// Settings with Newton converged far below the discretisation error, so that
/// differences between resolutions measure the integrator alone.
fn settings(method: Method) -> SolverSettings {
    SolverSettings {
        method,
        newton: cellad::numerics::newton::NewtonSettings::builder()
            .tol(1e-13)
            .build()
            .unwrap(),
    }
}

fn solve_from_sphere(p: &Params) -> Solution {
    solve(p, &sphere_guess(p), &SolverSettings::default()).expect("converges from the sphere")
}

/// Walk one parameter geometrically from the default, reusing each solution as the next
/// guess (natural continuation through the public API).
fn reach(p: Params, name: ParamName, target: f64, steps: usize) -> Solution {
    let start = p.get(name);
    let mut s = solve_from_sphere(&p);
    for k in 1..=steps {
        let v = start * (target / start).powf(k as f64 / steps as f64);
        s = solve(&p.with(name, v), &s.unknowns, &SolverSettings::default())
            .unwrap_or_else(|e| panic!("{name} = {v}: {e}"));
    }
    s
}

fn assert_identities(s: &Solution, what: &str) {
    let o = &s.observables;
    assert!(o.residual <= 1e-10, "{what}: residual {}", o.residual);
    assert!(
        o.force_balance_error <= 1e-9,
        "{what}: force balance {}",
        o.force_balance_error
    );
    assert!(o.volume_error <= 1e-9, "{what}: volume {}", o.volume_error);
    assert!(
        o.receptor_error <= 1e-9,
        "{what}: receptors {}",
        o.receptor_error
    );
    assert!(
        o.tension_spread <= 1e-9,
        "{what}: tension not constant, spread {}",
        o.tension_spread
    );
    assert!(s.is_valid(), "{what}: {:?}", s.violations);
}

#[test]
fn free_sphere_is_reproduced_exactly() {
    for p in [
        Params::default().with(ParamName::RhoL, 0.0),
        Params::default().with(ParamName::Gamma, 0.0),
    ] {
        let s = solve_from_sphere(&p);
        let o = s.observables;
        assert_eq!(s.work.newton_iterations, 0);
        // Two closed-form caps: nothing is integrated, and nothing is counted as such.
        assert_eq!(s.work.shooting_integrations, 0);
        assert!((o.p_f - 1.0).abs() < 1e-14 && (o.height - 1.0).abs() < 1e-14);
        assert!((o.lambda_b - 1.5).abs() < 1e-15 && (o.lambda_t - 1.5).abs() < 1e-15);
        assert_eq!(o.f_ad, 0.0);
        assert!((o.phi_c - std::f64::consts::PI).abs() < 1e-15);
        // λ ≡ r0/2 along the whole profile.
        for row in s.profile().unwrap() {
            assert!(
                (row.lambda - 1.5).abs() < 1e-12,
                "λ = {} at φ = {}",
                row.lambda,
                row.phi
            );
            assert!((row.rho - 1.0).abs() < 1e-15);
        }
        assert!(o.residual < 1e-14);
    }
}

#[test]
fn identities_hold_on_several_parameter_sets() {
    let base = Params::default();
    let two_pi = base.with(ParamName::Gamma, 2.0 * std::f64::consts::PI * 1e-4);
    assert_identities(&solve_from_sphere(&base), "original state");
    assert_identities(&solve_from_sphere(&two_pi), "gamma = 2 pi 1e-4");
    assert_identities(
        &solve_from_sphere(&base.with(ParamName::Kappa, 25.0)),
        "weak, K = 25",
    );
    assert_identities(
        &solve_from_sphere(&base.with(ParamName::Zeta, 0.0)),
        "zeta = 0",
    );
    assert_identities(&reach(two_pi, ParamName::H0, 0.2, 4), "h0 = 0.2");
    let strong = reach(base, ParamName::Gamma, 1e-3, 6);
    assert_identities(&strong, "strong, gamma = 1e-3");
    assert!(
        strong.observables.f_ad > 1.0,
        "strong adhesion: F_ad = {}",
        strong.observables.f_ad
    );
}

#[test]
fn sanity_value_of_the_model() {
    // MODEL.md §7's value is at the printed γ̄ = 1e-4.
    let p = Params::default()
        .with(ParamName::Gamma, 1e-4)
        .with(ParamName::RhoL, 0.5);
    let h = solve_from_sphere(&p).observables.height;
    assert!((h - 0.9762).abs() < 5e-5, "height {h}");
}

#[test]
fn rk4_converges_at_order_four() {
    for p in [
        Params::default(),
        Params::default().with(ParamName::Gamma, 2.0 * std::f64::consts::PI * 1e-4),
    ] {
        let guess = solve_from_sphere(&p).unknowns;
        let at = |n| {
            solve(&p, &guess, &settings(Method::Rk4 { steps: n }))
                .unwrap()
                .observables
        };
        let (a, b, c) = (at(100), at(200), at(400));
        for (name, f) in [
            (
                "height",
                (|o: &cellad::cell::Observables| o.height) as fn(&_) -> f64,
            ),
            ("F_ad", |o| o.f_ad),
            ("p_f", |o| o.p_f),
        ] {
            let order = ((f(&a) - f(&b)) / (f(&b) - f(&c))).abs().log2();
            assert!((order - 4.0).abs() <= 0.2, "{name}: observed order {order}");
        }
    }
}

#[test]
fn adaptive_error_falls_with_tolerance() {
    let p = Params::default().with(ParamName::Gamma, 2.0 * std::f64::consts::PI * 1e-4);
    let guess = solve_from_sphere(&p).unknowns;
    let reference = solve(&p, &guess, &settings(Method::Adaptive { tol: 1e-14 }))
        .unwrap()
        .observables;
    let mut last = f64::INFINITY;
    for tol in [1e-5, 1e-7, 1e-9, 1e-11] {
        let o = solve(&p, &guess, &settings(Method::Adaptive { tol }))
            .unwrap()
            .observables;
        let err = (o.height - reference.height)
            .abs()
            .max((o.f_ad - reference.f_ad).abs());
        assert!(
            err < last,
            "tol {tol}: error {err} did not fall below {last}"
        );
        assert!(err < 1e3 * tol, "tol {tol}: error {err}");
        last = err;
    }
}

#[test]
fn saturated_solution_does_not_depend_on_ligand_density() {
    let p = Params::default().with(ParamName::Gamma, 2.0 * std::f64::consts::PI * 1e-4);
    let at_1 = solve_from_sphere(&p);
    // ρ̄_B is the largest density; above it every receptor is matched.
    let rho_b = at_1.observables.rho_b;
    let above = [rho_b + 0.01, 1.5, 2.0].map(|rho_l| {
        solve(
            &p.with(ParamName::RhoL, rho_l),
            &at_1.unknowns,
            &SolverSettings::default(),
        )
        .unwrap()
    });
    let first = above[0].unknowns.to_array();
    for s in &above[1..] {
        assert!(s.observables.rho_b < s.params.rho_l);
        for (a, b) in first.iter().zip(s.unknowns.to_array()) {
            assert!(
                (a - b).abs() < 1e-9,
                "solution changed with rho_l: {a} vs {b}"
            );
        }
    }
    // Below saturation it does depend on ρ̄_l.
    let below = solve(
        &p.with(ParamName::RhoL, 0.5),
        &at_1.unknowns,
        &SolverSettings::default(),
    )
    .unwrap();
    assert!((below.observables.f_ad - above[0].observables.f_ad).abs() > 1e-3);
}

#[test]
fn a_solve_counts_the_work_of_the_attempts_that_failed() {
    // At h0 = 0.05 Newton does not converge from the free-sphere guess, and the solution
    // is reached by continuing rho_l from the free sphere: the failed attempt's
    // integrations are part of the solve's work.
    let p = Params::default().with(ParamName::H0, 0.05);
    let settings = SolverSettings::default();
    let failed = match solve(&p, &sphere_guess(&p), &settings) {
        Err(cellad::cell::SolveError::NotConverged {
            shooting_integrations,
            ..
        }) => shooting_integrations,
        other => panic!("expected no convergence from the guess: {other:?}"),
    };
    assert!(failed > 0);
    // The route that arrives: the walk, then the solve from its end.
    let continuation =
        cellad::run::corrector_settings(settings.method, settings.newton.tol()).unwrap();
    let continuation = continuation
        .to_builder()
        .detect_folds(false)
        .build()
        .unwrap();
    let mut walked = 0;
    let (x, _) = cellad::run::walk_from_free_sphere(
        &p,
        p.rho_l,
        settings.method,
        &continuation,
        &cellad::run::JobWatch::silent(),
        &mut walked,
    )
    .unwrap();
    let last = solve(&p, &x, &settings).unwrap().work.shooting_integrations;
    let (s, route) = cellad::run::reach::solve_reaching(&p, &settings).unwrap();
    assert_eq!(route, cellad::run::reach::Route::FromFreeSphere);
    assert_eq!(s.work.shooting_integrations, failed + walked + last);
}

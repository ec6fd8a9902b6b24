//! Tests of the shooting map and its Jacobian.

use super::jacobian::fd_step;
use super::*;
use crate::model::ParamName;
use nalgebra::DMatrix;

/// The solution at `p` from the sphere guess, and the shooting map there.
fn solved(p: Params) -> (Unknowns, Shooting<'static>) {
    let s = crate::cell::solve(
        &p,
        &crate::cell::solve::sphere_guess(&p),
        &Default::default(),
    )
    .unwrap();
    let shooting = Shooting::new(p, Method::default());
    (s.unknowns, shooting)
}

/// The ranges parse states are the ones it accepts, both ends included, and the
/// largest RK4 step count shoots (the integrator's hang guard does not cut it short,
/// though a ligand-limited solution adds a switch to its steps).
#[test]
fn method_ranges_are_honoured_at_both_ends_or_refused() {
    for steps in [Method::MIN_RK4_STEPS, Method::MAX_RK4_STEPS] {
        assert_eq!(
            Method::parse("rk4", Some(steps), None),
            Ok(Method::Rk4 { steps })
        );
    }
    for tol in [Method::MIN_TOL, Method::MAX_TOL] {
        assert_eq!(
            Method::parse("adaptive", None, Some(tol)),
            Ok(Method::Adaptive { tol })
        );
    }
    let range = "allowed range is [100, 5000]";
    for steps in [Method::MIN_RK4_STEPS - 1, Method::MAX_RK4_STEPS + 1] {
        let e = Method::parse("rk4", Some(steps), None).unwrap_err();
        assert!(e.to_string().contains(range), "{e}");
    }
    for tol in [2e-5, 1e-3, 1e-16] {
        let e = Method::parse("adaptive", None, Some(tol)).unwrap_err();
        assert!(
            e.to_string().contains("allowed range is [1e-15, 1e-5]"),
            "{e}"
        );
    }
    // Just below the kink (0.98866): ligand-limited at the contact, receptor-limited
    // before the shielding front.
    let p = Params::default().with(ParamName::RhoL, 0.988);
    let (x, _) = solved(p);
    let shooting = Shooting::new(
        p,
        Method::parse("rk4", Some(Method::MAX_RK4_STEPS), None).unwrap(),
    );
    let shot = shooting.shoot(&x, false).unwrap();
    assert!(shot.stats.switches >= 1 && shot.stats.steps > Method::MAX_RK4_STEPS);
    assert!(
        shot.residual.iter().all(|r| r.abs() < 1e-9),
        "{:?}",
        shot.residual
    );
}

/// Replaying a shot's own adaptive grid reproduces its residual to rounding, so a
/// frozen problem may take the adaptive residual at its own point, and a Jacobian
/// without a frozen grid the adaptive shot's residual as its base. (The grid is kept
/// as fractions of the interval, so replayed nodes sit a few ulps off the adaptive
/// ones: residuals built from angles of order π agree to some tens of ulps.)
#[test]
fn replaying_its_own_grid_reproduces_an_adaptive_shot() {
    let p = Params::default().with(ParamName::Gamma, 2.0 * PI * 1e-4);
    for rho_l in [0.3, 1.0, 2.0] {
        let (x, shooting) = solved(p.with(ParamName::RhoL, rho_l));
        let adaptive = shooting.shoot(&x, false).unwrap();
        let replayed = shooting
            .shoot_with(&x, Discretisation::Replay(&adaptive.grid), false)
            .unwrap();
        for i in 0..UNKNOWNS {
            let d = (adaptive.residual[i] - replayed.residual[i]).abs();
            assert!(d < 1e-13, "rho_l = {rho_l}, residual {i} differs by {d:e}");
        }
    }
}

/// The columns that integrate nothing (the cap's unknowns against the base's bottom
/// end, φ_s by the bottom state's rate at the end) against forward differences of
/// whole shots replaying the same grid: they agree to the differences' own rounding.
#[test]
fn the_columns_that_skip_the_integration_match_whole_shots() {
    let (x, shooting) = solved(
        Params::default()
            .with(ParamName::Gamma, 2.0 * PI * 1e-4)
            .with(ParamName::RhoL, 0.5),
    );
    let base = shooting
        .shoot_with(&x, Discretisation::Integrated, false)
        .unwrap();
    let jac = shooting
        .jacobian_adapted(&x, &[], &base.grid, &base.end())
        .unwrap();
    let free = (0..UNKNOWNS).filter(|j| !INTEGRATED_UNKNOWNS.contains(j));
    columns_match_replayed_shots(&shooting, &x, &base, &jac, free);
}

/// At the free sphere the Jacobian integrates its parameter column alone: the bottom
/// columns difference closed-form caps (a point contact without binding is one for
/// any λ_B, ρ̄_B and pressure), the δ column is zero, and the columns agree with
/// forward differences of integrated shots on the base's grid.
#[test]
fn at_the_free_sphere_the_jacobian_integrates_only_its_parameter_column() {
    let p = Params::default()
        .with(ParamName::Gamma, 2.0 * PI * 1e-4)
        .with(ParamName::RhoL, 0.0);
    let x = Unknowns::free_sphere(&p);
    let path = |q: f64| p.with(ParamName::RhoL, q);
    // Integrations measured where they are made, by a tally: the free sphere's shot
    // integrates nothing (two closed-form caps), and its Jacobian its integrated base
    // and the parameter's column alone.
    let measured = |p: Params, x: &Unknowns, jacobian: bool| {
        let tally = Tally::new();
        let shooting = Shooting::counted(p, Method::default(), &tally);
        if jacobian {
            let path = |q: f64| p.with(ParamName::RhoL, q);
            shooting.jacobian(x, &[(p.rho_l, &path)]).unwrap();
        } else {
            shooting.shoot(x, false).unwrap();
        }
        tally.integrations()
    };
    assert_eq!(measured(p, &x, false), 0);
    assert_eq!(measured(p, &x, true), 1 + 1);
    // With a contact every integrated column integrates; a point contact with binding
    // skips its zero δ column only.
    let (bound, bound_shooting) = solved(p.with(ParamName::RhoL, 0.5));
    assert_eq!(measured(bound_shooting.params, &bound, false), 1);
    assert_eq!(measured(bound_shooting.params, &bound, true), 1 + 5);
    let point = Unknowns::free_sphere(&bound_shooting.params);
    assert_eq!(measured(bound_shooting.params, &point, true), 1 + 4);
    // The exact Jacobian integrates once with sensitivities (two paths a pass), counted
    // apart from the plain integrations: none at a contact, one at the free sphere (its
    // base shot: the columns differentiate the closed-form caps and one integration).
    let exact = |p: Params, x: &Unknowns, paths: usize| {
        let tally = Tally::new();
        let shooting = Shooting::counted(p, Method::default(), &tally);
        let path = |q: f64| p.with(ParamName::RhoL, q);
        let all: Vec<ParamPath<'_>> = (0..paths).map(|_| (p.rho_l, &path as _)).collect();
        shooting.exact_jacobian_on(x, &all, None).unwrap();
        (tally.integrations(), tally.sensitivity_integrations())
    };
    assert_eq!(exact(bound_shooting.params, &bound, 1), (0, 1));
    assert_eq!(exact(bound_shooting.params, &bound, 3), (0, 2));
    assert_eq!(exact(p, &x, 1), (0, 1));
    let shooting = Shooting::new(p, Method::default());
    let (base, jac) = shooting.jacobian(&x, &[(0.0, &path)]).unwrap();
    assert!(jac
        .column(Unknowns::CONTACT_ANGLE)
        .iter()
        .all(|&v| v == 0.0));
    let bottom = [
        Unknowns::STRETCH_BOTTOM,
        Unknowns::DENSITY_BOTTOM,
        Unknowns::PRESSURE_KM,
    ];
    columns_match_replayed_shots(&shooting, &x, &base, &jac, bottom.into_iter());
}

/// Each of `columns` of `jac` at `x` against forward differences of whole shots
/// replaying `base`'s grid: they agree to the differences' own rounding.
fn columns_match_replayed_shots(
    shooting: &Shooting,
    x: &Unknowns,
    base: &Shot,
    jac: &DMatrix<f64>,
    columns: impl Iterator<Item = usize>,
) {
    let xa = x.to_array();
    for j in columns {
        let step = fd_step(xa[j]);
        let mut moved = xa;
        moved[j] += step;
        let shot = shooting
            .shoot_with(
                &Unknowns::from_slice(&moved),
                Discretisation::Replay(&base.grid),
                false,
            )
            .unwrap();
        let scale = (0..UNKNOWNS)
            .map(|i| jac[(i, j)].abs())
            .fold(1e-3, f64::max);
        for i in 0..UNKNOWNS {
            let whole = (shot.residual[i] - base.residual[i]) / step;
            assert!(
                (whole - jac[(i, j)]).abs() < 1e-6 * scale,
                "J[{i},{j}]: {} from the Jacobian, {whole} from whole shots",
                jac[(i, j)]
            );
        }
    }
}

/// The forward-difference Jacobian on the replayed grid against central differences
/// with a larger step on independently adapted grids (tight tolerance): they agree to
/// the forward difference's O(√ε) accuracy, column by column.
#[test]
fn replayed_forward_jacobian_matches_central_differences() {
    let p = Params::default().with(ParamName::Gamma, 2.0 * PI * 1e-4);
    let s = crate::cell::solve(
        &p,
        &crate::cell::solve::sphere_guess(&p),
        &Default::default(),
    )
    .unwrap();
    let x = s.unknowns;
    let shooting = Shooting::new(p, Method::Adaptive { tol: 1e-13 });
    let (_, jac) = shooting.jacobian(&x, &[]).unwrap();
    let xa = x.to_array();
    for j in 0..UNKNOWNS {
        let h = 1e-5 * xa[j].abs().max(1e-2);
        let at = |d: f64| {
            let mut xp = xa;
            xp[j] += d;
            shooting
                .shoot(&Unknowns::from_slice(&xp), false)
                .unwrap()
                .residual
        };
        let (plus, minus) = (at(h), at(-h));
        let scale = (0..UNKNOWNS)
            .map(|i| jac[(i, j)].abs())
            .fold(1e-3, f64::max);
        for i in 0..UNKNOWNS {
            let central = (plus[i] - minus[i]) / (2.0 * h);
            assert!(
                (central - jac[(i, j)]).abs() < 1e-5 * scale,
                "J[{i},{j}]: forward {} vs central {central}",
                jac[(i, j)]
            );
        }
    }
}

/// The exact Jacobian against central differences of the same discrete map (each
/// moved shot replays the base's grid as fractions, RK4 its equal steps; a switch is
/// located again), at points around solutions of every kind: receptor- and
/// ligand-limited, with the supply switching along the segment, a point contact with
/// binding (the series start), the free sphere (closed-form caps), with both methods;
/// 500 points in all, each unknown moved at random by up to 1e-3 relative. They agree to
/// 1e-7 relative (and the differences' rounding).
#[test]
fn the_exact_jacobian_is_the_derivative_of_the_discrete_map() {
    let gamma = 2.0 * PI * 1e-4;
    let base = Params::default().with(ParamName::Gamma, gamma);
    let mut rng = crate::numerics::dual::tests::Lcg(0x5eed_cafe);
    let mut states: Vec<(Params, Unknowns, &str)> = Vec::new();
    for rho_l in [0.05, 0.3, 1.0, 2.0] {
        let (x, s) = solved(base.with(ParamName::RhoL, rho_l));
        states.push((s.params, x, "solution"));
    }
    // The supply switches along the segment where ρ̄ crosses ρ̄_l there: with receptors
    // this mobile (γ₃ = 0.3) ρ̄ varies along it, and ρ̄_l is put amid its range.
    for k in 0..4 {
        let (p, x, _) = states[k];
        let mobile = p.with(ParamName::Gamma3, 0.3);
        let Ok(shot) = Shooting::new(mobile, Method::default()).shoot(&x, true) else {
            continue;
        };
        let bottom = &shot.nodes.as_ref().unwrap().1;
        let density = |n: &CellNode| n.y[idx::DENSITY];
        let lo = bottom.iter().map(density).fold(f64::INFINITY, f64::min);
        let hi = bottom.iter().map(density).fold(0.0, f64::max);
        states.push((
            mobile.with(ParamName::RhoL, 0.5 * (lo + hi)),
            x,
            "switching",
        ));
    }
    let point = base.with(ParamName::RhoL, 0.5);
    states.push((point, Unknowns::free_sphere(&point), "point contact"));
    let free = base.with(ParamName::RhoL, 0.0);
    states.push((free, Unknowns::free_sphere(&free), "free sphere"));
    let mut switched = 0;
    let mut near_grid = 0;
    let mut checked = 0;
    for (k, (p, x0, what)) in states.iter().enumerate() {
        for method in [Method::Adaptive { tol: 1e-10 }, Method::Rk4 { steps: 400 }] {
            let shooting = Shooting::new(*p, method);
            let path = |v: f64| p.with(ParamName::RhoL, v);
            let log_path = |v: f64| p.with(ParamName::Kappa, v.exp());
            let paths: [ParamPath<'_>; 2] = [(p.rho_l, &path), (p.kappa.ln(), &log_path)];
            for trial in 0..25 {
                let mut xa = x0.to_array();
                if trial > 0 && x0.contact_angle > 0.0 {
                    for v in &mut xa {
                        *v *= 1.0 + 1e-3 * (2.0 * rng.uniform() - 1.0);
                    }
                }
                let x = Unknowns::from_slice(&xa);
                let Ok((shot, jac)) = shooting.exact_jacobian_on(&x, &paths, None) else {
                    continue;
                };
                // The values of the shot with sensitivities are the plain shot's, bit for
                // bit (the adaptive run's steps too).
                let plain = shooting
                    .shoot_with(&x, Discretisation::Integrated, false)
                    .unwrap();
                assert_eq!(
                    shot.residual, plain.residual,
                    "state {k} ({what}), {method:?}"
                );
                assert_eq!(shot.grid, plain.grid);
                switched += usize::from(shot.stats.switches > 0);
                if let (Method::Rk4 { steps }, true) = (method, shot.stats.switches > 0) {
                    // RK4's map is not differentiable where the switch crosses one of its
                    // fixed grid points (the step it splits changes): a point whose switch
                    // lies within the differences' reach of one is left out.
                    let nodes = shooting.shoot(&x, true).unwrap().nodes.unwrap().1;
                    let s = |n: &CellNode| n.t.ln();
                    let (first, last) = (s(&nodes[0]), s(nodes.last().unwrap()));
                    let at_switch = nodes.windows(2).find(|w| w[0].mode != w[1].mode).unwrap();
                    let fraction = (s(&at_switch[0]) - first) / (last - first) * steps as f64;
                    if (fraction - fraction.round()).abs() < 1e-2 {
                        near_grid += 1;
                        continue;
                    }
                }
                let grid = shot.grid.clone();
                let replay = |xm: &Unknowns, p: &Params| {
                    let s = Shooting::new(*p, method);
                    let d = match (method, s.closed_bottom(xm)) {
                        (_, true) => Discretisation::Best,
                        (Method::Adaptive { .. }, _) => Discretisation::Replay(&grid),
                        (Method::Rk4 { .. }, _) => Discretisation::Integrated,
                    };
                    s.shoot_with(xm, d, false).unwrap().residual
                };
                for j in 0..UNKNOWNS + paths.len() {
                    if j == Unknowns::CONTACT_ANGLE && x.contact_angle == 0.0 {
                        // δ² log δ: zero derivative, no central difference.
                        assert!(jac.column(j).iter().all(|&v| v == 0.0));
                        continue;
                    }
                    // The residual moved by d along column j.
                    let moved = |d: f64| {
                        if j < UNKNOWNS {
                            let mut m = xa;
                            m[j] += d;
                            replay(&Unknowns::from_slice(&m), p)
                        } else {
                            let (v, path) = paths[j - UNKNOWNS];
                            replay(&x, &path(v + d))
                        }
                    };
                    let at = if j < UNKNOWNS {
                        xa[j]
                    } else {
                        paths[j - UNKNOWNS].0
                    };
                    // Central differences at h and h/2, extrapolated (Richardson): error
                    // O(h⁴) (the tension's 1/σ̄ makes the residual's fifth derivative in
                    // λ some 1e5 times its first), rounding near 1e-11.
                    let h = 1e-4 * at.abs().max(1e-2);
                    let difference = |h: f64| {
                        let (plus, minus) = (moved(h), moved(-h));
                        std::array::from_fn::<f64, UNKNOWNS, _>(|i| {
                            (plus[i] - minus[i]) / (2.0 * h)
                        })
                    };
                    let (coarse, fine) = (difference(h), difference(0.5 * h));
                    let central: Vec<f64> = (0..UNKNOWNS)
                        .map(|i| (4.0 * fine[i] - coarse[i]) / 3.0)
                        .collect();
                    let scale = central.iter().fold(1e-6_f64, |m, v| m.max(v.abs()));
                    // The differences' own rounding: a residual rounded to about 3e-13
                    // (an integration's), divided by the step.
                    let noise = 3e-13 / h;
                    let relative = 1e-7;
                    for i in 0..UNKNOWNS {
                        assert!(
                            (central[i] - jac[(i, j)]).abs() <= relative * scale + noise,
                            "state {k} ({what}), {method:?}, trial {trial}: J[{i},{j}] = {} exact, {} central",
                            jac[(i, j)],
                            central[i]
                        );
                    }
                }
                checked += 1;
            }
        }
    }
    assert!(near_grid <= 5, "{near_grid} points left out");
    assert!(checked >= 400, "{checked} points checked");
    assert!(switched >= 20, "only {switched} shots switched supply");
}

/// Values finite, derivatives not: at the free sphere with receptors this mobile
/// (γ₃ = 1e300) the residual's derivative along ρ̄_l overflows, and the exact Jacobian says
/// so instead of handing a NaN to the linear algebra (whose SVD would never return).
#[test]
fn derivatives_that_overflow_are_refused() {
    let p = Params::default()
        .with(ParamName::Gamma, 2.0 * PI * 1e-4)
        .with(ParamName::Gamma3, 1e300)
        .with(ParamName::RhoL, 0.0);
    let x = Unknowns::free_sphere(&p);
    let shooting = Shooting::new(p, Method::default());
    let shot = shooting.shoot(&x, false).unwrap();
    assert!(shot.residual.iter().all(|r| r.is_finite()));
    let path = |v: f64| p.with(ParamName::RhoL, v);
    let e = shooting
        .exact_jacobian_on(&x, &[(0.0, &path)], None)
        .unwrap_err();
    assert_eq!(
        e,
        ShootError::Domain("derivatives of the residual not finite")
    );
}

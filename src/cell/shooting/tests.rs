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

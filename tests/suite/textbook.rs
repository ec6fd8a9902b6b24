//! The generic engine on textbook problems: Bratu's problem by finite differences and by
//! shooting, and the cusp's fold curve through the cusp. Each problem gives only its
//! residual; the Jacobian is the engine's finite-difference default.

use crate::problems::{BratuFd, BratuFdScaled, BratuShooting, Cusp, LAMBDA_C};
use cellad::numerics::bifurcation::FoldCurve;
use cellad::numerics::continuation::{
    continuation, Branch, ContinuationError, ContinuationProblem, ContinuationSettings, EventKind,
    Start, Stop,
};
use cellad::numerics::linalg::LinearSolver;
use nalgebra::DVector;

/// The branch from u = 0 at λ = 0 up to at most λ = 10, complete or not (the tests read
/// its stop).
fn from_zero(problem: &impl ContinuationProblem, settings: &ContinuationSettings) -> Branch {
    let settings = settings.to_builder().p_max(10.0).build().unwrap();
    let start = Start::new(DVector::zeros(problem.dim()), 0.0);
    continuation(problem, start, &settings, &mut ())
        .or_else(ContinuationError::into_branch)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The fold of a branch: (λ*, the state there, the points up to it).
fn fold(b: &Branch) -> (f64, DVector<f64>, usize) {
    let fold = b.folds().next().expect("a fold");
    assert!(fold.converged, "fold located and refined");
    let before = b.points.windows(2).position(|w| w[1].p < w[0].p).unwrap() + 1;
    (fold.point.p, fold.point.x.clone(), before)
}

/// Errors at resolutions doubling from one to the next fall at `order` (± `within`).
fn assert_order(errors: &[f64], order: f64, within: f64) {
    for w in errors.windows(2) {
        let observed = (w[0] / w[1]).log2();
        assert!(
            (observed - order).abs() < within,
            "order {observed:.3} from {errors:?}"
        );
    }
}

/// At N = 600 the residual's rounding floor near the fold (|F| ~ ε |u| / h², about
/// 1e-10 there) lies at the default tolerance 1e-10. Every accepted point meets the
/// tolerance it was solved to: at 1e-9 the branch goes round the fold with every point
/// within it; at the default the branch stops short near the fold and says why, with
/// every point it accepted within 1e-10.
#[test]
fn bratu_by_differences_with_600_points_accepts_only_points_that_meet_the_tolerance() {
    let problem = BratuFd { n: 600, u_max: 1.5 };
    // The sparse LU: the tolerances are the point here, not the factorisation.
    let loose = ContinuationSettings::builder()
        .newton_tol(1e-9)
        .linear_solver(LinearSolver::Sparse)
        .build()
        .unwrap();
    let b = from_zero(&problem, &loose);
    // It goes round the fold and stops on the upper branch at max u = 1.5.
    assert_eq!(b.stop, Stop::Terminal(EventKind::Monitor(0)), "{}", b.stop);
    let (lambda, u, before) = fold(&b);
    assert!(before <= 150, "{before} points up to the fold");
    // The fold of the N = 600 discretisation is within O(h²) of the continuous one (the
    // bound of N = 1000 scaled by h²; it is 5.1e-6 off).
    assert!(
        (lambda - LAMBDA_C).abs() < 3e-6 * (1000.0f64 / 600.0).powi(2),
        "λ* = {lambda}"
    );
    let r = problem.residual(&u, lambda).unwrap().amax();
    assert!(r <= 1e-9, "residual at the fold {r:e}");
    for pt in &b.points {
        assert!(problem.residual(&pt.x, pt.p).unwrap().amax() <= 1e-9);
    }
    let strict = ContinuationSettings::builder()
        .linear_solver(LinearSolver::Sparse)
        .build()
        .unwrap();
    let strict = from_zero(&problem, &strict);
    // It stops short where it cannot meet 1e-10, saying why: the floor, or steps too small
    // with increments of rounding size (the increment test no longer accepts).
    match &strict.stop {
        Stop::ResidualFloor { residual, .. } => assert!(*residual > 1e-10, "{residual:e}"),
        Stop::StepTooSmall { error, .. } => {
            assert!(error.to_string().contains("step_tol"), "{error}")
        }
        Stop::Terminal(_) => {}
        other => panic!("stopped with {other}"),
    }
    for pt in &strict.points {
        let r = problem.residual(&pt.x, pt.p).unwrap().amax();
        assert!(r <= 1e-10, "a point accepted at {r:e} above tol 1e-10");
    }
}

#[test]
fn bratu_folds_converge_to_the_continuous_fold_at_second_order_in_1_over_n() {
    let errors: Vec<f64> = [25, 50, 100, 200]
        .iter()
        .map(|&n| {
            let b = from_zero(&BratuFd { n, u_max: 1.5 }, &ContinuationSettings::default());
            (fold(&b).0 - LAMBDA_C).abs()
        })
        .collect();
    assert_order(&errors, 2.0, 0.1);
}

#[test]
fn the_residual_floor_stops_a_branch_and_is_named() {
    // At tol 1e-13 without the increment test, N = 600 cannot be solved: |F| rounds to
    // about 4e-11 (ε|u|/h² grows as N²). The branch must stop and say so, not crawl: a floor is taken for one
    // where a second solve from the same point stops at it (a single failed line search
    // may be the step's own), so after a halving or two.
    let newton = ContinuationSettings::default().newton().to_builder();
    let settings = ContinuationSettings::builder()
        .newton(newton.tol(1e-13).step_tol(0.0).build().unwrap())
        .build()
        .unwrap();
    let b = from_zero(&BratuFd { n: 600, u_max: 1.5 }, &settings);
    match b.stop {
        Stop::ResidualFloor { residual, .. } => assert!(residual > 1e-13 && residual < 1e-8),
        other => panic!("stopped with {other}"),
    }
    assert!(b.points.len() < 5, "{} points", b.points.len());
    assert!(
        b.work.rejected_steps <= 3,
        "{} rejected",
        b.work.rejected_steps
    );
}

#[test]
fn bratu_by_shooting_finds_the_fold_at_fourth_order_in_the_rk4_steps() {
    let errors: Vec<f64> = [25, 50, 100]
        .iter()
        .map(|&steps| {
            let b = from_zero(
                &BratuShooting { steps, s_max: 8.0 },
                &ContinuationSettings::default(),
            );
            (fold(&b).0 - LAMBDA_C).abs()
        })
        .collect();
    assert_order(&errors, 4.0, 0.2);
}

#[test]
fn the_cusps_fold_curve_is_tracked_through_the_cusp() {
    let cusp = Cusp { x_min: -1.0 };
    // The fold at x = 1: b = 3x² = 3, a = −2x³ = −2; tracked towards smaller b.
    let curve = FoldCurve::new(&cusp, &DVector::from_element(1, 1.0), -2.0, 3.0).unwrap();
    let start = Start::new(DVector::from_vec(vec![1.0, -2.0]), 3.0).decreasing();
    let b = continuation(&curve, start, &ContinuationSettings::default(), &mut ()).unwrap();
    assert_eq!(b.stop, Stop::Terminal(EventKind::Monitor(0)), "{}", b.stop);
    // The fold condition rests on the default central-difference Jacobian, accurate to
    // about ε^⅔ ≈ 4e-11: a is as accurate, and 4b³ − 27a² changes by 54|a| ≤ 108 per unit
    // of a.
    for pt in &b.points {
        let (x, a, b) = (pt.x[0], pt.x[1], pt.p);
        assert!(
            (4.0 * b.powi(3) - 27.0 * a * a).abs() < 108.0 * 1e-10,
            "off the curve at {pt:?}"
        );
        assert!((b - 3.0 * x * x).abs() < 1e-9);
    }
    // Through the cusp: b turns at 0 (a fold of the fold curve; b to the differenced
    // Jacobian's accuracy), x changes sign, and the curve ends at the mirror image
    // (x, a, b) = (−1, 2, 3).
    let turn = b.folds().next().expect("the cusp");
    assert!(
        turn.point.p.abs() < 1e-10 && turn.point.x[0].abs() < 1e-6,
        "{turn:?}"
    );
    let end = b.points.last().unwrap();
    assert!((end.x[0] + 1.0).abs() < 1e-9 && (end.x[1] - 2.0).abs() < 1e-8);
    assert!((end.p - 3.0).abs() < 1e-8);
}

/// The sparse LU behind the linear-solver hook walks the same branch as dense LU: Bratu
/// with N = 100 to the same fold, in the same number of points, to rounding.
#[test]
fn the_sparse_linear_solver_walks_the_dense_ones_branch() {
    let problem = BratuFd { n: 100, u_max: 1.5 };
    let dense = from_zero(&problem, &ContinuationSettings::default());
    let settings = ContinuationSettings::builder()
        .linear_solver(LinearSolver::Sparse)
        .build()
        .unwrap();
    let sparse = from_zero(&problem, &settings);
    assert_eq!(sparse.stop, dense.stop);
    assert_eq!(sparse.points.len(), dense.points.len());
    let (lambda_dense, u_dense, _) = fold(&dense);
    let (lambda_sparse, u_sparse, _) = fold(&sparse);
    assert!(
        (lambda_sparse - lambda_dense).abs() < 1e-12,
        "{lambda_sparse} vs {lambda_dense}"
    );
    // The state is fixed along the branch only as well as the tangent's λ-part vanishes
    // (the fold's refinement stops at its noise floor here): differenced tangents, good to
    // about 1e-8, place it within about that of each other, where λ, stationary at the
    // fold, agrees to 1e-12.
    let apart = (&u_sparse - &u_dense).amax();
    assert!(apart < 1e-8, "{apart:e}");
}

/// N = 1000 with the default settings and the sparse LU: in the form whose rounding floor
/// lies below the default tolerance (multiplied by h²), the branch goes round the fold
/// at the default 1e-10 and ends at the monitor, every point within tol; the fold is
/// within O(h²) of the continuous one. (In the form divided by h² an exact Newton stalls
/// at |F|∞ ≈ 1e-10 at λ = 2.585 and 4e-10 near the fold, so there the default
/// tolerance cannot be met: the N = 600 test above.)
#[test]
fn bratu_with_1000_points_goes_round_its_fold_at_the_default_tolerance() {
    let problem = BratuFdScaled {
        n: 1000,
        u_max: 6.0,
    };
    let settings = ContinuationSettings::builder()
        .linear_solver(LinearSolver::Sparse)
        .build()
        .unwrap();
    let b = from_zero(&problem, &settings);
    assert_eq!(b.stop, Stop::Terminal(EventKind::Monitor(0)), "{}", b.stop);
    // One fold, on the step that crosses it. In this scaling F_λ = h² eᵘ is small, so is
    // the tangent's λ-part near the fold, and the step over the fold's tip ends with a
    // chord tangent of the wrong sign: the fold test must not rest on it (it once located
    // this fold on the next step, at λ = 3.51340, 4e-4 below it).
    assert_eq!(b.folds().count(), 1);
    let (lambda, _, _) = fold(&b);
    let discrete = discrete_bratu_fold(1000);
    // At |F|∞ ≤ 1e-10 with F_λ = O(h²), λ at the fold is fixed to about 1e-7.
    assert!(
        (lambda - discrete).abs() < 1e-6,
        "λ* = {lambda}, {discrete}"
    );
    assert!((discrete - LAMBDA_C).abs() < 3e-6, "{discrete}");
    for pt in &b.points {
        let r = problem.residual(&pt.x, pt.p).unwrap().amax();
        assert!(r <= 1e-10, "a point accepted at {r:e}");
    }
    // The sparse LU keeps the bordered matrix's factors sparse (threshold pivoting): a
    // few factorisations per point, each O(N).
    assert!(b.work.factorisations < 3 * b.points.len() as u64);
}

/// The fold of Bratu's difference equations on `n` points, independently of the engine:
/// the recursion u_{i+1} = 2u_i − u_{i−1} − h²λ e^{u_i} from u_0 = 0, u_1 = a, with
/// λ(a) the root of u_{n+1} = 0 (bisection), maximised over a (golden section).
fn discrete_bratu_fold(n: usize) -> f64 {
    let h2 = ((n + 1) as f64).powi(-2);
    let end = |a: f64, lambda: f64| {
        let (mut before, mut u) = (0.0f64, a);
        for _ in 0..n {
            (before, u) = (u, 2.0 * u - before - h2 * lambda * u.exp());
        }
        u
    };
    let lambda_of = |a: f64| {
        let (mut lo, mut hi) = (0.5, 3.6);
        let positive_at_lo = end(a, lo) > 0.0;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if (end(a, mid) > 0.0) == positive_at_lo {
                lo = mid
            } else {
                hi = mid
            }
        }
        0.5 * (lo + hi)
    };
    let h = 1.0 / (n + 1) as f64;
    let (mut lo, mut hi) = (0.5 * h, 8.0 * h);
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let (x1, x2) = (hi - golden * (hi - lo), lo + golden * (hi - lo));
        if lambda_of(x1) > lambda_of(x2) {
            hi = x2
        } else {
            lo = x1
        }
    }
    lambda_of(0.5 * (lo + hi))
}

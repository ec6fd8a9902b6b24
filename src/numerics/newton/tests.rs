//! Newton tests.

use super::*;

/// Rosenbrock-type system x = 1, 10 (y - x²) = 0 and a curved one.
struct Curved;
impl SquareSystem for Curved {
    fn residual(&self, x: &DVector<f64>) -> Result<DVector<f64>> {
        Ok(DVector::from_vec(vec![
            1.0 - x[0],
            10.0 * (x[1] - x[0] * x[0]),
        ]))
    }
    fn jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let j = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, -20.0 * x[0], 10.0]);
        Ok((self.residual(x)?, j))
    }
}

/// x = (1, 2) by a chord: F(x) = (x0 − 1 + (x0 − 1)², x1 − 2 + (x1 − 2)²) with the
/// constant Jacobian `chord`; counts the residuals it evaluates and the points.
struct Chord {
    chord: StoredMatrix,
    points: RefCell<Vec<DVector<f64>>>,
}
impl Chord {
    fn new(chord: DMatrix<f64>) -> Self {
        Chord {
            chord: StoredMatrix::Dense(chord),
            points: RefCell::new(Vec::new()),
        }
    }
    fn exact(x: &DVector<f64>) -> DVector<f64> {
        let (a, b) = (x[0] - 1.0, x[1] - 2.0);
        DVector::from_vec(vec![a + a * a, b + b * b])
    }
}
impl SquareSystem for Chord {
    fn residual(&self, x: &DVector<f64>) -> Result<DVector<f64>> {
        self.points.borrow_mut().push(x.clone());
        Ok(Chord::exact(x))
    }
    fn jacobian(&self, _: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        unreachable!("a chord solve asks for no Jacobian")
    }
    fn frozen_jacobian(&self) -> Option<&StoredMatrix> {
        Some(&self.chord)
    }
}

/// Every residual of a solve is evaluated once: the start, each iterate; never the
/// same point twice (the start, the best point and the last iterate are compared).
#[test]
fn no_point_is_evaluated_twice() {
    let system = Chord::new(DMatrix::identity(2, 2));
    let r = solve(
        &system,
        DVector::from_vec(vec![1.1, 2.1]),
        &NewtonSettings::default(),
    );
    assert!(r.converged, "{r:?}");
    let points = system.points.borrow();
    for (i, a) in points.iter().enumerate() {
        assert!(!points[..i].contains(a), "point {i} evaluated again: {a}");
    }
    assert_eq!(r.residual_evaluations as usize, points.len());
    assert_eq!(points.len() as u64, r.iterations + 1);
}

/// A judged solve takes its last iterate on the observed contraction without
/// evaluating it; the prediction is honest (the residual there does meet the
/// tolerance) and it saves exactly that one evaluation.
#[test]
fn a_judged_solve_predicts_its_last_iterate_honestly() {
    let start = DVector::from_vec(vec![1.01, 2.01]);
    let plain_system = Chord::new(DMatrix::identity(2, 2));
    let settings = NewtonSettings::builder().tol(1e-10).build().unwrap();
    let plain = solve(&plain_system, start.clone(), &settings);
    let judged_system = Chord::new(DMatrix::identity(2, 2));
    let judged = solve(
        &judged_system,
        start,
        &settings.judged_afterwards(settings.tol()),
    );
    assert!(plain.converged && judged.converged);
    assert!(judged.predicted && !plain.predicted);
    assert_eq!(judged.residual_evaluations + 1, plain.residual_evaluations);
    assert_eq!(judged.iterations, plain.iterations);
    // The predicted point is the plain solve's last iterate, and it meets the
    // tolerance where it is finally evaluated.
    assert_eq!(judged.x, plain.x);
    let actual = Chord::exact(&judged.x).amax();
    assert!(
        actual <= settings.tol,
        "predicted point has ‖F‖ = {actual:e}"
    );
    assert!(
        judged.residual_inf >= 0.1 * actual,
        "estimate {} vs {actual}",
        judged.residual_inf
    );
}

/// A chord whose Jacobian is stale (here of the wrong sign) stops after one step
/// instead of backtracking along a useless direction.
#[test]
fn a_stale_chord_stops_at_once() {
    let system = Chord::new(-DMatrix::identity(2, 2));
    let r = solve(
        &system,
        DVector::from_vec(vec![1.1, 2.1]),
        &NewtonSettings::default(),
    );
    assert!(!r.converged);
    assert!(r.stop_reason.contains("stale"), "{}", r.stop_reason);
    assert_eq!(r.residual_evaluations, 2, "the start and one trial step");
    // A chord that contracts, but slowly (Θ ≈ 0.9), stops too.
    let slow = Chord::new(DMatrix::identity(2, 2) * 10.0);
    let r = solve(
        &slow,
        DVector::from_vec(vec![1.01, 2.01]),
        &NewtonSettings::default(),
    );
    assert!(
        !r.converged && r.stop_reason.contains("stale"),
        "{}",
        r.stop_reason
    );
    assert_eq!(r.residual_evaluations, 2);
}

#[test]
fn converges_from_afar() {
    let r = solve(
        &Curved,
        DVector::from_vec(vec![-1.2, 1.0]),
        &NewtonSettings::default(),
    );
    assert!(r.converged, "{r:?}");
    assert!((r.x[0] - 1.0).abs() < 1e-10 && (r.x[1] - 1.0).abs() < 1e-10);
}

/// A Jacobian with a NaN (a problem whose derivatives overflowed) gets no step, at once:
/// nalgebra's unbounded SVD would iterate on it for ever.
#[test]
fn a_jacobian_that_is_not_finite_gets_no_step_and_no_hang() {
    let mut j = DMatrix::<f64>::zeros(3, 3);
    j[(0, 0)] = f64::NAN;
    j[(1, 1)] = 1.0;
    let r = DVector::from_element(3, 1.0);
    let stored = StoredMatrix::Dense(j);
    assert!(newton_step(&stored, &r, &LuCache::default()).is_none());
}

//! The fold curve 4b³ = 27a² of the cusp a + b x − x³ = 0, tracked in b through the cusp
//! at a = b = 0, from the fold at x = 1, (a, b) = (−2, 3).
use cellad::numerics::bifurcation::{FoldCurve, TwoParameterProblem};
use cellad::numerics::continuation::{continuation, ContinuationSettings as Settings, Start};
use nalgebra::DVector;

struct Cusp;
impl TwoParameterProblem for Cusp {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> cellad::numerics::Result<DVector<f64>> {
        Ok(DVector::from_element(1, a + b * x[0] - x[0].powi(3)))
    }
}

fn main() {
    let (x, a, b) = (1.0, -2.0, 3.0);
    let curve = FoldCurve::new(&Cusp, &DVector::from_element(1, x), a, b).expect("a fold");
    // Unknowns (x, a), parameter b: down to the cusp, where b turns, and up its other half.
    let settings = Settings::builder().state_bound(1.5).build().unwrap();
    let start = Start::new(DVector::from_vec(vec![x, a]), b).decreasing();
    let branch = continuation(&curve, start, &settings, &mut ()).unwrap();
    let miss = |b: f64, a: f64| (4.0 * b.powi(3) - 27.0 * a.powi(2)).abs();
    let worst = branch
        .points
        .iter()
        .map(|pt| miss(pt.p, pt.x[1]))
        .fold(0.0, f64::max);
    let (cusp, n) = (
        branch.folds().next().expect("the cusp"),
        branch.points.len(),
    );
    println!(
        "{n} points, max |4b³ − 27a²| = {worst:.2e}, {}",
        branch.stop
    );
    println!("the curve turns in b at the cusp, b = {:.2e}", cusp.point.p);
}

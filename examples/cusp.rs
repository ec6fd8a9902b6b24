//! The fold curve of the cusp a + b x − x³ = 0, tracked in b through the cusp:
//! `cargo run --release --example cusp`.

mod problems;

use cellad::numerics::bifurcation::FoldCurve;
use cellad::numerics::continuation::{continuation, ContinuationSettings};
use nalgebra::DVector;
use problems::Cusp;

fn main() {
    let cusp = Cusp { x_min: -1.0 };
    // A fold at x = 1: b = 3x² = 3, a = −2x³ = −2.
    let (x, a, b) = (1.0, -2.0, 3.0);
    let curve = FoldCurve::new(&cusp, &DVector::from_element(1, x), a, b).expect("a fold");
    let settings = ContinuationSettings::default();
    let branch = continuation(
        &curve,
        DVector::from_vec(vec![x, a]),
        b,
        -1.0,
        None,
        &settings,
        &|_| {},
    )
    .expect("the curve starts");
    let worst = branch
        .points
        .iter()
        .map(|pt| (4.0 * pt.p.powi(3) - 27.0 * pt.x[1].powi(2)).abs())
        .fold(0.0, f64::max);
    println!(
        "{} points from (a, b) = ({a}, {b}) through the cusp to (a, b) = ({:.6}, {:.6}); max |4b³ − 27a²| = {worst:.2e}; {}",
        branch.points.len(),
        branch.points.last().unwrap().x[1],
        branch.points.last().unwrap().p,
        branch.stop
    );
}

//! Bratu's problem by finite differences, continued from λ = 0 round its fold with the
//! engine's default settings:
//! `cargo run --release --example bratu -- [N [TOL [U_MAX]]]`.

mod problems;

use cellad::numerics::continuation::{continuation, ContinuationSettings, EventKind};
use nalgebra::DVector;
use problems::{BratuFd, LAMBDA_C};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map_or(Ok(200), |a| a.parse())
        .expect("N: a whole number");
    let tol: f64 = std::env::args()
        .nth(2)
        .map_or(Ok(1e-10), |a| a.parse())
        .expect("tol: a number");
    let u_max: f64 = std::env::args()
        .nth(3)
        .map_or(Ok(6.0), |a| a.parse())
        .expect("u_max: a number");
    let problem = BratuFd { n, u_max };
    let settings = ContinuationSettings::builder()
        .newton_tol(tol)
        .build()
        .expect("tol: finite, > 0");
    let start = std::time::Instant::now();
    let branch = continuation(
        &problem,
        DVector::zeros(n),
        0.0,
        10.0,
        None,
        &settings,
        &|_| {},
    )
    .expect("the branch starts");
    let to_fold = branch
        .points
        .windows(2)
        .position(|w| w[1].p < w[0].p)
        .map_or(branch.points.len(), |k| k + 1);
    println!("{to_fold} points up to the fold");
    for e in branch.events.iter().filter(|e| e.kind == EventKind::Fold) {
        println!(
            "fold at lambda = {:.12} (continuous {LAMBDA_C:.12}, difference {:.3e}), max u = {:.6}, converged: {}",
            e.point.p,
            e.point.p - LAMBDA_C,
            e.point.x.max(),
            e.converged
        );
    }
    println!(
        "N = {n}: {} points, {}, {:?} ({:.2} s)",
        branch.points.len(),
        branch.stop,
        branch.work,
        start.elapsed().as_secs_f64()
    );
}

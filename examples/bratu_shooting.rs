//! Bratu's problem by shooting on the slope u'(0), continued round its fold:
//! `cargo run --release --example bratu_shooting`.

mod problems;

use cellad::numerics::continuation::{continuation, ContinuationSettings, EventKind};
use nalgebra::DVector;
use problems::{BratuShooting, LAMBDA_C};

fn main() {
    let problem = BratuShooting {
        steps: 400,
        s_max: 20.0,
    };
    let branch = continuation(
        &problem,
        DVector::zeros(1),
        0.0,
        10.0,
        None,
        &ContinuationSettings::default(),
        &|_| {},
    )
    .expect("the branch starts");
    for e in branch.events.iter().filter(|e| e.kind == EventKind::Fold) {
        println!(
            "fold at lambda = {:.12} (continuous {LAMBDA_C:.12}), u'(0) = {:.10}",
            e.point.p, e.point.x[0]
        );
    }
    println!("{} points, {}", branch.points.len(), branch.stop);
}

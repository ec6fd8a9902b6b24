use cellad::cell::shooting::*;
use cellad::model::*;
fn main() {
    let p = Params::default().with(ParamName::RhoL, 0.0);
    let x = Unknowns::free_sphere(&p);
    for m in [Method::Adaptive{tol:1e-8}, Method::Adaptive{tol:1e-10}, Method::Adaptive{tol:1e-12}, Method::Rk4{steps:50}, Method::Rk4{steps:100}] {
        let s = Shooting{params:p, method:m}.shoot_with(&x, Discretisation::Integrated, false).unwrap();
        println!("{m:?} {:?} steps {}", s.residual, s.stats.steps);
    }
}

use cellad::cell::problem::*;
use cellad::cell::*;
use cellad::model::*;
use cellad::numerics::continuation::*;
use nalgebra::DVector;
fn main() {
    let t0 = std::time::Instant::now();
    let base = Params::default().with(ParamName::Gamma, 2.0 * std::f64::consts::PI * 1e-4).with(ParamName::RhoL, 0.0);
    let fam = CellFamily::new(base, ParamName::RhoL, false, Method::default());
    let x0 = Unknowns::free_sphere(&base).to_vector();
    let mut t = DVector::zeros(9); t[5] = 1.0;
    let s = ContinuationSettings { marks: vec![0.1, 0.5, 1.0], ..Default::default() };
    let b = continuation(&fam, x0, 0.0, 2.0, Some(t), &s).unwrap();
    println!("stop {:?} points {} work {:?} {:?}", b.stop, b.points.len(), b.work, t0.elapsed());
    for pt in b.points.iter().step_by(4) { println!("p {:.6} delta {:.5} rhoB {:.6}", pt.p, pt.x[5], pt.x[1]); }
    for e in &b.events { println!("event {:?} p={:.12} rhoB={:.12}", e.kind, e.point.p, e.point.x[1]); }
    for (i, m) in &b.marks { println!("mark {i} p={}", m.p); }
    let inf = solve(&base.with(ParamName::RhoL, 10.0), &Unknowns::from_slice(b.points.last().unwrap().x.as_slice()), &Default::default()).unwrap();
    println!("rho_B receptor-limited {:.12}", inf.observables.rho_b);
}

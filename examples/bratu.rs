//! Bratu's problem u'' + λ eᵘ = 0, u(0) = u(1) = 0 by central differences, round its fold.
use cellad::numerics::continuation::{continuation, ContinuationProblem as Problem, Start};
use nalgebra::DVector;

struct Bratu(usize);
impl Problem for Bratu {
    fn dim(&self) -> usize {
        self.0
    }
    fn residual(&self, u: &DVector<f64>, l: f64) -> cellad::numerics::Result<DVector<f64>> {
        let at = |i: usize| if i == 0 || i > self.0 { 0.0 } else { u[i - 1] };
        let h2 = ((self.0 + 1) as f64).powi(-2);
        let f = |i: usize, _| (at(i) - 2.0 * at(i + 1) + at(i + 2)) / h2 + l * u[i].exp();
        Ok(DVector::from_fn(self.0, f))
    }
}

fn main() {
    let settings = cellad::numerics::continuation::ContinuationSettings::builder();
    let settings = settings.p_min(0.0).state_bound(6.0).build().unwrap();
    let start = Start::new(DVector::zeros(200), 0.0);
    let branch = continuation(&Bratu(200), start, &settings, &mut ()).unwrap();
    let fold = branch.folds().next().expect("a fold");
    println!(
        "fold at lambda = {:.10}, max u {:.6}",
        fold.point.p,
        fold.point.x.max()
    );
    println!("{} points, {}", branch.points.len(), branch.stop);
}

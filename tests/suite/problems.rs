//! Textbook problems on the generic engine (`cellad::numerics`) for the tests
//! (`textbook.rs`). Each defines only its residual: the Jacobian is the engine's
//! finite-difference default.

use cellad::numerics::bifurcation::TwoParameterProblem;
use cellad::numerics::continuation::{ContinuationProblem, Monitor};
use cellad::numerics::ode::{self, OdeSystem, Stepping};
use cellad::numerics::Result;
use nalgebra::DVector;

/// The continuous Bratu problem's fold: λ_c = 3.513830719125161.
pub const LAMBDA_C: f64 = 3.513830719125161;

/// Bratu's problem u'' + λ eᵘ = 0, u(0) = u(1) = 0, by central differences on `n`
/// interior points: (u_{i−1} − 2u_i + u_{i+1})/h² + λ e^{u_i} = 0. A terminal monitor
/// ends the upper branch where max u reaches `u_max`.
pub struct BratuFd {
    /// Interior points.
    pub n: usize,
    /// The branch ends where max u reaches this.
    pub u_max: f64,
}

/// [`BratuFd`]'s equations multiplied by h²: u_{i−1} − 2u_i + u_{i+1} + h² λ e^{u_i} = 0.
/// The same solutions, but the residual's rounding floor is about ε instead of ε/h²
/// (about 1e-10 at N = 1000, which no solver can go below): the form in which a large N
/// meets the default tolerance.
pub struct BratuFdScaled {
    /// Interior points.
    pub n: usize,
    /// The branch ends where max u reaches this.
    pub u_max: f64,
}

/// Bratu's difference equations at u: with the second difference divided by h² where
/// `divided` (the usual form), else multiplied through by h².
fn bratu_differences(u: &DVector<f64>, lambda: f64, divided: bool) -> DVector<f64> {
    let n = u.len();
    let h2 = 1.0 / ((n + 1) as f64).powi(2);
    DVector::from_fn(n, |i, _| {
        let left = if i == 0 { 0.0 } else { u[i - 1] };
        let right = if i + 1 == n { 0.0 } else { u[i + 1] };
        if divided {
            (left - 2.0 * u[i] + right) / h2 + lambda * u[i].exp()
        } else {
            left - 2.0 * u[i] + right + h2 * lambda * u[i].exp()
        }
    })
}

macro_rules! bratu_by_differences {
    ($problem:ty, $divided:expr) => {
        impl ContinuationProblem for $problem {
            fn dim(&self) -> usize {
                self.n
            }
            fn residual(&self, u: &DVector<f64>, lambda: f64) -> Result<DVector<f64>> {
                Ok(bratu_differences(u, lambda, $divided))
            }
            fn monitors(&self) -> Vec<Monitor> {
                vec![Monitor::new("max u below u_max").terminal()]
            }
            fn monitor_values(&self, u: &DVector<f64>, _lambda: f64) -> Result<Vec<f64>> {
                Ok(vec![self.u_max - u.max()])
            }
        }
    };
}
bratu_by_differences!(BratuFd, true);
bratu_by_differences!(BratuFdScaled, false);

/// y = (u, u') of Bratu's equation.
struct BratuOde(f64);

impl OdeSystem<2> for BratuOde {
    type Mode = ();
    fn rhs(&self, _: (), _t: f64, y: &[f64; 2]) -> [f64; 2] {
        [y[1], -self.0 * y[0].exp()]
    }
}

/// Bratu's problem by shooting: the unknown is the slope s = u'(0), the residual u(1) of
/// the initial value problem u(0) = 0, u'(0) = s, integrated by the engine's RK4 on
/// `steps` equal steps.
pub struct BratuShooting {
    /// RK4 steps over [0, 1].
    pub steps: usize,
    /// The branch ends where the slope reaches this.
    pub s_max: f64,
}

impl ContinuationProblem for BratuShooting {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&self, s: &DVector<f64>, lambda: f64) -> Result<DVector<f64>> {
        let stepping = Stepping::Rk4 { steps: self.steps };
        let end = ode::integrate(
            &BratuOde(lambda),
            (),
            0.0,
            [0.0, s[0]],
            1.0,
            stepping,
            false,
        )
        .map_err(|e| cellad::numerics::Error::Evaluation(e.to_string()))?
        .end;
        Ok(DVector::from_element(1, end[0]))
    }
    fn monitors(&self) -> Vec<Monitor> {
        vec![Monitor::new("u'(0) below s_max").terminal()]
    }
    fn monitor_values(&self, s: &DVector<f64>, _lambda: f64) -> Result<Vec<f64>> {
        Ok(vec![self.s_max - s[0]])
    }
}

/// The cusp normal form F(x; a, b) = a + b x − x³ with its fold curve 4b³ = 27a² and
/// the cusp at a = b = 0. Tracked in b with x and a free; a terminal monitor ends the
/// curve where x reaches `x_min`.
pub struct Cusp {
    /// The curve ends where x falls to this.
    pub x_min: f64,
}

impl TwoParameterProblem for Cusp {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> Result<DVector<f64>> {
        Ok(DVector::from_element(1, a + b * x[0] - x[0].powi(3)))
    }
    fn monitors(&self) -> Vec<Monitor> {
        vec![Monitor::new("x above x_min").terminal()]
    }
    fn monitor_values(&self, x: &DVector<f64>, _a: f64, _b: f64) -> Result<Vec<f64>> {
        Ok(vec![x[0] - self.x_min])
    }
}

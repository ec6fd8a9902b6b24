//! Forward-mode automatic differentiation: a number with its derivatives along `K`
//! directions, and the [`Scalar`] trait that lets one piece of code compute values (`f64`)
//! or values with derivatives ([`Dual`]).
//!
//! Code written once over `T: Scalar` and run with `T = Dual<K>` computes the exact
//! derivative of what it computes with `T = f64`, operation by operation: applied to the
//! Runge–Kutta steps of an integration on a fixed grid, that is the derivative of the
//! discrete map, not of the continuous flow. Branches (a pole limit, a side of min()) are
//! taken on the value, so each piece is differentiated where it holds.
//!
//! Written here rather than taken from `num-dual`, whose releases depend on nalgebra 0.32
//! (this crate uses 0.34): a second nalgebra would lengthen every build, and the model
//! needs only the dozen operations below.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number type the model's equations and the integrators are written over: `f64`
/// for values, [`Dual`] for values with derivatives. Operations with an `f64` constant
/// take it on the right (`x * 2.0`).
pub trait Scalar:
    Copy
    + Debug
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
    + Send
    + Sync
{
    /// Whether the type carries derivatives: code that must stay bit-for-bit what it was
    /// on `f64` branches on it.
    const DERIVATIVES: bool;
    /// A constant: no derivative.
    fn constant(value: f64) -> Self;
    /// The value.
    fn re(self) -> f64;
    /// sin.
    fn sin(self) -> Self;
    /// cos.
    fn cos(self) -> Self;
    /// (sin, cos).
    fn sin_cos(self) -> (Self, Self);
    /// exp.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Integer power.
    fn powi(self, n: i32) -> Self;
    /// atan2(self, x): the angle of (x, self).
    fn atan2(self, x: Self) -> Self;
    /// The number `value` with this one's derivatives: for `f64`, `value` itself.
    fn with_value(self, value: f64) -> Self;
    /// y + h Σ a_j k_j, the Runge–Kutta stage combination, in this order of operations on
    /// the values (so that values are bit for bit the `f64` ones); a type may compute its
    /// derivatives more cheaply, factored as dy + dh Σ a_j k_j + h Σ a_j dk_j.
    #[inline(always)]
    fn combine<const N: usize>(y: &[Self; N], h: Self, terms: &[(f64, &[Self; N])]) -> [Self; N] {
        let mut out = *y;
        for (a, k) in terms {
            if *a != 0.0 {
                let ha = h * *a;
                for i in 0..N {
                    out[i] += ha * k[i];
                }
            }
        }
        out
    }
    /// `c − self` for a constant c.
    fn rsub(self, c: f64) -> Self {
        -self + c
    }
    /// `c / self` for a constant c.
    fn recip_times(self, c: f64) -> Self {
        Self::constant(c) / self
    }
}

impl Scalar for f64 {
    const DERIVATIVES: bool = false;
    #[inline(always)]
    fn constant(value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn rsub(self, c: f64) -> Self {
        c - self
    }
    #[inline(always)]
    fn with_value(self, value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn recip_times(self, c: f64) -> Self {
        c / self
    }
}

/// A value with its derivatives along `K` directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<const K: usize> {
    /// The value.
    pub value: f64,
    /// Its derivatives.
    pub derivatives: [f64; K],
}

impl<const K: usize> Dual<K> {
    /// A variable: `value`, with derivative 1 along direction `direction`.
    pub fn variable(value: f64, direction: usize) -> Self {
        let mut derivatives = [0.0; K];
        derivatives[direction] = 1.0;
        Dual { value, derivatives }
    }

    /// `value` with the given derivatives.
    pub fn new(value: f64, derivatives: [f64; K]) -> Self {
        Dual { value, derivatives }
    }

    /// The chain rule: f(self) with f(value) = `value` and f'(value) = `slope`.
    #[inline(always)]
    fn chain(self, value: f64, slope: f64) -> Self {
        let mut derivatives = self.derivatives;
        for d in &mut derivatives {
            *d *= slope;
        }
        Dual { value, derivatives }
    }
}

impl<const K: usize> Add for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, b: Self) -> Self {
        self.value += b.value;
        for (d, e) in self.derivatives.iter_mut().zip(b.derivatives) {
            *d += e;
        }
        self
    }
}

impl<const K: usize> Sub for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, b: Self) -> Self {
        self.value -= b.value;
        for (d, e) in self.derivatives.iter_mut().zip(b.derivatives) {
            *d -= e;
        }
        self
    }
}

impl<const K: usize> Mul for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        let mut derivatives = [0.0; K];
        for (k, d) in derivatives.iter_mut().enumerate() {
            *d = self.derivatives[k] * b.value + self.value * b.derivatives[k];
        }
        Dual {
            value: self.value * b.value,
            derivatives,
        }
    }
}

impl<const K: usize> Div for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        let value = self.value / b.value;
        let inverse = 1.0 / b.value;
        let mut derivatives = [0.0; K];
        for (k, d) in derivatives.iter_mut().enumerate() {
            *d = (self.derivatives[k] - value * b.derivatives[k]) * inverse;
        }
        Dual { value, derivatives }
    }
}

impl<const K: usize> Neg for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.chain(-self.value, -1.0)
    }
}

impl<const K: usize> Add<f64> for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, b: f64) -> Self {
        self.value += b;
        self
    }
}

impl<const K: usize> Sub<f64> for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, b: f64) -> Self {
        self.value -= b;
        self
    }
}

impl<const K: usize> Mul<f64> for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: f64) -> Self {
        self.chain(self.value * b, b)
    }
}

impl<const K: usize> Div<f64> for Dual<K> {
    type Output = Self;
    #[inline(always)]
    fn div(self, b: f64) -> Self {
        self.chain(self.value / b, 1.0 / b)
    }
}

impl<const K: usize> AddAssign for Dual<K> {
    #[inline(always)]
    fn add_assign(&mut self, b: Self) {
        *self = *self + b;
    }
}

impl<const K: usize> SubAssign for Dual<K> {
    #[inline(always)]
    fn sub_assign(&mut self, b: Self) {
        *self = *self - b;
    }
}

impl<const K: usize> MulAssign<f64> for Dual<K> {
    #[inline(always)]
    fn mul_assign(&mut self, b: f64) {
        *self = *self * b;
    }
}

impl<const K: usize> Scalar for Dual<K> {
    const DERIVATIVES: bool = true;
    #[inline(always)]
    fn combine<const N: usize>(y: &[Self; N], h: Self, terms: &[(f64, &[Self; N])]) -> [Self; N] {
        let mut out = *y;
        for i in 0..N {
            // The value as f64 computes it; the derivatives factored.
            let mut value = y[i].value;
            let mut sum = 0.0;
            let mut derivatives = [0.0; K];
            for (a, k) in terms {
                if *a != 0.0 {
                    value += (h.value * *a) * k[i].value;
                    sum += *a * k[i].value;
                    for (d, e) in derivatives.iter_mut().zip(k[i].derivatives) {
                        *d += *a * e;
                    }
                }
            }
            for (k, d) in derivatives.iter_mut().enumerate() {
                *d = y[i].derivatives[k] + h.derivatives[k] * sum + h.value * *d;
            }
            out[i] = Dual { value, derivatives };
        }
        out
    }
    #[inline(always)]
    fn constant(value: f64) -> Self {
        Dual {
            value,
            derivatives: [0.0; K],
        }
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self.value
    }
    #[inline(always)]
    fn sin(self) -> Self {
        let (s, c) = self.value.sin_cos();
        self.chain(s, c)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        let (s, c) = self.value.sin_cos();
        self.chain(c, -s)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.value.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline(always)]
    fn exp(self) -> Self {
        let e = self.value.exp();
        self.chain(e, e)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        self.chain(self.value.ln(), 1.0 / self.value)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let r = self.value.sqrt();
        self.chain(r, 0.5 / r)
    }
    #[inline(always)]
    fn powi(self, n: i32) -> Self {
        // The value as f64's powi computes it: dual values equal the plain ones.
        self.chain(self.value.powi(n), n as f64 * self.value.powi(n - 1))
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy − y dx) / (x² + y²).
        let (y, xv) = (self.value, x.value);
        let r2 = 1.0 / (xv * xv + y * y);
        let mut derivatives = [0.0; K];
        for (k, d) in derivatives.iter_mut().enumerate() {
            *d = (xv * self.derivatives[k] - y * x.derivatives[k]) * r2;
        }
        Dual {
            value: y.atan2(xv),
            derivatives,
        }
    }
    #[inline(always)]
    fn with_value(self, value: f64) -> Self {
        Dual {
            value,
            derivatives: self.derivatives,
        }
    }
    #[inline(always)]
    fn rsub(self, c: f64) -> Self {
        self.chain(c - self.value, -1.0)
    }
    #[inline(always)]
    fn recip_times(self, c: f64) -> Self {
        let value = c / self.value;
        self.chain(value, -value / self.value)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A seeded linear congruential generator for the crate's randomised tests.
    pub(crate) struct Lcg(pub u64);

    impl Lcg {
        /// Uniform in [0, 1).
        pub(crate) fn uniform(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Every operation's derivative against a central difference of its value.
    #[test]
    fn each_operation_differentiates_as_a_central_difference() {
        let f = |x: Dual<2>| -> Dual<2> {
            let y = Dual::new(0.7, [0.0, 1.0]);
            let (s, c) = x.sin_cos();
            ((s * y + c / y).exp() + x.ln() * 0.3 - (x.sqrt() / 2.0).powi(3)).atan2(y + 1.5)
                + x.recip_times(2.0)
                + (x * y).rsub(1.0) * x.cos()
                - x.sin()
        };
        let x0 = 0.9;
        let at = f(Dual::variable(x0, 0));
        let plain = |x: f64, y: f64| -> f64 {
            let (s, c) = x.sin_cos();
            ((s * y + c / y).exp() + x.ln() * 0.3 - (x.sqrt() / 2.0).powi(3)).atan2(y + 1.5)
                + 2.0 / x
                + (1.0 - x * y) * x.cos()
                - x.sin()
        };
        assert_eq!(at.value, plain(x0, 0.7));
        let h = 1e-6;
        let dx = (plain(x0 + h, 0.7) - plain(x0 - h, 0.7)) / (2.0 * h);
        let dy = (plain(x0, 0.7 + h) - plain(x0, 0.7 - h)) / (2.0 * h);
        assert!(
            (at.derivatives[0] - dx).abs() < 1e-8 * dx.abs().max(1.0),
            "{at:?} {dx}"
        );
        assert!(
            (at.derivatives[1] - dy).abs() < 1e-8 * dy.abs().max(1.0),
            "{at:?} {dy}"
        );
    }
}

//! One explicit Runge–Kutta step: classical RK4, and the Dormand–Prince 5(4) pair with
//! and without its error estimate (its tableau, FSAL).

use super::{OdeSystem, Tolerances};
use crate::numerics::dual::Scalar;

/// y + h Σ a_j k_j (see [`Scalar::combine`]).
#[inline(always)]
pub(super) fn combine<const N: usize, T: Scalar>(
    y: &[T; N],
    h: T,
    terms: &[(f64, &[T; N])],
) -> [T; N] {
    T::combine(y, h, terms)
}

pub(super) fn rk4_step<const N: usize, T: Scalar, S: OdeSystem<N, T>>(
    sys: &S,
    mode: S::Mode,
    t: T,
    y: &[T; N],
    h: T,
    evals: &mut usize,
) -> [T; N] {
    let k1 = sys.rhs(mode, t, y);
    let k2 = sys.rhs(mode, t + h * 0.5, &combine(y, h, &[(0.5, &k1)]));
    let k3 = sys.rhs(mode, t + h * 0.5, &combine(y, h, &[(0.5, &k2)]));
    let k4 = sys.rhs(mode, t + h, &combine(y, h, &[(1.0, &k3)]));
    *evals += 4;
    combine(
        y,
        h,
        &[
            (1.0 / 6.0, &k1),
            (1.0 / 3.0, &k2),
            (1.0 / 3.0, &k3),
            (1.0 / 6.0, &k4),
        ],
    )
}

// Dormand–Prince 5(4) tableau.
pub(super) const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
pub(super) const A21: f64 = 0.2;
pub(super) const A3: [f64; 2] = [3.0 / 40.0, 9.0 / 40.0];
pub(super) const A4: [f64; 3] = [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0];
pub(super) const A5: [f64; 4] = [
    19372.0 / 6561.0,
    -25360.0 / 2187.0,
    64448.0 / 6561.0,
    -212.0 / 729.0,
];
pub(super) const A6: [f64; 5] = [
    9017.0 / 3168.0,
    -355.0 / 33.0,
    46732.0 / 5247.0,
    49.0 / 176.0,
    -5103.0 / 18656.0,
];
pub(super) const B: [f64; 6] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
];
pub(super) const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// The six stages of a DP5 step from `k1`; returns the fifth-order solution and stages.
#[allow(clippy::too_many_arguments)]
pub(super) fn dp5_stages<const N: usize, T: Scalar, S: OdeSystem<N, T>>(
    sys: &S,
    mode: S::Mode,
    t: T,
    y: &[T; N],
    k1: &[T; N],
    h: T,
    evals: &mut usize,
) -> ([T; N], [[T; N]; 6]) {
    let k2 = sys.rhs(mode, t + h * C[1], &combine(y, h, &[(A21, k1)]));
    let k3 = sys.rhs(
        mode,
        t + h * C[2],
        &combine(y, h, &[(A3[0], k1), (A3[1], &k2)]),
    );
    let k4 = sys.rhs(
        mode,
        t + h * C[3],
        &combine(y, h, &[(A4[0], k1), (A4[1], &k2), (A4[2], &k3)]),
    );
    let k5 = sys.rhs(
        mode,
        t + h * C[4],
        &combine(
            y,
            h,
            &[(A5[0], k1), (A5[1], &k2), (A5[2], &k3), (A5[3], &k4)],
        ),
    );
    let k6 = sys.rhs(
        mode,
        t + h,
        &combine(
            y,
            h,
            &[
                (A6[0], k1),
                (A6[1], &k2),
                (A6[2], &k3),
                (A6[3], &k4),
                (A6[4], &k5),
            ],
        ),
    );
    *evals += 5;
    let y1 = combine(
        y,
        h,
        &[
            (B[0], k1),
            (B[2], &k3),
            (B[3], &k4),
            (B[4], &k5),
            (B[5], &k6),
        ],
    );
    (y1, [*k1, k2, k3, k4, k5, k6])
}

pub(super) fn dp5_step_no_error<const N: usize, T: Scalar, S: OdeSystem<N, T>>(
    sys: &S,
    mode: S::Mode,
    t: T,
    y: &[T; N],
    h: T,
    evals: &mut usize,
) -> [T; N] {
    let k1 = sys.rhs(mode, t, y);
    *evals += 1;
    dp5_stages(sys, mode, t, y, &k1, h, evals).0
}

/// A DP5 step with its scaled RMS error estimate; also returns f(y1) (FSAL).
#[allow(clippy::too_many_arguments)]
pub(super) fn dp5_with_error<const N: usize, T: Scalar, S: OdeSystem<N, T>>(
    sys: &S,
    mode: S::Mode,
    t: T,
    y: &[T; N],
    k1: &[T; N],
    h: T,
    tol: Tolerances,
    evals: &mut usize,
) -> ([T; N], [T; N], f64) {
    let (y1, k) = dp5_stages(sys, mode, t, y, k1, h, evals);
    let k7 = sys.rhs(mode, t + h, &y1);
    *evals += 1;
    // The error estimate judges the values alone.
    let mut sum = 0.0;
    for i in 0..N {
        let e = h.re()
            * (E[0] * k[0][i].re()
                + E[2] * k[2][i].re()
                + E[3] * k[3][i].re()
                + E[4] * k[4][i].re()
                + E[5] * k[5][i].re()
                + E[6] * k7[i].re());
        let scale = tol.atol + tol.rtol * y[i].re().abs().max(y1[i].re().abs());
        sum += (e / scale).powi(2);
    }
    (y1, k7, (sum / N as f64).sqrt())
}

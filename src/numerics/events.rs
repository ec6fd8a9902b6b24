//! Root bracketing: one Illinois (modified regula falsi) iteration, used by the
//! integrators' located mode switches and by the continuation's event location.
//!
//! The iteration keeps a bracket [a, b] over which g changes sign, evaluates g at the
//! secant point (bisecting where the secant leaves the bracket), and halves the stale
//! endpoint's value when the same side moves twice (the Illinois modification, which keeps
//! convergence superlinear). The caller decides when the location is good enough, and
//! the result says how the iteration ended.

/// The state of the iteration: the bracket and the latest evaluation.
#[derive(Debug, Clone)]
pub struct Bracket<T> {
    /// Endpoint with the sign of g at the initial `a`: (s, g(s)).
    pub a: (f64, f64),
    /// Endpoint with the sign of g at the initial `b`: (s, g(s)).
    pub b: (f64, f64),
    /// Data of the latest evaluation inside the bracket (none before the first).
    pub latest: Option<Evaluated<T>>,
    /// Data at the current `a` endpoint, if it was evaluated (not the initial `a`).
    pub a_data: Option<T>,
    /// Data at the current `b` endpoint, if it was evaluated (not the initial `b`).
    pub b_data: Option<T>,
    /// Evaluations made.
    pub iterations: usize,
}

/// One evaluation: where, the value of g there, and the caller's data.
#[derive(Debug, Clone)]
pub struct Evaluated<T> {
    /// The iteration variable.
    pub s: f64,
    /// g(s).
    pub g: f64,
    /// What the evaluation produced besides g (e.g. the solution at s).
    pub data: T,
}

impl<T> Bracket<T> {
    /// Width of the bracket |b − a|.
    pub fn width(&self) -> f64 {
        (self.b.0 - self.a.0).abs()
    }
}

/// How an iteration ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Status<E> {
    /// The caller's test was met.
    Converged,
    /// The iteration limit was reached first.
    IterationLimit,
    /// An evaluation failed.
    Failed(E),
}

/// Locate a sign change of g between `a` = (s_a, g(s_a)) and `b` = (s_b, g(s_b)).
/// `eval(s)` gives g(s) with its data; `done(&bracket)` is asked before every evaluation
/// (and so sees the bracket and the latest evaluation) whether the location suffices.
pub fn illinois<T: Clone, E>(
    a: (f64, f64),
    b: (f64, f64),
    max_iterations: usize,
    mut eval: impl FnMut(f64) -> Result<(f64, T), E>,
    mut done: impl FnMut(&Bracket<T>) -> bool,
) -> (Bracket<T>, Status<E>) {
    let mut bracket = Bracket {
        a,
        b,
        latest: None,
        a_data: None,
        b_data: None,
        iterations: 0,
    };
    // A value lies on b's side when it has b's strict sign (zeros go to a); where b is
    // itself zero, on the side opposite to a.
    let on_b_side = |g: f64| match b.1 {
        v if v < 0.0 => g < 0.0,
        v if v > 0.0 => g > 0.0,
        _ if a.1 > 0.0 => g <= 0.0,
        _ => g >= 0.0,
    };
    // Which endpoint moved last: 1 for a, -1 for b.
    let mut side = 0;
    loop {
        if done(&bracket) {
            return (bracket, Status::Converged);
        }
        if bracket.iterations >= max_iterations {
            return (bracket, Status::IterationLimit);
        }
        let ((sa, fa), (sb, fb)) = (bracket.a, bracket.b);
        let mut s = sb - fb * (sb - sa) / (fb - fa);
        if !(s > sa.min(sb) && s < sa.max(sb)) {
            s = 0.5 * (sa + sb);
        }
        let (g, data) = match eval(s) {
            Ok(v) => v,
            Err(e) => return (bracket, Status::Failed(e)),
        };
        bracket.iterations += 1;
        if on_b_side(g) {
            bracket.b = (s, g);
            bracket.b_data = Some(data.clone());
            if side == -1 {
                bracket.a.1 *= 0.5;
            }
            side = -1;
        } else {
            bracket.a = (s, g);
            bracket.a_data = Some(data.clone());
            if side == 1 {
                bracket.b.1 *= 0.5;
            }
            side = 1;
        }
        bracket.latest = Some(Evaluated { s, g, data });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converges_superlinearly_on_a_convex_function() {
        // Plain regula falsi stalls on one side of x³ − 2; Illinois does not.
        let (bracket, status) = illinois(
            (0.0, -2.0),
            (2.0, 6.0),
            60,
            |s| Ok::<_, ()>((s * s * s - 2.0, ())),
            |b| b.width() < 1e-13 || b.latest.as_ref().is_some_and(|l| l.g == 0.0),
        );
        assert_eq!(status, Status::Converged);
        let root = 2f64.cbrt();
        let s = bracket.latest.unwrap().s;
        assert!((s - root).abs() < 1e-12, "{s}");
        assert!(bracket.iterations < 20, "{} iterations", bracket.iterations);
    }

    #[test]
    fn reports_the_iteration_limit_and_failures() {
        let (_, status) = illinois(
            (0.0, -1.0),
            (1.0, 1.0),
            3,
            |s| Ok::<_, ()>((s - 0.3, ())),
            |_| false,
        );
        assert_eq!(status, Status::IterationLimit);
        let (bracket, status) = illinois(
            (0.0, -1.0),
            (1.0, 1.0),
            10,
            |_| Err::<(f64, ()), _>("no value"),
            |_| false,
        );
        assert_eq!(status, Status::Failed("no value"));
        assert_eq!(bracket.iterations, 0);
    }
}

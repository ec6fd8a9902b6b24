//! The predictor: the θ-weighted metric of (x, p) space, the polynomial through the last
//! accepted points, and interpolation among the solved points near a step.

use super::branch::BranchPoint;
use crate::numerics::linalg::append;
use nalgebra::DVector;

/// The θ-weighted geometry of (x, p) space: ⟨a, b⟩ = θ aₓ·bₓ/n + (1 − θ) a_p b_p.
#[derive(Debug, Clone, Copy)]
pub(super) struct Metric {
    pub(super) n: usize,
    pub(super) theta: f64,
}

impl Metric {
    /// W a, so that ⟨a, b⟩ = (W a)·b.
    pub(super) fn weighted(&self, a: &DVector<f64>) -> DVector<f64> {
        let mut w = a * (self.theta / self.n as f64);
        w[self.n] = (1.0 - self.theta) * a[self.n];
        w
    }
    pub(super) fn dot(&self, a: &DVector<f64>, b: &DVector<f64>) -> f64 {
        self.weighted(a).dot(b)
    }
    pub(super) fn normalize(&self, a: DVector<f64>) -> Option<DVector<f64>> {
        let norm = self.dot(&a, &a).sqrt();
        (norm.is_finite() && norm > 0.0).then(|| a / norm)
    }
    /// The arclength of `to` from `from`, along `from`'s tangent.
    pub(super) fn along(&self, from: &BranchPoint, to: &BranchPoint) -> f64 {
        self.dot(
            &(append(&to.x, to.p) - append(&from.x, from.p)),
            &from.tangent,
        )
    }
}

/// What the predictor remembers of a walk: the last accepted points, the points solved
/// beyond them on the current step, the events located on it, and the branch's bend.
#[derive(Debug, Clone)]
pub(super) struct Predictor {
    /// Accepted points the polynomial passes through (the settings' `predictor_nodes`).
    pub(super) nodes: usize,
    /// The branch's curvature vector dt/ds at the last accepted point (z, dt/ds), from
    /// the tangents at its two ends: the predictor's second-order term.
    pub(super) bend: Option<(DVector<f64>, DVector<f64>)>,
    /// The last accepted points with their arclength from the start, oldest first.
    pub(super) history: Vec<(f64, DVector<f64>)>,
    /// Points solved beyond the last accepted one, with their arclength: the step's next
    /// point and an event location's iterates. Landings and locations interpolate
    /// between them and the history (cleared when a point is accepted).
    pub(super) probes: Vec<(f64, DVector<f64>)>,
    /// The events located on the current step where the branch may have a kink (a
    /// nonsmooth or terminal monitor's), by arclength and point: a landing interpolates on
    /// its own side of each, and the prediction after the step starts again from the last.
    pub(super) breaks: Vec<(f64, DVector<f64>)>,
    /// Arclength of the last accepted point from the start.
    pub(super) arc: f64,
}

impl Predictor {
    /// Nothing remembered; polynomials through `nodes` accepted points.
    pub(super) fn new(nodes: usize) -> Self {
        Predictor {
            nodes,
            bend: None,
            history: Vec::new(),
            probes: Vec::new(),
            breaks: Vec::new(),
            arc: 0.0,
        }
    }

    /// The step from `last` to `next` was solved: `next` becomes a probe.
    pub(super) fn probe(&mut self, metric: &Metric, last: &BranchPoint, next: &BranchPoint) {
        let step = metric.along(last, next);
        self.probes.clear();
        self.probes.push((self.arc + step, append(&next.x, next.p)));
    }

    /// The accepted points up to `last`, with their arclength from the start: the history
    /// ending at `last`, or `last` alone.
    pub(super) fn accepted(&self, last: &BranchPoint) -> Vec<(f64, DVector<f64>)> {
        let z_last = append(&last.x, last.p);
        match self.history.last() {
            Some((_, z)) if *z == z_last => self.history.clone(),
            _ => vec![(self.arc, z_last)],
        }
    }

    /// The solved points near the last accepted point `last`: the accepted ones, then the
    /// probes.
    pub(super) fn known(&self, last: &BranchPoint) -> Vec<(f64, DVector<f64>)> {
        let mut known = self.accepted(last);
        known.extend(self.probes.iter().cloned());
        known
    }

    /// The state where the polynomial through the solved points reaches parameter `p`,
    /// by secant iteration on the arclength from `last` starting at `s`. Points beyond a
    /// located break from the estimate `s` are left out (see [`Predictor::breaks`]);
    /// those located at it (within `event_tol`) are kept.
    pub(super) fn at_parameter(
        &self,
        last: &BranchPoint,
        p: f64,
        s: f64,
        event_tol: f64,
    ) -> Option<DVector<f64>> {
        let n = last.x.len();
        let target = self.arc + s;
        // Located iterates lie within the event tolerance of their event.
        let scale = event_tol.max(1e-8 * s.abs());
        let known: Vec<(f64, DVector<f64>)> = self
            .known(last)
            .into_iter()
            .filter(|(at, _)| {
                self.breaks
                    .iter()
                    .all(|(b, _)| (at - b).abs() <= scale || (at - b) * (target - b) >= 0.0)
            })
            .collect();
        let miss = |s: f64| {
            interpolate_among(known.clone(), self.arc + s, self.nodes).map(|z| (z[n] - p, z))
        };
        let (_, f1, z) = secant_along(miss, s, s * (1.0 + 1e-3) + 1e-12)?;
        let x: DVector<f64> = z.rows(0, n).into();
        (f1.abs() <= 1e-12 * (1.0 + p.abs()) && x.iter().all(|v| v.is_finite())).then_some(x)
    }

    /// The polynomial through the last accepted points at arclength `arc`, where the
    /// history is full and ends at `z0` (the point the step starts from).
    pub(super) fn extrapolate(&self, z0: &DVector<f64>, arc: f64) -> Option<DVector<f64>> {
        let h = &self.history;
        (h.len() == self.nodes && h.last().is_some_and(|(_, z)| z == z0)).then(|| lagrange(h, arc))
    }

    /// The start of a corrector at arclength `s` from `from` (at `z0`, with `anchor` the
    /// point along its tangent): `guess`, or the cubic through the last four accepted
    /// points, moved onto the constraint's hyperplane (its error is O(s⁴) and, unlike the
    /// tangents', free of the chord Jacobian's error); until there are four, along the
    /// tangent bent by the curvature of the last step.
    pub(super) fn start(
        &self,
        metric: &Metric,
        from: &BranchPoint,
        s: f64,
        anchor: &DVector<f64>,
        guess: Option<DVector<f64>>,
    ) -> DVector<f64> {
        let z0 = append(&from.x, from.p);
        match (
            guess.or_else(|| self.extrapolate(&z0, self.arc + s)),
            &self.bend,
        ) {
            (Some(e), _) => {
                let off = s - metric.dot(&(&e - &z0), &from.tangent);
                e + &from.tangent * off
            }
            (None, Some((at, bend))) if *at == z0 => anchor + bend * (0.5 * s * s),
            _ => anchor.clone(),
        }
    }

    /// `next` is accepted after `last`: the arclength walked, and the curvature the next
    /// predictor bends by. Returns the arclength of the break the prediction starts again
    /// from, where the step had one.
    pub(super) fn accept(
        &mut self,
        metric: &Metric,
        last: &BranchPoint,
        next: &BranchPoint,
    ) -> Option<f64> {
        let step = metric.along(last, next);
        let z_last = append(&last.x, last.p);
        if self.history.last().map(|(_, z)| z) != Some(&z_last) {
            self.history.clear();
            self.history.push((self.arc, z_last));
        }
        self.probes.clear();
        // The branch may have a kink at a break: the prediction then starts again from
        // it, so that neither the polynomial nor the bend runs across the jump in slope
        // (until the history is full again, along the tangent at `next`).
        let restart = std::mem::take(&mut self.breaks)
            .into_iter()
            .max_by(|a, b| a.0.total_cmp(&b.0));
        self.arc += step;
        let restarted_at = restart.as_ref().map(|r| r.0);
        if let Some(event) = restart {
            self.history.clear();
            self.history.push(event);
        }
        self.history.push((self.arc, append(&next.x, next.p)));
        if self.history.len() > self.nodes {
            self.history.remove(0);
        }
        self.bend = (step > 0.0 && self.history.len() > 2).then(|| {
            let bend = (&next.tangent - &last.tangent) / step;
            (append(&next.x, next.p), bend)
        });
        restarted_at
    }
}

/// Secant iteration (at most eight steps) from arclengths `s0` and `s1` for a zero of `f`,
/// which gives a scalar and the point it was taken at: the last arclength, with f and the
/// point there.
pub(super) fn secant_along(
    f: impl Fn(f64) -> Option<(f64, DVector<f64>)>,
    mut s0: f64,
    mut s1: f64,
) -> Option<(f64, f64, DVector<f64>)> {
    let ((mut f0, _), (mut f1, mut z)) = (f(s0)?, f(s1)?);
    for _ in 0..8 {
        if f1 == 0.0 || f1 == f0 {
            break;
        }
        let s2 = s1 - f1 * (s1 - s0) / (f1 - f0);
        (s0, f0) = (s1, f1);
        s1 = s2;
        (f1, z) = f(s1)?;
    }
    Some((s1, f1, z))
}

/// The polynomial through the `count` points of `known` (arclength, z) nearest to
/// `arc`, each kept only if it is not much closer to a point already taken than to `arc`
/// (nearly coincident nodes would amplify the points' own solve error); `None` with fewer
/// than two.
pub(super) fn interpolate_among(
    mut known: Vec<(f64, DVector<f64>)>,
    arc: f64,
    count: usize,
) -> Option<DVector<f64>> {
    known.sort_by(|a, b| (a.0 - arc).abs().total_cmp(&(b.0 - arc).abs()));
    let mut nodes: Vec<(f64, DVector<f64>)> = Vec::with_capacity(count);
    for (a, z) in known {
        let distance = (a - arc).abs();
        if nodes
            .iter()
            .all(|(b, _)| (a - b).abs() > 0.0 && (a - b).abs() >= 0.1 * distance)
        {
            nodes.push((a, z));
            if nodes.len() == count {
                break;
            }
        }
    }
    (nodes.len() >= 2).then(|| lagrange(&nodes, arc))
}

/// The Lagrange polynomial through `points` (arclength, z) at arclength `arc`.
pub(super) fn lagrange(points: &[(f64, DVector<f64>)], arc: f64) -> DVector<f64> {
    let mut out = DVector::zeros(points[0].1.len());
    for (i, (ai, zi)) in points.iter().enumerate() {
        let w: f64 = points
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, (aj, _))| (arc - aj) / (ai - aj))
            .product();
        out += zi * w;
    }
    out
}

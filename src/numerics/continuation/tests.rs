//! Engine tests on problems with known answers.

use super::predictor::{interpolate_among, lagrange, Metric, Predictor};
use super::*;
use crate::numerics::error::{Error, Result};
use crate::numerics::newton::NewtonSettings;
use crate::numerics::problem::{ContinuationProblem, Monitor};
use nalgebra::{DMatrix, DVector};

/// The branch from `x0` at `p0` to `p_end` (complete or short: the tests read its stop).
fn walk<P: ContinuationProblem>(
    problem: &P,
    x0: DVector<f64>,
    p0: f64,
    p_end: f64,
    tangent: Option<DVector<f64>>,
    settings: &ContinuationSettings,
) -> Branch {
    let settings = settings.to_builder().ending_at(p0, p_end).build().unwrap();
    let mut start = Start::new(x0, p0).towards(p_end);
    start.tangent = tangent;
    continuation(problem, start, &settings, &mut ())
        .or_else(ContinuationError::into_branch)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// x0² + p − 1 = 0, x1 − x0 = 0: a turning point at x = 0, p = 1.
struct Parabola;
impl ContinuationProblem for Parabola {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
        Ok(DVector::from_vec(vec![x[0] * x[0] + p - 1.0, x[1] - x[0]]))
    }
    fn jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let j = DMatrix::from_row_slice(2, 3, &[2.0 * x[0], 0.0, 1.0, -1.0, 1.0, 0.0]);
        Ok((self.residual(x, p)?, j))
    }
    fn monitors(&self) -> Vec<Monitor> {
        vec![Monitor::new("x0 - 0.5")]
    }
    fn monitor_values(&self, x: &DVector<f64>, _p: f64) -> Result<Vec<f64>> {
        Ok(vec![x[0] - 0.5]) // crosses at p = 0.75 after the fold
    }
}

/// A problem whose work is spent ends its walk at the last point reached, before the
/// next step, with the work it was allowed and no more than one step's beyond.
#[test]
fn a_walk_ends_where_its_problem_runs_out_of_work() {
    struct Counted {
        residuals: std::cell::Cell<u64>,
        most: u64,
    }
    impl ContinuationProblem for Counted {
        fn dim(&self) -> usize {
            1
        }
        fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
            self.residuals.set(self.residuals.get() + 1);
            Ok(DVector::from_vec(vec![x[0] - p * p]))
        }
        fn out_of_work(&self) -> bool {
            self.residuals.get() >= self.most
        }
    }
    let problem = Counted {
        residuals: Default::default(),
        most: 40,
    };
    let settings = ContinuationSettings::default();
    let b = walk(
        &problem,
        DVector::from_vec(vec![0.0]),
        0.0,
        10.0,
        None,
        &settings,
    );
    let last = b.points.last().unwrap().p;
    assert_eq!(b.stop, Stop::OutOfWork { p: last });
    assert!(last > 0.0 && last < 10.0, "{last}");
    assert!(problem.residuals.get() >= 40, "{}", problem.residuals.get());
    assert!(
        b.stop.to_string().contains("work budget was spent"),
        "{}",
        b.stop
    );
}

/// The predictor's polynomial: through four points it reproduces a cubic exactly,
/// and between or beyond them it is the interpolant.
#[test]
fn the_predictor_extrapolates_a_cubic_exactly() {
    let curve = |a: f64| DVector::from_vec(vec![a * a * a - 1.0, 2.0 * a + 1.0, a * a]);
    let points: Vec<(f64, DVector<f64>)> = [0.1, 0.25, 0.3, 0.32]
        .iter()
        .map(|&a| (a, curve(a)))
        .collect();
    for a in [0.3, 0.35, 0.5, 1.0] {
        let e = lagrange(&points, a);
        // Far beyond the nodes the weights grow (to ~1e3 at a = 1), and rounding with
        // them.
        assert!(
            (&e - curve(a)).amax() < 1e-12 * 1e3,
            "at {a}: {}",
            (e - curve(a)).amax()
        );
    }
}

/// Landings and event locations interpolate through the solved points nearest to
/// the target, but not through two nearly coincident ones: the points carry their
/// solves' errors, which such a pair would amplify.
#[test]
fn interpolation_takes_the_nearest_well_separated_points() {
    let curve = |a: f64| DVector::from_vec(vec![a * a * a - a, 1.0 - a * a]);
    let mut known: Vec<(f64, DVector<f64>)> = [0.0, 0.1, 0.2, 0.3, 0.5]
        .iter()
        .map(|&a| (a, curve(a)))
        .collect();
    // An event location's last iterate, 1e-10 from the point before it and solved to
    // 1e-11.
    known.push((0.3 + 1e-10, curve(0.3 + 1e-10).add_scalar(1e-11)));
    let target = 0.31;
    let z = interpolate_among(known.clone(), target, 4).unwrap();
    assert!(
        (&z - curve(target)).amax() < 1e-10,
        "{}",
        (z - curve(target)).amax()
    );
    // Taking the pair as nodes would miss by far more.
    let pair: Vec<_> = [&known[2], &known[3], &known[5], &known[4]]
        .iter()
        .map(|k| (*k).clone())
        .collect();
    assert!((lagrange(&pair, target) - curve(target)).amax() > 1e-6);
    // Fewer than two points: nothing to interpolate.
    assert!(interpolate_among(known[..1].to_vec(), target, 4).is_none());
}

/// A landing starts where the polynomial through the solved points around it
/// reaches the mark: on the parabola x0 = −√(1 − p), x1 = x0, far closer than the
/// straight line between the neighbours.
#[test]
fn a_landing_starts_from_the_interpolated_branch() {
    let event_tol = ContinuationSettings::default().event_tol();
    let mut predictor = Predictor::new(4);
    let point = |p: f64| {
        let x = -(1.0 - p).sqrt();
        DVector::from_vec(vec![x, x, p])
    };
    // Accepted points at p = 0, 0.1, 0.2, 0.3 (arclength: p, for the test's purpose)
    // and the step's next point at p = 0.4.
    predictor.history = [0.0, 0.1, 0.2, 0.3].map(|p| (p, point(p))).to_vec();
    predictor.arc = 0.3;
    predictor.probes = vec![(0.4, point(0.4))];
    let z = point(0.3);
    let last = BranchPoint {
        x: z.rows(0, 2).into(),
        p: 0.3,
        tangent: DVector::from_vec(vec![0.0, 0.0, 1.0]),
        iterations: 0,
        jacobian: None,
    };
    let mark = 0.37;
    let guess = predictor
        .at_parameter(&last, mark, 0.07, event_tol)
        .unwrap();
    let exact = point(mark);
    let error = (guess[0] - exact[0]).abs();
    let linear = (0.3 * point(0.3)[0] + 0.7 * point(0.4)[0] - exact[0]).abs();
    assert!(error < 0.05 * linear, "{error:e} (linear {linear:e})");
    // A located event between the mark and the farther points leaves them out: the
    // polynomial then runs through the points on the mark's side only.
    predictor.breaks = vec![(0.35, point(0.35))];
    let guess = predictor.at_parameter(&last, mark, 0.07, event_tol);
    assert!(
        guess.is_none(),
        "one point beyond the event: nothing to interpolate"
    );
}

/// From x = -1 at p = 0 towards p = 2: the branch turns at p = 1 and comes back
/// through x > 0; it is stopped when it returns to p = 0.
fn parabola_branch(settings: &ContinuationSettings) -> Branch {
    walk(
        &Parabola,
        DVector::from_vec(vec![-1.0, -1.0]),
        0.0,
        2.0,
        None,
        settings,
    )
}

#[test]
fn follows_a_fold_locates_it_and_lands_on_marks() {
    let settings = ContinuationSettings::builder()
        .ds(0.1)
        .ds_max(0.2)
        .marks(vec![0.5, 0.9])
        .build()
        .unwrap();
    let b = parabola_branch(&settings.to_builder().max_points(60).build().unwrap());
    let fold = b
        .events
        .iter()
        .find(|e| e.kind == EventKind::Fold)
        .expect("fold found");
    assert!(
        (fold.point.p - 1.0).abs() < 1e-9,
        "fold at p = {}",
        fold.point.p
    );
    // Refined on the minimally augmented system: the state at the fold is exact too
    // (x0 = 0), not only its parameter.
    assert!(fold.converged);
    assert!(
        fold.point.x[0].abs() < 1e-9,
        "x0 at the fold = {}",
        fold.point.x[0]
    );
    // After the fold the branch continues on the other side (x > 0).
    assert!(b.points.iter().any(|pt| pt.x[0] > 0.5));
    let monitor = b
        .events
        .iter()
        .find(|e| e.kind == EventKind::Monitor(0))
        .unwrap();
    assert!((monitor.point.p - 0.75).abs() < 1e-9, "{}", monitor.point.p);
    // Marks are landed exactly at every crossing: before the fold (x < 0) and after
    // it (x > 0), in the order of the marks, each in order of arclength.
    let sides: Vec<(usize, bool)> = b.marks.iter().map(|(i, pt)| (*i, pt.x[0] > 0.0)).collect();
    assert_eq!(sides, [(0, false), (0, true), (1, false), (1, true)]);
    for (i, pt) in &b.marks {
        assert_eq!(pt.p, [0.5, 0.9][*i]);
        assert!((pt.x[0] * pt.x[0] + pt.p - 1.0).abs() < 1e-10);
    }
}

/// The parabola with a coarse chord Jacobian (forward differences with step 1e-3, so
/// its F_x = 2 x0 + 1e-3 is singular at x0 = −5e-4, not at the fold) and an analytic exact
/// one, counted.
struct CoarseParabola {
    exact_calls: std::cell::Cell<u64>,
}
impl ContinuationProblem for CoarseParabola {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
        Parabola.residual(x, p)
    }
    fn jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let f = self.residual(x, p)?;
        let mut j = DMatrix::zeros(2, 3);
        for k in 0..3 {
            let (mut moved, mut q) = (x.clone(), p);
            match k {
                2 => q += 1e-3,
                _ => moved[k] += 1e-3,
            }
            j.set_column(k, &((self.residual(&moved, q)? - &f) / 1e-3));
        }
        Ok((f, j))
    }
    fn exact_jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        self.exact_calls.set(self.exact_calls.get() + 1);
        Parabola.jacobian(x, p)
    }
}

/// Tangents near a fold and the fold's refinement take the problem's exact Jacobian, the
/// chord iterations its ordinary one: with a coarse ordinary Jacobian the branch still
/// goes round the fold, and the fold lands where the exact F_x is singular (x0 = 0,
/// p = 1), not where the coarse one is (x0 = −5e-4, p = 1 − 2.5e-7).
#[test]
fn the_fold_is_refined_on_the_exact_jacobian_where_the_problem_has_one() {
    let problem = CoarseParabola {
        exact_calls: std::cell::Cell::new(0),
    };
    let settings = ContinuationSettings::builder()
        .ds(0.1)
        .ds_max(0.2)
        .max_points(60)
        .build()
        .unwrap();
    let b = walk(
        &problem,
        DVector::from_vec(vec![-1.0, -1.0]),
        0.0,
        2.0,
        None,
        &settings,
    );
    let fold = b
        .events
        .iter()
        .find(|e| e.kind == EventKind::Fold)
        .expect("fold found");
    assert!(fold.converged);
    assert!((fold.point.p - 1.0).abs() < 1e-12, "{}", fold.point.p);
    assert!(fold.point.x[0].abs() < 1e-8, "{}", fold.point.x[0]);
    assert!(problem.exact_calls.get() > 0);
    // Every point is on the branch to the Newton tolerance, the coarse chord Jacobian
    // notwithstanding, and the branch continues past the fold.
    for pt in &b.points {
        assert!((pt.x[0] * pt.x[0] + pt.p - 1.0).abs() < 1e-9, "{pt:?}");
    }
    assert!(b.points.iter().any(|pt| pt.x[0] > 0.5));
}

/// The parabola with a terminal monitor: the branch must stop exactly where x0 = -0.5
/// (p = 0.75), before reaching the end value.
struct Bounded;
impl ContinuationProblem for Bounded {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
        Parabola.residual(x, p)
    }
    fn jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        Parabola.jacobian(x, p)
    }
    fn monitors(&self) -> Vec<Monitor> {
        vec![Monitor::new("x0 < -0.5").terminal()]
    }
    fn monitor_values(&self, x: &DVector<f64>, _p: f64) -> Result<Vec<f64>> {
        Ok(vec![-0.5 - x[0]])
    }
}

#[test]
fn a_terminal_monitor_stops_the_branch_at_its_boundary() {
    let b = walk(
        &Bounded,
        DVector::from_vec(vec![-1.0, -1.0]),
        0.0,
        0.9,
        None,
        &ContinuationSettings::builder()
            .marks(vec![0.5, 0.8])
            .build()
            .unwrap(),
    );
    assert_eq!(b.stop, Stop::Terminal(EventKind::Monitor(0)));
    let end = b.points.last().unwrap();
    assert!((end.p - 0.75).abs() < 1e-9, "stopped at {}", end.p);
    assert!(b.events[0].terminal);
    // The mark before the boundary is landed, the one beyond it is not.
    assert_eq!(b.marks.len(), 1);
    assert_eq!(b.marks[0].1.p, 0.5);
}

/// A branch that starts outside the region a terminal monitor bounds ends at its
/// start where its first step heads no nearer the region, and goes on into it where
/// the step does.
#[test]
fn a_start_outside_a_terminal_monitors_region_ends_there_unless_it_heads_inside() {
    let at = |p: f64| {
        let x = -(1.0f64 - p).sqrt();
        DVector::from_vec(vec![x, x])
    };
    let from_outside = |to: f64| walk(&Bounded, at(0.8), 0.8, to, None, &Default::default());
    // Away from the region (p grows, x0 rises above −0.5).
    let b = from_outside(0.9);
    assert_eq!(b.stop, Stop::Terminal(EventKind::Monitor(0)));
    assert_eq!(b.points.len(), 1);
    assert_eq!(b.events[0].point.p, 0.8);
    // Into it: the branch reaches its end.
    let b = from_outside(0.5);
    assert_eq!(b.stop, Stop::Reached);
    assert_eq!(b.points.last().unwrap().p, 0.5);
}

#[test]
fn settings_that_cannot_work_are_rejected_not_panicked_on() {
    let b = ContinuationSettings::builder;
    let rejected = |r: Result<ContinuationSettings, SettingsError>| r.unwrap_err().name;
    assert_eq!(rejected(b().ds_min(0.5).ds_max(0.1).build()), "ds_min");
    assert_eq!(rejected(b().ds(1.0).build()), "ds");
    assert_eq!(rejected(b().ds_min(f64::NAN).build()), "ds_min");
    assert_eq!(rejected(b().newton_tol(0.0).build()), "newton.tol");
    assert_eq!(rejected(b().event_tol(-1.0).build()), "event_tol");
    assert_eq!(rejected(b().max_points(1).build()), "max_points");
    assert_eq!(rejected(b().marks(vec![f64::INFINITY]).build()), "marks");
    assert_eq!(rejected(b().predictor_nodes(1).build()), "predictor_nodes");
    assert_eq!(rejected(b().near_fold(1.0).build()), "near_fold");
    assert_eq!(rejected(b().stall_window(3).build()), "stall_window");
    let newton = NewtonSettings::builder;
    let chord = newton().chord_contraction(1.0).build();
    assert_eq!(chord.unwrap_err().name, "newton.chord_contraction");
    let predict = newton().predict_contraction(-0.1).build();
    assert_eq!(predict.unwrap_err().name, "newton.predict_contraction");
    let s = b().ds(0.05).ds_max(0.5).build().unwrap();
    assert_eq!((s.ds(), s.ds_max()), (0.05, 0.5));
    // A rebuilt copy is checked again.
    assert!(s.to_builder().ds_min(1.0).build().is_err());
}

/// x (1 − p) = 1: x = 1/(1 − p) runs off as p → 1.
struct Asymptote;
impl ContinuationProblem for Asymptote {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
        Ok(DVector::from_element(1, x[0] * (1.0 - p) - 1.0))
    }
}

#[test]
fn a_branch_climbing_an_asymptote_stops_as_a_runaway_within_bounded_points() {
    let b = walk(
        &Asymptote,
        DVector::from_element(1, 1.0),
        0.0,
        2.0,
        None,
        &ContinuationSettings::default(),
    );
    match b.stop {
        Stop::Runaway {
            p,
            unknown,
            from,
            to,
        } => {
            assert_eq!(unknown, 0);
            assert!(p < 1.0 && p > 0.95, "p = {p}");
            assert!(to > from && to > 20.0, "{from} -> {to}");
        }
        other => panic!("{other}"),
    }
    assert!(b.points.len() < 500, "{} points", b.points.len());
    // The window over which runaways are judged is a setting: a shorter one stops the
    // climb sooner.
    let short = ContinuationSettings::builder()
        .stall_window(10)
        .build()
        .unwrap();
    let sooner = walk(
        &Asymptote,
        DVector::from_element(1, 1.0),
        0.0,
        2.0,
        None,
        &short,
    );
    assert!(
        matches!(sooner.stop, Stop::Runaway { .. }),
        "{}",
        sooner.stop
    );
    assert!(sooner.points.len() < b.points.len());
}

/// The predictor's polynomial degree is a setting: through two points (a secant) or
/// six, the parabola's fold is found and the marks landed on alike.
#[test]
fn the_predictor_order_is_a_setting_and_every_order_finds_the_fold() {
    for nodes in [2, 6] {
        let settings = ContinuationSettings::builder()
            .predictor_nodes(nodes)
            .build()
            .unwrap();
        let b = parabola_branch(&settings);
        let fold = b.folds().next().expect("a fold");
        assert!(
            (fold.point.p - 1.0).abs() < 1e-10,
            "{nodes} nodes: {}",
            fold.point.p
        );
    }
}

#[test]
fn after_a_kink_the_prediction_starts_again_from_it() {
    // x0 = sin 2p up to the kink at p = 0.6, then a straight line: no polynomial or
    // Jacobian from below the kink predicts above it; the kink point and the points
    // beyond it do, exactly.
    let b = Kinked {
        watch: Watch::Parameter,
    }
    .branch();
    assert_eq!(b.stop, Stop::Reached);
    assert!((b.events[0].point.p - 0.6).abs() < 1e-9);
    let beyond: Vec<u64> = b
        .points
        .iter()
        .filter(|pt| pt.p > 0.6)
        .map(|pt| pt.iterations)
        .collect();
    // The first point beyond was predicted from below (its step found the kink);
    // every later one is predicted from the kink's own side: from the kink point
    // along the tangent, then from the points on the line (predicted across the
    // kink, the second one took 5 iterations).
    assert!(beyond.len() >= 4, "{beyond:?}");
    assert!(
        beyond[1..].iter().all(|&i| i <= 1),
        "iterations beyond the kink: {beyond:?}"
    );
}

/// x0 = sin 2p up to a kink at p = 0.6, a line beyond.
struct Kinked {
    watch: Watch,
}
/// What [`Kinked`]'s monitor watches.
enum Watch {
    /// p − 0.6.
    Parameter,
    /// The state's own g = x0 − sin 1.2 (affine, like the cell's ρ̄_B − ρ̄_l), told to
    /// the engine as affine or not.
    State { affine: bool },
}
impl Kinked {
    fn settings() -> ContinuationSettings {
        ContinuationSettings::builder()
            .ds(0.05)
            .ds_max(0.1)
            .build()
            .unwrap()
    }
    /// The branch from p = 0 to 1.5.
    fn branch(&self) -> Branch {
        let start = DVector::from_vec(vec![0.0, 0.0]);
        walk(self, start, 0.0, 1.5, None, &Self::settings())
    }
}
impl ContinuationProblem for Kinked {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
        let f = if p < 0.6 {
            (2.0 * p).sin()
        } else {
            1.2f64.sin() + 0.3 * (p - 0.6)
        };
        Ok(DVector::from_vec(vec![x[0] - f, x[1] - 2.0 * x[0]]))
    }
    fn monitors(&self) -> Vec<Monitor> {
        let kink = Monitor::new("the kink").nonsmooth();
        match self.watch {
            Watch::State { affine: true } => {
                vec![kink.affine(DVector::from_vec(vec![1.0, 0.0, 0.0]))]
            }
            _ => vec![kink],
        }
    }
    fn monitor_values(&self, x: &DVector<f64>, p: f64) -> Result<Vec<f64>> {
        Ok(vec![match self.watch {
            Watch::Parameter => p - 0.6,
            Watch::State { .. } => x[0] - 1.2f64.sin(),
        }])
    }
}

/// An affine monitor's event is located by one corrector on its hyperplane: exactly
/// (g vanishes to rounding, p to the Newton tolerance, although the branch has a kink
/// there), with a bracket of the point itself, and with fewer evaluations than
/// bracketing, which finds the same point only to its tolerance.
#[test]
fn an_affine_monitor_is_located_on_its_hyperplane() {
    let settings = Kinked::settings();
    let run = |affine: bool| {
        Kinked {
            watch: Watch::State { affine },
        }
        .branch()
    };
    let (direct, bracketed) = (run(true), run(false));
    let kink = |b: &Branch| b.events[0].clone();
    let (d, k) = (kink(&direct), kink(&bracketed));
    assert!(d.converged && k.converged);
    assert!(
        (d.point.x[0] - 1.2f64.sin()).abs() < 1e-15,
        "g = {}",
        d.point.x[0] - 1.2f64.sin()
    );
    // |F| ≤ tol with dF/dp = −2 cos 1.2 below the kink.
    let p_tol = settings.newton().tol() / (2.0 * 1.2f64.cos());
    assert!((d.point.p - 0.6).abs() <= p_tol, "p = {}", d.point.p);
    assert_eq!(d.bracket, (d.point.p, d.point.p));
    // Bracketing stops on the bracket's width, event_tol in arclength.
    assert!((k.point.p - 0.6).abs() < 10.0 * settings.event_tol());
    // It leaves g at its own tolerance instead (here about 1e-10).
    assert!((k.point.x[0] - 1.2f64.sin()).abs() > 1e3 * (d.point.x[0] - 1.2f64.sin()).abs());
    assert!(
        direct.work.residual_evaluations < bracketed.work.residual_evaluations,
        "{} against {}",
        direct.work.residual_evaluations,
        bracketed.work.residual_evaluations
    );
}

#[test]
fn a_point_between_two_lies_on_the_branch_halfway() {
    // Through the fold of the parabola x0² + p = 1: between each pair of consecutive
    // points, a solution halfway along the arclength, near the fold as well.
    let settings = ContinuationSettings::builder()
        .ds(0.2)
        .ds_max(0.4)
        .max_points(30)
        .build()
        .unwrap();
    let b = parabola_branch(&settings);
    let mut refiner = Refiner::new(&Parabola, &settings);
    let metric = Metric {
        n: 2,
        theta: settings.theta(),
    };
    for w in b.points.windows(2) {
        let mid = refiner.between(&w[0], &w[1]).unwrap();
        let r = Parabola.residual(&mid.x, mid.p).unwrap();
        assert!(r.amax() <= 1e-10, "residual {}", r.amax());
        let (whole, half) = (metric.along(&w[0], &w[1]), metric.along(&w[0], &mid));
        assert!((half / whole - 0.5).abs() < 1e-12, "{half} of {whole}");
    }
    assert!(refiner.work().newton_iterations > 0);
}

#[test]
fn ends_exactly_at_the_end_value() {
    let b = walk(
        &Parabola,
        DVector::from_vec(vec![-1.0, -1.0]),
        0.0,
        0.6,
        None,
        &ContinuationSettings::default(),
    );
    assert_eq!(b.stop, Stop::Reached);
    assert_eq!(b.points.last().unwrap().p, 0.6);
}

/// (x0/s)² + p − 1 = 0, x1 − x0 = 0: the parabola with its state scaled by `s`, so that
/// the tangent's parameter component is small all along (a fold at p = 1).
struct Scaled(f64);
impl ContinuationProblem for Scaled {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
        Ok(DVector::from_vec(vec![
            (x[0] / self.0).powi(2) + p - 1.0,
            x[1] - x[0],
        ]))
    }
}

/// Every fold crossed is reported, however small dp/ds is near it and whatever the step:
/// where a point's exact tangent turns out to have the other sign than the one it was
/// accepted with, the fold lay on the step before, and the next step's test counts from
/// the accepted sign.
#[test]
fn every_fold_crossed_is_reported_on_scaled_problems() {
    for scale in [1.0, 1e2, 1e4, 1e6] {
        for ds in [0.01, 0.05, 0.1] {
            // Steps in the state's units: the arclength is mostly the state's.
            let settings = ContinuationSettings::builder()
                .ds(ds * scale)
                .ds_max(0.1 * scale)
                .p_max(2.0)
                .state_bound(0.9 * scale)
                .build()
                .unwrap();
            let x0 = DVector::from_vec(vec![-0.9 * scale, -0.9 * scale]);
            let start = Start::new(x0, 1.0 - 0.81);
            let b = match continuation(&Scaled(scale), start, &settings, &mut ()) {
                Ok(b) => b,
                Err(e) => panic!("scale {scale}, ds {ds}: {e}"),
            };
            assert_eq!(
                b.stop,
                Stop::Terminal(EventKind::StateBound),
                "scale {scale}, ds {ds}: {}",
                b.stop
            );
            let folds: Vec<_> = b.folds().collect();
            assert_eq!(
                folds.len(),
                1,
                "scale {scale}, ds {ds}: {} folds",
                folds.len()
            );
            assert!(
                (folds[0].point.p - 1.0).abs() < 1e-8,
                "{}",
                folds[0].point.p
            );
            // The branch crossed it: it ends on the other side, x0 > 0.
            assert!(b.last().x[0] > 0.0);
        }
    }
}

/// A branch that stops short is an error holding the branch; one that could not start
/// is an error without one; complete branches end at a bound, a terminal event or an
/// asymptote. The observer sees every accepted point.
#[test]
fn failures_are_not_successes_and_the_observer_sees_each_point() {
    let mut seen = Vec::new();
    let settings = ContinuationSettings::builder().p_max(0.9).build().unwrap();
    let start = Start::new(DVector::from_vec(vec![-1.0, -1.0]), 0.0);
    let b = continuation(
        &Parabola,
        start.clone(),
        &settings,
        &mut |pt: &BranchPoint| seen.push(pt.p),
    )
    .unwrap();
    assert_eq!(b.stop, Stop::Reached);
    assert_eq!(b.last().p, 0.9);
    // Every point but the start and the landed end was observed, in order.
    let inner: Vec<f64> = b.points[1..b.points.len() - 1]
        .iter()
        .map(|p| p.p)
        .collect();
    assert_eq!(seen, inner);
    // The same from behind a trait object.
    let problem: &dyn ContinuationProblem = &Parabola;
    let dynamic = continuation(problem, start.clone(), &settings, &mut ()).unwrap();
    assert_eq!(dynamic.points.len(), b.points.len());
    let few = settings.to_builder().max_points(3).build().unwrap();
    match continuation(&Parabola, start.clone(), &few, &mut ()) {
        Err(ContinuationError::Short(b)) => {
            assert_eq!(b.stop, Stop::TooManyPoints);
            assert!(!b.stop.is_complete() && b.points.len() == 3);
        }
        other => panic!("{other:?}"),
    }
    let zero = start.tangent(DVector::zeros(3));
    assert!(matches!(
        continuation(&Parabola, zero, &settings, &mut ()),
        Err(ContinuationError::Start(Error::Input(_)))
    ));
}

/// A start outside [p_min, p_max], or of the wrong dimension, cannot start; one on a bound
/// that heads out of the interval has arrived already.
#[test]
fn starts_are_checked_against_the_bounds_and_the_dimension() {
    let x0 = DVector::from_vec(vec![-1.0, -1.0]);
    let bounded = ContinuationSettings::builder()
        .p_min(0.0)
        .p_max(0.9)
        .build()
        .unwrap();
    for start in [
        Start::new(x0.clone(), -0.1),
        Start::new(x0.clone(), 1.0),
        Start::new(DVector::zeros(3), 0.0),
        Start::new(x0.clone(), 0.0).tangent(DVector::zeros(2)),
    ] {
        assert!(matches!(
            continuation(&Parabola, start, &bounded, &mut ()),
            Err(ContinuationError::Start(Error::Input(_)))
        ));
    }
    let arrived = continuation(
        &Parabola,
        Start::new(x0.clone(), 0.0).decreasing(),
        &bounded,
        &mut (),
    )
    .unwrap();
    assert_eq!(
        (arrived.stop.clone(), arrived.points.len()),
        (Stop::Reached, 1)
    );
    // Heading inside from the bound it starts on, it walks to the other.
    let walked = continuation(&Parabola, Start::new(x0, 0.0), &bounded, &mut ()).unwrap();
    assert_eq!(walked.last().p, 0.9);
}

/// A fold on the step before, which that step could not see (`last` was accepted with a
/// tangent of the other sign than its exact one): it is refined from `last` and
/// reported there, converged, without a search of a step that holds no sign change of
/// the exact tangents; and not reported where the accepted sign was right.
#[test]
fn a_fold_on_the_step_before_is_refined_from_the_last_point() {
    let settings = ContinuationSettings::default();
    let mut walker = walker::Walker::new(&Parabola, &settings);
    // Past the fold at p = 1 (x = 0), heading to x > 0, p falling.
    let mut point = |x: f64| {
        let direction = DVector::from_vec(vec![1.0, 1.0, -2.0 * x]);
        let mut pt = BranchPoint {
            x: DVector::from_vec(vec![x, x]),
            p: 1.0 - x * x,
            tangent: direction.clone(),
            iterations: 0,
            jacobian: None,
        };
        pt.tangent = walker.exact_tangent(&pt, &direction).unwrap();
        pt
    };
    let (before, last, next) = (point(-0.1), point(0.05), point(0.2));
    assert!(last.tangent[2] < 0.0 && next.tangent[2] < 0.0);
    let monitors = |pt: &BranchPoint| vec![pt.x[0] - 0.5];
    let (g_last, g_next) = (monitors(&last), monitors(&next));
    let found = walker
        .events_between(&last, &next, (&g_last, &g_next), Some(&before))
        .unwrap();
    assert_eq!(found.len(), 1, "{found:?}");
    let (s, fold) = &found[0];
    assert_eq!(fold.kind, EventKind::Fold);
    assert!(fold.converged);
    assert!((fold.point.p - 1.0).abs() < 1e-12, "{}", fold.point.p);
    assert!(fold.point.x[0].abs() < 1e-6);
    assert_eq!(fold.bracket, (fold.point.p, fold.point.p));
    // Behind `last`: at negative arclength along its tangent.
    assert!(*s < 0.0);
    let none = walker
        .events_between(&last, &next, (&g_last, &g_next), None)
        .unwrap();
    assert!(none.is_empty());
}

/// x³ − 0.01 x − p = 0 (and a copy of x): two folds close together, at x = ±0.0577.
struct TwoFolds;
impl ContinuationProblem for TwoFolds {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
        Ok(DVector::from_vec(vec![
            x[0].powi(3) - 0.01 * x[0] - p,
            x[1] - x[0],
        ]))
    }
}

/// Where the refinement of a fold on the step before goes to the fold ahead instead (the
/// nearer one), that fold is not reported twice: it is this step's, found by its sign
/// change, and the fold behind is reported unconverged at `last`, bracketed by the step
/// before.
#[test]
fn a_fold_on_the_step_before_is_not_taken_for_the_one_ahead() {
    let settings = ContinuationSettings::default();
    let mut walker = walker::Walker::new(&TwoFolds, &settings);
    let mut point = |x: f64| {
        let direction = DVector::from_vec(vec![1.0, 1.0, 3.0 * x * x - 0.01]);
        let mut pt = BranchPoint {
            x: DVector::from_vec(vec![x, x]),
            p: x.powi(3) - 0.01 * x,
            tangent: direction.clone(),
            iterations: 0,
            jacobian: None,
        };
        pt.tangent = walker.exact_tangent(&pt, &direction).unwrap();
        pt
    };
    // Before the lower fold, between the folds (nearer the upper), beyond the upper.
    let (before, last, next) = (point(-0.1), point(0.02), point(0.2));
    let found = walker
        .events_between(&last, &next, (&[], &[]), Some(&before))
        .unwrap();
    let folds: Vec<&Event> = found.iter().map(|(_, e)| e).collect();
    assert_eq!(folds.len(), 2, "{folds:?}");
    let upper = 0.01f64.sqrt() / 3f64.sqrt();
    let ahead: Vec<_> = folds.iter().filter(|e| e.converged).collect();
    assert_eq!(ahead.len(), 1, "{folds:?}");
    assert!(
        (ahead[0].point.x[0] - upper).abs() < 1e-6,
        "{:?}",
        ahead[0].point
    );
    let behind = folds.iter().find(|e| !e.converged).unwrap();
    assert_eq!(behind.point.x[0], 0.02);
    assert_eq!(behind.bracket, (before.p.min(last.p), before.p.max(last.p)));
}

/// A problem whose residual or Jacobian has the wrong shape is refused with a named
/// error, never a panic in the linear algebra: at the start where the engine takes the
/// tangent, and on the first corrector where the caller gives one.
#[test]
fn a_problem_of_the_wrong_shape_is_refused_not_panicked_on() {
    struct Wrong;
    impl ContinuationProblem for Wrong {
        fn dim(&self) -> usize {
            2
        }
        fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
            Ok(DVector::from_vec(vec![x[0] - p, x[1], 0.0]))
        }
    }
    let settings = ContinuationSettings::builder().p_max(1.0).build().unwrap();
    let start = Start::new(DVector::zeros(2), 0.0);
    match continuation(&Wrong, start.clone(), &settings, &mut ()) {
        Err(ContinuationError::Start(e)) => assert!(e.to_string().contains("dim()"), "{e}"),
        other => panic!("{other:?}"),
    }
    let mut given = start;
    given.tangent = Some(DVector::from_vec(vec![1.0, 0.0, 1.0]));
    match continuation(&Wrong, given, &settings, &mut ()) {
        Err(ContinuationError::Short(b)) => {
            assert!(b.stop.to_string().contains("dim()"), "{}", b.stop)
        }
        Err(ContinuationError::Start(e)) => assert!(e.to_string().contains("dim()"), "{e}"),
        Ok(b) => panic!("{}", b.stop),
    }
}

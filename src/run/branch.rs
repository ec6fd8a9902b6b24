//! One branch, from its start to its records: the start (the free sphere, a solution
//! reached from it, or a located kink or fold), the continuation, and the branch's points,
//! events, marks and outcome as typed results.

use super::error::StageError;
use super::events::{error_estimate, find_fold, find_kink, kink_numbers};
use super::start::from_free_sphere;
use super::walk::{add_work, branch_to, outcome, settings_for};
use super::watch::JobWatch;
use crate::cell::problem::{CellFamily, CellMonitor, CellPlane, EvaluationError, Sweep, Watch};
use crate::cell::sensitivity;
use crate::cell::shooting::UNKNOWNS;
use crate::cell::solve::Solution;
use crate::cell::Unknowns;
use crate::model::{ParamName, Params};
use crate::numerics::bifurcation::{FoldCurve, ZeroCurve};
use crate::numerics::continuation::{
    self, BranchPoint, ContinuationProblem, ContinuationSettings, ContinuationWork,
};
use crate::results::{
    At, BranchResult, BranchTiming, CellEvent, EventRecord, Failure, MarkRecord, Outcome,
    SensitivityRecord, SettingsRecord, SolutionRecord, Tracked,
};
use crate::scene::{BranchSpec, Drawn, Track};
use nalgebra::DVector;
use rayon::prelude::*;
use std::time::Instant;

/// Run one branch.
pub fn run_branch(params: &Params, branch: &BranchSpec, watch: &JobWatch<'_>) -> BranchResult {
    let start = Instant::now();
    let mut timing = BranchTiming::default();
    let mut result = BranchResult {
        companion: branch.companion,
        free: branch.track.map(|t| match t {
            Track::Kink => ParamName::RhoL,
            Track::Fold { param, .. } => param,
        }),
        name: branch.name.clone(),
        param: branch.swept(),
        log: branch.log,
        track: branch.track.map(|t| match t {
            Track::Kink => Tracked::Kink,
            Track::Fold { .. } => Tracked::Fold,
        }),
        points: Vec::new(),
        events: Vec::new(),
        marks: Vec::new(),
        outcome: Outcome::Reached,
        settings: SettingsRecord::of(&branch.solver),
        timing,
    };
    if let Err(why) = compute_branch(params, branch, watch, &mut timing, &mut result) {
        let at = result.points.last().map(|p| At {
            param: branch.swept(),
            value: p.swept_value(branch.swept()),
        });
        result.outcome = Outcome::Failed { at, why };
    }
    timing.wall_s = start.elapsed().as_secs_f64();
    result.timing = timing;
    result
}

/// The family a branch walks along, with its pinned values and the monitors it asks for.
fn branch_family(params: &Params, branch: &BranchSpec) -> CellFamily {
    let mut sweep = match branch.si {
        Some(axis) => Sweep::si(axis, branch.log),
        None => Sweep::new(*params, branch.param, branch.log),
    };
    sweep.companion = branch.companion;
    for v in [branch.from, branch.to].iter().chain(&branch.marks) {
        sweep.pin(*v);
    }
    CellFamily::new(sweep, branch.solver.method).watching(Watch {
        // On a tracked kink the kink is the curve itself, not an event.
        kink: branch.events.kink && branch.track.is_none(),
        validity: branch.events.invalid,
    })
}

fn compute_branch(
    params: &Params,
    branch: &BranchSpec,
    watch: &JobWatch<'_>,
    timing: &mut BranchTiming,
    result: &mut BranchResult,
) -> Result<(), Failure> {
    if branch.bending(params) {
        let params = branch.params(params);
        return super::bending_branch::bending_branch(&params, branch, watch, timing, result);
    }
    let walk = BranchWalk::new(params, branch);
    match branch.track {
        None => walk.solution_branch(watch, timing, result),
        Some(Track::Kink) => walk.kink_curve(watch, timing, result),
        Some(Track::Fold { param, to }) => walk.fold_curve(param, to, watch, timing, result),
    }
}

/// A branch about to be walked: its family and where it starts and ends.
struct BranchWalk<'a> {
    branch: &'a BranchSpec,
    family: CellFamily,
    /// Start and end coordinates.
    p_from: f64,
    p_to: f64,
    /// The groups at the start.
    at_from: Params,
    /// The marks' coordinates.
    marks: Vec<f64>,
}

impl<'a> BranchWalk<'a> {
    fn new(params: &Params, branch: &'a BranchSpec) -> Self {
        let family = branch_family(params, branch);
        let p_from = family.coordinate(branch.from);
        BranchWalk {
            branch,
            p_to: family.coordinate(branch.to),
            at_from: family.params_at(p_from),
            marks: branch.marks.iter().map(|&m| family.coordinate(m)).collect(),
            p_from,
            family,
        }
    }

    fn tracking(&self) -> TrackWalk<'a> {
        TrackWalk {
            branch: self.branch,
            p_from: self.p_from,
            p_to: self.p_to,
        }
    }

    fn settings(&self, detect_folds: bool) -> Result<ContinuationSettings, Failure> {
        settings_for(self.branch, self.marks.clone(), detect_folds)
            .map_err(|e| Failure::Start(e.to_string()))
    }

    /// A solution branch: from the free sphere itself (a ρ̄_l branch from 0), or from the
    /// solution reached from it at the start values.
    fn solution_branch(
        self,
        watch: &JobWatch<'_>,
        timing: &mut BranchTiming,
        result: &mut BranchResult,
    ) -> Result<(), Failure> {
        let (branch, family) = (self.branch, &self.family);
        let settings = self.settings(branch.events.fold)?;
        let (x0, tangent0) = if let Some(start) = &branch.start {
            (start.unknowns, None)
        } else if branch.param == ParamName::RhoL && branch.from == 0.0 {
            let sphere = Unknowns::free_sphere(&self.at_from);
            (sphere, Some(Unknowns::free_sphere_tangent()))
        } else {
            let x = from_free_sphere(&self.at_from, self.at_from.rho_l, branch, timing)
                .map_err(|e| Failure::Start(e.to_string()))?;
            (x, None)
        };
        let b = branch_to(
            family,
            x0.to_vector(),
            (self.p_from, self.p_to),
            tangent0,
            &settings,
            &mut watch.observer(|p| family.value(p)),
        )
        .map_err(|e| Failure::Start(e.to_string()))?;
        watch.go_on()?;
        let mut b = b;
        let evaluate = |x: &DVector<f64>, p: f64| {
            family
                .evaluate(x, p)
                .ok()
                .map(|s| (s.params, s.observables))
        };
        let refined = refine_for_drawing(family, &evaluate, &branch.drawn, &mut b, &settings);
        add_work(timing, &refined);
        let solution_at = |pt: &BranchPoint| family.evaluate(&pt.x, pt.p);
        record(family, branch, &b, &settings, &solution_at, timing, result)
    }

    /// The saturation kink ρ̄_B − ρ̄_l = 0 with ρ̄_l free (MODEL.md §7), from the kink of
    /// the ρ̄_l branch at the start values.
    fn kink_curve(
        self,
        watch: &JobWatch<'_>,
        timing: &mut BranchTiming,
        result: &mut BranchResult,
    ) -> Result<(), Failure> {
        let settings = self.settings(self.branch.events.fold)?;
        let (x, rho_star) = match &self.branch.start {
            Some(start) => (start.unknowns, start.rho_l),
            None => find_kink(&self.at_from, self.branch, timing)
                .map_err(|e| Failure::Start(e.to_string()))?,
        };
        let walk = self.tracking();
        let plane = CellPlane {
            family: self.family,
            a: ParamName::RhoL,
        };
        let curve = ZeroCurve::new(&plane, |x: &DVector<f64>, a: f64, _b: f64| {
            Unknowns::kink_test(x, a)
        });
        let z0 = x.to_vector().insert_row(UNKNOWNS, rho_star);
        walk.track(&plane, &curve, z0, &settings, watch, timing, result)
    }

    /// The fold in `a` (found on a branch from its start value to `a_to`) as a curve.
    fn fold_curve(
        self,
        a: ParamName,
        a_to: f64,
        watch: &JobWatch<'_>,
        timing: &mut BranchTiming,
        result: &mut BranchResult,
    ) -> Result<(), Failure> {
        let settings = self.settings(false)?;
        let (x, a_star) = find_fold(&self.at_from, a, a_to, self.branch, timing)
            .map_err(|e| Failure::Start(e.to_string()))?;
        let walk = self.tracking();
        let plane = CellPlane {
            family: self.family,
            a,
        };
        let curve = FoldCurve::new(&plane, &x.to_vector(), a_star, self.p_from)
            .map_err(|e| Failure::Start(e.to_string()))?;
        let z0 = x.to_vector().insert_row(UNKNOWNS, a_star);
        walk.track(&plane, &curve, z0, &settings, watch, timing, result)
    }
}

/// The parts of a [`BranchWalk`] a tracked curve needs once its family has become the
/// curve's plane.
struct TrackWalk<'a> {
    branch: &'a BranchSpec,
    p_from: f64,
    p_to: f64,
}

impl TrackWalk<'_> {
    /// Continue `curve`, a tracked curve on `plane`, from `z0` = (x, a) and record it.
    #[allow(clippy::too_many_arguments)]
    fn track(
        &self,
        plane: &CellPlane,
        curve: &impl ContinuationProblem,
        z0: DVector<f64>,
        settings: &ContinuationSettings,
        watch: &JobWatch<'_>,
        timing: &mut BranchTiming,
        result: &mut BranchResult,
    ) -> Result<(), Failure> {
        let b = branch_to(
            curve,
            z0,
            (self.p_from, self.p_to),
            None,
            settings,
            &mut watch.observer(|p| plane.family.value(p)),
        )
        .map_err(|e| Failure::Start(e.to_string()))?;
        watch.go_on()?;
        let solution_at = |pt: &BranchPoint| plane_solution(plane, pt);
        record(
            &plane.family,
            self.branch,
            &b,
            settings,
            &solution_at,
            timing,
            result,
        )
    }
}

/// The solution at a point (x, a; b) of a tracked curve.
fn plane_solution(plane: &CellPlane, pt: &BranchPoint) -> Result<Solution, EvaluationError> {
    let x: DVector<f64> = pt.x.rows(0, UNKNOWNS).into();
    plane
        .family
        .evaluate_at(&plane.params_at(pt.x[UNKNOWNS], pt.p), &x)
}

/// Turn a computed branch into records: points, events (with kink slopes on solution
/// branches), marks with profiles and error estimates, and the outcome.
fn record(
    family: &CellFamily,
    branch: &BranchSpec,
    b: &continuation::Branch,
    settings: &ContinuationSettings,
    solution_at: &dyn Fn(&BranchPoint) -> Result<Solution, EvaluationError>,
    timing: &mut BranchTiming,
    result: &mut BranchResult,
) -> Result<(), Failure> {
    add_work(timing, &b.work);
    let solution_at = |pt: &BranchPoint| -> Result<Solution, Failure> {
        let mut s = solution_at(pt).map_err(|e| Failure::Solve(e.to_string()))?;
        s.work.newton_iterations = pt.iterations;
        Ok(s)
    };
    // In SI where the branch sweeps an SI input: its inputs at each point (ρ_l from the
    // point's ρ̄_l, which a tracked kink leaves free).
    let si_of = |s: &Solution, p: f64| {
        family.sweep.si_at(p).map(|mut si| {
            si.rho_l = s.params.rho_l * si.rho_r0;
            si
        })
    };
    let record_of = |s: &Solution, p: f64| SolutionRecord::new(s).with_si(si_of(s, p).as_ref());
    for pt in &b.points {
        result.points.push(record_of(&solution_at(pt)?, pt.p));
    }
    for e in &b.events {
        let s = solution_at(&e.point)?;
        let kind = event_kind(family, e, &s, &b.points, timing)
            .map_err(|e| Failure::Solve(e.to_string()))?;
        let sensitivities =
            (branch.sensitivities && matches!(kind, CellEvent::Kink { .. })).then(|| {
                let sides = sensitivity::both_sides(&s, si_of(&s, e.point.p).as_ref());
                timing.sensitivity_integrations += sides.as_ref().map_or(0, |(_, n)| *n);
                SensitivityRecord::of(sides)
            });
        result.events.push(EventRecord {
            sensitivities,
            kind,
            param: branch.swept(),
            value: family.value(e.point.p),
            converged: e.converged,
            bracket: [family.value(e.bracket.0), family.value(e.bracket.1)],
            solution: record_of(&s, e.point.p),
        });
    }
    // The solutions at the marks (which need the family), then their error estimates and
    // profiles, each a computation of its own: those run in parallel.
    let at_marks = b
        .marks
        .iter()
        .map(|(i, pt)| Ok((*i, pt, solution_at(pt)?)))
        .collect::<Result<Vec<_>, Failure>>()?;
    // A mark's profile comes from the shot its evaluation kept, where there is one.
    let kept: Vec<_> = at_marks
        .iter()
        .map(|(_, _, s)| branch.full_marks.then(|| family.kept_profile(s)).flatten())
        .collect();
    let mark_si: Vec<_> = at_marks.iter().map(|(_, pt, s)| si_of(s, pt.p)).collect();
    let extras = at_marks
        .par_iter()
        .zip(kept)
        .zip(mark_si)
        .map(|(((_, pt, s), kept), si)| {
            if !branch.full_marks {
                return Ok((None, Vec::new(), 0, None));
            }
            let (estimate, integrations) = error_estimate(s, state_jacobian(pt).as_ref())
                .map_err(|e| Failure::Solve(e.to_string()))?;
            let sensitivities = branch
                .sensitivities
                .then(|| sensitivity::sides(s, si.as_ref()));
            let (profile, reshot) = match kept {
                Some(profile) => (profile, 0),
                None => (s.profile().map_err(|e| Failure::Solve(e.to_string()))?, 1),
            };
            Ok((
                Some(estimate),
                profile,
                integrations + reshot,
                sensitivities,
            ))
        })
        .collect::<Result<Vec<_>, Failure>>()?;
    for ((i, pt, s), (error_estimate, profile, integrations, sensitivities)) in
        at_marks.into_iter().zip(extras)
    {
        timing.shooting_integrations += integrations;
        timing.sensitivity_integrations += sensitivities
            .as_ref()
            .and_then(|outcome| outcome.as_ref().ok())
            .map_or(0, |(_, n)| *n);
        result.marks.push(MarkRecord {
            value: branch.marks[i],
            error_estimate,
            sensitivities: sensitivities.map(SensitivityRecord::of),
            profile,
            unknowns: s.unknowns,
            solution: record_of(&s, pt.p),
            bending_profile: Vec::new(),
            bending_start: None,
        });
    }
    timing.shooting_integrations += family.integrations();
    timing.sensitivity_integrations += family.sensitivity_integrations();
    family.forget_evaluations();
    result.outcome = outcome(family, b, settings);
    Ok(())
}

/// A branch point's groups and observables, where it can be evaluated (for drawing).
pub(super) type Evaluate<'a> =
    dyn Fn(&DVector<f64>, f64) -> Option<(Params, crate::cell::Observables)> + 'a;

/// How closely the polyline through a drawn branch follows it: no point may lie farther
/// than this from the chord between its neighbours, with the swept coordinate and each
/// drawn curve (log or linear, as drawn) scaled to their ranges over the branch. It is
/// about a pixel on the charts.
const DRAWN_RESOLUTION: f64 = 2e-3;

/// Most points drawing may add to a branch (near a singular limit, where a curve in the
/// scene's units diverges, it would add points without end).
const MOST_DRAWN_POINTS: usize = 200;

/// Add points to `b` where the polyline through it would visibly cut the corners of one
/// of the `drawn` curves ([`DRAWN_RESOLUTION`]): the continuation's steps follow its
/// corrector, not the curves a chart shows, and a curve that grows fast in the scene's
/// units (F̄_ad as P0 → 0, say) can turn sharply within one step. Each added point is
/// solved like any other (see [`continuation::Refiner`]); one that fails is left out.
/// Points either side of an event are not tested across it: a kink is a corner.
pub(super) fn refine_for_drawing(
    family: &dyn ContinuationProblem,
    evaluate: &Evaluate,
    drawn: &[Drawn],
    b: &mut continuation::Branch,
    settings: &ContinuationSettings,
) -> ContinuationWork {
    if drawn.is_empty() || b.points.len() < 3 {
        return ContinuationWork::default();
    }
    let mut refiner = continuation::Refiner::new(family, settings);
    // The branch as drawn: its points with the events between them, in order.
    let mut vertices: Vec<(BranchPoint, bool)> = Vec::new();
    for (k, pt) in b.points.iter().enumerate() {
        if let Some(prev) = k.checked_sub(1).map(|j| &b.points[j]) {
            for e in &b.events {
                let (lo, hi) = (prev.p.min(pt.p), prev.p.max(pt.p));
                if lo < e.point.p && e.point.p < hi {
                    vertices.push((e.point.clone(), true));
                }
            }
        }
        vertices.push((pt.clone(), false));
    }
    let mut failed: Vec<(f64, f64)> = Vec::new();
    let mut added = 0;
    while added < MOST_DRAWN_POINTS {
        let coarse = coarse_segments(evaluate, drawn, &vertices, settings.newton().tol());
        let mut split: Vec<(usize, BranchPoint)> = Vec::new();
        for k in coarse {
            let (a, c) = (&vertices[k].0, &vertices[k + 1].0);
            if failed.contains(&(a.p, c.p)) || added + split.len() >= MOST_DRAWN_POINTS {
                continue;
            }
            match refiner.between(a, c) {
                // A point must land strictly between its neighbours along the branch.
                Ok(mid) if (mid.p - a.p) * (c.p - mid.p) > 0.0 || a.p == c.p => {
                    split.push((k + 1, mid))
                }
                _ => failed.push((a.p, c.p)),
            }
        }
        if split.is_empty() {
            break;
        }
        added += split.len();
        for (at, mid) in split.into_iter().rev() {
            vertices.insert(at, (mid, false));
        }
    }
    b.points = vertices
        .into_iter()
        .filter(|(_, event)| !event)
        .map(|(pt, _)| pt)
        .collect();
    *refiner.work()
}

/// The segments (by their first vertex) next to a point that lies farther than
/// [`DRAWN_RESOLUTION`] from the chord of its neighbours, in some drawn curve, and farther
/// than the values' own noise (10 `tol` relative to max(1, |value|), `tol` the corrector's
/// tolerance): a curve that barely moves (p̄_f by 1e-9 over a strongly screened branch)
/// would otherwise be refined on its solves' noise. Vertices whose solution cannot be
/// evaluated, events, and values a log axis cannot show (≤ 0) are not tested.
fn coarse_segments(
    evaluate: &Evaluate,
    drawn: &[Drawn],
    vertices: &[(BranchPoint, bool)],
    tol: f64,
) -> Vec<usize> {
    // Each value as drawn (its logarithm on a log axis) with its noise there: none where
    // a log axis has no place for it, and no row where the vertex cannot be evaluated.
    type Drawable = Option<(f64, f64)>;
    let values: Vec<Option<Vec<Drawable>>> = vertices
        .iter()
        .map(|(pt, _)| {
            let (params, observables) = evaluate(&pt.x, pt.p)?;
            Some(
                drawn
                    .iter()
                    .map(|d| {
                        let v = d.curve.of(&params, &observables);
                        let noise = 10.0 * tol * v.abs().max(1.0);
                        match d.log {
                            true => (v > 0.0).then(|| (v.ln(), noise / v)),
                            false => Some((v, noise)),
                        }
                    })
                    .collect(),
            )
        })
        .collect();
    let span = |f: &dyn Fn(usize) -> Option<f64>| {
        let (lo, hi) = (0..vertices.len())
            .filter_map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        (lo, hi - lo)
    };
    let (p_lo, p_range) = span(&|k| Some(vertices[k].0.p));
    let mut coarse = Vec::new();
    for (c, _) in drawn.iter().enumerate() {
        let y = |k: usize| values[k].as_ref().and_then(|v| v[c]).map(|(y, _)| y);
        let noise = |k: usize| {
            values[k]
                .as_ref()
                .and_then(|v| v[c])
                .map_or(0.0, |(_, n)| n)
        };
        let (y_lo, y_range) = span(&y);
        if !(y_range > 0.0 && p_range > 0.0) {
            continue;
        }
        let scaled =
            |k: usize| y(k).map(|y| ((vertices[k].0.p - p_lo) / p_range, (y - y_lo) / y_range));
        for k in 1..vertices.len().saturating_sub(1) {
            if vertices[k].1 {
                continue;
            }
            let (Some(u), Some(v), Some(w)) = (scaled(k - 1), scaled(k), scaled(k + 1)) else {
                continue;
            };
            let off = distance_to_segment(v, u, w);
            if off > DRAWN_RESOLUTION && off > noise(k) / y_range {
                // A segment shorter than the resolution is fine however it turns (a
                // corner no event marks would otherwise be bisected without end).
                let long =
                    |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1) > DRAWN_RESOLUTION;
                coarse.extend(
                    [(k - 1, long(u, v)), (k, long(v, w))]
                        .iter()
                        .filter(|s| s.1)
                        .map(|s| s.0),
                );
            }
        }
    }
    coarse.sort_unstable();
    coarse.dedup();
    coarse
}

/// The distance of `v` from the segment from `u` to `w`.
fn distance_to_segment(v: (f64, f64), u: (f64, f64), w: (f64, f64)) -> f64 {
    let (dx, dy) = (w.0 - u.0, w.1 - u.1);
    let length2 = dx * dx + dy * dy;
    let t = if length2 > 0.0 {
        (((v.0 - u.0) * dx + (v.1 - u.1) * dy) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((v.0 - u.0 - t * dx).powi(2) + (v.1 - u.1 - t * dy).powi(2)).sqrt()
}

/// dr/dx of the cell's eight unknowns from a branch point's Jacobian (the top-left block:
/// a tracked curve's has a row and a column more).
fn state_jacobian(pt: &BranchPoint) -> Option<nalgebra::DMatrix<f64>> {
    let j = pt.jacobian.as_ref()?;
    (j.nrows() >= UNKNOWNS && j.ncols() > UNKNOWNS)
        .then(|| j.view((0, 0), (UNKNOWNS, UNKNOWNS)).into())
}

/// What a located event of the continuation is on the cell (kinks with their slopes).
fn event_kind(
    family: &CellFamily,
    e: &continuation::Event,
    at: &Solution,
    points: &[BranchPoint],
    timing: &mut BranchTiming,
) -> Result<CellEvent, StageError> {
    Ok(match e.kind {
        continuation::EventKind::Fold => CellEvent::Fold,
        continuation::EventKind::StateBound => {
            return Err(StageError::Unexpected(
                "a state bound, which the cell's walks do not set",
            ))
        }
        continuation::EventKind::Monitor(i) => match family.monitor(i).expect("declared") {
            CellMonitor::Kink => {
                let jacobian = state_jacobian(&e.point);
                // The branch points nearest the kink below and above it.
                let nearest = |below: bool| {
                    let distance = |pt: &&BranchPoint| (&pt.x - &e.point.x).norm();
                    points
                        .iter()
                        .filter(|pt| (pt.p < e.point.p) == below && pt.p != e.point.p)
                        .min_by(|a, b| distance(a).total_cmp(&distance(b)))
                };
                let neighbours = [nearest(true), nearest(false)];
                let k = kink_numbers(family, at, e.point.p, jacobian.as_ref(), neighbours)?;
                timing.shooting_integrations += k.integrations;
                timing.sensitivity_integrations += k.sensitivity_integrations;
                CellEvent::Kink {
                    slope_below: k.slope_below,
                    slope_above: k.slope_above,
                    uncertainty: k.uncertainty,
                }
            }
            CellMonitor::Validity(condition) => CellEvent::Invalid { condition },
            CellMonitor::ContactVanishing => CellEvent::ContactVanished,
        },
    })
}

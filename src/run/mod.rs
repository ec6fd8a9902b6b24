//! Running scenes: branch planning (every branch starts from the free sphere), branches in
//! parallel with rayon, kink slopes, and the records the output files are made of.

pub mod accuracy;
pub mod output;
pub mod reach;

use crate::cell::problem::{CellFamily, CellPlane, Monitor};
use crate::cell::shooting::UNKNOWNS;
use crate::cell::solve::Solution;
use crate::cell::{solve, Method, ProfileRow, SolverSettings, Unknowns};
use crate::model::{ParamName, Params};
use crate::numerics::continuation::{self, BranchPoint, ContinuationSettings, EventKind, Stop};
use crate::numerics::tracking::{FoldCurve, ZeroCurve};
use crate::report::solution::SolutionRecord;
use crate::scene::{Branch, Scene, Track};
use nalgebra::DVector;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// An event with the observables there.
#[derive(Debug, Clone, Serialize)]
pub struct EventRecord {
    /// "kink", "fold" or "invalid".
    pub kind: &'static str,
    /// The swept parameter.
    pub param: ParamName,
    /// Its value at the event.
    pub value: f64,
    /// For "invalid": the violated condition.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub condition: Option<&'static str>,
    /// For "kink": dF_ad/dparam just below the kink value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slope_below: Option<f64>,
    /// For "kink": dF_ad/dparam just above the kink value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slope_above: Option<f64>,
    /// The solution there.
    #[serde(flatten)]
    pub solution: SolutionRecord,
}

/// Estimated error of a mark's observables: their difference to a re-solve with the
/// method tightened (adaptive: tol/100; RK4: twice the steps) and Newton converged to
/// 1e-12, which bounds both the discretisation and the Newton stopping error.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ErrorEstimate {
    /// Estimated |error| of F̄_ad.
    #[serde(rename = "F_ad")]
    pub f_ad: f64,
    /// Estimated |error| of h̄_T.
    pub height: f64,
    /// Estimated |error| of p̄_f.
    pub p_f: f64,
}

/// A mark with its observables and profile.
#[derive(Debug, Clone, Serialize)]
pub struct MarkRecord {
    /// The mark value.
    pub value: f64,
    /// Estimated error of the observables.
    pub error_estimate: ErrorEstimate,
    /// The solution there.
    #[serde(flatten)]
    pub solution: SolutionRecord,
    /// The profile along φ (written as CSV, not in JSON).
    #[serde(skip)]
    pub profile: Vec<ProfileRow>,
}

/// Work and time of one branch (kept apart from the data: timings vary run to run).
#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct BranchTiming {
    /// Wall time in seconds.
    pub wall_s: f64,
    /// Newton iterations (corrector, landing, event location, prelude).
    pub newton_iterations: u64,
    /// Shooting integrations.
    pub shooting_integrations: u64,
    /// Rejected continuation steps.
    pub rejected_steps: u64,
}

/// A computed branch.
#[derive(Debug, Clone, Serialize)]
pub struct BranchResult {
    /// The companion group, if any.
    #[serde(skip)]
    pub companion: Option<crate::cell::problem::Companion>,
    /// The free group of a tracked event (ρ̄_l for a kink, the fold's group for a fold).
    #[serde(skip)]
    pub free: Option<ParamName>,
    /// Name.
    pub name: String,
    /// Swept parameter.
    pub param: ParamName,
    /// Logarithmic.
    pub log: bool,
    /// "kink" or "fold" for a tracked event (points are then the event's points, with the
    /// free group at its value there); absent for a solution branch.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub track: Option<&'static str>,
    /// Points in order of arclength.
    pub points: Vec<SolutionRecord>,
    /// Events in order.
    pub events: Vec<EventRecord>,
    /// Marks in the order given.
    pub marks: Vec<MarkRecord>,
    /// "reached" or why the branch stopped early.
    pub stop: String,
    /// Whether the branch stopped for a numerical reason (not reached, not a validity event).
    #[serde(skip)]
    pub failed: bool,
    /// Timing.
    #[serde(skip)]
    pub timing: BranchTiming,
}

/// A computed scene.
#[derive(Debug, Clone)]
pub struct SceneResult {
    /// The scene.
    pub scene: Scene,
    /// Its branches in the scene's order.
    pub branches: Vec<BranchResult>,
    /// Its parameter maps in the scene's order.
    pub maps: Vec<MapResult>,
}

/// Progress reporting for a branch: called with the parameter value of each new point.
pub trait Progress: Sync {
    /// A new point at `value` on branch `index` of the flattened run.
    fn point(&self, index: usize, value: f64);
    /// Branch `index` finished.
    fn finish(&self, index: usize);
}

/// No progress display.
pub struct Silent;
impl Progress for Silent {
    fn point(&self, _: usize, _: f64) {}
    fn finish(&self, _: usize) {}
}

/// One unit of parallel work: a branch of a scene, or one row of a parameter map (a
/// branch along the map's x axis at one y value, with marks at the grid's x values).
#[derive(Debug, Clone)]
pub struct Job {
    /// Index of the scene.
    pub scene: usize,
    /// For a map row: (map index, row index).
    pub map_row: Option<(usize, usize)>,
    /// Label for progress display.
    pub label: String,
    /// The groups the branch starts from.
    pub params: Params,
    /// The branch.
    pub branch: Branch,
}

/// All jobs of some scenes, in a fixed order: each scene's branches, then its map rows.
pub fn jobs(scenes: &[Scene]) -> Vec<Job> {
    let mut jobs = Vec::new();
    for (k, s) in scenes.iter().enumerate() {
        for b in &s.branches {
            jobs.push(Job {
                scene: k,
                map_row: None,
                label: format!("{}/{} ({})", s.name, b.name, b.param),
                params: s.params,
                branch: b.clone(),
            });
        }
        for (m, map) in s.maps.iter().enumerate() {
            for (r, &y) in map.y.values.iter().enumerate() {
                let x = &map.x;
                jobs.push(Job {
                    scene: k,
                    map_row: Some((m, r)),
                    label: format!(
                        "{}/{} {} = {}",
                        s.name,
                        map.name,
                        map.y.param,
                        crate::report::charts::number(y)
                    ),
                    params: s.params.with(map.y.param, y),
                    branch: Branch {
                        name: format!("{}-row{r}", map.name),
                        param: x.param,
                        from: x.values[0],
                        to: *x.values.last().expect("two or more values"),
                        log: x.log,
                        marks: x.values.clone(),
                        companion: None,
                        solver: map.solver.clone(),
                        events: crate::scene::EventsFile {
                            kink: false,
                            fold: true,
                            invalid: true,
                        },
                        track: map.of_kink.then_some(Track::Kink),
                    },
                });
            }
        }
    }
    jobs
}

/// A computed parameter map.
#[derive(Debug, Clone)]
pub struct MapResult {
    /// The map.
    pub map: crate::scene::Map,
    /// values[row][column]: the quantity at (x[column], y[row]); `None` where the row's
    /// branch did not reach that x.
    pub values: Vec<Vec<Option<f64>>>,
    /// The row branches (their stop reasons and timings).
    pub rows: Vec<BranchResult>,
}

/// Run scenes: all branches and map rows of all scenes in parallel. Results are
/// independent of the thread count: each branch is computed sequentially and in isolation.
pub fn run_scenes(scenes: &[Scene], progress: &dyn Progress) -> Vec<SceneResult> {
    let jobs = jobs(scenes);
    let results: Vec<BranchResult> = jobs
        .par_iter()
        .enumerate()
        .map(|(i, job)| {
            let r = run_branch(&job.params, &job.branch, &|v| progress.point(i, v));
            progress.finish(i);
            r
        })
        .collect();
    let mut out: Vec<SceneResult> = scenes
        .iter()
        .map(|s| SceneResult {
            scene: s.clone(),
            branches: Vec::new(),
            maps: s
                .maps
                .iter()
                .map(|m| MapResult {
                    map: m.clone(),
                    values: vec![vec![None; m.x.values.len()]; m.y.values.len()],
                    rows: Vec::new(),
                })
                .collect(),
        })
        .collect();
    for (job, result) in jobs.iter().zip(results) {
        let scene = &mut out[job.scene];
        match job.map_row {
            None => scene.branches.push(result),
            Some((m, r)) => {
                let map = &mut scene.maps[m];
                for mark in &result.marks {
                    if let Some(c) = map.map.x.values.iter().position(|v| *v == mark.value) {
                        map.values[r][c] = mark.solution.value(&map.map.quantity);
                    }
                }
                map.rows.push(result);
            }
        }
    }
    out
}

/// Default continuation settings with the corrector's Newton tolerance in force for
/// `method` (see [`crate::cell::solve::effective_tol`]).
pub fn corrector_settings(method: Method, newton_tol: f64) -> ContinuationSettings {
    let defaults = ContinuationSettings::default();
    ContinuationSettings {
        newton: crate::numerics::newton::NewtonSettings {
            tol: crate::cell::solve::effective_tol(newton_tol, method),
            ..defaults.newton
        },
        ..defaults
    }
}

fn settings_for(branch: &Branch, marks: Vec<f64>) -> ContinuationSettings {
    let defaults = corrector_settings(
        branch.solver.method,
        crate::numerics::newton::NewtonSettings::default().tol,
    );
    ContinuationSettings {
        ds: branch.solver.ds,
        ds_min: branch.solver.ds_min,
        ds_max: branch.solver.ds_max,
        max_points: branch.solver.max_points,
        marks,
        detect_folds: branch.events.fold,
        ..defaults
    }
}

/// The free sphere's null vector: at ρ̄_l = 0 the branch leaves the sphere along the
/// contact angle δ alone (π − φ_c ∝ √ρ̄_l, a fold-like start with dρ̄_l/ds = 0).
fn sphere_tangent() -> DVector<f64> {
    let mut t = DVector::zeros(crate::cell::shooting::UNKNOWNS + 1);
    t[5] = 1.0;
    t
}

/// Continue ρ̄_l from the free sphere (ρ̄_l = 0) to `rho_l` at otherwise fixed `params`.
fn from_free_sphere(
    params: &Params,
    rho_l: f64,
    branch: &Branch,
    timing: &mut BranchTiming,
) -> Result<Unknowns, String> {
    let mut settings = settings_for(branch, Vec::new());
    settings.detect_folds = false;
    let (x, work, shots) = walk_from_free_sphere(params, rho_l, branch.solver.method, &settings)?;
    add_work(timing, &work);
    timing.shooting_integrations += shots;
    Ok(x)
}

/// The solution at ρ̄_l = `rho_l` (other groups from `params`), by continuation from the
/// free sphere; with the work and the number of shooting integrations.
pub fn walk_from_free_sphere(
    params: &Params,
    rho_l: f64,
    method: Method,
    settings: &ContinuationSettings,
) -> Result<(Unknowns, continuation::ContinuationWork, u64), String> {
    let base = params.with(ParamName::RhoL, 0.0);
    let sphere = Unknowns::free_sphere(&base);
    if rho_l == 0.0 {
        return Ok((sphere, Default::default(), 0));
    }
    let mut family = CellFamily::new(base, ParamName::RhoL, false, method);
    family.monitors.clear();
    family.pin(rho_l);
    let (x, work) = walk(
        &family,
        sphere,
        0.0,
        rho_l,
        Some(sphere_tangent()),
        settings,
    )
    .map_err(|e| format!("continuing rho_l from the free sphere to {rho_l}: {e}"))?;
    Ok((x, work, family.shots()))
}

/// Continue `family` from `x0` at `from` to `to` (values) and return the end solution.
pub fn walk(
    family: &CellFamily,
    x0: Unknowns,
    from: f64,
    to: f64,
    tangent0: Option<DVector<f64>>,
    settings: &ContinuationSettings,
) -> Result<(Unknowns, continuation::ContinuationWork), String> {
    let b = continuation::continuation(
        family,
        x0.to_vector(),
        family.coordinate(from),
        family.coordinate(to),
        tangent0,
        settings,
        &|_| {},
    )?;
    match b.stop {
        Stop::Reached => Ok((
            Unknowns::from_slice(b.points.last().expect("end point").x.as_slice()),
            b.work,
        )),
        other => {
            let at = b.points.last().map_or(f64::NAN, |pt| family.value(pt.p));
            Err(format!("stopped at {} = {at}: {other:?}", family.param))
        }
    }
}

fn add_work(t: &mut BranchTiming, w: &continuation::ContinuationWork) {
    t.newton_iterations += w.newton_iterations;
    t.rejected_steps += w.rejected_steps;
}

/// Run one branch.
pub fn run_branch(params: &Params, branch: &Branch, on_value: &dyn Fn(f64)) -> BranchResult {
    let start = Instant::now();
    let mut timing = BranchTiming::default();
    let mut result = BranchResult {
        companion: branch.companion,
        free: branch.track.map(|t| match t {
            Track::Kink => ParamName::RhoL,
            Track::Fold { param, .. } => param,
        }),
        name: branch.name.clone(),
        param: branch.param,
        log: branch.log,
        track: branch.track.map(|t| match t {
            Track::Kink => "kink",
            Track::Fold { .. } => "fold",
        }),
        points: Vec::new(),
        events: Vec::new(),
        marks: Vec::new(),
        stop: String::new(),
        failed: false,
        timing,
    };
    match compute_branch(params, branch, on_value, &mut timing, &mut result) {
        Ok(()) => {}
        Err(e) => {
            result.stop = e;
            result.failed = true;
        }
    }
    timing.wall_s = start.elapsed().as_secs_f64();
    result.timing = timing;
    result
}

fn compute_branch(
    params: &Params,
    branch: &Branch,
    on_value: &dyn Fn(f64),
    timing: &mut BranchTiming,
    result: &mut BranchResult,
) -> Result<(), String> {
    let mut family = CellFamily::new(*params, branch.param, branch.log, branch.solver.method);
    family.companion = branch.companion;
    for v in [branch.from, branch.to].iter().chain(&branch.marks) {
        family.pin(*v);
    }
    family.monitors.retain(|m| match m {
        // On a tracked kink the kink is the curve itself, not an event.
        Monitor::Kink => branch.events.kink && branch.track.is_none(),
        Monitor::Validity(_) | Monitor::ContactVanishing => branch.events.invalid,
    });
    let p_from = family.coordinate(branch.from);
    let p_to = family.coordinate(branch.to);
    let at_from = family.params_at(p_from);
    let marks: Vec<f64> = branch.marks.iter().map(|&m| family.coordinate(m)).collect();
    let settings = settings_for(branch, marks);
    match branch.track {
        None => {
            let (x0, tangent0) = if branch.param == ParamName::RhoL && branch.from == 0.0 {
                (Unknowns::free_sphere(&at_from), Some(sphere_tangent()))
            } else {
                (
                    from_free_sphere(&at_from, at_from.rho_l, branch, timing)?,
                    None,
                )
            };
            let b = continuation::continuation(
                &family,
                x0.to_vector(),
                p_from,
                p_to,
                tangent0,
                &settings,
                &|pt| on_value(family.value(pt.p)),
            )?;
            let solution_at = |pt: &BranchPoint| family.evaluate(&pt.x, pt.p);
            record(&family, branch, &b, &solution_at, timing, result)
        }
        Some(Track::Kink) => {
            let (x, rho_star) = find_kink(&at_from, branch, timing)?;
            let plane = CellPlane {
                family,
                a: ParamName::RhoL,
            };
            // The kink: ρ̄_B − ρ̄_l = 0 with ρ̄_l free (MODEL.md §7).
            let curve = ZeroCurve::new(&plane, |x: &DVector<f64>, a: f64, _b: f64| x[1] - a);
            let z0 = x.to_vector().insert_row(UNKNOWNS, rho_star);
            let b = continuation::continuation(&curve, z0, p_from, p_to, None, &settings, &|pt| {
                on_value(plane.family.value(pt.p))
            })?;
            let solution_at = |pt: &BranchPoint| plane_solution(&plane, pt);
            record(&plane.family, branch, &b, &solution_at, timing, result)
        }
        Some(Track::Fold { param: a, to: a_to }) => {
            let (x, a_star) = find_fold(&at_from, a, a_to, branch, timing)?;
            let plane = CellPlane { family, a };
            let curve = FoldCurve::new(&plane, &x.to_vector(), a_star, p_from)?;
            let z0 = x.to_vector().insert_row(UNKNOWNS, a_star);
            let mut settings = settings;
            settings.detect_folds = false;
            let b = continuation::continuation(&curve, z0, p_from, p_to, None, &settings, &|pt| {
                on_value(plane.family.value(pt.p))
            })?;
            let solution_at = |pt: &BranchPoint| plane_solution(&plane, pt);
            record(&plane.family, branch, &b, &solution_at, timing, result)
        }
    }
}

/// The solution at a point (x, a; b) of a tracked curve.
fn plane_solution(plane: &CellPlane, pt: &BranchPoint) -> Result<Solution, String> {
    let x: DVector<f64> = pt.x.rows(0, UNKNOWNS).into();
    plane
        .family
        .evaluate_at(&plane.params_at(pt.x[UNKNOWNS], pt.p), &x)
}

/// The saturation kink on the ρ̄_l branch from the free sphere at `params`: (x, ρ̄_l*).
fn find_kink(
    params: &Params,
    branch: &Branch,
    timing: &mut BranchTiming,
) -> Result<(Unknowns, f64), String> {
    const SEARCH_TO: f64 = 10.0;
    let base = params.with(ParamName::RhoL, 0.0);
    let mut family = CellFamily::new(base, ParamName::RhoL, false, branch.solver.method);
    family.monitors.retain(|m| matches!(m, Monitor::Kink));
    let mut settings = settings_for(branch, Vec::new());
    settings.detect_folds = false;
    let b = continuation::continuation(
        &family,
        Unknowns::free_sphere(&base).to_vector(),
        0.0,
        SEARCH_TO,
        Some(sphere_tangent()),
        &settings,
        &|_| {},
    )?;
    add_work(timing, &b.work);
    timing.shooting_integrations += family.shots();
    let kink = b
        .events
        .iter()
        .find(|e| e.kind == EventKind::Monitor(0))
        .ok_or_else(|| format!("no saturation kink for rho_l in [0, {SEARCH_TO}] at {params:?}"))?;
    Ok((Unknowns::from_slice(kink.point.x.as_slice()), kink.point.p))
}

/// A fold of the branch in `a` from its value in `params` to `a_to` (solution reached from
/// the free sphere): (x, a*).
fn find_fold(
    params: &Params,
    a: ParamName,
    a_to: f64,
    branch: &Branch,
    timing: &mut BranchTiming,
) -> Result<(Unknowns, f64), String> {
    let x0 = from_free_sphere(params, params.rho_l, branch, timing)?;
    let mut family = CellFamily::new(*params, a, false, branch.solver.method);
    family.monitors.retain(|m| !matches!(m, Monitor::Kink));
    family.pin(a_to);
    let mut settings = settings_for(branch, Vec::new());
    settings.detect_folds = true;
    let from = params.get(a);
    let b = continuation::continuation(
        &family,
        x0.to_vector(),
        from,
        a_to,
        None,
        &settings,
        &|_| {},
    )?;
    add_work(timing, &b.work);
    timing.shooting_integrations += family.shots();
    let fold = b
        .events
        .iter()
        .find(|e| e.kind == EventKind::Fold)
        .ok_or_else(|| {
            format!(
                "no fold of the branch in {a} from {from} to {a_to} (it {}); the model has none there",
                match &b.stop {
                    Stop::Reached => "reached its end without turning".to_string(),
                    other => format!("stopped: {other:?}"),
                }
            )
        })?;
    Ok((Unknowns::from_slice(fold.point.x.as_slice()), fold.point.p))
}

/// Turn a computed branch into records: points, events (with kink slopes on solution
/// branches), marks with profiles and error estimates, and the stop reason.
fn record(
    family: &CellFamily,
    branch: &Branch,
    b: &continuation::Branch,
    solution_at: &dyn Fn(&BranchPoint) -> Result<Solution, String>,
    timing: &mut BranchTiming,
    result: &mut BranchResult,
) -> Result<(), String> {
    add_work(timing, &b.work);
    let solution_at = |pt: &BranchPoint| -> Result<Solution, String> {
        let mut s = solution_at(pt)?;
        s.work.newton_iterations = pt.iterations;
        Ok(s)
    };
    for pt in &b.points {
        result.points.push(SolutionRecord::new(&solution_at(pt)?));
    }
    for e in &b.events {
        let s = solution_at(&e.point)?;
        let value = family.value(e.point.p);
        let (kind, condition) = match e.kind {
            EventKind::Fold => ("fold", None),
            EventKind::Monitor(i) => match family.monitors[i] {
                Monitor::Kink => ("kink", None),
                Monitor::Validity(v) => ("invalid", Some(v.name())),
                Monitor::ContactVanishing => ("contact_vanished", None),
            },
        };
        let (slope_below, slope_above) = if kind == "kink" {
            let (a, b, shots) = kink_slopes(family, &s, e.point.p, branch)?;
            timing.shooting_integrations += shots;
            (Some(a), Some(b))
        } else {
            (None, None)
        };
        result.events.push(EventRecord {
            kind,
            param: branch.param,
            value,
            condition,
            slope_below,
            slope_above,
            solution: SolutionRecord::new(&s),
        });
    }
    for (i, pt) in &b.marks {
        let s = solution_at(pt)?;
        let (estimate, shots) = error_estimate(&s)?;
        timing.shooting_integrations += shots;
        result.marks.push(MarkRecord {
            value: branch.marks[*i],
            error_estimate: estimate,
            profile: s.profile().map_err(|e| e.to_string())?,
            solution: SolutionRecord::new(&s),
        });
    }
    timing.shooting_integrations += family.shots();
    let (stop, failed) = match &b.stop {
        Stop::Reached => ("reached".to_string(), false),
        Stop::Terminal(kind) => {
            let what = match kind {
                EventKind::Monitor(i) => match family.monitors[*i] {
                    Monitor::Validity(v) => format!("invalid: {}", v.name()),
                    Monitor::ContactVanishing => {
                        "contact vanished: the contact angle is no longer resolved by the residual"
                            .to_string()
                    }
                    Monitor::Kink => "kink".to_string(),
                },
                EventKind::Fold => "fold".to_string(),
            };
            let at = b.points.last().map_or(f64::NAN, |pt| family.value(pt.p));
            (format!("stopped at {} = {at}: {what}", branch.param), false)
        }
        Stop::StepTooSmall { p, reason } => (
            format!(
                "step size below ds_min at {} = {}: {reason}",
                branch.param,
                family.value(*p)
            ),
            true,
        ),
        Stop::TooManyPoints => (
            format!("max_points = {} reached", branch.solver.max_points),
            true,
        ),
        Stop::Failed { p, reason } => (
            format!(
                "failed after {} = {}: {reason}",
                branch.param,
                family.value(*p)
            ),
            true,
        ),
    };
    result.stop = stop;
    result.failed = failed;
    Ok(())
}

/// Re-solve a solution with the method tightened and compare (and the integrations spent).
fn error_estimate(s: &Solution) -> Result<(ErrorEstimate, u64), String> {
    let tighter = match s.method {
        Method::Adaptive { tol } => Method::Adaptive {
            tol: (tol / 100.0).max(1e-14),
        },
        Method::Rk4 { steps } => Method::Rk4 { steps: 2 * steps },
    };
    let settings = SolverSettings {
        method: tighter,
        newton: crate::numerics::newton::NewtonSettings {
            // The floor an adaptive solve reaches: replayed and re-adapted grids agree to
            // about 1e-13.
            tol: 1e-12,
            ..Default::default()
        },
    };
    let tight = solve(&s.params, &s.unknowns, &settings)
        .map_err(|e| format!("error estimate at {:?}: {e}", s.params))?;
    let (o, t) = (&s.observables, &tight.observables);
    Ok((
        ErrorEstimate {
            f_ad: (o.f_ad - t.f_ad).abs(),
            height: (o.height - t.height).abs(),
            p_f: (o.p_f - t.p_f).abs(),
        },
        tight.work.shooting_integrations,
    ))
}

/// One-sided slopes dF_ad/d(value) at a kink: second-order one-sided differences from
/// solves at two points on each side.
fn kink_slopes(
    family: &CellFamily,
    at: &Solution,
    p: f64,
    branch: &Branch,
) -> Result<(f64, f64, u64), String> {
    let v = family.value(p);
    let eps = 1e-4 * v.abs().max(1e-3);
    let settings = SolverSettings {
        method: branch.solver.method,
        ..Default::default()
    };
    let shots = std::cell::Cell::new(0);
    let f = |value: f64| -> Result<f64, String> {
        let params = family.params_at(family.coordinate(value));
        let s = solve(&params, &at.unknowns, &settings)
            .map_err(|e| format!("kink slope at {value}: {e}"))?;
        shots.set(shots.get() + s.work.shooting_integrations);
        Ok(s.observables.f_ad)
    };
    let f0 = at.observables.f_ad;
    let below = (3.0 * f0 - 4.0 * f(v - eps)? + f(v - 2.0 * eps)?) / (2.0 * eps);
    let above = (-3.0 * f0 + 4.0 * f(v + eps)? - f(v + 2.0 * eps)?) / (2.0 * eps);
    Ok((below, above, shots.get()))
}

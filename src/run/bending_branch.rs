//! A branch with bending (MODEL.md §11): a group swept at a fixed κ̄_b > 0, or κ̄_b
//! itself swept in its logarithm. It starts from the solution with bending at its start
//! values ([`super::bending::solve_bending`]: no branch with bending can start at the free
//! sphere, whose contact has no edge), walks the generic engine on the
//! [`BendingFamily`], and ends where it reaches its end, where the line reaction would
//! turn negative, or at the small-contact limit, each named.
//!
//! A branch in κ̄_b is walked in half-decades, each on the layout for the thinnest
//! boundary layer it meets (ℓ = √(κ̄_b/σ̄) shrinks with κ̄_b): one layout for 1e-6 to 1
//! would carry the 240 pieces that 1e-6 needs all the way.

use super::bending::{solve_bending, BendingOutcome};
use super::branch::refine_for_drawing;
use super::events::error_estimate;
use super::walk::{add_work, branch_to, engine_outcome, settings_for};
use super::watch::JobWatch;
use crate::cell::bending::{
    solve_problem, unknown_name, BendingProblem, BendingSolution, DENSITY_BOTTOM,
};
use crate::cell::problem::{BendingFamily, Sweep, THIN_LAYER};
use crate::cell::{Method, Solution, SolverSettings, Violation};
use crate::model::ParamName;
use crate::model::Params;
use crate::numerics::continuation::{self, BranchPoint, EventKind, Stop};
use crate::results::{
    At, Boundary, BranchResult, BranchTiming, CellEvent, ErrorEstimate, EventRecord, Failure,
    MarkRecord, Outcome, SolutionRecord,
};
use crate::scene::BranchSpec;
use nalgebra::DVector;

/// The most times a branch is laid out afresh where its layer thinned.
const MAX_RELAYOUTS: usize = 40;

/// A branch in κ̄_b is cut where κ̄_b has moved by this factor, and laid out afresh.
const SEGMENT_RATIO: f64 = 3.162_277_660_168_379_5;

/// The step of the one-sided differences that give a kink's slopes, in the continuation
/// coordinate (relative to max(1, |p|)): their truncation error goes as its square, their
/// noise (the solves' tolerance over the step) as its inverse; at 1e-10 both are about
/// 1e-6 of the slope.
const KINK_STEP: f64 = 1e-3;

/// Run a branch with bending into `result`.
pub(super) fn bending_branch(
    params: &Params,
    branch: &BranchSpec,
    watch: &JobWatch<'_>,
    timing: &mut BranchTiming,
    result: &mut BranchResult,
) -> Result<(), Failure> {
    let Method::Adaptive { tol } = branch.solver.method else {
        return Err(Failure::Start(
            "bending needs the adaptive method (solver.method = \"adaptive\")".into(),
        ));
    };
    let tol = tol.max(Method::ACCURACY_FLOOR);
    let mut sweep = match branch.si {
        Some(axis) => Sweep::si(axis, branch.log),
        None => Sweep::new(*params, branch.param, branch.log),
    };
    sweep.companion = branch.companion;
    for v in [branch.from, branch.to].iter().chain(&branch.marks) {
        if !(branch.log && *v <= 0.0) {
            sweep.pin(*v);
        }
    }
    let (p_from, p_to) = (sweep.coordinate(branch.from), sweep.coordinate(branch.to));
    let at_from = sweep.params_at(p_from);
    let settings = SolverSettings {
        method: branch.solver.method,
        ..Default::default()
    };
    // A map row takes up its column's mark; else the solve at the start values.
    let taken_up = branch.start.as_ref().and_then(|s| s.bending.as_ref());
    let (start, fluid) = match (taken_up, branch.track) {
        (Some(start), track) => {
            // (On the kink's curve ρ̄_l is the start's own ρ̄_B.)
            let groups = match track {
                Some(_) => at_from.with(ParamName::RhoL, start.unknowns[DENSITY_BOTTOM]),
                None => at_from,
            };
            let s = start
                .solution(&groups, tol)
                .map_err(|e| Failure::Start(e.0))?;
            (s, None)
        }
        (None, Some(_)) => {
            let (s, fluid) = saturated(&at_from, &settings)?;
            (s, Some(fluid))
        }
        (None, None) => {
            let (s, fluid) = solved(&at_from, &settings)?;
            (s, Some(fluid))
        }
    };
    timing.newton_iterations +=
        start.newton_iterations + fluid.as_ref().map_or(0, |f| f.work.newton_iterations);
    let walked = Walked {
        branch,
        sweep: &sweep,
        tol,
    };
    // The segments walked, and why the walk broke off, if it did: what was walked is
    // recorded either way.
    let mut segments = Vec::new();
    let broke_off = walked
        .segments(start, (p_from, p_to), watch, &mut segments)
        .err();
    watch.go_on()?;
    if segments.is_empty() {
        return Err(broke_off.expect("no segment walked without a reason"));
    }
    // A κ̄_b branch's mark at 0 is the fluid solution at its groups.
    if branch.param == ParamName::KappaB {
        for (i, _) in branch.marks.iter().enumerate().filter(|(_, m)| **m == 0.0) {
            let fluid = match &fluid {
                Some(f) => f.clone(),
                None => {
                    let groups = at_from.with(ParamName::KappaB, 0.0);
                    super::reach::solve_reaching(&groups, &settings)
                        .map_err(|e| Failure::Start(e.to_string()))?
                        .0
                }
            };
            result.marks.push(walked.fluid_mark(i, &fluid)?);
        }
    }
    for (k, (family, b, marks)) in segments.iter().enumerate() {
        add_work(timing, &b.work);
        walked.record(family, b, marks, k > 0, result)?;
    }
    result.marks.sort_by_key(|m| {
        branch
            .marks
            .iter()
            .position(|v| *v == m.value)
            .unwrap_or(usize::MAX)
    });
    let (family, b, _) = segments.last().expect("one segment at least");
    result.outcome = match broke_off {
        None => walked.outcome(family, b),
        Some(why) => Outcome::Failed {
            at: b.points.last().map(|pt| At {
                param: branch.swept(),
                value: family.value(pt.p),
            }),
            why,
        },
    };
    Ok(())
}

/// The solution with bending at `params`, and the fluid one it started from.
fn solved(
    params: &Params,
    settings: &SolverSettings,
) -> Result<(BendingSolution, Solution), Failure> {
    match solve_bending(params, settings).map_err(Failure::Start)? {
        BendingOutcome::Solved { bending, fluid } => Ok((*bending, *fluid)),
        BendingOutcome::FreeSphere(_) => Err(Failure::Start(
            "without binding (rho_l = 0 or gamma = 0) the solution is the free sphere, whose \
             point contact has no edge for a branch with bending to start from: start where \
             there is a contact"
                .into(),
        )),
    }
}

/// Where a tracked kink starts: a saturated solution (receptor-limited, ρ̄_B < ρ̄_l) at
/// the groups `params` but ρ̄_l, which does not depend on ρ̄_l (MODEL.md §7): it solves
/// the kink's curve at ρ̄_l* = its ρ̄_B. Tried at ρ̄_l = 2 max(1, ρ̄_l), doubled twice.
fn saturated(
    params: &Params,
    settings: &SolverSettings,
) -> Result<(BendingSolution, Solution), Failure> {
    let mut rho_l = 2.0 * params.rho_l.max(1.0);
    for _ in 0..3 {
        let (s, fluid) = solved(&params.with(ParamName::RhoL, rho_l), settings)?;
        if s.observables.rho_b < rho_l {
            return Ok((s, fluid));
        }
        rho_l *= 2.0;
    }
    Err(Failure::Start(format!(
        "no saturated solution to start the tracked kink from: up to rho_l = {rho_l}, \
         rho_B stays at rho_l (ligand-limited)"
    )))
}

/// One walked segment: its family, its branch, and the indices (into the branch's marks)
/// of the marks it was given.
type Segment = (BendingFamily, continuation::Branch, Vec<usize>);

/// A branch with bending being walked.
struct Walked<'a> {
    branch: &'a BranchSpec,
    sweep: &'a Sweep,
    tol: f64,
}

impl Walked<'_> {
    /// Where the segments end, in coordinates: for κ̄_b, every [`SEGMENT_RATIO`] and the
    /// end; else the end alone.
    fn cuts(&self, (from, to): (f64, f64)) -> Vec<f64> {
        let mut cuts = Vec::new();
        if self.branch.param == ParamName::KappaB && self.branch.si.is_none() {
            let step = SEGMENT_RATIO.ln() * (to - from).signum();
            let mut p = from + step;
            while (to - p) * step > 0.0 {
                cuts.push(p);
                p += step;
            }
        }
        cuts.push(to);
        cuts
    }

    /// Walk from `start` over the segments into `segments`; the last one is where the
    /// branch stopped. `Err` where a segment could not be started (its relayout, its
    /// settings, its first point): the segments before it stand.
    fn segments(
        &self,
        start: BendingSolution,
        (from, to): (f64, f64),
        watch: &JobWatch<'_>,
        segments: &mut Vec<Segment>,
    ) -> Result<(), Failure> {
        let solve_error = |e: crate::cell::bending::BendingError| Failure::Solve(e.0);
        let mut current = start;
        let mut a = from;
        let cuts = self.cuts((from, to));
        let (mut k, mut relayouts) = (0, 0);
        while let Some(&b) = cuts.get(k) {
            let here = current.terms().boundary_layer;
            // ℓ ∝ √κ̄_b: a segment down in κ̄_b is laid out for its end.
            let layer = match self.branch.param == ParamName::KappaB && b < a {
                true => here * (self.sweep.value(b) / self.sweep.value(a)).sqrt(),
                false => here,
            };
            if layer < here {
                current = current.on_layer(layer, self.tol).map_err(solve_error)?;
            }
            let family = BendingFamily {
                sweep: self.sweep.clone(),
                layout: current.layout,
                layer,
                tol: self.tol,
                on_kink: self.branch.track.is_some(),
            };
            let first = segments.is_empty();
            let (lo, hi) = (a.min(b), a.max(b));
            let marks: Vec<usize> = (0..self.branch.marks.len())
                .filter(|&i| {
                    let v = self.branch.marks[i];
                    if self.branch.log && v <= 0.0 {
                        return false;
                    }
                    let m = self.sweep.coordinate(v);
                    // A mark on a cut belongs to the segment that ends there.
                    lo <= m && m <= hi && (first || m != a)
                })
                .collect();
            let coordinates = marks
                .iter()
                .map(|&i| self.sweep.coordinate(self.branch.marks[i]))
                .collect();
            let settings = settings_for(self.branch, coordinates, self.branch.events.fold)
                .map_err(|e| Failure::Start(e.to_string()))?;
            let walked = branch_to(
                &family,
                family.point(&current.unknowns),
                (a, b),
                None,
                &settings,
                &mut watch.observer(|p| family.value(p)),
            )
            .map_err(|e| Failure::Start(e.to_string()))?;
            let mut walked = walked;
            let evaluate = |x: &DVector<f64>, p: f64| {
                let s = family.solution_at(x, p).ok()?;
                Some((s.params, s.observables))
            };
            let refined = refine_for_drawing(
                &family,
                &evaluate,
                &self.branch.drawn,
                &mut walked,
                &settings,
            );
            walked.work.newton_iterations += refined.newton_iterations;
            walked.work.rejected_steps += refined.rejected_steps;
            let reached = walked.stop == Stop::Reached;
            // The layer thinned below what the pieces resolve: lay out afresh for a
            // thinner one still and go on to the same cut.
            let thinned =
                walked.stop == Stop::Terminal(EventKind::Monitor(BendingFamily::LAYOUT_LIMIT));
            let last = walked.points.last().cloned();
            segments.push((family, walked, marks));
            match (reached || thinned, last) {
                (true, Some(end)) if relayouts < MAX_RELAYOUTS => {
                    let family = &segments.last().expect("pushed").0;
                    current = family.solution_at(&end.x, end.p).map_err(Failure::Solve)?;
                    if thinned {
                        let layer = THIN_LAYER * current.terms().boundary_layer;
                        current = current.on_layer(layer, self.tol).map_err(solve_error)?;
                        relayouts += 1;
                    } else {
                        k += 1;
                    }
                    a = end.p;
                }
                _ => break,
            }
        }
        Ok(())
    }

    /// The SI inputs at coordinate `p` of an SI branch, ρ_l from ρ̄_l there.
    fn si_at(&self, p: f64, params: &Params) -> Option<crate::model::SiParams> {
        self.sweep.si_at(p).map(|mut si| {
            si.rho_l = params.rho_l * si.rho_r0;
            si
        })
    }

    /// The record of a solution with bending at coordinate `p`, judged on its profile.
    fn record_of(
        &self,
        s: &BendingSolution,
        p: f64,
        iterations: u64,
    ) -> Result<SolutionRecord, Failure> {
        let rows = s.profile(self.tol).map_err(|e| Failure::Solve(e.0))?;
        let violations: Vec<Violation> = s.violations(&rows, self.tol);
        let mut record = SolutionRecord::of_bending(s, violations, self.tol)
            .with_si(self.si_at(p, &s.params).as_ref());
        record.newton_iterations = iterations;
        Ok(record)
    }

    /// Points (the first left out where the previous segment ended there), events and
    /// marks of one segment into `result`.
    fn record(
        &self,
        family: &BendingFamily,
        b: &continuation::Branch,
        marks: &[usize],
        continued: bool,
        result: &mut BranchResult,
    ) -> Result<(), Failure> {
        let at = |pt: &BranchPoint| family.solution_at(&pt.x, pt.p).map_err(Failure::Solve);
        for pt in b.points.iter().skip(usize::from(continued)) {
            result
                .points
                .push(self.record_of(&at(pt)?, pt.p, pt.iterations)?);
        }
        for e in &b.events {
            let s = at(&e.point)?;
            let kind = match e.kind {
                EventKind::Monitor(BendingFamily::KINK) => self.kink(family, &e.point, &s)?,
                EventKind::Monitor(BendingFamily::SMALL_CONTACT_LIMIT) => CellEvent::SmallContact,
                // Where a segment handed over to a finer layout: no event of the cell's.
                EventKind::Monitor(BendingFamily::LAYOUT_LIMIT) => continue,
                EventKind::Monitor(_) => CellEvent::Invalid {
                    condition: Violation::EdgeReactionNegative,
                },
                EventKind::Fold => CellEvent::Fold,
                EventKind::StateBound => {
                    return Err(Failure::Solve(
                        "a state bound, which bending branches do not set".into(),
                    ))
                }
            };
            result.events.push(EventRecord {
                sensitivities: None,
                kind,
                param: self.branch.swept(),
                value: family.value(e.point.p),
                converged: e.converged,
                bracket: [family.value(e.bracket.0), family.value(e.bracket.1)],
                solution: self.record_of(&s, e.point.p, e.point.iterations)?,
            });
        }
        for (k, pt) in &b.marks {
            let i = marks[*k];
            let s = at(pt)?;
            let error_estimate = self.full_marks_estimate(family, pt, &s)?;
            let rows = match self.branch.full_marks {
                true => s.profile(self.tol).map_err(|e| Failure::Solve(e.0))?,
                false => Vec::new(),
            };
            result.marks.push(MarkRecord {
                value: self.branch.marks[i],
                error_estimate,
                sensitivities: None,
                solution: self.record_of(&s, pt.p, pt.iterations)?,
                profile: rows.iter().map(|r| r.membrane).collect(),
                unknowns: crate::cell::Unknowns::from_slice(
                    &[0.0; crate::cell::shooting::UNKNOWNS],
                ),
                bending_profile: rows,
                bending_start: Some(s.start()),
            });
        }
        Ok(())
    }

    /// A mark's error estimate: its observables against a solve at tol/100 from it on
    /// the same layout (Newton to the tighter tolerance), as the fluid model's
    /// ([`ErrorEstimate`]). None where the branch carries no full marks, or where the
    /// tighter solve stalls at rounding above its tolerance (seen at tol/100 = 1e-12).
    fn full_marks_estimate(
        &self,
        family: &BendingFamily,
        pt: &BranchPoint,
        s: &BendingSolution,
    ) -> Result<Option<ErrorEstimate>, Failure> {
        if !self.branch.full_marks {
            return Ok(None);
        }
        let tight = self.tol / 100.0;
        let problem =
            BendingProblem::new(s.params, s.kappa_b, 0.0, family.layout, family.layer, tight);
        // A tighter solve stopped by rounding before its tolerance leaves the mark
        // without an estimate (the branch goes on).
        let Ok((x, adapted, _)) = solve_problem(&problem, family.state(&pt.x), tight) else {
            return Ok(None);
        };
        let Ok(t) = BendingSolution::of(&problem, x, &adapted, 0) else {
            return Ok(None);
        };
        let (o, to) = (&s.observables, &t.observables);
        Ok(Some(ErrorEstimate {
            f_ad: (o.f_ad - to.f_ad).abs(),
            height: (o.height - to.height).abs(),
            p_f: (o.p_f - to.p_f).abs(),
        }))
    }

    /// A κ̄_b branch's mark at κ̄_b = 0: the fluid model's solution at its groups.
    fn fluid_mark(&self, i: usize, fluid: &Solution) -> Result<MarkRecord, Failure> {
        let (error_estimate, profile) = match self.branch.full_marks {
            true => {
                let (estimate, _) =
                    error_estimate(fluid, None).map_err(|e| Failure::Solve(e.to_string()))?;
                let profile = fluid.profile().map_err(|e| Failure::Solve(e.to_string()))?;
                (Some(estimate), profile)
            }
            false => (None, Vec::new()),
        };
        let si = self.sweep.si.map(|axis| axis.inputs_at(0.0));
        Ok(MarkRecord {
            value: self.branch.marks[i],
            error_estimate,
            sensitivities: None,
            solution: SolutionRecord::new(fluid).with_si(si.as_ref()),
            profile,
            unknowns: fluid.unknowns,
            bending_profile: Vec::new(),
            bending_start: None,
        })
    }

    /// The kink at `pt` (solution `s`) with the one-sided slopes of F̄_ad there, from
    /// second-order one-sided differences of solves at p ± h and p ± 2h, and its
    /// uncertainty: the test function ρ̄_B − ρ̄_l's error (its value and the identities'
    /// bound) over its smaller one-sided slope.
    fn kink(
        &self,
        family: &BendingFamily,
        pt: &BranchPoint,
        s: &BendingSolution,
    ) -> Result<CellEvent, Failure> {
        let h = KINK_STEP * pt.p.abs().max(1.0);
        let solve = |p: f64| -> Result<(f64, f64), Failure> {
            let problem = family.problem_for(&family.state(&pt.x), p);
            let failed = |e: crate::cell::bending::BendingError| {
                Failure::Solve(format!("a kink slope: {}", e.0))
            };
            let (x, adapted, _) =
                solve_problem(&problem, family.state(&pt.x), self.tol).map_err(failed)?;
            let rho_l = problem.params.rho_l;
            let t = BendingSolution::of(&problem, x, &adapted, 0).map_err(failed)?;
            Ok((t.observables.f_ad, t.unknowns[DENSITY_BOTTOM] - rho_l))
        };
        let f0 = s.observables.f_ad;
        let g0 = s.unknowns[DENSITY_BOTTOM] - s.params.rho_l;
        // dvalue/dp: the value itself on a log coordinate, else the unit.
        let dvalue = match self.sweep.log {
            true => family.value(pt.p),
            false => self.sweep.unit_value(),
        };
        let mut slopes = [(0.0, 0.0); 2];
        for (k, side) in [-1.0, 1.0].into_iter().enumerate() {
            let (f1, g1) = solve(pt.p + side * h)?;
            let (f2, g2) = solve(pt.p + 2.0 * side * h)?;
            let d =
                |y0: f64, y1: f64, y2: f64| side * (-3.0 * y0 + 4.0 * y1 - y2) / (2.0 * h) / dvalue;
            slopes[k] = (d(f0, f1, f2), d(g0, g1, g2));
        }
        let [(slope_below, g_below), (slope_above, g_above)] = slopes;
        let error = g0.abs() + BendingSolution::error_bound(self.tol);
        let uncertainty = error / g_below.abs().min(g_above.abs());
        Ok(CellEvent::Kink {
            slope_below,
            slope_above,
            uncertainty: uncertainty.is_finite().then_some(uncertainty),
        })
    }

    /// How the branch ended, from its last segment.
    fn outcome(&self, family: &BendingFamily, b: &continuation::Branch) -> Outcome {
        let at = |p: f64| At {
            param: self.branch.swept(),
            value: family.value(p),
        };
        if let Some(small) = family.small_contact(b) {
            return Outcome::Stopped {
                at: At {
                    param: self.branch.swept(),
                    value: small.value,
                },
                why: Boundary::SmallContact {
                    contact_radius: small.contact_radius,
                    boundary_layer: small.boundary_layer,
                },
            };
        }
        match (&b.stop, b.points.last()) {
            (Stop::Terminal(EventKind::Monitor(BendingFamily::EDGE_REACTION)), Some(last)) => {
                Outcome::Stopped {
                    at: at(last.p),
                    why: Boundary::Invalid(Violation::EdgeReactionNegative),
                }
            }
            _ => engine_outcome(b, &self.branch.solver.continuation, &at, &unknown_name),
        }
    }
}

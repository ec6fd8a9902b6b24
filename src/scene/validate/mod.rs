//! Validation of a parsed scene file: every value checked against its allowed range, the
//! message naming the key path, the value and the range.

use super::{
    Axis, AxisFile, BranchSolver, BranchSpec, Drawn, Map, MapFile, Printed, Reference,
    ReferenceFile, Scene, SceneFile, SolverFile, TrackFileOrSolution, MAX_DRAWN_MARKS, MAX_MARKS,
};
use crate::cell::{Curve, Method};
use crate::format::Exact;
use crate::model::{ParamName, Params, ParamsError, SiParams};
use crate::numerics::continuation::ContinuationSettings;
use branch::{admissible, swept, validate_branch};

mod branch;

pub(super) fn validate(raw: SceneFile) -> Result<Scene, String> {
    check_name("name", &raw.name, true)?;
    let (params, si) = match (raw.params, raw.si) {
        (Some(_), Some(_)) => {
            return Err(
                "params and si: give the groups (params) or the SI inputs (si), not both".into(),
            )
        }
        (params, None) => (params.unwrap_or_default(), None),
        (None, Some(si)) => {
            let groups = si.checked_groups().map_err(|e| format!("si: {e}"))?;
            (groups, Some(si))
        }
    };
    params.validate().map_err(|e| match e {
        ParamsError::OutOfRange {
            name,
            value,
            allowed,
        } => format!(
            "params.{name} = {}: allowed range is {allowed}",
            Exact(value)
        ),
        e => format!("params: {e}"),
    })?;
    if raw.branches.is_empty() && raw.maps.is_empty() {
        return Err("branches: at least one branch (or map) is required".into());
    }
    let scene_solver = raw.solver.clone().unwrap_or_default();
    only_its_methods_setting(&scene_solver, None, "solver")?;
    let mut branches: Vec<BranchSpec> = Vec::new();
    for (i, b) in raw.branches.iter().enumerate() {
        let at = format!("branches[{i}]");
        let branch = match &si {
            None => validate_branch(&params, None, &scene_solver, b, &at)?,
            Some(si) => validate_branch(&params, Some(si), &scene_solver, b, &at)?,
        };
        if raw.sensitivities && branch.bending(&params) {
            return Err(format!(
                "sensitivities: not available with bending yet (branch {i}, {:?}, has kappa_b > 0)",
                branch.name
            ));
        }
        if branches.iter().any(|x| x.name == branch.name) {
            return Err(format!(
                "branches[{i}].name = {:?}: branch names must be unique",
                branch.name
            ));
        }
        let most = if raw.profiles.is_empty() {
            MAX_MARKS
        } else {
            MAX_DRAWN_MARKS
        };
        if branch.marks.len() > most {
            return Err(format!(
                "branches[{i}].marks: {} marks, at most {most}{}",
                branch.marks.len(),
                if raw.profiles.is_empty() {
                    " (each carries its whole profile)"
                } else {
                    " where profiles are drawn (one legend entry each): give fewer, or no profiles"
                }
            ));
        }
        let drawn = raw
            .curves
            .iter()
            .map(|&curve| Drawn {
                curve,
                log: raw.log_curves.contains(&curve),
            })
            .collect();
        branches.push(BranchSpec {
            drawn,
            sensitivities: raw.sensitivities,
            ..branch
        });
    }
    let mut maps: Vec<Map> = Vec::new();
    for (i, m) in raw.maps.iter().enumerate() {
        let at = format!("maps[{i}]");
        if maps.iter().any(|x| x.name == m.name) {
            return Err(format!(
                "{at}.name = {:?}: map names must be unique",
                m.name
            ));
        }
        maps.push(validate_map(&params, si.as_ref(), &scene_solver, m, &at)?);
    }
    // A quantity only bending has is drawn only where every branch has it (a fluid
    // branch has none to draw).
    for (k, c) in raw.curves.iter().enumerate() {
        let Curve::Of(q) = c else { continue };
        if !crate::cell::Quantity::BENDING.contains(q) {
            continue;
        }
        if let Some(fluid) = branches.iter().find(|b| !b.bending(&params)) {
            return Err(format!(
                "curves[{k}] = {c}: a quantity of bending (kappa_b > 0), which branch {:?} \
                 does not have: draw it in a scene whose branches all have bending",
                fluid.name
            ));
        }
    }
    for (i, c) in raw.log_curves.iter().enumerate() {
        if !raw.curves.contains(c) {
            return Err(format!(
                "log_curves[{i}] = {c}: not one of the scene's curves (curves draws it, log_curves puts its y axis on a log scale)"
            ));
        }
    }
    let references = raw
        .references
        .iter()
        .enumerate()
        .map(|(i, r)| validate_reference(r, &raw.curves, &format!("references[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Scene {
        name: raw.name,
        description: raw.description,
        params,
        si,
        branches,
        curves: raw.curves,
        log_curves: raw.log_curves,
        profiles: raw.profiles,
        maps,
        references,
        sensitivities: raw.sensitivities,
    })
}

/// A printed value, checked: one of points, level or change_percent, finite, on a curve
/// the scene draws.
fn validate_reference(r: &ReferenceFile, curves: &[Curve], at: &str) -> Result<Reference, String> {
    if !curves.contains(&r.curve) {
        return Err(format!(
            "{at}.curve = {}: not one of the scene's curves",
            r.curve
        ));
    }
    let given = usize::from(!r.points.is_empty())
        + usize::from(r.level.is_some())
        + usize::from(r.change_percent.is_some());
    if given != 1 {
        return Err(format!(
            "{at}: give exactly one of points, level and change_percent"
        ));
    }
    let finite = |v: f64, key: &str| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("{at}.{key} = {}: must be finite", Exact(v)))
        }
    };
    let printed = if let Some(v) = r.level {
        Printed::Level(finite(v, "level")?)
    } else if let Some(v) = r.change_percent {
        Printed::ChangePercent(finite(v, "change_percent")?)
    } else {
        let mut points = Vec::new();
        for (k, p) in r.points.iter().enumerate() {
            points.push((
                finite(p[0], &format!("points[{k}][0]"))?,
                finite(p[1], &format!("points[{k}][1]"))?,
            ));
        }
        Printed::Points(points)
    };
    if r.source.trim().is_empty() {
        return Err(format!("{at}.source: say where the value is printed"));
    }
    Ok(Reference {
        curve: r.curve,
        printed,
        source: r.source.clone(),
    })
}

/// A name that becomes (part of) a file name: letters, digits, '-', '_' (and '.', not
/// leading, where `dots`).
pub(super) fn check_name(key: &str, name: &str, dots: bool) -> Result<(), String> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_') || dots && c == '.';
    if name.is_empty() || !name.chars().all(allowed) || name.starts_with('.') {
        return Err(if dots {
            format!("{key} = {name:?}: allowed are letters, digits, '-', '_' and '.', not starting with '.'")
        } else {
            format!("{key} = {name:?}: allowed are letters, digits, '-' and '_'")
        });
    }
    Ok(())
}

/// One map, checked; `at` is its key path.
fn validate_map(
    params: &Params,
    si: Option<&SiParams>,
    scene_solver: &SolverFile,
    m: &MapFile,
    at: &str,
) -> Result<Map, String> {
    check_name(&format!("{at}.name"), &m.name, false)?;
    let of_kink = m.of == TrackFileOrSolution::Kink;
    if !of_kink && m.quantity == Curve::LigandDensity {
        return Err(format!(
            "{at}.quantity = \"rho_l\": a solution map has rho_l fixed (map a quantity of the solution, or the kink's rho_l)"
        ));
    }
    if m.x.param == m.y.param {
        return Err(format!(
            "{at}.y.param = {}: must differ from x.param",
            m.y.param
        ));
    }
    let x = validate_axis(params, si, &m.x, of_kink, &format!("{at}.x"))?;
    let y = validate_axis(params, si, &m.y, of_kink, &format!("{at}.y"))?;
    let solver = merge_solver(scene_solver, None).map_err(|e| format!("solver.{e}"))?;
    let bending = params.kappa_b > 0.0 || [&x, &y].iter().any(|a| a.param == ParamName::KappaB);
    if let Curve::Of(q) = m.quantity {
        if crate::cell::Quantity::BENDING.contains(&q) && !bending {
            return Err(format!(
                "{at}.quantity = {q}: a quantity of bending (kappa_b > 0), which this map \
                 does not have"
            ));
        }
    }
    if bending && !matches!(solver.method, Method::Adaptive { .. }) {
        return Err(format!(
            "solver.method: {at} has bending, which needs the adaptive method (\"method\": \"adaptive\")"
        ));
    }
    Ok(Map {
        name: m.name.clone(),
        of_kink,
        quantity: m.quantity,
        x,
        y,
        solver,
        si: si.copied(),
    })
}

pub(super) fn validate_axis(
    params: &Params,
    si: Option<&SiParams>,
    a: &AxisFile,
    of_kink: bool,
    at: &str,
) -> Result<Axis, String> {
    let (param, axis) = swept(si, &a.param, at)?;
    if param == ParamName::KappaB && !a.log {
        return Err(format!(
            "{at}.log: a map axis in {} must be logarithmic (\"log\": true), as a branch in it",
            a.param
        ));
    }
    if of_kink && param == ParamName::RhoL {
        return Err(format!(
            "{at}.param = {}: a kink map has rho_l free",
            a.param
        ));
    }
    if !(2..=64).contains(&a.n) {
        return Err(format!("{at}.n = {}: allowed range is [2, 64]", a.n));
    }
    if !(a.from.is_finite() && a.to.is_finite()) || a.from == a.to {
        return Err(format!(
            "{at}: from = {} and to = {} must be finite and differ",
            a.from, a.to
        ));
    }
    if a.log && !(a.from > 0.0 && a.to > 0.0) {
        return Err(format!("{at}.log: needs from > 0 and to > 0"));
    }
    for v in [a.from, a.to] {
        admissible(axis.as_ref(), || params.with(param, v), v)
            .map_err(|e| format!("{at} = {}: gives {e}", Exact(v)))?;
    }
    let values: Vec<f64> = (0..a.n)
        .map(|k| {
            let t = k as f64 / (a.n - 1) as f64;
            if k == 0 {
                a.from
            } else if k == a.n - 1 {
                a.to
            } else if a.log {
                a.from * (a.to / a.from).powf(t)
            } else {
                a.from + (a.to - a.from) * t
            }
        })
        .collect();
    Ok(Axis {
        param,
        si: axis.map(|a| a.name),
        values,
        log: a.log,
    })
}

/// A solver object (at `at`) that gives the other method's setting: RK4's `steps` where its
/// method (its own, else `inherited`, else adaptive) is adaptive, or the adaptive `tol`
/// where it is RK4. It would do nothing, so it is an error, not ignored.
pub(super) fn only_its_methods_setting(
    file: &SolverFile,
    inherited: Option<&str>,
    at: &str,
) -> Result<(), String> {
    let method = file.method.as_deref().or(inherited).unwrap_or("adaptive");
    match (method, file.steps, file.tol) {
        ("adaptive", Some(steps), _) => Err(format!(
            "{at}.steps = {steps}: a setting of method rk4, but the method is adaptive (whose setting is tol)"
        )),
        ("rk4", _, Some(tol)) => Err(format!(
            "{at}.tol = {}: a setting of method adaptive, but the method is rk4 (whose setting is steps)",
            Exact(tol)
        )),
        _ => Ok(()),
    }
}

pub(super) fn merge_solver(
    scene: &SolverFile,
    branch: Option<&SolverFile>,
) -> Result<BranchSolver, String> {
    let b = branch.cloned().unwrap_or_default();
    let method_name = b
        .method
        .clone()
        .or(scene.method.clone())
        .unwrap_or_else(|| "adaptive".into());
    // Each method takes its own setting only (a branch may change the scene's method and
    // leave its setting behind).
    let (steps, tol) = (b.steps.or(scene.steps), b.tol.or(scene.tol));
    let method = match method_name.as_str() {
        "rk4" => Method::parse(&method_name, steps, None),
        _ => Method::parse(&method_name, None, tol),
    }
    .map_err(|e| e.to_string())?;
    let defaults = ContinuationSettings::default();
    let ds = b.ds.or(scene.ds).unwrap_or(defaults.ds());
    let ds_min = b.ds_min.or(scene.ds_min).unwrap_or(defaults.ds_min());
    let ds_max = b.ds_max.or(scene.ds_max).unwrap_or(defaults.ds_max());
    // Scene-level bounds beyond what the engine itself requires.
    for (key, v) in [("ds", ds), ("ds_min", ds_min), ("ds_max", ds_max)] {
        if !(v.is_finite() && v > 0.0 && v <= 10.0) {
            return Err(format!("{key} = {}: allowed range is (0, 10]", Exact(v)));
        }
    }
    let max_points = b.max_points.or(scene.max_points).unwrap_or(2000);
    if !(2..=100_000).contains(&max_points) {
        return Err(format!(
            "max_points = {max_points}: allowed range is [2, 100000]"
        ));
    }
    let mut builder = ContinuationSettings::builder()
        .ds(ds)
        .ds_min(ds_min)
        .ds_max(ds_max)
        .max_points(max_points);
    if let Some(v) = b.theta.or(scene.theta) {
        builder = builder.theta(v);
    }
    if let Some(v) = b.target_iterations.or(scene.target_iterations) {
        builder = builder.target_iterations(v);
    }
    if let Some(v) = b.growth.or(scene.growth) {
        builder = builder.growth(v);
    }
    if let Some(v) = b.shrink.or(scene.shrink) {
        builder = builder.shrink(v);
    }
    let continuation = builder
        .newton(crate::cell::solve::corrector_newton(
            crate::numerics::newton::NewtonSettings::default().tol(),
            method,
        ))
        .build()
        .map_err(|e| e.to_string())?;
    Ok(BranchSolver {
        method,
        continuation,
    })
}

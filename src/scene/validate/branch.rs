//! Validation of a branch: its sweep, range, start, companion, tracked event and solver.

use super::super::{
    saved, BranchFile, BranchSolver, BranchSpec, SolverFile, Start, StartFile, Track, TrackFile,
};
use super::{check_name, merge_solver, only_its_methods_setting};
use crate::cell::problem::Companion;
use crate::format::Exact;
use crate::model::{ParamName, Params, SiAxis, SiName, SiParams};

/// One branch, checked; `at` is its key path.
pub(super) fn validate_branch(
    params: &Params,
    si: Option<&SiParams>,
    scene_solver: &SolverFile,
    b: &BranchFile,
    at: &str,
) -> Result<BranchSpec, String> {
    let key = |k: &str| format!("{at}.{k}");
    let (param, mut si) = swept(si, &b.param, at)?;
    let kappa_b = own_bending(b, si.as_mut(), at)?;
    let params = &match kappa_b {
        Some(k) => params.with(ParamName::KappaB, k),
        None => *params,
    };
    let bending = params.kappa_b > 0.0 || param == ParamName::KappaB;
    if param == ParamName::KappaB && kappa_b.is_some() {
        let own = if si.is_some() {
            "bending_modulus"
        } else {
            "kappa_b"
        };
        return Err(format!(
            "{}: the branch sweeps {}, so it cannot also fix its own",
            key(own),
            b.param
        ));
    }
    if param == ParamName::KappaB && !b.log {
        return Err(format!(
            "{}: a branch in {} must be logarithmic (\"log\": true): on a linear coordinate \
             the curvature rate's growth as kappa_b^(-1/2) reads as a runaway",
            key("log"),
            b.param
        ));
    }
    for (k, v) in [("from", b.from), ("to", b.to)] {
        if !v.is_finite() {
            return Err(format!("{} = {}: must be finite", key(k), Exact(v)));
        }
    }
    if b.from == b.to {
        return Err(format!(
            "{} = {}: must differ from from = {}",
            key("to"),
            b.to,
            b.from
        ));
    }
    if b.log && !(b.from > 0.0 && b.to > 0.0) {
        return Err(format!(
            "{}: a logarithmic branch needs from > 0 and to > 0 (from = {}, to = {})",
            key("log"),
            b.from,
            b.to
        ));
    }
    let companion = validate_companion(b, param, si.is_some(), at)?;
    let groups_at = |v: f64| match &si {
        Some(axis) => axis.groups_at(v),
        None => {
            let mut p = params.with(param, v);
            if let Some(c) = companion {
                p.set(c.param, c.ratio * v);
            }
            p
        }
    };
    for (k, v) in [("from", b.from), ("to", b.to)] {
        admissible(si.as_ref(), || groups_at(v), v)
            .map_err(|e| format!("{} = {}: gives {e}", key(k), Exact(v)))?;
    }
    let (lo, hi) = (b.from.min(b.to), b.from.max(b.to));
    for (k, &m) in b.marks.iter().enumerate() {
        // A branch in κ̄_b may mark κ̄_b = 0: the fluid model at its groups.
        let fluid = param == ParamName::KappaB && m == 0.0;
        if !(fluid || (m >= lo && m <= hi)) {
            return Err(format!(
                "{}[{k}] = {}: allowed range is [{}, {}] (between from and to)",
                key("marks"),
                Exact(m),
                Exact(lo),
                Exact(hi)
            ));
        }
    }
    if let Some(own) = &b.solver {
        only_its_methods_setting(own, scene_solver.method.as_deref(), &key("solver"))?;
    }
    let solver = merge_solver(scene_solver, b.solver.as_ref()).map_err(|e| {
        let prefix = if b.solver.is_some() {
            key("solver")
        } else {
            "solver".into()
        };
        format!("{prefix}.{e}")
    })?;
    let coordinate = |v: f64| match (&si, b.log) {
        (_, true) => v.ln(),
        (Some(axis), false) => v / axis.unit_value(),
        (None, false) => v,
    };
    let unit = match (&si, b.log) {
        (_, true) => format!("ln {}", b.param),
        (Some(axis), false) => {
            format!("{} / {:e} {}", b.param, axis.unit_value(), axis.name.unit())
        }
        (None, false) => b.param.clone(),
    };
    let length = (coordinate(b.to) - coordinate(b.from)).abs();
    let solver = fit_first_step(solver, b, scene_solver, at, length, &unit)?;
    let track = validate_track(params, b, param, companion, si.is_some(), at)?;
    if bending {
        // No branch with bending starts at the free sphere: its point contact has no edge.
        let start = groups_at(b.from);
        if start.gamma * start.rho_l == 0.0 && b.track.is_none() {
            let key = match param {
                ParamName::RhoL | ParamName::Gamma => key("from"),
                _ if si.is_some() => "si".to_string(),
                _ if start.rho_l == 0.0 => "params.rho_l".to_string(),
                _ => "params.gamma".to_string(),
            };
            return Err(format!(
                "{key}: the branch starts at rho_l = {}, gamma = {}, the free sphere, whose \
                 point contact has no edge for bending to start from (MODEL.md §11): start \
                 where there is binding, and walk towards 0",
                Exact(start.rho_l),
                Exact(start.gamma)
            ));
        }
        if !matches!(solver.method, crate::cell::Method::Adaptive { .. }) {
            return Err(format!(
                "{}: bending needs the adaptive method (\"method\": \"adaptive\")",
                if b.solver.as_ref().is_some_and(|s| s.method.is_some()) {
                    key("solver.method")
                } else {
                    "solver.method".into()
                }
            ));
        }
        if b.track == Some(TrackFile::Fold) {
            return Err(format!(
                "{}: tracked folds are {BENDING_NOT_YET}",
                key("track")
            ));
        }
        if b.track.is_some() && b.marks.contains(&0.0) && param == ParamName::KappaB {
            return Err(format!(
                "{}: a tracked kink's mark at kappa_b = 0 (the fluid model) is not supported; \
                 track the fluid kink in a scene of its own",
                key("marks")
            ));
        }
        if b.start.is_some() {
            return Err(format!(
                "{}: a branch with bending starts from its own solve at its start values, \
                 not from a saved point",
                key("start")
            ));
        }
    }
    let start = match &b.start {
        None => None,
        Some(file) => Some(saved_start(&groups_at(b.from), track, file, at)?),
    };
    let name = b.name.clone().unwrap_or_else(|| b.param.clone());
    check_name(&key("name"), &name, false)?;
    Ok(BranchSpec {
        name,
        param,
        si,
        from: b.from,
        to: b.to,
        log: b.log,
        marks: b.marks.clone(),
        companion,
        solver,
        events: b.events,
        track,
        full_marks: true,
        sensitivities: false,
        drawn: Vec::new(),
        start,
        kappa_b,
    })
}

/// A branch's own bending stiffness, checked: `kappa_b` in a group scene, or
/// `bending_modulus` in an SI scene (which then also goes into its SI axis's inputs).
fn own_bending(b: &BranchFile, si: Option<&mut SiAxis>, at: &str) -> Result<Option<f64>, String> {
    let check = |k: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(format!(
                "{at}.{k} = {}: allowed range is finite, >= 0",
                Exact(v)
            ))
        }
    };
    match (si, b.kappa_b, b.bending_modulus) {
        (_, None, None) => Ok(None),
        (None, Some(k), None) => check("kappa_b", k).map(Some),
        (None, _, Some(_)) => Err(format!(
            "{at}.bending_modulus: an SI input, for an SI scene; in a scene of groups give kappa_b"
        )),
        (Some(_), Some(_), _) => Err(format!(
            "{at}.kappa_b: in an SI scene give the branch's bending_modulus (J)"
        )),
        (Some(axis), None, Some(m)) => {
            axis.base.bending_modulus = check("bending_modulus", m)?;
            let groups = axis
                .base
                .checked_groups()
                .map_err(|e| format!("{at}.bending_modulus = {}: gives {e}", Exact(m)))?;
            Ok(Some(groups.kappa_b))
        }
    }
}

/// What a branch or map axis named `name` sweeps: its group, or (in an SI scene) its SI
/// input with the scene's other inputs; the group is then the first one the input enters.
pub(super) fn swept(
    si: Option<&SiParams>,
    name: &str,
    at: &str,
) -> Result<(ParamName, Option<SiAxis>), String> {
    match si {
        None => ParamName::parse(name).map(|p| (p, None)).ok_or_else(|| {
            let allowed: Vec<&str> = ParamName::EVERY.iter().map(|p| p.as_str()).collect();
            format!(
                "{at}.param = {name:?}: allowed are {} (or give \"si\" and sweep an SI input)",
                allowed.join(", ")
            )
        }),
        Some(base) => SiName::parse(name)
            .map(|n| {
                (
                    n.groups()[0],
                    Some(SiAxis {
                        name: n,
                        base: *base,
                    }),
                )
            })
            .ok_or_else(|| {
                let allowed: Vec<&str> = SiName::EVERY.iter().map(|n| n.as_str()).collect();
                format!(
                    "{at}.param = {name:?}: in an SI scene a branch sweeps an SI input: allowed are {}",
                    allowed.join(", ")
                )
            }),
    }
}

/// Whether the model takes the swept value `v`: an SI axis judges its SI inputs there
/// (so that a rejection names them), else the groups at `v` (from `groups`) are judged.
pub(super) fn admissible(
    axis: Option<&SiAxis>,
    groups: impl FnOnce() -> Params,
    v: f64,
) -> Result<(), String> {
    match axis {
        Some(axis) => axis
            .inputs_at(v)
            .checked_groups()
            .map(|_| ())
            .map_err(|e| e.to_string()),
        None => groups().validate().map_err(|e| e.to_string()),
    }
}

/// A branch's saved start: the point's groups must be the branch's groups at its start
/// (the group a tracked event leaves free excepted).
pub(super) fn saved_start(
    expected: &Params,
    track: Option<Track>,
    file: &StartFile,
    at: &str,
) -> Result<Start, String> {
    let point = saved::load_point(&file.from, &file.branch, file.point)
        .map_err(|e| format!("{at}.start: {e}"))?;
    let (saved, unknowns) = (point.params, point.unknowns);
    let free = match track {
        Some(Track::Kink) => Some(ParamName::RhoL),
        Some(Track::Fold { param, .. }) => Some(param),
        None => None,
    };
    for name in ParamName::ALL.into_iter().filter(|n| Some(*n) != free) {
        let (a, e) = (saved.get(name), expected.get(name));
        if (a - e).abs() > 1e-12 * e.abs().max(1e-300) {
            return Err(format!(
                "{at}.start: point {} of branch {} in {} has {name} = {a}, but the branch starts at {name} = {e}",
                file.point,
                file.branch,
                file.from.display()
            ));
        }
    }
    Ok(Start {
        from: Some(file.from.clone()),
        unknowns,
        rho_l: saved.rho_l,
        bending: None,
    })
}

/// The first step against the branch's length in its continuation coordinate: a `ds`
/// given longer than the branch is an error; the default is shortened to fit.
pub(super) fn fit_first_step(
    solver: BranchSolver,
    b: &BranchFile,
    scene_solver: &SolverFile,
    at: &str,
    length: f64,
    unit: &str,
) -> Result<BranchSolver, String> {
    let c = &solver.continuation;
    if c.ds() <= length {
        return Ok(solver);
    }
    let key = if b.solver.as_ref().and_then(|s| s.ds).is_some() {
        Some(format!("{at}.solver.ds"))
    } else {
        scene_solver.ds.map(|_| "solver.ds".to_string())
    };
    if let Some(key) = key {
        return Err(format!(
            "{key} = {}: longer than {at} ({length} in {unit}); allowed range is (0, {length}]",
            c.ds()
        ));
    }
    let ds = length.max(c.ds_min());
    let continuation = c
        .to_builder()
        .ds(ds)
        .ds_max(c.ds_max().max(ds))
        .build()
        .map_err(|e| format!("{at}.solver.{e}"))?;
    Ok(BranchSolver {
        continuation,
        ..solver
    })
}

/// Where a scene may not name the bending stiffness yet.
pub(super) const BENDING_NOT_YET: &str = "not supported with bending (kappa_b, bending_modulus) \
    yet: sweep kappa_b itself, or any group at a fixed kappa_b";

pub(super) fn validate_companion(
    b: &BranchFile,
    param: ParamName,
    si: bool,
    at: &str,
) -> Result<Option<Companion>, String> {
    let Some(c) = &b.companion else {
        return Ok(None);
    };
    if si {
        return Err(format!(
            "{at}.companion: not available in an SI scene (an SI input moves every group it enters by itself)"
        ));
    }
    if c.param == ParamName::KappaB {
        return Err(format!(
            "{at}.companion.param = \"kappa_b\": {BENDING_NOT_YET}"
        ));
    }
    if c.param == param {
        return Err(format!(
            "{at}.companion.param = {}: must differ from the swept param",
            c.param
        ));
    }
    if !(c.ratio.is_finite() && c.ratio > 0.0) {
        return Err(format!(
            "{at}.companion.ratio = {}: allowed range is finite, > 0",
            c.ratio
        ));
    }
    Ok(Some(Companion {
        param: c.param,
        ratio: c.ratio,
    }))
}

pub(super) fn validate_track(
    params: &Params,
    b: &BranchFile,
    param: ParamName,
    companion: Option<Companion>,
    si: bool,
    at: &str,
) -> Result<Option<Track>, String> {
    let fold_keys =
        |k: &str| format!("{at}.{k}: fold_param and fold_to go with \"track\": \"fold\"");
    if b.fold_param == Some(ParamName::KappaB) {
        return Err(format!("{at}.fold_param = \"kappa_b\": {BENDING_NOT_YET}"));
    }
    match (b.track, b.fold_param, b.fold_to) {
        (None, None, None) => Ok(None),
        (None, _, _) => Err(fold_keys("fold_param")),
        (Some(TrackFile::Kink), None, None) => {
            if param == ParamName::RhoL || companion.is_some_and(|c| c.param == ParamName::RhoL) {
                return Err(format!(
                    "{at}.param = rho_l: a tracked kink has rho_l free; sweep another group"
                ));
            }
            Ok(Some(Track::Kink))
        }
        (Some(TrackFile::Kink), _, _) => Err(fold_keys("track")),
        (Some(TrackFile::Fold), Some(_), Some(_)) if si => Err(format!(
            "{at}.track: a tracked fold is not available in an SI scene yet (its fold_param is a group)"
        )),
        (Some(TrackFile::Fold), Some(fp), Some(to)) => {
            if fp == param || companion.is_some_and(|c| c.param == fp) {
                return Err(format!(
                    "{at}.fold_param = {fp}: must differ from the swept groups"
                ));
            }
            let start = params.get(fp);
            if !to.is_finite() || to == start {
                return Err(format!(
                    "{at}.fold_to = {to}: must be finite and differ from the scene value {fp} = {start}"
                ));
            }
            params
                .with(fp, to)
                .validate()
                .map_err(|e| format!("{at}.fold_to = {}: gives {e}", Exact(to)))?;
            Ok(Some(Track::Fold { param: fp, to }))
        }
        (Some(TrackFile::Fold), _, _) => Err(format!(
            "{at}.track: \"track\": \"fold\" needs fold_param and fold_to"
        )),
    }
}

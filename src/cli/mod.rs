//! The command-line front end: turns arguments into library calls, results into printed
//! lines and files, and errors into exit codes (0 success, 1 a computation that did not
//! succeed, 2 bad input). The binary parses the arguments and calls these; the Python
//! package calls [`durable_sweep`] for its `sweep(out=...)`.

mod commands;
mod outdir;
mod progress;
mod sweep;

pub use commands::{accuracy_command, solve_command};

pub use sweep::{durable_sweep, sweep_command, DurableSweep, Interrupts, SweepReport};

use crate::cell::Method;
use crate::model::{ParamName, Params, SiName, SiParams};

/// An error with its exit code class.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: exit code 2.
    #[error("{0}")]
    Input(String),
    /// A computation that did not succeed: exit code 1.
    #[error("{0}")]
    Failed(String),
    /// A run its caller stopped (its finished jobs on disk, resumable): exit code 130.
    #[error("{0}")]
    Stopped(String),
    /// A result that is printed but not valid: exit code 1.
    #[error("{why}")]
    Invalid {
        /// The result, printed on stdout all the same.
        output: String,
        /// Why it is not valid.
        why: String,
    },
}

impl CliError {
    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Failed(_) | CliError::Invalid { .. } => 1,
            CliError::Stopped(_) => 130,
        }
    }
}

/// A point of an earlier sweep to start from.
pub struct Saved {
    /// Its groups.
    pub params: Params,
    /// Its SI inputs, where it was computed in SI.
    pub si: Option<SiParams>,
    /// Its unknowns.
    pub unknowns: crate::cell::Unknowns,
    /// Where it is, in words.
    pub label: String,
}

/// Point `point` of branch `branch` in the summary.json `file`.
pub fn load_saved(file: &std::path::Path, branch: &str, point: usize) -> Result<Saved, CliError> {
    let saved = crate::scene::saved::load_point(file, branch, point)
        .map_err(|e| CliError::Input(e.to_string()))?;
    Ok(Saved {
        params: saved.params,
        si: saved.si,
        unknowns: saved.unknowns,
        label: format!("point {point} of branch {branch} in {}", file.display()),
    })
}

/// The state to solve at: a saved point (its groups, or its SI inputs where it was in SI)
/// with `--set` or `--si` assignments on top, or the defaults with them. The SI inputs
/// where the state is in SI.
pub fn state_from(
    saved: Option<&Saved>,
    sets: &[String],
    si_sets: &[String],
) -> Result<(Params, Option<SiParams>), CliError> {
    match (
        saved.and_then(|s| s.si.map(|si| (s, si))),
        si_sets.is_empty(),
    ) {
        (Some((s, _)), _) if !sets.is_empty() => Err(CliError::Input(format!(
            "--set: {} is in SI units: change it with --si NAME=VALUE",
            s.label
        ))),
        (Some((_, si)), _) => {
            let (si, groups) = si_on(si, si_sets)?;
            Ok((groups, Some(si)))
        }
        (None, false) => match saved {
            Some(s) => Err(CliError::Input(format!(
                "--si: {} is in groups: change it with --set NAME=VALUE",
                s.label
            ))),
            None => {
                let (si, groups) = si_from_sets(si_sets)?;
                Ok((groups, Some(si)))
            }
        },
        (None, true) => {
            let base = saved.map_or_else(Params::default, |s| s.params);
            Ok((apply_sets(base, sets)?, None))
        }
    }
}

/// One `--FLAG NAME=VALUE` assignment: the name parsed by `parse` (whose allowed names,
/// `allowed`, an unknown one is told), and the value.
fn assignment<T>(
    flag: &str,
    set: &str,
    what: &str,
    parse: impl Fn(&str) -> Option<T>,
    allowed: &[&str],
) -> Result<(T, f64), CliError> {
    let (name, value) = set
        .split_once('=')
        .ok_or_else(|| CliError::Input(format!("--{flag} {set}: expected NAME=VALUE")))?;
    let named = parse(name.trim()).ok_or_else(|| {
        CliError::Input(format!(
            "--{flag} {set}: unknown {what} '{name}' (allowed: {})",
            allowed.join(", ")
        ))
    })?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| CliError::Input(format!("--{flag} {set}: '{value}' is not a number")))?;
    if !v.is_finite() {
        // 1e309 parses to infinity: say what was given, not "inf".
        return Err(CliError::Input(format!(
            "--{flag} {set}: '{}' is not a finite number (a double reaches about 1.8e308)",
            value.trim()
        )));
    }
    Ok((named, v))
}

/// The names of `sets` (`NAME=VALUE`), refused where one is given twice.
fn once_each(flag: &str, sets: &[String]) -> Result<(), CliError> {
    for (i, set) in sets.iter().enumerate() {
        let name = |s: &str| s.split_once('=').map(|(n, _)| n.trim().to_string());
        if let Some(n) = name(set) {
            if let Some(first) = sets[..i].iter().find(|s| name(s).as_deref() == Some(&n)) {
                return Err(CliError::Input(format!(
                    "--{flag} {n} is given twice ({first}, then {set}): give it once"
                )));
            }
        }
    }
    Ok(())
}

/// Apply `NAME=VALUE` assignments to `base` and validate.
pub fn apply_sets(base: Params, sets: &[String]) -> Result<Params, CliError> {
    let mut p = base;
    let allowed = ParamName::EVERY.map(|p| p.as_str());
    once_each("set", sets)?;
    for set in sets {
        let (param, v) = assignment("set", set, "parameter", ParamName::parse, &allowed)?;
        p.set(param, v);
    }
    p.validate()
        .map_err(|e| CliError::Input(format!("--set: {e}")))?;
    Ok(p)
}

/// The SI inputs from `--si NAME=VALUE` assignments on the thesis' physical state,
/// checked (with their groups).
pub fn si_from_sets(sets: &[String]) -> Result<(SiParams, Params), CliError> {
    si_on(SiParams::default(), sets)
}

/// `--si NAME=VALUE` assignments on `base`, checked (with their groups).
fn si_on(base: SiParams, sets: &[String]) -> Result<(SiParams, Params), CliError> {
    let mut si = base;
    let allowed = SiName::EVERY.map(|n| n.as_str());
    once_each("si", sets)?;
    for set in sets {
        let (input, v) = assignment("si", set, "SI input", SiName::parse, &allowed)?;
        si.set(input, v);
    }
    let groups = si
        .checked_groups()
        .map_err(|e| CliError::Input(format!("--si: {e}")))?;
    Ok((si, groups))
}

/// `cellad-cont groups`: the groups and scales of SI inputs, without solving.
pub fn groups_command(si: &SiParams, groups: &Params, json: bool) -> String {
    if json {
        let mut v = serde_json::json!({});
        crate::output::table::add_si(&mut v, si, None);
        return v.to_string();
    }
    crate::output::table::groups_table(si, groups)
}

/// The integration method from `--method`, `--steps`, `--tol`.
pub fn method_from_args(
    method: &str,
    steps: Option<usize>,
    tol: Option<f64>,
) -> Result<Method, CliError> {
    match (method, steps, tol) {
        ("rk4", _, Some(_)) => Err(CliError::Input(
            "--tol applies to --method adaptive, not rk4".into(),
        )),
        ("adaptive", Some(_), _) => Err(CliError::Input(
            "--steps applies to --method rk4, not adaptive".into(),
        )),
        _ => Method::parse(method, steps, tol).map_err(|e| CliError::Input(format!("--{e}"))),
    }
}

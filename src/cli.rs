//! Command-line front end: turns arguments into library calls and errors into exit codes
//! (0 success, 1 a computation that did not succeed, 2 bad input).

use crate::cell::{solve::sphere_guess, Method, SolverSettings};
use crate::model::{ParamName, Params};
use crate::report::solution::{solve_json, solve_table};

/// An error with its exit code class.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: exit code 2.
    #[error("{0}")]
    Input(String),
    /// A computation that did not succeed: exit code 1.
    #[error("{0}")]
    Failed(String),
}

impl CliError {
    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

/// Apply `NAME=VALUE` assignments to the defaults and validate.
pub fn params_from_sets(sets: &[String]) -> Result<Params, CliError> {
    let mut p = Params::default();
    for set in sets {
        let (name, value) = set
            .split_once('=')
            .ok_or_else(|| CliError::Input(format!("--set {set}: expected NAME=VALUE")))?;
        let param = ParamName::parse(name.trim()).ok_or_else(|| {
            CliError::Input(format!(
                "--set {set}: unknown parameter '{name}' (allowed: {})",
                ParamName::ALL.map(|p| p.as_str()).join(", ")
            ))
        })?;
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| CliError::Input(format!("--set {set}: '{value}' is not a number")))?;
        p.set(param, v);
    }
    p.validate()
        .map_err(|e| CliError::Input(format!("--set: {e}")))?;
    Ok(p)
}

/// The integration method from `--method`, `--steps`, `--tol`.
pub fn method_from_args(
    method: &str,
    steps: Option<usize>,
    tol: Option<f64>,
) -> Result<Method, CliError> {
    match method {
        "rk4" => {
            if tol.is_some() {
                return Err(CliError::Input(
                    "--tol applies to --method adaptive, not rk4".into(),
                ));
            }
            let steps = steps.unwrap_or(200);
            if !(4..=1_000_000).contains(&steps) {
                return Err(CliError::Input(format!(
                    "--steps {steps}: allowed range is 4 ..= 1000000"
                )));
            }
            Ok(Method::Rk4 { steps })
        }
        "adaptive" => {
            if steps.is_some() {
                return Err(CliError::Input(
                    "--steps applies to --method rk4, not adaptive".into(),
                ));
            }
            let tol = tol.unwrap_or(1e-12);
            if !(tol.is_finite() && (1e-15..=1e-2).contains(&tol)) {
                return Err(CliError::Input(format!(
                    "--tol {tol}: allowed range is 1e-15 ..= 1e-2"
                )));
            }
            Ok(Method::Adaptive { tol })
        }
        other => Err(CliError::Input(format!(
            "--method {other}: allowed values are rk4, adaptive"
        ))),
    }
}

/// `cellad-cont solve`: one solution from the free-sphere guess; prints JSON or a table.
pub fn solve_command(params: &Params, method: Method, json: bool) -> Result<String, CliError> {
    let settings = SolverSettings {
        method,
        ..Default::default()
    };
    let solution = crate::cell::solve(params, &sphere_guess(params), &settings).map_err(|e| {
        CliError::Failed(format!(
            "{e}. The free-sphere guess may be too far from this solution: reach it by continuation \
             (cellad-cont sweep with a branch towards these parameters)"
        ))
    })?;
    Ok(if json {
        solve_json(&solution).to_string()
    } else {
        solve_table(&solution)
    })
}

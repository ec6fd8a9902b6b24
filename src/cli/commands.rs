//! The commands `solve` and `accuracy` (`sweep` has its own module).

use super::outdir::{prepare_dirs, Kind};
use super::CliError;
use crate::cell::{sensitivity, Method, SolverSettings, Violation};
use crate::model::{Params, SiParams};
use crate::output::table::point_json;
use crate::output::{self, table};
use crate::results::{Point, FREE_SPHERE_ROUTE};
use crate::run::accuracy;
use crate::run::point::{solve_point, PointError};
use std::path::Path;

/// `cellad-cont solve`: one solution, from a saved point where one is given (else, or
/// where that fails, as [`crate::run::reach::solve_reaching`] finds it); prints JSON or a table.
pub fn solve_command(
    params: &Params,
    si: Option<&SiParams>,
    method: Method,
    json: bool,
    with_sensitivities: bool,
    saved: Option<&super::Saved>,
) -> Result<String, CliError> {
    let settings = SolverSettings {
        method,
        ..Default::default()
    };
    if params.kappa_b != 0.0 && with_sensitivities {
        return Err(CliError::Input(
            "--sensitivities: not supported with bending (kappa_b > 0) yet".into(),
        ));
    }
    let spinner = super::progress::Spinner::new();
    let point = solve_point(
        params,
        &settings,
        saved.map(|s| (&s.unknowns, s.label.as_str())),
        &|param, value| spinner.point(param, value),
    )
    .map_err(|e| match e {
        PointError::Input(why) => CliError::Input(why),
        PointError::Failed(why) => CliError::Failed(why),
    })?;
    drop(spinner);
    let output = match (&point, json) {
        (Point::Fluid { solution, route }, _) if with_sensitivities => {
            return with_sensitivities_of(solution, route, si, json)
        }
        (_, true) => point_json(&point, si).to_string(),
        (Point::Fluid { solution, route }, false) => {
            format!("{}  reached {route}\n", table::solve_table(solution, si))
        }
        (Point::FreeSphere { sphere, .. }, false) => {
            format!(
                "{}  {FREE_SPHERE_ROUTE}\n",
                table::solve_table(sphere, None)
            )
        }
        (
            Point::Bending {
                bending,
                fluid,
                violations,
                ..
            },
            false,
        ) => match si {
            Some(si) => format!(
                "{}{}",
                table::groups_table(si, params),
                table::bending_table(bending, fluid, violations, Some(si))
            ),
            None => table::bending_table(bending, fluid, violations, None),
        },
    };
    judged(output, point.violations())
}

/// A fluid solution printed with its sensitivities (`--sensitivities`).
fn with_sensitivities_of(
    solution: &crate::cell::Solution,
    route: &str,
    si: Option<&SiParams>,
    json: bool,
) -> Result<String, CliError> {
    let sensitivities = sensitivity::sides(solution, si).map(|(sets, _)| sets);
    let output = if json {
        let mut v = table::solve_json(solution, si);
        v["route"] = route.to_string().into();
        match &sensitivities {
            Ok(sets) => {
                v["sensitivities"] = serde_json::to_value(sets).expect("sensitivities serialise")
            }
            Err(e) => v["sensitivities"] = serde_json::json!({ "error": e.to_string() }),
        }
        v.to_string()
    } else {
        let sets = match &sensitivities {
            Ok(sets) => table::sensitivities_table(sets),
            _ => String::new(),
        };
        format!(
            "{}  reached {route}\n{sets}",
            table::solve_table(solution, si)
        )
    };
    if let Err(e) = sensitivities {
        return Err(CliError::Invalid {
            output,
            why: e.to_string(),
        });
    }
    judged(output, &solution.violations)
}

/// The printed `output`, or where `violations` are found, it with an error naming them.
fn judged(output: String, violations: &[Violation]) -> Result<String, CliError> {
    if violations.is_empty() {
        return Ok(output);
    }
    let why: Vec<String> = violations
        .iter()
        .map(|v| format!("{v} ({})", v.name()))
        .collect();
    Err(CliError::Invalid {
        output,
        why: format!("the solution is not valid: {}", why.join("; ")),
    })
}

/// `cellad-cont accuracy`: error against run time at one parameter set (its reference
/// solved from a saved point where one is given); writes DIR/accuracy.json and
/// DIR/accuracy.svg and returns the table.
pub fn accuracy_command(
    params: &Params,
    out: &Path,
    saved: Option<&super::Saved>,
) -> Result<String, CliError> {
    let files = ["accuracy.json".to_string(), "accuracy.svg".to_string()];
    let taken = prepare_dirs(&[out.to_path_buf()], Kind::Accuracy, &[files.to_vec()])?;
    if let Some(kept) = taken.first().map(|t| t.foreign()).filter(|f| !f.is_empty()) {
        eprintln!(
            "note: {} holds files that cellad-cont did not write, kept as they are: {}",
            out.display(),
            kept.join(", ")
        );
    }
    let report = match params.kappa_b > 0.0 {
        true => accuracy::bending_accuracy(params),
        false => accuracy::accuracy(params, saved.map(|s| &s.unknowns)),
    }
    .map_err(|e| CliError::Failed(e.to_string()))?;
    let json = serde_json::to_string_pretty(&report).expect("report serialises") + "\n";
    let svg =
        output::charts::accuracy_chart(&report).map_err(|e| CliError::Failed(e.to_string()))?;
    output::write_atomic(out, "accuracy.json", json.as_bytes())
        .and_then(|_| output::write_atomic(out, "accuracy.svg", svg.as_bytes()))
        .map_err(|e| CliError::Failed(format!("writing {}: {e}", out.display())))?;
    Ok(format!(
        "{}\nwrote {}",
        table::accuracy_table(&report),
        out.display()
    ))
}

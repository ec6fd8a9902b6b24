//! The commands `solve` and `accuracy` (`sweep` has its own module).

use super::outdir::{prepare_dirs, Kind};
use super::CliError;
use cellad::cell::{sensitivity, Method, SolverSettings, Violation};
use cellad::model::{Params, SiParams};
use cellad::output::{self, table};
use cellad::run::{accuracy, bending, reach};
use std::path::Path;

/// `cellad-cont solve`: one solution, from a saved point where one is given (else, or
/// where that fails, as [`reach::solve_reaching`] finds it); prints JSON or a table.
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
    if params.kappa_b != 0.0 {
        return bending_solve(params, si, &settings, json, with_sensitivities);
    }
    let from_saved = saved.and_then(|s| {
        cellad::cell::solve(params, &s.unknowns, &settings)
            .ok()
            .map(|solution| (solution, format!("from {}", s.label)))
    });
    let spinner = super::progress::Spinner::new();
    let (solution, route) = match from_saved {
        Some(found) => found,
        None => reach::solve_reaching_with(params, &settings, &|param, value| {
            spinner.point(param, value)
        })
        .map(|(s, route)| (s, route.to_string()))
        .map_err(|e| {
            CliError::Failed(format!(
                "{e} (neither from the free-sphere guess nor by continuation)"
            ))
        })?,
    };
    drop(spinner);
    let sensitivities =
        with_sensitivities.then(|| sensitivity::sides(&solution, si).map(|(sets, _)| sets));
    let output = if json {
        let mut v = table::solve_json(&solution, si);
        v["route"] = route.to_string().into();
        match &sensitivities {
            Some(Ok(sets)) => {
                v["sensitivities"] = serde_json::to_value(sets).expect("sensitivities serialise")
            }
            Some(Err(e)) => v["sensitivities"] = serde_json::json!({ "error": e.to_string() }),
            None => {}
        }
        v.to_string()
    } else {
        let sets = match &sensitivities {
            Some(Ok(sets)) => table::sensitivities_table(sets),
            _ => String::new(),
        };
        format!(
            "{}  reached {route}\n{sets}",
            table::solve_table(&solution, si)
        )
    };
    if let Some(Err(e)) = sensitivities {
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

/// `solve` with κ̄_b > 0 (MODEL.md §11): the fluid solution at the same groups, then the
/// bending one ([`bending::solve_bending`]); printed beside each other.
fn bending_solve(
    params: &Params,
    si: Option<&SiParams>,
    settings: &SolverSettings,
    json: bool,
    with_sensitivities: bool,
) -> Result<String, CliError> {
    if with_sensitivities {
        return Err(CliError::Input(
            "--sensitivities: not supported with bending (kappa_b > 0) yet".into(),
        ));
    }
    if !matches!(settings.method, Method::Adaptive { .. }) {
        return Err(CliError::Input(
            "--method rk4: not supported with bending (kappa_b > 0) yet; the adaptive method is"
                .into(),
        ));
    }
    let spinner = super::progress::Spinner::new();
    let outcome = bending::solve_bending(params, settings);
    drop(spinner);
    let (b, fluid) = match outcome.map_err(CliError::Failed)? {
        bending::BendingOutcome::FreeSphere(sphere) => {
            let note = "the free sphere: without binding it solves the shape equation for every \
                        kappa_b (C = 4, G = 0), with a point contact and no edge";
            return Ok(if json {
                let mut v = table::solve_json(&sphere, None);
                v["params"]["kappa_b"] = params.kappa_b.into();
                v["route"] = note.into();
                v.to_string()
            } else {
                format!("{}  {note}\n", table::solve_table(&sphere, None))
            });
        }
        bending::BendingOutcome::Solved { bending, fluid } => (bending, fluid),
    };
    let tol = settings.method.accuracy();
    let rows = b
        .profile(tol)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let violations = b.violations(&rows, tol);
    // With SI inputs, the inputs, groups and scales, and the observables in SI.
    let output = match (json, si) {
        (true, si) => {
            let mut v = table::bending_json(&b, &fluid, &violations, tol);
            if let Some(si) = si {
                table::add_si(&mut v, si, Some(&b.observables));
            }
            v.to_string()
        }
        (false, Some(si)) => format!(
            "{}{}",
            table::groups_table(si, params),
            table::bending_table(&b, &fluid, &violations, Some(si))
        ),
        (false, None) => table::bending_table(&b, &fluid, &violations, None),
    };
    judged(output, &violations)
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

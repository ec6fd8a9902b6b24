//! Tables and JSON that `solve` and `accuracy` print.

use crate::cell::{Quantity, Solution};
use crate::model::ParamName;
use crate::results::{AccuracyReport, SolutionRecord};

/// `solve --json` output: the record plus wall time.
pub fn solve_json(s: &Solution) -> serde_json::Value {
    let mut v = serde_json::to_value(SolutionRecord::new(s)).expect("records serialise");
    v["wall_ms"] = serde_json::json!(s.work.wall_ms);
    v
}

/// A readable table of parameters, observables and identities.
pub fn solve_table(s: &Solution) -> String {
    let o = &s.observables;
    let mut out = String::from("parameters\n");
    for name in ParamName::ALL {
        out.push_str(&format!(
            "  {:<8} {:>14.6e}   {}\n",
            name.as_str(),
            s.params.get(name),
            name.description()
        ));
    }
    out.push_str("solution\n");
    for q in Quantity::OBSERVABLES {
        out.push_str(&format!(
            "  {:<10} {:>18.12}   {}\n",
            q.name(),
            q.of(o),
            q.title()
        ));
    }
    out.push_str("checks\n");
    for q in Quantity::CHECKS {
        out.push_str(&format!("  {:<20} {:>10.2e}\n", q.name(), q.of(o)));
    }
    let validity = if s.is_valid() {
        "valid".to_string()
    } else {
        let names: Vec<&str> = s.violations.iter().map(|v| v.name()).collect();
        format!("INVALID: {}", names.join(", "))
    };
    out.push_str(&format!(
        "  {validity}; {} Newton iterations, {} shooting integrations, {:.1} ms\n",
        s.work.newton_iterations, s.work.shooting_integrations, s.work.wall_ms
    ));
    out
}

/// The accuracy report as a table.
pub fn accuracy_table(r: &AccuracyReport) -> String {
    let mut out = format!(
        "reference (adaptive, tol 1e-14): F_ad = {:.15}, height = {:.15}, p_f = {:.15}\n",
        r.reference.observables.f_ad, r.reference.observables.height, r.reference.observables.p_f
    );
    for m in &r.methods {
        out.push_str(&format!(
            "\n{} (observed order {:.2} in the number of steps)\n",
            m.method, m.observed_order
        ));
        out.push_str("  setting      steps   wall [ms]   err F_ad    err height  err p_f\n");
        for run in &m.runs {
            let setting = match (run.steps, run.tol) {
                (Some(n), _) => format!("n = {n}"),
                (_, Some(t)) => format!("tol = {t:.0e}"),
                _ => String::new(),
            };
            out.push_str(&format!(
                "  {setting:<12} {:>5}   {:>9.3}   {:>9.2e}   {:>9.2e}   {:>9.2e}\n",
                run.integration_steps,
                run.wall_s * 1e3,
                run.error_f_ad,
                run.error_height,
                run.error_p_f
            ));
        }
    }
    out
}

//! One solution as a JSON object (the `solve --json` schema, reused by sweep points) and
//! as a readable table.

use crate::cell::{Observables, Solution};
use crate::model::{ParamName, Params};
use serde::Serialize;

/// The observables of a solution with its validity, as written in JSON.
#[derive(Debug, Clone, Serialize)]
pub struct SolutionRecord {
    /// The seven groups.
    pub params: Params,
    /// Always true for a record of a solution (failures are errors, not records).
    pub converged: bool,
    /// No validity condition is violated.
    pub valid: bool,
    /// Names of violated conditions.
    pub violations: Vec<&'static str>,
    /// Observables and identities.
    #[serde(flatten)]
    pub observables: Observables,
    /// Newton iterations.
    pub newton_iterations: u64,
}

impl SolutionRecord {
    /// Record of a solution.
    pub fn new(s: &Solution) -> Self {
        SolutionRecord {
            params: s.params,
            converged: true,
            valid: s.is_valid(),
            violations: s.violations.iter().map(|v| v.name()).collect(),
            observables: s.observables,
            newton_iterations: s.work.newton_iterations,
        }
    }
}

impl SolutionRecord {
    /// A quantity by its curve name ("F_ad", "F_ad_km", "p_f", "p_m", "height", "rho_l").
    pub fn value(&self, name: &str) -> Option<f64> {
        let o = &self.observables;
        match name {
            "F_ad" => Some(o.f_ad),
            "F_ad_km" => Some(o.f_ad_km),
            "p_f" => Some(o.p_f),
            "p_m" => Some(o.p_m),
            "height" => Some(o.height),
            "rho_l" => Some(self.params.rho_l),
            _ => None,
        }
    }
}

/// `solve --json` output: the record plus wall time.
pub fn solve_json(s: &Solution) -> serde_json::Value {
    let mut v = serde_json::to_value(SolutionRecord::new(s)).expect("records serialise");
    v["wall_ms"] = serde_json::json!(s.work.wall_ms);
    v
}

/// A readable table of parameters, observables and identities.
pub fn solve_table(s: &Solution) -> String {
    let o = &s.observables;
    let mut out = String::new();
    out.push_str("parameters\n");
    for name in ParamName::ALL {
        out.push_str(&format!(
            "  {:<8} {:>14.6e}   {}\n",
            name.as_str(),
            s.params.get(name),
            name.description()
        ));
    }
    let rows: [(&str, f64, &str); 13] = [
        ("F_ad", o.f_ad, "adhesion force [p_f0 (2r0)^2]"),
        ("F_ad_km", o.f_ad_km, "adhesion force [(K_m/R)(2r0)^2]"),
        ("p_f", o.p_f, "fluid pressure [p_f0]"),
        ("p_c", o.p_c, "contact pressure [p_f0]"),
        ("p_m", o.p_m, "membrane tension sigma"),
        ("height", o.height, "cell height h_T"),
        ("u_c", o.u_c, "contact radius"),
        ("phi_c", o.phi_c, "contact front"),
        ("phi_s", o.phi_s, "shielding front"),
        ("rho_B", o.rho_b, "receptor density on the contact"),
        ("rho_T", o.rho_t, "receptor density at the top"),
        ("lambda_B", o.lambda_b, "stretch at the bottom pole"),
        ("lambda_T", o.lambda_t, "stretch at the top pole"),
    ];
    out.push_str("solution\n");
    for (k, v, d) in rows {
        out.push_str(&format!("  {k:<10} {v:>18.12}   {d}\n"));
    }
    out.push_str("checks\n");
    for (k, v) in [
        ("residual", o.residual),
        ("force_balance_error", o.force_balance_error),
        ("volume_error", o.volume_error),
        ("receptor_error", o.receptor_error),
        ("tension_spread", o.tension_spread),
    ] {
        out.push_str(&format!("  {k:<20} {v:>10.2e}\n"));
    }
    let validity = if s.is_valid() {
        "valid".to_string()
    } else {
        format!(
            "INVALID: {}",
            s.violations
                .iter()
                .map(|v| v.name())
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    out.push_str(&format!(
        "  {validity}; {} Newton iterations, {} shooting integrations, {:.1} ms\n",
        s.work.newton_iterations, s.work.shooting_integrations, s.work.wall_ms
    ));
    out
}

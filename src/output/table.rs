//! Tables and JSON that `solve` and `accuracy` print.

use crate::cell::bending::BendingSolution;
use crate::cell::quantity::SiValues;
use crate::cell::sensitivity::Sensitivities;
use crate::cell::{Observables, Quantity, Solution, Violation};
use crate::format::with_unit;
use crate::model::{ParamName, Params, SiName, SiParams};
use crate::results::{AccuracyReport, SolutionRecord};
use serde_json::json;

/// `solve --json` output: the record plus wall time; with SI inputs also `groups`,
/// `scales` and `si` (MODEL.md §10).
pub fn solve_json(s: &Solution, si: Option<&SiParams>) -> serde_json::Value {
    let mut v = serde_json::to_value(SolutionRecord::new(s)).expect("records serialise");
    v["wall_ms"] = json!(s.work.wall_ms);
    if let Some(si) = si {
        add_si(&mut v, si, Some(&s.observables));
    }
    v
}

/// Add `inputs` (the SI inputs), `groups` (the seven groups), `scales` (length (m),
/// pressure (Pa), force (N)) and, with observables, `si` (their SI values) to a JSON
/// object.
pub fn add_si(v: &mut serde_json::Value, si: &SiParams, observables: Option<&Observables>) {
    let groups = si.groups();
    let scales = si.scales();
    v["inputs"] = serde_json::to_value(si).expect("SI inputs serialise");
    v["groups"] = json!({
        "r0": groups.r0, "zeta": groups.zeta, "kappa": groups.kappa, "gamma": groups.gamma,
        "gamma3": groups.gamma3, "h0": groups.h0, "rho_l": groups.rho_l,
    });
    if groups.kappa_b != 0.0 {
        v["groups"]["kappa_b"] = json!(groups.kappa_b);
    }
    v["scales"] = json!({
        "length": scales.length,
        "pressure": scales.pressure,
        "force": scales.force,
    });
    if let Some(o) = observables {
        v["si"] = serde_json::to_value(SiValues::of(o, si)).expect("SI values serialise");
    }
}

/// The SI inputs, the groups they give and the scales back to SI (`groups`).
pub fn groups_table(si: &SiParams, groups: &Params) -> String {
    let mut out = String::from("SI inputs\n");
    let bending = groups.kappa_b != 0.0;
    let inputs = SiName::EVERY
        .into_iter()
        .filter(|n| bending || *n != SiName::BendingModulus);
    for n in inputs {
        out.push_str(&format!(
            "  {:<14} {:>14.6e} {:<8}  {}\n",
            n.as_str(),
            si.get(n),
            n.unit(),
            n.description()
        ));
    }
    out.push_str("groups\n");
    let names = ParamName::EVERY
        .into_iter()
        .filter(|n| bending || *n != ParamName::KappaB);
    for name in names {
        out.push_str(&format!(
            "  {:<8} {:>14.6e}   {}\n",
            name.as_str(),
            groups.get(name),
            name.description()
        ));
    }
    let scales = si.scales();
    out.push_str(&format!(
        "scales\n  length   {:>14.6e} m    (2 r0 = {})\n  pressure {:>14.6e} Pa   (p_f0 = {})\n  force    {:>14.6e} N    (p_f0 (2 r0)^2 = {})\n",
        scales.length,
        with_unit(scales.length, "m"),
        scales.pressure,
        with_unit(scales.pressure, "Pa"),
        scales.force,
        with_unit(scales.force, "N"),
    ));
    out
}

/// A readable table of parameters, observables and identities; with SI inputs, the SI
/// values with engineering prefixes beside the dimensionless ones.
pub fn solve_table(s: &Solution, si: Option<&SiParams>) -> String {
    let o = &s.observables;
    let mut out = String::new();
    if let Some(si) = si {
        out.push_str("SI inputs\n");
        for n in SiName::ALL {
            out.push_str(&format!(
                "  {:<14} {}\n",
                n.as_str(),
                with_unit(si.get(n), n.unit())
            ));
        }
    }
    out.push_str("parameters\n");
    for name in ParamName::ALL {
        out.push_str(&format!(
            "  {:<8} {:>14.6e}   {}\n",
            name.as_str(),
            s.params.get(name),
            name.description()
        ));
    }
    out.push_str("solution\n");
    let in_si_units = si.map(|si| SiValues::of(o, si));
    for q in Quantity::OBSERVABLES {
        // With SI inputs, a column of SI values (blank for the dimensionless ones).
        let in_si = in_si_units.as_ref().map(|values| {
            values
                .get(*q)
                .zip(q.si_unit())
                .map_or(String::new(), |(v, unit)| with_unit(v, unit))
        });
        let in_si = in_si.map_or(String::new(), |v| format!(" {v:>16}"));
        out.push_str(&format!(
            "  {:<10} {:>18.12}{in_si}   {}\n",
            q.name(),
            q.of(o),
            q.title()
        ));
    }
    out.push_str("checks\n");
    for q in Quantity::CHECKS {
        out.push_str(&format!("  {:<20} {:>10.2e}\n", q.name(), q.of(o)));
    }
    out.push_str(&format!(
        "  {:<20} {:>10.2e}   (valid within {:.2e})\n",
        "estimated_error", s.estimated_error, s.error_bound
    ));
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
        "reference (adaptive, tol {:e}): F_ad = {:.15}, height = {:.15}, p_f = {:.15}\n",
        r.reference_tol,
        r.reference.observables.f_ad,
        r.reference.observables.height,
        r.reference.observables.p_f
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
            // Timed from elsewhere than the free sphere: say from where.
            let from = if run.from == "the free sphere" {
                String::new()
            } else {
                format!("   (from {})", run.from)
            };
            out.push_str(&format!(
                "  {setting:<12} {:>5}   {:>9.3}   {:>9.2e}   {:>9.2e}   {:>9.2e}{from}\n",
                run.integration_steps,
                run.wall_s * 1e3,
                run.error_f_ad,
                run.error_height,
                run.error_p_f
            ));
        }
        for f in &m.failed {
            out.push_str(&format!("  {}: no solution ({})\n", f.setting, f.why));
        }
    }
    out
}

/// The sensitivities of a solution as two tables, observables by inputs: the elasticities
/// ∂ln y/∂ln p (blank where y or p is zero), then the derivatives dy/dp.
pub fn sensitivities_table(sets: &[Sensitivities]) -> String {
    let mut out = String::new();
    for set in sets {
        let side = set.side.map_or(String::new(), |s| {
            format!(", {} side of the kink", s.name())
        });
        let header: String = set
            .inputs
            .iter()
            .map(|i| format!(" {:>11}", i.input.name()))
            .collect();
        out.push_str(&format!(
            "elasticities d ln y / d ln p{side}\n  {:<10}{header}\n",
            ""
        ));
        for o in &set.observables {
            let row: String = (0..set.inputs.len())
                .map(|k| match o.elasticity(k) {
                    Some(e) => format!(" {e:>11.4e}"),
                    None => format!(" {:>11}", ""),
                })
                .collect();
            out.push_str(&format!("  {:<10}{row}\n", o.quantity.name()));
        }
        out.push_str(&format!("derivatives dy/dp{side}\n  {:<10}{header}\n", ""));
        for o in &set.observables {
            let row: String = o
                .derivatives
                .iter()
                .map(|d| format!(" {d:>11.4e}"))
                .collect();
            out.push_str(&format!("  {:<10}{row}\n", o.quantity.name()));
        }
    }
    out
}

/// One observable of a bending solution: its name, value, the fluid model's value at the
/// same groups (where it has one) and what it is.
fn bending_rows(
    b: &BendingSolution,
    fluid: &Observables,
) -> Vec<(&'static str, f64, Option<f64>, &'static str)> {
    let (o, t) = (&b.observables, b.terms());
    vec![
        (
            "F_ad",
            o.f_ad,
            Some(fluid.f_ad),
            "adhesion force F̄_ad (line reaction included)",
        ),
        ("F_ad_km", o.f_ad_km, Some(fluid.f_ad_km), "F̄_ad·P0"),
        ("p_f", o.p_f, Some(fluid.p_f), "fluid pressure p̄_f"),
        ("p_c", o.p_c, Some(fluid.p_c), "contact pressure p̄_c"),
        ("p_m", o.p_m, Some(fluid.p_m), "membrane tension σ̄"),
        ("height", o.height, Some(fluid.height), "height h̄_T"),
        ("u_c", o.u_c, Some(fluid.u_c), "contact radius ū_c"),
        ("phi_c", o.phi_c, Some(fluid.phi_c), "contact edge φ_c"),
        ("phi_s", o.phi_s, Some(fluid.phi_s), "shielding front φ_s"),
        (
            "rho_b",
            o.rho_b,
            Some(fluid.rho_b),
            "contact receptor density ρ̄_B",
        ),
        (
            "rho_t",
            o.rho_t,
            Some(fluid.rho_t),
            "top receptor density ρ̄_T",
        ),
        (
            "lambda_b",
            o.lambda_b,
            Some(fluid.lambda_b),
            "contact stretch λ_B",
        ),
        (
            "lambda_t",
            o.lambda_t,
            Some(fluid.lambda_t),
            "top stretch λ_T",
        ),
        (
            "edge_reaction",
            t.edge_reaction,
            None,
            "line reaction q̄ = −κ̄_b G_c",
        ),
        (
            "edge_curvature_rate",
            t.edge_curvature_rate,
            None,
            "G_c = dC/ds̄ at the edge",
        ),
        (
            "top_curvature",
            t.top_curvature,
            None,
            "curvature C_T at the top pole",
        ),
        ("bending_energy", t.bending_energy, None, "∫ (κ̄_b/2) C² dā"),
        ("boundary_layer", t.boundary_layer, None, "ℓ = √(κ̄_b/σ̄)"),
    ]
}

/// A bending solution as a table, the fluid model's values beside; with SI inputs, its
/// observables in SI after.
pub fn bending_table(
    b: &BendingSolution,
    fluid: &Solution,
    violations: &[Violation],
    si: Option<&SiParams>,
) -> String {
    let mut out = String::from("parameters\n");
    for name in ParamName::EVERY {
        out.push_str(&format!(
            "  {:<8} {:>14.6e}   {}\n",
            name.as_str(),
            b.params.get(name),
            name.description()
        ));
    }
    out.push_str(&format!(
        "solution with bending {:>31}\n",
        "fluid (kappa_b = 0)"
    ));
    for (name, value, at_zero, title) in bending_rows(b, &fluid.observables) {
        let beside = at_zero.map_or(String::new(), |v| format!("{v:>18.12}"));
        out.push_str(&format!(
            "  {name:<20} {value:>18.12} {beside:>18}   {title}\n"
        ));
    }
    let o = &b.observables;
    out.push_str("checks\n");
    for (name, value) in [
        ("residual", o.residual),
        ("force_balance_error", o.force_balance_error),
        ("volume_error", o.volume_error),
        ("receptor_error", o.receptor_error),
    ] {
        out.push_str(&format!("  {name:<20} {value:>10.2e}\n"));
    }
    let validity = if violations.is_empty() {
        "valid".to_string()
    } else {
        let names: Vec<&str> = violations.iter().map(|v| v.name()).collect();
        format!("INVALID: {}", names.join(", "))
    };
    out.push_str(&format!(
        "  {validity}; {} pieces ({} above the shielding front), {} Newton iterations\n",
        b.layout.pieces(),
        b.layout.top,
        b.newton_iterations
    ));
    if let Some(si) = si {
        out.push_str(
            "in SI units
",
        );
        for (q, v) in SiValues::of(&b.observables, si).0 {
            let unit = q.si_unit().unwrap_or("");
            out.push_str(&format!(
                "  {:<20} {v:>14.6e} {unit}
",
                q.name()
            ));
        }
    }
    out
}

/// A bending solution as JSON: `params` (κ̄_b included), its observables, the fluid
/// model's at the same groups (`fluid`), `layout`, `valid` and `violations`.
pub fn bending_json(
    b: &BendingSolution,
    fluid: &Solution,
    violations: &[Violation],
    tol: f64,
) -> serde_json::Value {
    let record = SolutionRecord::of_bending(b, violations.to_vec(), tol);
    let mut v = serde_json::to_value(record).expect("records serialise");
    v["fluid"] = serde_json::to_value(SolutionRecord::new(fluid)).expect("records serialise");
    v["layout"] = serde_json::to_value(b.layout).expect("layout serialises");
    v
}

/// The point as `solve --json` prints it (with its SI inputs, groups, scales and SI
/// values where `si` is given).
pub fn point_json(point: &crate::results::Point, si: Option<&SiParams>) -> serde_json::Value {
    match point {
        crate::results::Point::Fluid { solution, route } => {
            let mut v = solve_json(solution, si);
            v["route"] = route.clone().into();
            v
        }
        crate::results::Point::FreeSphere { sphere, kappa_b } => {
            let mut v = solve_json(sphere, None);
            v["params"]["kappa_b"] = (*kappa_b).into();
            v["route"] = crate::results::FREE_SPHERE_ROUTE.into();
            v
        }
        crate::results::Point::Bending {
            bending,
            fluid,
            violations,
            tol,
        } => {
            let mut v = bending_json(bending, fluid, violations, *tol);
            if let Some(si) = si {
                add_si(&mut v, si, Some(&bending.observables));
            }
            v
        }
    }
}

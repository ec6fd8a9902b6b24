//! Data files of a scene run: summary.json, timing.json, one CSV per branch and map, one
//! profile CSV per mark. Column names and keys come from the result types.

use super::profile_file;
use crate::cell::{ProfileRow, Quantity};
use crate::format::Exact;
use crate::model::{ParamName, Swept};
use crate::results::{BranchResult, MapResult, SceneResult, SolutionRecord};
use crate::scene::Axis;
use serde::Serialize;
use serde_json::{json, Value};
use std::fmt::Write as _;

/// A value as pretty JSON with a final newline.
fn pretty(v: &impl Serialize) -> String {
    let mut s = serde_json::to_string_pretty(v).expect("results serialise to JSON");
    s.push('\n');
    s
}

/// A branch's JSON, with each mark naming its profile file.
fn branch_json(b: &BranchResult) -> Value {
    let mut v = serde_json::to_value(b).expect("results serialise to JSON");
    if let Some(marks) = v["marks"].as_array_mut() {
        for (k, m) in marks.iter_mut().enumerate() {
            m["profile_file"] = profile_file(&b.name, k).into();
        }
    }
    v
}

fn map_json(m: &MapResult) -> Value {
    let axis = |a: &Axis| {
        let mut v = json!({"param": a.swept().as_str(), "log": a.log, "values": a.values});
        if let Some(n) = a.si {
            v["unit"] = n.unit().into();
        }
        v
    };
    let mut v = json!({
        "name": m.map.name,
        "of": if m.map.of_kink { "kink" } else { "solution" },
        "quantity": m.map.quantity,
        "x": axis(&m.map.x),
        "y": axis(&m.map.y),
        "values": m.values,
        "rows": m.rows.iter().map(|r| r.as_ref().map(|r| &r.outcome)).collect::<Vec<_>>(),
        "rows_cut_short": cut_rows(m)
            .map(|(y, outcome)| json!({"y": y, "stop": outcome}))
            .collect::<Vec<_>>(),
    });
    if let Some(line) = &m.saturation {
        // ρ̄_l*(y): where the map's adhesion saturates.
        v["saturation"] = json!({
            "stop": line.outcome,
            "points": line.points.iter().map(|p| {
                let rho_l = m
                    .map
                    .si
                    .and(p.si_value(crate::cell::Curve::LigandDensity))
                    .unwrap_or(p.params.rho_l);
                [p.swept_value(m.map.y.swept()), rho_l]
            }).collect::<Vec<_>>(),
        });
    }
    v
}

/// The rows of a map that stopped before the end of x: (y, their outcome).
pub fn cut_rows(m: &MapResult) -> impl Iterator<Item = (f64, &crate::results::Outcome)> {
    m.map
        .y
        .values
        .iter()
        .zip(&m.rows)
        .filter_map(|(y, r)| Some((*y, &r.as_ref()?.outcome)))
        .filter(|(_, outcome)| **outcome != crate::results::Outcome::Reached)
}

/// summary.json: the scene, the files its run wrote (`files`, the summary itself
/// included: what a later run into the same directory may replace), its branches with
/// points, events and marks, and its maps.
pub fn summary_json(result: &SceneResult, files: &[String]) -> String {
    let branches: Vec<Value> = result.branches.iter().map(branch_json).collect();
    let mut summary = json!({
        "program": concat!("cellad-cont ", env!("CARGO_PKG_VERSION")),
        "scene": result.scene.name,
        // What a resume compares: the program version and the whole validated scene.
        "fingerprint": super::journal::fingerprint(&result.scene).trim_end(),
        "description": result.scene.description,
        "files": files,
        "branches": branches,
    });
    if !result.maps.is_empty() {
        summary["maps"] = result.maps.iter().map(map_json).collect::<Vec<_>>().into();
    }
    if !result.pending.is_empty() {
        // An interrupted run: what is here is final, the rest is still to come.
        summary["complete"] = false.into();
        summary["pending"] = result.pending.clone().into();
    }
    pretty(&summary)
}

/// timing.json: work and wall time of every branch and map row (these vary run to run,
/// so they are kept apart from the data).
pub fn timing_json(result: &SceneResult) -> String {
    // Each map's column, then its rows; maps sharing their rows list them once.
    let mut seen: Vec<&str> = Vec::new();
    let mut map_jobs = Vec::new();
    for m in &result.maps {
        for b in m
            .column
            .iter()
            .chain(&m.saturation)
            .chain(m.rows.iter().flatten())
        {
            if !seen.contains(&b.name.as_str()) {
                seen.push(&b.name);
                map_jobs.push(b);
            }
        }
    }
    let all = result.branches.iter().chain(map_jobs);
    pretty(&json!({
        "scene": result.scene.name,
        "branches": all.map(|b| json!({
            "name": b.name,
            "points": b.points.len(),
            "wall_s": b.timing.wall_s,
            "newton_iterations": b.timing.newton_iterations,
            "shooting_integrations": b.timing.shooting_integrations,
            "sensitivity_integrations": b.timing.sensitivity_integrations,
            "integrations_per_point": b.timing.shooting_integrations as f64 / b.points.len().max(1) as f64,
            "rejected_steps": b.timing.rejected_steps,
        })).collect::<Vec<_>>(),
    }))
}

/// A branch's points: the groups, the tabulated quantities and validity; for a branch
/// in SI, then the swept SI input and the SI observables, each with its unit in the
/// header (`F_ad [N]`).
pub fn branch_csv(b: &BranchResult) -> String {
    let mut s = String::new();
    let si = b.points.iter().any(|r| r.si.is_some());
    let bending = b.points.iter().any(|r| r.observables.bending.is_some());
    let mut header: Vec<String> = ParamName::ALL
        .iter()
        .map(|p| p.as_str().to_string())
        .chain(Quantity::TABULATED.iter().map(|q| q.name().to_string()))
        .chain(["valid".to_string()])
        .collect();
    if bending {
        // κ̄_b and bending's observables after the fluid columns, which stay as they are.
        header.push(ParamName::KappaB.as_str().to_string());
        header.extend(Quantity::BENDING.iter().map(|q| q.name().to_string()));
    }
    if si {
        if let Swept::Si(n) = b.param {
            header.push(format!("{n} [{}]", n.unit()));
        }
        let bending: &[Quantity] = if bending { &Quantity::BENDING } else { &[] };
        header.extend(
            Quantity::SI
                .iter()
                .chain(bending)
                .filter_map(|q| Some(format!("{} [{}]", q.name(), q.si_unit()?))),
        );
    }
    let _ = writeln!(s, "{}", header.join(","));
    for r in &b.points {
        write_record(&mut s, r, si.then_some(b.param), bending);
    }
    s
}

/// A number in a data file: exact (it reads back to the same f64) and short, 4.6e-13
/// rather than 0.00000000000046.
fn cell(v: f64) -> String {
    Exact(v).to_string()
}

fn write_record(s: &mut String, r: &SolutionRecord, si: Option<Swept>, bending: bool) {
    let mut cells: Vec<String> = ParamName::ALL
        .iter()
        .map(|p| cell(r.params.get(*p)))
        .chain(
            Quantity::TABULATED
                .iter()
                .map(|q| cell(q.of(&r.observables))),
        )
        .chain([r.valid.to_string()])
        .collect();
    let bending: &[Quantity] = if bending { &Quantity::BENDING } else { &[] };
    if !bending.is_empty() {
        cells.push(cell(r.params.kappa_b));
        cells.extend(bending.iter().map(|q| cell(q.of(&r.observables))));
    }
    if let Some(swept) = si {
        if let Swept::Si(_) = swept {
            cells.push(cell(r.swept_value(swept)));
        }
        cells.extend(Quantity::SI.iter().chain(bending).map(|q| {
            r.si.as_ref()
                .and_then(|s| s.values.get(*q))
                .map_or(String::new(), cell)
        }));
    }
    let _ = writeln!(s, "{}", cells.join(","));
}

/// A map as (x, y, value) rows; the value is empty where the row's branch did not reach x.
pub fn map_csv(m: &MapResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{},{},{}",
        column_name(&m.map.x),
        column_name(&m.map.y),
        map_quantity_name(m)
    );
    for (r, y) in m.map.y.values.iter().enumerate() {
        for (c, x) in m.map.x.values.iter().enumerate() {
            let v = m.values[r][c].map_or(String::new(), cell);
            let _ = writeln!(s, "{},{},{v}", cell(*x), cell(*y));
        }
    }
    s
}

/// A map axis's CSV column: its group, or its SI input with the unit.
fn column_name(a: &Axis) -> String {
    match a.si {
        Some(n) => format!("{n} [{}]", n.unit()),
        None => a.param.to_string(),
    }
}

/// A map's value column: in an SI scene with the quantity's SI unit, where it has one.
fn map_quantity_name(m: &MapResult) -> String {
    match (m.map.si.is_some(), m.map.quantity.si_unit()) {
        (true, Some(unit)) => format!("{} [{unit}]", m.map.quantity),
        _ => m.map.quantity.to_string(),
    }
}

/// A profile along φ; at a mark in SI (an SI scene), also u, h \[m\], ρ \[m⁻²\] and
/// f_b \[N/m²\] (MODEL.md §10: lengths × 2r₀, densities × ρ_r0, f̄_b × C ρ_r0 / (2r₀)⁵).
pub fn profile_csv(rows: &[ProfileRow], si: Option<&crate::model::SiParams>) -> String {
    let mut s = String::new();
    let scales = si.map(|si| {
        let scales = si.scales();
        (scales.length, si.rho_r0, scales.binding)
    });
    match scales {
        Some(_) => {
            let _ = writeln!(s, "{},u [m],h [m],rho [m⁻²],f_b [N/m²]", ProfileRow::HEADER);
        }
        None => {
            let _ = writeln!(s, "{}", ProfileRow::HEADER);
        }
    }
    for r in rows {
        let row = [
            r.phi, r.u, r.h, r.lambda, r.mu, r.tau, r.rho, r.f_b, r.j, r.j_sp, r.j_e,
        ];
        let _ = write!(s, "{}", row.map(cell).join(","));
        if let Some((length, density, binding)) = scales {
            let si = [r.u * length, r.h * length, r.rho * density, r.f_b * binding];
            let _ = write!(s, ",{}", si.map(cell).join(","));
        }
        s.push('\n');
    }
    s
}

/// A profile with bending: the fluid profile's columns (and SI columns) of
/// [`profile_csv`], then σ̄, C, c_s, c_φ, G and the vertical force carried across the
/// parallel circle with the load it carries.
pub fn bending_profile_csv(
    rows: &[crate::cell::bending::BendingRow],
    si: Option<&crate::model::SiParams>,
) -> String {
    let membrane: Vec<ProfileRow> = rows.iter().map(|r| r.membrane).collect();
    let fluid = profile_csv(&membrane, si);
    let mut s = String::new();
    for (k, line) in fluid.lines().enumerate() {
        s.push_str(line);
        match k.checked_sub(1).map(|i| &rows[i]) {
            None => s.push_str(",tension,C,c_s,c_phi,G,carried_force,carried_load"),
            Some(r) => {
                let extra = [
                    r.tension,
                    r.curvature,
                    r.c_s,
                    r.c_phi,
                    r.curvature_rate,
                    r.carried_force,
                    r.carried_load,
                ];
                let _ = write!(s, ",{}", extra.map(cell).join(","));
            }
        }
        s.push('\n');
    }
    s
}

/// The points of a branch that carry sensitivities, in order: each mark (`mark0`, …), then
/// each kink (`kink`, `kink1`, …), with the swept value there and the record.
pub fn sensitivity_points(
    b: &BranchResult,
) -> Vec<(String, f64, &crate::results::SensitivityRecord)> {
    let marks = b.marks.iter().enumerate().filter_map(|(k, m)| {
        m.sensitivities
            .as_ref()
            .map(|s| (format!("mark{k}"), m.value, s))
    });
    let kinks = b
        .events
        .iter()
        .filter_map(|e| e.sensitivities.as_ref().map(|s| (e.value, s)))
        .enumerate()
        .map(|(k, (value, s))| {
            let at = if k == 0 {
                "kink".to_string()
            } else {
                format!("kink{k}")
            };
            (at, value, s)
        });
    marks.chain(kinks).collect()
}

/// A branch's sensitivities as one long table, a row per point, side, observable and
/// input: `at,value,side,quantity,input,input_value,observable_value,derivative,elasticity`
/// (`side` empty off the kink; `elasticity` empty where the observable or the input is
/// zero). A point without sensitivities (a point contact) has no rows: summary.json says
/// why.
pub fn sensitivity_csv(b: &BranchResult) -> String {
    let mut s = String::from(
        "at,value,side,quantity,input,input_value,observable_value,derivative,elasticity\n",
    );
    for (at, value, record) in sensitivity_points(b) {
        for set in record.sets() {
            let side = set.side.map_or("", |side| side.name());
            for o in &set.observables {
                for (k, input) in set.inputs.iter().enumerate() {
                    let _ = writeln!(
                        s,
                        "{at},{},{side},{},{},{},{},{},{}",
                        cell(value),
                        o.quantity.name(),
                        input.input.name(),
                        cell(input.value),
                        cell(o.value),
                        cell(o.derivatives[k]),
                        o.elasticity(k).map_or(String::new(), cell)
                    );
                }
            }
        }
    }
    s
}

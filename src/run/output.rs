//! Data files of a scene run: summary.json, timing.json, one CSV per branch and one
//! profile CSV per mark. Every file is written to a temporary name and renamed into
//! place, so a reader never sees half a file.

use super::{BranchResult, SceneResult};
use crate::cell::{Observables, ProfileRow};
use crate::model::ParamName;
use crate::report::solution::SolutionRecord;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// File name of the profile CSV of mark `k` of a branch.
pub fn profile_file(branch: &str, k: usize) -> String {
    format!("{branch}-mark{k}.csv")
}

/// The files of a scene result, as (name, contents), in a fixed order: data, then the
/// charts the scene asks for.
pub fn files(result: &SceneResult) -> Result<Vec<(String, String)>, String> {
    let mut files = Vec::new();
    let branches: Vec<serde_json::Value> = result
        .branches
        .iter()
        .map(|b| {
            let mut v = serde_json::to_value(b).expect("branch serialises");
            for (k, m) in v["marks"]
                .as_array_mut()
                .expect("marks")
                .iter_mut()
                .enumerate()
            {
                m["profile_file"] = profile_file(&b.name, k).into();
            }
            v
        })
        .collect();
    let maps: Vec<serde_json::Value> = result
        .maps
        .iter()
        .map(|m| {
            let axis = |a: &crate::scene::Axis| serde_json::json!({"param": a.param, "log": a.log, "values": a.values});
            serde_json::json!({
                "name": m.map.name,
                "of": if m.map.of_kink { "kink" } else { "solution" },
                "quantity": m.map.quantity,
                "x": axis(&m.map.x),
                "y": axis(&m.map.y),
                "values": m.values,
                "rows": m.rows.iter().map(|r| r.stop.clone()).collect::<Vec<_>>(),
            })
        })
        .collect();
    let mut summary = serde_json::json!({
        "scene": result.scene.name,
        "description": result.scene.description,
        "branches": branches,
    });
    if !maps.is_empty() {
        summary["maps"] = maps.into();
    }
    files.push(("summary.json".into(), pretty(&summary)));
    let all = result
        .branches
        .iter()
        .chain(result.maps.iter().flat_map(|m| m.rows.iter()));
    let timing = serde_json::json!({
        "scene": result.scene.name,
        "branches": all.map(|b| serde_json::json!({
            "name": b.name,
            "points": b.points.len(),
            "wall_s": b.timing.wall_s,
            "newton_iterations": b.timing.newton_iterations,
            "shooting_integrations": b.timing.shooting_integrations,
            "integrations_per_point": b.timing.shooting_integrations as f64 / b.points.len().max(1) as f64,
            "rejected_steps": b.timing.rejected_steps,
        })).collect::<Vec<_>>(),
    });
    files.push(("timing.json".into(), pretty(&timing)));
    for b in &result.branches {
        files.push((format!("{}.csv", b.name), branch_csv(b)));
        for (k, m) in b.marks.iter().enumerate() {
            files.push((profile_file(&b.name, k), profile_csv(&m.profile)));
        }
    }
    for m in &result.maps {
        files.push((format!("{}.csv", m.map.name), map_csv(m)));
    }
    files.extend(crate::report::charts::scene_charts(result)?);
    Ok(files)
}

fn pretty(v: &serde_json::Value) -> String {
    let mut s = serde_json::to_string_pretty(v).expect("json serialises");
    s.push('\n');
    s
}

const OBSERVABLE_COLUMNS: &str = "F_ad,F_ad_km,p_f,p_c,p_m,height,u_c,phi_c,phi_s,rho_B,rho_T,lambda_B,lambda_T,residual,force_balance_error,volume_error,receptor_error,valid";

fn observable_values(o: &Observables) -> [f64; 17] {
    [
        o.f_ad,
        o.f_ad_km,
        o.p_f,
        o.p_c,
        o.p_m,
        o.height,
        o.u_c,
        o.phi_c,
        o.phi_s,
        o.rho_b,
        o.rho_t,
        o.lambda_b,
        o.lambda_t,
        o.residual,
        o.force_balance_error,
        o.volume_error,
        o.receptor_error,
    ]
}

fn branch_csv(b: &BranchResult) -> String {
    let mut s = String::new();
    let params: Vec<&str> = ParamName::ALL.iter().map(|p| p.as_str()).collect();
    let _ = writeln!(s, "{},{}", params.join(","), OBSERVABLE_COLUMNS);
    for r in &b.points {
        write_record(&mut s, r);
    }
    s
}

fn write_record(s: &mut String, r: &SolutionRecord) {
    let mut cells: Vec<String> = ParamName::ALL
        .iter()
        .map(|p| r.params.get(*p).to_string())
        .collect();
    cells.extend(
        observable_values(&r.observables)
            .iter()
            .map(|v| v.to_string()),
    );
    cells.push(r.valid.to_string());
    let _ = writeln!(s, "{}", cells.join(","));
}

fn map_csv(m: &super::MapResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{},{},{}", m.map.x.param, m.map.y.param, m.map.quantity);
    for (r, y) in m.map.y.values.iter().enumerate() {
        for (c, x) in m.map.x.values.iter().enumerate() {
            let v = m.values[r][c].map_or(String::new(), |v| v.to_string());
            let _ = writeln!(s, "{x},{y},{v}");
        }
    }
    s
}

fn profile_csv(rows: &[ProfileRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{}", ProfileRow::HEADER);
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.phi, r.u, r.h, r.lambda, r.mu, r.tau, r.rho, r.f_b, r.j, r.j_sp, r.j_e
        );
    }
    s
}

/// Write `contents` to `dir/name` through a temporary file and a rename.
pub fn write_atomic(dir: &Path, name: &str, contents: &[u8]) -> std::io::Result<PathBuf> {
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, contents)?;
    std::fs::rename(&tmp, &path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })?;
    Ok(path)
}

/// Write all files of a scene result into `dir` (created if missing).
pub fn write_scene(dir: &Path, files: &[(String, String)]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for (name, contents) in files {
        write_atomic(dir, name, contents.as_bytes())?;
    }
    Ok(())
}

//! The commands: `solve`, `sweep` and `accuracy`.

use super::progress::Bars;
use super::CliError;
use cellad::cell::{Method, SolverSettings};
use cellad::model::Params;
use cellad::output::{self, table};
use cellad::results::{BranchResult, SceneResult};
use cellad::run::{accuracy, reach, run_scenes};
use cellad::scene::Scene;
use std::path::{Path, PathBuf};

/// `cellad-cont solve`: one solution; prints JSON or a table.
pub fn solve_command(params: &Params, method: Method, json: bool) -> Result<String, CliError> {
    let settings = SolverSettings {
        method,
        ..Default::default()
    };
    let (solution, route) = reach::solve_reaching(params, &settings).map_err(|e| {
        CliError::Failed(format!(
            "{e} (neither from the free-sphere guess nor by continuation)"
        ))
    })?;
    Ok(if json {
        let mut v = table::solve_json(&solution);
        v["route"] = route.to_string().into();
        v.to_string()
    } else {
        format!("{}  reached {route}\n", table::solve_table(&solution))
    })
}

/// Create (and test writing to) every output directory; on a failure remove the ones this
/// call created, so that bad input leaves nothing behind.
fn prepare_dirs(dirs: &[PathBuf]) -> Result<(), CliError> {
    let mut created = Vec::new();
    for d in dirs {
        let existed = d.exists();
        let ok = std::fs::create_dir_all(d)
            .map_err(|e| format!("cannot create output directory {}: {e}", d.display()))
            .and_then(|_| {
                if !existed {
                    created.push(d.clone());
                }
                output::write_atomic(d, ".write-test", b"")
                    .and_then(std::fs::remove_file)
                    .map_err(|e| format!("output directory {} is not writable: {e}", d.display()))
            });
        if let Err(message) = ok {
            for c in created.iter().rev() {
                let _ = std::fs::remove_dir(c);
            }
            return Err(CliError::Input(message));
        }
    }
    Ok(())
}

/// Load and validate every scene before anything is computed or written.
fn load_scenes(paths: &[PathBuf]) -> Result<Vec<Scene>, CliError> {
    if paths.is_empty() {
        return Err(CliError::Input(
            "sweep: give at least one scene file".into(),
        ));
    }
    paths
        .iter()
        .map(|p| {
            let scene = cellad::scene::load(p).map_err(|e| CliError::Input(e.to_string()))?;
            output::check_file_names(&scene)
                .map_err(|e| CliError::Input(format!("{}: {e}", p.display())))?;
            Ok(scene)
        })
        .collect()
}

/// The output directory of each scene, distinct.
fn output_dirs(
    paths: &[PathBuf],
    scenes: &[Scene],
    out: Option<&Path>,
) -> Result<Vec<PathBuf>, CliError> {
    let dirs: Vec<PathBuf> = scenes
        .iter()
        .map(|s| match out {
            Some(d) if scenes.len() == 1 => d.to_path_buf(),
            Some(d) => d.join(&s.name),
            None => Path::new("output").join(&s.name),
        })
        .collect();
    for (i, d) in dirs.iter().enumerate() {
        if dirs[..i].contains(d) {
            return Err(CliError::Input(format!(
                "{}: two scenes would write to the same directory {}",
                paths[i].display(),
                d.display()
            )));
        }
    }
    Ok(dirs)
}

/// The summary line of a branch.
fn branch_line(scene: &SceneResult, b: &BranchResult) -> String {
    let kinks: Vec<String> = b
        .kinks()
        .map(|e| {
            format!(
                "; kink at {} = {:.10} (F_ad = {:.8})",
                b.param, e.value, e.solution.observables.f_ad
            )
        })
        .collect();
    format!(
        "{}/{}: {} points, {}{} [{:.2} s]",
        scene.scene.name,
        b.name,
        b.points.len(),
        b.outcome,
        kinks.concat(),
        b.timing.wall_s
    )
}

/// `cellad-cont sweep`: run scenes, write their data, return a summary line per branch.
pub fn sweep_command(
    paths: &[PathBuf],
    out: Option<&Path>,
    quiet: bool,
) -> Result<String, CliError> {
    let scenes = load_scenes(paths)?;
    let dirs = output_dirs(paths, &scenes, out)?;
    prepare_dirs(&dirs)?;
    let progress = Bars::new(&cellad::plan::jobs(&scenes), quiet);
    let results = run_scenes(&scenes, &progress);
    let mut lines = Vec::new();
    let mut failed = Vec::new();
    for (result, dir) in results.iter().zip(&dirs) {
        let files = output::files(result).map_err(CliError::Failed)?;
        output::write_scene(dir, &files)
            .map_err(|e| CliError::Failed(format!("writing {}: {e}", dir.display())))?;
        for b in &result.branches {
            let line = branch_line(result, b);
            if b.outcome.is_failure() {
                failed.push(line.clone());
            }
            lines.push(line);
        }
        lines.push(format!("wrote {}", dir.display()));
    }
    if !failed.is_empty() {
        return Err(CliError::Failed(format!(
            "{} branch(es) did not reach their end (data written):\n{}",
            failed.len(),
            failed.join("\n")
        )));
    }
    Ok(lines.join("\n"))
}

/// `cellad-cont accuracy`: error against run time at one parameter set; writes
/// DIR/accuracy.json and DIR/accuracy.svg and returns the table.
pub fn accuracy_command(params: &Params, out: &Path) -> Result<String, CliError> {
    prepare_dirs(&[out.to_path_buf()])?;
    let report = accuracy::accuracy(params).map_err(CliError::Failed)?;
    let json = serde_json::to_string_pretty(&report).expect("report serialises") + "\n";
    let svg = output::charts::accuracy_chart(&report).map_err(CliError::Failed)?;
    output::write_atomic(out, "accuracy.json", json.as_bytes())
        .and_then(|_| output::write_atomic(out, "accuracy.svg", svg.as_bytes()))
        .map_err(|e| CliError::Failed(format!("writing {}: {e}", out.display())))?;
    Ok(format!(
        "{}\nwrote {}",
        table::accuracy_table(&report),
        out.display()
    ))
}

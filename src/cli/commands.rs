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

/// `cellad-cont solve`: one solution, from a saved point where one is given (else, or
/// where that fails, as [`reach::solve_reaching`] finds it); prints JSON or a table.
pub fn solve_command(
    params: &Params,
    method: Method,
    json: bool,
    saved: Option<&super::Saved>,
) -> Result<String, CliError> {
    let settings = SolverSettings {
        method,
        ..Default::default()
    };
    let from_saved = saved.and_then(|s| {
        cellad::cell::solve(params, &s.unknowns, &settings)
            .ok()
            .map(|solution| (solution, format!("from {}", s.label)))
    });
    let (solution, route) = match from_saved {
        Some(found) => found,
        None => reach::solve_reaching(params, &settings)
            .map(|(s, route)| (s, route.to_string()))
            .map_err(|e| {
                CliError::Failed(format!(
                    "{e} (neither from the free-sphere guess nor by continuation)"
                ))
            })?,
    };
    let output = if json {
        let mut v = table::solve_json(&solution);
        v["route"] = route.to_string().into();
        v.to_string()
    } else {
        format!("{}  reached {route}\n", table::solve_table(&solution))
    };
    if solution.is_valid() {
        return Ok(output);
    }
    let why: Vec<String> = solution
        .violations
        .iter()
        .map(|v| format!("{v} ({})", v.name()))
        .collect();
    Err(CliError::Invalid {
        output,
        why: format!("the solution is not valid: {}", why.join("; ")),
    })
}

/// An output directory taken for one run: created if needed, locked against a second
/// run, and released (lock removed) when dropped.
pub struct OutputDir {
    dir: PathBuf,
    lock: PathBuf,
    created: bool,
    /// Whether it held an earlier run's output.
    earlier: bool,
}

/// The lock file of an output directory.
const LOCK: &str = ".cellad-cont.lock";

impl OutputDir {
    /// Take `dir` for this run.
    fn take(dir: &Path) -> Result<OutputDir, String> {
        let shown = dir.display();
        if dir.canonicalize().is_ok_and(|c| c.parent().is_none()) {
            return Err(format!(
                "refusing to write into {shown}: choose a directory of its own with --out"
            ));
        }
        let existed = dir.exists();
        let earlier = existed && holds_earlier_output(dir)?;
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create output directory {shown}: {e}"))?;
        let taken = OutputDir {
            dir: dir.to_path_buf(),
            lock: dir.join(LOCK),
            created: !existed,
            earlier,
        };
        taken.lock()?;
        Ok(taken)
    }

    /// Create the lock file (which also proves the directory writable). A lock left by a
    /// process that no longer runs (killed) is taken over.
    fn lock(&self) -> Result<(), String> {
        let shown = self.dir.display();
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&self.lock)
            {
                Ok(mut f) => {
                    use std::io::Write as _;
                    return write!(f, "{}", std::process::id())
                        .map_err(|e| format!("output directory {shown} is not writable: {e}"));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let owner = std::fs::read_to_string(&self.lock).unwrap_or_default();
                    let alive = owner
                        .trim()
                        .parse::<u32>()
                        .is_ok_and(|pid| Path::new(&format!("/proc/{pid}")).exists());
                    if alive {
                        return Err(format!(
                            "another run (process {}) is writing to {shown}; wait for it or choose another --out",
                            owner.trim()
                        ));
                    }
                    let _ = std::fs::remove_file(&self.lock);
                }
                Err(e) => return Err(format!("output directory {shown} is not writable: {e}")),
            }
        }
        Err(format!("cannot lock output directory {shown}"))
    }

    /// Remove what an earlier run left that this one did not write (and temporary files
    /// of an interrupted write).
    fn remove_stale(&self, written: &[String]) {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return;
        };
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            let temporary = name.starts_with('.') && name.contains(".tmp-");
            let output = [".csv", ".svg", ".json"].iter().any(|e| name.ends_with(e));
            if temporary || self.earlier && output && !written.contains(&name) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.lock);
    }
}

/// Whether a non-empty `dir` holds an earlier output (an error where it holds something
/// else: the run would mix its files into someone else's).
fn holds_earlier_output(dir: &Path) -> Result<bool, String> {
    let shown = dir.display();
    let mut entries = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot read output directory {shown}: {e}"))?
        .flatten()
        .filter(|e| e.file_name() != LOCK);
    if entries.next().is_none() {
        return Ok(false);
    }
    // A sweep's summary or an accuracy report.
    let json = |name: &str| {
        let text = std::fs::read_to_string(dir.join(name)).unwrap_or_default();
        serde_json::from_str::<serde_json::Value>(&text).ok()
    };
    let ours = json("summary.json").is_some_and(|v| v.get("scene").is_some())
        || json("accuracy.json").is_some_and(|v| v.get("methods").is_some());
    if ours {
        Ok(true)
    } else {
        Err(format!(
            "output directory {shown} is not empty and holds no earlier cellad-cont output (summary.json or accuracy.json): choose another --out"
        ))
    }
}

/// Take every output directory; on a failure release the ones taken and remove the ones
/// this call created, so that bad input leaves nothing behind.
fn prepare_dirs(dirs: &[PathBuf]) -> Result<Vec<OutputDir>, CliError> {
    let mut taken: Vec<OutputDir> = Vec::new();
    for d in dirs {
        match OutputDir::take(d) {
            Ok(t) => taken.push(t),
            Err(message) => {
                for t in taken.into_iter().rev() {
                    let (dir, created) = (t.dir.clone(), t.created);
                    drop(t);
                    if created {
                        let _ = std::fs::remove_dir(dir);
                    }
                }
                return Err(CliError::Input(message));
            }
        }
    }
    Ok(taken)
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
    let taken = prepare_dirs(&dirs)?;
    let progress = Bars::new(&cellad::plan::jobs(&scenes), quiet);
    let results = run_scenes(&scenes, &progress);
    let mut lines = Vec::new();
    let mut failed = Vec::new();
    for ((result, dir), out) in results.iter().zip(&dirs).zip(&taken) {
        let files = output::files(result).map_err(CliError::Failed)?;
        output::write_scene(dir, &files)
            .map_err(|e| CliError::Failed(format!("writing {}: {e}", dir.display())))?;
        let written: Vec<String> = files.iter().map(|(name, _)| name.clone()).collect();
        out.remove_stale(&written);
        for m in &result.maps {
            let cut: Vec<String> = output::cut_rows(m)
                .map(|(y, outcome)| format!("{} = {y}: {outcome}", m.map.y.param))
                .collect();
            if !cut.is_empty() {
                use std::io::Write as _;
                let _ = writeln!(
                    std::io::stderr(),
                    "warning: {}/{}: {} of {} rows stopped before the end of {} (summary.json, rows_cut_short): {}",
                    result.scene.name,
                    m.map.name,
                    cut.len(),
                    m.rows.len(),
                    m.map.x.param,
                    cut.join("; ")
                );
            }
        }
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

/// `cellad-cont accuracy`: error against run time at one parameter set (its reference
/// solved from a saved point where one is given); writes DIR/accuracy.json and
/// DIR/accuracy.svg and returns the table.
pub fn accuracy_command(
    params: &Params,
    out: &Path,
    saved: Option<&super::Saved>,
) -> Result<String, CliError> {
    let _taken = prepare_dirs(&[out.to_path_buf()])?;
    let report =
        accuracy::accuracy(params, saved.map(|s| &s.unknowns)).map_err(CliError::Failed)?;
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

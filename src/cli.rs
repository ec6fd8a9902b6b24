//! Command-line front end: turns arguments into library calls and errors into exit codes
//! (0 success, 1 a computation that did not succeed, 2 bad input).

use crate::cell::{Method, SolverSettings};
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
            let tol = tol.unwrap_or(1e-11);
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
    let (solution, route) = crate::run::reach::solve_reaching(params, &settings).map_err(|e| {
        CliError::Failed(format!(
            "{e} (neither from the free-sphere guess nor by continuation)"
        ))
    })?;
    Ok(if json {
        let mut v = solve_json(&solution);
        v["route"] = route.describe().into();
        v.to_string()
    } else {
        format!("{}  reached {}\n", solve_table(&solution), route.describe())
    })
}

/// Progress bars, one per branch, on stderr (hidden when asked or when not a terminal).
struct Bars {
    bars: Vec<indicatif::ProgressBar>,
    /// The swept group of each bar's branch.
    params: Vec<crate::model::ParamName>,
    _multi: indicatif::MultiProgress,
}

impl crate::run::Progress for Bars {
    fn point(&self, index: usize, value: f64) {
        let bar = &self.bars[index];
        bar.set_message(format!(
            "{} = {}",
            self.params[index],
            crate::report::charts::number(value)
        ));
        bar.inc(1);
    }
    fn finish(&self, index: usize) {
        self.bars[index].finish();
    }
}

/// Create (and test writing to) every output directory; on a failure remove the ones this
/// call created, so that bad input leaves nothing behind.
fn prepare_dirs(dirs: &[std::path::PathBuf]) -> Result<(), CliError> {
    let mut created = Vec::new();
    for d in dirs {
        let existed = d.exists();
        let ok = std::fs::create_dir_all(d)
            .map_err(|e| format!("cannot create output directory {}: {e}", d.display()))
            .and_then(|_| {
                if !existed {
                    created.push(d.clone());
                }
                crate::run::output::write_atomic(d, ".write-test", b"")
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

/// `cellad-cont sweep`: run scenes, write their data, return a summary line per branch.
pub fn sweep_command(
    paths: &[std::path::PathBuf],
    out: Option<&std::path::Path>,
    quiet: bool,
) -> Result<String, CliError> {
    use crate::run::{output, run_scenes};
    if paths.is_empty() {
        return Err(CliError::Input(
            "sweep: give at least one scene file".into(),
        ));
    }
    // Everything is validated before anything is computed or written.
    let scenes = paths
        .iter()
        .map(|p| crate::scene::load(p).map_err(|e| CliError::Input(e.to_string())))
        .collect::<Result<Vec<_>, _>>()?;
    let dirs: Vec<std::path::PathBuf> = scenes
        .iter()
        .map(|s| match out {
            Some(d) if scenes.len() == 1 => d.to_path_buf(),
            Some(d) => d.join(&s.name),
            None => std::path::Path::new("output").join(&s.name),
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
    prepare_dirs(&dirs)?;
    let target = if quiet {
        indicatif::ProgressDrawTarget::hidden()
    } else {
        indicatif::ProgressDrawTarget::stderr()
    };
    let multi = indicatif::MultiProgress::with_draw_target(target);
    let style =
        indicatif::ProgressStyle::with_template("{spinner} {prefix:<28} {pos:>4} points  {msg}")
            .expect("valid template");
    let jobs = crate::run::jobs(&scenes);
    let params = jobs.iter().map(|j| j.branch.param).collect();
    let bars = jobs
        .into_iter()
        .map(|job| {
            let bar = multi.add(indicatif::ProgressBar::new_spinner());
            bar.set_style(style.clone());
            bar.set_prefix(job.label);
            bar
        })
        .collect();
    let progress = Bars {
        bars,
        params,
        _multi: multi,
    };
    let results = run_scenes(&scenes, &progress);
    let mut lines = Vec::new();
    let mut failed = Vec::new();
    for (result, dir) in results.iter().zip(&dirs) {
        let files = output::files(result).map_err(CliError::Failed)?;
        output::write_scene(dir, &files)
            .map_err(|e| CliError::Failed(format!("writing {}: {e}", dir.display())))?;
        for b in &result.branches {
            let kinks: Vec<String> = b
                .events
                .iter()
                .filter(|e| e.kind == "kink")
                .map(|e| {
                    format!(
                        "kink at {} = {:.10} (F_ad = {:.8})",
                        b.param, e.value, e.solution.observables.f_ad
                    )
                })
                .collect();
            let line = format!(
                "{}/{}: {} points, {}{}{} [{:.2} s]",
                result.scene.name,
                b.name,
                b.points.len(),
                b.stop,
                if kinks.is_empty() { "" } else { "; " },
                kinks.join("; "),
                b.timing.wall_s
            );
            if b.failed {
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
pub fn accuracy_command(params: &Params, out: &std::path::Path) -> Result<String, CliError> {
    use crate::run::{accuracy, output};
    prepare_dirs(&[out.to_path_buf()])?;
    let report = accuracy::accuracy(params).map_err(CliError::Failed)?;
    let json = serde_json::to_string_pretty(&report).expect("report serialises") + "\n";
    let svg = crate::report::charts::accuracy_chart(&report).map_err(CliError::Failed)?;
    output::write_atomic(out, "accuracy.json", json.as_bytes())
        .and_then(|_| output::write_atomic(out, "accuracy.svg", svg.as_bytes()))
        .map_err(|e| CliError::Failed(format!("writing {}: {e}", out.display())))?;
    Ok(format!(
        "{}\nwrote {}",
        accuracy::table(&report),
        out.display()
    ))
}

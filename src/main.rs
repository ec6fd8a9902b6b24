//! `cellad-cont`: thin binary over the `cellad` library.

mod cli;

use clap::{Parser, Subcommand};
use cli::CliError;
use std::io::Write as _;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cellad-cont",
    version,
    about = "Continuation and bifurcation tracking for receptor-ligand adhesion of an inflated cell"
)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

/// Start from a point of an earlier sweep: its groups (then `--set` on top) and its
/// solution as the first guess.
#[derive(clap::Args)]
struct FromPoint {
    /// The summary.json of an earlier sweep.
    #[arg(long, value_name = "SUMMARY", requires_all = ["branch", "point"])]
    from: Option<std::path::PathBuf>,
    /// The branch in it.
    #[arg(long, requires = "from")]
    branch: Option<String>,
    /// The point's index on the branch (0 is its start).
    #[arg(long, requires = "from")]
    point: Option<usize>,
}

impl FromPoint {
    /// The saved point's groups and unknowns, if one is named.
    fn load(&self) -> Result<Option<cli::Saved>, CliError> {
        match (&self.from, &self.branch, self.point) {
            (Some(file), Some(branch), Some(point)) => {
                cli::load_saved(file, branch, point).map(Some)
            }
            _ => Ok(None),
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Solve the eight-unknown shooting problem at one parameter set.
    Solve {
        /// Set a parameter: NAME=VALUE with NAME one of r0 zeta kappa gamma gamma3 h0 rho_l.
        /// The rest keep the original state: r0 = 3, zeta = 0.5, kappa = 0.025,
        /// gamma = 2 pi 1e-4 (the value the published curves need; the printed 1e-4 is
        /// one --set away), gamma3 = 1e-5, h0 = 0.35, rho_l = 1.
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Set an SI input instead (MODEL.md §10; the rest keep the thesis' physical
        /// state): NAME=VALUE with NAME one of R r0 h0 K_m C rho_r0 receptor_area
        /// debye_length D M rho_l, in SI units. Results are then also given in SI.
        #[arg(long = "si", value_name = "NAME=VALUE", conflicts_with_all = ["sets", "from"])]
        si: Vec<String>,
        /// Integration method: rk4 (fixed steps) or adaptive (Dormand-Prince 5(4)).
        #[arg(long, default_value = "adaptive")]
        method: String,
        /// RK4 steps on the bottom segment.
        #[arg(long)]
        steps: Option<usize>,
        /// Adaptive tolerance (relative = absolute).
        #[arg(long)]
        tol: Option<f64>,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        from: FromPoint,
    },
    /// The groups and scales of SI inputs (MODEL.md §10), without solving.
    Groups {
        /// Set an SI input: NAME=VALUE (the rest keep the thesis' physical state).
        #[arg(long = "si", value_name = "NAME=VALUE")]
        si: Vec<String>,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Error against run time of RK4 and the adaptive method at one parameter set.
    Accuracy {
        /// Set a parameter (the rest keep the original state, as for solve: gamma = 2 pi 1e-4,
        /// rho_l = 1).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Or set SI inputs (MODEL.md §10; the rest keep the thesis' physical state).
        #[arg(long = "si", value_name = "NAME=VALUE", conflicts_with_all = ["sets", "from"])]
        si: Vec<String>,
        /// Output directory.
        #[arg(long, default_value = "output/accuracy")]
        out: std::path::PathBuf,
        #[command(flatten)]
        from: FromPoint,
    },
    /// Continue solution branches of one or more scene files and write their data.
    Sweep {
        /// Scene files (JSON).
        scenes: Vec<std::path::PathBuf>,
        /// Output directory (default output/SCENE-NAME; with several scenes, DIR/SCENE-NAME).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// No progress display.
        #[arg(long)]
        quiet: bool,
        /// Continue an interrupted sweep from what it left in its output directory (the
        /// data files come out as if it had never been interrupted).
        #[arg(long)]
        resume: bool,
    },
}

fn run(args: Args) -> Result<String, CliError> {
    match args.command {
        Command::Solve {
            sets,
            si,
            method,
            steps,
            tol,
            json,
            from,
        } => {
            let method = cli::method_from_args(&method, steps, tol)?;
            if !si.is_empty() {
                let (si, params) = cli::si_from_sets(&si)?;
                return cli::solve_command(&params, Some(&si), method, json, None);
            }
            let saved = from.load()?;
            let base = saved.as_ref().map_or_else(Default::default, |s| s.params);
            let params = cli::apply_sets(base, &sets)?;
            cli::solve_command(&params, None, method, json, saved.as_ref())
        }
        Command::Groups { si, json } => {
            let (si, groups) = cli::si_from_sets(&si)?;
            Ok(cli::groups_command(&si, &groups, json))
        }
        Command::Accuracy {
            sets,
            si,
            out,
            from,
        } => {
            if !si.is_empty() {
                let (_, params) = cli::si_from_sets(&si)?;
                return cli::accuracy_command(&params, &out, None);
            }
            let saved = from.load()?;
            let base = saved.as_ref().map_or_else(Default::default, |s| s.params);
            let params = cli::apply_sets(base, &sets)?;
            cli::accuracy_command(&params, &out, saved.as_ref())
        }
        Command::Sweep {
            scenes,
            out,
            quiet,
            resume,
        } => cli::sweep_command(&scenes, out.as_deref(), quiet, resume),
    }
}

fn main() -> ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(args) {
        Ok(out) => print_result(out.trim_end()),
        Err(e) => {
            if let CliError::Invalid { output, .. } = &e {
                print_result(output.trim_end());
            }
            // Nothing more can be said if stderr itself is gone.
            let _ = writeln!(std::io::stderr(), "error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Print the result. A reader that went away (`| head`, `| true`) is not an error: the
/// data are on disk. A stdout that cannot take the text (a full disk) is one, exit 1.
fn print_result(text: &str) -> ExitCode {
    let mut stdout = std::io::stdout().lock();
    match writeln!(stdout, "{text}").and_then(|_| stdout.flush()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: writing to stdout: {e}");
            ExitCode::from(1)
        }
    }
}

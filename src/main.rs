//! `cellad-cont`: thin binary over the `cellad` library.

use cellad::cli;
use cellad::cli::CliError;
use clap::{Parser, Subcommand};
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
    /// Solve the eight-unknown shooting problem at one parameter set (with kappa_b > 0,
    /// the bending problem of MODEL.md §11, beside the fluid solution).
    Solve {
        /// Set a parameter: NAME=VALUE with NAME one of r0 zeta kappa gamma gamma3 h0 rho_l
        /// kappa_b. The rest keep the original state: r0 = 3, zeta = 0.5, kappa = 0.025,
        /// gamma = 2 pi 1e-4 (the value the published curves need; the printed 1e-4 is
        /// one --set away), gamma3 = 1e-5, h0 = 0.35, rho_l = 1, kappa_b = 0 (no bending).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Set an SI input instead (MODEL.md §10; the rest keep the thesis' physical
        /// state, or those of a saved SI point): NAME=VALUE with NAME one of R r0 h0 K_m
        /// C rho_r0 receptor_area debye_length D M rho_l bending_modulus, in SI units.
        /// Results are then also given in SI (with bending: the inputs and groups).
        #[arg(long = "si", value_name = "NAME=VALUE", conflicts_with = "sets")]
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
        /// Also give every observable's derivative and elasticity (d ln y / d ln p) with
        /// respect to every group (every SI input with --si), from the exact Jacobian of
        /// the shooting; on the saturation kink, both one-sided sets.
        #[arg(long)]
        sensitivities: bool,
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
        /// Or set SI inputs (MODEL.md §10; the rest keep the thesis' physical state, or
        /// those of a saved SI point).
        #[arg(long = "si", value_name = "NAME=VALUE", conflicts_with = "sets")]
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
            sensitivities,
            from,
        } => {
            let method = cli::method_from_args(&method, steps, tol)?;
            let saved = from.load()?;
            let (params, si) = cli::state_from(saved.as_ref(), &sets, &si)?;
            cli::solve_command(
                &params,
                si.as_ref(),
                method,
                json,
                sensitivities,
                saved.as_ref(),
            )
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
            let saved = from.load()?;
            let (params, _) = cli::state_from(saved.as_ref(), &sets, &si)?;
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
            // --help and --version print on stdout: a stdout that cannot take them fails.
            if !e.use_stderr() {
                if let Err(why) = stdout_open().and_then(|_| e.print()) {
                    let _ = writeln!(std::io::stderr(), "error: writing to stdout: {why}");
                    return ExitCode::from(1);
                }
                return ExitCode::SUCCESS;
            }
            let _ = e.print();
            return ExitCode::from(2);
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

/// Whether standard output was closed when the process started (`>&-`).
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Looks at standard output before the standard library's start-up, which opens
/// /dev/null in place of a closed standard descriptor, so that what is printed would be
/// lost without a word. A constructor runs before `main` and before that start-up.
#[used]
#[link_section = ".init_array"]
static LOOK_AT_STDOUT: extern "C" fn() = {
    extern "C" fn look() {
        // SAFETY: F_GETFD only queries the descriptor's flags; it touches no memory.
        let closed = unsafe { libc::fcntl(1, libc::F_GETFD) } == -1;
        STDOUT_CLOSED.store(closed, std::sync::atomic::Ordering::Relaxed);
    }
    look
};

/// Whether standard output can take the result.
fn stdout_open() -> std::io::Result<()> {
    if STDOUT_CLOSED.load(std::sync::atomic::Ordering::Relaxed) {
        return Err(std::io::Error::other("standard output is closed"));
    }
    Ok(())
}

/// Print the result. A reader that went away (`| head`, `| true`) is not an error: the
/// data are on disk. A stdout that cannot take the text (a full disk) is one, exit 1.
fn print_result(text: &str) -> ExitCode {
    let mut stdout = std::io::stdout().lock();
    match stdout_open()
        .and_then(|_| writeln!(stdout, "{text}"))
        .and_then(|_| stdout.flush())
    {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: writing to stdout: {e}");
            ExitCode::from(1)
        }
    }
}

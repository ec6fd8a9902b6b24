//! Output directories: each taken for one run (locked against a second), refused where it
//! holds something that is not an earlier output, and cleared of an earlier run's files.

use super::CliError;
use cellad::output::journal::{Journal, JOURNAL};
use std::path::{Path, PathBuf};

/// An output directory taken for one run: created if needed, locked against a second
/// run, and released (lock removed) when dropped.
pub struct OutputDir {
    /// The directory.
    pub dir: PathBuf,
    /// Its lock file.
    pub lock: PathBuf,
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

    /// Whether it held an earlier run's output (complete or interrupted).
    pub fn held_earlier(&self) -> bool {
        self.earlier
    }

    /// Remove what an earlier run left that this one did not write (and temporary files
    /// of an interrupted write, whoever left them).
    pub fn remove_stale(&self, written: &[String]) {
        remove_temporaries(&self.dir, None);
        remove_temporaries(&self.dir.join(JOURNAL), None);
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return;
        };
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            let output = [".csv", ".svg", ".json"].iter().any(|e| name.ends_with(e));
            if self.earlier && output && !written.contains(&name) {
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

/// Remove the temporary files (`.NAME.tmp-PID`) in `dir`: those of process `pid`, or all.
pub fn remove_temporaries(dir: &Path, pid: Option<u32>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some((_, owner)) = name.rsplit_once(".tmp-") else {
            continue;
        };
        if name.starts_with('.') && pid.is_none_or(|p| owner == p.to_string()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Whether a non-empty `dir` holds an earlier output (an error where it holds something
/// else: the run would mix its files into someone else's).
fn holds_earlier_output(dir: &Path) -> Result<bool, String> {
    let shown = dir.display();
    let mut entries = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot read output directory {shown}: {e}"))?
        .flatten()
        // A stale lock, or what a killed run left of a journal (removed before the run).
        .filter(|e| {
            e.file_name() != LOCK && !Journal::is_leftover(&e.file_name().to_string_lossy())
        });
    if entries.next().is_none() {
        return Ok(false);
    }
    // A sweep's summary or an accuracy report.
    let json = |name: &str| {
        let text = std::fs::read_to_string(dir.join(name)).unwrap_or_default();
        serde_json::from_str::<serde_json::Value>(&text).ok()
    };
    let ours = dir.join(JOURNAL).is_dir()
        || json("summary.json").is_some_and(|v| v.get("scene").is_some())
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
pub fn prepare_dirs(dirs: &[PathBuf]) -> Result<Vec<OutputDir>, CliError> {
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

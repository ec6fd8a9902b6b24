//! A sweep's shared state while its jobs run: the journal, the progress lines, and the
//! signals that stop a run cleanly.

use super::super::outdir::{remove_temporaries, still_locked, LockId};
use super::super::CliError;
use crate::output;
use crate::output::journal::{JobId, Journal};
use crate::results::{BranchResult, SceneResult};
use crate::run::assemble;
use crate::scene::Scene;
use std::collections::HashMap;
use std::io::Write as _;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A scene's output directory during a run.
pub(super) struct SceneOut {
    pub(super) dir: PathBuf,
    pub(super) journal: Option<Journal>,
    /// Contents last written, by file name: a flush rewrites only what changed.
    pub(super) written: HashMap<String, String>,
    /// When the data files were last brought up to date (none: not yet).
    pub(super) flushed: Option<Instant>,
    /// Whether jobs finished since (their journal entries are written; the data files
    /// follow at the next flush, or on an interrupt).
    pub(super) dirty: bool,
    /// The file names the journal records as this run's.
    pub(super) owned: Vec<String>,
}

/// The data files of a running scene are brought up to date at most this often: each
/// finished job is journaled at once, so nothing is lost in between, and a map with
/// fast rows does not spend its time rewriting its summary.
pub(super) const FLUSH_EVERY: Duration = Duration::from_millis(200);

/// What the workers and the signal handler share. Every write happens under its lock, so
/// a signal never cuts one short.
pub(super) struct Shared {
    /// The scenes that run (not those a resume found complete).
    pub(super) scenes: Vec<Scene>,
    /// For each job of the run: its scene, and its index among that scene's jobs.
    pub(super) place: Vec<(usize, usize)>,
    /// For each job of the run: what its journal entry says it is.
    pub(super) ids: Vec<JobId>,
    pub(super) results: Vec<Option<BranchResult>>,
    pub(super) outs: Vec<SceneOut>,
    /// The lock files of every output directory taken, those of scenes a resume found
    /// complete included.
    pub(super) locks: Vec<(PathBuf, LockId)>,
    /// For each scene that runs: its lock file and the identity of the file it locked.
    pub(super) own_locks: Vec<(PathBuf, LockId)>,
    /// What went wrong with the run's files while it ran (a journal entry or data file
    /// that could not be written, a file that vanished): the run then fails, whatever it
    /// computed.
    pub(super) lost: Vec<String>,
}

impl Shared {
    /// Job `i` finished: journal it and bring its scene's data files up to date.
    fn finished(&mut self, i: usize, result: &BranchResult) {
        self.results[i] = Some(result.clone());
        let s = self.place[i].0;
        // Not into a journal that may be another run's, once the lock is not this run's.
        let ours = self.still_ours(s);
        let journaled = match &self.outs[s].journal {
            Some(j) if ours => j.record(&self.ids[i], result).map_err(|e| {
                std::io::Error::new(e.kind(), format!("journal entry of {}: {e}", self.ids[i]))
            }),
            _ => Ok(()),
        };
        let due = self.outs[s]
            .flushed
            .is_none_or(|t| t.elapsed() >= FLUSH_EVERY);
        self.outs[s].dirty = true;
        let written = journaled.and_then(|_| if due { self.flush(s) } else { Ok(()) });
        if let Err(e) = written {
            self.lose(s, e.to_string());
        }
    }

    /// Whether scene `s`'s lock file is still the one this run locked.
    pub(super) fn still_ours(&self, s: usize) -> bool {
        let (lock, id) = &self.own_locks[s];
        still_locked(lock, *id)
    }

    /// Something went wrong with scene `s`'s files: say so once, and fail at the end.
    pub(super) fn lose(&mut self, s: usize, what: String) {
        let what = format!("{}: {what}", self.outs[s].dir.display());
        if self.lost.is_empty() {
            let _ = writeln!(
                std::io::stderr(),
                "error: {what}; the run goes on, but it will not report success"
            );
        }
        self.lost.push(what);
    }

    /// Bring scene `s`'s data files up to date with the jobs finished so far.
    fn flush(&mut self, s: usize) -> std::io::Result<()> {
        let partial = self.scene_result(s);
        self.write(s, output::data_files(&partial))?;
        self.outs[s].flushed = Some(Instant::now());
        self.outs[s].dirty = false;
        Ok(())
    }

    /// Scene `s` as far as it has been computed.
    fn scene_result(&self, s: usize) -> SceneResult {
        let results: Vec<Option<BranchResult>> = self
            .place
            .iter()
            .zip(&self.results)
            .filter(|((scene, _), _)| *scene == s)
            .map(|(_, r)| r.clone())
            .collect();
        assemble(std::slice::from_ref(&self.scenes[s]), &results).remove(0)
    }

    /// Write those of `files` that changed into scene `s`'s directory, summary.json last,
    /// after the journal has recorded their names. A file written before that is gone
    /// (removed by someone else) is written again, and reported as lost; where the lock
    /// file is no longer the one this run locked, nothing is written, and that is lost.
    pub(super) fn write(&mut self, s: usize, files: Vec<(String, String)>) -> std::io::Result<()> {
        if !self.still_ours(s) {
            // Another run may have got in: this one writes nothing more there.
            let what = format!(
                "its lock file {} was removed or replaced while it ran, so another run may be writing there: it wrote nothing more",
                self.own_locks[s].0.display()
            );
            self.lose(s, what);
            return Ok(());
        }
        let out = &mut self.outs[s];
        let vanished: Vec<String> = out
            .written
            .keys()
            .filter(|name| !out.dir.join(name).is_file())
            .cloned()
            .collect();
        for name in &vanished {
            out.written.remove(name);
        }
        let new: Vec<String> = files
            .iter()
            .map(|(name, _)| name.clone())
            .filter(|name| !out.owned.contains(name))
            .collect();
        let mut unrecorded = None;
        if !new.is_empty() {
            let mut owned = out.owned.clone();
            owned.extend(new);
            if let Some(Err(e)) = out.journal.as_ref().map(|j| j.own(&owned)) {
                unrecorded = Some(format!("the journal's list of files: {e}"));
            }
            out.owned = owned;
        }
        let changed: Vec<(String, String)> = files
            .into_iter()
            .filter(|(name, text)| out.written.get(name) != Some(text))
            .collect();
        output::write_scene(&out.dir, &changed)?;
        out.written.extend(changed);
        if let Some(what) = unrecorded {
            self.lose(s, what);
        }
        if !vanished.is_empty() {
            self.lose(
                s,
                format!(
                    "{} vanished while the run was writing (written again)",
                    vanished.join(", ")
                ),
            );
        }
        Ok(())
    }

    /// On a signal: write what finished since the last flush, and leave no temporary
    /// file and no lock behind.
    pub(super) fn abandon(&mut self) {
        for s in 0..self.outs.len() {
            if self.outs[s].dirty {
                let _ = self.flush(s);
            }
        }
        let pid = std::process::id();
        for out in &self.outs {
            remove_temporaries(&out.dir, Some(pid));
            remove_temporaries(&Journal::dir_of(&out.dir), Some(pid));
        }
        // Only those still this run's: a lock file another run made is that run's.
        for (lock, _) in self.locks.iter().filter(|(l, id)| still_locked(l, *id)) {
            let _ = std::fs::remove_file(lock);
        }
    }
}

/// Records each finished job (under the shared lock) besides telling the run's observer
/// (progress), and asks it whether to stop.
pub(super) struct Recorder<'a> {
    pub(super) observer: &'a dyn crate::run::Progress,
    pub(super) shared: &'a Mutex<Shared>,
}

impl crate::run::Progress for Recorder<'_> {
    fn point(&self, index: usize, value: f64) {
        self.observer.point(index, value);
    }
    fn finish(&self, index: usize, result: &BranchResult) {
        self.observer.finish(index, result);
        lock(self.shared).finished(index, result);
    }
    fn stopped(&self) -> bool {
        self.observer.stopped()
    }
}

/// The shared state, even where a worker panicked while holding it.
pub(super) fn lock(shared: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    shared.lock().unwrap_or_else(|e| e.into_inner())
}

/// SIGINT and SIGTERM caught from here on: one that arrives while the run is prepared
/// waits for [`watch_signals`] instead of ending the process with its locks in place.
pub(super) fn catch_signals() -> Result<signal_hook::iterator::Signals, CliError> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
        .map_err(|e| CliError::Failed(format!("cannot watch for interrupts: {e}")))
}

/// On SIGINT or SIGTERM: wait for any write in progress, remove temporaries and locks,
/// say how to resume, and exit with 128 + the signal. What finished is already on disk.
pub(super) fn watch_signals(
    mut signals: signal_hook::iterator::Signals,
    shared: Arc<Mutex<Shared>>,
    resume: String,
) {
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let mut shared = lock(&shared);
            shared.abandon();
            let done = shared.results.iter().filter(|r| r.is_some()).count();
            let _ = writeln!(
                std::io::stderr(),
                "\ninterrupted: {done} of {} jobs had finished and are on disk; continue with: {resume}",
                shared.results.len()
            );
            std::process::exit(128 + signal);
        }
    });
}

//! `cellad-cont sweep`: run scenes durably. Each finished job is journaled and its data
//! files written as it finishes, so an interrupted sweep leaves a consistent directory and
//! can be resumed to the same bytes.

use super::outdir::{prepare_dirs, remove_temporaries, Kind, OutputDir};
use super::progress::Bars;
use super::CliError;
use crate::output;
use crate::output::journal::{Found, JobId, Journal};
use crate::results::BranchResult;
use crate::run::{assemble, run_jobs};
use crate::scene::Scene;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

mod lines;
mod recorder;

use lines::{branch_line, note, warn_cut_rows};
use recorder::{catch_signals, lock, watch_signals, Recorder, SceneOut, Shared};

/// Load and validate every scene before anything is computed or written.
fn load_scenes(paths: &[PathBuf]) -> Result<Vec<Scene>, CliError> {
    if paths.is_empty() {
        return Err(CliError::Input(
            "sweep: give at least one scene file".into(),
        ));
    }
    paths
        .iter()
        .map(|p| crate::scene::load(p).map_err(|e| CliError::Input(e.to_string())))
        .collect()
}

/// The names of the files each scene (read from the file of the same index) will write.
fn planned_files(paths: &[PathBuf], scenes: &[Scene]) -> Result<Vec<Vec<String>>, CliError> {
    paths
        .iter()
        .zip(scenes)
        .map(|(p, scene)| {
            output::check_file_names(scene)
                .map_err(|e| CliError::Input(format!("{}: {e}", p.display())))
        })
        .collect()
}

/// The output directory of each scene, distinct.
fn output_dirs(
    paths: &[PathBuf],
    scenes: &[Scene],
    out: Option<&Path>,
) -> Result<Vec<PathBuf>, CliError> {
    if out.is_some_and(|d| d.as_os_str().is_empty()) {
        return Err(CliError::Input(
            "the output directory is an empty path: name a directory".into(),
        ));
    }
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

/// Refuse a branch that starts from a summary inside an output directory of this run: the
/// run rewrites it, and a resume (which reads it again) would find another file.
fn starts_outside(paths: &[PathBuf], scenes: &[Scene], dirs: &[PathBuf]) -> Result<(), CliError> {
    let dirs: Vec<PathBuf> = dirs.iter().filter_map(|d| d.canonicalize().ok()).collect();
    for (path, scene) in paths.iter().zip(scenes) {
        for (i, b) in scene.branches.iter().enumerate() {
            let Some(given) = b.start.as_ref().and_then(|s| s.from.as_ref()) else {
                continue;
            };
            let Ok(from) = given.canonicalize() else {
                continue;
            };
            if let Some(dir) = dirs.iter().find(|d| from.starts_with(d)) {
                return Err(CliError::Input(format!(
                    "{}: branches[{i}].start.from = {} lies in {}, which this run writes: copy it elsewhere first",
                    path.display(),
                    given.display(),
                    dir.display()
                )));
            }
        }
    }
    Ok(())
}

/// What `dir`'s summary says of a complete run: none where there is no complete summary;
/// else whether it is of `scene` (the same program on the same scene, to the last value:
/// an edited scene of the same name is another scene), and the files it names that are
/// missing.
fn complete_run_of(dir: &Path, scene: &Scene) -> Option<(bool, Vec<String>)> {
    let v = crate::input::read_text(&dir.join("summary.json"), crate::input::MAX_RESULT_BYTES)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .filter(|v| v.get("scene").is_some() && v.get("complete").is_none())?;
    let same = v["fingerprint"] == output::journal::fingerprint(scene).trim_end();
    let missing = v["files"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|f| f.as_str())
        .filter(|f| !dir.join(f).is_file())
        .map(str::to_string)
        .collect();
    Some((same, missing))
}

/// What a scene's run starts from.
enum Begin {
    /// Nothing: a fresh journal.
    Fresh(Journal),
    /// An interrupted run's finished jobs.
    Resumed(Journal, Vec<(usize, BranchResult)>),
    /// Nothing to do: the directory holds the complete run.
    Complete,
}

/// Prepare scene `scene`'s directory (whose run writes the files `planned`): a fresh
/// run clears the files an earlier output recorded as its own; a resume reads the
/// journal, taking the entries of the jobs `ids`.
fn begin(
    scene: &Scene,
    out: &OutputDir,
    resume: bool,
    ids: &[JobId],
    planned: &[String],
    note: &dyn Fn(&str),
) -> Result<Begin, CliError> {
    let shown = out.dir.display();
    if !out.foreign().is_empty() {
        note(&format!(
            "note: {shown} holds files that cellad-cont did not write, kept as they are: {}",
            out.foreign().join(", ")
        ));
    }
    // The journal comes first: a run killed while clearing the earlier output is then
    // resumed from nothing, not taken for the earlier run it partly removed.
    let fresh = || {
        let mut owned = out.earlier_files().to_vec();
        owned.extend(
            planned
                .iter()
                .filter(|p| !owned.contains(p))
                .cloned()
                .collect::<Vec<_>>(),
        );
        let journal = Journal::start(&out.dir, scene, &owned)
            .map_err(|e| CliError::Failed(format!("cannot start the journal in {shown}: {e}")))?;
        out.remove_stale(&[]);
        Ok(Begin::Fresh(journal))
    };
    Journal::remove_leftovers(&out.dir);
    if !resume {
        return fresh();
    }
    // Temporaries only: the finished files stay and are brought up to date.
    remove_temporaries(&out.dir, None);
    remove_temporaries(&Journal::dir_of(&out.dir), None);
    match Journal::open(&out.dir, scene, ids) {
        Found::Resumable(journal, entries, notes) => {
            for line in notes {
                note(&format!("note: {shown}: {line}"));
            }
            Ok(Begin::Resumed(journal, entries))
        }
        Found::Corrupt(why) => Err(CliError::Input(format!(
            "{shown} holds a corrupt journal ({why}): run without --resume to start again"
        ))),
        Found::Other => Err(CliError::Input(format!(
            "{shown} holds an interrupted run of another scene or program version: run without --resume to start again"
        ))),
        Found::None => match complete_run_of(&out.dir, scene) {
            Some((true, missing)) if missing.is_empty() => Ok(Begin::Complete),
            Some((true, missing)) => {
                note(&format!(
                    "note: {shown} holds a complete run of scene {}, but {} missing: running it again",
                    scene.name,
                    match missing.len() {
                        1 => format!("{} is", missing[0]),
                        _ => format!("{} are", missing.join(", ")),
                    }
                ));
                fresh()
            }
            Some((false, _)) => Err(CliError::Input(format!(
                "{shown} holds a complete run of another scene (or another version of it, or of the program): run without --resume to replace it"
            ))),
            None if out.held_earlier() => Err(CliError::Input(format!(
                "nothing to resume in {shown}: it holds an output of scene {} that is neither complete nor journaled; run without --resume",
                scene.name
            ))),
            // Interrupted before anything was recorded (or never run): start from nothing.
            None => {
                note(&format!(
                    "note: {shown} holds no interrupted run of scene {}: starting it afresh",
                    scene.name
                ));
                fresh()
            }
        },
    }
}

/// How a durable sweep is interrupted.
pub enum Interrupts {
    /// By SIGINT or SIGTERM (the command line): the directories are made consistent
    /// (every finished job on disk, no temporary file or lock left), the line that
    /// resumes the run is said, and the process ends with 128 + the signal.
    Signals {
        /// The command that resumes the run.
        resume: String,
    },
    /// By the observer's [`crate::run::Progress::stopped`] (a library caller): running
    /// jobs end before their next step, the directories are made consistent, and the
    /// call returns [`CliError::Stopped`], saying `resume`, how to resume it.
    Observer {
        /// How to resume the run, in the caller's words.
        resume: String,
    },
}

/// A durable sweep of scenes: each finished job journaled and its data files written as
/// it finishes, so that an interrupted sweep leaves a consistent directory and can be
/// resumed to the same bytes.
pub struct DurableSweep<'a> {
    /// The scenes, each with the file it came from (as messages name it).
    pub scenes: Vec<(PathBuf, Scene)>,
    /// The output directory (of a single scene, or the parent of each scene's own); none:
    /// `output/<scene name>`.
    pub out: Option<&'a Path>,
    /// Continue interrupted runs from their journals.
    pub resume: bool,
    /// How the run is interrupted.
    pub interrupts: Interrupts,
    /// Told of the jobs once they are known, it gives the run's observer (progress).
    pub observer: &'a dyn Fn(&[crate::plan::Job]) -> Box<dyn crate::run::Progress + 'a>,
    /// Told the notes and warnings of the run (files kept, a resume, rows cut short), each
    /// a line beginning with "note: " or "warning: ".
    pub note: &'a dyn Fn(&str),
}

/// What a durable sweep did.
pub struct SweepReport {
    /// A line per branch and output directory, and per scene a resume found complete.
    pub lines: Vec<String>,
    /// Each scene's summary.json as written (read back where a resume found the scene
    /// complete), in the order given.
    pub summaries: Vec<String>,
    /// The lines of the branches that failed or missed their accuracy (their data is
    /// written all the same).
    pub failed: Vec<String>,
}

/// `cellad-cont sweep`: run scenes, writing each job's data as it finishes; return a
/// summary line per branch. With `resume`, continue interrupted runs from their journals.
pub fn sweep_command(
    paths: &[PathBuf],
    out: Option<&Path>,
    quiet: bool,
    resume: bool,
) -> Result<String, CliError> {
    // Caught from before the scenes are read: a signal while the run is prepared waits
    // for the watcher instead of ending the process with its locks in place.
    let signals = catch_signals()?;
    let scenes = load_scenes(paths)?;
    let observer = |jobs: &[crate::plan::Job]| -> Box<dyn crate::run::Progress> {
        Box::new(Bars::new(jobs, quiet))
    };
    let sweep = DurableSweep {
        scenes: paths.iter().cloned().zip(scenes).collect(),
        out,
        resume,
        interrupts: Interrupts::Signals {
            resume: resume_command(paths, out),
        },
        observer: &observer,
        note: &note,
    };
    let report = run_durable(sweep, Some(signals))?;
    if !report.failed.is_empty() {
        return Err(CliError::Failed(format!(
            "{} branch(es) did not reach their end or missed the requested accuracy (data written):\n{}",
            report.failed.len(),
            report.failed.join("\n")
        )));
    }
    Ok(report.lines.join("\n"))
}

/// Run a durable sweep (see [`DurableSweep`]). Fails with bad input before anything is
/// computed or written; with [`CliError::Failed`] where the run's files were changed
/// under it; with [`CliError::Stopped`] where its observer stopped it.
pub fn durable_sweep(sweep: DurableSweep<'_>) -> Result<SweepReport, CliError> {
    run_durable(sweep, None)
}

/// [`durable_sweep`], watching `signals` where the run is interrupted by them.
fn run_durable(
    sweep: DurableSweep<'_>,
    signals: Option<signal_hook::iterator::Signals>,
) -> Result<SweepReport, CliError> {
    let signals = match (&sweep.interrupts, signals) {
        (Interrupts::Signals { .. }, None) => Some(catch_signals()?),
        (_, s) => s,
    };
    let (paths, scenes): (Vec<PathBuf>, Vec<Scene>) = sweep.scenes.into_iter().unzip();
    if scenes.is_empty() {
        return Err(CliError::Input("sweep: give at least one scene".into()));
    }
    let planned = planned_files(&paths, &scenes)?;
    let dirs = output_dirs(&paths, &scenes, sweep.out)?;
    starts_outside(&paths, &scenes, &dirs)?;
    let taken = prepare_dirs(&dirs, Kind::Sweep, &planned)?;
    let mut lines = Vec::new();
    let Some((shared, jobs)) = prepare_run(
        &scenes,
        &planned,
        &taken,
        sweep.resume,
        &mut lines,
        sweep.note,
    )?
    else {
        let summaries = complete_summaries(&taken)?;
        return Ok(SweepReport {
            lines,
            summaries,
            failed: Vec::new(),
        });
    };
    let run_scenes = shared.scenes.clone();
    let done = shared.results.clone();
    let shared = Arc::new(Mutex::new(shared));
    let resume_hint = match &sweep.interrupts {
        Interrupts::Signals { resume } | Interrupts::Observer { resume } => resume.clone(),
    };
    if let Some(signals) = signals {
        watch_signals(signals, Arc::clone(&shared), resume_hint.clone());
    }
    let observer = (sweep.observer)(&jobs);
    for (i, r) in done.iter().enumerate() {
        if let Some(r) = r {
            observer.finish(i, r);
        }
    }
    let recorder = Recorder {
        observer: &*observer,
        shared: &shared,
    };
    let results = run_jobs(&run_scenes, done, &recorder);
    let stopped = matches!(sweep.interrupts, Interrupts::Observer { .. }) && observer.stopped();
    drop(observer);
    if stopped {
        let mut shared = lock(&shared);
        shared.abandon();
        let finished = shared.results.iter().filter(|r| r.is_some()).count();
        return Err(CliError::Stopped(format!(
            "the sweep was stopped: {finished} of {} jobs had finished and are on disk; continue with {resume_hint}",
            shared.results.len()
        )));
    }
    let (failed, mut summaries) =
        finish_run(&mut lock(&shared), results, &taken, &mut lines, sweep.note)?;
    let lost = std::mem::take(&mut lock(&shared).lost);
    if !lost.is_empty() {
        let more = match lost.len() {
            n if n > 3 => format!(" (and {} more)", n - 3),
            _ => String::new(),
        };
        return Err(CliError::Failed(format!(
            "the run's files were changed under it, so it cannot vouch for them: {}{more}. Its files were written whole at the end; check what else writes there, and run again",
            lost[..lost.len().min(3)].join("; ")
        )));
    }
    // Scenes a resume found complete are read back, in the order given.
    let ran: Vec<PathBuf> = lock(&shared).outs.iter().map(|o| o.dir.clone()).collect();
    let mut ordered = Vec::with_capacity(taken.len());
    for t in &taken {
        match ran.iter().position(|d| *d == t.dir) {
            Some(k) => ordered.push(std::mem::take(&mut summaries[k])),
            None => ordered.extend(complete_summaries(std::slice::from_ref(t))?),
        }
    }
    Ok(SweepReport {
        lines,
        summaries: ordered,
        failed,
    })
}

/// The summary.json of each of `taken`, which a resume found complete.
fn complete_summaries(taken: &[OutputDir]) -> Result<Vec<String>, CliError> {
    taken
        .iter()
        .map(|t| {
            let file = t.dir.join("summary.json");
            crate::input::read_text(&file, crate::input::MAX_RESULT_BYTES)
                .map_err(|e| CliError::Failed(format!("{}: {e}", file.display())))
        })
        .collect()
}

/// What a sweep starts from: for each scene that has work to do, its journal and the jobs
/// a resume found finished; none where every scene is complete. Says what it resumed in
/// `lines`.
fn prepare_run(
    scenes: &[Scene],
    planned: &[Vec<String>],
    taken: &[OutputDir],
    resume: bool,
    lines: &mut Vec<String>,
    note: &dyn Fn(&str),
) -> Result<Option<(Shared, Vec<crate::plan::Job>)>, CliError> {
    let mut active: Vec<(Scene, &OutputDir, Begin)> = Vec::new();
    for ((scene, dir), files) in scenes.iter().zip(taken).zip(planned) {
        let ids = job_ids(&crate::plan::jobs(std::slice::from_ref(scene)));
        match begin(scene, dir, resume, &ids, files, note)? {
            Begin::Complete => lines.push(format!(
                "{}: complete in {}, nothing to resume",
                scene.name,
                dir.dir.display()
            )),
            b => active.push((scene.clone(), dir, b)),
        }
    }
    if active.is_empty() {
        return Ok(None);
    }
    let run_scenes: Vec<Scene> = active.iter().map(|(s, _, _)| s.clone()).collect();
    let jobs = crate::plan::jobs(&run_scenes);
    let mut place = Vec::with_capacity(jobs.len());
    for job in &jobs {
        let local = place.iter().filter(|(s, _)| *s == job.scene).count();
        place.push((job.scene, local));
    }
    let ids: Vec<JobId> = jobs
        .iter()
        .zip(&place)
        .map(|(job, &(_, index))| job_id(job, index))
        .collect();
    let mut done: Vec<Option<BranchResult>> = vec![None; jobs.len()];
    let mut outs = Vec::new();
    let mut own_locks = Vec::new();
    for (s, (scene, dir, b)) in active.into_iter().enumerate() {
        own_locks.push((dir.lock.clone(), dir.lock_id()));
        let journal = match b {
            Begin::Fresh(j) => j,
            Begin::Resumed(j, entries) => {
                let n = entries.len();
                for (local, result) in entries {
                    if let Some(i) = place.iter().position(|p| *p == (s, local)) {
                        done[i] = Some(result);
                    }
                }
                lines.push(format!(
                    "{}: resumed with {n} of {} jobs from {}",
                    scene.name,
                    place.iter().filter(|(p, _)| *p == s).count(),
                    dir.dir.display()
                ));
                j
            }
            Begin::Complete => unreachable!("complete scenes do not run"),
        };
        outs.push(SceneOut {
            dir: dir.dir.clone(),
            journal: Some(journal),
            written: HashMap::new(),
            flushed: None,
            dirty: false,
            owned: Journal::recorded_files(&dir.dir),
        });
    }
    let shared = Shared {
        scenes: run_scenes,
        place,
        ids,
        results: done,
        outs,
        locks: taken
            .iter()
            .map(|t| (t.lock.clone(), t.lock_id()))
            .collect(),
        own_locks,
        lost: Vec::new(),
    };
    Ok(Some((shared, jobs)))
}

/// What job `job`'s journal entry says it is (`index`: among its scene's jobs).
fn job_id(job: &crate::plan::Job, index: usize) -> JobId {
    JobId {
        kind: job.kind().to_string(),
        name: job.branch.name.clone(),
        index,
    }
}

/// The journal ids of one scene's jobs.
fn job_ids(jobs: &[crate::plan::Job]) -> Vec<JobId> {
    jobs.iter().enumerate().map(|(i, j)| job_id(j, i)).collect()
}

/// Write every scene's files (charts too), remove what an earlier run left and the
/// journal; add a line per branch and directory to `lines`, and return those of the
/// branches that failed, and each scene's summary.json.
fn finish_run(
    shared: &mut Shared,
    results: Vec<BranchResult>,
    taken: &[OutputDir],
    lines: &mut Vec<String>,
    note: &dyn Fn(&str),
) -> Result<(Vec<String>, Vec<String>), CliError> {
    let results: Vec<Option<BranchResult>> = results.into_iter().map(Some).collect();
    let mut failed = Vec::new();
    let mut summaries = Vec::new();
    for (s, result) in assemble(&shared.scenes.clone(), &results)
        .iter()
        .enumerate()
    {
        let files = output::files(result).map_err(|e| CliError::Failed(e.to_string()))?;
        summaries.push(
            files
                .iter()
                .find(|(name, _)| name == "summary.json")
                .map(|(_, text)| text.clone())
                .unwrap_or_default(),
        );
        let dir = shared.outs[s].dir.clone();
        if !shared.still_ours(s) {
            // Another run may be writing there: its files and journal are left alone.
            let lock = shared.own_locks[s].0.display().to_string();
            shared.lose(
                s,
                format!(
                    "its lock file {lock} is not the one it locked: it wrote nothing at the end"
                ),
            );
            continue;
        }
        shared
            .write(s, files.clone())
            .map_err(|e| CliError::Failed(format!("writing {}: {e}", dir.display())))?;
        shared.outs[s].dirty = false;
        let written: Vec<String> = files.iter().map(|(name, _)| name.clone()).collect();
        if let Some(t) = taken.iter().find(|t| t.dir == dir) {
            t.remove_stale(&written);
        }
        if let Some(journal) = shared.outs[s].journal.take() {
            if let Err(e) = journal.remove() {
                shared.lose(
                    s,
                    format!("its journal could not be removed (it vanished?): {e}"),
                );
            }
        }
        warn_cut_rows(result, note);
        for b in &result.branches {
            let line = branch_line(result, b);
            if b.outcome.is_failure() {
                failed.push(line.clone());
            }
            lines.push(line);
        }
        failed.extend(result.inaccuracies());
        lines.push(format!("wrote {}", dir.display()));
    }
    Ok((failed, summaries))
}

/// The command that resumes this sweep.
fn resume_command(paths: &[PathBuf], out: Option<&Path>) -> String {
    let mut words = vec!["cellad-cont sweep".to_string()];
    words.extend(paths.iter().map(|p| p.display().to_string()));
    if let Some(out) = out {
        words.push(format!("--out {}", out.display()));
    }
    words.push("--resume".into());
    words.join(" ")
}

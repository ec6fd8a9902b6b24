//! The journal of a sweep: every finished job's result, written the moment it finishes,
//! so that an interrupted sweep can be resumed (`sweep --resume`) and give the same bytes
//! as a run that was never interrupted. It lives in a hidden directory of the scene's
//! output directory and is removed when the scene is complete.
//!
//! An entry holds everything of a [`BranchResult`], including what summary.json leaves
//! out (profiles, unknowns, timings), with floats written so that they read back to the
//! same bits.

use super::write_atomic;
use crate::cell::observables::Violation;
use crate::cell::problem::Companion;
use crate::cell::{ProfileRow, Unknowns};
use crate::model::{ParamName, Swept};
use crate::results::SensitivityRecord;
use crate::results::{
    At, Boundary, BranchResult, BranchTiming, CellEvent, ErrorEstimate, EventRecord, Failure,
    MarkRecord, Outcome, SettingsRecord, SolutionRecord, Tracked,
};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The journal's directory name inside an output directory.
pub const JOURNAL: &str = ".cellad-cont.journal";

/// The file naming the scene (and program) a journal belongs to.
const SCENE_FILE: &str = "scene";

/// A scene's fingerprint: the program version and a hash of the whole validated scene
/// (its `Debug` text holds every value to the last bit). A journal is only resumed by
/// the same program on the same scene.
pub fn fingerprint(scene: &Scene) -> String {
    // FNV-1a, 64 bits: stable across builds, unlike the standard library's hasher.
    let text = format!("{scene:?}");
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
    format!(
        "cellad-cont {} scene {} {hash:016x}\n",
        env!("CARGO_PKG_VERSION"),
        scene.name
    )
}

/// Whether `text` reads as a fingerprint (of any scene and version).
fn is_fingerprint(text: &str) -> bool {
    let Some(line) = text
        .strip_prefix("cellad-cont ")
        .and_then(|t| t.strip_suffix('\n'))
    else {
        return false;
    };
    let hash = line.rsplit(' ').next().unwrap_or("");
    !line.contains('\n')
        && line.contains(" scene ")
        && hash.len() == 16
        && hash.bytes().all(|b| b.is_ascii_hexdigit())
}

/// What a job is, as its journal entry says: its kind (`branch`, `column`, `saturation`,
/// `row`), its name and its index among its scene's jobs. A resume takes an entry only
/// for the job it names.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct JobId {
    /// What the job is for.
    pub kind: String,
    /// The job's branch name.
    pub name: String,
    /// Its index among its scene's jobs.
    pub index: usize,
}

impl std::fmt::Display for JobId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "job {} ({} {})", self.index, self.kind, self.name)
    }
}

/// A scene's journal in its output directory.
pub struct Journal {
    dir: PathBuf,
    /// The scene's fingerprint, which every entry carries.
    fingerprint: String,
}

/// What an output directory's journal says about a scene.
pub enum Found {
    /// No journal.
    None,
    /// A journal whose scene file does not read as one: why.
    Corrupt(String),
    /// A journal of another scene or program version.
    Other,
    /// This scene's journal, with the finished jobs (index within the scene, result),
    /// and a sentence for each entry that was not taken (its job runs again).
    Resumable(Journal, Vec<(usize, BranchResult)>, Vec<String>),
}

/// The file of a journal listing the files its run writes, before it writes them.
const FILES: &str = "files";

impl Journal {
    /// The journal directory of output directory `out`.
    pub fn dir_of(out: &Path) -> PathBuf {
        out.join(JOURNAL)
    }

    /// Start an empty journal for `scene` in `out`, replacing any earlier one, that
    /// records `files` (by name) as its run's own: those it will write, and those of an
    /// earlier output it replaces, so that a run killed at any moment after this leaves a
    /// journal naming every file of this program in the directory. The new journal is
    /// made whole under another name and renamed into place, so a journal is never seen
    /// without its scene file and its list of files.
    pub fn start(out: &Path, scene: &Scene, files: &[String]) -> std::io::Result<Journal> {
        let dir = Self::dir_of(out);
        if dir.exists() {
            discard(&dir)?;
        }
        let new = out.join(format!("{JOURNAL}{NEW}{}", std::process::id()));
        if new.exists() {
            std::fs::remove_dir_all(&new)?;
        }
        std::fs::create_dir_all(&new)?;
        let fingerprint = fingerprint(scene);
        write_atomic(&new, SCENE_FILE, fingerprint.as_bytes())?;
        let list = serde_json::to_string(files).expect("names serialise");
        write_atomic(&new, FILES, list.as_bytes())?;
        std::fs::rename(&new, &dir)?;
        Ok(Journal { dir, fingerprint })
    }

    /// Record that the run writes the files `names` into its output directory (before
    /// it writes them, so that a later run knows them for this program's own even where
    /// this one is killed before its summary names them).
    pub fn own(&self, names: &[String]) -> std::io::Result<()> {
        let text = serde_json::to_string(names).expect("names serialise");
        write_atomic(&self.dir, FILES, text.as_bytes()).map(|_| ())
    }

    /// The files the journal in output directory `out` recorded as its run's.
    pub fn recorded_files(out: &Path) -> Vec<String> {
        crate::input::read_text(
            &Self::dir_of(out).join(FILES),
            crate::input::MAX_RESULT_BYTES,
        )
        .ok()
        .and_then(|t| serde_json::from_str::<Vec<String>>(&t).ok())
        .unwrap_or_default()
    }

    /// Remove what a killed process left of a journal it was starting or removing in
    /// `out`: those directories are never a journal (see [`Journal::start`] and
    /// [`Journal::remove`]).
    pub fn remove_leftovers(out: &Path) {
        let Ok(entries) = std::fs::read_dir(out) else {
            return;
        };
        for entry in entries.flatten() {
            if Self::is_leftover(&entry.file_name().to_string_lossy()) {
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    }

    /// Whether `name` (in an output directory) is what a killed process left of a
    /// journal it was starting or removing.
    pub fn is_leftover(name: &str) -> bool {
        name.strip_prefix(JOURNAL)
            .is_some_and(|rest| rest.starts_with(NEW) || rest.starts_with(REMOVED))
    }

    /// The journal of `scene` in `out`, if there is one, with the entries of the jobs
    /// `jobs` (by index within the scene). An entry is taken only where it reads whole,
    /// carries this scene's fingerprint and names the job of its slot; every other is
    /// reported in a sentence and its job runs again.
    pub fn open(out: &Path, scene: &Scene, jobs: &[JobId]) -> Found {
        let dir = Self::dir_of(out);
        let scene_file = dir.join(SCENE_FILE);
        if !dir.is_dir() || !scene_file.exists() {
            return Found::None;
        }
        let owner = match crate::input::read_text(&scene_file, 4096) {
            Ok(owner) if is_fingerprint(&owner) => owner,
            Ok(_) => return Found::Corrupt("its scene file does not name a scene".into()),
            Err(e) => return Found::Corrupt(format!("its scene file: {e}")),
        };
        let fingerprint = fingerprint(scene);
        if owner != fingerprint {
            return Found::Other;
        }
        let mut entries = Vec::new();
        let mut notes = Vec::new();
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .map(|l| {
                l.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        for name in names {
            let Some(index) = name
                .strip_prefix("job-")
                .and_then(|n| n.strip_suffix(".json"))
                .and_then(|n| n.parse::<usize>().ok())
            else {
                continue;
            };
            let Some(expected) = jobs.get(index) else {
                notes.push(format!(
                    "journal entry {name} is of no job of this scene (it has {}): ignored",
                    jobs.len()
                ));
                continue;
            };
            let taken = crate::input::read_text(&dir.join(&name), crate::input::MAX_RESULT_BYTES)
                .map_err(|e| e.to_string())
                .and_then(|text| {
                    serde_json::from_str::<JobRecord>(&text)
                        .map_err(|e| format!("does not read whole ({e})"))
                })
                .and_then(|r| {
                    if r.fingerprint != fingerprint {
                        Err("belongs to another scene".to_string())
                    } else if r.job != *expected {
                        Err(format!("holds {}", r.job))
                    } else {
                        r.into_result()
                            .ok_or_else(|| "does not fit this program".to_string())
                    }
                });
            match taken {
                Ok(result) => entries.push((index, result)),
                Err(why) => {
                    notes.push(format!("journal entry {name} {why}: {expected} runs again"))
                }
            }
        }
        entries.sort_by_key(|(i, _)| *i);
        Found::Resumable(Journal { dir, fingerprint }, entries, notes)
    }

    /// Record job `job` as finished with `result`.
    pub fn record(&self, job: &JobId, result: &BranchResult) -> std::io::Result<()> {
        let record = JobRecord::of(job, &self.fingerprint, result);
        let text = serde_json::to_string(&record).expect("results serialise");
        write_atomic(
            &self.dir,
            &format!("job-{}.json", job.index),
            text.as_bytes(),
        )
        .map(|_| ())
    }

    /// Remove the journal: the scene is complete.
    pub fn remove(self) -> std::io::Result<()> {
        discard(&self.dir)
    }
}

/// The suffixes (before a process id) of a journal being made and of one being removed.
const NEW: &str = ".new-";
const REMOVED: &str = ".removed-";

/// Remove journal directory `dir`: first renamed out of the way (at once), then deleted.
/// A process killed while deleting leaves a leftover that no resume takes for a journal
/// missing some of its entries or its scene file.
fn discard(dir: &Path) -> std::io::Result<()> {
    let doomed = dir.with_file_name(format!("{JOURNAL}{REMOVED}{}", std::process::id()));
    if doomed.exists() {
        std::fs::remove_dir_all(&doomed)?;
    }
    std::fs::rename(dir, &doomed)?;
    std::fs::remove_dir_all(&doomed)
}

/// A mark with what summary.json leaves out.
#[derive(Serialize, Deserialize)]
struct MarkEntry {
    value: f64,
    error_estimate: Option<ErrorEstimate>,
    solution: SolutionRecord,
    profile: Vec<ProfileRow>,
    unknowns: Vec<f64>,
    #[serde(default)]
    sensitivities: Option<SensitivityRecord>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    bending_profile: Vec<crate::cell::bending::BendingRow>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    bending_start: Option<crate::cell::bending::BendingStart>,
}

/// An event, kind and all.
#[derive(Serialize, Deserialize)]
struct EventEntry {
    kind: CellEvent,
    param: Swept,
    value: f64,
    converged: bool,
    bracket: [f64; 2],
    solution: SolutionRecord,
    #[serde(default)]
    sensitivities: Option<SensitivityRecord>,
}

/// An outcome by its parts (summary.json has only its sentence).
#[derive(Serialize, Deserialize)]
enum OutcomeEntry {
    Reached,
    Stopped { at: At, why: BoundaryEntry },
    Failed { at: Option<At>, why: Failure },
}

/// A boundary, with a runaway's unknown by name.
#[derive(Serialize, Deserialize)]
enum BoundaryEntry {
    Invalid(Violation),
    ContactVanished,
    OutsideDomain,
    Runaway {
        unknown: String,
        from: f64,
        to: f64,
    },
    SmallContact {
        contact_radius: f64,
        boundary_layer: f64,
    },
}

/// One finished job.
#[derive(Serialize, Deserialize)]
struct JobRecord {
    /// The job it is of.
    job: JobId,
    /// The fingerprint of the scene.
    fingerprint: String,
    companion: Option<Companion>,
    free: Option<ParamName>,
    name: String,
    param: Swept,
    log: bool,
    track: Option<Tracked>,
    points: Vec<SolutionRecord>,
    events: Vec<EventEntry>,
    marks: Vec<MarkEntry>,
    outcome: OutcomeEntry,
    settings: SettingsRecord,
    timing: BranchTiming,
}

impl JobRecord {
    fn of(job: &JobId, fingerprint: &str, b: &BranchResult) -> JobRecord {
        JobRecord {
            job: job.clone(),
            fingerprint: fingerprint.to_string(),
            companion: b.companion,
            free: b.free,
            name: b.name.clone(),
            param: b.param,
            log: b.log,
            track: b.track,
            points: b.points.clone(),
            events: b
                .events
                .iter()
                .map(|e| EventEntry {
                    kind: e.kind,
                    param: e.param,
                    value: e.value,
                    converged: e.converged,
                    bracket: e.bracket,
                    solution: e.solution.clone(),
                    sensitivities: e.sensitivities.clone(),
                })
                .collect(),
            marks: b
                .marks
                .iter()
                .map(|m| MarkEntry {
                    value: m.value,
                    error_estimate: m.error_estimate,
                    solution: m.solution.clone(),
                    profile: m.profile.clone(),
                    unknowns: m.unknowns.to_array().to_vec(),
                    sensitivities: m.sensitivities.clone(),
                    bending_profile: m.bending_profile.clone(),
                    bending_start: m.bending_start.clone(),
                })
                .collect(),
            outcome: match &b.outcome {
                Outcome::Reached => OutcomeEntry::Reached,
                Outcome::Stopped { at, why } => OutcomeEntry::Stopped {
                    at: *at,
                    why: match *why {
                        Boundary::Invalid(v) => BoundaryEntry::Invalid(v),
                        Boundary::ContactVanished => BoundaryEntry::ContactVanished,
                        Boundary::OutsideDomain => BoundaryEntry::OutsideDomain,
                        Boundary::SmallContact {
                            contact_radius,
                            boundary_layer,
                        } => BoundaryEntry::SmallContact {
                            contact_radius,
                            boundary_layer,
                        },
                        Boundary::Runaway { unknown, from, to } => BoundaryEntry::Runaway {
                            unknown: unknown.to_string(),
                            from,
                            to,
                        },
                    },
                },
                Outcome::Failed { at, why } => OutcomeEntry::Failed {
                    at: *at,
                    why: why.clone(),
                },
            },
            settings: b.settings.clone(),
            timing: b.timing,
        }
    }

    /// The result back; none where the record does not fit this program.
    fn into_result(self) -> Option<BranchResult> {
        let mut marks = Vec::with_capacity(self.marks.len());
        for m in self.marks {
            if m.unknowns.len() != crate::cell::shooting::UNKNOWNS {
                return None;
            }
            marks.push(MarkRecord {
                value: m.value,
                error_estimate: m.error_estimate,
                solution: m.solution,
                profile: m.profile,
                unknowns: Unknowns::from_slice(&m.unknowns),
                sensitivities: m.sensitivities,
                bending_profile: m.bending_profile,
                bending_start: m.bending_start,
            });
        }
        let outcome = match self.outcome {
            OutcomeEntry::Reached => Outcome::Reached,
            OutcomeEntry::Stopped { at, why } => Outcome::Stopped {
                at,
                why: match why {
                    BoundaryEntry::Invalid(v) => Boundary::Invalid(v),
                    BoundaryEntry::ContactVanished => Boundary::ContactVanished,
                    BoundaryEntry::OutsideDomain => Boundary::OutsideDomain,
                    BoundaryEntry::SmallContact {
                        contact_radius,
                        boundary_layer,
                    } => Boundary::SmallContact {
                        contact_radius,
                        boundary_layer,
                    },
                    BoundaryEntry::Runaway { unknown, from, to } => Boundary::Runaway {
                        unknown: Unknowns::NAMES
                            .into_iter()
                            .chain(crate::cell::bending::UNKNOWN_NAMES)
                            .find(|n| *n == unknown)?,
                        from,
                        to,
                    },
                },
            },
            OutcomeEntry::Failed { at, why } => Outcome::Failed { at, why },
        };
        Some(BranchResult {
            companion: self.companion,
            free: self.free,
            name: self.name,
            param: self.param,
            log: self.log,
            track: self.track,
            points: self.points,
            events: self
                .events
                .into_iter()
                .map(|e| EventRecord {
                    kind: e.kind,
                    param: e.param,
                    value: e.value,
                    converged: e.converged,
                    bracket: e.bracket,
                    solution: e.solution,
                    sensitivities: e.sensitivities,
                })
                .collect(),
            marks,
            outcome,
            settings: self.settings,
            timing: self.timing,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every result comes back to the bit, SI values, events and marks included.
    #[test]
    fn entries_read_back_exactly() {
        let text = r#"{"name": "j", "si": {}, "sensitivities": true,
            "branches": [{"name": "b", "param": "rho_l", "from": 0, "to": 2e17, "marks": [5e16]},
                         {"name": "k", "param": "debye_length", "from": 1e-6, "to": 1e-8, "log": true}]}"#;
        let scene = crate::scene::parse(text, "j.json").unwrap();
        let results = crate::run::run_scenes(std::slice::from_ref(&scene), &crate::run::Silent);
        let dir = tempfile::tempdir().unwrap();
        let journal = Journal::start(dir.path(), &scene, &["b.csv".to_string()]).unwrap();
        assert_eq!(Journal::recorded_files(dir.path()), ["b.csv"]);
        let ids: Vec<JobId> = results[0]
            .branches
            .iter()
            .enumerate()
            .map(|(index, b)| JobId {
                kind: "branch".into(),
                name: b.name.clone(),
                index,
            })
            .collect();
        for (id, b) in ids.iter().zip(&results[0].branches) {
            journal.record(id, b).unwrap();
        }
        let Found::Resumable(_, entries, notes) = Journal::open(dir.path(), &scene, &ids) else {
            panic!("the journal of this scene");
        };
        assert!(notes.is_empty(), "{notes:?}");
        assert_eq!(entries.len(), 2);
        let branches = &results[0].branches;
        assert!(!branches[0].events.is_empty() && !branches[0].marks.is_empty());
        // Sensitivities to the SI inputs at the mark, and both sides at the kink.
        assert_eq!(
            branches[0].marks[0]
                .sensitivities
                .as_ref()
                .unwrap()
                .sets()
                .len(),
            1
        );
        let kink = branches[0]
            .events
            .iter()
            .find(|e| e.sensitivities.is_some());
        assert_eq!(
            kink.unwrap().sensitivities.as_ref().unwrap().sets().len(),
            2
        );
        for ((_, back), original) in entries.iter().zip(&results[0].branches) {
            assert!(original.points.iter().all(|p| p.si.is_some()));
            assert_eq!(format!("{back:?}"), format!("{original:?}"));
        }
        // An entry in another job's slot, and a truncated one, are reported, not taken.
        let job = |i: usize| dir.path().join(JOURNAL).join(format!("job-{i}.json"));
        std::fs::copy(job(1), job(0)).unwrap();
        let entry = std::fs::read_to_string(job(1)).unwrap();
        std::fs::write(job(1), &entry[..entry.len() / 2]).unwrap();
        let Found::Resumable(_, entries, notes) = Journal::open(dir.path(), &scene, &ids) else {
            panic!("the journal of this scene");
        };
        assert!(entries.is_empty());
        assert!(
            notes[0].contains("job-0.json holds job 1 (branch k)"),
            "{notes:?}"
        );
        assert!(
            notes[1].contains("job-1.json does not read whole"),
            "{notes:?}"
        );
        // A scene file that names no scene is a corrupt journal, not another scene's.
        std::fs::write(dir.path().join(JOURNAL).join(SCENE_FILE), "\0\0garbage").unwrap();
        assert!(matches!(
            Journal::open(dir.path(), &scene, &ids),
            Found::Corrupt(_)
        ));
        std::fs::write(
            dir.path().join(JOURNAL).join(SCENE_FILE),
            fingerprint(&scene),
        )
        .unwrap();
        // Another scene does not take this journal.
        let other = crate::scene::parse(&text.replace("2e17", "1e17"), "j.json").unwrap();
        assert!(matches!(
            Journal::open(dir.path(), &other, &ids),
            Found::Other
        ));
    }
}

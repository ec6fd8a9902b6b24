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
use crate::results::{
    At, Boundary, BranchResult, BranchTiming, ErrorEstimate, Event, EventKind, Failure, MarkRecord,
    Outcome, SettingsRecord, SolutionRecord, Tracked,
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

/// A scene's journal in its output directory.
pub struct Journal {
    dir: PathBuf,
}

/// What an output directory's journal says about a scene.
pub enum Found {
    /// No journal.
    None,
    /// A journal of another scene or program version.
    Other,
    /// This scene's journal, with the finished jobs (index within the scene, result).
    Resumable(Journal, Vec<(usize, BranchResult)>),
}

impl Journal {
    /// The journal directory of output directory `out`.
    pub fn dir_of(out: &Path) -> PathBuf {
        out.join(JOURNAL)
    }

    /// Start an empty journal for `scene` in `out`, replacing any earlier one. The new
    /// journal is made whole under another name and renamed into place, so a journal is
    /// never seen without its scene file.
    pub fn start(out: &Path, scene: &Scene) -> std::io::Result<Journal> {
        let dir = Self::dir_of(out);
        if dir.exists() {
            discard(&dir)?;
        }
        let new = out.join(format!("{JOURNAL}{NEW}{}", std::process::id()));
        if new.exists() {
            std::fs::remove_dir_all(&new)?;
        }
        std::fs::create_dir_all(&new)?;
        write_atomic(&new, SCENE_FILE, fingerprint(scene).as_bytes())?;
        std::fs::rename(&new, &dir)?;
        Ok(Journal { dir })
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

    /// The journal of `scene` in `out`, if there is one. Entries that do not read (there
    /// should be none: each is written whole and renamed into place) are left out, and
    /// their jobs run again.
    pub fn open(out: &Path, scene: &Scene) -> Found {
        let dir = Self::dir_of(out);
        let Ok(owner) = std::fs::read_to_string(dir.join(SCENE_FILE)) else {
            return Found::None;
        };
        if owner != fingerprint(scene) {
            return Found::Other;
        }
        let mut entries = Vec::new();
        if let Ok(listing) = std::fs::read_dir(&dir) {
            for entry in listing.flatten() {
                let name = entry.file_name().to_string_lossy().into_owned();
                let Some(index) = name
                    .strip_prefix("job-")
                    .and_then(|n| n.strip_suffix(".json"))
                    .and_then(|n| n.parse::<usize>().ok())
                else {
                    continue;
                };
                let record = std::fs::read_to_string(entry.path())
                    .ok()
                    .and_then(|text| serde_json::from_str::<JobRecord>(&text).ok())
                    .and_then(|r| r.into_result());
                if let Some(result) = record {
                    entries.push((index, result));
                }
            }
        }
        entries.sort_by_key(|(i, _)| *i);
        Found::Resumable(Journal { dir }, entries)
    }

    /// Record job `index` (within the scene) as finished with `result`.
    pub fn record(&self, index: usize, result: &BranchResult) -> std::io::Result<()> {
        let text = serde_json::to_string(&JobRecord::of(result)).expect("results serialise");
        write_atomic(&self.dir, &format!("job-{index}.json"), text.as_bytes()).map(|_| ())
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
}

/// An event, kind and all.
#[derive(Serialize, Deserialize)]
struct EventEntry {
    kind: EventKind,
    param: Swept,
    value: f64,
    converged: bool,
    bracket: [f64; 2],
    solution: SolutionRecord,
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
    Runaway { unknown: String, from: f64, to: f64 },
}

/// One finished job.
#[derive(Serialize, Deserialize)]
struct JobRecord {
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
    fn of(b: &BranchResult) -> JobRecord {
        JobRecord {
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
                    BoundaryEntry::Runaway { unknown, from, to } => Boundary::Runaway {
                        unknown: Unknowns::NAMES.into_iter().find(|n| *n == unknown)?,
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
                .map(|e| Event {
                    kind: e.kind,
                    param: e.param,
                    value: e.value,
                    converged: e.converged,
                    bracket: e.bracket,
                    solution: e.solution,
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
        let text = r#"{"name": "j", "si": {},
            "branches": [{"name": "b", "param": "rho_l", "from": 0, "to": 2e17, "marks": [5e16]},
                         {"name": "k", "param": "debye_length", "from": 1e-6, "to": 1e-8, "log": true}]}"#;
        let scene = crate::scene::parse(text, "j.json").unwrap();
        let results = crate::run::run_scenes(std::slice::from_ref(&scene), &crate::run::Silent);
        let dir = tempfile::tempdir().unwrap();
        let journal = Journal::start(dir.path(), &scene).unwrap();
        for (i, b) in results[0].branches.iter().enumerate() {
            journal.record(i, b).unwrap();
        }
        let Found::Resumable(_, entries) = Journal::open(dir.path(), &scene) else {
            panic!("the journal of this scene");
        };
        assert_eq!(entries.len(), 2);
        let branches = &results[0].branches;
        assert!(!branches[0].events.is_empty() && !branches[0].marks.is_empty());
        for ((_, back), original) in entries.iter().zip(&results[0].branches) {
            assert!(original.points.iter().all(|p| p.si.is_some()));
            assert_eq!(format!("{back:?}"), format!("{original:?}"));
        }
        // Another scene does not take this journal.
        let other = crate::scene::parse(&text.replace("2e17", "1e17"), "j.json").unwrap();
        assert!(matches!(Journal::open(dir.path(), &other), Found::Other));
    }
}

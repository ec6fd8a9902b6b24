//! Running jobs: every branch, map column and map row of some scenes in parallel with
//! rayon, each computed sequentially and in isolation, so results do not depend on the
//! thread count. Map rows run after their columns, which give their starting points.

pub mod accuracy;
pub mod bending;
mod bending_branch;
mod branch;
pub mod error;
mod events;
pub mod point;
pub mod reach;
mod start;
mod walk;
pub mod watch;

pub use branch::run_branch;
pub use walk::{corrector_settings, walk, walk_from_free_sphere, OutOfWork, WalkError};
pub use watch::JobWatch;

use crate::plan::{jobs, Job, Role};
use crate::results::{BranchResult, MapResult, SceneResult};
use crate::scene::{BranchSpec, Scene, Start};
use rayon::prelude::*;

/// Observes a run: told of each new point and of each finished job with its result (to
/// show progress, or to record results as they come).
pub trait Progress: Sync {
    /// A new point at `value` on job `index` of the run.
    fn point(&self, index: usize, value: f64);
    /// Job `index` finished with `result`.
    fn finish(&self, index: usize, result: &BranchResult);
    /// Whether the run was asked to stop: jobs not yet begun are then left undone, and
    /// those running end before their next continuation step; both are reported as
    /// stopped before they began (their results are not [`Progress::finish`]ed).
    fn stopped(&self) -> bool {
        false
    }
}

/// A borrowed observer observes as the one it borrows (a caller keeps its own and hands a
/// run a reference, boxed where the run wants to own one).
impl<P: Progress + ?Sized> Progress for &P {
    fn point(&self, index: usize, value: f64) {
        (**self).point(index, value)
    }
    fn finish(&self, index: usize, result: &BranchResult) {
        (**self).finish(index, result)
    }
    fn stopped(&self) -> bool {
        (**self).stopped()
    }
}

/// The failure of a job a stopped run did not begin.
pub const NOT_BEGUN: &str = "the run was stopped before this job began";

/// No progress display.
pub struct Silent;
impl Progress for Silent {
    fn point(&self, _: usize, _: f64) {}
    fn finish(&self, _: usize, _: &BranchResult) {}
}

/// Run scenes: branches and map columns in parallel, then map rows in parallel.
pub fn run_scenes(scenes: &[Scene], progress: &dyn Progress) -> Vec<SceneResult> {
    let results: Vec<Option<BranchResult>> = run_jobs(scenes, Vec::new(), progress)
        .into_iter()
        .map(Some)
        .collect();
    assemble(scenes, &results)
}

/// Run the jobs of `scenes` (in the order of [`jobs`]) that `done` does not already hold
/// (an empty `done` holds none): branches and map columns in parallel, then map rows in
/// parallel. Returns every job's result.
pub fn run_jobs(
    scenes: &[Scene],
    mut done: Vec<Option<BranchResult>>,
    progress: &dyn Progress,
) -> Vec<BranchResult> {
    let jobs = jobs(scenes);
    done.resize(jobs.len(), None);
    let run = |i: usize, job: &Job, branch: &BranchSpec| {
        if progress.stopped() {
            return not_begun(branch);
        }
        let asked = watch::Asked::default();
        let on_value = |v: f64| progress.point(i, v);
        let stop = || asked.ask(progress.stopped());
        let r = run_branch(&job.params, branch, &JobWatch::new(&on_value, &stop));
        if asked.said_yes() {
            // Cut short by the stop: not the job's result, so not reported as finished.
            return not_begun(branch);
        }
        progress.finish(i, &r);
        r
    };
    let first: Vec<(usize, BranchResult)> = jobs
        .par_iter()
        .enumerate()
        .filter(|(i, job)| done[*i].is_none() && !matches!(job.role, Role::Row { .. }))
        .map(|(i, job)| (i, run(i, job, &job.branch)))
        .collect();
    for (i, r) in first {
        done[i] = Some(r);
    }
    let rows: Vec<(usize, BranchResult)> = jobs
        .par_iter()
        .enumerate()
        .filter(|(i, _)| done[*i].is_none())
        .filter_map(|(i, job)| match &job.role {
            Role::Row { row, column, .. } => {
                let mut branch = job.branch.clone();
                branch.start = done[*column].as_ref().and_then(|c| start_of(c, *row));
                Some((i, run(i, job, &branch)))
            }
            _ => None,
        })
        .collect();
    for (i, r) in rows {
        done[i] = Some(r);
    }
    done.into_iter()
        .map(|r| r.expect("every job ran"))
        .collect()
}

/// The result of a job a stopped run did not begin: no points, failed before its start.
fn not_begun(branch: &BranchSpec) -> BranchResult {
    BranchResult {
        companion: branch.companion,
        free: None,
        name: branch.name.clone(),
        param: branch.swept(),
        log: branch.log,
        track: None,
        points: Vec::new(),
        events: Vec::new(),
        marks: Vec::new(),
        outcome: crate::results::Outcome::Failed {
            at: None,
            why: crate::results::Failure::Start(NOT_BEGUN.into()),
        },
        settings: crate::results::SettingsRecord::of(&branch.solver),
        timing: Default::default(),
    }
}

/// A row's start from mark `row` of its column, where the column reached it.
fn start_of(column: &BranchResult, row: usize) -> Option<Start> {
    let mark = column.marks.get(row)?;
    Some(Start {
        from: None,
        unknowns: mark.unknowns,
        rho_l: mark.solution.params.rho_l,
        bending: mark.bending_start.clone(),
    })
}

/// Results of jobs, in the order of [`jobs`], back into their scenes and maps. Jobs not
/// finished (`None`) are listed as the scene's pending jobs, and leave their branches out
/// and their map rows empty.
pub fn assemble(scenes: &[Scene], results: &[Option<BranchResult>]) -> Vec<SceneResult> {
    let jobs = jobs(scenes);
    let mut out: Vec<SceneResult> = scenes
        .iter()
        .map(|s| SceneResult {
            scene: s.clone(),
            branches: Vec::new(),
            maps: s
                .maps
                .iter()
                .map(|m| MapResult {
                    map: m.clone(),
                    values: vec![vec![None; m.x.values.len()]; m.y.values.len()],
                    rows: vec![None; m.y.values.len()],
                    column: None,
                    saturation: None,
                })
                .collect(),
            pending: Vec::new(),
        })
        .collect();
    for (job, result) in jobs.iter().zip(results) {
        let scene = &mut out[job.scene];
        let Some(result) = result else {
            scene.pending.push(job.label.clone());
            continue;
        };
        match &job.role {
            Role::Branch => scene.branches.push(result.clone()),
            Role::Column { maps } => {
                for &m in maps {
                    scene.maps[m].column = Some(result.clone());
                }
            }
            Role::Saturation { maps } => {
                for &m in maps {
                    scene.maps[m].saturation = Some(result.clone());
                }
            }
            Role::Row { maps, row, .. } => {
                for &m in maps {
                    let map = &mut scene.maps[m];
                    for mark in &result.marks {
                        if let Some(c) = map.map.x.values.iter().position(|v| *v == mark.value) {
                            map.values[*row][c] = Some(map_value(&map.map, &mark.solution));
                        }
                    }
                    map.rows[*row] = Some(result.clone());
                }
            }
        }
    }
    out
}

/// A map's value at a solution: in an SI scene the SI value of its quantity, where it
/// has one (else, as in a group scene, the dimensionless value).
fn map_value(map: &crate::scene::Map, r: &crate::results::SolutionRecord) -> f64 {
    map.si
        .and(r.si_value(map.quantity))
        .unwrap_or_else(|| r.value(map.quantity))
}

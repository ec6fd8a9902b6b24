//! Running jobs: every branch, map column and map row of some scenes in parallel with
//! rayon, each computed sequentially and in isolation, so results do not depend on the
//! thread count. Map rows run after their columns, which give their starting points.

pub mod accuracy;
mod branch;
mod events;
pub mod reach;

pub use branch::{corrector_settings, run_branch, walk, walk_from_free_sphere};

use crate::plan::{jobs, Job, Role};
use crate::results::{BranchResult, MapResult, SceneResult};
use crate::scene::{Branch, Scene, Start};
use rayon::prelude::*;

/// Progress reporting for a run: told of each new point and each finished job.
pub trait Progress: Sync {
    /// A new point at `value` on job `index` of the run.
    fn point(&self, index: usize, value: f64);
    /// Job `index` finished.
    fn finish(&self, index: usize);
}

/// No progress display.
pub struct Silent;
impl Progress for Silent {
    fn point(&self, _: usize, _: f64) {}
    fn finish(&self, _: usize) {}
}

/// Run scenes: branches and map columns in parallel, then map rows in parallel.
pub fn run_scenes(scenes: &[Scene], progress: &dyn Progress) -> Vec<SceneResult> {
    let jobs = jobs(scenes);
    let run = |i: usize, job: &Job, branch: &Branch| {
        let r = run_branch(&job.params, branch, &|v| progress.point(i, v));
        progress.finish(i);
        r
    };
    let mut results: Vec<Option<BranchResult>> = jobs
        .par_iter()
        .enumerate()
        .map(|(i, job)| match job.role {
            Role::Row { .. } => None,
            _ => Some(run(i, job, &job.branch)),
        })
        .collect();
    let rows: Vec<(usize, BranchResult)> = jobs
        .par_iter()
        .enumerate()
        .filter_map(|(i, job)| match &job.role {
            Role::Row { row, column, .. } => {
                let mut branch = job.branch.clone();
                branch.start = results[*column].as_ref().and_then(|c| start_of(c, *row));
                Some((i, run(i, job, &branch)))
            }
            _ => None,
        })
        .collect();
    for (i, r) in rows {
        results[i] = Some(r);
    }
    let results = results
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect();
    assemble(scenes, &jobs, results)
}

/// A row's start from mark `row` of its column, where the column reached it.
fn start_of(column: &BranchResult, row: usize) -> Option<Start> {
    let mark = column.marks.get(row)?;
    Some(Start {
        unknowns: mark.unknowns,
        rho_l: mark.solution.params.rho_l,
    })
}

/// Results of jobs, in the order of [`jobs`], back into their scenes and maps.
fn assemble(scenes: &[Scene], jobs: &[Job], results: Vec<BranchResult>) -> Vec<SceneResult> {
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
                    rows: Vec::new(),
                    column: None,
                })
                .collect(),
        })
        .collect();
    for (job, result) in jobs.iter().zip(results) {
        let scene = &mut out[job.scene];
        match &job.role {
            Role::Branch => scene.branches.push(result),
            Role::Column { maps } => {
                for &m in maps {
                    scene.maps[m].column = Some(result.clone());
                }
            }
            Role::Row { maps, row, .. } => {
                for &m in maps {
                    let map = &mut scene.maps[m];
                    for mark in &result.marks {
                        if let Some(c) = map.map.x.values.iter().position(|v| *v == mark.value) {
                            map.values[*row][c] = Some(mark.solution.value(map.map.quantity));
                        }
                    }
                    map.rows.push(result.clone());
                }
            }
        }
    }
    out
}

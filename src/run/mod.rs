//! Running jobs: every branch and map row of some scenes in parallel with rayon, each
//! computed sequentially and in isolation, so results do not depend on the thread count.

pub mod accuracy;
mod branch;
mod events;
pub mod reach;

pub use branch::{corrector_settings, run_branch, walk, walk_from_free_sphere};

use crate::plan::{jobs, Job};
use crate::results::{BranchResult, MapResult, SceneResult};
use crate::scene::Scene;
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

/// Run scenes: all branches and map rows of all scenes in parallel.
pub fn run_scenes(scenes: &[Scene], progress: &dyn Progress) -> Vec<SceneResult> {
    let jobs = jobs(scenes);
    let results: Vec<BranchResult> = jobs
        .par_iter()
        .enumerate()
        .map(|(i, job)| {
            let r = run_branch(&job.params, &job.branch, &|v| progress.point(i, v));
            progress.finish(i);
            r
        })
        .collect();
    assemble(scenes, &jobs, results)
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
                })
                .collect(),
        })
        .collect();
    for (job, result) in jobs.iter().zip(results) {
        let scene = &mut out[job.scene];
        match job.map_row {
            None => scene.branches.push(result),
            Some((m, r)) => {
                let map = &mut scene.maps[m];
                for mark in &result.marks {
                    if let Some(c) = map.map.x.values.iter().position(|v| *v == mark.value) {
                        map.values[r][c] = Some(mark.solution.value(map.map.quantity));
                    }
                }
                map.rows.push(result);
            }
        }
    }
    out
}

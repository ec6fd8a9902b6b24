//! Planning: scenes → jobs. A job is one unit of parallel work: a branch of a scene, or
//! one row of a parameter map (a branch along the map's x axis at one y value, with marks
//! at the grid's x values). Jobs come in a fixed order, so results are independent of how
//! they are scheduled.

use crate::format::number;
use crate::model::Params;
use crate::scene::{Branch, EventsFile, Scene, Track};

/// One unit of parallel work.
#[derive(Debug, Clone)]
pub struct Job {
    /// Index of the scene.
    pub scene: usize,
    /// For a map row: (map index, row index).
    pub map_row: Option<(usize, usize)>,
    /// Label for progress display.
    pub label: String,
    /// The groups the branch starts from.
    pub params: Params,
    /// The branch.
    pub branch: Branch,
}

/// All jobs of some scenes, in a fixed order: each scene's branches, then its map rows.
pub fn jobs(scenes: &[Scene]) -> Vec<Job> {
    let mut jobs = Vec::new();
    for (k, s) in scenes.iter().enumerate() {
        for b in &s.branches {
            jobs.push(Job {
                scene: k,
                map_row: None,
                label: format!("{}/{} ({})", s.name, b.name, b.param),
                params: s.params,
                branch: b.clone(),
            });
        }
        for (m, map) in s.maps.iter().enumerate() {
            for (r, &y) in map.y.values.iter().enumerate() {
                let x = &map.x;
                let (Some(&from), Some(&to)) = (x.values.first(), x.values.last()) else {
                    continue;
                };
                jobs.push(Job {
                    scene: k,
                    map_row: Some((m, r)),
                    label: format!("{}/{} {} = {}", s.name, map.name, map.y.param, number(y)),
                    params: s.params.with(map.y.param, y),
                    branch: Branch {
                        name: format!("{}-row{r}", map.name),
                        param: x.param,
                        from,
                        to,
                        log: x.log,
                        marks: x.values.clone(),
                        companion: None,
                        solver: map.solver.clone(),
                        events: EventsFile {
                            kink: false,
                            fold: true,
                            invalid: true,
                        },
                        track: map.of_kink.then_some(Track::Kink),
                    },
                });
            }
        }
    }
    jobs
}

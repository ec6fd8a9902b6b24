//! Planning: scenes → jobs. A job is one unit of parallel work: a branch of a scene, the
//! column of a parameter map (a branch along the map's y axis at its first x, with marks
//! at the grid's y values), or one row of a map (a branch along x at one y value, with
//! marks at the grid's x values, warm-started from its column's mark). Maps of a scene
//! with the same axes, kind and solver share their column and rows. Jobs come in a fixed
//! order, so results are independent of how they are scheduled.

use crate::format::number;
use crate::model::{Params, SiAxis, SiParams};
use crate::scene::{BranchSpec, EventsFile, Map, Scene, Track};

/// What a job is for.
#[derive(Debug, Clone, PartialEq)]
pub enum Role {
    /// A branch of its scene.
    Branch,
    /// The column of these maps (indices in the scene): the rows' starting points.
    Column {
        /// The maps sharing it.
        maps: Vec<usize>,
    },
    /// The saturation line of these solution maps over ρ̄_l: the tracked kink ρ̄_l*
    /// along their y axis, drawn over them.
    Saturation {
        /// The maps sharing it.
        maps: Vec<usize>,
    },
    /// Row `row` of these maps, started from mark `row` of job `column`.
    Row {
        /// The maps sharing it.
        maps: Vec<usize>,
        /// The row's index.
        row: usize,
        /// Index of the column job in the run.
        column: usize,
    },
}

/// One unit of parallel work.
#[derive(Debug, Clone)]
pub struct Job {
    /// Index of the scene.
    pub scene: usize,
    /// What it is for.
    pub role: Role,
    /// Label for progress display.
    pub label: String,
    /// The groups the branch starts from.
    pub params: Params,
    /// The branch.
    pub branch: BranchSpec,
}

impl Job {
    /// What the job is, in a word: `branch`, `column`, `saturation` or `row`.
    pub fn kind(&self) -> &'static str {
        match self.role {
            Role::Branch => "branch",
            Role::Column { .. } => "column",
            Role::Saturation { .. } => "saturation",
            Role::Row { .. } => "row",
        }
    }
}

/// Whether two maps compute the same rows.
fn same_rows(a: &Map, b: &Map) -> bool {
    a.x == b.x && a.y == b.y && a.of_kink == b.of_kink && a.solver == b.solver
}

/// A branch along one map axis with marks at its grid values (events a map needs only:
/// folds and validity bounds).
fn axis_branch(
    map: &Map,
    name: String,
    along: &crate::scene::Axis,
    base: Option<SiParams>,
) -> Option<BranchSpec> {
    let (&from, &to) = (along.values.first()?, along.values.last()?);
    Some(BranchSpec {
        name,
        param: along.param,
        si: along.si.zip(base).map(|(name, base)| SiAxis { name, base }),
        from,
        to,
        log: along.log,
        marks: along.values.clone(),
        companion: None,
        solver: map.solver.clone(),
        events: EventsFile {
            kink: false,
            fold: true,
            invalid: true,
        },
        track: map.of_kink.then_some(Track::Kink),
        full_marks: false,
        sensitivities: false,
        drawn: Vec::new(),
        start: None,
        kappa_b: None,
    })
}

/// For a solution map over ρ̄_l: the tracked kink ρ̄_l* along the map's y axis, where
/// the map's adhesion saturates.
fn saturation_branch(map: &Map) -> Option<BranchSpec> {
    if map.of_kink || map.x.param != crate::model::ParamName::RhoL {
        return None;
    }
    let mut line = axis_branch(map, format!("{}-saturation", map.name), &map.y, map.si)?;
    line.track = Some(Track::Kink);
    line.marks = Vec::new();
    line.events.fold = false;
    Some(line)
}

/// SI inputs with a map axis's input at `value` (a group axis leaves them as they are).
fn at_axis(si: SiParams, axis: &crate::scene::Axis, value: f64) -> SiParams {
    match axis.si {
        Some(name) => si.with(name, value),
        None => si,
    }
}

/// All jobs of some scenes, in a fixed order: each scene's branches, then for each set
/// of maps sharing their rows the column, then the rows.
pub fn jobs(scenes: &[Scene]) -> Vec<Job> {
    let mut jobs = Vec::new();
    for (k, s) in scenes.iter().enumerate() {
        for b in &s.branches {
            jobs.push(Job {
                scene: k,
                role: Role::Branch,
                label: format!("{}/{} ({})", s.name, b.name, b.param),
                params: s.params,
                branch: b.clone(),
            });
        }
        let mut planned: Vec<usize> = Vec::new();
        for (m, map) in s.maps.iter().enumerate() {
            if planned.iter().any(|&p| same_rows(&s.maps[p], map)) {
                continue;
            }
            planned.push(m);
            let maps: Vec<usize> = (m..s.maps.len())
                .filter(|&o| same_rows(&s.maps[o], map))
                .collect();
            let Some(&x0) = map.x.values.first() else {
                continue;
            };
            // In an SI scene each branch's SI inputs hold the other axis's value.
            let at_x0 = map.si.map(|si| at_axis(si, &map.x, x0));
            let Some(column) = axis_branch(map, format!("{}-column", map.name), &map.y, at_x0)
            else {
                continue;
            };
            let column_index = jobs.len();
            jobs.push(Job {
                scene: k,
                role: Role::Column { maps: maps.clone() },
                label: format!(
                    "{}/{} column at {} = {}",
                    s.name,
                    map.name,
                    map.x.swept(),
                    number(x0)
                ),
                params: at_x0.map_or(s.params.with(map.x.param, x0), |si| si.groups()),
                branch: column,
            });
            if let Some(line) = saturation_branch(map) {
                jobs.push(Job {
                    scene: k,
                    role: Role::Saturation { maps: maps.clone() },
                    label: format!("{}/{} saturation line", s.name, map.name),
                    params: s.params,
                    branch: line,
                });
            }
            for (r, &y) in map.y.values.iter().enumerate() {
                let at_y = map.si.map(|si| at_axis(si, &map.y, y));
                let Some(row) = axis_branch(map, format!("{}-row{r}", map.name), &map.x, at_y)
                else {
                    continue;
                };
                jobs.push(Job {
                    scene: k,
                    role: Role::Row {
                        maps: maps.clone(),
                        row: r,
                        column: column_index,
                    },
                    label: format!("{}/{} {} = {}", s.name, map.name, map.y.swept(), number(y)),
                    params: at_y.map_or(s.params.with(map.y.param, y), |si| si.groups()),
                    branch: row,
                });
            }
        }
    }
    jobs
}

//! What a run produces, as plain typed data: solutions, events, outcomes, branches, maps
//! and scenes. Everything here is `Serialize` (the JSON of summary.json) and the types a
//! person reads are `Display`. Nothing here computes; `output` only reads it.

mod accuracy;
mod event;
mod outcome;
mod point;
mod solution;

pub use accuracy::{AccuracyMethod, AccuracyReport, AccuracyRun, FailedRun};
pub use event::{CellEvent, EventRecord};
pub use outcome::{At, Boundary, Failure, Outcome};
pub use point::{Point, FREE_SPHERE_ROUTE};
pub use solution::{SiRecord, SolutionRecord};

use crate::cell::problem::Companion;
use crate::cell::ProfileRow;
use crate::format::Exact;
use crate::model::{ParamName, Swept};
use crate::scene::{Map, Scene};
use serde::{Deserialize, Serialize};

/// Estimated error of a mark's observables: their difference to a re-solve with the
/// method tightened (adaptive: tol/100; RK4: twice the steps) and Newton converged to
/// 1e-12, which bounds both the discretisation and the Newton stopping error.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct ErrorEstimate {
    /// Estimated |error| of F̄_ad.
    #[serde(rename = "F_ad")]
    pub f_ad: f64,
    /// Estimated |error| of h̄_T.
    pub height: f64,
    /// Estimated |error| of p̄_f.
    pub p_f: f64,
}

/// The sensitivities at a mark or kink of a scene that asks for them: one set, both
/// one-sided sets at a kink (receptor-limited first), or why there are none (`{"error":
/// why}`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SensitivityRecord {
    /// The sets.
    Sets(Vec<crate::cell::sensitivity::Sensitivities>),
    /// Why there are none.
    Missing {
        /// The reason.
        error: String,
    },
}

impl SensitivityRecord {
    /// The record of a computation's outcome.
    pub fn of(
        outcome: crate::cell::sensitivity::Counted<Vec<crate::cell::sensitivity::Sensitivities>>,
    ) -> Self {
        match outcome {
            Ok((sets, _)) => SensitivityRecord::Sets(sets),
            Err(e) => SensitivityRecord::Missing {
                error: e.to_string(),
            },
        }
    }

    /// The sets (none where they are missing).
    pub fn sets(&self) -> &[crate::cell::sensitivity::Sensitivities] {
        match self {
            SensitivityRecord::Sets(sets) => sets,
            SensitivityRecord::Missing { .. } => &[],
        }
    }
}

/// A mark with its observables and profile.
#[derive(Debug, Clone, Serialize)]
pub struct MarkRecord {
    /// The mark value.
    pub value: f64,
    /// Estimated error of the observables (not made for map rows).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_estimate: Option<ErrorEstimate>,
    /// Sensitivities, where the scene asks for them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivities: Option<SensitivityRecord>,
    /// The solution there.
    #[serde(flatten)]
    pub solution: SolutionRecord,
    /// The profile along φ (written as CSV, not in JSON; empty for map rows).
    #[serde(skip)]
    pub profile: Vec<ProfileRow>,
    /// The unknowns there (a warm start for other branches; zeros at a mark with
    /// bending, from which nothing starts).
    #[serde(skip)]
    pub unknowns: crate::cell::Unknowns,
    /// With bending, the profile with its bending columns (written as the mark's CSV in
    /// place of `profile`, whose rows it embeds).
    #[serde(skip)]
    pub bending_profile: Vec<crate::cell::bending::BendingRow>,
    /// With bending, what takes the solution up again (a map row starts from it).
    #[serde(skip)]
    pub bending_start: Option<crate::cell::bending::BendingStart>,
}

/// Work and time of one branch (kept apart from the data: timings vary run to run).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default)]
pub struct BranchTiming {
    /// Wall time in seconds.
    pub wall_s: f64,
    /// Newton iterations (corrector, landing, event location, prelude).
    pub newton_iterations: u64,
    /// Shooting integrations (plain, of the state alone).
    pub shooting_integrations: u64,
    /// Integrations of the state with its sensitivities (exact Jacobians, a scene's
    /// sensitivities), counted apart: each costs a few plain ones.
    #[serde(default)]
    pub sensitivity_integrations: u64,
    /// Rejected continuation steps.
    pub rejected_steps: u64,
}

/// The solver settings a branch was computed with, in force (defaults filled in).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SettingsRecord {
    /// Integration method with its tolerance or steps.
    #[serde(flatten)]
    pub method: crate::cell::Method,
    /// The corrector's tolerance on ‖r‖∞.
    pub newton_tol: f64,
    /// The Newton increment test (relative).
    pub step_tol: f64,
    /// First, smallest and largest arclength steps.
    pub ds: f64,
    /// Smallest step.
    pub ds_min: f64,
    /// Largest step.
    pub ds_max: f64,
    /// Point limit.
    pub max_points: usize,
    /// Weight of the state in the arclength norm.
    pub theta: f64,
    /// Corrector iterations aimed at.
    pub target_iterations: u64,
    /// Largest step growth.
    pub growth: f64,
    /// Smallest step shrink.
    pub shrink: f64,
}

impl SettingsRecord {
    /// The record of a branch's settings.
    pub fn of(solver: &crate::scene::BranchSolver) -> Self {
        let c = &solver.continuation;
        SettingsRecord {
            method: solver.method,
            newton_tol: c.newton().tol(),
            step_tol: c.newton().step_tol(),
            ds: c.ds(),
            ds_min: c.ds_min(),
            ds_max: c.ds_max(),
            max_points: c.max_points(),
            theta: c.theta(),
            target_iterations: c.target_iterations(),
            growth: c.growth(),
            shrink: c.shrink(),
        }
    }
}

/// What a branch follows when it is not a solution branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tracked {
    /// The saturation kink, with ρ̄_l free.
    Kink,
    /// A fold, with its fold group free.
    Fold,
}

/// A computed branch.
#[derive(Debug, Clone, Serialize)]
pub struct BranchResult {
    /// The companion group, if any.
    #[serde(skip)]
    pub companion: Option<Companion>,
    /// The free group of a tracked event (ρ̄_l for a kink, the fold's group for a fold).
    #[serde(skip)]
    pub free: Option<ParamName>,
    /// Name.
    pub name: String,
    /// What is swept (written as its name).
    #[serde(serialize_with = "Swept::serialize_name")]
    pub param: Swept,
    /// Logarithmic.
    pub log: bool,
    /// For a tracked event, which (points are then the event's points, with the free group
    /// at its value there); absent for a solution branch.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub track: Option<Tracked>,
    /// Points in order of arclength.
    pub points: Vec<SolutionRecord>,
    /// Events in order.
    pub events: Vec<EventRecord>,
    /// Marks in the order given.
    pub marks: Vec<MarkRecord>,
    /// How the branch ended.
    #[serde(rename = "stop")]
    pub outcome: Outcome,
    /// The solver settings in force.
    pub settings: SettingsRecord,
    /// Timing.
    #[serde(skip)]
    pub timing: BranchTiming,
}

impl BranchResult {
    /// The points that miss the accuracy their method was asked for
    /// ([`crate::cell::Violation::AccuracyNotMet`]): a branch goes on past them (they are
    /// not a validity boundary), but a run that has them has not delivered what it was
    /// asked for.
    pub fn inaccurate_points(&self) -> impl Iterator<Item = &SolutionRecord> {
        self.points.iter().filter(|p| {
            p.violations
                .contains(&crate::cell::Violation::AccuracyNotMet)
        })
    }

    /// For a branch with inaccurate points, a line saying how many, where the first is
    /// and its estimated error against the bound.
    pub fn inaccuracy(&self, scene: &str) -> Option<String> {
        let mut bad = self.inaccurate_points();
        let first = bad.next()?;
        Some(format!(
            "{scene}/{}: {} of {} points miss the requested accuracy, the first at {} = {} \
             (estimated error {:.2e} above its bound {:.2e}: a finer tol, or more RK4 steps)",
            self.name,
            1 + bad.count(),
            self.points.len(),
            self.param,
            Exact(first.swept_value(self.param)),
            first.estimated_error,
            first.error_bound
        ))
    }

    /// The saturation kinks found on the branch.
    pub fn kinks(&self) -> impl Iterator<Item = &EventRecord> {
        self.events
            .iter()
            .filter(|e| matches!(e.kind, CellEvent::Kink { .. }))
    }
}

/// A computed parameter map.
#[derive(Debug, Clone)]
pub struct MapResult {
    /// The map.
    pub map: Map,
    /// `values[row][column]`: the quantity at (`x[column]`, `y[row]`); `None` where the row's
    /// branch did not reach that x.
    pub values: Vec<Vec<Option<f64>>>,
    /// The row branches (their outcomes and timings), one per y value; `None` for a row
    /// not yet computed (an interrupted run).
    pub rows: Vec<Option<BranchResult>>,
    /// The column branch along y at the first x that the rows started from, if the map
    /// had one (shared with the maps that share its rows).
    pub column: Option<BranchResult>,
    /// For a solution map over ρ̄_l: the tracked kink along y (its points give ρ̄_l*(y),
    /// the saturation line).
    pub saturation: Option<BranchResult>,
}

impl SceneResult {
    /// A line for each branch (map rows, columns and saturation lines included) with
    /// points that miss the requested accuracy.
    pub fn inaccuracies(&self) -> Vec<String> {
        let name = &self.scene.name;
        let maps = self.maps.iter().flat_map(|m| {
            m.rows
                .iter()
                .flatten()
                .chain(m.column.iter())
                .chain(m.saturation.iter())
        });
        self.branches
            .iter()
            .chain(maps)
            .filter_map(|b| b.inaccuracy(name))
            .collect()
    }
}

/// A computed scene.
#[derive(Debug, Clone)]
pub struct SceneResult {
    /// The scene.
    pub scene: Scene,
    /// Its branches in the scene's order.
    pub branches: Vec<BranchResult>,
    /// Its parameter maps in the scene's order.
    pub maps: Vec<MapResult>,
    /// Jobs not yet computed, by their labels (empty for a complete result; else the
    /// result of an interrupted run, with their branches and rows left out).
    pub pending: Vec<String>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::observables::Violation;
    use crate::cell::solve::{solve, sphere_guess, SolverSettings};
    use crate::model::Params;

    fn record() -> SolutionRecord {
        let p = Params::default().with(ParamName::RhoL, 0.5);
        SolutionRecord::new(&solve(&p, &sphere_guess(&p), &SolverSettings::default()).unwrap())
    }

    #[test]
    fn events_serialise_kind_place_and_their_own_fields_first() {
        let kink = EventRecord {
            kind: CellEvent::Kink {
                slope_below: 0.5,
                slope_above: 0.0,
                uncertainty: Some(1e-11),
            },
            param: Swept::Group(ParamName::RhoL),
            value: 0.98,
            converged: true,
            bracket: [0.98, 0.98],
            solution: record(),
            sensitivities: None,
        };
        let v = serde_json::to_value(&kink).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        assert_eq!(
            keys[..9],
            [
                "kind",
                "param",
                "value",
                "converged",
                "bracket",
                "slope_below",
                "slope_above",
                "uncertainty",
                "params"
            ]
        );
        assert_eq!(v["kind"], "kink");
        let invalid = EventRecord {
            kind: CellEvent::Invalid {
                condition: Violation::TensionNotPositive,
            },
            ..kink
        };
        let v = serde_json::to_value(&invalid).unwrap();
        assert_eq!(v["kind"], "invalid");
        assert_eq!(v["condition"], "tension_not_positive");
        assert!(v.get("slope_below").is_none());
        assert_eq!(
            invalid.to_string(),
            "validity boundary (the membrane tension is no longer positive) at rho_l = 0.98"
        );
    }

    #[test]
    fn outcomes_serialise_as_their_sentences() {
        let at = At {
            param: Swept::Group(ParamName::Kappa),
            value: 38.9,
        };
        let stopped = Outcome::Stopped {
            at,
            why: Boundary::ContactVanished,
        };
        let failed = Outcome::Failed {
            at: Some(at),
            why: Failure::MaxPoints(2000),
        };
        assert_eq!(serde_json::to_value(Outcome::Reached).unwrap(), "reached");
        assert_eq!(
            serde_json::to_value(&stopped).unwrap(),
            stopped.to_string().as_str()
        );
        assert!(stopped
            .to_string()
            .starts_with("stopped at kappa = 38.9: the contact vanishes"));
        assert_eq!(
            failed.to_string(),
            "failed after kappa = 38.9: max_points = 2000 reached"
        );
        assert!(failed.is_failure() && !stopped.is_failure());
    }
}

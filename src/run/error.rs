//! Why a stage of a branch's run failed (its start, an event search, an error estimate,
//! a kink's slopes), by kind; its text is the sentence the outputs show.

use super::reach::ReachError;
use super::walk::WalkError;
use crate::cell::SolveError;
use crate::model::{ParamName, Params};
use crate::numerics::continuation::Stop;

/// Why a stage of a branch's run failed.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// A walk of the family failed.
    #[error(transparent)]
    Walk(Box<WalkError>),
    /// A solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// `solve`'s routes to a point failed.
    #[error(transparent)]
    Reach(#[from] ReachError),
    /// The search for the saturation kink went the whole way and found none.
    #[error("no saturation kink for rho_l in [0, {search_to}] at {params}")]
    NoKink {
        /// The end of the search.
        search_to: f64,
        /// The other groups.
        params: Params,
    },
    /// The search for the saturation kink from the free sphere stopped before finding
    /// one, and the search down from its far end failed too.
    #[error("the search for the saturation kink (rho_l from 0 to {search_to} at {params}) stopped before finding one: {up}; {down}")]
    KinkSearchStopped {
        /// The end of the search.
        search_to: f64,
        /// The other groups.
        params: Params,
        /// How the search up stopped.
        up: Box<Stop>,
        /// Why the search down failed.
        down: Box<StageError>,
    },
    /// A search that stopped (its stop, in the engine's terms).
    #[error("{0}")]
    Stopped(Box<Stop>),
    /// The branch in `param` from `from` to `to` has no fold.
    #[error(
        "no fold of the branch in {param} from {from} to {to} (it {}); the model has none there",
        how(stop)
    )]
    NoFold {
        /// The swept group.
        param: ParamName,
        /// The branch's start.
        from: f64,
        /// The branch's end.
        to: f64,
        /// How it ended.
        stop: Box<Stop>,
    },
    /// The branch's walk from the free sphere failed, and so did `solve`'s other routes.
    #[error("{walk}; nor otherwise: {otherwise}")]
    NorOtherwise {
        /// Why the walk failed.
        walk: Box<WalkError>,
        /// Why the other routes failed.
        otherwise: Box<StageError>,
    },
    /// The engine reported something the cell's walks never ask for.
    #[error("{0}")]
    Unexpected(&'static str),
    /// A failure, with where it happened.
    #[error("{context}: {source}")]
    Context {
        /// Where, in words.
        context: String,
        /// What failed.
        #[source]
        source: Box<StageError>,
    },
}

impl From<WalkError> for StageError {
    fn from(e: WalkError) -> Self {
        StageError::Walk(Box::new(e))
    }
}

impl StageError {
    /// This failure, `context` saying where.
    pub fn context(self, context: impl Into<String>) -> Self {
        StageError::Context {
            context: context.into(),
            source: Box::new(self),
        }
    }
}

/// How a search for a fold ended, in words.
fn how(stop: &Stop) -> String {
    match stop {
        Stop::Reached => "reached its end without turning".to_string(),
        other => format!("stopped: {other}"),
    }
}

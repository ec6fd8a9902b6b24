//! The one error type of the numerical layer, matched by kind, and the error of settings
//! built outside their ranges.

use crate::format::Exact;

/// Why a numerical method could not produce what it was asked for.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The problem could not be evaluated at a point; its own words (e.g. a shot that
    /// breaks down). Problems map their own errors into this.
    #[error("{0}")]
    Evaluation(String),
    /// A linear system that must be regular is singular: what it was.
    #[error("singular {0}")]
    Singular(&'static str),
    /// A Newton solve stopped without meeting its tolerance (its own account of why).
    /// `residual_floor` is the residual where it stagnated with increments already of
    /// rounding size: the equations' rounding floor, which no smaller step lowers.
    #[error("{solve}: {reason}")]
    NotConverged {
        /// Which solve.
        solve: &'static str,
        /// Why it stopped.
        reason: String,
        /// The residual it stagnated at, where it did.
        residual_floor: Option<f64>,
    },
    /// Input the method cannot work from (e.g. a zero initial tangent).
    #[error("{0}")]
    Input(&'static str),
    /// The point lacks what the method needs there (e.g. a fold condition without a
    /// gradient).
    #[error("{0}")]
    Degenerate(&'static str),
    /// Settings outside their ranges.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// An error with what was being done when it happened.
    #[error("{context}: {source}")]
    Context {
        /// What was being done.
        context: String,
        /// The error.
        #[source]
        source: Box<Error>,
    },
}

impl Error {
    /// This error with what was being done when it happened.
    pub fn context(self, context: impl Into<String>) -> Self {
        Error::Context {
            context: context.into(),
            source: Box::new(self),
        }
    }

    /// The error beneath any context.
    pub fn root(&self) -> &Error {
        match self {
            Error::Context { source, .. } => source.root(),
            e => e,
        }
    }
}

/// A result of the numerical layer.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A setting outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{name} = {value}: allowed range is {allowed}", value = Exact(*value))]
pub struct SettingsError {
    /// The setting.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// The allowed range in words.
    pub allowed: String,
}

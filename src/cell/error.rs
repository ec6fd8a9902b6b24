//! The cell layer's error: why the cell could not be evaluated at a point.

use super::shooting::ShootError;
use crate::model::ParamsError;
use crate::numerics;

/// Why the cell could not be evaluated at a point: the groups are outside the model's
/// domain, or the shot breaks down.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvaluationError {
    /// The groups are outside the model's domain.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// The shooting map could not be evaluated.
    #[error(transparent)]
    Shoot(#[from] ShootError),
    /// The solve's work budget is spent.
    #[error("work budget spent ({most} integration steps)")]
    WorkSpent {
        /// The budget.
        most: u64,
    },
}

impl From<ShootError> for numerics::Error {
    fn from(e: ShootError) -> Self {
        EvaluationError::from(e).into()
    }
}

impl From<EvaluationError> for numerics::Error {
    fn from(e: EvaluationError) -> Self {
        numerics::Error::Evaluation(e.to_string())
    }
}

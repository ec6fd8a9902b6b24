//! The corrector's parts: the square system [F(x, p); constraint] = 0 it solves on the
//! problem or on a frozen discretisation of it, and the chord Jacobian it iterates with
//! (extrapolated from the last two fresh ones, Broyden-updated where asked). The walker
//! drives them ([`super::walker`]).

use crate::numerics::error::Result;
use crate::numerics::linalg::append;
use crate::numerics::linalg::{LinearSolver, LuCache, StoredMatrix};
use crate::numerics::newton::SquareSystem;
use crate::numerics::problem::{ContinuationProblem, Frozen};
use nalgebra::{DMatrix, DVector};

/// What a corrector solves for besides F = 0.
#[derive(Clone, Copy)]
pub(super) enum Constraint<'a> {
    /// The pseudo-arclength condition ⟨t, z − anchor⟩_θ = rowᵀ(z − anchor) = 0 in
    /// z = (x, p), with `row` the θ-weighted tangent.
    Arclength {
        row: &'a DVector<f64>,
        anchor: &'a DVector<f64>,
    },
    /// A fixed parameter: F(·, p) = 0 in x alone (landing on a value).
    Parameter(f64),
}

impl Constraint<'_> {
    /// [F_x | F_p] made square: bordered by tᵀ, or F_x alone.
    pub(super) fn square(&self, j: &StoredMatrix, n: usize) -> StoredMatrix {
        match self {
            Constraint::Arclength { row, .. } => j.bordered(row),
            Constraint::Parameter(_) => j.leading_columns(n),
        }
    }

    /// The constraint's residual at z given F there: [F; rowᵀ(z − anchor)], or F.
    pub(super) fn residual(&self, f: DVector<f64>, z: &DVector<f64>) -> DVector<f64> {
        match self {
            Constraint::Arclength { row, anchor } => append(&f, row.dot(&(z - *anchor))),
            Constraint::Parameter(_) => f,
        }
    }

    /// (x, p) of the system's unknowns z: (x, p) itself, or x alone at a fixed parameter.
    pub(super) fn point(&self, z: &DVector<f64>, n: usize) -> (DVector<f64>, f64) {
        match self {
            Constraint::Arclength { .. } => (z.rows(0, n).into(), z[n]),
            Constraint::Parameter(p) => (z.clone(), *p),
        }
    }
}

/// The equations a corrector iterates on: the problem, or the problem frozen on the
/// discretisation adapted at a point.
#[derive(Clone, Copy)]
pub(super) enum Equations<'a> {
    /// The problem itself.
    Problem(&'a dyn ContinuationProblem),
    /// A frozen discretisation of it.
    Frozen(&'a dyn Frozen),
}

impl Equations<'_> {
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>> {
        let f = match self {
            Equations::Problem(q) => q.residual(x, p),
            Equations::Frozen(q) => q.residual(x, p),
        }?;
        checked_shape(x.len(), &f, None)?;
        Ok(f)
    }
    pub(super) fn jacobian(
        &self,
        x: &DVector<f64>,
        p: f64,
    ) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let (f, j) = match self {
            Equations::Problem(q) => q.jacobian(x, p),
            Equations::Frozen(q) => q.jacobian(x, p),
        }?;
        checked_shape(x.len(), &f, Some(&j))?;
        Ok((f, j))
    }
}

/// A problem's residual has n components and its [F_x | F_p] is n × (n + 1), or the
/// linear algebra downstream would panic: a problem that breaks this is refused here.
pub(super) fn checked_shape(
    n: usize,
    f: &DVector<f64>,
    jacobian: Option<&DMatrix<f64>>,
) -> Result<()> {
    if f.len() != n {
        return Err(crate::numerics::Error::Input(
            "the residual has another number of components than dim()",
        ));
    }
    if jacobian.is_some_and(|j| j.shape() != (n, n + 1)) {
        return Err(crate::numerics::Error::Input(
            "the Jacobian [F_x | F_p] is not dim() × (dim() + 1)",
        ));
    }
    Ok(())
}

/// The corrector's square system on some equations. With a `chord` Jacobian it is a
/// chord iteration: a cached [F_x | F_p], bordered, instead of differentiating at every
/// iterate.
pub(super) struct Corrector<'a> {
    equations: Equations<'a>,
    constraint: Constraint<'a>,
    n: usize,
    chord: Option<StoredMatrix>,
}

impl<'a> Corrector<'a> {
    pub(super) fn new(
        equations: Equations<'a>,
        n: usize,
        constraint: Constraint<'a>,
        jacobian: Option<&StoredMatrix>,
    ) -> Self {
        let chord = jacobian.map(|j| constraint.square(j, n));
        Corrector {
            equations,
            constraint,
            n,
            chord,
        }
    }
}

impl SquareSystem for Corrector<'_> {
    fn residual(&self, z: &DVector<f64>) -> Result<DVector<f64>> {
        let (x, p) = self.constraint.point(z, self.n);
        let f = self.equations.residual(&x, p)?;
        Ok(self.constraint.residual(f, z))
    }
    fn jacobian(&self, z: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let (x, p) = self.constraint.point(z, self.n);
        let (f, j) = self.equations.jacobian(&x, p)?;
        let square = match self.constraint {
            Constraint::Arclength { row, .. } => crate::numerics::linalg::bordered(&j, row),
            Constraint::Parameter(_) => j.columns(0, self.n).into(),
        };
        Ok((self.constraint.residual(f, z), square))
    }
    fn frozen_jacobian(&self) -> Option<&StoredMatrix> {
        self.chord.as_ref()
    }
}

/// A freshly computed Jacobian: the arclength and the point (x, p) it was taken at.
pub(super) struct Anchor {
    pub(super) arc: f64,
    pub(super) at: DVector<f64>,
    pub(super) jacobian: StoredMatrix,
}

/// The corrector's Jacobian between points: the chord [F_x | F_p] the next corrector
/// starts with, the fresh ones it extrapolates from, and the factorisation of the last
/// bordered matrix (shared by correctors and tangents).
#[derive(Default)]
pub(super) struct Chord {
    /// [F_x | F_p] of an earlier point: the next corrector's chord Jacobian
    /// (Broyden-updated along the way where the settings ask for it).
    pub(super) jacobian: Option<StoredMatrix>,
    /// The last two freshly computed Jacobians with the arclength where they were taken:
    /// between refreshes the chord Jacobian is their linear extrapolation, so its error
    /// grows with the square of the distance instead of linearly.
    pub(super) anchors: Vec<Anchor>,
    /// The factorisation of the last bordered matrix.
    pub(super) lu: LuCache,
}

impl Chord {
    /// No Jacobian yet; systems factorised with `solver`.
    pub(super) fn new(solver: LinearSolver) -> Self {
        Chord {
            lu: LuCache::new(solver),
            ..Chord::default()
        }
    }

    /// A fresh `jacobian` taken at (x, p), at arclength `arc`: the chord Jacobian, and
    /// the newest anchor.
    pub(super) fn fresh(&mut self, jacobian: &StoredMatrix, x: &DVector<f64>, p: f64, arc: f64) {
        self.jacobian = Some(jacobian.clone());
        if self.anchors.len() == 2 {
            self.anchors.remove(0);
        }
        self.anchors.retain(|a| a.arc != arc);
        self.anchors.push(Anchor {
            arc,
            at: append(x, p),
            jacobian: jacobian.clone(),
        });
    }

    /// The chord Jacobian expected at arclength `arc`: the linear extrapolation of the
    /// last two fresh Jacobians (the last one alone while there is one).
    pub(super) fn expected(&self, arc: f64) -> Option<StoredMatrix> {
        match self.anchors.as_slice() {
            [] => None,
            [a] => Some(a.jacobian.clone()),
            [.., a, b] => {
                let w = (arc - a.arc) / (b.arc - a.arc);
                Some(StoredMatrix::lerp(&a.jacobian, &b.jacobian, w))
            }
        }
    }

    /// Take a corrector's Broyden-updated square matrix back as the chord Jacobian.
    pub(super) fn adopt(&mut self, square: StoredMatrix, constraint: Constraint<'_>, n: usize) {
        match constraint {
            Constraint::Arclength { .. } => self.jacobian = Some(square.leading_rows(n)),
            Constraint::Parameter(_) => {
                if let Some(j) = &mut self.jacobian {
                    *j = j.with_leading_columns(&square);
                }
            }
        }
    }

    /// Forget the anchors taken before arclength `arc` (a kink lies between).
    pub(super) fn forget_before(&mut self, arc: f64) {
        self.anchors.retain(|a| a.arc >= arc);
    }
}

/// The Broyden update of [F_x | F_p] along the step `dz` between two branch points, where
/// F vanishes at both ends: J += (0 − J dz) dzᵀ / dzᵀdz. Corrector steps are orthogonal to
/// the tangent, so without it the Jacobian would never learn the branch's direction, and
/// its null vector, the tangent, would go stale.
pub(super) fn secant_update(j: StoredMatrix, dz: &DVector<f64>) -> StoredMatrix {
    let norm2 = dz.norm_squared();
    if norm2 > 0.0 {
        let update = -j.mul_vec(dz) / norm2;
        j.rank_one_update(&update, dz)
    } else {
        j
    }
}

//! The corrector's parts: the square system [F(x, p); constraint] = 0 it solves on the
//! problem or on a frozen discretisation of it, and the chord Jacobian it iterates with
//! (extrapolated from the last two fresh ones, Broyden-updated where asked). The walker
//! drives them ([`super::walker`]).

use crate::numerics::error::Result;
use crate::numerics::linalg::{append, bordered};
use crate::numerics::linalg::{LinearSolver, LuCache};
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
    pub(super) fn square(&self, j: DMatrix<f64>, n: usize) -> DMatrix<f64> {
        match self {
            Constraint::Arclength { row, .. } => bordered(j, row),
            Constraint::Parameter(_) => j.columns(0, n).into(),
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
        match self {
            Equations::Problem(q) => q.residual(x, p),
            Equations::Frozen(q) => q.residual(x, p),
        }
    }
    pub(super) fn jacobian(
        &self,
        x: &DVector<f64>,
        p: f64,
    ) -> Result<(DVector<f64>, DMatrix<f64>)> {
        match self {
            Equations::Problem(q) => q.jacobian(x, p),
            Equations::Frozen(q) => q.jacobian(x, p),
        }
    }
}

/// The corrector's square system on some equations. With a `chord` Jacobian it is a
/// chord iteration: a cached [F_x | F_p], bordered, instead of differentiating at every
/// iterate.
pub(super) struct Corrector<'a> {
    equations: Equations<'a>,
    constraint: Constraint<'a>,
    n: usize,
    chord: Option<DMatrix<f64>>,
}

impl<'a> Corrector<'a> {
    pub(super) fn new(
        equations: Equations<'a>,
        n: usize,
        constraint: Constraint<'a>,
        jacobian: Option<DMatrix<f64>>,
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
        Ok((
            self.constraint.residual(f, z),
            self.constraint.square(j, self.n),
        ))
    }
    fn frozen_jacobian(&self) -> Option<&DMatrix<f64>> {
        self.chord.as_ref()
    }
}

/// A freshly computed Jacobian: the arclength and the point (x, p) it was taken at.
pub(super) struct Anchor {
    pub(super) arc: f64,
    pub(super) at: DVector<f64>,
    pub(super) jacobian: DMatrix<f64>,
}

/// The corrector's Jacobian between points: the chord [F_x | F_p] the next corrector
/// starts with, the fresh ones it extrapolates from, and the factorisation of the last
/// bordered matrix (shared by correctors and tangents).
#[derive(Default)]
pub(super) struct Chord {
    /// [F_x | F_p] of an earlier point: the next corrector's chord Jacobian
    /// (Broyden-updated along the way where the settings ask for it).
    pub(super) jacobian: Option<DMatrix<f64>>,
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
    pub(super) fn fresh(&mut self, jacobian: &DMatrix<f64>, x: &DVector<f64>, p: f64, arc: f64) {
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
    pub(super) fn expected(&self, arc: f64) -> Option<DMatrix<f64>> {
        match self.anchors.as_slice() {
            [] => None,
            [a] => Some(a.jacobian.clone()),
            [.., a, b] => {
                let (sa, ja, sb, jb) = (&a.arc, &a.jacobian, &b.arc, &b.jacobian);
                let w = (arc - sa) / (sb - sa);
                Some(ja + (jb - ja) * w)
            }
        }
    }

    /// Take a corrector's Broyden-updated square matrix back as the chord Jacobian.
    pub(super) fn adopt(&mut self, square: DMatrix<f64>, constraint: Constraint<'_>, n: usize) {
        match constraint {
            Constraint::Arclength { .. } => self.jacobian = Some(square.rows(0, n).into()),
            Constraint::Parameter(_) => {
                if let Some(j) = &mut self.jacobian {
                    j.columns_mut(0, n).copy_from(&square);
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
pub(super) fn secant_update(mut j: DMatrix<f64>, dz: &DVector<f64>) -> DMatrix<f64> {
    let norm2 = dz.norm_squared();
    if norm2 > 0.0 {
        let update = -(&j * dz) / norm2;
        j += update * dz.transpose();
    }
    j
}

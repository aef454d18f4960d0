//! The rigid constraint's saddle-point solve, and the reuse of its
//! factorisation across steps (`particle.N.constraint_solve`).
//!
//! The system of a step (`coupling::constraint`) is
//!
//! ```text
//! M lambda - K_r W = -r        K_r^T lambda - C W = e
//! ```
//!
//! with `M` the markers' step mobility (2n x 2n), `K_r` the rigid-motion
//! matrix (2n x 3, or 2n x 2 held), `C` the wall load's change with `W`,
//! `r = J u*` and `e` the wall load `L0` (first solve) or `r` the rigidity
//! residual and `e = 0` (a refinement). It is solved by the Schur complement
//! on a factorisation `M = LU`: `A = M^{-1} K_r`, `c = M^{-1} r`,
//! `(K_r^T A - C) W = e + K_r^T c`, `lambda = A W - c`.
//!
//! - **direct**: `M` assembled from the Green's table and factored at every
//!   step (3.9 of the 5.6 ms of a `particle-center-elliptic` step on this
//!   2-core Xeon, 76 markers, the rest the fluid step and its correction).
//! - **reused**: the factorisation `M_0 = M(X_0)` of an earlier step's
//!   markers `X_0` is kept. A step solves with it, the loop adds the exact
//!   linear response to the `lambda` found, and [`SaddleSolver::converged`]
//!   judges what is left, `|J u - K_r W|_inf` over the markers' velocity
//!   scale; while that is above the tolerance the step is refined (the
//!   system again with `M_0`, `r` the residual, `e = 0`: the balance stays
//!   exact), each refinement one more linear fluid step. The residual falls
//!   by `|I - M M_0^{-1}|`, measured about 1e-3 per refinement and growing
//!   about 6e-6 per step of the factorisation's age
//!   (`particle-center-elliptic`, 6.4 cells/um, session 21); `M` is factored
//!   anew at the next step once a step needed more than
//!   [`CONSTRAINT_REUSE_REFINEMENTS`], and within the step after
//!   [`CONSTRAINT_MAX_REFINEMENTS`] (then the next refinement is exact).
//!   Where an old factorisation serves badly (the step's first residual
//!   above [`CONSTRAINT_POOR_RESIDUAL`]: `particle-offcenter-biconcave`,
//!   7e-3 at one step of age) the step goes on with a fresh one and the
//!   next 1, 2, 4, ... 64 steps factor afresh, so that such a case costs
//!   about what a direct solve does. The markers `X_0` and that backoff go
//!   into a checkpoint, so that a resumed run factors the same `M_0` and
//!   goes on bit for bit.

use super::GreenMobility;
use super::green::AssemblyScratch;
use crate::config::{
    CONSTRAINT_MAX_BACKOFF, CONSTRAINT_MAX_REFINEMENTS, CONSTRAINT_POOR_RESIDUAL,
    CONSTRAINT_REUSE_REFINEMENTS, ConstraintSolve,
};
use crate::ib::KernelKind;
use nalgebra::{DMatrix, DVector, Dyn, LU};

/// What the reused solves of a run did (since it started or was resumed).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SolveStats {
    /// Constrained steps.
    pub steps: u64,
    /// Assemblies and factorisations of `M`.
    pub factorisations: u64,
    /// Refinements (each one linear fluid step).
    pub refinements: u64,
    /// Most refinements in one step.
    pub max_refinements: u64,
}

impl SolveStats {
    /// Refinements per constrained step.
    pub fn refinements_per_step(&self) -> f64 {
        self.refinements as f64 / (self.steps.max(1)) as f64
    }

    /// Constrained steps per factorisation.
    pub fn steps_per_factorisation(&self) -> f64 {
        self.steps as f64 / (self.factorisations.max(1)) as f64
    }
}

/// What a checkpoint keeps of a reused solve ([`SaddleSolver::carried`]).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ReusedCarry {
    /// Markers (m) of the factorisation (empty: factor at the next step's).
    pub reference: Vec<[f64; 2]>,
    /// The statistics so far.
    pub stats: SolveStats,
    /// Steps still to factor afresh after a miss, and the length of the
    /// last such run.
    pub direct: [u32; 2],
}

/// The factorisation of the markers' step mobility and when to renew it.
#[derive(Debug, Clone)]
pub struct SaddleSolver {
    mode: ConstraintSolve,
    tolerance: f64,
    m: Vec<f64>,
    scratch: AssemblyScratch,
    lu: Option<LU<f64, Dyn, Dyn>>,
    /// Markers (m) the factored `M` was assembled at (reused).
    reference: Vec<[f64; 2]>,
    renew: bool,
    /// Steps still to factor afresh after a miss, and the length of the
    /// last such run (doubled at each miss in a row).
    direct_for: u32,
    backoff: u32,
    /// Refinements in the current step.
    step_refinements: usize,
    stats: SolveStats,
}

/// The rigid part of a step's system: `K_r` (2n x nw) and the wall load's
/// `C` (nw x nw).
#[derive(Debug, Clone, Copy)]
pub struct RigidPart<'a> {
    /// The rigid-motion matrix.
    pub kr: &'a DMatrix<f64>,
    /// The wall load's change with `W`.
    pub c: &'a DMatrix<f64>,
}

/// A solution of the system: `lambda` (2n) and `W` (one per column of `K_r`).
pub type Solution = (DVector<f64>, DVector<f64>);

impl SaddleSolver {
    /// A direct solver.
    pub fn new() -> Self {
        Self {
            mode: ConstraintSolve::Direct,
            tolerance: crate::config::CONSTRAINT_TOLERANCE_DEFAULT,
            m: vec![],
            scratch: AssemblyScratch::default(),
            lu: None,
            reference: vec![],
            renew: false,
            direct_for: 0,
            backoff: 0,
            step_refinements: 0,
            stats: SolveStats::default(),
        }
    }

    /// Solve `mode`, stopping reused refinements at the relative rigidity
    /// residual `tolerance`.
    pub fn set_mode(&mut self, mode: ConstraintSolve, tolerance: f64) {
        self.mode = mode;
        self.tolerance = tolerance;
        self.lu = None;
    }

    /// The mode.
    pub fn mode(&self) -> ConstraintSolve {
        self.mode
    }

    /// The statistics so far.
    pub fn stats(&self) -> SolveStats {
        self.stats
    }

    /// What a checkpoint keeps of a reused solve: the markers (m) of the
    /// factorisation it goes on with at the next step (empty: none, or it
    /// is factored anew there) and the statistics. None for a direct solve.
    pub fn carried(&self) -> Option<ReusedCarry> {
        (self.mode == ConstraintSolve::Reused).then(|| ReusedCarry {
            reference: if self.renew {
                vec![]
            } else {
                self.reference.clone()
            },
            stats: self.stats,
            direct: [self.direct_for, self.backoff],
        })
    }

    /// Continue from a checkpoint's [`ReusedCarry`]: the factorisation is
    /// rebuilt at its markers at the next step.
    pub fn restore(&mut self, c: &ReusedCarry) {
        self.reference = c.reference.clone();
        self.stats = c.stats;
        [self.direct_for, self.backoff] = c.direct;
        self.renew = false;
        self.lu = None;
    }

    fn factor(&mut self, green: &GreenMobility, kind: KernelKind, at: &[[f64; 2]]) {
        let n2 = 2 * at.len();
        self.m.resize(n2 * n2, 0.0);
        green.assemble_fast(at, kind, &mut self.scratch, &mut self.m);
        self.lu = Some(DMatrix::from_row_slice(n2, n2, &self.m).lu());
        if self.mode == ConstraintSolve::Reused {
            self.reference.clear();
            self.reference.extend_from_slice(at);
        }
        self.stats.factorisations += 1;
    }

    /// The first solve of a step at the markers `world`: factor `M` there
    /// (direct; reused: when there is no factorisation, or it is due for
    /// renewal; a restored one at its reference markers), then solve.
    pub fn first(
        &mut self,
        green: &GreenMobility,
        kind: KernelKind,
        world: &[[f64; 2]],
        rigid: RigidPart<'_>,
        r: &DVector<f64>,
        e: &DVector<f64>,
    ) -> Option<Solution> {
        self.stats.steps += 1;
        self.step_refinements = 0;
        match self.mode {
            ConstraintSolve::Direct => self.factor(green, kind, world),
            ConstraintSolve::Reused if self.direct_for > 0 => {
                self.direct_for -= 1;
                self.factor(green, kind, world);
                self.renew = false;
            }
            ConstraintSolve::Reused => {
                let fits = self.reference.len() == world.len();
                if self.lu.is_none() && fits && !self.renew {
                    let at = std::mem::take(&mut self.reference);
                    self.factor(green, kind, &at);
                } else if self.lu.is_none() || !fits || self.renew {
                    self.factor(green, kind, world);
                }
                self.renew = false;
            }
        }
        schur_solve(self.lu.as_ref()?, rigid, r, e)
    }

    /// After the step's exact response to the solution so far: whether the
    /// velocity mismatch `residual` at the markers (m/s, `J u - K_r W`) with
    /// the velocity scale `scale` (m/s) is within the tolerance. Always
    /// true for a direct solve.
    pub fn converged(&self, residual: &DVector<f64>, scale: f64) -> bool {
        match self.mode {
            ConstraintSolve::Direct => true,
            ConstraintSolve::Reused => {
                scale <= 0.0 || residual.amax() <= self.tolerance * scale || residual.is_empty()
            }
        }
    }

    /// A refinement: the correction of the solution for the rigidity
    /// `residual` (no change of the balance; `scale` the markers' velocity
    /// scale, m/s), with the factorisation held, or with a fresh one at
    /// `world` after [`CONSTRAINT_MAX_REFINEMENTS`] or when the step's first
    /// residual is above [`CONSTRAINT_POOR_RESIDUAL`] (a miss: the next
    /// steps factor afresh, see there).
    pub fn refine(
        &mut self,
        green: &GreenMobility,
        kind: KernelKind,
        world: &[[f64; 2]],
        rigid: RigidPart<'_>,
        residual: &DVector<f64>,
        scale: f64,
    ) -> Option<Solution> {
        if self.step_refinements == 0 {
            if residual.amax() > CONSTRAINT_POOR_RESIDUAL * scale {
                self.factor(green, kind, world);
                self.backoff = (2 * self.backoff).clamp(1, CONSTRAINT_MAX_BACKOFF);
                self.direct_for = self.backoff;
            } else {
                self.backoff = 0;
            }
        } else if self.step_refinements >= CONSTRAINT_MAX_REFINEMENTS {
            self.factor(green, kind, world);
        }
        self.step_refinements += 1;
        self.stats.refinements += 1;
        let k = self.step_refinements as u64;
        self.stats.max_refinements = self.stats.max_refinements.max(k);
        if self.step_refinements > CONSTRAINT_REUSE_REFINEMENTS {
            self.renew = true;
        }
        let zero = DVector::zeros(rigid.kr.ncols());
        schur_solve(self.lu.as_ref()?, rigid, residual, &zero)
    }
}

impl Default for SaddleSolver {
    fn default() -> Self {
        Self::new()
    }
}

/// `M lambda - K_r W = -r`, `K_r^T lambda - C W = e` on the factorisation
/// `lu` of `M`, by the Schur complement; None if singular or not finite.
pub fn schur_solve(
    lu: &LU<f64, Dyn, Dyn>,
    rigid: RigidPart<'_>,
    r: &DVector<f64>,
    e: &DVector<f64>,
) -> Option<Solution> {
    let RigidPart { kr, c } = rigid;
    let a = lu.solve(kr)?;
    let cr = lu.solve(r)?;
    let schur = kr.transpose() * &a - c;
    let rhs = e + kr.transpose() * &cr;
    let w = schur.lu().solve(&rhs)?;
    let lam = a * &w - cr;
    lam.iter()
        .chain(w.iter())
        .all(|x| x.is_finite())
        .then_some((lam, w))
}

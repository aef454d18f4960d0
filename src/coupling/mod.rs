//! Every body–fluid coupling scheme, behind one small trait.
//!
//! The time loop (`simulation`) drives each body through its scheme in three
//! calls per step, and the fluid step between them:
//!
//! 1. [`Coupling::spread`]: the force density (N/m^3) the body applies during
//!    the fluid step (the explicit part: the membrane force of explicit IB,
//!    the trapezoidal constraint's known half `S(X^n) lambda^n / 2`);
//! 2. the fluid step, with the summed force densities;
//! 3. [`Coupling::correct`]: given the velocity after the step (the *free*
//!    velocity of an implicit scheme), the force density whose **linear**
//!    response, added to the step, makes it implicit or constrained (the
//!    semi-implicit membrane force `F^n + K dX`); the loop sums them over the
//!    bodies and adds the response of one linear step from rest
//!    ([`StepMobility::respond`]) — exact, since the fluid step is linear in
//!    the force;
//!    then, while any scheme asks for it ([`Coupling::refine`]: the reused
//!    constraint solve, [`constraint_solve`]), one more correction and its
//!    linear response;
//! 4. [`Coupling::finish`]: read the end-of-step velocity back (constraining
//!    it in place where a scheme works on the velocity itself: the rigid
//!    projection) and move the body.
//!
//! The schemes:
//!
//! | scheme | body | where |
//! | --- | --- | --- |
//! | explicit IB (Peskin) | cell | [`membrane::CellCoupling`] |
//! | semi-implicit membrane step (first order) | cell | [`semi_implicit`], through [`membrane`] |
//! | trapezoidal membrane step, Newton (second order, default) | cell | [`trapezoidal`], through [`membrane`] |
//! | rigid projection (Patankar) | particle | [`projection`] |
//! | rigid constraint (Kallemov et al.), trapezoidal (default) or backward-Euler step | particle | [`constraint`] |
//!
//! A particle's scheme is chosen per particle ([`ParticleScheme`]).
//!
//! and their shared operators: the step mobility `M = J B S` and the explicit
//! stability estimate ([`mobility`]), the Green's-function table that
//! assembles `M` exactly ([`green`]).
//!
//! `membrane/` and `rigid/` hold the mechanics only and know nothing of the
//! fluid; this layer joins them to `fluid/` through `ib/`.

pub mod constraint;
mod constraint_parts;
pub mod constraint_solve;
pub mod green;
pub mod membrane;
pub mod mobility;
pub mod projection;
pub mod rigid_scheme;
pub mod semi_implicit;
pub mod trapezoidal;

pub use constraint::{
    ConstraintCarry, ConstraintCoupling, MarkerLayout, body_markers, marker_count,
};
pub use green::GreenMobility;
pub use membrane::{CellCoupling, CellCouplingState, SchemeState};
pub use mobility::{StepMobility, explicit_stable_dt};
pub use projection::{ProjectionCoupling, RigidProjector, smoothed_indicator};
pub use rigid_scheme::ParticleScheme;
pub use semi_implicit::{MatrixSnapshot, RefreshRule, SemiImplicit, SemiImplicitState};
pub use trapezoidal::{CouplingSummary, NewtonStats, TransferPoint, Trapezoidal, TrapezoidalState};

use crate::fluid::FluidState;
use crate::grid::{Field, Grid};
use crate::membrane::cell::CellError;
use crate::rigid::RigidError;

/// What a coupling failed at; the loop names the body.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CouplingError {
    /// A cell could not be moved (degenerate membrane, non-finite nodes).
    #[error(transparent)]
    Cell(#[from] CellError),
    /// A particle could not be constrained or moved.
    #[error(transparent)]
    Rigid(#[from] RigidError),
}

/// What every scheme may read during a step.
pub struct StepContext<'a> {
    /// The grid.
    pub grid: &'a Grid,
    /// The time step (s): the fluid solver's, the one place it is kept.
    pub dt: f64,
    /// Fluid density (kg/m^3).
    pub rho: f64,
    /// Time at the start of the step (s).
    pub time: f64,
    /// The Green's-function table of the linear step, where a scheme needs `M`.
    pub green: Option<&'a GreenMobility>,
}

/// A force density on the u and v points of the grid (N/m^3).
#[derive(Debug, Clone)]
pub struct ForceDensity {
    /// x-component on the u points.
    pub u: Field,
    /// y-component on the v points.
    pub v: Field,
}

impl ForceDensity {
    /// Zero on `grid`.
    pub fn zeros(grid: &Grid) -> Self {
        Self {
            u: grid.new_u(),
            v: grid.new_v(),
        }
    }

    /// Set to zero (no allocation).
    pub fn fill_zero(&mut self) {
        self.u.fill_zero();
        self.v.fill_zero();
    }
}

/// One body–fluid coupling scheme for bodies of type `B` (see the module
/// docs for when the loop calls what).
pub trait Coupling<B> {
    /// Before the fluid step: add the body's force density to `force`;
    /// true if anything was added. By default nothing (the fluid step sees
    /// nothing of the body).
    fn spread(
        &mut self,
        _body: &mut B,
        _cx: &StepContext<'_>,
        _force: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        Ok(false)
    }

    /// After the fluid step, given its velocity: add the force density whose
    /// linear response completes the step to `correction`; true if anything
    /// was added. By default nothing (an explicit scheme).
    fn correct(
        &mut self,
        _body: &mut B,
        _cx: &StepContext<'_>,
        _state: &FluidState,
        _correction: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        Ok(false)
    }

    /// After the linear response to the corrections (and to earlier
    /// refinements) has been added: the force density of one more
    /// refinement, whose linear response the loop adds in turn; true if
    /// anything was added (an iterative scheme not yet converged: the reused
    /// constraint solve). By default nothing.
    fn refine(
        &mut self,
        _body: &mut B,
        _cx: &StepContext<'_>,
        _state: &FluidState,
        _correction: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        Ok(false)
    }

    /// With the end-of-step velocity: constrain it where the scheme acts on
    /// the velocity, then move the body over `cx.dt`.
    fn finish(
        &mut self,
        body: &mut B,
        cx: &StepContext<'_>,
        state: &mut FluidState,
    ) -> Result<(), CouplingError>;
}

//! The particle's coupling, chosen per particle (`particle.N.coupling`):
//! the rigid projection ([`ProjectionCoupling`]) or the rigid constraint
//! ([`ConstraintCoupling`]), behind one [`Coupling`] implementation.

use super::constraint::ConstraintCarry;
use super::{
    ConstraintCoupling, Coupling, CouplingError, ForceDensity, ProjectionCoupling, StepContext,
};
use crate::fluid::FluidState;
use crate::rigid::Particle;

/// One particle's coupling scheme.
#[derive(Debug, Clone)]
pub enum ParticleScheme {
    /// The rigid projection after the fluid step (Patankar).
    Projection(ProjectionCoupling),
    /// The rigid constraint solved with the step mobility (Kallemov et al.),
    /// boxed (its buffers and carried multipliers make it the larger).
    Constraint(Box<ConstraintCoupling>),
}

impl ParticleScheme {
    /// Whether it needs the linear step and its Green's table.
    pub fn needs_mobility(&self) -> bool {
        matches!(self, Self::Constraint(_))
    }

    /// The constraint coupling, if this is one.
    pub fn constraint(&self) -> Option<&ConstraintCoupling> {
        match self {
            Self::Constraint(c) => Some(c),
            Self::Projection(_) => None,
        }
    }
}

impl ParticleScheme {
    /// What it carries between steps (a checkpoint's part): the
    /// constraint's [`ConstraintCarry`]; the projection carries nothing.
    pub fn carried(&self) -> Option<ConstraintCarry> {
        self.constraint().map(ConstraintCoupling::carried)
    }

    /// Continue from a checkpoint's [`ParticleScheme::carried`]; says what
    /// does not fit.
    pub fn restore(&mut self, c: &Option<ConstraintCarry>) -> Result<(), String> {
        match (self, c) {
            (Self::Constraint(k), Some(c)) => {
                k.restore(c);
                Ok(())
            }
            (Self::Projection(_), None) => Ok(()),
            _ => Err("the checkpoint's particle coupling is not the config's".into()),
        }
    }

    /// The constraint coupling, mutably, if this is one.
    pub fn constraint_mut(&mut self) -> Option<&mut ConstraintCoupling> {
        match self {
            Self::Constraint(c) => Some(c),
            Self::Projection(_) => None,
        }
    }
}

impl Coupling<Particle> for ParticleScheme {
    fn spread(
        &mut self,
        p: &mut Particle,
        cx: &StepContext<'_>,
        force: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        match self {
            Self::Projection(k) => k.spread(p, cx, force),
            Self::Constraint(k) => k.spread(p, cx, force),
        }
    }

    fn correct(
        &mut self,
        p: &mut Particle,
        cx: &StepContext<'_>,
        state: &FluidState,
        correction: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        match self {
            Self::Projection(k) => k.correct(p, cx, state, correction),
            Self::Constraint(k) => k.correct(p, cx, state, correction),
        }
    }

    fn refine(
        &mut self,
        p: &mut Particle,
        cx: &StepContext<'_>,
        state: &FluidState,
        correction: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        match self {
            Self::Projection(k) => k.refine(p, cx, state, correction),
            Self::Constraint(k) => k.refine(p, cx, state, correction),
        }
    }

    fn finish(
        &mut self,
        p: &mut Particle,
        cx: &StepContext<'_>,
        state: &mut FluidState,
    ) -> Result<(), CouplingError> {
        match self {
            Self::Projection(k) => k.finish(p, cx, state),
            Self::Constraint(k) => k.finish(p, cx, state),
        }
    }
}

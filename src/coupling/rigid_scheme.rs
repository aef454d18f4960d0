//! The particle's coupling, chosen per particle (`particle.N.coupling`):
//! the rigid projection ([`ProjectionCoupling`]) or the rigid constraint
//! ([`ConstraintCoupling`]), behind one [`Coupling`] implementation.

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
    /// The rigid constraint solved with the step mobility (Kallemov et al.).
    Constraint(ConstraintCoupling),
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

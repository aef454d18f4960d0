//! The particle-following frame (`fluid.frame = "particle"`).
//!
//! The frame starts as the co-moving one; after every step of `dt` it is
//! boosted along x by `c = V_x + (x - x_0) / dt`, with `V_x` the particle's
//! x velocity in the frame and `x - x_0` its drift from its starting x over
//! the step, so that its centre is back at `x_0` on the grid after the next
//! step: the fluid, the walls and the AB2 history are shifted by
//! [`FluidSolver::boost`](crate::fluid::FluidSolver::boost) (exact), the
//! particle's velocity by `-c`, and the frame's speed `U` by `+c`. The lab
//! x is the frame's plus `sum U dt` over the steps. Only the particle's
//! translation leaves the grid: its rotation and its motion across the
//! channel still move its boundary over it.

use super::Simulation;
use crate::grid::{Field, Grid};

/// What the particle-following frame carries.
#[derive(Debug, Clone)]
pub(super) struct Follow {
    /// The x (m, in the frame) the particle is kept at: its start.
    anchor_x: f64,
    /// How far the frame has moved (m): `sum U dt` over the steps.
    pub(super) offset: f64,
    /// The velocity at the start of the step, which the step's advection
    /// history is computed from.
    start_u: Field,
    start_v: Field,
}

impl Follow {
    /// The frame for a particle starting at `anchor_x` (m) on `grid`.
    pub(super) fn new(grid: &Grid, anchor_x: f64) -> Self {
        Self {
            anchor_x,
            offset: 0.0,
            start_u: grid.new_u(),
            start_v: grid.new_v(),
        }
    }
}

impl Simulation {
    /// Before a step: keep `u^n`, `v^n` for the boost after it.
    pub(super) fn follow_start(&mut self) {
        if let Some(f) = self.follow.as_mut() {
            f.start_u.data.copy_from_slice(&self.state.u.data);
            f.start_v.data.copy_from_slice(&self.state.v.data);
        }
    }

    /// After a step of `dt` (s): boost the frame so that the particle stays
    /// at its starting x (see the module docs).
    pub(super) fn follow_end(&mut self, dt: f64) -> Result<(), String> {
        let Some(f) = self.follow.as_mut() else {
            return Ok(());
        };
        // The step ran in the frame as it was.
        f.offset += self.frame_velocity * dt;
        let p = &mut self.particles[0];
        let c = p.velocity[0] + (p.x_unwrapped - f.anchor_x) / dt;
        if !c.is_finite() {
            return Err(format!("particle0: the frame's boost is {c} m/s"));
        }
        self.solver
            .boost(&mut self.state, c, (&f.start_u, &f.start_v));
        p.set_velocity([p.velocity[0] - c, p.velocity[1]], p.omega)
            .map_err(|e| format!("particle0: {e}"))?;
        self.frame_velocity += c;
        Ok(())
    }
}

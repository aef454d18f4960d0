//! The membrane's coupling to the fluid by the immersed boundary method.
//!
//! Explicit (Peskin) per step: `F^n = -dE/dX (X^n)`, spread
//! `f = sum_k F_k delta_h(x - X_k)` into the fluid step, interpolate the new
//! velocity `U_k = sum u^{n+1} delta_h(x - X_k) h^2`, move
//! `X^{n+1} = X^n + dt U` (the dt limit set by the membrane stiffness is
//! estimated by [`super::mobility::explicit_stable_dt`]).
//!
//! Semi-implicit: the fluid step sees no membrane force; the force
//! `F^n + K dX` of [`SemiImplicit`] is spread as the correction, whose linear
//! response the loop adds; then the same read-back and move.

use super::semi_implicit::{RefreshRule, SemiImplicit};
use super::{Coupling, CouplingError, ForceDensity, StepContext};
use crate::config::{MembraneCoupling, s_to_ms};
use crate::fluid::FluidState;
use crate::ib::min_wall_distance;
use crate::membrane::cell::Cell;

/// A cell's coupling: the scheme, and what it noticed.
pub struct CellCoupling {
    semi: Option<Box<SemiImplicit>>,
    wall_note: Option<String>,
}

impl CellCoupling {
    /// The coupling of `kind` (the semi-implicit one with the default refresh rule).
    pub fn new(kind: MembraneCoupling) -> Self {
        Self {
            semi: match kind {
                MembraneCoupling::Explicit => None,
                MembraneCoupling::SemiImplicit => {
                    Some(Box::new(SemiImplicit::new(RefreshRule::default())))
                }
            },
            wall_note: None,
        }
    }

    /// Which scheme this is.
    pub fn kind(&self) -> MembraneCoupling {
        if self.semi.is_some() {
            MembraneCoupling::SemiImplicit
        } else {
            MembraneCoupling::Explicit
        }
    }

    /// The semi-implicit step's state (its measured asymmetry, refreshes), if it is one.
    pub fn semi_implicit(&self) -> Option<&SemiImplicit> {
        self.semi.as_deref()
    }

    /// Set once, when the cell's kernel support first reached a wall.
    pub fn wall_note(&self) -> Option<&str> {
        self.wall_note.as_deref()
    }
}

impl Coupling<Cell> for CellCoupling {
    fn spread(
        &mut self,
        cell: &mut Cell,
        cx: &StepContext<'_>,
        force: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        cell.compute_forces()?;
        if self.semi.is_some() {
            // The force enters through the correction.
            return Ok(false);
        }
        cell.spread_forces(cx.grid, &mut force.u, &mut force.v)?;
        Ok(true)
    }

    fn correct(
        &mut self,
        cell: &mut Cell,
        cx: &StepContext<'_>,
        state: &FluidState,
        correction: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        let Some(si) = self.semi.as_mut() else {
            return Ok(false);
        };
        let green = cx
            .green
            .expect("the setup builds the Green's table for semi-implicit cells");
        cell.interpolate_velocity(cx.grid, &state.u, &state.v)?;
        si.prepare(cell, green, cx.dt);
        si.implicit_forces(cell, cx.dt);
        cell.spread_forces(cx.grid, &mut correction.u, &mut correction.v)?;
        Ok(true)
    }

    fn finish(
        &mut self,
        cell: &mut Cell,
        cx: &StepContext<'_>,
        state: &mut FluidState,
    ) -> Result<(), CouplingError> {
        cell.interpolate_velocity(cx.grid, &state.u, &state.v)?;
        cell.advance(cx.dt);
        let g = cx.grid;
        if self.wall_note.is_none() && min_wall_distance(g, &cell.nodes) < 2.0 * g.h {
            self.wall_note = Some(format!(
                "{} came within the kernel support (2h) of a wall at t = {:.4} ms; \
                 kernel points beyond the walls are dropped there (see ib::transfer)",
                cell.name,
                s_to_ms(cx.time + cx.dt)
            ));
        }
        Ok(())
    }
}

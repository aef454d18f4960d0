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
//!
//! Trapezoidal: the fluid step sees no membrane force; the
//! force `(F^n + F^{n+1})/2` of [`Trapezoidal`], solved by Newton iterations,
//! is spread at the step's midpoint as the correction; the velocity is read
//! back there and the nodes move from `X^n`.

use super::semi_implicit::{RefreshRule, SemiImplicit, SemiImplicitState};
use super::trapezoidal::{CouplingSummary, NewtonStats, Trapezoidal, TrapezoidalState};
use super::{Coupling, CouplingError, ForceDensity, StepContext};
use crate::config::{MembraneCoupling, s_to_ms};
use crate::fluid::FluidState;
use crate::ib::min_wall_distance;
use crate::membrane::cell::Cell;

/// The scheme of a cell, with its state.
enum Scheme {
    Explicit,
    SemiImplicit(Box<SemiImplicit>),
    Trapezoidal(Box<Trapezoidal>),
}

/// A cell's coupling: the scheme, and what it noticed.
pub struct CellCoupling {
    scheme: Scheme,
    wall_note: Option<String>,
}

/// What a cell's coupling carries between steps, for a checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CellCouplingState {
    /// The note of the kernel support reaching a wall, once set.
    pub wall_note: Option<String>,
    /// The scheme's own state.
    pub scheme: SchemeState,
}

/// A scheme's carried state.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum SchemeState {
    /// Explicit IB carries nothing.
    Explicit,
    /// The semi-implicit step's.
    SemiImplicit(SemiImplicitState),
    /// The trapezoidal step's.
    Trapezoidal(TrapezoidalState),
}

impl CellCoupling {
    /// The state carried between steps.
    pub fn carried(&self) -> CellCouplingState {
        CellCouplingState {
            wall_note: self.wall_note.clone(),
            scheme: match &self.scheme {
                Scheme::Explicit => SchemeState::Explicit,
                Scheme::SemiImplicit(s) => SchemeState::SemiImplicit(s.carried()),
                Scheme::Trapezoidal(t) => SchemeState::Trapezoidal(t.carried()),
            },
        }
    }

    /// Continue from a carried state of the same scheme.
    pub fn restore(&mut self, s: &CellCouplingState) -> Result<(), String> {
        match (&mut self.scheme, &s.scheme) {
            (Scheme::Explicit, SchemeState::Explicit) => {}
            (Scheme::SemiImplicit(k), SchemeState::SemiImplicit(st)) => k.restore(st)?,
            (Scheme::Trapezoidal(k), SchemeState::Trapezoidal(st)) => k.restore(st)?,
            _ => {
                return Err(format!(
                    "the checkpoint's membrane coupling is not {:?}",
                    self.kind()
                ));
            }
        }
        self.wall_note.clone_from(&s.wall_note);
        Ok(())
    }

    /// The coupling of `kind` (the implicit ones with the default refresh rule).
    pub fn new(kind: MembraneCoupling) -> Self {
        Self {
            scheme: match kind {
                MembraneCoupling::Explicit => Scheme::Explicit,
                MembraneCoupling::SemiImplicit => {
                    Scheme::SemiImplicit(Box::new(SemiImplicit::new(RefreshRule::default())))
                }
                MembraneCoupling::Trapezoidal => {
                    Scheme::Trapezoidal(Box::new(Trapezoidal::new(RefreshRule::default())))
                }
            },
            wall_note: None,
        }
    }

    /// Which scheme this is.
    pub fn kind(&self) -> MembraneCoupling {
        match self.scheme {
            Scheme::Explicit => MembraneCoupling::Explicit,
            Scheme::SemiImplicit(_) => MembraneCoupling::SemiImplicit,
            Scheme::Trapezoidal(_) => MembraneCoupling::Trapezoidal,
        }
    }

    /// The semi-implicit step's state (its measured asymmetry, refreshes), if it is one.
    pub fn semi_implicit(&self) -> Option<&SemiImplicit> {
        match &self.scheme {
            Scheme::SemiImplicit(s) => Some(s),
            _ => None,
        }
    }

    /// The trapezoidal step's state, if it is one.
    pub fn trapezoidal(&self) -> Option<&Trapezoidal> {
        match &self.scheme {
            Scheme::Trapezoidal(t) => Some(t),
            _ => None,
        }
    }

    /// The trapezoidal step's state, to set its options (before the first step).
    pub fn trapezoidal_mut(&mut self) -> Option<&mut Trapezoidal> {
        match &mut self.scheme {
            Scheme::Trapezoidal(t) => Some(t),
            _ => None,
        }
    }

    /// What the Newton iterations of the trapezoidal step did, if it is one.
    pub fn newton_stats(&self) -> Option<NewtonStats> {
        self.trapezoidal().map(Trapezoidal::stats)
    }

    /// The `coupling` block of the cell in `summary.json` (the trapezoidal
    /// step's Newton iterations), if there is one.
    pub fn summary(&self) -> Option<CouplingSummary> {
        self.newton_stats().map(|s| s.summary())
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
        if !matches!(self.scheme, Scheme::Explicit) {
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
        let green = || {
            cx.green
                .expect("the setup builds the Green's table for implicit cells")
        };
        match &mut self.scheme {
            Scheme::Explicit => return Ok(false),
            Scheme::SemiImplicit(si) => {
                cell.interpolate_velocity(cx.grid, &state.u, &state.v)?;
                si.prepare(cell, green(), cx.dt);
                si.implicit_forces(cell, cx.dt);
            }
            Scheme::Trapezoidal(tr) => {
                // Leaves the nodes at the transfer points, F^{n+1/2} in the forces.
                tr.solve(cell, green(), cx.dt, &state.u, &state.v)?;
            }
        }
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
        match &mut self.scheme {
            Scheme::Trapezoidal(tr) => tr.advance(cell, cx.dt, cx.grid, &state.u, &state.v)?,
            _ => cell.advance(cx.dt),
        }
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

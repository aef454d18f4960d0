//! A red blood cell as an immersed body: membrane nodes, their forces, the
//! immersed-boundary transfer, and its diagnostics.
//!
//! Explicit coupling per step (Peskin): `F^n = -dE/dX (X^n)`, spread
//! `f = sum_k F_k delta_h(x - X_k)` into the fluid step, interpolate the new
//! velocity `U_k = sum u^{n+1} delta_h(x - X_k) h^2`, move `X^{n+1} = X^n + dt U`.
//! Node x positions are kept unwrapped (the polygon stays contiguous while the
//! cell travels downstream); the kernels wrap them into the periodic box.

use super::MembraneError;
use super::geometry;
use super::model::{Energies, MembraneParams, forces};
use crate::grid::{Field, Grid};
use crate::ib::{IbError, KernelKind, interpolate, spread};

/// Errors while moving a cell.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CellError {
    /// The membrane model failed (degenerate polygon, non-finite nodes).
    #[error(transparent)]
    Membrane(#[from] MembraneError),
    /// The transfer failed.
    #[error(transparent)]
    Ib(#[from] IbError),
}

/// Shape measures of a cell at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellMeasures {
    /// Mass centre (centroid of the enclosed area), x unwrapped (m).
    pub centroid: [f64; 2],
    /// Inclination of the long axis against x (degrees, in (-90, 90]).
    pub angle_deg: f64,
    /// Enclosed area (m^2).
    pub area: f64,
    /// Perimeter (m).
    pub perimeter: f64,
    /// Mean node velocity (m/s).
    pub velocity: [f64; 2],
    /// Mean rotation rate of the nodes about the centroid,
    /// `sum r x U / sum |r|^2` (rad/s): tank-treading plus tumbling.
    pub angular_velocity: f64,
}

/// A cell in the flow.
#[derive(Debug, Clone)]
pub struct Cell {
    /// Name in the outputs (`cell0`, ...).
    pub name: String,
    /// Spring-model constants.
    pub params: MembraneParams,
    /// Delta kernel of the transfer.
    pub kernel: KernelKind,
    /// Node positions (m), node 0 the marked node.
    pub nodes: Vec<[f64; 2]>,
    /// Node forces `-dE/dX` at the last [`Cell::compute_forces`] (N/m).
    pub forces: Vec<[f64; 2]>,
    /// Node velocities at the last [`Cell::interpolate_velocity`] (m/s).
    pub velocities: Vec<[f64; 2]>,
    /// Energies at the last force evaluation (J/m).
    pub energies: Energies,
}

/// What a [`Cell`] carries from step to step (its constants and kernel come
/// from the config), for a checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CellSnapshot {
    /// Node positions (m).
    pub nodes: Vec<[f64; 2]>,
    /// Node forces (N/m).
    pub forces: Vec<[f64; 2]>,
    /// Node velocities (m/s).
    pub velocities: Vec<[f64; 2]>,
    /// Energies: stretch, bending, area (J/m).
    pub energies: [f64; 3],
}

impl Cell {
    /// The cell's evolving state.
    pub fn snapshot(&self) -> CellSnapshot {
        let e = &self.energies;
        CellSnapshot {
            nodes: self.nodes.clone(),
            forces: self.forces.clone(),
            velocities: self.velocities.clone(),
            energies: [e.stretch, e.bending, e.area],
        }
    }

    /// Set the evolving state from a snapshot of a cell with as many nodes;
    /// on a mismatch nothing is changed.
    pub fn restore(&mut self, s: &CellSnapshot) -> Result<(), String> {
        let n = self.nodes.len();
        if [s.nodes.len(), s.forces.len(), s.velocities.len()] != [n; 3] {
            return Err(format!(
                "{}: the checkpoint has {} nodes, the config {n}",
                self.name,
                s.nodes.len()
            ));
        }
        self.nodes.clone_from(&s.nodes);
        self.forces.clone_from(&s.forces);
        self.velocities.clone_from(&s.velocities);
        let [stretch, bending, area] = s.energies;
        self.energies = Energies {
            stretch,
            bending,
            area,
        };
        Ok(())
    }

    /// A cell with the resting shape `rest` (about its centroid, long axis along x)
    /// placed at `center` (m) and turned by `angle_rad`.
    pub fn new(
        name: String,
        params: MembraneParams,
        kernel: KernelKind,
        rest: &[[f64; 2]],
        center: [f64; 2],
        angle_rad: f64,
    ) -> Result<Self, CellError> {
        let nodes = geometry::place(rest, center, angle_rad);
        let n = nodes.len();
        let mut c = Self {
            name,
            params,
            kernel,
            nodes,
            forces: vec![[0.0; 2]; n],
            velocities: vec![[0.0; 2]; n],
            energies: Energies::default(),
        };
        c.compute_forces()?;
        Ok(c)
    }

    /// Evaluate the membrane forces at the current nodes.
    pub fn compute_forces(&mut self) -> Result<(), CellError> {
        self.energies = forces(&self.params, &self.nodes, &mut self.forces)?;
        Ok(())
    }

    /// Add the current forces, spread, into `fu`, `fv` (N/m^3).
    pub fn spread_forces(
        &self,
        grid: &Grid,
        fu: &mut Field,
        fv: &mut Field,
    ) -> Result<(), CellError> {
        spread(grid, self.kernel, &self.nodes, &self.forces, fu, fv)?;
        Ok(())
    }

    /// Interpolate `u`, `v` to the nodes into [`Cell::velocities`].
    pub fn interpolate_velocity(
        &mut self,
        grid: &Grid,
        u: &Field,
        v: &Field,
    ) -> Result<(), CellError> {
        interpolate(grid, self.kernel, u, v, &self.nodes, &mut self.velocities)?;
        Ok(())
    }

    /// Move the nodes with their velocities: `X += dt U` (explicit Euler).
    pub fn advance(&mut self, dt: f64) {
        for (x, u) in self.nodes.iter_mut().zip(&self.velocities) {
            x[0] += dt * u[0];
            x[1] += dt * u[1];
        }
    }

    /// Shape measures and mean motion now.
    pub fn measures(&self) -> CellMeasures {
        let c = geometry::centroid(&self.nodes);
        let n = self.nodes.len() as f64;
        let mut vel = [0.0; 2];
        let (mut num, mut den) = (0.0, 0.0);
        for (x, u) in self.nodes.iter().zip(&self.velocities) {
            vel[0] += u[0] / n;
            vel[1] += u[1] / n;
            let r = [x[0] - c[0], x[1] - c[1]];
            num += r[0] * u[1] - r[1] * u[0];
            den += r[0] * r[0] + r[1] * r[1];
        }
        // Rotation relative to the mean translation.
        let mut rot = 0.0;
        if den > 0.0 {
            let mut t = 0.0;
            for x in &self.nodes {
                let r = [x[0] - c[0], x[1] - c[1]];
                t += r[0] * vel[1] - r[1] * vel[0];
            }
            rot = (num - t) / den;
        }
        CellMeasures {
            centroid: c,
            angle_deg: geometry::inclination_deg(&self.nodes),
            area: geometry::area(&self.nodes),
            perimeter: geometry::perimeter(&self.nodes),
            velocity: vel,
            angular_velocity: rot,
        }
    }
}

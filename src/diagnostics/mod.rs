//! Per-body diagnostics: the rows of `history.csv` and the outlines of
//! `shapes.csv`, in output units (um, ms, degrees); `io` writes them.

pub mod classify;
pub mod oscillation;
pub mod outline;
mod rules;
pub mod series;

use crate::membrane::cell::Cell;
use crate::membrane::geometry;
use crate::rigid::Particle;

/// One row of `history.csv`; `None` fields are left empty (not defined for that body).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HistoryRow {
    /// Time (ms).
    pub time_ms: f64,
    /// Body name, e.g. `cell0`, `particle0`.
    pub body: String,
    /// Mass centre (um); x unwrapped (keeps growing downstream).
    pub x_um: f64,
    /// Mass centre height (um).
    pub y_um: f64,
    /// Inclination (degrees): (-90, 90] for a cell, unwrapped for a particle.
    pub angle_deg: f64,
    /// Area (um^2).
    pub area_um2: f64,
    /// Perimeter (um).
    pub perimeter_um: f64,
    /// Membrane stretch energy (J/m).
    pub stretch_energy: Option<f64>,
    /// Membrane bending energy (J/m).
    pub bending_energy: Option<f64>,
    /// Area penalty energy (J/m).
    pub area_energy: Option<f64>,
    /// Mass-centre velocity (m/s).
    pub vx_m_s: f64,
    /// Mass-centre velocity (m/s).
    pub vy_m_s: f64,
    /// Angular velocity (rad/s).
    pub angular_velocity_rad_s: f64,
    /// Hydrodynamic force (N/m).
    pub force_x: Option<f64>,
    /// Hydrodynamic force (N/m).
    pub force_y: Option<f64>,
    /// Hydrodynamic torque (N).
    pub torque: Option<f64>,
}

/// The history row of a cell at `time_ms`.
pub fn cell_row(time_ms: f64, cell: &Cell) -> HistoryRow {
    let m = cell.measures();
    HistoryRow {
        time_ms,
        body: cell.name.clone(),
        x_um: m.centroid[0] * 1e6,
        y_um: m.centroid[1] * 1e6,
        angle_deg: m.angle_deg,
        area_um2: m.area * 1e12,
        perimeter_um: m.perimeter * 1e6,
        stretch_energy: Some(cell.energies.stretch),
        bending_energy: Some(cell.energies.bending),
        area_energy: Some(cell.energies.area),
        vx_m_s: m.velocity[0],
        vy_m_s: m.velocity[1],
        angular_velocity_rad_s: m.angular_velocity,
        force_x: None,
        force_y: None,
        torque: None,
    }
}

/// The outline of a particle in world coordinates (m), x unwrapped like its
/// centre ([`Particle::outline_unwrapped`]).
pub fn particle_outline(p: &Particle) -> Vec<[f64; 2]> {
    p.outline_unwrapped()
}

/// The history row of a particle at `time_ms`: unwrapped x and angle.
pub fn particle_row(time_ms: f64, name: &str, p: &Particle) -> HistoryRow {
    let outline = particle_outline(p);
    HistoryRow {
        time_ms,
        body: name.to_string(),
        x_um: p.x_unwrapped * 1e6,
        y_um: p.center[1] * 1e6,
        angle_deg: p.angle.to_degrees(),
        area_um2: p.shape.area() * 1e12,
        perimeter_um: geometry::perimeter(&outline) * 1e6,
        stretch_energy: None,
        bending_energy: None,
        area_energy: None,
        vx_m_s: p.velocity[0],
        vy_m_s: p.velocity[1],
        angular_velocity_rad_s: p.omega,
        force_x: Some(p.force[0]),
        force_y: Some(p.force[1]),
        torque: Some(p.torque),
    }
}

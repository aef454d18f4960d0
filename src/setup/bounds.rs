//! Bounds on the input, checked before anything is allocated, and the
//! run-cost estimate.

use crate::config::{ConfigError, config_error};

/// `case.name` names the default output folder `out/<name>`: it must be one
/// plain path component, so that no config writes outside the output root.
pub(crate) fn check_case_name(name: &str) -> Result<(), ConfigError> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '+'));
    if ok {
        Ok(())
    } else {
        Err(config_error(
            "case.name",
            format!(
                "= {name:?}: must be 1 to 100 characters of letters, digits, '-', '_', '.', '+' \
                 (it names the folder out/<name>), not \".\" or \"..\""
            ),
        ))
    }
}

/// Most grid cells along either direction.
pub const MAX_CELLS_ALONG: usize = 1 << 16;

/// Most memory (bytes) a run may plan for, estimated before anything is allocated.
pub const MAX_BYTES: f64 = 16.0 * GIB;

/// Largest flow or wall speed (m/s): microfluidic flows are mm/s to cm/s.
pub const MAX_VELOCITY_M_S: f64 = 10.0;

/// Most time steps a run may take.
pub const MAX_STEPS: f64 = 1e9;

/// Most membrane nodes of a cell: the dense `2N x 2N` work of the resting
/// shape and of the semi-implicit step grows as `N^3` (N = 512: about 20 s of
/// setup on this machine).
pub const MAX_NODES: usize = 512;

pub(crate) const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// Bytes the fluid solver and state take for an `nx x ny` grid: 20 doubles
/// per cell (u, v, their AB2 history, the pressure and four spectral arrays
/// of complex rows, the y-solvers' factors, row buffers). Measured: a
/// body-free 2560 x 256 run peaks at 74.7 MB resident, 114 bytes (14
/// doubles) per cell with the binary; 20 leaves room.
pub fn fluid_bytes(nx: usize, ny: usize) -> f64 {
    20.0 * 8.0 * nx as f64 * ny as f64
}

/// Bytes of the Green's-function table of the step mobility (at most: the
/// periodic-y case): `2 ny` responses, each `(2 ny + 1) (w + 9)` doubles
/// (walls halve the responses: [`crate::coupling::GreenMobility`]).
pub fn green_bytes(ny: usize, half_width: usize) -> f64 {
    let rows = (2 * ny + 1) as f64;
    8.0 * (2 * ny) as f64 * rows * (half_width + 9) as f64
}

/// A rough wall-time estimate (s) of a run on one thread of this project's
/// 2-core VM (AMD EPYC, 8 MB L3) with two one-thread runs on it, the way
/// `rbcflow reproduce --jobs 2` runs: 30 ns per grid cell per fluid step
/// (twice that with a semi-implicit cell: two fluid solves), plus the dense
/// work of each semi-implicit cell, `~ 2.5 ns x (2N)^3` per step, plus
/// 0.75 ms per projected particle step, plus for each constrained particle
/// with `M` markers its response solve (30 ns per cell) and the assembly
/// and factorisation of its mobility, `2.0e-7 s x (2M)^2 + 1.2e-9 s x
/// (2M)^3` per step (the assembly reads a table that outgrows the cache
/// with the grid, and the LU is cubic).
/// Calibrated on the reproduction's runs (session 14, `docs/reproduction`):
/// 11 ms per step of a 76-node cell on 640 x 64 (measured 10–12 ms; 0.7–1.4x
/// over the cell cases), 11.2 ms per step of `particle-center-biconcave`
/// (measured: 27.0 s per simulated ms at 1/2400 ms), and (session 16) 53–62
/// ms per step of `particle-center-elliptic` at 12.8 cells/um (1280 x 128,
/// 152 markers: 128 s per simulated ms over 60 ms at 1/2400 ms, 150 next to
/// a 6.4 cells/um run; this law gives 62 ms, the `(2M)^2` term alone gave
/// 45); an idle machine is
/// about 1.3x faster, the earlier calibration (12 ns, 1 ns, 1e-7 s, 0.3 ms,
/// an idle 2-core Xeon) 2.5–3.4x. The cost depends on the machine's cache:
/// on the 2-core Xeon of sessions 19–20 (35.8 MB L3, which holds the 22 MB
/// table of a 6.4 cells/um particle) a constrained step of
/// `particle-offcenter-*` took 3.8–3.9 ms with two runs at a time, so this
/// law is 2.5–3x pessimistic there, while at 12.8 cells/um (an 88 MB table)
/// it stays about right. (Those tables were full; since session 25 a
/// quarter is kept, `coupling::green`: the 20 um channel's runs 1.3x
/// faster, the others the same.) For planning, not a promise.
pub fn estimate_wall_seconds(
    grid_cells: usize,
    semi_implicit_nodes: &[usize],
    projected_particles: usize,
    constraint_markers: &[usize],
    steps: f64,
) -> f64 {
    let semi = !semi_implicit_nodes.is_empty();
    let fluid = 30e-9 * grid_cells as f64 * if semi { 2.0 } else { 1.0 };
    let dense: f64 = semi_implicit_nodes
        .iter()
        .map(|&n| 2.5e-9 * (2.0 * n as f64).powi(3))
        .sum();
    let constraint: f64 = constraint_markers
        .iter()
        .map(|&m| {
            let n = 2.0 * m as f64;
            30e-9 * grid_cells as f64 + 2.0e-7 * n * n + 1.2e-9 * n * n * n
        })
        .sum();
    steps * (fluid + dense + 7.5e-4 * projected_particles as f64 + constraint)
}

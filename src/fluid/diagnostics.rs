//! Diagnostics of a velocity field: the largest divergence, the mean profile.

use crate::grid::{Field, Grid};

/// Largest |div u| over the cells (1/s), with `(u_{i+1}-u_i + v_{j+1}-v_j)/h`.
pub fn divergence_max(grid: &Grid, u: &Field, v: &Field) -> f64 {
    let (nx, ny, h) = (grid.nx, grid.ny, grid.h);
    let mut m = 0.0_f64;
    for j in 0..ny {
        let jp = if grid.periodic_y && j + 1 == ny {
            0
        } else {
            j + 1
        };
        for i in 0..nx {
            let ip = if i + 1 == nx { 0 } else { i + 1 };
            let d = (u.at(ip, j) - u.at(i, j) + v.at(i, jp) - v.at(i, j)) / h;
            m = m.max(d.abs());
        }
    }
    m
}

/// x-averaged u per cell row (m/s): the streamwise profile.
pub fn mean_profile(u: &Field) -> Vec<f64> {
    (0..u.rows)
        .map(|j| u.row(j).iter().sum::<f64>() / u.nx as f64)
        .collect()
}

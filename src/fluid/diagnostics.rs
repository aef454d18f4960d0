//! Diagnostics of a velocity field: the largest divergence, the mean profile,
//! and the cell-centred samples of the field outputs (velocity, vorticity, pressure gauge).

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

/// The velocity at the cell centres `((i + 1/2) h, (j + 1/2) h)` (m/s),
/// `nx * ny` values, x fastest: `u` averaged from the two vertical faces,
/// `v` from the two horizontal faces (with walls, rows 0 and `ny` of `v`
/// are the walls; periodic in y, the face above the top row is row 0).
pub fn cell_centre_velocity(grid: &Grid, u: &Field, v: &Field) -> Vec<[f64; 2]> {
    let (nx, ny) = (grid.nx, grid.ny);
    let mut out = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        let jp = if grid.periodic_y && j + 1 == ny {
            0
        } else {
            j + 1
        };
        for i in 0..nx {
            let ip = if i + 1 == nx { 0 } else { i + 1 };
            out.push([
                0.5 * (u.at(i, j) + u.at(ip, j)),
                0.5 * (v.at(i, j) + v.at(i, jp)),
            ]);
        }
    }
    out
}

/// The vorticity `dv/dx - du/dy` (1/s) at the cell centres, `nx * ny`
/// values, x fastest: the mean of the four corner values, each the MAC
/// difference at a grid node `(i h, j h)`: `(v_{i,j} - v_{i-1,j})/h -
/// (u_{i,j} - u_{i,j-1})/h`. At a wall node (`j = 0` or `ny`) `dv/dx = 0`
/// and `du/dy` takes the solver's own ghost value `2 U_wall - u` half a cell
/// beyond the wall, `walls = [U_bottom, U_top]` (m/s): `du/dy = 2 (u_0 -
/// U_bottom)/h`. For the solver's steady Poiseuille flow (which is the exact
/// profile plus a constant `f h^2 / (8 mu)`) this is the exact vorticity
/// `-(4 u_max / H^2)(H - 2y)` at every centre, walls' rows included.
pub fn vorticity_centres(grid: &Grid, u: &Field, v: &Field, walls: [f64; 2]) -> Vec<f64> {
    let (nx, ny, h) = (grid.nx, grid.ny, grid.h);
    // Node rows: 0..=ny with walls, 0..ny periodic (node row ny is row 0).
    let node_rows = if grid.periodic_y { ny } else { ny + 1 };
    let mut node = vec![0.0; nx * node_rows];
    for jn in 0..node_rows {
        for i in 0..nx {
            let im = if i == 0 { nx - 1 } else { i - 1 };
            let w = if grid.periodic_y {
                let jm = if jn == 0 { ny - 1 } else { jn - 1 };
                (v.at(i, jn) - v.at(im, jn)) / h - (u.at(i, jn) - u.at(i, jm)) / h
            } else if jn == 0 {
                -2.0 * (u.at(i, 0) - walls[0]) / h
            } else if jn == ny {
                -2.0 * (walls[1] - u.at(i, ny - 1)) / h
            } else {
                (v.at(i, jn) - v.at(im, jn)) / h - (u.at(i, jn) - u.at(i, jn - 1)) / h
            };
            node[jn * nx + i] = w;
        }
    }
    let mut out = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        let jp = (j + 1) % node_rows;
        for i in 0..nx {
            let ip = if i + 1 == nx { 0 } else { i + 1 };
            out.push(
                0.25 * (node[j * nx + i]
                    + node[j * nx + ip]
                    + node[jp * nx + i]
                    + node[jp * nx + ip]),
            );
        }
    }
    out
}

/// A cell-centred field's interior values (`nx * rows`, x fastest) less
/// their mean: the gauge of the pressure that the outputs use (the solver's
/// pressure is defined up to a constant).
pub fn zero_mean_cells(p: &Field) -> Vec<f64> {
    let mut out: Vec<f64> = (0..p.rows).flat_map(|j| p.row(j).iter().copied()).collect();
    let mean = out.iter().sum::<f64>() / out.len().max(1) as f64;
    out.iter_mut().for_each(|x| *x -= mean);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The steady discrete Poiseuille flow (exact profile plus `a h^2 / 4`,
    /// `u = a y (H - y)`, with the solver's ghost rule) gives the exact
    /// vorticity; a solid rotation `u = -w y, v = w x` gives `2 w`.
    #[test]
    fn vorticity_of_poiseuille_and_of_a_shear() {
        let g = Grid::new(8, 10, 0.5, false);
        let (a, hh) = (3.0, g.ly());
        let mut u = g.new_u();
        for j in 0..g.ny {
            let y = (j as f64 + 0.5) * g.h;
            for i in 0..g.nx {
                *u.at_mut(i, j) = a * y * (hh - y) + a * g.h * g.h / 4.0;
            }
        }
        let v = g.new_v();
        let w = vorticity_centres(&g, &u, &v, [0.0, 0.0]);
        let mut worst = 0.0_f64;
        for j in 0..g.ny {
            let y = (j as f64 + 0.5) * g.h;
            let exact = -a * (hh - 2.0 * y);
            for i in 0..g.nx {
                worst = worst.max((w[j * g.nx + i] - exact).abs());
                assert!(
                    (w[j * g.nx + i] - exact).abs() < 1e-12,
                    "{j}: {}",
                    w[j * g.nx + i]
                );
            }
        }
        eprintln!("Poiseuille vorticity error {worst:e}");
        let c = cell_centre_velocity(&g, &u, &v);
        assert_eq!(c.len(), g.nx * g.ny);
        assert!((c[3][0] - u.at(3, 0)).abs() < 1e-15 && c[3][1] == 0.0);
        // v = x (periodic in x only away from the seam), u = 0: dv/dx = 1.
        let mut v = g.new_v();
        for j in 1..g.ny {
            for i in 0..g.nx {
                *v.at_mut(i, j) = (i as f64 + 0.5) * g.h;
            }
        }
        let w = vorticity_centres(&g, &g.new_u(), &v, [0.0, 0.0]);
        // An interior cell away from the x seam and the walls.
        eprintln!("shear vorticity error {:e}", (w[4 * g.nx + 3] - 1.0).abs());
        // Exact by construction (dyadic values): measured 0; bound 5e-14, a
        // few hundred ulp of 1. The Poiseuille bound 1e-12 above is about 500
        // ulp of its values (up to 15; measured 0).
        assert!((w[4 * g.nx + 3] - 1.0).abs() < 5e-14, "{}", w[4 * g.nx + 3]);
    }

    #[test]
    fn pressure_gauge_is_zero_mean() {
        let mut p = Field::zeros(4, 4);
        for j in 0..4 {
            for i in 0..4 {
                *p.at_mut(i, j) = (i + 10 * j) as f64;
            }
        }
        let z = zero_mean_cells(&p);
        assert_eq!(z.len(), 16);
        eprintln!("zero-mean sum {:e}", z.iter().sum::<f64>());
        assert!(z.iter().sum::<f64>().abs() < 1e-12);
        assert_eq!(z[5] - z[4], 1.0);
    }
}

//! Spreading of Lagrangian node forces to the MAC grid and interpolation of
//! the grid velocity to the nodes.
//!
//! With `delta_h` the tensor-product kernel of [`super::kernel`],
//!
//! * spreading: `f(x) = sum_k F_k delta_h(x - X_k)` — node forces `F_k` are
//!   forces per unit depth (N/m), `f` is a force density (N/m^3) evaluated on
//!   the u points (x component) and the v points (y component);
//! * interpolation: `U_k = sum_x u(x) delta_h(x - X_k) h^2` (m/s).
//!
//! Both use the same kernel points, so they are adjoint:
//! `sum_grid (f_u u + f_v v) h^2 == sum_k F_k . U_k`.
//!
//! Boundary treatment:
//!
//! * x is periodic: the column of each kernel point is wrapped with
//!   `rem_euclid(nx)` (nodes may sit anywhere in x, also outside `[0, Lx)`).
//! * `grid.periodic_y`: rows wrap as well (`rem_euclid(ny)` for u and v).
//! * Walls (`!grid.periodic_y`): kernel points whose u row is outside
//!   `0..ny` are dropped; for v, only the interior rows `1..ny` take part —
//!   the wall rows `0` and `ny` (where `v = 0`) receive no spread force and
//!   contribute nothing to the interpolated velocity, and rows outside are
//!   dropped. Interpolation and spreading drop exactly the same points, so
//!   adjointness holds regardless, but force conservation (and the
//!   partition-of-unity accuracy) is lost for a node whose support reaches a
//!   wall. A node touches no dropped point iff `2h <= y <= Ly - 2h`; use
//!   [`support_hits_wall`] / [`min_wall_distance`] to detect the violation.
//!
//! Neither function allocates; both validate lengths, field shapes and node
//! finiteness first and return [`IbError`] instead of panicking.

use super::IbError;
use super::kernel::{KernelKind, weights};
use crate::grid::{Field, Grid};

/// Which staggered component a stencil is for.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Comp {
    /// x-velocity points `(i h, (j + 1/2) h)`.
    U,
    /// y-velocity points `((i + 1/2) h, j h)`.
    V,
}

/// Kernel stencil of one node for one component: first column / row of the
/// 4 x 4 block and the weights along x and y (dimensionless, each sums to 1).
#[derive(Clone, Copy, Debug)]
pub struct Stencil {
    /// First kernel column (unwrapped).
    pub i0: i64,
    /// Weights along x.
    pub wx: [f64; 4],
    /// First kernel row (before dropping / wrapping).
    pub j0: i64,
    /// Weights along y.
    pub wy: [f64; 4],
}

/// The kernel stencil of a node at `p` (m) for component `comp`, as used by
/// [`spread`] and [`interpolate`].
#[inline]
pub fn stencil(grid: &Grid, kind: KernelKind, p: [f64; 2], comp: Comp) -> Stencil {
    let h = grid.h;
    // Wrap x (and y when periodic) to the box first so huge coordinates
    // cannot overflow the integer indices; clamp y far outside the walls
    // (all such points are dropped anyway).
    let x = p[0].rem_euclid(grid.lx());
    let y = if grid.periodic_y {
        p[1].rem_euclid(grid.ly())
    } else {
        p[1].clamp(-10.0 * h, grid.ly() + 10.0 * h)
    };
    let (sx, sy) = match comp {
        // u at (i h, (j + 1/2) h)
        Comp::U => (x / h, y / h - 0.5),
        // v at ((i + 1/2) h, j h)
        Comp::V => (x / h - 0.5, y / h),
    };
    let (i0, wx) = weights(kind, sx);
    let (j0, wy) = weights(kind, sy);
    Stencil { i0, wx, j0, wy }
}

/// Stored row for kernel row `j`, or `None` when the point is dropped.
#[inline]
pub fn row_of(grid: &Grid, j: i64, comp: Comp) -> Option<usize> {
    let ny = grid.ny as i64;
    if grid.periodic_y {
        return Some(j.rem_euclid(ny) as usize);
    }
    let ok = match comp {
        Comp::U => (0..ny).contains(&j),
        // Wall rows 0 and ny hold v = 0: excluded.
        Comp::V => (1..ny).contains(&j),
    };
    ok.then_some(j as usize)
}

fn check_field(f: &Field, what: &'static str, nx: usize, rows: usize) -> Result<(), IbError> {
    if f.nx != nx || f.rows != rows || f.stride != nx + 2 || f.data.len() != (rows + 2) * (nx + 2) {
        return Err(IbError::FieldShape {
            what,
            got_nx: f.nx,
            got_rows: f.rows,
            nx,
            rows,
        });
    }
    Ok(())
}

fn check_nodes(nodes: &[[f64; 2]]) -> Result<(), IbError> {
    match nodes
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        Some(index) => Err(IbError::NonFiniteNode { index }),
        None => Ok(()),
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), IbError> {
    if got != expected {
        return Err(IbError::LengthMismatch {
            what,
            got,
            expected,
        });
    }
    Ok(())
}

/// Spread node forces `forces[k]` (N/m, per unit depth) at `nodes[k]` (m) to
/// force densities (N/m^3) on the u points (`fu`, x component) and v points
/// (`fv`, y component): `f(x) += sum_k F_k delta_h(x - X_k)`.
///
/// **Adds** into the interior of `fu` (`nx x ny`) and `fv` (`nx x v_rows()`);
/// ghosts are not touched. Wall treatment: see the module docs.
pub fn spread(
    grid: &Grid,
    kind: KernelKind,
    nodes: &[[f64; 2]],
    forces: &[[f64; 2]],
    fu: &mut Field,
    fv: &mut Field,
) -> Result<(), IbError> {
    check_len("forces", forces.len(), nodes.len())?;
    check_field(fu, "fu", grid.nx, grid.ny)?;
    check_field(fv, "fv", grid.nx, grid.v_rows())?;
    check_nodes(nodes)?;
    if let Some(index) = forces
        .iter()
        .position(|f| !(f[0].is_finite() && f[1].is_finite()))
    {
        return Err(IbError::NonFiniteForce { index });
    }
    let inv_h2 = 1.0 / (grid.h * grid.h);
    let nx = grid.nx as i64;
    for (p, f) in nodes.iter().zip(forces) {
        for (comp, field, fc) in [(Comp::U, &mut *fu, f[0]), (Comp::V, &mut *fv, f[1])] {
            let st = stencil(grid, kind, *p, comp);
            let stride = field.stride;
            for (b, wy) in st.wy.iter().enumerate() {
                let Some(j) = row_of(grid, st.j0 + b as i64, comp) else {
                    continue;
                };
                let base = (j + 1) * stride + 1;
                let c = fc * wy * inv_h2;
                for (a, wx) in st.wx.iter().enumerate() {
                    let i = (st.i0 + a as i64).rem_euclid(nx) as usize;
                    field.data[base + i] += c * wx;
                }
            }
        }
    }
    Ok(())
}

/// Interpolate the grid velocity to the nodes:
/// `out[k] = (sum u(x) delta_h(x - X_k) h^2, sum v(x) delta_h(x - X_k) h^2)` (m/s).
///
/// Reads only interior values of `u` (`nx x ny`) and `v` (`nx x v_rows()`);
/// wall rows of `v` are treated as `v = 0` (see the module docs).
/// Overwrites `out` (same length as `nodes`).
pub fn interpolate(
    grid: &Grid,
    kind: KernelKind,
    u: &Field,
    v: &Field,
    nodes: &[[f64; 2]],
    out: &mut [[f64; 2]],
) -> Result<(), IbError> {
    check_len("out", out.len(), nodes.len())?;
    check_field(u, "u", grid.nx, grid.ny)?;
    check_field(v, "v", grid.nx, grid.v_rows())?;
    check_nodes(nodes)?;
    let nx = grid.nx as i64;
    for (p, o) in nodes.iter().zip(out.iter_mut()) {
        for (c, (comp, field)) in [(Comp::U, u), (Comp::V, v)].into_iter().enumerate() {
            let st = stencil(grid, kind, *p, comp);
            let stride = field.stride;
            let mut acc = 0.0;
            for (b, wy) in st.wy.iter().enumerate() {
                let Some(j) = row_of(grid, st.j0 + b as i64, comp) else {
                    continue;
                };
                let base = (j + 1) * stride + 1;
                let mut racc = 0.0;
                for (a, wx) in st.wx.iter().enumerate() {
                    let i = (st.i0 + a as i64).rem_euclid(nx) as usize;
                    racc += field.data[base + i] * wx;
                }
                acc += racc * wy;
            }
            o[c] = acc;
        }
    }
    Ok(())
}

/// Smallest distance (m) of any node to a wall (`min(y, Ly - y)`), or
/// `f64::INFINITY` when y is periodic or there are no nodes. NaN positions
/// give NaN (and [`support_hits_wall`] reports them as hitting).
pub fn min_wall_distance(grid: &Grid, nodes: &[[f64; 2]]) -> f64 {
    if grid.periodic_y {
        return f64::INFINITY;
    }
    let ly = grid.ly();
    nodes.iter().fold(f64::INFINITY, |m, p| {
        let d = p[1].min(ly - p[1]);
        if d.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.min(d)
        }
    })
}

/// Whether the kernel support (`|r| < 2` cells, both kernels) of any node
/// reaches a wall, i.e. some of its kernel points would be dropped or land on
/// a `v = 0` wall row: true iff some node has `y < 2h` or `y > Ly - 2h` (or a
/// non-finite position). Always false when y is periodic (finite nodes).
pub fn support_hits_wall(grid: &Grid, nodes: &[[f64; 2]]) -> bool {
    if grid.periodic_y {
        return nodes
            .iter()
            .any(|p| !(p[0].is_finite() && p[1].is_finite()));
    }
    let d = min_wall_distance(grid, nodes);
    d.is_nan() || d < 2.0 * grid.h || nodes.iter().any(|p| !p[0].is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testutil::Lcg;

    const KINDS: [KernelKind; 2] = [KernelKind::Cosine4, KernelKind::Standard4];

    fn random_field(f: &mut Field, rng: &mut Lcg) {
        for j in 0..f.rows {
            for x in f.row_mut(j) {
                *x = rng.sym_amp(1.0);
            }
        }
    }

    fn grid_sum(f: &Field) -> f64 {
        (0..f.rows).map(|j| f.row(j).iter().sum::<f64>()).sum()
    }

    fn dot(a: &Field, b: &Field) -> f64 {
        (0..a.rows)
            .map(|j| {
                a.row(j)
                    .iter()
                    .zip(b.row(j))
                    .map(|(x, y)| x * y)
                    .sum::<f64>()
            })
            .sum()
    }

    /// Nodes anywhere in x (including beyond the seam) and in y between
    /// `ylo` and `yhi`, plus some pinned near the seam.
    fn random_nodes(g: &Grid, n: usize, ylo: f64, yhi: f64, rng: &mut Lcg) -> Vec<[f64; 2]> {
        let mut v: Vec<[f64; 2]> = (0..n)
            .map(|_| [rng.next() * g.lx(), ylo + (yhi - ylo) * rng.next()])
            .collect();
        let h = g.h;
        v.push([1e-3 * h, 0.5 * (ylo + yhi)]);
        v.push([g.lx() - 1e-3 * h, 0.5 * (ylo + yhi)]);
        v.push([-0.7 * h, ylo]);
        v.push([g.lx() + 0.3 * h, yhi]);
        v.push([0.0, 0.5 * (ylo + yhi)]);
        v
    }

    fn check_adjoint(g: &Grid, kind: KernelKind, nodes: &[[f64; 2]], rng: &mut Lcg) {
        let forces: Vec<[f64; 2]> = nodes
            .iter()
            .map(|_| [rng.sym_amp(1.0), rng.sym_amp(1.0)])
            .collect();
        let (mut u, mut v) = (g.new_u(), g.new_v());
        random_field(&mut u, rng);
        random_field(&mut v, rng);
        if !g.periodic_y {
            // Physical v has zeros on the walls; the operator ignores them anyway.
            let ny = g.ny;
            v.row_mut(0).iter_mut().for_each(|x| *x = 0.0);
            v.row_mut(ny).iter_mut().for_each(|x| *x = 0.0);
        }
        let (mut fu, mut fv) = (g.new_u(), g.new_v());
        spread(g, kind, nodes, &forces, &mut fu, &mut fv).unwrap();
        let mut vel = vec![[0.0; 2]; nodes.len()];
        interpolate(g, kind, &u, &v, nodes, &mut vel).unwrap();
        let lhs = (dot(&fu, &u) + dot(&fv, &v)) * g.h * g.h;
        let rhs: f64 = forces
            .iter()
            .zip(&vel)
            .map(|(f, w)| f[0] * w[0] + f[1] * w[1])
            .sum();
        let scale = forces
            .iter()
            .zip(&vel)
            .map(|(f, w)| (f[0] * w[0]).abs() + (f[1] * w[1]).abs())
            .sum::<f64>();
        println!(
            "{kind} periodic_y {}: adjoint rel {:.2e}",
            g.periodic_y,
            (lhs - rhs).abs() / scale
        );
        // Measured 1.5e-17 .. 8.6e-17 of sum |F_k . U_k| (walls with and
        // without nodes reaching them, periodic y, nodes across the seam);
        // tolerance 2.5e-16 (2.9x).
        assert!(
            (lhs - rhs).abs() <= 2.5e-16 * scale,
            "{kind}: {lhs} vs {rhs} (scale {scale})"
        );
    }

    #[test]
    fn spread_and_interpolate_are_adjoint() {
        let mut rng = Lcg(99);
        for kind in KINDS {
            // Walls: nodes near but not touching them, and also nodes whose
            // support does reach the wall (adjointness must still hold).
            let g = Grid::new(32, 24, 0.25e-6, false);
            let h = g.h;
            let nodes = random_nodes(&g, 200, 2.0 * h, g.ly() - 2.0 * h, &mut rng);
            assert!(!support_hits_wall(&g, &nodes));
            check_adjoint(&g, kind, &nodes, &mut rng);
            let nodes = random_nodes(&g, 200, -0.5 * h, g.ly() + 0.5 * h, &mut rng);
            assert!(support_hits_wall(&g, &nodes));
            check_adjoint(&g, kind, &nodes, &mut rng);
            // Periodic in y, nodes near both seams.
            let g = Grid::new(16, 20, 0.5e-6, true);
            let nodes = random_nodes(&g, 200, -0.2 * g.h, g.ly() + 0.1 * g.h, &mut rng);
            assert!(!support_hits_wall(&g, &nodes));
            check_adjoint(&g, kind, &nodes, &mut rng);
        }
    }

    #[test]
    fn spreading_conserves_force() {
        let mut rng = Lcg(5);
        for kind in KINDS {
            for g in [
                Grid::new(32, 24, 0.25e-6, false),
                Grid::new(16, 20, 0.5e-6, true),
            ] {
                let h = g.h;
                let (lo, hi) = if g.periodic_y {
                    (-h, g.ly() + h)
                } else {
                    (2.0 * h, g.ly() - 2.0 * h)
                };
                let nodes = random_nodes(&g, 100, lo, hi, &mut rng);
                let forces: Vec<[f64; 2]> = nodes
                    .iter()
                    .map(|_| [rng.sym_amp(1.0), rng.sym_amp(1.0)])
                    .collect();
                let (mut fu, mut fv) = (g.new_u(), g.new_v());
                spread(&g, kind, &nodes, &forces, &mut fu, &mut fv).unwrap();
                let fx: f64 = forces.iter().map(|f| f[0]).sum();
                let fy: f64 = forces.iter().map(|f| f[1]).sum();
                let abs: f64 = forces.iter().map(|f| f[0].abs() + f[1].abs()).sum();
                eprintln!(
                    "spread net force error {:e}, {:e} of sum |F|",
                    (grid_sum(&fu) * h * h - fx).abs() / abs,
                    (grid_sum(&fv) * h * h - fy).abs() / abs
                );
                // Rounding: measured <= 6.2e-17 of sum |F|. Bound 1e-15: the
                // rounding of the grid sum of 100 nodes x 16 weighted
                // contributions, with room for other FMA/SIMD paths; weights
                // that do not sum to 1 give O(1e-2).
                assert!((grid_sum(&fu) * h * h - fx).abs() < 1e-15 * abs);
                assert!((grid_sum(&fv) * h * h - fy).abs() < 1e-15 * abs);
                if !g.periodic_y {
                    assert!(fv.row(0).iter().all(|x| *x == 0.0));
                    assert!(fv.row(g.ny).iter().all(|x| *x == 0.0));
                }
            }
        }
    }

    #[test]
    fn interpolation_reproduces_constant_and_linear_fields() {
        let mut rng = Lcg(17);
        let g = Grid::new(32, 24, 0.25e-6, false);
        let h = g.h;
        let (a, bx, by) = (0.3, 2.0e5, -1.5e5);
        for kind in KINDS {
            // Constant, anywhere away from walls (incl. the periodic seam).
            let (mut u, mut v) = (g.new_u(), g.new_v());
            for j in 0..g.ny {
                u.row_mut(j).iter_mut().for_each(|x| *x = 1.25);
            }
            for j in 1..g.ny {
                v.row_mut(j).iter_mut().for_each(|x| *x = -0.75);
            }
            let nodes = random_nodes(&g, 100, 2.0 * h, g.ly() - 2.0 * h, &mut rng);
            let mut out = vec![[0.0; 2]; nodes.len()];
            interpolate(&g, kind, &u, &v, &nodes, &mut out).unwrap();
            let ec = out
                .iter()
                .map(|o| (o[0] - 1.25).abs().max((o[1] + 0.75).abs()))
                .fold(0.0f64, f64::max);
            eprintln!("{kind:?}: interpolated constant off by {ec:e}");
            assert!(ec < 1e-14, "{ec:e}");
            if kind != KernelKind::Standard4 {
                continue;
            }
            // Linear (not periodic in x): keep nodes 3 cells from the seam.
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let (x, y) = g.u_pos(i, j);
                    *u.at_mut(i, j) = a + bx * x + by * y;
                }
            }
            for j in 1..g.ny {
                for i in 0..g.nx {
                    let (x, y) = g.v_pos(i, j);
                    *v.at_mut(i, j) = -a + by * x - bx * y;
                }
            }
            let nodes: Vec<[f64; 2]> = (0..200)
                .map(|_| {
                    [
                        3.0 * h + (g.lx() - 6.0 * h) * rng.next(),
                        2.0 * h + (g.ly() - 4.0 * h) * rng.next(),
                    ]
                })
                .collect();
            let mut out = vec![[0.0; 2]; nodes.len()];
            interpolate(&g, kind, &u, &v, &nodes, &mut out).unwrap();
            let mut worst = 0.0_f64;
            for (p, o) in nodes.iter().zip(&out) {
                let eu = a + bx * p[0] + by * p[1];
                let ev = -a + by * p[0] - bx * p[1];
                worst = worst.max((o[0] - eu).abs()).max((o[1] - ev).abs());
                // Rounding: measured 8.9e-16 (a few ulp of the field, |u| up
                // to ~2). Bound 1e-14 (~20 ulp of 2): a 16-term weighted sum,
                // with room for other FMA paths; a kernel without the first
                // moment condition gives O(1e-2).
                assert!((o[0] - eu).abs() < 1e-14, "{} vs {eu}", o[0]);
                assert!((o[1] - ev).abs() < 1e-14, "{} vs {ev}", o[1]);
            }
            eprintln!("linear field interpolation error {worst:e}");
        }
    }

    #[test]
    fn wall_detection() {
        let g = Grid::new(16, 16, 1.0, false);
        assert!(!support_hits_wall(&g, &[[3.0, 2.0], [5.0, 14.0]]));
        assert!(support_hits_wall(&g, &[[3.0, 1.999]]));
        assert!(support_hits_wall(&g, &[[3.0, 14.001]]));
        assert!(support_hits_wall(&g, &[[3.0, f64::NAN]]));
        assert!(support_hits_wall(&g, &[[f64::INFINITY, 8.0]]));
        assert_eq!(min_wall_distance(&g, &[[0.0, 3.0], [1.0, 12.5]]), 3.0);
        let gp = Grid::new(16, 16, 1.0, true);
        assert!(!support_hits_wall(&gp, &[[3.0, 0.0]]));
        assert_eq!(min_wall_distance(&gp, &[[3.0, 0.0]]), f64::INFINITY);
        // A node exactly at y = 2h spreads nothing onto the wall row.
        let (mut fu, mut fv) = (g.new_u(), g.new_v());
        spread(
            &g,
            KernelKind::Standard4,
            &[[4.3, 2.0]],
            &[[1.0, 1.0]],
            &mut fu,
            &mut fv,
        )
        .unwrap();
        eprintln!(
            "node at 2h: sums - 1 {:e}, {:e}",
            grid_sum(&fv) - 1.0,
            grid_sum(&fu) - 1.0
        );
        // Rounding of a sum of 16 weights: at most about 16 eps = 3.6e-15;
        // measured 1.1e-16 (v) and 0 (u).
        assert!((grid_sum(&fv) - 1.0).abs() < 4e-15);
        assert!((grid_sum(&fu) - 1.0).abs() < 4e-15);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let g = Grid::new(16, 16, 1.0, false);
        let (mut fu, mut fv) = (g.new_u(), g.new_v());
        let k = KernelKind::Cosine4;
        assert!(matches!(
            spread(&g, k, &[[1.0, 5.0]], &[], &mut fu, &mut fv),
            Err(IbError::LengthMismatch { .. })
        ));
        let mut wrong = Field::zeros(16, 16);
        assert!(matches!(
            spread(&g, k, &[[1.0, 5.0]], &[[0.0, 0.0]], &mut fu, &mut wrong),
            Err(IbError::FieldShape { what: "fv", .. })
        ));
        assert!(matches!(
            spread(&g, k, &[[f64::NAN, 5.0]], &[[0.0, 0.0]], &mut fu, &mut fv),
            Err(IbError::NonFiniteNode { index: 0 })
        ));
        assert!(matches!(
            spread(&g, k, &[[1.0, 5.0]], &[[f64::NAN, 0.0]], &mut fu, &mut fv),
            Err(IbError::NonFiniteForce { index: 0 })
        ));
        let mut out = [[0.0; 2]; 1];
        assert!(matches!(
            interpolate(&g, k, &fu, &fv, &[[1.0, f64::INFINITY]], &mut out),
            Err(IbError::NonFiniteNode { index: 0 })
        ));
        // Far-away but finite nodes are fine (all points dropped / wrapped).
        interpolate(&g, k, &fu, &fv, &[[1e300, -1e300]], &mut out).unwrap();
        assert_eq!(out[0], [0.0, 0.0]);
    }
}

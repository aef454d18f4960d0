//! Smoothed indicator and the rigid projection of the fictitious-domain method.
//!
//! After each fluid step the velocity in and near the particle is replaced,
//! with weight `chi`, by the rigid motion `U_r(x) = V + omega x (x - G)` that
//! best fits it (Patankar's projection). Let the sums run over the u points
//! (x-component) and the v points (y-component) of the particle's bounding box:
//!
//! ```text
//! minimise  E(V, omega) = sum chi |u - U_r|^2,     U_r = (V_x - omega r_y, V_y + omega r_x),
//! update    u <- u + chi (U_r - u).
//! ```
//!
//! The normal equations `dE/dV = 0`, `dE/domega = 0` say exactly that the
//! update changes neither `sum u h^2` nor `sum r x u h^2` (the first moments
//! of `chi` about `G` are kept, not assumed zero), so the total linear and
//! angular momentum of the field are conserved to rounding: the multiplier
//! `lambda = rho (u_new - u_old) / dt` has zero force and torque for a free,
//! neutrally buoyant particle. A rigid field is left unchanged, and where
//! `chi = 1` the corrected field is exactly rigid.

use super::particle::Motion;
use super::shape::DistanceBounds;
use super::{RigidError, Shape, finite, positive};
use crate::grid::{Field, Grid};
use std::f64::consts::PI;

/// Smoothed indicator of the signed distance `d` (m) over the half-width `eps` (m):
///
/// ```text
/// chi(d) = 1                                      for d <= -eps,
///          0                                      for d >= eps,
///          1/2 (1 - d/eps - sin(pi d / eps) / pi) between.
/// ```
///
/// Dimensionless; continuous with a continuous derivative, and
/// `int chi(d) dd` over any interval `[-L, L]`, `L >= eps`, equals `L`
/// (so the smoothed area approximates the true one to `O(eps^2 kappa)`).
pub fn smoothed_indicator(d: f64, eps: f64) -> f64 {
    if d <= -eps {
        1.0
    } else if d >= eps {
        0.0
    } else {
        let q = d / eps;
        0.5 * (1.0 - q - (PI * q).sin() / PI)
    }
}

/// One grid unknown covered by the particle's smoothed indicator.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    /// Flat index into the field's `data` (ghosts included).
    idx: usize,
    /// Whether this is a v unknown (else u).
    is_v: bool,
    /// Smoothed indicator at the unknown.
    chi: f64,
    /// Minimum-image offset from the centre, x (m).
    rx: f64,
    /// Minimum-image offset from the centre, y (m).
    ry: f64,
    /// Unwrapped lattice column of the unknown (`x = (i + s_x) h`, not reduced mod `nx`).
    i: i64,
    /// Unwrapped lattice row of the unknown (`y = (j + s_y) h`).
    j: i64,
    /// Carried multiplier force density `f_lambda` at the unknown (N/m^3);
    /// zero unless the memory is on.
    lam: f64,
}

/// What one rigid projection found and did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionResult {
    /// Rigid translational velocity `V` (m/s); `V_y = 0` in horizontal mode.
    pub velocity: [f64; 2],
    /// Rigid angular velocity `omega` (rad/s), counter-clockwise.
    pub omega: f64,
    /// `sum lambda h^2` over the u points (x) and v points (y), with
    /// `lambda = rho (u_new - u_old) / dt` (N/m, per unit depth): zero to
    /// rounding for a free particle, the holding force in horizontal mode.
    pub lambda_force: [f64; 2],
    /// `sum r x lambda h^2` about the centre (N m / m = N, per unit depth).
    pub lambda_torque: f64,
    /// Stencil entries (u and v unknowns with `chi > 0`).
    pub points: usize,
}

/// Reusable rigid projector: holds the stencil (the u and v unknowns with
/// `chi > 0`, their `chi` and offsets) so that a step allocates nothing once
/// the scratch has grown to the particle's size.
///
/// Use: [`RigidProjector::build_stencil`] at the particle's pose, then
/// [`RigidProjector::project`] (and possibly
/// [`RigidProjector::add_rigid_velocity`]) on the fields of that grid. The
/// fields' ghost cells are not touched: refill them afterwards.
#[derive(Debug, Clone, Default)]
pub struct RigidProjector {
    entries: Vec<Entry>,
    /// `(nx, u rows, v rows)` of the grid the stencil was built on; `None` before the first build.
    dims: Option<(usize, usize, usize)>,
    h: f64,
    center: [f64; 2],
    /// Angle (rad) the stencil was built at.
    angle: f64,
    /// Whether [`RigidProjector::project`] accumulates the multiplier `f_lambda`.
    memory: bool,
    /// Inward shift of the indicator in units of `eps`: `chi(d + shift eps)`.
    shift: f64,
    /// Multiplier update `rho (U_r - u) / dt` (true, with the memory on) or `rho du / dt`.
    pub full_gain: bool,
    /// Scratch: the old multiplier on dense bounding-box lattices (u then v), for the transport.
    lattice: Vec<f64>,
    /// `(i0, j0, ni, nj, offset)` of the u and v box lattices in `lattice`.
    boxes: [(i64, i64, i64, i64, usize); 2],
    /// Bounds on the shape's signed distance (skip the exact distance where
    /// the indicator is certainly 0 or 1); rebuilt when the shape or h changes.
    bounds: Option<DistanceBounds>,
}

impl RigidProjector {
    /// An empty projector.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of stencil entries (u and v unknowns with `chi > 0`).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the stencil is empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Centre (m) the stencil was built at, x wrapped into `[0, Lx)`.
    pub fn center(&self) -> [f64; 2] {
        self.center
    }

    /// Angle (rad) the stencil was built at.
    pub fn angle(&self) -> f64 {
        self.angle
    }

    /// Switch the multiplier memory on or off (see [`RigidProjector::rebuild_transported`]);
    /// either way the carried `f_lambda` is reset to zero.
    pub fn set_memory(&mut self, on: bool) {
        self.memory = on;
        self.shift = if on { Self::MEMORY_SHIFT } else { 0.0 };
        self.full_gain = on;
        self.clear_multiplier();
    }

    /// Inward shift (units of `eps = h`) of the indicator with the memory on.
    ///
    /// The converged multiplier enforces `u = U_r` at every point with
    /// `chi > 0` (a hard constraint, not the blend), and a lattice of
    /// constrained points acts as a no-slip boundary at its outermost points
    /// (exactly so for a plane wall and the second-order Laplacian), on
    /// average half a cell inside the support's edge. Unshifted, the edge is
    /// at `d = eps`, so the body would act about `h/2` too large (an ellipse
    /// `b = 4 h` tumbled 3% fast at any `K`); with the shift the edge is at
    /// `d = (1 - shift) eps`. Measured: see `tests/particle.rs`.
    pub const MEMORY_SHIFT: f64 = 0.5;

    /// Override the indicator's inward shift (units of `eps`), e.g. for a
    /// study; takes effect at the next stencil build.
    pub fn set_indicator_shift(&mut self, shift: f64) {
        self.shift = shift;
    }

    /// Whether the multiplier memory is on.
    pub fn memory(&self) -> bool {
        self.memory
    }

    /// Reset the carried multiplier `f_lambda` to zero.
    pub fn clear_multiplier(&mut self) {
        for e in &mut self.entries {
            e.lam = 0.0;
        }
    }

    /// Net force `sum f_lambda h^2` (N/m, per unit depth; x over the u
    /// points, y over the v points) and torque `sum r x f_lambda h^2` (N)
    /// about the stencil's centre of the carried multiplier, and
    /// `sum |f_lambda| h^2` (N/m), its size.
    pub fn multiplier_totals(&self) -> ([f64; 2], f64, f64) {
        let h2 = self.h * self.h;
        let (mut f, mut t, mut a) = ([0.0; 2], 0.0, 0.0);
        for e in &self.entries {
            if e.is_v {
                f[1] += e.lam;
                t += e.rx * e.lam;
            } else {
                f[0] += e.lam;
                t -= e.ry * e.lam;
            }
            a += e.lam.abs();
        }
        ([f[0] * h2, f[1] * h2], t * h2, a * h2)
    }

    /// Add the carried multiplier `f_lambda` (N/m^3) into the body-force
    /// fields `fu`, `fv` (on the u and v points) of the grid the stencil was
    /// built on; ghost cells are not touched.
    pub fn add_multiplier_force(&self, fu: &mut Field, fv: &mut Field) -> Result<(), RigidError> {
        self.check_fields(fu, fv)?;
        for e in &self.entries {
            if e.is_v {
                fv.data[e.idx] += e.lam;
            } else {
                fu.data[e.idx] += e.lam;
            }
        }
        Ok(())
    }

    /// Rebuild the stencil at the new pose (`center`, `angle`) like
    /// [`RigidProjector::build_stencil`], carrying the multiplier with the
    /// particle's rigid motion since the previous build (memory on; else the
    /// multiplier is just zero):
    ///
    /// ```text
    /// f_new(x) = R(dtheta) f_old(G_old + R(-dtheta) (x - G_new)),   dtheta = theta_new - theta_old,
    /// ```
    ///
    /// with `x - G_new` the minimum-image offset (so the x period needs no
    /// special case) and `f_old` evaluated by bilinear interpolation of each
    /// staggered component on its own lattice (zero off the old stencil);
    /// the vector is then rotated by `dtheta`. Only the new stencil's points
    /// (`chi > 0`) keep a value. Last, the rigid-mode part is removed,
    ///
    /// ```text
    /// f <- f - chi (a + b e_z x r),   (a, b) from the chi-weighted normal equations,
    /// ```
    ///
    /// which makes `sum f h^2 = 0` and `sum r x f h^2 = 0` about the new
    /// centre to rounding ([`Motion::Free`]), so transport errors cannot
    /// inject momentum; for [`Motion::Horizontal`] `a_y = 0`: the vertical
    /// net force is the holding force and is kept. Allocation-free once the
    /// scratch has grown to the particle's size.
    pub fn rebuild_transported(
        &mut self,
        grid: &Grid,
        shape: &Shape,
        motion: Motion,
        center: [f64; 2],
        angle: f64,
    ) -> Result<usize, RigidError> {
        let carry = self.memory && self.dims.is_some() && !self.entries.is_empty();
        if !carry {
            return self.build_stencil(grid, shape, center, angle);
        }
        let g_old = self.center;
        let th_old = self.angle;
        let h_old = self.h;
        // 1. Scatter the old multiplier onto dense box lattices.
        let mut lim = [[i64::MAX, i64::MIN, i64::MAX, i64::MIN]; 2];
        for e in &self.entries {
            let l = &mut lim[e.is_v as usize];
            l[0] = l[0].min(e.i);
            l[1] = l[1].max(e.i);
            l[2] = l[2].min(e.j);
            l[3] = l[3].max(e.j);
        }
        let mut off = 0usize;
        for (k, l) in lim.iter().enumerate() {
            let (ni, nj) = if l[0] > l[1] {
                (0, 0)
            } else {
                (l[1] - l[0] + 1, l[3] - l[2] + 1)
            };
            self.boxes[k] = (l[0], l[2], ni, nj, off);
            off += (ni * nj) as usize;
        }
        self.lattice.clear();
        self.lattice.resize(off, 0.0);
        for e in &self.entries {
            let (i0, j0, ni, _, o) = self.boxes[e.is_v as usize];
            self.lattice[o + ((e.j - j0) * ni + (e.i - i0)) as usize] = e.lam;
        }
        // 2. New stencil.
        let n = self.build_stencil(grid, shape, center, angle)?;
        if (self.h - h_old).abs() > 1e-12 * h_old {
            return Ok(n);
        }
        // 3. Pull back and rotate.
        let dth = angle - th_old;
        let (c, s) = (dth.cos(), dth.sin());
        let inv_h = 1.0 / self.h;
        let lattice = &self.lattice;
        let boxes = &self.boxes;
        // Bilinear interpolation of component k at offset q from the old centre.
        let interp = |k: usize, q: [f64; 2]| -> f64 {
            let (i0, j0, ni, nj, o) = boxes[k];
            if ni == 0 {
                return 0.0;
            }
            let (sx, sy) = if k == 1 { (0.5, 0.0) } else { (0.0, 0.5) };
            let tx = (q[0] + g_old[0]) * inv_h - sx;
            let ty = (q[1] + g_old[1]) * inv_h - sy;
            let (fx, fy) = (tx.floor(), ty.floor());
            let (wx, wy) = (tx - fx, ty - fy);
            let (ia, ja) = (fx as i64 - i0, fy as i64 - j0);
            let at = |di: i64, dj: i64| -> f64 {
                let (ii, jj) = (ia + di, ja + dj);
                if ii < 0 || jj < 0 || ii >= ni || jj >= nj {
                    0.0
                } else {
                    lattice[o + (jj * ni + ii) as usize]
                }
            };
            (1.0 - wy) * ((1.0 - wx) * at(0, 0) + wx * at(1, 0))
                + wy * ((1.0 - wx) * at(0, 1) + wx * at(1, 1))
        };
        for e in &mut self.entries {
            let q = [c * e.rx + s * e.ry, -s * e.rx + c * e.ry];
            let (fu, fv) = (interp(0, q), interp(1, q));
            e.lam = if e.is_v {
                s * fu + c * fv
            } else {
                c * fu - s * fv
            };
        }
        // 4. Remove the rigid-mode (net force and torque) part.
        let (ax, ay, b) = self
            .rigid_fit(motion, false, |e| e.lam)
            .ok_or(RigidError::SingularProjection { points: n })?;
        for e in &mut self.entries {
            if e.is_v {
                e.lam -= e.chi * (ay + b * e.rx);
            } else {
                e.lam -= e.chi * (ax - b * e.ry);
            }
        }
        Ok(n)
    }

    /// Rigid fit `(a_x, a_y, b)` of the values `val(e)` at the stencil
    /// (`b` in units of the values per metre; `a_y = 0` in horizontal mode),
    /// from the normal equations with the chi-moments as matrix. `weighted`:
    /// the least-squares fit minimising `sum chi |val - (a + b e_z x r)|^2`
    /// (the projection). Else the rigid mode `chi (a + b e_z x r)` with the
    /// same net force and torque as `val` (the plain sums `sum val`,
    /// `sum r x val` as right-hand side). `None` when singular.
    fn rigid_fit(
        &self,
        motion: Motion,
        weighted: bool,
        val: impl Fn(&Entry) -> f64,
    ) -> Option<(f64, f64, f64)> {
        // Moments of chi and of the values; offsets in units of h to keep the system O(1).
        let inv_h = 1.0 / self.h;
        let (mut su, mut suy, mut suyy, mut pu) = (0.0, 0.0, 0.0, 0.0);
        let (mut sv, mut svx, mut svxx, mut pv) = (0.0, 0.0, 0.0, 0.0);
        let mut lz = 0.0;
        for e in &self.entries {
            let value = if weighted { e.chi * val(e) } else { val(e) };
            if e.is_v {
                let x = e.rx * inv_h;
                sv += e.chi;
                svx += e.chi * x;
                svxx += e.chi * x * x;
                pv += value;
                lz += x * value;
            } else {
                let y = e.ry * inv_h;
                su += e.chi;
                suy += e.chi * y;
                suyy += e.chi * y * y;
                pu += value;
                lz -= y * value;
            }
        }
        // Unknowns (a_x, a_y, w) with w = b h.
        let (ax, ay, w) = match motion {
            Motion::Free => {
                let m = [[su, 0.0, -suy], [0.0, sv, svx], [-suy, svx, suyy + svxx]];
                let x = solve_spd::<3>(m, [pu, pv, lz])?;
                (x[0], x[1], x[2])
            }
            Motion::Horizontal => {
                let m = [[su, -suy], [-suy, suyy + svxx]];
                let x = solve_spd::<2>(m, [pu, lz])?;
                (x[0], 0.0, x[1])
            }
        };
        Some((ax, ay, w * inv_h))
    }

    /// Smoothed particle area seen on the u points and on the v points,
    /// `sum chi h^2` (m^2).
    pub fn chi_area(&self) -> [f64; 2] {
        let h2 = self.h * self.h;
        let mut s = [0.0; 2];
        for e in &self.entries {
            s[e.is_v as usize] += e.chi;
        }
        [s[0] * h2, s[1] * h2]
    }

    /// Rebuild the stencil for `shape` at centre `center` (m) and angle
    /// `angle` (rad, body x axis from world x, counter-clockwise) on `grid`,
    /// with half-width `eps = h`.
    ///
    /// Only the particle's bounding box plus `eps` is visited, wrapped in x
    /// (and in y when `grid.periodic_y`); with walls the v rows 0 and ny
    /// are never included. Offsets are minimum-image relative to the centre.
    /// Returns the number of entries.
    pub fn build_stencil(
        &mut self,
        grid: &Grid,
        shape: &Shape,
        center: [f64; 2],
        angle: f64,
    ) -> Result<usize, RigidError> {
        finite("particle centre x", center[0])?;
        finite("particle centre y", center[1])?;
        finite("particle angle", angle)?;
        let h = grid.h;
        let eps = h;
        let (nx, ny) = (grid.nx as i64, grid.ny as i64);
        let (lx, ly) = (grid.lx(), grid.ly());
        let gx = center[0].rem_euclid(lx);
        let gy = if grid.periodic_y {
            center[1].rem_euclid(ly)
        } else {
            center[1]
        };
        let (c, s) = (angle.cos(), angle.sin());
        // World extents via the support function: R^T e_x = (c, -s), R^T e_y = (s, c).
        let xmax = shape.support([c, -s]);
        let xmin = -shape.support([-c, s]);
        let ymax = shape.support([s, c]);
        let ymin = -shape.support([-s, -c]);
        let wx = xmax - xmin + 2.0 * eps;
        if wx >= lx - h {
            return Err(RigidError::ParticleTooLarge {
                extent: wx,
                period: lx,
            });
        }
        let wy = ymax - ymin + 2.0 * eps;
        if grid.periodic_y && wy >= ly - h {
            return Err(RigidError::ParticleTooLarge {
                extent: wy,
                period: ly,
            });
        }
        let r_out = shape.bounding_radius() + eps - self.shift * eps;
        let r_out2 = r_out * r_out;
        let shift_d = self.shift * eps;
        let r_in = shape.inner_radius() - eps - shift_d;
        let r_in2 = if r_in > 0.0 { r_in * r_in } else { -1.0 };

        // Lattice bounds on the signed distance, sampled once per shape and grid.
        let g = 0.25 * h;
        if !self.bounds.as_ref().is_some_and(|b| b.matches(shape, g)) {
            self.bounds = Some(DistanceBounds::new(shape, g, 2.0 * eps));
        }
        let bounds = self.bounds.as_ref().expect("built above");
        self.entries.clear();
        self.dims = Some((grid.nx, grid.ny, grid.v_rows()));
        self.h = h;
        self.center = [gx, gy];
        self.angle = angle;
        let stride = grid.nx as i64 + 2;
        // (is_v, x shift, y shift, first/last allowed row with walls)
        let comps = [(false, 0.0, 0.5, 0, ny - 1), (true, 0.5, 0.0, 1, ny - 1)];
        for &(is_v, sx, sy, jmin, jmax) in &comps {
            let rows = if is_v && !grid.periodic_y { ny + 1 } else { ny };
            let i_lo = ((gx + xmin - eps) / h - sx).ceil() as i64;
            let i_hi = ((gx + xmax + eps) / h - sx).floor() as i64;
            let mut j_lo = ((gy + ymin - eps) / h - sy).ceil() as i64;
            let mut j_hi = ((gy + ymax + eps) / h - sy).floor() as i64;
            if !grid.periodic_y {
                j_lo = j_lo.max(jmin);
                j_hi = j_hi.min(jmax);
            }
            for j in j_lo..=j_hi {
                let ry = (j as f64 + sy) * h - gy;
                let jj = if grid.periodic_y {
                    j.rem_euclid(rows)
                } else {
                    j
                };
                for i in i_lo..=i_hi {
                    let rx = (i as f64 + sx) * h - gx;
                    let r2 = rx * rx + ry * ry;
                    if r2 >= r_out2 {
                        continue;
                    }
                    let chi = if r2 <= r_in2 {
                        1.0
                    } else {
                        let body = [c * rx + s * ry, -s * rx + c * ry];
                        match bounds.bounds(body) {
                            Some((lo, _)) if lo + shift_d >= eps => 0.0,
                            Some((_, hi)) if hi + shift_d <= -eps => 1.0,
                            _ => smoothed_indicator(shape.signed_distance(body) + shift_d, eps),
                        }
                    };
                    if chi > 0.0 {
                        let ii = i.rem_euclid(nx);
                        self.entries.push(Entry {
                            idx: ((jj + 1) * stride + ii + 1) as usize,
                            is_v,
                            chi,
                            rx,
                            ry,
                            i,
                            j,
                            lam: 0.0,
                        });
                    }
                }
            }
        }
        Ok(self.entries.len())
    }

    fn check_fields(&self, u: &Field, v: &Field) -> Result<(), RigidError> {
        let (nx, urows, vrows) = self
            .dims
            .ok_or(RigidError::SingularProjection { points: 0 })?;
        for (which, f, rows) in [("u", u, urows), ("v", v, vrows)] {
            if f.nx != nx
                || f.rows != rows
                || f.stride != nx + 2
                || f.data.len() != (rows + 2) * (nx + 2)
            {
                return Err(RigidError::FieldShape {
                    which,
                    found_nx: f.nx,
                    found_rows: f.rows,
                    nx,
                    rows,
                });
            }
        }
        Ok(())
    }

    /// Project `u`, `v` onto the rigid motion of the stencil's particle, in
    /// place: `u <- u + chi (U_r - u)` with `(V, omega)` from the chi-weighted
    /// least-squares normal equations (3x3 for [`Motion::Free`]; 2x2 for
    /// [`Motion::Horizontal`], where `V_y = 0` and the removed vertical
    /// momentum is the holding force). `rho` (kg/m^3) and `dt` (s) scale
    /// the reported multiplier; with the memory on
    /// ([`RigidProjector::set_memory`]) each stencil point's carried
    /// multiplier also takes the increment, `f_lambda += rho du / dt`.
    pub fn project(
        &mut self,
        motion: Motion,
        u: &mut Field,
        v: &mut Field,
        rho: f64,
        dt: f64,
    ) -> Result<ProjectionResult, RigidError> {
        positive("fluid density rho", rho)?;
        positive("time step dt", dt)?;
        self.check_fields(u, v)?;
        let points = self.entries.len();
        let (vx, vy, omega) = self
            .rigid_fit(motion, true, |e| {
                if e.is_v { v.data[e.idx] } else { u.data[e.idx] }
            })
            .ok_or(RigidError::SingularProjection { points })?;
        let (mut dpx, mut dpy, mut dl) = (0.0, 0.0, 0.0);
        let gain = if self.memory { rho / dt } else { 0.0 };
        for e in &mut self.entries {
            if e.is_v {
                let val = &mut v.data[e.idx];
                let miss = vy + omega * e.rx - *val;
                let du = e.chi * miss;
                *val += du;
                e.lam += gain * if self.full_gain { miss } else { du };
                dpy += du;
                dl += e.rx * du;
            } else {
                let val = &mut u.data[e.idx];
                let miss = vx - omega * e.ry - *val;
                let du = e.chi * miss;
                *val += du;
                e.lam += gain * if self.full_gain { miss } else { du };
                dpx += du;
                dl -= e.ry * du;
            }
        }
        let k = rho * self.h * self.h / dt;
        Ok(ProjectionResult {
            velocity: [vx, vy],
            omega,
            lambda_force: [k * dpx, k * dpy],
            lambda_torque: k * dl,
            points,
        })
    }

    /// Add the rigid increment `chi (dV + domega x r)` to the fields at the
    /// stencil (m/s, rad/s): how a velocity change of the particle (wall
    /// repulsion) is passed to the fluid inside it.
    pub fn add_rigid_velocity(
        &self,
        u: &mut Field,
        v: &mut Field,
        dvel: [f64; 2],
        domega: f64,
    ) -> Result<(), RigidError> {
        finite("velocity increment x", dvel[0])?;
        finite("velocity increment y", dvel[1])?;
        finite("angular velocity increment", domega)?;
        self.check_fields(u, v)?;
        for e in &self.entries {
            if e.is_v {
                v.data[e.idx] += e.chi * (dvel[1] + domega * e.rx);
            } else {
                u.data[e.idx] += e.chi * (dvel[0] - domega * e.ry);
            }
        }
        Ok(())
    }
}

/// Solve the symmetric positive definite `N x N` system `m x = b` by
/// Cholesky; `None` when a pivot is not clearly positive.
fn solve_spd<const N: usize>(m: [[f64; N]; N], b: [f64; N]) -> Option<[f64; N]> {
    let mut l = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let s = m[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                let pivot_ok = s.is_finite() && s > 1e-12 * m[i][i].abs();
                if !pivot_ok {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; N];
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0; N];
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in (i + 1)..N {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    if x.iter().all(|v| v.is_finite()) {
        Some(x)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testutil::Lcg;

    const H: f64 = 1.5625e-7;

    fn grid() -> Grid {
        Grid::new(96, 48, H, false)
    }

    fn shapes() -> Vec<Shape> {
        let bean: Vec<[f64; 2]> = vec![
            [-3.0, -0.8],
            [-1.0, -1.3],
            [1.2, -1.1],
            [3.2, -0.4],
            [2.8, 0.9],
            [0.5, 0.4], // concave dent
            [-1.5, 1.2],
            [-3.3, 0.6],
        ]
        .into_iter()
        .map(|p| [p[0] * 1e-6, p[1] * 1e-6])
        .collect();
        vec![
            Shape::disk(2.0e-6).unwrap(),
            Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap(),
            Shape::polygon(bean).unwrap(),
        ]
    }

    fn random_fields(g: &Grid, rng: &mut Lcg, amp: f64) -> (Field, Field) {
        let mut u = g.new_u();
        let mut v = g.new_v();
        for j in 0..g.ny {
            for i in 0..g.nx {
                *u.at_mut(i, j) = rng.sym_amp(amp);
            }
        }
        for j in 1..g.ny {
            for i in 0..g.nx {
                *v.at_mut(i, j) = rng.sym_amp(amp);
            }
        }
        (u, v)
    }

    fn min_image(d: f64, l: f64) -> f64 {
        d - l * (d / l + 0.5).floor()
    }

    /// Total momentum change and its scale: (dPx, dPy, dL, scale_P, scale_L).
    fn changes(g: &Grid, c: [f64; 2], u0: &Field, v0: &Field, u: &Field, v: &Field) -> [f64; 5] {
        let mut out = [0.0; 5];
        for j in 0..g.ny {
            for i in 0..g.nx {
                let ry = g.u_pos(i, j).1 - c[1];
                let du = u.at(i, j) - u0.at(i, j);
                out[0] += du;
                out[2] -= ry * du;
                out[3] += u0.at(i, j).abs();
                out[4] += (ry * u0.at(i, j)).abs();
            }
        }
        for j in 0..g.v_rows() {
            for i in 0..g.nx {
                let (x, _) = g.v_pos(i, j);
                let rx = min_image(x - c[0], g.lx());
                let dv = v.at(i, j) - v0.at(i, j);
                out[1] += dv;
                out[2] += rx * dv;
                out[3] += v0.at(i, j).abs();
                out[4] += (rx * v0.at(i, j)).abs();
            }
        }
        out
    }

    #[test]
    fn indicator_shape_and_limits() {
        assert_eq!(smoothed_indicator(-2.0, 1.0), 1.0);
        assert_eq!(smoothed_indicator(1.0, 1.0), 0.0);
        assert!((smoothed_indicator(0.0, 1.0) - 0.5).abs() < 1e-15);
        assert!((smoothed_indicator(-0.999999, 1.0) - 1.0).abs() < 1e-12);
        // Odd symmetry about 1/2.
        for k in 0..10 {
            let d = 0.1 * k as f64;
            assert!((smoothed_indicator(d, 1.0) + smoothed_indicator(-d, 1.0) - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn projection_conserves_momentum_for_random_fields() {
        let g = grid();
        let mut rng = Lcg(42);
        let mut proj = RigidProjector::new();
        let ly = g.ly();
        let centres = [
            [0.37 * g.lx(), 0.45 * ly],
            [0.3 * H, 0.5 * ly],           // straddles the seam (left side)
            [g.lx() - 1.7 * H, 0.55 * ly], // straddles the seam (right side)
        ];
        for shape in shapes() {
            for &c in &centres {
                let angle = rng.sym_amp(3.0);
                let (u0, v0) = random_fields(&g, &mut rng, 0.1);
                let (mut u, mut v) = (u0.clone(), v0.clone());
                let n = proj.build_stencil(&g, &shape, c, angle).unwrap();
                assert!(n > 100);
                let (rho, dt) = (1000.0, 1e-6);
                let res = proj.project(Motion::Free, &mut u, &mut v, rho, dt).unwrap();
                let [dpx, dpy, dl, sp, sl] = changes(&g, c, &u0, &v0, &u, &v);
                // Scales restricted to the stencil region would be tighter: use chi-weighted ones.
                let (mut spc, mut slc) = (0.0, 0.0);
                for e in &proj.entries {
                    let val = if e.is_v {
                        v0.data[e.idx]
                    } else {
                        u0.data[e.idx]
                    };
                    spc += e.chi * val.abs();
                    slc += e.chi * val.abs() * e.rx.hypot(e.ry);
                }
                assert!(spc > 0.0 && sp >= spc && sl > 0.0);
                assert!(dpx.abs() < 1e-12 * spc, "dPx {dpx} vs {spc}");
                assert!(dpy.abs() < 1e-12 * spc, "dPy {dpy} vs {spc}");
                assert!(dl.abs() < 1e-12 * slc, "dL {dl} vs {slc}");
                let k = rho * H * H / dt;
                assert!(res.lambda_force[0].abs() < 1e-12 * k * spc);
                assert!(res.lambda_force[1].abs() < 1e-12 * k * spc);
                assert!(res.lambda_torque.abs() < 1e-12 * k * slc);
                // The field did change.
                let mut changed = 0;
                for j in 0..g.ny {
                    for i in 0..g.nx {
                        if u.at(i, j) != u0.at(i, j) {
                            changed += 1;
                        }
                    }
                }
                assert!(changed > 50);
                // Wall rows of v are untouched.
                for i in 0..g.nx {
                    assert_eq!(v.at(i, 0), 0.0);
                    assert_eq!(v.at(i, g.ny), 0.0);
                }
            }
        }
    }

    fn rigid_at(vel: [f64; 2], om: f64, rx: f64, ry: f64) -> [f64; 2] {
        [vel[0] - om * ry, vel[1] + om * rx]
    }

    #[test]
    fn rigid_field_is_unchanged_and_inside_is_rigid() {
        let g = grid();
        let mut rng = Lcg(7);
        let mut proj = RigidProjector::new();
        for shape in shapes() {
            for &cx in &[0.6 * g.lx(), 0.4 * H] {
                let c = [cx, 0.5 * g.ly()];
                let angle = rng.sym_amp(3.0);
                let vel = [0.03, -0.02];
                let om = 2.0e4; // omega R ~ 0.07 m/s
                let mut u = g.new_u();
                let mut v = g.new_v();
                for j in 0..g.ny {
                    for i in 0..g.nx {
                        let (x, y) = g.u_pos(i, j);
                        *u.at_mut(i, j) =
                            rigid_at(vel, om, min_image(x - c[0], g.lx()), y - c[1])[0];
                    }
                }
                for j in 1..g.ny {
                    for i in 0..g.nx {
                        let (x, y) = g.v_pos(i, j);
                        *v.at_mut(i, j) =
                            rigid_at(vel, om, min_image(x - c[0], g.lx()), y - c[1])[1];
                    }
                }
                let (u0, v0) = (u.clone(), v.clone());
                proj.build_stencil(&g, &shape, c, angle).unwrap();
                let res = proj
                    .project(Motion::Free, &mut u, &mut v, 1000.0, 1e-6)
                    .unwrap();
                assert!((res.velocity[0] - vel[0]).abs() < 1e-14);
                assert!((res.velocity[1] - vel[1]).abs() < 1e-14);
                assert!((res.omega - om).abs() < 1e-12 * om);
                for k in 0..u.data.len() {
                    assert!((u.data[k] - u0.data[k]).abs() < 1e-15);
                }
                for k in 0..v.data.len() {
                    assert!((v.data[k] - v0.data[k]).abs() < 1e-15);
                }

                // Random field: where chi = 1 the result is exactly rigid.
                let (mut u, mut v) = random_fields(&g, &mut rng, 0.1);
                let res = proj
                    .project(Motion::Free, &mut u, &mut v, 1000.0, 1e-6)
                    .unwrap();
                let mut full = 0;
                for e in proj.entries.iter().filter(|e| e.chi == 1.0) {
                    full += 1;
                    let want = rigid_at(res.velocity, res.omega, e.rx, e.ry);
                    let (got, w) = if e.is_v {
                        (v.data[e.idx], want[1])
                    } else {
                        (u.data[e.idx], want[0])
                    };
                    assert!((got - w).abs() <= 1e-12 * w.abs().max(1e-3), "{got} vs {w}");
                }
                assert!(full > 50);
            }
        }
    }

    #[test]
    fn horizontal_mode_holds_vy_and_conserves_the_rest() {
        let g = grid();
        let mut rng = Lcg(99);
        let mut proj = RigidProjector::new();
        let shape = Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap();
        let c = [0.2 * H, 0.5 * g.ly()];
        proj.build_stencil(&g, &shape, c, 0.3).unwrap();
        let (u0, mut v0) = random_fields(&g, &mut rng, 0.1);
        // A net downward flow so that the holding force is clearly nonzero.
        for j in 1..g.ny {
            for i in 0..g.nx {
                *v0.at_mut(i, j) -= 0.05;
            }
        }
        let (mut u, mut v) = (u0.clone(), v0.clone());
        let res = proj
            .project(Motion::Horizontal, &mut u, &mut v, 1000.0, 1e-6)
            .unwrap();
        assert_eq!(res.velocity[1], 0.0);
        let [dpx, dpy, dl, _, _] = changes(&g, c, &u0, &v0, &u, &v);
        let spc: f64 = proj.entries.iter().map(|e| e.chi * 0.1).sum();
        assert!(dpx.abs() < 1e-12 * spc);
        assert!(dl.abs() < 1e-12 * spc * 5e-6);
        assert!(dpy > 0.01 * spc, "vertical momentum is removed: {dpy}");
        assert!(res.lambda_force[1] > 0.0);
    }

    #[test]
    fn smoothed_area_converges() {
        let shape = Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap();
        let mut errs = Vec::new();
        for &refine in &[1usize, 2, 4] {
            let h = H / refine as f64;
            let g = Grid::new(96 * refine, 48 * refine, h, false);
            let mut proj = RigidProjector::new();
            let mut worst = 0.0_f64;
            for k in 0..5 {
                let c = [
                    0.5 * g.lx() + 0.137 * k as f64 * H,
                    0.5 * g.ly() + 0.291 * k as f64 * H,
                ];
                proj.build_stencil(&g, &shape, c, 0.4 * k as f64).unwrap();
                let [au, av] = proj.chi_area();
                let a = shape.area();
                worst = worst.max((au - a).abs() / a).max((av - a).abs() / a);
            }
            errs.push(worst);
        }
        assert!(errs[0] < 0.03, "{errs:?}");
        assert!(errs[2] < errs[0] && errs[2] < 0.01, "{errs:?}");
    }

    /// The lattice bounds only skip points whose indicator is certainly 0 or
    /// 1: the stencil equals the one from the exact distance at every point
    /// of the box (a non-convex polygon, an ellipse and a disk, several poses,
    /// with and without the inward shift).
    #[test]
    fn distance_bounds_leave_the_stencil_exact() {
        let g = Grid::new(96, 48, H, false);
        let shapes = [
            Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap(),
            Shape::ellipse(3.5e-6, 1.2e-6).unwrap(),
            Shape::disk(2e-6).unwrap(),
        ];
        let eps = H;
        for shape in &shapes {
            for shift in [0.0, 0.5] {
                let mut proj = RigidProjector::new();
                proj.set_indicator_shift(shift);
                for k in 0..6 {
                    let c = [
                        0.5 * g.lx() + 0.37 * k as f64 * H,
                        0.5 * g.ly() + 0.23 * k as f64 * H,
                    ];
                    let angle = 0.7 * k as f64;
                    proj.build_stencil(&g, shape, c, angle).unwrap();
                    let (cs, sn) = (angle.cos(), angle.sin());
                    let mut expected = 0;
                    for (is_v, sx, sy, j0) in [(false, 0.0, 0.5, 0), (true, 0.5, 0.0, 1)] {
                        for j in j0..g.ny as i64 {
                            for i in 0..g.nx as i64 {
                                let (rx, ry) =
                                    ((i as f64 + sx) * H - c[0], (j as f64 + sy) * H - c[1]);
                                let body = [cs * rx + sn * ry, -sn * rx + cs * ry];
                                let chi = smoothed_indicator(
                                    shape.signed_distance(body) + shift * eps,
                                    eps,
                                );
                                let got = proj
                                    .entries
                                    .iter()
                                    .find(|e| e.is_v == is_v && e.i == i && e.j == j);
                                match got {
                                    Some(e) => assert_eq!(e.chi, chi, "({i}, {j}) v {is_v}"),
                                    None => assert_eq!(chi, 0.0, "({i}, {j}) v {is_v} missing"),
                                }
                                expected += (chi > 0.0) as usize;
                            }
                        }
                    }
                    assert_eq!(proj.len(), expected);
                }
            }
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let g = grid();
        let mut proj = RigidProjector::new();
        let (mut u, mut v) = (g.new_u(), g.new_v());
        assert!(
            proj.project(Motion::Free, &mut u, &mut v, 1000.0, 1e-6)
                .is_err()
        );
        let big = Shape::ellipse(0.6 * g.lx(), 1e-6).unwrap();
        assert!(matches!(
            proj.build_stencil(&g, &big, [0.0, 0.5 * g.ly()], 0.0),
            Err(RigidError::ParticleTooLarge { .. })
        ));
        let small = Shape::disk(2e-6).unwrap();
        assert!(matches!(
            proj.build_stencil(&g, &small, [f64::NAN, 0.0], 0.0),
            Err(RigidError::NotFinite { .. })
        ));
        proj.build_stencil(&g, &small, [1e-6, 3e-6], 0.0).unwrap();
        assert!(matches!(
            proj.project(Motion::Free, &mut u, &mut v, 1000.0, 0.0),
            Err(RigidError::NotPositive { .. })
        ));
        let mut wrong = Field::zeros(g.nx, g.ny);
        assert!(matches!(
            proj.project(Motion::Free, &mut u, &mut wrong, 1000.0, 1e-6),
            Err(RigidError::FieldShape { which: "v", .. })
        ));
        let tiny = Shape::disk(0.1 * H).unwrap();
        proj.build_stencil(
            &g,
            &tiny,
            [0.5 * g.lx() + 0.5 * H, 0.5 * g.ly() + 0.5 * H],
            0.0,
        )
        .unwrap();
        assert!(matches!(
            proj.project(Motion::Free, &mut u, &mut v, 1000.0, 1e-6),
            Err(RigidError::SingularProjection { .. })
        ));
    }
}

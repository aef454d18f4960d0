//! The rigid projection of the fictitious-domain method (Patankar), and the
//! particle coupling built on it.
//!
//! After each fluid step the velocity in and near the particle is replaced,
//! with weight `chi`, by the rigid motion `U_r(x) = V + omega x (x - G)` that
//! best fits it. Let the sums run over the u points (x-component) and the v
//! points (y-component) of the particle's bounding box:
//!
//! ```text
//! minimise  E(V, omega) = sum chi |u - U_r|^2,     U_r = (V_x - omega r_y, V_y + omega r_x),
//! update    u <- u + chi (U_r - u).
//! ```
//!
//! The normal equations `dE/dV = 0`, `dE/domega = 0` say exactly that the
//! update changes neither `sum u h^2` nor `sum r x u h^2` (the first moments
//! of `chi` about `G` are kept, not assumed zero), so the total linear and
//! angular momentum of the field are conserved to rounding: the constraint force
//! `lambda = rho (u_new - u_old) / dt` has zero force and torque for a free,
//! neutrally buoyant particle. A rigid field is left unchanged, and where
//! `chi = 1` the corrected field is exactly rigid.
//!
//! The implicit viscous step runs over the whole box, so before the
//! projection the velocity inside relaxes about `sqrt(K)` cells into the
//! particle, `K = mu dt / (rho h^2)`: the body is smeared by
//! `O(sqrt(mu dt / rho))` and the projected field is not divergence-free at
//! the body's edge. That is why particle runs with this coupling keep `K`
//! small (see `setup`).

use super::{Coupling, CouplingError, StepContext};
use crate::fluid::FluidState;
use crate::grid::{Field, Grid};
use crate::linalg::solve_spd;
use crate::rigid::shape::DistanceBounds;
use crate::rigid::{Motion, Particle, RigidError, Shape, finite};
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

    /// Rigid fit `(a_x, a_y, b)` of the values `val(e)` at the stencil
    /// (`b` in units of the values per metre; `a_y = 0` in horizontal mode):
    /// the least-squares fit minimising `sum chi |val - (a + b e_z x r)|^2`,
    /// from the normal equations with the chi-moments as matrix. `None`
    /// when singular.
    fn rigid_fit(&self, motion: Motion, val: impl Fn(&Entry) -> f64) -> Option<(f64, f64, f64)> {
        // Moments of chi and of the values; offsets in units of h to keep the system O(1).
        let inv_h = 1.0 / self.h;
        let (mut su, mut suy, mut suyy, mut pu) = (0.0, 0.0, 0.0, 0.0);
        let (mut sv, mut svx, mut svxx, mut pv) = (0.0, 0.0, 0.0, 0.0);
        let mut lz = 0.0;
        for e in &self.entries {
            let value = e.chi * val(e);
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
        let r_out = shape.bounding_radius() + eps;
        let r_out2 = r_out * r_out;
        let r_in = shape.inner_radius() - eps;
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
                            Some((lo, _)) if lo >= eps => 0.0,
                            Some((_, hi)) if hi <= -eps => 1.0,
                            _ => smoothed_indicator(shape.signed_distance(body), eps),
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
    /// the reported constraint force.
    pub fn project(
        &mut self,
        motion: Motion,
        u: &mut Field,
        v: &mut Field,
        rho: f64,
        dt: f64,
    ) -> Result<ProjectionResult, RigidError> {
        self.check_fields(u, v)?;
        let points = self.entries.len();
        let (vx, vy, omega) = self
            .rigid_fit(
                motion,
                |e| {
                    if e.is_v { v.data[e.idx] } else { u.data[e.idx] }
                },
            )
            .ok_or(RigidError::SingularProjection { points })?;
        let (mut dpx, mut dpy, mut dl) = (0.0, 0.0, 0.0);
        for e in &self.entries {
            if e.is_v {
                let val = &mut v.data[e.idx];
                let miss = vy + omega * e.rx - *val;
                let du = e.chi * miss;
                *val += du;
                dpy += du;
                dl += e.rx * du;
            } else {
                let val = &mut u.data[e.idx];
                let miss = vx - omega * e.ry - *val;
                let du = e.chi * miss;
                *val += du;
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

/// The particle coupling by rigid projection: the fluid step sees nothing of
/// the particle; after it, [`RigidProjector::project`] makes the velocity
/// rigid on the particle's smoothed indicator, Newton's law gives the
/// hydrodynamic force ([`Particle::take_motion`]), the wall repulsion acts
/// on the particle and the fluid inside, and the particle moves.
#[derive(Debug, Clone, Default)]
pub struct ProjectionCoupling {
    projector: RigidProjector,
    /// Pose `(centre, angle)` the stencil was last built at.
    pose: Option<([f64; 2], f64)>,
}

impl ProjectionCoupling {
    /// A coupling whose stencil is built at the first step.
    pub fn new() -> Self {
        Self::default()
    }

    /// The projector (its stencil is at the particle's last constrained pose).
    pub fn projector(&self) -> &RigidProjector {
        &self.projector
    }

    /// Project the velocity `u`, `v` (in place) onto the particle's rigid
    /// motion after a fluid step of `dt` (s), fluid density `rho`
    /// (kg/m^3); hand the motion and the constraint force's integrals to the
    /// particle; then, free and with walls, apply the wall repulsion and pass
    /// the velocity change to the fluid inside (weight `chi`). Ghost cells
    /// are not refilled.
    pub fn constrain(
        &mut self,
        p: &mut Particle,
        grid: &Grid,
        u: &mut Field,
        v: &mut Field,
        rho: f64,
        dt: f64,
    ) -> Result<ProjectionResult, RigidError> {
        let pose = (p.center, p.angle);
        if self.pose != Some(pose) {
            self.projector
                .build_stencil(grid, &p.shape, p.center, p.angle)?;
            self.pose = Some(pose);
        }
        let res = self.projector.project(p.motion, u, v, rho, dt)?;
        p.take_motion(
            res.velocity,
            res.omega,
            (res.lambda_force, res.lambda_torque),
            rho,
            dt,
        );
        let dvy = p.apply_wall_repulsion(grid, rho, dt);
        if dvy != 0.0 {
            self.projector.add_rigid_velocity(u, v, [0.0, dvy], 0.0)?;
        }
        Ok(res)
    }
}

impl Coupling<Particle> for ProjectionCoupling {
    fn finish(
        &mut self,
        p: &mut Particle,
        cx: &StepContext<'_>,
        state: &mut FluidState,
    ) -> Result<(), CouplingError> {
        self.constrain(p, cx.grid, &mut state.u, &mut state.v, cx.rho, cx.dt)?;
        p.advance(cx.grid, cx.dt);
        Ok(())
    }
}

#[cfg(test)]
#[path = "projection_tests.rs"]
mod tests;

//! The rigid particle: state, force report, motion update and wall repulsion.
//!
//! One time step of the coupled scheme, as the driver should call it:
//!
//! 1. fluid step on the whole box (the particle region is fluid too);
//! 2. [`Particle::constrain`]: rigid projection of the new velocity (gives
//!    `V^{n+1}`, `omega^{n+1}`, the hydrodynamic force and torque; with the
//!    multiplier, `f_lambda += rho du / dt`), then the
//!    wall repulsion as a velocity change of the particle and of the fluid inside;
//! 3. [`Particle::advance`]: move the centre and the angle with the
//!    trapezoidal rule `G^{n+1} = G^n + dt (V^n + V^{n+1}) / 2` (second order).

use super::constraint::{ProjectionResult, RigidProjector};
use super::{RigidError, Shape, finite, positive};
use crate::grid::{Field, Grid};

/// How the particle may move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Motion {
    /// Free, neutrally buoyant: translation in x and y, rotation.
    #[default]
    Free,
    /// Held at its height: `V_y = 0` (the centre height never changes), free
    /// to translate in x and to rotate; the holding force is reported.
    Horizontal,
}

/// How the particle is coupled to the fluid.
///
/// Both end each step with the rigid projection `u <- u + chi (U_r - u)`
/// ([`RigidProjector::project`]). They differ in what the fluid step sees:
///
/// * [`Coupling::Projection`]: nothing. The implicit viscous step runs over
///   the whole box, so the velocity inside relaxes about
///   `sqrt(K)` cells into the particle, `K = mu dt / (rho h^2)`, before the
///   projection restores it: the body is smeared by `O(sqrt(mu dt / rho))`
///   (an ellipse, `b = 4 h`, tumbles with `T/T_J = 0.937` at `K = 8`).
/// * [`Coupling::Multiplier`] (default): a time-lagged distributed Lagrange
///   multiplier. A force density `f_lambda` (N/m^3, on the u and v points with
///   `chi > 0`) is carried from step to step with the particle's rigid motion
///   ([`RigidProjector::rebuild_transported`]: pulled back, rotated, net force
///   and torque removed) and added to the fluid step's body force; after the
///   step the projection's increment `du = chi (U_r - u)` updates it,
///
///   ```text
///   f_lambda <- f_lambda + rho du / dt.
///   ```
///
///   This is an integral controller on the constraint `u = U_r` on the
///   support of `chi`: its fixed point (`du = 0`) is a fluid step that
///   itself yields a rigid field there, the Glowinski saddle point, so in
///   quasi-steady motion the smearing disappears. For a localised force the
///   step's response is `(dt / rho) / (1 + K lambda_h)` (`lambda_h >= 0` the
///   mode's eigenvalue of `-h^2 lap`, before the divergence projection, which
///   only removes gradients): with `chi <= 1` each mode's error is multiplied
///   by `1 - chi / (1 + K lambda_h)` in `[0, 1)` per step, a monotone
///   convergence at any `K` (high-frequency modes converge slowly, but their
///   effect on the velocity is equally small; gradient fields are invisible to
///   the fluid and are neither corrected nor amplified).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Coupling {
    /// The rigid projection alone (the memoryless scheme; default). At large
    /// `K = mu dt / (rho h^2)` the viscous step smears the body over about
    /// sqrt(K) cells.
    #[default]
    Projection,
    /// Projection plus the carried multiplier `f_lambda` (experimental: exact
    /// Jeffery periods at large K, but it locks a particle on the centreline
    /// of the paper's Poiseuille flow, unlike the paper and the projection).
    Multiplier,
}

/// Short-range wall repulsion (Glowinski, Pan, Hesla, Joseph & Périaux 1999 style).
///
/// With `d` the smallest distance from the particle's boundary to a wall
/// (exact, from the support function of the rotated shape), the wall pushes
/// the particle away along the wall normal with
///
/// ```text
/// F(d) = stiffness ((range - d) / range)^2   for d < range,   0 otherwise   (N/m per unit depth),
/// ```
///
/// applied as a velocity change `dV_y = F dt / M` after the projection (and
/// to the fluid inside the particle with weight `chi`, so that the next
/// projection sees it). A kinematic safeguard follows: the wall-normal
/// velocity of the boundary point nearest each wall is limited so that the
/// trapezoidal position update closes at most half of `d - floor` in one
/// step, `floor = SAFEGUARD_FLOOR * range` (5% of the range), so nothing
/// (however large the push or the time step) can carry the particle through
/// a wall: the gap tends to the floor at worst (up to the linearisation of
/// the rotation over one step).
///
/// Default parameters ([`WallRepulsion::for_grid`]): `range = 2 h` and
/// `stiffness = 5e-3 N/m`. At the paper's scales (`u_max = 0.075 m/s`,
/// `mu = 1.2e-3 Pa s`, `rho = 1000 kg/m^3`, `h = 1.5625e-7 m`, long axis
/// ~7 um, area ~1.6e-11 m^2 so `M ~ 1.6e-8 kg/m`) the viscous force scale is
/// `mu u_max = 9e-5 N/m` and even a confined body dragged at the full `u_max`
/// feels at most `O(10-50) mu u_max ~ 1e-3 - 4.5e-3 N/m`; the wall-normal
/// (lift) push is far smaller. So `F(0) = 5e-3 N/m ~ 55 mu u_max` wins before
/// contact. It stays explicit-stable at `dt = 1e-6 s`: the largest spring
/// constant `2 stiffness / range = 3.2e4 N/m^2` gives `omega_n dt ~ 1.4 < 2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallRepulsion {
    /// Range below which the wall pushes (m).
    pub range: f64,
    /// Force at contact, `F(0)` (N/m, per unit depth).
    pub stiffness: f64,
}

impl WallRepulsion {
    /// Default stiffness `F(0)` (N/m); see the type's documentation.
    pub const DEFAULT_STIFFNESS: f64 = 5e-3;

    /// Fraction of the range below which the kinematic safeguard lets no gap close.
    pub const SAFEGUARD_FLOOR: f64 = 0.05;

    /// A repulsion of the given `range` (m) and `stiffness` (N/m), both positive and finite.
    pub fn new(range: f64, stiffness: f64) -> Result<Self, RigidError> {
        Ok(Self {
            range: positive("wall repulsion range", range)?,
            stiffness: positive("wall repulsion stiffness", stiffness)?,
        })
    }

    /// The default for a grid: `range = 2 h`, `stiffness = 5e-3 N/m`.
    pub fn for_grid(grid: &Grid) -> Self {
        Self {
            range: 2.0 * grid.h,
            stiffness: Self::DEFAULT_STIFFNESS,
        }
    }

    /// Repulsive force `F(d) = stiffness ((range - d)/range)^2` for `d < range`, else 0 (N/m).
    pub fn force(&self, d: f64) -> f64 {
        if d >= self.range {
            0.0
        } else {
            let q = (self.range - d) / self.range;
            self.stiffness * q * q
        }
    }
}

/// A rigid, neutrally buoyant particle (SI units, per unit depth).
#[derive(Debug, Clone)]
pub struct Particle {
    /// Body-frame shape.
    pub shape: Shape,
    /// Centre of mass (m), x wrapped into `[0, Lx)` (and y into `[0, Ly)` when periodic in y).
    pub center: [f64; 2],
    /// Unwrapped x of the centre (m), for the history.
    pub x_unwrapped: f64,
    /// Angle of the body x axis from the world x axis (rad, counter-clockwise,
    /// unwrapped: a tumbling particle's angle keeps growing).
    pub angle: f64,
    /// Translational velocity `V` (m/s).
    pub velocity: [f64; 2],
    /// Angular velocity `omega` (rad/s).
    pub omega: f64,
    /// Free or held at its height.
    pub motion: Motion,
    /// Hydrodynamic force of the last [`Particle::constrain`] (N/m): `M (V^{n+1} - V^n)/dt - F_hold`.
    pub force: [f64; 2],
    /// Hydrodynamic torque of the last [`Particle::constrain`] (N): `I (omega^{n+1} - omega^n)/dt - T_hold`.
    pub torque: f64,
    /// Holding force `sum lambda h^2` of the last step (N/m): the
    /// projection's plus, with [`Coupling::Multiplier`], the carried
    /// multiplier's that the fluid step saw. Zero to rounding when free, the
    /// force keeping the height in horizontal mode.
    pub holding_force: [f64; 2],
    /// Holding torque `sum r x lambda h^2` of the last projection (N).
    pub holding_torque: f64,
    /// Effective wall force of the last step, `M dV_y / dt` (N/m), the
    /// kinematic safeguard included.
    pub wall_force: [f64; 2],
    /// Wall repulsion parameters.
    pub repulsion: WallRepulsion,
    /// Coupling to the fluid (change it with [`Particle::set_coupling`]).
    coupling: Coupling,
    /// Net force and torque of the multiplier added to the current step's
    /// fluid force by [`Particle::add_multiplier_force`], if it was.
    applied: Option<([f64; 2], f64)>,
    /// Pose `(centre, angle)` the projector's stencil was last built at.
    stencil_pose: Option<([f64; 2], f64)>,
    /// Velocity and angular velocity at the last position update (`V^n`, `omega^n`).
    last_velocity: [f64; 2],
    last_omega: f64,
    projector: RigidProjector,
}

impl Particle {
    /// A particle at rest with centre `center` (m) and angle `angle` (rad) in
    /// the box of `grid`, with the default wall repulsion
    /// ([`WallRepulsion::for_grid`]). The centre x is wrapped into `[0, Lx)`.
    /// Fails on non-finite input, or (with walls) when the outline is closer
    /// than the repulsion range to a wall ([`Particle::fits_in_channel`]).
    pub fn new(
        shape: Shape,
        center: [f64; 2],
        angle: f64,
        motion: Motion,
        grid: &Grid,
    ) -> Result<Self, RigidError> {
        finite("particle centre x", center[0])?;
        finite("particle centre y", center[1])?;
        finite("particle angle", angle)?;
        let mut c = center;
        c[0] = wrap(c[0], grid.lx());
        if grid.periodic_y {
            c[1] = wrap(c[1], grid.ly());
        }
        let p = Self {
            shape,
            center: c,
            x_unwrapped: center[0],
            angle,
            velocity: [0.0; 2],
            omega: 0.0,
            motion,
            force: [0.0; 2],
            torque: 0.0,
            holding_force: [0.0; 2],
            holding_torque: 0.0,
            wall_force: [0.0; 2],
            repulsion: WallRepulsion::for_grid(grid),
            last_velocity: [0.0; 2],
            last_omega: 0.0,
            coupling: Coupling::default(),
            applied: None,
            stencil_pose: None,
            projector: RigidProjector::new(),
        };
        let mut p = p;
        p.projector.set_memory(p.coupling == Coupling::Multiplier);
        p.fits_in_channel(grid)?;
        Ok(p)
    }

    /// The coupling to the fluid.
    pub fn coupling(&self) -> Coupling {
        self.coupling
    }

    /// Choose the coupling; the carried multiplier restarts from zero.
    pub fn set_coupling(&mut self, coupling: Coupling) {
        self.coupling = coupling;
        self.projector.set_memory(coupling == Coupling::Multiplier);
        self.stencil_pose = None;
    }

    /// Override the indicator's inward shift (units of `h`; default
    /// [`RigidProjector::MEMORY_SHIFT`] with the multiplier, 0 without), for
    /// studies; call after [`Particle::set_coupling`].
    pub fn set_full_gain(&mut self, on: bool) {
        self.projector.full_gain = on;
    }

    /// Override the indicator's inward shift.
    pub fn set_indicator_shift(&mut self, shift: f64) {
        self.projector.set_indicator_shift(shift);
        self.stencil_pose = None;
    }

    /// Builder form of [`Particle::set_coupling`].
    pub fn with_coupling(mut self, coupling: Coupling) -> Self {
        self.set_coupling(coupling);
        self
    }

    /// Rebuild the stencil at the current pose, unless it is already there;
    /// with [`Coupling::Multiplier`] the multiplier is carried along
    /// ([`RigidProjector::rebuild_transported`]).
    fn sync_stencil(&mut self, grid: &Grid) -> Result<(), RigidError> {
        let pose = (self.center, self.angle);
        if self.stencil_pose == Some(pose) {
            return Ok(());
        }
        self.projector.rebuild_transported(
            grid,
            &self.shape,
            self.motion,
            self.center,
            self.angle,
        )?;
        self.stencil_pose = Some(pose);
        Ok(())
    }

    /// Before the fluid step: bring the stencil (and, with
    /// [`Coupling::Multiplier`], the carried multiplier `f_lambda`) to the
    /// current pose and add `f_lambda` (N/m^3) into the body-force fields
    /// `fu`, `fv` (u and v points of `grid`). Adds nothing with
    /// [`Coupling::Projection`]. Returns whether anything was added.
    pub fn add_multiplier_force(
        &mut self,
        grid: &Grid,
        fu: &mut Field,
        fv: &mut Field,
    ) -> Result<bool, RigidError> {
        if self.coupling != Coupling::Multiplier {
            return Ok(false);
        }
        self.sync_stencil(grid)?;
        self.projector.add_multiplier_force(fu, fv)?;
        let (f, t, _) = self.projector.multiplier_totals();
        self.applied = Some((f, t));
        Ok(true)
    }

    /// Net force (N/m), torque about the centre (N) and size `sum |f| h^2`
    /// (N/m) of the carried multiplier, see [`RigidProjector::multiplier_totals`].
    pub fn multiplier_totals(&self) -> ([f64; 2], f64, f64) {
        self.projector.multiplier_totals()
    }

    /// Replace the wall repulsion parameters.
    pub fn with_repulsion(mut self, repulsion: WallRepulsion) -> Self {
        self.repulsion = repulsion;
        self
    }

    /// Set the velocity (m/s) and angular velocity (rad/s), also as the
    /// start-of-step values of the next position update.
    pub fn set_velocity(&mut self, velocity: [f64; 2], omega: f64) -> Result<(), RigidError> {
        finite("particle velocity x", velocity[0])?;
        finite("particle velocity y", velocity[1])?;
        finite("particle angular velocity", omega)?;
        let vy = if self.motion == Motion::Horizontal {
            0.0
        } else {
            velocity[1]
        };
        self.velocity = [velocity[0], vy];
        self.omega = omega;
        self.last_velocity = self.velocity;
        self.last_omega = omega;
        Ok(())
    }

    /// Mass per unit depth `M = rho A` (kg/m), `rho` in kg/m^3 (neutrally buoyant).
    pub fn mass(&self, rho: f64) -> f64 {
        rho * self.shape.area()
    }

    /// Moment of inertia per unit depth about the centre, `I = rho J` (kg m).
    pub fn moment_of_inertia(&self, rho: f64) -> f64 {
        rho * self.shape.polar_moment()
    }

    /// Body-frame point `p` (m) to world coordinates (m), not wrapped.
    pub fn to_world(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.angle.sin_cos();
        [
            self.center[0] + c * p[0] - s * p[1],
            self.center[1] + s * p[0] + c * p[1],
        ]
    }

    /// `n` outline points in world coordinates (m), not wrapped in x (they
    /// may lie outside `[0, Lx)` when the particle straddles the seam).
    pub fn outline_world(&self, n: usize) -> Vec<[f64; 2]> {
        self.shape
            .outline(n)
            .into_iter()
            .map(|p| self.to_world(p))
            .collect()
    }

    /// Signed distance (m) from the world point `p` to the particle's
    /// boundary (negative inside), with the minimum-image x offset.
    pub fn signed_distance_world(&self, grid: &Grid, p: [f64; 2]) -> f64 {
        let rx = min_image(p[0] - self.center[0], grid.lx());
        let ry = if grid.periodic_y {
            min_image(p[1] - self.center[1], grid.ly())
        } else {
            p[1] - self.center[1]
        };
        let (s, c) = self.angle.sin_cos();
        self.shape
            .signed_distance([c * rx + s * ry, -s * rx + c * ry])
    }

    /// Offsets (world frame, m) of the boundary points nearest the bottom
    /// and the top wall, and their distances to them (m): `([r_bottom, r_top], [d_bottom, d_top])`.
    fn wall_contact(&self, grid: &Grid) -> ([[f64; 2]; 2], [f64; 2]) {
        let (s, c) = self.angle.sin_cos();
        let rot = |p: [f64; 2]| [c * p[0] - s * p[1], s * p[0] + c * p[1]];
        // Body-frame directions of world -e_y and +e_y: R^T (0, -1) = (-s, -c).
        let pb = rot(self.shape.support_point([-s, -c]));
        let pt = rot(self.shape.support_point([s, c]));
        let db = self.center[1] + pb[1];
        let dt = grid.ly() - (self.center[1] + pt[1]);
        ([pb, pt], [db, dt])
    }

    /// Distances (m) from the outline to the bottom and top walls,
    /// `[d_bottom, d_top]`; `None` when the grid is periodic in y (no walls).
    pub fn wall_gaps(&self, grid: &Grid) -> Option<[f64; 2]> {
        if grid.periodic_y {
            None
        } else {
            Some(self.wall_contact(grid).1)
        }
    }

    /// Check that the outline keeps at least the repulsion range from both
    /// walls; the error gives the clearance found and the one needed.
    pub fn fits_in_channel(&self, grid: &Grid) -> Result<(), RigidError> {
        if let Some([db, dt]) = self.wall_gaps(grid) {
            let clearance = db.min(dt);
            if clearance.is_nan() || clearance < self.repulsion.range {
                return Err(RigidError::DoesNotFit {
                    clearance,
                    needed: self.repulsion.range,
                });
            }
        }
        Ok(())
    }

    /// Rigid projection of the fluid velocity `u`, `v` (in place), after a
    /// fluid step of `dt` (s), fluid density `rho` (kg/m^3).
    ///
    /// Sets `velocity`, `omega` (`V^{n+1}`, `omega^{n+1}`), the holding
    /// force and torque (the multiplier's integrals), and the hydrodynamic
    /// force and torque from Newton's law for the neutrally buoyant particle,
    /// `M = rho A`, `I = rho J`:
    ///
    /// ```text
    /// F = M (V^{n+1} - V^n) / dt - F_hold,     T = I (omega^{n+1} - omega^n) / dt - T_hold
    /// ```
    ///
    /// (the holding terms vanish to rounding for a free particle; in
    /// horizontal mode `F_y = -F_hold,y`). Then, free and with walls, applies
    /// [`Particle::apply_wall_repulsion`] and passes the velocity change to
    /// the fluid inside (weight `chi`). Ghost cells are not refilled.
    pub fn constrain(
        &mut self,
        grid: &Grid,
        u: &mut Field,
        v: &mut Field,
        rho: f64,
        dt: f64,
    ) -> Result<ProjectionResult, RigidError> {
        positive("fluid density rho", rho)?;
        positive("time step dt", dt)?;
        self.sync_stencil(grid)?;
        let res = self.projector.project(self.motion, u, v, rho, dt)?;
        let m = self.mass(rho);
        let i = self.moment_of_inertia(rho);
        // The carried multiplier acted on the fluid in this step too.
        let (cf, ct) = self.applied.take().unwrap_or(([0.0; 2], 0.0));
        self.holding_force = [res.lambda_force[0] + cf[0], res.lambda_force[1] + cf[1]];
        self.holding_torque = res.lambda_torque + ct;
        for k in 0..2 {
            self.force[k] = m * (res.velocity[k] - self.velocity[k]) / dt - self.holding_force[k];
        }
        self.torque = i * (res.omega - self.omega) / dt - self.holding_torque;
        self.velocity = res.velocity;
        self.omega = res.omega;
        let dvy = self.apply_wall_repulsion(grid, rho, dt)?;
        if dvy != 0.0 {
            self.projector.add_rigid_velocity(u, v, [0.0, dvy], 0.0)?;
        }
        Ok(res)
    }

    /// Wall repulsion on the particle's velocity only (see [`WallRepulsion`]):
    /// `V_y += F dt / M`, then the kinematic safeguard. Returns the total
    /// change of `V_y` (m/s) and records `wall_force = M dV_y / dt`. Does
    /// nothing in horizontal mode or without walls.
    /// [`Particle::constrain`] calls it and passes the change to the fluid.
    pub fn apply_wall_repulsion(
        &mut self,
        grid: &Grid,
        rho: f64,
        dt: f64,
    ) -> Result<f64, RigidError> {
        positive("fluid density rho", rho)?;
        positive("time step dt", dt)?;
        self.wall_force = [0.0; 2];
        if grid.periodic_y || self.motion == Motion::Horizontal {
            return Ok(0.0);
        }
        let m = self.mass(rho);
        let ([rb, rt], [db, dtop]) = self.wall_contact(grid);
        let v0 = self.velocity[1];
        let f = self.repulsion.force(db) - self.repulsion.force(dtop);
        self.velocity[1] += f * dt / m;
        // Safeguard: with w the wall-normal velocity of the nearest boundary
        // point, the trapezoidal update moves it by dt (w^n + w^{n+1}) / 2;
        // allow at most half of the gap above the floor to close.
        let floor = WallRepulsion::SAFEGUARD_FLOOR * self.repulsion.range;
        let wb_last = self.last_velocity[1] + self.last_omega * rb[0];
        let wb = self.velocity[1] + self.omega * rb[0];
        let wb_min = -(db - floor).max(0.0) / dt - wb_last;
        if wb < wb_min {
            self.velocity[1] += wb_min - wb;
        }
        let wt_last = self.last_velocity[1] + self.last_omega * rt[0];
        let wt = self.velocity[1] + self.omega * rt[0];
        let wt_max = (dtop - floor).max(0.0) / dt - wt_last;
        if wt > wt_max {
            self.velocity[1] -= wt - wt_max;
        }
        let dv = self.velocity[1] - v0;
        self.wall_force = [0.0, m * dv / dt];
        Ok(dv)
    }

    /// Move the particle over `dt` (s): trapezoidal rule
    /// `dG/dt = V`, `dtheta/dt = omega`, i.e.
    /// `G^{n+1} = G^n + dt (V^n + V^{n+1}) / 2`, `theta^{n+1} = theta^n + dt (omega^n + omega^{n+1}) / 2`,
    /// with `V^n` the velocity at the previous call and `V^{n+1}` the current
    /// one. In horizontal mode `G_y` never changes. The centre x is wrapped
    /// into `[0, Lx)`, `x_unwrapped` and `angle` are not wrapped.
    pub fn advance(&mut self, grid: &Grid, dt: f64) -> Result<(), RigidError> {
        positive("time step dt", dt)?;
        let dx = 0.5 * dt * (self.last_velocity[0] + self.velocity[0]);
        self.x_unwrapped += dx;
        self.center[0] = wrap(self.center[0] + dx, grid.lx());
        if self.motion == Motion::Free {
            let dy = 0.5 * dt * (self.last_velocity[1] + self.velocity[1]);
            self.center[1] += dy;
            if grid.periodic_y {
                self.center[1] = wrap(self.center[1], grid.ly());
            }
        }
        self.angle += 0.5 * dt * (self.last_omega + self.omega);
        self.last_velocity = self.velocity;
        self.last_omega = self.omega;
        Ok(())
    }
}

/// `x` wrapped into `[0, l)`.
fn wrap(x: f64, l: f64) -> f64 {
    let w = x.rem_euclid(l);
    if w >= l { 0.0 } else { w }
}

/// Minimum-image offset: `d` shifted by a multiple of `l` into `[-l/2, l/2)`.
fn min_image(d: f64, l: f64) -> f64 {
    d - l * (d / l + 0.5).floor()
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1.5625e-7;
    const RHO: f64 = 1000.0;
    const DT: f64 = 1e-6;

    use crate::testutil::Lcg;

    fn grid() -> Grid {
        Grid::new(96, 48, H, false)
    }

    fn cell() -> Shape {
        Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap()
    }

    fn lowest_outline_y(p: &Particle) -> f64 {
        p.outline_world(720)
            .iter()
            .fold(f64::INFINITY, |m, q| m.min(q[1]))
    }

    /// Each step, impose a uniform downward fluid velocity `-vdown` (and a
    /// shear in x), then constrain and advance.
    fn push_down(p: &mut Particle, g: &Grid, vdown: f64, steps: usize) -> f64 {
        let (mut u, mut v) = (g.new_u(), g.new_v());
        let mut min_gap = f64::INFINITY;
        for _ in 0..steps {
            for j in 0..g.ny {
                for i in 0..g.nx {
                    *u.at_mut(i, j) = 0.02;
                }
            }
            for j in 1..g.ny {
                for i in 0..g.nx {
                    *v.at_mut(i, j) = -vdown;
                }
            }
            p.constrain(g, &mut u, &mut v, RHO, DT).unwrap();
            p.advance(g, DT).unwrap();
            let gap = p.wall_gaps(g).unwrap()[0];
            assert!(gap > 0.0, "gap {gap}");
            assert!(lowest_outline_y(p) >= 0.0);
            min_gap = min_gap.min(gap);
        }
        min_gap
    }

    #[test]
    fn wall_repulsion_stops_a_pushed_particle() {
        let g = grid();
        let s = cell();
        let b = s.support([0.0, -1.0]);
        let mut p = Particle::new(s, [0.5 * g.lx(), b + 3.0 * H], 0.0, Motion::Free, &g).unwrap();
        let min_gap = push_down(&mut p, &g, 0.05, 2000);
        // The soft force alone holds it: equilibrium at ((r - d)/r)^2 = 0.05 M / (F0 dt), d ~ 0.6 r.
        assert!(min_gap > 0.4 * p.repulsion.range, "{min_gap}");
        assert!(p.wall_force[1] > 0.0);
        // Tilted, with the repulsion made negligible: the safeguard still holds it off the wall.
        let s = cell();
        let tilt: f64 = 0.5;
        let lo = s.support([-tilt.sin(), -tilt.cos()]);
        let mut p = Particle::new(s, [0.1 * H, lo + 2.5 * H], tilt, Motion::Free, &g)
            .unwrap()
            .with_repulsion(WallRepulsion::new(2.0 * H, 1e-12).unwrap());
        let min_gap = push_down(&mut p, &g, 0.05, 2000);
        let floor = WallRepulsion::SAFEGUARD_FLOOR * p.repulsion.range;
        assert!(
            min_gap > 0.99 * floor && min_gap < 1.01 * floor,
            "{min_gap}"
        );
    }

    #[test]
    fn top_wall_repels_too() {
        let g = grid();
        let s = cell();
        let b = s.support([0.0, 1.0]);
        let mut p = Particle::new(
            s,
            [0.3 * g.lx(), g.ly() - b - 2.5 * H],
            0.0,
            Motion::Free,
            &g,
        )
        .unwrap();
        let (mut u, mut v) = (g.new_u(), g.new_v());
        for _ in 0..1000 {
            for j in 1..g.ny {
                for i in 0..g.nx {
                    *v.at_mut(i, j) = 0.05;
                }
            }
            p.constrain(&g, &mut u, &mut v, RHO, DT).unwrap();
            p.advance(&g, DT).unwrap();
            let top = p.wall_gaps(&g).unwrap()[1];
            assert!(top > 0.3 * p.repulsion.range, "{top}");
        }
        assert!(p.wall_force[1] < 0.0);
    }

    #[test]
    fn horizontal_mode_keeps_the_height() {
        let g = grid();
        let mut rng = Lcg(3);
        let y0 = 0.43 * g.ly();
        let mut p = Particle::new(cell(), [0.9 * g.lx(), y0], 0.2, Motion::Horizontal, &g).unwrap();
        let (mut u, mut v) = (g.new_u(), g.new_v());
        for _ in 0..300 {
            for j in 0..g.ny {
                for i in 0..g.nx {
                    *u.at_mut(i, j) = 0.05 + rng.sym_amp(0.02);
                }
            }
            for j in 1..g.ny {
                for i in 0..g.nx {
                    *v.at_mut(i, j) = -0.03 + rng.sym_amp(0.02);
                }
            }
            let res = p.constrain(&g, &mut u, &mut v, RHO, DT).unwrap();
            assert_eq!(res.velocity[1], 0.0);
            assert_eq!(p.velocity[1], 0.0);
            p.advance(&g, DT).unwrap();
            assert_eq!(p.center[1], y0);
            // Holding force balances the downward push: F_y = -F_hold,y.
            assert!(p.holding_force[1] > 0.0);
            assert_eq!(p.force[1], -p.holding_force[1]);
        }
        // It moved along x across the seam; x_unwrapped keeps going.
        assert!(p.x_unwrapped > g.lx());
        assert!(p.center[0] >= 0.0 && p.center[0] < g.lx());
        assert!((p.x_unwrapped.rem_euclid(g.lx()) - p.center[0]).abs() < 1e-12);
    }

    #[test]
    fn tumbling_angle_is_unwrapped_and_motion_is_second_order() {
        let g = Grid::new(96, 96, H, true);
        let mut p = Particle::new(
            Shape::disk(2e-6).unwrap(),
            [0.5 * g.lx(), 0.5 * g.ly()],
            0.0,
            Motion::Free,
            &g,
        )
        .unwrap();
        let om = 1.0e5;
        p.set_velocity([0.0, 0.0], om).unwrap();
        for _ in 0..100 {
            p.advance(&g, DT).unwrap();
        }
        assert!((p.angle - 100.0 * DT * om).abs() < 1e-12);
        assert!(p.angle > 2.0 * std::f64::consts::PI);
        // Linearly varying velocity: the trapezoidal rule is exact.
        let mut q = Particle::new(
            Shape::disk(2e-6).unwrap(),
            [0.5 * g.lx(), 0.5 * g.ly()],
            0.0,
            Motion::Free,
            &g,
        )
        .unwrap();
        let y0 = q.center[1];
        let acc = 1.0e3; // m/s^2
        for n in 1..=50 {
            q.velocity = [0.0, acc * n as f64 * DT];
            q.advance(&g, DT).unwrap();
        }
        let t = 50.0 * DT;
        assert!((q.center[1] - y0 - 0.5 * acc * t * t).abs() < 1e-18);
    }

    #[test]
    fn free_particle_force_is_newtons_law() {
        let g = grid();
        let mut p =
            Particle::new(cell(), [0.5 * g.lx(), 0.5 * g.ly()], 0.7, Motion::Free, &g).unwrap();
        let (mut u, mut v) = (g.new_u(), g.new_v());
        for j in 0..g.ny {
            for i in 0..g.nx {
                *u.at_mut(i, j) = 0.01;
            }
        }
        p.constrain(&g, &mut u, &mut v, RHO, DT).unwrap();
        assert!((p.velocity[0] - 0.01).abs() < 1e-15);
        let m = p.mass(RHO);
        assert!((p.force[0] - m * 0.01 / DT).abs() < 1e-9 * m * 0.01 / DT);
        assert!(p.holding_force[0].abs() < 1e-12 * m * 0.01 / DT);
        assert!(p.torque.abs() < 1e-9 * m * 0.01 / DT * 1e-6);
        assert!((p.moment_of_inertia(RHO) - RHO * p.shape.polar_moment()).abs() == 0.0);
    }

    #[test]
    fn fits_in_channel_reports_clearance() {
        let g = grid();
        let s = cell();
        let b = s.support([0.0, -1.0]);
        let err = Particle::new(s, [0.5 * g.lx(), b + 1.0 * H], 0.0, Motion::Free, &g).unwrap_err();
        match err {
            RigidError::DoesNotFit { clearance, needed } => {
                assert!((clearance - H).abs() < 1e-18);
                assert!((needed - 2.0 * H).abs() < 1e-18);
            }
            e => panic!("wrong error {e}"),
        }
        assert!(Particle::new(cell(), [f64::INFINITY, 1e-6], 0.0, Motion::Free, &g).is_err());
        // Periodic in y: no walls, always fits.
        let gp = Grid::new(96, 48, H, true);
        assert!(Particle::new(cell(), [0.0, 0.0], 0.0, Motion::Free, &gp).is_ok());
        assert!(WallRepulsion::new(-1.0, 1.0).is_err());
    }

    #[test]
    fn signed_distance_world_uses_minimum_image() {
        let g = grid();
        let p = Particle::new(
            Shape::disk(1e-6).unwrap(),
            [0.2 * H, 0.5 * g.ly()],
            0.0,
            Motion::Free,
            &g,
        )
        .unwrap();
        let d = p.signed_distance_world(&g, [g.lx() - 0.8 * H, 0.5 * g.ly()]);
        assert!((d - (H - 1e-6)).abs() < 1e-18, "{d}");
    }
}

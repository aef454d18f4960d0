//! The rigid particle: state, motion modes, Newton's law for its
//! hydrodynamic force, the motion update and the wall repulsion.
//!
//! One time step, as a coupling scheme (see `coupling`) drives it:
//!
//! 1. fluid step on the whole box (the particle region is fluid too);
//! 2. the coupling finds the rigid motion `V^{n+1}`, `omega^{n+1}` and the
//!    constraint force's net force and torque, and hands them to
//!    [`Particle::take_motion`] (Newton's law gives the hydrodynamic force);
//!    [`Particle::apply_wall_repulsion`] changes `V_y` near a wall;
//! 3. [`Particle::advance`]: move the centre and the angle with the
//!    trapezoidal rule `G^{n+1} = G^n + dt (V^n + V^{n+1}) / 2` (second order).

use super::{Lubrication, RigidError, Shape, finite, positive};
pub use crate::config::Motion;
use crate::grid::Grid;

/// Outline points of a smooth rigid shape (disk, ellipse) in outputs and checks.
pub const OUTLINE_POINTS: usize = 72;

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
    pub const DEFAULT_STIFFNESS: f64 = crate::config::WALL_STIFFNESS_DEFAULT;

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
        Self::with_range_h(
            grid,
            crate::config::WALL_RANGE_H_DEFAULT,
            Self::DEFAULT_STIFFNESS,
        )
    }

    /// `range = range_h h` (`range_h` grid spacings) and `stiffness` (N/m).
    pub fn with_range_h(grid: &Grid, range_h: f64, stiffness: f64) -> Self {
        Self {
            range: range_h * grid.h,
            stiffness,
        }
    }

    /// `dF/dd = -2 stiffness (range - d) / range^2` for `d < range`, else 0 (N/m^2).
    pub fn slope(&self, d: f64) -> f64 {
        if d >= self.range {
            0.0
        } else {
            -2.0 * self.stiffness * (self.range - d) / (self.range * self.range)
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
    /// Hydrodynamic force of the last [`Particle::take_motion`] (N/m): `M (V^{n+1} - V^n)/dt - F_hold`.
    pub force: [f64; 2],
    /// Hydrodynamic torque of the last [`Particle::take_motion`] (N): `I (omega^{n+1} - omega^n)/dt - T_hold`.
    pub torque: f64,
    /// Holding force `sum lambda h^2` of the last step (N/m): zero to
    /// rounding when free, the force keeping the height in horizontal mode.
    pub holding_force: [f64; 2],
    /// Holding torque `sum r x lambda h^2` of the last projection (N).
    pub holding_torque: f64,
    /// Effective wall force of the last step, `M dV_y / dt` (N/m), the
    /// kinematic safeguard included.
    pub wall_force: [f64; 2],
    /// Wall repulsion parameters.
    pub repulsion: WallRepulsion,
    /// The squeeze-film correction at the walls (the constraint's
    /// [`Particle::wall_load`]; `None`: off).
    pub lubrication: Option<Lubrication>,
    /// Velocity and angular velocity at the last position update (`V^n`, `omega^n`).
    last_velocity: [f64; 2],
    last_omega: f64,
}

/// The wall repulsion's load linear in a step's rigid velocity
/// `W = (U_x, U_y, omega)`: `L(W) = l0 + c W` (force x, y in N/m, torque in
/// N; see [`Particle::wall_load`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WallLoad {
    /// The load at the start-of-step gaps.
    pub l0: [f64; 3],
    /// Its change with `W` (symmetric, negative semi-definite).
    pub c: [[f64; 3]; 3],
}

impl WallLoad {
    /// `l0 + c W`.
    pub fn at(&self, w: [f64; 3]) -> [f64; 3] {
        let mut out = self.l0;
        for (o, row) in out.iter_mut().zip(&self.c) {
            *o += row[0] * w[0] + row[1] * w[1] + row[2] * w[2];
        }
        out
    }

    /// The load times `k` (`k l0 + k c W`).
    pub fn scaled(self, k: f64) -> Self {
        Self {
            l0: self.l0.map(|x| k * x),
            c: self.c.map(|row| row.map(|x| k * x)),
        }
    }
}

/// What a [`Particle`] carries from step to step (its shape, motion mode
/// and wall repulsion come from the config), for a checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParticleSnapshot {
    /// Centre (m, x wrapped).
    pub center: [f64; 2],
    /// Unwrapped x of the centre (m).
    pub x_unwrapped: f64,
    /// Angle (rad).
    pub angle: f64,
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Angular velocity (rad/s).
    pub omega: f64,
    /// Hydrodynamic force (N/m).
    pub force: [f64; 2],
    /// Hydrodynamic torque (N).
    pub torque: f64,
    /// Holding force (N/m).
    pub holding_force: [f64; 2],
    /// Holding torque (N).
    pub holding_torque: f64,
    /// Wall force (N/m).
    pub wall_force: [f64; 2],
    /// `V^n` of the position update.
    pub last_velocity: [f64; 2],
    /// `omega^n` of the position update.
    pub last_omega: f64,
}

impl Particle {
    /// The particle's evolving state.
    pub fn snapshot(&self) -> ParticleSnapshot {
        ParticleSnapshot {
            center: self.center,
            x_unwrapped: self.x_unwrapped,
            angle: self.angle,
            velocity: self.velocity,
            omega: self.omega,
            force: self.force,
            torque: self.torque,
            holding_force: self.holding_force,
            holding_torque: self.holding_torque,
            wall_force: self.wall_force,
            last_velocity: self.last_velocity,
            last_omega: self.last_omega,
        }
    }

    /// Set the evolving state from a snapshot.
    pub fn restore(&mut self, s: &ParticleSnapshot) {
        self.center = s.center;
        self.x_unwrapped = s.x_unwrapped;
        self.angle = s.angle;
        self.velocity = s.velocity;
        self.omega = s.omega;
        self.force = s.force;
        self.torque = s.torque;
        self.holding_force = s.holding_force;
        self.holding_torque = s.holding_torque;
        self.wall_force = s.wall_force;
        self.last_velocity = s.last_velocity;
        self.last_omega = s.last_omega;
    }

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
        Self::with_wall_repulsion(
            shape,
            center,
            angle,
            motion,
            grid,
            WallRepulsion::for_grid(grid),
        )
    }

    /// As [`Particle::new`], with the wall repulsion `repulsion` (the
    /// clearance check uses its range).
    pub fn with_wall_repulsion(
        shape: Shape,
        center: [f64; 2],
        angle: f64,
        motion: Motion,
        grid: &Grid,
        repulsion: WallRepulsion,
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
            repulsion,
            lubrication: None,
            last_velocity: [0.0; 2],
            last_omega: 0.0,
        };
        p.fits_in_channel(grid)?;
        Ok(p)
    }

    /// Set the squeeze-film correction at the walls (`None`: off).
    pub fn with_lubrication(mut self, lubrication: Option<Lubrication>) -> Self {
        self.lubrication = lubrication;
        self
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

    /// The outline in world coordinates (m) with x unwrapped like the centre
    /// (`x_unwrapped`): a polygon's own vertices, a smooth shape's
    /// [`OUTLINE_POINTS`] points.
    pub fn outline_unwrapped(&self) -> Vec<[f64; 2]> {
        let n = match &self.shape {
            Shape::Polygon { points } => points.len(),
            _ => OUTLINE_POINTS,
        };
        let shift = self.x_unwrapped - self.center[0];
        self.outline_world(n)
            .into_iter()
            .map(|q| [q[0] + shift, q[1]])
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

    /// The wall repulsion as a load at the boundary points nearest each
    /// wall (the contact points `r_b`, `r_t`, offsets from the centre),
    /// linear in the rigid velocity `W = (U_x, U_y, omega)` of the coming
    /// step of `dt` (s): `L(W) = L0 + C W` with
    ///
    /// ```text
    /// L0 = (0, F(d_b) - F(d_t), r_b,x F(d_b) - r_t,x F(d_t))       (N/m, N/m, N)
    /// C  = dt [F'(d_b) a_b a_b^T + F'(d_t) a_t a_t^T],   a = (0, 1, r_x)
    /// ```
    ///
    /// i.e. the force at the end of the step with the gaps `d` moved by the
    /// contact points' wall-normal velocity `a . W` (backward Euler: the push
    /// is implicit, so no stiffness or step makes it overshoot; `F' <= 0`).
    /// Pushed where it meets the wall, a turning body's tip cannot swing
    /// into it. With the squeeze-film correction ([`Lubrication`]) each
    /// contact also resists its wall-normal velocity: `C -= zeta_c(d, R)
    /// a a^T`, `R` the boundary's radius of curvature at the contact point
    /// ([`Shape::curvature_radius`]), implicit in `W` like the push. Zero
    /// without walls.
    pub fn wall_load(&self, grid: &Grid, dt: f64) -> WallLoad {
        let mut load = WallLoad::default();
        if grid.periodic_y {
            return load;
        }
        let ([pb, pt], [db, dtop]) = self.wall_contact(grid);
        let (s, c) = self.angle.sin_cos();
        let r = &self.repulsion;
        // Body-frame directions of world -e_y (bottom) and +e_y (top).
        for (rx, d, sign, dir) in [(pb[0], db, 1.0, [-s, -c]), (pt[0], dtop, -1.0, [s, c])] {
            let (f, k) = (r.force(d), r.slope(d));
            let zeta = match self.lubrication {
                Some(l) if d < l.cutoff => l.resistance(d, self.shape.curvature_radius(dir)),
                _ => 0.0,
            };
            let a = [0.0, 1.0, rx];
            for i in 0..3 {
                load.l0[i] += sign * f * a[i];
                for j in 0..3 {
                    load.c[i][j] += (dt * k - zeta) * a[i] * a[j];
                }
            }
        }
        load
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

    /// Take the rigid motion a coupling found at the end of a step of `dt`
    /// (s), fluid density `rho` (kg/m^3): `velocity`, `omega` become
    /// `V^{n+1}`, `omega^{n+1}`, the constraint force's integrals the holding force
    /// and torque, and Newton's law for the neutrally buoyant particle,
    /// `M = rho A`, `I = rho J`, gives the hydrodynamic force and torque:
    ///
    /// ```text
    /// F = M (V^{n+1} - V^n) / dt - F_hold,     T = I (omega^{n+1} - omega^n) / dt - T_hold
    /// ```
    ///
    /// (the holding terms vanish to rounding for a free particle; in
    /// horizontal mode `F_y = -F_hold,y`).
    pub fn take_motion(
        &mut self,
        velocity: [f64; 2],
        omega: f64,
        holding: ([f64; 2], f64),
        rho: f64,
        dt: f64,
    ) {
        let m = self.mass(rho);
        let i = self.moment_of_inertia(rho);
        self.holding_force = holding.0;
        self.holding_torque = holding.1;
        for (k, f) in self.force.iter_mut().enumerate() {
            *f = m * (velocity[k] - self.velocity[k]) / dt - self.holding_force[k];
        }
        self.torque = i * (omega - self.omega) / dt - self.holding_torque;
        self.velocity = velocity;
        self.omega = omega;
    }

    /// Wall repulsion on the particle's velocity only (see [`WallRepulsion`]):
    /// `V_y += F dt / M`, then the kinematic safeguard. Returns the total
    /// change of `V_y` (m/s) and records `wall_force = M dV_y / dt`. Does
    /// nothing in horizontal mode or without walls. The coupling passes the
    /// change to the fluid inside. `rho` and `dt` are positive (checked
    /// once, by the setup).
    pub fn apply_wall_repulsion(&mut self, grid: &Grid, rho: f64, dt: f64) -> f64 {
        self.wall_force = [0.0; 2];
        if grid.periodic_y || self.motion == Motion::Horizontal {
            return 0.0;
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
        dv
    }

    /// Move the particle over `dt` (s): trapezoidal rule
    /// `dG/dt = V`, `dtheta/dt = omega`, i.e.
    /// `G^{n+1} = G^n + dt (V^n + V^{n+1}) / 2`, `theta^{n+1} = theta^n + dt (omega^n + omega^{n+1}) / 2`,
    /// with `V^n` the velocity at the previous call and `V^{n+1}` the current
    /// one. In horizontal mode `G_y` never changes. The centre x is wrapped
    /// into `[0, Lx)`, `x_unwrapped` and `angle` are not wrapped.
    pub fn advance(&mut self, grid: &Grid, dt: f64) {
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
#[path = "particle_tests.rs"]
mod tests;

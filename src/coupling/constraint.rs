//! The rigid particle as a constraint: the distributed Lagrange multiplier
//! solved for exactly, with the Schur complement on the Lagrangian side
//! (Kallemov, Bhalla, Griffith & Donev 2016, "An immersed boundary method
//! for rigid bodies").
//!
//! Markers `X_m` (m) sit on a curve just inside the particle's boundary (see
//! [`MarkerLayout`]). Each step, with `u*` the velocity after the fluid step
//! that sees nothing of the particle, `M = J B S` the step mobility between
//! the markers (N/m -> m/s, assembled exactly from the Green's table,
//! [`GreenMobility`]), and `K_r` the rigid-motion matrix
//! (`(K_r W)_m = U + omega e_z x (X_m - G)`, `W = [U_x, U_y, omega]`), solve
//!
//! ```text
//! M lambda - K_r W = -J u*        (the end-of-step velocity is rigid at the markers)
//! K_r^T lambda     = F_ext        (no net force or torque but the wall's: neutrally buoyant)
//! ```
//!
//! for the marker forces `lambda` (N/m, on the fluid) and `W` (m/s, rad/s),
//! by the Schur complement: `M = LU`, `A = M^{-1} K_r`, `c = M^{-1} J u*`,
//! `(K_r^T A) W = F_ext + K_r^T c`, `lambda = A W - c`. The loop then adds
//! the exact linear response `B S lambda` (the trait's `correct`), so that
//! `u = u* + B S lambda` is rigid at the markers and discretely
//! divergence-free (`B` ends with the projection). With `motion =
//! "horizontal"` `U_y = 0` and the y row of the balance is dropped; then
//! `sum lambda_y` is the holding force.
//!
//! Time levels ([`ConstraintStep`], `particle.N.constraint_step`):
//!
//! - **trapezoidal** (the default): the step's force is the mean of the last
//!   step's multipliers `lambda^n` at their markers `X^n` and the new ones
//!   `lambda^{n+1}` at the predicted end-of-step pose `G^n + dt V^n`,
//!   `theta^n + dt omega^n`, where `u^{n+1}` is made rigid: the known half
//!   `S(X^n) lambda^n / 2` is spread before the fluid step (the trait's
//!   `spread`), the system above is solved for `lambda^{n+1} / 2` (its
//!   balance is `K_r^T lambda^{n+1} = F_ext`), and the force layer and the
//!   kink it puts in the velocity sit where the Crank–Nicolson viscous term
//!   sees them at both time levels. The first step (and a step with no
//!   `lambda^n`) is backward Euler at the end pose. Second order in dt:
//!   `particle-center-elliptic` in the particle frame, angle at 2 ms
//!   128.9763 / 128.9755 / 128.9754 deg at dt = 1/600, 1/1200, 1/2400 ms
//!   against 129.1525 / 129.0636 / 129.0194 with backward Euler
//!   (`docs/issue10.md`, session 15). `lambda^n`, its markers and sums go
//!   into a checkpoint ([`ConstraintCarry`]).
//! - **backward-euler** (sessions 5–14): the whole force is `lambda^{n+1}`
//!   at the predicted mid-step pose `G^n + dt V^n / 2`; first order, the
//!   error growing with the boundary's motion over the grid per step.
//!
//! `W` is `V^{n+1}`; the particle moves by the trapezoidal rule
//! ([`Particle::advance`]). The hydrodynamic force and torque follow from
//! Newton's law ([`Particle::take_motion`]): `F = M_p (V^{n+1} - V^n) / dt -
//! F_hold - F_wall`, with the holding and wall terms the step's mean.
//!
//! The wall repulsion ([`crate::rigid::WallRepulsion`]) enters as the
//! external load of the balance, applied where the body meets each wall
//! ([`Particle::wall_load`]): `F_ext = (0, F(d_bottom) - F(d_top))` and its
//! torque about the centre `T_ext = r_b,x F(d_bottom) - r_t,x F(d_top)`
//! (`r` the nearest boundary points), linearised in the step's rigid
//! velocity (`K_r^T lambda = L0 + C W`, backward Euler in the gaps),
//! transmitted to the fluid through `lambda` (its net force and torque are
//! the wall's), so the written field stays divergence-free; no kinematic
//! safeguard is applied. With `particle.N.lubrication = "squeeze"` the load
//! also carries the unresolved squeeze-film resistance of the sub-grid gap
//! at each contact point ([`crate::rigid::Lubrication`], in `C`, implicit
//! in W). A tumbling body whose tip sweeps that gap (`particle-offcenter-*`):
//! without it the elliptic one crosses the wall at 17 ms at 0.4 h/u_max
//! (session 8), with it it runs; the biconcave one's flips near the wall
//! go unstable at 0.4 h/u_max with or without it (an oscillation of `V_y`
//! with a period of about 8 steps that grows from 0.5 um off the wall, also
//! with advection off) and run at 0.3 and 0.2 h/u_max, hence the automatic
//! step of 0.2 h/u_max (`setup::limits`, `docs/issue10-contact.md`).
//!
//! Accuracy (measured, `docs/issue10.md`): Jeffery's period and a disk's
//! `-G/2` within 2 % at the advective step; with backward Euler the growth
//! of the centreline oscillation of `particle-center-elliptic` converges at
//! first order in dt (14-15 % above its dt -> 0 limit at the default 0.2
//! h/u_max); the trapezoidal step removes that error.

use super::green::AssemblyScratch;
use super::{Coupling, CouplingError, ForceDensity, GreenMobility, StepContext};
use crate::config::{ConstraintStep, MARKER_SPACING_H_DEFAULT};
use crate::fluid::FluidState;
use crate::grid::Grid;
use crate::ib::{KernelKind, interpolate, spread};
use crate::rigid::{Motion, Particle, RigidError, Shape, WallLoad};
use nalgebra::{DMatrix, DVector};

/// Where the markers sit on a particle.
///
/// Boundary markers only (a shell): the fluid enclosed moves rigidly with
/// it because its viscous time `rho R^2 / mu` (under 1 us for R = 1 um) is
/// shorter than a step, and a neutrally buoyant body's inertia is that of
/// the fluid it encloses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerLayout {
    /// Arc-length spacing of the markers along the offset curve, in units of h.
    pub spacing_h: f64,
    /// Inward offset of the marker curve from the true boundary, in units of h:
    /// the effective hydrodynamic surface of a marker shell lies part of a
    /// kernel width outside it (calibrated, see `docs/issue10.md`).
    pub offset_h: f64,
}

impl MarkerLayout {
    /// The default, spacing [`MARKER_SPACING_H_DEFAULT`] (the config's
    /// `particle.N.marker_spacing_h`, where the choice is measured) and no
    /// offset: with no offset the 2:1 ellipse's Jeffery period matches the
    /// grid-converged one at 6.4 cells/um to 0.1 h of offset (measured,
    /// `docs/issue10.md`).
    pub const DEFAULT: MarkerLayout = MarkerLayout {
        spacing_h: MARKER_SPACING_H_DEFAULT,
        offset_h: 0.0,
    };
}

impl Default for MarkerLayout {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Body-frame marker positions (m) for `shape` on a grid of spacing `h` (m):
/// the boundary offset inward by `offset_h h` along the normal, resampled at
/// equal arc length with at most `spacing_h h` between markers.
pub fn body_markers(shape: &Shape, h: f64, layout: MarkerLayout) -> Vec<[f64; 2]> {
    // A fine counter-clockwise outline, its outward normals, the offset curve.
    let fine = 2048;
    let pts = shape.outline(fine);
    let n = pts.len();
    let off = layout.offset_h * h;
    let q: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = pts[(i + n - 1) % n];
            let b = pts[(i + 1) % n];
            let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
            let l = tx.hypot(ty);
            // Counter-clockwise: the outward normal is (t_y, -t_x).
            let (nx, ny) = (ty / l, -tx / l);
            [pts[i][0] - off * nx, pts[i][1] - off * ny]
        })
        .collect();
    let seg: Vec<f64> = (0..n)
        .map(|i| {
            let b = q[(i + 1) % n];
            (b[0] - q[i][0]).hypot(b[1] - q[i][1])
        })
        .collect();
    let total: f64 = seg.iter().sum();
    let count = ((total / (layout.spacing_h * h)).ceil() as usize).max(8);
    let mut out = Vec::with_capacity(count);
    let (mut edge, mut start) = (0usize, 0.0);
    for k in 0..count {
        let s = total * k as f64 / count as f64;
        while edge + 1 < n && start + seg[edge] < s {
            start += seg[edge];
            edge += 1;
        }
        let t = ((s - start) / seg[edge]).clamp(0.0, 1.0);
        let (a, b) = (q[edge], q[(edge + 1) % n]);
        out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
    }
    out
}

/// What one constrained step found.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ConstraintResult {
    /// `V^{n+1}` (m/s).
    pub velocity: [f64; 2],
    /// `omega^{n+1}` (rad/s).
    pub omega: f64,
    /// `sum lambda` (N/m): the wall force when free, plus the holding force
    /// (y) in horizontal mode.
    pub lambda_force: [f64; 2],
    /// `sum (X_m - G) x lambda` (N).
    pub lambda_torque: f64,
    /// The external (wall) force of the balance (N/m).
    pub wall_force: [f64; 2],
    /// The external (wall) torque of the balance (N).
    pub wall_torque: f64,
}

impl ConstraintResult {
    /// The force and torque sums times `k` (the motion as it is).
    fn scaled(self, k: f64) -> Self {
        Self {
            lambda_force: self.lambda_force.map(|f| k * f),
            lambda_torque: k * self.lambda_torque,
            wall_force: self.wall_force.map(|f| k * f),
            wall_torque: k * self.wall_torque,
            ..self
        }
    }

    /// The sums' mean with `other`'s, at this one's motion.
    fn mean_with(self, other: Self) -> Self {
        let m = |a: f64, b: f64| 0.5 * (a + b);
        Self {
            lambda_force: [
                m(self.lambda_force[0], other.lambda_force[0]),
                m(self.lambda_force[1], other.lambda_force[1]),
            ],
            lambda_torque: m(self.lambda_torque, other.lambda_torque),
            wall_force: [
                m(self.wall_force[0], other.wall_force[0]),
                m(self.wall_force[1], other.wall_force[1]),
            ],
            wall_torque: m(self.wall_torque, other.wall_torque),
            ..self
        }
    }
}

/// What the trapezoidal constraint carries from one step to the next (and
/// a checkpoint holds): the last step's markers (m), its multipliers
/// `lambda^n` (N/m) and their sums.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ConstraintCarry {
    /// World markers (m) of the last step.
    pub markers: Vec<[f64; 2]>,
    /// Their forces `lambda^n` (N/m, on the fluid).
    pub lambda: Vec<[f64; 2]>,
    /// Their sums and the motion found.
    pub last: Option<ConstraintResult>,
}

/// The particle coupling by the rigid constraint (see the module docs).
#[derive(Debug, Clone)]
pub struct ConstraintCoupling {
    layout: MarkerLayout,
    kernel: KernelKind,
    step: ConstraintStep,
    /// Body-frame markers (m); built at the first step.
    body: Vec<[f64; 2]>,
    /// World markers (m) at the step's pose (end or mid-step).
    world: Vec<[f64; 2]>,
    /// Offsets `X_m - G` (m) there.
    arm: Vec<[f64; 2]>,
    m: Vec<f64>,
    scratch: AssemblyScratch,
    ju: Vec<[f64; 2]>,
    /// The step's multipliers: `lambda^{n+1}` once the step is solved.
    lambda: Vec<[f64; 2]>,
    /// Their sums (`lambda^{n+1}`'s).
    last: Option<ConstraintResult>,
    /// What the step applied: the mean of `lambda^n`'s and `lambda^{n+1}`'s
    /// sums (trapezoidal), for the particle's forces.
    applied: Option<ConstraintResult>,
    /// `lambda^n / 2` (N/m), spread before the fluid step.
    half: Vec<[f64; 2]>,
}

impl ConstraintCoupling {
    /// A coupling with the default marker layout and the delta kernel `kernel`.
    pub fn new(kernel: KernelKind) -> Self {
        Self::with_layout(kernel, MarkerLayout::DEFAULT)
    }

    /// A coupling with the marker layout `layout` and the default
    /// trapezoidal step.
    pub fn with_layout(kernel: KernelKind, layout: MarkerLayout) -> Self {
        Self::with_step(kernel, layout, ConstraintStep::default())
    }

    /// A coupling with the marker layout `layout` and the time step `step`.
    pub fn with_step(kernel: KernelKind, layout: MarkerLayout, step: ConstraintStep) -> Self {
        Self {
            layout,
            kernel,
            step,
            body: vec![],
            world: vec![],
            arm: vec![],
            m: vec![],
            scratch: AssemblyScratch::default(),
            ju: vec![],
            lambda: vec![],
            last: None,
            applied: None,
            half: vec![],
        }
    }

    /// Its time step.
    pub fn step(&self) -> ConstraintStep {
        self.step
    }

    /// What it carries to the next step (for a checkpoint).
    pub fn carried(&self) -> ConstraintCarry {
        ConstraintCarry {
            markers: self.world.clone(),
            lambda: self.lambda.clone(),
            last: self.last,
        }
    }

    /// Continue from `c` (a checkpoint's [`ConstraintCarry`]).
    pub fn restore(&mut self, c: &ConstraintCarry) {
        self.world = c.markers.clone();
        self.lambda = c.lambda.clone();
        self.last = c.last;
    }

    /// Whether this step carries `lambda^n` (trapezoidal, after a first step).
    fn carries(&self) -> bool {
        self.step == ConstraintStep::Trapezoidal
            && self.last.is_some()
            && !self.lambda.is_empty()
            && self.lambda.len() == self.world.len()
    }

    /// Change the marker layout (the markers are rebuilt at the next step).
    pub fn set_layout(&mut self, layout: MarkerLayout) {
        self.layout = layout;
        self.body.clear();
    }

    /// The marker layout.
    pub fn layout(&self) -> MarkerLayout {
        self.layout
    }

    /// World marker positions (m) of the last constrained step.
    pub fn markers(&self) -> &[[f64; 2]] {
        &self.world
    }

    /// Marker forces `lambda` (N/m, on the fluid) of the last step.
    pub fn lambda(&self) -> &[[f64; 2]] {
        &self.lambda
    }

    /// The last step's solution, if any.
    pub fn last(&self) -> Option<ConstraintResult> {
        self.last
    }

    /// Half width (cells) of the Green's table a particle of `shape` needs:
    /// its diameter plus the kernel supports.
    pub fn table_half_width(grid: &Grid, shape: &Shape) -> usize {
        GreenMobility::half_width_for(grid, 4.0 * shape.bounding_radius())
    }

    /// Largest deviation (m/s) of the velocity `(u, v)` at the markers from the
    /// rigid motion of the last step.
    pub fn rigidity_residual(&self, grid: &Grid, state: &FluidState) -> f64 {
        let Some(r) = self.last else { return f64::NAN };
        let mut out = vec![[0.0; 2]; self.world.len()];
        if interpolate(grid, self.kernel, &state.u, &state.v, &self.world, &mut out).is_err() {
            return f64::NAN;
        }
        out.iter()
            .zip(&self.arm)
            .map(|(o, a)| {
                let ux = r.velocity[0] - r.omega * a[1];
                let uy = r.velocity[1] + r.omega * a[0];
                (o[0] - ux).hypot(o[1] - uy)
            })
            .fold(0.0, f64::max)
    }

    /// Place the markers at the pose of `p` predicted a fraction `at` into
    /// a step of `dt` (s): 1 the end, 1/2 the middle.
    fn place(&mut self, p: &Particle, grid: &Grid, dt: f64, at: f64) {
        if self.body.is_empty() {
            self.body = body_markers(&p.shape, grid.h, self.layout);
        }
        let g = [
            p.center[0] + at * dt * p.velocity[0],
            p.center[1] + at * dt * p.velocity[1],
        ];
        let th = p.angle + at * dt * p.omega;
        let (s, c) = th.sin_cos();
        self.arm.clear();
        self.world.clear();
        for b in &self.body {
            let a = [c * b[0] - s * b[1], s * b[0] + c * b[1]];
            self.arm.push(a);
            self.world.push([g[0] + a[0], g[1] + a[1]]);
        }
    }

    /// Solve the saddle-point system for `lambda` and `W` given `J u*` in
    /// `self.ju`; `green` is the step's Green's table, `wall` the wall's
    /// load, linear in `W` (`K_r^T lambda = L0 + C W`).
    fn solve(
        &mut self,
        green: &GreenMobility,
        motion: Motion,
        wall: WallLoad,
    ) -> Result<ConstraintResult, RigidError> {
        let n = self.world.len();
        let n2 = 2 * n;
        self.m.resize(n2 * n2, 0.0);
        green.assemble_fast(&self.world, self.kernel, &mut self.scratch, &mut self.m);
        let mm = DMatrix::from_row_slice(n2, n2, &self.m);
        // Columns of K_r: U_x, (U_y), omega.
        let cols: &[usize] = match motion {
            Motion::Free => &[0, 1, 2],
            Motion::Horizontal => &[0, 2],
        };
        let nw = cols.len();
        let mut kr = DMatrix::<f64>::zeros(n2, nw);
        for (m, a) in self.arm.iter().enumerate() {
            for (k, &c) in cols.iter().enumerate() {
                let (x, y) = match c {
                    0 => (1.0, 0.0),
                    1 => (0.0, 1.0),
                    _ => (-a[1], a[0]),
                };
                kr[(2 * m, k)] = x;
                kr[(2 * m + 1, k)] = y;
            }
        }
        let ju = DVector::from_iterator(n2, self.ju.iter().flat_map(|v| [v[0], v[1]]));
        let lu = mm.lu();
        let singular = RigidError::SingularConstraint { markers: n };
        let a = lu.solve(&kr).ok_or(singular.clone())?;
        let c = lu.solve(&ju).ok_or(singular.clone())?;
        let mut schur = kr.transpose() * &a;
        for (i, &ci) in cols.iter().enumerate() {
            for (j, &cj) in cols.iter().enumerate() {
                schur[(i, j)] -= wall.c[ci][cj];
            }
        }
        let ext = DVector::from_iterator(nw, cols.iter().map(|&c| wall.l0[c]));
        let rhs = ext + kr.transpose() * &c;
        let w = schur.lu().solve(&rhs).ok_or(singular.clone())?;
        let lam = a * &w - c;
        if !(w.iter().chain(lam.iter()).all(|x| x.is_finite())) {
            return Err(singular);
        }
        self.lambda.clear();
        let (mut fx, mut fy, mut tq) = (0.0, 0.0, 0.0);
        for (m, arm) in self.arm.iter().enumerate() {
            let l = [lam[2 * m], lam[2 * m + 1]];
            fx += l[0];
            fy += l[1];
            tq += arm[0] * l[1] - arm[1] * l[0];
            self.lambda.push(l);
        }
        let mut full = [0.0; 3];
        for (k, &c) in cols.iter().enumerate() {
            full[c] = w[k];
        }
        // The wall's load at the solved motion (in horizontal mode W_y = 0).
        let load = wall.at(full);
        Ok(ConstraintResult {
            velocity: [full[0], full[1]],
            omega: full[2],
            lambda_force: [fx, fy],
            lambda_torque: tq,
            wall_force: [load[0], load[1]],
            wall_torque: load[2],
        })
    }
}

/// The wall repulsion on `p` over the coming step of `dt` (s), applied at
/// the contact points and implicit in the rigid velocity
/// ([`Particle::wall_load`]). None for a held (horizontal) particle, whose
/// height the holding force keeps.
fn wall_load(p: &Particle, grid: &Grid, dt: f64) -> WallLoad {
    if p.motion == Motion::Horizontal {
        return WallLoad::default();
    }
    p.wall_load(grid, dt)
}

impl Coupling<Particle> for ConstraintCoupling {
    /// Trapezoidal: the known half of the step's force, `S(X^n) lambda^n / 2`.
    fn spread(
        &mut self,
        _p: &mut Particle,
        cx: &StepContext<'_>,
        force: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        if !self.carries() {
            return Ok(false);
        }
        self.half.clear();
        self.half
            .extend(self.lambda.iter().map(|l| [0.5 * l[0], 0.5 * l[1]]));
        let n = self.world.len();
        spread(
            cx.grid,
            self.kernel,
            &self.world,
            &self.half,
            &mut force.u,
            &mut force.v,
        )
        .map_err(|_| RigidError::SingularConstraint { markers: n })?;
        Ok(true)
    }

    fn correct(
        &mut self,
        p: &mut Particle,
        cx: &StepContext<'_>,
        state: &FluidState,
        correction: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        let green = cx
            .green
            .ok_or(RigidError::SingularConstraint { markers: 0 })?;
        let carried = if self.carries() { self.last } else { None };
        let at = match self.step {
            ConstraintStep::Trapezoidal => 1.0,
            ConstraintStep::BackwardEuler => 0.5,
        };
        self.place(p, cx.grid, cx.dt, at);
        let n = self.world.len();
        self.ju.resize(n, [0.0; 2]);
        let bad = |_| RigidError::SingularConstraint { markers: n };
        interpolate(
            cx.grid,
            self.kernel,
            &state.u,
            &state.v,
            &self.world,
            &mut self.ju,
        )
        .map_err(bad)?;
        // Carrying lambda^n, the unknown is k lambda^{n+1} with k = 1/2, and
        // so is its balance.
        let k = if carried.is_some() { 0.5 } else { 1.0 };
        let res = self.solve(green, p.motion, wall_load(p, cx.grid, cx.dt).scaled(k))?;
        spread(
            cx.grid,
            self.kernel,
            &self.world,
            &self.lambda,
            &mut correction.u,
            &mut correction.v,
        )
        .map_err(bad)?;
        if carried.is_some() {
            self.lambda
                .iter_mut()
                .for_each(|l| *l = [l[0] / k, l[1] / k]);
        }
        let full = res.scaled(1.0 / k);
        self.last = Some(full);
        self.applied = Some(carried.map_or(full, |prev| full.mean_with(prev)));
        Ok(true)
    }

    fn finish(
        &mut self,
        p: &mut Particle,
        cx: &StepContext<'_>,
        _state: &mut FluidState,
    ) -> Result<(), CouplingError> {
        let r = self
            .applied
            .ok_or(RigidError::SingularConstraint { markers: 0 })?;
        let hold = [
            r.lambda_force[0] - r.wall_force[0],
            r.lambda_force[1] - r.wall_force[1],
        ];
        let hold_torque = r.lambda_torque - r.wall_torque;
        p.take_motion(r.velocity, r.omega, (hold, hold_torque), cx.rho, cx.dt);
        // Newton's law gave M dV/dt and I domega/dt (free: holding = 0); the
        // hydrodynamic force and torque are those less the wall's.
        p.force[1] -= r.wall_force[1];
        p.force[0] -= r.wall_force[0];
        p.torque -= r.wall_torque;
        p.wall_force = r.wall_force;
        p.advance(cx.grid, cx.dt);
        Ok(())
    }
}

#[cfg(test)]
#[path = "constraint_tests.rs"]
mod tests;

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

use super::constraint_parts::body_markers_counted;
pub use super::constraint_parts::{
    ConstraintCarry, ConstraintResult, MarkerLayout, body_markers, marker_count,
};
use super::constraint_solve::{ReusedCarry, RigidPart, SaddleSolver, SolveStats};
use super::{Coupling, CouplingError, ForceDensity, GreenMobility, StepContext};
use crate::config::{ConstraintSolve, ConstraintStep};
use crate::fluid::FluidState;
use crate::grid::Grid;
use crate::ib::{KernelKind, interpolate, spread};
use crate::rigid::{Motion, Particle, RigidError, Shape, WallLoad};
use nalgebra::{DMatrix, DVector};

/// The particle coupling by the rigid constraint (see the module docs).
#[derive(Debug, Clone)]
pub struct ConstraintCoupling {
    layout: MarkerLayout,
    kernel: KernelKind,
    step: ConstraintStep,
    /// Body-frame markers (m); built at the first step.
    body: Vec<[f64; 2]>,
    /// Their count where a checkpoint fixed it (a resumed run keeps its
    /// shell); `None`: [`marker_count`]'s.
    count: Option<usize>,
    /// World markers (m) at the step's pose (end or mid-step).
    world: Vec<[f64; 2]>,
    /// Offsets `X_m - G` (m) there.
    arm: Vec<[f64; 2]>,
    /// The saddle-point solve and its factorisation.
    solver: SaddleSolver,
    /// The step's system and solution while a reused solve may refine it.
    pending: Option<Pending>,
    ju: Vec<[f64; 2]>,
    /// The step's multipliers: `lambda^{n+1}` once the step is solved.
    lambda: Vec<[f64; 2]>,
    /// Their sums (`lambda^{n+1}`'s).
    last: Option<ConstraintResult>,
    /// What the step applied: the mean of `lambda^n`'s and `lambda^{n+1}`'s
    /// sums (trapezoidal), for the particle's forces.
    applied: Option<ConstraintResult>,
    /// `lambda^n / 2` (N/m), spread before the fluid step; a refinement's
    /// change of the multipliers.
    half: Vec<[f64; 2]>,
}

/// A step's system and its solution so far (see [`SaddleSolver`]).
#[derive(Debug, Clone)]
struct Pending {
    kr: DMatrix<f64>,
    c: DMatrix<f64>,
    cols: &'static [usize],
    wall: WallLoad,
    lam: DVector<f64>,
    w: DVector<f64>,
    /// The markers' velocity scale (m/s): `max(|J u*|, |K_r W|)`.
    scale: f64,
    /// The unknown is `k lambda^{n+1}`.
    k: f64,
    carried: Option<ConstraintResult>,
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
            count: None,
            world: vec![],
            arm: vec![],
            solver: SaddleSolver::new(),
            pending: None,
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

    /// Solve the system `mode`-wise, a reused solve refined down to the
    /// relative rigidity residual `tolerance` (`particle.N.constraint_solve`,
    /// `particle.N.constraint_tolerance`).
    pub fn set_solve(&mut self, mode: ConstraintSolve, tolerance: f64) {
        self.solver.set_mode(mode, tolerance);
    }

    /// How the system is solved.
    pub fn solve_mode(&self) -> ConstraintSolve {
        self.solver.mode()
    }

    /// What the solves did since the run started or resumed.
    pub fn solve_stats(&self) -> SolveStats {
        self.solver.stats()
    }

    /// The statistics of a reused solve (none for a direct one), for
    /// `summary.json` and the bench.
    pub fn reused_stats(&self) -> Option<SolveStats> {
        (self.solver.mode() == ConstraintSolve::Reused).then(|| self.solver.stats())
    }

    /// What a checkpoint keeps of a reused solve (none for a direct one).
    pub fn reused_carried(&self) -> Option<ReusedCarry> {
        self.solver.carried()
    }

    /// Continue a reused solve from a checkpoint's [`ReusedCarry`].
    pub fn restore_reused(&mut self, c: &ReusedCarry) {
        self.solver.restore(c);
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
        if !c.markers.is_empty() {
            self.count = Some(c.markers.len());
            self.body.clear();
        }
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
        self.count = None;
        self.body.clear();
    }

    /// Body-frame markers (m) of `shape` on a grid of spacing `h` (m), as
    /// this coupling places them (its layout, and a checkpoint's count).
    pub fn body_markers_of(&self, shape: &Shape, h: f64) -> Vec<[f64; 2]> {
        body_markers_counted(shape, h, self.layout, self.count)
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
            self.body = self.body_markers_of(&p.shape, grid.h);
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

    /// Solve the saddle-point system for `lambda` and `W` given `J u*` (`ju`,
    /// m/s, x and y of each marker); `green` is the step's Green's table, `wall` the wall's
    /// load, linear in `W` (`K_r^T lambda = L0 + C W`), the unknown `k
    /// lambda^{n+1}` (`carried`: the last step's solution it is the mean
    /// with).
    fn solve(
        &mut self,
        green: &GreenMobility,
        motion: Motion,
        ju: DVector<f64>,
        wall: WallLoad,
        k: f64,
        carried: Option<ConstraintResult>,
    ) -> Result<ConstraintResult, RigidError> {
        let n = self.world.len();
        let n2 = 2 * n;
        // Columns of K_r: U_x, (U_y), omega.
        let cols: &'static [usize] = match motion {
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
        let c = DMatrix::from_fn(nw, nw, |i, j| wall.c[cols[i]][cols[j]]);
        let e = DVector::from_iterator(nw, cols.iter().map(|&c| wall.l0[c]));
        let (lam, w) = self
            .solver
            .first(
                green,
                self.kernel,
                &self.world,
                RigidPart { kr: &kr, c: &c },
                &ju,
                &e,
            )
            .ok_or(RigidError::SingularConstraint { markers: n })?;
        let res = self.take_solution(&lam, &w, cols, wall);
        if self.solver.mode() == ConstraintSolve::Direct {
            return Ok(res);
        }
        let scale = ju.amax().max((&kr * &w).amax());
        self.pending = Some(Pending {
            kr,
            c,
            cols,
            wall,
            lam,
            w,
            scale,
            k,
            carried,
        });
        Ok(res)
    }

    /// The velocity `J u` (m/s) of `state` at the markers, into `self.ju`
    /// and as one vector (x and y of each marker).
    fn marker_velocity(
        &mut self,
        grid: &Grid,
        state: &FluidState,
    ) -> Result<DVector<f64>, RigidError> {
        let n = self.world.len();
        self.ju.resize(n, [0.0; 2]);
        interpolate(
            grid,
            self.kernel,
            &state.u,
            &state.v,
            &self.world,
            &mut self.ju,
        )
        .map_err(|_| RigidError::SingularConstraint { markers: n })?;
        Ok(DVector::from_iterator(
            2 * n,
            self.ju.iter().flat_map(|v| [v[0], v[1]]),
        ))
    }

    /// Add the marker forces `f` (N/m) spread onto the grid to `out`.
    fn spread_at_markers(
        &self,
        grid: &Grid,
        f: &[[f64; 2]],
        out: &mut ForceDensity,
    ) -> Result<(), RigidError> {
        spread(grid, self.kernel, &self.world, f, &mut out.u, &mut out.v).map_err(|_| {
            RigidError::SingularConstraint {
                markers: self.world.len(),
            }
        })
    }

    /// Put the solution `lambda`, `W` (columns `cols` of `[U_x, U_y,
    /// omega]`) into `self.lambda` and return its sums and motion.
    fn take_solution(
        &mut self,
        lam: &DVector<f64>,
        w: &DVector<f64>,
        cols: &[usize],
        wall: WallLoad,
    ) -> ConstraintResult {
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
        ConstraintResult {
            velocity: [full[0], full[1]],
            omega: full[2],
            lambda_force: [fx, fy],
            lambda_torque: tq,
            wall_force: [load[0], load[1]],
            wall_torque: load[2],
        }
    }

    /// With `self.lambda` the solved unknown `k lambda^{n+1}` (spread):
    /// keep `lambda^{n+1}`, its sums and what the step applies.
    fn settle(&mut self, res: ConstraintResult, k: f64, carried: Option<ConstraintResult>) {
        if carried.is_some() {
            self.lambda
                .iter_mut()
                .for_each(|l| *l = [l[0] / k, l[1] / k]);
        }
        let full = res.scaled(1.0 / k);
        self.last = Some(full);
        self.applied = Some(carried.map_or(full, |prev| full.mean_with(prev)));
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
        self.spread_at_markers(cx.grid, &self.half, force)?;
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
        let ju = self.marker_velocity(cx.grid, state)?;
        // Carrying lambda^n, the unknown is k lambda^{n+1} with k = 1/2, and
        // so is its balance.
        let k = if carried.is_some() { 0.5 } else { 1.0 };
        let wall = wall_load(p, cx.grid, cx.dt).scaled(k);
        let res = self.solve(green, p.motion, ju, wall, k, carried)?;
        self.spread_at_markers(cx.grid, &self.lambda, correction)?;
        self.settle(res, k, carried);
        Ok(true)
    }

    /// A reused solve: while the rigidity residual of the corrected velocity
    /// is above the tolerance, the force density of one more refinement.
    fn refine(
        &mut self,
        _p: &mut Particle,
        cx: &StepContext<'_>,
        state: &FluidState,
        correction: &mut ForceDensity,
    ) -> Result<bool, CouplingError> {
        // Only a reused solve keeps its system (`solve`).
        let Some(mut pd) = self.pending.take() else {
            return Ok(false);
        };
        let n = self.world.len();
        let r = self.marker_velocity(cx.grid, state)? - &pd.kr * &pd.w;
        if self.solver.converged(&r, pd.scale) {
            return Ok(false);
        }
        let green = cx
            .green
            .ok_or(RigidError::SingularConstraint { markers: 0 })?;
        let (dl, dw) = self
            .solver
            .refine(
                green,
                self.kernel,
                &self.world,
                RigidPart {
                    kr: &pd.kr,
                    c: &pd.c,
                },
                &r,
                pd.scale,
            )
            .ok_or(RigidError::SingularConstraint { markers: n })?;
        pd.lam += &dl;
        pd.w += &dw;
        self.half.clear();
        self.half.extend((0..n).map(|m| [dl[2 * m], dl[2 * m + 1]]));
        self.spread_at_markers(cx.grid, &self.half, correction)?;
        let res = self.take_solution(&pd.lam, &pd.w, pd.cols, pd.wall);
        self.settle(res, pd.k, pd.carried);
        self.pending = Some(pd);
        Ok(true)
    }

    fn finish(
        &mut self,
        p: &mut Particle,
        cx: &StepContext<'_>,
        _state: &mut FluidState,
    ) -> Result<(), CouplingError> {
        self.pending = None;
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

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
//! Time levels: the markers (and `G` in `K_r`) sit at the predicted
//! mid-step pose `G^n + dt V^n / 2`, `theta^n + dt omega^n / 2` (the
//! Crank–Nicolson viscous step is centred there); `W` is `V^{n+1}`; the
//! particle moves by the trapezoidal rule ([`Particle::advance`]). The
//! hydrodynamic force and torque follow from Newton's law
//! ([`Particle::take_motion`]): `F = M_p (V^{n+1} - V^n) / dt - F_wall`.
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
//! `-G/2` within 2 % at the advective step; the growth of the centreline
//! oscillation of `particle-center-elliptic` converges at first order in dt
//! (in the particle-following frame, 27-30 % above its dt -> 0 limit at the
//! default 0.2 h/u_max, 70-80 % at 0.4): the body's boundary moving over
//! the grid within a step, not the marker time level or the kernel.

use super::green::AssemblyScratch;
use super::{Coupling, CouplingError, ForceDensity, GreenMobility, StepContext};
use crate::config::MARKER_SPACING_H_DEFAULT;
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
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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

/// The particle coupling by the rigid constraint (see the module docs).
#[derive(Debug, Clone)]
pub struct ConstraintCoupling {
    layout: MarkerLayout,
    kernel: KernelKind,
    /// Body-frame markers (m); built at the first step.
    body: Vec<[f64; 2]>,
    /// World markers (m) at the step's mid-step pose.
    world: Vec<[f64; 2]>,
    /// Offsets `X_m - G` (m) there.
    arm: Vec<[f64; 2]>,
    m: Vec<f64>,
    scratch: AssemblyScratch,
    ju: Vec<[f64; 2]>,
    lambda: Vec<[f64; 2]>,
    last: Option<ConstraintResult>,
}

impl ConstraintCoupling {
    /// A coupling with the default marker layout and the delta kernel `kernel`.
    pub fn new(kernel: KernelKind) -> Self {
        Self::with_layout(kernel, MarkerLayout::DEFAULT)
    }

    /// A coupling with the marker layout `layout`.
    pub fn with_layout(kernel: KernelKind, layout: MarkerLayout) -> Self {
        Self {
            layout,
            kernel,
            body: vec![],
            world: vec![],
            arm: vec![],
            m: vec![],
            scratch: AssemblyScratch::default(),
            ju: vec![],
            lambda: vec![],
            last: None,
        }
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

    /// Place the markers at the mid-step pose of `p` for a step of `dt` (s).
    fn place(&mut self, p: &Particle, grid: &Grid, dt: f64) {
        if self.body.is_empty() {
            self.body = body_markers(&p.shape, grid.h, self.layout);
        }
        let g = [
            p.center[0] + 0.5 * dt * p.velocity[0],
            p.center[1] + 0.5 * dt * p.velocity[1],
        ];
        let th = p.angle + 0.5 * dt * p.omega;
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
        self.place(p, cx.grid, cx.dt);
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
        let res = self.solve(green, p.motion, wall_load(p, cx.grid, cx.dt))?;
        spread(
            cx.grid,
            self.kernel,
            &self.world,
            &self.lambda,
            &mut correction.u,
            &mut correction.v,
        )
        .map_err(bad)?;
        self.last = Some(res);
        Ok(true)
    }

    fn finish(
        &mut self,
        p: &mut Particle,
        cx: &StepContext<'_>,
        _state: &mut FluidState,
    ) -> Result<(), CouplingError> {
        let r = self
            .last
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
mod tests {
    use super::*;

    #[test]
    fn markers_sit_inside_at_the_spacing() {
        let h = 0.1e-6;
        let s = Shape::ellipse(1.5e-6, 0.75e-6).unwrap();
        let lay = MarkerLayout {
            spacing_h: 1.0,
            offset_h: 0.5,
        };
        let m = body_markers(&s, h, lay);
        let mut worst = 0.0_f64;
        for p in &m {
            let d = s.signed_distance(*p);
            worst = worst.max((d + 0.5 * h).abs() / h);
            // The offset of a 2048-gon's vertices along chord normals,
            // resampled on its chords: measured 1.1e-5 h; 3x.
            assert!((d + 0.5 * h).abs() < 3.5e-5 * h, "d = {d}");
        }
        let n = m.len();
        let (mut lo, mut hi) = (f64::MAX, 0.0_f64);
        for i in 0..n {
            let (a, b) = (m[i], m[(i + 1) % n]);
            let d = (a[0] - b[0]).hypot(a[1] - b[1]);
            (lo, hi) = (lo.min(d / h), hi.max(d / h));
            assert!(d <= 1.0001 * h && d > 0.9 * h, "spacing {d}");
        }
        eprintln!("depth error {worst:e} h, spacing {lo:.6} .. {hi:.6} h");
    }
}

#[cfg(test)]
mod conditioning {
    use super::*;
    use crate::coupling::StepMobility;

    /// The markers of `shape` (layout `lay`, grid spacing `h`, m) with the
    /// body's centre at `at` (m), unrotated.
    fn placed_markers(shape: &Shape, h: f64, lay: MarkerLayout, at: [f64; 2]) -> Vec<[f64; 2]> {
        body_markers(shape, h, lay)
            .iter()
            .map(|p| [p[0] + at[0], p[1] + at[1]])
            .collect()
    }

    /// Condition number of M for a disk of radius 5h (5 cells/um) at marker
    /// spacings 1 - 2 h, at the default dt of the disk test (run by hand).
    /// Ignored: an exploration tool, not a check: it prints a table and
    /// asserts nothing (the values are in `docs/issue10.md`).
    #[test]
    #[ignore]
    fn explore_conditioning() {
        let h = 0.2e-6;
        let grid = Grid::new(80, 80, h, false);
        let mut mob = StepMobility::new(&grid, 1000.0, 1e-3, 2e-6);
        let green = GreenMobility::new(&grid, &mut mob, 20);
        let shape = Shape::disk(1e-6).unwrap();
        for sp in [1.0, 1.25, 1.5, 1.75, 2.0, 2.5] {
            let lay = MarkerLayout {
                spacing_h: sp,
                offset_h: 0.0,
            };
            let nodes = placed_markers(&shape, h, lay, [8.03e-6, 7.91e-6]);
            let n2 = 2 * nodes.len();
            let mut m = vec![0.0; n2 * n2];
            green.assemble(
                &nodes,
                KernelKind::Cosine4,
                &mut AssemblyScratch::default(),
                &mut m,
            );
            let mm = DMatrix::from_row_slice(n2, n2, &m);
            let asym = (&mm - mm.transpose()).abs().max() / mm.abs().max();
            let sv = mm.singular_values();
            let cond = sv.max() / sv.min();
            eprintln!(
                "spacing {sp} h: {} markers, cond(M) = {cond:.3e}, asymmetry {asym:.1e}",
                nodes.len()
            );
        }
    }

    /// Cost of one assembly (scalar and vectorised) and one LU for the
    /// elliptic particle's markers at 6.4 cells/um (the default spacing),
    /// with the table half width a particle run uses. Run by hand
    /// (`cargo test --release explore_cost -- --ignored --nocapture`).
    /// Ignored: an exploration tool, not a check: it prints a table and
    /// asserts nothing (the vectorised assembly's equality with the scalar
    /// one is `fast_assembly_equals_the_scalar_one` in `tests/cell.rs`).
    #[test]
    #[ignore]
    fn explore_cost() {
        use std::time::Instant;
        let h = 1e-6 / 6.4;
        let grid = Grid::new(640, 64, h, false);
        let mut mob = StepMobility::new(&grid, 1000.0, 1.2e-3, 4.1667e-7);
        let shape = Shape::ellipse(3.41e-6, 1.2e-6).unwrap();
        let green = GreenMobility::new(
            &grid,
            &mut mob,
            ConstraintCoupling::table_half_width(&grid, &shape),
        );
        let nodes = placed_markers(&shape, h, MarkerLayout::DEFAULT, [20.03e-6, 5.01e-6]);
        let n2 = 2 * nodes.len();
        let mut m = vec![0.0; n2 * n2];
        let mut sc = AssemblyScratch::default();
        // Alternating rounds, the fastest of each: robust to other load.
        // Before each timed call a 32 MB sweep evicts the caches, as the
        // fluid step does between two assemblies in a run (a warm table
        // times 2-4x faster than it runs).
        let reps = 10;
        let (mut ts, mut tf, mut tl) = (f64::MAX, f64::MAX, f64::MAX);
        let mut evict = vec![0.0f64; 4 << 20];
        let mut time = |f: &mut dyn FnMut()| {
            let mut t = 0.0;
            for _ in 0..reps {
                evict.iter_mut().for_each(|x| *x += 1.0);
                std::hint::black_box(&evict);
                let s = Instant::now();
                f();
                t += s.elapsed().as_secs_f64();
            }
            t / reps as f64 * 1e3
        };
        for _ in 0..15 {
            ts = ts.min(time(&mut || {
                green.assemble(&nodes, KernelKind::Standard4, &mut sc, &mut m)
            }));
            tf = tf.min(time(&mut || {
                green.assemble_fast(&nodes, KernelKind::Standard4, &mut sc, &mut m)
            }));
            tl = tl.min(time(&mut || {
                let mm = DMatrix::from_row_slice(n2, n2, &m);
                std::hint::black_box(mm.lu());
            }));
        }
        eprintln!(
            "{} markers: assembly scalar {ts:.3} ms, vectorised {tf:.3} ms, LU {tl:.3} ms (fastest of 15 alternating rounds of {reps})",
            nodes.len()
        );
    }
}

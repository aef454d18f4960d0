//! The fluid solver as the rest of the crate sees it: [`FluidSolver`], its
//! construction (FFT plans, factored y-solves), the dispatch of a step to
//! its fused or pass-by-pass version, the ghost layers, the pressure in
//! physical space, and the explicit right-hand side that every version of
//! the step assembles row by row.

use super::advection::{RhsCoef, UStencil, VStencil, rhs_u_row, rhs_v_row};
use super::fast_solver::{
    GhostY, RowBuffers, RowFft, WallFactors, YBoundary, YSolver, fill_ghosts, forward_field,
    inverse_field,
};
use super::fused::WallSweeps;
use super::kernels::DxPlanes;
use super::split::SplitFactors;
use super::types::{FluidParams, FluidState, PressurePredictor};
use crate::grid::{Field, Grid};
use realfft::num_complex::Complex64;

/// The fluid solver: grid, parameters, FFT plans, factored y-solvers and scratch.
pub struct FluidSolver {
    /// The grid.
    pub grid: Grid,
    /// The parameters, read through [`FluidSolver::params`] (they are
    /// factored into the solves: change them only through [`FluidSolver::new`]).
    pub(super) params: FluidParams,
    pub(super) fft: RowFft,
    pub(super) ys_u: YSolver,
    pub(super) ys_v: YSolver,
    pub(super) ys_p: YSolver,
    pub(super) buf_u: RowBuffers,
    pub(super) buf_v: RowBuffers,
    pub(super) su: Vec<Complex64>,
    pub(super) sv: Vec<Complex64>,
    pub(super) sphi: Vec<Complex64>,
    pub(super) sdiv: Vec<Complex64>,
    /// `(e^{i theta_k} - 1)/h`: forward difference along x in Fourier space.
    pub(super) dxp: Vec<Complex64>,
    /// `(1 - e^{-i theta_k})/h`: backward difference along x in Fourier space.
    pub(super) dxm: Vec<Complex64>,
    /// Factors of the fused sweeps (walls only).
    pub(super) sweeps: Option<WallSweeps>,
    /// Factors of the two-band parallel step, built on its first use.
    pub(super) split: Option<SplitFactors>,
    /// Row buffers of sweep 3: per worker a ring of two phi rows, u, v (`8 nk`).
    pub(super) rows_out: Vec<Complex64>,
}

/// The values of a [`Field`], ghosts included, as a plain slice (also what
/// the workers of a parallel step read through a [`Shared`](super::team::Shared) view).
#[derive(Clone, Copy)]
pub(super) struct Rows<'a> {
    pub(super) data: &'a [f64],
    pub(super) stride: usize,
    pub(super) rows: usize,
}

impl<'a> Rows<'a> {
    pub(super) fn of(f: &'a Field) -> Self {
        Self {
            data: &f.data,
            stride: f.stride,
            rows: f.rows,
        }
    }

    /// Stored row `stored` with its ghost cells: interior row `stored - 1`
    /// (`stored = 0` and `rows + 1` are the ghost rows).
    #[inline]
    pub(super) fn padded(&self, stored: usize) -> &'a [f64] {
        &self.data[stored * self.stride..(stored + 1) * self.stride]
    }
}

/// Everything the explicit right-hand side of one row needs.
pub(super) struct RhsInputs<'a> {
    pub(super) u: Rows<'a>,
    pub(super) v: Rows<'a>,
    pub(super) coef: RhsCoef,
    /// Body force along x (N/m^3).
    pub(super) fx: f64,
    /// Wall-velocity terms of the first and last u rows (N/m^3).
    pub(super) bc_bottom: f64,
    pub(super) bc_top: f64,
    pub(super) force: Option<(&'a Field, &'a Field)>,
}

impl RhsInputs<'_> {
    /// Right-hand side of u row `j` into `out` (`nx`); `np` is the padded
    /// row of N(u) at u points (old on entry, new on exit).
    #[inline]
    pub(super) fn u_row(&self, j: usize, np: &mut [f64], out: &mut [f64]) {
        let (u, v) = (self.u, self.v);
        // Padded rows: u_{j-1}, u_j, u_{j+1}, v_j, v_{j+1}.
        let rows = UStencil {
            um: u.padded(j),
            uc: u.padded(j + 1),
            up: u.padded(j + 2),
            vs: v.padded(j + 1),
            vn: v.padded(j + 2),
        };
        let mut extra = self.fx;
        if j == 0 {
            extra += self.bc_bottom;
        }
        if j == u.rows - 1 {
            extra += self.bc_top;
        }
        rhs_u_row(
            &rows,
            &self.coef,
            extra,
            self.force.map(|f| f.0.row(j)),
            np,
            out,
        );
    }

    /// Right-hand side of v row `j` into `out`; `np` as for [`RhsInputs::u_row`].
    #[inline]
    pub(super) fn v_row(&self, j: usize, np: &mut [f64], out: &mut [f64]) {
        let (u, v) = (self.u, self.v);
        // Padded rows: v_{j-1}, v_j, v_{j+1}, u_{j-1}, u_j.
        let rows = VStencil {
            vm: v.padded(j),
            vc: v.padded(j + 1),
            vp: v.padded(j + 2),
            us: u.padded(j),
            un: u.padded(j + 1),
        };
        rhs_v_row(&rows, &self.coef, self.force.map(|f| f.1.row(j)), np, out);
    }
}

/// The change of one periodic row of the advection history under a frame
/// boost by `c` (m/s): `o_i -= c (r_{i+1} - r_{i-1}) inv2h`, `inv2h = 1/(2h)`
/// (1/m). The two end cells wrap; the interior loop has no index
/// arithmetic (the `% nx` of the plain loop made `boost` about 7 % of a
/// particle step, perf on `particle-center-elliptic`). Same operations in
/// the same order as that loop, so the same bits. Needs `nx >= 3` (a
/// [`Grid`] has at least 4 cells along x).
fn shift_advection_row(r: &[f64], o: &mut [f64], c: f64, inv2h: f64) {
    let nx = r.len();
    debug_assert!(nx >= 3, "a periodic row of {nx} cells");
    o[0] -= c * (r[1] - r[nx - 1]) * inv2h;
    for i in 1..nx - 1 {
        o[i] -= c * (r[i + 1] - r[i - 1]) * inv2h;
    }
    o[nx - 1] -= c * (r[0] - r[nx - 2]) * inv2h;
}

impl FluidSolver {
    /// Plans and factors everything for `grid` and `params`.
    pub fn new(grid: &Grid, params: FluidParams) -> Self {
        let (nx, ny, h) = (grid.nx, grid.ny, grid.h);
        let nk = nx / 2 + 1;
        let alpha = params.density / params.dt;
        let beta = -0.5 * params.viscosity;
        let (bu, bv, bp) = if grid.periodic_y {
            (
                YBoundary::Periodic,
                YBoundary::Periodic,
                YBoundary::Periodic,
            )
        } else {
            (
                YBoundary::Walls { end_extra: -1.0 },
                YBoundary::Walls { end_extra: 0.0 },
                YBoundary::Walls { end_extra: 1.0 },
            )
        };
        let v_unknowns = if grid.periodic_y { ny } else { ny - 1 };
        let fft = RowFft::new(nx);
        let mut dxp = Vec::with_capacity(nk);
        let mut dxm = Vec::with_capacity(nk);
        for k in 0..nk {
            let th = 2.0 * std::f64::consts::PI * k as f64 / nx as f64;
            let e = Complex64::from_polar(1.0, th);
            dxp.push((e - 1.0) / h);
            dxm.push((1.0 - e.conj()) / h);
        }
        let sweeps = (!grid.periodic_y).then(|| WallSweeps {
            u: WallFactors::bottom_up(nx, ny, h, alpha, beta, -1.0),
            v: WallFactors::bottom_up(nx, ny - 1, h, alpha, beta, 0.0),
            p: WallFactors::top_down(nx, ny, h, 0.0, 1.0, 1.0),
            dxp: DxPlanes::new(&dxp),
            dxm: DxPlanes::new(&dxm),
            zero: vec![Complex64::new(0.0, 0.0); nk],
        });
        Self {
            sweeps,
            split: None,
            rows_out: vec![Complex64::new(0.0, 0.0); 8 * nk],
            grid: grid.clone(),
            ys_u: YSolver::new(nx, ny, h, alpha, beta, bu),
            ys_v: YSolver::new(nx, v_unknowns, h, alpha, beta, bv),
            ys_p: YSolver::new(nx, ny, h, 0.0, 1.0, bp),
            buf_u: RowBuffers::new(&fft, ny),
            buf_v: RowBuffers::new(&fft, grid.v_rows()),
            su: vec![Complex64::new(0.0, 0.0); ny * nk],
            sv: vec![Complex64::new(0.0, 0.0); grid.v_rows() * nk],
            sphi: vec![Complex64::new(0.0, 0.0); ny * nk],
            sdiv: vec![Complex64::new(0.0, 0.0); ny * nk],
            dxp,
            dxm,
            fft,
            params,
        }
    }

    /// The parameters the solver was factored for.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }

    /// Add `du` (m/s) to both walls' velocities: a change of frame (the
    /// factored solves do not depend on the wall velocities).
    pub fn add_wall_velocity(&mut self, du: f64) {
        self.params.wall_bottom += du;
        self.params.wall_top += du;
    }

    /// Galilean boost of the solve along x: the frame's speed grows by `c`
    /// (m/s), so the fluid's (ghosts included) and the walls' velocities
    /// fall by `c`; the pressure is frame-invariant and kept. The AB2
    /// history `N(u^n)` becomes that of `u^n - c`: in the divergence form of
    /// [`super::advection`], `N_u(u - c) = N_u(u) - c (u_{i+1} - u_{i-1})/2h`
    /// (exactly, where `u^n` is discretely divergence-free) and
    /// `N_v(u - c) = N_v(u) - c (v_{i+1} - v_{i-1})/2h`. `start` is
    /// `(u^n, v^n)`, the velocity the history was computed from: the state
    /// at the start of the last step.
    pub fn boost(&mut self, state: &mut FluidState, c: f64, start: (&Field, &Field)) {
        if c == 0.0 {
            return;
        }
        if state.has_prev {
            let inv2h = 0.5 / self.grid.h;
            let pairs = [(start.0, &mut state.nu_prev), (start.1, &mut state.nv_prev)];
            for (f, n) in pairs {
                let nx = f.nx;
                for j in 0..f.rows {
                    let (r, o) = (f.row(j), n.row_mut(j));
                    shift_advection_row(&r[..nx], &mut o[..nx], c, inv2h);
                }
            }
        }
        for u in &mut state.u.data {
            *u -= c;
        }
        self.add_wall_velocity(-c);
    }

    /// The time step (s) the solver was factored for.
    pub fn dt(&self) -> f64 {
        self.params.dt
    }

    /// The linear step from rest of this solver: the same grid, density,
    /// viscosity and `dt`, with no drive, walls at rest and advection off.
    /// Its response to a force density is the operator `B` of the step
    /// mobility `M = J B S` (see `coupling`).
    pub fn linear_step(&self) -> FluidSolver {
        FluidSolver::new(
            &self.grid,
            FluidParams {
                body_force_x: 0.0,
                wall_bottom: 0.0,
                wall_top: 0.0,
                advection: false,
                pressure_predictor: PressurePredictor::Previous,
                ..self.params.clone()
            },
        )
    }

    /// First stored v row that is an unknown, and how many there are.
    pub(super) fn v_unknown_rows(&self) -> (usize, usize) {
        if self.grid.periodic_y {
            (0, self.grid.ny)
        } else {
            (1, self.grid.ny - 1)
        }
    }

    /// Ghost rule for u.
    fn u_ghosts(&self) -> GhostY {
        if self.grid.periodic_y {
            GhostY::Periodic
        } else {
            GhostY::Dirichlet {
                bottom: self.params.wall_bottom,
                top: self.params.wall_top,
            }
        }
    }

    /// Ghost rule for v.
    fn v_ghosts(&self) -> GhostY {
        if self.grid.periodic_y {
            GhostY::Periodic
        } else {
            GhostY::Zero
        }
    }

    /// Fill the ghost layers of `state.u` and `state.v` (for interpolation, diagnostics).
    pub fn fill_velocity_ghosts(&self, state: &mut FluidState) {
        fill_ghosts(&mut state.u, self.u_ghosts());
        fill_ghosts(&mut state.v, self.v_ghosts());
    }

    /// Advance `state` by one step of [`FluidSolver::dt`], with an optional extra
    /// body-force density `(f_u, f_v)` (N/m^3) on the u and v points (immersed bodies).
    ///
    /// With walls this runs the fused sweeps (`step_walls` in `fused.rs`, on
    /// two threads the two-band step of `split.rs`); periodic y takes the
    /// pass-by-pass reference step (`step_passes` in `reference.rs`).
    ///
    /// With [`PressurePredictor::Extrapolated`] the predictor's pressure is
    /// `2 p^{n-1/2} - p^{n-3/2}` (after the first step), and the step's
    /// increment is added to it.
    pub fn step(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
        if self.params.pressure_predictor == PressurePredictor::Extrapolated {
            extrapolate_pressure(state);
        }
        if self.sweeps.is_some() {
            self.step_walls(state, force);
        } else {
            self.step_passes(state, force);
        }
        state.steps += 1;
    }

    /// Coefficients of the explicit right-hand side for the current state.
    pub(super) fn rhs_coef(&self, has_prev: bool) -> RhsCoef {
        let p = &self.params;
        let inv_h = 1.0 / self.grid.h;
        let (w_old, w_new) = if has_prev { (0.5, 1.5) } else { (0.0, 1.0) };
        RhsCoef {
            a: p.density / p.dt,
            hm: 0.5 * p.viscosity,
            inv_h,
            inv_h2: inv_h * inv_h,
            rho: p.density,
            w_new,
            w_old,
            adv: p.advection,
        }
    }

    /// Inputs of the explicit right-hand sides (ghosts of `u`, `v` filled).
    pub(super) fn rhs_inputs<'a>(
        &self,
        u: Rows<'a>,
        v: Rows<'a>,
        has_prev: bool,
        force: Option<(&'a Field, &'a Field)>,
    ) -> RhsInputs<'a> {
        let p = &self.params;
        let coef = self.rhs_coef(has_prev);
        // Wall velocity enters the u rows next to a wall through the ghost
        // `2 U - u`: `mu/2 * 2 U / h^2` (the `-u` part sits in the operator).
        let (bc_bottom, bc_top) = if self.grid.periodic_y {
            (0.0, 0.0)
        } else {
            (
                coef.hm * 2.0 * p.wall_bottom * coef.inv_h2,
                coef.hm * 2.0 * p.wall_top * coef.inv_h2,
            )
        };
        RhsInputs {
            u,
            v,
            coef,
            fx: p.body_force_x,
            bc_bottom,
            bc_top,
            force,
        }
    }

    /// The pressure p^{n-1/2} in physical space (Pa), cell-centred, mean arbitrary.
    pub fn pressure(&mut self, state: &FluidState) -> Field {
        let mut out = self.grid.new_p();
        self.sphi.copy_from_slice(&state.p_hat);
        let ny = self.grid.ny;
        let scale = 1.0 / self.grid.nx as f64;
        inverse_field(
            &self.fft,
            &mut self.sphi,
            0,
            ny,
            &mut out,
            scale,
            &mut self.buf_u,
        );
        out
    }

    /// Set p^{n-1/2} from a physical cell-centred field (Pa), e.g. an exact initial pressure.
    pub fn set_pressure(&mut self, state: &mut FluidState, p: &Field) {
        let ny = self.grid.ny;
        forward_field(&self.fft, p, 0, ny, &mut state.p_hat, &mut self.buf_u);
    }

    /// Four batched row FFTs of the grid (forward and inverse for u and v):
    /// the transform floor of any FFT-based step, for benchmarks.
    pub fn transform_floor(&mut self, state: &mut FluidState) {
        let (v0, vn) = self.v_unknown_rows();
        let nk = self.grid.nx / 2 + 1;
        let ny = self.grid.ny;
        forward_field(&self.fft, &state.u, 0, ny, &mut self.su, &mut self.buf_u);
        forward_field(
            &self.fft,
            &state.v,
            v0,
            vn,
            &mut self.sv[v0 * nk..],
            &mut self.buf_v,
        );
        inverse_field(
            &self.fft,
            &mut self.su,
            0,
            ny,
            &mut state.u,
            1.0,
            &mut self.buf_u,
        );
        inverse_field(
            &self.fft,
            &mut self.sv[v0 * nk..],
            v0,
            vn,
            &mut state.v,
            1.0,
            &mut self.buf_v,
        );
    }
}

/// `p_hat <- 2 p_hat - p_hat_prev` and `p_hat_prev <- ` the old `p_hat`
/// (Pa, unnormalised transforms); on the first call only the copy, so the
/// first step uses `p^{n-1/2}`.
fn extrapolate_pressure(state: &mut FluidState) {
    if state.p_hat_prev.is_empty() {
        state.p_hat_prev.extend_from_slice(&state.p_hat);
    } else {
        for (p, q) in state.p_hat.iter_mut().zip(state.p_hat_prev.iter_mut()) {
            let now = *p;
            *p = 2.0 * now - *q;
            *q = now;
        }
    }
}

//! The second-order incremental projection step (Brown, Cortez & Minion 2001 style):
//!
//! ```text
//! rho (u* - u^n)/dt + rho [3/2 N(u^n) - 1/2 N(u^{n-1})] = -grad p^{n-1/2} + mu/2 lap(u* + u^n) + f
//! lap phi = (rho/dt) div u*            (Neumann at walls, periodic in x)
//! u^{n+1} = u* - (dt/rho) grad phi,    p^{n+1/2} = p^{n-1/2} + phi - (mu dt/(2 rho)) lap phi
//! ```
//!
//! Everything between the two pairs of transforms happens in Fourier space
//! along x: the right-hand sides of u and v are assembled in physical space
//! and transformed (2 forward FFTs), the two Helmholtz solves, the divergence,
//! the Poisson solve, the correction and the pressure update are done per
//! wavenumber, and only u and v are transformed back (2 inverse FFTs). The
//! pressure lives in Fourier space for good. That is the transform floor of
//! any FFT-based step.

use super::advection::{RhsCoef, UStencil, VStencil, rhs_u_row, rhs_v_row};
use super::fast_solver::{
    GhostY, RowBuffers, RowFft, YBoundary, YSolver, fill_ghosts, forward_field, inverse_field,
};
use crate::grid::{Field, Grid};
use rayon::prelude::*;
use realfft::num_complex::Complex64;

/// Physical and numerical parameters of the fluid step (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct FluidParams {
    /// Density rho (kg/m^3).
    pub density: f64,
    /// Dynamic viscosity mu (Pa s).
    pub viscosity: f64,
    /// Time step (s).
    pub dt: f64,
    /// Constant body force along x, the driving pressure gradient `-dp/dx` (N/m^3).
    pub body_force_x: f64,
    /// Tangential velocity of the wall at y = 0 (m/s).
    pub wall_bottom: f64,
    /// Tangential velocity of the wall at y = H (m/s).
    pub wall_top: f64,
    /// Whether the nonlinear advection term is included.
    pub advection: bool,
}

/// The evolving fluid state: velocities in physical space, pressure in
/// (unnormalised) Fourier space along x, and the advection history for AB2.
#[derive(Debug, Clone)]
pub struct FluidState {
    /// x-velocity on vertical faces (m/s).
    pub u: Field,
    /// y-velocity on horizontal faces (m/s); wall rows stay zero.
    pub v: Field,
    /// Pressure p^{n-1/2}, row-wise real FFT (unnormalised), `ny * (nx/2+1)`.
    pub p_hat: Vec<Complex64>,
    /// Advection term N(u^{n-1}) at u points.
    pub nu_prev: Field,
    /// Advection term N(u^{n-1}) at v points.
    pub nv_prev: Field,
    /// Whether `n*_prev` hold a previous step (false: first step is forward Euler in N).
    pub has_prev: bool,
    /// Steps taken.
    pub steps: u64,
}

impl FluidState {
    /// Fluid at rest on `grid`.
    pub fn at_rest(grid: &Grid) -> Self {
        let nk = grid.nx / 2 + 1;
        Self {
            u: grid.new_u(),
            v: grid.new_v(),
            p_hat: vec![Complex64::new(0.0, 0.0); grid.ny * nk],
            nu_prev: grid.new_u(),
            nv_prev: grid.new_v(),
            has_prev: false,
            steps: 0,
        }
    }
}

/// Exact Poiseuille centreline velocity `f H^2 / (8 mu)` (m/s) for a body force `f` (N/m^3).
pub fn poiseuille_u_max(body_force: f64, height: f64, viscosity: f64) -> f64 {
    body_force * height * height / (8.0 * viscosity)
}

/// Body force `8 mu u_max / H^2` (N/m^3) that drives a Poiseuille flow with centreline speed `u_max`.
pub fn body_force_for_u_max(u_max: f64, height: f64, viscosity: f64) -> f64 {
    8.0 * viscosity * u_max / (height * height)
}

/// The fluid solver: grid, parameters, FFT plans, factored y-solvers and scratch.
pub struct FluidSolver {
    /// The grid.
    pub grid: Grid,
    /// The parameters (change `dt` only through [`FluidSolver::new`]).
    pub params: FluidParams,
    fft: RowFft,
    ys_u: YSolver,
    ys_v: YSolver,
    ys_p: YSolver,
    buf_u: RowBuffers,
    buf_v: RowBuffers,
    su: Vec<Complex64>,
    sv: Vec<Complex64>,
    sphi: Vec<Complex64>,
    sdiv: Vec<Complex64>,
    /// `(e^{i theta_k} - 1)/h`: forward difference along x in Fourier space.
    dxp: Vec<Complex64>,
    /// `(1 - e^{-i theta_k})/h`: backward difference along x in Fourier space.
    dxm: Vec<Complex64>,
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
        Self {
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

    /// First stored v row that is an unknown, and how many there are.
    fn v_unknown_rows(&self) -> (usize, usize) {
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

    /// Advance `state` by one step of `params.dt`, with an optional extra body-force
    /// density `(f_u, f_v)` (N/m^3) on the u and v points (immersed bodies).
    pub fn step(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
        self.fill_velocity_ghosts(state);
        let g = &self.grid;
        let p = &self.params;
        let (nx, ny, h) = (g.nx, g.ny, g.h);
        let nk = nx / 2 + 1;
        let inv_h = 1.0 / h;
        let inv_h2 = inv_h * inv_h;
        let a = p.density / p.dt;
        let hm = 0.5 * p.viscosity;
        let rho = p.density;
        let (w_old, w_new) = if state.has_prev {
            (0.5, 1.5)
        } else {
            (0.0, 1.0)
        };
        let adv = p.advection;
        let stride = state.u.stride;
        let walls = !g.periodic_y;
        let bc_bottom = if walls {
            hm * 2.0 * p.wall_bottom * inv_h2
        } else {
            0.0
        };
        let bc_top = if walls {
            hm * 2.0 * p.wall_top * inv_h2
        } else {
            0.0
        };
        let fx = p.body_force_x;
        let (v0, vn) = self.v_unknown_rows();

        let FluidState {
            u,
            v,
            nu_prev,
            nv_prev,
            p_hat,
            ..
        } = state;
        let (u, v) = (&*u, &*v);
        let fft = &self.fft;

        // 1. Right-hand side of u, assembled row by row and transformed at once.
        let ud = &u.data;
        let vd = &v.data;
        let row = |_: &[f64], j: usize| j * stride..(j + 1) * stride;
        let coef = RhsCoef {
            a,
            hm,
            inv_h,
            inv_h2,
            rho,
            w_new,
            w_old,
            adv,
        };
        {
            let nprev = &mut nu_prev.data[stride..(ny + 1) * stride];
            self.buf_u
                .par_rows(ny)
                .zip(self.su.par_chunks_mut(nk))
                .zip(nprev.par_chunks_mut(stride))
                .for_each(|(((j, (work, scratch)), out), np)| {
                    // Padded rows: u_{j-1}, u_j, u_{j+1}, v_j, v_{j+1}.
                    let rows = UStencil {
                        um: &ud[row(ud, j)],
                        uc: &ud[row(ud, j + 1)],
                        up: &ud[row(ud, j + 2)],
                        vs: &vd[row(vd, j + 1)],
                        vn: &vd[row(vd, j + 2)],
                    };
                    let mut extra = fx;
                    if j == 0 {
                        extra += bc_bottom;
                    }
                    if j == ny - 1 {
                        extra += bc_top;
                    }
                    rhs_u_row(&rows, &coef, extra, force.map(|f| f.0.row(j)), np, work);
                    fft.forward_row(work, out, scratch);
                });
        }
        // 2. Right-hand side of v on its unknown rows.
        {
            let nprev = &mut nv_prev.data[(v0 + 1) * stride..(v0 + vn + 1) * stride];
            self.buf_v
                .par_rows(vn)
                .zip(self.sv[v0 * nk..(v0 + vn) * nk].par_chunks_mut(nk))
                .zip(nprev.par_chunks_mut(stride))
                .for_each(|(((r0, (work, scratch)), out), np)| {
                    let j = v0 + r0;
                    // Padded rows: v_{j-1}, v_j, v_{j+1}, u_{j-1}, u_j.
                    let rows = VStencil {
                        vm: &vd[row(vd, j)],
                        vc: &vd[row(vd, j + 1)],
                        vp: &vd[row(vd, j + 2)],
                        us: &ud[row(ud, j)],
                        un: &ud[row(ud, j + 1)],
                    };
                    rhs_v_row(&rows, &coef, force.map(|f| f.1.row(j)), np, work);
                    fft.forward_row(work, out, scratch);
                });
        }
        if adv {
            state.has_prev = true;
        }

        // 3. Subtract grad p^{n-1/2} (Fourier space).
        let dxm = &self.dxm;
        let dxp = &self.dxp;
        self.su
            .par_chunks_mut(nk)
            .zip(p_hat.par_chunks(nk))
            .for_each(|(s, ph)| {
                for ((s, ph), d) in s.iter_mut().zip(ph).zip(dxm) {
                    *s -= d * ph;
                }
            });
        {
            let ph = &*p_hat;
            self.sv[v0 * nk..(v0 + vn) * nk]
                .par_chunks_mut(nk)
                .enumerate()
                .for_each(|(r, s)| {
                    let j = v0 + r;
                    let jm = if j == 0 { ny - 1 } else { j - 1 };
                    let (pc, pm) = (&ph[j * nk..(j + 1) * nk], &ph[jm * nk..(jm + 1) * nk]);
                    for ((s, pc), pm) in s.iter_mut().zip(pc).zip(pm) {
                        *s -= (pc - pm) * inv_h;
                    }
                });
        }

        // 4. Helmholtz solves for u* and v* (independent: in parallel).
        {
            let (ys_u, ys_v) = (&mut self.ys_u, &mut self.ys_v);
            let su = &mut self.su;
            let sv = &mut self.sv[v0 * nk..(v0 + vn) * nk];
            rayon::join(|| ys_u.solve(su), || ys_v.solve(sv));
        }

        // 5. Divergence of u*, Poisson right-hand side rho/dt div u*.
        {
            let vrows = g.v_rows();
            let sv = &self.sv;
            let su = &self.su;
            self.sdiv
                .par_chunks_mut(nk)
                .zip(self.sphi.par_chunks_mut(nk))
                .enumerate()
                .for_each(|(j, (dv, ph))| {
                    let jp = if j + 1 == vrows { 0 } else { j + 1 };
                    let uc = &su[j * nk..(j + 1) * nk];
                    let vc = &sv[j * nk..(j + 1) * nk];
                    let vp = &sv[jp * nk..(jp + 1) * nk];
                    for (((((dv, ph), uc), vc), vp), dx) in dv
                        .iter_mut()
                        .zip(ph.iter_mut())
                        .zip(uc)
                        .zip(vc)
                        .zip(vp)
                        .zip(dxp)
                    {
                        let d = dx * uc + (vp - vc) * inv_h;
                        *dv = d;
                        *ph = d * a;
                    }
                });
        }
        self.ys_p.solve(&mut self.sphi);

        // 6. Projection and pressure update, one pass over the rows.
        let c = p.dt / p.density;
        {
            let sphi = &self.sphi;
            let sv_rows = self.sv[v0 * nk..(v0 + vn) * nk].par_chunks_mut(nk);
            // u and p on every row; v on its unknown rows (row j of v pairs with phi rows j, j-1).
            self.su
                .par_chunks_mut(nk)
                .zip(p_hat.par_chunks_mut(nk))
                .zip(self.sdiv.par_chunks(nk))
                .enumerate()
                .for_each(|(j, ((s, pp), dv))| {
                    let ph = &sphi[j * nk..(j + 1) * nk];
                    for ((((s, pp), dv), ph), d) in
                        s.iter_mut().zip(pp.iter_mut()).zip(dv).zip(ph).zip(dxm)
                    {
                        *s -= d * ph * c;
                        *pp += ph - dv * hm;
                    }
                });
            sv_rows.enumerate().for_each(|(r, s)| {
                let j = v0 + r;
                let jm = if j == 0 { ny - 1 } else { j - 1 };
                let (pc, pm) = (&sphi[j * nk..(j + 1) * nk], &sphi[jm * nk..(jm + 1) * nk]);
                let ch = c * inv_h;
                for ((s, pc), pm) in s.iter_mut().zip(pc).zip(pm) {
                    *s -= (pc - pm) * ch;
                }
            });
        }

        // 7. Back to physical space.
        let scale = 1.0 / nx as f64;
        inverse_field(
            fft,
            &mut self.su,
            0,
            ny,
            &mut state.u,
            scale,
            &mut self.buf_u,
        );
        inverse_field(
            fft,
            &mut self.sv[v0 * nk..],
            v0,
            vn,
            &mut state.v,
            scale,
            &mut self.buf_v,
        );
        state.steps += 1;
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

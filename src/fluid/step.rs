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
    GhostY, RowBuffers, RowFft, WallFactors, YBoundary, YSolver, fill_ghosts, forward_field,
    inverse_field,
};
use super::simd::{Lanes, as_f64, as_f64_mut, avx2_dispatch, complex_planes};
use super::team::{Shared, SpinBarrier, share};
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
    /// Factors of the fused sweeps (walls only).
    sweeps: Option<WallSweeps>,
}

/// Thomas factors of the three wall-bounded solves, ordered for the fused
/// sweeps of [`FluidSolver::step_walls`]: u and v eliminated bottom up, the
/// Poisson problem top down.
struct WallSweeps {
    u: WallFactors,
    v: WallFactors,
    p: WallFactors,
    /// `D_x^+` and `D_x^-` as planes for [`Lanes::cmul`].
    dxp: DxPlanes,
    dxm: DxPlanes,
    /// A zero spectral row, the value beyond the first or last row.
    zero: Vec<Complex64>,
}

/// The values of a [`Field`], ghosts included, as a plain slice (also what
/// the workers of a parallel step read through a [`Shared`] view).
#[derive(Clone, Copy)]
struct Rows<'a> {
    data: &'a [f64],
    stride: usize,
    rows: usize,
}

impl<'a> Rows<'a> {
    fn of(f: &'a Field) -> Self {
        Self {
            data: &f.data,
            stride: f.stride,
            rows: f.rows,
        }
    }

    /// Stored row `stored` with its ghost cells: interior row `stored - 1`
    /// (`stored = 0` and `rows + 1` are the ghost rows).
    #[inline]
    fn padded(&self, stored: usize) -> &'a [f64] {
        &self.data[stored * self.stride..(stored + 1) * self.stride]
    }
}

/// Everything the explicit right-hand side of one row needs.
struct RhsInputs<'a> {
    u: Rows<'a>,
    v: Rows<'a>,
    coef: RhsCoef,
    /// Body force along x (N/m^3).
    fx: f64,
    /// Wall-velocity terms of the first and last u rows (N/m^3).
    bc_bottom: f64,
    bc_top: f64,
    force: Option<(&'a Field, &'a Field)>,
}

impl RhsInputs<'_> {
    /// Right-hand side of u row `j` into `out` (`nx`); `np` is the padded
    /// row of N(u) at u points (old on entry, new on exit).
    #[inline]
    fn u_row(&self, j: usize, np: &mut [f64], out: &mut [f64]) {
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
    fn v_row(&self, j: usize, np: &mut [f64], out: &mut [f64]) {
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

/// Row `j` of `a` (`nk` values a row), mutable, and row `j + 1`, or `zero` past the end.
#[inline]
fn row_and_next<'a, T>(
    a: &'a mut [T],
    nk: usize,
    j: usize,
    zero: &'a [T],
) -> (&'a mut [T], &'a [T]) {
    let (lo, hi) = a.split_at_mut((j + 1) * nk);
    let next = if hi.len() >= nk { &hi[..nk] } else { zero };
    (&mut lo[j * nk..], next)
}

/// Row `j` of `a`, mutable, and row `j - 1`, or `zero` for `j = 0`.
#[inline]
fn row_and_prev<'a, T>(
    a: &'a mut [T],
    nk: usize,
    j: usize,
    zero: &'a [T],
) -> (&'a mut [T], &'a [T]) {
    let (lo, hi) = a.split_at_mut(j * nk);
    let prev = if j == 0 { zero } else { &lo[(j - 1) * nk..] };
    (&mut hi[..nk], prev)
}

/// Scalars of the fused sweeps.
struct SweepCoef {
    /// `rho/dt`.
    a: f64,
    /// `1/h`.
    inv_h: f64,
    /// Off-diagonals of the u, v and Poisson systems.
    off_u: f64,
    off_v: f64,
    off_p: f64,
    /// `dt/rho` and `dt/(rho h)`.
    c: f64,
    ch: f64,
    /// `mu/2`.
    hm: f64,
    /// Factor applied to the final u, v coefficients (the `1/nx` of the inverse FFT, or 1).
    scale: f64,
}

/// Runs the block kernel `$f::<L>(args.., i)` over the f64 offsets `0..$m` of
/// interleaved complex rows: blocks of 8 doubles (two AVX2 vectors), each
/// closed by [`block_boundary`](super::simd::block_boundary), then single
/// complex numbers for the tail.
macro_rules! over_blocks {
    ($m:expr, $f:ident $(::<$g:ident>)? ($($a:expr),* $(,)?)) => {{
        let m = $m;
        let mut i = 0;
        while i + 8 <= m {
            $f::<$($g,)? 8>($($a,)* i);
            $crate::fluid::simd::block_boundary();
            i += 8;
        }
        while i < m {
            $f::<$($g,)? 2>($($a,)* i);
            i += 2;
        }
    }};
}

/// A complex x-derivative factor `D_x^{+/-}` as the planes of [`Lanes::cmul`].
struct DxPlanes {
    re: Vec<f64>,
    im: Vec<f64>,
}

impl DxPlanes {
    fn new(d: &[Complex64]) -> Self {
        let (re, im) = complex_planes(d);
        Self { re, im }
    }

    /// The factors of wavenumbers `k0..k1`.
    #[inline]
    fn view(&self, k0: usize, k1: usize) -> DxView<'_> {
        DxView {
            re: &self.re[2 * k0..2 * k1],
            im: &self.im[2 * k0..2 * k1],
        }
    }
}

/// [`DxPlanes`] of a range of wavenumbers, offsets counted from its start.
#[derive(Clone, Copy)]
struct DxView<'a> {
    re: &'a [f64],
    im: &'a [f64],
}

impl DxView<'_> {
    /// `D x` for the `L` doubles of `x` at offset `i`.
    #[inline(always)]
    fn apply<const L: usize>(&self, x: Lanes<L>, i: usize) -> Lanes<L> {
        x.cmul(Lanes::load(self.re, i), Lanes::load(self.im, i))
    }
}

avx2_dispatch!(
    /// Sweep 1, u row: `d_j = rhs_j - D_x^- p_j`, then `d'_j = (d_j - off d'_{j-1}) inv_j` in `s`.
    /// All rows are f64 views of complex rows; `inv` has one value per wavenumber.
    fn eliminate_u_row(s: &mut [f64], prev: &[f64], p: &[f64], dxm: &DxView<'_>, inv: &[f64], off: f64)
        => eliminate_u_impl
);

#[inline(always)]
fn eliminate_u_impl(
    s: &mut [f64],
    prev: &[f64],
    p: &[f64],
    dxm: &DxView<'_>,
    inv: &[f64],
    off: f64,
) {
    #[inline(always)]
    fn block<const L: usize>(
        s: &mut [f64],
        prev: &[f64],
        p: &[f64],
        dxm: &DxView<'_>,
        inv: &[f64],
        off: f64,
        i: usize,
    ) {
        let d = Lanes::<L>::load(s, i) - dxm.apply(Lanes::load(p, i), i);
        ((d - Lanes::load(prev, i) * off) * Lanes::load_dup(inv, i)).store(s, i);
    }
    let m = s.len();
    let (prev, p, inv) = (&prev[..m], &p[..m], &inv[..m / 2]);
    over_blocks!(m, block(s, prev, p, dxm, inv, off));
}

avx2_dispatch!(
    /// Sweep 1, v row: `d_j = rhs_j - (p_j - p_{j-1})/h`, then
    /// `d'_j = (d_j - off d'_{j-1}) inv_j` in `s`; `p = [p_j, p_{j-1}]` (f64 views).
    fn eliminate_v_row(s: &mut [f64], prev: &[f64], p: [&[f64]; 2], inv_h: f64, inv: &[f64], off: f64)
        => eliminate_v_impl
);

#[inline(always)]
fn eliminate_v_impl(
    s: &mut [f64],
    prev: &[f64],
    p: [&[f64]; 2],
    inv_h: f64,
    inv: &[f64],
    off: f64,
) {
    #[inline(always)]
    fn block<const L: usize>(
        s: &mut [f64],
        prev: &[f64],
        [pc, pm]: [&[f64]; 2],
        inv_h: f64,
        inv: &[f64],
        off: f64,
        i: usize,
    ) {
        let d = Lanes::<L>::load(s, i) - (Lanes::load(pc, i) - Lanes::load(pm, i)) * inv_h;
        ((d - Lanes::load(prev, i) * off) * Lanes::load_dup(inv, i)).store(s, i);
    }
    let m = s.len();
    let (prev, inv) = (&prev[..m], &inv[..m / 2]);
    let p = p.map(|r| &r[..m]);
    over_blocks!(m, block(s, prev, p, inv_h, inv, off));
}

avx2_dispatch!(
    /// Sweep 2, row `j > 0`: back substitution of u* and v*
    /// (`x_j = d'_j - off inv_j x_{j+1}`), `div_j = D_x^+ u*_j + (v*_{j+1} - v*_j)/h`,
    /// and the top-down Poisson elimination `phi'_j = (rho/dt div_j - off phi'_{j+1}) inv_j`.
    /// `cur = [u_j, v_j, phi_j]`, `up` = the same at `j + 1`, `inv = [u, v, Poisson]` factors
    /// (f64 views of the complex rows; `inv` one value per wavenumber).
    fn descend_row(k: &SweepCoef, cur: [&mut [f64]; 3], up: [&[f64]; 3], inv: [&[f64]; 3], dxp: &DxView<'_>)
        => descend_impl::<true>
);
avx2_dispatch!(
    /// [`descend_row`] for row 0, whose lower v face is the wall (v = 0, not solved for).
    fn descend_row_wall(k: &SweepCoef, cur: [&mut [f64]; 3], up: [&[f64]; 3], inv: [&[f64]; 3], dxp: &DxView<'_>)
        => descend_impl::<false>
);

#[inline(always)]
fn descend_impl<const V: bool>(
    k: &SweepCoef,
    cur: [&mut [f64]; 3],
    up: [&[f64]; 3],
    inv: [&[f64]; 3],
    dxp: &DxView<'_>,
) {
    #[inline(always)]
    fn block<const V: bool, const L: usize>(
        k: &SweepCoef,
        [u, v, phi]: [&mut [f64]; 3],
        [u_up, v_up, phi_up]: [&[f64]; 3],
        [inv_u, inv_v, inv_p]: [&[f64]; 3],
        dxp: &DxView<'_>,
        i: usize,
    ) {
        let uk =
            Lanes::<L>::load(u, i) - Lanes::load(u_up, i) * (Lanes::load_dup(inv_u, i) * k.off_u);
        uk.store(u, i);
        let v_up = Lanes::load(v_up, i);
        let mut vk = Lanes::load(v, i);
        if V {
            vk = vk - v_up * (Lanes::load_dup(inv_v, i) * k.off_v);
            vk.store(v, i);
        }
        let div = dxp.apply(uk, i) + (v_up - vk) * k.inv_h;
        ((div * k.a - Lanes::load(phi_up, i) * k.off_p) * Lanes::load_dup(inv_p, i)).store(phi, i);
    }
    let [u, v, phi] = cur;
    let m = u.len();
    let (v, phi) = (&mut v[..m], &mut phi[..m]);
    let up = up.map(|r| &r[..m]);
    let inv = inv.map(|r| &r[..m / 2]);
    over_blocks!(
        m,
        block::<V>(k, [&mut *u, &mut *v, &mut *phi], up, inv, dxp)
    );
}

avx2_dispatch!(
    /// Sweep 3, row `j > 0`: Poisson back substitution `phi_j = phi'_j - off inv_j phi_{j-1}`,
    /// `p_j += phi_j - (mu/2) div_j` with `div_j` from u*, v*, and the projection
    /// `u_j -= (dt/rho) D_x^- phi_j`, `v_j -= (dt/rho) (phi_j - phi_{j-1})/h`, both times `scale`.
    /// `cur = [phi_j, u_j, v_j, p_j]`, `near = [phi_{j-1} (final), v*_{j+1}]`, `d = [D_x^+, D_x^-]`
    /// (f64 views of the complex rows; `inv_p` one value per wavenumber).
    fn ascend_row(k: &SweepCoef, cur: [&mut [f64]; 4], near: [&[f64]; 2], inv_p: &[f64], d: [&DxView<'_>; 2])
        => ascend_impl::<true>
);
avx2_dispatch!(
    /// [`ascend_row`] for row 0, whose lower v face is the wall (left untouched).
    fn ascend_row_wall(k: &SweepCoef, cur: [&mut [f64]; 4], near: [&[f64]; 2], inv_p: &[f64], d: [&DxView<'_>; 2])
        => ascend_impl::<false>
);

#[inline(always)]
fn ascend_impl<const V: bool>(
    k: &SweepCoef,
    cur: [&mut [f64]; 4],
    near: [&[f64]; 2],
    inv_p: &[f64],
    d: [&DxView<'_>; 2],
) {
    #[inline(always)]
    fn block<const V: bool, const L: usize>(
        k: &SweepCoef,
        [phi, u, v, p]: [&mut [f64]; 4],
        [phi_dn, v_up]: [&[f64]; 2],
        inv_p: &[f64],
        [dxp, dxm]: [&DxView<'_>; 2],
        i: usize,
    ) {
        let phi_dn = Lanes::<L>::load(phi_dn, i);
        let ph = Lanes::load(phi, i) - phi_dn * (Lanes::load_dup(inv_p, i) * k.off_p);
        ph.store(phi, i);
        let (uk, vk) = (Lanes::load(u, i), Lanes::load(v, i));
        let div = dxp.apply(uk, i) + (Lanes::load(v_up, i) - vk) * k.inv_h;
        (Lanes::load(p, i) + (ph - div * k.hm)).store(p, i);
        ((uk - dxm.apply(ph, i) * k.c) * k.scale).store(u, i);
        if V {
            ((vk - (ph - phi_dn) * k.ch) * k.scale).store(v, i);
        }
    }
    let [phi, u, v, p] = cur;
    let m = phi.len();
    let (u, v, p) = (&mut u[..m], &mut v[..m], &mut p[..m]);
    let near = near.map(|r| &r[..m]);
    let inv_p = &inv_p[..m / 2];
    over_blocks!(
        m,
        block::<V>(k, [&mut *phi, &mut *u, &mut *v, &mut *p], near, inv_p, d)
    );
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
    ///
    /// With walls this runs the fused sweeps of [`FluidSolver::step_walls`];
    /// periodic y takes the pass-by-pass path [`FluidSolver::step_passes`].
    pub fn step(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
        if self.sweeps.is_some() {
            self.step_walls(state, force);
        } else {
            self.step_passes(state, force);
        }
        state.steps += 1;
    }

    /// Coefficients of the explicit right-hand side for the current state.
    fn rhs_coef(&self, has_prev: bool) -> RhsCoef {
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
    fn rhs_inputs<'a>(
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

    /// The scalars of the fused sweeps for the current state.
    fn sweep_coef(&self, coef: &RhsCoef) -> SweepCoef {
        let sw = self.sweeps.as_ref().expect("walls");
        let c = self.params.dt / self.params.density;
        SweepCoef {
            a: coef.a,
            inv_h: coef.inv_h,
            off_u: sw.u.off,
            off_v: sw.v.off,
            off_p: sw.p.off,
            c,
            ch: c * coef.inv_h,
            hm: coef.hm,
            scale: 1.0 / self.grid.nx as f64,
        }
    }

    /// The step between walls as three sweeps over the rows of the spectral
    /// arrays (`[row][k]`), each row read once a sweep while it is in cache:
    ///
    /// 1. ascending `j` (u and v independently): right-hand side of the row,
    ///    its FFT, `- grad p^{n-1/2}`, and the forward elimination of the
    ///    Helmholtz Thomas solve, `d'_j = (d_j - off d'_{j-1}) inv_j`;
    /// 2. descending `j`: back substitution `x_j = d'_j - off inv_j x_{j+1}` of
    ///    u* row j and v* row j; with u*_j, v*_j, v*_{j+1} final, the divergence
    ///    `div_j = D_x^+ u*_j + (v*_{j+1} - v*_j)/h` and the elimination of the
    ///    Poisson solve `lap phi = (rho/dt) div u*` from the top row down,
    ///    `phi'_j = (rho/dt div_j - off phi'_{j+1}) inv_j` (row 0 pinned at k = 0);
    /// 3. ascending `j`: Poisson back substitution `phi_j = phi'_j - off inv_j phi_{j-1}`,
    ///    the pressure update `p_j += phi_j - (mu/2) div_j` (div recomputed from
    ///    u*, v* before they are corrected), the projection
    ///    `u_j -= (dt/rho) D_x^- phi_j`, `v_j -= (dt/rho) (phi_j - phi_{j-1})/h`,
    ///    all times the `1/nx` of the inverse FFT, and the inverse FFTs of the
    ///    finished rows.
    ///
    /// With one thread that is [`FluidSolver::step_walls_serial`]; with more,
    /// [`FluidSolver::step_walls_team`] does the same arithmetic (bit for bit)
    /// in three phases split between the threads.
    ///
    /// The wall rows 0 and ny of `sv` stay zero throughout: they are the
    /// v = 0 boundary values the divergence of the wall cells reads.
    fn step_walls(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
        self.fill_velocity_ghosts(state);
        let team = rayon::current_num_threads();
        if team > 1 && team <= self.grid.ny {
            self.step_walls_team(state, force, team);
        } else {
            self.step_walls_serial(state, force);
        }
        if self.params.advection {
            state.has_prev = true;
        }
    }

    /// [`FluidSolver::step_walls`] on one thread, all three sweeps row by row.
    fn step_walls_serial(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let nk = nx / 2 + 1;
        let rhs = self.rhs_inputs(
            Rows::of(&state.u),
            Rows::of(&state.v),
            state.has_prev,
            force,
        );
        let sc = self.sweep_coef(&rhs.coef);
        let sw = self.sweeps.as_ref().expect("walls");
        let (fu, fv, fp) = (&sw.u, &sw.v, &sw.p);
        let zero = &sw.zero[..nk];
        let fft = &self.fft;
        let (dxm, dxp) = (&sw.dxm.view(0, nk), &sw.dxp.view(0, nk));
        let stride = state.u.stride;
        let p_hat = &mut state.p_hat;
        let (su, sv, sphi) = (&mut self.su, &mut self.sv, &mut self.sphi);

        // Sweep 1: u rows 0..ny and v rows 1..ny, bottom up.
        {
            let (work, scratch) = self.buf_u.first();
            let nu_prev = &mut state.nu_prev.data;
            for j in 0..ny {
                rhs.u_row(j, &mut nu_prev[(j + 1) * stride..(j + 2) * stride], work);
                let (done, rest) = su.split_at_mut(j * nk);
                let s = &mut rest[..nk];
                fft.forward_row(work, s, scratch);
                let prev = if j == 0 {
                    zero
                } else {
                    &done[(j - 1) * nk..j * nk]
                };
                let p = as_f64(&p_hat[j * nk..(j + 1) * nk]);
                eliminate_u_row(as_f64_mut(s), as_f64(prev), p, dxm, fu.row(j), fu.off);
            }
            let nv_prev = &mut state.nv_prev.data;
            for j in 1..ny {
                rhs.v_row(j, &mut nv_prev[(j + 1) * stride..(j + 2) * stride], work);
                let (done, rest) = sv.split_at_mut(j * nk);
                let s = &mut rest[..nk];
                fft.forward_row(work, s, scratch);
                // Row 0 of sv is the wall (zero): the first unknown has no predecessor.
                let prev = &done[(j - 1) * nk..j * nk];
                let p = [&p_hat[j * nk..(j + 1) * nk], &p_hat[(j - 1) * nk..j * nk]].map(as_f64);
                let (s, prev) = (as_f64_mut(s), as_f64(prev));
                eliminate_v_row(s, prev, p, sc.inv_h, fv.row(j - 1), fv.off);
            }
        }

        // Sweep 2: top down.
        for j in (0..ny).rev() {
            let (u, u_up) = row_and_next(su, nk, j, zero);
            let (phi, phi_up) = row_and_next(sphi, nk, j, zero);
            let (v, v_up) = row_and_next(sv, nk, j, zero);
            let inv = [fu.row(j), fv.row(j.max(1) - 1), fp.row(j)];
            let up = [u_up, v_up, phi_up].map(as_f64);
            let cur = [as_f64_mut(u), as_f64_mut(v), as_f64_mut(&mut *phi)];
            if j > 0 {
                descend_row(&sc, cur, up, inv, dxp);
            } else {
                // v row 0 is the wall, v = 0.
                descend_row_wall(&sc, cur, up, inv, dxp);
                if fp.pinned {
                    phi[0] = Complex64::new(0.0, 0.0);
                }
            }
        }

        // Sweep 3: bottom up, each finished row transformed back at once.
        let (_, scratch) = self.buf_u.first();
        for j in 0..ny {
            let (phi, phi_dn) = row_and_prev(sphi, nk, j, zero);
            let (v, v_up) = row_and_next(sv, nk, j, zero);
            let u = &mut su[j * nk..(j + 1) * nk];
            let p = &mut p_hat[j * nk..(j + 1) * nk];
            let cur = [
                as_f64_mut(phi),
                as_f64_mut(&mut *u),
                as_f64_mut(&mut *v),
                as_f64_mut(p),
            ];
            let near = [phi_dn, v_up].map(as_f64);
            if j > 0 {
                ascend_row(&sc, cur, near, fp.row(j), [dxp, dxm]);
            } else {
                ascend_row_wall(&sc, cur, near, fp.row(j), [dxp, dxm]);
            }
            let out = &mut state.u.data[(j + 1) * stride + 1..(j + 1) * stride + 1 + nx];
            fft.inverse_row(u, out, scratch);
            if j > 0 {
                let out = &mut state.v.data[(j + 1) * stride + 1..(j + 1) * stride + 1 + nx];
                fft.inverse_row(v, out, scratch);
            }
        }
    }

    /// [`FluidSolver::step_walls`] on the `team` threads of the current pool,
    /// in one `rayon::broadcast` with three phases separated by barriers:
    ///
    /// - rows: the right-hand sides and forward FFTs of the `2 ny - 1` u and
    ///   v rows, in contiguous blocks, one per thread;
    /// - wavenumbers: each thread takes one block of `k` and runs the three
    ///   sweeps on it (elimination of u and v, then sweeps 2 and 3 without
    ///   the transforms); per `k` these are independent, and a block of all
    ///   rows stays in the thread's cache between the sweeps;
    /// - rows again: the inverse FFTs.
    ///
    /// Every value is computed by the same operations as on one thread, so
    /// the result does not depend on the number of threads. Do not call this
    /// from inside another parallel job of the same pool: the barriers need
    /// every thread of the pool to take part.
    fn step_walls_team(
        &mut self,
        state: &mut FluidState,
        force: Option<(&Field, &Field)>,
        team: usize,
    ) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let nk = nx / 2 + 1;
        let stride = state.u.stride;
        let (u_rows, v_rows) = (state.u.rows, state.v.rows);
        let has_prev = state.has_prev;
        let sc = self.sweep_coef(&self.rhs_coef(has_prev));
        // The arrays the workers write, viewed raw for the duration of the step.
        let su = Shared::new(&mut self.su);
        let sv = Shared::new(&mut self.sv);
        let sphi = Shared::new(&mut self.sphi);
        let p_hat = Shared::new(&mut state.p_hat);
        let uf = Shared::new(&mut state.u.data);
        let vf = Shared::new(&mut state.v.data);
        let nu_prev = Shared::new(&mut state.nu_prev.data);
        let nv_prev = Shared::new(&mut state.nv_prev.data);
        let scratch_len = self.buf_u.scratch_len();
        let work = Shared::new(&mut self.buf_u.work);
        let scratch = Shared::new(&mut self.buf_u.scratch);
        let this = &*self;
        let sw = this.sweeps.as_ref().expect("walls");
        let (fu, fv, fp) = (&sw.u, &sw.v, &sw.p);
        let fft = &this.fft;
        let barrier = SpinBarrier::new(team);
        // Row tasks: u rows 0..ny, then v rows 1..ny.
        let tasks = 2 * ny - 1;
        let row_of = |task: usize| {
            if task < ny {
                (true, task)
            } else {
                (false, task - ny + 1)
            }
        };

        rayon::broadcast(|ctx| {
            let t = ctx.index();
            // SAFETY (whole closure): worker `t` uses work row `t` and scratch
            // row `t` only (t < team <= ny rows exist); in the row phases it
            // writes only the rows of its tasks (su/sv/nu_prev/nv_prev rows in
            // phase 1, u/v field rows and su/sv rows in phase 3) and, in
            // phase 1, only reads the u and v fields, which nobody writes then;
            // in the wavenumber phase it touches only its k block of every row
            // of su, sv, sphi and p_hat. The barriers order the phases.
            let (work, scratch) = unsafe {
                (
                    work.slice_mut(t * nx, nx),
                    scratch.slice_mut(t * scratch_len, scratch_len),
                )
            };
            let (lo, hi) = share(tasks, t, team, 1);

            // Phase 1: right-hand sides and forward FFTs.
            {
                let u = Rows {
                    // SAFETY: see above (read-only in this phase).
                    data: unsafe { uf.all() },
                    stride,
                    rows: u_rows,
                };
                let v = Rows {
                    // SAFETY: see above (read-only in this phase).
                    data: unsafe { vf.all() },
                    stride,
                    rows: v_rows,
                };
                let rhs = this.rhs_inputs(u, v, has_prev, force);
                for task in lo..hi {
                    match row_of(task) {
                        (true, j) => {
                            // SAFETY: row j of nu_prev and su belong to this task.
                            let (np, s) = unsafe {
                                (
                                    nu_prev.slice_mut((j + 1) * stride, stride),
                                    su.slice_mut(j * nk, nk),
                                )
                            };
                            rhs.u_row(j, np, work);
                            fft.forward_row(work, s, scratch);
                        }
                        (false, j) => {
                            // SAFETY: row j of nv_prev and sv belong to this task.
                            let (np, s) = unsafe {
                                (
                                    nv_prev.slice_mut((j + 1) * stride, stride),
                                    sv.slice_mut(j * nk, nk),
                                )
                            };
                            rhs.v_row(j, np, work);
                            fft.forward_row(work, s, scratch);
                        }
                    }
                }
            }
            barrier.wait();

            // Phase 2: the three sweeps on the wavenumbers k0..k1.
            let (k0, k1) = share(nk, t, team, 4);
            if k1 > k0 {
                let m = k1 - k0;
                let zero = &sw.zero[..m];
                let (dxm, dxp) = (&sw.dxm.view(k0, k1), &sw.dxp.view(k0, k1));
                // SAFETY: every slice below is the block k0..k1 of one row.
                let seg = |a: Shared<Complex64>, j: usize| unsafe { a.slice_mut(j * nk + k0, m) };
                let seg_ro = |a: Shared<Complex64>, j: usize| unsafe { a.slice(j * nk + k0, m) };
                for j in 0..ny {
                    let prev = if j == 0 { zero } else { seg_ro(su, j - 1) };
                    let p = as_f64(seg_ro(p_hat, j));
                    eliminate_u_row(
                        as_f64_mut(seg(su, j)),
                        as_f64(prev),
                        p,
                        dxm,
                        fu.row_part(j, k0, k1),
                        fu.off,
                    );
                }
                for j in 1..ny {
                    let p = [seg_ro(p_hat, j), seg_ro(p_hat, j - 1)].map(as_f64);
                    let prev = as_f64(seg_ro(sv, j - 1));
                    eliminate_v_row(
                        as_f64_mut(seg(sv, j)),
                        prev,
                        p,
                        sc.inv_h,
                        fv.row_part(j - 1, k0, k1),
                        fv.off,
                    );
                }
                for j in (0..ny).rev() {
                    let next =
                        |a: Shared<Complex64>| if j + 1 < ny { seg_ro(a, j + 1) } else { zero };
                    let up = [next(su), seg_ro(sv, j + 1), next(sphi)].map(as_f64);
                    let phi = seg(sphi, j);
                    let cur = [
                        as_f64_mut(seg(su, j)),
                        as_f64_mut(seg(sv, j)),
                        as_f64_mut(&mut *phi),
                    ];
                    let inv = [
                        fu.row_part(j, k0, k1),
                        fv.row_part(j.max(1) - 1, k0, k1),
                        fp.row_part(j, k0, k1),
                    ];
                    if j > 0 {
                        descend_row(&sc, cur, up, inv, dxp);
                    } else {
                        descend_row_wall(&sc, cur, up, inv, dxp);
                        if fp.pinned && k0 == 0 {
                            phi[0] = Complex64::new(0.0, 0.0);
                        }
                    }
                }
                for j in 0..ny {
                    let near = [
                        if j == 0 { zero } else { seg_ro(sphi, j - 1) },
                        seg_ro(sv, j + 1),
                    ]
                    .map(as_f64);
                    let cur = [
                        as_f64_mut(seg(sphi, j)),
                        as_f64_mut(seg(su, j)),
                        as_f64_mut(seg(sv, j)),
                        as_f64_mut(seg(p_hat, j)),
                    ];
                    if j > 0 {
                        ascend_row(&sc, cur, near, fp.row_part(j, k0, k1), [dxp, dxm]);
                    } else {
                        ascend_row_wall(&sc, cur, near, fp.row_part(j, k0, k1), [dxp, dxm]);
                    }
                }
            }
            barrier.wait();

            // Phase 3: inverse FFTs.
            for task in lo..hi {
                let (is_u, j) = row_of(task);
                let (spec, field) = if is_u { (su, uf) } else { (sv, vf) };
                // SAFETY: spectral row j and field row j belong to this task.
                let (s, out) = unsafe {
                    (
                        spec.slice_mut(j * nk, nk),
                        field.slice_mut((j + 1) * stride + 1, nx),
                    )
                };
                fft.inverse_row(s, out, scratch);
            }
        });
    }

    /// The step pass by pass over whole spectral arrays (any y boundary; the
    /// periodic-y path, and the reference the fused sweeps are tested against).
    fn step_passes(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
        self.fill_velocity_ghosts(state);
        let rhs = self.rhs_inputs(
            Rows::of(&state.u),
            Rows::of(&state.v),
            state.has_prev,
            force,
        );
        let g = &self.grid;
        let p = &self.params;
        let (nx, ny) = (g.nx, g.ny);
        let nk = nx / 2 + 1;
        let (a, hm, inv_h, adv) = (rhs.coef.a, rhs.coef.hm, rhs.coef.inv_h, rhs.coef.adv);
        let stride = state.u.stride;
        let (v0, vn) = self.v_unknown_rows();
        let FluidState {
            nu_prev,
            nv_prev,
            p_hat,
            ..
        } = state;
        let fft = &self.fft;

        // 1. Right-hand side of u, assembled row by row and transformed at once.
        {
            let nprev = &mut nu_prev.data[stride..(ny + 1) * stride];
            self.buf_u
                .par_rows(ny)
                .zip(self.su.par_chunks_mut(nk))
                .zip(nprev.par_chunks_mut(stride))
                .for_each(|(((j, (work, scratch)), out), np)| {
                    rhs.u_row(j, np, work);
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
                    rhs.v_row(v0 + r0, np, work);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Largest difference over the largest value, interior points.
    fn rel_diff(a: &Field, b: &Field) -> f64 {
        let mut num = 0.0_f64;
        let mut den = 0.0_f64;
        for j in 0..a.rows {
            for (x, y) in a.row(j).iter().zip(b.row(j)) {
                num = num.max((x - y).abs());
                den = den.max(y.abs());
            }
        }
        num / den
    }

    /// The fused sweeps between walls reproduce the pass-by-pass step to
    /// rounding: moving walls, a body force, a localised force blob, advection.
    #[test]
    fn fused_sweeps_match_the_pass_by_pass_step() {
        let (nx, ny) = (48, 20);
        let h = 1e-5 / ny as f64;
        let g = Grid::new(nx, ny, h, false);
        let params = FluidParams {
            density: 1000.0,
            viscosity: 1.2e-3,
            dt: 2e-8,
            body_force_x: 7.2e6,
            wall_bottom: -0.05,
            wall_top: 0.1,
            advection: true,
        };
        let mut fu = g.new_u();
        let mut fv = g.new_v();
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = g.u_pos(i, j);
                let r2 = ((x - 4e-6).powi(2) + (y - 4e-6).powi(2)) / 4e-12;
                *fu.at_mut(i, j) = 3e7 * (-r2).exp();
            }
        }
        for j in 1..ny {
            for i in 0..nx {
                let (x, y) = g.v_pos(i, j);
                let r2 = ((x - 6e-6).powi(2) + (y - 6e-6).powi(2)) / 4e-12;
                *fv.at_mut(i, j) = -2e7 * (-r2).exp();
            }
        }
        let mut passes = FluidSolver::new(&g, params.clone());
        let mut b = FluidState::at_rest(&g);
        for _ in 0..40 {
            passes.step_passes(&mut b, Some((&fu, &fv)));
        }
        // One thread (inverse FFTs inside sweep 3) and two (after it).
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut fused = FluidSolver::new(&g, params.clone());
            let mut a = FluidState::at_rest(&g);
            pool.install(|| {
                for _ in 0..40 {
                    fused.step_walls(&mut a, Some((&fu, &fv)));
                }
            });
            check_close(&g, &mut fused, &a, &mut passes, &b);
        }
    }

    /// The parallel step does per value the same arithmetic as the serial
    /// one: identical results with 1, 2 and 3 threads (3 does not divide the
    /// 2 ny - 1 row tasks or the wavenumbers evenly).
    #[test]
    fn team_step_is_bitwise_the_serial_step() {
        let (nx, ny) = (40, 12);
        let g = Grid::new(nx, ny, 1e-5 / ny as f64, false);
        let params = FluidParams {
            density: 1000.0,
            viscosity: 1.2e-3,
            dt: 5e-8,
            body_force_x: 7.2e6,
            wall_bottom: 0.02,
            wall_top: -0.03,
            advection: true,
        };
        let mut fu = g.new_u();
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = g.u_pos(i, j);
                *fu.at_mut(i, j) = 2e7 * (-((x - 3e-6).powi(2) + (y - 5e-6).powi(2)) / 4e-12).exp();
            }
        }
        let fv = g.new_v();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut solver = FluidSolver::new(&g, params.clone());
            let mut state = FluidState::at_rest(&g);
            pool.install(|| {
                for _ in 0..25 {
                    solver.step(&mut state, Some((&fu, &fv)));
                }
            });
            let p = solver.pressure(&state);
            (state.u.data, state.v.data, p.data)
        };
        let one = run(1);
        assert!(one.1.iter().any(|&x| x != 0.0), "the flow must be 2D");
        for threads in [2, 3] {
            assert!(run(threads) == one, "{threads} threads differ from 1");
        }
    }

    fn check_close(
        g: &Grid,
        fused: &mut FluidSolver,
        a: &FluidState,
        passes: &mut FluidSolver,
        b: &FluidState,
    ) {
        let nx = g.nx;
        let ny = g.ny;
        let (du, dv) = (rel_diff(&a.u, &b.u), rel_diff(&a.v, &b.v));
        assert!(du < 1e-13 && dv < 1e-13, "u {du:e}, v {dv:e}");
        assert!(a.v.max_abs() > 1e-3 * a.u.max_abs(), "the flow must be 2D");
        // Pressure: same up to rounding (both pin the same k = 0 value).
        let (pa, pb) = (fused.pressure(a), passes.pressure(b));
        let dp = rel_diff(&pa, &pb);
        assert!(dp < 1e-12, "p {dp:e}");
        for i in 0..nx {
            assert_eq!(a.v.at(i, 0), 0.0);
            assert_eq!(a.v.at(i, ny), 0.0);
        }
    }
}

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
use super::team::{Shared, SpinBarrier};
use crate::grid::{Field, Grid};
use rayon::prelude::*;
use realfft::num_complex::Complex64;
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// Factors of the two-band parallel step, built on its first use.
    split: Option<SplitFactors>,
    /// Row buffers of sweep 3: per worker a ring of two phi rows, u, v (`8 nk`).
    rows_out: Vec<Complex64>,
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

/// What the two-band parallel step ([`FluidSolver::step_walls_split`]) adds
/// to the serial factors: the lower band is rows `0..m`, the upper `m..ny`.
struct SplitFactors {
    m: usize,
    /// u and v of the upper band eliminated top down from the wall
    /// (local rows: row `i` is cell row / v face `m + i`).
    u1: WallFactors,
    v1: WallFactors,
    /// The Poisson problem of each band with the cut open: the lower band
    /// eliminated top down from the cut (row 0 pinned at k = 0), the upper
    /// bottom up from the cut (local rows).
    p0: WallFactors,
    p1: WallFactors,
    /// Their spikes, `[row][k]`.
    s0: Vec<f64>,
    s1: Vec<f64>,
    /// Rows exchanged at the cut, `[worker][u, v, y][k]`.
    exch: Vec<Complex64>,
    /// Each worker's values across the cut, `[worker][u, v, phi][k]`.
    across: Vec<Complex64>,
}

impl SplitFactors {
    fn new(nx: usize, ny: usize, h: f64, alpha: f64, beta: f64) -> Self {
        let nk = nx / 2 + 1;
        let m = ny / 2;
        let n1 = ny - m;
        let p0 = WallFactors::block(nx, m, h, 0.0, 1.0, [1.0, 0.0], false, true);
        let p1 = WallFactors::block(nx, n1, h, 0.0, 1.0, [0.0, 1.0], true, false);
        Self {
            m,
            u1: WallFactors::block(nx, n1, h, alpha, beta, [0.0, -1.0], false, false),
            v1: WallFactors::block(nx, n1, h, alpha, beta, [0.0, 0.0], false, false),
            s0: p0.spike(),
            s1: p1.spike(),
            p0,
            p1,
            exch: vec![Complex64::new(0.0, 0.0); 6 * nk],
            across: vec![Complex64::new(0.0, 0.0); 6 * nk],
        }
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
    /// `u_j = u*_j - (dt/rho) D_x^- phi_j`, `v_j = v*_j - (dt/rho) (phi_j - phi_{j-1})/h`,
    /// both times `scale`. `src = [phi'_j, u*_j, v*_j]`, `p = p_j` (updated),
    /// `dst = [phi_j, u_j, v_j]` (row buffers: the spectral arrays are only read),
    /// `near = [phi_{j-1} (final), v*_{j+1}]`, `d = [D_x^+, D_x^-]`
    /// (f64 views of the complex rows; `inv_p` one value per wavenumber).
    fn ascend_row(k: &SweepCoef, src: [&[f64]; 3], p: &mut [f64], dst: [&mut [f64]; 3], near: [&[f64]; 2], inv_p: &[f64], d: [&DxView<'_>; 2])
        => ascend_impl::<true>
);
avx2_dispatch!(
    /// [`ascend_row`] for row 0, whose lower v face is the wall (no v output).
    fn ascend_row_wall(k: &SweepCoef, src: [&[f64]; 3], p: &mut [f64], dst: [&mut [f64]; 3], near: [&[f64]; 2], inv_p: &[f64], d: [&DxView<'_>; 2])
        => ascend_impl::<false>
);

#[inline(always)]
fn ascend_impl<const V: bool>(
    k: &SweepCoef,
    src: [&[f64]; 3],
    p: &mut [f64],
    dst: [&mut [f64]; 3],
    near: [&[f64]; 2],
    inv_p: &[f64],
    d: [&DxView<'_>; 2],
) {
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn block<const V: bool, const L: usize>(
        k: &SweepCoef,
        [phi, u, v]: [&[f64]; 3],
        p: &mut [f64],
        [phi_out, u_out, v_out]: [&mut [f64]; 3],
        [phi_dn, v_up]: [&[f64]; 2],
        inv_p: &[f64],
        d: [&DxView<'_>; 2],
        i: usize,
    ) {
        let phi_dn = Lanes::<L>::load(phi_dn, i);
        let ph = Lanes::load(phi, i) - phi_dn * (Lanes::load_dup(inv_p, i) * k.off_p);
        ph.store(phi_out, i);
        project::<V, L>(k, ph, phi_dn, [u, v], p, [u_out, v_out], v_up, d, i);
    }
    let m = p.len();
    let src = src.map(|r| &r[..m]);
    let [phi_out, u_out, v_out] = dst;
    let (phi_out, u_out, v_out) = (&mut phi_out[..m], &mut u_out[..m], &mut v_out[..m]);
    let near = near.map(|r| &r[..m]);
    let inv_p = &inv_p[..m / 2];
    over_blocks!(
        m,
        block::<V>(
            k,
            src,
            &mut *p,
            [&mut *phi_out, &mut *u_out, &mut *v_out],
            near,
            inv_p,
            d
        )
    );
}

/// With the final `phi_j` (`ph`) and `phi_{j-1}` (`phi_dn`): the pressure
/// update `p_j += phi_j - (mu/2) div_j` (div from u*_j, v*_j, v*_{j+1}) and the
/// projection of u_j and (with `V`) v_j, both times `scale`, from
/// `[u*_j, v*_j]` into `[u_j, v_j]`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn project<const V: bool, const L: usize>(
    k: &SweepCoef,
    ph: Lanes<L>,
    phi_dn: Lanes<L>,
    [u, v]: [&[f64]; 2],
    p: &mut [f64],
    [u_out, v_out]: [&mut [f64]; 2],
    v_up: &[f64],
    [dxp, dxm]: [&DxView<'_>; 2],
    i: usize,
) {
    let (uk, vk) = (Lanes::load(u, i), Lanes::load(v, i));
    let div = dxp.apply(uk, i) + (Lanes::load(v_up, i) - vk) * k.inv_h;
    (Lanes::load(p, i) + (ph - div * k.hm)).store(p, i);
    ((uk - dxm.apply(ph, i) * k.c) * k.scale).store(u_out, i);
    if V {
        ((vk - (ph - phi_dn) * k.ch) * k.scale).store(v_out, i);
    }
}

avx2_dispatch!(
    /// Sweep 2 of the upper band of a split step (ascending `j`): back
    /// substitution `u_j = d''_j - off inv_j u_{j-1}` and (with `V`, below
    /// the top wall) `v_{j+1} = d''_{j+1} - off inv v_j`, the divergence of
    /// cell j and the ascending Poisson elimination
    /// `phi'_j = (rho/dt div_j - off phi'_{j-1}) inv_j`.
    /// `cur = [u_j, v_{j+1}, phi_j]`, `down = [u_{j-1}, v_j, phi'_{j-1}]`,
    /// `inv = [u_j, v_{j+1}, Poisson_j]` (one value per wavenumber).
    fn climb_row(k: &SweepCoef, cur: [&mut [f64]; 3], down: [&[f64]; 3], inv: [&[f64]; 3], dxp: &DxView<'_>)
        => climb_impl::<true>
);
avx2_dispatch!(
    /// [`climb_row`] for the top row, whose upper v face is the wall.
    fn climb_row_top(k: &SweepCoef, cur: [&mut [f64]; 3], down: [&[f64]; 3], inv: [&[f64]; 3], dxp: &DxView<'_>)
        => climb_impl::<false>
);

#[inline(always)]
fn climb_impl<const V: bool>(
    k: &SweepCoef,
    cur: [&mut [f64]; 3],
    down: [&[f64]; 3],
    inv: [&[f64]; 3],
    dxp: &DxView<'_>,
) {
    #[inline(always)]
    fn block<const V: bool, const L: usize>(
        k: &SweepCoef,
        [u, v_up, phi]: [&mut [f64]; 3],
        [u_dn, v, phi_dn]: [&[f64]; 3],
        [inv_u, inv_v, inv_p]: [&[f64]; 3],
        dxp: &DxView<'_>,
        i: usize,
    ) {
        let uk =
            Lanes::<L>::load(u, i) - Lanes::load(u_dn, i) * (Lanes::load_dup(inv_u, i) * k.off_u);
        uk.store(u, i);
        let vk = Lanes::load(v, i);
        let mut vu = Lanes::load(v_up, i);
        if V {
            vu = vu - vk * (Lanes::load_dup(inv_v, i) * k.off_v);
            vu.store(v_up, i);
        }
        let div = dxp.apply(uk, i) + (vu - vk) * k.inv_h;
        ((div * k.a - Lanes::load(phi_dn, i) * k.off_p) * Lanes::load_dup(inv_p, i)).store(phi, i);
    }
    let [u, v_up, phi] = cur;
    let m = u.len();
    let (v_up, phi) = (&mut v_up[..m], &mut phi[..m]);
    let down = down.map(|r| &r[..m]);
    let inv = inv.map(|r| &r[..m / 2]);
    over_blocks!(
        m,
        block::<V>(k, [&mut *u, &mut *v_up, &mut *phi], down, inv, dxp)
    );
}

avx2_dispatch!(
    /// Back substitution of one row, `x_j -= off inv_j x_nb` (`x_nb` the
    /// neighbour row already substituted; `inv` one value per wavenumber).
    fn substitute_row(x: &mut [f64], nb: &[f64], inv: &[f64], off: f64) => substitute_impl
);

#[inline(always)]
fn substitute_impl(x: &mut [f64], nb: &[f64], inv: &[f64], off: f64) {
    #[inline(always)]
    fn block<const L: usize>(x: &mut [f64], nb: &[f64], inv: &[f64], off: f64, i: usize) {
        (Lanes::<L>::load(x, i) - Lanes::load(nb, i) * (Lanes::load_dup(inv, i) * off)).store(x, i);
    }
    let m = x.len();
    let (nb, inv) = (&nb[..m], &inv[..m / 2]);
    over_blocks!(m, block(x, nb, inv, off));
}

avx2_dispatch!(
    /// Sweep 4 of a split step, row `j`: the band's Poisson solution
    /// `phi_j = y_j + s_j z` (block solution `y`, spike `s`, the value `z` of
    /// the row across the cut), then the pressure update and the projection
    /// of [`ascend_row`]. `src = [y_j, u*_j, v*_j]`, `p = p_j` (updated),
    /// `dst = [phi_j, u_j, v_j]`, `near = [phi_{j-1} (final), v*_{j+1}]`, `sz = [s_j, z]`.
    fn finish_row(k: &SweepCoef, src: [&[f64]; 3], p: &mut [f64], dst: [&mut [f64]; 3], near: [&[f64]; 2], sz: [&[f64]; 2], d: [&DxView<'_>; 2])
        => finish_impl::<true>
);
avx2_dispatch!(
    /// [`finish_row`] for row 0, whose lower v face is the wall (no v output).
    fn finish_row_wall(k: &SweepCoef, src: [&[f64]; 3], p: &mut [f64], dst: [&mut [f64]; 3], near: [&[f64]; 2], sz: [&[f64]; 2], d: [&DxView<'_>; 2])
        => finish_impl::<false>
);

#[inline(always)]
fn finish_impl<const V: bool>(
    k: &SweepCoef,
    src: [&[f64]; 3],
    p: &mut [f64],
    dst: [&mut [f64]; 3],
    near: [&[f64]; 2],
    sz: [&[f64]; 2],
    d: [&DxView<'_>; 2],
) {
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn block<const V: bool, const L: usize>(
        k: &SweepCoef,
        [y, u, v]: [&[f64]; 3],
        p: &mut [f64],
        [phi_out, u_out, v_out]: [&mut [f64]; 3],
        [phi_dn, v_up]: [&[f64]; 2],
        [spike, z]: [&[f64]; 2],
        d: [&DxView<'_>; 2],
        i: usize,
    ) {
        let ph = Lanes::<L>::load(y, i) + Lanes::load(z, i) * Lanes::load_dup(spike, i);
        ph.store(phi_out, i);
        project::<V, L>(
            k,
            ph,
            Lanes::load(phi_dn, i),
            [u, v],
            p,
            [u_out, v_out],
            v_up,
            d,
            i,
        );
    }
    let m = p.len();
    let src = src.map(|r| &r[..m]);
    let [phi_out, u_out, v_out] = dst;
    let (phi_out, u_out, v_out) = (&mut phi_out[..m], &mut u_out[..m], &mut v_out[..m]);
    let near = near.map(|r| &r[..m]);
    let sz = [&sz[0][..m / 2], &sz[1][..m]];
    over_blocks!(
        m,
        block::<V>(
            k,
            src,
            &mut *p,
            [&mut *phi_out, &mut *u_out, &mut *v_out],
            near,
            sz,
            d
        )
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
                ..self.params.clone()
            },
        )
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
    /// With one thread that is [`FluidSolver::step_walls_serial`]; with more
    /// (and `ny >= 8`), [`FluidSolver::step_walls_split`] solves the same
    /// problem on two bands of rows in parallel (equal to rounding).
    ///
    /// The wall rows 0 and ny of `sv` stay zero throughout: they are the
    /// v = 0 boundary values the divergence of the wall cells reads.
    fn step_walls(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
        self.fill_velocity_ghosts(state);
        if rayon::current_num_threads() > 1 && self.grid.ny >= 8 {
            self.step_walls_split(state, force);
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

        // Sweep 3: bottom up, each finished row projected into row buffers
        // (phi in a ring of two) and transformed back at once.
        let (_, scratch) = self.buf_u.first();
        let (ring, outs) = self.rows_out.split_at_mut(2 * nk);
        let (u_out, v_out) = outs.split_at_mut(nk);
        let (u_out, v_out) = (&mut u_out[..nk], &mut v_out[..nk]);
        for j in 0..ny {
            let (ring_a, ring_b) = ring.split_at_mut(nk);
            let (phi_out, phi_dn) = if j % 2 == 0 {
                (ring_a, &*ring_b)
            } else {
                (ring_b, &*ring_a)
            };
            let phi_dn = if j == 0 { zero } else { phi_dn };
            let src = [
                &sphi[j * nk..(j + 1) * nk],
                &su[j * nk..(j + 1) * nk],
                &sv[j * nk..(j + 1) * nk],
            ];
            let v_up = &sv[(j + 1) * nk..(j + 2) * nk];
            let p = as_f64_mut(&mut p_hat[j * nk..(j + 1) * nk]);
            let dst = [
                as_f64_mut(phi_out),
                as_f64_mut(&mut *u_out),
                as_f64_mut(&mut *v_out),
            ];
            let near = [phi_dn, v_up].map(as_f64);
            if j > 0 {
                ascend_row(&sc, src.map(as_f64), p, dst, near, fp.row(j), [dxp, dxm]);
            } else {
                ascend_row_wall(&sc, src.map(as_f64), p, dst, near, fp.row(j), [dxp, dxm]);
            }
            let out = &mut state.u.data[(j + 1) * stride + 1..(j + 1) * stride + 1 + nx];
            fft.inverse_row(u_out, out, scratch);
            if j > 0 {
                let out = &mut state.v.data[(j + 1) * stride + 1..(j + 1) * stride + 1 + nx];
                fft.inverse_row(v_out, out, scratch);
            }
        }
    }

    /// [`FluidSolver::step_walls`] on up to two threads of the current pool
    /// (one `rayon::join`): the rows are cut into a lower band `0..m` and an
    /// upper band `m..ny` (`m = ny/2`; v faces `1..m` and `m..ny`), and each
    /// band is swept by one worker, so that neither touches the other's data
    /// except for one row on each side of the cut. The calling thread takes
    /// the lower band; the upper band goes to the second thread if it has
    /// started by the time the lower band's sweep 1 is done, otherwise the
    /// caller sweeps both in turn (so a sleeping thread is never waited for).
    ///
    /// - sweep 1: right-hand sides, FFTs and the u, v eliminations, from each
    ///   wall towards the cut (a twisted Thomas solve); the two eliminated
    ///   rows at the cut are exchanged, and each worker solves the 2 x 2
    ///   system of every wavenumber for the two values at the cut;
    /// - sweep 2: back substitution away from the cut, divergence, and the
    ///   Poisson elimination of the band with the row across the cut left
    ///   out; sweep 3: its back substitution, giving a band solution `y`;
    /// - the `y` rows at the cut are exchanged; with the precomputed spikes
    ///   `s` of [`WallFactors::spike`] the true `phi = y + s z` follows from
    ///   one more 2 x 2 system per wavenumber for the values `z` at the cut;
    /// - sweep 4: `phi`, the pressure update, the projection and the inverse
    ///   FFTs, row by row as in sweep 3 of the serial step.
    ///
    /// The solves are exact, but their operations differ from the serial
    /// step's: results agree with one thread to rounding (a test checks
    /// 1e-13), and are the same for any number of threads above one, and
    /// whichever thread sweeps the upper band.
    #[allow(clippy::too_many_lines)]
    fn step_walls_split(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
        let (nx, ny, h) = (self.grid.nx, self.grid.ny, self.grid.h);
        let nk = nx / 2 + 1;
        if self.split.is_none() {
            let alpha = self.params.density / self.params.dt;
            let beta = -0.5 * self.params.viscosity;
            self.split = Some(SplitFactors::new(nx, ny, h, alpha, beta));
        }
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
        let rows_out = Shared::new(&mut self.rows_out);
        let split = self.split.as_mut().expect("built above");
        // Exchange rows [u, v, y] of each worker, and each worker's three
        // values across the cut [u, v, phi].
        let exch = Shared::new(&mut split.exch);
        let across = Shared::new(&mut split.across);
        let this = &*self;
        let sp = this.split.as_ref().expect("built above");
        let m = sp.m;
        let sw = this.sweeps.as_ref().expect("walls");
        let (fu, fv) = (&sw.u, &sw.v);
        let fft = &this.fft;
        let zero = &sw.zero[..nk];
        let (dxm, dxp) = (&sw.dxm.view(0, nk), &sw.dxp.view(0, nk));
        let barrier = SpinBarrier::new(2);

        // Band `w`'s part of phase `ph` (1: sweep 1; 2: the cut values of u
        // and v, sweeps 2 and 3; 3: phi at the cut, sweep 4). Phase k of
        // either band needs phase k - 1 of both.
        let phase = |w: usize, ph: usize| {
            // SAFETY (whole closure): band 0 owns cell rows 0..m and v faces
            // 1..m of su, sv, sphi, p_hat, nu_prev, nv_prev and the u, v
            // fields; band 1 cell rows m..ny and faces m..ny. Each band's
            // phases touch only its own rows, except: the fields are only read
            // in phase 1 and only written in phase 3, and band 1 reads p_hat
            // row m-1 in phase 1, which band 0 writes only in phase 3. The
            // exchange rows of band w are written in one phase and read by the
            // other band in the next, and not written again in this step. Work
            // and scratch row w and the `across` rows of w are band w's alone.
            // Phase k of a band starts only after phase k - 1 of both bands
            // has finished (a barrier, or the same thread in turn), and one
            // band is never swept by two threads (the claim).
            let (work, scratch) = unsafe {
                (
                    work.slice_mut(w * nx, nx),
                    scratch.slice_mut(w * scratch_len, scratch_len),
                )
            };
            let row = |a: Shared<Complex64>, j: usize| unsafe { a.slice_mut(j * nk, nk) };
            let row_ro = |a: Shared<Complex64>, j: usize| unsafe { a.slice(j * nk, nk) };
            let ex = |w: usize, r: usize| 3 * w + r;
            let ac = |r: usize| 3 * w + r;

            match ph {
                1 => {
                    // Sweep 1, from the wall towards the cut.
                    {
                        let u = Rows {
                            // SAFETY: see above (read-only in sweep 1).
                            data: unsafe { uf.all() },
                            stride,
                            rows: u_rows,
                        };
                        let v = Rows {
                            // SAFETY: see above (read-only in sweep 1).
                            data: unsafe { vf.all() },
                            stride,
                            rows: v_rows,
                        };
                        let rhs = this.rhs_inputs(u, v, has_prev, force);
                        let np_row = |a: Shared<f64>, j: usize| unsafe {
                            a.slice_mut((j + 1) * stride, stride)
                        };
                        if w == 0 {
                            for j in 0..m {
                                rhs.u_row(j, np_row(nu_prev, j), work);
                                let s = row(su, j);
                                fft.forward_row(work, s, scratch);
                                let prev = if j == 0 { zero } else { row_ro(su, j - 1) };
                                let p = as_f64(row_ro(p_hat, j));
                                eliminate_u_row(
                                    as_f64_mut(s),
                                    as_f64(prev),
                                    p,
                                    dxm,
                                    fu.row(j),
                                    fu.off,
                                );
                            }
                            for j in 1..m {
                                rhs.v_row(j, np_row(nv_prev, j), work);
                                let s = row(sv, j);
                                fft.forward_row(work, s, scratch);
                                let prev = as_f64(row_ro(sv, j - 1));
                                let p = [row_ro(p_hat, j), row_ro(p_hat, j - 1)].map(as_f64);
                                eliminate_v_row(
                                    as_f64_mut(s),
                                    prev,
                                    p,
                                    sc.inv_h,
                                    fv.row(j - 1),
                                    fv.off,
                                );
                            }
                            row(exch, ex(0, 0)).copy_from_slice(row_ro(su, m - 1));
                            row(exch, ex(0, 1)).copy_from_slice(row_ro(sv, m - 1));
                        } else {
                            for j in (m..ny).rev() {
                                rhs.u_row(j, np_row(nu_prev, j), work);
                                let s = row(su, j);
                                fft.forward_row(work, s, scratch);
                                let prev = if j + 1 == ny { zero } else { row_ro(su, j + 1) };
                                let p = as_f64(row_ro(p_hat, j));
                                eliminate_u_row(
                                    as_f64_mut(s),
                                    as_f64(prev),
                                    p,
                                    dxm,
                                    sp.u1.row(j - m),
                                    fu.off,
                                );
                            }
                            for j in (m..ny).rev() {
                                rhs.v_row(j, np_row(nv_prev, j), work);
                                let s = row(sv, j);
                                fft.forward_row(work, s, scratch);
                                // Face ny is the wall: its row of sv is zero.
                                let prev = as_f64(row_ro(sv, j + 1));
                                let p = [row_ro(p_hat, j), row_ro(p_hat, j - 1)].map(as_f64);
                                eliminate_v_row(
                                    as_f64_mut(s),
                                    prev,
                                    p,
                                    sc.inv_h,
                                    sp.v1.row(j - m),
                                    fv.off,
                                );
                            }
                            row(exch, ex(1, 0)).copy_from_slice(row_ro(su, m));
                            row(exch, ex(1, 1)).copy_from_slice(row_ro(sv, m));
                        }
                    }
                }
                2 => {
                    // The u and v values at the cut: x_{m-1} = d'_{m-1} - a x_m and
                    // x_m = d''_m - b x_{m-1}, per wavenumber.
                    for (r, lo_inv, hi_inv, off) in [
                        (0, fu.row(m - 1), sp.u1.row(0), fu.off),
                        (1, fv.row(m - 2), sp.v1.row(0), fv.off),
                    ] {
                        let (d0, d1) = (row_ro(exch, ex(0, r)), row_ro(exch, ex(1, r)));
                        let out = row(across, ac(r));
                        for k in 0..nk {
                            let (a, b) = (lo_inv[k] * off, hi_inv[k] * off);
                            let lo = (d0[k] - d1[k] * a) * (1.0 / (1.0 - a * b));
                            let hi = d1[k] - lo * b;
                            // Worker 0 needs the value above the cut, worker 1 the one below.
                            out[k] = if w == 0 { hi } else { lo };
                            if w == 1 && r == 1 {
                                // v face m is worker 1's own row: final now.
                                row(sv, m)[k] = hi;
                            }
                        }
                    }

                    // Sweeps 2 and 3: the band's Poisson solution y with the cut open.
                    if w == 0 {
                        for j in (0..m).rev() {
                            let up = if j + 1 == m {
                                [row_ro(across, ac(0)), row_ro(across, ac(1)), zero]
                            } else {
                                [row_ro(su, j + 1), row_ro(sv, j + 1), row_ro(sphi, j + 1)]
                            }
                            .map(as_f64);
                            let phi = row(sphi, j);
                            let cur = [
                                as_f64_mut(row(su, j)),
                                as_f64_mut(row(sv, j)),
                                as_f64_mut(&mut *phi),
                            ];
                            let inv = [fu.row(j), fv.row(j.max(1) - 1), sp.p0.row(j)];
                            if j > 0 {
                                descend_row(&sc, cur, up, inv, dxp);
                            } else {
                                descend_row_wall(&sc, cur, up, inv, dxp);
                                if sp.p0.pinned {
                                    phi[0] = Complex64::new(0.0, 0.0);
                                }
                            }
                        }
                        for j in 1..m {
                            let nb = as_f64(row_ro(sphi, j - 1));
                            substitute_row(as_f64_mut(row(sphi, j)), nb, sp.p0.row(j), sp.p0.off);
                        }
                        row(exch, ex(0, 2)).copy_from_slice(row_ro(sphi, m - 1));
                    } else {
                        for j in m..ny {
                            let down = if j == m {
                                [row_ro(across, ac(0)), row_ro(sv, m), zero]
                            } else {
                                [row_ro(su, j - 1), row_ro(sv, j), row_ro(sphi, j - 1)]
                            }
                            .map(as_f64);
                            let cur = [
                                as_f64_mut(row(su, j)),
                                as_f64_mut(row(sv, j + 1)),
                                as_f64_mut(row(sphi, j)),
                            ];
                            let top = j + 1 == ny;
                            let inv_v = if top {
                                sp.v1.row(0)
                            } else {
                                sp.v1.row(j + 1 - m)
                            };
                            let inv = [sp.u1.row(j - m), inv_v, sp.p1.row(j - m)];
                            if top {
                                climb_row_top(&sc, cur, down, inv, dxp);
                            } else {
                                climb_row(&sc, cur, down, inv, dxp);
                            }
                        }
                        for j in (m..ny - 1).rev() {
                            let nb = as_f64(row_ro(sphi, j + 1));
                            substitute_row(
                                as_f64_mut(row(sphi, j)),
                                nb,
                                sp.p1.row(j - m),
                                sp.p1.off,
                            );
                        }
                        row(exch, ex(1, 2)).copy_from_slice(row_ro(sphi, m));
                    }
                }
                _ => {
                    // phi at the cut: phi_{m-1} = y0 + s z_hi, phi_m = y1 + t phi_{m-1}.
                    {
                        let (y0, y1) = (row_ro(exch, ex(0, 2)), row_ro(exch, ex(1, 2)));
                        let (s0, s1) = (&sp.s0[(m - 1) * nk..m * nk], &sp.s1[..nk]);
                        let out = row(across, ac(2));
                        for k in 0..nk {
                            let lo = (y0[k] + y1[k] * s0[k]) * (1.0 / (1.0 - s0[k] * s1[k]));
                            out[k] = if w == 0 { y1[k] + lo * s1[k] } else { lo };
                        }
                    }

                    // Sweep 4: phi = y + s z, pressure, projection, inverse FFTs.
                    let (band, spike) = if w == 0 {
                        (0..m, &sp.s0)
                    } else {
                        (m..ny, &sp.s1)
                    };
                    let j0 = band.start;
                    let z = as_f64(row_ro(across, ac(2)));
                    // SAFETY: row buffers 4w..4w+4 are this worker's: a ring of two
                    // for phi, then u and v.
                    let buf = |r: usize| unsafe { rows_out.slice_mut((4 * w + r) * nk, nk) };
                    let (u_out, v_out) = (buf(2), buf(3));
                    for j in band {
                        let (phi_out, phi_dn) = (buf(j % 2), buf((j + 1) % 2));
                        let phi_dn: &[Complex64] = if j == j0 {
                            if w == 0 { zero } else { row_ro(across, ac(2)) }
                        } else {
                            phi_dn
                        };
                        let v_up = if w == 0 && j + 1 == m {
                            row_ro(across, ac(1))
                        } else {
                            row_ro(sv, j + 1)
                        };
                        let src = [row_ro(sphi, j), row_ro(su, j), row_ro(sv, j)].map(as_f64);
                        let dst = [
                            as_f64_mut(phi_out),
                            as_f64_mut(&mut *u_out),
                            as_f64_mut(&mut *v_out),
                        ];
                        let p = as_f64_mut(row(p_hat, j));
                        let near = [phi_dn, v_up].map(as_f64);
                        let sz = [&spike[(j - j0) * nk..(j - j0 + 1) * nk], z];
                        if j > 0 {
                            finish_row(&sc, src, p, dst, near, sz, [dxp, dxm]);
                        } else {
                            finish_row_wall(&sc, src, p, dst, near, sz, [dxp, dxm]);
                        }
                        // SAFETY: field rows j (u) and face j (v) are this worker's.
                        let out = unsafe { uf.slice_mut((j + 1) * stride + 1, nx) };
                        fft.inverse_row(u_out, out, scratch);
                        if j > 0 {
                            let out = unsafe { vf.slice_mut((j + 1) * stride + 1, nx) };
                            fft.inverse_row(v_out, out, scratch);
                        }
                    }
                }
            }
        };
        // Worker 0 runs band 0; band 1 goes to whoever claims it first: the
        // other thread if it has started by the time band 0's sweep 1 is done
        // (then both meet at the barriers), otherwise worker 0 itself, after
        // band 0, phase by phase (no waiting for a thread that is not there).
        // Either way every value is computed by the same operations.
        let claimed = AtomicBool::new(false);
        let claim = || {
            claimed
                .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
                .is_ok()
        };
        rayon::join(
            || {
                let _guard = barrier.guard();
                phase(0, 1);
                if claim() {
                    for ph in 1..=3 {
                        if ph > 1 {
                            phase(0, ph);
                        }
                        phase(1, ph);
                    }
                } else {
                    barrier.wait();
                    phase(0, 2);
                    barrier.wait();
                    phase(0, 3);
                }
            },
            || {
                let _guard = barrier.guard();
                if claim() {
                    phase(1, 1);
                    barrier.wait();
                    phase(1, 2);
                    barrier.wait();
                    phase(1, 3);
                }
            },
        );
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

    /// The two-band parallel step is deterministic and the same for any pool
    /// of two threads or more, and agrees with the serial step to rounding
    /// over many steps (walls moving, a localised force, advection).
    #[test]
    fn split_step_matches_the_serial_step() {
        let (nx, ny) = (40, 13);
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
        let mut fv = g.new_v();
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = g.u_pos(i, j);
                *fu.at_mut(i, j) = 2e7 * (-((x - 3e-6).powi(2) + (y - 5e-6).powi(2)) / 4e-12).exp();
                let (x, y) = g.v_pos(i, j);
                *fv.at_mut(i, j) =
                    -1e7 * (-((x - 6e-6).powi(2) + (y - 6e-6).powi(2)) / 4e-12).exp();
            }
        }
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut solver = FluidSolver::new(&g, params.clone());
            let mut state = FluidState::at_rest(&g);
            pool.install(|| {
                for _ in 0..60 {
                    solver.step(&mut state, Some((&fu, &fv)));
                }
            });
            let p = solver.pressure(&state);
            (state, p)
        };
        let (one, p1) = run(1);
        let (two, p2) = run(2);
        assert!(
            one.v.max_abs() > 1e-3 * one.u.max_abs(),
            "the flow must be 2D"
        );
        let (du, dv, dp) = (
            rel_diff(&two.u, &one.u),
            rel_diff(&two.v, &one.v),
            rel_diff(&p2, &p1),
        );
        assert!(
            du < 1e-13 && dv < 1e-13 && dp < 1e-12,
            "u {du:e}, v {dv:e}, p {dp:e}"
        );
        for i in 0..nx {
            assert_eq!(two.v.at(i, 0), 0.0);
            assert_eq!(two.v.at(i, ny), 0.0);
        }
        for threads in [2, 3] {
            let (again, pa) = run(threads);
            assert!(
                again.u.data == two.u.data && again.v.data == two.v.data && pa.data == p2.data,
                "{threads} threads differ from 2"
            );
        }
        // The split step on one thread: the caller sweeps both bands in turn.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let mut solver = FluidSolver::new(&g, params.clone());
        let mut state = FluidState::at_rest(&g);
        pool.install(|| {
            for _ in 0..60 {
                solver.fill_velocity_ghosts(&mut state);
                solver.step_walls_split(&mut state, Some((&fu, &fv)));
                state.has_prev = true;
                state.steps += 1;
            }
        });
        let p = solver.pressure(&state);
        assert!(
            state.u.data == two.u.data && state.v.data == two.v.data && p.data == p2.data,
            "the split step on one thread differs from two"
        );
    }

    /// Several callers stepping their own solvers on one two-thread pool at
    /// once (from outside the pool, and from inside a parallel iterator of
    /// it) neither deadlock nor disturb each other: every run ends with the
    /// result of a run alone.
    #[test]
    fn concurrent_split_steps_are_independent() {
        let (nx, ny) = (32, 10);
        let g = Grid::new(nx, ny, 1e-5 / ny as f64, false);
        let params = FluidParams {
            density: 1000.0,
            viscosity: 1.2e-3,
            dt: 5e-8,
            body_force_x: 7.2e6,
            wall_bottom: 0.0,
            wall_top: 0.05,
            advection: true,
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let run = || {
            let mut solver = FluidSolver::new(&g, params.clone());
            let mut state = FluidState::at_rest(&g);
            pool.install(|| {
                for _ in 0..30 {
                    solver.step(&mut state, None);
                }
            });
            state.u.data
        };
        let alone = run();
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..3).map(|_| s.spawn(run)).collect();
            for h in handles {
                assert!(h.join().unwrap() == alone, "a concurrent run differs");
            }
        });
        let inside: Vec<Vec<f64>> = pool.install(|| {
            use rayon::prelude::*;
            (0..4)
                .into_par_iter()
                .map(|_| {
                    let mut solver = FluidSolver::new(&g, params.clone());
                    let mut state = FluidState::at_rest(&g);
                    for _ in 0..30 {
                        solver.step(&mut state, None);
                    }
                    state.u.data
                })
                .collect()
        });
        assert!(inside.iter().all(|u| *u == alone), "a nested run differs");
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

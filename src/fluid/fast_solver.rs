//! Fast direct solvers for the constant-coefficient elliptic problems of the
//! projection step (the paper's FISHPAK role).
//!
//! Every operator here is `A = alpha I + beta (L_x + L_y)` with `L_x`, `L_y` the
//! second-difference operators (1/m^2). A real FFT along x diagonalises `L_x`
//! (eigenvalue `-(4/h^2) sin^2(pi k / n_x)` for wavenumber `k`), leaving one
//! tridiagonal system along y per wavenumber, solved by the Thomas algorithm
//! (factored once, reused every step). When y is periodic too, a complex FFT
//! along y diagonalises `L_y` as well. Exact to rounding, no iteration, no
//! allocation per solve.
//!
//! Spectral arrays are stored `[row][k]` (k contiguous, `nk = nx/2 + 1`
//! complex values a row), so the Thomas sweeps run over all wavenumbers at once
//! with unit stride.

use crate::grid::Field;
use rayon::prelude::*;
use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::sync::Arc;

/// x-eigenvalue of the periodic second difference, `-(4/h^2) sin^2(pi k / n)` (1/m^2).
pub fn lambda_x(k: usize, n: usize, h: f64) -> f64 {
    let s = (std::f64::consts::PI * k as f64 / n as f64).sin();
    -4.0 * s * s / (h * h)
}

/// Batched real FFTs of the rows of a [`Field`] (unnormalised both ways:
/// forward then inverse multiplies by `nx`).
pub struct RowFft {
    /// Real row length.
    pub nx: usize,
    /// Complex coefficients per row, `nx/2 + 1`.
    pub nk: usize,
    fwd: Arc<dyn RealToComplex<f64>>,
    inv: Arc<dyn ComplexToReal<f64>>,
    scratch_len: usize,
}

impl RowFft {
    /// Plans for rows of length `nx`.
    pub fn new(nx: usize) -> Self {
        let mut planner = RealFftPlanner::<f64>::new();
        let fwd = planner.plan_fft_forward(nx);
        let inv = planner.plan_fft_inverse(nx);
        let scratch_len = fwd.get_scratch_len().max(inv.get_scratch_len());
        Self {
            nx,
            nk: nx / 2 + 1,
            fwd,
            inv,
            scratch_len,
        }
    }

    /// Scratch length (complex values) one row transform needs.
    pub fn scratch_len(&self) -> usize {
        self.scratch_len
    }

    /// Forward transform of one real row held in `work` (destroyed) into `out` (`nk` values).
    #[inline]
    pub fn forward_row(&self, work: &mut [f64], out: &mut [Complex64], scratch: &mut [Complex64]) {
        self.fwd
            .process_with_scratch(work, out, scratch)
            .expect("row FFT sizes are fixed at construction");
    }

    /// Inverse transform of one spectral row `spec` (destroyed) into `out` (`nx` values).
    #[inline]
    pub fn inverse_row(&self, spec: &mut [Complex64], out: &mut [f64], scratch: &mut [Complex64]) {
        // The real transform needs exactly real DC and Nyquist coefficients.
        spec[0].im = 0.0;
        let last = spec.len() - 1;
        spec[last].im = 0.0;
        self.inv
            .process_with_scratch(spec, out, scratch)
            .expect("row FFT sizes are fixed at construction");
    }
}

/// Reusable per-row buffers for batched transforms (one set per row, so that
/// rows can be transformed in parallel without allocating).
pub struct RowBuffers {
    /// Real work rows, `rows * nx`.
    pub work: Vec<f64>,
    /// FFT scratch, `rows * scratch_len`.
    pub scratch: Vec<Complex64>,
    scratch_len: usize,
    nx: usize,
}

impl RowBuffers {
    /// Buffers for up to `rows` rows of the plan `fft`.
    pub fn new(fft: &RowFft, rows: usize) -> Self {
        let sl = fft.scratch_len().max(1);
        Self {
            work: vec![0.0; rows * fft.nx],
            scratch: vec![Complex64::new(0.0, 0.0); rows * sl],
            scratch_len: sl,
            nx: fft.nx,
        }
    }

    /// Parallel iterator over (row index, real work row, scratch row) for the first `rows` rows.
    pub fn par_rows(
        &mut self,
        rows: usize,
    ) -> impl IndexedParallelIterator<Item = (usize, (&mut [f64], &mut [Complex64]))> {
        self.work[..rows * self.nx]
            .par_chunks_mut(self.nx)
            .zip(self.scratch[..rows * self.scratch_len].par_chunks_mut(self.scratch_len))
            .enumerate()
    }

    /// Scratch values per row.
    pub fn scratch_len(&self) -> usize {
        self.scratch_len
    }

    /// The work row and scratch row of row 0 (for serial, row-at-a-time transforms).
    pub fn first(&mut self) -> (&mut [f64], &mut [Complex64]) {
        (
            &mut self.work[..self.nx],
            &mut self.scratch[..self.scratch_len],
        )
    }

    /// Scratch rows only.
    pub fn par_scratch(&mut self, rows: usize) -> rayon::slice::ChunksMut<'_, Complex64> {
        self.scratch[..rows * self.scratch_len].par_chunks_mut(self.scratch_len)
    }
}

/// Forward-transform the interior rows `first..first+rows` of `f` into `spec`
/// (`rows * nk` values, row `first` first), in parallel over rows.
pub fn forward_field(
    fft: &RowFft,
    f: &Field,
    first: usize,
    rows: usize,
    spec: &mut [Complex64],
    buf: &mut RowBuffers,
) {
    let nk = fft.nk;
    buf.par_rows(rows)
        .zip(spec[..rows * nk].par_chunks_mut(nk))
        .for_each(|((r, (work, scratch)), out)| {
            work.copy_from_slice(f.row(first + r));
            fft.forward_row(work, out, scratch);
        });
}

/// Inverse-transform `spec` (`rows * nk`, destroyed) into interior rows
/// `first..first+rows` of `f`, multiplying by `scale`.
pub fn inverse_field(
    fft: &RowFft,
    spec: &mut [Complex64],
    first: usize,
    rows: usize,
    f: &mut Field,
    scale: f64,
    buf: &mut RowBuffers,
) {
    let nk = fft.nk;
    let nx = fft.nx;
    let stride = f.stride;
    let start = (first + 1) * stride;
    f.data[start..start + rows * stride]
        .par_chunks_mut(stride)
        .zip(spec[..rows * nk].par_chunks_mut(nk))
        .zip(buf.par_scratch(rows))
        .for_each(|((row, sp), scratch)| {
            let out = &mut row[1..1 + nx];
            fft.inverse_row(sp, out, scratch);
            if scale != 1.0 {
                out.iter_mut().for_each(|x| *x *= scale);
            }
        });
}

/// Pivots of the Thomas algorithm for one wall-bounded operator
/// `alpha I + beta (L_x + L_y)` (constant off-diagonal `off = beta/h^2`), for
/// the fused sweeps of the projection step, which apply the elimination and
/// the substitution one row at a time.
///
/// * [`WallFactors::bottom_up`] eliminates in ascending row order:
///   `d'_j = (d_j - off d'_{j-1}) inv_j`, then `x_j = d'_j - off inv_j x_{j+1}`
///   descending (`inv_j = 1 / piv_j`, `piv_j = b_j - off^2 inv_{j-1}`).
/// * [`WallFactors::top_down`] eliminates in descending row order:
///   `d'_j = (d_j - off d'_{j+1}) inv_j`, then `x_j = d'_j - off inv_j x_{j-1}`
///   ascending (`piv_j = b_j - off^2 inv_{j+1}`).
///
/// The singular Neumann Poisson problem (`alpha = 0`, `end_extra = +1`) at
/// `k = 0` has its row 0 pinned (`x_0 = 0`, as in [`YSolver`]): in the top-down
/// order that row is eliminated last and carries no coupling to row 1, so its
/// `inv` is 1 and the caller sets `d'_0 = 0` for `k = 0` (see [`WallFactors::pinned`]).
pub struct WallFactors {
    /// Off-diagonal `beta / h^2`.
    pub off: f64,
    /// `1 / pivot`, `[row][k]`, `nk` a row (the kernels duplicate each
    /// value in registers to multiply interleaved complex rows lane by lane).
    pub inv: Vec<f64>,
    /// Whether the k = 0 row 0 is pinned (singular Poisson).
    pub pinned: bool,
    /// Elimination order: ascending rows (`bottom_up`) or descending.
    pub ascending: bool,
    nk: usize,
}

impl WallFactors {
    /// Diagonal `alpha + beta (lambda_x + (-2 + extra)/h^2)` of one row, with
    /// `extra = end_extra` on the first and last row (`at_end`), 0 elsewhere.
    fn diag(alpha: f64, beta: f64, h: f64, lx: f64, end_extra: f64, at_end: bool) -> f64 {
        let extra = if at_end { end_extra } else { 0.0 };
        alpha + beta * (lx + (-2.0 + extra) / (h * h))
    }

    /// Factors for elimination in ascending row order (no pinning: `alpha != 0`).
    pub fn bottom_up(nx: usize, n: usize, h: f64, alpha: f64, beta: f64, end_extra: f64) -> Self {
        assert!(
            alpha != 0.0,
            "bottom-up factors are for the regular Helmholtz problems"
        );
        Self::block(nx, n, h, alpha, beta, [end_extra; 2], true, false)
    }

    /// Factors for elimination in descending row order, row 0 pinned at `k = 0`
    /// when the problem is singular.
    pub fn top_down(nx: usize, n: usize, h: f64, alpha: f64, beta: f64, end_extra: f64) -> Self {
        let pinned = alpha == 0.0 && end_extra == 1.0;
        Self::block(nx, n, h, alpha, beta, [end_extra; 2], false, pinned)
    }

    /// Factors of a block of `n` rows whose first and last rows get the
    /// diagonal extras `extra = [first, last]` (at a wall -1 for u's ghost,
    /// +1 for the Neumann Poisson problem; 0 where the block is cut from a
    /// neighbour row whose coupling the caller carries on the right-hand
    /// side), eliminated in ascending or descending row order; `pin` pins
    /// row 0 at `k = 0` (descending order only: it is eliminated last).
    #[allow(clippy::too_many_arguments)]
    pub fn block(
        nx: usize,
        n: usize,
        h: f64,
        alpha: f64,
        beta: f64,
        extra: [f64; 2],
        ascending: bool,
        pin: bool,
    ) -> Self {
        assert!(
            !(pin && ascending),
            "a pinned row 0 must be eliminated last"
        );
        let nk = nx / 2 + 1;
        let off = beta / (h * h);
        let mut inv = vec![0.0; n * nk];
        for k in 0..nk {
            let lx = lambda_x(k, nx, h);
            let d = |j: usize| {
                let e = if j == 0 {
                    extra[0]
                } else if j == n - 1 {
                    extra[1]
                } else {
                    0.0
                };
                Self::diag(alpha, beta, h, lx, e, j == 0 || j == n - 1)
            };
            if ascending {
                inv[k] = 1.0 / d(0);
                for j in 1..n {
                    inv[j * nk + k] = 1.0 / (d(j) - off * (off * inv[(j - 1) * nk + k]));
                }
            } else {
                inv[(n - 1) * nk + k] = 1.0 / d(n - 1);
                for j in (0..n - 1).rev() {
                    let piv = if pin && k == 0 && j == 0 {
                        1.0
                    } else {
                        d(j) - off * (off * inv[(j + 1) * nk + k])
                    };
                    inv[j * nk + k] = 1.0 / piv;
                }
            }
        }
        Self {
            off,
            inv,
            pinned: pin,
            ascending,
            nk,
        }
    }

    /// The spike `s = A^{-1} (-off e_start)`, `[row][k]`: the response of the
    /// block to a unit value of the cut-off neighbour of the row where its
    /// elimination starts (the first row when ascending, the last when
    /// descending). A block solution `y` with that neighbour left out becomes
    /// the true one as `y + s z` once the neighbour's value `z` is known.
    pub fn spike(&self) -> Vec<f64> {
        let nk = self.nk;
        let n = self.inv.len() / nk;
        let mut s = vec![0.0; n * nk];
        let order: Vec<usize> = if self.ascending {
            (0..n).collect()
        } else {
            (0..n).rev().collect()
        };
        for k in 0..nk {
            // Elimination with the right-hand side -off at the start row.
            let mut prev = 0.0;
            for (i, &j) in order.iter().enumerate() {
                let r = if i == 0 { -self.off } else { 0.0 };
                let mut d = (r - self.off * prev) * self.inv[j * nk + k];
                if self.pinned && k == 0 && j == 0 {
                    d = 0.0;
                }
                s[j * nk + k] = d;
                prev = d;
            }
            // Back substitution in the opposite order.
            let mut next = 0.0;
            for (i, &j) in order.iter().rev().enumerate() {
                let x = if i == 0 {
                    s[j * nk + k]
                } else {
                    s[j * nk + k] - self.off * self.inv[j * nk + k] * next
                };
                s[j * nk + k] = x;
                next = x;
            }
        }
        s
    }

    /// `inv` of row `j` for the wavenumbers `k0..k1`.
    #[inline]
    pub fn row_part(&self, j: usize, k0: usize, k1: usize) -> &[f64] {
        &self.row(j)[k0..k1]
    }

    /// `inv` of row `j` (`nk` values).
    #[inline]
    pub fn row(&self, j: usize) -> &[f64] {
        &self.inv[j * self.nk..(j + 1) * self.nk]
    }
}

/// Boundary treatment of one operator along y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum YBoundary {
    /// Walls: unknowns on `n` rows; `end_extra` is added to the (-2) diagonal of
    /// the y second difference at the first and last row: -1 for a Dirichlet
    /// ghost `g = 2 U_wall - u_inner` (cell-centred u), 0 for face-centred
    /// Dirichlet (v: the wall value is not an unknown), +1 for Neumann (phi).
    Walls { end_extra: f64 },
    /// Periodic in y (y-FFT).
    Periodic,
}

/// Direct solver of `(alpha I + beta (L_x + L_y)) x = b` for every wavenumber,
/// on `n` rows of a spectral array. With `alpha = 0` (Poisson) and Neumann walls
/// or periodic y the `k = 0` problem is singular: its first value is pinned to
/// zero (the mean is arbitrary; the right-hand side must have zero mean).
pub struct YSolver {
    n: usize,
    nk: usize,
    kind: YKind,
}

enum YKind {
    Thomas {
        off: f64,
        /// 1 / pivot, `[row][k]`.
        inv: Vec<f64>,
        /// Modified super-diagonal c', `[row][k]`.
        cp: Vec<f64>,
        /// Whether the k = 0 first row is pinned (singular Poisson).
        pinned: bool,
    },
    Periodic {
        /// Inverse eigenvalues, `[m][k]` (0 for the singular mode).
        inv_eig: Vec<f64>,
        fwd: Arc<dyn rustfft::Fft<f64>>,
        inv: Arc<dyn rustfft::Fft<f64>>,
        col: Vec<Complex64>,
        scratch: Vec<Complex64>,
    },
}

impl YSolver {
    /// Factor `alpha I + beta (L_x + L_y)` on `n` rows for an x-grid of `nx` cells of side `h`.
    pub fn new(nx: usize, n: usize, h: f64, alpha: f64, beta: f64, bc: YBoundary) -> Self {
        let nk = nx / 2 + 1;
        let h2 = h * h;
        let kind = match bc {
            YBoundary::Walls { end_extra } => {
                let off = beta / h2;
                let mut inv = vec![0.0; n * nk];
                let mut cp = vec![0.0; n * nk];
                let singular = alpha == 0.0 && end_extra == 1.0;
                for k in 0..nk {
                    let lx = lambda_x(k, nx, h);
                    let diag = |j: usize| {
                        let extra = if j == 0 || j == n - 1 { end_extra } else { 0.0 };
                        alpha + beta * (lx + (-2.0 + extra) / h2)
                    };
                    let pin = singular && k == 0;
                    // Row 0.
                    let (b0, c0) = if pin { (1.0, 0.0) } else { (diag(0), off) };
                    inv[k] = 1.0 / b0;
                    cp[k] = c0 * inv[k];
                    for j in 1..n {
                        let c = if j + 1 < n { off } else { 0.0 };
                        let piv = diag(j) - off * cp[(j - 1) * nk + k];
                        inv[j * nk + k] = 1.0 / piv;
                        cp[j * nk + k] = c / piv;
                    }
                }
                YKind::Thomas {
                    off,
                    inv,
                    cp,
                    pinned: singular,
                }
            }
            YBoundary::Periodic => {
                let mut planner = rustfft::FftPlanner::<f64>::new();
                let fwd = planner.plan_fft_forward(n);
                let inv = planner.plan_fft_inverse(n);
                let sl = fwd
                    .get_inplace_scratch_len()
                    .max(inv.get_inplace_scratch_len());
                let mut inv_eig = vec![0.0; n * nk];
                for m in 0..n {
                    let ly = lambda_x(m, n, h);
                    for k in 0..nk {
                        let e = alpha + beta * (lambda_x(k, nx, h) + ly);
                        // Scale by 1/n for the unnormalised y round trip.
                        inv_eig[m * nk + k] = if e == 0.0 { 0.0 } else { 1.0 / (e * n as f64) };
                    }
                }
                YKind::Periodic {
                    inv_eig,
                    fwd,
                    inv,
                    col: vec![Complex64::new(0.0, 0.0); n],
                    scratch: vec![Complex64::new(0.0, 0.0); sl],
                }
            }
        };
        Self { n, nk, kind }
    }

    /// Rows this solver works on.
    pub fn rows(&self) -> usize {
        self.n
    }

    /// Solve in place on `data` (`n * nk` values, `[row][k]`).
    pub fn solve(&mut self, data: &mut [Complex64]) {
        let (n, nk) = (self.n, self.nk);
        debug_assert!(data.len() >= n * nk);
        match &mut self.kind {
            YKind::Thomas {
                off,
                inv,
                cp,
                pinned,
            } => {
                let off = *off;
                if *pinned {
                    data[0] = Complex64::new(0.0, 0.0);
                }
                // Forward sweep: d'_j = (d_j - off d'_{j-1}) / piv_j.
                for (d, s) in data[..nk].iter_mut().zip(&inv[..nk]) {
                    *d *= *s;
                }
                for j in 1..n {
                    let (prev, cur) = data[(j - 1) * nk..(j + 1) * nk].split_at_mut(nk);
                    let invj = &inv[j * nk..(j + 1) * nk];
                    for ((d, p), s) in cur.iter_mut().zip(prev.iter()).zip(invj) {
                        *d = (*d - *p * off) * *s;
                    }
                }
                // Back substitution: x_j = d'_j - c'_j x_{j+1}.
                for j in (0..n - 1).rev() {
                    let (cur, next) = data[j * nk..(j + 2) * nk].split_at_mut(nk);
                    let cpj = &cp[j * nk..(j + 1) * nk];
                    for ((d, x), c) in cur.iter_mut().zip(next.iter()).zip(cpj) {
                        *d -= *x * *c;
                    }
                }
            }
            YKind::Periodic {
                inv_eig,
                fwd,
                inv,
                col,
                scratch,
            } => {
                for k in 0..nk {
                    for j in 0..n {
                        col[j] = data[j * nk + k];
                    }
                    fwd.process_with_scratch(col, scratch);
                    for m in 0..n {
                        col[m] *= inv_eig[m * nk + k];
                    }
                    inv.process_with_scratch(col, scratch);
                    for j in 0..n {
                        data[j * nk + k] = col[j];
                    }
                }
            }
        }
    }
}

/// How the ghost rows of a field are filled before a stencil is applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GhostY {
    /// Periodic in y.
    Periodic,
    /// Dirichlet at a wall half a cell away: `g = 2 U - inner` (u rows).
    Dirichlet { bottom: f64, top: f64 },
    /// Neumann: `g = inner` (cell-centred scalars).
    Neumann,
    /// Zero ghost rows (v with wall rows stored).
    Zero,
}

/// Fill the ghost rows by `rule`, then the ghost columns periodically.
pub fn fill_ghosts(f: &mut Field, rule: GhostY) {
    let s = f.stride;
    let n = f.rows;
    match rule {
        GhostY::Periodic => f.fill_ghosts_periodic_y(),
        GhostY::Dirichlet { bottom, top } => {
            for i in 0..s {
                f.data[i] = 2.0 * bottom - f.data[s + i];
                f.data[(n + 1) * s + i] = 2.0 * top - f.data[n * s + i];
            }
        }
        GhostY::Neumann => {
            f.data.copy_within(s..2 * s, 0);
            f.data.copy_within(n * s..(n + 1) * s, (n + 1) * s);
        }
        GhostY::Zero => {
            f.data[..s].iter_mut().for_each(|x| *x = 0.0);
            f.data[(n + 1) * s..].iter_mut().for_each(|x| *x = 0.0);
        }
    }
    f.fill_ghosts_periodic_x();
}

/// 5-point Laplacian `(f_E + f_W + f_N + f_S - 4 f)/h^2` of `f` (ghosts filled) at
/// interior row `j`, column `i`.
#[inline(always)]
pub fn laplacian_at(f: &Field, i: usize, j: usize, inv_h2: f64) -> f64 {
    let s = f.stride;
    let c = (j + 1) * s + i + 1;
    let d = &f.data;
    (d[c + 1] + d[c - 1] + d[c + s] + d[c - s] - 4.0 * d[c]) * inv_h2
}

#[cfg(test)]
mod tests;

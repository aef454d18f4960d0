//! The step between walls on one thread, fused: three sweeps over the rows
//! of the spectral arrays instead of the passes of
//! [`step_passes`](super::reference), each row read once a sweep while it
//! is in cache. [`FluidSolver::step_walls`] also chooses between this
//! serial version and the two-band parallel one of [`super::split`].

use super::advection::RhsCoef;
use super::fast_solver::WallFactors;
use super::kernels::{
    DxPlanes, SweepCoef, ascend_row, ascend_row_wall, descend_row, descend_row_wall,
    eliminate_u_row, eliminate_v_row,
};
use super::simd::{as_f64, as_f64_mut};
use super::solver::{FluidSolver, Rows};
use super::types::FluidState;
use crate::grid::Field;
use realfft::num_complex::Complex64;

/// Thomas factors of the three wall-bounded solves, ordered for the fused
/// sweeps of [`FluidSolver::step_walls`]: u and v eliminated bottom up, the
/// Poisson problem top down.
pub(super) struct WallSweeps {
    pub(super) u: WallFactors,
    pub(super) v: WallFactors,
    pub(super) p: WallFactors,
    /// `D_x^+` and `D_x^-` as planes for [`Lanes::cmul`](super::simd::Lanes::cmul).
    pub(super) dxp: DxPlanes,
    pub(super) dxm: DxPlanes,
    /// A zero spectral row, the value beyond the first or last row.
    pub(super) zero: Vec<Complex64>,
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

impl FluidSolver {
    /// The scalars of the fused sweeps for the current state.
    pub(super) fn sweep_coef(&self, coef: &RhsCoef) -> SweepCoef {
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
    pub(super) fn step_walls(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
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
}

//! The two-band parallel step between walls: the rows are cut in two bands
//! swept by two threads that meet at a spin barrier, with twisted Thomas
//! solves for u and v and a spike correction for the Poisson problem (see
//! [`FluidSolver::step_walls_split`]). It agrees with the serial fused step
//! of [`super::fused`] to rounding.

use super::fast_solver::WallFactors;
use super::kernels::{
    climb_row, climb_row_top, descend_row, descend_row_wall, eliminate_u_row, eliminate_v_row,
    finish_row, finish_row_wall, substitute_row,
};
use super::simd::{as_f64, as_f64_mut};
use super::solver::{FluidSolver, Rows};
use super::team::{Shared, SpinBarrier};
use super::types::FluidState;
use crate::grid::Field;
use realfft::num_complex::Complex64;
use std::sync::atomic::{AtomicBool, Ordering};

/// What the two-band parallel step ([`FluidSolver::step_walls_split`]) adds
/// to the serial factors: the lower band is rows `0..m`, the upper `m..ny`.
pub(super) struct SplitFactors {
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

impl FluidSolver {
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
    pub(super) fn step_walls_split(
        &mut self,
        state: &mut FluidState,
        force: Option<(&Field, &Field)>,
    ) {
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
}

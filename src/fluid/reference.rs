//! The scheme, and the step pass by pass: its readable reference version.
//!
//! The step is the second-order incremental projection (Brown, Cortez & Minion 2001 style):
//!
//! ```text
//! rho (u* - u^n)/dt + rho [3/2 N(u^n) - 1/2 N(u^{n-1})] = -grad p^{n-1/2} + mu/2 lap(u* + u^n) + f
//! lap phi = (rho/dt) div u*            (Neumann at walls, periodic in x)
//! u^{n+1} = u* - (dt/rho) grad phi,    p^{n+1/2} = p^{n-1/2} + phi - (mu dt/(2 rho)) lap phi
//! ```
//!
//! With [`super::PressurePredictor::Extrapolated`] the predictor's
//! `p^{n-1/2}` (in both lines) is `2 p^{n-1/2} - p^{n-3/2}` after the first
//! step (`FluidSolver::step` substitutes it before the passes): the
//! correction `phi` then carries only the pressure's second difference, and
//! a pressure jump that moves with a rigid shell is not left a step behind.
//!
//! Everything between the two pairs of transforms happens in Fourier space
//! along x: the right-hand sides of u and v are assembled in physical space
//! and transformed (2 forward FFTs), the two Helmholtz solves, the divergence,
//! the Poisson solve, the correction and the pressure update are done per
//! wavenumber, and only u and v are transformed back (2 inverse FFTs). The
//! pressure lives in Fourier space for good. That is the transform floor of
//! any FFT-based step.
//!
//! This file holds that step pass by pass over whole spectral arrays, the
//! readable reference version: it is the path for periodic y, and the one
//! the fused sweeps of [`super::fused`] and [`super::split`] are tested
//! against.

use super::fast_solver::inverse_field;
use super::solver::{FluidSolver, Rows};
use super::types::FluidState;
use crate::grid::Field;
use rayon::prelude::*;

impl FluidSolver {
    /// The step pass by pass over whole spectral arrays (any y boundary; the
    /// periodic-y path, and the reference the fused sweeps are tested against).
    pub(super) fn step_passes(&mut self, state: &mut FluidState, force: Option<(&Field, &Field)>) {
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
}

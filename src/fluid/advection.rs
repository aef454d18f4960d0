//! The explicit part of the momentum right-hand side along one grid row:
//! `rho/dt u + mu/2 lap u - rho (3/2 N(u^n) - 1/2 N(u^{n-1})) + f`, with the
//! second-order centred advection `N(u) = div(u u)` on the MAC grid in
//! divergence (conservative) form. Units: N/m^3.
//!
//! At u(i, j): `N_u = ((u_e^2 - u_w^2) + (u_n v_n - u_s v_s)) / h` with
//! cell-centre averages `u_e = (u_{i,j} + u_{i+1,j})/2` and corner averages
//! `u_n = (u_{i,j} + u_{i,j+1})/2`, `v_n = (v_{i-1,j+1} + v_{i,j+1})/2`.
//! At v(i, j): `N_v = ((u_e v_e - u_w v_w) + (v_n^2 - v_s^2)) / h` with corner
//! averages `u_e = (u_{i+1,j-1} + u_{i+1,j})/2`, `v_e = (v_{i,j} + v_{i+1,j})/2`
//! and cell-centre averages `v_n = (v_{i,j} + v_{i,j+1})/2`.
//!
//! Rows are passed padded (ghost cells filled), so the kernels have no
//! wrap-around logic; at a wall the corner values of v are zero, so the wall
//! flux of `u v` vanishes without special cases.

/// Coefficients of the momentum right-hand side.
pub struct RhsCoef {
    pub a: f64,
    pub hm: f64,
    pub inv_h: f64,
    pub inv_h2: f64,
    pub rho: f64,
    pub w_new: f64,
    pub w_old: f64,
    pub adv: bool,
}

/// Padded rows around a u row: u_{j-1}, u_j, u_{j+1}, and v_j, v_{j+1} (its south and north faces).
pub struct UStencil<'a> {
    pub um: &'a [f64],
    pub uc: &'a [f64],
    pub up: &'a [f64],
    pub vs: &'a [f64],
    pub vn: &'a [f64],
}

/// Padded rows around a v row: v_{j-1}, v_j, v_{j+1}, and u_{j-1}, u_j (below and above).
pub struct VStencil<'a> {
    pub vm: &'a [f64],
    pub vc: &'a [f64],
    pub vp: &'a [f64],
    pub us: &'a [f64],
    pub un: &'a [f64],
}

use super::simd::avx2_dispatch;

/// `rho/dt u + mu/2 lap u - rho (3/2 N - 1/2 N_old) + extra + f` along one u row;
/// `np` (padded) holds N_old on entry and N on exit. See [`super::advection`] for N.
pub fn rhs_u_row(
    r: &UStencil,
    k: &RhsCoef,
    extra: f64,
    f: Option<&[f64]>,
    np: &mut [f64],
    out: &mut [f64],
) {
    if k.adv {
        rhs_u_adv(r, k, extra, np, out);
    } else {
        rhs_u_noadv(r, k, extra, np, out);
    }
    if let Some(f) = f {
        for (o, f) in out.iter_mut().zip(f) {
            *o += f;
        }
    }
}

avx2_dispatch!(fn rhs_u_adv(r: &UStencil, k: &RhsCoef, extra: f64, np: &mut [f64], out: &mut [f64]) => rhs_u_impl::<true>);
avx2_dispatch!(fn rhs_u_noadv(r: &UStencil, k: &RhsCoef, extra: f64, np: &mut [f64], out: &mut [f64]) => rhs_u_impl::<false>);
avx2_dispatch!(fn rhs_v_adv(r: &VStencil, k: &RhsCoef, np: &mut [f64], out: &mut [f64]) => rhs_v_impl::<true>);
avx2_dispatch!(fn rhs_v_noadv(r: &VStencil, k: &RhsCoef, np: &mut [f64], out: &mut [f64]) => rhs_v_impl::<false>);

/// The u row kernel without the force, advection on or off at compile time.
#[inline(always)]
fn rhs_u_impl<const ADV: bool>(
    r: &UStencil,
    k: &RhsCoef,
    extra: f64,
    np: &mut [f64],
    out: &mut [f64],
) {
    let n = out.len();
    let (um, uc, up, vs, vn) = (
        &r.um[..n + 2],
        &r.uc[..n + 2],
        &r.up[..n + 2],
        &r.vs[..n + 2],
        &r.vn[..n + 2],
    );
    let np = &mut np[..n + 2];
    for i in 0..n {
        let c = uc[i + 1];
        let (e, w) = (uc[i + 2], uc[i]);
        let (no, so) = (up[i + 1], um[i + 1]);
        let lap = (e + w + no + so - 4.0 * c) * k.inv_h2;
        let mut val = k.a * c + k.hm * lap + extra;
        if ADV {
            let ue = 0.5 * (c + e);
            let uw = 0.5 * (w + c);
            let un = 0.5 * (c + no);
            let us = 0.5 * (so + c);
            let vnn = 0.5 * (vn[i] + vn[i + 1]);
            let vss = 0.5 * (vs[i] + vs[i + 1]);
            let nn = (ue * ue - uw * uw + un * vnn - us * vss) * k.inv_h;
            val -= k.rho * (k.w_new * nn - k.w_old * np[i + 1]);
            np[i + 1] = nn;
        }
        out[i] = val;
    }
}

/// `rho/dt v + mu/2 lap v - rho (3/2 N - 1/2 N_old) + f` along one v row.
pub fn rhs_v_row(r: &VStencil, k: &RhsCoef, f: Option<&[f64]>, np: &mut [f64], out: &mut [f64]) {
    if k.adv {
        rhs_v_adv(r, k, np, out);
    } else {
        rhs_v_noadv(r, k, np, out);
    }
    if let Some(f) = f {
        for (o, f) in out.iter_mut().zip(f) {
            *o += f;
        }
    }
}

/// The v row kernel without the force, advection on or off at compile time.
#[inline(always)]
fn rhs_v_impl<const ADV: bool>(r: &VStencil, k: &RhsCoef, np: &mut [f64], out: &mut [f64]) {
    let n = out.len();
    let (vm, vc, vp, us, un) = (
        &r.vm[..n + 2],
        &r.vc[..n + 2],
        &r.vp[..n + 2],
        &r.us[..n + 2],
        &r.un[..n + 2],
    );
    let np = &mut np[..n + 2];
    for i in 0..n {
        let c = vc[i + 1];
        let (e, w) = (vc[i + 2], vc[i]);
        let (no, so) = (vp[i + 1], vm[i + 1]);
        let lap = (e + w + no + so - 4.0 * c) * k.inv_h2;
        let mut val = k.a * c + k.hm * lap;
        if ADV {
            let ue = 0.5 * (us[i + 2] + un[i + 2]);
            let uw = 0.5 * (us[i + 1] + un[i + 1]);
            let ve = 0.5 * (c + e);
            let vw = 0.5 * (w + c);
            let vnn = 0.5 * (c + no);
            let vss = 0.5 * (so + c);
            let nn = (ue * ve - uw * vw + vnn * vnn - vss * vss) * k.inv_h;
            val -= k.rho * (k.w_new * nn - k.w_old * np[i + 1]);
            np[i + 1] = nn;
        }
        out[i] = val;
    }
}

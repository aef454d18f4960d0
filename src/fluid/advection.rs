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

/// Per-point coefficients of the row kernels, folded once per row:
/// `val = self_c c + nb (e + w + n + s) + extra + new_c N + old_c N_old`
/// with `N = q [products of sums]` (the `1/2` of each average folded into `q`).
struct Folded {
    self_c: f64,
    nb: f64,
    q: f64,
    new_c: f64,
    old_c: f64,
}

impl Folded {
    #[inline(always)]
    fn new(k: &RhsCoef) -> Self {
        let nb = k.hm * k.inv_h2;
        Self {
            self_c: k.a - 4.0 * nb,
            nb,
            q: 0.25 * k.inv_h,
            new_c: -k.rho * k.w_new,
            old_c: k.rho * k.w_old,
        }
    }
}

/// The u row kernel without the force, advection on or off at compile time.
/// `N_u = ((u_e^2 - u_w^2) + (u_n v_n - u_s v_s))/h` is evaluated as
/// `(1/4h) [(e - w)(e + 2c + w) + (c + n)(v_n,i-1 + v_n,i) - (s + c)(v_s,i-1 + v_s,i)]`.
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
    let f = Folded::new(k);
    for i in 0..n {
        let c = uc[i + 1];
        let (e, w) = (uc[i + 2], uc[i]);
        let (no, so) = (up[i + 1], um[i + 1]);
        let mut val = f.self_c * c + f.nb * ((e + w) + (no + so)) + extra;
        if ADV {
            let xx = (e - w) * ((e + w) + (c + c));
            let yn = (c + no) * (vn[i] + vn[i + 1]);
            let ys = (so + c) * (vs[i] + vs[i + 1]);
            let nn = (xx + (yn - ys)) * f.q;
            val += f.new_c * nn + f.old_c * np[i + 1];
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
/// `N_v = ((u_e v_e - u_w v_w) + (v_n^2 - v_s^2))/h` is evaluated as
/// `(1/4h) [(u_s,i+1 + u_n,i+1)(c + e) - (u_s,i + u_n,i)(w + c) + (n - s)(n + 2c + s)]`.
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
    let f = Folded::new(k);
    for i in 0..n {
        let c = vc[i + 1];
        let (e, w) = (vc[i + 2], vc[i]);
        let (no, so) = (vp[i + 1], vm[i + 1]);
        let mut val = f.self_c * c + f.nb * ((e + w) + (no + so));
        if ADV {
            let xe = (us[i + 2] + un[i + 2]) * (c + e);
            let xw = (us[i + 1] + un[i + 1]) * (w + c);
            let yy = (no - so) * ((no + so) + (c + c));
            let nn = ((xe - xw) + yy) * f.q;
            val += f.new_c * nn + f.old_c * np[i + 1];
            np[i + 1] = nn;
        }
        out[i] = val;
    }
}

//! Second-order centred advection `N(u) = div(u u)` on the MAC grid, in
//! divergence (conservative) form, at one u or v point. Units: m/s^2.
//!
//! Both fields must have their ghost layers filled and share the same row
//! stride. At a wall the corner values of v are zero, so the wall flux of
//! `u v` vanishes without special cases.

use crate::grid::Field;

/// `N_u = d(u u)/dx + d(u v)/dy` at the u point with flat index `c`:
/// `((u_e^2 - u_w^2) + (u_n v_n - u_s v_s)) / h`, with cell-centre averages
/// `u_e = (u_{i,j} + u_{i+1,j})/2` and corner averages
/// `u_n = (u_{i,j} + u_{i,j+1})/2`, `v_n = (v_{i-1,j+1} + v_{i,j+1})/2`.
#[inline(always)]
pub fn advect_u_at(u: &Field, v: &Field, c: usize, s: usize, inv_h: f64) -> f64 {
    let d = &u.data;
    let w = &v.data;
    let uc = d[c];
    let ue = 0.5 * (uc + d[c + 1]);
    let uw = 0.5 * (d[c - 1] + uc);
    let un = 0.5 * (uc + d[c + s]);
    let us = 0.5 * (d[c - s] + uc);
    // v(i, j+1) has flat index c + s; v(i, j) has c.
    let vn = 0.5 * (w[c + s - 1] + w[c + s]);
    let vs = 0.5 * (w[c - 1] + w[c]);
    (ue * ue - uw * uw + un * vn - us * vs) * inv_h
}

/// `N_v = d(u v)/dx + d(v v)/dy` at the v point with flat index `c`:
/// `((u_e v_e - u_w v_w) + (v_n^2 - v_s^2)) / h`, with corner averages
/// `u_e = (u_{i+1,j-1} + u_{i+1,j})/2`, `v_e = (v_{i,j} + v_{i+1,j})/2` and
/// cell-centre averages `v_n = (v_{i,j} + v_{i,j+1})/2`.
#[inline(always)]
pub fn advect_v_at(u: &Field, v: &Field, c: usize, s: usize, inv_h: f64) -> f64 {
    let d = &u.data;
    let w = &v.data;
    let vc = w[c];
    let ue = 0.5 * (d[c - s + 1] + d[c + 1]);
    let uw = 0.5 * (d[c - s] + d[c]);
    let ve = 0.5 * (vc + w[c + 1]);
    let vw = 0.5 * (w[c - 1] + vc);
    let vn = 0.5 * (vc + w[c + s]);
    let vs = 0.5 * (w[c - s] + vc);
    (ue * ve - uw * vw + vn * vn - vs * vs) * inv_h
}

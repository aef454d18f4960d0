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

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A periodic n x n MAC grid on [0, 2 pi)^2 with the Taylor–Green field
    /// `u = sin x cos y` (at (i h, (j + 1/2) h)), `v = -cos x sin y` (at
    /// ((i + 1/2) h, j h)); rows padded by one ghost each side.
    struct Tg {
        n: usize,
        h: f64,
        u: Vec<Vec<f64>>,
        v: Vec<Vec<f64>>,
    }

    impl Tg {
        fn new(n: usize) -> Self {
            let h = 2.0 * PI / n as f64;
            let pad = |row: Vec<f64>| {
                let mut p = Vec::with_capacity(n + 2);
                p.push(row[n - 1]);
                p.extend_from_slice(&row);
                p.push(row[0]);
                p
            };
            let u = (0..n)
                .map(|j| {
                    let y = (j as f64 + 0.5) * h;
                    pad((0..n).map(|i| (i as f64 * h).sin() * y.cos()).collect())
                })
                .collect();
            let v = (0..n)
                .map(|j| {
                    let y = j as f64 * h;
                    pad((0..n)
                        .map(|i| -((i as f64 + 0.5) * h).cos() * y.sin())
                        .collect())
                })
                .collect();
            Self { n, h, u, v }
        }

        fn coef(&self, adv: bool, hm: f64) -> RhsCoef {
            RhsCoef {
                a: 0.0,
                hm,
                inv_h: 1.0 / self.h,
                inv_h2: 1.0 / (self.h * self.h),
                rho: 1.0,
                w_new: 1.0,
                w_old: 0.0,
                adv,
            }
        }

        /// The u and v rows of the right-hand side with `coef`.
        fn rows(&self, k: &RhsCoef) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
            let n = self.n;
            let w = |j: isize| j.rem_euclid(n as isize) as usize;
            let mut ru = vec![vec![0.0; n]; n];
            let mut rv = vec![vec![0.0; n]; n];
            let mut np = vec![0.0; n + 2];
            for j in 0..n as isize {
                let r = UStencil {
                    um: &self.u[w(j - 1)],
                    uc: &self.u[w(j)],
                    up: &self.u[w(j + 1)],
                    vs: &self.v[w(j)],
                    vn: &self.v[w(j + 1)],
                };
                rhs_u_row(&r, k, 0.0, None, &mut np, &mut ru[w(j)]);
                let r = VStencil {
                    vm: &self.v[w(j - 1)],
                    vc: &self.v[w(j)],
                    vp: &self.v[w(j + 1)],
                    us: &self.u[w(j - 1)],
                    un: &self.u[w(j)],
                };
                rhs_v_row(&r, k, None, &mut np, &mut rv[w(j)]);
            }
            (ru, rv)
        }
    }

    /// Max errors of `-N` against the exact `-(u.grad)u` of Taylor–Green
    /// (`N_u = sin(2x)/2`, `N_v = sin(2y)/2`), the sums of N over the box
    /// (relative to the sum of |N|), and of `lap` against `-2 (u, v)`.
    fn errors(n: usize) -> [f64; 3] {
        let g = Tg::new(n);
        let h = g.h;
        let (nu, nv) = g.rows(&g.coef(true, 0.0));
        let (lu, lv) = g.rows(&g.coef(false, 1.0));
        let (mut en, mut el, mut sum, mut abs) = (0.0_f64, 0.0_f64, 0.0, 0.0);
        for j in 0..n {
            for i in 0..n {
                let (xu, yv) = (i as f64 * h, j as f64 * h);
                en = en.max((-nu[j][i] - 0.5 * (2.0 * xu).sin()).abs());
                en = en.max((-nv[j][i] - 0.5 * (2.0 * yv).sin()).abs());
                el = el.max((lu[j][i] + 2.0 * g.u[j][i + 1]).abs());
                el = el.max((lv[j][i] + 2.0 * g.v[j][i + 1]).abs());
                sum += nu[j][i] + nv[j][i];
                abs += nu[j][i].abs() + nv[j][i].abs();
            }
        }
        [en, el, sum.abs() / abs]
    }

    /// The centred advection and the five-point Laplacian of the row kernels
    /// are second order on a smooth periodic field, and the advection in
    /// divergence form sums to zero over the box (it only moves momentum).
    /// Measured: advection errors 3.13e-2, 7.98e-3, 2.00e-3 at n = 16, 32, 64
    /// (ratios 3.92, 3.98); Laplacian 2.51e-2, 6.39e-3, 1.60e-3 (3.93,
    /// 3.98); sums at most 2.3e-17 of sum |N| (bound 1e-16, about 4x).
    #[test]
    fn row_kernels_are_second_order_and_advection_conserves_momentum() {
        let e = [16, 32, 64].map(errors);
        eprintln!("advection, laplacian, relative sum: {e:?}");
        for w in e.windows(2) {
            for (a, b) in w[0].iter().zip(&w[1]).take(2) {
                let r = a / b;
                assert!(r > 3.8 && r < 4.2, "ratio {r} in {e:?}");
            }
        }
        for x in &e {
            assert!(x[2] < 1e-16, "net advection {x:?}");
        }
    }
}

//! The SIMD row kernels of the fused and the split steps: each does one
//! sweep's work on one spectral row (an elimination, a back substitution,
//! the divergence, the projection), written once over [`Lanes`] and
//! compiled for SSE2 and AVX2 (see [`super::simd`]).

use super::simd::{Lanes, avx2_dispatch, complex_planes};
use realfft::num_complex::Complex64;

/// Scalars of the fused sweeps.
pub(super) struct SweepCoef {
    /// `rho/dt`.
    pub(super) a: f64,
    /// `1/h`.
    pub(super) inv_h: f64,
    /// Off-diagonals of the u, v and Poisson systems.
    pub(super) off_u: f64,
    pub(super) off_v: f64,
    pub(super) off_p: f64,
    /// `dt/rho` and `dt/(rho h)`.
    pub(super) c: f64,
    pub(super) ch: f64,
    /// `mu/2`.
    pub(super) hm: f64,
    /// Factor applied to the final u, v coefficients (the `1/nx` of the inverse FFT, or 1).
    pub(super) scale: f64,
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
pub(super) struct DxPlanes {
    re: Vec<f64>,
    im: Vec<f64>,
}

impl DxPlanes {
    pub(super) fn new(d: &[Complex64]) -> Self {
        let (re, im) = complex_planes(d);
        Self { re, im }
    }

    /// The factors of wavenumbers `k0..k1`.
    #[inline]
    pub(super) fn view(&self, k0: usize, k1: usize) -> DxView<'_> {
        DxView {
            re: &self.re[2 * k0..2 * k1],
            im: &self.im[2 * k0..2 * k1],
        }
    }
}

/// [`DxPlanes`] of a range of wavenumbers, offsets counted from its start.
#[derive(Clone, Copy)]
pub(super) struct DxView<'a> {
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
    pub(super) fn eliminate_u_row(s: &mut [f64], prev: &[f64], p: &[f64], dxm: &DxView<'_>, inv: &[f64], off: f64)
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
    pub(super) fn eliminate_v_row(s: &mut [f64], prev: &[f64], p: [&[f64]; 2], inv_h: f64, inv: &[f64], off: f64)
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
    pub(super) fn descend_row(k: &SweepCoef, cur: [&mut [f64]; 3], up: [&[f64]; 3], inv: [&[f64]; 3], dxp: &DxView<'_>)
        => descend_impl::<true>
);
avx2_dispatch!(
    /// [`descend_row`] for row 0, whose lower v face is the wall (v = 0, not solved for).
    pub(super) fn descend_row_wall(k: &SweepCoef, cur: [&mut [f64]; 3], up: [&[f64]; 3], inv: [&[f64]; 3], dxp: &DxView<'_>)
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
    pub(super) fn ascend_row(k: &SweepCoef, src: [&[f64]; 3], p: &mut [f64], dst: [&mut [f64]; 3], near: [&[f64]; 2], inv_p: &[f64], d: [&DxView<'_>; 2])
        => ascend_impl::<true>
);
avx2_dispatch!(
    /// [`ascend_row`] for row 0, whose lower v face is the wall (no v output).
    pub(super) fn ascend_row_wall(k: &SweepCoef, src: [&[f64]; 3], p: &mut [f64], dst: [&mut [f64]; 3], near: [&[f64]; 2], inv_p: &[f64], d: [&DxView<'_>; 2])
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
    pub(super) fn climb_row(k: &SweepCoef, cur: [&mut [f64]; 3], down: [&[f64]; 3], inv: [&[f64]; 3], dxp: &DxView<'_>)
        => climb_impl::<true>
);
avx2_dispatch!(
    /// [`climb_row`] for the top row, whose upper v face is the wall.
    pub(super) fn climb_row_top(k: &SweepCoef, cur: [&mut [f64]; 3], down: [&[f64]; 3], inv: [&[f64]; 3], dxp: &DxView<'_>)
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
    pub(super) fn substitute_row(x: &mut [f64], nb: &[f64], inv: &[f64], off: f64) => substitute_impl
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
    pub(super) fn finish_row(k: &SweepCoef, src: [&[f64]; 3], p: &mut [f64], dst: [&mut [f64]; 3], near: [&[f64]; 2], sz: [&[f64]; 2], d: [&DxView<'_>; 2])
        => finish_impl::<true>
);
avx2_dispatch!(
    /// [`finish_row`] for row 0, whose lower v face is the wall (no v output).
    pub(super) fn finish_row_wall(k: &SweepCoef, src: [&[f64]; 3], p: &mut [f64], dst: [&mut [f64]; 3], near: [&[f64]; 2], sz: [&[f64]; 2], d: [&DxView<'_>; 2])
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

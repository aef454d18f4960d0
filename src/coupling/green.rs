//! The step mobility `M = J B S` assembled from the fluid step's Green's
//! functions, exactly (to rounding) and without fluid solves per refresh.
//!
//! The linear fluid step from rest, `B`, is invariant under whole-cell shifts
//! along x (periodic, uniform grid). So its response to a unit force density
//! at one grid point of row `r` and component `b`, `G_{b,r} = B e_{(0, r, b)}`,
//! gives the response to a unit force at any column `i0` by a shift. With the
//! kernel stencils of nodes `j` (source, weights `w_s`) and `i` (destination,
//! weights `w_d`),
//!
//! ```text
//! M_{(i,a),(j,b)} = sum_s (w_s / h^2) sum_d w_d G_{b, row(s)}[a](col(d) - col(s), row(d))
//! ```
//!
//! The step is also symmetric under the two mirrors of the channel, so only
//! a quarter of the responses is stored:
//!
//! * `x -> -x` about the source point (`u` changes sign): `G_b[a](di) =
//!   s G_b[a](k_ab - di)`, `s = -1` for `a != b`, and the shift `k_ab` from
//!   the staggering (`u` at `(i h, (j + 1/2) h)`, `v` at `((i + 1/2) h, j h)`):
//!   0 for `a = b`, -1 for a `v` response to a `u` force, +1 for a `u`
//!   response to a `v` force. Only offsets `di >= -3` are kept.
//! * between walls, `y -> L_y - y` (`v` changes sign): `G_{b,r}[a](di, row) =
//!   s G_{b,r'}[a](di, row')` with `r' = ny - 1 - r` for `u` rows and `ny - r`
//!   for `v` rows, and the same for `row`. Only source rows in the lower half
//!   are kept (the fluid solves that fill the table are halved too).
//!
//! A mirrored read takes the same contiguous pieces, its weights reversed.
//! The mirrors hold to rounding (the solves' FFTs and sweeps round
//! differently on each side): against direct solves the entries differ by
//! 4.7e-16 of the largest (9.2e-16 with the kernel rows at the top wall,
//! read through the mirror; 3.1e-16 from a full table),
//! `green_mobility_equals_direct_solves` in `tests/cell.rs`. The full
//! table, kept twice (rows and columns swapped for the vectorised read),
//! took 32 MB for `particle-center-biconcave`, 114 MB for
//! `particle-wide-elliptic` and 227 MB at 12.8 cells/um; the quarter takes
//! 4.2, 15.5 and 29.7 MB (the run log prints it). Measured (this 2-core VM
//! with two runs on it, 3 alternations, medians of the whole command):
//! `particle-wide-biconcave` over 0.4 ms 1.3x faster (12.2 against 9.1 s),
//! `particle-center-biconcave` the same (5.42 against 5.47 s), the
//! off-centre biconcave at 12.8 cells/um over 0.06 ms the same per step
//! (11.2 s for 288 steps, both; 14.8 against 12.8 s with the table's
//! building, half the fluid solves): where the full table's reads were
//! mostly cached, the quarter's are too.
//!
//! `ny` fluid solves build the table once per run (`2 ny` without walls);
//! each assembly then costs about `(2N)^2 x 16 x 7` multiply-adds (2.6e6 for
//! N = 76: the x weights of a source and a destination are correlated into
//! 7 first), in parallel over the columns of `M`, with no allocation after
//! the first.

use super::mobility::StepMobility;
use crate::grid::{Field, Grid};
use crate::ib::{Comp, KernelKind, Stencil, row_of, stencil};
use rayon::prelude::*;

/// Tabulated Green's functions of the linear fluid step (a quarter of them:
/// see the module's documentation).
pub struct GreenMobility {
    grid: Grid,
    /// Largest column offset `|col(d) - col(s)|` of two stencils the table
    /// serves (cells); pairs farther apart get no entry.
    reach: i64,
    /// Rows of each destination component (u: ny, v: v_rows).
    rows: [usize; 2],
    /// Stored columns: offsets `di` in `-LEFT ..= reach + 3 + 1`.
    width: usize,
    /// `source[b][r]`: the block holding the response to a unit force of
    /// component `b` in row `r`, and whether it is the mirror image (about
    /// the centreline) of the stored row's; none for wall rows.
    source: [Vec<Option<(usize, bool)>>; 2],
    /// The blocks, each `[a][column][row]` (the 4 destination rows of a
    /// stencil contiguous), in huge pages where the kernel gives them.
    data: HugeTable,
}

/// Reused buffers of one caller's assemblies (no allocation per step).
#[derive(Debug, Clone, Default)]
pub struct AssemblyScratch {
    /// Node stencils of the current assembly, `[2 node + component]`.
    stencils: Vec<Stencil>,
    /// Per stencil, its destination rows, as read directly and as read
    /// mirrored: see [`DestRows`].
    dest: Vec<[DestRows; 2]>,
}

/// How one destination stencil's 4 rows are read from a block: the stored
/// rows in ascending order (for a mirrored read the mirrors of the
/// stencil's rows 3, 2, 1, 0), and the first row when all 4 are in the
/// table and consecutive (the vectorised read).
#[derive(Debug, Clone, Copy, Default)]
struct DestRows {
    rows: [Option<usize>; 4],
    first: Option<usize>,
}

/// Columns kept left of offset 0: a 7-column read about an offset `o >= 0`
/// (or a mirrored read about `k - o >= 0`) starts at `o - 3 >= -3`.
const LEFT: usize = 3;

/// The mirror image of row `r` of component `c` about the channel's
/// centreline (`u` rows `0..ny`, `v` rows `0..=ny`).
#[inline]
fn mirror_row(ny: usize, r: usize, c: usize) -> usize {
    if c == 0 { ny - 1 - r } else { ny - r }
}

/// The shift `k_ab` of the x mirror (module documentation): the `u` and `v`
/// points sit half a cell apart.
#[inline]
fn mirror_shift(a: usize, b: usize) -> i64 {
    match (a, b) {
        (1, 0) => -1,
        (0, 1) => 1,
        _ => 0,
    }
}

/// The sign either mirror gives the response of component `a` to a force of
/// component `b`: each flips one component, so a mixed pair changes sign.
#[inline]
fn mirror_sign(a: usize, b: usize) -> f64 {
    if a == b { 1.0 } else { -1.0 }
}

/// The x weights of source stencil `s` and destination `d` correlated into 7
/// (`sum_sx sum_dx wxs wxd G(o + dx - sx) = sum_m c_m G(o + m - 3)`, `o` the
/// minimum-image column offset), with the first stored column they apply to
/// and the sign of the x mirror, for destination component `a` and source
/// `b`; `None` when the offset is beyond the table's reach.
#[inline(always)]
fn x_weights(
    s: &Stencil,
    d: &Stencil,
    nx: i64,
    reach: i64,
    a: usize,
    b: usize,
) -> Option<([f64; 7], usize, f64)> {
    let half = nx / 2;
    let mut o = d.i0 - s.i0;
    if o > half {
        o -= nx;
    } else if o < -half {
        o += nx;
    }
    if o.abs() > reach {
        return None;
    }
    let mut c = [0.0; 7];
    for (sx, wxs) in s.wx.iter().enumerate() {
        for (dx, wxd) in d.wx.iter().enumerate() {
            c[dx + 3 - sx] += wxd * wxs;
        }
    }
    if o >= 0 {
        return Some((c, (o - 3 + LEFT as i64) as usize, 1.0));
    }
    // Mirrored: offset o + m - 3 reads k - o - m + 3, ascending in 6 - m.
    c.reverse();
    let first = (mirror_shift(a, b) - o - 3 + LEFT as i64) as usize;
    Some((c, first, mirror_sign(a, b)))
}

fn comp(c: usize) -> Comp {
    if c == 0 { Comp::U } else { Comp::V }
}

impl GreenMobility {
    /// Tabulate the responses of the linear step `mob` (the one the coupling
    /// uses) over column offsets `|di| <= half_width` (cells).
    pub fn new(grid: &Grid, mob: &mut StepMobility, half_width: usize) -> Self {
        let w = half_width.min(grid.nx / 2);
        // The full table's coverage (stencil offsets up to w + 1).
        let reach = w as i64 + 1;
        let rows = [grid.ny, grid.v_rows()];
        let width = LEFT + reach as usize + 3 + 1 + 1;
        let block = (rows[0] + rows[1]) * width;
        let mirror = !grid.periodic_y;
        // A source row is stored unless its mirror image is (lower half).
        let stored = |b: usize, r: usize| {
            row_of(grid, r as i64, comp(b)).is_some() && (!mirror || r <= mirror_row(grid.ny, r, b))
        };
        let blocks = (0..2)
            .map(|b| (0..rows[b]).filter(|&r| stored(b, r)).count())
            .sum::<usize>();
        // The table is filled in place (no heap copy of its MB).
        let mut data = HugeTable::zeroed(blocks * block);
        let mut fu = grid.new_u();
        let mut fv = grid.new_v();
        let mut source: [Vec<Option<(usize, bool)>>; 2] =
            [vec![None; rows[0]], vec![None; rows[1]]];
        let mut len = 0;
        for b in 0..2 {
            for r in 0..rows[b] {
                if !stored(b, r) {
                    continue;
                }
                fu.fill_zero();
                fv.fill_zero();
                let f: &mut Field = if b == 0 { &mut fu } else { &mut fv };
                *f.at_mut(0, r) = 1.0;
                let st = mob.respond(&fu, &fv);
                source[b][r] = Some((len, false));
                if mirror {
                    let rm = mirror_row(grid.ny, r, b);
                    if rm != r {
                        source[b][rm] = Some((len, true));
                    }
                }
                for (a, field) in [&st.u, &st.v].into_iter().enumerate() {
                    for col in 0..width {
                        let di = col as i64 - LEFT as i64;
                        let i = di.rem_euclid(grid.nx as i64) as usize;
                        for row in 0..rows[a] {
                            data[len + col * rows[a] + row] = field.at(i, row);
                        }
                    }
                    len += rows[a] * width;
                }
            }
        }
        debug_assert_eq!(len, data.len());
        Self {
            grid: grid.clone(),
            reach,
            rows,
            width,
            source,
            data,
        }
    }

    /// The grid the table was made on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Bytes the table holds.
    pub fn bytes(&self) -> usize {
        self.data.len() * std::mem::size_of::<f64>()
    }

    /// Half width (cells) needed for a cell of perimeter `perimeter` (m): its
    /// diameter is at most half the perimeter, plus the kernel supports.
    pub fn half_width_for(grid: &Grid, perimeter: f64) -> usize {
        (0.5 * perimeter / grid.h).ceil() as usize + 6
    }

    /// Fill `m` (row-major `2N x 2N`, `m[(2i+a) * 2N + (2j+b)]`) with the step
    /// mobility between the points `nodes` (m) for the delta kernel `kind`,
    /// one table row at a time (the reference for
    /// [`GreenMobility::assemble_fast`]).
    pub fn assemble(
        &self,
        nodes: &[[f64; 2]],
        kind: KernelKind,
        scratch: &mut AssemblyScratch,
        m: &mut [f64],
    ) {
        self.assemble_with(nodes, kind, scratch, m, false);
    }

    /// [`GreenMobility::assemble`] vectorised: the 7 correlated x weights
    /// are applied to the 4 destination rows at once (contiguous in the
    /// table), 4 lanes wide with AVX2 where the CPU has it. The same
    /// entries bit for bit (the sums are taken in the same order, see the
    /// test in `tests/cell.rs`); rows that meet a wall take the scalar path.
    pub fn assemble_fast(
        &self,
        nodes: &[[f64; 2]],
        kind: KernelKind,
        scratch: &mut AssemblyScratch,
        m: &mut [f64],
    ) {
        self.assemble_with(nodes, kind, scratch, m, true);
    }

    fn assemble_with(
        &self,
        nodes: &[[f64; 2]],
        kind: KernelKind,
        scratch: &mut AssemblyScratch,
        m: &mut [f64],
        fast: bool,
    ) {
        let n2 = 2 * nodes.len();
        assert_eq!(m.len(), n2 * n2);
        let g = &self.grid;
        scratch.fill_stencils(g, kind, nodes);
        scratch.dest.clear();
        for (k, d) in scratch.stencils.iter().enumerate() {
            let a = k % 2;
            let direct: [Option<usize>; 4] =
                std::array::from_fn(|q| row_of(g, d.j0 + q as i64, comp(a)));
            let mut mirrored = DestRows::default();
            if !g.periodic_y {
                // Ascending stored rows: the mirrors of rows 3, 2, 1, 0.
                for q in 0..4 {
                    mirrored.rows[q] = direct[3 - q].map(|r| mirror_row(g.ny, r, a));
                }
            }
            let direct = DestRows {
                rows: direct,
                first: None,
            };
            let mut both = [direct, mirrored];
            for x in &mut both {
                x.first = x.rows[0].filter(|&r0| fast && (1..4).all(|q| x.rows[q] == Some(r0 + q)));
            }
            scratch.dest.push(both);
        }
        let kernel = ColumnKernel {
            green: self,
            sts: &scratch.stencils,
            dest: &scratch.dest,
        };
        // Fill M^T row by row (= M column by column) in parallel, then
        // transpose in place. (Computing the columns sorted by their source
        // rows, so that each table block would be fetched once, was tried in
        // session 25: 6.67 against 6.64 s per simulated ms, no faster.)
        m.par_chunks_mut(n2)
            .enumerate()
            .for_each(|(col, out)| kernel.column(col, out));
        for r in 0..n2 {
            for c in r + 1..n2 {
                m.swap(r * n2 + c, c * n2 + r);
            }
        }
    }
}

impl AssemblyScratch {
    /// The kernel stencils of `nodes` (m), u then v component of each, in
    /// the order of the mobility's rows.
    fn fill_stencils(&mut self, g: &Grid, kind: KernelKind, nodes: &[[f64; 2]]) {
        self.stencils.clear();
        for p in nodes {
            for c in 0..2 {
                self.stencils.push(stencil(g, kind, *p, comp(c)));
            }
        }
    }
}

/// A zeroed table of `f64` that the kernel may back with transparent huge
/// pages. The assembly reads scattered 4-row pieces of a table of MB to
/// tens of MB (4.2 MB for `particle-center-biconcave`, 29.7 MB at 12.8
/// cells/um), so with 4 KB pages nearly every piece costs a TLB miss. On
/// Linux the table is its own anonymous mapping, advised `MADV_HUGEPAGE` before its first touch (a heap block may come back
/// already touched, in 4 KB pages); elsewhere, or if the mapping fails, a
/// `Vec`. Measured (`rbcflow bench --particle-ms 0.1 --reps 3`, 4
/// alternations, this 2-core VM with two runs on it, the full 22 MB table
/// of session 17): 12.9 against 14.4 ms per constrained step (medians), the
/// same bits.
enum HugeTable {
    Mapped(memmap2::MmapMut),
    Heap(Vec<f64>),
}

impl HugeTable {
    fn zeroed(len: usize) -> Self {
        #[cfg(target_os = "linux")]
        if len > 0
            && let Ok(m) = memmap2::MmapMut::map_anon(len * std::mem::size_of::<f64>())
        {
            // An error only means 4 KB pages.
            let _ = m.advise(memmap2::Advice::HugePage);
            return Self::Mapped(m);
        }
        Self::Heap(vec![0.0; len])
    }
}

impl std::ops::Deref for HugeTable {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        match self {
            // A mapping is page-aligned and a whole number of f64.
            Self::Mapped(m) => bytemuck::cast_slice(&m[..]),
            Self::Heap(v) => v,
        }
    }
}

impl std::ops::DerefMut for HugeTable {
    fn deref_mut(&mut self) -> &mut [f64] {
        match self {
            Self::Mapped(m) => bytemuck::cast_slice_mut(&mut m[..]),
            Self::Heap(v) => v,
        }
    }
}

/// One column of `M` (a row of `M^T`) for [`GreenMobility::assemble_with`].
struct ColumnKernel<'a> {
    green: &'a GreenMobility,
    sts: &'a [Stencil],
    dest: &'a [[DestRows; 2]],
}

impl ColumnKernel<'_> {
    fn column(&self, col: usize, out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            fn avx2(k: &ColumnKernel<'_>, col: usize, out: &mut [f64]) {
                k.column_impl::<true>(col, out)
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                return unsafe { avx2(self, col, out) };
            }
        }
        self.column_impl::<false>(col, out)
    }

    /// With `AVX2` the 4-row windows are read with AVX2 intrinsics (only
    /// the instance [`ColumnKernel::column`] calls on an AVX2 CPU).
    #[inline(always)]
    fn column_impl<const AVX2: bool>(&self, col: usize, out: &mut [f64]) {
        let gm = self.green;
        let g = &gm.grid;
        let inv_h2 = 1.0 / (g.h * g.h);
        let nx = g.nx as i64;
        let data = &gm.data[..];
        let (j, b) = (col / 2, col % 2);
        let s = self.sts[2 * j + b];
        // Blocks, weights and mirroring of the source rows.
        let mut src = [(0usize, 0.0f64, false); 4];
        let mut n_src = 0;
        for (sy, wys) in s.wy.iter().enumerate() {
            let Some(rs) = row_of(g, s.j0 + sy as i64, comp(b)) else {
                continue;
            };
            let Some((base, mirrored)) = gm.source[b][rs] else {
                continue;
            };
            src[n_src] = (base, wys * inv_h2, mirrored);
            n_src += 1;
        }
        let src = &src[..n_src];
        for (k, (d, dest)) in self.sts.iter().zip(self.dest).enumerate() {
            let a = k % 2;
            let Some((c, c0, sign_x)) = x_weights(&s, d, nx, gm.reach, a, b) else {
                out[k] = 0.0;
                continue;
            };
            let nr = gm.rows[a];
            let a_off = if a == 0 { 0 } else { gm.rows[0] * gm.width };
            // Per destination row (in the stencil's order): the sum over the
            // source rows, weighted by the rows' kernel weights last.
            let mut acc = [0.0; 4];
            for &(base, ws, mirrored) in src {
                let dr = &dest[usize::from(mirrored)];
                // The y mirror's sign, on top of the x mirror's.
                let sw = if mirrored {
                    mirror_sign(a, b) * sign_x * ws
                } else {
                    sign_x * ws
                };
                let blk = base + a_off + c0 * nr;
                match dr.first {
                    Some(r0) => {
                        let t = &data[blk + r0..blk + r0 + 6 * nr + 4];
                        #[cfg(target_arch = "x86_64")]
                        if AVX2 {
                            // SAFETY: only the AVX2 instance (`column`) has AVX2 = true.
                            unsafe { window_avx2(t, nr, &c, sw, mirrored, &mut acc) }
                        } else {
                            window(t, nr, &c, sw, mirrored, &mut acc)
                        }
                        #[cfg(not(target_arch = "x86_64"))]
                        window(t, nr, &c, sw, mirrored, &mut acc)
                    }
                    None => {
                        for (q, r) in dr.rows.iter().enumerate() {
                            if let Some(r) = r {
                                let dot: f64 = c
                                    .iter()
                                    .enumerate()
                                    .map(|(mm, cm)| cm * data[blk + mm * nr + r])
                                    .sum();
                                acc[if mirrored { 3 - q } else { q }] += sw * dot;
                            }
                        }
                    }
                }
            }
            out[k] = d.wy[0] * acc[0] + d.wy[1] * acc[1] + d.wy[2] * acc[2] + d.wy[3] * acc[3];
        }
    }
}

/// One source row's contribution, weighted `sw` (its kernel weight over
/// h^2 and the mirrors' sign), to the 4 consecutive destination rows of an
/// entry: `acc_q += sw sum_m c_m t[m nr + q]` (`t` the window from the first
/// row of the first column, columns `nr` apart; a `mirrored` read's rows in
/// reverse), the sums in the order of the scalar path (`m`, then the source
/// rows), so both give the same bits.
#[inline(always)]
fn window(t: &[f64], nr: usize, c: &[f64; 7], sw: f64, mirrored: bool, acc: &mut [f64; 4]) {
    let mut v = [0.0; 4];
    for (mm, cm) in c.iter().enumerate() {
        let tm = &t[mm * nr..mm * nr + 4];
        for q in 0..4 {
            v[q] += cm * tm[q];
        }
    }
    for (q, vq) in v.iter().enumerate() {
        acc[if mirrored { 3 - q } else { q }] += sw * vq;
    }
}

/// [`window`] with AVX2: the 4 rows in one register, multiplies and adds
/// kept apart (no FMA), so the bits are [`window`]'s. The compiler had
/// vectorised [`window`] only 2 wide, with a bounds check per column.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn window_avx2(
    t: &[f64],
    nr: usize,
    c: &[f64; 7],
    sw: f64,
    mirrored: bool,
    acc: &mut [f64; 4],
) {
    use std::arch::x86_64::*;
    assert!(t.len() >= 6 * nr + 4);
    let p = t.as_ptr();
    let mut v = _mm256_setzero_pd();
    for (mm, cm) in c.iter().enumerate() {
        // SAFETY: mm * nr + 4 <= 6 nr + 4 <= t.len() (asserted above).
        let tm = unsafe { _mm256_loadu_pd(p.add(mm * nr)) };
        v = _mm256_add_pd(v, _mm256_mul_pd(_mm256_set1_pd(*cm), tm));
    }
    if mirrored {
        v = _mm256_permute4x64_pd::<0b00_01_10_11>(v);
    }
    // SAFETY: acc holds 4 doubles.
    unsafe {
        let a = _mm256_loadu_pd(acc.as_ptr());
        let a = _mm256_add_pd(a, _mm256_mul_pd(_mm256_set1_pd(sw), v));
        _mm256_storeu_pd(acc.as_mut_ptr(), a);
    }
}

#[cfg(test)]
mod tests {
    use super::{GreenMobility, HugeTable};
    use crate::coupling::StepMobility;
    use crate::grid::Grid;

    /// Between walls the table keeps the lower half's source rows (`ny` of
    /// the `2 ny - 1` that hold a force) and offsets `-3 ..= w + 5`; without
    /// walls every source row. `setup::green_bytes` bounds both (it is what
    /// a run plans for before allocating).
    #[test]
    fn the_table_keeps_a_quarter_and_its_bound_holds() {
        let (nx, ny, w) = (64, 32, 20);
        for periodic in [false, true] {
            let grid = Grid::new(nx, ny, 1e-7, periodic);
            let mut mob = StepMobility::new(&grid, 1000.0, 1e-3, 1e-6);
            let green = GreenMobility::new(&grid, &mut mob, w);
            let (sources, rows) = if periodic {
                (2 * ny, 2 * ny)
            } else {
                (ny, 2 * ny + 1)
            };
            assert_eq!(
                green.bytes(),
                8 * sources * rows * (w + 9),
                "periodic {periodic}"
            );
            assert!(green.bytes() as f64 <= crate::setup::green_bytes(ny, w));
        }
    }

    #[test]
    fn huge_table_starts_zeroed_and_holds_what_is_written() {
        // 0 takes the heap; the others a mapping on Linux (4 MB: huge pages).
        for len in [0, 1, 3, 1 << 19] {
            let mut t = HugeTable::zeroed(len);
            assert_eq!(t.len(), len);
            assert!(t.iter().all(|&x| x == 0.0));
            t.iter_mut()
                .enumerate()
                .for_each(|(i, x)| *x = i as f64 * 0.5);
            assert!(t.iter().enumerate().all(|(i, &x)| x == i as f64 * 0.5));
        }
    }
}

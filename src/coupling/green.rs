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
//! `2 ny` fluid solves build the table once per run; each assembly then
//! costs about `(2N)^2 x (16 + 16 x 8)` multiply-adds (3.3e6 for N = 76: the
//! x weights of a source and a destination are correlated into 7 first), in
//! parallel over the columns of `M`, with no allocation after the first.

use super::mobility::StepMobility;
use crate::grid::{Field, Grid};
use crate::ib::{Comp, KernelKind, Stencil, row_of, stencil};
use rayon::prelude::*;

/// Tabulated Green's functions of the linear fluid step.
pub struct GreenMobility {
    grid: Grid,
    /// Half width of the column offsets that may occur (table has PAD more each side).
    w: usize,
    /// Rows of each destination component (u: ny, v: v_rows).
    rows: [usize; 2],
    /// `table[b][r]`: offset of the response block to a unit force of
    /// component `b` in row `r`; each block holds `[a][row][di + w]`.
    offsets: [Vec<Option<usize>>; 2],
    data: HugeTable,
    /// The same blocks with rows and columns swapped (`[a][di + w][row]`):
    /// the 4 destination rows of a stencil are contiguous there, for the
    /// vectorised [`GreenMobility::assemble_fast`].
    data_t: HugeTable,
}

/// Reused buffers of one caller's assemblies (no allocation per step).
#[derive(Debug, Clone, Default)]
pub struct AssemblyScratch {
    /// Node stencils of the current assembly, `[2 node + component]`.
    stencils: Vec<Stencil>,
    /// Their destination rows in the table (or none).
    drows: Vec<[Option<usize>; 4]>,
    /// For the vectorised assembly: offset of the component block and first
    /// row of the 4 destination rows when they are all in the table (in
    /// order), else none.
    dfast: Vec<Option<(usize, usize, usize)>>,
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

/// Extra tabulated columns on each side, so that the 4 kernel columns of a
/// stencil never leave the table (values are stored periodically wrapped).
const PAD: usize = 4;

/// The x weights of source stencil `s` and destination `d` correlated into 7
/// (`sum_sx sum_dx wxs wxd G(o + dx - sx) = sum_m c_m G(o + m)`, `o` the
/// minimum-image column offset), with the first table column `c0` they
/// apply to; `None` when the offset is beyond the table's half width `w`.
#[inline(always)]
fn x_weights(s: &Stencil, d: &Stencil, nx: i64, w: i64) -> Option<([f64; 7], usize)> {
    let half = nx / 2;
    let mut o = d.i0 - s.i0;
    if o > half {
        o -= nx;
    } else if o < -half {
        o += nx;
    }
    if o.abs() > w + PAD as i64 - 3 {
        return None;
    }
    let mut c = [0.0; 7];
    for (sx, wxs) in s.wx.iter().enumerate() {
        for (dx, wxd) in d.wx.iter().enumerate() {
            c[dx + 3 - sx] += wxd * wxs;
        }
    }
    Some((c, (o + w - 3) as usize + PAD))
}

fn comp(c: usize) -> Comp {
    if c == 0 { Comp::U } else { Comp::V }
}

impl GreenMobility {
    /// Tabulate the responses of the linear step `mob` (the one the coupling
    /// uses) over column offsets `|di| <= half_width` (cells).
    #[allow(clippy::needless_range_loop)] // rows index two parallel tables
    pub fn new(grid: &Grid, mob: &mut StepMobility, half_width: usize) -> Self {
        let w = half_width.min(grid.nx / 2);
        let rows = [grid.ny, grid.v_rows()];
        let block = (rows[0] + rows[1]) * (2 * w + 1 + 2 * PAD);
        let mut fu = grid.new_u();
        let mut fv = grid.new_v();
        let mut offsets: [Vec<Option<usize>>; 2] = [vec![None; rows[0]], vec![None; rows[1]]];
        // The table is filled in place (no heap copy of its tens of MB).
        let blocks = (0..2)
            .map(|b| {
                (0..rows[b])
                    .filter(|&r| row_of(grid, r as i64, comp(b)).is_some())
                    .count()
            })
            .sum::<usize>();
        let mut data = HugeTable::zeroed(blocks * block);
        let mut len = 0;
        for b in 0..2 {
            for r in 0..rows[b] {
                if row_of(grid, r as i64, comp(b)).is_none() {
                    continue;
                }
                fu.fill_zero();
                fv.fill_zero();
                let f: &mut Field = if b == 0 { &mut fu } else { &mut fv };
                *f.at_mut(0, r) = 1.0;
                let st = mob.respond(&fu, &fv);
                offsets[b][r] = Some(len);
                for (a, field) in [&st.u, &st.v].into_iter().enumerate() {
                    for row in 0..rows[a] {
                        for di in -((w + PAD) as i64)..=((w + PAD) as i64) {
                            let i = di.rem_euclid(grid.nx as i64) as usize;
                            data[len] = field.at(i, row);
                            len += 1;
                        }
                    }
                }
            }
        }
        debug_assert_eq!(len, data.len());
        let width = 2 * w + 1 + 2 * PAD;
        let mut data_t = HugeTable::zeroed(data.len());
        for start in (0..data.len()).step_by(block) {
            let mut a_off = start;
            for &nr in &rows {
                for row in 0..nr {
                    for col in 0..width {
                        data_t[a_off + col * nr + row] = data[a_off + row * width + col];
                    }
                }
                a_off += nr * width;
            }
        }
        Self {
            grid: grid.clone(),
            w,
            rows,
            offsets,
            data,
            data_t,
        }
    }

    /// The grid the table was made on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Half width (cells) needed for a cell of perimeter `perimeter` (m): its
    /// diameter is at most half the perimeter, plus the kernel supports.
    pub fn half_width_for(grid: &Grid, perimeter: f64) -> usize {
        (0.5 * perimeter / grid.h).ceil() as usize + 6
    }

    /// Fill `m` (row-major `2N x 2N`, `m[(2i+a) * 2N + (2j+b)]`) with the step
    /// mobility between the points `nodes` (m) for the delta kernel `kind`.
    pub fn assemble(
        &self,
        nodes: &[[f64; 2]],
        kind: KernelKind,
        scratch: &mut AssemblyScratch,
        m: &mut [f64],
    ) {
        let n = nodes.len();
        let n2 = 2 * n;
        assert_eq!(m.len(), n2 * n2);
        let g = &self.grid;
        let inv_h2 = 1.0 / (g.h * g.h);
        let nx = g.nx as i64;
        scratch.fill_stencils(g, kind, nodes);
        let sts = &scratch.stencils;
        let (offsets, rows, data) = (&self.offsets, self.rows, &self.data);
        let width = 2 * self.w + 1 + 2 * PAD;
        let w = self.w as i64;
        // Destination rows (table row index or None) per stencil, computed once.
        scratch.drows.clear();
        scratch.drows.extend(sts.iter().enumerate().map(|(k, d)| {
            let a = k % 2;
            let mut r = [None; 4];
            for (dy, slot) in r.iter_mut().enumerate() {
                *slot = row_of(g, d.j0 + dy as i64, comp(a))
                    .map(|rd| (if a == 0 { 0 } else { rows[0] }) + rd);
            }
            r
        }));
        let drows = &scratch.drows;
        // Fill M^T row by row (= M column by column) in parallel, then
        // transpose in place. Along x the source and destination weights
        // meet only through the column offset, so they are first correlated
        // into 7 weights: sum_sx sum_dx wxs wxd G(o + dx - sx) = sum_m c_m G(o + m).
        m.par_chunks_mut(n2).enumerate().for_each(|(col, out)| {
            let (j, b) = (col / 2, col % 2);
            out.iter_mut().for_each(|x| *x = 0.0);
            let s = sts[2 * j + b];
            // Table blocks and weights of the source rows.
            let mut src = [(0usize, 0.0f64); 4];
            let mut n_src = 0;
            for (sy, wys) in s.wy.iter().enumerate() {
                let Some(rs) = row_of(g, s.j0 + sy as i64, comp(b)) else {
                    continue;
                };
                let Some(base) = offsets[b][rs] else {
                    continue;
                };
                src[n_src] = (base, wys * inv_h2);
                n_src += 1;
            }
            let src = &src[..n_src];
            for (k, (d, dr)) in sts.iter().zip(drows).enumerate() {
                let Some((c, c0)) = x_weights(&s, d, nx, w) else {
                    continue;
                };
                let mut acc = 0.0;
                for &(base, ws) in src {
                    let mut row_acc = 0.0;
                    for (wyd, r) in d.wy.iter().zip(dr) {
                        if let Some(r) = r {
                            let t = &data[base + r * width + c0..base + r * width + c0 + 7];
                            let dot = c[0] * t[0]
                                + c[1] * t[1]
                                + c[2] * t[2]
                                + c[3] * t[3]
                                + c[4] * t[4]
                                + c[5] * t[5]
                                + c[6] * t[6];
                            row_acc += wyd * dot;
                        }
                    }
                    acc += ws * row_acc;
                }
                out[k] = acc;
            }
        });
        // In-place transpose: the chunks were columns.
        for r in 0..n2 {
            for c in r + 1..n2 {
                m.swap(r * n2 + c, c * n2 + r);
            }
        }
    }

    /// [`GreenMobility::assemble`] vectorised: the 7 correlated x weights
    /// are applied to the 4 destination rows at once (contiguous in the
    /// transposed table), 4 lanes wide with AVX2 where the CPU has it. Same
    /// entries to rounding (the sums are grouped differently: about 1e-16
    /// relative, see the test in `tests/cell.rs`); rows that meet a wall
    /// take the scalar path of `assemble`.
    pub fn assemble_fast(
        &self,
        nodes: &[[f64; 2]],
        kind: KernelKind,
        scratch: &mut AssemblyScratch,
        m: &mut [f64],
    ) {
        let n = nodes.len();
        let n2 = 2 * n;
        assert_eq!(m.len(), n2 * n2);
        let g = &self.grid;
        let rows = self.rows;
        let width = 2 * self.w + 1 + 2 * PAD;
        scratch.fill_stencils(g, kind, nodes);
        scratch.drows.clear();
        scratch.dfast.clear();
        for (k, d) in scratch.stencils.iter().enumerate() {
            let a = k % 2;
            let mut r = [None; 4];
            for (dy, slot) in r.iter_mut().enumerate() {
                *slot = row_of(g, d.j0 + dy as i64, comp(a))
                    .map(|rd| (if a == 0 { 0 } else { rows[0] }) + rd);
            }
            scratch.drows.push(r);
            let first = row_of(g, d.j0, comp(a));
            let fast = first
                .filter(|&r0| (1..4).all(|q| row_of(g, d.j0 + q as i64, comp(a)) == Some(r0 + q)));
            scratch
                .dfast
                .push(fast.map(|r0| (if a == 0 { 0 } else { rows[0] * width }, rows[a], r0)));
        }
        let kernel = ColumnKernel {
            green: self,
            sts: &scratch.stencils,
            drows: &scratch.drows,
            dfast: &scratch.dfast,
        };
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

/// A zeroed table of `f64` that the kernel may back with transparent huge
/// pages. The assembly reads scattered 4-row pieces of a table of tens of MB
/// (22 MB for `particle-center-elliptic`), so with 4 KB pages nearly every
/// piece costs a TLB miss. On Linux the table is its own anonymous mapping,
/// advised `MADV_HUGEPAGE` before its first touch (a heap block may come back
/// already touched, in 4 KB pages); elsewhere, or if the mapping fails, a
/// `Vec`. Measured (`rbcflow bench --particle-ms 0.1 --reps 3`, 4
/// alternations, this 2-core VM with two runs on it): 12.9 against 14.4 ms
/// per constrained step (medians), the same bits.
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

/// One column of `M` (a row of `M^T`) for [`GreenMobility::assemble_fast`].
struct ColumnKernel<'a> {
    green: &'a GreenMobility,
    sts: &'a [Stencil],
    drows: &'a [[Option<usize>; 4]],
    dfast: &'a [Option<(usize, usize, usize)>],
}

impl ColumnKernel<'_> {
    fn column(&self, col: usize, out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            fn avx2(k: &ColumnKernel<'_>, col: usize, out: &mut [f64]) {
                k.column_impl(col, out)
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                return unsafe { avx2(self, col, out) };
            }
        }
        self.column_impl(col, out)
    }

    #[inline(always)]
    fn column_impl(&self, col: usize, out: &mut [f64]) {
        let gm = self.green;
        let g = &gm.grid;
        let inv_h2 = 1.0 / (g.h * g.h);
        let nx = g.nx as i64;
        let w = gm.w as i64;
        let width = 2 * gm.w + 1 + 2 * PAD;
        let (data, data_t) = (&gm.data[..], &gm.data_t[..]);
        let (j, b) = (col / 2, col % 2);
        out.iter_mut().for_each(|x| *x = 0.0);
        let s = self.sts[2 * j + b];
        let mut src = [(0usize, 0.0f64); 4];
        let mut n_src = 0;
        for (sy, wys) in s.wy.iter().enumerate() {
            let Some(rs) = row_of(g, s.j0 + sy as i64, comp(b)) else {
                continue;
            };
            let Some(base) = gm.offsets[b][rs] else {
                continue;
            };
            src[n_src] = (base, wys * inv_h2);
            n_src += 1;
        }
        let src = &src[..n_src];
        for (k, ((d, dr), df)) in self.sts.iter().zip(self.drows).zip(self.dfast).enumerate() {
            let Some((c, c0)) = x_weights(&s, d, nx, w) else {
                continue;
            };
            let mut acc = 0.0;
            match *df {
                Some((a_off, nr, r0)) => {
                    for &(base, ws) in src {
                        let t0 = base + a_off + c0 * nr + r0;
                        let mut v = [0.0; 4];
                        for (mm, cm) in c.iter().enumerate() {
                            let t = &data_t[t0 + mm * nr..t0 + mm * nr + 4];
                            for q in 0..4 {
                                v[q] += cm * t[q];
                            }
                        }
                        let row_acc =
                            d.wy[0] * v[0] + d.wy[1] * v[1] + d.wy[2] * v[2] + d.wy[3] * v[3];
                        acc += ws * row_acc;
                    }
                }
                None => {
                    for &(base, ws) in src {
                        let mut row_acc = 0.0;
                        for (wyd, r) in d.wy.iter().zip(dr) {
                            if let Some(r) = r {
                                let t = &data[base + r * width + c0..base + r * width + c0 + 7];
                                let dot: f64 = c.iter().zip(t).map(|(x, y)| x * y).sum();
                                row_acc += wyd * dot;
                            }
                        }
                        acc += ws * row_acc;
                    }
                }
            }
            out[k] = acc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::HugeTable;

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

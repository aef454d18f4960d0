//! Staggered MAC grid geometry and fields.
//!
//! The box is `[0, Lx) x [0, Ly]`, periodic in x, with walls at `y = 0` and
//! `y = Ly` (or periodic in y as well, for the Taylor–Green test). Cells are
//! square, of side `h` (m). Unknowns sit on the MAC staggering:
//!
//! * `u` (x-velocity) on vertical faces, at `(i h, (j + 1/2) h)`, `i in 0..nx`, `j in 0..ny`;
//! * `v` (y-velocity) on horizontal faces, at `((i + 1/2) h, j h)`,
//!   `j in 0..=ny` with walls (rows 0 and ny are the walls, where `v = 0`),
//!   `j in 0..ny` when periodic in y;
//! * `p` (pressure) at cell centres `((i + 1/2) h, (j + 1/2) h)`.
//!
//! Every [`Field`] carries one ghost column on each side and one ghost row
//! below and above its stored rows, so stencils never need `%`: call
//! [`Field::fill_ghosts_periodic_x`] (and a y rule) before applying one.

/// Geometry of the uniform MAC grid (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell side h (m).
    pub h: f64,
    /// Whether y is periodic too (no walls). The paper's channel has walls.
    pub periodic_y: bool,
}

impl Grid {
    /// A grid of `nx x ny` square cells of side `h` (m).
    pub fn new(nx: usize, ny: usize, h: f64, periodic_y: bool) -> Self {
        assert!(nx >= 4 && ny >= 4, "grid needs at least 4 x 4 cells");
        assert!(
            nx.is_multiple_of(2),
            "nx must be even for the real FFT layout"
        );
        assert!(h > 0.0);
        Self {
            nx,
            ny,
            h,
            periodic_y,
        }
    }

    /// Box length along x (m).
    pub fn lx(&self) -> f64 {
        self.nx as f64 * self.h
    }

    /// Box height along y (m).
    pub fn ly(&self) -> f64 {
        self.ny as f64 * self.h
    }

    /// Stored rows of the v field: `ny + 1` with walls (wall rows included), `ny` when periodic.
    pub fn v_rows(&self) -> usize {
        if self.periodic_y {
            self.ny
        } else {
            self.ny + 1
        }
    }

    /// A zero u field (`nx x ny`).
    pub fn new_u(&self) -> Field {
        Field::zeros(self.nx, self.ny)
    }

    /// A zero v field (`nx x v_rows()`).
    pub fn new_v(&self) -> Field {
        Field::zeros(self.nx, self.v_rows())
    }

    /// A zero cell-centred field (`nx x ny`).
    pub fn new_p(&self) -> Field {
        Field::zeros(self.nx, self.ny)
    }

    /// Position (m) of the u unknown `(i, j)`.
    pub fn u_pos(&self, i: usize, j: usize) -> (f64, f64) {
        (i as f64 * self.h, (j as f64 + 0.5) * self.h)
    }

    /// Position (m) of the v unknown `(i, j)`.
    pub fn v_pos(&self, i: usize, j: usize) -> (f64, f64) {
        ((i as f64 + 0.5) * self.h, j as f64 * self.h)
    }

    /// Position (m) of the cell centre `(i, j)`.
    pub fn p_pos(&self, i: usize, j: usize) -> (f64, f64) {
        ((i as f64 + 0.5) * self.h, (j as f64 + 0.5) * self.h)
    }
}

/// A scalar field on `nx` columns and `rows` rows, x contiguous, with one
/// ghost layer all round. Index `(i, j)` with `i in -1..=nx`, `j in -1..=rows`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Field {
    /// Interior columns.
    pub nx: usize,
    /// Interior (stored) rows.
    pub rows: usize,
    /// Distance between rows in `data` (`nx + 2`).
    pub stride: usize,
    /// Values, row-major, ghosts included: `(rows + 2) * stride`.
    pub data: Vec<f64>,
}

impl Field {
    /// A zero field of `nx` columns and `rows` rows (plus ghosts).
    pub fn zeros(nx: usize, rows: usize) -> Self {
        let stride = nx + 2;
        Self {
            nx,
            rows,
            stride,
            data: vec![0.0; (rows + 2) * stride],
        }
    }

    /// Flat index of `(i, j)`, ghosts allowed (`i in -1..=nx`, `j in -1..=rows`).
    #[inline(always)]
    pub fn idx(&self, i: isize, j: isize) -> usize {
        ((j + 1) as usize) * self.stride + (i + 1) as usize
    }

    /// Value at interior `(i, j)`.
    #[inline(always)]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.data[(j + 1) * self.stride + i + 1]
    }

    /// Mutable value at interior `(i, j)`.
    #[inline(always)]
    pub fn at_mut(&mut self, i: usize, j: usize) -> &mut f64 {
        let s = self.stride;
        &mut self.data[(j + 1) * s + i + 1]
    }

    /// Interior row `j` (length `nx`).
    #[inline]
    pub fn row(&self, j: usize) -> &[f64] {
        let s = (j + 1) * self.stride + 1;
        &self.data[s..s + self.nx]
    }

    /// Mutable interior row `j` (length `nx`).
    #[inline]
    pub fn row_mut(&mut self, j: usize) -> &mut [f64] {
        let s = (j + 1) * self.stride + 1;
        let nx = self.nx;
        &mut self.data[s..s + nx]
    }

    /// Row `j` with its two ghost cells (length `nx + 2`), `j in -1..=rows`.
    #[inline]
    pub fn padded_row(&self, j: isize) -> &[f64] {
        let s = ((j + 1) as usize) * self.stride;
        &self.data[s..s + self.stride]
    }

    /// Copy the periodic images into the ghost columns of every row (ghost rows included).
    pub fn fill_ghosts_periodic_x(&mut self) {
        let nx = self.nx;
        for r in self.data.chunks_exact_mut(self.stride) {
            r[0] = r[nx];
            r[nx + 1] = r[1];
        }
    }

    /// Periodic ghost rows in y: row -1 is row `rows-1`, row `rows` is row 0.
    pub fn fill_ghosts_periodic_y(&mut self) {
        let s = self.stride;
        let n = self.rows;
        let (lo, hi) = (n * s, s);
        self.data.copy_within(lo..lo + s, 0);
        self.data.copy_within(hi..hi + s, (n + 1) * s);
    }

    /// Set every value (ghosts included) to zero.
    pub fn fill_zero(&mut self) {
        self.data.iter_mut().for_each(|x| *x = 0.0);
    }

    /// Largest absolute interior value.
    pub fn max_abs(&self) -> f64 {
        (0..self.rows)
            .flat_map(|j| self.row(j).iter())
            .fold(0.0_f64, |m, x| m.max(x.abs()))
    }

    /// Whether every interior value is finite.
    pub fn all_finite(&self) -> bool {
        (0..self.rows).all(|j| self.row(j).iter().all(|x| x.is_finite()))
    }

    /// Copy interior values from `other` (same shape).
    pub fn copy_from(&mut self, other: &Field) {
        debug_assert_eq!(self.data.len(), other.data.len());
        self.data.copy_from_slice(&other.data);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ghosts_wrap_periodically() {
        let mut f = Field::zeros(4, 3);
        for j in 0..3 {
            for i in 0..4 {
                *f.at_mut(i, j) = (10 * j + i) as f64;
            }
        }
        f.fill_ghosts_periodic_y();
        f.fill_ghosts_periodic_x();
        assert_eq!(f.data[f.idx(-1, 0)], 3.0);
        assert_eq!(f.data[f.idx(4, 1)], 10.0);
        assert_eq!(f.data[f.idx(0, -1)], 20.0);
        assert_eq!(f.data[f.idx(2, 3)], 2.0);
        assert_eq!(f.data[f.idx(-1, -1)], 23.0);
    }

    #[test]
    fn positions_follow_the_staggering() {
        let g = Grid::new(8, 4, 0.5, false);
        assert_eq!(g.u_pos(1, 0), (0.5, 0.25));
        assert_eq!(g.v_pos(0, 4), (0.25, 2.0));
        assert_eq!(g.p_pos(7, 3), (3.75, 1.75));
        assert_eq!(g.v_rows(), 5);
        assert_eq!(g.lx(), 4.0);
    }
}

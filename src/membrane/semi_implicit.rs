//! Linearly implicit membrane coupling on the Lagrangian side.
//!
//! One step from `X^n` (nodes), with `F^n = F(X^n)`:
//!
//! 1. the fluid takes its step with no membrane force: `u_free`;
//! 2. solve the `2N x 2N` system
//!    `(I - dt M K) dX = dt (J u_free + M F^n)` for the node displacement,
//!    with `M = J B S` the step mobility (node velocity per node force after
//!    one linear fluid step from rest, see [`super::coupling::StepMobility`])
//!    and `K` the membrane stiffness `dF/dX`, symmetrised and projected onto
//!    its non-positive part (positive eigenvalues, from the pre-stress of a
//!    deformed membrane, are clipped to zero so that `M K` has real
//!    non-positive eigenvalues and the step is unconditionally stable for the
//!    linearised problem, like backward Euler);
//! 3. spread `F^n + K dX` and add the fluid's linear response to it to the
//!    free step (exact by linearity of the fluid step in the force);
//! 4. move the nodes with the interpolated new velocity, `X^{n+1} = X^n + dt J u^{n+1}`.
//!
//! `M` and `K` are computed at a reference configuration and reused (with the
//! LU factors of `I - dt M K`) until the cell has changed enough
//! ([`RefreshRule`]): the fluid is translation invariant along x, so a cell
//! carried downstream without deforming keeps its `M` up to the sub-grid
//! variation of the kernel; deformation, rotation, or a change of height
//! (walls) trigger a refresh.

use super::cell::Cell;
use super::geometry;
use super::green::GreenMobility;
use super::model::stiffness;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// When the reference configuration of `M` and `K` is renewed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefreshRule {
    /// Largest change of a node's position relative to the centroid, or of the
    /// centroid's height, since the last refresh, in grid cells.
    pub max_shape_change_cells: f64,
    /// Refresh at least every this many steps.
    pub max_age_steps: u64,
}

impl Default for RefreshRule {
    fn default() -> Self {
        Self {
            max_shape_change_cells: 0.25,
            max_age_steps: 2000,
        }
    }
}

/// Per-cell state of the semi-implicit coupling.
pub struct SemiImplicit {
    /// The refresh rule.
    pub rule: RefreshRule,
    /// Refreshes done.
    pub refreshes: u64,
    /// `M` at the last refresh (m/s per N/m).
    pub mobility: DMatrix<f64>,
    /// Projected stiffness `K_-` at the last refresh (N/m^2).
    pub stiffness: DMatrix<f64>,
    /// Largest `|M - M^T| / |M|` (max norms) seen at a refresh.
    pub max_asymmetry: f64,
    /// Largest positive eigenvalue of the symmetrised K clipped at a refresh, relative to the largest |eigenvalue|.
    pub max_clipped: f64,
    /// `I - dt M K_-`, then its LU factors (reused buffers: no allocation per step).
    amat: DMatrix<f64>,
    lu: DenseLu,
    factored: bool,
    fvec: DVector<f64>,
    rhs: DVector<f64>,
    mbuf: Vec<f64>,
    ref_rel: Vec<[f64; 2]>,
    ref_cy: f64,
    age: u64,
    dt: f64,
}

impl SemiImplicit {
    /// Empty state; the first [`SemiImplicit::prepare`] computes `K`.
    pub fn new(rule: RefreshRule, dt: f64) -> Self {
        Self {
            rule,
            refreshes: 0,
            mobility: DMatrix::zeros(0, 0),
            stiffness: DMatrix::zeros(0, 0),
            max_asymmetry: 0.0,
            max_clipped: 0.0,
            amat: DMatrix::zeros(0, 0),
            lu: DenseLu::default(),
            factored: false,
            fvec: DVector::zeros(0),
            mbuf: vec![],
            rhs: DVector::zeros(0),
            ref_rel: vec![],
            ref_cy: 0.0,
            age: 0,
            dt,
        }
    }

    /// Largest change (m) of the cell's shape relative to its centroid, or of
    /// the centroid height, since the reference configuration.
    pub fn shape_change(&self, cell: &Cell) -> f64 {
        if self.ref_rel.len() != cell.nodes.len() {
            return f64::INFINITY;
        }
        let c = geometry::centroid(&cell.nodes);
        let mut m = (c[1] - self.ref_cy).abs();
        for (x, r) in cell.nodes.iter().zip(&self.ref_rel) {
            let d = ((x[0] - c[0] - r[0]).powi(2) + (x[1] - c[1] - r[1]).powi(2)).sqrt();
            m = m.max(d);
        }
        m
    }

    /// Assemble `M` for the current nodes; refresh `K_-` if the rule asks for
    /// it; factor `I - dt M K_-`.
    pub fn prepare(&mut self, cell: &Cell, green: &mut GreenMobility, h: f64) {
        let stale = self.ref_rel.is_empty()
            || self.age >= self.rule.max_age_steps
            || self.shape_change(cell) > self.rule.max_shape_change_cells * h;
        if stale {
            self.refresh_stiffness(cell);
        }
        self.age += 1;
        let n2 = 2 * cell.nodes.len();
        if self.mbuf.len() != n2 * n2 {
            self.mbuf = vec![0.0; n2 * n2];
        }
        green.assemble(cell, &mut self.mbuf);
        if self.mobility.shape() != (n2, n2) {
            self.mobility = DMatrix::zeros(n2, n2);
            self.amat = DMatrix::zeros(n2, n2);
        }
        let (mut asym, mut top) = (0.0_f64, 0.0_f64);
        for i in 0..n2 {
            for j in 0..n2 {
                let x = self.mbuf[i * n2 + j];
                self.mobility[(i, j)] = x;
                asym = asym.max((x - self.mbuf[j * n2 + i]).abs());
                top = top.max(x.abs());
            }
        }
        self.max_asymmetry = self.max_asymmetry.max(asym / top);
        // I - dt M K_-
        self.amat
            .gemm(-self.dt, &self.mobility, &self.stiffness, 0.0);
        for i in 0..n2 {
            self.amat[(i, i)] += 1.0;
        }
        self.lu.factor(&self.amat);
        self.factored = true;
    }

    /// Recompute `K`, symmetrise it and clip its positive eigenvalues.
    pub fn refresh_stiffness(&mut self, cell: &Cell) {
        let n2 = 2 * cell.nodes.len();
        let mut kbuf = vec![0.0; n2 * n2];
        stiffness(&cell.params, &cell.nodes, &mut kbuf).expect("cell nodes were checked");
        let k = DMatrix::from_row_slice(n2, n2, &kbuf);
        let ks = (&k + k.transpose()) * 0.5;
        let eig = SymmetricEigen::new(ks);
        let top = eig.eigenvalues.amax();
        let clipped = eig.eigenvalues.iter().cloned().fold(0.0_f64, f64::max);
        self.max_clipped = self.max_clipped.max(clipped / top.max(f64::MIN_POSITIVE));
        let lam = eig.eigenvalues.map(|l| l.min(0.0));
        let q = &eig.eigenvectors;
        self.stiffness = q * DMatrix::from_diagonal(&lam) * q.transpose();
        let c = geometry::centroid(&cell.nodes);
        self.ref_rel = cell
            .nodes
            .iter()
            .map(|x| [x[0] - c[0], x[1] - c[1]])
            .collect();
        self.ref_cy = c[1];
        self.age = 0;
        self.refreshes += 1;
    }

    /// With the free-step node velocities `u_free` in `cell.velocities` and the
    /// forces `F^n` in `cell.forces`, overwrite `cell.forces` with `F^n + K dX`
    /// (the force to spread), where `(I - dt M K) dX = dt (u_free + M F^n)`.
    pub fn implicit_forces(&mut self, cell: &mut Cell) {
        let n2 = 2 * cell.nodes.len();
        if self.fvec.len() != n2 {
            self.fvec = DVector::zeros(n2);
            self.rhs = DVector::zeros(n2);
        }
        for (k, (f, u)) in cell.forces.iter().zip(&cell.velocities).enumerate() {
            self.fvec[2 * k] = f[0];
            self.fvec[2 * k + 1] = f[1];
            self.rhs[2 * k] = u[0] * self.dt;
            self.rhs[2 * k + 1] = u[1] * self.dt;
        }
        // rhs = dt (u_free + M F^n); then dX in place.
        self.rhs.gemv(self.dt, &self.mobility, &self.fvec, 1.0);
        assert!(self.factored, "prepare() runs before implicit_forces()");
        assert!(
            self.lu.solve(self.rhs.as_mut_slice()),
            "I - dt M K_- is non-singular"
        );
        // F^n + K dX
        self.fvec.gemv(1.0, &self.stiffness, &self.rhs, 1.0);
        for (k, p) in cell.forces.iter_mut().enumerate() {
            *p = [self.fvec[2 * k], self.fvec[2 * k + 1]];
        }
    }
}

/// LU factors with partial pivoting of a dense square matrix, `P A = L U`,
/// kept in reused buffers (row-major, `L` below the unit diagonal, `U` on and
/// above it; `swaps[k]` is the row exchanged with row `k` at step `k`).
#[derive(Debug, Default, Clone)]
pub struct DenseLu {
    n: usize,
    a: Vec<f64>,
    swaps: Vec<usize>,
    singular: bool,
}

impl DenseLu {
    /// Factor `m` (square), reusing the buffers.
    pub fn factor(&mut self, m: &DMatrix<f64>) {
        let n = m.nrows();
        assert_eq!(n, m.ncols(), "LU of a square matrix");
        self.n = n;
        self.a.resize(n * n, 0.0);
        self.swaps.resize(n, 0);
        for i in 0..n {
            for j in 0..n {
                self.a[i * n + j] = m[(i, j)];
            }
        }
        self.singular = false;
        let a = &mut self.a;
        for k in 0..n {
            // Pivot: the largest |a_ik| at or below the diagonal.
            let mut p = k;
            for i in k + 1..n {
                if a[i * n + k].abs() > a[p * n + k].abs() {
                    p = i;
                }
            }
            self.swaps[k] = p;
            if p != k {
                for j in 0..n {
                    a.swap(k * n + j, p * n + j);
                }
            }
            let d = a[k * n + k];
            if d == 0.0 {
                self.singular = true;
                continue;
            }
            let (top, below) = a.split_at_mut((k + 1) * n);
            let pivot_row = &top[k * n + k + 1..k * n + n];
            for row in below.chunks_exact_mut(n) {
                let l = row[k] / d;
                row[k] = l;
                for (x, u) in row[k + 1..].iter_mut().zip(pivot_row) {
                    *x -= l * u;
                }
            }
        }
    }

    /// Solve `A x = b` in place with the factors of [`DenseLu::factor`];
    /// false if the matrix was singular.
    pub fn solve(&self, b: &mut [f64]) -> bool {
        let n = self.n;
        assert_eq!(b.len(), n, "right-hand side length");
        if self.singular {
            return false;
        }
        let a = &self.a;
        for k in 0..n {
            b.swap(k, self.swaps[k]);
        }
        for i in 0..n {
            let s: f64 = a[i * n..i * n + i]
                .iter()
                .zip(&b[..i])
                .map(|(l, x)| l * x)
                .sum();
            b[i] -= s;
        }
        for i in (0..n).rev() {
            let s: f64 = a[i * n + i + 1..(i + 1) * n]
                .iter()
                .zip(&b[i + 1..])
                .map(|(u, x)| u * x)
                .sum();
            b[i] = (b[i] - s) / a[i * n + i];
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;

    /// The in-place LU solves a random system that needs pivoting (a tiny
    /// leading diagonal) to rounding, like nalgebra's LU, and reports a
    /// singular matrix.
    #[test]
    fn dense_lu_solves_with_pivoting() {
        let n = 40;
        let mut rng = Lcg(3);
        let mut m = DMatrix::from_fn(n, n, |_, _| rng.sym_amp(1.0));
        m[(0, 0)] = 1e-14;
        let x: Vec<f64> = (0..n).map(|_| rng.sym_amp(1.0)).collect();
        let b = &m * DVector::from_column_slice(&x);
        let mut lu = DenseLu::default();
        lu.factor(&m);
        for _ in 0..2 {
            // Refactoring reuses the buffers and gives the same answer.
            let mut y = b.as_slice().to_vec();
            assert!(lu.solve(&mut y));
            let err = y
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let reference = m.clone().lu().solve(&b).unwrap();
            let err_ref = reference
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                err < 1e-11 && err < 100.0 * err_ref.max(1e-15),
                "{err:e} vs {err_ref:e}"
            );
            lu.factor(&m);
        }
        let mut s = m.clone();
        for j in 0..n {
            s[(3, j)] = 0.0;
        }
        lu.factor(&s);
        assert!(!lu.solve(&mut vec![1.0; n]));
    }
}

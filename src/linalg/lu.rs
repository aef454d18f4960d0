//! Dense LU factorisation with partial pivoting, in reused buffers.
//!
//! Hand-written because the semi-implicit membrane step factors a new
//! `2N x 2N` matrix (152 x 152 for the paper's cell) every time step and must
//! not allocate per step: nalgebra's `LU::new` takes the matrix by value
//! (a copy and an allocation per factorisation) and gives no way to reuse
//! its storage. Measured with `cargo run --release --example linalg`
//! (2-core Xeon, loaded): factor and solve of a 152 x 152 matrix, 658 us
//! here vs 540 us for nalgebra's `lu()` on a clone — nalgebra is 18 %
//! faster even with the allocation, i.e. ~0.1 ms of a ~3 ms semi-implicit
//! step. It is kept because the pinned semi-implicit history (tests/pin.rs)
//! is bit-for-bit this factorisation's rounding and that scheme is being
//! replaced (issue 11); a blocked, column-oriented version or nalgebra
//! (accepting the allocation) is the next step.

use nalgebra::DMatrix;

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
    use nalgebra::{DMatrix, DVector};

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
            eprintln!("LU error {err:e}, nalgebra {err_ref:e}");
            // Rounding: measured 9.8e-14 (nalgebra 9.1e-14). Bound 2e-12
            // (~20x), the forward error of a 40 x 40 random matrix with a
            // 1e-14 pivot (pivoting keeps it bounded), with room for other
            // FMA paths; no pivoting gives O(1).
            assert!(
                err < 2e-12 && err < 100.0 * err_ref.max(1e-15),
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

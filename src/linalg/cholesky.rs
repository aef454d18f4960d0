//! Cholesky factorisation and solves of symmetric positive definite systems.
//!
//! Hand-written, allocation-free versions: [`cholesky`] / [`cholesky_solve`]
//! work in place on a row-major buffer that the caller reuses (the
//! rest-shape minimiser's `2N x 2N` Levenberg–Marquardt systems), and
//! [`solve_spd`] solves the 2 x 2 and 3 x 3 normal equations of the rigid
//! projection on the stack. Measured with `cargo run --release --example
//! linalg` (2-core Xeon, loaded): the 3 x 3 solve takes 18 ns against 92 ns
//! for nalgebra's `Matrix3::cholesky().solve()` (5x faster: kept). The
//! 152 x 152 factor and solve takes 605 us against 222 us for nalgebra's
//! (2.7x slower); it runs only in the rest-shape minimiser, a few dozen
//! times per run, and is kept because the minimiser converges to its
//! tolerance along a path set by this rounding: with nalgebra's Cholesky
//! the resting shapes move at 1e-7 relative and every pinned history
//! (tests/pin.rs) changes in its 6th digit (tried). Switch together with a
//! deliberate regeneration of the pins.

/// In-place Cholesky `A = L L^T` of the row-major `n x n` matrix `a` (lower
/// triangle overwritten by L). False if `a` is not positive definite.
pub fn cholesky(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    true
}

/// Solve `L L^T x = b` in place (`b` becomes `x`).
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solve the symmetric positive definite `N x N` system `m x = b` by
/// Cholesky; `None` when a pivot is not clearly positive.
pub fn solve_spd<const N: usize>(m: [[f64; N]; N], b: [f64; N]) -> Option<[f64; N]> {
    let mut l = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let s = m[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                let pivot_ok = s.is_finite() && s > 1e-12 * m[i][i].abs();
                if !pivot_ok {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; N];
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0; N];
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in (i + 1)..N {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    if x.iter().all(|v| v.is_finite()) {
        Some(x)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;
    use nalgebra::{DMatrix, DVector};

    /// A random SPD system is solved to rounding, like nalgebra's Cholesky;
    /// an indefinite matrix is refused.
    #[test]
    fn cholesky_solves_a_random_spd_system() {
        let n = 30;
        let mut rng = Lcg(7);
        let b = DMatrix::from_fn(n, n, |_, _| rng.sym_amp(1.0));
        let m = &b * b.transpose() + DMatrix::identity(n, n) * 0.1;
        let x: Vec<f64> = (0..n).map(|_| rng.sym_amp(1.0)).collect();
        let rhs = &m * DVector::from_column_slice(&x);
        let mut a: Vec<f64> = (0..n * n).map(|k| m[(k / n, k % n)]).collect();
        assert!(cholesky(&mut a, n));
        let mut y = rhs.as_slice().to_vec();
        cholesky_solve(&a, n, &mut y);
        let reference = m.clone().cholesky().unwrap().solve(&rhs);
        let worst =
            |r: &dyn Fn(usize) -> f64| (0..n).map(|i| (y[i] - r(i)).abs()).fold(0.0, f64::max);
        eprintln!(
            "Cholesky error {:e}, vs nalgebra {:e}",
            worst(&|i| x[i]),
            worst(&|i| reference[i])
        );
        for i in 0..n {
            // Rounding: measured 6.4e-15 (vs x) and 4.4e-16 (vs nalgebra).
            // Bound 1e-13 for both: condition number ~1e3, so a forward error
            // ~cond x n ulp for either solver (another order of the sums may
            // move both by their own error); a wrong factor gives O(1).
            assert!((y[i] - x[i]).abs() < 1e-13, "{} vs {}", y[i], x[i]);
            assert!((y[i] - reference[i]).abs() < 1e-13);
        }
        let mut indefinite = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut indefinite, 2));
    }

    /// The stack solver agrees with the buffer one and refuses a singular matrix.
    #[test]
    fn small_spd_solve_matches_and_refuses_singular() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let b = [1.0, -2.0, 0.5];
        let x = solve_spd::<3>(m, b).unwrap();
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| m[i][j] * x[j]).sum::<f64>() - b[i];
            eprintln!("residual {r:e}");
            assert!(r.abs() < 1e-15, "residual {r}");
        }
        assert!(solve_spd::<2>([[1.0, 1.0], [1.0, 1.0]], [1.0, 1.0]).is_none());
    }
}

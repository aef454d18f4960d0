//! The fast solvers against the operators they invert: applied by the
//! ghost-cell stencil, and assembled densely and solved directly.

use super::*;
use crate::testutil::Lcg;
use nalgebra::{DMatrix, DVector};

/// Solve `A x = b` through FFT + y-solver, for `rows` rows of a field.
fn solve_physical(fft: &RowFft, ys: &mut YSolver, b: &Field, first: usize) -> Field {
    let rows = ys.rows();
    let mut spec = vec![Complex64::new(0.0, 0.0); rows * fft.nk];
    let mut buf = RowBuffers::new(fft, rows);
    forward_field(fft, b, first, rows, &mut spec, &mut buf);
    ys.solve(&mut spec);
    let mut x = Field::zeros(b.nx, b.rows);
    inverse_field(
        fft,
        &mut spec,
        first,
        rows,
        &mut x,
        1.0 / fft.nx as f64,
        &mut buf,
    );
    x
}

/// Apply `alpha + beta lap` with ghosts by `rule` on rows `first..first+rows`.
fn apply(
    x: &mut Field,
    rule: GhostY,
    alpha: f64,
    beta: f64,
    h: f64,
    first: usize,
    rows: usize,
) -> Field {
    fill_ghosts(x, rule);
    let mut b = Field::zeros(x.nx, x.rows);
    for j in first..first + rows {
        for i in 0..x.nx {
            *b.at_mut(i, j) = alpha * x.at(i, j) + beta * laplacian_at(x, i, j, 1.0 / (h * h));
        }
    }
    b
}

fn rel_err(a: &Field, b: &Field) -> f64 {
    let mut num = 0.0_f64;
    let mut den = 0.0_f64;
    for j in 0..a.rows {
        for i in 0..a.nx {
            num = num.max((a.at(i, j) - b.at(i, j)).abs());
            den = den.max(b.at(i, j).abs());
        }
    }
    num / den
}

fn random_field(nx: usize, rows: usize, first: usize, n: usize, rng: &mut Lcg) -> Field {
    let mut f = Field::zeros(nx, rows);
    for j in first..first + n {
        for i in 0..nx {
            *f.at_mut(i, j) = rng.sym_amp(0.5);
        }
    }
    f
}

#[test]
fn helmholtz_u_with_dirichlet_ghosts_is_exact() {
    let (nx, ny, h) = (48, 20, 0.3);
    let (alpha, beta) = (7.0, -0.8);
    let fft = RowFft::new(nx);
    let mut ys = YSolver::new(nx, ny, h, alpha, beta, YBoundary::Walls { end_extra: -1.0 });
    let mut rng = Lcg(1);
    let mut x = random_field(nx, ny, 0, ny, &mut rng);
    let b = apply(
        &mut x,
        GhostY::Dirichlet {
            bottom: 0.0,
            top: 0.0,
        },
        alpha,
        beta,
        h,
        0,
        ny,
    );
    let y = solve_physical(&fft, &mut ys, &b, 0);
    let e = rel_err(&y, &x);
    eprintln!("helmholtz u relative error {e:e}");
    // Rounding: measured 1.0e-15. Bound 2e-14: an FFT and a tridiagonal
    // solve of a well-conditioned operator (O(log nx + ny) ulp), with room
    // for other FFT kernels and FMA paths; a wrong operator gives O(1e-1)
    // (a wrong wall rule 0.24 in the dense-solve test).
    assert!(e < 2e-14, "relative error {e}");
}

#[test]
fn helmholtz_v_between_walls_is_exact() {
    let (nx, ny, h) = (32, 16, 0.5);
    let (alpha, beta) = (3.0, -1.7);
    let fft = RowFft::new(nx);
    // v rows 0..=ny, unknown rows 1..ny-1.
    let mut ys = YSolver::new(
        nx,
        ny - 1,
        h,
        alpha,
        beta,
        YBoundary::Walls { end_extra: 0.0 },
    );
    let mut rng = Lcg(2);
    let mut x = random_field(nx, ny + 1, 1, ny - 1, &mut rng);
    let b = apply(&mut x, GhostY::Zero, alpha, beta, h, 1, ny - 1);
    let y = solve_physical(&fft, &mut ys, &b, 1);
    eprintln!("helmholtz v relative error {:e}", rel_err(&y, &x));
    // Rounding: measured 7.2e-16. Bound 2e-14: an FFT and a tridiagonal
    // solve of a well-conditioned operator (O(log nx + ny) ulp), with room
    // for other FFT kernels and FMA paths; a wrong operator gives O(1e-1)
    // (a wrong wall rule 0.24 in the dense-solve test).
    assert!(rel_err(&y, &x) < 2e-14);
}

fn remove_mean(f: &mut Field) {
    let n = (f.nx * f.rows) as f64;
    let m: f64 = (0..f.rows)
        .map(|j| f.row(j).iter().sum::<f64>())
        .sum::<f64>()
        / n;
    for j in 0..f.rows {
        f.row_mut(j).iter_mut().for_each(|x| *x -= m);
    }
}

#[test]
fn neumann_poisson_reproduces_a_zero_mean_rhs() {
    let (nx, ny, h) = (40, 24, 0.25);
    let fft = RowFft::new(nx);
    let mut ys = YSolver::new(nx, ny, h, 0.0, 1.0, YBoundary::Walls { end_extra: 1.0 });
    let mut rng = Lcg(3);
    let mut b = random_field(nx, ny, 0, ny, &mut rng);
    remove_mean(&mut b);
    let mut x = solve_physical(&fft, &mut ys, &b, 0);
    let b2 = apply(&mut x, GhostY::Neumann, 0.0, 1.0, h, 0, ny);
    let e = rel_err(&b2, &b);
    eprintln!("neumann poisson relative residual {e:e}");
    // Rounding: measured 7.5e-15. Bound 1e-13: the solution's rounding
    // applied back through the operator (condition number ~ny^2 = 600),
    // with room for other FFT kernels and FMA paths; a wrong Neumann row
    // gives O(1e-1).
    assert!(e < 1e-13, "relative residual {e}");
}

#[test]
fn periodic_poisson_and_helmholtz_are_exact() {
    let (nx, ny, h) = (32, 24, 0.2);
    let fft = RowFft::new(nx);
    let mut rng = Lcg(4);
    // Helmholtz.
    let mut ys = YSolver::new(nx, ny, h, 2.0, -0.3, YBoundary::Periodic);
    let mut x = random_field(nx, ny, 0, ny, &mut rng);
    let b = apply(&mut x, GhostY::Periodic, 2.0, -0.3, h, 0, ny);
    let y = solve_physical(&fft, &mut ys, &b, 0);
    eprintln!("periodic helmholtz relative error {:e}", rel_err(&y, &x));
    // Rounding: measured 1.2e-15. Bound 2e-14: an FFT and a tridiagonal
    // solve of a well-conditioned operator (O(log nx + ny) ulp), with room
    // for other FFT kernels and FMA paths; a wrong operator gives O(1e-1)
    // (a wrong wall rule 0.24 in the dense-solve test).
    assert!(rel_err(&y, &x) < 2e-14);
    // Poisson.
    let mut ys = YSolver::new(nx, ny, h, 0.0, 1.0, YBoundary::Periodic);
    let mut b = random_field(nx, ny, 0, ny, &mut rng);
    remove_mean(&mut b);
    let mut x = solve_physical(&fft, &mut ys, &b, 0);
    let b2 = apply(&mut x, GhostY::Periodic, 0.0, 1.0, h, 0, ny);
    eprintln!("periodic poisson relative residual {:e}", rel_err(&b2, &b));
    // Rounding: measured 3.2e-15. Bound 1e-13, as for the Neumann residual.
    assert!(rel_err(&b2, &b) < 1e-13);
}

#[test]
fn lambda_x_matches_the_second_difference_of_a_mode() {
    let (n, h, k) = (16, 0.1, 3);
    let th = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
    let d2 = (2.0 * th.cos() - 2.0) / (h * h);
    eprintln!(
        "lambda_x relative error {:e}",
        (d2 - lambda_x(k, n, h)).abs() / d2.abs()
    );
    // Rounding: measured 0 (the same cosine). Bound 1e-14 relative, ~50 ulp,
    // for another evaluation of 2 cos(theta) - 2; a wrong k or n gives O(1).
    assert!((d2 - lambda_x(k, n, h)).abs() < 1e-14 * d2.abs());
}

/// How the y second difference closes beyond the first and last unknown
/// row: a ghost value `s x` of the row inside (`s = -1`: cell-centred
/// Dirichlet with a zero wall value, `0`: a face-centred wall value zero,
/// `+1`: Neumann), or periodic.
#[derive(Clone, Copy)]
enum Ends {
    Ghost(f64),
    Periodic,
}

/// `alpha I + beta (L_x + L_y)` on `nx x n` unknowns (index `j nx + i`),
/// assembled point by point from the five-point stencil.
fn dense_operator(nx: usize, n: usize, h: f64, alpha: f64, beta: f64, ends: Ends) -> DMatrix<f64> {
    let c = beta / (h * h);
    let idx = |i: usize, j: usize| j * nx + i;
    let mut a = DMatrix::zeros(nx * n, nx * n);
    for j in 0..n {
        for i in 0..nx {
            let r = idx(i, j);
            a[(r, r)] += alpha - 4.0 * c;
            a[(r, idx((i + 1) % nx, j))] += c;
            a[(r, idx((i + nx - 1) % nx, j))] += c;
            for (inside, nb) in [(j + 1 < n, (j + 1) % n), (j > 0, (j + n - 1) % n)] {
                match (inside, ends) {
                    (true, _) | (false, Ends::Periodic) => a[(r, idx(i, nb))] += c,
                    (false, Ends::Ghost(s)) => a[(r, r)] += s * c,
                }
            }
        }
    }
    a
}

/// Rows `first..first + n` of `f` as a vector (index `j nx + i`).
fn to_vector(f: &Field, first: usize, n: usize) -> DVector<f64> {
    DVector::from_iterator(
        f.nx * n,
        (first..first + n).flat_map(|j| f.row(j).iter().copied()),
    )
}

/// Largest difference over the largest value.
fn rel_diff_vec(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax() / b.amax()
}

/// The vector minus its mean.
fn zero_mean(x: DVector<f64>) -> DVector<f64> {
    let m = x.mean();
    x.add_scalar(-m)
}

/// The Helmholtz solves of u (cell-centred, Dirichlet walls), v (faces,
/// wall values not unknowns) and periodic y agree with an LU solve of the
/// densely assembled operator, for a random right-hand side.
/// Measured relative differences (u, v, periodic): 6.4e-16, 8.3e-16, 1.2e-15;
/// the bound 3e-14 is a rounding bound (25x the largest: the dense LU's
/// rounding grows with the 108-unknown system's condition, and other
/// FMA/SIMD paths round differently), far below an error of the operator
/// (the dense u closed as a face-centred wall instead gives 0.24).
#[test]
fn helmholtz_solves_match_a_dense_direct_solve() {
    let (nx, ny, h) = (12, 9, 0.3);
    let (alpha, beta) = (7.0, -0.8);
    let fft = RowFft::new(nx);
    let mut rng = Lcg(11);
    // (y boundary, dense closure, stored rows, first unknown row, unknown rows)
    let cases = [
        (
            YBoundary::Walls { end_extra: -1.0 },
            Ends::Ghost(-1.0),
            ny,
            0,
            ny,
        ),
        (
            YBoundary::Walls { end_extra: 0.0 },
            Ends::Ghost(0.0),
            ny + 1,
            1,
            ny - 1,
        ),
        (YBoundary::Periodic, Ends::Periodic, ny, 0, ny),
    ];
    for (bc, ends, rows, first, n) in cases {
        let mut ys = YSolver::new(nx, n, h, alpha, beta, bc);
        let b = random_field(nx, rows, first, n, &mut rng);
        let fast = to_vector(&solve_physical(&fft, &mut ys, &b, first), first, n);
        let dense = dense_operator(nx, n, h, alpha, beta, ends)
            .lu()
            .solve(&to_vector(&b, first, n))
            .expect("nonsingular");
        let e = rel_diff_vec(&fast, &dense);
        eprintln!("{bc:?}: relative difference {e:e}");
        assert!(e < 3e-14, "{bc:?}: relative difference {e:e}");
    }
}

/// The singular Poisson solves (Neumann walls, periodic y) agree with a
/// dense direct solve up to the constant of their null space: for a
/// zero-mean right-hand side, `A + 1 1^T / N` is regular and gives the
/// zero-mean solution. Measured relative differences (Neumann, periodic):
/// 2.9e-15, 1.2e-15 (bound 5e-14: a rounding bound, 17x the largest, for
/// the dense LU of `A + 1 1^T / N` and other FMA/SIMD paths).
#[test]
fn poisson_solves_match_a_dense_direct_solve() {
    let (nx, ny, h) = (12, 9, 0.25);
    let fft = RowFft::new(nx);
    let mut rng = Lcg(12);
    for (bc, ends) in [
        (YBoundary::Walls { end_extra: 1.0 }, Ends::Ghost(1.0)),
        (YBoundary::Periodic, Ends::Periodic),
    ] {
        let mut ys = YSolver::new(nx, ny, h, 0.0, 1.0, bc);
        let mut b = random_field(nx, ny, 0, ny, &mut rng);
        remove_mean(&mut b);
        let fast = zero_mean(to_vector(&solve_physical(&fft, &mut ys, &b, 0), 0, ny));
        let n = nx * ny;
        let a =
            dense_operator(nx, ny, h, 0.0, 1.0, ends) + DMatrix::from_element(n, n, 1.0 / n as f64);
        let dense = a
            .lu()
            .solve(&to_vector(&b, 0, ny))
            .expect("regular once the constant is fixed");
        let e = rel_diff_vec(&fast, &zero_mean(dense));
        eprintln!("{bc:?}: relative difference {e:e}");
        assert!(e < 5e-14, "{bc:?}: relative difference {e:e}");
    }
}

/// The spikes of cut blocks (as the two-band step builds them) solve the
/// block's tridiagonal system with the right-hand side `-off e_start`,
/// wavenumber by wavenumber, as a dense LU solve does; a pinned row 0 at
/// k = 0 is the equation `x_0 = 0`. Measured relative differences at most
/// 6.6e-16 (bound 2e-14: a rounding bound, 30x, for the dense LU of a
/// 7 x 7 system and other FMA/SIMD paths).
#[test]
fn spikes_match_a_dense_solve_of_the_cut_block() {
    let (nx, n, h) = (10, 7, 0.4);
    let nk = nx / 2 + 1;
    // (alpha, beta, extras, ascending, pinned): the split step's blocks.
    let blocks = [
        (0.0, 1.0, [1.0, 0.0], false, true),
        (0.0, 1.0, [0.0, 1.0], true, false),
        (5.0, -0.7, [0.0, -1.0], false, false),
        (5.0, -0.7, [0.0, 0.0], true, false),
    ];
    let mut worst = 0.0_f64;
    for (alpha, beta, extra, ascending, pin) in blocks {
        let f = WallFactors::block(nx, n, h, alpha, beta, extra, ascending, pin);
        let s = f.spike();
        let off = beta / (h * h);
        let start = if ascending { 0 } else { n - 1 };
        for k in 0..nk {
            let lx = lambda_x(k, nx, h);
            let mut a = DMatrix::<f64>::zeros(n, n);
            for j in 0..n {
                let e = if j == 0 {
                    extra[0]
                } else if j == n - 1 {
                    extra[1]
                } else {
                    0.0
                };
                a[(j, j)] = alpha + beta * (lx + (-2.0 + e) / (h * h));
                if j > 0 {
                    a[(j, j - 1)] = off;
                }
                if j + 1 < n {
                    a[(j, j + 1)] = off;
                }
            }
            let mut rhs = DVector::<f64>::zeros(n);
            rhs[start] = -off;
            if pin && k == 0 {
                a.row_mut(0).fill(0.0);
                a[(0, 0)] = 1.0;
                rhs[0] = 0.0;
            }
            let dense = a.lu().solve(&rhs).expect("nonsingular");
            let fast = DVector::from_iterator(n, (0..n).map(|j| s[j * nk + k]));
            let e = rel_diff_vec(&fast, &dense);
            worst = worst.max(e);
            assert!(
                e < 2e-14,
                "block {extra:?} k = {k}: relative difference {e:e}"
            );
        }
    }
    eprintln!("spikes vs dense: largest relative difference {worst:e}");
}

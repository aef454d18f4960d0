//! Timing of the hand-written linear algebra against nalgebra's, for the
//! sizes the simulator uses (the numbers are quoted in `src/linalg/`):
//! a 152 x 152 LU factorisation and solve (the semi-implicit membrane step,
//! every time step), a 152 x 152 Cholesky (the rest-shape minimiser), and the
//! 3 x 3 SPD solve of the rigid projection (every particle step).
//!
//! `cargo run --release --example linalg` prints the median of 7 repetitions.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rbcflow::linalg::{DenseLu, cholesky, cholesky_solve, solve_spd};
use std::hint::black_box;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Median wall time (us) of `reps` calls of `f`, over 7 repetitions.
fn time(reps: usize, mut f: impl FnMut()) -> f64 {
    median(
        (0..7)
            .map(|_| {
                let t = Instant::now();
                for _ in 0..reps {
                    f();
                }
                t.elapsed().as_secs_f64() * 1e6 / reps as f64
            })
            .collect(),
    )
}

fn main() {
    let n = 152;
    let mut s = 1u64;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let a = DMatrix::from_fn(n, n, |i, j| rnd() + if i == j { n as f64 } else { 0.0 });
    let b = DVector::from_fn(n, |_, _| rnd());
    let mut lu = DenseLu::default();
    let mut x = b.as_slice().to_vec();
    let ours = time(50, || {
        lu.factor(black_box(&a));
        x.copy_from_slice(b.as_slice());
        lu.solve(&mut x);
    });
    let theirs = time(50, || {
        let y = black_box(&a).clone().lu().solve(&b);
        black_box(y);
    });
    println!("LU 152x152 factor+solve: DenseLu {ours:.1} us, nalgebra {theirs:.1} us");

    let spd = &a * a.transpose();
    let mut buf: Vec<f64> = (0..n * n).map(|k| spd[(k / n, k % n)]).collect();
    let ours = time(50, || {
        for k in 0..n * n {
            buf[k] = spd[(k / n, k % n)];
        }
        cholesky(&mut buf, n);
        x.copy_from_slice(b.as_slice());
        cholesky_solve(&buf, n, &mut x);
    });
    let theirs = time(50, || {
        let y = black_box(&spd).clone().cholesky().unwrap().solve(&b);
        black_box(y);
    });
    println!("Cholesky 152x152 factor+solve: ours {ours:.1} us, nalgebra {theirs:.1} us");

    let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
    let r = [1.0, -2.0, 0.5];
    let ours = time(100_000, || {
        black_box(solve_spd::<3>(black_box(m), black_box(r)));
    });
    let mm = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
    let rr = Vector3::new(1.0, -2.0, 0.5);
    let theirs = time(100_000, || {
        black_box(black_box(mm).cholesky().map(|c| c.solve(&black_box(rr))));
    });
    println!(
        "SPD 3x3 solve: ours {:.1} ns, nalgebra {:.1} ns",
        ours * 1e3,
        theirs * 1e3
    );
}

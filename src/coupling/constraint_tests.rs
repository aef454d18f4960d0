//! Unit tests and explorations of the rigid constraint (split from
//! `constraint.rs` for length).

use super::*;
use crate::coupling::green::AssemblyScratch;

#[test]
fn markers_sit_inside_at_the_spacing() {
    let h = 0.1e-6;
    let s = Shape::ellipse(1.5e-6, 0.75e-6).unwrap();
    let lay = MarkerLayout {
        spacing_h: 1.0,
        offset_h: 0.5,
    };
    let m = body_markers(&s, h, lay);
    let mut worst = 0.0_f64;
    for p in &m {
        let d = s.signed_distance(*p);
        worst = worst.max((d + 0.5 * h).abs() / h);
        // The offset of a 2048-gon's vertices along chord normals,
        // resampled on its chords: measured 1.1e-5 h; 3x.
        assert!((d + 0.5 * h).abs() < 3.5e-5 * h, "d = {d}");
    }
    let n = m.len();
    let (mut lo, mut hi) = (f64::MAX, 0.0_f64);
    for i in 0..n {
        let (a, b) = (m[i], m[(i + 1) % n]);
        let d = (a[0] - b[0]).hypot(a[1] - b[1]);
        (lo, hi) = (lo.min(d / h), hi.max(d / h));
        assert!(d <= 1.0001 * h && d > 0.9 * h, "spacing {d}");
    }
    eprintln!("depth error {worst:e} h, spacing {lo:.6} .. {hi:.6} h");
}

mod conditioning {
    use super::*;
    use crate::coupling::StepMobility;

    /// The markers of `shape` (layout `lay`, grid spacing `h`, m) with the
    /// body's centre at `at` (m), unrotated.
    fn placed_markers(shape: &Shape, h: f64, lay: MarkerLayout, at: [f64; 2]) -> Vec<[f64; 2]> {
        body_markers(shape, h, lay)
            .iter()
            .map(|p| [p[0] + at[0], p[1] + at[1]])
            .collect()
    }

    /// Condition number of M for a disk of radius 5h (5 cells/um) at marker
    /// spacings 1 - 2 h, at the default dt of the disk test (run by hand).
    /// Ignored: an exploration tool, not a check: it prints a table and
    /// asserts nothing (the values are in `docs/issue10.md`).
    #[test]
    #[ignore]
    fn explore_conditioning() {
        let h = 0.2e-6;
        let grid = Grid::new(80, 80, h, false);
        let mut mob = StepMobility::new(&grid, 1000.0, 1e-3, 2e-6);
        let green = GreenMobility::new(&grid, &mut mob, 20);
        let shape = Shape::disk(1e-6).unwrap();
        for sp in [1.0, 1.25, 1.5, 1.75, 2.0, 2.5] {
            let lay = MarkerLayout {
                spacing_h: sp,
                offset_h: 0.0,
            };
            let nodes = placed_markers(&shape, h, lay, [8.03e-6, 7.91e-6]);
            let n2 = 2 * nodes.len();
            let mut m = vec![0.0; n2 * n2];
            green.assemble(
                &nodes,
                KernelKind::Cosine4,
                &mut AssemblyScratch::default(),
                &mut m,
            );
            let mm = DMatrix::from_row_slice(n2, n2, &m);
            let asym = (&mm - mm.transpose()).abs().max() / mm.abs().max();
            let sv = mm.singular_values();
            let cond = sv.max() / sv.min();
            eprintln!(
                "spacing {sp} h: {} markers, cond(M) = {cond:.3e}, asymmetry {asym:.1e}",
                nodes.len()
            );
        }
    }

    /// Cost of one assembly (scalar and vectorised) and one LU for the
    /// elliptic particle's markers at 6.4 cells/um (the default spacing),
    /// with the table half width a particle run uses. Run by hand
    /// (`cargo test --release explore_cost -- --ignored --nocapture`).
    /// Ignored: an exploration tool, not a check: it prints a table and
    /// asserts nothing (the vectorised assembly's equality with the scalar
    /// one is `fast_assembly_equals_the_scalar_one` in `tests/cell.rs`).
    /// Read its numbers with care (session 15, this 2-core VM): with the
    /// caches evicted before each call it puts the scalar path ahead (1.8
    /// against 3.1 ms), but in a real run the vectorised path is as fast
    /// or faster (720 steps of `particle-center-elliptic`: 8.43 s against
    /// 8.84-9.77 s scalar), so the vectorised one stays in use.
    #[test]
    #[ignore]
    fn explore_cost() {
        use std::time::Instant;
        let h = 1e-6 / 6.4;
        let grid = Grid::new(640, 64, h, false);
        let mut mob = StepMobility::new(&grid, 1000.0, 1.2e-3, 4.1667e-7);
        let shape = Shape::ellipse(3.41e-6, 1.2e-6).unwrap();
        let green = GreenMobility::new(
            &grid,
            &mut mob,
            ConstraintCoupling::table_half_width(&grid, &shape),
        );
        let nodes = placed_markers(&shape, h, MarkerLayout::DEFAULT, [20.03e-6, 5.01e-6]);
        let n2 = 2 * nodes.len();
        let mut m = vec![0.0; n2 * n2];
        let mut sc = AssemblyScratch::default();
        // Alternating rounds, the fastest of each: robust to other load.
        // Before each timed call a 32 MB sweep evicts the caches, as the
        // fluid step does between two assemblies in a run (a warm table
        // times 2-4x faster than it runs).
        let reps = 10;
        let (mut ts, mut tf, mut tl) = (f64::MAX, f64::MAX, f64::MAX);
        let mut evict = vec![0.0f64; 4 << 20];
        let mut time = |f: &mut dyn FnMut()| {
            let mut t = 0.0;
            for _ in 0..reps {
                evict.iter_mut().for_each(|x| *x += 1.0);
                std::hint::black_box(&evict);
                let s = Instant::now();
                f();
                t += s.elapsed().as_secs_f64();
            }
            t / reps as f64 * 1e3
        };
        for _ in 0..15 {
            ts = ts.min(time(&mut || {
                green.assemble(&nodes, KernelKind::Standard4, &mut sc, &mut m)
            }));
            tf = tf.min(time(&mut || {
                green.assemble_fast(&nodes, KernelKind::Standard4, &mut sc, &mut m)
            }));
            tl = tl.min(time(&mut || {
                let mm = DMatrix::from_row_slice(n2, n2, &m);
                std::hint::black_box(mm.lu());
            }));
        }
        eprintln!(
            "{} markers: assembly scalar {ts:.3} ms, vectorised {tf:.3} ms, LU {tl:.3} ms (fastest of 15 alternating rounds of {reps})",
            nodes.len()
        );
    }

    /// Why an old factorisation serves the centreline ellipse and not an
    /// off-centre one (`constraint_solve = "reused"`): the step mobility's
    /// change over one step of motion, `E = I - M_1 M_0^{-1}`, for the
    /// preset's ellipse (6.4 cells/um, the default step) rotated by one
    /// step of tumbling (1.58 rad/ms, `particle-offcenter-elliptic`) or
    /// moved across by one step (0.67 um/ms), at several heights and angles.
    /// Prints the first residual of a stale solve of a rigid rotation, and
    /// the norm and spectral radius of `E` (the Richardson contraction).
    /// Ignored: an exploration tool (run by hand), asserts nothing.
    #[test]
    #[ignore]
    fn explore_stale_factorisation() {
        let h = 1e-6 / 6.4;
        let dt = 1e-3 / 2400.0;
        let grid = Grid::new(640, 64, h, false);
        let mut mob = StepMobility::new(&grid, 1000.0, 1.2e-3, dt);
        let shape = Shape::ellipse(3.41e-6, 1.2e-6).unwrap();
        let green = GreenMobility::new(
            &grid,
            &mut mob,
            ConstraintCoupling::table_half_width(&grid, &shape),
        );
        let base = body_markers(&shape, h, MarkerLayout::DEFAULT);
        let place = |c: [f64; 2], a: f64| -> Vec<[f64; 2]> {
            let (s, co) = a.sin_cos();
            base.iter()
                .map(|p| [c[0] + co * p[0] - s * p[1], c[1] + s * p[0] + co * p[1]])
                .collect()
        };
        let mut sc = AssemblyScratch::default();
        let mut mat = |nodes: &[[f64; 2]]| {
            let n2 = 2 * nodes.len();
            let mut m = vec![0.0; n2 * n2];
            green.assemble_fast(nodes, KernelKind::Standard4, &mut sc, &mut m);
            DMatrix::from_row_slice(n2, n2, &m)
        };
        let rot = 1.58e3 * dt;
        let dy = 0.67e-3 * dt;
        // The velocity of a unit rotation about `c` at the markers `x`.
        let spin = |x: &[[f64; 2]], c: [f64; 2]| {
            DVector::from_fn(2 * x.len(), |k, _| {
                let p = x[k / 2];
                if k % 2 == 0 {
                    -(p[1] - c[1])
                } else {
                    p[0] - c[0]
                }
            })
        };
        // Every marker's 2-vector of `v` turned by `t`: `R v`.
        let turn = |v: &DVector<f64>, t: f64| {
            let (s, c) = t.sin_cos();
            DVector::from_fn(v.len(), |k, _| {
                let (a, b) = (v[k - k % 2], v[k - k % 2 + 1]);
                if k % 2 == 0 {
                    c * a - s * b
                } else {
                    s * a + c * b
                }
            })
        };
        // `R` as a block-diagonal matrix.
        let turn_matrix = |n2: usize, t: f64| {
            let (s, co) = t.sin_cos();
            DMatrix::from_fn(n2, n2, |i, j| match (i / 2 == j / 2, i % 2, j % 2) {
                (false, _, _) => 0.0,
                (true, 0, 0) | (true, 1, 1) => co,
                (true, 1, 0) => s,
                _ => -s,
            })
        };
        let radius = |e: &DMatrix<f64>| {
            e.complex_eigenvalues()
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max)
        };
        for (y_um, deg) in [
            (5.0, 45.0),
            (5.0, 0.0),
            (3.8, 45.0),
            (3.8, 0.0),
            (3.8, 80.0),
            (3.8, 90.0),
        ] {
            let c = [20.03e-6, y_um * 1e-6];
            let a = deg * std::f64::consts::PI / 180.0;
            let x0 = place(c, a);
            let lu = mat(&x0).lu();
            let m0inv = lu.clone().try_inverse().unwrap();
            let gap = x0
                .iter()
                .map(|p| p[1].min(grid.ly() - p[1]))
                .fold(f64::MAX, f64::min);
            // (label, markers one step on, the turn since `x0`).
            for (what, x1, t) in [
                ("rotated", place(c, a + rot), rot),
                ("moved across", place([c[0], c[1] + dy], a), 0.0),
            ] {
                let m1 = mat(&x1);
                let n2 = m1.nrows();
                let r = spin(&x1, c);
                let lam = lu.solve(&r).unwrap();
                let first = (&m1 * &lam - &r).amax() / r.amax();
                // The same with the factorisation turned with the body:
                // M_1^{-1} ~ R M_0^{-1} R^T.
                let lam_t = turn(&lu.solve(&turn(&r, -t)).unwrap(), t);
                let first_t = (&m1 * &lam_t - &r).amax() / r.amax();
                let e = DMatrix::identity(n2, n2) - &m1 * &m0inv;
                let norm = e.singular_values().max();
                let rho = radius(&e);
                eprintln!(
                    "y {y_um} um, {deg} deg (gap {:.3} um = {:.2} h), {what}: first residual {first:.2e} (turned {first_t:.2e}), |E| {norm:.2e}, rho(E) {rho:.2e}",
                    gap * 1e6,
                    gap / h
                );
            }
            // The turned factorisation at ages 1, 2, 4, 8 steps (rotation
            // and motion across together): first residual and contraction.
            for age in [1.0, 2.0, 4.0, 8.0] {
                let ta = age * rot;
                let xa = place([c[0], c[1] + age * dy], a + ta);
                let ma = mat(&xa);
                let n2 = ma.nrows();
                let ra = spin(&xa, c);
                let la = turn(&lu.solve(&turn(&ra, -ta)).unwrap(), ta);
                let fa = (&ma * &la - &ra).amax() / ra.amax();
                let rm = turn_matrix(n2, ta);
                let et = DMatrix::identity(n2, n2) - &ma * &rm * &m0inv * rm.transpose();
                eprintln!(
                    "    turned, age {age}: first residual {fa:.2e}, rho {:.2e}",
                    radius(&et)
                );
            }
        }
    }
}

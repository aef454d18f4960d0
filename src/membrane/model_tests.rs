//! Tests of `model` (a child module: it sees its private items).
use super::*;
use crate::membrane::rest_shape::rest_shape;

use crate::testutil::Lcg;

/// The s* = 0.481 rest shape, moved off the origin and randomly perturbed
/// by up to 0.1 l0 per coordinate.
fn perturbed(p: &MembraneParams, seed: u64) -> Vec<[f64; 2]> {
    let r = rest_shape(p).unwrap();
    let mut rng = Lcg(seed);
    r.nodes
        .iter()
        .map(|q| {
            [
                q[0] + 3e-6 + 0.1 * p.l0 * rng.sym_amp(1.0),
                q[1] - 1e-6 + 0.1 * p.l0 * rng.sym_amp(1.0),
            ]
        })
        .collect()
}

fn fd_gradient_check(p: &MembraneParams, x: &[[f64; 2]], tol: f64) {
    let mut f = vec![[0.0; 2]; x.len()];
    let e = forces(p, x, &mut f).unwrap();
    assert_eq!(e, energies(p, x).unwrap());
    let h = 1e-6 * p.l0;
    let mut xp = x.to_vec();
    let fmax = f
        .iter()
        .fold(0.0_f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));
    assert!(fmax > 0.0);
    let mut err = 0.0_f64;
    for k in 0..x.len() {
        for d in 0..2 {
            let x0 = xp[k][d];
            xp[k][d] = x0 + h;
            let ep = energies(p, &xp).unwrap().total();
            xp[k][d] = x0 - h;
            let em = energies(p, &xp).unwrap().total();
            xp[k][d] = x0;
            let g = (ep - em) / (2.0 * h);
            err = err.max((f[k][d] + g).abs());
        }
    }
    println!("FD gradient error {:.2e} of |F|", err / fmax);
    assert!(err < tol * fmax, "FD error {err:e} vs |F| {fmax:e}");
}

fn only(p: &MembraneParams, which: usize) -> MembraneParams {
    let mut q = p.clone();
    if which != 0 {
        q.k_l = 0.0;
    }
    if which != 1 {
        q.k_b = 0.0;
    }
    if which != 2 {
        q.k_s = 0.0;
    }
    q
}

#[test]
fn forces_are_minus_the_energy_gradient() {
    let p = MembraneParams::paper(N_PAPER, 0.481, 1.0).unwrap();
    for seed in [1, 2] {
        let x = perturbed(&p, seed);
        // Measured (seeds 1, 2; rounding of E / h dominates): stretching
        // 1.2e-9, 1.3e-9; bending 9.6e-10, 4.9e-10; total 1.2e-9, 1.3e-9
        // of max |F|, tolerance 4e-9 (3x); the area term alone (small
        // forces against a large energy) 4.3e-8, 1.1e-7, tolerance 3e-7.
        for which in 0..3 {
            let tol = if which == 2 { 3e-7 } else { 4e-9 };
            fd_gradient_check(&only(&p, which), &x, tol);
        }
        fd_gradient_check(&p, &x, 4e-9);
    }
}

#[test]
fn forces_have_no_net_force_or_torque() {
    let p = MembraneParams::paper(N_PAPER, 0.481, 10.0).unwrap();
    let x = perturbed(&p, 3);
    let mut f = vec![[0.0; 2]; x.len()];
    for which in 0..4 {
        let q = if which < 3 {
            only(&p, which)
        } else {
            p.clone()
        };
        forces(&q, &x, &mut f).unwrap();
        let c = crate::membrane::geometry::centroid(&x);
        let (mut sx, mut sy, mut tq, mut fs, mut ts) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (q, v) in x.iter().zip(&f) {
            sx += v[0];
            sy += v[1];
            let (dx, dy) = (q[0] - c[0], q[1] - c[1]);
            tq += dx * v[1] - dy * v[0];
            fs += v[0].abs() + v[1].abs();
            ts += dx.hypot(dy) * v[0].hypot(v[1]);
        }
        eprintln!(
            "{which}: net force {:e}, torque {:e}",
            sx.abs().max(sy.abs()) / fs,
            tq.abs() / ts
        );
        // Rounding: measured <= 5.0e-17 (force) and 5.8e-17 (torque) of the
        // sums of magnitudes. Bound 1e-15: each element's forces cancel in
        // arithmetic; what is left is the rounding of the N-term sums, with
        // room for other FMA paths; a missing or misplaced term gives O(1e-2).
        assert!(sx.abs() < 1e-15 * fs && sy.abs() < 1e-15 * fs, "{which}");
        assert!(tq.abs() < 1e-15 * ts, "{which}: {tq:e} vs {ts:e}");
        // The torque about the origin vanishes too (net force is zero).
        let t0: f64 = x
            .iter()
            .zip(&f)
            .map(|(q, v)| q[0] * v[1] - q[1] * v[0])
            .sum();
        let t0s: f64 = x
            .iter()
            .zip(&f)
            .map(|(q, v)| q[0].hypot(q[1]) * v[0].hypot(v[1]))
            .sum();
        eprintln!("{which}: torque about the origin {:e}", t0.abs() / t0s);
        // Rounding: measured <= 6.7e-17; bound 1e-15 as above.
        assert!(t0.abs() < 1e-15 * t0s);
    }
}

/// The stiffness of the perturbed s* = 0.481 shape (1 k_b), with its
/// largest entry.
fn stiffness_of(p: &MembraneParams, x: &[[f64; 2]]) -> (Vec<f64>, f64) {
    let n2 = 2 * x.len();
    let mut k = vec![0.0; n2 * n2];
    stiffness(p, x, &mut k).unwrap();
    let kmax = k.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    (k, kmax)
}

fn mat_vec(k: &[f64], v: &[f64]) -> Vec<f64> {
    let n2 = v.len();
    (0..n2)
        .map(|r| (0..n2).map(|c| k[r * n2 + c] * v[c]).sum())
        .collect()
}

fn max_abs_vec(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, a| m.max(a.abs()))
}

/// `stiffness` is itself a central difference of `forces`, so comparing
/// it with force differences checks little. These checks are independent
/// of how K is computed: the three rigid modes of an energy invariant
/// under translation and rotation, and K's symmetry.
///
/// Translations: `F(X + t e) = F(X)`, so `K e_x = K e_y = 0`.
/// Rotation about any point c: `F(c + R_t (X - c)) = R_t F(X)`;
/// differentiating at t = 0 gives `K r = J F` with `r_k = J (X_k - c)` and
/// J the 90-degree rotation `J (x, y) = (-y, x)`.
#[test]
fn stiffness_has_the_rigid_modes_of_an_invariant_energy() {
    let p = MembraneParams::paper(N_PAPER, 0.481, 1.0).unwrap();
    for seed in [4, 5] {
        let x = perturbed(&p, seed);
        let n = x.len();
        let (k, kmax) = stiffness_of(&p, &x);
        let mut f = vec![[0.0; 2]; n];
        forces(&p, &x, &mut f).unwrap();
        let fmax = f
            .iter()
            .fold(0.0_f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));
        // Translations: each entry of K e is a sum of N entries of K, so
        // compare with kmax (the rows' scale).
        for d in 0..2 {
            let e: Vec<f64> = (0..2 * n).map(|c| (c % 2 == d) as u8 as f64).collect();
            let ke = max_abs_vec(&mat_vec(&k, &e));
            println!("seed {seed}: |K e_{d}| / kmax = {:.2e}", ke / kmax);
            // Measured 2.4e-11 .. 9.5e-11 (seeds 4, 5); tolerance 2.6x.
            assert!(ke < 2.5e-10 * kmax, "|K e_{d}| = {ke:e} vs kmax {kmax:e}");
        }
        // Rotation about an arbitrary point (not the centroid).
        let c = [1.3e-6, -0.4e-6];
        let r: Vec<f64> = x
            .iter()
            .flat_map(|q| [-(q[1] - c[1]), q[0] - c[0]])
            .collect();
        let jf: Vec<f64> = f.iter().flat_map(|v| [-v[1], v[0]]).collect();
        let kr = mat_vec(&k, &r);
        let err = kr
            .iter()
            .zip(&jf)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        let rmax = max_abs_vec(&r);
        println!(
            "seed {seed}: |K r - J F| = {err:.2e} N/m, / |F| = {:.2e}, / (kmax |r|) = {:.2e}",
            err / fmax,
            err / (kmax * rmax)
        );
        // Measured |K r - J F| / |F|: 3.1e-9, 3.6e-9 (seeds 5, 4; i.e.
        // 2.2e-11, 2.6e-11 of kmax |r|); tolerance 2.8x.
        assert!(err < 1e-8 * fmax, "K r vs J F: {err:e} (|F| {fmax:e})");
        // The identity is not trivially satisfied: J F is not small.
        assert!(fmax > 1e3 * err);
    }
}

/// K is minus the Hessian of the energy, hence symmetric; its FD
/// construction does not impose that, so the asymmetry measures its error.
#[test]
fn stiffness_is_symmetric() {
    let p = MembraneParams::paper(N_PAPER, 0.481, 1.0).unwrap();
    for seed in [4, 5] {
        let x = perturbed(&p, seed);
        let n2 = 2 * x.len();
        let (k, kmax) = stiffness_of(&p, &x);
        let mut asym = 0.0_f64;
        for r in 0..n2 {
            for c in 0..r {
                asym = asym.max((k[r * n2 + c] - k[c * n2 + r]).abs());
            }
        }
        println!("seed {seed}: max |K - K^T| / kmax = {:.2e}", asym / kmax);
        // Measured 1.18e-10, 1.30e-10 (seeds 5, 4); tolerance 2.3x.
        assert!(asym < 3e-10 * kmax, "asymmetry {asym:e} vs {kmax:e}");
    }
}

/// Directional second derivative against the energy alone (no force
/// code): `e^T K e = -d^2/dt^2 E(X + t e)`, by central second differences
/// of [`energies`] at `t = 4h, 2h, h` (h = 1e-3 l0), for random directions
/// e, for each term of the energy and for the total. The differences
/// converge at second order (error ratio 4 per halving, asserted where
/// the truncation error is well above rounding), and the Richardson
/// extrapolation `(4 D(h) - D(2h)) / 3` agrees with `e^T K e` closely.
#[test]
fn stiffness_matches_second_differences_of_the_energy() {
    let p = MembraneParams::paper(N_PAPER, 0.481, 1.0).unwrap();
    let x = perturbed(&p, 6);
    let n = x.len();
    let mut rng = Lcg(2024);
    let mut worst = [0.0_f64; 2];
    for which in 0..4 {
        let q = if which < 3 {
            only(&p, which)
        } else {
            p.clone()
        };
        let (k, _) = stiffness_of(&q, &x);
        for _ in 0..3 {
            let e: Vec<f64> = (0..2 * n).map(|_| rng.sym_amp(1.0)).collect();
            let eke: f64 = mat_vec(&k, &e).iter().zip(&e).map(|(a, b)| a * b).sum();
            let energy = |t: f64| -> f64 {
                let y: Vec<[f64; 2]> = x
                    .iter()
                    .enumerate()
                    .map(|(i, v)| [v[0] + t * e[2 * i], v[1] + t * e[2 * i + 1]])
                    .collect();
                energies(&q, &y).unwrap().total()
            };
            let e0 = energy(0.0);
            let h = 1e-3 * p.l0;
            // -D(t): minus the second difference, which estimates e^T K e.
            let md = |t: f64| -(energy(t) - 2.0 * e0 + energy(-t)) / (t * t);
            let (d4, d2, d1) = (md(4.0 * h), md(2.0 * h), md(h));
            let err = [d4, d2, d1].map(|d| (d - eke).abs() / eke.abs());
            let rich = ((4.0 * d1 - d2) / 3.0 - eke).abs() / eke.abs();
            println!(
                "term {which}: e^T K e = {eke:.6e}; rel errors at 4h, 2h, h: {:.2e} {:.2e} {:.2e}, \
                 ratios {:.3} {:.3}; Richardson {rich:.2e}",
                err[0],
                err[1],
                err[2],
                err[0] / err[1],
                err[1] / err[2]
            );
            if which != 2 {
                // Stretching, bending and the total: a clean h^2 error
                // (measured 1.5e-7 .. 1.1e-6 at h, ratios 3.998 .. 4.001,
                // |ratio - 4| <= 0.002); tolerance |ratio - 4| < 0.005.
                for r in [err[0] / err[1], err[1] / err[2]] {
                    assert!((r - 4.0).abs() < 5e-3, "term {which}: ratio {r}");
                }
                // Measured Richardson error 4.6e-11 .. 1.02e-10; tolerance 2.9x.
                assert!(rich < 3e-10, "term {which}: Richardson {rich:e}");
            } else {
                // The area term is a quartic in X whose fourth derivative
                // along e can nearly vanish (one direction here: errors
                // 6.5e-9, 1.1e-9, 4.1e-9, i.e. rounding, no ratio), so
                // only the agreement is asserted: measured 6.1e-10 ..
                // 5.05e-9 (rounding of E / h^2); tolerance 3x.
                assert!(rich < 1.5e-8, "area term: Richardson {rich:e}");
            }
            worst[usize::from(which == 2)] = worst[usize::from(which == 2)].max(rich);
        }
    }
    println!(
        "worst Richardson error: {:.2e} (stretch, bending, total), {:.2e} (area)",
        worst[0], worst[1]
    );
}

/// The capillary number against MODEL.md's formula evaluated here from
/// the spec's numbers (not the code's constants): `Ca = mu G_r R0^3 / B`,
/// `B = k_b l0 / 4`, `l0 = 2 pi R0 / N`, and against the values the
/// paper's source lists for 0.1, 1, 10, 100 k_b.
#[test]
fn capillary_number_of_the_paper() {
    use std::f64::consts::PI;
    // The spec's numbers (MODEL.md section 1).
    let (mu, g_r, r0, k_b, n) = (1.2e-3, 3.0e4, 2.8e-6, 5e-10, 76.0);
    assert_eq!((R0_PAPER, K_B_PAPER, N_PAPER), (r0, k_b, 76));
    let listed = [(0.1, 268.53), (1.0, 26.853), (10.0, 2.685), (100.0, 0.268)];
    for (m, paper) in listed {
        let p = MembraneParams::paper(N_PAPER, 0.481, m).unwrap();
        let l0 = 2.0 * PI * r0 / n;
        let b = m * k_b * l0 / 4.0;
        let want = mu * g_r * r0 * r0 * r0 / b;
        let ca = capillary_number(mu, g_r, R0_PAPER, p.bending_rigidity());
        let rel = (ca - want).abs() / want;
        let dev = ca / paper - 1.0;
        println!(
            "{m} k_b: Ca = {ca:.5} (formula {want:.5}, rel {rel:.1e}), paper {paper}: {:+.2} %",
            100.0 * dev
        );
        // The same formula by another order of operations: measured 0
        // (bit-exact); bound 5e-14, a few hundred ulp.
        assert!(rel < 5e-14, "{m} k_b: Ca {ca} vs formula {want}");
        // Measured +1.71 % (0.1, 1, 10 k_b) and +1.91 % (100 k_b: the
        // listed 0.268 is 0.2685 truncated); the spec allows the
        // N = 76 discretisation's 1.7 %; tolerance 2 %.
        assert!(dev.abs() < 0.02, "{m} k_b: Ca {ca} vs paper {paper}");
    }
}

#[test]
fn bad_inputs_are_errors() {
    assert!(MembraneParams::paper(2, 0.5, 1.0).is_err());
    assert!(MembraneParams::paper(76, 1.2, 1.0).is_err());
    assert!(MembraneParams::paper(76, 0.0, 1.0).is_err());
    assert!(MembraneParams::paper(76, 0.5, -1.0).is_err());
    assert!(MembraneParams::new(f64::NAN, 76, 0.5, 1.0, 1.0, 1.0).is_err());
    let p = MembraneParams::paper(4, 0.5, 1.0).unwrap();
    let sq = [[0.0, 0.0], [1e-6, 0.0], [1e-6, 1e-6], [0.0, 1e-6]];
    let mut f = [[0.0; 2]; 4];
    assert!(forces(&p, &sq, &mut f).is_ok());
    assert!(matches!(
        forces(&p, &sq[..3], &mut f[..3]),
        Err(MembraneError::LengthMismatch { .. })
    ));
    assert!(matches!(
        forces(&p, &sq, &mut f[..3]),
        Err(MembraneError::LengthMismatch { .. })
    ));
    let dup = [[0.0, 0.0], [0.0, 0.0], [1e-6, 1e-6], [0.0, 1e-6]];
    assert!(matches!(
        forces(&p, &dup, &mut f),
        Err(MembraneError::Degenerate { .. })
    ));
    assert!(energies(&p, &dup).is_err());
    let fold = [[0.0, 0.0], [1e-6, 0.0], [0.5e-6, 0.0], [0.0, 1e-6]];
    assert!(forces(&p, &fold, &mut f).is_err());
    let nan = [[0.0, 0.0], [f64::NAN, 0.0], [1e-6, 1e-6], [0.0, 1e-6]];
    assert!(forces(&p, &nan, &mut f).is_err());
    let mut k = vec![0.0; 10];
    assert!(stiffness(&p, &sq, &mut k).is_err());
}

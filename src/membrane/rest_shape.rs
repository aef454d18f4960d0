//! Resting shape of the deflated cell: the local minimum of
//! `E_l + E_b + G_s` reached from the circle of radius R0.
//!
//! Method: start from the regular N-gon on the circle of radius R0 (node 0 at
//! angle 0, counter-clockwise) with a small mode-2 perturbation
//! `r = R0 (1 + eps cos 2 phi)` that breaks the circular symmetry (the
//! buckling then elongates the cell along x), and minimise the energy by a Levenberg–Marquardt damped
//! Newton iteration: solve `(H + lambda d I) dX = F` by Cholesky, with `H = -K`
//! the Hessian from [`super::model::stiffness`] and `d` its largest diagonal
//! entry; accept a step only if it lowers the energy (or, at the rounding
//! floor of the energy, lowers the largest force), otherwise raise `lambda`.
//! With large `lambda` the step is a short gradient-flow step, so the
//! iteration follows the descent path from the circle into its basin; near
//! the minimum `lambda -> 1e-12` and convergence is quadratic. This avoids
//! the stiffness ratio (area/stretch penalty vs bending, ~1e6) that makes
//! plain gradient flow slow. The result is rotated so that its long axis lies
//! along x and centred (area centroid) at the origin.
//!
//! Sliding the nodes tangentially along the outline is a near-zero-energy
//! mode of the uniform spring ring, so the symmetric node placement of the
//! start is not kept: rounding-level differences (seed amplitude, build)
//! move the nodes along the same outline. The energy is then the same to
//! ~1e-7 relative, but the node-based extents (`long_axis`, `short_axis`)
//! vary by ~0.05-0.2 % depending on whether a node sits on the rim tip.

use super::MembraneError;
use super::geometry;
use super::model::{Energies, MembraneParams, energies, forces, stiffness};
use crate::linalg::{cholesky, cholesky_solve};

/// Options of the rest-shape minimiser.
#[derive(Debug, Clone, PartialEq)]
pub struct RestShapeOptions {
    /// Amplitude `eps` of the mode-2 seed `r = R0 (1 + eps cos 2 phi)` (dimensionless).
    pub perturbation: f64,
    /// Convergence when the largest node force is below `force_tol` (N/m);
    /// `None`: `1e-9 k_b / l0` (or `1e-9 k_l / l0` when `k_b = 0`).
    pub force_tol: Option<f64>,
    /// Maximum number of Newton iterations.
    pub max_iter: usize,
}

impl Default for RestShapeOptions {
    fn default() -> Self {
        Self {
            perturbation: 1e-3,
            force_tol: None,
            max_iter: 500,
        }
    }
}

/// The resting shape and its measures.
#[derive(Debug, Clone, PartialEq)]
pub struct RestShape {
    /// Node positions (m), CCW, centred at the origin, long axis along x.
    pub nodes: Vec<[f64; 2]>,
    /// Long axis length (m), extent along x.
    pub long_axis: f64,
    /// Short axis length (m), extent along y.
    pub short_axis: f64,
    /// Enclosed area (m^2).
    pub area: f64,
    /// Perimeter (m).
    pub perimeter: f64,
    /// Whether the outline is concave (biconcave dimples).
    pub biconcave: bool,
    /// Energies at the minimum (J/m).
    pub energies: Energies,
    /// Newton iterations used.
    pub iterations: usize,
    /// Largest node force at the end (N/m).
    pub grad_norm: f64,
}

/// [`rest_shape_with`] with default options.
pub fn rest_shape(p: &MembraneParams) -> Result<RestShape, MembraneError> {
    rest_shape_with(p, &RestShapeOptions::default())
}

fn max_abs(f: &[[f64; 2]]) -> f64 {
    f.iter()
        .fold(0.0_f64, |m, v| m.max(v[0].abs()).max(v[1].abs()))
}

/// The seeded circle: `n` nodes at `r = r0 (1 + eps cos 2 phi)`, node 0 at phi = 0, CCW.
pub fn seeded_circle(r0: f64, n: usize, eps: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            let r = r0 * (1.0 + eps * (2.0 * t).cos());
            [r * t.cos(), r * t.sin()]
        })
        .collect()
}

/// The resting shape for `p` (deflation of the circle of radius `p.r0` with
/// `p.n` nodes to area `p.area_target`), see the module docs.
pub fn rest_shape_with(
    p: &MembraneParams,
    opt: &RestShapeOptions,
) -> Result<RestShape, MembraneError> {
    if !(opt.perturbation.is_finite() && opt.perturbation.abs() < 0.5) {
        return Err(MembraneError::InvalidParameter {
            name: "perturbation",
            value: opt.perturbation,
            why: "must be finite with |eps| < 0.5",
        });
    }
    let tol = match opt.force_tol {
        Some(t) if t.is_finite() && t > 0.0 => t,
        Some(t) => {
            return Err(MembraneError::InvalidParameter {
                name: "force_tol",
                value: t,
                why: "must be finite and > 0",
            });
        }
        None => 1e-9 * if p.k_b > 0.0 { p.k_b } else { p.k_l } / p.l0,
    };
    relax_with(
        p,
        seeded_circle(p.r0, p.n, opt.perturbation),
        tol,
        opt.max_iter,
    )
}

/// Minimise the energy from the polygon `x0` (m, `p.n` nodes) by the damped
/// Newton iteration of the module docs until the largest node force is below
/// `force_tol` (N/m), and return the result rotated (long axis along x) and
/// centred at the origin.
pub fn relax_with(
    p: &MembraneParams,
    x0: Vec<[f64; 2]>,
    force_tol: f64,
    max_iter: usize,
) -> Result<RestShape, MembraneError> {
    let tol = force_tol;
    let n = p.n;
    let n2 = 2 * n;
    let mut x = x0;
    let mut xt = x.clone();
    let mut f = vec![[0.0; 2]; n];
    let mut ft = vec![[0.0; 2]; n];
    let mut k = vec![0.0; n2 * n2];
    let mut a = vec![0.0; n2 * n2];
    let mut dx = vec![0.0; n2];

    let mut e = forces(p, &x, &mut f)?.total();
    let mut g = max_abs(&f);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while g > tol {
        if iterations >= max_iter {
            return Err(MembraneError::NoConvergence {
                iterations,
                grad_norm: g,
            });
        }
        iterations += 1;
        stiffness(p, &x, &mut k)?;
        let d = (0..n2).fold(0.0_f64, |m, i| m.max(-k[i * n2 + i]));
        let mut accepted = false;
        while !accepted {
            if lambda > 1e12 {
                return Err(MembraneError::NoConvergence {
                    iterations,
                    grad_norm: g,
                });
            }
            // A = H + lambda d I, symmetrised (H = -K).
            for r in 0..n2 {
                for c in 0..n2 {
                    a[r * n2 + c] = -0.5 * (k[r * n2 + c] + k[c * n2 + r]);
                }
                a[r * n2 + r] += lambda * d;
            }
            if !cholesky(&mut a, n2) {
                lambda *= 10.0;
                continue;
            }
            for (i, v) in dx.iter_mut().enumerate() {
                *v = f[i / 2][i % 2];
            }
            cholesky_solve(&a, n2, &mut dx);
            for (i, q) in xt.iter_mut().enumerate() {
                *q = [x[i][0] + dx[2 * i], x[i][1] + dx[2 * i + 1]];
            }
            match forces(p, &xt, &mut ft) {
                Ok(et) => {
                    let et = et.total();
                    let gt = max_abs(&ft);
                    let floor = 1e-13 * e.abs();
                    if et < e - floor || (et <= e + floor && gt < g) {
                        accepted = true;
                        std::mem::swap(&mut x, &mut xt);
                        std::mem::swap(&mut f, &mut ft);
                        e = et;
                        g = gt;
                        lambda = (lambda * 0.2).max(1e-12);
                    } else {
                        lambda *= 10.0;
                    }
                }
                Err(_) => lambda *= 10.0,
            }
        }
    }
    let angle = geometry::inclination_deg(&x).to_radians();
    let nodes = geometry::place(&x, [0.0, 0.0], -angle);
    let en = energies(p, &nodes)?;
    let (long_axis, short_axis) = geometry::axis_lengths(&nodes);
    Ok(RestShape {
        long_axis,
        short_axis,
        area: geometry::area(&nodes),
        perimeter: geometry::perimeter(&nodes),
        biconcave: geometry::is_concave(&nodes),
        energies: en,
        iterations,
        grad_norm: g,
        nodes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Rest shape for s* = `s` (N = 76, 1 k_b), checked against the paper's
    /// long axis `long_um` (um) to the relative tolerance `long_tol`.
    fn check(s: f64, long_um: f64, long_tol: f64, biconcave: bool) -> RestShape {
        let p = MembraneParams::paper(76, s, 1.0).unwrap();
        let r = rest_shape(&p).unwrap();
        let long_dev = r.long_axis / (long_um * 1e-6) - 1.0;
        let area_dev = r.area / p.area_target - 1.0;
        let perim_dev = r.perimeter / (2.0 * PI * p.r0) - 1.0;
        println!(
            "s* = {s}: long {:.5} um ({:+.4} % from the paper's {long_um}), short {:.5} um, \
             area/s_e - 1 = {area_dev:.2e}, perimeter/(2 pi R0) - 1 = {perim_dev:.2e}, \
             biconcave {}, {} iterations, |F| {:.1e} N/m",
            r.long_axis * 1e6,
            100.0 * long_dev,
            r.short_axis * 1e6,
            r.biconcave,
            r.iterations,
            r.grad_norm,
        );
        assert!(long_dev.abs() < long_tol, "long axis {:e}", r.long_axis);
        assert_eq!(r.biconcave, biconcave);
        // The area penalty leaves the area above s_e by the balance of the
        // penalty pressure against the membrane's tension (measured
        // +6.8e-6 at 0.481, +9.35e-6 at 0.9); tolerance 3e-5 (3.2x).
        assert!(
            area_dev > 0.0 && area_dev < 3e-5,
            "area/s_e - 1 = {area_dev:e}"
        );
        // The springs are nearly unstretched: perimeter ~ N l0 = 2 pi R0
        // (measured -3.58e-5 at 0.481, -4.92e-5 at 0.9); tolerance 1.5e-4 (3x).
        assert!(
            perim_dev.abs() < 1.5e-4,
            "perimeter/(2 pi R0) - 1 = {perim_dev:e}"
        );
        assert!(r.grad_norm <= 1e-9 * p.k_b / p.l0);
        assert!(r.long_axis > r.short_axis);
        let c = geometry::centroid(&r.nodes);
        assert!(c[0].abs() < 1e-15 && c[1].abs() < 1e-15);
        assert!(geometry::inclination_deg(&r.nodes).abs() < 1e-6);
        assert!(geometry::area(&r.nodes) > 0.0);
        r
    }

    #[test]
    fn biconcave_rest_shape_at_0_481() {
        // Measured +0.038 % (7.65292 um vs the paper's 7.65 um); tolerance 0.1 % (2.6x).
        check(0.481, 7.65, 1e-3, true);
    }

    #[test]
    fn elliptic_rest_shape_at_0_9() {
        // Measured +0.028 % (6.82694 um vs the paper's 6.825 um); tolerance 0.08 % (2.8x).
        let r = check(0.9, 6.825, 8e-4, false);
        // Regression value, not from the paper (which gives no short axis):
        // this code's 3.9487 um (measured 3.94865 um, -1.2e-5 relative, and
        // 1.3e-5 is the rounding of the 5 digits); tolerance 4e-5.
        let dev = r.short_axis / 3.9487e-6 - 1.0;
        println!(
            "short axis {:.5} um ({:+.4} % from 3.9487)",
            r.short_axis * 1e6,
            100.0 * dev
        );
        assert!(dev.abs() < 4e-5, "short axis {:e}", r.short_axis);
    }

    #[test]
    fn seed_only_moves_nodes_along_the_contour() {
        // Different seeds reach the same energy (the nodes may sit at other
        // places along the same outline: tangential sliding is a near-zero mode).
        let p = MembraneParams::paper(76, 0.481, 1.0).unwrap();
        let a = rest_shape(&p).unwrap();
        let opt = RestShapeOptions {
            perturbation: 1e-2,
            ..Default::default()
        };
        let b = rest_shape_with(&p, &opt).unwrap();
        let (ea, eb) = (a.energies.total(), b.energies.total());
        println!(
            "seed 1e-3 vs 1e-2: energies rel {:.2e}, long axes {:.5} {:.5} um (rel {:.2e})",
            (ea - eb).abs() / ea,
            a.long_axis * 1e6,
            b.long_axis * 1e6,
            (a.long_axis - b.long_axis).abs() / a.long_axis
        );
        // Measured 4.2e-16: the same minimum. Tolerance: the rounding bound
        // of a sum of 76 terms, N eps ~ 8e-15, rounded up to 1e-14.
        assert!((ea - eb).abs() < 1e-14 * ea, "{ea:e} {eb:e}");
        // Measured 7.9e-6 (the nodes slide along the outline); tolerance 2.5e-5 (3.2x).
        assert!((a.long_axis - b.long_axis).abs() < 2.5e-5 * a.long_axis);
        assert!(
            rest_shape_with(
                &p,
                &RestShapeOptions {
                    perturbation: f64::NAN,
                    ..Default::default()
                }
            )
            .is_err()
        );
    }
}

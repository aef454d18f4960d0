//! Tests of `shape` (a child module: it sees its private items).
use super::*;

fn fine_ellipse_polygon(a: f64, b: f64, n: usize) -> Shape {
    Shape::polygon(
        (0..n)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / n as f64;
                [a * t.cos() + 0.3, b * t.sin() - 0.2]
            })
            .collect(),
    )
    .expect("valid polygon")
}

#[test]
fn constructors_reject_bad_sizes() {
    assert!(matches!(
        Shape::disk(0.0),
        Err(RigidError::NotPositive { .. })
    ));
    assert!(matches!(
        Shape::disk(f64::NAN),
        Err(RigidError::NotPositive { .. })
    ));
    assert!(matches!(
        Shape::ellipse(1.0, 2.0),
        Err(RigidError::EllipseNotLongAlongX { .. })
    ));
    assert!(matches!(
        Shape::ellipse(1.0, -2.0),
        Err(RigidError::NotPositive {
            what: "ellipse semi-axis b",
            ..
        })
    ));
    assert!(matches!(
        Shape::polygon(vec![[0.0, 0.0], [1.0, 0.0]]),
        Err(RigidError::PolygonTooFewPoints(2))
    ));
    assert!(matches!(
        Shape::polygon(vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]),
        Err(RigidError::PolygonDegenerate(_))
    ));
    assert!(matches!(
        Shape::polygon(vec![[0.0, 0.0], [3.0, 2.0], [3.0, 0.0], [0.0, 1.0]]),
        Err(RigidError::PolygonSelfIntersecting(..))
    ));
    assert!(matches!(
        Shape::cell_rest_standin(2.0, 4.0),
        Err(RigidError::StandinTooRound { .. })
    ));
    let e = Shape::disk(-1.0).unwrap_err().to_string();
    assert!(e.contains("disk radius"), "{e}");
}

#[test]
fn polygon_is_recentred_and_counter_clockwise() {
    let s = Shape::polygon(vec![[1.0, 1.0], [1.0, 3.0], [5.0, 3.0], [5.0, 1.0]]).unwrap();
    let c = s.centroid();
    eprintln!(
        "centroid {c:?}, area {:e}, J {:e}, distances {:e} {:e} {:e}",
        s.area() - 8.0,
        s.polar_moment() - 8.0 * (16.0 + 4.0) / 12.0,
        s.signed_distance([0.0, 0.0]) + 1.0,
        s.signed_distance([3.0, 0.0]) - 1.0,
        s.signed_distance([3.0, 2.0]) - 2f64.sqrt()
    );
    assert!(c[0].abs() < 1e-15 && c[1].abs() < 1e-15);
    assert!((s.area() - 8.0).abs() < 1e-14);
    // Rectangle 4 x 2: J = A (w^2 + h^2) / 12.
    assert!((s.polar_moment() - 8.0 * (16.0 + 4.0) / 12.0).abs() < 1e-13);
    assert_eq!(s.long_axis(), 4.0);
    assert!((s.signed_distance([0.0, 0.0]) + 1.0).abs() < 1e-15);
    assert!((s.signed_distance([3.0, 0.0]) - 1.0).abs() < 1e-15);
    assert!((s.signed_distance([3.0, 2.0]) - 2f64.sqrt()).abs() < 1e-15);
}

#[test]
fn areas_and_moments_match_exact_formulas() {
    let (a, b) = (3.5e-6, 1.2e-6);
    let e = Shape::ellipse(a, b).unwrap();
    let ea = (e.area() - PI * a * b).abs() / e.area();
    assert!(ea < 1e-15, "{ea:e}");
    let poly = fine_ellipse_polygon(a, b, 4000);
    let rel_a = (poly.area() - PI * a * b).abs() / (PI * a * b);
    let j = PI * a * b * (a * a + b * b) / 4.0;
    let rel_j = (poly.polar_moment() - j).abs() / j;
    // Inscribed 4000-gon: relative error ~ (2 pi / n)^2 / 6 ~ 4e-7.
    eprintln!("4000-gon area {rel_a:e}, polar moment {rel_j:e}");
    assert!(rel_a < 1e-6 && rel_j < 2e-6, "{rel_a} {rel_j}");
    assert!((poly.long_axis() - 2.0 * a).abs() < 1e-12);
    let c = poly.centroid();
    assert!(c[0].abs() < 1e-18 && c[1].abs() < 1e-18);
    let d = Shape::disk(2.0).unwrap();
    let ed = (d.polar_moment() - 0.5 * PI * 16.0).abs();
    assert!(ed < 1e-13, "{ed:e}");
    let s = Shape::cell_rest_standin(7e-6, 2.0e-11).unwrap();
    let (es, el) = ((s.area() - 2.0e-11).abs(), (s.long_axis() - 7e-6).abs());
    eprintln!("ellipse area {ea:e}; disk moment {ed:e}; stand-in area {es:e} m^2, axis {el:e} m");
    assert!(es < 1e-24 && el < 1e-20, "{es:e} {el:e}");
}

#[test]
fn ellipse_distance_agrees_with_fine_polygon() {
    let (a, b) = (3.5, 1.2);
    let e = Shape::ellipse(a, b).unwrap();
    let n = 20000;
    let poly = Shape::polygon(
        (0..n)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / n as f64;
                [a * t.cos(), b * t.sin()]
            })
            .collect(),
    )
    .unwrap();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut worst = 0.0_f64;
    for _ in 0..2000 {
        let p = [(rnd() - 0.5) * 10.0, (rnd() - 0.5) * 6.0];
        let de = e.signed_distance(p);
        let dp = poly.signed_distance(p);
        worst = worst.max((de - dp).abs());
    }
    // The inscribed polygon's sagitta is a (2 pi / n)^2 / 8 ~ 4e-8.
    eprintln!("ellipse vs polygon distance: worst {worst:e}");
    assert!(worst < 1e-7, "worst {worst}");
    // Special points: axes and centre.
    assert!((e.signed_distance([0.0, 0.0]) + b).abs() < 1e-15);
    assert!((e.signed_distance([5.0, 0.0]) - 1.5).abs() < 1e-15);
    assert!((e.signed_distance([0.0, -2.0]) - 0.8).abs() < 1e-15);
    // On the boundary.
    let t: f64 = 0.7;
    eprintln!(
        "special points {:e} {:e} {:e}, on the boundary {:e}",
        e.signed_distance([0.0, 0.0]) + b,
        e.signed_distance([5.0, 0.0]) - 1.5,
        e.signed_distance([0.0, -2.0]) - 0.8,
        e.signed_distance([a * t.cos(), b * t.sin()])
    );
    assert!(e.signed_distance([a * t.cos(), b * t.sin()]).abs() < 1e-14);
}

#[test]
fn support_and_outline() {
    let e = Shape::ellipse(2.0, 1.0).unwrap();
    assert!((e.support([0.0, -1.0]) - 1.0).abs() < 1e-15);
    let dir = [0.6, 0.8];
    let sp = e.support_point(dir);
    eprintln!(
        "support {:e}, support point {:e}, on the outline {:e}",
        e.support([0.0, -1.0]) - 1.0,
        sp[0] * dir[0] + sp[1] * dir[1] - e.support(dir),
        e.signed_distance(sp)
    );
    assert!((sp[0] * dir[0] + sp[1] * dir[1] - e.support(dir)).abs() < 1e-14);
    assert!(e.signed_distance(sp).abs() < 1e-14);
    let o = e.outline(64);
    assert_eq!(o.len(), 64);
    let poly = Shape::polygon(vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]).unwrap();
    let o = poly.outline(12);
    assert_eq!(o.len(), 12);
    for p in o {
        assert!(poly.signed_distance(p).abs() < 1e-14);
    }
}

/// The lattice bounds contain the exact signed distance everywhere on
/// and beyond the lattice's reach (random points, three shapes).
#[test]
fn distance_bounds_contain_the_distance() {
    let shapes = [
        Shape::cell_rest_standin(7e-6, 2.0e-11).unwrap(),
        Shape::ellipse(3e-6, 1e-6).unwrap(),
        Shape::disk(1.5e-6).unwrap(),
    ];
    let mut rng = crate::testutil::Lcg(7);
    for shape in &shapes {
        let b = DistanceBounds::new(shape, 4e-8, 3e-7);
        assert!(b.matches(shape, 4e-8) && !b.matches(shape, 5e-8));
        let r = shape.bounding_radius() + 6e-7;
        let mut inside = 0;
        let mut widest = 0.0_f64;
        for _ in 0..4000 {
            let p = [rng.sym_amp(r), rng.sym_amp(r)];
            let d = shape.signed_distance(p);
            match b.bounds(p) {
                Some((lo, hi)) => {
                    assert!(lo <= d && d <= hi, "{d:e} not in [{lo:e}, {hi:e}]");
                    widest = widest.max(hi - lo);
                    assert!(hi - lo < 2.0 * 4e-8, "bounds too wide: {:e}", hi - lo);
                    inside += 1;
                }
                None => {
                    assert!(p[0].abs().max(p[1].abs()) > shape.bounding_radius() + 3e-7 - 4e-8)
                }
            }
        }
        eprintln!("widest bounds {widest:e} m, {inside} of 4000 inside");
        assert!(inside > 2000);
    }
}

/// The `cell-rest` particle shapes as `simulation::particle_shape` builds
/// them: the membrane's resting shape (N = 76, 1 k_b) made a polygon.
fn cell_rest_polygon(s: f64) -> (Shape, Vec<[f64; 2]>) {
    use crate::membrane::model::{MembraneParams, N_PAPER};
    let params = MembraneParams::paper(N_PAPER, s, 1.0).unwrap();
    let rest = crate::membrane::rest_shape::rest_shape(&params).unwrap();
    let shape = Shape::polygon(rest.nodes.clone()).unwrap();
    (shape, rest.nodes)
}

fn points_of(shape: &Shape) -> &[[f64; 2]] {
    match shape {
        Shape::Polygon { points } => points,
        _ => unreachable!("a polygon"),
    }
}

/// Brute-force signed distance to a closed polygon, written independently
/// of `polygon_signed_distance`: the smallest distance to every edge
/// (projection clamped to the segment), negative where the winding
/// number (sum of the signed angles subtended by the edges) is nonzero.
fn brute_signed_distance(pts: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let n = pts.len();
    let mut d = f64::INFINITY;
    let mut winding = 0.0;
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let t = (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / (e[0] * e[0] + e[1] * e[1]))
            .clamp(0.0, 1.0);
        let q = [a[0] + t * e[0], a[1] + t * e[1]];
        d = d.min((p[0] - q[0]).hypot(p[1] - q[1]));
        let (u, v) = ([a[0] - p[0], a[1] - p[1]], [b[0] - p[0], b[1] - p[1]]);
        winding += (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1]);
    }
    // winding / (2 pi) is 0 outside and 1 inside a CCW simple polygon.
    if winding.abs() > PI { -d } else { d }
}

/// The biconcave (s* = 0.481, non-convex) and elliptic (0.9) resting
/// shapes: signed distance against brute force at random points and at
/// lattice points near the boundary.
#[test]
fn cell_rest_polygon_distance_matches_brute_force() {
    for s in [0.481, 0.9] {
        let (shape, _) = cell_rest_polygon(s);
        let pts = points_of(&shape);
        let r = shape.bounding_radius();
        assert_eq!(crate::membrane::geometry::is_concave(pts), s < 0.5);
        let mut rng = crate::testutil::Lcg(31);
        let mut worst = 0.0_f64;
        let (mut n_in, mut n_near) = (0, 0);
        let mut check = |p: [f64; 2]| {
            let d = shape.signed_distance(p);
            let b = brute_signed_distance(pts, p);
            worst = worst.max((d - b).abs() / r);
            if d < 0.0 {
                n_in += 1;
            }
            (d, b)
        };
        for _ in 0..20000 {
            let p = [rng.sym_amp(1.2 * r), rng.sym_amp(1.2 * r)];
            let (d, b) = check(p);
            assert_eq!(d < 0.0, b < 0.0, "sign at {p:?}: {d:e} vs {b:e}");
        }
        // Lattice points within 2 g of the boundary.
        let g = 2e-8;
        let m = (1.1 * r / g).ceil() as i64;
        for j in -m..=m {
            for i in -m..=m {
                let p = [i as f64 * g + 0.3 * g, j as f64 * g + 0.1 * g];
                let b = brute_signed_distance(pts, p);
                if b.abs() > 2.0 * g {
                    continue;
                }
                n_near += 1;
                let (d, b) = check(p);
                assert!(
                    d < 0.0 && b < 0.0 || d > 0.0 && b > 0.0 || b.abs() < 1e-15 * r,
                    "sign at {p:?}: {d:e} vs {b:e}"
                );
            }
        }
        println!(
            "s* = {s}: worst |d - brute| / R = {worst:.2e} over 20000 random points ({n_in} inside) and {n_near} near the boundary"
        );
        assert!(n_near > 1000);
        // Measured 2.2e-16 (s* = 0.481), 2.5e-16 (0.9); tolerance 6e-16 (2.4x).
        assert!(worst < 6e-16, "worst {worst:e}");
    }
    // The dimple: a point on the short axis between the dimple and the
    // rim's height is outside the polygon though inside its convex hull.
    let (shape, _) = cell_rest_polygon(0.481);
    let pts = points_of(&shape);
    let ymax = pts.iter().fold(0.0_f64, |m, p| m.max(p[1]));
    let mut y = ymax;
    while shape.signed_distance([0.0, y]) > 0.0 {
        y -= 1e-9;
    }
    // y is now (to 1 nm) the dimple's top at x = 0.
    let p = [0.0, 0.5 * (y + ymax)];
    println!("dimple depth {:.4} um", (ymax - y) * 1e6);
    assert!(ymax - y > 0.1e-6);
    assert!(shape.signed_distance(p) > 0.0 && brute_signed_distance(pts, p) > 0.0);
    assert!(shape.support([0.0, 1.0]) > p[1]);
}

/// Lattice bounds of the biconcave polygon contain the brute-force
/// distance at every point of a finer, shifted lattice.
#[test]
fn cell_rest_polygon_distance_bounds() {
    let (shape, _) = cell_rest_polygon(0.481);
    let pts = points_of(&shape);
    let g = 4e-8;
    let bounds = DistanceBounds::new(&shape, g, 3e-7);
    let r = shape.bounding_radius() + 3e-7;
    let gq = 0.37 * g;
    let m = (r / gq).floor() as i64;
    let (mut n, mut widest) = (0, 0.0_f64);
    for j in -m..=m {
        for i in -m..=m {
            let p = [i as f64 * gq + 0.011 * g, j as f64 * gq - 0.007 * g];
            let Some((lo, hi)) = bounds.bounds(p) else {
                continue;
            };
            let d = brute_signed_distance(pts, p);
            assert!(lo <= d && d <= hi, "{d:e} not in [{lo:e}, {hi:e}] at {p:?}");
            // Nearest node within g / sqrt 2: width <= sqrt 2 g (+ the widening).
            assert!(
                hi - lo <= 2f64.sqrt() * g * (1.0 + 1e-8),
                "width {:e}",
                hi - lo
            );
            widest = widest.max(hi - lo);
            n += 1;
        }
    }
    println!("{n} lattice points, widest bound {:.4} g", widest / g);
    assert!(n > 40000);
}

/// Area, centroid and polar moment of the resting-shape polygons against
/// boundary integrals (Green's theorem, each edge integrated exactly by
/// Gauss–Legendre quadrature): `A = ∮ x dy`, `A C = (∮ x^2/2 dy, -∮ y^2/2 dx)`,
/// `J = ∮ (x^3 dy - y^3 dx) / 3`.
#[test]
fn cell_rest_polygon_area_centroid_moment() {
    for s in [0.481, 0.9] {
        let (shape, nodes) = cell_rest_polygon(s);
        let pts = points_of(&shape);
        let n = pts.len();
        // 2-point Gauss–Legendre on [0, 1]: exact for cubics.
        let gl = [0.5 - 0.5 / 3f64.sqrt(), 0.5 + 0.5 / 3f64.sqrt()];
        let (mut a, mut mx, mut my, mut j) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let (p, q) = (pts[i], pts[(i + 1) % n]);
            let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
            for t in gl {
                let (x, y) = (p[0] + t * dx, p[1] + t * dy);
                let w = 0.5;
                a += w * x * dy;
                mx += w * 0.5 * x * x * dy;
                my -= w * 0.5 * y * y * dx;
                j += w * (x * x * x * dy - y * y * y * dx) / 3.0;
            }
        }
        let r = shape.bounding_radius();
        let c = shape.centroid();
        let (ra, rj) = (
            (shape.area() - a).abs() / a,
            (shape.polar_moment() - j).abs() / j,
        );
        let (cx, cy) = (mx / a, my / a);
        println!(
            "s* = {s}: area rel {ra:.1e}, polar moment rel {rj:.1e}, centroid ({:.1e}, {:.1e}) R, code's ({:.1e}, {:.1e}) R",
            cx / r,
            cy / r,
            c[0] / r,
            c[1] / r
        );
        // Measured: area 2.7e-16, 2.9e-16 (s* = 0.481, 0.9), tolerance
        // 1e-15 (3.4x); polar moment 1.1e-15, 2.6e-16, tolerance 3e-15
        // (2.7x); centroid (both formulas) up to 3.2e-16 R, tolerance 1e-15 R.
        assert!(ra < 1e-15 && rj < 3e-15, "{ra:e} {rj:e}");
        assert!(cx.abs() < 1e-15 * r && cy.abs() < 1e-15 * r);
        assert!(c[0].abs() < 1e-15 * r && c[1].abs() < 1e-15 * r);
        // The polygon is the resting shape's outline (already centred):
        // the recentring moves it by the rest shape's residual centroid.
        let shift = pts.iter().zip(&nodes).fold(0.0_f64, |m, (p, q)| {
            m.max((p[0] - q[0]).abs()).max((p[1] - q[1]).abs())
        });
        // And the area is the membrane's own (geometry::area).
        let ga = crate::membrane::geometry::area(&nodes);
        println!(
            "s* = {s}: shift {:.1e} R, geometry::area rel {:.1e}",
            shift / r,
            (ga - a).abs() / a
        );
        // Measured shift 2.2e-16, 3.7e-16 R, tolerance 1e-15 R (2.7x);
        // geometry::area 2.7e-16, 0, tolerance 1e-15 (3.7x).
        assert!(shift < 1e-15 * r);
        assert!((ga - a).abs() < 1e-15 * a);
    }
}

/// Support function, support point, bounding and inner radius of the
/// biconcave polygon against brute force over the vertices.
#[test]
fn cell_rest_polygon_support() {
    let (shape, _) = cell_rest_polygon(0.481);
    let pts = points_of(&shape);
    let mut rng = crate::testutil::Lcg(8);
    for k in 0..2000 {
        let dir = if k < 4 {
            [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]][k]
        } else {
            [rng.sym_amp(2.0), rng.sym_amp(2.0)]
        };
        let best = pts
            .iter()
            .map(|p| p[0] * dir[0] + p[1] * dir[1])
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(shape.support(dir), best);
        let sp = shape.support_point(dir);
        assert!(pts.contains(&sp));
        assert_eq!(sp[0] * dir[0] + sp[1] * dir[1], best);
        // No boundary point goes further (outline points lie on edges).
    }
    for q in shape.outline(500) {
        let dir = [0.6, -0.8];
        assert!(q[0] * dir[0] + q[1] * dir[1] <= shape.support(dir) * (1.0 + 1e-15));
    }
    let xs = pts.iter().map(|p| p[0]);
    let long = xs.clone().fold(f64::NEG_INFINITY, f64::max) - xs.fold(f64::INFINITY, f64::min);
    assert_eq!(shape.long_axis(), long);
    assert_eq!(shape.support([1.0, 0.0]) + shape.support([-1.0, 0.0]), long);
    let rmax = pts.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
    assert_eq!(shape.bounding_radius(), rmax);
    let inner = -brute_signed_distance(pts, [0.0, 0.0]);
    println!(
        "inner radius {:.4} um, bounding {:.4} um, inner vs brute {:.1e} R",
        inner * 1e6,
        rmax * 1e6,
        (shape.inner_radius() - inner).abs() / rmax
    );
    assert!(inner > 0.0);
    // Measured 2.8e-17 R; tolerance 1e-16 R (3.6x).
    assert!((shape.inner_radius() - inner).abs() < 1e-16 * rmax);
}

/// `curvature_radius`: the disk's radius; the ellipse's exact
/// `a^2 b^2 / (a^2 n_x^2 + b^2 n_y^2)^{3/2}` (`b^2/a` at the tip, `a^2/b`
/// at the side) against a fine polygon of it (the windowed estimate); the
/// paper's 76-node resting shapes: positive and finite at every direction,
/// tightest at the rim (long-axis tip).
#[test]
fn curvature_radius_of_disk_ellipse_and_polygons() {
    assert_eq!(
        Shape::disk(2e-6).unwrap().curvature_radius([0.3, -1.0]),
        2e-6
    );
    let (a, b) = (3.4e-6, 2.0e-6);
    let e = Shape::ellipse(a, b).unwrap();
    assert!((e.curvature_radius([1.0, 0.0]) - b * b / a).abs() < 1e-12 * a);
    assert!((e.curvature_radius([0.0, -2.0]) - a * a / b).abs() < 1e-12 * a);
    let poly = fine_ellipse_polygon(a, b, 4000);
    let mut worst = 0.0_f64;
    for k in 0..16 {
        let t = 2.0 * PI * k as f64 / 16.0;
        let dir = [t.cos(), t.sin()];
        let (re, rp) = (e.curvature_radius(dir), poly.curvature_radius(dir));
        worst = worst.max((rp - re).abs() / re);
    }
    eprintln!("fine polygon vs exact ellipse radius of curvature: worst {worst:e}");
    // The path over +-0.02 rad: measured 7.8e-4.
    assert!(worst < 3e-3, "{worst}");
    for s in [0.481, 0.9] {
        let (shape, _) = cell_rest_polygon(s);
        let tip = shape.curvature_radius([1.0, 0.0]);
        let mut smallest = f64::INFINITY;
        for k in 0..64 {
            let t = 2.0 * PI * k as f64 / 64.0;
            let r = shape.curvature_radius([t.cos(), t.sin()]);
            assert!(r.is_finite() && r > 0.0, "s = {s}, direction {t}: {r}");
            smallest = smallest.min(r);
        }
        eprintln!("s = {s}: tip radius {tip:e} m, smallest {smallest:e} m");
        assert!(
            tip < 1.5 * smallest && tip < 2e-6,
            "s = {s}: {tip} vs {smallest}"
        );
    }
}

//! Body-frame geometry of a rigid particle.
//!
//! Every shape is given in its body frame: centroid at the origin, long axis
//! along x. Lengths in m, areas in m^2 (per unit depth), second moments in m^4.

use super::{RigidError, finite, positive};
use std::f64::consts::PI;

/// A rigid particle's shape in its body frame (centroid at the origin, long axis along x).
///
/// Build it with [`Shape::disk`], [`Shape::ellipse`], [`Shape::polygon`] or
/// [`Shape::cell_rest_standin`], which validate the sizes; the variants are
/// public for matching, and a hand-built variant is trusted as is.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Disk of the given radius (m).
    Disk {
        /// Radius (m).
        radius: f64,
    },
    /// Ellipse `(x/a)^2 + (y/b)^2 = 1`, `a >= b` (m).
    Ellipse {
        /// Semi-axis along x, the long one (m).
        a: f64,
        /// Semi-axis along y (m).
        b: f64,
    },
    /// Simple polygon, counter-clockwise, centroid at the origin (m).
    Polygon {
        /// Vertices (m), counter-clockwise, not repeated at the end.
        points: Vec<[f64; 2]>,
    },
}

impl Shape {
    /// A disk of radius `radius` (m).
    pub fn disk(radius: f64) -> Result<Self, RigidError> {
        Ok(Shape::Disk {
            radius: positive("disk radius", radius)?,
        })
    }

    /// An ellipse of semi-axes `a` (along x, the long axis) and `b <= a` (m).
    pub fn ellipse(a: f64, b: f64) -> Result<Self, RigidError> {
        let a = positive("ellipse semi-axis a", a)?;
        let b = positive("ellipse semi-axis b", b)?;
        if b > a {
            return Err(RigidError::EllipseNotLongAlongX { a, b });
        }
        Ok(Shape::Ellipse { a, b })
    }

    /// A simple polygon through `points` (m), in either orientation.
    ///
    /// The vertices are reordered counter-clockwise if needed and translated so
    /// that the centroid is at the origin. Rejects fewer than 3 points,
    /// non-finite coordinates, (near) zero area and crossing edges. The long
    /// axis is assumed to be along x already (nothing is rotated).
    pub fn polygon(points: Vec<[f64; 2]>) -> Result<Self, RigidError> {
        let n = points.len();
        if n < 3 {
            return Err(RigidError::PolygonTooFewPoints(n));
        }
        for p in &points {
            finite("polygon vertex x", p[0])?;
            finite("polygon vertex y", p[1])?;
        }
        let mut pts = points;
        let (area, c) = polygon_area_centroid(&pts);
        let scale = pts
            .iter()
            .fold(0.0_f64, |m, p| m.max((p[0] - c[0]).hypot(p[1] - c[1])));
        if area.is_nan() || area.abs() <= 1e-12 * scale * scale {
            return Err(RigidError::PolygonDegenerate(area));
        }
        if area < 0.0 {
            pts.reverse();
        }
        for p in pts.iter_mut() {
            p[0] -= c[0];
            p[1] -= c[1];
        }
        if let Some((i, j)) = first_crossing(&pts) {
            return Err(RigidError::PolygonSelfIntersecting(i, j));
        }
        Ok(Shape::Polygon { points: pts })
    }

    /// Stand-in for a red cell's resting shape: the ellipse with the given long
    /// axis `long_axis` (m) and area `area` (m^2), i.e. `a = L/2`, `b = A/(pi a)`.
    ///
    /// Used until the membrane's resting shapes are wired in; fails when
    /// `area > pi (L/2)^2` (no such ellipse has its long axis along x).
    pub fn cell_rest_standin(long_axis: f64, area: f64) -> Result<Self, RigidError> {
        let l = positive("stand-in long axis", long_axis)?;
        let area = positive("stand-in area", area)?;
        let a = 0.5 * l;
        let b = area / (PI * a);
        if b > a {
            return Err(RigidError::StandinTooRound {
                long_axis: l,
                area,
                max_area: PI * a * a,
            });
        }
        Shape::ellipse(a, b)
    }

    /// Area `A` (m^2): disk `pi r^2`, ellipse `pi a b`, polygon `1/2 sum (x_i y_{i+1} - x_{i+1} y_i)`.
    pub fn area(&self) -> f64 {
        match self {
            Shape::Disk { radius } => PI * radius * radius,
            Shape::Ellipse { a, b } => PI * a * b,
            Shape::Polygon { points } => polygon_area_centroid(points).0,
        }
    }

    /// Centroid (m) in the body frame: `[0, 0]` for every validated shape
    /// (the polygon constructor recentres); computed for the polygon.
    pub fn centroid(&self) -> [f64; 2] {
        match self {
            Shape::Disk { .. } | Shape::Ellipse { .. } => [0.0, 0.0],
            Shape::Polygon { points } => polygon_area_centroid(points).1,
        }
    }

    /// Polar second moment of area about the origin, `J = int |x|^2 dA` (m^4):
    /// disk `pi r^4 / 2`, ellipse `pi a b (a^2 + b^2) / 4`, polygon
    /// `1/12 sum c_i (x_i^2 + x_i x_{i+1} + x_{i+1}^2 + y_i^2 + y_i y_{i+1} + y_{i+1}^2)`
    /// with `c_i = x_i y_{i+1} - x_{i+1} y_i`.
    pub fn polar_moment(&self) -> f64 {
        match self {
            Shape::Disk { radius } => 0.5 * PI * radius.powi(4),
            Shape::Ellipse { a, b } => 0.25 * PI * a * b * (a * a + b * b),
            Shape::Polygon { points } => {
                let n = points.len();
                let mut s = 0.0;
                for i in 0..n {
                    let [x0, y0] = points[i];
                    let [x1, y1] = points[(i + 1) % n];
                    let c = x0 * y1 - x1 * y0;
                    s += c * (x0 * x0 + x0 * x1 + x1 * x1 + y0 * y0 + y0 * y1 + y1 * y1);
                }
                s / 12.0
            }
        }
    }

    /// Length of the long axis (m): the extent along body x (`2 r`, `2 a`,
    /// polygon `max x - min x`).
    pub fn long_axis(&self) -> f64 {
        match self {
            Shape::Disk { radius } => 2.0 * radius,
            Shape::Ellipse { a, .. } => 2.0 * a,
            Shape::Polygon { points } => {
                let (lo, hi) = points
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |m, p| {
                        (m.0.min(p[0]), m.1.max(p[0]))
                    });
                hi - lo
            }
        }
    }

    /// Support function `max_{x in shape} x . dir` (m) for a body-frame
    /// direction `dir` (not necessarily unit): disk `r |dir|`, ellipse
    /// `sqrt(a^2 d_x^2 + b^2 d_y^2)`, polygon `max_i p_i . dir` (exact, also non-convex).
    pub fn support(&self, dir: [f64; 2]) -> f64 {
        match self {
            Shape::Disk { radius } => radius * dir[0].hypot(dir[1]),
            Shape::Ellipse { a, b } => (a * dir[0]).hypot(b * dir[1]),
            Shape::Polygon { points } => points
                .iter()
                .map(|p| p[0] * dir[0] + p[1] * dir[1])
                .fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// The body-frame boundary point attaining [`Shape::support`] in direction `dir` (m).
    pub fn support_point(&self, dir: [f64; 2]) -> [f64; 2] {
        match self {
            Shape::Disk { radius } => {
                let n = dir[0].hypot(dir[1]);
                if n > 0.0 {
                    [radius * dir[0] / n, radius * dir[1] / n]
                } else {
                    [*radius, 0.0]
                }
            }
            Shape::Ellipse { a, b } => {
                // Maximiser of x.d on the ellipse: x = (a^2 d_x, b^2 d_y) / sqrt(a^2 d_x^2 + b^2 d_y^2).
                let s = (a * dir[0]).hypot(b * dir[1]);
                if s > 0.0 {
                    [a * a * dir[0] / s, b * b * dir[1] / s]
                } else {
                    [*a, 0.0]
                }
            }
            Shape::Polygon { points } => {
                let mut best = points[0];
                let mut bv = f64::NEG_INFINITY;
                for p in points {
                    let v = p[0] * dir[0] + p[1] * dir[1];
                    if v > bv {
                        bv = v;
                        best = *p;
                    }
                }
                best
            }
        }
    }

    /// Largest distance from the centroid to the boundary (m).
    pub fn bounding_radius(&self) -> f64 {
        match self {
            Shape::Disk { radius } => *radius,
            Shape::Ellipse { a, b } => a.max(*b),
            Shape::Polygon { points } => {
                points.iter().fold(0.0_f64, |m, p| m.max(p[0].hypot(p[1])))
            }
        }
    }

    /// Radius (m) of the largest disk about the centroid inside the shape
    /// (`r`, `b`, polygon: distance from the origin to the boundary, 0 if the
    /// centroid lies outside a non-convex polygon).
    pub fn inner_radius(&self) -> f64 {
        match self {
            Shape::Disk { radius } => *radius,
            Shape::Ellipse { b, .. } => *b,
            Shape::Polygon { points } => (-polygon_signed_distance(points, [0.0, 0.0])).max(0.0),
        }
    }

    /// Signed distance (m) from the body-frame point `p` to the boundary,
    /// negative inside. Exact for the disk (`|p| - r`) and the polygon
    /// (nearest edge, sign by the even–odd rule); for the ellipse the nearest
    /// boundary point is found by a monotone Newton iteration on Eberly's
    /// root function (exact to rounding, up to 100 iterations for points
    /// within 1e-8 b of the major axis, otherwise a handful).
    pub fn signed_distance(&self, p: [f64; 2]) -> f64 {
        match self {
            Shape::Disk { radius } => p[0].hypot(p[1]) - radius,
            Shape::Ellipse { a, b } => ellipse_signed_distance(*a, *b, p),
            Shape::Polygon { points } => polygon_signed_distance(points, p),
        }
    }

    /// `n` boundary points (m), counter-clockwise, for snapshots: the disk and
    /// ellipse at equal parameter steps `(a cos t, b sin t)`, the polygon
    /// resampled at equal arc-length steps starting at its first vertex.
    pub fn outline(&self, n: usize) -> Vec<[f64; 2]> {
        match self {
            Shape::Disk { radius } => param_outline(*radius, *radius, n),
            Shape::Ellipse { a, b } => param_outline(*a, *b, n),
            Shape::Polygon { points } => {
                let m = points.len();
                let lens: Vec<f64> = (0..m)
                    .map(|i| {
                        let q = points[(i + 1) % m];
                        (q[0] - points[i][0]).hypot(q[1] - points[i][1])
                    })
                    .collect();
                let total: f64 = lens.iter().sum();
                let mut out = Vec::with_capacity(n);
                let (mut edge, mut start) = (0usize, 0.0);
                for k in 0..n {
                    let s = total * k as f64 / n as f64;
                    while edge + 1 < m && start + lens[edge] < s {
                        start += lens[edge];
                        edge += 1;
                    }
                    let t = if lens[edge] > 0.0 {
                        ((s - start) / lens[edge]).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let p = points[edge];
                    let q = points[(edge + 1) % m];
                    out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
                }
                out
            }
        }
    }
}

/// Bounds on the signed distance of a [`Shape`] from its exact values on a
/// square body-frame lattice, so that points whose indicator is certainly 0
/// or 1 need no evaluation of the shape: the signed distance is 1-Lipschitz,
/// so at a point `p` with nearest lattice node `q`, `d(p)` lies within
/// `d(q) +- |p - q|` (widened by a relative `1e-9` for rounding).
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceBounds {
    shape: Shape,
    /// Lattice spacing (m); nodes at `-r + i g`, `i in 0..n`, in x and y.
    g: f64,
    r: f64,
    n: usize,
    /// Signed distances (m) at the nodes, `[j][i]`.
    d: Vec<f64>,
}

impl DistanceBounds {
    /// Sample `shape` with spacing `g` (m) over the square of half-width
    /// `bounding_radius + margin` (m).
    pub fn new(shape: &Shape, g: f64, margin: f64) -> Self {
        assert!(g > 0.0 && margin >= 0.0, "lattice spacing and margin");
        let r = shape.bounding_radius() + margin;
        let n = (2.0 * r / g).ceil() as usize + 1;
        let mut d = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                d.push(shape.signed_distance([-r + i as f64 * g, -r + j as f64 * g]));
            }
        }
        Self {
            shape: shape.clone(),
            g,
            r,
            n,
            d,
        }
    }

    /// Whether these bounds were sampled from `shape` with spacing `g`.
    pub fn matches(&self, shape: &Shape, g: f64) -> bool {
        self.g == g && self.shape == *shape
    }

    /// `(lo, hi)` with `lo <= d(p) <= hi` for the body-frame point `p` (m),
    /// `None` outside the lattice.
    pub fn bounds(&self, p: [f64; 2]) -> Option<(f64, f64)> {
        let fi = ((p[0] + self.r) / self.g).round();
        let fj = ((p[1] + self.r) / self.g).round();
        let last = (self.n - 1) as f64;
        if !(0.0..=last).contains(&fi) || !(0.0..=last).contains(&fj) {
            return None;
        }
        let (qx, qy) = (-self.r + fi * self.g, -self.r + fj * self.g);
        let dq = self.d[fj as usize * self.n + fi as usize];
        let (dx, dy) = (p[0] - qx, p[1] - qy);
        let w = (dx * dx + dy * dy).sqrt() * (1.0 + 1e-9) + 1e-9 * (self.g + dq.abs());
        Some((dq - w, dq + w))
    }
}

fn param_outline(a: f64, b: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = 2.0 * PI * k as f64 / n as f64;
            [a * t.cos(), b * t.sin()]
        })
        .collect()
}

/// Signed area and centroid of a polygon (standard shoelace formulas).
fn polygon_area_centroid(points: &[[f64; 2]]) -> (f64, [f64; 2]) {
    let n = points.len();
    // Shift by the first vertex to limit cancellation.
    let o = points[0];
    let (mut a2, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x0, y0) = (points[i][0] - o[0], points[i][1] - o[1]);
        let q = points[(i + 1) % n];
        let (x1, y1) = (q[0] - o[0], q[1] - o[1]);
        let c = x0 * y1 - x1 * y0;
        a2 += c;
        cx += (x0 + x1) * c;
        cy += (y0 + y1) * c;
    }
    let area = 0.5 * a2;
    if a2 == 0.0 {
        return (0.0, o);
    }
    (area, [o[0] + cx / (3.0 * a2), o[1] + cy / (3.0 * a2)])
}

/// First pair of non-adjacent edges that intersect, if any (O(n^2)).
fn first_crossing(p: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = p.len();
    let orient = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        for j in (i + 2)..n {
            if i == 0 && j == n - 1 {
                continue; // adjacent through the closing edge
            }
            let (c, d) = (p[j], p[(j + 1) % n]);
            // Quick bounding-box rejection.
            if a[0].max(b[0]) < c[0].min(d[0])
                || c[0].max(d[0]) < a[0].min(b[0])
                || a[1].max(b[1]) < c[1].min(d[1])
                || c[1].max(d[1]) < a[1].min(b[1])
            {
                continue;
            }
            let d1 = orient(a, b, c);
            let d2 = orient(a, b, d);
            let d3 = orient(c, d, a);
            let d4 = orient(c, d, b);
            if d1 * d2 <= 0.0 && d3 * d4 <= 0.0 {
                return Some((i, j));
            }
        }
    }
    None
}

fn polygon_signed_distance(points: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let mut d2 = f64::INFINITY;
    let mut inside = false;
    // Edges (last, first), (first, second), ...: the minimum and the
    // even–odd parity do not depend on the order.
    let mut a = match points.last() {
        Some(&a) => a,
        None => return f64::INFINITY,
    };
    for &b in points {
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let (wx, wy) = (p[0] - a[0], p[1] - a[1]);
        let ee = ex * ex + ey * ey;
        // Nearest point a + t e, t = clamp(w.e / e.e, 0, 1): the division
        // only where t is inside (same values as clamping the quotient).
        let dot = wx * ex + wy * ey;
        let (dx, dy) = if dot <= 0.0 || ee == 0.0 {
            (wx, wy)
        } else if dot >= ee {
            (wx - ex, wy - ey)
        } else {
            let t = dot / ee;
            (wx - t * ex, wy - t * ey)
        };
        d2 = d2.min(dx * dx + dy * dy);
        // Even–odd crossing test on a horizontal ray to +x.
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let xc = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * ex;
            if p[0] < xc {
                inside = !inside;
            }
        }
        a = b;
    }
    let d = d2.sqrt();
    if inside { -d } else { d }
}

/// Signed distance to the ellipse `(x/a)^2 + (y/b)^2 = 1`, `a >= b`
/// (D. Eberly, "Distance from a point to an ellipse", with the bisection
/// replaced by Newton from the left bracket, which is monotone because the
/// root function is convex and decreasing).
fn ellipse_signed_distance(a: f64, b: f64, p: [f64; 2]) -> f64 {
    let (e0, e1) = (a, b);
    let (y0, y1) = (p[0].abs(), p[1].abs());
    if y1 > 0.0 {
        if y0 > 0.0 {
            let z0 = y0 / e0;
            let z1 = y1 / e1;
            let g = z0 * z0 + z1 * z1 - 1.0;
            if g == 0.0 {
                return 0.0;
            }
            let r0 = (e0 / e1) * (e0 / e1);
            let n0 = r0 * z0;
            let s = ellipse_root(r0, n0, z1, g);
            let x0 = r0 * y0 / (s + r0);
            let x1 = y1 / (s + 1.0);
            let d = (x0 - y0).hypot(x1 - y1);
            if g < 0.0 { -d } else { d }
        } else {
            let d = (y1 - e1).abs();
            if y1 < e1 { -d } else { d }
        }
    } else {
        let numer0 = e0 * y0;
        let denom0 = e0 * e0 - e1 * e1;
        if numer0 < denom0 {
            let xde0 = numer0 / denom0;
            let x0 = e0 * xde0;
            let x1 = e1 * (1.0 - xde0 * xde0).max(0.0).sqrt();
            -(x0 - y0).hypot(x1)
        } else {
            let d = (y0 - e0).abs();
            if y0 < e0 { -d } else { d }
        }
    }
}

/// Root `s` of `G(s) = (n0/(s+r0))^2 + (z1/(s+1))^2 - 1` on `[z1 - 1, s_hi]`.
fn ellipse_root(r0: f64, n0: f64, z1: f64, g: f64) -> f64 {
    let mut lo = z1 - 1.0;
    let mut hi = if g < 0.0 { 0.0 } else { n0.hypot(z1) - 1.0 };
    let mut s = lo;
    for _ in 0..100 {
        let q0 = n0 / (s + r0);
        let q1 = z1 / (s + 1.0);
        let gs = q0 * q0 + q1 * q1 - 1.0;
        if gs > 0.0 {
            lo = s;
        } else if gs < 0.0 {
            hi = s;
        } else {
            return s;
        }
        let dg = -2.0 * (q0 * q0 / (s + r0) + q1 * q1 / (s + 1.0));
        let mut next = s - gs / dg;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - s).abs() <= 4.0 * f64::EPSILON * (1.0 + s.abs()) {
            return next;
        }
        s = next;
    }
    s
}

#[cfg(test)]
mod tests {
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
        assert!((e.area() - PI * a * b).abs() < 1e-15 * e.area());
        let poly = fine_ellipse_polygon(a, b, 4000);
        let rel_a = (poly.area() - PI * a * b).abs() / (PI * a * b);
        let j = PI * a * b * (a * a + b * b) / 4.0;
        let rel_j = (poly.polar_moment() - j).abs() / j;
        // Inscribed 4000-gon: relative error ~ (2 pi / n)^2 / 6 ~ 4e-7.
        assert!(rel_a < 1e-6 && rel_j < 2e-6, "{rel_a} {rel_j}");
        assert!((poly.long_axis() - 2.0 * a).abs() < 1e-12);
        let c = poly.centroid();
        assert!(c[0].abs() < 1e-18 && c[1].abs() < 1e-18);
        let d = Shape::disk(2.0).unwrap();
        assert!((d.polar_moment() - 0.5 * PI * 16.0).abs() < 1e-13);
        let s = Shape::cell_rest_standin(7e-6, 2.0e-11).unwrap();
        assert!((s.area() - 2.0e-11).abs() < 1e-24 && (s.long_axis() - 7e-6).abs() < 1e-20);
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
        assert!(worst < 1e-7, "worst {worst}");
        // Special points: axes and centre.
        assert!((e.signed_distance([0.0, 0.0]) + b).abs() < 1e-15);
        assert!((e.signed_distance([5.0, 0.0]) - 1.5).abs() < 1e-15);
        assert!((e.signed_distance([0.0, -2.0]) - 0.8).abs() < 1e-15);
        // On the boundary.
        let t: f64 = 0.7;
        assert!(e.signed_distance([a * t.cos(), b * t.sin()]).abs() < 1e-14);
    }

    #[test]
    fn support_and_outline() {
        let e = Shape::ellipse(2.0, 1.0).unwrap();
        assert!((e.support([0.0, -1.0]) - 1.0).abs() < 1e-15);
        let dir = [0.6, 0.8];
        let sp = e.support_point(dir);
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
            for _ in 0..4000 {
                let p = [rng.sym_amp(r), rng.sym_amp(r)];
                let d = shape.signed_distance(p);
                match b.bounds(p) {
                    Some((lo, hi)) => {
                        assert!(lo <= d && d <= hi, "{d:e} not in [{lo:e}, {hi:e}]");
                        assert!(hi - lo < 2.0 * 4e-8, "bounds too wide: {:e}", hi - lo);
                        inside += 1;
                    }
                    None => {
                        assert!(p[0].abs().max(p[1].abs()) > shape.bounding_radius() + 3e-7 - 4e-8)
                    }
                }
            }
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
}

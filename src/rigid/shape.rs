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
            Shape::Polygon { points } => points[polygon_support_index(points, dir)],
        }
    }

    /// Radius of curvature (m) of the boundary at [`Shape::support_point`]
    /// in direction `dir` (body frame): the disk's radius; the ellipse's
    /// `a^2 b^2 / (a^2 n_x^2 + b^2 n_y^2)^{3/2}` (`n = dir / |dir|`, so
    /// `b^2 / a` at the tip); a polygon's path length over its turning
    /// angle, from the middle of the edge into its support vertex at
    /// `phi - eps` to the middle of the edge out of the one at `phi + eps`
    /// (exact for a regular polygon; a single vertex gets half its two
    /// edges over its exterior angle; `eps` =
    /// [`Shape::CURVATURE_WINDOW`], doubled where the path does not turn).
    pub fn curvature_radius(&self, dir: [f64; 2]) -> f64 {
        let norm = dir[0].hypot(dir[1]);
        let n = if norm > 0.0 {
            [dir[0] / norm, dir[1] / norm]
        } else {
            [1.0, 0.0]
        };
        match self {
            Shape::Disk { radius } => *radius,
            Shape::Ellipse { a, b } => {
                let s = (a * a * n[0] * n[0] + b * b * n[1] * n[1]).powf(1.5);
                a * a * b * b / s
            }
            Shape::Polygon { points } => {
                let phi = n[1].atan2(n[0]);
                let support = |t: f64| polygon_support_index(points, [t.cos(), t.sin()]);
                let count = points.len();
                let edge = |i: usize| {
                    let (p, q) = (points[i % count], points[(i + 1) % count]);
                    [q[0] - p[0], q[1] - p[1]]
                };
                let mut eps = Self::CURVATURE_WINDOW;
                // At most 0.02 x 2^6 = 1.28 rad each side, so the path turns
                // by less than pi and its angle is unambiguous.
                for _ in 0..7 {
                    // Counter-clockwise: the support index grows with the angle.
                    let (lo, hi) = (support(phi - eps), support(phi + eps));
                    let span = (hi + count - lo) % count;
                    // The path from the middle of the edge into `lo` to the
                    // middle of the edge out of `hi`, and the angle it turns.
                    let (e_in, e_out) = (edge(lo + count - 1), edge(hi));
                    let turn = (e_in[0] * e_out[1] - e_in[1] * e_out[0])
                        .atan2(e_in[0] * e_out[0] + e_in[1] * e_out[1]);
                    if turn > 0.0 && 2 * span < count {
                        let inner: f64 = (0..span)
                            .map(|k| {
                                let e = edge(lo + k);
                                e[0].hypot(e[1])
                            })
                            .sum();
                        let path =
                            0.5 * e_in[0].hypot(e_in[1]) + inner + 0.5 * e_out[0].hypot(e_out[1]);
                        return path / turn;
                    }
                    eps *= 2.0;
                }
                0.0
            }
        }
    }

    /// Half-window (rad) of a polygon's [`Shape::curvature_radius`].
    pub const CURVATURE_WINDOW: f64 = 0.02;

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

/// Index of the vertex of `points` with the largest `p . dir` (the first
/// of equals): the polygon's support vertex in direction `dir`.
fn polygon_support_index(points: &[[f64; 2]], dir: [f64; 2]) -> usize {
    let mut best = 0;
    let mut bv = f64::NEG_INFINITY;
    for (k, p) in points.iter().enumerate() {
        let v = p[0] * dir[0] + p[1] * dir[1];
        if v > bv {
            bv = v;
            best = k;
        }
    }
    best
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
#[path = "shape_tests.rs"]
mod tests;

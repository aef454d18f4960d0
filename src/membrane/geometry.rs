//! Shape measures of a closed polygon (m, m^2, degrees). All functions are
//! total: fewer than 3 nodes give zero area / moments and inclination 0.

/// Signed (shoelace) area, CCW positive (m^2):
/// `s = 1/2 sum_i (x_i y_{i+1} - x_{i+1} y_i)`.
pub fn area(x: &[[f64; 2]]) -> f64 {
    let n = x.len();
    if n < 3 {
        return 0.0;
    }
    // Relative to node 0, for accuracy far from the origin.
    let o = x[0];
    let mut s = 0.0;
    for i in 1..n - 1 {
        let (a, b) = (x[i], x[i + 1]);
        s += (a[0] - o[0]) * (b[1] - o[1]) - (b[0] - o[0]) * (a[1] - o[1]);
    }
    0.5 * s
}

/// Perimeter `sum_i |X_{i+1} - X_i|` (m).
pub fn perimeter(x: &[[f64; 2]]) -> f64 {
    let n = x.len();
    if n < 2 {
        return 0.0;
    }
    (0..n)
        .map(|i| {
            let (a, b) = (x[i], x[(i + 1) % n]);
            (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .sum()
}

fn vertex_mean(x: &[[f64; 2]]) -> [f64; 2] {
    if x.is_empty() {
        return [0.0, 0.0];
    }
    let s = x.iter().fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
    [s[0] / x.len() as f64, s[1] / x.len() as f64]
}

/// Area integrals about the vertex mean `m`: (A, ∫x', ∫y', ∫x'^2, ∫x'y', ∫y'^2)
/// with `x' = x - m`, signed like the area.
fn raw_moments(x: &[[f64; 2]], m: [f64; 2]) -> [f64; 6] {
    let n = x.len();
    let mut r = [0.0; 6];
    for i in 0..n {
        let (x0, y0) = (x[i][0] - m[0], x[i][1] - m[1]);
        let j = (i + 1) % n;
        let (x1, y1) = (x[j][0] - m[0], x[j][1] - m[1]);
        let c = x0 * y1 - x1 * y0;
        r[0] += c;
        r[1] += (x0 + x1) * c;
        r[2] += (y0 + y1) * c;
        r[3] += (x0 * x0 + x0 * x1 + x1 * x1) * c;
        r[4] += (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) * c;
        r[5] += (y0 * y0 + y0 * y1 + y1 * y1) * c;
    }
    [
        r[0] / 2.0,
        r[1] / 6.0,
        r[2] / 6.0,
        r[3] / 12.0,
        r[4] / 24.0,
        r[5] / 12.0,
    ]
}

/// Centroid of the enclosed area (m): `C = (1/A) ∫ x dA`. Falls back to the
/// vertex mean for (near-)zero area or fewer than 3 nodes.
pub fn centroid(x: &[[f64; 2]]) -> [f64; 2] {
    let m = vertex_mean(x);
    if x.len() < 3 {
        return m;
    }
    let r = raw_moments(x, m);
    let scale = perimeter(x).powi(2);
    if r[0].abs() <= 1e-14 * scale || r[0] == 0.0 {
        return m;
    }
    [m[0] + r[1] / r[0], m[1] + r[2] / r[0]]
}

/// Second-moment tensor of the enclosed area about its centroid (m^4),
/// `[[∫x'^2 dA, ∫x'y' dA], [∫x'y' dA, ∫y'^2 dA]]` with `x' = x - C`,
/// positive-definite for either orientation of the polygon.
pub fn second_moment(x: &[[f64; 2]]) -> [[f64; 2]; 2] {
    if x.len() < 3 {
        return [[0.0; 2]; 2];
    }
    let m = vertex_mean(x);
    let r = raw_moments(x, m);
    if r[0] == 0.0 {
        return [[0.0; 2]; 2];
    }
    let (cx, cy) = (r[1] / r[0], r[2] / r[0]);
    let sg = r[0].signum();
    let ixx = sg * (r[3] - r[0] * cx * cx);
    let ixy = sg * (r[4] - r[0] * cx * cy);
    let iyy = sg * (r[5] - r[0] * cy * cy);
    [[ixx, ixy], [ixy, iyy]]
}

/// Inclination (degrees, in (-90, 90]) of the long principal axis (the
/// eigenvector of [`second_moment`] with the larger eigenvalue) against +x:
/// `0.5 atan2(2 I_xy, I_xx - I_yy)`. 0 for a shape with isotropic moments.
pub fn inclination_deg(x: &[[f64; 2]]) -> f64 {
    let i = second_moment(x);
    let a = 0.5 * (2.0 * i[0][1]).atan2(i[0][0] - i[1][1]);
    let d = a.to_degrees();
    if d <= -90.0 { d + 180.0 } else { d }
}

/// Long and short axis lengths (m): the extent of the outline (max - min of
/// the node projections) along the long principal axis and perpendicular to it.
pub fn axis_lengths(x: &[[f64; 2]]) -> (f64, f64) {
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let a = inclination_deg(x).to_radians();
    let (c, s) = (a.cos(), a.sin());
    let (mut lo1, mut hi1, mut lo2, mut hi2) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in x {
        let u = p[0] * c + p[1] * s;
        let v = -p[0] * s + p[1] * c;
        lo1 = lo1.min(u);
        hi1 = hi1.max(u);
        lo2 = lo2.min(v);
        hi2 = hi2.max(v);
    }
    (hi1 - lo1, hi2 - lo2)
}

/// Tolerance of [`is_concave`] on the sine of the turning angle.
pub const CONCAVE_SIN_TOL: f64 = 1e-9;

/// Whether the outline has a reflex vertex (a concave part): some node turns
/// against the polygon's orientation, `sign(A) (a x b) < -CONCAVE_SIN_TOL |a||b|`
/// with `a`, `b` the incoming and outgoing edges. Collinear nodes do not count.
pub fn is_concave(x: &[[f64; 2]]) -> bool {
    let n = x.len();
    if n < 4 {
        return false;
    }
    let sg = area(x).signum();
    (0..n).any(|i| {
        let (pm, pi, pp) = (x[(i + n - 1) % n], x[i], x[(i + 1) % n]);
        let a = [pi[0] - pm[0], pi[1] - pm[1]];
        let b = [pp[0] - pi[0], pp[1] - pi[1]];
        let cross = a[0] * b[1] - a[1] * b[0];
        sg * cross < -CONCAVE_SIN_TOL * a[0].hypot(a[1]) * b[0].hypot(b[1])
    })
}

/// Rotate `shape` by `angle_rad` (CCW) about its area centroid and move that
/// centroid to `center` (m). For a shape given about its centroid this is a
/// plain rotation followed by a translation.
pub fn place(shape: &[[f64; 2]], center: [f64; 2], angle_rad: f64) -> Vec<[f64; 2]> {
    let c0 = centroid(shape);
    let (s, c) = angle_rad.sin_cos();
    shape
        .iter()
        .map(|p| {
            let (dx, dy) = (p[0] - c0[0], p[1] - c0[1]);
            [center[0] + c * dx - s * dy, center[1] + s * dx + c * dy]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn ellipse(a: f64, b: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / n as f64;
                [a * t.cos(), b * t.sin()]
            })
            .collect()
    }

    #[test]
    fn ellipse_measures() {
        let (a, b, n) = (3e-6, 1.5e-6, 400);
        let e = ellipse(a, b, n);
        // Inscribed polygon area: n/2 a b sin(2 pi/n).
        let exact = 0.5 * n as f64 * a * b * (2.0 * PI / n as f64).sin();
        // Measured 6.9e-16; tolerance 2e-15 (2.9x).
        assert!((area(&e) - exact).abs() < 2e-15 * exact);
        assert!((area(&e) - PI * a * b).abs() < 1e-3 * PI * a * b);
        let m = second_moment(&e);
        // The continuum ellipse's moments, to the inscribed polygon's O(1/n^2).
        assert!((m[0][0] - PI * a.powi(3) * b / 4.0).abs() < 1e-3 * m[0][0]);
        assert!((m[1][1] - PI * a * b.powi(3) / 4.0).abs() < 1e-3 * m[1][1]);
        // Exact moments of the inscribed polygon: the affine image (x, y) ->
        // (a x, b y) of the regular n-gon on the unit circle, whose moments
        // are isotropic, I = n sin(th) (2 + cos th) / 24 with th = 2 pi / n
        // (each triangle (0, p_i, p_i+1) has polar moment sin th (2 + cos th) / 12).
        let th = 2.0 * PI / n as f64;
        let unit = n as f64 * th.sin() * (2.0 + th.cos()) / 24.0;
        let (ixx, iyy) = (a.powi(3) * b * unit, a * b.powi(3) * unit);
        let (ex, ey) = ((m[0][0] - ixx).abs() / ixx, (m[1][1] - iyy).abs() / iyy);
        println!(
            "second moments vs exact polygon: {ex:.1e} {ey:.1e}, I_xy {:.1e}",
            m[0][1].abs() / m[0][0]
        );
        // Measured 3.7e-16, 1.1e-15, tolerance 3e-15 (2.7x); I_xy (exactly 0)
        // 1.0e-17 of I_xx, tolerance 3e-17.
        assert!(ex < 3e-15 && ey < 3e-15, "{ex:e} {ey:e}");
        assert!(m[0][1].abs() < 3e-17 * m[0][0]);
        // Measured 7.9e-16 deg; tolerance 2.5e-15 deg (3.2x).
        assert!(inclination_deg(&e).abs() < 2.5e-15);
        let (l, s) = axis_lengths(&e);
        // Nodes sit on both axes' tips (n divisible by 4).
        println!(
            "axes: {:.1e} {:.1e}",
            (l - 2.0 * a).abs() / a,
            (s - 2.0 * b).abs() / b
        );
        // Measured 0 and 0; tolerance 1e-15 relative (a few ulps).
        assert!((l - 2.0 * a).abs() < 1e-15 * a && (s - 2.0 * b).abs() < 1e-15 * b);
        assert!(!is_concave(&e));
        // Perimeter (Ramanujan's approximation is ~1e-5 accurate here).
        let h = ((a - b) / (a + b)).powi(2);
        let ram = PI * (a + b) * (1.0 + 3.0 * h / (10.0 + (4.0 - 3.0 * h).sqrt()));
        assert!((perimeter(&e) - ram).abs() < 1e-4 * ram);

        for deg in [30.0, -45.0, 89.0, 90.0, 120.0] {
            let c = [7e-6, -2e-6];
            let r = place(&e, c, f64::to_radians(deg));
            let want: f64 = if deg > 90.0 { deg - 180.0 } else { deg };
            let (l2, s2) = axis_lengths(&r);
            let g = centroid(&r);
            // Measured over the five angles: inclination <= 2.5e-14 deg,
            // centroid <= 8.5e-22 m (1.2e-16 of |c|), area <= 1.0e-15,
            // axes <= 5.6e-16 relative; tolerances 2.8x .. 3x of those.
            assert!((inclination_deg(&r) - want).abs() < 7e-14, "{deg}");
            assert!((g[0] - c[0]).abs() < 2.5e-21 && (g[1] - c[1]).abs() < 2.5e-21);
            assert!((area(&r) - area(&e)).abs() < 3e-15 * area(&e));
            assert!((l2 - l).abs() < 1.5e-15 * l && (s2 - s).abs() < 1.5e-15 * s);
        }
        // Clockwise copy: negative area, same moments.
        let cw: Vec<_> = e.iter().rev().copied().collect();
        // Measured 6.9e-16; tolerance 2e-15 (2.9x).
        assert!((area(&cw) + area(&e)).abs() < 2e-15 * exact);
        assert!(second_moment(&cw)[0][0] > 0.0);
        assert!(!is_concave(&cw));
    }

    #[test]
    fn concavity_of_a_dented_shape() {
        // A peanut: r = 1 + 0.6 cos(2t) is concave near t = pi/2.
        let p: Vec<[f64; 2]> = (0..200)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / 200.0;
                let r = 1.0 + 0.6 * (2.0 * t).cos();
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        assert!(is_concave(&p));
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.5, 1.0], [0.0, 1.0]];
        assert!(!is_concave(&square));
        assert_eq!(area(&square), 1.0);
        assert_eq!(centroid(&square), [0.5, 0.5]);
        assert_eq!(area(&square[..2]), 0.0);
        assert_eq!(inclination_deg(&[]), 0.0);
    }
}

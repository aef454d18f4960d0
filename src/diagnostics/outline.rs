//! Measures of an outline (um) for the classification: axes, up-down
//! asymmetry, the marked node's phase round the body.

/// Centroid of the nodes (vertex mean, um).
pub fn vertex_centroid(pts: &[[f64; 2]]) -> [f64; 2] {
    let n = pts.len().max(1) as f64;
    let sx: f64 = pts.iter().map(|p| p[0]).sum();
    let sy: f64 = pts.iter().map(|p| p[1]).sum();
    [sx / n, sy / n]
}

/// Orientation (rad) of the nodes' second-moment long axis.
pub fn long_axis_angle(pts: &[[f64; 2]]) -> f64 {
    let c = vertex_centroid(pts);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    0.5 * (2.0 * sxy).atan2(sxx - syy)
}

/// Extent along the long axis and across it (um).
pub fn axes(pts: &[[f64; 2]]) -> (f64, f64) {
    if pts.is_empty() {
        return (0.0, 0.0);
    }
    let c = vertex_centroid(pts);
    let th = long_axis_angle(pts);
    let (cs, sn) = (th.cos(), th.sin());
    let (mut ulo, mut uhi, mut vlo, mut vhi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        let (u, v) = (dx * cs + dy * sn, -dx * sn + dy * cs);
        ulo = ulo.min(u);
        uhi = uhi.max(u);
        vlo = vlo.min(v);
        vhi = vhi.max(v);
    }
    (uhi - ulo, vhi - vlo)
}

/// Up-down asymmetry: the mean distance from each node mirrored about the
/// horizontal through the centroid to the nearest node, over the larger
/// extent (0 for a shape symmetric about that line; a parachute is, a
/// slipper is not). O(n^2) in the nodes (n <= 512).
pub fn updown_asymmetry(pts: &[[f64; 2]]) -> f64 {
    if pts.len() < 3 {
        return 0.0;
    }
    let c = vertex_centroid(pts);
    let span = |k: usize| {
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[k]), hi.max(p[k]))
            });
        hi - lo
    };
    let span = span(0).max(span(1));
    if span <= 0.0 {
        return 0.0;
    }
    let total: f64 = pts
        .iter()
        .map(|p| {
            let m = [p[0], 2.0 * c[1] - p[1]];
            pts.iter()
                .map(|q| (m[0] - q[0]).hypot(m[1] - q[1]))
                .fold(f64::INFINITY, f64::min)
        })
        .sum();
    total / pts.len() as f64 / span
}

/// Angle (rad) of node 0 about the centroid, relative to the long axis.
pub fn marked_node_phase(pts: &[[f64; 2]]) -> f64 {
    if pts.is_empty() {
        return 0.0;
    }
    let c = vertex_centroid(pts);
    (pts[0][1] - c[1]).atan2(pts[0][0] - c[0]) - long_axis_angle(pts)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ellipse(a: f64, b: f64, tilt: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let s = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                let (x, y) = (a * s.cos(), b * s.sin());
                [
                    10.0 + x * tilt.cos() - y * tilt.sin(),
                    5.0 + x * tilt.sin() + y * tilt.cos(),
                ]
            })
            .collect()
    }

    #[test]
    fn axes_and_angle_of_a_tilted_ellipse() {
        let e = ellipse(3.0, 1.0, 0.3, 200);
        let (l, s) = axes(&e);
        eprintln!(
            "axes {l} {s}, angle error {:e}",
            (long_axis_angle(&e) - 0.3).abs()
        );
        // Exact by construction (nodes on both axes' ends; the moments of
        // a symmetric node set): measured 8.9e-16 and 0 (1 ulp of 6, 0),
        // angle 1.7e-16 rad (3 ulp of 0.3); bounds of a few hundred ulp.
        assert!(
            (l - 6.0).abs() < 1e-13 && (s - 2.0).abs() < 1e-13,
            "{l} {s}"
        );
        assert!((long_axis_angle(&e) - 0.3).abs() < 1e-14);
    }

    #[test]
    fn an_upright_ellipse_is_symmetric_a_tilted_one_is_not() {
        // Mirrored nodes of a 200-node ellipse land on nodes: asymmetry
        // at rounding; tilted by 0.5 rad the mirror is another ellipse.
        eprintln!(
            "asymmetry upright {:e}, tilted {}",
            updown_asymmetry(&ellipse(3.0, 1.0, 0.0, 200)),
            updown_asymmetry(&ellipse(3.0, 1.0, 0.5, 200))
        );
        // Measured 3.5e-16 (of distances ~1): bound 1e-14, a rounding bound
        // (30x) for the mirrored nodes' other operations.
        assert!(updown_asymmetry(&ellipse(3.0, 1.0, 0.0, 200)) < 1e-14);
        assert!(updown_asymmetry(&ellipse(3.0, 1.0, 0.5, 200)) > 0.05);
    }
}

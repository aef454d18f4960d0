//! The rigid constraint's data: where its markers sit ([`MarkerLayout`],
//! [`body_markers`]), what a step found ([`ConstraintResult`]) and what it
//! carries to the next ([`ConstraintCarry`]) (split from `constraint.rs`
//! for length).

use crate::config::MARKER_SPACING_H_DEFAULT;
use crate::rigid::Shape;

/// Where the markers sit on a particle.
///
/// Boundary markers only (a shell): the fluid enclosed moves rigidly with
/// it because its viscous time `rho R^2 / mu` (under 1 us for R = 1 um) is
/// shorter than a step, and a neutrally buoyant body's inertia is that of
/// the fluid it encloses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerLayout {
    /// Arc-length spacing of the markers along the offset curve, in units of h.
    pub spacing_h: f64,
    /// Inward offset of the marker curve from the true boundary, in units of h:
    /// the effective hydrodynamic surface of a marker shell lies part of a
    /// kernel width outside it (calibrated, see `docs/issue10.md`).
    pub offset_h: f64,
}

impl MarkerLayout {
    /// The default, spacing [`MARKER_SPACING_H_DEFAULT`] (the config's
    /// `particle.N.marker_spacing_h`, where the choice is measured) and no
    /// offset: with no offset the 2:1 ellipse's Jeffery period matches the
    /// grid-converged one at 6.4 cells/um to 0.1 h of offset (measured,
    /// `docs/issue10.md`).
    pub const DEFAULT: MarkerLayout = MarkerLayout {
        spacing_h: MARKER_SPACING_H_DEFAULT,
        offset_h: 0.0,
    };
}

impl Default for MarkerLayout {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Body-frame marker positions (m) for `shape` on a grid of spacing `h` (m):
/// the boundary offset inward by `offset_h h` along the normal, resampled at
/// equal arc length with at most `spacing_h h` between markers, an even
/// count of them ([`marker_count`]).
pub fn body_markers(shape: &Shape, h: f64, layout: MarkerLayout) -> Vec<[f64; 2]> {
    body_markers_counted(shape, h, layout, None)
}

/// How many markers a shell of arc length `length` (m) takes at spacing at
/// most `spacing` (m): `ceil(length / spacing)`, at least 8, rounded up to
/// an even number. The markers sit at equal arc length from the outline's
/// first point, so an even count maps the shell of a centrally symmetric
/// body onto itself under a half-turn (marker `k` onto `k + N/2`), and, for
/// an outline that starts on an axis of mirror symmetry (the ellipse's and
/// the disk's), under both mirrors. An odd count (151 for the presets'
/// 7.7 um bodies at 12.8 cells/um) left the shell's two halves different:
/// the elliptic body's half-turn mean heights alternated by 0.0027 um there,
/// and not with the even 76 of 6.4 cells/um.
pub fn marker_count(length: f64, spacing: f64) -> usize {
    let n = ((length / spacing).ceil() as usize).max(8);
    n + n % 2
}

/// [`body_markers`] with the count given (a resumed run keeps the count its
/// checkpoint's markers have, whatever rule made it) or, for `None`, from
/// [`marker_count`].
pub fn body_markers_counted(
    shape: &Shape,
    h: f64,
    layout: MarkerLayout,
    count: Option<usize>,
) -> Vec<[f64; 2]> {
    // A fine counter-clockwise outline, its outward normals, the offset curve.
    let fine = 2048;
    let pts = shape.outline(fine);
    let n = pts.len();
    let off = layout.offset_h * h;
    let q: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = pts[(i + n - 1) % n];
            let b = pts[(i + 1) % n];
            let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
            let l = tx.hypot(ty);
            // Counter-clockwise: the outward normal is (t_y, -t_x).
            let (nx, ny) = (ty / l, -tx / l);
            [pts[i][0] - off * nx, pts[i][1] - off * ny]
        })
        .collect();
    let seg: Vec<f64> = (0..n)
        .map(|i| {
            let b = q[(i + 1) % n];
            (b[0] - q[i][0]).hypot(b[1] - q[i][1])
        })
        .collect();
    let total: f64 = seg.iter().sum();
    let count = count.unwrap_or_else(|| marker_count(total, layout.spacing_h * h));
    let mut out = Vec::with_capacity(count);
    let (mut edge, mut start) = (0usize, 0.0);
    for k in 0..count {
        let s = total * k as f64 / count as f64;
        while edge + 1 < n && start + seg[edge] < s {
            start += seg[edge];
            edge += 1;
        }
        let t = ((s - start) / seg[edge]).clamp(0.0, 1.0);
        let (a, b) = (q[edge], q[(edge + 1) % n]);
        out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
    }
    out
}

/// What one constrained step found.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ConstraintResult {
    /// `V^{n+1}` (m/s).
    pub velocity: [f64; 2],
    /// `omega^{n+1}` (rad/s).
    pub omega: f64,
    /// `sum lambda` (N/m): the wall force when free, plus the holding force
    /// (y) in horizontal mode.
    pub lambda_force: [f64; 2],
    /// `sum (X_m - G) x lambda` (N).
    pub lambda_torque: f64,
    /// The external (wall) force of the balance (N/m).
    pub wall_force: [f64; 2],
    /// The external (wall) torque of the balance (N).
    pub wall_torque: f64,
}

impl ConstraintResult {
    /// The force and torque sums times `k` (the motion as it is).
    pub(super) fn scaled(self, k: f64) -> Self {
        Self {
            lambda_force: self.lambda_force.map(|f| k * f),
            lambda_torque: k * self.lambda_torque,
            wall_force: self.wall_force.map(|f| k * f),
            wall_torque: k * self.wall_torque,
            ..self
        }
    }

    /// The sums' mean with `other`'s, at this one's motion.
    pub(super) fn mean_with(self, other: Self) -> Self {
        let m = |a: f64, b: f64| 0.5 * (a + b);
        Self {
            lambda_force: [
                m(self.lambda_force[0], other.lambda_force[0]),
                m(self.lambda_force[1], other.lambda_force[1]),
            ],
            lambda_torque: m(self.lambda_torque, other.lambda_torque),
            wall_force: [
                m(self.wall_force[0], other.wall_force[0]),
                m(self.wall_force[1], other.wall_force[1]),
            ],
            wall_torque: m(self.wall_torque, other.wall_torque),
            ..self
        }
    }
}

/// What the trapezoidal constraint carries from one step to the next (and
/// a checkpoint holds): the last step's markers (m), its multipliers
/// `lambda^n` (N/m) and their sums.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ConstraintCarry {
    /// World markers (m) of the last step.
    pub markers: Vec<[f64; 2]>,
    /// Their forces `lambda^n` (N/m, on the fluid).
    pub lambda: Vec<[f64; 2]>,
    /// Their sums and the motion found.
    pub last: Option<ConstraintResult>,
}

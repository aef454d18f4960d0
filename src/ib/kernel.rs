//! Regularised one-dimensional delta kernels of support `|r| < 2` (grid units)
//! and the two-dimensional tensor-product delta function.
//!
//! Moment properties (sums over the integer points `i`, any real offset `r`):
//!
//! * both kernels: `sum_i phi(r - i) = 1` exactly (partition of unity);
//! * [`KernelKind::Standard4`] (Peskin's 4-point kernel): also
//!   `sum_i (r - i) phi(r - i) = 0` exactly, so interpolation reproduces
//!   linear fields and spreading conserves torque on the grid;
//! * [`KernelKind::Cosine4`]: the first moment is **not** zero. With
//!   `f = r - floor(r)` it equals `m1(f) = f - 1/2 + (cos(pi f/2) - sin(pi f/2))/2`,
//!   which vanishes at `f = 0, 1/2, 1` and has `|m1| <= COSINE4_FIRST_MOMENT_BOUND`
//!   (≈ 0.021088 grid cells, attained at `f ≈ 0.2133` and `f ≈ 0.7867`).

use super::IbError;
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Largest absolute first moment `|sum_i (r - i) phi(r - i)|` of the cosine
/// kernel, in grid units (see the module docs; computed numerically).
pub const COSINE4_FIRST_MOMENT_BOUND: f64 = 0.021_09;

/// Which regularised delta kernel to use (a config choice, `ib.kernel`).
pub use crate::config::KernelKind;

impl KernelKind {
    /// Parse `"cosine4"` or `"standard4"` (case-insensitive, surrounding blanks ignored).
    pub fn parse(s: &str) -> Result<Self, IbError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "cosine4" => Ok(Self::Cosine4),
            "standard4" => Ok(Self::Standard4),
            _ => Err(IbError::UnknownKernel(s.to_string())),
        }
    }

    /// The name accepted by [`KernelKind::parse`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Cosine4 => "cosine4",
            Self::Standard4 => "standard4",
        }
    }
}

impl FromStr for KernelKind {
    type Err = IbError;
    fn from_str(s: &str) -> Result<Self, IbError> {
        Self::parse(s)
    }
}

impl fmt::Display for KernelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Cosine kernel `phi(r) = (1 + cos(pi r / 2)) / 4` for `|r| < 2`, else 0.
/// `r` in grid units (dimensionless); the value is dimensionless.
#[inline]
pub fn phi_cosine4(r: f64) -> f64 {
    let a = r.abs();
    if a < 2.0 {
        0.25 * (1.0 + (0.5 * PI * a).cos())
    } else {
        0.0
    }
}

/// Peskin's 4-point kernel, `r` in grid units, dimensionless value:
/// `(3 - 2|r| + sqrt(1 + 4|r| - 4 r^2)) / 8` for `|r| <= 1`,
/// `(5 - 2|r| - sqrt(-7 + 12|r| - 4 r^2)) / 8` for `1 < |r| < 2`, else 0.
#[inline]
pub fn phi_standard4(r: f64) -> f64 {
    let a = r.abs();
    if a <= 1.0 {
        (3.0 - 2.0 * a + (1.0 + 4.0 * a - 4.0 * a * a).max(0.0).sqrt()) * 0.125
    } else if a < 2.0 {
        (5.0 - 2.0 * a - (-7.0 + 12.0 * a - 4.0 * a * a).max(0.0).sqrt()) * 0.125
    } else {
        0.0
    }
}

/// One-dimensional kernel `phi(kind, r)`, `r` in grid units, support `|r| < 2`.
#[inline]
pub fn phi(kind: KernelKind, r: f64) -> f64 {
    match kind {
        KernelKind::Cosine4 => phi_cosine4(r),
        KernelKind::Standard4 => phi_standard4(r),
    }
}

/// Two-dimensional regularised delta `delta_h(x, y) = phi(x/h) phi(y/h) / h^2`
/// (1/m^2) for offsets `x`, `y` (m) and grid spacing `h` (m).
#[inline]
pub fn delta_h(kind: KernelKind, x: f64, y: f64, h: f64) -> f64 {
    phi(kind, x / h) * phi(kind, y / h) / (h * h)
}

/// The four kernel weights for a point at coordinate `s` (grid units, relative
/// to the lattice whose point `i` sits at `s = i`): returns the first lattice
/// index `i0 = floor(s) - 1` and `w[m] = phi(s - (i0 + m))`, `m in 0..4`.
/// These four points cover the whole support `|s - i| < 2`.
#[inline]
pub fn weights(kind: KernelKind, s: f64) -> (i64, [f64; 4]) {
    let fl = s.floor();
    let f = s - fl; // in [0, 1)
    let w = [
        phi(kind, f + 1.0),
        phi(kind, f),
        phi(kind, f - 1.0),
        phi(kind, f - 2.0),
    ];
    (fl as i64 - 1, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testutil::Lcg;

    fn moments(kind: KernelKind, r: f64) -> (f64, f64) {
        let base = r.floor() as i64;
        let (mut m0, mut m1) = (0.0, 0.0);
        for i in base - 3..=base + 3 {
            let d = r - i as f64;
            m0 += phi(kind, d);
            m1 += d * phi(kind, d);
        }
        (m0, m1)
    }

    #[test]
    fn parse_and_name_round_trip() {
        for k in [KernelKind::Cosine4, KernelKind::Standard4] {
            assert_eq!(KernelKind::parse(k.name()), Ok(k));
            assert_eq!(k.to_string().parse::<KernelKind>(), Ok(k));
        }
        assert_eq!(KernelKind::parse(" Standard4 "), Ok(KernelKind::Standard4));
        assert!(matches!(
            KernelKind::parse("gauss"),
            Err(IbError::UnknownKernel(_))
        ));
    }

    #[test]
    fn kernels_are_continuous_and_compact() {
        for k in [KernelKind::Cosine4, KernelKind::Standard4] {
            eprintln!(
                "{k:?}: jump at 1 {:e}, phi(2-) {:e}",
                (phi(k, 1.0 - 1e-12) - phi(k, 1.0 + 1e-12)).abs(),
                phi(k, 2.0 - 1e-12).abs()
            );
            // Not rounding: the jump across r = 1 +- 1e-12 is phi'(1) x 2e-12,
            // measured 7.9e-13 (cosine4) and 1.0e-12 (standard4); bound 3e-12
            // (3x); a kernel discontinuous at 1 gives O(1e-2).
            assert!((phi(k, 1.0 - 1e-12) - phi(k, 1.0 + 1e-12)).abs() < 3e-12);
            assert!(phi(k, 2.0 - 1e-12).abs() < 1e-5);
            assert_eq!(phi(k, 2.0), 0.0);
            assert_eq!(phi(k, -2.5), 0.0);
            assert_eq!(phi(k, 0.3), phi(k, -0.3));
        }
        assert_eq!(phi_standard4(0.0), 0.5);
        assert_eq!(phi_cosine4(0.0), 0.5);
        assert_eq!(phi_standard4(1.0), 0.25);
    }

    /// Moments at 20000 random offsets in [-20, 20) plus the offsets
    /// `k/64` (every sixty-fourth of a cell, where the stencil changes at
    /// the integers), and the second-order sums: `sum_i phi(r - i)^2 = 3/8`
    /// for the standard kernel (Peskin's defining condition), and for the
    /// cosine kernel the closed form of its (non-constant) second moment
    /// `m2(f) = f^2 - f + 3/2 - f sin(pi f/2) + (f - 1) cos(pi f/2)`.
    #[test]
    fn partition_of_unity_and_first_moment() {
        let mut rng = Lcg(12345);
        let mut worst_cos = 0.0_f64;
        // Worst errors: standard m0, m1, sum phi^2; cosine m0, m1, m2.
        let mut w = [0.0_f64; 6];
        let offsets: Vec<f64> = (0..20000)
            .map(|_| (rng.next() - 0.5) * 40.0)
            .chain((-256..=256).map(|k| k as f64 / 64.0))
            .collect();
        for &r in &offsets {
            let (m0, m1) = moments(KernelKind::Standard4, r);
            let base = r.floor() as i64;
            let sq: f64 = (base - 3..=base + 3)
                .map(|i| phi(KernelKind::Standard4, r - i as f64).powi(2))
                .sum();
            w[0] = w[0].max((m0 - 1.0).abs());
            w[1] = w[1].max(m1.abs());
            w[2] = w[2].max((sq - 0.375).abs());
            let (c0, c1) = moments(KernelKind::Cosine4, r);
            let c2: f64 = (base - 3..=base + 3)
                .map(|i| (r - i as f64).powi(2) * phi(KernelKind::Cosine4, r - i as f64))
                .sum();
            // Closed forms of the cosine kernel's first and second moments.
            let f = r - r.floor();
            let (s, c) = (0.5 * PI * f).sin_cos();
            let exact1 = f - 0.5 + 0.5 * (c - s);
            let exact2 = f * f - f + 1.5 - f * s + (f - 1.0) * c;
            w[3] = w[3].max((c0 - 1.0).abs());
            w[4] = w[4].max((c1 - exact1).abs());
            w[5] = w[5].max((c2 - exact2).abs());
            assert!(c1.abs() <= COSINE4_FIRST_MOMENT_BOUND);
            worst_cos = worst_cos.max(c1.abs());
        }
        println!(
            "standard4: m0 {:.1e}, m1 {:.1e}, sum phi^2 {:.1e}; cosine4: m0 {:.1e}, m1 {:.1e}, m2 {:.1e}",
            w[0], w[1], w[2], w[3], w[4], w[5]
        );
        // Measured: standard4 m0 2.2e-16, m1 1.9e-16, sum phi^2 - 3/8
        // 1.7e-16; cosine4 m0 2.2e-16, m1 2.4e-16 and m2 5.6e-16 from their
        // closed forms (a few ulps of sums of four terms); tolerances 5e-16
        // and, for m2 (terms up to 4), 1.5e-15 (2.1x .. 2.9x).
        assert!(
            w[0] < 5e-16 && w[1] < 5e-16 && w[2] < 5e-16,
            "standard4 {w:?}"
        );
        assert!(
            w[3] < 5e-16 && w[4] < 5e-16 && w[5] < 1.5e-15,
            "cosine4 {w:?}"
        );
        // The bound is sharp: random sampling gets close to it.
        assert!(worst_cos > 0.0210, "{worst_cos}");
        // And the maximum sits where d m1/df = 1 - pi/4 (sin + cos) = 0.
        let f = (2.0 / PI) * ((4.0 / PI / 2f64.sqrt()).asin() - PI / 4.0);
        let m = f - 0.5 + 0.5 * ((0.5 * PI * f).cos() - (0.5 * PI * f).sin());
        assert!((m - 0.021_088).abs() < 1e-6, "{m} at {f}");
    }

    #[test]
    fn weights_match_phi() {
        let mut rng = Lcg(7);
        let (mut ws, mut wp) = (0.0_f64, 0.0_f64);
        for _ in 0..1000 {
            let s = (rng.next() - 0.5) * 20.0;
            for k in [KernelKind::Cosine4, KernelKind::Standard4] {
                let (i0, w) = weights(k, s);
                let sum: f64 = w.iter().sum();
                ws = ws.max((sum - 1.0).abs());
                // Rounding: measured 2.2e-16 (1 ulp of 1). Bound 3e-15: the
                // rounding of four weights (polynomials, square roots,
                // cosines) and their sum, ~14 ulp of 1, with room for other
                // libm and FMA paths; a wrong weight gives O(1e-2).
                assert!((sum - 1.0).abs() < 3e-15);
                for (m, wm) in w.iter().enumerate() {
                    wp = wp.max((*wm - phi(k, s - (i0 + m as i64) as f64)).abs());
                    // Rounding: measured 0 (the same formulas). Bound 1e-15,
                    // ~10 ulp of phi <= 0.5, for another evaluation order; a
                    // wrong offset gives O(1e-2).
                    assert!((*wm - phi(k, s - (i0 + m as i64) as f64)).abs() < 1e-15);
                }
                // Points outside the four carry no weight.
                assert_eq!(phi(k, s - (i0 - 1) as f64), 0.0);
                assert_eq!(phi(k, s - (i0 + 4) as f64), 0.0);
            }
        }
        let h = 0.1;
        let d = delta_h(KernelKind::Standard4, 0.0, 0.0, h);
        eprintln!(
            "sum {ws:e}, weight vs phi {wp:e}, delta_h {:e}",
            (d - 25.0).abs()
        );
        // Rounding: delta_h(0, 0) = phi(0)^2 / h^2 = 25 with h = 0.1 inexact
        // in binary: measured 3.6e-15 (1 ulp of 25). Bound 4e-14 (~11 ulp);
        // a wrong power of h gives O(1).
        assert!((d - 25.0).abs() < 4e-14);
    }
}

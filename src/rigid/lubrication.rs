//! Squeeze-film lubrication between a rigid particle and a wall: the part
//! of the gap's resistance the grid cannot resolve.
//!
//! A boundary of local radius of curvature `R` (m) moving towards (or away
//! from) a plane wall with velocity `w` (m/s) along the wall normal, at a
//! gap `d << R`, squeezes the fluid out of the gap; 2D lubrication theory
//! (gap `d + x^2 / 2R`, flux `q = -h^3 p' / 12 mu = w x`, force `int p dx`,
//! `int t^2 / (1 + t^2)^3 dt = pi / 8`) gives the force per unit depth
//!
//! ```text
//! F = -zeta(d) w,     zeta(d) = 3 sqrt(2) pi mu (R / d)^{3/2}      (N s/m^2)
//! ```
//!
//! The grid resolves the flow in a gap of a few cells; below the cutoff
//! `d_c` the correction adds the unresolved rest (the form of Nguyen & Ladd
//! 2002 for lattice-Boltzmann suspensions):
//!
//! ```text
//! zeta_c(d) = 3 sqrt(2) pi mu [(R / max(d, f d_c))^{3/2} - (R / d_c)^{3/2}]   for d < d_c, else 0
//! ```
//!
//! with the floor `f = FLOOR` (the resistance stops growing below `f d_c`,
//! so the linear system stays well scaled; the wall repulsion is the
//! backstop there). Only the normal (squeeze) part, the `d^{-3/2}`
//! singularity, is corrected; the sliding part (`d^{-1/2}` in 2D) is left
//! to the grid. The default cutoff is the repulsion's default range, 2 h:
//! the marker kernel's support (2 h) touches the wall there, so the grid's
//! gap flow stops being resolved (a choice, not a calibration; the settled
//! heights' dependence on it is measured in `docs/issue10.md`).

use super::{RigidError, positive};
use std::f64::consts::{PI, SQRT_2};

/// The squeeze-film correction of one particle (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lubrication {
    /// Dynamic viscosity `mu` (Pa s).
    pub viscosity: f64,
    /// Cutoff gap `d_c` (m): no correction at or above it.
    pub cutoff: f64,
}

impl Lubrication {
    /// `3 sqrt(2) pi`, the 2D squeeze-film coefficient.
    pub const COEFFICIENT: f64 = 3.0 * SQRT_2 * PI;

    /// Fraction of the cutoff below which the resistance stops growing.
    pub const FLOOR: f64 = 0.05;

    /// A correction for viscosity `viscosity` (Pa s) below the gap `cutoff`
    /// (m), both positive and finite.
    pub fn new(viscosity: f64, cutoff: f64) -> Result<Self, RigidError> {
        Ok(Self {
            viscosity: positive("lubrication viscosity", viscosity)?,
            cutoff: positive("lubrication cutoff", cutoff)?,
        })
    }

    /// The full 2D squeeze-film resistance `3 sqrt(2) pi mu (R/d)^{3/2}`
    /// (N s/m^2) at gap `d` (m) for a boundary of radius of curvature
    /// `radius` (m).
    pub fn squeeze(&self, d: f64, radius: f64) -> f64 {
        Self::COEFFICIENT * self.viscosity * (radius / d).powf(1.5)
    }

    /// The correction `zeta_c(d)` (N s/m^2, >= 0; see the module docs); 0
    /// at or above the cutoff and for a non-positive radius (a flat or
    /// concave contact).
    pub fn resistance(&self, d: f64, radius: f64) -> f64 {
        if d >= self.cutoff || radius.is_nan() || radius <= 0.0 {
            return 0.0;
        }
        let floored = d.max(Self::FLOOR * self.cutoff);
        self.squeeze(floored, radius) - self.squeeze(self.cutoff, radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resistance_is_the_unresolved_rest_of_the_squeeze_film() {
        let l = Lubrication::new(1.2e-3, 0.3e-6).unwrap();
        let r = 1.0e-6;
        assert_eq!(l.resistance(0.3e-6, r), 0.0);
        assert_eq!(l.resistance(1.0e-6, r), 0.0);
        assert_eq!(l.resistance(0.1e-6, -1.0), 0.0);
        // At d = d_c / 4: 3 sqrt(2) pi mu R^1.5 (d^-1.5 - d_c^-1.5).
        let d = 0.075e-6;
        let want = 3.0 * 2f64.sqrt() * PI * 1.2e-3 * ((r / d).powf(1.5) - (r / 0.3e-6).powf(1.5));
        assert!((l.resistance(d, r) - want).abs() < 1e-12 * want);
        // Grows as the gap closes, continuous at the cutoff, capped at the floor.
        assert!(l.resistance(0.05e-6, r) > l.resistance(0.1e-6, r));
        assert!(l.resistance(0.2999999e-6, r) < 1e-6 * l.resistance(0.1e-6, r));
        assert_eq!(l.resistance(1e-9, r), l.resistance(0.015e-6, r));
        assert!(Lubrication::new(0.0, 1.0).is_err());
        assert!(Lubrication::new(1e-3, f64::NAN).is_err());
    }
}

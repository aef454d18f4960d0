//! A neutrally buoyant rigid particle, as mechanics only (it knows nothing of
//! the fluid):
//!
//! * [`shape`]: body-frame geometry (signed distance and its bounds, area,
//!   second moment, outline);
//! * [`particle`]: the particle's state, motion modes, Newton's law for the
//!   hydrodynamic force, the motion update and the wall repulsion;
//! * [`lubrication`]: the squeeze-film correction in a sub-grid wall gap.
//!
//! Its coupling to the fluid (the distributed Lagrange (DLM) /
//! fictitious-domain method, as the rigid projection) lives in
//! `coupling::projection`.
//!
//! SI units throughout; areas, masses, forces and torques are per unit depth.

pub mod lubrication;
pub mod particle;
pub mod shape;

pub use lubrication::Lubrication;
pub use particle::{Motion, Particle, WallLoad, WallRepulsion};
pub use shape::Shape;

/// Bad input to the rigid-particle module.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigidError {
    /// A size or parameter that must be positive and finite was not.
    #[error("{what} must be positive and finite, got {value}")]
    NotPositive {
        /// Which quantity.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A value that must be finite was not.
    #[error("{what} must be finite, got {value}")]
    NotFinite {
        /// Which quantity.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// An ellipse whose long axis is not along the body x axis.
    #[error("ellipse semi-axis a = {a} (along x, the long axis) must be >= b = {b}")]
    EllipseNotLongAlongX {
        /// Semi-axis along x (m).
        a: f64,
        /// Semi-axis along y (m).
        b: f64,
    },
    /// The stand-in resting shape cannot have this area with this long axis.
    #[error(
        "no ellipse has long axis {long_axis} m and area {area} m^2 (area must be <= pi (L/2)^2 = {max_area} m^2)"
    )]
    StandinTooRound {
        /// Requested long axis (m).
        long_axis: f64,
        /// Requested area (m^2).
        area: f64,
        /// Largest possible area, that of the disk (m^2).
        max_area: f64,
    },
    /// A polygon with fewer than three vertices.
    #[error("a polygon needs at least 3 vertices, got {0}")]
    PolygonTooFewPoints(usize),
    /// A polygon with (numerically) zero area.
    #[error("polygon has (near) zero area {0} m^2")]
    PolygonDegenerate(f64),
    /// A polygon whose edges `i` and `j` cross.
    #[error("polygon is not simple: edges {0} and {1} intersect")]
    PolygonSelfIntersecting(usize, usize),
    /// The particle (plus the smoothing margin) is not smaller than the periodic box.
    #[error(
        "particle extent {extent} m (with smoothing margin) does not fit the period {period} m"
    )]
    ParticleTooLarge {
        /// Extent of the particle's bounding box plus margins (m).
        extent: f64,
        /// Box period along that axis (m).
        period: f64,
    },
    /// A velocity field whose shape does not match the grid the stencil was built on.
    #[error("{which} field is {found_nx} x {found_rows}, expected {nx} x {rows}")]
    FieldShape {
        /// `"u"` or `"v"`.
        which: &'static str,
        /// Columns found.
        found_nx: usize,
        /// Rows found.
        found_rows: usize,
        /// Columns expected.
        nx: usize,
        /// Rows expected.
        rows: usize,
    },
    /// The rigid least-squares system is singular (the particle covers too few grid points).
    #[error("rigid projection is singular: the particle covers too few grid points ({points})")]
    SingularProjection {
        /// Stencil entries with chi > 0.
        points: usize,
    },
    /// The rigid constraint's marker system is singular or not finite.
    #[error(
        "rigid constraint: the system for the {markers} markers' forces is singular or not finite \
         (the motion went unstable, or the body reached a wall); a smaller time.dt_ms may help"
    )]
    SingularConstraint {
        /// Markers on the particle.
        markers: usize,
    },
    /// A projection asked for before any stencil was built.
    #[error("rigid projector used before its stencil was built")]
    NoStencil,
    /// The particle is too close to (or through) a wall.
    #[error("particle clearance to the walls is {clearance} m, needs at least {needed} m")]
    DoesNotFit {
        /// Smallest distance from the outline to a wall (m); negative if it crosses.
        clearance: f64,
        /// The required clearance (the wall-repulsion range) (m).
        needed: f64,
    },
}

/// Check that `value` is positive and finite.
pub(crate) fn positive(what: &'static str, value: f64) -> Result<f64, RigidError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(RigidError::NotPositive { what, value })
    }
}

/// Check that `value` is finite.
pub(crate) fn finite(what: &'static str, value: f64) -> Result<f64, RigidError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(RigidError::NotFinite { what, value })
    }
}

//! Tsubota's two-dimensional spring model of the red-cell membrane, as
//! mechanics only (it knows nothing of the fluid):
//!
//! * [`model`]: constitutive laws, energies, exact forces and the stiffness;
//! * [`geometry`]: area, centroid, perimeter, inclination, placement;
//! * [`mod@rest_shape`]: the deflated resting shape by energy minimisation;
//! * [`cell`]: a cell as an immersed body (nodes, forces, velocities, the
//!   transfer to and from the grid through `ib`, the explicit node update).
//!
//! Its coupling to the fluid lives in `coupling` (explicit IB, the step
//! mobility, the semi-implicit step); the resting shape made by deflation in
//! the fluid in `rest_ib`.

pub mod cell;
pub mod geometry;
pub mod model;
pub mod rest_shape;

pub use model::{Energies, MembraneParams, capillary_number, energies, forces, stiffness};
pub use rest_shape::{RestShape, RestShapeOptions, rest_shape, rest_shape_with};

/// Errors of the membrane model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MembraneError {
    /// A parameter outside its valid range.
    #[error("invalid membrane parameter {name} = {value}: {why}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        why: &'static str,
    },
    /// A slice of the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    LengthMismatch {
        /// Which argument.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length it must have.
        expected: usize,
    },
    /// Coincident nodes, a spring folded back on itself, or non-finite input.
    #[error("degenerate membrane polygon at node {node}: {why}")]
    Degenerate {
        /// Node index.
        node: usize,
        /// What went wrong.
        why: &'static str,
    },
    /// The rest-shape minimiser did not converge.
    #[error(
        "rest-shape minimiser did not converge after {iterations} iterations (|F|max = {grad_norm:e} N/m)"
    )]
    NoConvergence {
        /// Iterations done.
        iterations: usize,
        /// Final largest node force (N/m).
        grad_norm: f64,
    },
}

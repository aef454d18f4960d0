//! Immersed boundary coupling: regularised delta kernels ([`kernel`]) and the
//! spreading / interpolation operators between Lagrangian membrane nodes and the
//! MAC grid ([`transfer`]).

pub mod kernel;
pub mod transfer;

pub use kernel::{KernelKind, delta_h, phi};
pub use transfer::{
    Comp, Stencil, interpolate, min_wall_distance, row_of, spread, stencil, support_hits_wall,
};

/// Errors of the immersed-boundary operators.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IbError {
    /// A kernel name that is neither `"cosine4"` nor `"standard4"`.
    #[error("unknown IB kernel {0:?} (expected \"cosine4\" or \"standard4\")")]
    UnknownKernel(String),
    /// Two slices that must have the same length do not.
    #[error("{what} has length {got}, expected {expected}")]
    LengthMismatch {
        /// Which argument.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length it must have.
        expected: usize,
    },
    /// A field whose shape does not match the grid.
    #[error(
        "field {what} is {got_nx} x {got_rows} (stride/len inconsistent or wrong shape), grid needs {nx} x {rows}"
    )]
    FieldShape {
        /// Which field.
        what: &'static str,
        /// Its columns.
        got_nx: usize,
        /// Its rows.
        got_rows: usize,
        /// Columns the grid needs.
        nx: usize,
        /// Rows the grid needs.
        rows: usize,
    },
    /// A node position that is NaN or infinite.
    #[error("node {index} has a non-finite position")]
    NonFiniteNode {
        /// Index of the node.
        index: usize,
    },
    /// A node force that is NaN or infinite.
    #[error("node {index} has a non-finite force")]
    NonFiniteForce {
        /// Index of the node.
        index: usize,
    },
}

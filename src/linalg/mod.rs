//! Generic linear algebra the physics needs, kept out of the physics files:
//! dense LU with partial pivoting ([`lu`]) and Cholesky solves
//! ([`mod@cholesky`]). The fluid's tridiagonal (Thomas) solves stay with the fast
//! solvers in `fluid::fast_solver`: they are batched over wavenumbers and
//! fused with the FFT sweeps, which no generic routine could be.

pub mod cholesky;
pub mod lu;

pub use cholesky::{cholesky, cholesky_solve, solve_spd};
pub use lu::DenseLu;

//! Incompressible Navier–Stokes on the MAC grid: the projection step, the
//! fast direct elliptic solvers it rests on, and the advection term.
//!
//! Files, from the data to the step's versions and what they rest on:
//! - `types.rs`: [`FluidParams`], [`FluidState`], the Poiseuille helpers;
//! - `diagnostics.rs`: [`divergence_max`], [`mean_profile`], and the samples of
//!   the field outputs ([`cell_centre_velocity`], [`vorticity_centres`], [`zero_mean_cells`]);
//! - `solver.rs`: [`FluidSolver`], what the rest of the crate calls (construction,
//!   step dispatch, ghosts, pressure) and the explicit right-hand side;
//! - `reference.rs`: the scheme, and the step pass by pass (the reference version);
//! - `fused.rs`: the step between walls fused into three sweeps, one thread;
//! - `split.rs`: the same on two bands of rows in parallel;
//! - `kernels.rs`: the SIMD row kernels of the fused and split sweeps;
//! - [`advection`]: the advection term and the right-hand-side rows;
//! - [`fast_solver`]: row FFTs and the factored solves along y;
//! - `simd.rs`, `team.rs`: vector lanes and AVX2 dispatch; the two-thread barrier.
//! - `step_tests.rs`: tests that the versions of the step agree.

pub mod advection;
mod diagnostics;
pub mod fast_solver;
mod fused;
mod kernels;
mod reference;
mod simd;
mod solver;
mod split;
#[cfg(test)]
mod step_tests;
mod team;
mod types;

pub use diagnostics::{
    cell_centre_velocity, divergence_max, mean_profile, vorticity_centres, zero_mean_cells,
};
pub use solver::FluidSolver;
pub use types::{
    FluidParams, FluidSnapshot, FluidState, PressurePredictor, body_force_for_u_max,
    poiseuille_u_max,
};

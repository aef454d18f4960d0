//! Incompressible Navier–Stokes on the MAC grid: the projection step, the
//! fast direct elliptic solvers it rests on, and the advection term.

pub mod advection;
pub mod fast_solver;
mod simd;
pub mod step;
mod team;

pub use step::{
    FluidParams, FluidSolver, FluidState, body_force_for_u_max, divergence_max, mean_profile,
    poiseuille_u_max,
};

//! rbcflow: a red blood cell and a rigid particle in 2D Poiseuille flow.
//!
//! Modules follow the model (the README's *Layout* section), bottom to top;
//! each uses only the ones below it:
//!
//! * [`grid`] (MAC grid and fields), [`linalg`] (dense LU, Cholesky),
//!   [`config`] (typed config, the paper's constants);
//! * mechanics: [`fluid`] (the projection step, fast solvers, advection),
//!   [`ib`] (delta kernels, spread / interpolate), [`membrane`] (the spring
//!   model, resting shapes), [`rigid`] (shapes, the particle, wall repulsion);
//! * [`coupling`]: every body–fluid scheme (explicit IB, the step mobility and
//!   its Green's table, the semi-implicit membrane step, the rigid projection);
//! * [`diagnostics`] (history rows, outlines), [`setup`] (config -> model
//!   objects, the time-step policy);
//! * [`simulation`] (the time loop), [`io`] (output files), [`rest_ib`] (the
//!   resting shape by deflation in the fluid), [`presets`] (the paper's
//!   cases);
//! * [`sweep`] (parameter sweeps: specs, points, Slurm, tables);
//! * [`cli`] (subcommands, exit codes), then the binary.

pub mod cli;
pub mod config;
pub mod coupling;
pub mod diagnostics;
pub mod fluid;
pub mod grid;
pub mod ib;
pub mod io;
pub mod linalg;
pub mod membrane;
pub mod presets;
pub mod reproduce;
pub mod rest_ib;
pub mod rigid;
pub mod setup;
pub mod simulation;
pub mod sweep;
#[cfg(test)]
mod testutil;

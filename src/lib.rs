//! rbcflow: a red blood cell and a rigid particle in 2D Poiseuille flow.
//!
//! Modules follow the model (see `../shared/spec/MODEL.md`), bottom to top:
//! [`grid`] and fields, [`config`], [`fluid`] (projection step, fast solvers),
//! [`presets`], [`io`], [`simulation`] (the coupled time loop), [`cli`].

pub mod cli;
pub mod config;
pub mod diagnostics;
pub mod fluid;
pub mod grid;
pub mod ib;
pub mod io;
pub mod membrane;
pub mod presets;
pub mod rest_ib;
pub mod rigid;
pub mod simulation;
#[cfg(test)]
mod testutil;

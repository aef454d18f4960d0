//! rbcflow: a red blood cell and a rigid particle in 2D Poiseuille flow.
//!
//! Modules follow the model (see `../shared/spec/MODEL.md`): [`grid`] and
//! fields, [`fluid`] (projection step, fast solvers), and the layers above.

pub mod fluid;
pub mod grid;

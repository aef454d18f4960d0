//! `rbcflow sweep --slurm` and `--collect`: the array job script and the
//! results table (the mechanics in [`crate::sweep::slurm`] and
//! [`crate::sweep::collect`]).

use super::CliError;
use super::sweep::SweepArgs;
use crate::sweep::{Layout, Point, SweepSpec};
use anyhow::Result;

/// `--collect`.
pub(super) fn collect(_spec: &SweepSpec, _points: &[Point], _layout: &Layout) -> Result<i32> {
    Err(CliError::Input("--collect is not written yet".into()).into())
}

/// `--slurm`.
pub(super) fn slurm(
    _args: &SweepArgs,
    _spec: &SweepSpec,
    _base: &str,
    _points: &[Point],
    _layout: &Layout,
) -> Result<i32> {
    Err(CliError::Input("--slurm is not written yet".into()).into())
}

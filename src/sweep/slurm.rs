//! `rbcflow sweep --slurm`: the sweep as a Slurm array job script.

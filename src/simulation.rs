//! The coupled time loop: bodies <-> fluid, output cadence, stop conditions.
//!
//! Per step: the bodies give their forces (cells: spread membrane forces), the
//! fluid takes a projection step with them, the bodies take the new velocity
//! back (cells: interpolate and move the nodes; particles: the rigid
//! projection of the fictitious-domain method, then their motion).

use crate::config::{Config, ConfigError, Derived};
use crate::fluid::step::{divergence_max, mean_profile};
use crate::fluid::{FluidParams, FluidSolver, FluidState};
use crate::grid::{Field, Grid};
use crate::io::{HistoryRow, IoError, Recorder};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Reached `time.end_ms`.
    Completed,
    /// Stopped because the solution blew up (non-finite or runaway velocity).
    Diverged,
    /// Stopped by the user (Ctrl-C).
    Interrupted,
}

/// Errors of a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Bad configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Output failed.
    #[error(transparent)]
    Io(#[from] IoError),
}

/// Per-body summary facts.
#[derive(Debug, Clone, Serialize, Default)]
pub struct BodySummary {
    /// Body name.
    pub body: String,
    /// Capillary number `mu G_r R0^3 / B` (cells only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capillary_number: Option<f64>,
    /// Final mass centre (um).
    pub final_center_um: [f64; 2],
    /// Final inclination (degrees).
    pub final_angle_deg: f64,
}

/// The contents of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Case name.
    pub case: String,
    /// How the run ended.
    pub status: RunStatus,
    /// Why it stopped early, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// Steps taken.
    pub steps: u64,
    /// Time step (ms).
    pub dt_ms: f64,
    /// Requested end time (ms).
    pub end_ms: f64,
    /// Simulated time reached (ms).
    pub time_ms: f64,
    /// Wall-clock seconds of the time loop.
    pub wall_seconds: f64,
    /// Wall seconds per simulated ms.
    pub wall_seconds_per_ms: f64,
    /// Grid cells along x.
    pub nx: usize,
    /// Grid cells along y.
    pub ny: usize,
    /// Threads used.
    pub threads: usize,
    /// Nominal Reynolds number of the drive, rho U_mean H / mu.
    pub reynolds: f64,
    /// Largest x-averaged streamwise velocity at the final time (m/s), from `profile.csv`.
    pub max_velocity_m_s: f64,
    /// Poiseuille centreline velocity of the drive alone (m/s).
    pub nominal_max_velocity_m_s: f64,
    /// Largest |div u| h / u_max at the final time.
    pub relative_divergence: f64,
    /// Time-step limits (ms) that were checked: name and value.
    pub dt_limits_ms: Vec<(String, f64)>,
    /// Bodies.
    pub bodies: Vec<BodySummary>,
}

/// A resolved, ready-to-run simulation.
pub struct Simulation {
    /// The fully resolved config (dt filled in).
    pub config: Config,
    /// Derived numbers.
    pub derived: Derived,
    /// The grid.
    pub grid: Grid,
    /// Fluid solver.
    pub solver: FluidSolver,
    /// Fluid state.
    pub state: FluidState,
    /// Time step (s).
    pub dt: f64,
    /// Simulated time (s).
    pub time: f64,
    /// Time-step limits considered (name, s).
    pub dt_limits: Vec<(String, f64)>,
    force_u: Field,
    force_v: Field,
}

impl Simulation {
    /// Validate `config`, choose dt where it is left out, build everything.
    pub fn new(mut config: Config) -> Result<Self, SimError> {
        let derived = config.derive()?;
        let grid = Grid::new(derived.nx, derived.ny, derived.h, false);
        let mut dt_limits = vec![("advective h/u_max".to_string(), derived.dt_advective)];
        // A body-free flow can take a step of a fraction of the viscous time at rest.
        let viscous_time = config.fluid.density_kg_m3 * derived.height * derived.height
            / config.fluid.viscosity_pa_s;
        dt_limits.push(("accuracy: viscous time / 200".into(), viscous_time / 200.0));
        let limit = dt_limits.iter().map(|l| l.1).fold(f64::INFINITY, f64::min);
        let dt = match config.time.dt_ms {
            Some(ms) => ms * 1e-3,
            None => {
                let dt = config.time.safety * limit;
                // Land exactly on the output times.
                let out = config.time.output_every_ms * 1e-3;
                let n = (out / dt).ceil().max(1.0);
                let dt = out / n;
                config.time.dt_ms = Some(dt * 1e3);
                dt
            }
        };
        let params = FluidParams {
            density: config.fluid.density_kg_m3,
            viscosity: config.fluid.viscosity_pa_s,
            dt,
            body_force_x: derived.body_force,
            wall_bottom: config.fluid.bottom_wall_velocity_m_s,
            wall_top: config.fluid.top_wall_velocity_m_s,
            advection: config.fluid.advection,
        };
        let solver = FluidSolver::new(&grid, params);
        let state = FluidState::at_rest(&grid);
        Ok(Self {
            force_u: grid.new_u(),
            force_v: grid.new_v(),
            config,
            derived,
            grid,
            solver,
            state,
            dt,
            time: 0.0,
            dt_limits,
        })
    }

    /// One line per body for the run log.
    pub fn describe_bodies(&self) -> Vec<String> {
        vec![]
    }

    /// Whether the run has immersed bodies (and so writes histories).
    pub fn has_bodies(&self) -> bool {
        false
    }

    /// One coupled step.
    pub fn step(&mut self) {
        let _ = (&mut self.force_u, &mut self.force_v);
        self.solver.step(&mut self.state, None);
        self.time += self.dt;
    }

    /// Record the bodies' diagnostics at the current time.
    pub fn record(&mut self, _rec: &mut Recorder, _with_shapes: bool) {
        let _ = HistoryRow::default();
    }

    /// A short reason if the state is no longer sound, else `None`.
    pub fn health(&self) -> Option<String> {
        if !self.state.u.all_finite() || !self.state.v.all_finite() {
            return Some(format!(
                "non-finite velocity at t = {:.6} ms",
                self.time * 1e3
            ));
        }
        let vmax = self.state.u.max_abs().max(self.state.v.max_abs());
        let scale = self.derived.velocity_scale.max(1e-12);
        if vmax > 100.0 * scale {
            return Some(format!(
                "velocity {vmax:.3e} m/s exceeds 100 x the flow scale {scale:.3e} m/s at t = {:.6} ms",
                self.time * 1e3
            ));
        }
        None
    }

    /// The x-averaged streamwise profile (m/s per cell row).
    pub fn profile(&self) -> Vec<f64> {
        mean_profile(&self.state.u)
    }

    /// Run to `time.end_ms`, recording every `output_every_ms`, checking health,
    /// honouring `stop`. `progress(time_s, steps)` is called after every output.
    pub fn run(
        &mut self,
        rec: &mut Recorder,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(f64, u64),
    ) -> Result<(RunStatus, Option<String>), SimError> {
        let end = self.config.time.end_ms * 1e-3;
        let total_steps = (end / self.dt - 1e-9).ceil() as u64;
        let out_every = self.config.time.output_every_ms * 1e-3;
        let shapes_every = self
            .config
            .output
            .shapes_every_ms
            .map(|v| v * 1e-3)
            .unwrap_or(out_every);
        let mut next_out = out_every;
        let mut next_shape = shapes_every;
        self.record(rec, true);
        let mut step = 0u64;
        let check_every = 50;
        while step < total_steps {
            if stop.load(Ordering::Relaxed) {
                rec.flush(true)?;
                return Ok((
                    RunStatus::Interrupted,
                    Some("interrupted by the user".into()),
                ));
            }
            self.step();
            step += 1;
            let tol = 1e-9 * self.dt;
            let at_out = self.time + tol >= next_out || step == total_steps;
            if at_out || step % check_every == 0 {
                if let Some(msg) = self.health() {
                    rec.flush(true)?;
                    return Ok((RunStatus::Diverged, Some(msg)));
                }
            }
            if at_out {
                let shapes = self.time + tol >= next_shape;
                self.record(rec, shapes);
                if shapes {
                    next_shape += shapes_every;
                }
                while next_out <= self.time + tol {
                    next_out += out_every;
                }
                rec.flush(false)?;
                progress(self.time, step);
            }
        }
        rec.flush(true)?;
        Ok((RunStatus::Completed, None))
    }

    /// Build the summary for `status` after `wall` seconds.
    pub fn summary(&self, status: RunStatus, message: Option<String>, wall: f64) -> Summary {
        let prof = self.profile();
        let umax = prof.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let scale = self.derived.velocity_scale.max(1e-12);
        Summary {
            case: self.config.case.name.clone(),
            status,
            message,
            steps: self.state.steps,
            dt_ms: self.dt * 1e3,
            end_ms: self.config.time.end_ms,
            time_ms: self.time * 1e3,
            wall_seconds: wall,
            wall_seconds_per_ms: if self.time > 0.0 {
                wall / (self.time * 1e3)
            } else {
                0.0
            },
            nx: self.grid.nx,
            ny: self.grid.ny,
            threads: rayon::current_num_threads(),
            reynolds: self.derived.reynolds,
            max_velocity_m_s: umax,
            nominal_max_velocity_m_s: self.derived.u_max,
            relative_divergence: divergence_max(&self.grid, &self.state.u, &self.state.v)
                * self.grid.h
                / scale,
            dt_limits_ms: self
                .dt_limits
                .iter()
                .map(|(n, v)| (n.clone(), v * 1e3))
                .collect(),
            bodies: vec![],
        }
    }
}

//! The coupled time loop: step order, output cadence, health checks, stop
//! conditions and the summary.
//!
//! Per step (see `coupling` for what each scheme does in each phase): every
//! body spreads its force, the fluid takes its step, every body adds its
//! correction force and the loop adds their linear response, every body
//! reads the velocity back (constraining it where its scheme does) and moves.

use crate::config::{Config, ConfigError, ms_to_s, s_to_ms};
use crate::coupling::{
    CellCoupling, Coupling, ForceDensity, GreenMobility, ParticleScheme, StepContext, StepMobility,
};
use crate::diagnostics::{cell_row, particle_outline, particle_row};
use crate::fluid::{
    FluidSolver, FluidState, cell_centre_velocity, divergence_max, mean_profile, vorticity_centres,
    zero_mean_cells,
};
use crate::grid::Grid;
use crate::io::vtk::{
    BodyOutline, FieldSchedule, FlowField, FrameOffset, MAX_FIELD_BYTES, MAX_FIELD_OUTPUTS,
    estimate_output_bytes,
};
use crate::io::{IoError, Recorder};
use crate::membrane::cell::Cell;
use crate::membrane::{capillary_number, geometry};
use crate::rigid::Particle;
use crate::setup::{Derived, DtLimit, Model};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Still running (written at the start; a run killed without a chance to
    /// finish leaves it so).
    Running,
    /// Reached `time.end_ms`.
    Completed,
    /// Stopped because the solution blew up (non-finite or runaway velocity).
    Diverged,
    /// Stopped by a signal (Ctrl-C / SIGINT, or SIGTERM).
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
    /// What the cell's implicit coupling did (trapezoidal: Newton iterations).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coupling: Option<crate::coupling::CouplingSummary>,
}

/// Which code produced a run, how, and when.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Provenance {
    /// `rbcflow` version.
    pub version: String,
    /// Git commit of the build ("unknown" outside a checkout).
    pub git_commit: String,
    /// The command line.
    pub command_line: Vec<String>,
    /// Start time, UTC (RFC 3339).
    pub started_utc: String,
    /// Worker threads.
    pub threads: usize,
}

/// The contents of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// What produced it (set by the command line).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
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
    /// Time-step limits that were checked: kind, what, value (ms).
    pub dt_limits: Vec<DtLimit>,
    /// Bodies.
    pub bodies: Vec<BodySummary>,
    /// Set when a cell's kernel support reached a wall.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_note: Option<String>,
    /// Smallest gap between a particle's outline and a wall over the run (um).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_wall_gap_um: Option<f64>,
    /// Set when that gap fell below 2h (the wall repulsion may then have
    /// decided where the particle went).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particle_wall_warning: Option<String>,
}

/// A resolved, ready-to-run simulation.
pub struct Simulation {
    /// The fully resolved config (dt filled in).
    pub config: Config,
    /// Derived numbers.
    pub derived: Derived,
    /// The grid.
    pub grid: Grid,
    /// Fluid solver (it keeps the time step: [`Simulation::dt`]).
    pub solver: FluidSolver,
    /// Fluid state.
    pub state: FluidState,
    /// Simulated time (s).
    pub time: f64,
    /// Time-step limits considered.
    pub dt_limits: Vec<DtLimit>,
    /// Red blood cells.
    pub cells: Vec<Cell>,
    /// Rigid particles.
    pub particles: Vec<Particle>,
    cell_couplings: Vec<CellCoupling>,
    particle_couplings: Vec<ParticleScheme>,
    /// The linear step from rest (implicit couplings only).
    linear: Option<StepMobility>,
    /// Its Green's functions, for the step mobility.
    green: Option<GreenMobility>,
    /// Force density of the step, then of the correction (N/m^3).
    force: ForceDensity,
    /// Smallest particle-wall gap seen so far (m).
    min_wall_gap: f64,
    /// Where the ParaView field outputs stand (`output.fields_every_ms`;
    /// `None`: none are written).
    pub field_schedule: Option<FieldSchedule>,
}

impl Simulation {
    /// Validate `config`, choose dt where it is left out, build everything
    /// (see [`crate::setup::build`]).
    pub fn new(config: Config) -> Result<Self, SimError> {
        let m: Model = crate::setup::build(config)?;
        let (linear, green) = m.linear.map_or((None, None), |(l, g)| (Some(l), Some(g)));
        let field_schedule = m.config.output.fields_every_ms.map(|_| FieldSchedule {
            written: 0,
            next_s: 0.0,
        });
        let sim = Self {
            force: ForceDensity::zeros(&m.grid),
            config: m.config,
            derived: m.derived,
            grid: m.grid,
            solver: m.solver,
            state: m.state,
            time: 0.0,
            dt_limits: m.limits,
            cells: m.cells,
            particles: m.particles,
            cell_couplings: m.cell_couplings,
            particle_couplings: m.particle_couplings,
            linear,
            green,
            min_wall_gap: f64::INFINITY,
            field_schedule,
        };
        sim.check_field_budget()?;
        Ok(sim)
    }

    /// The time step (s), the one the fluid solver is factored for.
    pub fn dt(&self) -> f64 {
        self.solver.dt()
    }

    /// Steps to `time.end_ms` and a rough wall-time estimate (s) for them
    /// ([`crate::setup::estimate_wall_seconds`]).
    pub fn estimate(&self) -> (f64, f64) {
        let steps = (ms_to_s(self.config.time.end_ms) / self.dt()).ceil();
        let semi: Vec<usize> = self
            .cells
            .iter()
            .zip(&self.cell_couplings)
            .filter(|(_, k)| k.kind().is_implicit())
            .map(|(c, _)| c.nodes.len())
            .collect();
        let wall = crate::setup::estimate_wall_seconds(
            self.grid.nx * self.grid.ny,
            &semi,
            self.particles.len(),
            steps,
        );
        (steps, wall)
    }

    /// The couplings of the particles, in the order of [`Simulation::particles`].
    pub fn particle_couplings(&self) -> &[ParticleScheme] {
        &self.particle_couplings
    }

    /// The couplings of the particles, mutably (to change a scheme's
    /// parameters before the run, e.g. a marker layout in a calibration).
    pub fn particle_couplings_mut(&mut self) -> &mut [ParticleScheme] {
        &mut self.particle_couplings
    }

    /// Smallest gap (m) between a particle's outline and a wall seen so far
    /// (infinite without particles or walls).
    pub fn min_wall_gap(&self) -> f64 {
        self.min_wall_gap
    }

    /// The couplings of the cells, in the order of [`Simulation::cells`].
    pub fn cell_couplings(&self) -> &[CellCoupling] {
        &self.cell_couplings
    }

    /// The couplings of the cells, to set their options before the first step.
    pub fn cell_couplings_mut(&mut self) -> &mut [CellCoupling] {
        &mut self.cell_couplings
    }

    /// Capillary number `mu G_r R0^3 / B` of a cell, `G_r = 4 u_max / H`, `B = k_b l0 / 4`.
    pub fn capillary_number(&self, cell: &Cell) -> f64 {
        capillary_number(
            self.config.fluid.viscosity_pa_s,
            self.derived.wall_shear_rate,
            cell.params.r0,
            cell.params.bending_rigidity(),
        )
    }

    /// One line per body for the run log.
    pub fn describe_bodies(&self) -> Vec<String> {
        let mut v = vec![];
        for c in &self.cells {
            let m = c.measures();
            let (long, short) = geometry::axis_lengths(&c.nodes);
            v.push(format!(
                "{}: {} nodes, area {:.4} um^2, long axis {:.3} um, short {:.3} um, Ca = {:.4}",
                c.name,
                c.nodes.len(),
                m.area * 1e12,
                long * 1e6,
                short * 1e6,
                self.capillary_number(c)
            ));
        }
        for (i, p) in self.particles.iter().enumerate() {
            v.push(format!(
                "particle{i}: area {:.4} um^2, long axis {:.3} um, {:?} motion",
                p.shape.area() * 1e12,
                p.shape.long_axis() * 1e6,
                p.motion
            ));
        }
        v
    }

    /// Whether the run has immersed bodies (and so writes histories).
    pub fn has_bodies(&self) -> bool {
        !self.cells.is_empty() || !self.particles.is_empty()
    }

    /// One coupled step; an error means the bodies can no longer be moved.
    pub fn step(&mut self) -> Result<(), String> {
        let dt = self.solver.dt();
        let cx = StepContext {
            grid: &self.grid,
            dt,
            rho: self.config.fluid.density_kg_m3,
            time: self.time,
            green: self.green.as_ref(),
        };
        let cell_err = |c: &Cell, e| format!("{}: {e}", c.name);
        let particle_err = |i: usize, e| format!("particle{i}: {e}");
        // 1. Forces for the fluid step (only cells spread any).
        if !self.cells.is_empty() {
            self.force.fill_zero();
        }
        let mut spread = false;
        for (c, k) in self.cells.iter_mut().zip(&mut self.cell_couplings) {
            spread |= k
                .spread(c, &cx, &mut self.force)
                .map_err(|e| cell_err(c, e))?;
        }
        for (i, (p, k)) in self
            .particles
            .iter_mut()
            .zip(&mut self.particle_couplings)
            .enumerate()
        {
            spread |= k
                .spread(p, &cx, &mut self.force)
                .map_err(|e| particle_err(i, e))?;
        }
        // 2. The fluid step.
        let force = spread.then_some((&self.force.u, &self.force.v));
        self.solver.step(&mut self.state, force);
        // 3. Corrections and their linear response.
        if let Some(lin) = self.linear.as_mut() {
            self.force.fill_zero();
            let mut corrected = false;
            for (c, k) in self.cells.iter_mut().zip(&mut self.cell_couplings) {
                corrected |= k
                    .correct(c, &cx, &self.state, &mut self.force)
                    .map_err(|e| cell_err(c, e))?;
            }
            for (i, (p, k)) in self
                .particles
                .iter_mut()
                .zip(&mut self.particle_couplings)
                .enumerate()
            {
                corrected |= k
                    .correct(p, &cx, &self.state, &mut self.force)
                    .map_err(|e| particle_err(i, e))?;
            }
            if corrected {
                let r = lin.respond(&self.force.u, &self.force.v);
                add_into(&mut self.state.u.data, &r.u.data);
                add_into(&mut self.state.v.data, &r.v.data);
                for (p, q) in self.state.p_hat.iter_mut().zip(&r.p_hat) {
                    *p += q;
                }
            }
        }
        // 4. Read back, constrain, move.
        for (c, k) in self.cells.iter_mut().zip(&mut self.cell_couplings) {
            k.finish(c, &cx, &mut self.state)
                .map_err(|e| cell_err(c, e))?;
        }
        for (i, (p, k)) in self
            .particles
            .iter_mut()
            .zip(&mut self.particle_couplings)
            .enumerate()
        {
            k.finish(p, &cx, &mut self.state)
                .map_err(|e| particle_err(i, e))?;
            if let Some(g) = p.wall_gaps(&self.grid) {
                self.min_wall_gap = self.min_wall_gap.min(g[0]).min(g[1]);
            }
        }
        self.time += dt;
        Ok(())
    }

    /// Record the bodies' diagnostics at the current time.
    pub fn record(&mut self, rec: &mut Recorder, with_shapes: bool) {
        let t = s_to_ms(self.time);
        for c in &self.cells {
            rec.history(&cell_row(t, c));
            if with_shapes {
                rec.shape(t, &c.name, &c.nodes);
            }
        }
        for (i, p) in self.particles.iter().enumerate() {
            let name = format!("particle{i}");
            rec.history(&particle_row(t, &name, p));
            if with_shapes {
                rec.shape(t, &name, &particle_outline(p));
            }
        }
    }

    /// A short reason if the state is no longer sound, else `None`.
    pub fn health(&self) -> Option<String> {
        for c in &self.cells {
            let a = geometry::area(&c.nodes);
            if !a.is_finite() || a <= 0.0 {
                return Some(format!(
                    "{}: the membrane folded or blew up (area {a:e}) at t = {:.6} ms",
                    c.name,
                    s_to_ms(self.time)
                ));
            }
        }
        if !self.state.u.all_finite() || !self.state.v.all_finite() {
            return Some(format!(
                "non-finite velocity at t = {:.6} ms",
                s_to_ms(self.time)
            ));
        }
        let vmax = self.state.u.max_abs().max(self.state.v.max_abs());
        let scale = self.velocity_scale();
        if vmax > 100.0 * scale {
            return Some(format!(
                "velocity {vmax:.3e} m/s exceeds 100 x the flow scale {scale:.3e} m/s at t = {:.6} ms",
                s_to_ms(self.time)
            ));
        }
        None
    }

    /// The velocity scale a healthy run stays within 100 x of (m/s): the
    /// flow's (drive and walls), or, where larger, the membranes' elastic
    /// scale `(k_l + k_b + k_s) / mu` (force per length over viscosity), so
    /// that a cell relaxing in fluid at rest is not taken for a blow-up.
    pub fn velocity_scale(&self) -> f64 {
        let mu = self.config.fluid.viscosity_pa_s;
        let elastic = self
            .cells
            .iter()
            .map(|c| (c.params.k_l + c.params.k_b + c.params.k_s) / mu)
            .fold(0.0, f64::max);
        self.derived.velocity_scale.max(elastic).max(1e-12)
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
        let dt = self.dt();
        let end = ms_to_s(self.config.time.end_ms);
        let total_steps = (end / dt - 1e-9).ceil() as u64;
        let out_every = ms_to_s(self.config.time.output_every_ms);
        let shapes_every = self
            .config
            .output
            .shapes_every_ms
            .map(ms_to_s)
            .unwrap_or(out_every);
        let mut next_out = out_every;
        let mut next_shape = shapes_every;
        self.record(rec, true);
        if self.fields_due(0.0, false) {
            self.write_fields(rec)?;
        }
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
            if let Err(msg) = self.step() {
                rec.flush(true)?;
                return Ok((RunStatus::Diverged, Some(msg)));
            }
            step += 1;
            let tol = 1e-9 * dt;
            let at_out = self.time + tol >= next_out || step == total_steps;
            let at_fields = self.fields_due(tol, step == total_steps);
            if (at_out || at_fields || step.is_multiple_of(check_every))
                && let Some(msg) = self.health()
            {
                rec.flush(true)?;
                return Ok((RunStatus::Diverged, Some(msg)));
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
            if at_fields {
                self.write_fields(rec)?;
            }
        }
        rec.flush(true)?;
        Ok((RunStatus::Completed, None))
    }

    /// Build the summary for `status` after `wall` seconds.
    pub fn summary(&self, status: RunStatus, message: Option<String>, wall: f64) -> Summary {
        let prof = self.profile();
        let umax = prof.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let scale = self.velocity_scale();
        Summary {
            provenance: None,
            case: self.config.case.name.clone(),
            status,
            message,
            steps: self.state.steps,
            dt_ms: s_to_ms(self.dt()),
            end_ms: self.config.time.end_ms,
            time_ms: s_to_ms(self.time),
            wall_seconds: wall,
            wall_seconds_per_ms: if self.time > 0.0 {
                wall / s_to_ms(self.time)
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
            dt_limits: self.dt_limits.clone(),
            bodies: self
                .cells
                .iter()
                .zip(&self.cell_couplings)
                .map(|(c, k)| {
                    let m = c.measures();
                    BodySummary {
                        body: c.name.clone(),
                        capillary_number: Some(self.capillary_number(c)),
                        final_center_um: [m.centroid[0] * 1e6, m.centroid[1] * 1e6],
                        final_angle_deg: m.angle_deg,
                        coupling: k.summary(),
                    }
                })
                .chain(self.particles.iter().enumerate().map(|(i, p)| BodySummary {
                    body: format!("particle{i}"),
                    capillary_number: None,
                    final_center_um: [p.x_unwrapped * 1e6, p.center[1] * 1e6],
                    final_angle_deg: p.angle.to_degrees(),
                    coupling: None,
                }))
                .collect(),
            wall_note: self
                .cell_couplings
                .iter()
                .find_map(|k| k.wall_note().map(str::to_string)),
            min_wall_gap_um: self
                .min_wall_gap
                .is_finite()
                .then_some(self.min_wall_gap * 1e6),
            particle_wall_warning: (self.min_wall_gap < 2.0 * self.grid.h).then(|| {
                format!(
                    "a particle came {:.4} um from a wall, under 2h = {:.4} um: the wall \
                     repulsion acted, so the particle's path there is not the fluid's alone",
                    self.min_wall_gap * 1e6,
                    2e6 * self.grid.h
                )
            }),
        }
    }
}

/// The ParaView field outputs (`output.fields_every_ms`, [`crate::io::vtk`]).
impl Simulation {
    /// The field output times of a run (`output.fields_every_ms`): t = 0,
    /// every interval (at most one per step), and the end if it is not one.
    fn field_output_count(&self) -> u64 {
        let Some(every) = self.config.output.fields_every_ms else {
            return 0;
        };
        let end = self.config.time.end_ms;
        let steps = (ms_to_s(end) / self.dt() - 1e-9).ceil();
        let k = (end / every * (1.0 + 1e-9)).floor();
        let last = if k * every < end * (1.0 - 1e-9) {
            1.0
        } else {
            0.0
        };
        (k + 1.0 + last).min(steps + 1.0) as u64
    }

    /// The number of field outputs, the estimated bytes of one, and of all
    /// (with the collection).
    fn field_estimate(&self) -> (u64, f64, f64) {
        let bodies: Vec<(usize, bool)> = self
            .cells
            .iter()
            .map(|c| (c.nodes.len(), true))
            .chain(
                self.particles
                    .iter()
                    .map(|p| (p.outline_unwrapped().len(), false)),
            )
            .collect();
        let n = self.field_output_count();
        let each = estimate_output_bytes(self.grid.nx, self.grid.ny, &bodies);
        // The collection: about 90 bytes per dataset, at its largest.
        let total = n as f64 * (each + 90.0 * (1 + bodies.len()) as f64);
        (n, each, total)
    }

    /// One line for the run log on the field outputs, if any.
    pub fn describe_fields(&self) -> Option<String> {
        let every = self.config.output.fields_every_ms?;
        let (n, each, total) = self.field_estimate();
        Some(format!(
            "ParaView fields every {every} ms: {n} outputs of about {:.3} MB, {:.3} GB in all \
             (fields/, fields.pvd)",
            each / 1e6,
            total / 1e9
        ))
    }

    /// Refuse a field output cadence whose files would be too many or too
    /// large in all ([`MAX_FIELD_OUTPUTS`], [`MAX_FIELD_BYTES`]), with the
    /// estimate in the message.
    fn check_field_budget(&self) -> Result<(), SimError> {
        let Some(every) = self.config.output.fields_every_ms else {
            return Ok(());
        };
        let (n, each, total) = self.field_estimate();
        if n > MAX_FIELD_OUTPUTS || total > MAX_FIELD_BYTES {
            return Err(crate::config::config_error(
                "output.fields_every_ms",
                format!(
                    "= {every} ms gives {n} field outputs of about {:.3} MB each, {:.3} GB in all; \
                     at most {MAX_FIELD_OUTPUTS} outputs and {:.0} GB: a larger \
                     output.fields_every_ms or a shorter time.end_ms",
                    each / 1e6,
                    total / 1e9,
                    MAX_FIELD_BYTES / 1e9
                ),
            )
            .into());
        }
        Ok(())
    }

    /// What separates the written (lab) frame from the solver's frame: zero
    /// while the solver works in the lab frame. (A co-moving frame at speed
    /// `U` returns `x_m = U * time`, `u_m_s = U`.)
    pub fn frame_offset(&self) -> FrameOffset {
        FrameOffset::default()
    }

    /// Whether a field output is due now (`last`: the final step, which
    /// always writes one when fields are on).
    fn fields_due(&self, tol: f64, last: bool) -> bool {
        self.field_schedule
            .is_some_and(|f| last || self.time + tol >= f.next_s)
    }

    /// Write the ParaView field files of the current time ([`crate::io::vtk`])
    /// and move the schedule on. The pressure is the solver's `p^{n-1/2}`
    /// with zero mean, without the driving gradient.
    pub fn write_fields(&mut self, rec: &mut Recorder) -> Result<(), IoError> {
        let Some(mut sched) = self.field_schedule else {
            return Ok(());
        };
        let every = ms_to_s(self.config.output.fields_every_ms.unwrap_or(f64::INFINITY));
        let (u, v) = (&self.state.u, &self.state.v);
        let velocity = cell_centre_velocity(&self.grid, u, v);
        let params = self.solver.params();
        let walls = [params.wall_bottom, params.wall_top];
        let drive_pa_m = params.body_force_x;
        let vorticity = vorticity_centres(&self.grid, u, v, walls);
        let pressure = zero_mean_cells(&self.solver.pressure(&self.state));
        let flow = FlowField {
            nx: self.grid.nx,
            ny: self.grid.ny,
            h: self.grid.h,
            velocity: &velocity,
            pressure: &pressure,
            vorticity: &vorticity,
            drive_pa_m,
        };
        // Membrane forces at the written positions (the cells keep those of
        // the last step's start).
        let forces: Vec<Vec<[f64; 2]>> = self
            .cells
            .iter()
            .map(|c| {
                let mut f = vec![[0.0; 2]; c.nodes.len()];
                if crate::membrane::forces(&c.params, &c.nodes, &mut f).is_err() {
                    f.fill([f64::NAN; 2]);
                }
                f
            })
            .collect();
        let outlines: Vec<(String, Vec<[f64; 2]>)> = self
            .particles
            .iter()
            .enumerate()
            .map(|(i, p)| (format!("particle{i}"), particle_outline(p)))
            .collect();
        let bodies: Vec<BodyOutline> = self
            .cells
            .iter()
            .zip(&forces)
            .map(|(c, f)| BodyOutline {
                name: &c.name,
                points: &c.nodes,
                // Node 0 is the marked node (`Cell::nodes`).
                membrane: Some((0, f)),
            })
            .chain(outlines.iter().map(|(name, pts)| BodyOutline {
                name,
                points: pts,
                membrane: None,
            }))
            .collect();
        let offset = self.frame_offset();
        rec.fields()?
            .write(sched.written, s_to_ms(self.time), offset, &flow, &bodies)?;
        sched.written += 1;
        let tol = 1e-9 * self.dt();
        while sched.next_s <= self.time + tol {
            sched.next_s += every;
        }
        self.field_schedule = Some(sched);
        Ok(())
    }
}

fn add_into(a: &mut [f64], b: &[f64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
}

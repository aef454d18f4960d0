//! The coupled time loop: step order, output cadence, health checks, stop
//! conditions and the summary.
//!
//! Per step (see `coupling` for what each scheme does in each phase): every
//! body spreads its force, the fluid takes its step, every body adds its
//! correction force and the loop adds their linear response, every body
//! reads the velocity back (constraining it where its scheme does) and moves.

use crate::config::{CONSTRAINT_MAX_REFINEMENTS, Config, ConfigError, Frame, ms_to_s, s_to_ms};
use crate::coupling::{
    CellCoupling, Coupling, ForceDensity, GreenMobility, ParticleScheme, StepContext, StepMobility,
};
use crate::diagnostics::{HistoryRow, cell_row, particle_outline, particle_row};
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

pub mod checkpoint;
mod fields;
mod follow;
mod health;
mod summary;
pub use checkpoint::{Checkpointer, LoopState, Resumed, SimSnapshot};
pub use summary::{BodySummary, Provenance, Summary};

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
    /// Speed of the frame the flow is solved in (m/s): lab = frame + U.
    frame_velocity: f64,
    /// The particle-following frame's state (`fluid.frame = "particle"`).
    follow: Option<follow::Follow>,
    /// Where the ParaView field outputs stand (`output.fields_every_ms`;
    /// `None`: none are written).
    pub field_schedule: Option<FieldSchedule>,
}

impl Simulation {
    /// Validate `config`, choose dt where it is left out, build everything
    /// (see [`crate::setup::build`]).
    pub fn new(config: Config) -> Result<Self, SimError> {
        let sim = Self::from_model(crate::setup::build(config)?);
        sim.check_field_budget()?;
        Ok(sim)
    }

    /// The simulation of a built model, at its start.
    fn from_model(m: Model) -> Self {
        let (linear, green) = m.linear.map_or((None, None), |(l, g)| (Some(l), Some(g)));
        let field_schedule = m.config.output.fields_every_ms.map(|_| FieldSchedule {
            written: 0,
            next_s: 0.0,
        });
        let follow = (m.config.fluid.frame == Frame::Particle)
            .then(|| follow::Follow::new(&m.grid, m.particles[0].x_unwrapped));
        Self {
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
            frame_velocity: m.frame_velocity,
            follow,
            field_schedule,
        }
    }

    /// Speed `U` (m/s) of the frame the flow is solved in now (0 in the lab
    /// frame): lab velocity = frame velocity + U, lab x = frame x + U t
    /// (`sum U dt` in the particle-following frame).
    pub fn frame_velocity(&self) -> f64 {
        self.frame_velocity
    }

    /// How far the frame has moved (m): `U t` (`sum U dt` in the
    /// particle-following frame), added to x for the lab frame.
    pub fn frame_shift(&self) -> f64 {
        self.follow
            .as_ref()
            .map_or(self.frame_velocity * self.time, |f| f.offset)
    }

    /// Whether the frame moves at all (outputs are shifted to the lab's).
    fn frame_moves(&self) -> bool {
        self.frame_velocity != 0.0 || self.follow.is_some()
    }

    /// A row (or the summary's centre) in the lab frame: x shifted by `U t`,
    /// x velocity by `U`.
    fn to_lab(&self, mut row: HistoryRow) -> HistoryRow {
        if self.frame_moves() {
            row.x_um += self.frame_shift() * 1e6;
            row.vx_m_s += self.frame_velocity;
        }
        row
    }

    /// Points (m) in the lab frame: x shifted by `U t`.
    fn points_to_lab(&self, mut points: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
        let dx = self.frame_shift();
        if dx != 0.0 {
            for p in &mut points {
                p[0] += dx;
            }
        }
        points
    }

    /// The time step (s), the one the fluid solver is factored for.
    pub fn dt(&self) -> f64 {
        self.solver.dt()
    }

    /// Steps to `time.end_ms` and a rough wall-time estimate (s) for them
    /// ([`crate::setup::estimate_wall_seconds`]).
    pub fn estimate(&self) -> (f64, f64) {
        let steps = total_steps(self.config.time.end_ms, self.dt()) as f64;
        let semi: Vec<usize> = self
            .cells
            .iter()
            .zip(&self.cell_couplings)
            .filter(|(_, k)| k.kind().is_implicit())
            .map(|(c, _)| c.nodes.len())
            .collect();
        let markers: Vec<usize> = self
            .particles
            .iter()
            .zip(&self.particle_couplings)
            .filter_map(|(p, k)| {
                let c = k.constraint()?;
                Some(c.body_markers_of(&p.shape, self.grid.h).len())
            })
            .collect();
        let projected = self.particles.len() - markers.len();
        let wall = crate::setup::estimate_wall_seconds(
            self.grid.nx * self.grid.ny,
            &semi,
            projected,
            &markers,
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

    /// One line per body, and the size of the Green's table if any, for the
    /// run log.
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
        for (i, (p, k)) in self
            .particles
            .iter()
            .zip(&self.particle_couplings)
            .enumerate()
        {
            // The constraint's marker shell: its count and spacing bound.
            let markers = k.constraint().map_or(String::new(), |c| {
                let n = c.body_markers_of(&p.shape, self.grid.h).len();
                format!(", {n} markers at <= {} h", c.layout().spacing_h)
            });
            v.push(format!(
                "particle{i}: area {:.4} um^2, long axis {:.3} um, {:?} motion{markers}",
                p.shape.area() * 1e12,
                p.shape.long_axis() * 1e6,
                p.motion
            ));
        }
        if let Some(g) = &self.green {
            v.push(format!(
                "Green's-function table of the implicit couplings: {:.1} MB",
                g.bytes() as f64 / 1e6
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
        self.follow_start();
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
        // 1. Forces for the fluid step (cells, and the trapezoidal
        // constraint's known half).
        if self.has_bodies() {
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
            // Then refinements (a reused constraint solve) while any asks;
            // each scheme bounds its own, the loop bounds them all.
            // Every force a scheme returns gets its response: the bound
            // stops asking, never drops one (at most the stale refinements
            // and the exact one after a fresh factorisation).
            let mut passes = 0;
            while corrected {
                let r = lin.respond(&self.force.u, &self.force.v);
                add_into(&mut self.state.u.data, &r.u.data);
                add_into(&mut self.state.v.data, &r.v.data);
                for (p, q) in self.state.p_hat.iter_mut().zip(&r.p_hat) {
                    *p += q;
                }
                passes += 1;
                if passes > CONSTRAINT_MAX_REFINEMENTS + 1 {
                    break;
                }
                self.force.fill_zero();
                corrected = false;
                for (i, (p, k)) in self
                    .particles
                    .iter_mut()
                    .zip(&mut self.particle_couplings)
                    .enumerate()
                {
                    corrected |= k
                        .refine(p, &cx, &self.state, &mut self.force)
                        .map_err(|e| particle_err(i, e))?;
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
        self.follow_end(dt)?;
        self.time += dt;
        Ok(())
    }

    /// Record the bodies' diagnostics at the current time.
    pub fn record(&mut self, rec: &mut Recorder, with_shapes: bool) {
        let t = s_to_ms(self.time);
        for c in &self.cells {
            rec.history(&self.to_lab(cell_row(t, c)));
            if with_shapes {
                if !self.frame_moves() {
                    rec.shape(t, &c.name, &c.nodes);
                } else {
                    rec.shape(t, &c.name, &self.points_to_lab(c.nodes.clone()));
                }
            }
        }
        for (i, p) in self.particles.iter().enumerate() {
            let name = format!("particle{i}");
            rec.history(&self.to_lab(particle_row(t, &name, p)));
            if with_shapes {
                rec.shape(t, &name, &self.points_to_lab(particle_outline(p)));
            }
        }
    }

    /// The x-averaged streamwise profile in the lab frame (m/s per cell row).
    pub fn profile(&self) -> Vec<f64> {
        let mut p = mean_profile(&self.state.u);
        if self.frame_moves() {
            for u in &mut p {
                *u += self.frame_velocity;
            }
        }
        p
    }

    /// Run to `time.end_ms`, recording every `output_every_ms`, checking health,
    /// honouring `stop`. `progress(time_s, steps)` is called after every output.
    pub fn run(
        &mut self,
        rec: &mut Recorder,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(f64, u64),
    ) -> Result<(RunStatus, Option<String>), SimError> {
        self.run_from(None, rec, stop, progress, None)
    }

    /// [`Simulation::run`] from the loop counters `start` of a checkpoint
    /// (`None`: from the beginning, recording the initial row), writing
    /// checkpoints through `checkpoints` at output times, when stopped and
    /// at the end (see [`checkpoint`]). The same loop either way, so a
    /// resumed run takes exactly the steps and outputs of one that ran on.
    pub fn run_from(
        &mut self,
        start: Option<LoopState>,
        rec: &mut Recorder,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(f64, u64),
        mut checkpoints: Option<&mut Checkpointer>,
    ) -> Result<(RunStatus, Option<String>), SimError> {
        let dt = self.dt();
        let total_steps = total_steps(self.config.time.end_ms, dt);
        let out_every = ms_to_s(self.config.time.output_every_ms);
        let shapes_every = self
            .config
            .output
            .shapes_every_ms
            .map(ms_to_s)
            .unwrap_or(out_every);
        let LoopState {
            mut step,
            mut next_out,
            mut next_shape,
        } = start.unwrap_or(LoopState::new(0, out_every, shapes_every));
        let check_every = 50;
        // A checkpoint: `write` one now, or `at_output` if one is due.
        macro_rules! checkpoint {
            ($write:ident) => {
                if let Some(c) = checkpoints.as_deref_mut() {
                    c.$write(self, &LoopState::new(step, next_out, next_shape), rec)?;
                }
            };
        }
        if start.is_none() {
            self.record(rec, true);
            if self.fields_due(0.0) {
                self.write_fields(rec)?;
            }
            rec.flush(false)?;
            checkpoint!(write);
        }
        while step < total_steps {
            if stop.load(Ordering::Relaxed) {
                rec.flush(true)?;
                checkpoint!(write);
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
            let at_fields = self.fields_due(tol);
            if (at_out || at_fields || step.is_multiple_of(check_every))
                && let Some(msg) = self.health()
            {
                rec.flush(true)?;
                return Ok((RunStatus::Diverged, Some(msg)));
            }
            if at_out {
                if self.time + tol < next_out
                    && let Some(c) = checkpoints.as_deref_mut()
                {
                    // The end's row at no output time: an extension goes on from before it.
                    c.before_final_row(LoopState::new(step, next_out, next_shape), rec);
                }
                let shapes = self.time + tol >= next_shape;
                self.record(rec, shapes);
                if shapes {
                    next_shape += shapes_every;
                }
                while next_out <= self.time + tol {
                    next_out += out_every;
                }
                rec.flush(false)?;
            }
            // Fields before the checkpoint, so that it counts them.
            if at_fields {
                self.write_fields(rec)?;
            }
            if at_out {
                checkpoint!(at_output);
                progress(self.time, step);
            }
        }
        rec.flush(true)?;
        checkpoint!(write);
        Ok((RunStatus::Completed, None))
    }
}

/// Steps of a run to `end_ms` at `dt` (s): the loop's own count (the first
/// step at or past the end, a rounding shortfall of 1e-9 steps forgiven).
fn total_steps(end_ms: f64, dt: f64) -> u64 {
    (ms_to_s(end_ms) / dt - 1e-9).ceil() as u64
}

fn add_into(a: &mut [f64], b: &[f64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
}

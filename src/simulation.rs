//! The coupled time loop: bodies <-> fluid, output cadence, stop conditions.
//!
//! Per step: the bodies give their forces (cells: spread membrane forces), the
//! fluid takes a projection step with them, the bodies take the new velocity
//! back (cells: interpolate and move the nodes; particles: the rigid
//! projection of the fictitious-domain method, then their motion).

use crate::config::{CellConfig, Config, ConfigError, Derived, ParticleConfig, config_error};
use crate::diagnostics::{cell_row, particle_outline, particle_row};
use crate::fluid::{FluidParams, FluidSolver, FluidState};
use crate::fluid::{divergence_max, mean_profile};
use crate::grid::{Field, Grid};
use crate::ib::{KernelKind, min_wall_distance};
use crate::io::{IoError, Recorder};
use crate::membrane::cell::Cell;
use crate::membrane::coupling::{StepMobility, explicit_stable_dt};
use crate::membrane::green::GreenMobility;
use crate::membrane::semi_implicit::{RefreshRule, SemiImplicit};
use crate::membrane::{MembraneParams, capillary_number, geometry, rest_shape};
use crate::rigid::{Coupling, Motion, Particle, Shape};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest `K = mu dt / (rho h^2)` the automatic time step allows for a
/// particle coupled by the plain projection (an accuracy limit).
pub const PARTICLE_MAX_K: f64 = 20.0;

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
    /// Set when a cell's kernel support reached a wall.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_note: Option<String>,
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
    /// Red blood cells.
    pub cells: Vec<Cell>,
    /// Rigid particles.
    pub particles: Vec<Particle>,
    /// A note on the walls, once, if a cell's kernel support reached one.
    pub wall_note: Option<String>,
    /// Semi-implicit coupling state, one per cell (empty when explicit).
    pub semi: Vec<SemiImplicit>,
    /// The fluid's linear step from rest (semi-implicit coupling only).
    linear: Option<StepMobility>,
    /// Its Green's functions, for the step mobility of each cell.
    green: Option<GreenMobility>,
    force_u: Field,
    force_v: Field,
    /// The particles' carried multipliers `f_lambda` (N/m^3), summed, for the fluid step.
    lambda_u: Field,
    lambda_v: Field,
}

impl Simulation {
    /// Validate `config`, choose dt where it is left out, build everything.
    pub fn new(mut config: Config) -> Result<Self, SimError> {
        let derived = config.derive()?;
        let grid = Grid::new(derived.nx, derived.ny, derived.h, false);
        let kernel = KernelKind::parse(&config.ib.kernel)
            .map_err(|e| config_error("ib.kernel", e.to_string()))?;
        let cells = config
            .cells
            .iter()
            .enumerate()
            .map(|(i, c)| build_cell(i, c, &grid, kernel))
            .collect::<Result<Vec<_>, _>>()?;
        let particles = config
            .particles
            .iter()
            .enumerate()
            .map(|(i, p)| build_particle(i, p, &grid))
            .collect::<Result<Vec<_>, _>>()?;
        let (rho, mu) = (config.fluid.density_kg_m3, config.fluid.viscosity_pa_s);
        let safety = config.time.safety;
        let mut dt_limits = vec![("advective h/u_max".to_string(), derived.dt_advective)];
        if cells.is_empty() && particles.is_empty() {
            // A body-free flow: keep the step a fraction of the viscous time.
            let viscous_time = rho * derived.height * derived.height / mu;
            dt_limits.push(("accuracy: viscous time / 200".into(), viscous_time / 200.0));
        }
        if particles
            .iter()
            .any(|p| p.coupling() == Coupling::Projection)
        {
            // The implicit viscous step smears a projected particle over about
            // sqrt(K) cells, K = mu dt / (rho h^2). Measured on
            // particle-center-elliptic: at K = 82 the oscillation about the
            // centreline is damped out within 150 ms; at K = 20 it persists
            // (and grows slightly), as in the paper.
            let h = derived.h;
            dt_limits.push((
                format!("accuracy: particle K = mu dt/(rho h^2) <= {PARTICLE_MAX_K}"),
                PARTICLE_MAX_K * rho * h * h / mu,
            ));
        }
        let start = (safety * derived.dt_advective).min(1e-4);
        let semi_implicit = config.time.membrane_coupling == "semi-implicit";
        for c in &cells {
            let lim = explicit_stable_dt(
                &grid,
                rho,
                mu,
                c,
                config.time.dt_ms.map_or(start, |d| d * 1e-3),
            );
            // Reported either way; it binds only the explicit coupling.
            let name = if semi_implicit {
                format!(
                    "info: explicit IB coupling ({}), not binding when semi-implicit",
                    c.name
                )
            } else {
                format!("explicit IB coupling ({})", c.name)
            };
            dt_limits.push((name, lim));
        }
        let binding = |n: &str| !n.starts_with("info");
        let limit = dt_limits
            .iter()
            .filter(|l| binding(&l.0))
            .map(|l| l.1)
            .fold(f64::INFINITY, f64::min);
        let dt = match config.time.dt_ms {
            Some(ms) => {
                let dt = ms * 1e-3;
                let ib_only = |n: &str| n.starts_with("explicit IB");
                // Accuracy limits only guide the automatic choice.
                let accuracy = |n: &str| n.starts_with("accuracy");
                if let Some((name, lim)) = dt_limits.iter().find(|l| {
                    dt > l.1
                        && binding(&l.0)
                        && !accuracy(&l.0)
                        && !(config.time.skip_stability_check && ib_only(&l.0))
                }) {
                    return Err(config_error(
                        "time.dt_ms",
                        format!(
                            "= {ms} ms is beyond the {name} stability limit {:.4e} ms; allowed range (0, {:.4e}] \
                             (leave time.dt_ms out to have {:.4e} ms chosen)",
                            lim * 1e3,
                            lim * 1e3,
                            safety * limit * 1e3
                        ),
                    )
                    .into());
                }
                dt
            }
            None => {
                let dt = safety * limit;
                // Land exactly on the output times.
                let out = config.time.output_every_ms * 1e-3;
                let n = (out / dt).ceil().max(1.0);
                let dt = out / n;
                config.time.dt_ms = Some(dt * 1e3);
                dt
            }
        };
        let params = FluidParams {
            density: rho,
            viscosity: mu,
            dt,
            body_force_x: derived.body_force,
            wall_bottom: config.fluid.bottom_wall_velocity_m_s,
            wall_top: config.fluid.top_wall_velocity_m_s,
            advection: config.fluid.advection,
        };
        let solver = FluidSolver::new(&grid, params);
        let state = FluidState::at_rest(&grid);
        let (semi, linear, green) = if semi_implicit && !cells.is_empty() {
            let widest = cells
                .iter()
                .map(|c| geometry::perimeter(&c.nodes))
                .fold(0.0, f64::max);
            let w = GreenMobility::half_width_for(&grid, widest);
            let mut linear = StepMobility::new(&grid, rho, mu, dt);
            let green = GreenMobility::new(&grid, &mut linear, w);
            (
                cells
                    .iter()
                    .map(|_| SemiImplicit::new(RefreshRule::default(), dt))
                    .collect(),
                Some(linear),
                Some(green),
            )
        } else {
            (vec![], None, None)
        };
        Ok(Self {
            semi,
            linear,
            green,
            force_u: grid.new_u(),
            force_v: grid.new_v(),
            lambda_u: grid.new_u(),
            lambda_v: grid.new_v(),
            config,
            derived,
            grid,
            solver,
            state,
            dt,
            time: 0.0,
            dt_limits,
            cells,
            particles,
            wall_note: None,
        })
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
        let g = &self.grid;
        // Particles with the multiplier memory: carry f_lambda to the current
        // pose and add it to the fluid step's body force (with the cells').
        let mut lambda = false;
        if !self.particles.is_empty() {
            self.lambda_u.fill_zero();
            self.lambda_v.fill_zero();
            for (i, p) in self.particles.iter_mut().enumerate() {
                lambda |= p
                    .add_multiplier_force(g, &mut self.lambda_u, &mut self.lambda_v)
                    .map_err(|e| format!("particle{i}: {e}"))?;
            }
        }
        let lam = lambda.then_some((&self.lambda_u, &self.lambda_v));
        if self.cells.is_empty() {
            self.solver.step(&mut self.state, lam);
        } else {
            self.force_u.fill_zero();
            self.force_v.fill_zero();
            for c in &mut self.cells {
                c.compute_forces()
                    .and_then(|_| c.spread_forces(g, &mut self.force_u, &mut self.force_v))
                    .map_err(|e| format!("{}: {e}", c.name))?;
            }
            if let (Some(lin), Some(green)) = (self.linear.as_mut(), self.green.as_mut()) {
                // Semi-implicit: free step (with the particles' multiplier),
                // implicit forces, add the fluid's response.
                self.solver.step(&mut self.state, lam);
                for (c, si) in self.cells.iter_mut().zip(self.semi.iter_mut()) {
                    c.interpolate_velocity(g, &self.state.u, &self.state.v)
                        .map_err(|e| format!("{}: {e}", c.name))?;
                    si.prepare(c, green, g.h);
                    si.implicit_forces(c);
                }
                self.force_u.fill_zero();
                self.force_v.fill_zero();
                for c in &self.cells {
                    c.spread_forces(g, &mut self.force_u, &mut self.force_v)
                        .map_err(|e| format!("{}: {e}", c.name))?;
                }
                let r = lin.respond(&self.force_u, &self.force_v);
                add_into(&mut self.state.u.data, &r.u.data);
                add_into(&mut self.state.v.data, &r.v.data);
                for (p, q) in self.state.p_hat.iter_mut().zip(&r.p_hat) {
                    *p += q;
                }
            } else {
                if lambda {
                    add_into(&mut self.force_u.data, &self.lambda_u.data);
                    add_into(&mut self.force_v.data, &self.lambda_v.data);
                }
                self.solver
                    .step(&mut self.state, Some((&self.force_u, &self.force_v)));
            }
            for c in &mut self.cells {
                c.interpolate_velocity(g, &self.state.u, &self.state.v)
                    .map_err(|e| format!("{}: {e}", c.name))?;
                c.advance(self.dt);
                if self.wall_note.is_none() && min_wall_distance(g, &c.nodes) < 2.0 * g.h {
                    self.wall_note = Some(format!(
                        "{} came within the kernel support (2h) of a wall at t = {:.4} ms; \
                         kernel points beyond the walls are dropped there (see ib::transfer)",
                        c.name,
                        (self.time + self.dt) * 1e3
                    ));
                }
            }
        }
        let rho = self.config.fluid.density_kg_m3;
        for (i, p) in self.particles.iter_mut().enumerate() {
            p.constrain(g, &mut self.state.u, &mut self.state.v, rho, self.dt)
                .and_then(|_| p.advance(g, self.dt))
                .map_err(|e| format!("particle{i}: {e}"))?;
        }
        self.time += self.dt;
        Ok(())
    }

    /// Record the bodies' diagnostics at the current time.
    pub fn record(&mut self, rec: &mut Recorder, with_shapes: bool) {
        let t = self.time * 1e3;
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
                    self.time * 1e3
                ));
            }
        }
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
            if let Err(msg) = self.step() {
                rec.flush(true)?;
                return Ok((RunStatus::Diverged, Some(msg)));
            }
            step += 1;
            let tol = 1e-9 * self.dt;
            let at_out = self.time + tol >= next_out || step == total_steps;
            if (at_out || step.is_multiple_of(check_every))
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
            bodies: self
                .cells
                .iter()
                .map(|c| {
                    let m = c.measures();
                    BodySummary {
                        body: c.name.clone(),
                        capillary_number: Some(self.capillary_number(c)),
                        final_center_um: [m.centroid[0] * 1e6, m.centroid[1] * 1e6],
                        final_angle_deg: m.angle_deg,
                    }
                })
                .chain(self.particles.iter().enumerate().map(|(i, p)| BodySummary {
                    body: format!("particle{i}"),
                    capillary_number: None,
                    final_center_um: [p.x_unwrapped * 1e6, p.center[1] * 1e6],
                    final_angle_deg: p.angle.to_degrees(),
                }))
                .collect(),
            wall_note: self.wall_note.clone(),
        }
    }
}

/// Membrane constants of a `[[cell]]` table, with errors naming its keys.
pub fn cell_params(i: usize, c: &CellConfig) -> Result<MembraneParams, ConfigError> {
    let key = |k: &str| format!("cell[{i}].{k}");
    crate::config::in_range(&key("swelling_ratio"), c.swelling_ratio, 0.05, 1.0)?;
    crate::config::positive(&key("radius_um"), c.radius_um)?;
    crate::config::positive(&key("k_l"), c.k_l)?;
    crate::config::positive(&key("k_s"), c.k_s)?;
    crate::config::in_range(&key("k_b"), c.k_b, 0.0, f64::MAX)?;
    crate::config::in_range(&key("bending_multiple"), c.bending_multiple, 0.0, 1e6)?;
    if !(8..=4096).contains(&c.nodes) {
        return Err(config_error(
            key("nodes"),
            format!("= {}: allowed range [8, 4096]", c.nodes),
        ));
    }
    MembraneParams::new(
        c.radius_um * 1e-6,
        c.nodes,
        c.swelling_ratio,
        c.k_l,
        c.k_b * c.bending_multiple,
        c.k_s,
    )
    .map_err(|e| config_error(format!("cell[{i}]"), e.to_string()))
}

fn build_cell(
    i: usize,
    c: &CellConfig,
    grid: &Grid,
    kernel: KernelKind,
) -> Result<Cell, ConfigError> {
    let key = |k: &str| format!("cell[{i}].{k}");
    let params = cell_params(i, c)?;
    crate::config::finite(&key("angle_deg"), c.angle_deg)?;
    let shape = match c.initial_shape.as_str() {
        "rest" => {
            rest_shape(&params)
                .map_err(|e| config_error(key("swelling_ratio"), format!("no resting shape: {e}")))?
                .nodes
        }
        "circle" => (0..c.nodes)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / c.nodes as f64;
                [params.r0 * t.cos(), params.r0 * t.sin()]
            })
            .collect(),
        other => {
            return Err(config_error(
                key("initial_shape"),
                format!("= {other:?}: allowed values \"rest\", \"circle\""),
            ));
        }
    };
    let center = [c.center_um[0] * 1e-6, c.center_um[1] * 1e-6];
    if !(center[0].is_finite() && center[1].is_finite()) {
        return Err(config_error(key("center_um"), "must be finite"));
    }
    let cell = Cell::new(
        format!("cell{i}"),
        params,
        kernel,
        &shape,
        center,
        c.angle_deg.to_radians(),
    )
    .map_err(|e| config_error(format!("cell[{i}]"), e.to_string()))?;
    let gap = min_wall_distance(grid, &cell.nodes);
    let need = 2.0 * grid.h;
    if gap < need {
        return Err(config_error(
            key("center_um"),
            format!(
                "= [{}, {}]: the cell comes {:.3} um from a wall, but the delta kernel needs {:.3} um (2h); \
                 its y must keep the outline within [{:.3}, {:.3}] um",
                c.center_um[0],
                c.center_um[1],
                gap * 1e6,
                need * 1e6,
                need * 1e6,
                (grid.ly() - need) * 1e6
            ),
        ));
    }
    Ok(cell)
}

/// The rigid shape of a `[[particle]]` table.
pub fn particle_shape(i: usize, p: &ParticleConfig) -> Result<Shape, ConfigError> {
    let key = |k: &str| format!("particle[{i}].{k}");
    let bad = |k: &str, e: crate::rigid::RigidError| config_error(key(k), e.to_string());
    match p.shape.as_str() {
        "disk" => {
            let r = p.radius_um.ok_or_else(|| {
                config_error(key("radius_um"), "is required for shape = \"disk\"")
            })?;
            Shape::disk(r * 1e-6).map_err(|e| bad("radius_um", e))
        }
        "ellipse" => {
            let [a, b] = p.semi_axes_um.ok_or_else(|| {
                config_error(
                    key("semi_axes_um"),
                    "is required for shape = \"ellipse\" ([a, b] in um)",
                )
            })?;
            Shape::ellipse(a * 1e-6, b * 1e-6).map_err(|e| bad("semi_axes_um", e))
        }
        "cell-rest" => {
            let s = p.swelling_ratio.ok_or_else(|| {
                config_error(
                    key("swelling_ratio"),
                    "is required for shape = \"cell-rest\" (0.481: biconcave, 0.9: elliptic)",
                )
            })?;
            crate::config::in_range(&key("swelling_ratio"), s, 0.05, 1.0)?;
            let params = MembraneParams::paper(crate::membrane::model::N_PAPER, s, 1.0)
                .map_err(|e| config_error(key("swelling_ratio"), e.to_string()))?;
            let rest = rest_shape(&params).map_err(|e| {
                config_error(key("swelling_ratio"), format!("no resting shape: {e}"))
            })?;
            Shape::polygon(rest.nodes).map_err(|e| bad("swelling_ratio", e))
        }
        other => Err(config_error(
            key("shape"),
            format!("= {other:?}: allowed values \"disk\", \"ellipse\", \"cell-rest\""),
        )),
    }
}

fn build_particle(i: usize, p: &ParticleConfig, grid: &Grid) -> Result<Particle, ConfigError> {
    let key = |k: &str| format!("particle[{i}].{k}");
    let shape = particle_shape(i, p)?;
    let motion = match p.motion.as_str() {
        "free" => Motion::Free,
        "horizontal" => Motion::Horizontal,
        other => {
            return Err(config_error(
                key("motion"),
                format!("= {other:?}: allowed values \"free\", \"horizontal\""),
            ));
        }
    };
    let coupling = match p.coupling.as_str() {
        "multiplier" => Coupling::Multiplier,
        "projection" => Coupling::Projection,
        other => {
            return Err(config_error(
                key("coupling"),
                format!("= {other:?}: allowed values \"multiplier\", \"projection\""),
            ));
        }
    };
    crate::config::finite(&key("angle_deg"), p.angle_deg)?;
    let center = [p.center_um[0] * 1e-6, p.center_um[1] * 1e-6];
    Particle::new(shape, center, p.angle_deg.to_radians(), motion, grid)
        .map(|p| p.with_coupling(coupling))
        .map_err(|e| config_error(key("center_um"), e.to_string()))
}

fn add_into(a: &mut [f64], b: &[f64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
}

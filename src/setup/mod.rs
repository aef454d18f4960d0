//! Config -> model objects, once: the derived numbers of the drive and the
//! grid, the bodies and their couplings, the fluid solver, and the time-step
//! policy as typed limits ([`DtLimit`]).
//!
//! The time step is chosen here and kept in one place afterwards: the fluid
//! solver is factored for it ([`FluidSolver::dt`]), and every coupling reads
//! it from there through the step context.
//!
//! * `limits`: the time-step policy ([`DtLimit`], [`choose_dt`]);
//! * `derive`: the derived numbers ([`Derived`]);
//! * `bodies`: cells and particles from their tables;
//! * `bounds`: input bounds checked before allocation, the cost estimate.

mod bodies;
mod bounds;
mod derive;
pub mod frame;
mod limits;

pub use bodies::{build_cell, build_particle, cell_params, particle_shape};
pub use bounds::*;
pub use derive::{Derived, derive};
pub use limits::*;

use crate::config::{Config, ConfigError, Frame, ParticleCoupling, config_error, ms_to_s, s_to_ms};
use crate::coupling::{
    CellCoupling, ConstraintCoupling, GreenMobility, MarkerLayout, ParticleScheme,
    ProjectionCoupling, StepMobility,
};
use crate::fluid::{FluidParams, FluidSolver, FluidState, PressurePredictor};
use crate::grid::Grid;
use crate::membrane::cell::Cell;
use crate::membrane::geometry;
use crate::rigid::Particle;
use crate::rigid::particle::OUTLINE_POINTS;
use bodies::check_overlaps;

/// Everything a run is made of, built once from a config.
pub struct Model {
    /// The fully resolved config (dt filled in).
    pub config: Config,
    /// Derived numbers.
    pub derived: Derived,
    /// The grid.
    pub grid: Grid,
    /// The fluid solver, factored for the run's dt.
    pub solver: FluidSolver,
    /// The fluid at rest in the lab (at `-frame_velocity` in the frame).
    pub state: FluidState,
    /// Speed of the frame the flow is solved in (m/s; 0 in the lab frame):
    /// lab x = x + U t, lab u = u + U.
    pub frame_velocity: f64,
    /// Time-step limits considered.
    pub limits: Vec<DtLimit>,
    /// Red blood cells.
    pub cells: Vec<Cell>,
    /// Their couplings, one per cell.
    pub cell_couplings: Vec<CellCoupling>,
    /// Rigid particles.
    pub particles: Vec<Particle>,
    /// Their couplings, one per particle.
    pub particle_couplings: Vec<ParticleScheme>,
    /// The linear step from rest and its Green's-function table, where an
    /// implicit coupling needs them.
    pub linear: Option<(StepMobility, GreenMobility)>,
}

/// Validate `config`, build the bodies, choose dt, build the solver and couplings.
pub fn build(config: Config) -> Result<Model, ConfigError> {
    build_with_dt(config, None)
}

/// [`build`], with the time step `exact_dt` (s) instead of the one the
/// config gives, where it is the same to rounding (a relative 1e-12): a
/// resumed run takes the exact `dt` of its checkpoint, which the
/// `time.dt_ms` written in `config.toml` may miss by an ulp.
pub fn build_with_dt(mut config: Config, exact_dt: Option<f64>) -> Result<Model, ConfigError> {
    let derived = derive(&config)?;
    let grid = Grid::new(derived.nx, derived.ny, derived.h, false);
    let kernel = config.ib.kernel;
    let cells = config
        .cells
        .iter()
        .enumerate()
        .map(|(i, c)| build_cell(i, c, &grid, kernel))
        .collect::<Result<Vec<_>, _>>()?;
    let mut particles = config
        .particles
        .iter()
        .enumerate()
        .map(|(i, p)| build_particle(i, p, &grid, config.fluid.viscosity_pa_s))
        .collect::<Result<Vec<_>, _>>()?;
    check_overlaps(&grid, &cells, &particles)?;
    let spans: Vec<[f64; 2]> = cells
        .iter()
        .map(|c| y_span(&c.nodes))
        .chain(
            particles
                .iter()
                .map(|p| y_span(&p.outline_world(OUTLINE_POINTS))),
        )
        .collect();
    let frame_velocity = frame::frame_velocity(&config, derived.height, derived.u_max, &spans)?;
    if config.fluid.frame != Frame::Lab {
        config.fluid.frame_velocity_m_s = Some(frame_velocity);
    }
    let pressure_predictor = *config
        .fluid
        .pressure_predictor
        .get_or_insert_with(|| default_pressure_predictor(&config.particles));
    let limits = dt_limits(&config, &derived, &grid, &cells, &particles)?;
    let dt = match (exact_dt, config.time.dt_ms) {
        // The run was accepted at this dt (its stability estimates may
        // differ at another probe step: they are the checkpoint's to report).
        (Some(exact), Some(ms)) if (ms_to_s(ms) - exact).abs() <= 1e-12 * exact => exact,
        (Some(exact), ms) => {
            return Err(config_error(
                "time.dt_ms",
                format!(
                    "= {ms:?} ms, but the checkpoint was taken at dt = {:e} ms",
                    s_to_ms(exact)
                ),
            ));
        }
        (None, _) => choose_dt(&mut config, &limits)?,
    };
    let steps = ms_to_s(config.time.end_ms) / dt;
    if steps > MAX_STEPS {
        return Err(config_error(
            "time.end_ms",
            format!(
                "= {} ms at dt = {:.4e} ms is {steps:.3e} steps; at most {MAX_STEPS:e} \
                 (a shorter run, or a larger time.output_every_ms / time.dt_ms)",
                config.time.end_ms,
                s_to_ms(dt)
            ),
        ));
    }
    let params = FluidParams {
        density: config.fluid.density_kg_m3,
        viscosity: config.fluid.viscosity_pa_s,
        dt,
        body_force_x: derived.body_force,
        wall_bottom: config.fluid.bottom_wall_velocity_m_s - frame_velocity,
        wall_top: config.fluid.top_wall_velocity_m_s - frame_velocity,
        advection: config.fluid.advection,
        pressure_predictor,
    };
    let solver = FluidSolver::new(&grid, params);
    let mut state = FluidState::at_rest(&grid);
    if frame_velocity != 0.0 {
        // At rest in the lab: the fluid and the particles move at -U in the frame.
        state.u.data.fill(-frame_velocity);
        for p in &mut particles {
            p.set_velocity([-frame_velocity, 0.0], 0.0)
                .map_err(|e| config_error("fluid.frame_velocity_m_s", e.to_string()))?;
        }
    }
    let kind = config.time.membrane_coupling;
    let cell_couplings: Vec<CellCoupling> = cells.iter().map(|_| CellCoupling::new(kind)).collect();
    let particle_couplings: Vec<ParticleScheme> = config
        .particles
        .iter()
        .map(|p| match p.coupling {
            ParticleCoupling::Projection => ParticleScheme::Projection(ProjectionCoupling::new()),
            ParticleCoupling::Constraint => {
                let layout = MarkerLayout {
                    spacing_h: p.marker_spacing_h,
                    ..MarkerLayout::DEFAULT
                };
                let mut k = ConstraintCoupling::with_step(p.kernel, layout, p.constraint_step);
                k.set_solve(p.constraint_solve, p.constraint_tolerance);
                ParticleScheme::Constraint(Box::new(k))
            }
        })
        .collect();
    // The Green's table must cover every implicit body: the semi-implicit and
    // trapezoidal cells (by perimeter) and the constrained particles (by diameter).
    let semi_cells = kind.is_implicit() && !cells.is_empty();
    let cell_width = cells
        .iter()
        .filter(|_| semi_cells)
        .map(|c| GreenMobility::half_width_for(&grid, geometry::perimeter(&c.nodes)));
    let particle_width = particles
        .iter()
        .zip(&particle_couplings)
        .filter(|(_, k)| k.needs_mobility())
        .map(|(p, _)| ConstraintCoupling::table_half_width(&grid, &p.shape));
    let half_width = cell_width.chain(particle_width).max();
    if let Some(w) = half_width {
        let table = green_bytes(grid.ny, w);
        if fluid_bytes(grid.nx, grid.ny) + table > MAX_BYTES {
            return Err(config_error(
                "channel.height_um",
                format!(
                    "the implicit couplings' Green's-function table for a {}-row channel takes \
                     about {:.1} GiB; at most {:.0} GiB in all (a lower channel, a coarser grid, \
                     or explicit / projection couplings)",
                    grid.ny,
                    table / GIB,
                    MAX_BYTES / GIB
                ),
            ));
        }
    }
    let linear = half_width.map(|half_width| {
        let mut linear = StepMobility::of(&solver);
        let green = GreenMobility::new(&grid, &mut linear, half_width);
        (linear, green)
    });
    Ok(Model {
        config,
        derived,
        frame_velocity,
        grid,
        solver,
        state,
        limits,
        cells,
        cell_couplings,
        particles,
        particle_couplings,
        linear,
    })
}

/// The lowest and highest y (m) of a set of points.
fn y_span(points: &[[f64; 2]]) -> [f64; 2] {
    points
        .iter()
        .fold([f64::INFINITY, f64::NEG_INFINITY], |s, p| {
            [s[0].min(p[1]), s[1].max(p[1])]
        })
}

/// `fluid.pressure_predictor` left out: `extrapolated` where a particle is
/// coupled by the constraint (its moving shell's pressure jump is most of
/// the constraint's time error when the predictor lags a step,
/// docs/issue10-first-order-analysis.md), else `previous` (the cells'
/// schemes were validated with it).
pub fn default_pressure_predictor(
    particles: &[crate::config::ParticleConfig],
) -> PressurePredictor {
    if particles
        .iter()
        .any(|p| p.coupling == ParticleCoupling::Constraint)
    {
        PressurePredictor::Extrapolated
    } else {
        PressurePredictor::Previous
    }
}

#[cfg(test)]
mod tests;

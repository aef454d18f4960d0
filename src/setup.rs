//! Config -> model objects, once: the derived numbers of the drive and the
//! grid, the bodies and their couplings, the fluid solver, and the time-step
//! policy as typed limits ([`DtLimit`]).
//!
//! The time step is chosen here and kept in one place afterwards: the fluid
//! solver is factored for it ([`FluidSolver::dt`]), and every coupling reads
//! it from there through the step context.

use crate::config::{
    CellConfig, Config, ConfigError, InitialShape, KernelKind, ParticleConfig, ParticleCoupling,
    ShapeKind, config_error, finite, in_range, ms_to_s, paper, positive, s_to_ms, whole_cells,
};
use crate::coupling::{
    CellCoupling, ConstraintCoupling, GreenMobility, ParticleScheme, ProjectionCoupling,
    StepMobility, explicit_stable_dt,
};
use crate::fluid::{FluidParams, FluidSolver, FluidState, body_force_for_u_max, poiseuille_u_max};
use crate::grid::Grid;
use crate::ib::min_wall_distance;
use crate::membrane::cell::Cell;
use crate::membrane::{MembraneParams, geometry, rest_shape};
use crate::rigid::{Particle, Shape};
use serde::Serialize;

/// Largest `K = mu dt / (rho h^2)` the automatic time step allows for a
/// particle (an accuracy limit). For the rigid projection the smearing sets
/// it; the rigid constraint keeps it for now because its centreline
/// oscillation converges at first order in dt (damped out within 30 ms at
/// the advective step, K = 82; `docs/issue10.md`).
pub const PARTICLE_MAX_K: f64 = 20.0;

/// Fraction of the viscous time `rho H^2 / mu` a body-free flow's automatic
/// step may take (an accuracy limit).
pub const VISCOUS_FRACTION: f64 = 1.0 / 200.0;

/// Largest automatic step (s), whatever the limits (a flow at rest has none).
pub const DT_CEILING: f64 = 1e-4;

/// What a time-step limit guards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitKind {
    /// Beyond it the scheme blows up: a given `time.dt_ms` beyond it is refused.
    Stability,
    /// Beyond it the answer is not accurate enough: it guides the automatic
    /// choice only.
    Accuracy,
    /// Reported, not binding (e.g. the explicit IB limit when the coupling is
    /// semi-implicit).
    Info,
}

/// One time-step limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DtLimit {
    /// What it guards.
    pub kind: LimitKind,
    /// Where it comes from, e.g. `advective h/u_max`.
    pub what: String,
    /// The limit (s).
    #[serde(skip)]
    pub seconds: f64,
    /// The limit (ms), as written to `summary.json`.
    pub ms: f64,
    /// Whether it is an estimate that `time.skip_stability_check` may override.
    pub estimate: bool,
}

impl DtLimit {
    fn new(kind: LimitKind, what: impl Into<String>, seconds: f64, estimate: bool) -> Self {
        Self {
            kind,
            what: what.into(),
            seconds,
            ms: s_to_ms(seconds),
            estimate,
        }
    }

    /// Whether it binds the automatic choice.
    pub fn binding(&self) -> bool {
        self.kind != LimitKind::Info
    }

    /// A one-line label for the run log.
    pub fn label(&self) -> String {
        match self.kind {
            LimitKind::Stability => format!("stability: {}", self.what),
            LimitKind::Accuracy => format!("accuracy: {}", self.what),
            LimitKind::Info => format!("info: {} (not binding)", self.what),
        }
    }
}

/// The limits that apply to a run with these bodies. `dt_probe` (s) is
/// the step the explicit IB limit is measured at (it depends on dt).
pub fn dt_limits(
    config: &Config,
    derived: &Derived,
    grid: &Grid,
    cells: &[Cell],
    particles: &[Particle],
) -> Vec<DtLimit> {
    let (rho, mu) = (config.fluid.density_kg_m3, config.fluid.viscosity_pa_s);
    let mut limits = vec![DtLimit::new(
        LimitKind::Stability,
        "advective h/u_max",
        derived.dt_advective,
        false,
    )];
    if cells.is_empty() && particles.is_empty() {
        // A body-free flow: keep the step a fraction of the viscous time.
        let viscous_time = rho * derived.height * derived.height / mu;
        limits.push(DtLimit::new(
            LimitKind::Accuracy,
            "viscous time / 200",
            viscous_time * VISCOUS_FRACTION,
            false,
        ));
    }
    if !particles.is_empty() {
        // The implicit viscous step smears a projected particle over about
        // sqrt(K) cells, K = mu dt / (rho h^2). Measured on
        // particle-center-elliptic: at K = 82 the oscillation about the
        // centreline is damped out within 150 ms; at K = 20 it persists
        // (and grows slightly), as in the paper.
        let h = derived.h;
        limits.push(DtLimit::new(
            LimitKind::Accuracy,
            format!("particle K = mu dt/(rho h^2) <= {PARTICLE_MAX_K}"),
            PARTICLE_MAX_K * rho * h * h / mu,
            false,
        ));
    }
    let start = (config.time.safety * derived.dt_advective).min(DT_CEILING);
    let probe = config.time.dt_ms.map_or(start, ms_to_s);
    let semi = config.time.membrane_coupling.is_implicit();
    for c in cells {
        // A non-finite estimate (forces overflowing at extreme inputs) binds as 0.
        let lim = Some(explicit_stable_dt(grid, rho, mu, c, probe))
            .filter(|l| l.is_finite() && *l > 0.0)
            .unwrap_or(0.0);
        let what = format!("explicit IB coupling ({})", c.name);
        let kind = if semi {
            LimitKind::Info
        } else {
            LimitKind::Stability
        };
        limits.push(DtLimit::new(kind, what, lim, true));
    }
    limits
}

/// The time step (s): the given `time.dt_ms`, checked against the stability
/// limits, or the automatic choice `safety x` the smallest binding limit,
/// shortened to land exactly on the output times (then written into
/// `config.time.dt_ms`, so the resolved config reruns with it).
pub fn choose_dt(config: &mut Config, limits: &[DtLimit]) -> Result<f64, ConfigError> {
    let safety = config.time.safety;
    let limit = limits
        .iter()
        .filter(|l| l.binding())
        .map(|l| l.seconds)
        .fold(f64::INFINITY, f64::min);
    match config.time.dt_ms {
        Some(ms) => {
            let dt = ms_to_s(ms);
            let skip = config.time.skip_stability_check;
            if let Some(l) = limits
                .iter()
                .find(|l| dt > l.seconds && l.kind == LimitKind::Stability && !(skip && l.estimate))
            {
                return Err(config_error(
                    "time.dt_ms",
                    format!(
                        "= {ms} ms is beyond the {} stability limit {:.4e} ms; allowed range (0, {:.4e}] \
                         (leave time.dt_ms out to have {:.4e} ms chosen)",
                        l.what,
                        l.ms,
                        l.ms,
                        s_to_ms(safety * limit)
                    ),
                ));
            }
            Ok(dt)
        }
        None if limit.is_nan() || limit <= 0.0 => Err(config_error(
            "time.dt_ms",
            "no time step is stable here (a stability estimate is zero or failed); \
             check the cell's constants and the flow",
        )),
        None => {
            // No binding limit (a flow at rest): DT_CEILING, within the run.
            let dt = (safety * limit)
                .min(DT_CEILING)
                .min(ms_to_s(config.time.end_ms));
            // Land exactly on the output times.
            let out = ms_to_s(config.time.output_every_ms);
            let n = (out / dt).ceil().max(1.0);
            let dt = out / n;
            config.time.dt_ms = Some(s_to_ms(dt));
            Ok(dt)
        }
    }
}

/// Bodies may not overlap: no outline point of one inside another (x periodic).
fn check_overlaps(grid: &Grid, cells: &[Cell], particles: &[Particle]) -> Result<(), ConfigError> {
    let outlines: Vec<(String, Vec<[f64; 2]>)> = cells
        .iter()
        .enumerate()
        .map(|(i, c)| (format!("cell.{i}.center_um"), c.nodes.clone()))
        .chain(
            particles
                .iter()
                .enumerate()
                .map(|(i, p)| (format!("particle.{i}.center_um"), p.outline_unwrapped())),
        )
        .collect();
    let lx = grid.lx();
    for (a, (ka, pa)) in outlines.iter().enumerate() {
        for (kb, pb) in &outlines[a + 1..] {
            let hit = [-lx, 0.0, lx].iter().any(|&sx| {
                pa.iter().any(|q| inside(pb, [q[0] + sx, q[1]]))
                    || pb.iter().any(|q| inside(pa, [q[0] - sx, q[1]]))
            });
            if hit {
                return Err(config_error(
                    kb.clone(),
                    format!("the body overlaps the one of `{ka}`: move one of them"),
                ));
            }
        }
    }
    Ok(())
}

/// Whether `p` is inside the closed polygon `poly` (crossing number).
fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut c = false;
    for (k, a) in poly.iter().enumerate() {
        let b = poly[(k + 1) % poly.len()];
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                c = !c;
            }
        }
    }
    c
}

/// `case.name` names the default output folder `out/<name>`: it must be one
/// plain path component, so that no config writes outside the output root.
fn check_case_name(name: &str) -> Result<(), ConfigError> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '+'));
    if ok {
        Ok(())
    } else {
        Err(config_error(
            "case.name",
            format!(
                "= {name:?}: must be 1 to 100 characters of letters, digits, '-', '_', '.', '+' \
                 (it names the folder out/<name>), not \".\" or \"..\""
            ),
        ))
    }
}

/// Most grid cells along either direction.
pub const MAX_CELLS_ALONG: usize = 1 << 16;

/// Most memory (bytes) a run may plan for, estimated before anything is allocated.
pub const MAX_BYTES: f64 = 16.0 * GIB;

/// Largest flow or wall speed (m/s): microfluidic flows are mm/s to cm/s.
pub const MAX_VELOCITY_M_S: f64 = 10.0;

/// Most time steps a run may take.
pub const MAX_STEPS: f64 = 1e9;

/// Most membrane nodes of a cell: the dense `2N x 2N` work of the resting
/// shape and of the semi-implicit step grows as `N^3` (N = 512: about 20 s of
/// setup on this machine).
pub const MAX_NODES: usize = 512;

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// Bytes the fluid solver and state take for an `nx x ny` grid: 20 doubles
/// per cell (u, v, their AB2 history, the pressure and four spectral arrays
/// of complex rows, the y-solvers' factors, row buffers). Measured: a
/// body-free 2560 x 256 run peaks at 74.7 MB resident, 114 bytes (14
/// doubles) per cell with the binary; 20 leaves room.
pub fn fluid_bytes(nx: usize, ny: usize) -> f64 {
    20.0 * 8.0 * nx as f64 * ny as f64
}

/// Bytes of the Green's-function table of the step mobility: `2 ny + 1`
/// responses, each `(2 ny + 1) (2 w + 9)` doubles.
pub fn green_bytes(ny: usize, half_width: usize) -> f64 {
    let rows = (2 * ny + 1) as f64;
    8.0 * rows * rows * (2 * half_width + 9) as f64
}

/// A rough wall-time estimate (s) of a run on one thread of this project's
/// development machine (2-core Xeon): 12 ns per grid cell per fluid step
/// (twice that with a semi-implicit cell: two fluid solves), plus the dense
/// work of each semi-implicit cell, `~ 1 ns x (2N)^3` per step, plus 0.3 ms per
/// particle step. For planning, not a promise.
pub fn estimate_wall_seconds(
    grid_cells: usize,
    semi_implicit_nodes: &[usize],
    particles: usize,
    steps: f64,
) -> f64 {
    let semi = !semi_implicit_nodes.is_empty();
    let fluid = 12e-9 * grid_cells as f64 * if semi { 2.0 } else { 1.0 };
    let dense: f64 = semi_implicit_nodes
        .iter()
        .map(|&n| 1e-9 * (2.0 * n as f64).powi(3))
        .sum();
    steps * (fluid + dense + 3e-4 * particles as f64)
}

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
    /// The fluid at rest.
    pub state: FluidState,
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
pub fn build(mut config: Config) -> Result<Model, ConfigError> {
    let derived = derive(&config)?;
    let grid = Grid::new(derived.nx, derived.ny, derived.h, false);
    let kernel = config.ib.kernel;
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
    check_overlaps(&grid, &cells, &particles)?;
    let limits = dt_limits(&config, &derived, &grid, &cells, &particles);
    let dt = choose_dt(&mut config, &limits)?;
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
        wall_bottom: config.fluid.bottom_wall_velocity_m_s,
        wall_top: config.fluid.top_wall_velocity_m_s,
        advection: config.fluid.advection,
    };
    let solver = FluidSolver::new(&grid, params);
    let state = FluidState::at_rest(&grid);
    let kind = config.time.membrane_coupling;
    let cell_couplings: Vec<CellCoupling> = cells.iter().map(|_| CellCoupling::new(kind)).collect();
    let particle_couplings: Vec<ParticleScheme> = config
        .particles
        .iter()
        .map(|p| match p.coupling {
            ParticleCoupling::Projection => ParticleScheme::Projection(ProjectionCoupling::new()),
            ParticleCoupling::Constraint => {
                ParticleScheme::Constraint(ConstraintCoupling::new(kernel))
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

/// Derived numbers of a validated config (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct Derived {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell side (m).
    pub h: f64,
    /// Channel height (m).
    pub height: f64,
    /// Driving body force (N/m^3).
    pub body_force: f64,
    /// Poiseuille centreline velocity of the drive alone (m/s).
    pub u_max: f64,
    /// Nominal Reynolds number rho U_mean H / mu of the drive.
    pub reynolds: f64,
    /// Wall shear rate of the Poiseuille flow, 4 u_max / H (1/s).
    pub wall_shear_rate: f64,
    /// Velocity scale for the advective limit (m/s).
    pub velocity_scale: f64,
    /// Advective limit on dt, h / velocity_scale (s); infinite at rest.
    pub dt_advective: f64,
}

/// Check every value of the channel, fluid, time and output sections; return
/// the derived numbers. Does not choose dt.
pub fn derive(config: &Config) -> Result<Derived, ConfigError> {
    check_case_name(&config.case.name)?;
    let c = &config.channel;
    positive("channel.length_um", c.length_um)?;
    positive("channel.height_um", c.height_um)?;
    positive("channel.cells_per_um", c.cells_per_um)?;
    let nx = whole_cells("channel.length_um", c.length_um * c.cells_per_um)?;
    let ny = whole_cells("channel.height_um", c.height_um * c.cells_per_um)?;
    if !nx.is_multiple_of(2) {
        return Err(config_error(
            "channel.length_um",
            format!("gives {nx} cells along x; the FFT layout needs an even number"),
        ));
    }
    if nx < 8 || ny < 8 {
        return Err(config_error(
            "channel.cells_per_um",
            format!("gives a {nx} x {ny} grid; at least 8 cells each way are needed"),
        ));
    }
    let bytes = fluid_bytes(nx, ny);
    if nx > MAX_CELLS_ALONG || ny > MAX_CELLS_ALONG || bytes > MAX_BYTES {
        return Err(config_error(
            "channel.cells_per_um",
            format!(
                "gives a {nx} x {ny} grid, about {:.1} GiB for the fluid alone; allowed: at most \
                 {MAX_CELLS_ALONG} cells each way and {:.0} GiB (a smaller channel or a coarser grid)",
                bytes / GIB,
                MAX_BYTES / GIB
            ),
        ));
    }
    let h = 1e-6 / c.cells_per_um;
    let height = c.height_um * 1e-6;
    let f = &config.fluid;
    // Water is 1000 kg/m^3 and 1e-3 Pa s; the ranges leave decades each way
    // and keep rho/dt and mu/h^2 finite.
    in_range("fluid.density_kg_m3", f.density_kg_m3, 1e-3, 1e5)?;
    in_range("fluid.viscosity_pa_s", f.viscosity_pa_s, 1e-7, 1e3)?;
    finite("fluid.top_wall_velocity_m_s", f.top_wall_velocity_m_s)?;
    finite("fluid.bottom_wall_velocity_m_s", f.bottom_wall_velocity_m_s)?;
    let drives = [
        ("fluid.reynolds", f.reynolds),
        ("fluid.max_velocity_m_s", f.max_velocity_m_s),
        ("fluid.pressure_gradient_pa_m", f.pressure_gradient_pa_m),
    ];
    let set: Vec<&str> = drives
        .iter()
        .filter(|d| d.1.is_some())
        .map(|d| d.0)
        .collect();
    if set.len() != 1 {
        let what = if set.is_empty() {
            "no drive is given".to_string()
        } else {
            format!("conflicting drives {}", set.join(", "))
        };
        return Err(config_error(
            "fluid",
            format!(
                "{what}: give exactly one of `fluid.reynolds`, `fluid.max_velocity_m_s`, \
                 `fluid.pressure_gradient_pa_m` (0 for a flow driven by the walls alone)"
            ),
        ));
    }
    let (mu, rho) = (f.viscosity_pa_s, f.density_kg_m3);
    let body_force = if let Some(re) = f.reynolds {
        finite("fluid.reynolds", re)?;
        // Poiseuille: the mean velocity is f H^2 / (12 mu).
        let u_mean = re * mu / (rho * height);
        12.0 * mu * u_mean / (height * height)
    } else if let Some(um) = f.max_velocity_m_s {
        finite("fluid.max_velocity_m_s", um)?;
        body_force_for_u_max(um, height, mu)
    } else {
        let g = f.pressure_gradient_pa_m.unwrap_or(0.0);
        finite("fluid.pressure_gradient_pa_m", g)?;
        g
    };
    let u_max = poiseuille_u_max(body_force, height, mu);
    let reynolds = rho * (u_max / 1.5) * height / mu;
    let velocity_scale = u_max
        .abs()
        .max(f.top_wall_velocity_m_s.abs())
        .max(f.bottom_wall_velocity_m_s.abs());
    if velocity_scale.is_nan() || velocity_scale > MAX_VELOCITY_M_S {
        let key = set.first().copied().unwrap_or("fluid");
        let key = if u_max.abs() <= MAX_VELOCITY_M_S {
            if f.top_wall_velocity_m_s.abs() > MAX_VELOCITY_M_S {
                "fluid.top_wall_velocity_m_s"
            } else {
                "fluid.bottom_wall_velocity_m_s"
            }
        } else {
            key
        };
        return Err(config_error(
            key,
            format!(
                "gives a velocity scale of {velocity_scale:.4e} m/s; allowed at most \
                 {MAX_VELOCITY_M_S} m/s (the paper's flow: 0.075 m/s)"
            ),
        ));
    }
    let dt_advective = if velocity_scale > 0.0 {
        h / velocity_scale
    } else {
        f64::INFINITY
    };
    let t = &config.time;
    positive("time.end_ms", t.end_ms)?;
    positive("time.output_every_ms", t.output_every_ms)?;
    if !(t.safety > 0.0 && t.safety <= 1.0) {
        return Err(config_error(
            "time.safety",
            format!("= {}: allowed range (0, 1]", t.safety),
        ));
    }
    if let Some(dt) = t.dt_ms {
        positive("time.dt_ms", dt)?;
        if ms_to_s(dt) > dt_advective {
            return Err(config_error(
                "time.dt_ms",
                format!(
                    "= {dt} ms is beyond the explicit advection limit h / u_max = {:.4e} ms \
                     (u_max = {velocity_scale:.4} m/s, h = {:.4e} um); allowed range (0, {:.4e}] \
                     (or leave it out to have it chosen)",
                    s_to_ms(dt_advective),
                    h * 1e6,
                    s_to_ms(dt_advective)
                ),
            ));
        }
        if dt > t.end_ms {
            return Err(config_error(
                "time.dt_ms",
                format!("= {dt} ms exceeds time.end_ms = {} ms", t.end_ms),
            ));
        }
    }
    if let Some(s) = config.output.shapes_every_ms {
        positive("output.shapes_every_ms", s)?;
    }
    Ok(Derived {
        nx,
        ny,
        h,
        height,
        body_force,
        u_max,
        reynolds,
        wall_shear_rate: 4.0 * u_max / height,
        velocity_scale,
        dt_advective,
    })
}

/// Membrane constants of a `[[cell]]` table, with errors naming its keys.
pub fn cell_params(i: usize, c: &CellConfig) -> Result<MembraneParams, ConfigError> {
    let key = |k: &str| format!("cell.{i}.{k}");
    in_range(&key("swelling_ratio"), c.swelling_ratio, 0.05, 1.0)?;
    positive(&key("radius_um"), c.radius_um)?;
    in_range(&key("radius_um"), c.radius_um, 1e-3, 1e3)?;
    // Energies per unit depth (J/m); the paper's are 5e-8, 5e-10 and 1e-5:
    // the ranges leave 6+ decades each way and keep the forces finite.
    in_range(&key("k_l"), c.k_l, 1e-15, 1.0)?;
    in_range(&key("k_s"), c.k_s, 1e-15, 1.0)?;
    in_range(&key("k_b"), c.k_b, 0.0, 1.0)?;
    in_range(&key("bending_multiple"), c.bending_multiple, 0.0, 1e6)?;
    if !(8..=MAX_NODES).contains(&c.nodes) {
        return Err(config_error(
            key("nodes"),
            format!("= {}: allowed range [8, {MAX_NODES}]", c.nodes),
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
    .map_err(|e| config_error(format!("cell.{i}"), e.to_string()))
}

pub fn build_cell(
    i: usize,
    c: &CellConfig,
    grid: &Grid,
    kernel: KernelKind,
) -> Result<Cell, ConfigError> {
    let key = |k: &str| format!("cell.{i}.{k}");
    let params = cell_params(i, c)?;
    finite(&key("angle_deg"), c.angle_deg)?;
    let shape = match c.initial_shape {
        InitialShape::Rest => {
            rest_shape(&params)
                .map_err(|e| config_error(key("swelling_ratio"), format!("no resting shape: {e}")))?
                .nodes
        }
        InitialShape::Circle => (0..c.nodes)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / c.nodes as f64;
                [params.r0 * t.cos(), params.r0 * t.sin()]
            })
            .collect(),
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
    .map_err(|e| config_error(format!("cell.{i}"), e.to_string()))?;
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
    let key = |k: &str| format!("particle.{i}.{k}");
    let bad = |k: &str, e: crate::rigid::RigidError| config_error(key(k), e.to_string());
    let unused = |k: &str, set: bool, for_shape: &str| {
        if set {
            Err(config_error(
                key(k),
                format!(
                    "is not used by shape = {:?}; it belongs to shape = \"{for_shape}\" (remove it)",
                    p.shape
                ),
            ))
        } else {
            Ok(())
        }
    };
    if p.shape != ShapeKind::Disk {
        unused("radius_um", p.radius_um.is_some(), "disk")?;
    }
    if p.shape != ShapeKind::Ellipse {
        unused("semi_axes_um", p.semi_axes_um.is_some(), "ellipse")?;
    }
    if p.shape != ShapeKind::CellRest {
        unused("swelling_ratio", p.swelling_ratio.is_some(), "cell-rest")?;
    }
    match p.shape {
        ShapeKind::Disk => {
            let r = p.radius_um.ok_or_else(|| {
                config_error(key("radius_um"), "is required for shape = \"disk\"")
            })?;
            Shape::disk(r * 1e-6).map_err(|e| bad("radius_um", e))
        }
        ShapeKind::Ellipse => {
            let [a, b] = p.semi_axes_um.ok_or_else(|| {
                config_error(
                    key("semi_axes_um"),
                    "is required for shape = \"ellipse\" ([a, b] in um)",
                )
            })?;
            Shape::ellipse(a * 1e-6, b * 1e-6).map_err(|e| bad("semi_axes_um", e))
        }
        ShapeKind::CellRest => {
            let s = p.swelling_ratio.ok_or_else(|| {
                config_error(
                    key("swelling_ratio"),
                    "is required for shape = \"cell-rest\" (0.481: biconcave, 0.9: elliptic)",
                )
            })?;
            in_range(&key("swelling_ratio"), s, 0.05, 1.0)?;
            let params = MembraneParams::paper(paper::NODES, s, 1.0)
                .map_err(|e| config_error(key("swelling_ratio"), e.to_string()))?;
            let rest = rest_shape(&params).map_err(|e| {
                config_error(key("swelling_ratio"), format!("no resting shape: {e}"))
            })?;
            Shape::polygon(rest.nodes).map_err(|e| bad("swelling_ratio", e))
        }
    }
}

pub fn build_particle(i: usize, p: &ParticleConfig, grid: &Grid) -> Result<Particle, ConfigError> {
    let key = |k: &str| format!("particle.{i}.{k}");
    let shape = particle_shape(i, p)?;
    finite(&key("angle_deg"), p.angle_deg)?;
    let center = [p.center_um[0] * 1e-6, p.center_um[1] * 1e-6];
    Particle::new(shape, center, p.angle_deg.to_radians(), p.motion, grid)
        .map_err(|e| config_error(key("center_um"), e.to_string()))
}

#[cfg(test)]
#[path = "setup_tests.rs"]
mod tests;

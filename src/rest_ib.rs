//! The paper's way to a resting shape: deflation of the circle in quiescent
//! fluid by the full immersed boundary method (compare
//! [`crate::membrane::rest_shape()`], the direct energy minimisation).
//!
//! # Procedure ([`deflate_in_fluid_with`])
//!
//! 1. The cell (`k_l`, `k_b`, `k_s`, N, R0 of the given [`CellConfig`], the
//!    paper's constants unchanged) starts as the *same* seeded circle as the
//!    minimiser, [`seeded_circle`]`(R0, N, eps)` (`r = R0 (1 + eps cos 2 phi)`,
//!    default `eps = 1e-3`), at the centre of a square box of quiescent fluid
//!    (periodic in x, walls at the top and bottom; the paper's fluid).
//! 2. The target area `s_e` of the penalty `G_s = k_s/2 ((s - s_e)/s_e)^2` is
//!    set to `s* pi R0^2`, at once by default (`ramp_time = 0`), or ramped
//!    from the seeded polygon's area `s_0` over `ramp_time` with the smoothstep
//!    `s_e(t) = s_0 - (s_0 - s* pi R0^2) w(t / ramp_time)`, `w(x) = 3x^2 - 2x^3`,
//!    and then held.
//! 3. The cell moves by the explicit IB coupling (spread `-dE/dX`, fluid
//!    step, interpolate, `X += dt U`) at the measured stable dt of
//!    [`crate::coupling::explicit_stable_dt`] times `time.safety`
//!    (2.5e-8 s at s* = 0.481, 3.1e-8 s at 0.9 on the paper's grid).
//!    An IB membrane is slightly permeable: fluid leaks through it at a rate
//!    set by the pressure jump, so the enclosed area follows the penalty
//!    (`k_s (s - s_e)/s_e^2 ~ 1e6 Pa` at the start for s* = 0.481) with a
//!    delay: at the paper's grid the area is within 0.5 % of `s_e` after
//!    0.5 ms (s* = 0.481); at s* = 0.9 (smaller pressure) within 0.1 % after 3 ms.
//! 4. The run stops (after the ramp) when the area is within `area_tol` of
//!    `s* pi R0^2` and no node moved by more than `shape_tol` (m) over the
//!    last `check_every` (s) of simulated time, or at `max_time`;
//!    [`IbRestShape::converged`] says which.
//!
//! The steady state has zero node velocity, which for the IB mobility (nodes
//! 1.5 h apart) means zero node force: a critical point of the same energy as
//! the minimiser. The box only shapes the path, so the default box is 12.5 um
//! (a quarter of the paper's 25 x 25 um area, 4x faster); the grid is the
//! paper's (h = 0.156 um).
//!
//! # What was measured (paper constants, N = 76)
//!
//! * The area settles before the shape. Half a millisecond in (area 99.5 %
//!   deflated) the cell is still a transient multi-lobed star (long axis
//!   ~4.4-5.7 um); it then elongates and reaches the minimiser's outline. The
//!   unseeded circle in the paper's 25 um box gets there as well (7.642 um
//!   long, 2.02 um short, settled at 1.35 ms); the seed makes it slightly
//!   faster. Default options: s* = 0.481: long 7.641 um, short 1.990 um,
//!   biconcave, settled at 1.45 ms (minimiser 7.653 / 1.984 um, outlines
//!   within 9 nm); s* = 0.9: long 6.808, short 3.948 um, settled at 3.05 ms
//!   (minimiser 6.827 / 3.949 um, within 12 nm).
//! * Ramping the target (0.3-1 ms) does not help: the lag of the leaky area
//!   makes the pressure large anyway, the ring passes through crumpled
//!   states (bending energy up to ~1e-8 J/m against 9.3e-11 at the minimum)
//!   and settles more slowly (1 ms ramp: still 2.058 um short at 3 ms).
//! * A coarser grid (3.2 cells/um, nodes 0.74 h apart) does not settle:
//!   node-scale wrinkles are invisible to the grid, so they never relax
//!   (long axis 5.7-6.8 um after 3-13 ms).

use crate::config::{CellConfig, InitialShape, MembraneCoupling, config_error, s_to_ms};
use crate::membrane::geometry;
use crate::membrane::rest_shape::seeded_circle;
use crate::simulation::{SimError, Simulation};

/// Parameters of [`deflate_in_fluid_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct IbDeflateOptions {
    /// Time (s) over which the target area is ramped from the start area to
    /// `s* pi R0^2` (smoothstep); 0 (default): at once (see the module docs).
    pub ramp_time: f64,
    /// Simulated time limit (s), ramp included.
    pub max_time: f64,
    /// Side of the square fluid box (um); default 12.5 (the paper: 25).
    pub box_um: f64,
    /// Grid cells per um; default the paper's 6.4 (h = 0.156 um).
    pub cells_per_um: f64,
    /// Amplitude `eps` of the mode-2 seed; default 1e-3, as in the minimiser.
    pub perturbation: f64,
    /// Relative area tolerance `|s/s_e - 1|` of the stop test.
    pub area_tol: f64,
    /// Largest node displacement (m) over `check_every` for the stop test.
    pub shape_tol: f64,
    /// Interval (s) of the stop test.
    pub check_every: f64,
}

impl Default for IbDeflateOptions {
    fn default() -> Self {
        Self {
            ramp_time: 0.0,
            max_time: 10e-3,
            box_um: 12.5,
            cells_per_um: 6.4,
            perturbation: 1e-3,
            area_tol: 1e-3,
            shape_tol: 1e-9,
            check_every: 0.05e-3,
        }
    }
}

/// The outcome of [`deflate_in_fluid`].
#[derive(Debug, Clone)]
pub struct IbRestShape {
    /// Final nodes (m), centred, long axis along x.
    pub nodes: Vec<[f64; 2]>,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Fraction of the area change achieved, `(s_0 - s) / (s_0 - s_e)`.
    pub deflation_reached: f64,
    /// Whether the stop test (area and shape settled) was met before `max_time`.
    pub converged: bool,
    /// Time step (s).
    pub dt: f64,
    /// Grid cells (nx, ny).
    pub grid: (usize, usize),
    /// Largest node displacement (m) over the last test interval.
    pub last_motion: f64,
}

/// [`deflate_in_fluid_with`] with the default options and the time limit
/// `max_time` (s).
pub fn deflate_in_fluid(cell: &CellConfig, max_time: f64) -> Result<IbRestShape, SimError> {
    deflate_in_fluid_with(
        cell,
        &IbDeflateOptions {
            max_time,
            ..Default::default()
        },
    )
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The paper's way to a resting shape: deflate the seeded circle in quiescent
/// fluid through the full immersed boundary method with a ramped target area;
/// see the module docs for the procedure and `opt` for its parameters.
pub fn deflate_in_fluid_with(
    cell: &CellConfig,
    opt: &IbDeflateOptions,
) -> Result<IbRestShape, SimError> {
    deflate_in_fluid_watch(cell, opt, &mut |_| {})
}

/// [`deflate_in_fluid_with`], calling `watch` with the simulation at every
/// stop test (every `opt.check_every` of simulated time).
pub fn deflate_in_fluid_watch(
    cell: &CellConfig,
    opt: &IbDeflateOptions,
    watch: &mut dyn FnMut(&Simulation),
) -> Result<IbRestShape, SimError> {
    let bad = |k: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(config_error(k, format!("= {v}: must be finite and >= 0")))
        }
    };
    bad("ramp_time", opt.ramp_time)?;
    bad("max_time", opt.max_time)?;
    bad("check_every", opt.check_every)?;
    let mut c = cell.clone();
    c.initial_shape = InitialShape::Circle;
    c.center_um = [0.5 * opt.box_um, 0.5 * opt.box_um];
    let mut cfg = crate::presets::default_config();
    cfg.case.name = "rest-shape-ib".into();
    cfg.channel.length_um = opt.box_um;
    cfg.channel.height_um = opt.box_um;
    cfg.channel.cells_per_um = opt.cells_per_um;
    cfg.fluid.max_velocity_m_s = None;
    cfg.fluid.pressure_gradient_pa_m = Some(0.0);
    cfg.time.end_ms = s_to_ms(opt.max_time);
    cfg.time.output_every_ms = s_to_ms(opt.check_every).max(1e-6);
    cfg.cells = vec![c];
    cfg.time.dt_ms = None;
    cfg.time.membrane_coupling = MembraneCoupling::Explicit;
    let mut sim = Simulation::new(cfg)?;
    {
        let cl = &mut sim.cells[0];
        let ctr = geometry::centroid(&cl.nodes);
        let seed = seeded_circle(cl.params.r0, cl.params.n, opt.perturbation);
        cl.nodes = seed
            .iter()
            .map(|p| [p[0] + ctr[0], p[1] + ctr[1]])
            .collect();
    }
    let s0 = geometry::area(&sim.cells[0].nodes);
    let se = sim.cells[0].params.area_target;
    let target = |t: f64| {
        if opt.ramp_time > 0.0 {
            s0 - (s0 - se) * smoothstep(t / opt.ramp_time)
        } else {
            se
        }
    };
    sim.cells[0].params.area_target = target(0.0);
    let mut last = sim.cells[0].nodes.clone();
    let mut next_check = opt.check_every;
    let mut converged = false;
    let mut last_motion = f64::INFINITY;
    let fail = |m: String| config_error("cell", format!("IB deflation failed: {m}"));
    while sim.time < opt.max_time {
        // The target at the middle of the step.
        sim.cells[0].params.area_target = target(sim.time + 0.5 * sim.dt());
        sim.step().map_err(fail)?;
        if sim.time + 1e-9 * sim.dt() >= next_check {
            next_check += opt.check_every;
            // (Not `Simulation::health`: its velocity scale is 0 at rest.)
            let nodes = &sim.cells[0].nodes;
            let a = geometry::area(nodes);
            if !(a.is_finite() && a > 0.0 && sim.state.u.all_finite() && sim.state.v.all_finite()) {
                return Err(fail(format!(
                    "the membrane folded or blew up (area {a:e}) at t = {:.4} ms",
                    s_to_ms(sim.time)
                ))
                .into());
            }
            last_motion = nodes
                .iter()
                .zip(&last)
                .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                .fold(0.0, f64::max);
            last = nodes.clone();
            watch(&sim);
            if sim.time >= opt.ramp_time
                && ((a - se) / se).abs() < opt.area_tol
                && last_motion < opt.shape_tol
            {
                converged = true;
                break;
            }
        }
    }
    let nodes = &sim.cells[0].nodes;
    let a = geometry::area(nodes);
    let th = geometry::inclination_deg(nodes).to_radians();
    let out = geometry::place(nodes, [0.0, 0.0], -th);
    Ok(IbRestShape {
        nodes: out,
        time: sim.time,
        steps: sim.state.steps,
        deflation_reached: (s0 - a) / (s0 - se),
        converged,
        dt: sim.dt(),
        grid: (sim.grid.nx, sim.grid.ny),
        last_motion,
    })
}

/// Largest distance (m) between two closed outlines, both centred with the
/// long axis along x (as [`IbRestShape::nodes`] and
/// [`crate::membrane::RestShape::nodes`] are): the symmetric Hausdorff
/// distance of the polygons (node to nearest edge, both ways), minimised over
/// the four mirror images of `b` (x -> -x, y -> -y), which the alignment by
/// principal axes leaves open.
pub fn outline_distance(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    fn seg_dist(p: [f64; 2], q: [f64; 2], r: [f64; 2]) -> f64 {
        let d = [r[0] - q[0], r[1] - q[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let t = if l2 > 0.0 {
            (((p[0] - q[0]) * d[0] + (p[1] - q[1]) * d[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p[0] - q[0] - t * d[0]).hypot(p[1] - q[1] - t * d[1])
    }
    fn one_way(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
        let n = b.len();
        a.iter()
            .map(|&p| {
                (0..n)
                    .map(|i| seg_dist(p, b[i], b[(i + 1) % n]))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    }
    [[1.0, 1.0], [-1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]]
        .iter()
        .map(|m| {
            let bm: Vec<[f64; 2]> = b.iter().map(|p| [m[0] * p[0], m[1] * p[1]]).collect();
            one_way(a, &bm).max(one_way(&bm, a))
        })
        .fold(f64::INFINITY, f64::min)
}

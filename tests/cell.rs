//! The red blood cell coupled to the fluid: scaled-down versions of the paper's
//! cell runs that still assert physics.

use rbcflow::config::{Config, MembraneCoupling};
use rbcflow::coupling::green::AssemblyScratch;
use rbcflow::coupling::{GreenMobility, StepMobility};
use rbcflow::grid::Grid;
use rbcflow::ib::KernelKind;
use rbcflow::membrane::cell::Cell;
use rbcflow::membrane::{MembraneParams, geometry, rest_shape};
use rbcflow::simulation::Simulation;

/// A 25 x 10 um channel at half the paper's resolution, one cell.
fn small_case(extra: &str) -> Config {
    let text = format!(
        r#"
[channel]
length_um = 25.0
height_um = 10.0
cells_per_um = 3.2
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = 0.3
output_every_ms = 0.05
[[cell]]
center_um = [5.0, 5.0]
angle_deg = 45.0
swelling_ratio = 0.481
bending_multiple = 100.0
{extra}
"#
    );
    Config::from_toml_with_overrides(&text, &[]).expect("valid config")
}

fn run_to(sim: &mut Simulation, t_end: f64, mut each: impl FnMut(&Simulation)) {
    while sim.time < t_end - 0.5 * sim.dt() {
        sim.step().expect("step");
        each(sim);
    }
}

#[test]
fn a_cell_at_rest_in_quiescent_fluid_stays_at_rest() {
    let mut cfg = small_case("");
    cfg.fluid.max_velocity_m_s = None;
    cfg.fluid.pressure_gradient_pa_m = Some(0.0);
    let mut sim = Simulation::new(cfg).expect("sim");
    let a0 = geometry::area(&sim.cells[0].nodes);
    let c0 = geometry::centroid(&sim.cells[0].nodes);
    run_to(&mut sim, 0.1e-3, |_| {});
    let c = &sim.cells[0];
    let a = geometry::area(&c.nodes);
    let ce = geometry::centroid(&c.nodes);
    // The residual forces of the discrete rest shape (the minimiser's
    // tolerance) move it a little: measured area change 1.2e-11, drift
    // 6.9e-15 m, |u| 3.3e-10 m/s (one and two threads alike); bounds 3x.
    assert!((a - a0).abs() / a0 < 4e-11, "area change {}", (a - a0) / a0);
    let drift = ((ce[0] - c0[0]).powi(2) + (ce[1] - c0[1]).powi(2)).sqrt();
    assert!(drift < 2e-14, "centroid drift {drift} m");
    let umax = sim.state.u.max_abs().max(sim.state.v.max_abs());
    eprintln!(
        "area change {:e}, drift {drift:e} m, |u| {umax:e} m/s",
        (a - a0) / a0
    );
    assert!(umax < 1e-9, "spurious velocity {umax} m/s");
}

fn check_carried_downstream(coupling: MembraneCoupling) -> Simulation {
    let mut cfg = small_case("");
    cfg.time.membrane_coupling = coupling;
    let mut sim = Simulation::new(cfg).expect("sim");
    let a0 = geometry::area(&sim.cells[0].nodes);
    let x0 = geometry::centroid(&sim.cells[0].nodes)[0];
    let mut worst = 0.0_f64;
    run_to(&mut sim, 0.3e-3, |s| {
        let a = geometry::area(&s.cells[0].nodes);
        worst = worst.max(((a - a0) / a0).abs());
    });
    assert!(worst < 0.01, "area change up to {worst}");
    assert!(sim.health().is_none(), "{:?}", sim.health());
    let c = geometry::centroid(&sim.cells[0].nodes);
    // Lab-frame speed: the nodes are in the (co-moving) frame of the solve.
    let speed = (c[0] + sim.frame_shift() - x0) / sim.time;
    let umax = sim.derived.u_max;
    eprintln!(
        "{coupling:?}: mean speed {speed} m/s = {} u_max, height {}",
        speed / umax,
        c[1]
    );
    // Measured: 0.7494 (explicit), 0.7499 (trapezoidal), 0.7522 (semi-implicit)
    // u_max, the cell lagging the centreline flow at this confinement; the
    // couplings agree to 0.4 %, so +-2 % around 0.75 (a frame shift left out
    // would be off by 100 %, a cell stuck to the grid by far more).
    assert!(
        (speed / umax - 0.75).abs() < 0.015,
        "mean speed {speed} m/s = {} u_max",
        speed / umax
    );
    // Measured: 4.9391 (explicit), 4.9329, 4.9314 um: the three agree to
    // 0.008 um; bound 3x around their middle.
    assert!((c[1] - 4.935e-6).abs() < 0.025e-6, "height {}", c[1]);
    sim
}

#[test]
fn explicit_cell_is_carried_downstream_keeping_its_area() {
    check_carried_downstream(MembraneCoupling::Explicit);
}

#[test]
fn semi_implicit_cell_is_carried_downstream_keeping_its_area() {
    let sim = check_carried_downstream(MembraneCoupling::SemiImplicit);
    // It runs at the advective step, far above the explicit stiffness limit.
    assert!(sim.dt() > 5e-7, "dt {}", sim.dt());
}

fn paper_cell(center: [f64; 2]) -> Cell {
    let params = MembraneParams::paper(76, 0.481, 100.0).unwrap();
    let rest = rest_shape(&params).unwrap();
    Cell::new(
        "c".into(),
        params,
        KernelKind::Cosine4,
        &rest.nodes,
        center,
        0.6,
    )
    .unwrap()
}

/// The step mobility `M(dt)` between `cell`'s nodes (row-major, 2N x 2N),
/// assembled from the Green's-function table.
fn green_matrix(grid: &Grid, rho: f64, mu: f64, dt: f64, cell: &Cell) -> Vec<f64> {
    let n2 = 2 * cell.nodes.len();
    let w = GreenMobility::half_width_for(grid, geometry::perimeter(&cell.nodes));
    let mut mob = StepMobility::new(grid, rho, mu, dt);
    let green = GreenMobility::new(grid, &mut mob, w);
    let mut m = vec![0.0; n2 * n2];
    green.assemble(
        &cell.nodes,
        cell.kernel,
        &mut AssemblyScratch::default(),
        &mut m,
    );
    m
}

/// The Green's-function assembly of the step mobility equals M computed by
/// 2N direct fluid solves, node by node: a cell across the periodic seam and
/// the centreline, and one whose kernel rows meet the top wall (its top node
/// 0.26 um from it; the table keeps only the lower half's source rows and
/// offsets `>= -3`: the others are read through the channel's two mirrors).
#[test]
fn green_mobility_equals_direct_solves() {
    let grid = Grid::new(64, 32, 10e-6 / 32.0, false);
    let (rho, mu, dt) = (1000.0, 1.2e-3, 2e-6);
    for center in [[1.0e-6, 4.3e-6], [6.0e-6, 7.2e-6]] {
        let cell = paper_cell(center);
        let n2 = 2 * cell.nodes.len();
        let m = green_matrix(&grid, rho, mu, dt, &cell);
        let mut direct = StepMobility::new(&grid, rho, mu, dt);
        let mut f = vec![[0.0; 2]; n2 / 2];
        let mut out = vec![[0.0; 2]; n2 / 2];
        let scale = m.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        let mut err = 0.0_f64;
        for col in (0..n2).step_by(7) {
            f.iter_mut().for_each(|p| *p = [0.0; 2]);
            f[col / 2][col % 2] = 1.0;
            direct.apply(&cell.nodes, cell.kernel, &f, &mut out);
            for r in 0..n2 {
                err = err.max((m[r * n2 + col] - out[r / 2][r % 2]).abs());
            }
        }
        eprintln!(
            "green vs direct at {center:?}: {:.2e} of the largest entry",
            err / scale
        );
        // Measured 4.7e-16 and 9.2e-16 of the largest entry (rounding of
        // the FFT solves; the full table of before session 25 gave 4.6e-16
        // and 3.1e-16): bound 3x and 1.6x.
        assert!(err < 1.5e-15 * scale, "max difference {err:e} of {scale:e}");
    }
}

/// In a periodic box the step mobility is symmetric to rounding; walls make
/// the projection step's splitting error show as a small asymmetry.
#[test]
fn step_mobility_is_symmetric_without_walls() {
    let (rho, mu, dt) = (1000.0, 1.2e-3, 2e-6);
    let asym = |periodic: bool| {
        let grid = Grid::new(64, 32, 10e-6 / 32.0, periodic);
        let cell = paper_cell([5.0e-6, 5.0e-6]);
        let n2 = 2 * cell.nodes.len();
        let m = green_matrix(&grid, rho, mu, dt, &cell);
        let scale = m.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        let mut e = 0.0_f64;
        for r in 0..n2 {
            for c in 0..n2 {
                e = e.max((m[r * n2 + c] - m[c * n2 + r]).abs());
            }
        }
        e / scale
    };
    let periodic = asym(true);
    assert!(periodic < 2e-15, "periodic asymmetry {periodic:e}");
    let walls = asym(false);
    eprintln!("step mobility asymmetry: periodic {periodic:e}, walls {walls:e}");
    // Measured 1.04 % (walls) and 5.8e-16 (periodic): bounds 2x and 3x.
    assert!(walls < 0.02, "walled asymmetry {walls:e}");
}

/// The semi-implicit coupling agrees with the explicit one (issue 5's check,
/// scaled down): mass-centre height and inclination at every output time.
/// The gap is the semi-implicit step's first-order time error (its damping,
/// see the trapezoidal tests): measured 1.31e-8 m and 0.182 deg on this case
/// (one and two threads alike; the 9.6e-9 m, 1.86 deg once quoted here came
/// from an earlier version); bounds about 3x.
const DY_BOUND: f64 = 4e-8;
const DA_BOUND: f64 = 0.55;

#[test]
fn semi_implicit_agrees_with_explicit() {
    let mut hist = vec![];
    for coupling in [MembraneCoupling::Explicit, MembraneCoupling::SemiImplicit] {
        let mut cfg = small_case("");
        cfg.time.membrane_coupling = coupling;
        let mut sim = Simulation::new(cfg).expect("sim");
        let mut rows = vec![];
        let every = 0.05e-3;
        let mut next = every;
        run_to(&mut sim, 0.3e-3, |s| {
            if s.time + 1e-9 * s.dt() >= next {
                let m = s.cells[0].measures();
                rows.push((m.centroid[1], m.angle_deg));
                next += every;
            }
        });
        hist.push(rows);
    }
    assert_eq!(hist[0].len(), hist[1].len());
    let (mut dy, mut da) = (0.0f64, 0.0f64);
    for (e, s) in hist[0].iter().zip(&hist[1]) {
        dy = dy.max((e.0 - s.0).abs());
        da = da.max((e.1 - s.1).abs());
    }
    eprintln!("semi-implicit vs explicit: height {dy:e} m, angle {da:e} deg");
    assert!(
        dy < DY_BOUND && da < DA_BOUND,
        "height {dy:e} m, angle {da:e} deg"
    );
}

#[test]
fn the_explicit_stability_estimate_is_sharp() {
    // Beyond the estimated limit the explicit coupling blows up quickly;
    // below it, it does not. Measured (400 steps) with the converged fixed
    // point (8.406e-8 s here): stable at 0.95, 1.1, 1.2x the estimate, blown
    // up at 1.3, 1.4, 1.5x: the true limit is 1.2-1.3x the estimate (with
    // the old, unconverged fixed point it was 1.05-1.1x of a 6 % higher
    // estimate). Asserted: stable at 1.1x, unstable at 1.4x.
    let mut cfg = small_case("");
    cfg.time.membrane_coupling = MembraneCoupling::Explicit;
    let sim = Simulation::new(cfg.clone()).expect("sim");
    let limit = sim
        .dt_limits
        .iter()
        .find(|l| l.what.starts_with("explicit IB"))
        .expect("limit")
        .seconds;
    let mut runs = vec![];
    for factor in [1.1, 1.4] {
        let mut c = cfg.clone();
        c.time.dt_ms = Some(limit * factor * 1e3);
        c.time.skip_stability_check = true;
        let mut s = Simulation::new(c).expect("sim");
        let mut ok = true;
        for _ in 0..400 {
            if s.step().is_err() || s.health().is_some() {
                ok = false;
                break;
            }
        }
        runs.push(ok);
    }
    eprintln!("limit {limit:e} s: stable at 1.1, 1.4x: {runs:?}");
    assert_eq!(
        runs,
        vec![true, false],
        "stable at 1.1x, unstable at 1.4x the estimate"
    );
}

#[test]
fn a_cell_that_does_not_fit_is_rejected() {
    let cfg = small_case("")
        .to_toml()
        .replace("center_um = [5.0, 5.0]", "center_um = [5.0, 1.5]");
    let cfg = Config::from_toml_with_overrides(&cfg, &[]).expect("parses");
    let err = Simulation::new(cfg).err().expect("rejected").to_string();
    assert!(err.contains("cell.0.center_um"), "{err}");
}

#[test]
fn explicit_dt_beyond_the_limit_is_rejected_with_the_key() {
    let mut cfg = small_case("");
    cfg.time.membrane_coupling = MembraneCoupling::Explicit;
    cfg.time.dt_ms = Some(1e-3);
    let err = Simulation::new(cfg).err().expect("rejected").to_string();
    assert!(
        err.contains("time.dt_ms") && err.contains("explicit IB"),
        "{err}"
    );
}

#[test]
fn trapezoidal_cell_is_carried_downstream_keeping_its_area() {
    let sim = check_carried_downstream(MembraneCoupling::Trapezoidal);
    assert!(sim.dt() > 5e-7, "dt {}", sim.dt());
    let s = sim.cell_couplings()[0].newton_stats().expect("trapezoidal");
    assert_eq!(s.unconverged_steps, 0, "{s:?}");
}

/// Node positions of the small case every 0.02 ms up to 0.3 ms.
fn node_history(coupling: MembraneCoupling, dt: f64) -> (Vec<Vec<[f64; 2]>>, Simulation) {
    let mut cfg = small_case("");
    cfg.time.membrane_coupling = coupling;
    cfg.time.dt_ms = Some(dt * 1e3);
    let mut sim = Simulation::new(cfg).expect("sim");
    let mut out = vec![];
    let every = 0.02e-3;
    let mut next = every;
    run_to(&mut sim, 0.3e-3, |s| {
        if s.time + 1e-6 * s.dt() >= next {
            out.push(s.cells[0].nodes.clone());
            next += every;
        }
    });
    (out, sim)
}

/// Largest node distance (m) between two histories.
fn history_distance(a: &[Vec<[f64; 2]>], b: &[Vec<[f64; 2]>]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| p.iter().zip(q))
        .map(|(x, y)| ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

/// The trapezoidal coupling converges to the explicit one at second order in
/// dt (the semi-implicit one at first), and its Newton iterations reach the
/// tolerance every step. Measured (x86-64, this test's numbers): largest node
/// distance to explicit at dt = 2e-6, 1e-6, 5e-7 s: trapezoidal 1.53e-8,
/// 3.81e-9, 9.63e-10 m (orders 2.01, 1.98); semi-implicit 6.11e-8, 2.97e-8,
/// 1.43e-8 m (orders 1.04, 1.06). Newton (exact-stiffness Jacobian): 2.6 /
/// 2.0 / 1.6 updates per step on average (at most 3), final residual <=
/// 3.09e-16 m = 1e-9 h. (An older version measured 1.06e-7, 2.59e-8, 7.01e-9
/// m and 1.84e-7, 8.33e-8, 3.82e-8 m.) The assertions are orders and ratios.
#[test]
fn trapezoidal_converges_to_explicit_at_second_order() {
    let (reference, _) = node_history(MembraneCoupling::Explicit, 2.5e-8);
    let mut err = vec![];
    for coupling in [
        MembraneCoupling::Trapezoidal,
        MembraneCoupling::SemiImplicit,
    ] {
        let mut e = vec![];
        for dt in [2e-6, 1e-6, 5e-7] {
            let (h, sim) = node_history(coupling, dt);
            if let Some(s) = sim.cell_couplings()[0].newton_stats() {
                eprintln!(
                    "dt {dt:e}: Newton {:.2} mean, {} max, residual {:e} m (tolerance {:e})",
                    s.mean_iterations(),
                    s.max_iterations,
                    s.max_residual_m,
                    s.tolerance_m
                );
                assert_eq!(s.unconverged_steps, 0, "{s:?}");
                assert!(s.max_residual_m <= s.tolerance_m, "{s:?}");
                // tolerance 1e-9 h
                assert!(s.tolerance_m <= 1e-9 * sim.grid.h * (1.0 + 1e-12));
            }
            e.push(history_distance(&h, &reference));
        }
        eprintln!("{coupling:?}: node distance to explicit {e:?}");
        err.push(e);
    }
    let order = |e: &[f64], i: usize| (e[i] / e[i + 1]).log2();
    let (trap, semi) = (&err[0], &err[1]);
    // Second order with margin (measured 2.01 and 1.98).
    assert!(order(trap, 0) > 1.7, "trapezoidal order {}", order(trap, 0));
    assert!(order(trap, 1) > 1.6, "trapezoidal order {}", order(trap, 1));
    // The semi-implicit step is first order (measured 1.04, 1.06).
    assert!(
        order(semi, 1) < 1.4,
        "semi-implicit order {}",
        order(semi, 1)
    );
    // Much closer to explicit than the old scheme at the smaller steps
    // (measured 0.13x at 1e-6 s and 0.067x at 5e-7 s).
    assert!(trap[1] < 0.6 * semi[1], "{trap:?} vs {semi:?}");
    assert!(trap[2] < 0.4 * semi[2], "{trap:?} vs {semi:?}");
}

/// The vectorised assembly gives the same matrix as the scalar one, bit for
/// bit (the sums are taken in the same order), here with the cell straddling
/// the periodic seam and its kernel rows meeting the bottom wall.
#[test]
fn fast_assembly_equals_the_scalar_one() {
    let grid = Grid::new(64, 32, 10e-6 / 32.0, false);
    let (rho, mu, dt) = (1000.0, 1.2e-3, 2e-6);
    for center in [[1.0e-6, 4.3e-6], [9.0e-6, 2.3e-6]] {
        let cell = paper_cell(center);
        let n2 = 2 * cell.nodes.len();
        let w = GreenMobility::half_width_for(&grid, geometry::perimeter(&cell.nodes));
        let mut mob = StepMobility::new(&grid, rho, mu, dt);
        let green = GreenMobility::new(&grid, &mut mob, w);
        let (mut a, mut b) = (vec![0.0; n2 * n2], vec![1.0; n2 * n2]);
        let mut s = AssemblyScratch::default();
        green.assemble(&cell.nodes, cell.kernel, &mut s, &mut a);
        green.assemble_fast(&cell.nodes, cell.kernel, &mut s, &mut b);
        let same = a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(same, "assemble_fast differs at {center:?}");
    }
}

/// A cell pulled out of its resting shape in fluid at rest relaxes back:
/// the rest shape stretched 8 % along its long axis and squeezed to keep the
/// area, the default (trapezoidal) coupling at the automatic dt (in fluid at
/// rest 5x the explicit estimate, `setup::QUIESCENT_IMPLICIT_MULTIPLE`: the
/// ceiling it had before blew this case up). The outline returns to the
/// rest outline's axes, the membrane energy to the rest shape's and stays,
/// and the fluid it set moving comes back to rest. Measured at 0.4 ms: axes
/// +8.7e-5 / -8.3e-5 of rest (from +8 % / -7.4 %), energy 0.5066 of the
/// start's (the rest shape's own, changing 1e-4 per 0.05 ms), |u| 6.1e-4 of
/// its peak. Bounds about 3x.
#[test]
fn a_perturbed_cell_relaxes_to_its_rest_shape_and_the_fluid_to_rest() {
    let mut cfg = small_case("");
    cfg.fluid.max_velocity_m_s = None;
    cfg.fluid.pressure_gradient_pa_m = Some(0.0);
    let mut sim = Simulation::new(cfg).expect("sim");
    let rest = sim.cells[0].nodes.clone();
    let (long0, short0) = geometry::axis_lengths(&rest);
    let c = geometry::centroid(&rest);
    let t = std::f64::consts::FRAC_PI_4; // the cell's 45 deg
    let (ca, sa) = (t.cos(), t.sin());
    let s = 1.08;
    sim.cells[0].nodes = rest
        .iter()
        .map(|p| {
            let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
            let (a, b) = (ca * dx + sa * dy, -sa * dx + ca * dy);
            let (a, b) = (a * s, b / s);
            [c[0] + ca * a - sa * b, c[1] + sa * a + ca * b]
        })
        .collect();
    let total = |s: &Simulation| {
        let e = &s.cells[0].energies;
        e.stretch + e.bending + e.area
    };
    sim.step().expect("step");
    let e0 = total(&sim);
    let mut peak = 0.0f64;
    run_to(&mut sim, 0.35e-3, |s| {
        peak = peak.max(s.state.u.max_abs().max(s.state.v.max_abs()));
    });
    let e_before = total(&sim);
    run_to(&mut sim, 0.4e-3, |_| {});
    let u = sim.state.u.max_abs().max(sim.state.v.max_abs());
    let (l, sh) = geometry::axis_lengths(&sim.cells[0].nodes);
    let (dl, ds) = (l / long0 - 1.0, sh / short0 - 1.0);
    let e = total(&sim);
    eprintln!(
        "relaxed: axes {dl:+.2e} {ds:+.2e}, energy {:.4} of start (change {:.1e}), |u| {:.2e} of peak",
        e / e0,
        (e - e_before).abs() / e,
        u / peak
    );
    assert!(dl.abs() < 3e-4 && ds.abs() < 3e-4, "axes {dl:e} {ds:e}");
    assert!(
        e / e0 < 0.52 && (e - e_before).abs() / e < 5e-4,
        "energy {e:e} of {e0:e}"
    );
    assert!(u / peak < 2e-3, "|u| {:e} of its peak", u / peak);
}

/// The explicit coupling's stability estimate (`coupling::mobility`): the
/// power iteration's rate equals the largest |eigenvalue| of the dense
/// `M(dt) K` (M assembled from the Green's table, K the membrane's
/// stiffness), and `explicit_stable_dt` returns the fixed point
/// `dt |lambda_max(M(dt) K)| = 2` within its stated [1.98, 2] (1e-3 allowed
/// for the power iteration's own error). Measured: power rate 1.06e-4 below
/// the dense one; `dt |lambda|` = 1.997 (the old plain fixed-point map
/// stopped at 2.118 here, K = 1.1, where it cycles).
#[test]
fn explicit_stability_estimate_matches_the_dense_eigenvalue() {
    use rbcflow::coupling::explicit_stable_dt;
    use rbcflow::coupling::mobility::max_rate;
    use rbcflow::membrane::stiffness;
    let grid = Grid::new(64, 32, 10e-6 / 32.0, false);
    let (rho, mu) = (1000.0, 1.2e-3);
    let cell = paper_cell([5.0e-6, 4.3e-6]);
    let n2 = 2 * cell.nodes.len();
    let dense_rate = |dt: f64| {
        let m = green_matrix(&grid, rho, mu, dt, &cell);
        let mut k = vec![0.0; n2 * n2];
        stiffness(&cell.params, &cell.nodes, &mut k).unwrap();
        let mk = nalgebra::DMatrix::from_row_slice(n2, n2, &m)
            * nalgebra::DMatrix::from_row_slice(n2, n2, &k);
        mk.complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0_f64, f64::max)
    };
    let dt = 2e-7;
    let (power, dense) = (max_rate(&grid, rho, mu, dt, &cell, 40), dense_rate(dt));
    let stable = explicit_stable_dt(&grid, rho, mu, &cell, dt);
    let product = stable * dense_rate(stable);
    eprintln!(
        "rate at dt = {dt:e}: power {power:.6e}, dense {dense:.6e} (rel {:.2e}); stable dt {stable:.4e}, dt |lambda| = {product:.4}",
        (power / dense - 1.0).abs()
    );
    // Measured 1.06e-4 (40 power iterations: a convergence error, not
    // rounding); bound about 3x.
    assert!((power / dense - 1.0).abs() < 3.5e-4, "{power} vs {dense}");
    assert!(
        product <= 2.0 * (1.0 + 1e-3) && product > 1.96,
        "dt |lambda_max| = {product}"
    );
}

//! Exploration for issue 10 (ignored, run by hand): does the rigid
//! constraint's first-order time error survive in a y-periodic box, where
//! the projection step has no splitting error (the Helmholtz operator and
//! the gradient commute)? A 2:1 ellipse the size of the paper's elliptic
//! particle, free, in a Kolmogorov flow `u = U sin(2 pi y / L)` kept by its
//! body force, sitting where the flow is fastest (it moves across the grid
//! at about U). The angle at 1 ms at dt, dt/2, dt/4.

use rbcflow::coupling::{
    ConstraintCoupling, Coupling, ForceDensity, GreenMobility, StepContext, StepMobility,
};
use rbcflow::fluid::{FluidParams, FluidSolver, FluidState, PressurePredictor};
use rbcflow::grid::Grid;
use rbcflow::ib::KernelKind;
use rbcflow::rigid::{Motion, Particle, Shape};

const RHO: f64 = 1000.0;
const MU: f64 = 1.2e-3;

fn angle_at(t_end: f64, dt: f64, u0: f64, advection: bool) -> [f64; 2] {
    let cpu: f64 = 6.4;
    let (lx, ly): (f64, f64) = (40e-6, 20e-6);
    let h = 1e-6 / cpu;
    let grid = Grid::new(
        (lx / h).round() as usize,
        (ly / h).round() as usize,
        h,
        true,
    );
    let k = 2.0 * std::f64::consts::PI / ly;
    let params = FluidParams {
        density: RHO,
        viscosity: MU,
        dt,
        body_force_x: 0.0,
        wall_bottom: 0.0,
        wall_top: 0.0,
        advection,
        pressure_predictor: PressurePredictor::Previous,
    };
    let mut solver = FluidSolver::new(&grid, params);
    let mut state = FluidState::at_rest(&grid);
    let mut drive = ForceDensity::zeros(&grid);
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let (_, y) = grid.u_pos(i, j);
            *state.u.at_mut(i, j) = u0 * (k * y).sin();
            *drive.u.at_mut(i, j) = MU * k * k * u0 * (k * y).sin();
        }
    }
    let mut lin = StepMobility::new(&grid, RHO, MU, dt);
    let shape = Shape::ellipse(3.41e-6, 2.07e-6).unwrap();
    let w = ConstraintCoupling::table_half_width(&grid, &shape);
    let green = GreenMobility::new(&grid, &mut lin, w);
    let mut p = Particle::new(
        shape,
        [10e-6, 0.25 * ly],
        45f64.to_radians(),
        Motion::Free,
        &grid,
    )
    .unwrap();
    p.set_velocity([u0, 0.0], 0.0).unwrap();
    let mut c = ConstraintCoupling::new(KernelKind::Cosine4);
    let mut corr = ForceDensity::zeros(&grid);
    let n = (t_end / dt).round() as usize;
    for s in 0..n {
        let cx = StepContext {
            grid: &grid,
            dt,
            rho: RHO,
            time: s as f64 * dt,
            green: Some(&green),
        };
        solver.step(&mut state, Some((&drive.u, &drive.v)));
        corr.fill_zero();
        c.correct(&mut p, &cx, &state, &mut corr).unwrap();
        let r = lin.respond(&corr.u, &corr.v);
        for (a, b) in state.u.data.iter_mut().zip(&r.u.data) {
            *a += b;
        }
        for (a, b) in state.v.data.iter_mut().zip(&r.v.data) {
            *a += b;
        }
        for (a, b) in state.p_hat.iter_mut().zip(&r.p_hat) {
            *a += b;
        }
        c.finish(&mut p, &cx, &mut state).unwrap();
    }
    [p.angle.to_degrees(), p.center[1] * 1e6]
}

/// The angle at dt, dt/2, dt/4 (about 6 min; values in `docs/issue10.md`).
/// Ignored: an exploration tool, not a check: it prints a table and asserts nothing.
#[test]
#[ignore]
fn explore_constraint_dt_error_in_a_periodic_box() {
    let dt = 1.0 / 600.0 * 1e-3;
    let q: Vec<[f64; 2]> = [1.0, 2.0, 4.0]
        .iter()
        .map(|d| angle_at(1e-3, dt / d, 0.06, false))
        .collect();
    let r = (q[0][0] - q[1][0]) / (q[1][0] - q[2][0]);
    // Measured (session 6): 16.2192 / 15.9717 / 15.8795 deg, ratio 2.68.
    eprintln!("periodic box, Stokes: angle, y at 1 ms: {q:?}; ratio {r:.2}");
}

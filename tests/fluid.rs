//! Fluid solver against known answers (MODEL.md section 7).

use rbcflow::fluid::{FluidParams, FluidSolver, FluidState};
use rbcflow::fluid::{divergence_max, mean_profile, poiseuille_u_max};
use rbcflow::grid::{Field, Grid};
use std::f64::consts::PI;

const RHO: f64 = 1000.0;
const MU: f64 = 1.2e-3;
const H: f64 = 1e-5;
const F: f64 = 7.2e6;

fn channel_params(dt: f64, f: f64) -> FluidParams {
    FluidParams {
        density: RHO,
        viscosity: MU,
        dt,
        body_force_x: f,
        wall_bottom: 0.0,
        wall_top: 0.0,
        advection: true,
    }
}

fn run(grid: &Grid, params: FluidParams, steps: usize) -> FluidState {
    let mut solver = FluidSolver::new(grid, params);
    let mut state = FluidState::at_rest(grid);
    for _ in 0..steps {
        solver.step(&mut state, None);
    }
    state
}

/// Max error of the x-averaged profile against `exact(y)`, over `scale`.
fn profile_error(grid: &Grid, u: &Field, exact: impl Fn(f64) -> f64, scale: f64) -> f64 {
    mean_profile(u)
        .iter()
        .enumerate()
        .map(|(j, &uj)| (uj - exact((j as f64 + 0.5) * grid.h)).abs())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn steady_poiseuille_is_second_order_in_h() {
    let tau = RHO * H * H / MU;
    let umax = poiseuille_u_max(F, H, MU);
    let exact = |y: f64| F / (2.0 * MU) * y * (H - y);
    let mut errs = vec![];
    for ny in [8, 16, 32] {
        let g = Grid::new(8, ny, H / ny as f64, false);
        let dt = tau / 200.0;
        let s = run(&g, channel_params(dt, F), 600);
        errs.push(profile_error(&g, &s.u, exact, umax));
    }
    for w in errs.windows(2) {
        assert!(w[0] / w[1] >= 3.5, "errors {errs:?}");
    }
    assert!(errs[2] < 2e-3, "errors {errs:?}");
}

/// Start-up Poiseuille from rest, MODEL.md's Fourier series.
fn startup_exact(y: f64, t: f64) -> f64 {
    let mut u = F / (2.0 * MU) * y * (H - y);
    for n in (1..400).step_by(2) {
        let nf = n as f64;
        u -= 4.0 * F * H * H / (MU * PI.powi(3) * nf.powi(3))
            * (nf * PI * y / H).sin()
            * (-nf * nf * PI * PI * MU * t / (RHO * H * H)).exp();
    }
    u
}

#[test]
fn startup_poiseuille_is_second_order_in_dt() {
    let umax = poiseuille_u_max(F, H, MU);
    // Fine in y so that the time error dominates the O(h^2) one.
    let g = Grid::new(8, 256, H / 256.0, false);
    let t_end = 2.0e-5; // s, a quarter of the viscous time
    let mut errs = vec![];
    for n in [5, 10, 20] {
        let dt = t_end / n as f64;
        let s = run(&g, channel_params(dt, F), n);
        errs.push(profile_error(&g, &s.u, |y| startup_exact(y, t_end), umax));
    }
    for w in errs.windows(2) {
        assert!(w[0] / w[1] >= 3.5, "errors {errs:?}");
    }
    assert!(errs[2] < 1e-3, "errors {errs:?}");
}

#[test]
fn couette_profile_is_exact() {
    let tau = RHO * H * H / MU;
    let top = 0.05;
    let g = Grid::new(8, 16, H / 16.0, false);
    let mut p = channel_params(tau / 100.0, 0.0);
    p.wall_top = top;
    let s = run(&g, p, 400);
    let err = profile_error(&g, &s.u, |y| top * y / H, top);
    assert!(err < 1e-12, "relative error {err}");
    // and it is uniform in x
    for j in 0..16 {
        for i in 0..8 {
            assert!((s.u.at(i, j) - s.u.at(0, j)).abs() < 1e-13 * top);
        }
    }
}

/// A flow with structure in both directions: channel flow pushed by a localised
/// force blob; after each step the divergence is at rounding level.
#[test]
fn divergence_after_projection_is_at_rounding_level() {
    let g = Grid::new(64, 32, H / 32.0, false);
    let dt = 1e-7;
    let mut solver = FluidSolver::new(&g, channel_params(dt, F));
    let mut state = FluidState::at_rest(&g);
    let mut fu = g.new_u();
    let mut fv = g.new_v();
    for j in 0..g.ny {
        for i in 0..g.nx {
            let (x, y) = g.u_pos(i, j);
            let r2 = ((x - 1e-5).powi(2) + (y - 4e-6).powi(2)) / 4e-12;
            *fu.at_mut(i, j) = 3e7 * (-r2).exp();
        }
    }
    for j in 1..g.ny {
        for i in 0..g.nx {
            let (x, y) = g.v_pos(i, j);
            let r2 = ((x - 1.2e-5).powi(2) + (y - 6e-6).powi(2)) / 4e-12;
            *fv.at_mut(i, j) = -2e7 * (-r2).exp();
        }
    }
    for _ in 0..20 {
        solver.step(&mut state, Some((&fu, &fv)));
        let umax = state.u.max_abs().max(state.v.max_abs());
        let d = divergence_max(&g, &state.u, &state.v) * g.h / umax;
        assert!(d < 1e-12, "relative divergence {d}");
    }
    assert!(state.v.max_abs() > 1e-4, "the blob must stir the flow");
    // walls keep v = 0
    for i in 0..g.nx {
        assert_eq!(state.v.at(i, 0), 0.0);
        assert_eq!(state.v.at(i, g.ny), 0.0);
    }
}

/// Taylor–Green vortex in a periodic box: second order with dt proportional to h.
#[test]
fn taylor_green_is_second_order() {
    let (rho, mu, l) = (1.0, 0.01, 1.0);
    let k = 2.0 * PI / l;
    let nu = mu / rho;
    let t_end = 0.2;
    let decay = |t: f64| (-2.0 * nu * k * k * t).exp();
    let mut errs = vec![];
    for n in [16, 32, 64] {
        let h = l / n as f64;
        let g = Grid::new(n, n, h, true);
        let steps = 5 * n / 4; // dt = t_end / steps = 0.16 h
        let dt = t_end / steps as f64;
        let params = FluidParams {
            density: rho,
            viscosity: mu,
            dt,
            body_force_x: 0.0,
            wall_bottom: 0.0,
            wall_top: 0.0,
            advection: true,
        };
        let mut solver = FluidSolver::new(&g, params);
        let mut st = FluidState::at_rest(&g);
        for j in 0..n {
            for i in 0..n {
                let (x, y) = g.u_pos(i, j);
                *st.u.at_mut(i, j) = (k * x).sin() * (k * y).cos();
                let (x, y) = g.v_pos(i, j);
                *st.v.at_mut(i, j) = -(k * x).cos() * (k * y).sin();
            }
        }
        let mut p = g.new_p();
        let tp = -0.5 * dt;
        for j in 0..n {
            for i in 0..n {
                let (x, y) = g.p_pos(i, j);
                *p.at_mut(i, j) =
                    0.25 * rho * ((2.0 * k * x).cos() + (2.0 * k * y).cos()) * decay(tp).powi(2);
            }
        }
        solver.set_pressure(&mut st, &p);
        for _ in 0..steps {
            solver.step(&mut st, None);
            let d = divergence_max(&g, &st.u, &st.v) * h;
            assert!(d < 1e-12, "divergence {d}");
        }
        let mut e = 0.0_f64;
        for j in 0..n {
            for i in 0..n {
                let (x, y) = g.u_pos(i, j);
                e = e.max((st.u.at(i, j) - (k * x).sin() * (k * y).cos() * decay(t_end)).abs());
                let (x, y) = g.v_pos(i, j);
                e = e.max((st.v.at(i, j) + (k * x).cos() * (k * y).sin() * decay(t_end)).abs());
            }
        }
        errs.push(e);
    }
    for w in errs.windows(2) {
        assert!(w[0] / w[1] >= 3.5, "errors {errs:?}");
    }
    assert!(errs[2] < 1e-3, "errors {errs:?}");
}

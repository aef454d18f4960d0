//! Fluid solver against known answers (MODEL.md section 7).

use rbcflow::fluid::{FluidParams, FluidSolver, FluidState, PressurePredictor};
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
        pressure_predictor: PressurePredictor::Previous,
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
    eprintln!("errors {errs:?}");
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
    eprintln!("errors {errs:?}");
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
    eprintln!("Couette relative error {err:e}");
    // Rounding: measured 6.9e-16 (the linear profile is exact for the
    // scheme; the start-up transient is down by exp(-4 pi^2) ~ 1e-17 after 4
    // viscous times). Bound 1e-14: 400 steps of the Thomas/FFT solve, with
    // room for other FMA paths; a wrong wall ghost gives O(1e-2).
    assert!(err < 1e-14, "relative error {err}");
    // and it is uniform in x
    let mut dx = 0.0f64;
    for j in 0..16 {
        for i in 0..8 {
            dx = dx.max((s.u.at(i, j) - s.u.at(0, j)).abs() / top);
        }
    }
    eprintln!("Couette non-uniformity in x {dx:e} of the wall speed");
    assert!(dx < 1e-13, "{dx:e}");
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
        eprintln!("relative divergence {d:e}");
        // Rounding: measured 6.0e-16. Bound 1e-14: the exact discrete
        // projection leaves the rounding of the Poisson solve and the
        // gradient (a few ulp of u_max / h), with room for other FFT kernels
        // and FMA paths; a wrong gradient or wall row gives O(1e-2).
        assert!(d < 1e-14, "relative divergence {d}");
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
            pressure_predictor: PressurePredictor::Previous,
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
        let mut worst_div = 0.0_f64;
        for _ in 0..steps {
            solver.step(&mut st, None);
            let d = divergence_max(&g, &st.u, &st.v) * h;
            worst_div = worst_div.max(d);
            // Rounding: measured <= 6.7e-16; bound 1e-14, as in
            // `divergence_after_projection_is_at_rounding_level`.
            assert!(d < 1e-14, "divergence {d}");
        }
        eprintln!("n = {n}: divergence <= {worst_div:e}");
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
    eprintln!("errors {errs:?}");
    for w in errs.windows(2) {
        assert!(w[0] / w[1] >= 3.5, "errors {errs:?}");
    }
    assert!(errs[2] < 1e-3, "errors {errs:?}");
}

/// A manufactured flow between no-slip walls, periodic in x, box `1 x 1`:
/// the stream function `psi = g(t) sin(kx) Y(y)` with `Y = y^2 (1 - y)^2`
/// (so u = psi_y and v = -psi_x vanish on both walls), `g = G cos(t)`, and
/// the pressure `p = q(t) cos(kx) sin(pi y)` with `q = Q (1 + sin t)/2`,
/// whose normal derivative does not vanish on the walls. The body force
/// `f = rho (u_t + (u.grad) u) + grad p - mu lap u` makes them exact.
struct Manufactured {
    rho: f64,
    mu: f64,
    k: f64,
}

impl Manufactured {
    const G: f64 = 5.0;
    const Q: f64 = 2.0;

    fn g(t: f64) -> (f64, f64) {
        (Self::G * t.cos(), -Self::G * t.sin())
    }

    fn q(t: f64) -> f64 {
        Self::Q * 0.5 * (1.0 + t.sin())
    }

    /// `Y` and its first three derivatives.
    fn y_poly(y: f64) -> [f64; 4] {
        [
            y * y * (1.0 - y) * (1.0 - y),
            2.0 * y - 6.0 * y * y + 4.0 * y * y * y,
            2.0 - 12.0 * y + 12.0 * y * y,
            -12.0 + 24.0 * y,
        ]
    }

    fn psi(&self, x: f64, y: f64, t: f64) -> f64 {
        Self::g(t).0 * (self.k * x).sin() * Self::y_poly(y)[0]
    }

    fn u(&self, x: f64, y: f64, t: f64) -> f64 {
        Self::g(t).0 * (self.k * x).sin() * Self::y_poly(y)[1]
    }

    fn v(&self, x: f64, y: f64, t: f64) -> f64 {
        -Self::g(t).0 * self.k * (self.k * x).cos() * Self::y_poly(y)[0]
    }

    fn p(&self, x: f64, y: f64, t: f64) -> f64 {
        Self::q(t) * (self.k * x).cos() * (PI * y).sin()
    }

    /// The body force `(f_x, f_y)` at `(x, y, t)` (N/m^3).
    fn force(&self, x: f64, y: f64, t: f64) -> (f64, f64) {
        let (rho, mu, k) = (self.rho, self.mu, self.k);
        let (g, gt) = Self::g(t);
        let q = Self::q(t);
        let [y0, y1, y2, y3] = Self::y_poly(y);
        let (s, c) = ((k * x).sin(), (k * x).cos());
        let (u, v) = (g * s * y1, -g * k * c * y0);
        let (u_t, u_x, u_y) = (gt * s * y1, g * k * c * y1, g * s * y2);
        let lap_u = -g * k * k * s * y1 + g * s * y3;
        let (v_t, v_x, v_y) = (-gt * k * c * y0, g * k * k * s * y0, -g * k * c * y1);
        let lap_v = g * k * k * k * c * y0 - g * k * c * y2;
        let p_x = -q * k * s * (PI * y).sin();
        let p_y = q * PI * c * (PI * y).cos();
        (
            rho * (u_t + u * u_x + v * u_y) + p_x - mu * lap_u,
            rho * (v_t + u * v_x + v * v_y) + p_y - mu * lap_v,
        )
    }
}

/// Errors `(velocity, pressure)` of the manufactured flow at `t_end` on an
/// `n x n` grid with `steps` steps: max over the u and v unknowns over max
/// |u|, and max over the cells (means removed) over max |p|.
fn manufactured_errors(
    n: usize,
    steps: usize,
    t_end: f64,
    pressure_predictor: PressurePredictor,
) -> (f64, f64) {
    let m = Manufactured {
        rho: 1.0,
        mu: 0.05,
        k: 2.0 * PI,
    };
    let h = 1.0 / n as f64;
    let g = Grid::new(n, n, h, false);
    let dt = t_end / steps as f64;
    let params = FluidParams {
        density: m.rho,
        viscosity: m.mu,
        dt,
        body_force_x: 0.0,
        wall_bottom: 0.0,
        wall_top: 0.0,
        advection: true,
        pressure_predictor,
    };
    let mut solver = FluidSolver::new(&g, params);
    let mut st = FluidState::at_rest(&g);
    // Start exactly divergence-free: u, v as differences of psi at the corners.
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 * h, j as f64 * h);
            *st.u.at_mut(i, j) = (m.psi(x, y + h, 0.0) - m.psi(x, y, 0.0)) / h;
        }
    }
    for j in 1..n {
        for i in 0..n {
            let (x, y) = (i as f64 * h, j as f64 * h);
            *st.v.at_mut(i, j) = -(m.psi(x + h, y, 0.0) - m.psi(x, y, 0.0)) / h;
        }
    }
    let mut p0 = g.new_p();
    for j in 0..n {
        for i in 0..n {
            let (x, y) = g.p_pos(i, j);
            *p0.at_mut(i, j) = m.p(x, y, -0.5 * dt);
        }
    }
    solver.set_pressure(&mut st, &p0);
    let (mut fu, mut fv) = (g.new_u(), g.new_v());
    for step in 0..steps {
        // The force of the step from t^n to t^{n+1}, at t^{n+1/2}.
        let t = (step as f64 + 0.5) * dt;
        for j in 0..n {
            for i in 0..n {
                let (x, y) = g.u_pos(i, j);
                *fu.at_mut(i, j) = m.force(x, y, t).0;
            }
        }
        for j in 1..n {
            for i in 0..n {
                let (x, y) = g.v_pos(i, j);
                *fv.at_mut(i, j) = m.force(x, y, t).1;
            }
        }
        solver.step(&mut st, Some((&fu, &fv)));
    }
    let (mut eu, mut umax) = (0.0_f64, 0.0_f64);
    for j in 0..n {
        for i in 0..n {
            let (x, y) = g.u_pos(i, j);
            let ue = m.u(x, y, t_end);
            eu = eu.max((st.u.at(i, j) - ue).abs());
            umax = umax.max(ue.abs());
        }
    }
    for j in 1..n {
        for i in 0..n {
            let (x, y) = g.v_pos(i, j);
            eu = eu.max((st.v.at(i, j) - m.v(x, y, t_end)).abs());
        }
    }
    // The pressure after the last step is p^{N-1/2}.
    let p = solver.pressure(&st);
    let tp = t_end - 0.5 * dt;
    let cells = (n * n) as f64;
    let (mut mean_num, mut mean_ex) = (0.0, 0.0);
    for j in 0..n {
        for i in 0..n {
            let (x, y) = g.p_pos(i, j);
            mean_num += p.at(i, j) / cells;
            mean_ex += m.p(x, y, tp) / cells;
        }
    }
    let (mut ep, mut pmax) = (0.0_f64, 0.0_f64);
    for j in 0..n {
        for i in 0..n {
            let (x, y) = g.p_pos(i, j);
            let pe = m.p(x, y, tp) - mean_ex;
            ep = ep.max((p.at(i, j) - mean_num - pe).abs());
            pmax = pmax.max(pe.abs());
        }
    }
    (eu / umax, ep / pmax)
}

/// Errors and orders of the manufactured flow at t = 0.5 on 16^2 ... 128^2
/// grids with dt = h/4 (velocity errors, pressure errors, their orders).
fn manufactured_orders(predictor: PressurePredictor) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let t_end = 0.5;
    let (mut eu, mut ep) = (vec![], vec![]);
    for n in [16, 32, 64, 128] {
        let (u, p) = manufactured_errors(n, 2 * n, t_end, predictor);
        eu.push(u);
        ep.push(p);
    }
    let order = |e: &[f64]| -> Vec<f64> { e.windows(2).map(|w| (w[0] / w[1]).log2()).collect() };
    let (ou, op) = (order(&eu), order(&ep));
    (eu, ep, ou, op)
}

/// The production case (walls, advection, a pressure with a non-zero normal
/// gradient at the walls, a force) converges at second order in velocity
/// and pressure with h and dt refined together (dt = h/4, CFL about 0.25).
///
/// Measured (n = 16, 32, 64, 128): velocity errors 3.42e-2, 8.84e-3,
/// 2.22e-3, 5.57e-4 (orders 1.954, 1.991, 1.996); pressure errors (max norm,
/// walls included) 2.45e-2, 5.97e-3, 1.47e-3, 3.67e-4 (orders 2.040, 2.016,
/// 2.006). The bounds leave a margin of 0.05 below the lowest measured order
/// and about 10% above the finest errors. With the force taken at t^n
/// instead of t^{n+1/2} the velocity orders fall to 1.77, 1.64, 1.41.
#[test]
fn manufactured_channel_flow_converges() {
    assert_second_order(PressurePredictor::Previous);
}

/// The bounds of [`manufactured_channel_flow_converges`] for `predictor`.
fn assert_second_order(predictor: PressurePredictor) {
    let (eu, ep, ou, op) = manufactured_orders(predictor);
    assert!(
        ou.iter().all(|&o| o > 1.9),
        "velocity errors {eu:?}, orders {ou:?}"
    );
    assert!(
        op.iter().all(|&o| o > 1.95),
        "pressure errors {ep:?}, orders {op:?}"
    );
    assert!(eu[3] < 6e-4, "velocity errors {eu:?}");
    assert!(ep[3] < 4e-4, "pressure errors {ep:?}");
}

/// The same flow with the extrapolated predictor pressure
/// (`fluid.pressure_predictor = "extrapolated"`, `2 p^{n-1/2} - p^{n-3/2}`):
/// second order in velocity and pressure, no less accurate. Measured: the
/// same errors as the stored pressure's to 3 digits (3.42e-2 ... 5.57e-4,
/// 2.45e-2 ... 3.67e-4: the grid's error dominates at dt = h/4; at n = 64
/// with 32 steps 2.261e-3 against 2.277e-3). Bounds as above.
#[test]
fn manufactured_channel_flow_converges_with_the_extrapolated_predictor() {
    assert_second_order(PressurePredictor::Extrapolated);
}

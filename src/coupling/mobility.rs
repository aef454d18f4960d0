//! The fluid's linear response to membrane forces, and the time-step limit of
//! the explicit immersed-boundary coupling that follows from it.
//!
//! The step mobility `M = J B S` maps node forces (N/m) to the node
//! velocities (m/s) after one fluid step from rest with advection, drive and
//! wall motion off: `S` spreads, `B` is the linear fluid step (Helmholtz
//! solves and projection), `J` interpolates. Linearising the explicit
//! coupling about a state, a node perturbation evolves as
//! `dX^{n+1} = (I + dt M K) dX^n` with `K = dF/dX` the membrane stiffness;
//! `M K` has (nearly) real non-positive eigenvalues, so the explicit step is
//! stable while `dt |lambda_max(M K)| < 2`. `M` itself depends on dt
//! (unsteady Stokes: a short step lets the fluid respond less), so the limit
//! is the fixed point `dt = 2 / |lambda_max(M(dt) K)|`, found by a few power
//! iterations at each trial dt.

use crate::fluid::{FluidParams, FluidSolver, FluidState, PressurePredictor};
use crate::grid::{Field, Grid};
use crate::ib::{KernelKind, interpolate, spread};
use crate::membrane::cell::Cell;
use crate::membrane::model::stiffness;

/// The linear fluid step from rest, `B`, and through it the step mobility
/// `M(dt) = J B S` of a set of points.
pub struct StepMobility {
    solver: FluidSolver,
    state: FluidState,
    fu: Field,
    fv: Field,
}

impl StepMobility {
    /// The linear step of `solver` ([`FluidSolver::linear_step`]: the same
    /// grid, fluid and `dt`, no drive, walls at rest, no advection).
    pub fn of(solver: &FluidSolver) -> Self {
        let grid = &solver.grid;
        Self {
            solver: solver.linear_step(),
            state: FluidState::at_rest(grid),
            fu: grid.new_u(),
            fv: grid.new_v(),
        }
    }

    /// For a fluid of density `rho` (kg/m^3) and viscosity `mu` (Pa s) on
    /// `grid`, at a trial step `dt` (s) (the stability estimate tries several).
    pub fn new(grid: &Grid, rho: f64, mu: f64, dt: f64) -> Self {
        let params = FluidParams {
            density: rho,
            viscosity: mu,
            dt,
            body_force_x: 0.0,
            wall_bottom: 0.0,
            wall_top: 0.0,
            advection: false,
            pressure_predictor: PressurePredictor::Previous,
        };
        Self {
            solver: FluidSolver::new(grid, params),
            state: FluidState::at_rest(grid),
            fu: grid.new_u(),
            fv: grid.new_v(),
        }
    }

    /// The fluid's response (u, v and pressure increment) to the force
    /// density `(fu, fv)` (N/m^3) over one linear step from rest.
    pub fn respond(&mut self, fu: &Field, fv: &Field) -> &FluidState {
        self.state.u.fill_zero();
        self.state.v.fill_zero();
        self.state
            .p_hat
            .iter_mut()
            .for_each(|c| *c = Default::default());
        self.state.has_prev = false;
        self.solver.step(&mut self.state, Some((fu, fv)));
        &self.state
    }

    /// `out = M f`: velocities at `nodes` (m) after one step from rest under
    /// point forces `f` (N/m) there, transferred with the kernel `kind`.
    pub fn apply(
        &mut self,
        nodes: &[[f64; 2]],
        kind: KernelKind,
        f: &[[f64; 2]],
        out: &mut [[f64; 2]],
    ) {
        let grid = self.solver.grid.clone();
        let (mut fu, mut fv) = (std::mem::take(&mut self.fu), std::mem::take(&mut self.fv));
        fu.fill_zero();
        fv.fill_zero();
        // Non-finite forces or nodes (an estimate at extreme inputs): NaN out.
        if spread(&grid, kind, nodes, f, &mut fu, &mut fv).is_err() {
            out.iter_mut().for_each(|o| *o = [f64::NAN; 2]);
        } else {
            let st = self.respond(&fu, &fv);
            if interpolate(&grid, kind, &st.u, &st.v, nodes, out).is_err() {
                out.iter_mut().for_each(|o| *o = [f64::NAN; 2]);
            }
        }
        self.fu = fu;
        self.fv = fv;
    }
}

/// Largest |eigenvalue| of `M(dt) K` for `cell` (1/s), by power iteration.
pub fn max_rate(grid: &Grid, rho: f64, mu: f64, dt: f64, cell: &Cell, iterations: usize) -> f64 {
    let n = cell.nodes.len();
    let mut k = vec![0.0; 4 * n * n];
    stiffness(&cell.params, &cell.nodes, &mut k).expect("cell nodes were checked");
    let mut mob = StepMobility::new(grid, rho, mu, dt);
    // Deterministic start with every mode present.
    let mut z: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let t = i as f64;
            [(1.3 * t).sin() + 0.5, (0.7 * t + 0.3).cos()]
        })
        .collect();
    let mut kz = vec![[0.0; 2]; n];
    let mut y = vec![[0.0; 2]; n];
    let norm = |v: &[[f64; 2]]| {
        v.iter()
            .map(|p| p[0] * p[0] + p[1] * p[1])
            .sum::<f64>()
            .sqrt()
    };
    let mut rate = 0.0;
    for _ in 0..iterations {
        let nz = norm(&z);
        z.iter_mut().for_each(|p| {
            p[0] /= nz;
            p[1] /= nz;
        });
        for r in 0..2 * n {
            let row = &k[r * 2 * n..(r + 1) * 2 * n];
            let s: f64 = row
                .iter()
                .enumerate()
                .map(|(c, kk)| kk * z[c / 2][c % 2])
                .sum();
            kz[r / 2][r % 2] = s;
        }
        mob.apply(&cell.nodes, cell.kernel, &kz, &mut y);
        rate = norm(&y);
        std::mem::swap(&mut z, &mut y);
    }
    rate
}

/// Stable dt (s) of the explicit coupling for `cell`: the fixed point of
/// `dt = 2 / |lambda_max(M(dt) K)|`, iterated from `dt_start` by the
/// geometric mean of `dt` and `2 / |lambda_max(M(dt) K)|`. The rate grows
/// like `dt^a` with `a` between 0 (Stokes, `K = mu dt / (rho h^2)` large) and
/// 1 (inertial, K small); the plain map `dt -> 2 / rate(dt)` then only
/// contracts by `a` and cycles as `a -> 1` (it stopped 6 % off the fixed
/// point, and 10 % apart from two probes, at K near 1), while the mean
/// contracts log-errors by `(1 - a) / 2 <= 1/2`. Stops when successive
/// values agree to 1 % and returns the smaller, so that `dt |lambda_max|`
/// lies in `[1.98, 2]` (the rate grows with dt); apply a safety factor.
/// 0 when the estimate fails (non-finite forces at extreme inputs).
pub fn explicit_stable_dt(grid: &Grid, rho: f64, mu: f64, cell: &Cell, dt_start: f64) -> f64 {
    let mut dt = dt_start;
    for _ in 0..12 {
        let next = 2.0 / max_rate(grid, rho, mu, dt, cell, 40);
        if !(next.is_finite() && next > 0.0) {
            return 0.0; // the estimate failed: no step is known to be stable
        }
        if (next - dt).abs() < 0.01 * dt {
            return next.min(dt);
        }
        dt = (dt * next).sqrt();
    }
    dt
}

//! Trapezoidal membrane coupling, solved by Newton iterations on the exact
//! nonlinear residual (second order in dt, no damping of its own).
//!
//! One step from `X^n` (nodes, m), `F^n = F(X^n)` (N/m, from
//! [`crate::membrane::model::forces`]):
//!
//! 1. the fluid takes its step with no membrane force: `u_free` (m/s);
//! 2. the transfer points `Y` (m) where the force is spread and the velocity
//!    read: the step's midpoint, extrapolated from the last step's node
//!    velocity, `Y = X^n + dt/2 U^{n-1/2}` (an `O(dt^2)` estimate of
//!    `X^{n+1/2}`; `Y = X^n` on the first step), or `Y = X^n` with
//!    [`TransferPoint::Start`] (first order in the kinematics, kept for the
//!    comparison);
//! 3. `M = M(Y)`, the step mobility (m/s per N/m) assembled exactly from the
//!    Green's-function table ([`super::green::GreenMobility::assemble_fast`])
//!    once per step, `U_f = J(Y) u_free` and `U_0 = J(Y) u^n` (m/s; read at
//!    the end of the last step, see 6);
//! 4. solve the `2N` nonlinear equations (trapezoidal in the force and in the
//!    velocity: `(U_0 + J(Y) u^{n+1})/2` with `J(Y) u^{n+1} = U_f + M F^{n+1/2}`)
//!
//!    ```text
//!    R(X) = X - X^n - dt (U_0 + U_f)/2 - dt/4 M (F^n + F(X)) = 0      (m)
//!    ```
//!
//!    by Newton-like (chord) iterations `A dX = -R(X)`, `X += dX`, from the
//!    predictor `X = X^n + dt U^{n-1/2}`, with `A = I - dt/4 M K`: `K` the
//!    membrane stiffness `dF/dX` (N/m^2) at the predictor, exact
//!    ([`crate::membrane::model::stiffness`]; renewed at the iterate if the
//!    iterations are slow), or, with `exact_jacobian = false`, the stiffness
//!    symmetrised and with its positive eigenvalues clipped, `K_-` (as in
//!    [`super::semi_implicit`], refreshed by the same [`RefreshRule`]). `K`
//!    and the clipping only change how fast the iterations converge, not the
//!    answer, which is set by the exact forces in `R` (the clipped `K_-`
//!    converged slowly for the soft cells: 14-22 updates, some steps
//!    stalled); the iterations stop when `max |R| <= tolerance_cells h`
//!    (1e-9 h by default). On the
//!    first step (no `U_0`) the velocity is `J(Y) u^{n+1}` alone
//!    (`R = X - X^n - dt U_f - dt/2 M (F^n + F(X))`, a local `O(dt^2)` error once);
//! 5. spread `F^{n+1/2} = (F^n + F(X))/2` at `Y` as the correction, whose
//!    linear response the loop adds to the free step (exact: the fluid step
//!    is linear in the force; its Crank–Nicolson viscous term takes the
//!    force at `n + 1/2`);
//! 6. read `J(Y) u^{n+1}` back at `Y` and move
//!    `X^{n+1} = X^n + dt (U_0 + J(Y) u^{n+1})/2` (equal to the Newton
//!    solution to the tolerance); then read `U_0' = J(Y') u^{n+1}` at the next
//!    step's transfer points `Y' = X^{n+1} + dt/2 U^{n+1/2}`.
//!
//! Why the averaged velocity: with Crank–Nicolson, `u^{n+1}` alone is the
//! step's end value, and for the stiff viscous modes of the grid scale
//! (`mu dt / (rho h^2)` about 100 at the advective dt) it rings about the
//! quasi-steady response; `(u^n + u^{n+1})/2` is the second-order value at
//! `n + 1/2`. With `J(Y) u^{n+1}` alone the step is first order.

//! Per step: two fluid solves (the step and the response), one assembly of
//! `M`, one stiffness, one product `M K` and one LU factorisation of `A`, and
//! per iteration one force evaluation,
//! one product with `M` and one triangular solve (no fluid solve, no assembly).
//!
//! `theta` (default 1/2) generalises the force to `(1 - theta) F^n + theta F(X)`
//! and `average_velocity = false` moves with `J(Y) u^{n+1}` alone (first
//! order); both are kept for the measurements of docs/issue11.md.
//!
//! Accuracy (docs/issue11.md): second order towards the explicit coupling on
//! the CI case (`tests/cell.rs`); on the paper grid the remaining error at the
//! advective dt comes from the cell crossing 0.6 grid cells per step — it is
//! the same with `theta = 1` and with the transfers at `X^n`, and it vanishes
//! in a frame moving with the cell.
//!
//! Stability: the step is the trapezoidal rule on the whole linearised
//! fluid–membrane system (Crank–Nicolson fluid, force and velocity at
//! `n + 1/2`, spreading adjoint to interpolation at the same `Y`), which is
//! A-stable; it does not damp stiff modes (it rings them, slowly decaying),
//! and adds no damping of its own to the slow ones beyond `O(dt^3)` per step.

use super::green::{AssemblyScratch, GreenMobility};
use super::semi_implicit::{MatrixSnapshot, RefreshRule, clipped_stiffness};
use crate::linalg::DenseLu;
use crate::membrane::cell::{Cell, CellError};
use crate::membrane::geometry;
use crate::membrane::model::{MembraneParams, forces, stiffness};
use nalgebra::DMatrix;

/// Where the force is spread and the velocity read during a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TransferPoint {
    /// At the start of the step, `X^n` (first order in the kinematics).
    Start,
    /// At the extrapolated midpoint `X^n + dt/2 U^{n-1/2}` (second order).
    Midpoint,
}

/// What the Newton iterations did, over the run.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct NewtonStats {
    /// Steps solved.
    pub steps: u64,
    /// Newton updates over all steps.
    pub iterations: u64,
    /// Most updates in one step.
    pub max_iterations: u64,
    /// Largest final `max |R|` of a step (m).
    pub max_residual_m: f64,
    /// The tolerance on `max |R|` (m).
    pub tolerance_m: f64,
    /// Steps that stopped at the iteration cap above the tolerance.
    pub unconverged_steps: u64,
    /// Refreshes of the clipped stiffness.
    pub stiffness_refreshes: u64,
    /// Of those, renewals at a Newton iterate because the iterations were slow.
    pub renewals: u64,
}

impl NewtonStats {
    /// Mean Newton updates per step.
    pub fn mean_iterations(&self) -> f64 {
        self.iterations as f64 / (self.steps.max(1) as f64)
    }

    /// The `coupling` block of a body in `summary.json`.
    pub fn summary(&self) -> CouplingSummary {
        CouplingSummary {
            scheme: "trapezoidal",
            steps: self.steps,
            newton_iterations_mean: self.mean_iterations(),
            newton_iterations_max: self.max_iterations,
            max_residual_m: self.max_residual_m,
            tolerance_m: self.tolerance_m,
            unconverged_steps: self.unconverged_steps,
            stiffness_refreshes: self.stiffness_refreshes,
            stiffness_renewals_in_newton: self.renewals,
        }
    }
}

/// What a cell's implicit coupling did, for `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CouplingSummary {
    /// The scheme (`time.membrane_coupling`).
    pub scheme: &'static str,
    /// Steps solved.
    pub steps: u64,
    /// Newton updates per step, mean.
    pub newton_iterations_mean: f64,
    /// Newton updates per step, most.
    pub newton_iterations_max: u64,
    /// Largest final residual `max |R|` of a step (m).
    pub max_residual_m: f64,
    /// The tolerance on it (m).
    pub tolerance_m: f64,
    /// Steps that stopped at the iteration cap above the tolerance.
    pub unconverged_steps: u64,
    /// Refreshes of the clipped stiffness.
    pub stiffness_refreshes: u64,
    /// Of those, renewals at a Newton iterate because the iterations were slow.
    pub stiffness_renewals_in_newton: u64,
}

/// Per-cell state of the trapezoidal coupling.
pub struct Trapezoidal {
    /// When `K_-` is renewed.
    pub rule: RefreshRule,
    /// Where force and velocity are transferred.
    pub transfer: TransferPoint,
    /// Stop when `max |R| <= tolerance_cells h` (default 1e-9).
    pub tolerance_cells: f64,
    /// Cap on the Newton updates per step (default 50).
    pub max_iterations: u64,
    /// Weight of `F(X^{n+1})` in the step's force (1/2: trapezoidal).
    pub theta: f64,
    /// Move with `(J(Y) u^n + J(Y) u^{n+1})/2` (true) or `J(Y) u^{n+1}` alone.
    pub average_velocity: bool,
    /// Jacobian with the exact stiffness `K(X)` at the predictor (true), or
    /// with the clipped, symmetrised `K_-` of the refresh rule (false).
    pub exact_jacobian: bool,
    stats: NewtonStats,
    stiffness: DMatrix<f64>,
    ref_rel: Vec<[f64; 2]>,
    ref_cy: f64,
    age: u64,
    mobility: DMatrix<f64>,
    amat: DMatrix<f64>,
    mbuf: Vec<f64>,
    scratch: AssemblyScratch,
    lu: DenseLu,
    /// `X^n`, kept while the nodes hold `Y` for the transfers.
    start: Vec<[f64; 2]>,
    /// The last step's node velocity (m/s), if there was one.
    last_velocity: Option<Vec<[f64; 2]>>,
    /// `J(Y) u^n` (m/s) at this step's transfer points, read at the end of the last step.
    start_velocity: Option<Vec<[f64; 2]>>,
    f0: Vec<f64>,
    base: Vec<f64>,
    x: Vec<[f64; 2]>,
    fx: Vec<[f64; 2]>,
    flat: Vec<f64>,
    res: Vec<f64>,
    kbuf: Vec<f64>,
}

/// What the trapezoidal coupling carries between steps: the last step's
/// node velocity and the velocity read at this step's transfer points, the
/// clipped stiffness and its reference, and the Newton statistics (its
/// options come from the config; `M`, the factors and the iterates are
/// renewed every step).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrapezoidalState {
    /// The statistics so far.
    pub stats: NewtonStats,
    /// The stiffness of the Jacobian (`K_-` of the refresh rule).
    pub stiffness: MatrixSnapshot,
    /// Node positions relative to the centroid at the last refresh (m).
    pub ref_rel: Vec<[f64; 2]>,
    /// Centroid height at the last refresh (m).
    pub ref_cy: f64,
    /// Steps since the last refresh.
    pub age: u64,
    /// The last step's node velocity (m/s).
    pub last_velocity: Option<Vec<[f64; 2]>>,
    /// `J(Y) u^n` at this step's transfer points (m/s).
    pub start_velocity: Option<Vec<[f64; 2]>>,
}

impl Trapezoidal {
    /// The state carried between steps.
    pub fn carried(&self) -> TrapezoidalState {
        TrapezoidalState {
            stats: self.stats,
            stiffness: MatrixSnapshot::of(&self.stiffness),
            ref_rel: self.ref_rel.clone(),
            ref_cy: self.ref_cy,
            age: self.age,
            last_velocity: self.last_velocity.clone(),
            start_velocity: self.start_velocity.clone(),
        }
    }

    /// Continue from a carried state.
    pub fn restore(&mut self, s: &TrapezoidalState) -> Result<(), String> {
        self.stiffness = s
            .stiffness
            .to_matrix()
            .ok_or("trapezoidal stiffness: wrong size")?;
        self.stats = s.stats;
        self.ref_rel.clone_from(&s.ref_rel);
        self.ref_cy = s.ref_cy;
        self.age = s.age;
        self.last_velocity.clone_from(&s.last_velocity);
        self.start_velocity.clone_from(&s.start_velocity);
        Ok(())
    }

    /// Empty state with the midpoint transfer and the default tolerance.
    pub fn new(rule: RefreshRule) -> Self {
        Self {
            rule,
            transfer: TransferPoint::Midpoint,
            tolerance_cells: 1e-9,
            max_iterations: 50,
            theta: 0.5,
            average_velocity: true,
            exact_jacobian: true,
            kbuf: vec![],
            stats: NewtonStats::default(),
            stiffness: DMatrix::zeros(0, 0),
            ref_rel: vec![],
            ref_cy: 0.0,
            age: 0,
            mobility: DMatrix::zeros(0, 0),
            amat: DMatrix::zeros(0, 0),
            mbuf: vec![],
            scratch: AssemblyScratch::default(),
            lu: DenseLu::default(),
            start: vec![],
            last_velocity: None,
            start_velocity: None,
            f0: vec![],
            base: vec![],
            x: vec![],
            fx: vec![],
            flat: vec![],
            res: vec![],
        }
    }

    /// What the iterations did so far.
    pub fn stats(&self) -> NewtonStats {
        self.stats
    }

    fn stale(&self, cell: &Cell, h: f64) -> bool {
        if self.ref_rel.len() != cell.nodes.len() || self.age >= self.rule.max_age_steps {
            return true;
        }
        let c = geometry::centroid(&cell.nodes);
        let mut m = (c[1] - self.ref_cy).abs();
        for (x, r) in cell.nodes.iter().zip(&self.ref_rel) {
            let d = ((x[0] - c[0] - r[0]).powi(2) + (x[1] - c[1] - r[1]).powi(2)).sqrt();
            m = m.max(d);
        }
        m > self.rule.max_shape_change_cells * h
    }

    fn refresh(&mut self, params: &MembraneParams, nodes: &[[f64; 2]]) {
        self.stiffness = clipped_stiffness(params, nodes).0;
        let c = geometry::centroid(nodes);
        self.ref_rel = nodes.iter().map(|x| [x[0] - c[0], x[1] - c[1]]).collect();
        self.ref_cy = c[1];
        self.age = 0;
        self.stats.stiffness_refreshes += 1;
    }

    /// The exact stiffness `K(X)` (unsymmetrised, unclipped) at the current
    /// iterate, for the Jacobian.
    fn exact_stiffness(&mut self, params: &MembraneParams) {
        let n2 = 2 * self.x.len();
        self.kbuf.resize(n2 * n2, 0.0);
        stiffness(params, &self.x, &mut self.kbuf).expect("cell nodes were checked");
        if self.stiffness.shape() != (n2, n2) {
            self.stiffness = DMatrix::zeros(n2, n2);
        }
        for i in 0..n2 {
            for j in 0..n2 {
                self.stiffness[(i, j)] = self.kbuf[i * n2 + j];
            }
        }
    }

    /// Factor `A = I - c M K`.
    fn factor(&mut self, c: f64) {
        self.amat.gemm(-c, &self.mobility, &self.stiffness, 0.0);
        for i in 0..self.amat.nrows() {
            self.amat[(i, i)] += 1.0;
        }
        self.lu.factor(&self.amat);
    }

    /// `y = M x` (flat vectors of length 2N).
    fn apply_m(m: &DMatrix<f64>, x: &[f64], y: &mut [f64]) {
        // M is column-major in nalgebra; loop over columns.
        y.iter_mut().for_each(|v| *v = 0.0);
        for (j, &xj) in x.iter().enumerate() {
            if xj != 0.0 {
                for (yi, mij) in y.iter_mut().zip(m.column(j).iter()) {
                    *yi += mij * xj;
                }
            }
        }
    }

    /// The correction phase: with the free-step fluid velocity `(u, v)`,
    /// move `cell.nodes` to the transfer points `Y`, solve the step's
    /// equations, and leave `F^{n+1/2}` in `cell.forces` for spreading at `Y`.
    /// `cell.forces` holds `F^n` on entry.
    pub fn solve(
        &mut self,
        cell: &mut Cell,
        green: &GreenMobility,
        dt: f64,
        u: &crate::grid::Field,
        v: &crate::grid::Field,
    ) -> Result<(), CellError> {
        let g = green.grid();
        let h = g.h;
        let n = cell.nodes.len();
        let n2 = 2 * n;
        if !self.exact_jacobian && self.stale(cell, h) {
            self.refresh(&cell.params, &cell.nodes);
        }
        self.age += 1;
        self.start.clone_from(&cell.nodes);
        // Transfer points.
        if let (TransferPoint::Midpoint, Some(w)) = (self.transfer, &self.last_velocity) {
            for (y, w) in cell.nodes.iter_mut().zip(w) {
                y[0] += 0.5 * dt * w[0];
                y[1] += 0.5 * dt * w[1];
            }
        }
        // M(Y) and U_f = J(Y) u_free.
        if self.mbuf.len() != n2 * n2 {
            self.mbuf = vec![0.0; n2 * n2];
            self.mobility = DMatrix::zeros(n2, n2);
            self.amat = DMatrix::zeros(n2, n2);
        }
        green.assemble_fast(&cell.nodes, cell.kernel, &mut self.scratch, &mut self.mbuf);
        for i in 0..n2 {
            for j in 0..n2 {
                self.mobility[(i, j)] = self.mbuf[i * n2 + j];
            }
        }
        cell.interpolate_velocity(g, u, v)?;
        // The weight of M F(X) in R: dt/4 with the averaged velocity, dt/2 on
        // the first step (no u^n at Y: the end-of-step velocity alone).
        let avg = self.average_velocity && self.start_velocity.is_some();
        let cf = if avg { 0.5 * dt } else { dt };
        let c = cf * self.theta;
        // base = X^n + dt (J(Y) u^n + U_f)/2 + c M F^n (or X^n + dt U_f + c M F^n).
        self.f0.resize(n2, 0.0);
        self.base.resize(n2, 0.0);
        self.flat.resize(n2, 0.0);
        self.res.resize(n2, 0.0);
        for (k, f) in cell.forces.iter().enumerate() {
            self.f0[2 * k] = f[0];
            self.f0[2 * k + 1] = f[1];
        }
        Self::apply_m(&self.mobility, &self.f0, &mut self.base);
        for k in 0..n {
            for a in 0..2 {
                let i = 2 * k + a;
                let uf = cell.velocities[k][a];
                let u = match (&self.start_velocity, avg) {
                    (Some(w), true) => 0.5 * (w[k][a] + uf),
                    _ => uf,
                };
                self.base[i] = self.start[k][a] + dt * u + cf * (1.0 - self.theta) * self.base[i];
            }
        }
        // Predictor: the last step's velocity, else the start.
        self.x.clone_from(&self.start);
        if let Some(w) = &self.last_velocity {
            for (x, w) in self.x.iter_mut().zip(w) {
                x[0] += dt * w[0];
                x[1] += dt * w[1];
            }
        }
        if self.exact_jacobian {
            self.exact_stiffness(&cell.params);
        }
        self.factor(c);
        self.fx.resize(n, [0.0; 2]);
        let tol = self.tolerance_cells * h;
        let mut updates = 0;
        let mut last = f64::INFINITY;
        let mut renewed = false;
        let resid = loop {
            forces(&cell.params, &self.x, &mut self.fx).map_err(CellError::from)?;
            for (k, f) in self.fx.iter().enumerate() {
                self.flat[2 * k] = f[0];
                self.flat[2 * k + 1] = f[1];
            }
            Self::apply_m(&self.mobility, &self.flat, &mut self.res);
            let mut r = 0.0_f64;
            for k in 0..n {
                for a in 0..2 {
                    let i = 2 * k + a;
                    let ri = self.x[k][a] - self.base[i] - c * self.res[i];
                    self.res[i] = -ri;
                    r = r.max(ri.abs());
                }
            }
            if r <= tol || updates >= self.max_iterations || !r.is_finite() {
                break r;
            }
            // Slow convergence (a stale K, or a poorly clipped K_-): renew it
            // at the current iterate once per step, and refactor.
            if !renewed && updates >= 8 && r > 0.1 * last {
                if self.exact_jacobian {
                    self.exact_stiffness(&cell.params);
                } else {
                    let x = std::mem::take(&mut self.x);
                    self.refresh(&cell.params, &x);
                    self.x = x;
                }
                self.factor(c);
                self.stats.renewals += 1;
                renewed = true;
            }
            last = r;
            assert!(self.lu.solve(&mut self.res), "I - c M K is non-singular");
            for (k, x) in self.x.iter_mut().enumerate() {
                x[0] += self.res[2 * k];
                x[1] += self.res[2 * k + 1];
            }
            updates += 1;
        };
        let s = &mut self.stats;
        s.steps += 1;
        s.iterations += updates;
        s.max_iterations = s.max_iterations.max(updates);
        s.max_residual_m = s.max_residual_m.max(resid);
        s.tolerance_m = tol;
        if resid > tol || resid.is_nan() {
            s.unconverged_steps += 1;
        }
        for (k, f1) in self.fx.iter().enumerate() {
            cell.forces[k] = [
                (1.0 - self.theta) * self.f0[2 * k] + self.theta * f1[0],
                (1.0 - self.theta) * self.f0[2 * k + 1] + self.theta * f1[1],
            ];
        }
        Ok(())
    }

    /// The finish phase: with the end-of-step velocity `J(Y) u^{n+1}` read at
    /// `Y` in `cell.velocities`, move the nodes from `X^n` with
    /// `U = (J(Y) u^n + J(Y) u^{n+1})/2`, then read `u^{n+1}` at the next
    /// step's transfer points (the fluid `(u, v)` is the end-of-step one).
    pub fn advance(
        &mut self,
        cell: &mut Cell,
        dt: f64,
        grid: &crate::grid::Grid,
        u: &crate::grid::Field,
        v: &crate::grid::Field,
    ) -> Result<(), CellError> {
        if let (Some(w), true) = (&self.start_velocity, self.average_velocity) {
            for (c, w) in cell.velocities.iter_mut().zip(w) {
                c[0] = 0.5 * (c[0] + w[0]);
                c[1] = 0.5 * (c[1] + w[1]);
            }
        }
        cell.nodes.clone_from(&self.start);
        cell.advance(dt);
        match &mut self.last_velocity {
            Some(w) => w.clone_from(&cell.velocities),
            None => self.last_velocity = Some(cell.velocities.clone()),
        }
        // J(Y') u^{n+1} at the next transfer points Y'.
        self.start.clone_from(&cell.nodes);
        if self.transfer == TransferPoint::Midpoint {
            for (y, w) in cell.nodes.iter_mut().zip(&cell.velocities) {
                y[0] += 0.5 * dt * w[0];
                y[1] += 0.5 * dt * w[1];
            }
        }
        let mut w = self.start_velocity.take().unwrap_or_default();
        w.resize(cell.nodes.len(), [0.0; 2]);
        let r = crate::ib::interpolate(grid, cell.kernel, u, v, &cell.nodes, &mut w);
        cell.nodes.clone_from(&self.start);
        r?;
        self.start_velocity = Some(w);
        Ok(())
    }
}

//! The fluid's data: its parameters, its state, and the Poiseuille flow
//! that a constant body force drives between walls at rest.

pub use crate::config::PressurePredictor;
use crate::grid::{Field, Grid};
use realfft::num_complex::Complex64;

/// Physical and numerical parameters of the fluid step (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct FluidParams {
    /// Density rho (kg/m^3).
    pub density: f64,
    /// Dynamic viscosity mu (Pa s).
    pub viscosity: f64,
    /// Time step (s).
    pub dt: f64,
    /// Constant body force along x, the driving pressure gradient `-dp/dx` (N/m^3).
    pub body_force_x: f64,
    /// Tangential velocity of the wall at y = 0 (m/s).
    pub wall_bottom: f64,
    /// Tangential velocity of the wall at y = H (m/s).
    pub wall_top: f64,
    /// Whether the nonlinear advection term is included.
    pub advection: bool,
    /// The predictor's pressure: `p^{n-1/2}` or `2 p^{n-1/2} - p^{n-3/2}`.
    pub pressure_predictor: PressurePredictor,
}

/// The evolving fluid state: velocities in physical space, pressure in
/// (unnormalised) Fourier space along x, and the advection history for AB2.
#[derive(Debug, Clone)]
pub struct FluidState {
    /// x-velocity on vertical faces (m/s).
    pub u: Field,
    /// y-velocity on horizontal faces (m/s); wall rows stay zero.
    pub v: Field,
    /// Pressure p^{n-1/2}, row-wise real FFT (unnormalised), `ny * (nx/2+1)`.
    pub p_hat: Vec<Complex64>,
    /// Pressure p^{n-3/2} as `p_hat`, kept for the extrapolated predictor:
    /// empty until a step with [`PressurePredictor::Extrapolated`] fills it
    /// (so empty means "no previous pressure").
    pub p_hat_prev: Vec<Complex64>,
    /// Advection term N(u^{n-1}) at u points.
    pub nu_prev: Field,
    /// Advection term N(u^{n-1}) at v points.
    pub nv_prev: Field,
    /// Whether `n*_prev` hold a previous step (false: first step is forward Euler in N).
    pub has_prev: bool,
    /// Steps taken.
    pub steps: u64,
}

impl FluidState {
    /// Fluid at rest on `grid`.
    pub fn at_rest(grid: &Grid) -> Self {
        let nk = grid.nx / 2 + 1;
        Self {
            u: grid.new_u(),
            v: grid.new_v(),
            p_hat: vec![Complex64::new(0.0, 0.0); grid.ny * nk],
            p_hat_prev: Vec::new(),
            nu_prev: grid.new_u(),
            nv_prev: grid.new_v(),
            has_prev: false,
            steps: 0,
        }
    }
}

/// Everything of a [`FluidState`] that a step carries to the next, as plain
/// numbers (ghost layers included), for a checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FluidSnapshot {
    /// `u.data`.
    pub u: Vec<f64>,
    /// `v.data`.
    pub v: Vec<f64>,
    /// `p_hat` as (re, im).
    pub p_hat: Vec<[f64; 2]>,
    /// `p_hat_prev` as (re, im); empty where there is no previous pressure.
    pub p_hat_prev: Vec<[f64; 2]>,
    /// Whether `p_hat_prev` is filled: redundant with its length, kept so
    /// the checkpoint payload of format 4 stays as written (the committed
    /// reproduction checkpoints); `restore` refuses a snapshot where the
    /// two disagree.
    pub has_p_prev: bool,
    /// `nu_prev.data`.
    pub nu_prev: Vec<f64>,
    /// `nv_prev.data`.
    pub nv_prev: Vec<f64>,
    /// `has_prev`.
    pub has_prev: bool,
    /// `steps`.
    pub steps: u64,
}

impl FluidState {
    /// The state as a [`FluidSnapshot`].
    pub fn snapshot(&self) -> FluidSnapshot {
        FluidSnapshot {
            u: self.u.data.clone(),
            v: self.v.data.clone(),
            p_hat: self.p_hat.iter().map(|c| [c.re, c.im]).collect(),
            p_hat_prev: self.p_hat_prev.iter().map(|c| [c.re, c.im]).collect(),
            has_p_prev: !self.p_hat_prev.is_empty(),
            nu_prev: self.nu_prev.data.clone(),
            nv_prev: self.nv_prev.data.clone(),
            has_prev: self.has_prev,
            steps: self.steps,
        }
    }

    /// Set the state from a snapshot of a state of the same grid; on a size
    /// mismatch nothing is changed and the field is named.
    pub fn restore(&mut self, s: &FluidSnapshot) -> Result<(), String> {
        for (what, have, got) in [
            ("u", self.u.data.len(), s.u.len()),
            ("v", self.v.data.len(), s.v.len()),
            ("p_hat", self.p_hat.len(), s.p_hat.len()),
            ("nu_prev", self.nu_prev.data.len(), s.nu_prev.len()),
            ("nv_prev", self.nv_prev.data.len(), s.nv_prev.len()),
        ] {
            if have != got {
                return Err(format!("fluid {what}: {got} values, the grid has {have}"));
            }
        }
        let want_prev = if s.has_p_prev { s.p_hat.len() } else { 0 };
        if s.p_hat_prev.len() != want_prev {
            return Err(format!(
                "fluid p_hat_prev: {} values, the snapshot's p_hat has {} and \
                 has_p_prev is {}",
                s.p_hat_prev.len(),
                s.p_hat.len(),
                s.has_p_prev
            ));
        }
        self.u.data.copy_from_slice(&s.u);
        self.v.data.copy_from_slice(&s.v);
        for (c, p) in self.p_hat.iter_mut().zip(&s.p_hat) {
            *c = Complex64::new(p[0], p[1]);
        }
        self.p_hat_prev.clear();
        self.p_hat_prev
            .extend(s.p_hat_prev.iter().map(|p| Complex64::new(p[0], p[1])));
        self.nu_prev.data.copy_from_slice(&s.nu_prev);
        self.nv_prev.data.copy_from_slice(&s.nv_prev);
        self.has_prev = s.has_prev;
        self.steps = s.steps;
        Ok(())
    }
}

/// Exact Poiseuille centreline velocity `f H^2 / (8 mu)` (m/s) for a body force `f` (N/m^3).
pub fn poiseuille_u_max(body_force: f64, height: f64, viscosity: f64) -> f64 {
    body_force * height * height / (8.0 * viscosity)
}

/// Body force `8 mu u_max / H^2` (N/m^3) that drives a Poiseuille flow with centreline speed `u_max`.
pub fn body_force_for_u_max(u_max: f64, height: f64, viscosity: f64) -> f64 {
    8.0 * viscosity * u_max / (height * height)
}

//! Linearly implicit membrane coupling on the Lagrangian side.
//!
//! One step from `X^n` (nodes), with `F^n = F(X^n)`:
//!
//! 1. the fluid takes its step with no membrane force: `u_free`;
//! 2. solve the `2N x 2N` system
//!    `(I - dt M K) dX = dt (J u_free + M F^n)` for the node displacement,
//!    with `M = J B S` the step mobility (node velocity per node force after
//!    one linear fluid step from rest, see [`super::mobility::StepMobility`]),
//!    assembled exactly every step from the Green's-function table
//!    ([`super::green::GreenMobility`]),
//!    and `K` the membrane stiffness `dF/dX`, symmetrised and projected onto
//!    its non-positive part (positive eigenvalues, from the pre-stress of a
//!    deformed membrane, are clipped to zero so that `M K` has real
//!    non-positive eigenvalues and the step is unconditionally stable for the
//!    linearised problem, like backward Euler);
//! 3. spread `F^n + K dX` and add the fluid's linear response to it to the
//!    free step (exact by linearity of the fluid step in the force);
//! 4. move the nodes with the interpolated new velocity, `X^{n+1} = X^n + dt J u^{n+1}`.
//!
//! `K` is computed at a reference configuration and reused until the cell
//! has changed enough ([`RefreshRule`]); `M` and the LU factors of
//! `I - dt M K` are renewed every step (a stale `M` reused while the cell
//! translates by sub-grid offsets blew up at the advective dt).
//!
//! The step is linearly implicit (backward-Euler-like): it adds damping of
//! first order in dt (see the README's semi-implicit section).

use super::green::{AssemblyScratch, GreenMobility};
use crate::linalg::DenseLu;
use crate::membrane::cell::Cell;
use crate::membrane::geometry;
use crate::membrane::model::{MembraneParams, stiffness};
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// When the reference configuration of `K` is renewed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefreshRule {
    /// Largest change of a node's position relative to the centroid, or of the
    /// centroid's height, since the last refresh, in grid cells.
    pub max_shape_change_cells: f64,
    /// Refresh at least every this many steps.
    pub max_age_steps: u64,
}

impl Default for RefreshRule {
    fn default() -> Self {
        Self {
            max_shape_change_cells: 0.25,
            max_age_steps: 2000,
        }
    }
}

/// Per-cell state of the semi-implicit coupling.
pub struct SemiImplicit {
    /// The refresh rule.
    pub rule: RefreshRule,
    /// Refreshes done.
    pub refreshes: u64,
    /// `M` at the last refresh (m/s per N/m).
    pub mobility: DMatrix<f64>,
    /// Projected stiffness `K_-` at the last refresh (N/m^2).
    pub stiffness: DMatrix<f64>,
    /// Largest `|M - M^T| / |M|` (max norms) seen at a refresh.
    pub max_asymmetry: f64,
    /// Largest positive eigenvalue of the symmetrised K clipped at a refresh, relative to the largest |eigenvalue|.
    pub max_clipped: f64,
    /// `I - dt M K_-`, then its LU factors (reused buffers: no allocation per step).
    amat: DMatrix<f64>,
    lu: DenseLu,
    factored: bool,
    fvec: DVector<f64>,
    rhs: DVector<f64>,
    mbuf: Vec<f64>,
    scratch: AssemblyScratch,
    ref_rel: Vec<[f64; 2]>,
    ref_cy: f64,
    age: u64,
}

impl SemiImplicit {
    /// Empty state; the first [`SemiImplicit::prepare`] computes `K`.
    pub fn new(rule: RefreshRule) -> Self {
        Self {
            rule,
            refreshes: 0,
            mobility: DMatrix::zeros(0, 0),
            stiffness: DMatrix::zeros(0, 0),
            max_asymmetry: 0.0,
            max_clipped: 0.0,
            amat: DMatrix::zeros(0, 0),
            lu: DenseLu::default(),
            factored: false,
            fvec: DVector::zeros(0),
            mbuf: vec![],
            scratch: AssemblyScratch::default(),
            rhs: DVector::zeros(0),
            ref_rel: vec![],
            ref_cy: 0.0,
            age: 0,
        }
    }

    /// Largest change (m) of the cell's shape relative to its centroid, or of
    /// the centroid height, since the reference configuration.
    pub fn shape_change(&self, cell: &Cell) -> f64 {
        if self.ref_rel.len() != cell.nodes.len() {
            return f64::INFINITY;
        }
        let c = geometry::centroid(&cell.nodes);
        let mut m = (c[1] - self.ref_cy).abs();
        for (x, r) in cell.nodes.iter().zip(&self.ref_rel) {
            let d = ((x[0] - c[0] - r[0]).powi(2) + (x[1] - c[1] - r[1]).powi(2)).sqrt();
            m = m.max(d);
        }
        m
    }

    /// Assemble `M` for the current nodes; refresh `K_-` if the rule asks for
    /// it; factor `I - dt M K_-` for the step `dt` (s) of the table's fluid step.
    pub fn prepare(&mut self, cell: &Cell, green: &GreenMobility, dt: f64) {
        let h = green.grid().h;
        let stale = self.ref_rel.is_empty()
            || self.age >= self.rule.max_age_steps
            || self.shape_change(cell) > self.rule.max_shape_change_cells * h;
        if stale {
            self.refresh_stiffness(cell);
        }
        self.age += 1;
        let n2 = 2 * cell.nodes.len();
        if self.mbuf.len() != n2 * n2 {
            self.mbuf = vec![0.0; n2 * n2];
        }
        green.assemble(&cell.nodes, cell.kernel, &mut self.scratch, &mut self.mbuf);
        if self.mobility.shape() != (n2, n2) {
            self.mobility = DMatrix::zeros(n2, n2);
            self.amat = DMatrix::zeros(n2, n2);
        }
        let (mut asym, mut top) = (0.0_f64, 0.0_f64);
        for i in 0..n2 {
            for j in 0..n2 {
                let x = self.mbuf[i * n2 + j];
                self.mobility[(i, j)] = x;
                asym = asym.max((x - self.mbuf[j * n2 + i]).abs());
                top = top.max(x.abs());
            }
        }
        self.max_asymmetry = self.max_asymmetry.max(asym / top);
        // I - dt M K_-
        self.amat.gemm(-dt, &self.mobility, &self.stiffness, 0.0);
        for i in 0..n2 {
            self.amat[(i, i)] += 1.0;
        }
        self.lu.factor(&self.amat);
        self.factored = true;
    }

    /// Recompute `K`, symmetrise it and clip its positive eigenvalues.
    pub fn refresh_stiffness(&mut self, cell: &Cell) {
        let (k, clipped) = clipped_stiffness(&cell.params, &cell.nodes);
        self.max_clipped = self.max_clipped.max(clipped);
        self.stiffness = k;
        let c = geometry::centroid(&cell.nodes);
        self.ref_rel = cell
            .nodes
            .iter()
            .map(|x| [x[0] - c[0], x[1] - c[1]])
            .collect();
        self.ref_cy = c[1];
        self.age = 0;
        self.refreshes += 1;
    }

    /// With the free-step node velocities `u_free` in `cell.velocities` and the
    /// forces `F^n` in `cell.forces`, overwrite `cell.forces` with `F^n + K dX`
    /// (the force to spread), where `(I - dt M K) dX = dt (u_free + M F^n)`;
    /// `dt` (s) is the one [`SemiImplicit::prepare`] factored for.
    pub fn implicit_forces(&mut self, cell: &mut Cell, dt: f64) {
        let n2 = 2 * cell.nodes.len();
        if self.fvec.len() != n2 {
            self.fvec = DVector::zeros(n2);
            self.rhs = DVector::zeros(n2);
        }
        for (k, (f, u)) in cell.forces.iter().zip(&cell.velocities).enumerate() {
            self.fvec[2 * k] = f[0];
            self.fvec[2 * k + 1] = f[1];
            self.rhs[2 * k] = u[0] * dt;
            self.rhs[2 * k + 1] = u[1] * dt;
        }
        // rhs = dt (u_free + M F^n); then dX in place.
        self.rhs.gemv(dt, &self.mobility, &self.fvec, 1.0);
        assert!(self.factored, "prepare() runs before implicit_forces()");
        assert!(
            self.lu.solve(self.rhs.as_mut_slice()),
            "I - dt M K_- is non-singular"
        );
        // F^n + K dX
        self.fvec.gemv(1.0, &self.stiffness, &self.rhs, 1.0);
        for (k, p) in cell.forces.iter_mut().enumerate() {
            *p = [self.fvec[2 * k], self.fvec[2 * k + 1]];
        }
    }
}

/// A dense matrix as plain numbers (column-major), for a checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MatrixSnapshot {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Values, column-major.
    pub data: Vec<f64>,
}

impl MatrixSnapshot {
    /// The matrix `m`.
    pub fn of(m: &DMatrix<f64>) -> Self {
        Self {
            rows: m.nrows(),
            cols: m.ncols(),
            data: m.as_slice().to_vec(),
        }
    }

    /// Back to a matrix (`None` if the sizes disagree).
    pub fn to_matrix(&self) -> Option<DMatrix<f64>> {
        (self.rows.checked_mul(self.cols) == Some(self.data.len()))
            .then(|| DMatrix::from_column_slice(self.rows, self.cols, &self.data))
    }
}

/// What the semi-implicit coupling carries between steps: the reference
/// configuration of `K_-` and the statistics (`M` and the factors are
/// renewed every step and not kept).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SemiImplicitState {
    /// Refreshes done.
    pub refreshes: u64,
    /// `K_-` at the last refresh.
    pub stiffness: MatrixSnapshot,
    /// Largest asymmetry of `M` seen.
    pub max_asymmetry: f64,
    /// Largest clipped eigenvalue seen (relative).
    pub max_clipped: f64,
    /// Node positions relative to the centroid at the last refresh (m).
    pub ref_rel: Vec<[f64; 2]>,
    /// Centroid height at the last refresh (m).
    pub ref_cy: f64,
    /// Steps since the last refresh.
    pub age: u64,
}

impl SemiImplicit {
    /// The state carried between steps.
    pub fn carried(&self) -> SemiImplicitState {
        SemiImplicitState {
            refreshes: self.refreshes,
            stiffness: MatrixSnapshot::of(&self.stiffness),
            max_asymmetry: self.max_asymmetry,
            max_clipped: self.max_clipped,
            ref_rel: self.ref_rel.clone(),
            ref_cy: self.ref_cy,
            age: self.age,
        }
    }

    /// Continue from a carried state.
    pub fn restore(&mut self, s: &SemiImplicitState) -> Result<(), String> {
        self.stiffness = s
            .stiffness
            .to_matrix()
            .ok_or("semi-implicit stiffness: wrong size")?;
        self.refreshes = s.refreshes;
        self.max_asymmetry = s.max_asymmetry;
        self.max_clipped = s.max_clipped;
        self.ref_rel.clone_from(&s.ref_rel);
        self.ref_cy = s.ref_cy;
        self.age = s.age;
        Ok(())
    }
}

/// The membrane stiffness `K = dF/dX` (N/m^2, `2N x 2N`) of a membrane with
/// constants `params` at `nodes` (m), symmetrised and with its positive
/// eigenvalues clipped to zero, and the largest clipped eigenvalue relative
/// to the largest |eigenvalue|.
pub fn clipped_stiffness(params: &MembraneParams, nodes: &[[f64; 2]]) -> (DMatrix<f64>, f64) {
    let n2 = 2 * nodes.len();
    let mut kbuf = vec![0.0; n2 * n2];
    stiffness(params, nodes, &mut kbuf).expect("cell nodes were checked");
    let k = DMatrix::from_row_slice(n2, n2, &kbuf);
    let ks = (&k + k.transpose()) * 0.5;
    let eig = SymmetricEigen::new(ks);
    let top = eig.eigenvalues.amax();
    let clipped = eig.eigenvalues.iter().cloned().fold(0.0_f64, f64::max);
    let lam = eig.eigenvalues.map(|l| l.min(0.0));
    let q = &eig.eigenvectors;
    (
        q * DMatrix::from_diagonal(&lam) * q.transpose(),
        clipped / top.max(f64::MIN_POSITIVE),
    )
}

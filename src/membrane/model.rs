//! Tsubota's 2D spring model (energies per unit depth, J/m; forces N/m).
//!
//! Nodes `X_0 .. X_{N-1}` form a closed counter-clockwise polygon; spring `i`
//! joins nodes `i` and `i+1 (mod N)` with length `l_i`; `theta_i` is the
//! turning angle at node `i` between springs `i-1` and `i`.
//!
//! * stretching: `E_l = k_l/2 sum_i ((l_i - l0)/l0)^2`
//! * bending: `E_b = k_b/2 sum_i tan^2(theta_i/2)`
//! * area: `G_s = k_s/2 ((s - s_e)/s_e)^2`, `s` the signed (CCW > 0) area
//!
//! and the node force is `F_k = -d(E_l + E_b + G_s)/dX_k`, derived
//! analytically (see [`forces`]).

use super::MembraneError;
use super::geometry;
use crate::config::paper;

/// Paper's resting-circle radius R0 (m) (from `config::paper`, the one place).
pub const R0_PAPER: f64 = paper::RADIUS_M;
/// Paper's stretching constant k_l (J/m).
pub const K_L_PAPER: f64 = paper::K_L;
/// Paper's bending constant k_b (J/m) at bending multiple 1.
pub const K_B_PAPER: f64 = paper::K_B;
/// Paper's area constant k_s (J/m).
pub const K_S_PAPER: f64 = paper::K_S;
/// Paper's number of membrane nodes.
pub const N_PAPER: usize = paper::NODES;

/// Constants of the spring model for one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct MembraneParams {
    /// Stretching constant k_l (J/m).
    pub k_l: f64,
    /// Bending constant k_b (J/m).
    pub k_b: f64,
    /// Area constant k_s (J/m).
    pub k_s: f64,
    /// Natural spring length l0 = 2 pi R0 / N (m).
    pub l0: f64,
    /// Target area s_e = s* pi R0^2 (m^2 per unit depth).
    pub area_target: f64,
    /// Radius R0 of the undeflated circle (m).
    pub r0: f64,
    /// Number of nodes N.
    pub n: usize,
}

fn positive(name: &'static str, value: f64) -> Result<f64, MembraneError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(MembraneError::InvalidParameter {
            name,
            value,
            why: "must be finite and > 0",
        })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<f64, MembraneError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(MembraneError::InvalidParameter {
            name,
            value,
            why: "must be finite and >= 0",
        })
    }
}

impl MembraneParams {
    /// Parameters for a cell of undeflated radius `r0` (m), `n` nodes,
    /// swelling ratio `swelling_ratio` = s* in (0, 1] (so s_e = s* pi r0^2),
    /// and constants `k_l`, `k_b`, `k_s` (J/m). Sets `l0 = 2 pi r0 / n`.
    pub fn new(
        r0: f64,
        n: usize,
        swelling_ratio: f64,
        k_l: f64,
        k_b: f64,
        k_s: f64,
    ) -> Result<Self, MembraneError> {
        let r0 = positive("r0", r0)?;
        if n < 3 {
            return Err(MembraneError::InvalidParameter {
                name: "n",
                value: n as f64,
                why: "needs at least 3 nodes",
            });
        }
        let s = positive("swelling_ratio", swelling_ratio)?;
        if s > 1.0 {
            return Err(MembraneError::InvalidParameter {
                name: "swelling_ratio",
                value: s,
                why: "must be <= 1 (a circle has the largest area for its perimeter)",
            });
        }
        Ok(Self {
            k_l: positive("k_l", k_l)?,
            k_b: non_negative("k_b", k_b)?,
            k_s: positive("k_s", k_s)?,
            l0: 2.0 * std::f64::consts::PI * r0 / n as f64,
            area_target: s * std::f64::consts::PI * r0 * r0,
            r0,
            n,
        })
    }

    /// The paper's constants (R0 = 2.8 um, k_l = 5e-8, k_b = 5e-10, k_s = 1e-5 J/m)
    /// with `n` nodes, swelling ratio s*, and k_b multiplied by `bending_multiple`.
    pub fn paper(
        n: usize,
        swelling_ratio: f64,
        bending_multiple: f64,
    ) -> Result<Self, MembraneError> {
        let m = non_negative("bending_multiple", bending_multiple)?;
        Self::new(
            R0_PAPER,
            n,
            swelling_ratio,
            K_L_PAPER,
            K_B_PAPER * m,
            K_S_PAPER,
        )
    }

    /// Continuum bending rigidity `B = k_b l0 / 4` (J m / m = N m^2 / m, i.e.
    /// J per unit depth times m^2 per m): for small turning angles
    /// `tan^2(theta/2) ≈ (kappa l0)^2 / 4`, so `E_b ≈ B/2 ∮ kappa^2 ds`.
    pub fn bending_rigidity(&self) -> f64 {
        self.k_b * self.l0 / 4.0
    }
}

/// Capillary number `Ca = mu G_r R0^3 / B` (dimensionless) from the fluid
/// viscosity `mu` (Pa s), shear rate `shear_rate` G_r (1/s), radius `r0` (m)
/// and bending rigidity `b` (J m, per unit depth; see
/// [`MembraneParams::bending_rigidity`]).
pub fn capillary_number(mu: f64, shear_rate: f64, r0: f64, b: f64) -> f64 {
    mu * shear_rate * r0.powi(3) / b
}

/// Energies per unit depth (J/m).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Energies {
    /// Spring stretching `E_l`.
    pub stretch: f64,
    /// Bending `E_b`.
    pub bending: f64,
    /// Area penalty `G_s`.
    pub area: f64,
}

impl Energies {
    /// `E_l + E_b + G_s` (J/m).
    pub fn total(&self) -> f64 {
        self.stretch + self.bending + self.area
    }
}

fn check_nodes(p: &MembraneParams, x: &[[f64; 2]]) -> Result<(), MembraneError> {
    if x.len() != p.n || x.len() < 3 {
        return Err(MembraneError::LengthMismatch {
            what: "membrane nodes",
            got: x.len(),
            expected: p.n.max(3),
        });
    }
    if let Some(node) = x
        .iter()
        .position(|q| !(q[0].is_finite() && q[1].is_finite()))
    {
        return Err(MembraneError::Degenerate {
            node,
            why: "non-finite position",
        });
    }
    Ok(())
}

/// Spring stretching energy of one spring, `k_l/2 ((l - l0)/l0)^2` (J/m),
/// for length `l` (m).
#[inline]
pub fn stretch_energy(k_l: f64, l0: f64, l: f64) -> f64 {
    let e = (l - l0) / l0;
    0.5 * k_l * e * e
}

/// Bending energy at one node, `k_b/2 tan^2(theta/2)` (J/m), from the
/// incoming spring vector `a` and outgoing `b` (m). Evaluated stably as
/// `tan(theta/2) = |a x b| / (|a||b| + a.b)`; infinite for a fold-back.
#[inline]
pub fn bending_energy(k_b: f64, a: [f64; 2], b: [f64; 2]) -> f64 {
    let cross = a[0] * b[1] - a[1] * b[0];
    let dot = a[0] * b[0] + a[1] * b[1];
    let la = norm(a);
    let lb = norm(b);
    let t = cross / (la * lb + dot);
    0.5 * k_b * t * t
}

/// Area penalty `k_s/2 ((s - s_e)/s_e)^2` (J/m) for signed area `s` (m^2).
#[inline]
pub fn area_energy(k_s: f64, s_e: f64, s: f64) -> f64 {
    let e = (s - s_e) / s_e;
    0.5 * k_s * e * e
}

/// Euclidean length (no `hypot`: lengths here are ~1e-7 m, far from overflow).
#[inline]
fn norm(a: [f64; 2]) -> f64 {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}

#[inline]
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// The three energies (J/m) of the polygon `x` (m).
pub fn energies(p: &MembraneParams, x: &[[f64; 2]]) -> Result<Energies, MembraneError> {
    check_nodes(p, x)?;
    let n = x.len();
    let mut e = Energies {
        area: area_energy(p.k_s, p.area_target, geometry::area(x)),
        ..Energies::default()
    };
    for i in 0..n {
        let prev = x[(i + n - 1) % n];
        let next = x[(i + 1) % n];
        let a = sub(x[i], prev);
        let b = sub(next, x[i]);
        let lb = norm(b);
        if lb <= 0.0 {
            return Err(MembraneError::Degenerate {
                node: i,
                why: "zero-length spring",
            });
        }
        if a[0] * b[0] + a[1] * b[1] <= -(norm(a) * lb) {
            return Err(MembraneError::Degenerate {
                node: i,
                why: "spring folded back (theta = pi)",
            });
        }
        e.stretch += stretch_energy(p.k_l, p.l0, lb);
        e.bending += bending_energy(p.k_b, a, b);
    }
    Ok(e)
}

/// Node forces `f[k] = -d(E_l + E_b + G_s)/dX_k` (N/m) of the polygon `x` (m);
/// overwrites `f` (same length as `x`), allocates nothing, returns the energies.
///
/// Derivation:
/// * stretching: `dE_l/dl_i = k_l (l_i - l0)/l0^2`, `dl_i/dX_{i+1} = -dl_i/dX_i = e_i`
///   (unit vector of spring i);
/// * bending, with `a = X_i - X_{i-1}`, `b = X_{i+1} - X_i`, `c = cos theta_i = a.b/(|a||b|)`:
///   `tan^2(theta/2) = (1 - c)/(1 + c)`, so `dE/dc = -k_b/(1 + c)^2`,
///   `dc/da = b/(|a||b|) - c a/|a|^2`, `dc/db = a/(|a||b|) - c b/|b|^2`,
///   and `X_{i-1}, X_i, X_{i+1}` enter as `-a`, `a - b`, `b`;
/// * area: `dG_s/ds = k_s (s - s_e)/s_e^2`,
///   `ds/dX_k = ((y_{k+1} - y_{k-1})/2, (x_{k-1} - x_{k+1})/2)`.
pub fn forces(
    p: &MembraneParams,
    x: &[[f64; 2]],
    f: &mut [[f64; 2]],
) -> Result<Energies, MembraneError> {
    check_nodes(p, x)?;
    if f.len() != x.len() {
        return Err(MembraneError::LengthMismatch {
            what: "force buffer",
            got: f.len(),
            expected: x.len(),
        });
    }
    let n = x.len();
    f.iter_mut().for_each(|v| *v = [0.0, 0.0]);
    let s = geometry::area(x);
    let mut e = Energies {
        area: area_energy(p.k_s, p.area_target, s),
        ..Energies::default()
    };
    let ga = p.k_s * (s - p.area_target) / (p.area_target * p.area_target);
    let inv_l0_sq = 1.0 / (p.l0 * p.l0);
    for i in 0..n {
        let im = (i + n - 1) % n;
        let ip = (i + 1) % n;
        let (xm, xi, xp) = (x[im], x[i], x[ip]);
        // Area.
        f[i][0] -= ga * 0.5 * (xp[1] - xm[1]);
        f[i][1] -= ga * 0.5 * (xm[0] - xp[0]);
        // Stretching of spring i (i -> i+1).
        let b = sub(xp, xi);
        let lb = norm(b);
        if lb <= 0.0 {
            return Err(MembraneError::Degenerate {
                node: i,
                why: "zero-length spring",
            });
        }
        e.stretch += stretch_energy(p.k_l, p.l0, lb);
        let t = p.k_l * (lb - p.l0) * inv_l0_sq / lb; // tension / length
        f[i][0] += t * b[0];
        f[i][1] += t * b[1];
        f[ip][0] -= t * b[0];
        f[ip][1] -= t * b[1];
        // Bending at node i.
        let a = sub(xi, xm);
        let la = norm(a);
        let inv_ab = 1.0 / (la * lb);
        let c = (a[0] * b[0] + a[1] * b[1]) * inv_ab;
        if c <= -1.0 {
            return Err(MembraneError::Degenerate {
                node: i,
                why: "spring folded back (theta = pi)",
            });
        }
        e.bending += bending_energy(p.k_b, a, b);
        let de_dc = -p.k_b / ((1.0 + c) * (1.0 + c));
        let ca = c / (la * la);
        let cb = c / (lb * lb);
        let dca = [b[0] * inv_ab - ca * a[0], b[1] * inv_ab - ca * a[1]];
        let dcb = [a[0] * inv_ab - cb * b[0], a[1] * inv_ab - cb * b[1]];
        for d in 0..2 {
            f[im][d] += de_dc * dca[d];
            f[i][d] -= de_dc * (dca[d] - dcb[d]);
            f[ip][d] -= de_dc * dcb[d];
        }
    }
    Ok(e)
}

/// Relative finite-difference step of [`stiffness`]: the step is
/// `STIFFNESS_FD_STEP * l0` (m), which balances the O(step^2) truncation and
/// O(eps/step) rounding errors (both ≈ 1e-10 relative).
pub const STIFFNESS_FD_STEP: f64 = 1e-5;

/// Stiffness matrix `K = dF/dX` (N/m^2) as a dense row-major `2N x 2N`
/// matrix in `k` (`k[r * 2N + c] = dF_r/dX_c`, with `r = 2 node + component`),
/// by central differences of the analytic [`forces`] with step
/// `STIFFNESS_FD_STEP * l0`. `K` is minus the Hessian of the energy, so it is
/// symmetric (to the FD error, ~1e-9 relative). Allocates three scratch
/// vectors of length N.
pub fn stiffness(p: &MembraneParams, x: &[[f64; 2]], k: &mut [f64]) -> Result<(), MembraneError> {
    check_nodes(p, x)?;
    let n2 = 2 * x.len();
    if k.len() != n2 * n2 {
        return Err(MembraneError::LengthMismatch {
            what: "stiffness matrix",
            got: k.len(),
            expected: n2 * n2,
        });
    }
    let step = STIFFNESS_FD_STEP * p.l0;
    let mut xp = x.to_vec();
    let mut fp = vec![[0.0; 2]; x.len()];
    let mut fm = vec![[0.0; 2]; x.len()];
    for col in 0..n2 {
        let (node, d) = (col / 2, col % 2);
        let x0 = x[node][d];
        xp[node][d] = x0 + step;
        forces(p, &xp, &mut fp)?;
        xp[node][d] = x0 - step;
        forces(p, &xp, &mut fm)?;
        xp[node][d] = x0;
        let inv = 1.0 / (2.0 * step);
        for r in 0..n2 {
            k[r * n2 + col] = (fp[r / 2][r % 2] - fm[r / 2][r % 2]) * inv;
        }
    }
    Ok(())
}

#[cfg(test)]
#[path = "model_tests.rs"]
mod tests;

//! The time-step policy as typed limits: stability, accuracy, information.

use super::Derived;
use crate::config::{Config, ConfigError, ParticleCoupling, config_error, ms_to_s, s_to_ms};
use crate::coupling::explicit_stable_dt;
use crate::grid::Grid;
use crate::membrane::cell::Cell;
use crate::rigid::Particle;
use serde::Serialize;

/// Largest `K = mu dt / (rho h^2)` the automatic time step allows for a
/// particle coupled by the rigid projection (an accuracy limit: the
/// smearing). The rigid constraint has no K limit: its step is a fraction
/// of the advective one ([`CONSTRAINT_ADVECTIVE_FRACTION`]).
pub const PARTICLE_MAX_K: f64 = 20.0;

/// The rigid constraint's step as a fraction of the advective `h / u_max`
/// (a stability and accuracy limit; with `time.safety` 0.8 the step is
/// 0.2 h/u_max). Measured on the paper's particles tumbling near a wall
/// (`docs/issue10-contact.md`): at 0.8 h/u_max `particle-offcenter-elliptic`
/// goes unstable within 1.8 ms; at 0.4 h/u_max `particle-offcenter-biconcave`
/// goes unstable at 3.8 ms (a growing oscillation of `V_y` from 0.5 um off
/// the wall, with or without lubrication, in Stokes flow too, whatever the
/// marker pose's time level) and `particle-center-elliptic` at 709 ms,
/// tumbling 3.4-3.9 um high after its breakaway (in the co-moving frame
/// too, at 7.5 / 3.8 ms off the centreline); at 0.3 and 0.2 h/u_max
/// both off-centre bodies run (40 ms). With the trapezoidal constraint
/// step (the default since session 15) the time error at this step is
/// second order and below what the centreline oscillation's envelope
/// growth can resolve (3e-6 um against dt/2 over 60 ms, `docs/issue10.md`
/// session 16): what sets it is the near-wall stability. It is typed
/// [`LimitKind::Accuracy`] so that a larger given `time.dt_ms` (stable
/// away from the walls, e.g. 0.4 h/u_max on the centreline) is not refused.
pub const CONSTRAINT_ADVECTIVE_FRACTION: f64 = 0.25;

/// Fraction of the viscous time `rho H^2 / mu` a body-free flow's automatic
/// step may take (an accuracy limit).
pub const VISCOUS_FRACTION: f64 = 1.0 / 200.0;

/// Largest automatic step (s), whatever the limits (a flow at rest has none).
pub const DT_CEILING: f64 = 1e-4;

/// What a time-step limit guards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitKind {
    /// Beyond it the scheme blows up: a given `time.dt_ms` beyond it is refused.
    Stability,
    /// Beyond it the answer is not accurate enough: it guides the automatic
    /// choice only.
    Accuracy,
    /// Reported, not binding (e.g. the explicit IB limit when the coupling is
    /// semi-implicit).
    Info,
}

/// One time-step limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DtLimit {
    /// What it guards.
    pub kind: LimitKind,
    /// Where it comes from, e.g. `advective h/u_max`.
    pub what: String,
    /// The limit (s).
    #[serde(skip)]
    pub seconds: f64,
    /// The limit (ms), as written to `summary.json`.
    pub ms: f64,
    /// Whether it is an estimate that `time.skip_stability_check` may override.
    pub estimate: bool,
}

impl DtLimit {
    pub(crate) fn new(
        kind: LimitKind,
        what: impl Into<String>,
        seconds: f64,
        estimate: bool,
    ) -> Self {
        Self {
            kind,
            what: what.into(),
            seconds,
            ms: s_to_ms(seconds),
            estimate,
        }
    }

    /// Whether it binds the automatic choice.
    pub fn binding(&self) -> bool {
        self.kind != LimitKind::Info
    }

    /// A one-line label for the run log.
    pub fn label(&self) -> String {
        match self.kind {
            LimitKind::Stability => format!("stability: {}", self.what),
            LimitKind::Accuracy => format!("accuracy: {}", self.what),
            LimitKind::Info => format!("info: {} (not binding)", self.what),
        }
    }
}

/// The limits that apply to a run with these bodies. `dt_probe` (s) is
/// the step the explicit IB limit is measured at (it depends on dt).
pub fn dt_limits(
    config: &Config,
    derived: &Derived,
    grid: &Grid,
    cells: &[Cell],
    particles: &[Particle],
) -> Result<Vec<DtLimit>, ConfigError> {
    let (rho, mu) = (config.fluid.density_kg_m3, config.fluid.viscosity_pa_s);
    let mut limits = vec![DtLimit::new(
        LimitKind::Stability,
        "advective h/u_max",
        derived.dt_advective,
        false,
    )];
    if cells.is_empty() && particles.is_empty() {
        // A body-free flow: keep the step a fraction of the viscous time.
        let viscous_time = rho * derived.height * derived.height / mu;
        limits.push(DtLimit::new(
            LimitKind::Accuracy,
            "viscous time / 200",
            viscous_time * VISCOUS_FRACTION,
            false,
        ));
    }
    let constrained = config
        .particles
        .iter()
        .any(|p| p.coupling == ParticleCoupling::Constraint);
    if constrained && derived.dt_advective.is_finite() {
        limits.push(DtLimit::new(
            LimitKind::Accuracy,
            format!(
                "rigid constraint {CONSTRAINT_ADVECTIVE_FRACTION} h/u_max (stable tumbling near a wall)"
            ),
            CONSTRAINT_ADVECTIVE_FRACTION * derived.dt_advective,
            false,
        ));
    }
    let projected = config
        .particles
        .iter()
        .any(|p| p.coupling == ParticleCoupling::Projection);
    if projected {
        // The implicit viscous step smears a projected particle over about
        // sqrt(K) cells, K = mu dt / (rho h^2). Measured on
        // particle-center-elliptic: at K = 82 the oscillation about the
        // centreline is damped out within 150 ms; at K = 20 it persists
        // (and grows slightly), as in the paper.
        let h = derived.h;
        limits.push(DtLimit::new(
            LimitKind::Accuracy,
            format!("particle K = mu dt/(rho h^2) <= {PARTICLE_MAX_K}"),
            PARTICLE_MAX_K * rho * h * h / mu,
            false,
        ));
    }
    let start = (config.time.safety * derived.dt_advective).min(DT_CEILING);
    // The explicit estimate is a fixed point iterated from a probe dt to
    // 1 %, so where it lands depends on the probe within that (before the
    // geometric-mean iteration it was 10 %: 9.19e-5 ms from the automatic
    // start, 8.36e-5 ms from that dt itself). Always the same probe, so a
    // given dt is checked against the very limit an automatic run chooses
    // from: a resolved config (safety 1 included) reruns as is.
    let probe = start;
    let semi = config.time.membrane_coupling.is_implicit();
    for (i, c) in cells.iter().enumerate() {
        if !semi && config.time.dt_ms.is_none() {
            check_explicit_stiffness(i, config.cells[i].bending_multiple)?;
        }
        // A non-finite estimate (forces overflowing at extreme inputs) binds as 0.
        let lim = Some(explicit_stable_dt(grid, rho, mu, c, probe))
            .filter(|l| l.is_finite() && *l > 0.0)
            .unwrap_or(0.0);
        let what = format!("explicit IB coupling ({})", c.name);
        let kind = if semi {
            LimitKind::Info
        } else {
            LimitKind::Stability
        };
        limits.push(DtLimit::new(kind, what, lim, true));
        if semi && !derived.dt_advective.is_finite() {
            // No flow, so no advective limit: the implicit step would take
            // the ceiling (5e-5 s here), far beyond the membrane's own
            // relaxation; measured (tests/cell.rs, a cell stretched 8 % in
            // fluid at rest, explicit estimate 9.2e-8 s): the trapezoidal
            // step relaxes it at 5e-7 s and 1e-7 s and blows up at 2e-6 s.
            limits.push(DtLimit::new(
                LimitKind::Accuracy,
                format!(
                    "implicit membrane coupling in fluid at rest ({}): {QUIESCENT_IMPLICIT_MULTIPLE} x the explicit estimate",
                    c.name
                ),
                QUIESCENT_IMPLICIT_MULTIPLE * lim,
                true,
            ));
        }
    }
    Ok(limits)
}

/// The implicit couplings' step in a flow at rest, in multiples of the
/// explicit stability estimate (see [`dt_limits`]).
pub const QUIESCENT_IMPLICIT_MULTIPLE: f64 = 5.0;

/// Largest `bending_multiple` for which the automatic explicit dt is known
/// to be stable. The explicit estimate linearises the membrane at its start
/// and misses what makes stiff bending unstable: measured in a 25 x 10 um
/// channel at 3.2 cells/um, the automatic dt ran at 1000 and 2000 and blew
/// up at 3000 (estimate 2.55e-5 ms, stable at 1e-5 ms), 1e5 and 1e6 (the
/// estimate barely moves: 2.0e-5 ms). The trapezoidal coupling runs all of
/// them at the advective dt.
pub const EXPLICIT_MAX_BENDING_MULTIPLE: f64 = 2000.0;

/// Refuse the automatic explicit dt for a cell stiffer than
/// [`EXPLICIT_MAX_BENDING_MULTIPLE`].
fn check_explicit_stiffness(i: usize, bending_multiple: f64) -> Result<(), ConfigError> {
    if bending_multiple > EXPLICIT_MAX_BENDING_MULTIPLE {
        return Err(config_error(
            format!("cell.{i}.bending_multiple"),
            format!(
                "= {bending_multiple}: with time.membrane_coupling = \"explicit\" and an automatic \
                 dt, allowed up to {EXPLICIT_MAX_BENDING_MULTIPLE} (the explicit stability estimate \
                 misses stiff bending); use the default \"trapezoidal\" coupling, or give \
                 time.dt_ms (a run that blows up stops and keeps its outputs)"
            ),
        ));
    }
    Ok(())
}

/// The time step (s): the given `time.dt_ms`, checked against the stability
/// limits, or the automatic choice `safety x` the smallest binding limit,
/// shortened to land exactly on the output times (then written into
/// `config.time.dt_ms`, so the resolved config reruns with it).
pub fn choose_dt(config: &mut Config, limits: &[DtLimit]) -> Result<f64, ConfigError> {
    let safety = config.time.safety;
    let limit = limits
        .iter()
        .filter(|l| l.binding())
        .map(|l| l.seconds)
        .fold(f64::INFINITY, f64::min);
    match config.time.dt_ms {
        Some(ms) => {
            let dt = ms_to_s(ms);
            let skip = config.time.skip_stability_check;
            if let Some(l) = limits
                .iter()
                .find(|l| dt > l.seconds && l.kind == LimitKind::Stability && !(skip && l.estimate))
            {
                return Err(config_error(
                    "time.dt_ms",
                    format!(
                        "= {ms} ms is beyond the {} stability limit {:.4e} ms; allowed range (0, {:.4e}] \
                         (leave time.dt_ms out to have {:.4e} ms chosen)",
                        l.what,
                        l.ms,
                        l.ms,
                        s_to_ms(safety * limit)
                    ),
                ));
            }
            Ok(dt)
        }
        None if limit.is_nan() || limit <= 0.0 => Err(config_error(
            "time.dt_ms",
            "no time step is stable here (a stability estimate is zero or failed); \
             check the cell's constants and the flow",
        )),
        None => {
            // No binding limit (a flow at rest): DT_CEILING, within the run.
            let dt = (safety * limit)
                .min(DT_CEILING)
                .min(ms_to_s(config.time.end_ms));
            // Land exactly on the output times.
            let out = ms_to_s(config.time.output_every_ms);
            let n = (out / dt).ceil().max(1.0);
            let dt = out / n;
            config.time.dt_ms = Some(s_to_ms(dt));
            Ok(dt)
        }
    }
}

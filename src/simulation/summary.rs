//! The contents of `summary.json`: what a run did, its bodies' final
//! state, and which code produced it.

use super::*;

/// Per-body summary facts.
#[derive(Debug, Clone, Serialize, Default)]
pub struct BodySummary {
    /// Body name.
    pub body: String,
    /// Capillary number `mu G_r R0^3 / B` (cells only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capillary_number: Option<f64>,
    /// Final mass centre (um).
    pub final_center_um: [f64; 2],
    /// Final inclination (degrees).
    pub final_angle_deg: f64,
    /// What the cell's implicit coupling did (trapezoidal: Newton iterations).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coupling: Option<crate::coupling::CouplingSummary>,
    /// What a reused constraint solve did since the run started or resumed
    /// (`particle.N.constraint_solve = "reused"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub constraint_solve: Option<crate::coupling::constraint_solve::SolveStats>,
}

/// Which code produced a run, how, and when.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Provenance {
    /// `rbcflow` version.
    pub version: String,
    /// Git commit of the build ("unknown" outside a checkout).
    pub git_commit: String,
    /// The command line.
    pub command_line: Vec<String>,
    /// Start time, UTC (RFC 3339).
    pub started_utc: String,
    /// Worker threads.
    pub threads: usize,
    /// Set when this run continued from a checkpoint (`--resume`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resumed: Option<Resumed>,
}

/// The contents of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// What produced it (set by the command line).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
    /// Case name.
    pub case: String,
    /// How the run ended.
    pub status: RunStatus,
    /// Why it stopped early, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// Steps taken.
    pub steps: u64,
    /// Time step (ms).
    pub dt_ms: f64,
    /// Requested end time (ms).
    pub end_ms: f64,
    /// Simulated time reached (ms).
    pub time_ms: f64,
    /// Wall-clock seconds of the time loop over the whole run: a resumed
    /// run adds its earlier calls' (to its checkpoint).
    pub wall_seconds: f64,
    /// `wall_seconds` per simulated ms (`time_ms`).
    pub wall_seconds_per_ms: f64,
    /// Grid cells along x.
    pub nx: usize,
    /// Grid cells along y.
    pub ny: usize,
    /// Threads used.
    pub threads: usize,
    /// Nominal Reynolds number of the drive, rho U_mean H / mu.
    pub reynolds: f64,
    /// Largest x-averaged streamwise velocity at the final time (m/s), from `profile.csv`.
    pub max_velocity_m_s: f64,
    /// Poiseuille centreline velocity of the drive alone (m/s).
    pub nominal_max_velocity_m_s: f64,
    /// Speed of the frame the flow was solved in (m/s; 0: the lab frame);
    /// every position and velocity written is in the lab frame.
    pub frame_velocity_m_s: f64,
    /// Largest |div u| h / u_max at the final time.
    pub relative_divergence: f64,
    /// Time-step limits that were checked: kind, what, value (ms).
    pub dt_limits: Vec<DtLimit>,
    /// Bodies.
    pub bodies: Vec<BodySummary>,
    /// Set when a cell's kernel support reached a wall.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_note: Option<String>,
    /// Smallest gap between a particle's outline and a wall over the run (um).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_wall_gap_um: Option<f64>,
    /// Set when that gap fell below 2h (the wall repulsion may then have
    /// decided where the particle went).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particle_wall_warning: Option<String>,
}

impl Simulation {
    /// Build the summary for `status` after `wall` seconds.
    pub fn summary(&self, status: RunStatus, message: Option<String>, wall: f64) -> Summary {
        let prof = self.profile();
        let umax = prof.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let scale = self.velocity_scale();
        Summary {
            provenance: None,
            case: self.config.case.name.clone(),
            status,
            message,
            steps: self.state.steps,
            dt_ms: s_to_ms(self.dt()),
            end_ms: self.config.time.end_ms,
            time_ms: s_to_ms(self.time),
            wall_seconds: wall,
            wall_seconds_per_ms: if self.time > 0.0 {
                wall / s_to_ms(self.time)
            } else {
                0.0
            },
            nx: self.grid.nx,
            ny: self.grid.ny,
            threads: rayon::current_num_threads(),
            reynolds: self.derived.reynolds,
            max_velocity_m_s: umax,
            nominal_max_velocity_m_s: self.derived.u_max,
            frame_velocity_m_s: self.frame_velocity,
            relative_divergence: divergence_max(&self.grid, &self.state.u, &self.state.v)
                * self.grid.h
                / scale,
            dt_limits: self.dt_limits.clone(),
            bodies: self
                .cells
                .iter()
                .zip(&self.cell_couplings)
                .map(|(c, k)| {
                    let m = c.measures();
                    BodySummary {
                        body: c.name.clone(),
                        capillary_number: Some(self.capillary_number(c)),
                        final_center_um: [
                            m.centroid[0] * 1e6 + self.frame_shift() * 1e6,
                            m.centroid[1] * 1e6,
                        ],
                        final_angle_deg: m.angle_deg,
                        coupling: k.summary(),
                        constraint_solve: None,
                    }
                })
                .chain(
                    self.particles
                        .iter()
                        .zip(&self.particle_couplings)
                        .enumerate()
                        .map(|(i, (p, k))| BodySummary {
                            body: format!("particle{i}"),
                            constraint_solve: k
                                .constraint()
                                .filter(|c| {
                                    c.solve_mode() == crate::config::ConstraintSolve::Reused
                                })
                                .map(|c| c.solve_stats()),
                            capillary_number: None,
                            final_center_um: [
                                p.x_unwrapped * 1e6 + self.frame_shift() * 1e6,
                                p.center[1] * 1e6,
                            ],
                            final_angle_deg: p.angle.to_degrees(),
                            coupling: None,
                        }),
                )
                .collect(),
            wall_note: self
                .cell_couplings
                .iter()
                .find_map(|k| k.wall_note().map(str::to_string)),
            min_wall_gap_um: self
                .min_wall_gap
                .is_finite()
                .then_some(self.min_wall_gap * 1e6),
            particle_wall_warning: (self.min_wall_gap < 2.0 * self.grid.h).then(|| {
                format!(
                    "a particle came {:.4} um from a wall, under 2h = {:.4} um, where the \
                     wall repulsion (within its range) and the lubrication correction \
                     (within its cutoff) act: its path there is not the fluid's alone",
                    self.min_wall_gap * 1e6,
                    2e6 * self.grid.h
                )
            }),
        }
    }
}

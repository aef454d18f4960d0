//! Regimes: what a run's history and outlines show, as a typed outcome with
//! its numbers (the classification `rbcflow classify`, the report and the
//! sweep tables use).

use serde::Serialize;
use std::collections::BTreeMap;

pub use super::rules::classify;

/// What is known about the run besides the body's series.
#[derive(Debug, Clone, Default)]
pub struct ClassifyContext {
    /// Channel height (um).
    pub channel_height_um: f64,
    /// Grid spacing (um).
    pub h_um: f64,
    /// How near a wall the body's contact forces act (um): a particle's
    /// wall repulsion range or lubrication cutoff, the larger (both 2h by
    /// default); 2h for a cell (its kernel's reach). A gap below it means
    /// those forces, not the resolved flow, decide there.
    pub contact_reach_um: f64,
    /// The body is held at its height (`motion = "horizontal"`).
    pub horizontal: bool,
    /// Run-level health read from `summary.json`.
    pub health: Health,
}

/// How trustworthy the run is.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Health {
    /// `summary.json` status (`completed`, `diverged`, `running`, ...).
    pub status: String,
    /// Largest |area / initial area - 1| (percent) over the history.
    pub area_drift_percent: f64,
    /// Smallest gap between the body and a wall (um), from the outlines
    /// (or `summary.json` where it gives one).
    pub min_wall_gap_um: Option<f64>,
    /// `relative_divergence` of the final field.
    pub relative_divergence: Option<f64>,
    /// The body came within 2h of a wall (wall forces decide there); set
    /// by [`classify`] from `min_wall_gap_um` and the grid spacing.
    pub wall_contact: bool,
}

/// The regime a body ends in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// Cell: settled on the centreline, symmetric cup.
    Parachute,
    /// Cell: settled off the centreline (or tilted), asymmetric,
    /// tank-treading.
    Slipper,
    /// Cell: sustained oscillation of the height across the centreline.
    Snaking,
    /// Cell: on the centreline, the inclination oscillates with the shape
    /// (vacillating-breathing), sustained.
    VacillatingBreathing,
    /// Cell: the inclination's oscillation decays (not yet settled).
    DampedOscillation,
    /// Cell: the inclination and height oscillate without decaying (a long
    /// body's periodic oscillation, no marked change of shape).
    SustainedOscillation,
    /// Particle: oscillation of the height about the centreline.
    CentrelineOscillation,
    /// Particle: left the centreline oscillation for the wall side.
    Breakaway,
    /// Particle: keeps turning over.
    Tumbling,
    /// Particle: settled at a height, not turning.
    Equilibrium,
    /// Particle held at its height: the angle settled.
    ConstrainedSettled,
    /// Particle held at its height: still turning.
    ConstrainedTumbling,
    /// Neither settled nor a recognisable periodic state yet.
    Unsettled,
    /// The run stopped before its end (diverged or interrupted).
    Incomplete,
}

impl Outcome {
    /// The label used in tables (`parachute`, `damped-oscillation`, ...).
    pub fn label(self) -> &'static str {
        match self {
            Outcome::Parachute => "parachute",
            Outcome::Slipper => "slipper",
            Outcome::Snaking => "snaking",
            Outcome::VacillatingBreathing => "vacillating-breathing",
            Outcome::DampedOscillation => "damped-oscillation",
            Outcome::SustainedOscillation => "sustained-oscillation",
            Outcome::CentrelineOscillation => "centreline-oscillation",
            Outcome::Breakaway => "breakaway",
            Outcome::Tumbling => "tumbling",
            Outcome::Equilibrium => "equilibrium",
            Outcome::ConstrainedSettled => "constrained-settled",
            Outcome::ConstrainedTumbling => "constrained-tumbling",
            Outcome::Unsettled => "unsettled",
            Outcome::Incomplete => "incomplete",
        }
    }
}

/// A body's classified outcome with the numbers behind it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Classification {
    /// Body name.
    pub body: String,
    /// The regime.
    pub outcome: Outcome,
    /// Settled (height and angle steady over the last window).
    pub settled: bool,
    /// The numbers, by name with units: `final_height_um`,
    /// `final_angle_deg`, `decay_factor`, `period_ms`, `growth_um_per_ms`,
    /// `breakaway_ms`, `turns`, ... (only those that apply).
    pub metrics: BTreeMap<String, f64>,
    /// Run health.
    pub health: Health,
    /// One line for people.
    pub description: String,
}

/// How a measured outcome compares with the paper's statement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Same regime and, where the paper gives them, the same numbers; converged.
    Agrees,
    /// Same regime, some numbers or features differ (or only partly converged).
    Partly,
    /// Another regime, converged.
    Disagrees,
    /// The deciding number moves between time-step levels more than the claim allows.
    NotConverged,
    /// No run of the case yet: nothing to judge.
    NotRun,
}

impl Verdict {
    /// The label used in tables (`agrees`, `partly`, `disagrees`, `not converged`, `not run`).
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Partly => "partly",
            Verdict::Disagrees => "disagrees",
            Verdict::NotConverged => "not converged",
            Verdict::NotRun => "not run",
        }
    }
}

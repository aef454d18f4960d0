//! The paper's section-3 cases as reproduction targets: which preset, how
//! long it must run for its outcome, what the paper says, which outcomes
//! agree with it and which number decides convergence.

use crate::config::Config;
use crate::diagnostics::classify::Outcome;
use crate::presets;

/// The paper's figure groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Group {
    /// Figures 1–3: the cell started on the centreline at 45 deg.
    CellCentre,
    /// Figure 4: the cell in the 20 um channel.
    CellWide,
    /// Figures 5–7: the cell started off the centreline at 0 deg.
    CellOffCentre,
    /// Figures 8–10: the particle started on the centreline.
    ParticleCentre,
    /// Figure 11: the particle in the 20 um channel.
    ParticleWide,
    /// Figures 12–13: the particle started off the centreline.
    ParticleOffCentre,
    /// Figure 14: the particle held at the centreline height.
    ParticleConstrained,
}

impl Group {
    /// Every group, in the paper's order.
    pub const ALL: [Group; 7] = [
        Group::CellCentre,
        Group::CellWide,
        Group::CellOffCentre,
        Group::ParticleCentre,
        Group::ParticleWide,
        Group::ParticleOffCentre,
        Group::ParticleConstrained,
    ];

    /// Heading used in the report.
    pub fn title(self) -> &'static str {
        match self {
            Group::CellCentre => "Cell on the centreline (figures 1-3)",
            Group::CellWide => "Cell in the 20 um channel (figure 4)",
            Group::CellOffCentre => "Cell off the centreline (figures 5-7)",
            Group::ParticleCentre => "Particle on the centreline (figures 8-10)",
            Group::ParticleWide => "Particle in the 20 um channel (figure 11)",
            Group::ParticleOffCentre => "Particle off the centreline (figures 12-13)",
            Group::ParticleConstrained => "Particle held at the centreline height (figure 14)",
        }
    }

    /// A particle group.
    pub fn is_particle(self) -> bool {
        matches!(
            self,
            Group::ParticleCentre
                | Group::ParticleWide
                | Group::ParticleOffCentre
                | Group::ParticleConstrained
        )
    }
}

/// How the 20 um channel is driven ("keeping the other parameters the
/// same"): the paper's figure files for it are named `102-umax075-*`, i.e.
/// the same centreline velocity u_max = 0.075 m/s (Re 0.83); the other
/// reading keeps the pressure gradient (u_max 0.3 m/s, Re 3.33).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WideDrive {
    /// Same u_max as the 10 um channel (the presets; the default).
    SameMaxVelocity,
    /// Same pressure gradient as the 10 um channel.
    SamePressureGradient,
}

/// One case to reproduce.
#[derive(Debug, Clone)]
pub struct PaperCase {
    /// Case name (the preset's, with `-same-gradient` for that variant).
    pub name: String,
    /// The paper's figure group.
    pub group: Group,
    /// The config (the preset, with the reproduction's output cadence).
    pub config: Config,
    /// Simulated time the outcome needs (ms).
    pub run_ms: f64,
    /// Longest extension when the run has not settled (ms).
    pub max_ms: f64,
    /// For a particle that may break away from the centreline: the run
    /// ends this long (ms) after its breakaway (`diagnostics::breakaway_time`),
    /// or at `max_ms` (the "1500 ms or breakaway plus 200 ms"); it
    /// is extended from `run_ms` by [`BREAKAWAY_CHUNK_MS`] at a time until then.
    pub breakaway_margin_ms: Option<f64>,
    /// For a case that settles in its own time (a held particle's angle, an
    /// off-centre particle's tumbling height): the run starts at `run_ms`
    /// and, while its classification is not settled, is extended by this
    /// much (ms) at a time up to `max_ms`, each extension resumed from the
    /// checkpoint. None: an unsettled run goes to `max_ms` at once.
    pub settle_chunk_ms: Option<f64>,
    /// What the paper says.
    pub paper: &'static str,
    /// Outcomes that agree with it.
    pub agrees: &'static [Outcome],
    /// Outcomes that agree in part.
    pub partly: &'static [Outcome],
}

/// Simulated time after a particle's breakaway that a centreline or wide
/// case runs on (ms): its turn into tumbling (10 ms after the breakaway in
/// `docs/runs/i10-center-elliptic-dt1200`) and the start of its migration.
pub const BREAKAWAY_MARGIN_MS: f64 = 200.0;
/// How far a centreline or wide particle run without a breakaway yet is
/// extended at a time (ms); each extension resumes from the checkpoint.
pub const BREAKAWAY_CHUNK_MS: f64 = 250.0;
/// How far an off-centre or held particle run that has not settled yet is
/// extended at a time (ms), and its first look: the held elliptic body's
/// angle decays over a few hundred ms (`docs/runs/particle-constrained-*`),
/// where the paper runs 1500.
pub const SETTLE_CHUNK_MS: f64 = 250.0;
/// The first look at a centreline or wide particle run (ms).
const BREAKAWAY_FIRST_MS: f64 = 400.0;

const PARACHUTE: &str = "stays in the central region and takes a parachute shape";

fn cell_case(
    preset: &str,
) -> (
    Group,
    f64,
    f64,
    &'static str,
    &'static [Outcome],
    &'static [Outcome],
) {
    use Outcome::*;
    let off = preset.contains("offcenter");
    let wide = preset.contains("wide");
    let s481 = preset.contains("s0.481");
    let kb = preset.rsplit("-kb").next().unwrap_or("");
    let group = if wide {
        Group::CellWide
    } else if off {
        Group::CellOffCentre
    } else {
        Group::CellCentre
    };
    match (wide, kb, s481) {
        (true, _, _) => (
            group,
            70.0,
            70.0,
            "the inclination's oscillation becomes periodic; the cell stays in the central region; the up-down motion does not damp as fast as in the 10 um channel",
            &[
                SustainedOscillation,
                VacillatingBreathing,
                DampedOscillation,
            ],
            &[Snaking],
        ),
        (_, "0.1" | "1", _) => (group, 50.0, 100.0, PARACHUTE, &[Parachute], &[Slipper]),
        (_, "10", true) => (
            group,
            50.0,
            100.0,
            if off {
                "a stronger vacillating-breathing (damped) oscillation than from the centreline, then a slipper slightly off the centreline at a fixed angle"
            } else {
                "a damped vacillating-breathing oscillation, then a slipper slightly off the centreline aligned at a fixed angle"
            },
            &[Slipper],
            &[DampedOscillation, VacillatingBreathing],
        ),
        (_, "10", false) if !off => (
            group,
            50.0,
            100.0,
            "oscillates only for a shorter time, then deforms into a parachute",
            &[Parachute],
            &[Slipper, DampedOscillation],
        ),
        (_, "10" | "100", false) => (
            group,
            if kb == "10" { 50.0 } else { 100.0 },
            150.0,
            "snaking motion across the centreline",
            &[Snaking],
            &[DampedOscillation, SustainedOscillation],
        ),
        (_, _, _) if off => (
            group,
            100.0,
            150.0,
            "a stronger oscillation than from the centreline (lateral migration enhances it), damping to a fixed angle",
            &[DampedOscillation, Slipper],
            &[Snaking, SustainedOscillation],
        ),
        _ => (
            group,
            if s481 { 100.0 } else { 150.0 },
            150.0,
            "a damped oscillation with a long body; the centre approaches an equilibrium height, then the inclination is fixed",
            &[DampedOscillation, Slipper],
            &[SustainedOscillation],
        ),
    }
}

fn particle_case(
    preset: &str,
) -> (
    Group,
    f64,
    f64,
    &'static str,
    &'static [Outcome],
    &'static [Outcome],
) {
    use Outcome::*;
    if preset.contains("constrained") {
        (
            Group::ParticleConstrained,
            1500.0,
            1500.0,
            "held at the centreline height, the inclination reaches an equilibrium angle without any oscillation",
            &[ConstrainedSettled],
            &[Unsettled],
        )
    } else if preset.contains("offcenter") {
        (
            Group::ParticleOffCentre,
            1500.0,
            1500.0,
            "turns directly into tumbling and migrates to an equilibrium height between the centreline and the wall; the rotation is slower there than in the first spins",
            &[Tumbling],
            &[Breakaway],
        )
    } else if preset.contains("wide") {
        (
            Group::ParticleWide,
            1500.0,
            1500.0,
            "stronger up-down motion and rotation than in the 10 um channel; migrates away from the centreline faster",
            &[Tumbling, Breakaway],
            &[CentrelineOscillation],
        )
    } else {
        (
            Group::ParticleCentre,
            1500.0,
            1500.0,
            "oscillates about the centreline with increasing amplitude, breaks away, tumbles and migrates to an equilibrium height between the centreline and the wall (elliptic sooner than biconcave)",
            &[Tumbling],
            &[Breakaway, CentrelineOscillation],
        )
    }
}

/// The paper's 26 cases (and, with [`WideDrive::SamePressureGradient`],
/// the four 20 um cases driven by the 10 um channel's pressure gradient in
/// place of the same-u_max ones; `both` gives 30).
pub fn paper_cases(drives: &[WideDrive]) -> Vec<PaperCase> {
    let mut out = Vec::new();
    for (name, _, mut config) in presets::all() {
        let is_cell = name.starts_with("rbc-");
        if !is_cell && !name.starts_with("particle-") {
            continue;
        }
        let (group, run_ms, max_ms, paper, agrees, partly) = if is_cell {
            cell_case(&name)
        } else {
            particle_case(&name)
        };
        // Cadence: cells every 0.01 ms (the decay factors' extrema need
        // P/250), outlines every 0.5 ms; particles 0.1 ms and 2 ms.
        if is_cell {
            config.time.output_every_ms = 0.01;
            config.output.shapes_every_ms = Some(0.5);
        } else {
            config.time.output_every_ms = 0.1;
            config.output.shapes_every_ms = Some(2.0);
        }
        let wide = matches!(group, Group::CellWide | Group::ParticleWide);
        for &drive in drives {
            if !wide && drive != drives[0] {
                continue;
            }
            let mut c = config.clone();
            let mut n = name.clone();
            if wide && drive == WideDrive::SamePressureGradient {
                let g = same_gradient(&c);
                c.fluid.max_velocity_m_s = None;
                c.fluid.pressure_gradient_pa_m = Some(g);
                n.push_str("-same-gradient");
                c.case.name = n.clone();
            }
            let breakaway = matches!(group, Group::ParticleCentre | Group::ParticleWide);
            let settles = matches!(group, Group::ParticleOffCentre | Group::ParticleConstrained);
            out.push(PaperCase {
                name: n,
                group,
                config: c,
                run_ms: if breakaway {
                    BREAKAWAY_FIRST_MS
                } else if settles {
                    SETTLE_CHUNK_MS.min(max_ms)
                } else {
                    run_ms
                },
                max_ms,
                breakaway_margin_ms: breakaway.then_some(BREAKAWAY_MARGIN_MS),
                settle_chunk_ms: settles.then_some(SETTLE_CHUNK_MS),
                paper,
                agrees,
                partly,
            });
        }
    }
    out.sort_by_key(|c| c.group);
    out
}

/// The pressure gradient (Pa/m) that drives the paper's 10 um channel at
/// u_max: `G = 8 mu u_max / H^2`.
fn same_gradient(c: &Config) -> f64 {
    let h = crate::config::paper::HEIGHT_UM * 1e-6;
    8.0 * c.fluid.viscosity_pa_s * crate::config::paper::MAX_VELOCITY_M_S / (h * h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_has_26_cases_and_the_gradient_variant_four_more() {
        let one = paper_cases(&[WideDrive::SameMaxVelocity]);
        assert_eq!(one.len(), 26);
        assert_eq!(one.iter().filter(|c| c.group.is_particle()).count(), 8);
        let both = paper_cases(&[WideDrive::SameMaxVelocity, WideDrive::SamePressureGradient]);
        assert_eq!(both.len(), 30);
        let g = both
            .iter()
            .find(|c| c.name == "rbc-wide-s0.9-kb100-same-gradient")
            .unwrap();
        // 8 * 0.0012 * 0.075 / (1e-5)^2 = 7.2e6 Pa/m, from the literals:
        // exact but for rounding, a few hundred ulp (5e-14).
        let rel = g.config.fluid.pressure_gradient_pa_m.unwrap() / 7.2e6 - 1.0;
        eprintln!("same-gradient variant: {rel:e} relative");
        assert!(rel.abs() < 5e-14, "{rel:e}");
        for c in &both {
            assert!(
                !c.agrees.is_empty() && c.run_ms >= 30.0 && c.max_ms >= c.run_ms,
                "{}",
                c.name
            );
        }
    }
}

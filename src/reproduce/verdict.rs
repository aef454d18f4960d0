//! From the classified runs of one case at dt, dt/2 (and dt/4) to a
//! convergence statement and a verdict on the paper's claim.

use super::cases::{Group, PaperCase};
use crate::diagnostics::classify::{Classification, Outcome, Verdict};
use serde::Serialize;

/// The off-centre particles' second claim, "the rotation is slower there
/// than in the first spins": slower means a tumbling rate at the end below
/// [`SLOWER`] times the first one. Where a tumbling case's judged runs all
/// have both rates and none is slower, the reason to say so (the verdict is
/// then at most partly); `None` where the claim holds, does not apply or
/// cannot be read.
fn rotation_not_slower(case: &PaperCase, outcome: Outcome, judged: &[LevelRun]) -> Option<String> {
    if case.group != Group::ParticleOffCentre || outcome != Outcome::Tumbling {
        return None;
    }
    let rates: Vec<(f64, f64)> = judged
        .iter()
        .map(|r| {
            let m = &r.classification.metrics;
            Some((
                *m.get("tumble_rate_early_turns_per_ms")?,
                *m.get("tumble_rate_turns_per_ms")?,
            ))
        })
        .collect::<Option<_>>()?;
    let slower = |&(first, end): &(f64, f64)| end.abs() < SLOWER * first.abs();
    if rates.is_empty() || rates.iter().any(slower) {
        return None;
    }
    let (first, end) = rates[rates.len() - 1];
    Some(format!(
        "; but the rotation is not slower at the end than in the first spins ({first:.3} -> {end:.3} turns/ms)"
    ))
}

/// "Slower": below this fraction of the first tumbling rate (2 % under it;
/// the rates of one run at dt and dt/2 agree to 0.2 %).
const SLOWER: f64 = 0.98;

/// One level's run of a case.
#[derive(Debug, Clone, Serialize)]
pub struct LevelRun {
    /// Time-step divisor: 1 (dt), 2 (dt/2), 4 (dt/4).
    pub divisor: u32,
    /// Time step (ms).
    pub dt_ms: f64,
    /// Simulated time reached (ms).
    pub end_ms: f64,
    /// Wall time of the run (s).
    pub wall_s: f64,
    /// The first body's classification.
    pub classification: Classification,
}

/// How much a deciding number may move between levels for the claim to
/// stand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tolerance {
    /// |difference| below this (the metric's units).
    Absolute(f64),
    /// |difference| below this fraction of |value|.
    Relative(f64),
    /// For a decay factor f: the damping 1 - f moves by less than this
    /// fraction of |1 - f| (at least 0.001 absolute: factors within 0.001
    /// of 1 are "sustained" either way).
    Damping(f64),
}

impl Tolerance {
    fn holds(self, a: f64, b: f64) -> bool {
        let d = (a - b).abs();
        match self {
            Tolerance::Absolute(t) => d < t,
            Tolerance::Relative(r) => d < r * b.abs().max(a.abs()),
            Tolerance::Damping(r) => d < (r * (1.0 - b).abs()).max(1e-3),
        }
    }
}

/// The numbers that decide an outcome, with what the claim allows.
pub fn deciding_metrics(o: Outcome) -> &'static [(&'static str, Tolerance)] {
    use Tolerance::*;
    match o {
        Outcome::Parachute => &[("height_mean_um", Absolute(0.05))],
        Outcome::Slipper => &[
            ("height_mean_um", Absolute(0.05)),
            ("angle_mean_deg", Absolute(1.0)),
        ],
        Outcome::DampedOscillation
        | Outcome::SustainedOscillation
        | Outcome::VacillatingBreathing
        | Outcome::Snaking => &[
            ("decay_factor", Damping(0.25)),
            ("period_ms", Relative(0.02)),
        ],
        Outcome::CentrelineOscillation => &[("height_growth_rate_per_ms", Relative(0.25))],
        Outcome::Breakaway => &[("breakaway_ms", Relative(0.1))],
        Outcome::Tumbling => &[
            ("equilibrium_height_um", Absolute(0.1)),
            ("tumble_rate_turns_per_ms", Relative(0.05)),
        ],
        Outcome::Equilibrium => &[("equilibrium_height_um", Absolute(0.05))],
        Outcome::ConstrainedSettled => &[("settled_angle_deg", Absolute(1.0))],
        Outcome::ConstrainedTumbling => &[("tumble_rate_turns_per_ms", Relative(0.05))],
        Outcome::Unsettled | Outcome::Incomplete => &[],
    }
}

/// One deciding number across the levels.
#[derive(Debug, Clone, Serialize)]
pub struct MetricConvergence {
    /// Metric name.
    pub metric: String,
    /// (divisor, value) per level that has it.
    pub values: Vec<(u32, f64)>,
    /// Observed order from three levels: log2(|m1 - m2| / |m2 - m4|).
    pub observed_order: Option<f64>,
    /// Richardson extrapolation: with three levels at the observed order
    /// (where it is between 0.5 and 4), with two at first order.
    pub extrapolated: Option<f64>,
    /// The last two levels agree within the tolerance.
    pub converged: Option<bool>,
}

/// The assessment of one case.
#[derive(Debug, Clone, Serialize)]
pub struct Assessment {
    /// The outcome judged: at dt (the first level), or at the two finest
    /// levels where they agree and dt differs (see `judged_from`).
    pub outcome: Outcome,
    /// The same outcome at every level.
    pub same_outcome: bool,
    /// Divisor of the coarsest level the verdict is judged from: 1 (every
    /// level), or, with three or more levels whose two finest agree on an
    /// outcome that dt does not give, the next-to-finest's (2 for dt/2 and
    /// dt/4): the default step is too coarse for the case.
    pub judged_from: u32,
    /// Per deciding number.
    pub metrics: Vec<MetricConvergence>,
    /// The verdict.
    pub verdict: Verdict,
    /// The convergence statement, for people.
    pub convergence: String,
    /// Why the verdict is what it is.
    pub reason: String,
}

fn metric_convergence(name: &str, tol: Tolerance, runs: &[LevelRun]) -> MetricConvergence {
    let values: Vec<(u32, f64)> = runs
        .iter()
        .filter_map(|r| r.classification.metrics.get(name).map(|&v| (r.divisor, v)))
        .collect();
    let mut m = MetricConvergence {
        metric: name.to_string(),
        values: values.clone(),
        observed_order: None,
        extrapolated: None,
        converged: None,
    };
    let n = values.len();
    if n >= 2 {
        let (a, b) = (values[n - 2].1, values[n - 1].1);
        m.converged = Some(tol.holds(a, b));
        m.extrapolated = Some(b + (b - a));
    }
    if n >= 3 {
        let (v1, v2, v4) = (values[n - 3].1, values[n - 2].1, values[n - 1].1);
        let (d1, d2) = ((v1 - v2).abs(), (v2 - v4).abs());
        if d1 > 0.0 && d2 > 0.0 {
            let p = (d1 / d2).log2();
            m.observed_order = Some(p);
            if (0.5..=4.0).contains(&p) {
                m.extrapolated = Some(v4 + (v4 - v2) / (2f64.powf(p) - 1.0));
            }
        }
    }
    m
}

/// Assess a case from its runs (ordered by divisor, the first at dt).
pub fn assess(case: &PaperCase, runs: &[LevelRun]) -> Assessment {
    let Some(first) = runs.first() else {
        return Assessment {
            outcome: Outcome::Incomplete,
            same_outcome: false,
            judged_from: 1,
            metrics: vec![],
            verdict: Verdict::NotRun,
            convergence: "not run".into(),
            reason: "no run".into(),
        };
    };
    let same_outcome = runs
        .iter()
        .all(|r| r.classification.outcome == first.classification.outcome);
    // With three or more levels whose two finest agree and dt does not,
    // the dt run is the coarse step's: judge by the two finest.
    let n = runs.len();
    let finest_agree =
        n >= 3 && runs[n - 2].classification.outcome == runs[n - 1].classification.outcome;
    let judged: &[LevelRun] = if !same_outcome && finest_agree {
        &runs[n - 2..]
    } else {
        runs
    };
    let judged_from = judged[0].divisor;
    let outcome = judged[0].classification.outcome;
    let judged_same = judged.iter().all(|r| r.classification.outcome == outcome);
    let metrics: Vec<MetricConvergence> = deciding_metrics(outcome)
        .iter()
        .map(|&(name, tol)| metric_convergence(name, tol, judged))
        .collect();
    let regime = if case.agrees.contains(&outcome) {
        Verdict::Agrees
    } else if case.partly.contains(&outcome) {
        Verdict::Partly
    } else {
        Verdict::Disagrees
    };
    let mut reason = format!("{} ({})", outcome.label(), regime.label());
    let wall = judged[0].classification.health.wall_contact;
    let incomplete = runs
        .iter()
        .any(|r| r.classification.outcome == Outcome::Incomplete);
    let moved: Vec<&str> = metrics
        .iter()
        .filter(|m| m.converged == Some(false))
        .map(|m| m.metric.as_str())
        .collect();
    let convergence = if runs.len() < 2 {
        "dt only: convergence not checked (run with --levels 2)".to_string()
    } else {
        let mut parts: Vec<String> = metrics
            .iter()
            .map(|m| {
                let vals: Vec<String> = m
                    .values
                    .iter()
                    .map(|(d, v)| format!("dt/{d}: {v:.5}"))
                    .collect();
                let mut s = format!("{} {}", m.metric, vals.join(", "));
                if let Some(p) = m.observed_order {
                    s.push_str(&format!(", order {p:.2}"));
                }
                if let Some(x) = m.extrapolated {
                    s.push_str(&format!(", extrapolated {x:.5}"));
                }
                s.push_str(match m.converged {
                    Some(true) => " (converged)",
                    Some(false) => " (NOT converged)",
                    None => " (missing at a level)",
                });
                s
            })
            .collect();
        if !same_outcome {
            let o: Vec<String> = runs
                .iter()
                .map(|r| format!("dt/{}: {}", r.divisor, r.classification.outcome.label()))
                .collect();
            let mut s = format!("outcome differs between levels ({})", o.join(", "));
            if judged_same {
                s.push_str(&format!(
                    ", the two finest agree: judged from dt/{judged_from} on (dt is too coarse for this case)"
                ));
            }
            parts.insert(0, s);
        }
        if parts.is_empty() {
            "same outcome at every level".to_string()
        } else {
            parts.join("; ")
        }
    };
    let verdict = if incomplete {
        reason.push_str("; a run is incomplete");
        Verdict::NotConverged
    } else if outcome == Outcome::Unsettled && regime == Verdict::Disagrees {
        // Not another regime: no regime yet.
        reason.push_str("; not settled in the simulated time (run longer)");
        Verdict::NotConverged
    } else if runs.len() < 2 {
        // A verdict on the paper is a converged one: one level cannot show
        // that, whatever regime it gives (the regime stays in the reason).
        reason.push_str("; dt only: no converged verdict without dt/2");
        Verdict::NotConverged
    } else if !judged_same || !moved.is_empty() {
        // Two levels or more here (`judged` is all of them or the two finest).
        if !judged_same {
            reason.push_str("; the outcome changes with dt");
        }
        if !moved.is_empty() {
            reason.push_str(&format!("; {} move(s) with dt", moved.join(", ")));
        }
        Verdict::NotConverged
    } else if wall && regime == Verdict::Agrees {
        reason.push_str("; but a wall decides it (gap < the contact reach)");
        Verdict::Partly
    } else {
        regime
    };
    let verdict = match rotation_not_slower(case, outcome, judged) {
        Some(why) if matches!(verdict, Verdict::Agrees | Verdict::Partly) => {
            reason.push_str(&why);
            Verdict::Partly
        }
        _ => verdict,
    };
    if judged_from > 1 {
        reason.push_str(&format!(
            "; judged from dt/{judged_from} on: the dt run's {} is the coarse step's",
            first.classification.outcome.label()
        ));
    }
    Assessment {
        outcome,
        same_outcome,
        judged_from,
        metrics,
        verdict,
        convergence,
        reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::classify::Health;
    use crate::reproduce::cases::{WideDrive, paper_cases};
    use std::collections::BTreeMap;

    fn run(divisor: u32, outcome: Outcome, metrics: &[(&str, f64)]) -> LevelRun {
        LevelRun {
            divisor,
            dt_ms: 1.6667e-3 / divisor as f64,
            end_ms: 100.0,
            wall_s: 1.0,
            classification: Classification {
                body: "cell0".into(),
                outcome,
                settled: false,
                metrics: metrics
                    .iter()
                    .map(|&(k, v)| (k.to_string(), v))
                    .collect::<BTreeMap<_, _>>(),
                health: Health::default(),
                description: String::new(),
            },
        }
    }

    fn case(name: &str) -> PaperCase {
        paper_cases(&[WideDrive::SameMaxVelocity])
            .into_iter()
            .find(|c| c.name == name)
            .unwrap()
    }

    #[test]
    fn an_off_centre_particle_whose_rotation_does_not_slow_agrees_only_partly() {
        let c = case("particle-offcenter-elliptic");
        let levels = |first: f64, end: f64| {
            [1, 2].map(|d| {
                run(
                    d,
                    Outcome::Tumbling,
                    &[
                        ("equilibrium_height_um", 4.0),
                        ("tumble_rate_early_turns_per_ms", first),
                        ("tumble_rate_turns_per_ms", end),
                    ],
                )
            })
        };
        // Slower at the end (0.258 -> 0.213): the claim holds.
        let a = assess(&c, &levels(0.258, 0.213));
        assert_eq!(a.verdict, Verdict::Agrees, "{a:?}");
        // Faster (0.128 -> 0.132) or within 2 % (0.130 -> 0.1285): partly, said.
        for (first, end) in [(0.128, 0.132), (0.130, 0.1285)] {
            let a = assess(&c, &levels(first, end));
            assert_eq!(a.verdict, Verdict::Partly, "{a:?}");
            assert!(a.reason.contains("not slower"), "{}", a.reason);
        }
        // Another group's tumbling is not held to it.
        let held = case("particle-center-elliptic");
        assert_ne!(held.group, c.group);
        assert!(rotation_not_slower(&held, Outcome::Tumbling, &levels(0.128, 0.132)).is_none());
    }

    #[test]
    fn a_second_order_metric_gives_order_two_and_its_limit() {
        // f(dt) = 0.99 - 0.004 (dt/dt0)^2: 0.986, 0.989, 0.98975 -> 0.99.
        let c = case("rbc-center-s0.481-kb100");
        let runs = [
            run(
                1,
                Outcome::DampedOscillation,
                &[("decay_factor", 0.986), ("period_ms", 2.49)],
            ),
            run(
                2,
                Outcome::DampedOscillation,
                &[("decay_factor", 0.989), ("period_ms", 2.49)],
            ),
            run(
                4,
                Outcome::DampedOscillation,
                &[("decay_factor", 0.98975), ("period_ms", 2.49)],
            ),
        ];
        let a = assess(&c, &runs);
        let m = &a.metrics[0];
        eprintln!("order {:?}, limit {:?}", m.observed_order, m.extrapolated);
        // Rounding: measured 5.3e-14. Bound 1e-12: the order is log2 of the
        // ratio of differences 0.003 and 0.00075 of decimal inputs near 1,
        // each carrying ~1 ulp of 1 (relative 4e-14, 1.5e-13); a first-order
        // fit gives O(1).
        assert!((m.observed_order.unwrap() - 2.0).abs() < 1e-12);
        assert!((m.extrapolated.unwrap() - 0.99).abs() < 1e-12);
        assert_eq!(a.verdict, Verdict::Agrees, "{a:?}");
    }

    #[test]
    fn a_damping_that_moves_or_a_single_level_is_not_converged() {
        // The section-3.1 numbers: 1 - factor 0.88 % at dt, 1.37 % at dt/2.
        let c = case("rbc-center-s0.481-kb100");
        let runs = [
            run(
                1,
                Outcome::DampedOscillation,
                &[("decay_factor", 0.9912), ("period_ms", 2.49)],
            ),
            run(
                2,
                Outcome::DampedOscillation,
                &[("decay_factor", 0.9863), ("period_ms", 2.49)],
            ),
        ];
        let a = assess(&c, &runs);
        assert_eq!(a.verdict, Verdict::NotConverged, "{a:?}");
        assert!(a.convergence.contains("NOT converged"));
        // One level: its regime is the paper's, but unchecked, so not a
        // converged verdict.
        let a = assess(&c, &runs[..1]);
        assert_eq!(a.verdict, Verdict::NotConverged, "{a:?}");
        assert!(a.convergence.contains("not checked"));
        assert!(
            a.reason.starts_with("damped-oscillation (agrees)"),
            "{}",
            a.reason
        );
        assert!(a.reason.contains("dt only"), "{}", a.reason);
    }

    #[test]
    fn another_regime_is_a_disagreement_and_a_changing_one_not_converged() {
        let c = case("rbc-center-s0.481-kb1");
        let runs = [run(1, Outcome::Snaking, &[]), run(2, Outcome::Snaking, &[])];
        assert_eq!(assess(&c, &runs).verdict, Verdict::Disagrees);
        let runs = [
            run(1, Outcome::Parachute, &[("height_mean_um", 5.0)]),
            run(2, Outcome::Slipper, &[]),
        ];
        assert_eq!(assess(&c, &runs).verdict, Verdict::NotConverged);
    }

    #[test]
    fn the_two_finest_levels_decide_where_they_agree_and_dt_does_not() {
        // rbc-center-s0.481-kb100 (paper: damped oscillation): dt gives a
        // slipper, dt/2 and dt/4 a damped oscillation with converged numbers.
        let c = case("rbc-center-s0.481-kb100");
        let osc = |d, f| {
            run(
                d,
                Outcome::DampedOscillation,
                &[("decay_factor", f), ("period_ms", 2.49)],
            )
        };
        let slipper = run(
            1,
            Outcome::Slipper,
            &[("height_mean_um", 4.2), ("angle_mean_deg", 8.0)],
        );
        let runs = [slipper.clone(), osc(2, 0.9900), osc(4, 0.9903)];
        let a = assess(&c, &runs);
        assert_eq!(a.judged_from, 2);
        assert_eq!(a.outcome, Outcome::DampedOscillation);
        assert!(!a.same_outcome);
        assert_eq!(a.verdict, Verdict::Agrees, "{a:?}");
        assert!(a.reason.contains("coarse step"), "{}", a.reason);
        assert!(
            a.convergence.contains("judged from dt/2"),
            "{}",
            a.convergence
        );
        // The judged metrics are the two finest levels' only.
        assert_eq!(a.metrics[0].values, vec![(2, 0.9900), (4, 0.9903)]);
        // The two finest agree on the outcome but its number moves: not converged.
        let runs = [slipper.clone(), osc(2, 0.9900), osc(4, 0.9800)];
        let a = assess(&c, &runs);
        assert_eq!((a.judged_from, a.verdict), (2, Verdict::NotConverged));
        // The two finest disagree: every level is judged, not converged.
        let runs = [osc(1, 0.99), slipper.clone(), osc(4, 0.99)];
        let a = assess(&c, &runs);
        assert_eq!((a.judged_from, a.verdict), (1, Verdict::NotConverged));
        // Two levels that disagree are never settled by the finer alone.
        let a = assess(&c, &[slipper, osc(2, 0.99)]);
        assert_eq!((a.judged_from, a.verdict), (1, Verdict::NotConverged));
    }
}

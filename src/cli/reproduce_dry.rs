//! `rbcflow reproduce --dry-run`: each run's state in OUT and the time
//! left, at the rate the runs have shown on this machine where they have
//! run, else at the code's estimate.
//!
//! The estimate (`setup::estimate_wall_seconds`) is calibrated on one
//! machine and was 2.5–3x pessimistic for the 6.4 cells/um particles on a
//! machine whose L3 holds their Green's table (README, *One command*); a
//! run that has gone some way knows its own cost better.

use super::reproduce::{PlannedRun, RunState, history_end_ms, run_state, target_of};
use crate::reproduce::cases::PaperCase;
use std::path::Path;

/// Simulated time (ms) a run must have made before its rate is trusted
/// (the first steps include the setup: the Green's table of a particle).
const MIN_MEASURED_MS: f64 = 1.0;

/// The measured cost (wall s per simulated ms) of the run in `dir`, from
/// its `summary.json` (written at each start, stop and end: a resumed run's
/// covers all its calls), when it has made [`MIN_MEASURED_MS`].
pub(super) fn measured_rate(dir: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let time = v.get("time_ms")?.as_f64()?;
    let rate = v.get("wall_seconds_per_ms")?.as_f64()?;
    (time >= MIN_MEASURED_MS && rate.is_finite() && rate > 0.0).then_some(rate)
}

/// Where a planning rate came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum RateSource {
    /// The run's own measured rate.
    Measured,
    /// The measured rate of the same case at dt / `from`, scaled by the
    /// ratio of the steps per ms.
    Scaled { from: u32 },
    /// The code's estimate.
    Estimated,
}

/// The rate (wall s per simulated ms) to plan a run at dt / `divisor` with:
/// its own measured rate; else that of the same case's level nearest in
/// divisor (`others`: divisor and measured rate; the finer on a tie) times
/// `divisor / from` (the cost per ms goes with the steps per ms); else
/// `model`.
pub(super) fn planning_rate(
    own: Option<f64>,
    others: &[(u32, f64)],
    divisor: u32,
    model: f64,
) -> (f64, RateSource) {
    if let Some(r) = own {
        return (r, RateSource::Measured);
    }
    let distance = |d: u32| (d as f64 / divisor as f64).ln().abs();
    let nearest = others
        .iter()
        .filter(|(d, _)| *d != divisor)
        .min_by(|a, b| distance(a.0).total_cmp(&distance(b.0)).then(b.0.cmp(&a.0)));
    match nearest {
        Some(&(from, r)) => (
            r * divisor as f64 / from as f64,
            RateSource::Scaled { from },
        ),
        None => (model, RateSource::Estimated),
    }
}

fn describe(rate: f64, source: RateSource) -> String {
    match source {
        RateSource::Measured => format!("at its measured {rate:.1} s/ms"),
        RateSource::Scaled { from } => format!("at {rate:.1} s/ms (dt/{from}'s measured, scaled)"),
        RateSource::Estimated => format!("at an estimated {rate:.1} s/ms"),
    }
}

/// Print each run's state and what is left of it, to its case's target as
/// things stand (a first look, or an extension), and the totals.
pub(super) fn dry_run(cases: &[PaperCase], runs: &[PlannedRun], jobs: usize) {
    let targets: Vec<f64> = (0..cases.len())
        .map(|k| target_of(cases, runs, k))
        .collect();
    let measured: Vec<Option<f64>> = runs.iter().map(|r| measured_rate(&r.dir)).collect();
    let (mut total, mut left) = (0.0, 0.0);
    let hms = |s: f64| {
        humantime::format_duration(std::time::Duration::from_secs(s.max(0.0).round() as u64))
    };
    for (i, r) in runs.iter().enumerate() {
        let c = &cases[r.case];
        total += r.estimate_s;
        let others: Vec<(u32, f64)> = runs
            .iter()
            .zip(&measured)
            .filter(|(o, _)| o.case == r.case)
            .filter_map(|(o, m)| m.map(|m| (o.divisor, m)))
            .collect();
        // `estimate_s` is to `run_ms`.
        let model = r.estimate_s / c.run_ms.max(1e-12);
        let (rate, source) = planning_rate(measured[i], &others, r.divisor, model);
        let target = targets[r.case];
        let (state, todo) = match run_state(&r.dir) {
            RunState::Fresh => ("new".to_string(), target * rate),
            RunState::Diverged => ("diverged (kept)".to_string(), 0.0),
            RunState::Resumable {
                reached_ms,
                completed,
                ..
            } => {
                // A running or killed run's summary lags: its history is current.
                let at = reached_ms.max(history_end_ms(&r.dir).unwrap_or(0.0));
                let how = if completed {
                    "finished"
                } else {
                    "not finished"
                };
                (
                    format!("at {at:.1} ms ({how})"),
                    (target - at).max(0.0) * rate,
                )
            }
        };
        left += todo;
        outln!(
            "{:44} dt/{} = {:.4e} ms  to {} ms (up to {} ms)  about {}; {state}, target {target:.0} ms, {}: about {} left",
            c.name,
            r.divisor,
            r.dt_ms,
            c.run_ms,
            c.max_ms,
            hms(r.estimate_s),
            describe(rate, source),
            hms(todo)
        );
    }
    outln!(
        "{} runs; about {} on one thread, {} with --jobs {jobs} (estimated); left as things stand: about {} ({} with --jobs {jobs})",
        runs.len(),
        hms(total),
        hms(total / jobs as f64),
        hms(left),
        hms(left / jobs as f64),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_is_planned_at_its_own_or_its_nearest_levels_measured_rate() {
        // Its own rate first.
        assert_eq!(
            planning_rate(Some(15.0), &[(1, 15.0), (2, 31.0)], 1, 40.0),
            (15.0, RateSource::Measured)
        );
        // A new dt/2 run from its dt run's rate, twice the steps per ms.
        assert_eq!(
            planning_rate(None, &[(1, 15.0)], 2, 80.0),
            (30.0, RateSource::Scaled { from: 1 })
        );
        // dt/4 from the nearer dt/2 (31 x 2), not dt (15 x 4).
        assert_eq!(
            planning_rate(None, &[(1, 15.0), (2, 31.0)], 4, 160.0),
            (62.0, RateSource::Scaled { from: 2 })
        );
        // dt/2 between dt and dt/4 (equally near): the finer, 64 / 2.
        assert_eq!(
            planning_rate(None, &[(1, 15.0), (4, 64.0)], 2, 80.0),
            (32.0, RateSource::Scaled { from: 4 })
        );
        // Nothing measured: the estimate.
        assert_eq!(
            planning_rate(None, &[], 2, 80.0),
            (80.0, RateSource::Estimated)
        );
    }

    #[test]
    fn a_rate_needs_a_millisecond_of_run() {
        let dir = tempfile::tempdir().unwrap();
        let write = |t: f64, r: f64| {
            std::fs::write(
                dir.path().join("summary.json"),
                format!(r#"{{"time_ms": {t}, "wall_seconds_per_ms": {r}}}"#),
            )
            .unwrap()
        };
        assert_eq!(measured_rate(dir.path()), None);
        write(0.0, 0.0);
        assert_eq!(measured_rate(dir.path()), None);
        write(0.5, 40.0);
        assert_eq!(measured_rate(dir.path()), None);
        write(191.1, 22.75);
        assert_eq!(measured_rate(dir.path()), Some(22.75));
    }
}

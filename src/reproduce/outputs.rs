//! The reproduction's results: each case's runs read back and classified,
//! assessed across levels, written as `results.json`, `tables.md` and
//! `report.html`.

use super::cases::PaperCase;
use super::verdict::{Assessment, LevelRun, assess};
use crate::diagnostics::classify::Verdict;
use crate::diagnostics::series::BodySeries;
use crate::io::run_data::{RunData, classify_run};
use crate::io::{IoError, atomic_write};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One case's result.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Case name.
    pub name: String,
    /// Figure group (its heading).
    pub group: String,
    /// What the paper says.
    pub paper: String,
    /// The runs found, by level.
    pub levels: Vec<LevelRun>,
    /// Run folders, by level (those found).
    pub dirs: Vec<PathBuf>,
    /// The first body's series, by level (read once, for the figures).
    #[serde(skip)]
    pub series: Vec<BodySeries>,
    /// Channel height (um) of the runs.
    #[serde(skip)]
    pub channel_height_um: f64,
    /// Convergence and verdict.
    pub assessment: Assessment,
    /// Wall time of all its runs (s).
    pub wall_s: f64,
}

fn level_run(divisor: u32, dt_ms: f64, dir: &Path) -> Option<(LevelRun, RunData)> {
    let (run, cl) = classify_run(dir).ok()?;
    let first = cl.into_iter().next()?;
    let end_ms = run.bodies.first().map(|b| b.end_ms()).unwrap_or(0.0);
    let wall_s = run
        .summary
        .get("wall_seconds")
        .and_then(|v| v.as_f64())
        .unwrap_or(0.0);
    Some((
        LevelRun {
            divisor,
            dt_ms,
            end_ms,
            wall_s,
            classification: first,
        },
        run,
    ))
}

/// Read and assess one case from its run folders `(divisor, dt_ms, dir)`.
pub fn collect_case(case: &PaperCase, levels: &[(u32, f64, PathBuf)]) -> CaseResult {
    let mut found = Vec::new();
    let mut dirs = Vec::new();
    let mut series = Vec::new();
    let mut channel_height_um = case.config.channel.height_um;
    for (d, dt, dir) in levels {
        // A run with a classification has a first body.
        if let Some((lr, run)) = level_run(*d, *dt, dir) {
            channel_height_um = run.channel_height_um();
            let Some(body) = run.bodies.into_iter().next() else {
                continue;
            };
            found.push(lr);
            dirs.push(dir.clone());
            series.push(body);
        }
    }
    let assessment = assess(case, &found);
    CaseResult {
        name: case.name.clone(),
        group: case.group.title().to_string(),
        paper: case.paper.to_string(),
        wall_s: found.iter().map(|l| l.wall_s).sum(),
        levels: found,
        dirs,
        series,
        channel_height_um,
        assessment,
    }
}

/// The level the verdict is judged from: the dt run, or the next-to-finest
/// where the two finest agree and dt does not ([`Assessment::judged_from`]).
pub fn judged_level(r: &CaseResult) -> Option<&LevelRun> {
    r.levels
        .iter()
        .find(|l| l.divisor == r.assessment.judged_from)
        .or(r.levels.first())
}

/// What the judged level measured, with its step where it is not dt (and
/// why: the dt run is too coarse, or missing).
pub fn measured(r: &CaseResult) -> String {
    let coarsest = r.levels.first().map_or(1, |l| l.divisor);
    match judged_level(r) {
        Some(l) if l.divisor > coarsest => format!(
            "at dt/{} (dt too coarse): {}",
            l.divisor, l.classification.description
        ),
        Some(l) if l.divisor > 1 => {
            format!("at dt/{}: {}", l.divisor, l.classification.description)
        }
        Some(l) => l.classification.description.clone(),
        None => "not run".into(),
    }
}

/// The numbers worth a table cell, from the judged level's run.
pub fn key_numbers(r: &CaseResult) -> Vec<(String, String)> {
    let Some(first) = judged_level(r) else {
        return vec![];
    };
    let m = &first.classification.metrics;
    let keys = [
        ("height_mean_um", "height (um)", 3),
        ("angle_mean_deg", "inclination (deg)", 1),
        ("decay_factor", "decay factor / half-cycle", 4),
        ("period_ms", "period (ms)", 2),
        ("turns_last_10ms", "membrane turns / 10 ms", 2),
        ("asymmetry", "asymmetry", 3),
        (
            "height_growth_rate_per_ms",
            "height envelope growth (1/ms)",
            4,
        ),
        ("breakaway_ms", "breakaway (ms)", 1),
        ("equilibrium_height_um", "equilibrium height (um)", 3),
        (
            "tumble_rate_early_turns_per_ms",
            "tumbling, first (turns/ms)",
            3,
        ),
        ("tumble_rate_turns_per_ms", "tumbling, end (turns/ms)", 3),
        ("settled_angle_deg", "settled angle (deg)", 2),
    ];
    let mut v: Vec<(String, String)> = keys
        .iter()
        .filter_map(|(k, label, p)| {
            m.get(*k)
                .map(|x| (label.to_string(), format!("{x:.*}", *p)))
        })
        .collect();
    v.push(("simulated (ms)".into(), format!("{:.0}", first.end_ms)));
    v
}

/// The verdicts counted among the cases with runs, and the cases without
/// any: "13 agree, 3 partly, 0 disagree, 4 not converged, 7 not run".
pub fn verdict_counts(results: &[CaseResult]) -> String {
    let count = |v: Verdict| results.iter().filter(|r| r.assessment.verdict == v).count();
    let mut s = format!(
        "{} agree, {} partly, {} disagree, {} not converged",
        count(Verdict::Agrees),
        count(Verdict::Partly),
        count(Verdict::Disagrees),
        count(Verdict::NotConverged)
    );
    let not_run = count(Verdict::NotRun);
    if not_run > 0 {
        s.push_str(&format!(", {not_run} not run"));
    }
    s
}

/// The Markdown tables (one per group): what the README's section 3 shows.
pub fn markdown(results: &[CaseResult], wall_s: f64) -> String {
    let mut s = String::new();
    let mut group = "";
    for r in results {
        if r.group != group {
            group = &r.group;
            s.push_str(&format!(
                "\n### {group}\n\n| case | paper | measured (dt unless said) | numbers | convergence | verdict |\n|---|---|---|---|---|---|\n"
            ));
        }
        let outcome = measured(r);
        let nums: Vec<String> = key_numbers(r)
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | **{}** |\n",
            r.name,
            r.paper,
            outcome.replace('|', "/"),
            nums.join("; "),
            r.assessment.convergence.replace('|', "/"),
            r.assessment.verdict.label()
        ));
    }
    s.push_str(&format!(
        "\nVerdicts: {}; wall time of all reproduce calls on this folder {:.0} s.\n",
        verdict_counts(results),
        wall_s
    ));
    s
}

/// Write `results.json` and `tables.md` into `out`; returns the paths.
pub fn write_outputs(
    out: &Path,
    results: &[CaseResult],
    wall_s: f64,
    command: &str,
) -> Result<Vec<PathBuf>, IoError> {
    #[derive(Serialize)]
    struct All<'a> {
        command: &'a str,
        wall_seconds: f64,
        cases: &'a [CaseResult],
    }
    let json = out.join("results.json");
    crate::io::write_json(
        &json,
        &All {
            command,
            wall_seconds: wall_s,
            cases: results,
        },
    )?;
    let md = out.join("tables.md");
    atomic_write(&md, markdown(results, wall_s).as_bytes())?;
    Ok(vec![json, md])
}

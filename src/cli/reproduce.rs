//! `rbcflow reproduce`: the paper's section-3 cases at one to three
//! time-step levels, N runs at a time, each resumable; then the
//! classification, convergence, verdicts and the report.
//!
//! Layout of `--out DIR` (default `reproduction/`):
//! `inputs/<case>-dt<d>.toml` (each run's config), `runs/<case>/dt<d>/`
//! (the run folders), `logs/<case>-dt<d>.log`, `results.json`,
//! `tables.md`, `report.html`, `figures/`.

use super::CliError;
use super::jobs::{Job, JobResult, run_jobs};
use super::wall_log::{self, WallLog};
use crate::config::Config;
use crate::diagnostics::classify::Outcome;
use crate::io::atomic_write;
use crate::io::checkpoint::{CHECKPOINT_FILE, PREVIOUS_FILE};
use crate::reproduce::cases::{BREAKAWAY_CHUNK_MS, PaperCase, WideDrive, paper_cases};
use crate::reproduce::outputs::{CaseResult, collect_case, write_outputs};
use crate::simulation::Simulation;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// What `rbcflow reproduce` was asked to do.
#[derive(Debug, Clone)]
pub struct ReproduceRequest {
    /// Output folder.
    pub out: PathBuf,
    /// Runs at a time.
    pub jobs: usize,
    /// Case-name patterns (`*` wildcard; a plain word matches as a part).
    pub only: Vec<String>,
    /// 1: dt; 2: also dt/2; 3: also dt/4.
    pub levels: u32,
    /// The scaled-down pipeline (4.8 cells/um, 0.5 ms).
    pub quick: bool,
    /// How the 20 um channel is driven.
    pub wide_drive: Vec<WideDrive>,
    /// List the runs and their cost, run nothing.
    pub dry_run: bool,
    /// Make the report from what is there, run nothing.
    pub report_only: bool,
}

/// One run of the plan: a case at a level.
#[derive(Debug, Clone)]
pub(super) struct PlannedRun {
    /// Index into the case list.
    pub case: usize,
    /// dt divisor (1, 2, 4).
    pub divisor: u32,
    /// Time step (ms).
    pub dt_ms: f64,
    /// Run folder.
    pub dir: PathBuf,
    /// Its config file.
    pub input: PathBuf,
    /// Estimated wall time to `run_ms` on one thread (s).
    pub estimate_s: f64,
}

/// `*`-glob match; a pattern without `*` matches any name containing it.
fn matches(pattern: &str, name: &str) -> bool {
    if !pattern.contains('*') {
        return name.contains(pattern);
    }
    let parts: Vec<&str> = pattern.split('*').collect();
    let mut rest = name;
    for (i, p) in parts.iter().enumerate() {
        if i == 0 {
            let Some(r) = rest.strip_prefix(p) else {
                return false;
            };
            rest = r;
        } else if i == parts.len() - 1 {
            return rest.ends_with(p);
        } else {
            let Some(k) = rest.find(p) else { return false };
            rest = &rest[k + p.len()..];
        }
    }
    rest.is_empty()
}

/// The cases to run: the paper's, filtered, scaled down for `--quick`.
pub(super) fn select_cases(req: &ReproduceRequest) -> Result<Vec<PaperCase>> {
    let mut cases = paper_cases(&req.wide_drive);
    if !req.only.is_empty() {
        cases.retain(|c| req.only.iter().any(|p| matches(p, &c.name)));
        if cases.is_empty() {
            return Err(CliError::Input(format!(
                "`--only` {}: no case matches (see `rbcflow presets` for the names)",
                req.only.join(",")
            ))
            .into());
        }
    }
    if req.quick {
        for c in &mut cases {
            // Three quarters of the paper's resolution (the off-centre
            // particle needs 2h of clearance at its start) and 0.5 ms:
            // every stage of the pipeline, none of the physics' time
            // scales (the outcomes are "unsettled" and the like). The
            // particles' 0.5 ms (1 ms until session 13) is 900 steps at
            // the constraint's 0.2 h/u_max; their 16 runs took about half
            // of the CI's quick reproduction at 1 ms.
            c.config.channel.cells_per_um = 4.8;
            c.run_ms = 0.5;
            c.max_ms = 0.5;
            c.config.output.shapes_every_ms = Some(0.25);
        }
    }
    Ok(cases)
}

fn run_dir(out: &Path, case: &PaperCase, divisor: u32) -> PathBuf {
    out.join("runs")
        .join(&case.name)
        .join(format!("dt{divisor}"))
}

/// Resolve dt of each case (building it once) and lay out the runs.
pub(super) fn plan(req: &ReproduceRequest, cases: &[PaperCase]) -> Result<Vec<PlannedRun>> {
    let divisors: Vec<u32> = (0..req.levels).map(|l| 1u32 << l).collect();
    let mut runs = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let (dt_ms, wall) = case_step(c)?;
        runs.extend(divisors.iter().map(|&d| planned(req, c, k, d, dt_ms, wall)));
    }
    Ok(runs)
}

/// A case's dt (ms) and estimated wall time to `run_ms` (s), by building it.
fn case_step(c: &PaperCase) -> Result<(f64, f64)> {
    let mut cfg = c.config.clone();
    cfg.time.end_ms = c.run_ms;
    let sim = Simulation::new(cfg).with_context(|| format!("case {}", c.name))?;
    Ok((crate::config::s_to_ms(sim.dt()), sim.estimate().1))
}

/// The run of case `c` (index `k`) at dt / `divisor`, from its dt (ms) and wall estimate (s).
fn planned(
    req: &ReproduceRequest,
    c: &PaperCase,
    k: usize,
    divisor: u32,
    dt_ms: f64,
    wall: f64,
) -> PlannedRun {
    PlannedRun {
        case: k,
        divisor,
        dt_ms: dt_ms / divisor as f64,
        dir: run_dir(&req.out, c, divisor),
        input: req
            .out
            .join("inputs")
            .join(format!("{}-dt{divisor}.toml", c.name)),
        estimate_s: wall * divisor as f64,
    }
}

/// The cases and runs the report covers: the selected cases at the levels
/// asked, every paper case (either 20 um drive) that has a run folder with
/// a history in `out` at any level (1, 2, 4), each with the levels it has,
/// and every other case of the asked drives without runs ("not run"): a
/// call with `--only`, fewer `--levels` or one `--wide-drive` writes the
/// same report as one without. Only cases outside the plan that have runs
/// are built (for their dt); the not-run ones need no build.
fn report_plan(
    req: &ReproduceRequest,
    cases: Vec<PaperCase>,
    runs: Vec<PlannedRun>,
) -> Result<(Vec<PaperCase>, Vec<PlannedRun>)> {
    let mut asked = req.clone();
    asked.only.clear();
    let listed: Vec<String> = select_cases(&asked)?.into_iter().map(|c| c.name).collect();
    let mut all = asked;
    all.wide_drive = vec![WideDrive::SameMaxVelocity, WideDrive::SamePressureGradient];
    let mut out_cases = Vec::new();
    let mut out_runs = Vec::new();
    for c in select_cases(&all)? {
        let mine: Vec<&PlannedRun> = runs
            .iter()
            .filter(|r| cases[r.case].name == c.name)
            .collect();
        let found: Vec<u32> = [1u32, 2, 4]
            .into_iter()
            .filter(|&d| mine.iter().all(|r| r.divisor != d))
            .filter(|&d| run_dir(&req.out, &c, d).join("history.csv").exists())
            .collect();
        if mine.is_empty() && found.is_empty() {
            if listed.contains(&c.name) {
                out_cases.push(c);
            }
            continue;
        }
        let (dt_ms, wall) = match mine.first() {
            Some(r) => (r.dt_ms * r.divisor as f64, r.estimate_s / r.divisor as f64),
            None => case_step(&c)?,
        };
        let idx = out_cases.len();
        let mut level: Vec<PlannedRun> = mine
            .iter()
            .map(|r| planned(req, &c, idx, r.divisor, dt_ms, wall))
            .chain(found.iter().map(|&d| planned(req, &c, idx, d, dt_ms, wall)))
            .collect();
        level.sort_by_key(|r| r.divisor);
        out_runs.extend(level);
        out_cases.push(c);
    }
    Ok((out_cases, out_runs))
}

/// Where a run folder stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum RunState {
    /// Nothing usable: start it.
    Fresh,
    /// Reached `reached_ms` (completed or not); `checkpoint`: it can be
    /// resumed and extended (a finished run kept without its checkpoint,
    /// as committed under `docs/reproduction`, counts as done but is rerun
    /// from the start if its case's target rises).
    Resumable {
        reached_ms: f64,
        completed: bool,
        checkpoint: bool,
    },
    /// The run diverged: its outputs are the result (rerunning repeats it).
    Diverged,
}

pub(super) fn run_state(dir: &Path) -> RunState {
    let checkpoint = dir.join(CHECKPOINT_FILE).exists() || dir.join(PREVIOUS_FILE).exists();
    let summary: serde_json::Value = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    let status = summary.get("status").and_then(|v| v.as_str());
    // Without a checkpoint only a finished run's outputs are worth keeping.
    if !checkpoint && !matches!(status, Some("completed" | "diverged")) {
        return RunState::Fresh;
    }
    if status == Some("diverged") {
        return RunState::Diverged;
    }
    RunState::Resumable {
        reached_ms: summary
            .get("time_ms")
            .and_then(|v| v.as_f64())
            .unwrap_or(0.0),
        completed: status == Some("completed"),
        checkpoint,
    }
}

/// The job that brings `r` to `end_ms`, or `None` when it is there.
fn job_for(
    req: &ReproduceRequest,
    cases: &[PaperCase],
    runs: &[PlannedRun],
    id: usize,
    end_ms: f64,
) -> Result<Option<Job>> {
    let r = &runs[id];
    let c = &cases[r.case];
    let log = req
        .out
        .join("logs")
        .join(format!("{}-dt{}.log", c.name, r.divisor));
    let end = format!("time.end_ms={end_ms}");
    let state = run_state(&r.dir);
    let done = match state {
        RunState::Diverged => true,
        RunState::Resumable {
            reached_ms,
            completed,
            ..
        } => completed && reached_ms >= end_ms * (1.0 - 1e-9),
        RunState::Fresh => false,
    };
    if done {
        return Ok(None);
    }
    let args: Vec<String> = match state {
        RunState::Resumable {
            checkpoint: true, ..
        } => [
            "run",
            "--resume",
            &r.dir.to_string_lossy(),
            "--threads",
            "1",
            "--set",
            &end,
        ]
        .map(String::from)
        .to_vec(),
        // Fresh, or a finished run kept without its checkpoint whose case
        // now needs it longer: from the start.
        _ => {
            let mut cfg: Config = c.config.clone();
            cfg.time.dt_ms = Some(r.dt_ms);
            cfg.time.end_ms = end_ms;
            atomic_write(&r.input, cfg.to_toml().as_bytes())?;
            std::fs::create_dir_all(&r.dir)?;
            [
                "run",
                &r.input.to_string_lossy(),
                "--out",
                &r.dir.to_string_lossy(),
                "--threads",
                "1",
                "--force",
            ]
            .map(String::from)
            .to_vec()
        }
    };
    Ok(Some(Job { id, args, log }))
}

/// The end a case must reach: its `run_ms`, or `max_ms` once its dt run
/// has finished unsettled (neither settled nor a recognised oscillation);
/// for a case with a breakaway margin, its dt run's breakaway plus the
/// margin (within `run_ms`..`max_ms`), or [`BREAKAWAY_CHUNK_MS`] past where
/// the run stands while it has not broken away (finished or interrupted);
/// for a case with a settle chunk, that much past where its finished dt
/// run stands while it is not settled (within `max_ms`); an interrupted
/// run of another case goes on to the end it was started for.
pub(super) fn target_of(cases: &[PaperCase], runs: &[PlannedRun], k: usize) -> f64 {
    let c = &cases[k];
    let Some(r) = runs.iter().find(|r| r.case == k && r.divisor == 1) else {
        return c.run_ms;
    };
    let RunState::Resumable {
        reached_ms,
        completed,
        ..
    } = run_state(&r.dir)
    else {
        return c.run_ms;
    };
    let classified = || {
        crate::io::run_data::classify_run(&r.dir)
            .ok()
            .and_then(|(_, cl)| cl.into_iter().next())
    };
    if let Some(margin) = c.breakaway_margin_ms {
        let breakaway = classified().and_then(|x| x.metrics.get("breakaway_ms").copied());
        let end = match breakaway {
            Some(b) => b + margin,
            None => reached_ms + BREAKAWAY_CHUNK_MS,
        };
        return end.clamp(c.run_ms, c.max_ms).max(reached_ms.min(c.max_ms));
    }
    if !completed {
        // Interrupted: on to the end it was started for (at least run_ms).
        return planned_end(&r.dir).unwrap_or(c.run_ms).max(c.run_ms);
    }
    let short = reached_ms < c.max_ms * (1.0 - 1e-9);
    if let Some(chunk) = c.settle_chunk_ms {
        // On by a chunk at a time until its classification says settled.
        let settled = classified().map(|x| x.settled).unwrap_or(false);
        return if short && !settled {
            (reached_ms + chunk).min(c.max_ms)
        } else {
            reached_ms.max(c.run_ms)
        };
    }
    let unsettled = || {
        classified()
            .map(|x| x.outcome == Outcome::Unsettled)
            .unwrap_or(false)
    };
    if short && unsettled() {
        c.max_ms
    } else {
        reached_ms.max(c.run_ms)
    }
}

/// Simulated time (ms) of the last row of the run's `history.csv`, if any.
pub(super) fn history_end_ms(dir: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join("history.csv")).ok()?;
    let last = text.lines().rev().find(|l| !l.trim().is_empty())?;
    last.split(',').next()?.trim().parse().ok()
}

/// `time.end_ms` of the run in `dir` (its resolved `config.toml`), if readable.
fn planned_end(dir: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join("config.toml")).ok()?;
    Config::from_toml_with_overrides(&text, &[])
        .ok()
        .map(|c| c.time.end_ms)
}

/// Run the request; returns the exit code.
pub fn reproduce(req: ReproduceRequest) -> Result<i32> {
    if !(1..=3).contains(&req.levels) {
        return Err(
            CliError::Input(format!("`--levels` = {}: allowed 1, 2 or 3", req.levels)).into(),
        );
    }
    if !(1..=256).contains(&req.jobs) {
        return Err(
            CliError::Input(format!("`--jobs` = {}: allowed range [1, 256]", req.jobs)).into(),
        );
    }
    let cases = select_cases(&req)?;
    let runs = plan(&req, &cases)?;
    if req.dry_run {
        super::reproduce_dry::dry_run(&cases, &runs, req.jobs);
        return Ok(0);
    }
    for d in ["inputs", "logs", "runs", "figures"] {
        std::fs::create_dir_all(req.out.join(d))
            .with_context(|| format!("cannot create {}", req.out.display()))?;
    }
    let mut code = None;
    let mut failed: Vec<String> = Vec::new();
    if !req.report_only {
        // This call's wall time, kept a minute at a time (`wall_log`).
        let this_call = WallLog::begin(&req.out)
            .with_context(|| format!("cannot write {}", req.out.join("wall").display()))?;
        // One target per case (its dt run is read once, not once per level).
        let targets: Vec<f64> = (0..cases.len())
            .map(|k| target_of(&cases, &runs, k))
            .collect();
        let mut jobs = Vec::new();
        for (i, r) in runs.iter().enumerate() {
            if let Some(j) = job_for(&req, &cases, &runs, i, targets[r.case])? {
                jobs.push(j);
            }
        }
        log!(
            "reproduce: {} cases, {} runs, {} to do, {} at a time",
            cases.len(),
            runs.len(),
            jobs.len(),
            req.jobs
        );
        let label = |i: usize| format!("{} dt/{}", cases[runs[i].case].name, runs[i].divisor);
        let (results, interrupted) = run_jobs(
            jobs,
            req.jobs,
            |j| log!("  start {}", label(j.id)),
            |res: &JobResult| {
                log!(
                    "  done  {} (exit {}, {:.0} s)",
                    label(res.job.id),
                    res.code,
                    res.wall_s
                );
                if res.code != 0 {
                    return Ok(vec![]);
                }
                // A finished run may raise its case's target (dt run
                // unsettled) or have been started before the target rose:
                // bring every finished run of the case to the target.
                let k = runs[res.job.id].case;
                let t = target_of(&cases, &runs, k);
                let mut more = Vec::new();
                for (i, r) in runs.iter().enumerate() {
                    if r.case == k
                        && matches!(
                            run_state(&r.dir),
                            RunState::Resumable {
                                completed: true,
                                ..
                            }
                        )
                    {
                        more.extend(job_for(&req, &cases, &runs, i, t)?);
                    }
                }
                Ok(more)
            },
        )?;
        code = interrupted;
        failed = results
            .iter()
            .filter(|r| r.code != 0)
            .map(|r| format!("{} (exit {})", label(r.job.id), r.code))
            .collect();
        this_call.finish();
    }
    // The report covers every case with runs in OUT, not only this call's
    // selection: a `--only` run into a full reproduction must not drop the
    // other cases from results.json, tables.md and report.html.
    let (cases, runs) = report_plan(&req, cases, runs)?;
    let results: Vec<CaseResult> = cases
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let levels: Vec<(u32, f64, PathBuf)> = runs
                .iter()
                .filter(|r| r.case == k)
                .map(|r| (r.divisor, r.dt_ms, r.dir.clone()))
                .collect();
            collect_case(c, &levels)
        })
        .collect();
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let total_wall = if req.report_only {
        wall_log::total(&req.out)
    } else {
        wall_log::record_total(&req.out)
    };
    let mut written = write_outputs(&req.out, &results, total_wall, &command)?;
    written.extend(crate::reproduce::report::write(
        &req.out, &cases, &results, total_wall, &command,
    )?);
    for p in written {
        log!("  wrote {}", p.display());
    }
    if let Some(c) = code {
        log!("reproduce: interrupted; rerun the same command to finish (finished runs are kept)");
        return Ok(c);
    }
    if !failed.is_empty() {
        log!(
            "reproduce: {} run(s) did not finish: {}",
            failed.len(),
            failed.join(", ")
        );
        return Ok(1);
    }
    Ok(0)
}

#[cfg(test)]
#[path = "reproduce_tests.rs"]
mod tests;

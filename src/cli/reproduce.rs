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
use crate::config::Config;
use crate::diagnostics::classify::Outcome;
use crate::io::atomic_write;
use crate::io::checkpoint::{CHECKPOINT_FILE, PREVIOUS_FILE};
use crate::reproduce::cases::{BREAKAWAY_CHUNK_MS, PaperCase, WideDrive, paper_cases};
use crate::reproduce::outputs::{CaseResult, collect_case, write_outputs};
use crate::simulation::Simulation;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    let mut runs = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let mut cfg = c.config.clone();
        cfg.time.end_ms = c.run_ms;
        let sim = Simulation::new(cfg).with_context(|| format!("case {}", c.name))?;
        let dt_ms = crate::config::s_to_ms(sim.dt());
        let (_, wall) = sim.estimate();
        for level in 0..req.levels {
            let divisor = 1u32 << level;
            runs.push(PlannedRun {
                case: k,
                divisor,
                dt_ms: dt_ms / divisor as f64,
                dir: run_dir(&req.out, c, divisor),
                input: req
                    .out
                    .join("inputs")
                    .join(format!("{}-dt{divisor}.toml", c.name)),
                estimate_s: wall * divisor as f64,
            });
        }
    }
    Ok(runs)
}

/// The cases and runs the report covers: with `--only`, every paper case
/// that has a run folder with a history in `out` at any level (1, 2, 4),
/// each with the levels it has, besides the selected ones at the levels
/// asked; without it, the plan itself.
fn report_plan(
    req: &ReproduceRequest,
    cases: Vec<PaperCase>,
    runs: Vec<PlannedRun>,
) -> Result<(Vec<PaperCase>, Vec<PlannedRun>)> {
    if req.only.is_empty() {
        return Ok((cases, runs));
    }
    let mut all = req.clone();
    all.only.clear();
    all.levels = 3;
    let all_cases = select_cases(&all)?;
    let all_runs = plan(&all, &all_cases)?;
    let selected = |name: &str| cases.iter().any(|c| c.name == name);
    let asked = |name: &str, divisor: u32| {
        runs.iter()
            .any(|r| r.divisor == divisor && cases[r.case].name == name)
    };
    let mut out_cases = Vec::new();
    let mut out_runs = Vec::new();
    for (k, c) in all_cases.into_iter().enumerate() {
        let keep: Vec<PlannedRun> = all_runs
            .iter()
            .filter(|r| r.case == k)
            .filter(|r| asked(&c.name, r.divisor) || r.dir.join("history.csv").exists())
            .cloned()
            .collect();
        if keep.is_empty() && !selected(&c.name) {
            continue;
        }
        let idx = out_cases.len();
        out_runs.extend(keep.into_iter().map(|mut r| {
            r.case = idx;
            r
        }));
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
/// an interrupted run of another case goes on to the end it was started for.
fn target_of(cases: &[PaperCase], runs: &[PlannedRun], k: usize) -> f64 {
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
    let unsettled = || {
        classified()
            .map(|x| x.outcome == Outcome::Unsettled)
            .unwrap_or(false)
    };
    if reached_ms < c.max_ms * (1.0 - 1e-9) && unsettled() {
        c.max_ms
    } else {
        reached_ms.max(c.run_ms)
    }
}

/// `time.end_ms` of the run in `dir` (its resolved `config.toml`), if readable.
fn planned_end(dir: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join("config.toml")).ok()?;
    Config::from_toml_with_overrides(&text, &[])
        .ok()
        .map(|c| c.time.end_ms)
}

/// The wall time of all `reproduce` calls on `out` (kept in
/// `out/wall_seconds.txt`), this one's `wall` added, unless it only
/// reported.
fn accumulate_wall(out: &Path, wall: f64) -> f64 {
    let path = out.join("wall_seconds.txt");
    let before: f64 = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or(0.0);
    let total = before + wall;
    let _ = atomic_write(&path, format!("{total:.1}\n").as_bytes());
    total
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
        let mut total = 0.0;
        for r in &runs {
            let c = &cases[r.case];
            total += r.estimate_s;
            outln!(
                "{:44} dt/{} = {:.4e} ms  to {} ms (up to {} ms)  about {}",
                c.name,
                r.divisor,
                r.dt_ms,
                c.run_ms,
                c.max_ms,
                humantime::format_duration(std::time::Duration::from_secs(
                    r.estimate_s.round() as u64
                ))
            );
        }
        outln!(
            "{} runs; about {} on one thread, {} with --jobs {}",
            runs.len(),
            humantime::format_duration(std::time::Duration::from_secs(total.round() as u64)),
            humantime::format_duration(std::time::Duration::from_secs(
                (total / req.jobs as f64).round() as u64
            )),
            req.jobs
        );
        return Ok(0);
    }
    for d in ["inputs", "logs", "runs", "figures"] {
        std::fs::create_dir_all(req.out.join(d))
            .with_context(|| format!("cannot create {}", req.out.display()))?;
    }
    let started = Instant::now();
    let mut code = None;
    let mut failed: Vec<String> = Vec::new();
    if !req.report_only {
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
    }
    let wall = started.elapsed().as_secs_f64();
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
    let total_wall = accumulate_wall(&req.out, if req.report_only { 0.0 } else { wall });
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
mod tests {
    use super::{RunState, matches, run_state};
    use crate::io::checkpoint::CHECKPOINT_FILE;

    /// A finished run kept without its checkpoint (as committed) is done,
    /// not rerun; an unfinished one without a checkpoint starts afresh.
    #[test]
    fn a_finished_run_without_its_checkpoint_counts_as_done() {
        let dir = std::env::temp_dir().join(format!("rbcflow-run-state-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let summary = |status: &str| {
            let text = format!("{{\"status\": \"{status}\", \"time_ms\": 50.0}}");
            std::fs::write(dir.join("summary.json"), text).unwrap();
        };
        assert_eq!(run_state(&dir), RunState::Fresh);
        summary("completed");
        assert_eq!(
            run_state(&dir),
            RunState::Resumable {
                reached_ms: 50.0,
                completed: true,
                checkpoint: false
            }
        );
        summary("running");
        assert_eq!(run_state(&dir), RunState::Fresh);
        summary("diverged");
        assert_eq!(run_state(&dir), RunState::Diverged);
        summary("running");
        std::fs::write(dir.join(CHECKPOINT_FILE), b"x").unwrap();
        assert_eq!(
            run_state(&dir),
            RunState::Resumable {
                reached_ms: 50.0,
                completed: false,
                checkpoint: true
            }
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The paper case `name` alone, its dt run planned in a fresh folder.
    fn one_case(
        name: &str,
    ) -> (
        Vec<crate::reproduce::cases::PaperCase>,
        Vec<super::PlannedRun>,
        std::path::PathBuf,
    ) {
        use crate::reproduce::cases::{WideDrive, paper_cases};
        let dir = std::env::temp_dir().join(format!("rbcflow-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cases: Vec<_> = paper_cases(&[WideDrive::SameMaxVelocity])
            .into_iter()
            .filter(|c| c.name == name)
            .collect();
        let runs = vec![super::PlannedRun {
            case: 0,
            divisor: 1,
            dt_ms: 4e-4,
            dir: dir.clone(),
            input: dir.join("input.toml"),
            estimate_s: 0.0,
        }];
        (cases, runs, dir)
    }

    /// A centreline particle case runs to its dt run's breakaway plus
    /// 200 ms: first to 400 ms; a finished run still crossing the
    /// centreline is extended 250 ms past where it stands; one that left it
    /// at 299 ms (the first sample beyond 0.5 um after its last crossing)
    /// to 499 ms, and at or past that it is done; never past 1500 ms; an
    /// interrupted run by the same rules from where it stands.
    #[test]
    fn a_centreline_particle_runs_to_its_breakaway_plus_the_margin() {
        use super::target_of;
        use std::fmt::Write;
        let (cases, runs, dir) = one_case("particle-center-elliptic");
        assert_eq!(target_of(&cases, &runs, 0), 400.0);
        // A history to `end` ms every 0.1 ms: an oscillation of 0.3 um and
        // period 5.2 ms; when `leaves`, at 3.5 um from 299 ms (crossing the
        // centreline from 5.04 um there).
        let write_status = |end: f64, leaves: bool, status: &str| {
            let mut h = String::from("time_ms,body,x_um,y_um,angle_deg\n");
            for i in 0..=(end * 10.0).round() as usize {
                let t = i as f64 * 0.1;
                let y = if leaves && t >= 299.0 {
                    3.5
                } else {
                    5.0 + 0.3 * (2.0 * std::f64::consts::PI * t / 5.2).sin()
                };
                writeln!(h, "{t},particle0,{t},{y},45.0").unwrap();
            }
            std::fs::write(dir.join("history.csv"), h).unwrap();
            let summary = format!("{{\"status\": \"{status}\", \"time_ms\": {end}}}");
            std::fs::write(dir.join("summary.json"), summary).unwrap();
        };
        let write = |end: f64, leaves: bool| write_status(end, leaves, "completed");
        write(400.0, false);
        assert_eq!(target_of(&cases, &runs, 0), 650.0);
        write(1400.0, false);
        assert_eq!(target_of(&cases, &runs, 0), 1500.0);
        write(400.0, true);
        let t = target_of(&cases, &runs, 0);
        assert!((t - 499.0).abs() < 1e-9, "{t}");
        write(520.0, true);
        assert_eq!(target_of(&cases, &runs, 0), 520.0);
        // Interrupted (with its checkpoint): the same rules from where it stands.
        std::fs::write(dir.join(CHECKPOINT_FILE), b"x").unwrap();
        write_status(450.0, false, "running");
        assert_eq!(target_of(&cases, &runs, 0), 700.0);
        write_status(430.0, true, "running");
        let t = target_of(&cases, &runs, 0);
        assert!((t - 499.0).abs() < 1e-9, "{t}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// An interrupted run of a case without a breakaway rule goes on to the
    /// end it was started for (its `config.toml`), not back to `run_ms`
    /// (which may lie behind it: resuming there would be refused).
    #[test]
    fn an_interrupted_run_goes_on_to_its_planned_end() {
        use super::target_of;
        let (cases, runs, dir) = one_case("rbc-center-s0.481-kb0.1");
        let run_ms = cases[0].run_ms;
        std::fs::write(dir.join(CHECKPOINT_FILE), b"x").unwrap();
        let summary = format!(
            "{{\"status\": \"running\", \"time_ms\": {}}}",
            run_ms + 20.0
        );
        std::fs::write(dir.join("summary.json"), summary).unwrap();
        assert_eq!(target_of(&cases, &runs, 0), run_ms);
        let mut planned = cases[0].config.clone();
        planned.time.end_ms = run_ms + 50.0;
        std::fs::write(dir.join("config.toml"), planned.to_toml()).unwrap();
        assert_eq!(target_of(&cases, &runs, 0), run_ms + 50.0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn patterns_match_parts_and_globs() {
        assert!(matches("kb100", "rbc-center-s0.481-kb100"));
        assert!(matches("rbc-*-kb10", "rbc-offcenter-s0.9-kb10"));
        assert!(!matches("rbc-*-kb10", "rbc-offcenter-s0.9-kb100"));
        assert!(matches("particle-*", "particle-wide-elliptic"));
        assert!(!matches("particle-*", "rbc-wide-s0.9-kb100"));
    }
}

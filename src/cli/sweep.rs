//! `rbcflow sweep SPEC.toml`: run a parameter sweep's points (child
//! processes of this binary, `--jobs` at once), list them (`--dry-run`),
//! run one in this process (`--task ID`, for a Slurm array), write the
//! array job (`--slurm`), or tabulate the results (`--collect`). The
//! mechanics are [`crate::sweep`]'s; every point's state is read from its
//! folder, so that running the sweep again finishes only what is missing.

use super::CliError;
use super::jobs::{Job, run_jobs};
use super::run::{RunRequest, run as run_one};
use crate::io::{OutputDir, atomic_write, ensure_dir, write_json};
use crate::sweep::{
    Layout, Point, PointState, PointsFile, SweepError, SweepSpec, check_points, hms, point_state,
};
use anyhow::Result;
use std::path::PathBuf;

/// `rbcflow sweep`'s arguments.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// The sweep spec (TOML: `[sweep]` and `[axes]`, see the README).
    pub spec: PathBuf,
    /// Output folder (default ./sweeps/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Points run at once (child processes, one thread each).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// List the points with their cost estimates (steps, wall time on one
    /// thread, planned memory), run nothing.
    #[arg(long, conflicts_with_all = ["task", "collect", "slurm"])]
    pub dry_run: bool,
    /// Run point ID (0-based, as `--dry-run` lists them) in this process.
    #[arg(long, value_name = "ID", conflicts_with_all = ["collect", "slurm"])]
    pub task: Option<usize>,
    /// Tabulate the points' outcomes: OUT/table.csv, table.json, map.html.
    #[arg(long, conflicts_with = "slurm")]
    pub collect: bool,
    /// Write OUT/sweep.sbatch, a Slurm array job of the points.
    #[arg(long)]
    pub slurm: bool,
    /// Slurm partition.
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// Slurm account.
    #[arg(long, requires = "slurm")]
    pub account: Option<String>,
    /// Time limit of each array task, HH:MM:SS (default: from the costliest
    /// point's estimate, with a margin).
    #[arg(long, value_name = "HH:MM:SS", requires = "slurm")]
    pub time_per_run: Option<String>,
    /// Most array tasks running at once (`--array=0-N%M`).
    #[arg(long, requires = "slurm")]
    pub max_concurrent: Option<usize>,
    /// Submit the script with `sbatch` and print the job id.
    #[arg(long, requires = "slurm")]
    pub submit: bool,
}

/// Bad input (exit 2) for a spec error, else a failure.
pub(super) fn sweep_err(e: SweepError) -> anyhow::Error {
    if e.is_input() {
        CliError::Input(e.to_string()).into()
    } else {
        e.into()
    }
}

/// Run the sweep command; returns the exit code.
pub fn sweep(args: SweepArgs, command_line: Vec<String>) -> Result<i32> {
    let spec = SweepSpec::read(&args.spec).map_err(sweep_err)?;
    let points = spec.points().map_err(sweep_err)?;
    let base = spec.base_text().map_err(sweep_err)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("sweeps").join(&spec.name));
    let layout = Layout::new(&out);
    if args.collect {
        return super::sweep_out::collect(&spec, &points, &layout);
    }
    if args.dry_run {
        return dry_run(&spec, &base, &points);
    }
    if args.slurm {
        return super::sweep_out::slurm(&args, &spec, &base, &points, &layout);
    }
    if let Some(id) = args.task {
        PointsFile::of(&spec, &points)
            .write_checked(&layout)
            .map_err(sweep_err)?;
        return task(&spec, &base, &points, &layout, id, command_line);
    }
    local(&spec, &base, &points, &layout, args.jobs)
}

/// `--dry-run`: every point checked and listed with its estimate.
fn dry_run(spec: &SweepSpec, base: &str, points: &[Point]) -> Result<i32> {
    let (mut steps, mut wall, mut most) = (0.0, 0.0, 0.0f64);
    let all: Vec<&Point> = points.iter().collect();
    let costs = check_points(spec, base, &all).map_err(sweep_err)?;
    for (p, cost) in points.iter().zip(costs) {
        outln!(
            "{:>5}  {}  [{}]  {:.0} steps  ~{}  ~{:.0} MB",
            p.index,
            p.name,
            p.overrides().join(" "),
            cost.steps,
            hms(cost.wall_seconds),
            cost.bytes / 1e6
        );
        steps += cost.steps;
        wall += cost.wall_seconds;
        most = most.max(cost.wall_seconds);
    }
    outln!(
        "total: {} points, {steps:.0} steps, estimated {} on one thread (this project's 2-core VM, two runs at a time) \
         (the longest point ~{}); with --jobs N about total / N",
        points.len(),
        hms(wall),
        hms(most)
    );
    Ok(0)
}

/// Write `point`'s config file (base + fixed sets + its values) for `run`.
fn write_point_config(spec: &SweepSpec, base: &str, p: &Point, layout: &Layout) -> Result<PathBuf> {
    let cfg = spec.config_of(base, p).map_err(sweep_err)?;
    let path = layout.config_path(&p.name);
    ensure_dir(path.parent().expect("configs/"))?;
    atomic_write(&path, cfg.to_toml().as_bytes())?;
    Ok(path)
}

/// `--task ID`: point ID in this process (a Slurm array task): skipped
/// when completed, resumed from its checkpoint, else started; SIGTERM
/// checkpoints and exits 143 as `run` does.
fn task(
    spec: &SweepSpec,
    base: &str,
    points: &[Point],
    layout: &Layout,
    id: usize,
    command_line: Vec<String>,
) -> Result<i32> {
    let p = points.get(id).ok_or_else(|| {
        CliError::Input(format!(
            "--task {id}: the sweep has {} points (0 to {})",
            points.len(),
            points.len().saturating_sub(1)
        ))
    })?;
    let dir = layout.point_dir(&p.name);
    let state = point_state(&dir);
    log!("point {} ({}): {}", p.index, p.name, state_word(state));
    let mut req = RunRequest {
        config: None,
        preset: None,
        out: None,
        sets: vec![],
        threads: Some(1),
        check: false,
        force: false,
        resume: None,
        command_line,
    };
    match state {
        PointState::Completed => return Ok(0),
        PointState::Diverged => return Ok(3),
        PointState::Resume => req.resume = Some(dir),
        PointState::Fresh => {
            req.config = Some(write_point_config(spec, base, p, layout)?);
            req.out = Some(dir);
            req.force = true;
        }
    }
    run_one(req)
}

fn state_word(s: PointState) -> &'static str {
    match s {
        PointState::Completed => "skip (completed)",
        PointState::Diverged => "skip (diverged before; remove its folder to retry)",
        PointState::Resume => "resume",
        PointState::Fresh => "start",
    }
}

/// What became of a point in this invocation.
#[derive(serde::Serialize)]
struct PointResult {
    index: usize,
    name: String,
    /// The folder's state before: completed, diverged, resume, fresh.
    found: PointState,
    /// completed, skipped, failed, interrupted or pending.
    result: &'static str,
    exit_code: Option<i32>,
    wall_seconds: Option<f64>,
}

/// Run the points that are not complete, `jobs` at once.
fn local(
    spec: &SweepSpec,
    base: &str,
    points: &[Point],
    layout: &Layout,
    jobs: usize,
) -> Result<i32> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if !(1..=8 * cores).contains(&jobs) {
        return Err(CliError::Input(format!(
            "`--jobs` = {jobs}: allowed range [1, {}] (8 x the {cores} cores here)",
            8 * cores
        ))
        .into());
    }
    // One sweep at a time in OUT (the points' own folders lock each run).
    let _lock = OutputDir::claim(&layout.out, false)
        .map_err(|e| CliError::Input(format!("the sweep folder: {e}")))?;
    let found: Vec<PointState> = points
        .iter()
        .map(|p| point_state(&layout.point_dir(&p.name)))
        .collect();
    // Check every point that will run before any runs (exit 2 naming the key).
    log!(
        "sweep {}: checking the points (each built as `run --check` does)",
        spec.name
    );
    let todo: Vec<usize> = (0..points.len())
        .filter(|&i| matches!(found[i], PointState::Fresh | PointState::Resume))
        .collect();
    let to_check: Vec<&Point> = todo.iter().map(|&i| &points[i]).collect();
    let wall: f64 = check_points(spec, base, &to_check)
        .map_err(sweep_err)?
        .iter()
        .map(|c| c.wall_seconds)
        .sum();
    PointsFile::of(spec, points)
        .write_checked(layout)
        .map_err(sweep_err)?;
    let done = found
        .iter()
        .filter(|s| **s == PointState::Completed)
        .count();
    log!(
        "sweep {}: {} points, {done} completed, {} to run ({} resumed), --jobs {jobs}; estimated \
         {} on one thread, ~{} with {jobs} jobs; output in {}",
        spec.name,
        points.len(),
        todo.len(),
        todo.iter()
            .filter(|&&i| found[i] == PointState::Resume)
            .count(),
        hms(wall),
        hms(wall / jobs.min(todo.len().max(1)) as f64),
        layout.out.display()
    );
    let mut results: Vec<PointResult> = points
        .iter()
        .zip(&found)
        .map(|(p, &s)| PointResult {
            index: p.index,
            name: p.name.clone(),
            found: s,
            result: match s {
                PointState::Completed => "skipped",
                PointState::Diverged => "failed",
                _ => "pending",
            },
            exit_code: None,
            wall_seconds: None,
        })
        .collect();
    let n = points.len();
    for (p, &s) in points.iter().zip(&found) {
        if matches!(s, PointState::Completed | PointState::Diverged) {
            log!("point {}/{n} {}: {}", p.index, p.name, state_word(s));
        }
    }
    let jobs_list = todo
        .into_iter()
        .map(|i| point_job(spec, base, &points[i], layout, found[i]))
        .collect::<Result<Vec<_>>>()?;
    let (_, interrupted) = run_jobs(
        jobs_list,
        jobs,
        |j| {
            let p = &points[j.id];
            log!(
                "point {}/{n} {}: {}",
                p.index,
                p.name,
                state_word(found[j.id])
            );
        },
        |r| {
            let (code, secs) = (r.code, r.wall_s);
            let p = &points[r.job.id];
            let res = &mut results[r.job.id];
            res.exit_code = Some(code);
            res.wall_seconds = Some(secs);
            res.result = match code {
                0 => "completed",
                130 | 143 => "interrupted",
                _ => "failed",
            };
            let note = match code {
                0 => format!("done in {secs:.1} s"),
                3 => "DIVERGED (exit 3)".to_string(),
                130 | 143 => format!("interrupted (exit {code}; a checkpoint was written)"),
                c => format!(
                    "FAILED (exit {c}; see {})",
                    layout.log_path(&p.name).display()
                ),
            };
            log!("point {}/{n} {}: {note}", p.index, p.name);
            write_json(&layout.status_json(), &results)?;
            Ok(vec![])
        },
    )?;
    if interrupted.is_some() {
        log!("sweep: stopped; the running points checkpointed (rerun the same command to finish)");
    }
    write_json(&layout.status_json(), &results)?;
    let count = |w: &str| results.iter().filter(|r| r.result == w).count();
    log!(
        "sweep {}: {} completed now, {} skipped (completed before), {} failed, {} interrupted, {} \
         not run",
        spec.name,
        count("completed"),
        count("skipped"),
        count("failed"),
        count("interrupted"),
        count("pending")
    );
    Ok(if let Some(code) = interrupted {
        code
    } else if count("failed") + count("interrupted") > 0 {
        1
    } else {
        0
    })
}

/// The job of one point: `run CONFIG --out DIR --threads 1 --force`
/// (fresh; its config written now) or `run --resume DIR --threads 1`, its
/// log appended to `OUT/logs/<name>.log`.
fn point_job(
    spec: &SweepSpec,
    base: &str,
    p: &Point,
    layout: &Layout,
    state: PointState,
) -> Result<Job> {
    let dir = layout.point_dir(&p.name).to_string_lossy().into_owned();
    let mut args: Vec<String> = match state {
        PointState::Resume => vec!["run".into(), "--resume".into(), dir],
        _ => {
            let cfg = write_point_config(spec, base, p, layout)?;
            vec![
                "run".into(),
                cfg.to_string_lossy().into_owned(),
                "--out".into(),
                dir,
                "--force".into(),
            ]
        }
    };
    args.extend(["--threads".to_string(), "1".to_string()]);
    Ok(Job {
        id: p.index,
        args,
        log: layout.log_path(&p.name),
    })
}

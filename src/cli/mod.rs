//! The command line: `run`, `sweep`, `presets`, `bench`, ... Exit codes: 0
//! done, 2 bad input (nothing was run), 3 the run diverged (outputs kept),
//! 130 / 143 interrupted by SIGINT / SIGTERM (outputs kept), 1 any other
//! failure (for `sweep`: a point failed or diverged).

use crate::config::{Config, ConfigError, ms_to_s, s_to_ms};
use crate::fluid::{FluidParams, FluidSolver, FluidState, PressurePredictor};
use crate::grid::Grid;
use crate::io::{atomic_write, ensure_dir, write_json};
use crate::presets;
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::time::Instant;

/// Print to stdout without panicking when the reader has gone
/// (`rbcflow presets | head -1`): a broken pipe ends the output quietly.
macro_rules! outln {
    ($($arg:tt)*) => {{
        let _ = std::io::Write::write_fmt(&mut std::io::stdout(), format_args!("{}\n", format_args!($($arg)*)));
    }};
}

/// [`outln!`] without the newline.
macro_rules! out {
    ($($arg:tt)*) => {{
        let _ = std::io::Write::write_fmt(&mut std::io::stdout(), format_args!($($arg)*));
    }};
}

/// A line on stderr that cannot panic: a closed log pipe must not stop a run.
macro_rules! log {
    ($($arg:tt)*) => {{
        let _ = std::io::Write::write_fmt(&mut std::io::stderr(), format_args!("{}\n", format_args!($($arg)*)));
    }};
}

mod classify;
mod couplings;
mod jobs;
mod reproduce;
mod reproduce_dry;
mod resume;
mod run;
mod sweep;
mod sweep_out;
mod wall_log;
use couplings::{bench_couplings, bench_particle};

/// rbcflow: a red blood cell and a rigid particle in 2D Poiseuille flow.
#[derive(Parser, Debug)]
#[command(name = "rbcflow", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a case: a CONFIG file, a --preset, or the embedded default.
    Run {
        /// TOML config file.
        config: Option<PathBuf>,
        /// A built-in case (see `rbcflow presets`).
        #[arg(long)]
        preset: Option<String>,
        /// Output folder (default ./out/<case>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a key: --set time.end_ms=0.5 (dotted path, TOML value).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Print the resolved config and the checks, run nothing.
        #[arg(long)]
        check: bool,
        /// Clear another run's outputs from the output folder first.
        #[arg(long)]
        force: bool,
        /// Continue the run in DIR from its checkpoint (only `--set
        /// time.end_ms=...` may go with it, to run further).
        #[arg(long, value_name = "DIR", conflicts_with_all = ["config", "preset", "out", "check", "force"])]
        resume: Option<PathBuf>,
    },
    /// Run a parameter sweep: the points of SPEC.toml, each a run in
    /// OUT/points/<name>/ (resumable: a rerun runs only what is missing).
    Sweep(sweep::SweepArgs),
    /// List the built-in cases.
    Presets {
        /// Print this preset's full config instead.
        name: Option<String>,
    },
    /// Make a cell's resting shape: deflate the circle of radius R0 to s* pi R0^2.
    RestShape {
        /// Swelling ratio s*, in (0, 1].
        #[arg(long)]
        swelling_ratio: f64,
        /// Bending constant as a multiple of k_b = 5e-10 J/m.
        #[arg(long, default_value_t = 1.0)]
        bending_multiple: f64,
        /// Membrane nodes.
        #[arg(long, default_value_t = 76)]
        nodes: usize,
        /// "energy" (direct minimisation, fast) or "ib" (deflation in quiescent
        /// fluid by the full immersed boundary method, as the paper does).
        #[arg(long, default_value = "energy")]
        method: String,
        /// For --method ib: simulated time limit (ms); the run stops earlier once settled.
        #[arg(long, default_value_t = 10.0)]
        ib_max_ms: f64,
        /// Write shape.csv (and summary.json) here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the measures as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Classify the outcome of finished runs from their outputs (history.csv,
    /// shapes.csv, summary.json): regime, its numbers, health.
    Classify {
        /// Run folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Print a JSON array (one object per body).
        #[arg(long)]
        json: bool,
    },
    /// Reproduce the paper's section 3: run its cases (resumable, N at a
    /// time, at dt and optionally dt/2, dt/4), classify, judge, report.
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "reproduction")]
        out: PathBuf,
        /// Runs at a time (one thread each).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Only the cases matching these patterns (comma-separated; `*`
        /// wildcard; a plain word matches any name containing it).
        #[arg(long, value_delimiter = ',')]
        only: Vec<String>,
        /// 1: dt; 2: dt and dt/2; 3: dt, dt/2 and dt/4.
        #[arg(long, default_value_t = 1)]
        levels: u32,
        /// The scaled-down pipeline (4.8 cells/um, 0.5 ms), for CI.
        #[arg(long)]
        quick: bool,
        /// The 20 um channel: "umax" (same u_max, the paper's figure files
        /// say umax075), "gradient" (same pressure gradient) or "both".
        #[arg(long, value_enum, default_value_t = WideDriveArg::Umax)]
        wide_drive: WideDriveArg,
        /// List the runs with their estimated cost, run nothing.
        #[arg(long)]
        dry_run: bool,
        /// Make the results and report from the runs there, run nothing.
        #[arg(long)]
        report_only: bool,
    },
    /// Time the fluid step against the FFT transform floor.
    Bench {
        /// Cells along x.
        #[arg(long, default_value_t = 640)]
        nx: usize,
        /// Cells along y.
        #[arg(long, default_value_t = 64)]
        ny: usize,
        /// Timed steps per repetition.
        #[arg(long, default_value_t = 50)]
        steps: usize,
        /// Repetitions (the median is reported).
        #[arg(long, default_value_t = 15)]
        reps: usize,
        /// Worker threads; a list such as `1,2` times each count in turn
        /// within every repetition, so that they are compared under the same
        /// machine load (one line or JSON object per count).
        #[arg(long, value_delimiter = ',', default_value = "1")]
        threads: Vec<usize>,
        /// Print one JSON object (per thread count).
        #[arg(long)]
        json: bool,
        /// Instead: time `rbc-center-s0.481-kb100` with each membrane coupling
        /// (explicit, semi-implicit, trapezoidal) over this many simulated ms
        /// each, against a bare fluid step (same process, same threads).
        #[arg(long)]
        couplings_ms: Option<f64>,
        /// Instead: time `particle-center-elliptic` with the rigid
        /// constraint (its default step) and the projection (K = 16) over
        /// this many simulated ms each, `--reps` times alternating, medians
        /// (same process, same threads).
        #[arg(long)]
        particle_ms: Option<f64>,
    },
}

/// `reproduce --wide-drive`: how the 20 um channel is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum WideDriveArg {
    /// The same u_max as the 10 um channel.
    Umax,
    /// The same pressure gradient.
    Gradient,
    /// Both.
    Both,
}

/// An error that maps to an exit code.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: exit code 2.
    #[error("{0}")]
    Input(String),
}

/// Entry point used by the binary; returns the process exit code.
pub fn main_with_args(args: Vec<String>) -> i32 {
    let command_line = args.clone();
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match dispatch(cli, command_line) {
        Ok(code) => code,
        Err(e) => {
            if let Some(CliError::Input(msg)) = e.downcast_ref::<CliError>() {
                log!("error: {msg}");
                2
            } else if let Some(ce) = e.downcast_ref::<ConfigError>() {
                log!("error: {ce}");
                2
            } else {
                log!("error: {e:#}");
                1
            }
        }
    }
}

fn dispatch(cli: Cli, command_line: Vec<String>) -> Result<i32> {
    match cli.command {
        Command::Run {
            config,
            preset,
            out,
            sets,
            threads,
            check,
            force,
            resume,
        } => run::run(run::RunRequest {
            config,
            preset,
            out,
            sets,
            threads,
            check,
            force,
            resume,
            command_line,
        }),
        Command::Sweep(args) => sweep::sweep(args, command_line),
        Command::Presets { name } => {
            match name {
                Some(n) => {
                    let c = presets::get(&n).ok_or_else(|| unknown_preset(&n))?;
                    out!("{}", c.to_toml());
                }
                None => {
                    for (name, what, _) in presets::all() {
                        outln!("{name:32} {what}");
                    }
                }
            }
            Ok(0)
        }
        Command::Bench {
            particle_ms: Some(ms),
            threads,
            reps,
            json,
            ..
        } => match threads[..] {
            [t] => bench_particle(ms, t, reps, json),
            _ => Err(CliError::Input("--particle-ms takes a single --threads count".into()).into()),
        },
        Command::Bench {
            couplings_ms: Some(ms),
            threads,
            json,
            ..
        } => match threads[..] {
            [t] => bench_couplings(ms, t, json),
            _ => {
                Err(CliError::Input("--couplings-ms takes a single --threads count".into()).into())
            }
        },
        Command::Bench {
            nx,
            ny,
            steps,
            reps,
            threads,
            json,
            ..
        } => bench(nx, ny, steps, reps, &threads, json),
        Command::Reproduce {
            out,
            jobs,
            only,
            levels,
            quick,
            wide_drive,
            dry_run,
            report_only,
        } => {
            use crate::reproduce::cases::WideDrive;
            let wide_drive = match wide_drive {
                WideDriveArg::Umax => vec![WideDrive::SameMaxVelocity],
                WideDriveArg::Gradient => vec![WideDrive::SamePressureGradient],
                WideDriveArg::Both => {
                    vec![WideDrive::SameMaxVelocity, WideDrive::SamePressureGradient]
                }
            };
            reproduce::reproduce(reproduce::ReproduceRequest {
                out,
                jobs,
                only,
                levels,
                quick,
                wide_drive,
                dry_run,
                report_only,
            })
        }
        Command::Classify { dirs, json } => classify::classify_cmd(&dirs, json),
        Command::RestShape {
            swelling_ratio,
            bending_multiple,
            nodes,
            method,
            ib_max_ms,
            out,
            json,
        } => rest_shape_cmd(
            swelling_ratio,
            bending_multiple,
            nodes,
            &method,
            ib_max_ms,
            out,
            json,
        ),
    }
}

fn rest_shape_cmd(
    s: f64,
    kb: f64,
    nodes: usize,
    method: &str,
    ib_max_ms: f64,
    out: Option<PathBuf>,
    json: bool,
) -> Result<i32> {
    let cell_cfg = crate::config::CellConfig {
        swelling_ratio: s,
        bending_multiple: kb,
        nodes,
        ..presets::paper_cell([0.0, 0.0], 0.0, s, kb)
    };
    let params = crate::setup::cell_params(0, &cell_cfg)
        .map_err(|e| CliError::Input(e.to_string().replace("cell.0.", "--").replace('_', "-")))?;
    let start = Instant::now();
    let (shape, extra) = match method {
        "energy" => {
            let r = crate::membrane::rest_shape(&params)?;
            (
                r.nodes,
                serde_json::json!({"iterations": r.iterations, "max_force_n_m": r.grad_norm}),
            )
        }
        "ib" => {
            if !(ib_max_ms > 0.0 && ib_max_ms.is_finite()) {
                return Err(CliError::Input("--ib-max-ms must be positive".into()).into());
            }
            let r = crate::rest_ib::deflate_in_fluid(&cell_cfg, ms_to_s(ib_max_ms))?;
            (
                r.nodes,
                serde_json::json!({"simulated_ms": s_to_ms(r.time), "steps": r.steps,
                    "deflation_reached": r.deflation_reached, "converged": r.converged,
                    "dt_s": r.dt, "grid": [r.grid.0, r.grid.1]}),
            )
        }
        other => {
            return Err(CliError::Input(format!(
                "--method {other:?}: allowed values \"energy\", \"ib\""
            ))
            .into());
        }
    };
    let wall = start.elapsed().as_secs_f64();
    let m = crate::membrane::geometry::axis_lengths(&shape);
    let area = crate::membrane::geometry::area(&shape);
    let report = serde_json::json!({
        "method": method,
        "swelling_ratio": s,
        "bending_multiple": kb,
        "nodes": nodes,
        "long_axis_um": m.0 * 1e6,
        "short_axis_um": m.1 * 1e6,
        "area_um2": area * 1e12,
        "target_area_um2": params.area_target * 1e12,
        "perimeter_um": crate::membrane::geometry::perimeter(&shape) * 1e6,
        "biconcave": crate::membrane::geometry::is_concave(&shape),
        "wall_seconds": wall,
        "details": extra,
    });
    if let Some(dir) = &out {
        ensure_dir(dir)?;
        let mut csv = String::from("node,x_um,y_um\n");
        for (k, p) in shape.iter().enumerate() {
            csv.push_str(&format!("{k},{:.6},{:.6}\n", p[0] * 1e6, p[1] * 1e6));
        }
        atomic_write(&dir.join("shape.csv"), csv.as_bytes())?;
        write_json(&dir.join("summary.json"), &report)?;
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&report).expect("json"));
    } else {
        for key in [
            "long_axis_um",
            "short_axis_um",
            "area_um2",
            "perimeter_um",
            "biconcave",
            "wall_seconds",
        ] {
            outln!("{key:16} {}", report[key]);
        }
    }
    Ok(0)
}

fn unknown_preset(n: &str) -> anyhow::Error {
    CliError::Input(format!(
        "unknown preset `{n}`; `rbcflow presets` lists them: {}",
        presets::names().join(", ")
    ))
    .into()
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let most = (8 * cores).min(1024);
    if let Some(t) = threads
        && !(1..=most).contains(&t)
    {
        return Err(CliError::Input(format!(
            "`--threads` = {t}: allowed range [1, {most}] (8 x the {cores} cores here, at most 1024)"
        ))
        .into());
    }
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        b = b.num_threads(t);
    }
    b.build().context("cannot start the worker threads")
}

/// Load the config text: a file, a preset, or the embedded default.
fn load_config(config: Option<PathBuf>, preset: Option<String>, sets: &[String]) -> Result<Config> {
    let text = match (&config, &preset) {
        (Some(_), Some(_)) => {
            return Err(CliError::Input("give a CONFIG file or --preset, not both".into()).into());
        }
        (Some(path), None) => std::fs::read_to_string(path)
            .map_err(|e| CliError::Input(format!("cannot read {}: {e}", path.display())))?,
        (None, Some(p)) => presets::get(p).ok_or_else(|| unknown_preset(p))?.to_toml(),
        (None, None) => presets::default_config().to_toml(),
    };
    Ok(Config::from_toml_with_overrides(&text, sets)?)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn bench(
    nx: usize,
    ny: usize,
    steps: usize,
    reps: usize,
    threads: &[usize],
    json: bool,
) -> Result<i32> {
    if nx < 8 || !nx.is_multiple_of(2) || ny < 8 {
        return Err(CliError::Input(format!(
            "--nx must be even and >= 8, --ny >= 8 (got {nx} x {ny})"
        ))
        .into());
    }
    if steps == 0 || reps == 0 {
        return Err(CliError::Input("--steps and --reps must be at least 1".into()).into());
    }
    if threads.is_empty() || threads.contains(&0) {
        return Err(CliError::Input(format!(
            "--threads takes counts of at least 1 (got {threads:?})"
        ))
        .into());
    }
    let h = 1e-5 / ny as f64;
    let grid = Grid::new(nx, ny, h, false);
    let params = FluidParams {
        density: 1000.0,
        viscosity: 1.2e-3,
        dt: 1e-6,
        body_force_x: 7.2e6,
        wall_bottom: 0.0,
        wall_top: 0.0,
        advection: true,
        pressure_predictor: PressurePredictor::Previous,
    };
    // One pool, solver and state per thread count, all warmed up first.
    let mut cases = Vec::with_capacity(threads.len());
    for &t in threads {
        let pool = thread_pool(Some(t))?;
        let mut solver = FluidSolver::new(&grid, params.clone());
        let mut state = FluidState::at_rest(&grid);
        pool.install(|| {
            for _ in 0..20 {
                solver.step(&mut state, None);
            }
        });
        let scratch = state.clone();
        cases.push((pool, solver, state, scratch));
    }
    // t[case][rep] for the step and the floor.
    let mut t_step = vec![Vec::with_capacity(reps); threads.len()];
    let mut t_floor = vec![Vec::with_capacity(reps); threads.len()];
    for _ in 0..reps {
        for (c, (pool, solver, state, scratch)) in cases.iter_mut().enumerate() {
            let (ms_step, ms_floor) = pool.install(|| {
                let t0 = Instant::now();
                for _ in 0..steps {
                    solver.step(state, None);
                }
                let ms_step = t0.elapsed().as_secs_f64() * 1e3 / steps as f64;
                let t0 = Instant::now();
                for _ in 0..steps {
                    solver.transform_floor(scratch);
                }
                (ms_step, t0.elapsed().as_secs_f64() * 1e3 / steps as f64)
            });
            t_step[c].push(ms_step);
            t_floor[c].push(ms_floor);
        }
    }
    for (c, &t) in threads.iter().enumerate() {
        // Per-repetition ratios: the step against the floor timed right after
        // it, and against the first thread count in the same repetition.
        let mut ratio: Vec<f64> = t_step[c]
            .iter()
            .zip(&t_floor[c])
            .map(|(s, f)| s / f)
            .collect();
        let mut speedup: Vec<f64> = t_step[0]
            .iter()
            .zip(&t_step[c])
            .map(|(a, b)| a / b)
            .collect();
        let ratio = median(&mut ratio);
        let speedup = median(&mut speedup);
        let ms_step = median(&mut t_step[c]);
        let ms_floor = median(&mut t_floor[c]);
        if json {
            let mut v = serde_json::json!({
                "nx": nx, "ny": ny, "threads": t, "steps": steps, "reps": reps,
                "ms_per_step": ms_step, "fft_floor_ms": ms_floor, "ratio_to_floor": ratio,
            });
            if threads.len() > 1 {
                v["speedup_vs_first"] = serde_json::json!(speedup);
            }
            outln!("{v}");
        } else {
            let vs = if threads.len() > 1 && c > 0 {
                format!("; {speedup:.2}x the step with {} thread(s)", threads[0])
            } else {
                String::new()
            };
            outln!(
                "fluid step {nx} x {ny}, {t} thread(s): {ms_step:.4} ms/step (median of {reps} x {steps}); \
                 FFT floor (4 batched real FFTs) {ms_floor:.4} ms; ratio {ratio:.2}{vs}"
            );
        }
    }
    Ok(0)
}

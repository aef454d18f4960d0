//! `rbcflow run`: load and check the config, claim the output folder, build
//! the simulation, run it with progress, signals and durable outputs.
//!
//! Exit codes: 0 done, 2 bad input (before any work; for `--resume` also a
//! missing, damaged, foreign or mismatched checkpoint), 3 diverged (outputs
//! kept), 130 SIGINT, 143 SIGTERM (outputs kept, a checkpoint written,
//! `summary.json` says `interrupted`), 1 other failures.
//!
//! `--resume DIR` continues the run in DIR from its checkpoint (see
//! [`super::resume`] and `simulation::checkpoint`): the same code path as a
//! run, from the restored state and loop counters.

use super::{CliError, load_config, thread_pool};
use crate::config::{Config, s_to_ms};
use crate::io::{IoError, OutputDir, Recorder, atomic_write, write_json, write_profile};
use crate::simulation::{Checkpointer, Provenance, RunStatus, SimError, Simulation, Summary};
use anyhow::Result;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// What `rbcflow run` was asked to do.
pub struct RunRequest {
    /// TOML config file.
    pub config: Option<PathBuf>,
    /// A preset name.
    pub preset: Option<String>,
    /// Output folder.
    pub out: Option<PathBuf>,
    /// `--set` overrides.
    pub sets: Vec<String>,
    /// Worker threads.
    pub threads: Option<usize>,
    /// Print the resolved config, run nothing.
    pub check: bool,
    /// Clear another run's outputs from the folder.
    pub force: bool,
    /// Continue the run in this folder from its checkpoint.
    pub resume: Option<PathBuf>,
    /// The command line, for the provenance.
    pub command_line: Vec<String>,
}

/// Run the request; returns the exit code.
pub fn run(req: RunRequest) -> Result<i32> {
    let cfg = match &req.resume {
        Some(dir) => super::resume::load_config(dir, &req.sets)?,
        None => load_config(req.config.clone(), req.preset.clone(), &req.sets)?,
    };
    let pool = thread_pool(req.threads)?;
    pool.install(|| run_in_pool(cfg, &req))
}

/// Claim errors are bad input: nothing has been done yet.
fn claim(dir: &std::path::Path, force: bool) -> Result<OutputDir> {
    OutputDir::claim(dir, force).map_err(|e| match e {
        IoError::Locked { .. } | IoError::NotEmpty { .. } | IoError::Folder { .. } => {
            CliError::Input(e.to_string()).into()
        }
        e => e.into(),
    })
}

fn run_in_pool(cfg: Config, req: &RunRequest) -> Result<i32> {
    let started_utc = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
    let (out, created) = if req.check {
        (None, None)
    } else if let Some(dir) = &req.resume {
        (Some(super::resume::claim(dir)?), None)
    } else {
        let dir = req
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&cfg.case.name));
        let existed = dir.exists();
        (Some(claim(&dir, req.force)?), (!existed).then_some(dir))
    };
    let loaded = match (&req.resume, &out) {
        (Some(_), Some(o)) => Some(super::resume::load(o.path(), &cfg)?),
        _ => None,
    };
    let built = match &loaded {
        Some(l) => Simulation::with_exact_dt(cfg, l.payload.dt),
        None => Simulation::new(cfg),
    };
    let mut sim = match built {
        Ok(s) => s,
        Err(e) => {
            // Nothing was run: leave no folder behind that this run made.
            drop(out);
            if let Some(dir) = created {
                let _ = std::fs::remove_dir(dir);
            }
            return Err(match e {
                SimError::Config(e) => e.into(),
                e => e.into(),
            });
        }
    };
    if let Some(l) = &loaded {
        sim.restore(&l.payload)
            .map_err(|e| CliError::Input(format!("{}: {e}", l.path.display())))?;
    }
    let d = &sim.derived;
    log!(
        "case {}: {} x {} grid, h = {:.4} um, Re = {:.4}, u_max = {:.4} m/s, dt = {:.4e} ms",
        sim.config.case.name,
        d.nx,
        d.ny,
        d.h * 1e6,
        d.reynolds,
        d.u_max,
        s_to_ms(sim.dt())
    );
    for l in &sim.dt_limits {
        log!("  dt limit {}: {:.4e} ms", l.label(), l.ms);
    }
    for line in sim.describe_bodies() {
        log!("  {line}");
    }
    if let Some(line) = sim.describe_fields() {
        log!("  {line}");
    }
    let (steps, wall) = sim.estimate();
    let last_ms = steps * s_to_ms(sim.dt());
    if last_ms > sim.config.time.end_ms * (1.0 + 1e-9) {
        log!(
            "  note: dt does not divide time.end_ms = {} ms: the run ends at the first step past \
             it, t = {last_ms:.6} ms",
            sim.config.time.end_ms
        );
    }
    log!(
        "  {steps:.0} steps; estimated wall time on one thread (this project's 2-core VM, two runs at a time): about {}",
        humantime::format_duration(std::time::Duration::from_secs_f64(wall.round().max(1.0)))
    );
    if sim.config.time.skip_stability_check
        && let Some(l) = sim
            .dt_limits
            .iter()
            .find(|l| sim.dt() > l.seconds && l.binding())
    {
        log!(
            "  warning: dt = {:.4e} ms is beyond the {} limit {:.4e} ms (time.skip_stability_check)",
            s_to_ms(sim.dt()),
            l.what,
            l.ms
        );
    }
    if let Some(l) = &loaded {
        super::resume::log_resume(l);
    }
    let Some(out) = out else {
        out!("{}", sim.config.to_toml());
        return Ok(0);
    };
    let dir = out.path().to_path_buf();
    let mut rec = match &loaded {
        Some(l) => super::resume::recorder(&dir, l)?,
        None => Recorder::new(&dir, sim.has_bodies())?,
    };
    atomic_write(&dir.join("config.toml"), sim.config.to_toml().as_bytes())?;
    let earlier = loaded
        .as_ref()
        .and_then(|_| super::resume::earlier_summary(&dir));
    let provenance = Provenance {
        version: env!("CARGO_PKG_VERSION").into(),
        git_commit: env!("RBCFLOW_GIT_COMMIT").into(),
        command_line: req.command_line.clone(),
        started_utc,
        threads: rayon::current_num_threads(),
        resumed: loaded
            .as_ref()
            .map(|l| super::resume::provenance(l, earlier.as_ref())),
    };
    // The wall time of the whole run: the earlier calls' (on a resume) plus
    // this one's time loop.
    let earlier_wall = loaded.as_ref().map_or(0.0, |l| {
        super::resume::earlier_wall_seconds(l, earlier.as_ref())
    });
    let summary_of = |sim: &Simulation, status, message, wall: f64| -> Summary {
        let mut s = sim.summary(status, message, earlier_wall + wall);
        s.provenance = Some(provenance.clone());
        s
    };
    write_json(
        &dir.join("summary.json"),
        &summary_of(&sim, RunStatus::Running, None, 0.0),
    )?;
    // The time loop's wall time starts here (the checkpoints' summaries count it).
    let start = Instant::now();
    let mut checkpoints = Checkpointer::new(&dir, &sim, loaded.as_ref().map(|l| &l.payload))
        .after_each({
            let (path, provenance) = (dir.join("summary.json"), provenance.clone());
            move |sim: &Simulation| {
                let mut s = sim.summary(
                    RunStatus::Running,
                    None,
                    earlier_wall + start.elapsed().as_secs_f64(),
                );
                s.provenance = Some(provenance.clone());
                // A failed write here loses only this interim summary: the
                // run goes on, and its end writes (and reports) its own.
                let _ = write_json(&path, &s);
            }
        });

    // SIGINT and SIGTERM stop the loop at the next step; `term` tells which.
    let stop = Arc::new(AtomicBool::new(false));
    let term = Arc::new(AtomicBool::new(false));
    for (signal, flag) in [
        (signal_hook::consts::SIGINT, &stop),
        (signal_hook::consts::SIGTERM, &stop),
        (signal_hook::consts::SIGTERM, &term),
    ] {
        signal_hook::flag::register(signal, Arc::clone(flag))
            .map_err(|e| anyhow::anyhow!("cannot install the signal handlers: {e}"))?;
    }
    let end = sim.config.time.end_ms;
    let tty = std::io::stderr().is_terminal();
    let bar = if tty {
        let b = indicatif::ProgressBar::new(1000);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {percent:>3}% {msg} [{elapsed_precise} < {eta_precise}]",
            )
            .expect("valid template"),
        );
        Some(b)
    } else {
        None
    };
    let mut last_log = 0.0;
    let mut progress = |t: f64, steps: u64| {
        let ms = s_to_ms(t);
        let frac = (ms / end).min(1.0);
        if let Some(b) = &bar {
            b.set_position((frac * 1000.0) as u64);
            b.set_message(format!("t = {ms:.3} ms"));
        } else if frac - last_log >= 0.1 || frac >= 1.0 {
            last_log = frac;
            log!(
                "  t = {ms:.4} / {end} ms ({:.0}%), {steps} steps, {:.1} s",
                frac * 100.0,
                start.elapsed().as_secs_f64()
            );
        }
    };
    let from = loaded.map(|l| l.payload.lp);
    let (status, mut message) =
        sim.run_from(from, &mut rec, &stop, &mut progress, Some(&mut checkpoints))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let terminated = term.load(Ordering::SeqCst);
    if status == RunStatus::Interrupted && terminated {
        message = Some("terminated by SIGTERM".into());
    }
    let wall = start.elapsed().as_secs_f64();
    write_profile(&dir, sim.grid.h, &sim.profile())?;
    let summary = summary_of(&sim, status, message.clone(), wall);
    write_json(&dir.join("summary.json"), &summary)?;
    log!(
        "{}: {} at t = {:.4} ms after {} steps in {:.1} s ({:.2} s per simulated ms over the run); u_max = {}; output in {}",
        summary.case,
        match status {
            RunStatus::Completed => "completed",
            RunStatus::Diverged => "DIVERGED",
            RunStatus::Interrupted => "interrupted",
            RunStatus::Running => "running",
        },
        summary.time_ms,
        summary.steps,
        wall,
        summary.wall_seconds_per_ms,
        if summary.max_velocity_m_s.is_finite() {
            format!("{:.5} m/s", summary.max_velocity_m_s)
        } else {
            "not finite".into()
        },
        dir.display()
    );
    if let Some(m) = message {
        log!("  {m}");
    }
    Ok(match status {
        RunStatus::Completed | RunStatus::Running => 0,
        RunStatus::Diverged => 3,
        RunStatus::Interrupted if terminated => 143,
        RunStatus::Interrupted => 130,
    })
}

//! Child runs of this binary, N at a time: what `reproduce` (and sweeps)
//! use to run cases in parallel on one machine. Each job is a separate
//! `rbcflow` process (its own signals, checkpoints, outputs); SIGINT and
//! SIGTERM to this process are forwarded to the children, which checkpoint
//! and stop, and the runner returns the signal's exit code.

use anyhow::{Context, Result};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// One child run.
#[derive(Debug, Clone)]
pub(super) struct Job {
    /// Shown in progress lines.
    pub label: String,
    /// Arguments after the binary (`run ...`).
    pub args: Vec<String>,
    /// The child's stdout and stderr are appended here.
    pub log: PathBuf,
}

/// How a job ended.
#[derive(Debug, Clone)]
pub(super) struct JobResult {
    /// The job.
    pub job: Job,
    /// Exit code (`None`: killed by a signal it did not handle).
    pub code: Option<i32>,
    /// Wall time (s).
    pub wall_s: f64,
}

/// Run `jobs`, at most `parallel` at a time; `on_done` sees each result and
/// may return more jobs (queued at the front). Returns the results and, when
/// interrupted, the exit code to leave with (130 SIGINT, 143 SIGTERM).
pub(super) fn run_jobs(
    jobs: Vec<Job>,
    parallel: usize,
    mut on_done: impl FnMut(&JobResult) -> Vec<Job>,
) -> Result<(Vec<JobResult>, Option<i32>)> {
    let exe = std::env::current_exe().context("cannot find this program's path")?;
    let signal = Arc::new(AtomicUsize::new(0));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize)
            .context("cannot install the signal handler")?;
    }
    let mut queue: VecDeque<Job> = jobs.into();
    let mut running: Vec<(Child, Job, Instant)> = Vec::new();
    let mut results = Vec::new();
    let mut forwarded = false;
    loop {
        let sig = signal.load(Ordering::Relaxed);
        if sig != 0 && !forwarded {
            forwarded = true;
            queue.clear();
            for (child, _, _) in &running {
                // SAFETY: kill(2) on a child's pid with a valid signal
                // number; no memory is touched.
                unsafe {
                    libc::kill(child.id() as libc::pid_t, sig as libc::c_int);
                }
            }
        }
        while sig == 0 && running.len() < parallel.max(1) {
            let Some(job) = queue.pop_front() else { break };
            let log = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&job.log)
                .with_context(|| format!("cannot open {}", job.log.display()))?;
            let child = Command::new(&exe)
                .args(&job.args)
                .stdin(Stdio::null())
                .stdout(log.try_clone()?)
                .stderr(log)
                .spawn()
                .with_context(|| format!("cannot start {}", exe.display()))?;
            log!("  start {}", job.label);
            running.push((child, job, Instant::now()));
        }
        if running.is_empty() {
            break;
        }
        let mut k = 0;
        while k < running.len() {
            if let Some(status) = running[k].0.try_wait()? {
                let (_, job, t0) = running.swap_remove(k);
                let r = JobResult {
                    job,
                    code: status.code(),
                    wall_s: t0.elapsed().as_secs_f64(),
                };
                log!(
                    "  done  {} (exit {}, {:.0} s)",
                    r.job.label,
                    r.code.map_or("signal".to_string(), |c| c.to_string()),
                    r.wall_s
                );
                if !forwarded {
                    for j in on_done(&r).into_iter().rev() {
                        queue.push_front(j);
                    }
                }
                results.push(r);
            } else {
                k += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let code = match signal.load(Ordering::Relaxed) {
        0 => None,
        s if s == signal_hook::consts::SIGTERM as usize => Some(143),
        _ => Some(130),
    };
    Ok((results, code))
}

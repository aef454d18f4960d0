//! Child runs of this binary, N at a time: what `reproduce` and `sweep` use
//! to run cases in parallel on one machine. Each job is a separate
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
    /// The caller's index of the job (a point, a planned run).
    pub id: usize,
    /// Arguments after the binary (`run ...`).
    pub args: Vec<String>,
    /// The child's stderr (its log) is appended here; stdout is dropped.
    pub log: PathBuf,
}

/// How a job ended.
#[derive(Debug, Clone)]
pub(super) struct JobResult {
    /// The job.
    pub job: Job,
    /// Exit code (128 + the signal when a signal it did not handle killed it).
    pub code: i32,
    /// Wall time (s).
    pub wall_s: f64,
}

/// The exit code of a finished child (128 + the signal when killed by one).
fn code_of(status: std::process::ExitStatus) -> i32 {
    use std::os::unix::process::ExitStatusExt;
    status
        .code()
        .or_else(|| status.signal().map(|s| 128 + s))
        .unwrap_or(1)
}

/// Run `jobs`, at most `parallel` at a time. `on_start` sees each job as it
/// starts; `on_done` sees each result and may return more jobs (queued at
/// the front). Returns the results and, when interrupted, the exit code to
/// leave with (130 SIGINT, 143 SIGTERM); queued jobs are then not started.
pub(super) fn run_jobs(
    jobs: Vec<Job>,
    parallel: usize,
    mut on_start: impl FnMut(&Job),
    mut on_done: impl FnMut(&JobResult) -> Result<Vec<Job>>,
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
                // SAFETY: kill(2) on the pid of a child not yet waited for,
                // with a valid signal number; no memory is touched.
                unsafe {
                    libc::kill(child.id() as libc::pid_t, sig as libc::c_int);
                }
            }
        }
        while sig == 0 && running.len() < parallel.max(1) {
            let Some(job) = queue.pop_front() else { break };
            if let Some(dir) = job.log.parent() {
                crate::io::ensure_dir(dir)?;
            }
            let log = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&job.log)
                .with_context(|| format!("cannot open {}", job.log.display()))?;
            let child = Command::new(&exe)
                .args(&job.args)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(log)
                .spawn()
                .with_context(|| format!("cannot start {}", exe.display()))?;
            on_start(&job);
            running.push((child, job, Instant::now()));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
        let mut k = 0;
        while k < running.len() {
            let Some(status) = running[k].0.try_wait()? else {
                k += 1;
                continue;
            };
            let (_, job, t0) = running.swap_remove(k);
            let r = JobResult {
                job,
                code: code_of(status),
                wall_s: t0.elapsed().as_secs_f64(),
            };
            let more = on_done(&r)?;
            if !forwarded {
                for j in more.into_iter().rev() {
                    queue.push_front(j);
                }
            }
            results.push(r);
        }
    }
    let code = match signal.load(Ordering::Relaxed) {
        0 => None,
        s if s == signal_hook::consts::SIGTERM as usize => Some(143),
        _ => Some(130),
    };
    Ok((results, code))
}

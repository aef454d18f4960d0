//! `rbcflow sweep --slurm`: the sweep as a Slurm array job script, one
//! array task per point, each `rbcflow sweep SPEC --out OUT --task ID`.
//!
//! The time limit comes from the costliest point's estimate with a margin
//! (or `--time-per-run`), the memory from the run's planned memory
//! (`setup::bounds`) with a margin. `--signal=B:TERM@120` has Slurm send
//! SIGTERM to the batch shell two minutes before the limit; the script
//! `exec`s rbcflow, so the run gets it, writes a checkpoint and exits 143.
//! Submitting the script again continues such points (completed ones
//! return at once); `--requeue` lets Slurm rerun a task whose node failed
//! or that was preempted, which resumes it the same way.

use super::SweepError;
use std::path::PathBuf;

/// Seconds before the time limit at which Slurm sends SIGTERM.
pub const SIGNAL_LEAD_S: u64 = 120;

/// Factor on the costliest point's wall-time estimate for the time limit
/// (the estimate is for one thread of this project's 2-core VM with two
/// runs on it: the reproduction's runs took 0.7–1.4x of it; a cluster
/// core running one task is usually faster).
pub const TIME_MARGIN: f64 = 2.0;

/// Added to the time limit (s): set-up, output, the signal lead.
pub const TIME_EXTRA_S: f64 = 600.0;

/// Factor on the planned memory for `--mem`.
pub const MEM_MARGIN: f64 = 1.5;

/// Added to the memory (MiB): the binary, the histories, the resting shape.
pub const MEM_EXTRA_MIB: f64 = 256.0;

/// What the array job needs.
#[derive(Debug, Clone)]
pub struct SlurmJob {
    /// Sweep name (the job name is `rbcflow-<name>`).
    pub name: String,
    /// Number of points (array tasks).
    pub points: usize,
    /// Time limit of each task (s).
    pub time_s: u64,
    /// Memory of each task (MiB).
    pub mem_mib: u64,
    /// Absolute path of the rbcflow binary.
    pub exe: PathBuf,
    /// Absolute path of the spec.
    pub spec: PathBuf,
    /// Absolute path of the sweep's output folder.
    pub out: PathBuf,
    /// `--partition`.
    pub partition: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// Most tasks at once (`%N`).
    pub max_concurrent: Option<usize>,
}

/// The time limit (s) for a costliest point estimated at `wall_s`:
/// [`TIME_MARGIN`] x the estimate + [`TIME_EXTRA_S`], in whole minutes.
pub fn time_limit_s(wall_s: f64) -> u64 {
    let s = TIME_MARGIN * wall_s.max(0.0) + TIME_EXTRA_S;
    ((s / 60.0).ceil() * 60.0) as u64
}

/// `--mem` (MiB) for a run planning `bytes`: [`MEM_MARGIN`] x + [`MEM_EXTRA_MIB`].
pub fn mem_mib(bytes: f64) -> u64 {
    (MEM_MARGIN * bytes.max(0.0) / (1024.0 * 1024.0) + MEM_EXTRA_MIB).ceil() as u64
}

/// Slurm's `[D-]HH:MM:SS`.
pub fn format_time(s: u64) -> String {
    let (d, h, m, sec) = (s / 86400, s / 3600 % 24, s / 60 % 60, s % 60);
    if d > 0 {
        format!("{d}-{h:02}:{m:02}:{sec:02}")
    } else {
        format!("{h:02}:{m:02}:{sec:02}")
    }
}

/// Read `HH:MM:SS` or `D-HH:MM:SS` (seconds); the limit must leave time
/// after the signal lead.
pub fn parse_time(text: &str) -> Result<u64, SweepError> {
    let bad = || SweepError::Spec {
        key: "--time-per-run".into(),
        message: format!(
            "`{text}`: give HH:MM:SS or D-HH:MM:SS, more than {SIGNAL_LEAD_S} s (the SIGTERM \
             warning comes {SIGNAL_LEAD_S} s before the end)"
        ),
    };
    let (days, rest) = match text.split_once('-') {
        Some((d, r)) => (d.parse::<u64>().map_err(|_| bad())?, r),
        None => (0, text),
    };
    let parts: Vec<u64> = rest
        .split(':')
        .map(|p| p.parse::<u64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    let [h, m, s] = parts[..] else {
        return Err(bad());
    };
    if m >= 60 || s >= 60 {
        return Err(bad());
    }
    let total = ((days * 24 + h) * 60 + m) * 60 + s;
    if total <= SIGNAL_LEAD_S {
        return Err(bad());
    }
    Ok(total)
}

/// Quote for the shell (single quotes).
fn sh(p: &std::path::Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// The batch script.
pub fn script(job: &SlurmJob) -> String {
    let mut s = String::from("#!/bin/bash\n");
    let mut opt = |o: String| s.push_str(&format!("#SBATCH {o}\n"));
    opt(format!("--job-name=rbcflow-{}", job.name));
    let last = job.points.saturating_sub(1);
    opt(match job.max_concurrent {
        Some(n) => format!("--array=0-{last}%{n}"),
        None => format!("--array=0-{last}"),
    });
    opt("--ntasks=1".into());
    opt("--cpus-per-task=1".into());
    opt(format!("--time={}", format_time(job.time_s)));
    opt(format!("--mem={}M", job.mem_mib));
    opt(format!("--signal=B:TERM@{SIGNAL_LEAD_S}"));
    opt("--requeue".into());
    opt("--open-mode=append".into());
    opt(format!(
        "--output={}",
        job.out.join("slurm").join("%A_%a.out").display()
    ));
    if let Some(p) = &job.partition {
        opt(format!("--partition={p}"));
    }
    if let Some(a) = &job.account {
        opt(format!("--account={a}"));
    }
    s.push_str(&format!(
        "\n# rbcflow sweep {}: {} points, one per array task (see {}/points.json).\n\
         # A task skips a completed point and resumes one with a checkpoint; SIGTERM\n\
         # ({SIGNAL_LEAD_S} s before the limit) reaches rbcflow through `exec`: it\n\
         # writes a checkpoint and exits 143. Submit again to finish what is missing.\n\
         exec {} sweep {} --out {} --task \"$SLURM_ARRAY_TASK_ID\"\n",
        job.name,
        job.points,
        job.out.display(),
        sh(&job.exe),
        sh(&job.spec),
        sh(&job.out)
    ));
    s
}

/// The job id in `sbatch --parsable`'s output (`123` or `123;cluster`).
pub fn parse_job_id(stdout: &str) -> Option<String> {
    let line = stdout.lines().find(|l| !l.trim().is_empty())?;
    let id = line.split(';').next()?.trim();
    (!id.is_empty() && id.chars().all(|c| c.is_ascii_digit())).then(|| id.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job() -> SlurmJob {
        SlurmJob {
            name: "regime-map".into(),
            points: 77,
            time_s: time_limit_s(150.0),
            mem_mib: mem_mib(1e8),
            exe: "/opt/rbc flow/rbcflow".into(),
            spec: "/home/u/sweeps/regime-map.toml".into(),
            out: "/scratch/u/regime-map".into(),
            partition: Some("short".into()),
            account: None,
            max_concurrent: Some(20),
        }
    }

    #[test]
    fn the_script_has_the_array_limits_and_the_exec() {
        let s = script(&job());
        let expect = "#!/bin/bash\n\
            #SBATCH --job-name=rbcflow-regime-map\n\
            #SBATCH --array=0-76%20\n\
            #SBATCH --ntasks=1\n\
            #SBATCH --cpus-per-task=1\n\
            #SBATCH --time=00:15:00\n\
            #SBATCH --mem=400M\n\
            #SBATCH --signal=B:TERM@120\n\
            #SBATCH --requeue\n\
            #SBATCH --open-mode=append\n\
            #SBATCH --output=/scratch/u/regime-map/slurm/%A_%a.out\n\
            #SBATCH --partition=short\n";
        assert!(s.starts_with(expect), "{s}");
        assert!(!s.contains("--account"));
        assert!(
            s.ends_with(
                "exec '/opt/rbc flow/rbcflow' sweep '/home/u/sweeps/regime-map.toml' --out \
                 '/scratch/u/regime-map' --task \"$SLURM_ARRAY_TASK_ID\"\n"
            ),
            "{s}"
        );
        let mut j = job();
        j.max_concurrent = None;
        j.account = Some("proj".into());
        let s = script(&j);
        assert!(s.contains("#SBATCH --array=0-76\n") && s.contains("#SBATCH --account=proj\n"));
    }

    #[test]
    fn times_and_memory() {
        assert_eq!(time_limit_s(150.0), 900);
        assert_eq!(format_time(900), "00:15:00");
        assert_eq!(format_time(90061), "1-01:01:01");
        assert_eq!(parse_time("02:30:00").unwrap(), 9000);
        assert_eq!(parse_time("1-00:00:10").unwrap(), 86410);
        for bad in ["2:30", "00:01:00", "aa:00:00", "00:61:00", "1:2:3:4"] {
            assert!(parse_time(bad).is_err(), "{bad}");
        }
        assert_eq!(mem_mib(0.0), 256);
        assert_eq!(mem_mib(1024.0 * 1024.0 * 100.0), 406);
        assert_eq!(parse_job_id("4242\n").as_deref(), Some("4242"));
        assert_eq!(parse_job_id("17;cluster\n").as_deref(), Some("17"));
        assert_eq!(parse_job_id("error\n"), None);
    }
}

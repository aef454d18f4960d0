//! The reproduction's wall time across `reproduce` calls, kept so that a
//! killed call loses at most a minute and calls that overlap (two
//! `--only` selections at once on the same OUT) count their common time
//! once.
//!
//! Each call that runs something owns one file `OUT/wall/<start>-<pid>.txt`
//! holding `start end` (Unix seconds), rewritten atomically every
//! [`TICK`] while it runs and at its end. The total is `OUT/wall/base.txt`
//! (the single number that `OUT/wall_seconds.txt` held before this log
//! existed, copied once) plus the length of the union of the intervals.
//! `OUT/wall_seconds.txt` is rewritten with the total for readers.

use crate::io::atomic_write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// How often a running call records where it stands.
pub(super) const TICK: Duration = Duration::from_secs(60);

/// Seconds since the Unix epoch, now.
fn now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// This call's interval file, kept up to date by a ticker thread until
/// [`WallLog::finish`] (or the drop) stops it.
pub(super) struct WallLog {
    path: PathBuf,
    start: f64,
    stop: Arc<AtomicBool>,
    ticker: Option<std::thread::JoinHandle<()>>,
}

fn write_interval(path: &Path, start: f64, end: f64) {
    // A failed write loses at most one tick; the run itself goes on.
    let _ = atomic_write(path, format!("{start:.3} {end:.3}\n").as_bytes());
}

impl WallLog {
    /// Start this call's interval in `out/wall/` (the folder is made, and
    /// the old total moved to `base.txt` the first time).
    pub fn begin(out: &Path) -> std::io::Result<Self> {
        let dir = out.join("wall");
        if !dir.exists() {
            std::fs::create_dir_all(&dir)?;
            if let Some(old) = read_number(&out.join("wall_seconds.txt")) {
                atomic_write(&dir.join("base.txt"), format!("{old:.1}\n").as_bytes())
                    .map_err(std::io::Error::other)?;
            }
        }
        let start = now_s();
        let path = dir.join(format!("{:.0}-{}.txt", start * 1e3, std::process::id()));
        write_interval(&path, start, start);
        let stop = Arc::new(AtomicBool::new(false));
        let (p, s) = (path.clone(), Arc::clone(&stop));
        let ticker = std::thread::spawn(move || {
            let step = Duration::from_millis(200);
            let mut waited = Duration::ZERO;
            while !s.load(Ordering::Relaxed) {
                std::thread::sleep(step);
                waited += step;
                if waited >= TICK {
                    waited = Duration::ZERO;
                    write_interval(&p, start, now_s());
                }
            }
        });
        Ok(Self {
            path,
            start,
            stop,
            ticker: Some(ticker),
        })
    }

    /// Stop the ticker and record the end.
    pub fn finish(mut self) {
        self.stop_ticker();
    }

    fn stop_ticker(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.ticker.take() {
            let _ = t.join();
        }
        write_interval(&self.path, self.start, now_s());
    }
}

impl Drop for WallLog {
    fn drop(&mut self) {
        if self.ticker.is_some() {
            self.stop_ticker();
        }
    }
}

/// A file's first number, if any.
fn read_number(path: &Path) -> Option<f64> {
    std::fs::read_to_string(path)
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
        .filter(|x: &f64| x.is_finite() && *x >= 0.0)
}

/// Length (s) of the union of `intervals` (`[start, end]`, s).
pub(super) fn union_length(intervals: &mut [[f64; 2]]) -> f64 {
    intervals.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut total = 0.0;
    let mut current: Option<[f64; 2]> = None;
    for &[a, b] in intervals.iter() {
        if !(a.is_finite() && b.is_finite()) || b <= a {
            continue;
        }
        current = match current {
            Some([s, e]) if a <= e => Some([s, e.max(b)]),
            Some([s, e]) => {
                total += e - s;
                Some([a, b])
            }
            None => Some([a, b]),
        };
    }
    if let Some([s, e]) = current {
        total += e - s;
    }
    total
}

/// The wall time (s) of every `reproduce` call on `out` so far: the base
/// plus the union of the recorded intervals. Without `out/wall/`, the old
/// single number of `out/wall_seconds.txt` (0 without it).
pub(super) fn total(out: &Path) -> f64 {
    let dir = out.join("wall");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return read_number(&out.join("wall_seconds.txt")).unwrap_or(0.0);
    };
    let base = read_number(&dir.join("base.txt")).unwrap_or(0.0);
    let mut intervals: Vec<[f64; 2]> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "txt")
                && p.file_name().is_some_and(|n| n != "base.txt")
        })
        .filter_map(|p| {
            let text = std::fs::read_to_string(&p).ok()?;
            let mut it = text.split_whitespace().map(|t| t.parse::<f64>());
            match (it.next(), it.next()) {
                (Some(Ok(a)), Some(Ok(b))) => Some([a, b]),
                _ => None,
            }
        })
        .collect();
    base + union_length(&mut intervals)
}

/// Rewrite `out/wall_seconds.txt` with the total; returns it.
pub(super) fn record_total(out: &Path) -> f64 {
    let t = total(out);
    let _ = atomic_write(
        &out.join("wall_seconds.txt"),
        format!("{t:.1}\n").as_bytes(),
    );
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlapping_calls_count_their_common_time_once() {
        // Two calls overlapping by 5 s, a third apart, an empty and a reversed one.
        let mut iv = vec![
            [10.0, 20.0],
            [15.0, 30.0],
            [40.0, 41.5],
            [50.0, 50.0],
            [60.0, 55.0],
        ];
        assert!((union_length(&mut iv) - 21.5).abs() < 1e-12);
        let mut nested = vec![[0.0, 100.0], [10.0, 20.0], [30.0, 40.0]];
        assert!((union_length(&mut nested) - 100.0).abs() < 1e-12);
        assert_eq!(union_length(&mut []), 0.0);
    }

    #[test]
    fn the_total_keeps_the_old_number_and_adds_the_intervals() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        std::fs::write(out.join("wall_seconds.txt"), "1000.0\n").unwrap();
        // Before any log: the old number.
        assert_eq!(total(out), 1000.0);
        let log = WallLog::begin(out).unwrap();
        assert_eq!(read_number(&out.join("wall/base.txt")), Some(1000.0));
        // Two earlier calls, one killed (its last tick stands), overlapping.
        std::fs::write(out.join("wall/1-1.txt"), "100.0 160.0\n").unwrap();
        std::fs::write(out.join("wall/2-2.txt"), "130.0 190.0\n").unwrap();
        std::fs::write(out.join("wall/junk.txt"), "not a number\n").unwrap();
        log.finish();
        let t = total(out);
        // 1000 + 90 + this call's few milliseconds.
        assert!((1090.0..1091.0).contains(&t), "total {t}");
        assert!((record_total(out) - t).abs() < 0.05);
        assert_eq!(
            read_number(&out.join("wall_seconds.txt")).map(|x| x.round()),
            Some(1090.0)
        );
        // The base is copied once: a second call does not add the total again.
        let again = WallLog::begin(out).unwrap();
        again.finish();
        assert!((total(out) - t) < 1.0);
    }
}

//! Helpers shared by the test files that interrupt runs of the binary
//! (`durable.rs`, `restart.rs`): start a run, wait for its outputs, signal it.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Start `rbcflow run CONFIG --out OUT --threads 1` in the background
/// (its log discarded).
pub fn spawn_run(config: &str, out: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args([
            "run",
            config,
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "1",
        ])
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Lines of `out/history.csv` written so far (0 before it exists).
pub fn history_lines(out: &Path) -> usize {
    std::fs::read_to_string(out.join("history.csv"))
        .map(|s| s.lines().count())
        .unwrap_or(0)
}

/// Poll every `poll` until `ready()`; fails after 120 s.
pub fn wait_until(poll: Duration, ready: impl Fn() -> bool) {
    let t = Instant::now();
    while !ready() {
        assert!(t.elapsed() < Duration::from_secs(120), "no history rows");
        std::thread::sleep(poll);
    }
}

/// Send `signal` (as `kill` spells it, e.g. `-TERM`) to `child` and wait
/// for it: its exit code (none when killed by the signal).
pub fn signal_and_wait(mut child: Child, signal: &str) -> Option<i32> {
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait().unwrap().code()
}

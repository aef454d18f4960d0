//! Helpers shared by the test files that run the binary (`durable.rs`,
//! `restart.rs`, `sweep.rs`): start a run, wait for its outputs, signal it;
//! the small cell case they run.

// Each test file that includes this module uses a part of it.
#![allow(dead_code)]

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

/// The tests' small channel: 25 x 10 um at 3.2 cells/um (80 x 32 cells,
/// fast), u_max 0.075 m/s, output every 0.01 ms to `end_ms`; `time_extra`
/// goes into its `[time]` table, `rest` (more tables, the bodies) after it.
pub fn small_channel(name: &str, end_ms: f64, time_extra: &str, rest: &str) -> String {
    format!(
        r#"
[case]
name = "{name}"
[channel]
length_um = 25.0
height_um = 10.0
cells_per_um = 3.2
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = {end_ms}
output_every_ms = 0.01
{time_extra}
{rest}
"#
    )
}

/// One 100 k_b cell of s* 0.481 (the default) at the small channel's centre.
pub const SMALL_CELL: &str =
    "[[cell]]\ncenter_um = [5.0, 5.0]\nangle_deg = 45.0\nbending_multiple = 100.0";

/// The small channel with [`SMALL_CELL`].
pub fn small_cell_case(name: &str, end_ms: f64) -> String {
    small_channel(name, end_ms, "", SMALL_CELL)
}

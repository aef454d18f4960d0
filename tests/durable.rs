//! Durable runs (issue 12, the parts done): a folder holds one run's outputs,
//! signals end a run with its outputs kept and parseable, a closed pipe ends
//! output quietly, names from the config stay inside the output root, and
//! `summary.json` says which code produced it.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rbcflow"))
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every line of a CSV file has the header's number of fields; returns the rows.
fn parseable_rows(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let n = lines.next().expect("header").split(',').count();
    let mut rows = 0;
    for l in lines {
        assert_eq!(l.split(',').count(), n, "{}: bad row {l:?}", path.display());
        rows += 1;
    }
    assert!(text.ends_with('\n'), "{} ends mid-row", path.display());
    rows
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Start a long run, wait for a few history rows, send `signal`, wait.
fn interrupted_run(signal: &str) -> (tempfile::TempDir, Option<i32>) {
    let d = tempfile::tempdir().unwrap();
    let cfg = write(
        d.path(),
        "c.toml",
        &common::small_cell_case("durable", 100.0),
    );
    let out = d.path().join("out");
    let child = common::spawn_run(&cfg, &out);
    common::wait_until(Duration::from_millis(50), || {
        common::history_lines(&out) >= 4
    });
    let code = common::signal_and_wait(child, signal);
    (d, code)
}

#[test]
fn sigterm_ends_the_run_with_143_and_its_outputs() {
    let (d, code) = interrupted_run("-TERM");
    assert_eq!(code, Some(143));
    let out = d.path().join("out");
    let s = summary(&out);
    assert_eq!(s["status"], "interrupted");
    assert!(s["message"].as_str().unwrap().contains("SIGTERM"));
    assert!(parseable_rows(&out.join("history.csv")) >= 3);
    parseable_rows(&out.join("shapes.csv"));
    assert!(
        !out.join(".rbcflow.lock").exists(),
        "the lock goes with the run"
    );
}

#[test]
fn sigint_ends_the_run_with_130() {
    let (d, code) = interrupted_run("-INT");
    assert_eq!(code, Some(130));
    assert_eq!(summary(&d.path().join("out"))["status"], "interrupted");
}

/// SIGKILL gives the run no chance: the files are still parseable (whole rows)
/// and `summary.json` still says `running`.
#[test]
fn sigkill_leaves_parseable_files_and_status_running() {
    let (d, code) = interrupted_run("-KILL");
    assert_eq!(code, None);
    let out = d.path().join("out");
    assert_eq!(summary(&out)["status"], "running");
    assert!(parseable_rows(&out.join("history.csv")) >= 3);
    parseable_rows(&out.join("shapes.csv"));
}

/// A second run into a folder with another run's outputs is refused before
/// any work (exit 2), unless `--force`, which clears them.
#[test]
fn a_folder_with_another_runs_outputs_is_refused_unless_forced() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let o = out.to_str().unwrap();
    let args = ["run", "--set", "time.end_ms=0.01", "--out", o];
    let first = run(&args);
    assert!(first.status.success(), "{}", stderr(&first));
    let before = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let second = run(&args);
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    assert!(stderr(&second).contains("--force"), "{}", stderr(&second));
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        before
    );
    let forced = run(&[&args[..], &["--force"]].concat());
    assert!(forced.status.success(), "{}", stderr(&forced));
}

/// `case.name` names the default folder: it may not leave the output root.
#[test]
fn case_names_stay_inside_the_output_root() {
    for bad in ["../escape", "/abs", "", ".", "a/b"] {
        let o = run(&["run", "--check", "--set", &format!("case.name=\"{bad}\"")]);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("case.name"), "{}", stderr(&o));
    }
}

/// A reader that goes away ends the output quietly (no panic, no
/// backtrace): the pipe's read end is closed before the program writes.
#[test]
fn a_closed_pipe_ends_output_quietly() {
    for args in [
        &["presets"][..],
        &["presets", "rbc-center-s0.481-kb100"][..],
    ] {
        let mut child = bin()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        assert_ne!(o.status.code(), Some(101), "panicked");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    }
}

/// `summary.json` says which code produced the run.
#[test]
fn summary_has_the_provenance() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let o = run(&[
        "run",
        "--set",
        "time.end_ms=0.01",
        "--threads",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let p = &summary(&out)["provenance"];
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"));
    assert!(!p["git_commit"].as_str().unwrap().is_empty());
    assert!(
        p["command_line"]
            .as_array()
            .unwrap()
            .iter()
            .any(|a| a == "--threads")
    );
    assert!(p["started_utc"].as_str().unwrap().ends_with('Z'));
    assert_eq!(p["threads"], 1);
}

/// A small case with a cell and a particle: every key of the config exists.
const FUZZ_BASE: &str = r#"
[case]
name = "fuzz"
[channel]
length_um = 30.0
height_um = 10.0
cells_per_um = 1.6
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = 0.05
output_every_ms = 0.01
[[cell]]
center_um = [8.0, 5.0]
angle_deg = 10.0
[[particle]]
shape = "ellipse"
semi_axes_um = [2.0, 1.0]
center_um = [22.0, 5.0]
"#;

/// A few hundred mutated configs through `--check`: no panic, no abort, exit
/// 0 or 2 only, and a message naming a key when 2.
#[test]
fn mutated_configs_exit_0_or_2() {
    let keys = [
        "case.name",
        "channel.length_um",
        "channel.height_um",
        "channel.cells_per_um",
        "fluid.density_kg_m3",
        "fluid.viscosity_pa_s",
        "fluid.max_velocity_m_s",
        "fluid.reynolds",
        "fluid.top_wall_velocity_m_s",
        "fluid.advection",
        "time.dt_ms",
        "time.end_ms",
        "time.output_every_ms",
        "time.safety",
        "time.membrane_coupling",
        "ib.kernel",
        "output.shapes_every_ms",
        "output.checkpoint_every_ms",
        "output.fields_every_ms",
        "fluid.frame",
        "fluid.frame_velocity_m_s",
        "cell.0.center_um",
        "cell.0.angle_deg",
        "cell.0.swelling_ratio",
        "cell.0.bending_multiple",
        "cell.0.nodes",
        "cell.0.radius_um",
        "cell.0.k_l",
        "cell.0.k_s",
        "cell.0.initial_shape",
        "particle.0.shape",
        "particle.0.semi_axes_um",
        "particle.0.radius_um",
        "particle.0.center_um",
        "particle.0.motion",
        "particle.0.coupling",
        "nonsense.key",
    ];
    let values = [
        "0",
        "-1",
        "1e308",
        "-1e308",
        "1e-308",
        "nan",
        "inf",
        "\"\"",
        "\"abc\"",
        "[]",
        "[1e30, 1e30]",
        "[-5.0, 5.0]",
        "true",
        "1e20",
        "3",
        "0.5",
        "{}",
        "[1, 2, 3]",
        // Plausible values, so that many configs get through to the deeper checks.
        "1.0",
        "2.0",
        "5.0",
        "10.0",
        "0.1",
        "[10.0, 4.0]",
        "[3.0, 1.5]",
        "\"explicit\"",
        "\"disk\"",
        "\"horizontal\"",
        "\"circle\"",
        "1000.0",
        "0.001",
    ];
    let d = tempfile::tempdir().unwrap();
    let cfg = write(d.path(), "fuzz.toml", FUZZ_BASE);
    let mut seed = 12345u64;
    let mut next = |n: usize| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) as usize) % n
    };
    let (mut zeros, mut twos) = (0, 0);
    for _ in 0..200 {
        let mut args = vec!["run".to_string(), cfg.clone(), "--check".into()];
        for _ in 0..1 + next(2) {
            args.push("--set".into());
            args.push(format!(
                "{}={}",
                keys[next(keys.len())],
                values[next(values.len())]
            ));
        }
        let o = bin().args(&args).output().unwrap();
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        match o.status.code() {
            Some(0) => zeros += 1,
            Some(2) => {
                twos += 1;
                assert!(err.contains("error"), "{args:?}: {err}");
            }
            c => panic!("{args:?}: exit {c:?}: {err}"),
        }
    }
    eprintln!("fuzz: {zeros} accepted, {twos} refused");
    // Measured: 15 accepted, 185 refused (most values are nasty on purpose).
    assert!(twos > 100 && zeros >= 8, "a mix of good and bad input");
}

/// The automatic explicit dt is refused for a cell stiffer than the
/// estimate covers (exit 2, the key named, before any work); the default
/// (trapezoidal) coupling runs it.
#[test]
fn stiff_cells_are_refused_for_the_automatic_explicit_dt() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write(
        d.path(),
        "c.toml",
        &common::small_cell_case("durable", 100.0),
    );
    let out = d.path().join("out");
    let o = run(&[
        "run",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.membrane_coupling=explicit",
        "--set",
        "cell.0.bending_multiple=3000",
        "--set",
        "time.end_ms=0.02",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cell.0.bending_multiple") && stderr(&o).contains("2000"),
        "{}",
        stderr(&o)
    );
    assert!(!out.join("history.csv").exists(), "no work done");
    let o = run(&[
        "run",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "cell.0.bending_multiple=1e6",
        "--set",
        "time.end_ms=0.2",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(summary(&out)["status"], "completed");
}

/// A resolved config reruns as is, also with `time.safety = 1` and the
/// explicit coupling (its stability estimate is probed at the same dt
/// either way): the same history, byte for byte.
#[test]
fn a_resolved_config_at_safety_one_reruns_as_is() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write(
        d.path(),
        "c.toml",
        &common::small_cell_case("durable", 100.0),
    );
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let o = run(&[
        "run",
        &cfg,
        "--out",
        a.to_str().unwrap(),
        "--set",
        "time.membrane_coupling=explicit",
        "--set",
        "time.safety=1.0",
        "--set",
        "time.end_ms=0.01",
        "--threads",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let resolved = a.join("config.toml");
    let o = run(&[
        "run",
        resolved.to_str().unwrap(),
        "--out",
        b.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let read = |p: &Path| std::fs::read(p.join("history.csv")).unwrap();
    assert_eq!(read(&a), read(&b));
}

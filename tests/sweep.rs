//! `rbcflow sweep`: a tiny 4-point sweep runs with `--jobs 2` and is
//! collected; `--dry-run` lists it; an interrupted sweep, run again, runs
//! only what is missing; `--task` runs one point; a bad key exits 2 naming
//! it; a failing point does not stop the others.

mod common;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rbcflow"))
}

fn rbcflow(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A spec of 2 x 2 points ending at `end_ms`, with `axis2` as the second
/// axis's key; returns its path.
fn spec(dir: &Path, end_ms: f64, axis2: &str) -> String {
    std::fs::write(
        dir.join("base.toml"),
        common::small_cell_case("sweep-test", 0.1),
    )
    .unwrap();
    let text = format!(
        r#"
[sweep]
name = "t"
base_config = "base.toml"
set = ["time.end_ms={end_ms}"]
[axes]
"cell.0.swelling_ratio" = [0.5, 0.9]
"{axis2}" = {{ values = [1, 100] }}
"#
    );
    let p = dir.join("spec.toml");
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

const NAMES: [&str; 4] = [
    "swelling_ratio=0.5,bending_multiple=1",
    "swelling_ratio=0.5,bending_multiple=100",
    "swelling_ratio=0.9,bending_multiple=1",
    "swelling_ratio=0.9,bending_multiple=100",
];

fn point(out: &Path, k: usize) -> PathBuf {
    out.join("points").join(NAMES[k])
}

fn status(out: &Path, k: usize) -> String {
    std::fs::read_to_string(point(out, k).join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["status"].as_str().map(str::to_string))
        .unwrap_or_else(|| "missing".into())
}

#[test]
fn a_sweep_runs_with_two_jobs_and_is_collected() {
    let d = tempfile::tempdir().unwrap();
    let s = spec(d.path(), 0.1, "cell.0.bending_multiple");
    let out = d.path().join("out");
    let o = out.to_str().unwrap();
    let r = rbcflow(&["sweep", &s, "--out", o, "--jobs", "2"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    for k in 0..4 {
        assert_eq!(status(&out, k), "completed", "point {k}");
        let cfg = std::fs::read_to_string(point(&out, k).join("config.toml")).unwrap();
        assert!(cfg.contains("end_ms = 0.1"), "{cfg}");
    }
    let listing: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("points.json")).unwrap()).unwrap();
    assert_eq!(listing["points"].as_array().unwrap().len(), 4);
    assert_eq!(listing["points"][3]["name"], NAMES[3]);
    // Again: nothing to do.
    let r = rbcflow(&["sweep", &s, "--out", o, "--jobs", "2"]);
    assert_eq!(r.status.code(), Some(0));
    assert_eq!(
        stderr(&r).matches("skip (completed)").count(),
        4,
        "{}",
        stderr(&r)
    );

    let r = rbcflow(&["sweep", &s, "--out", o, "--collect"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
    let mut rows = csv::Reader::from_reader(csv.as_bytes());
    let head = rows.headers().unwrap().clone();
    for col in [
        "index",
        "name",
        "cell.0.swelling_ratio",
        "cell.0.bending_multiple",
        "status",
        "wall_seconds",
        "outcome",
        "settled",
        "area_drift_percent",
        "min_wall_gap_um",
    ] {
        assert!(head.iter().any(|h| h == col), "no column {col}: {head:?}");
    }
    let rows: Vec<csv::StringRecord> = rows.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 4);
    let st = head.iter().position(|h| h == "status").unwrap();
    assert!(rows.iter().all(|r| &r[st] == "completed"), "{csv}");
    assert_eq!(&rows[2][1], NAMES[2]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("table.json")).unwrap()).unwrap();
    assert_eq!(json["rows"].as_array().unwrap().len(), 4);
    assert_eq!(json["rows"][1]["cell.0.bending_multiple"], 100);
    let html = std::fs::read_to_string(out.join("map.html")).unwrap();
    assert!(
        html.contains("<svg") && html.contains("<table>"),
        "inline map and table"
    );
    assert!(out.join("map.svg").exists() && out.join("map.png").exists());
}

#[test]
fn a_dry_run_lists_the_points_and_runs_nothing() {
    let d = tempfile::tempdir().unwrap();
    let s = spec(d.path(), 0.1, "cell.0.bending_multiple");
    let out = d.path().join("out");
    let r = rbcflow(&["sweep", &s, "--out", out.to_str().unwrap(), "--dry-run"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let text = String::from_utf8_lossy(&r.stdout).into_owned();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 5, "{text}");
    for (k, name) in NAMES.iter().enumerate() {
        assert!(
            lines[k].trim_start().starts_with(&format!("{k}  {name}")),
            "{}",
            lines[k]
        );
        assert!(lines[k].contains("steps"), "{}", lines[k]);
    }
    assert!(lines[4].starts_with("total: 4 points"), "{}", lines[4]);
    assert!(!out.exists(), "a dry run writes nothing");
}

#[test]
fn an_interrupted_sweep_finishes_only_what_is_missing() {
    let d = tempfile::tempdir().unwrap();
    let s = spec(d.path(), 1.0, "cell.0.bending_multiple");
    let out = d.path().join("out");
    let o = out.to_str().unwrap();
    let child = bin()
        .args(["sweep", &s, "--out", o, "--jobs", "1"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while status(&out, 0) != "completed" {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "point 0 never completed"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let first = std::fs::read_to_string(point(&out, 0).join("summary.json")).unwrap();
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let code = child.wait_with_output().unwrap().status.code();
    let left: Vec<String> = (0..4).map(|k| status(&out, k)).collect();
    // The sweep passes the signal on and exits as a run does (unless it
    // had finished meanwhile).
    if left.iter().any(|s| s != "completed") {
        assert_eq!(code, Some(130), "{left:?}");
    }
    let r = rbcflow(&["sweep", &s, "--out", o, "--jobs", "2"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let log = stderr(&r);
    assert!(
        log.contains(&format!("point 0/4 {}: skip (completed)", NAMES[0])),
        "{log}"
    );
    let started = log.matches(": start\n").count() + log.matches(": resume\n").count();
    let missing = left.iter().filter(|s| *s != "completed").count();
    assert_eq!(
        started, missing,
        "only the missing points run: {left:?}\n{log}"
    );
    if left[1] == "interrupted" {
        assert!(log.contains(&format!("{}: resume", NAMES[1])), "{log}");
    }
    // The finished point was not run again.
    let again = std::fs::read_to_string(point(&out, 0).join("summary.json")).unwrap();
    assert_eq!(first, again);
    assert!((0..4).all(|k| status(&out, k) == "completed"));
}

#[test]
fn a_task_runs_one_point_in_process() {
    let d = tempfile::tempdir().unwrap();
    let s = spec(d.path(), 0.05, "cell.0.bending_multiple");
    let out = d.path().join("out");
    let o = out.to_str().unwrap();
    let r = rbcflow(&["sweep", &s, "--out", o, "--task", "2"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert_eq!(status(&out, 2), "completed");
    assert_eq!(status(&out, 1), "missing");
    let r = rbcflow(&["sweep", &s, "--out", o, "--task", "2"]);
    assert_eq!(r.status.code(), Some(0));
    assert!(stderr(&r).contains("skip (completed)"), "{}", stderr(&r));
    let r = rbcflow(&["sweep", &s, "--out", o, "--task", "4"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(stderr(&r).contains("4 points"), "{}", stderr(&r));
    // Collected with the others missing.
    let r = rbcflow(&["sweep", &s, "--out", o, "--collect"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    assert_eq!(csv.matches(",missing,").count(), 3, "{csv}");
}

#[test]
fn a_bad_key_exits_2_naming_it_before_anything_runs() {
    let d = tempfile::tempdir().unwrap();
    let s = spec(d.path(), 0.05, "cell.0.bending_multipl");
    let out = d.path().join("out");
    for extra in [&["--jobs", "2"][..], &["--dry-run"], &["--slurm"]] {
        let mut args = vec!["sweep", &s, "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let r = rbcflow(&args);
        assert_eq!(r.status.code(), Some(2), "{extra:?}: {}", stderr(&r));
        assert!(
            stderr(&r).contains("`cell.0.bending_multipl`"),
            "{extra:?}: {}",
            stderr(&r)
        );
        assert!(!out.join("points").exists(), "nothing ran");
        assert!(!out.join("points.json").exists(), "nothing written");
    }
    // A bad spec key too.
    std::fs::write(d.path().join("bad.toml"), "[sweep]\nname = \"t\"\nbase = \"couette\"\ncombine = \"zap\"\n[axes]\n\"time.end_ms\" = [1]\n").unwrap();
    let r = rbcflow(&[
        "sweep",
        d.path().join("bad.toml").to_str().unwrap(),
        "--dry-run",
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(stderr(&r).contains("zap"), "{}", stderr(&r));
}

#[test]
fn a_failing_point_does_not_stop_the_others() {
    let d = tempfile::tempdir().unwrap();
    let s = spec(d.path(), 0.05, "cell.0.bending_multiple");
    let out = d.path().join("out");
    // Point 1's folder is locked by a live process (this test): its run
    // refuses it (exit 2).
    let p1 = point(&out, 1);
    std::fs::create_dir_all(&p1).unwrap();
    std::fs::write(
        p1.join(".rbcflow.lock"),
        format!("pid {}", std::process::id()),
    )
    .unwrap();
    let r = rbcflow(&["sweep", &s, "--out", out.to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    assert!(stderr(&r).contains("FAILED (exit 2"), "{}", stderr(&r));
    for k in [0, 2, 3] {
        assert_eq!(status(&out, k), "completed", "point {k}");
    }
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("status.json")).unwrap()).unwrap();
    assert_eq!(st[1]["result"], "failed");
    assert_eq!(st[1]["exit_code"], 2);
}

#[test]
fn slurm_writes_the_array_script_and_a_missing_sbatch_is_named() {
    let d = tempfile::tempdir().unwrap();
    let s = spec(d.path(), 0.05, "cell.0.bending_multiple");
    let out = d.path().join("out");
    let o = out.to_str().unwrap();
    let r = rbcflow(&["sweep", &s, "--out", o, "--slurm", "--max-concurrent", "2"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let script = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-3%2\n",
        "#SBATCH --cpus-per-task=1\n",
        "#SBATCH --signal=B:TERM@120\n",
        "#SBATCH --requeue\n",
    ] {
        assert!(script.contains(line), "{line}: {script}");
    }
    assert!(
        script.contains(&format!("--out '{o}' --task \"$SLURM_ARRAY_TASK_ID\"")),
        "{script}"
    );
    assert!(script.contains("\nexec '/"), "{script}");
    assert!(out.join("slurm").is_dir() && out.join("points.json").exists());
    let r = bin()
        .args(["sweep", &s, "--out", o, "--slurm", "--submit"])
        .env("PATH", d.path())
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("`sbatch` is not on PATH"),
        "{}",
        stderr(&r)
    );
    let r = rbcflow(&["sweep", &s, "--out", o, "--slurm", "--time-per-run", "1:00"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(stderr(&r).contains("--time-per-run"), "{}", stderr(&r));
}

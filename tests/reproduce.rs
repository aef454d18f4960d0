//! `rbcflow reproduce --quick` end to end: every case at two dt levels,
//! the classification and verdicts, the results and tables; a rerun does
//! nothing; `rbcflow classify` agrees with the results file.

use std::path::Path;
use std::process::Command;

fn rbcflow(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args(args)
        .output()
        .expect("rbcflow runs")
}

fn results(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap()
}

/// Copy `files` of the committed reproduction run `case`/`level` into
/// `out/runs/<as_case>/<level>` (a run folder that a test's OUT holds).
fn copy_committed_run(out: &Path, case: &str, level: &str, as_case: &str, files: &[&str]) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs/reproduction/runs")
        .join(case)
        .join(level);
    let dst = out.join("runs").join(as_case).join(level);
    std::fs::create_dir_all(&dst).unwrap();
    for f in files {
        std::fs::copy(src.join(f), dst.join(f)).unwrap();
    }
}

#[test]
fn quick_reproduction_runs_every_case_at_two_levels_and_reruns_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("repro");
    let o = out.to_str().unwrap();
    let quick = [
        "reproduce",
        "--quick",
        "--levels",
        "2",
        "--jobs",
        "2",
        "--out",
        o,
    ];
    let r = rbcflow(&quick);
    let log = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(0), "{log}");
    let res = results(&out);
    let cases = res["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 26);
    for c in cases {
        let levels = c["levels"].as_array().unwrap();
        assert_eq!(levels.len(), 2, "{}", c["name"]);
        assert_eq!(levels[0]["divisor"], 1);
        assert_eq!(levels[1]["divisor"], 2);
        // dt/2 is half of dt to rounding.
        let (d1, d2) = (
            levels[0]["dt_ms"].as_f64().unwrap(),
            levels[1]["dt_ms"].as_f64().unwrap(),
        );
        assert!((d1 / d2 - 2.0).abs() < 1e-12, "{}", c["name"]);
        let v = c["assessment"]["verdict"].as_str().unwrap();
        assert!(
            ["agrees", "partly", "disagrees", "not-converged"].contains(&v),
            "{v}"
        );
    }
    let md = std::fs::read_to_string(out.join("tables.md")).unwrap();
    assert!(md.contains("### Cell on the centreline") && md.contains("rbc-wide-s0.9-kb100"));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.matches("<svg").count() >= 7,
        "a figure per group at least"
    );
    for c in cases {
        assert!(html.contains(c["name"].as_str().unwrap()));
    }
    assert!(out.join("figures").join("cellcentre-history.png").exists());
    // A rerun finds every run finished.
    let r = rbcflow(&quick);
    let log = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(0), "{log}");
    assert!(log.contains("52 runs, 0 to do"), "{log}");
    // classify on a run folder gives the outcome results.json holds.
    let case = &cases[0];
    let name = case["name"].as_str().unwrap();
    let run = out.join("runs").join(name).join("dt1");
    let r = rbcflow(&["classify", "--json", run.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(0));
    let cl: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(
        cl[0]["outcome"],
        case["levels"][0]["classification"]["outcome"]
    );
}

/// A `--only` call reports every case that has runs in OUT, not only its
/// selection: with a committed cell run (dt and dt/2) copied into a fresh
/// OUT, `--report-only --only particle-center-elliptic` keeps the cell case
/// in results.json (at both of its levels) besides the selected one, and the
/// same-gradient 20 um case that has a run (the call asks for the other
/// drive), and no case without runs.
#[test]
fn only_keeps_the_other_cases_with_runs_in_the_report() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    let case = "rbc-center-s0.481-kb0.1";
    let wide = "rbc-wide-s0.9-kb100-same-gradient";
    let files = ["history.csv", "shapes.csv", "summary.json", "config.toml"];
    for level in ["dt1", "dt2"] {
        copy_committed_run(out, case, level, case, &files);
    }
    // A run of the other 20 um drive's case (its data stand in): kept
    // although this call asks for the default drive.
    copy_committed_run(out, case, "dt1", wide, &files);
    let o = rbcflow(&[
        "reproduce",
        "--out",
        out.to_str().unwrap(),
        "--report-only",
        "--only",
        "particle-center-elliptic",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = results(out);
    let names: Vec<&str> = v["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    // All 26 cases of the default drive (those without runs "not run", as
    // in a call without `--only`) and the other drive's case with a run.
    assert_eq!(names.len(), 27, "{names:?}");
    assert!(
        names.contains(&case)
            && names.contains(&wide)
            && names.contains(&"particle-center-elliptic")
            && names.contains(&"particle-wide-biconcave")
            && !names.contains(&"rbc-wide-s0.481-kb100-same-gradient"),
        "{names:?}"
    );
    let tables = std::fs::read_to_string(out.join("tables.md")).unwrap();
    let row = tables
        .lines()
        .find(|l| l.contains("particle-wide-biconcave"))
        .unwrap_or_else(|| panic!("no particle-wide-biconcave row:\n{tables}"));
    assert!(row.ends_with("| not run | **not run** |"), "{row}");
    assert!(tables.contains("25 not run"), "{tables}");
    let cell = v["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == case)
        .unwrap();
    assert_eq!(
        cell["levels"].as_array().map(|l| l.len()),
        Some(2),
        "{cell}"
    );
}

#[test]
fn bad_reproduce_options_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("x");
    for (args, key) in [
        (vec!["--levels", "4"], "--levels"),
        (vec!["--jobs", "0"], "--jobs"),
        (vec!["--only", "no-such-case"], "--only"),
        (vec!["--wide-drive", "fast"], "--wide-drive"),
    ] {
        let mut a = vec!["reproduce", "--quick", "--out", o.to_str().unwrap()];
        a.extend(args);
        let r = rbcflow(&a);
        assert_eq!(r.status.code(), Some(2), "{a:?}");
        assert!(String::from_utf8_lossy(&r.stderr).contains(key), "{a:?}");
        assert!(!o.join("runs").exists(), "{a:?} made runs");
    }
}

/// `--dry-run` lists each run's state in OUT (finished runs with where they
/// stand and nothing left, missing ones as new) and runs nothing.
#[test]
fn dry_run_lists_the_runs_and_where_each_stands() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    let case = "rbc-center-s0.481-kb0.1";
    for level in ["dt1", "dt2"] {
        copy_committed_run(
            out,
            case,
            level,
            case,
            &["history.csv", "summary.json", "config.toml"],
        );
    }
    let o = rbcflow(&[
        "reproduce",
        "--out",
        out.to_str().unwrap(),
        "--only",
        case,
        "--levels",
        "3",
        "--dry-run",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4, "{text}");
    for l in &lines[..2] {
        assert!(
            l.contains("at 50.0 ms (finished)") && l.ends_with("about 0s left"),
            "{l}"
        );
    }
    for l in &lines[..2] {
        assert!(l.contains("at its measured "), "{l}");
    }
    // The new dt/4 run is planned at dt/2's measured rate, twice the steps.
    assert!(
        lines[2].contains("dt/4")
            && lines[2].contains("; new, target 50 ms")
            && lines[2].contains("(dt/2's measured, scaled)"),
        "{}",
        lines[2]
    );
    assert!(
        lines[3].starts_with("3 runs;") && lines[3].contains("left as things stand"),
        "{}",
        lines[3]
    );
    // Nothing ran: no dt/4 folder, no report.
    assert!(
        !out.join("runs")
            .join(case)
            .join("dt4")
            .join("history.csv")
            .exists()
    );
    assert!(!out.join("report.html").exists());
}

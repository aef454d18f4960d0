//! The command line: bad input gives exit code 2 and names the key; a run
//! writes its outputs; the paper's channel reaches its Poiseuille profile.

use std::path::Path;
use std::process::{Command, Output};

fn rbcflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const SMALL: &str = r#"
[channel]
length_um = 20.0
height_um = 10.0
cells_per_um = 1.6
[fluid]
reynolds = 0.4167
[time]
end_ms = 0.05
output_every_ms = 0.01
"#;

fn write_config(dir: &Path, text: &str) -> String {
    let p = dir.join("case.toml");
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// Run `SMALL` with `--set` overrides and expect exit 2 with `key` in the message.
fn rejects(sets: &[&str], key: &str) {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), SMALL);
    let out = d.path().join("out");
    let mut args = vec!["run", cfg.as_str(), "--out", out.to_str().unwrap()];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let o = rbcflow(&args);
    assert_eq!(o.status.code(), Some(2), "sets {sets:?}: {}", stderr(&o));
    assert!(
        stderr(&o).contains(key),
        "sets {sets:?}: message {:?} lacks {key}",
        stderr(&o)
    );
    assert!(!out.join("summary.json").exists(), "no work may start");
}

#[test]
fn bad_inputs_exit_2_naming_the_key() {
    rejects(&["fluid.colour=3"], "`fluid.colour`");
    rejects(&["time.end_ms=abc"], "`time.end_ms`");
    rejects(
        &["cell=[{center_um=[5.0,5.0], nodes=-3}]"],
        "`cell.0.nodes`",
    );
    rejects(&["time.dt_ms=1.0"], "time.dt_ms");
    rejects(&["fluid.density_kg_m3=-1"], "fluid.density_kg_m3");
    rejects(&["fluid.viscosity_pa_s=0"], "fluid.viscosity_pa_s");
    rejects(&["channel.length_um=20.3"], "channel.length_um");
    rejects(&["channel.height_um=0"], "channel.height_um");
    rejects(&["fluid.max_velocity_m_s=0.1"], "conflicting drives");
    rejects(&["time.end_ms=-1"], "time.end_ms");
    rejects(&["ib.kernel=\"gauss\""], "ib.kernel");
    rejects(
        &["time.membrane_coupling=\"magic\""],
        "time.membrane_coupling",
    );
    rejects(&["cell=[{center_um=[5.0,1.0]}]"], "cell.0.center_um");
    rejects(
        &["cell=[{center_um=[5.0,5.0], swelling_ratio=1.5}]"],
        "cell.0.swelling_ratio",
    );
    rejects(
        &["particle=[{shape=\"disk\", center_um=[5.0,5.0]}]"],
        "particle.0.radius_um",
    );
    rejects(
        &["particle=[{shape=\"disk\", radius_um=6.0, center_um=[5.0,5.0]}]"],
        "particle.0",
    );
    rejects(
        &["particle=[{shape=\"cube\", center_um=[5.0,5.0]}]"],
        "particle.0.shape",
    );
}

#[test]
fn a_missing_drive_is_rejected() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), &SMALL.replace("reynolds = 0.4167", ""));
    let o = rbcflow(&["run", &cfg, "--out", d.path().join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no drive"), "{}", stderr(&o));
}

#[test]
fn unknown_presets_and_files_exit_2() {
    let o = rbcflow(&["run", "--preset", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown preset"));
    let o = rbcflow(&["run", "/no/such/file.toml"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_run_writes_its_outputs_and_the_resolved_config_reruns() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), SMALL);
    let out = d.path().join("out");
    let o = rbcflow(&[
        "run",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.end_ms=0.02",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    for key in [
        "steps",
        "dt_ms",
        "end_ms",
        "wall_seconds",
        "nx",
        "ny",
        "reynolds",
        "max_velocity_m_s",
    ] {
        assert!(summary.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(summary["nx"], 32);
    let profile = std::fs::read_to_string(out.join("profile.csv")).unwrap();
    assert!(profile.starts_with("y_um,u_m_s\n"));
    assert_eq!(profile.lines().count(), 1 + 16);
    // The resolved config has every default and the chosen dt, and reruns as is.
    let resolved = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(
        resolved.contains("dt_ms") && resolved.contains("density_kg_m3"),
        "{resolved}"
    );
    assert!(
        resolved.contains("end_ms = 0.02"),
        "--set is kept: {resolved}"
    );
    let out2 = d.path().join("out2");
    let o = rbcflow(&[
        "run",
        out.join("config.toml").to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let p2 = std::fs::read_to_string(out2.join("profile.csv")).unwrap();
    assert_eq!(profile, p2, "deterministic rerun");
    assert!(!out.join("profile.csv.tmp").exists());
}

#[test]
fn presets_are_listed_and_printable() {
    let o = rbcflow(&["presets"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for name in [
        "rbc-center-s0.481-kb100",
        "rbc-offcenter-s0.9-kb0.1",
        "rbc-wide-s0.9-kb100",
        "particle-constrained-biconcave",
        "particle-wide-elliptic",
    ] {
        assert!(text.contains(name), "{name} missing");
    }
    let o = rbcflow(&["presets", "rbc-center-s0.481-kb100"]);
    let cfg = String::from_utf8_lossy(&o.stdout);
    assert!(cfg.contains("bending_multiple = 100.0"), "{cfg}");
    // Every listed preset prints a config that parses back to the very
    // preset (the printed TOML loses nothing), and the list is complete.
    let names = rbcflow::presets::names();
    let listed: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(listed, names, "the list is the library's");
    for name in &names {
        let o = rbcflow(&["presets", name]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let printed = String::from_utf8_lossy(&o.stdout);
        let parsed = rbcflow::config::Config::from_toml_with_overrides(&printed, &[])
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(parsed, rbcflow::presets::get(name).unwrap(), "{name}");
    }
    let o = rbcflow(&["presets", "no-such-preset"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn bench_json_has_the_fields() {
    let o = rbcflow(&[
        "bench", "--nx", "64", "--ny", "16", "--steps", "3", "--reps", "3", "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "nx",
        "ny",
        "threads",
        "ms_per_step",
        "fft_floor_ms",
        "ratio_to_floor",
    ] {
        assert!(v.get(key).is_some(), "bench lacks {key}");
    }
    // The fields are what was asked.
    assert_eq!((v["nx"].as_u64(), v["ny"].as_u64()), (Some(64), Some(16)));
    assert_eq!(
        (v["steps"].as_u64(), v["reps"].as_u64()),
        (Some(3), Some(3))
    );
    let (ms, floor, ratio) = (
        v["ms_per_step"].as_f64().unwrap(),
        v["fft_floor_ms"].as_f64().unwrap(),
        v["ratio_to_floor"].as_f64().unwrap(),
    );
    // The ratio is the median of per-repetition ratios (each step against
    // the floor timed right after it), not the ratio of the medians.
    assert!(
        ms > 0.0 && floor > 0.0 && ratio.is_finite() && ratio > 0.0,
        "{v}"
    );
}

/// `bench --particle-ms`: both particle couplings of
/// `particle-center-elliptic` timed in one process, each at its own step
/// (the constraint's default 4.17e-7 s, the projection's K = 16 3.26e-7 s),
/// with the ratios; a list of thread counts is refused.
#[test]
fn bench_particle_times_both_couplings() {
    let o = rbcflow(&["bench", "--particle-ms", "0.005", "--reps", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["couplings"].as_array().expect("couplings");
    assert_eq!(rows.len(), 3);
    let dt: Vec<f64> = rows.iter().map(|r| r["dt_s"].as_f64().unwrap()).collect();
    // The steps the couplings use (exact to the printed digits); the reused
    // solve is the constraint at its step, with its statistics.
    assert!(
        (dt[0] - 4.1667e-7).abs() < 1e-11 && (dt[1] - 3.2552e-7).abs() < 1e-11,
        "{dt:?}"
    );
    assert_eq!(dt[2], dt[0]);
    assert_eq!(rows[2]["coupling"], "constraint, reused");
    assert!(
        rows[2]["constraint_solve"]["steps"].as_u64() > Some(0),
        "{}",
        rows[2]
    );
    for r in rows {
        let (per, fl) = (
            r["wall_s_per_ms"].as_f64().unwrap(),
            r["step_in_fluid_steps"].as_f64().unwrap(),
        );
        assert!(per > 0.0 && fl > 0.0, "{r}");
    }
    assert_eq!(rows[1]["speedup_vs_projection"].as_f64(), Some(1.0));
    let o = rbcflow(&["bench", "--particle-ms", "0.005", "--threads", "1,2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn bench_compares_thread_counts_in_one_run() {
    let o = rbcflow(&[
        "bench",
        "--nx",
        "64",
        "--ny",
        "16",
        "--steps",
        "3",
        "--reps",
        "3",
        "--threads",
        "1,2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    for (v, t) in lines.iter().zip([1, 2]) {
        assert_eq!(v["threads"], t);
        assert!(v["speedup_vs_first"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(lines[0]["speedup_vs_first"], 1.0);
    let bad = rbcflow(&["bench", "--threads", "1,0"]);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
}

/// The paper's channel (100 x 10 um, 640 x 64, Re = 0.4167) from rest reaches
/// u_max = 0.075 m/s within 0.025 % in profile.csv.
#[test]
fn the_paper_channel_reaches_its_poiseuille_maximum() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = rbcflow(&[
        "run",
        "--preset",
        "channel-poiseuille",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.end_ms=0.5",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let profile = std::fs::read_to_string(out.join("profile.csv")).unwrap();
    let umax = profile
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap())
        .fold(f64::MIN, f64::max);
    assert_eq!(profile.lines().count(), 65);
    eprintln!("u_max {umax} m/s ({:+e} relative)", umax / 0.075 - 1.0);
    // The start-up's remaining transient and the cell-centre sampling of the
    // profile: measured 0.075006 m/s (+8.0e-5; the CSV keeps 6 decimals,
    // 1.3e-5 relative); bound 2.5e-4 (3.1x).
    assert!((umax - 0.075).abs() / 0.075 < 2.5e-4, "u_max {umax}");
}

/// A run that blows up stops with status "diverged", exit code 3, and keeps its outputs.
#[test]
fn a_diverging_run_exits_3_and_keeps_its_outputs() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(
        d.path(),
        &format!(
            "{SMALL}\n[[cell]]\ncenter_um = [5.0, 5.0]\nangle_deg = 45.0\nbending_multiple = 100.0\n"
        ),
    );
    let out = d.path().join("out");
    let o = rbcflow(&[
        "run",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.membrane_coupling=\"explicit\"",
        "--set",
        "time.dt_ms=2e-3",
        "--set",
        "time.skip_stability_check=true",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: dt"), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "diverged");
    assert!(summary["message"].as_str().unwrap().contains("cell0"));
    for f in ["config.toml", "history.csv", "shapes.csv", "profile.csv"] {
        assert!(out.join(f).exists(), "{f} kept");
    }
}

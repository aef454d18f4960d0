//! ParaView field outputs (issue 12): `output.fields_every_ms` writes the
//! flow (`.vti`), the membranes and particle outlines (`.vtp`) and the
//! collection `fields.pvd`; VTK's own readers (Python `vtk`, Debian's
//! `python3-vtk9`, with `python3-numpy`; `.ci/run` installs both) read them back and
//! `tests/vtk_read.py` measures them against the run's CSV outputs.
//!
//! Without a Python that imports `vtk` these tests fail, they do not skip.

use std::path::Path;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rbcflow"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A Python that imports `vtk`: `$RBCFLOW_PYTHON`, else `python3`, else
/// `/usr/bin/python3` (Debian's, where `python3-vtk9` installs, when a
/// `python3` earlier on the PATH is another one).
fn python() -> String {
    let mut tried = vec![];
    let candidates: Vec<String> = std::env::var("RBCFLOW_PYTHON")
        .into_iter()
        .chain(["python3".to_string(), "/usr/bin/python3".to_string()])
        .collect();
    for py in candidates {
        let ok = Command::new(&py)
            .args(["-c", "import vtk, numpy"])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            return py;
        }
        tried.push(py);
    }
    panic!(
        "no Python with the vtk and numpy modules (tried {tried:?}): install them with \
         `apt-get install -y python3-vtk9 python3-numpy` (.ci/run does), or set RBCFLOW_PYTHON"
    );
}

/// Run `tests/vtk_read.py` on a run folder; its JSON.
fn read_back(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/vtk_read.py");
    let o = Command::new(python())
        .arg(&script)
        .arg(dir)
        .args(extra)
        .output()
        .expect("python runs");
    assert!(
        o.status.success(),
        "vtk_read.py failed:\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
    serde_json::from_slice(&o.stdout).expect("vtk_read.py prints JSON")
}

/// Run `text` into `dir/name` with `sets` on one thread; the output folder.
fn run(dir: &Path, name: &str, text: &str, sets: &[&str]) -> std::path::PathBuf {
    run_on(dir, name, text, sets, 1)
}

/// The same on `threads` threads.
fn run_on(dir: &Path, name: &str, text: &str, sets: &[&str], threads: usize) -> std::path::PathBuf {
    let cfg = dir.join(format!("{name}.toml"));
    std::fs::write(&cfg, text).unwrap();
    let out = dir.join(name);
    let mut args = vec![
        "run".to_string(),
        cfg.to_string_lossy().into_owned(),
        "--out".into(),
        out.to_string_lossy().into_owned(),
        "--threads".into(),
        threads.to_string(),
    ];
    for s in sets {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    let o = bin().args(&args).output().expect("binary runs");
    assert!(o.status.success(), "{name}: {}", stderr(&o));
    out
}

/// A cell in a small channel: 80 x 32 cells, 0.2 ms, fields every 0.05 ms.
const CELL: &str = r#"
[case]
name = "vtk-cell"
[channel]
length_um = 25.0
height_um = 10.0
cells_per_um = 3.2
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = 0.2
output_every_ms = 0.05
[output]
fields_every_ms = 0.05
[[cell]]
center_um = [5.0, 5.0]
angle_deg = 45.0
bending_multiple = 100.0
"#;

/// A free ellipse that crosses the periodic end of the box (x 22 -> ~36 um).
const PARTICLE: &str = r#"
[case]
name = "vtk-particle"
[channel]
length_um = 25.0
height_um = 10.0
cells_per_um = 1.6
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = 0.2
output_every_ms = 0.05
[output]
fields_every_ms = 0.1
[[particle]]
shape = "ellipse"
semi_axes_um = [2.0, 1.0]
center_um = [22.0, 5.0]
"#;

/// Fluid alone, from rest to the steady Poiseuille flow (the slowest mode
/// decays as exp(-pi^2 nu t / H^2), e^-100 by 1 ms).
const POISEUILLE: &str = r#"
[case]
name = "vtk-poiseuille"
[channel]
length_um = 20.0
height_um = 10.0
cells_per_um = 3.2
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = 1.0
output_every_ms = 0.5
[output]
fields_every_ms = 0.5
"#;

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn cell_fields_read_back_with_vtk_and_match_the_csv_outputs() {
    let d = tempfile::tempdir().unwrap();
    let out = run(d.path(), "cell", CELL, &[]);
    let r = read_back(&out, &[]);
    // Output times 0, 0.05, ..., 0.2 ms: five, each with the flow and the cell.
    let times: Vec<f64> = r["pvd_times_ms"]
        .as_array()
        .unwrap()
        .iter()
        .map(f)
        .collect();
    assert_eq!(times, [0.0, 0.05, 0.1, 0.15, 0.2], "{r}");
    assert_eq!(r["pvd_entries"], 10);
    assert_eq!(r["flow_files"], 5);
    assert_eq!(r["pvd_parts"], serde_json::json!([0, 1]));
    assert_eq!((r["nx"].as_u64(), r["ny"].as_u64()), (Some(80), Some(32)));
    assert_eq!(r["cells"], 80 * 32);
    assert!((f(&r["spacing_um"]) - 0.3125).abs() < 1e-12);
    for (name, comps) in [("velocity", 3), ("pressure", 1), ("vorticity", 1)] {
        assert_eq!(
            r["cell_arrays"][name],
            serde_json::json!([80 * 32, comps]),
            "{name}"
        );
    }
    assert_eq!(r["flow_finite"], true);
    assert_eq!(f(&r["field_data"]["length_unit_m"]), 1e-6);
    // Zero-mean pressure gauge.
    assert!(
        f(&r["pressure_mean"]).abs() < 1e-9,
        "{}",
        r["pressure_mean"]
    );
    // The x-averaged u of the last file is profile.csv's, to its 10 digits
    // (`{:.9e}`): half a unit of the 10th digit is at most 5e-12 m/s for
    // |u| < 0.1 m/s, 7.6e-11 of the max 0.066 (measured 4.7e-12 m/s, 7.1e-11
    // of it: the CSV's rounding). The bound 1e-10 of the max is that
    // rounding for a max above 0.05 m/s (an independent bound).
    assert_eq!(r["profile_rows"], 32);
    let profile = f(&r["profile_max_abs_diff"]) / f(&r["profile_max"]);
    eprintln!("profile vs profile.csv: {profile:.3e} of the max");
    assert!(profile < 1e-10, "{profile:e}");
    let c = &r["bodies"]["cell0"];
    assert_eq!(c["files"], 5);
    assert_eq!(c["points"], 76);
    assert_eq!(c["lines"], 1);
    // One polyline through every node, closed (the first point again).
    assert_eq!(c["line_points"], 77);
    assert_eq!(c["line_closed"], true);
    for (name, comps) in [("node_index", 1), ("marked", 1), ("force", 3)] {
        assert_eq!(
            c["point_arrays"][name],
            serde_json::json!([76, comps]),
            "{name}"
        );
    }
    assert_eq!(c["node_index_ok"], true);
    // The marked node is node 0, and only it.
    assert_eq!(
        (c["marked_sum"].as_u64(), c["marked_at"].as_u64()),
        (Some(1), Some(0))
    );
    assert_eq!(c["finite"], true);
    assert!(f(&c["force_max"]) > 0.0);
    // The outline is shapes.csv's last snapshot, to its 6 decimals (um).
    assert_eq!(f(&c["time_ms"]), 0.2);
    assert_eq!(c["shapes_rows"], 76);
    assert!(f(&c["shapes_max_abs_diff_um"]) < 1e-6, "{c}");
}

#[test]
fn particle_outlines_are_wrapped_into_the_box_and_unwrap_to_shapes_csv() {
    let d = tempfile::tempdir().unwrap();
    // In the lab frame, where the particle crosses the periodic end of the
    // grid (in the default co-moving frame it stays nearly still on it).
    let out = run(d.path(), "particle", PARTICLE, &["fluid.frame=lab"]);
    let r = read_back(&out, &[]);
    assert_eq!(r["flow_files"], 3, "{r}");
    let p = &r["bodies"]["particle0"];
    assert_eq!(p["files"], 3);
    assert_eq!(p["finite"], true);
    assert_eq!(p["line_closed"], true);
    // No membrane arrays on a rigid outline.
    assert!(p["point_arrays"].get("marked").is_none() && p["point_arrays"].get("force").is_none());
    assert_eq!(p["point_arrays"]["node_index"][0], p["points"]);
    // It crossed x = 25 um: written one period back, the shift recorded.
    assert!(
        (f(&p["field_data"]["unwrap_shift_um"]) - 25.0).abs() < 1e-9,
        "{p}"
    );
    assert_eq!(p["shapes_rows"], p["points"]);
    assert!(f(&p["shapes_max_abs_diff_um"]) < 1e-6, "{p}");
    // profile.csv's 10 digits, as in the cell test (the max is above 0.05 m/s).
    let profile = f(&r["profile_max_abs_diff"]) / f(&r["profile_max"]);
    eprintln!(
        "profile vs profile.csv: {profile:.3e} of the max {}",
        r["profile_max"]
    );
    assert!(profile < 1e-10, "{profile:e}");
}

/// The vorticity of the steady Poiseuille flow is the analytic `-du/dy =
/// -(4 u_max / H^2)(H - 2y)` at every cell centre, the wall rows included:
/// the discrete steady profile is the exact one plus a constant (the ghost
/// rule's), and the cell-centre average of the node differences is exact
/// for it, so the error is the flow's distance from steady and round-off.
/// Measured: 2.4e-15 of the scale 4 u_max / H; asserted under 5e-14, a
/// rounding bound (20x: differences of velocities over h, another FMA/SIMD
/// path, VTK's reading of the base64 doubles).
#[test]
fn poiseuille_vorticity_is_the_analytic_one() {
    let d = tempfile::tempdir().unwrap();
    let out = run(d.path(), "poiseuille", POISEUILLE, &[]);
    let r = read_back(&out, &["--poiseuille", "0.075", "10.0"]);
    assert_eq!(r["flow_files"], 3, "{r}");
    assert_eq!(r["bodies"], serde_json::json!({}));
    let rel = f(&r["vorticity_max_abs_err"]) / f(&r["vorticity_scale"]);
    eprintln!("Poiseuille vorticity: max error / (4 u_max / H) = {rel:.3e}");
    assert!(rel < 5e-14, "{rel:e}: {r}");
    // The periodic pressure of the pure drive is zero (measured: 0 exactly);
    // the drive itself, 8 mu u_max / H^2 with mu = 1.2e-3 Pa s, is in the FieldData.
    for p in r["pressure_range"].as_array().unwrap() {
        assert!(f(p).abs() < 1e-9, "{r}");
    }
    let drive = 8.0 * 1.2e-3 * 0.075 / 1e-10;
    assert!((f(&r["field_data"]["drive_pa_m"]) - drive).abs() < 1e-9 * drive);
}

/// The collection is whole whenever it is read during a run, and an
/// interrupted run leaves a collection whose every file VTK reads.
#[test]
fn the_collection_is_always_whole_and_survives_an_interrupt() {
    use std::time::{Duration, Instant};
    let d = tempfile::tempdir().unwrap();
    let text = CELL
        .replace("end_ms = 0.2", "end_ms = 100.0")
        .replace("fields_every_ms = 0.05", "fields_every_ms = 0.02");
    let cfg = d.path().join("long.toml");
    std::fs::write(&cfg, text).unwrap();
    let out = d.path().join("long");
    let mut child = bin()
        .args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--threads", "1"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    let mut reads = 0;
    loop {
        if let Ok(pvd) = std::fs::read_to_string(out.join("fields.pvd")) {
            reads += 1;
            assert!(
                pvd.ends_with("</VTKFile>\n"),
                "a partial collection:\n{pvd}"
            );
            if pvd.matches("part=\"0\"").count() >= 5 {
                break;
            }
        }
        assert!(t.elapsed() < Duration::from_secs(120), "no field outputs");
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let r = read_back(&out, &[]);
    assert!(r["flow_files"].as_u64().unwrap() >= 5, "{r}");
    assert_eq!(r["bodies"]["cell0"]["files"], r["flow_files"]);
    assert_eq!(r["flow_finite"], true);
    assert!(reads > 1);
}

/// Writing fields changes nothing in the run (the pressure is read through
/// the solver's scratch buffers): the histories, shapes and profile are
/// byte for byte those of the same run without them, on one thread (the
/// fused step) and on two (the two-band step).
#[test]
fn field_output_leaves_the_run_unchanged() {
    let d = tempfile::tempdir().unwrap();
    let without_cfg = CELL.replace("fields_every_ms = 0.05", "");
    for threads in [1, 2] {
        let with = run_on(d.path(), &format!("with{threads}"), CELL, &[], threads);
        let without = run_on(
            d.path(),
            &format!("without{threads}"),
            &without_cfg,
            &[],
            threads,
        );
        assert!(!without.join("fields.pvd").exists() && !without.join("fields").exists());
        for file in ["history.csv", "shapes.csv", "profile.csv"] {
            assert_eq!(
                std::fs::read(with.join(file)).unwrap(),
                std::fs::read(without.join(file)).unwrap(),
                "{file} on {threads} threads"
            );
        }
    }
}

/// Bad cadences exit 2 naming the key and the range; a cadence whose files
/// would be too large in all is refused before the run, with the estimate.
#[test]
fn bad_field_cadences_are_refused_before_the_run() {
    let d = tempfile::tempdir().unwrap();
    let cfg = d.path().join("c.toml");
    std::fs::write(&cfg, CELL).unwrap();
    let check = |set: &str| {
        bin()
            .args(["run", cfg.to_str().unwrap(), "--check", "--set", set])
            .output()
            .unwrap()
    };
    for bad in ["0", "-1", "0.5", "nan"] {
        let o = check(&format!("output.fields_every_ms={bad}"));
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{bad}: {e}");
        assert!(
            e.contains("output.fields_every_ms") && e.contains("allowed range (0, time.end_ms"),
            "{bad}: {e}"
        );
    }
    // The paper's grid (640 x 64) every step for 10 ms: 6000 outputs of
    // about 2.2 MB, 13 GB.
    let o = bin()
        .args([
            "run",
            "--preset",
            "rbc-center-s0.481-kb100",
            "--check",
            "--set",
            "time.end_ms=10",
            "--set",
            "output.fields_every_ms=0.001",
        ])
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("output.fields_every_ms")
            && e.contains("GB in all")
            && e.contains("field outputs"),
        "{e}"
    );
    // Within bounds, --check passes.
    let o = check("output.fields_every_ms=0.1");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

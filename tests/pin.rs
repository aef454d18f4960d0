//! Refactoring pin: three short runs, one thread and a fixed `dt_ms`, give
//! the same numbers as the code before the coupling-layer redesign (issue 9,
//! base b190301). The columns `time_ms, x_um, y_um, angle_deg, area_um2` of
//! `history.csv` must be identical character for character, and the final
//! body state in `summary.json` (full f64 precision) bit for bit.
//!
//! The reference files in `tests/data/pin/` were written by the base binary
//! with the command lines below on this project's x86-64 (AVX2) machines. The
//! fluid kernels dispatch on AVX2 at run time; the reference holds for that
//! path, so on a CPU without AVX2 the test says so and compares nothing.
//! A change that is meant to change numbers regenerates the files (and says
//! so in its commit message). Regenerated so far: the semi-implicit run's
//! final state in `summary.json` (session 25): the Green's table read
//! through the channel's mirrors and the assembly's new order of sums move
//! the step mobility's entries at rounding (at most 9e-16 of the largest),
//! which this stiff implicit solve carries to 2e-10 of the final angle over
//! 100 steps (44.72870522148375 -> 44.72870523061336 deg; each of the two
//! changes alone moves it by about as much); its history's printed columns
//! are unchanged, and the other two runs use no table.

use std::path::Path;
use std::process::Command;

const PIN_COLUMNS: [&str; 5] = ["time_ms", "x_um", "y_um", "angle_deg", "area_um2"];

fn columns(csv_text: &str) -> Vec<Vec<String>> {
    let mut lines = csv_text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let idx: Vec<usize> = PIN_COLUMNS
        .iter()
        .map(|c| {
            header
                .iter()
                .position(|h| h == c)
                .unwrap_or_else(|| panic!("column {c} missing"))
        })
        .collect();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            idx.iter().map(|&i| f[i].to_string()).collect()
        })
        .collect()
}

fn bodies(summary: &str) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(summary).expect("summary is JSON");
    serde_json::json!({ "steps": v["steps"], "bodies": v["bodies"] })
}

fn check(name: &str, sets: &[&str], preset: &str) {
    if !avx2() {
        eprintln!(
            "pin {name}: no AVX2 on this CPU; the reference is for the AVX2 path, nothing compared"
        );
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    // The pins are of the lab-frame arithmetic (the co-moving frame came later).
    let mut args = vec![
        "run",
        "--set",
        "fluid.frame=lab",
        "--preset",
        preset,
        "--threads",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let o = Command::new(env!("CARGO_BIN_EXE_rbcflow"))
        .args(&args)
        .output()
        .expect("binary runs");
    assert!(
        o.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let reference = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/pin")
        .join(name);
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    let got = columns(&read(&out.join("history.csv")));
    let want = columns(&read(&reference.join("history.csv")));
    assert_eq!(got.len(), want.len(), "{name}: row count");
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g, w, "{name}: history row {k} differs");
    }
    let got = bodies(&read(&out.join("summary.json")));
    let want: serde_json::Value =
        serde_json::from_str(&read(&reference.join("summary.json"))).unwrap();
    assert_eq!(got, want, "{name}: final body state differs");
}

fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[test]
fn explicit_cell_history_is_pinned() {
    check(
        "explicit",
        &[
            "time.membrane_coupling=explicit",
            "time.end_ms=0.02",
            "time.output_every_ms=0.001",
            "time.dt_ms=2.0e-5",
        ],
        "rbc-center-s0.481-kb100",
    );
}

#[test]
fn semi_implicit_cell_history_is_pinned() {
    check(
        "semi",
        &[
            "time.membrane_coupling=semi-implicit",
            "time.end_ms=0.1",
            "time.output_every_ms=0.005",
            "time.dt_ms=1e-3",
        ],
        "rbc-center-s0.481-kb100",
    );
}

#[test]
fn projected_particle_history_is_pinned() {
    check(
        "particle",
        &[
            "particle.0.coupling=projection",
            "time.dt_ms=3.2530904359141186e-4",
            "time.end_ms=0.3",
            "time.output_every_ms=0.01",
        ],
        "particle-center-elliptic",
    );
}

//! Unit tests of `cli/reproduce.rs`: run states, name patterns.
use super::{RunState, matches, run_state};
use crate::io::checkpoint::CHECKPOINT_FILE;

/// A finished run kept without its checkpoint (as committed) is done,
/// not rerun; an unfinished one without a checkpoint starts afresh.
#[test]
fn a_finished_run_without_its_checkpoint_counts_as_done() {
    let dir = std::env::temp_dir().join(format!("rbcflow-run-state-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let summary = |status: &str| {
        let text = format!("{{\"status\": \"{status}\", \"time_ms\": 50.0}}");
        std::fs::write(dir.join("summary.json"), text).unwrap();
    };
    assert_eq!(run_state(&dir), RunState::Fresh);
    summary("completed");
    assert_eq!(
        run_state(&dir),
        RunState::Resumable {
            reached_ms: 50.0,
            completed: true,
            checkpoint: false
        }
    );
    summary("running");
    assert_eq!(run_state(&dir), RunState::Fresh);
    summary("diverged");
    assert_eq!(run_state(&dir), RunState::Diverged);
    summary("running");
    std::fs::write(dir.join(CHECKPOINT_FILE), b"x").unwrap();
    assert_eq!(
        run_state(&dir),
        RunState::Resumable {
            reached_ms: 50.0,
            completed: false,
            checkpoint: true
        }
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The paper case `name` alone, its dt run planned in a fresh folder.
fn one_case(
    name: &str,
) -> (
    Vec<crate::reproduce::cases::PaperCase>,
    Vec<super::PlannedRun>,
    std::path::PathBuf,
) {
    use crate::reproduce::cases::{WideDrive, paper_cases};
    let dir = std::env::temp_dir().join(format!("rbcflow-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases: Vec<_> = paper_cases(&[WideDrive::SameMaxVelocity])
        .into_iter()
        .filter(|c| c.name == name)
        .collect();
    let runs = vec![super::PlannedRun {
        case: 0,
        divisor: 1,
        dt_ms: 4e-4,
        dir: dir.clone(),
        input: dir.join("input.toml"),
        estimate_s: 0.0,
    }];
    (cases, runs, dir)
}

/// A centreline particle case runs to its dt run's breakaway plus
/// 200 ms: first to 400 ms; a finished run still crossing the
/// centreline is extended 250 ms past where it stands; one that left it
/// at 299 ms (the first sample beyond 0.5 um after its last crossing)
/// to 499 ms, and at or past that it is done; never past 1500 ms; an
/// interrupted run by the same rules from where it stands.
#[test]
fn a_centreline_particle_runs_to_its_breakaway_plus_the_margin() {
    use super::target_of;
    use std::fmt::Write;
    let (cases, runs, dir) = one_case("particle-center-elliptic");
    assert_eq!(target_of(&cases, &runs, 0), 400.0);
    // A history to `end` ms every 0.1 ms: an oscillation of 0.3 um and
    // period 5.2 ms; when `leaves`, at 3.5 um from 299 ms (crossing the
    // centreline from 5.04 um there).
    let write_status = |end: f64, leaves: bool, status: &str| {
        let mut h = String::from("time_ms,body,x_um,y_um,angle_deg\n");
        for i in 0..=(end * 10.0).round() as usize {
            let t = i as f64 * 0.1;
            let y = if leaves && t >= 299.0 {
                3.5
            } else {
                5.0 + 0.3 * (2.0 * std::f64::consts::PI * t / 5.2).sin()
            };
            writeln!(h, "{t},particle0,{t},{y},45.0").unwrap();
        }
        std::fs::write(dir.join("history.csv"), h).unwrap();
        let summary = format!("{{\"status\": \"{status}\", \"time_ms\": {end}}}");
        std::fs::write(dir.join("summary.json"), summary).unwrap();
    };
    let write = |end: f64, leaves: bool| write_status(end, leaves, "completed");
    write(400.0, false);
    assert_eq!(target_of(&cases, &runs, 0), 650.0);
    write(1400.0, false);
    assert_eq!(target_of(&cases, &runs, 0), 1500.0);
    write(400.0, true);
    let t = target_of(&cases, &runs, 0);
    assert!((t - 499.0).abs() < 1e-9, "{t}");
    write(520.0, true);
    assert_eq!(target_of(&cases, &runs, 0), 520.0);
    // Interrupted (with its checkpoint): the same rules from where it stands.
    std::fs::write(dir.join(CHECKPOINT_FILE), b"x").unwrap();
    write_status(450.0, false, "running");
    assert_eq!(target_of(&cases, &runs, 0), 700.0);
    write_status(430.0, true, "running");
    let t = target_of(&cases, &runs, 0);
    assert!((t - 499.0).abs() < 1e-9, "{t}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A held particle first runs 250 ms; a finished run whose angle still
/// moves is extended 250 ms at a time, never past 1500 ms; one whose angle
/// has settled is done where it stands.
#[test]
fn a_held_particle_runs_on_by_chunks_until_its_angle_settles() {
    use super::target_of;
    use std::fmt::Write;
    let (cases, runs, dir) = one_case("particle-constrained-elliptic");
    assert_eq!(target_of(&cases, &runs, 0), 250.0);
    std::fs::write(dir.join("config.toml"), cases[0].config.to_toml()).unwrap();
    // Held at 5 um; the angle decays from 45 deg with a time constant of
    // `tau` ms (settled: under 0.5 deg over the last fifth of the run).
    let write = |end: f64, tau: f64| {
        let mut h = String::from("time_ms,body,x_um,y_um,angle_deg\n");
        for i in 0..=(end * 10.0).round() as usize {
            let t = i as f64 * 0.1;
            let a = 45.0 * (-t / tau).exp();
            writeln!(h, "{t},particle0,{t},5.0,{a}").unwrap();
        }
        std::fs::write(dir.join("history.csv"), h).unwrap();
        let summary = format!("{{\"status\": \"completed\", \"time_ms\": {end}}}");
        std::fs::write(dir.join("summary.json"), summary).unwrap();
    };
    write(250.0, 200.0);
    assert_eq!(target_of(&cases, &runs, 0), 500.0);
    write(1400.0, 2000.0);
    assert_eq!(target_of(&cases, &runs, 0), 1500.0);
    write(250.0, 20.0);
    assert_eq!(target_of(&cases, &runs, 0), 250.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An interrupted run of a case without a breakaway rule goes on to the
/// end it was started for (its `config.toml`), not back to `run_ms`
/// (which may lie behind it: resuming there would be refused).
#[test]
fn an_interrupted_run_goes_on_to_its_planned_end() {
    use super::target_of;
    let (cases, runs, dir) = one_case("rbc-center-s0.481-kb0.1");
    let run_ms = cases[0].run_ms;
    std::fs::write(dir.join(CHECKPOINT_FILE), b"x").unwrap();
    let summary = format!(
        "{{\"status\": \"running\", \"time_ms\": {}}}",
        run_ms + 20.0
    );
    std::fs::write(dir.join("summary.json"), summary).unwrap();
    assert_eq!(target_of(&cases, &runs, 0), run_ms);
    let mut planned = cases[0].config.clone();
    planned.time.end_ms = run_ms + 50.0;
    std::fs::write(dir.join("config.toml"), planned.to_toml()).unwrap();
    assert_eq!(target_of(&cases, &runs, 0), run_ms + 50.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn patterns_match_parts_and_globs() {
    assert!(matches("kb100", "rbc-center-s0.481-kb100"));
    assert!(matches("rbc-*-kb10", "rbc-offcenter-s0.9-kb10"));
    assert!(!matches("rbc-*-kb10", "rbc-offcenter-s0.9-kb100"));
    assert!(matches("particle-*", "particle-wide-elliptic"));
    assert!(!matches("particle-*", "rbc-wide-s0.9-kb100"));
}

//! Checkpoints and `rbcflow run --resume DIR` (issue 12): a run continued
//! from a checkpoint equals one that ran on, byte for byte in `history.csv`,
//! `shapes.csv` and `profile.csv` and bit for bit in the final body state of
//! `summary.json`, for every membrane coupling and particle coupling, on one
//! and two threads; after SIGTERM, SIGINT and SIGKILL; and a damaged,
//! truncated or foreign checkpoint is refused (exit 2, the problem named),
//! the previous checkpoint serving when only the newest is damaged.

mod common;
use common::SMALL_CELL as CELL;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Duration;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rbcflow"))
}

/// The tests' small channel with checkpoints and fields, one body table.
fn case(end_ms: f64, body: &str, extra_time: &str) -> String {
    let rest = format!("[output]\ncheckpoint_every_ms = 0.05\nfields_every_ms = 0.02\n{body}");
    common::small_channel("restart", end_ms, extra_time, &rest)
}

fn particle(coupling: &str) -> String {
    format!(
        "[[particle]]\nshape = \"ellipse\"\nsemi_axes_um = [2.0, 1.0]\ncenter_um = [8.0, 4.0]\n\
         angle_deg = 30.0\ncoupling = \"{coupling}\""
    )
}

fn cell_case(end_ms: f64, coupling: &str) -> String {
    case(end_ms, CELL, &format!("membrane_coupling = \"{coupling}\""))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn write_config(dir: &Path, text: &str) -> String {
    let p = dir.join("c.toml");
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// Run `config` into `out` on `threads` threads with extra arguments.
fn run_case(config: &str, out: &Path, threads: &str, extra: &[&str]) -> Output {
    let o = out.to_str().unwrap();
    let mut args = vec!["run", config, "--out", o, "--threads", threads];
    args.extend_from_slice(extra);
    run(&args)
}

fn resume(out: &Path, threads: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        "--resume",
        out.to_str().unwrap(),
        "--threads",
        threads,
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// What must agree between two runs: the growing files, the profile, and
/// the summary's state (everything but the wall times and the provenance).
#[derive(Debug, PartialEq)]
struct Outputs {
    history: String,
    shapes: String,
    profile: String,
    /// `fields.pvd` and every file of `fields/`, by name.
    fields: Vec<(String, Vec<u8>)>,
    state: serde_json::Value,
}

fn outputs(dir: &Path) -> Outputs {
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_default();
    let mut s: serde_json::Value = serde_json::from_str(&read("summary.json")).unwrap();
    let m = s.as_object_mut().unwrap();
    for k in ["provenance", "wall_seconds", "wall_seconds_per_ms"] {
        m.remove(k);
    }
    Outputs {
        history: read("history.csv"),
        shapes: read("shapes.csv"),
        profile: read("profile.csv"),
        fields: field_files(dir),
        state: s,
    }
}

/// The ParaView outputs: `fields.pvd` and `fields/*`, sorted by name.
fn field_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = vec![];
    if let Ok(b) = std::fs::read(dir.join("fields.pvd")) {
        v.push(("fields.pvd".to_string(), b));
    }
    if let Ok(rd) = std::fs::read_dir(dir.join("fields")) {
        let mut names: Vec<PathBuf> = rd.map(|e| e.unwrap().path()).collect();
        names.sort();
        for p in names {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            v.push((name, std::fs::read(&p).unwrap()));
        }
    }
    v
}

/// The differences, briefly, for a failure message.
fn diff(a: &Outputs, b: &Outputs) -> String {
    let mut out = vec![];
    for (what, x, y) in [
        ("history.csv", &a.history, &b.history),
        ("shapes.csv", &a.shapes, &b.shapes),
        ("profile.csv", &a.profile, &b.profile),
    ] {
        if x != y {
            let line = x
                .lines()
                .zip(y.lines())
                .position(|(p, q)| p != q)
                .unwrap_or(x.lines().count().min(y.lines().count()));
            out.push(format!(
                "{what} differs from line {} ({} vs {} lines)",
                line + 1,
                x.lines().count(),
                y.lines().count()
            ));
        }
    }
    if a.fields != b.fields {
        let names = |o: &Outputs| o.fields.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
        let differ: Vec<&String> = a
            .fields
            .iter()
            .zip(&b.fields)
            .filter(|(x, y)| x != y)
            .map(|(x, _)| &x.0)
            .collect();
        out.push(format!(
            "field files differ: {differ:?} (names {:?} vs {:?})",
            names(a),
            names(b)
        ));
    }
    if a.state != b.state {
        out.push(format!("summary: {} vs {}", a.state, b.state));
    }
    out.join("; ")
}

fn assert_ok(o: &Output, what: &str) {
    assert!(o.status.success(), "{what}: {:?}\n{}", o.status, stderr(o));
}

/// A run to `end` equals a run to `end / 2` extended to `end` by `--resume`.
fn extension_equals_running_on(text: &str, end: f64, threads: &str) {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), text);
    let (full, half) = (d.path().join("full"), d.path().join("half"));
    assert_ok(&run_case(&cfg, &full, threads, &[]), "full run");
    let half_end = format!("time.end_ms={}", end / 2.0);
    assert_ok(
        &run_case(&cfg, &half, threads, &["--set", &half_end]),
        "half run",
    );
    assert!(half.join("checkpoint.bin").exists());
    let end_set = format!("time.end_ms={end}");
    let o = resume(&half, threads, &["--set", &end_set]);
    assert_ok(&o, "resume");
    let (a, b) = (outputs(&full), outputs(&half));
    assert!(a == b, "{threads} thread(s): {}", diff(&a, &b));
    assert!(a.history.lines().count() > 10, "{}", a.history);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(half.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "completed");
    assert!(s["provenance"]["resumed"]["step"].as_u64().unwrap() > 0);
}

#[test]
fn extended_cell_runs_equal_longer_runs_for_every_membrane_coupling() {
    for (coupling, end) in [
        ("explicit", 0.1),
        ("semi-implicit", 0.2),
        ("trapezoidal", 0.2),
    ] {
        for threads in ["1", "2"] {
            eprintln!("cell, {coupling}, {threads} thread(s)");
            extension_equals_running_on(&cell_case(end, coupling), end, threads);
        }
    }
}

/// Both particle couplings, and the constraint in the particle-following
/// frame (whose speed and offset change every step: the checkpoint carries
/// them), also with the reused solve (the checkpoint carries the markers of
/// its factorisation, which the resumed run factors again).
#[test]
fn extended_particle_runs_equal_longer_runs_for_every_particle_coupling() {
    for (coupling, frame) in [
        ("projection", "comoving"),
        ("constraint", "comoving"),
        ("constraint", "particle"),
        ("constraint\"\nconstraint_solve = \"reused", "particle"),
    ] {
        let text = case(0.2, &particle(coupling), "").replace(
            "max_velocity_m_s = 0.075",
            &format!("max_velocity_m_s = 0.075\nframe = \"{frame}\""),
        );
        assert!(text.contains("frame = "));
        for threads in ["1", "2"] {
            eprintln!("particle, {coupling}, {frame} frame, {threads} thread(s)");
            extension_equals_running_on(&text, 0.2, threads);
        }
    }
}

/// The loop records a row at a run's end even at no output time; a run
/// extended past such an end goes on from before that row (the checkpoint
/// keeps the counters and lengths from before it), so that it equals a run
/// that went on at once: through two such ends, and a resume at the same
/// end (nothing to do) between them.
#[test]
fn extensions_past_ends_at_no_output_time_equal_running_on() {
    let d = tempfile::tempdir().unwrap();
    let text = case(0.2, &particle("projection"), "");
    let cfg = write_config(d.path(), &text);
    let (full, part) = (d.path().join("full"), d.path().join("part"));
    assert_ok(&run_case(&cfg, &full, "1", &[]), "full run");
    assert_ok(
        &run_case(&cfg, &part, "1", &["--set", "time.end_ms=0.095"]),
        "to 0.095",
    );
    let rows = |dir: &Path| {
        std::fs::read_to_string(dir.join("history.csv"))
            .unwrap()
            .lines()
            .count()
    };
    // Rows at 0, 0.01, ..., 0.09 and the end's at 0.095.
    assert_eq!(rows(&part), 1 + 10 + 1);
    assert_ok(&resume(&part, "1", &[]), "resume at the same end");
    assert_eq!(rows(&part), 1 + 10 + 1);
    for end in ["time.end_ms=0.155", "time.end_ms=0.2"] {
        let o = resume(&part, "1", &["--set", end]);
        assert_ok(&o, end);
        assert!(stderr(&o).contains("cut"), "{}", stderr(&o));
    }
    let (a, b) = (outputs(&full), outputs(&part));
    assert!(a == b, "{}", diff(&a, &b));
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

/// The case the signal tests interrupt: about a second of work; a
/// checkpoint every `every` ms (which changes no number).
fn signal_case(every: f64) -> String {
    cell_case(1.0, "trapezoidal").replace(
        "checkpoint_every_ms = 0.05",
        &format!("checkpoint_every_ms = {every}"),
    )
}

/// The uninterrupted run of [`signal_case`], once for all the tests here.
fn reference() -> &'static Outputs {
    static R: OnceLock<Outputs> = OnceLock::new();
    R.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        let cfg = write_config(d.path(), &signal_case(0.05));
        let out = d.path().join("out");
        assert_ok(&run_case(&cfg, &out, "1", &[]), "reference run");
        outputs(&out)
    })
}

/// Start [`signal_case`], wait for `rows` history lines (and a second
/// checkpoint), send `signal`, wait; the folder and the exit code.
fn interrupted_run(
    signal: &str,
    every: f64,
    rows: usize,
) -> (tempfile::TempDir, PathBuf, Option<i32>) {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), &signal_case(every));
    let out = d.path().join("out");
    let child = common::spawn_run(&cfg, &out);
    common::wait_until(Duration::from_millis(5), || {
        common::history_lines(&out) >= rows && out.join("checkpoint.prev.bin").exists()
    });
    if signal == "-TERM" {
        // The folder is locked while its run lives: a resume is refused.
        assert_refused(&resume(&out, "1", &[]), "in use by another run");
    }
    let code = common::signal_and_wait(child, signal);
    (d, out, code)
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Interrupt with `signal`, check the exit code and the outputs, resume,
/// compare with the reference; the resume's log.
fn signal_then_resume(signal: &str, code: Option<i32>, status: &str) -> String {
    // SIGKILL: checkpoints at 0, 0.3, 0.6 and 0.9 ms, killed after the row
    // at 0.31 ms, so that there are rows after the last checkpoint to cut.
    let (every, rows) = if code.is_none() { (0.3, 33) } else { (0.05, 8) };
    let (_d, out, got) = interrupted_run(signal, every, rows);
    assert_eq!(got, code, "{signal}");
    assert_eq!(summary(&out)["status"], status, "{signal}");
    assert!(
        out.join("checkpoint.bin").exists(),
        "{signal}: no checkpoint"
    );
    assert!(parseable_rows(&out.join("history.csv")) >= rows - 1);
    parseable_rows(&out.join("shapes.csv"));
    let history = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let last = history.lines().last().unwrap().split(',').next().unwrap();
    let stopped_at: f64 = last.parse().unwrap();
    assert!(
        stopped_at < 1.0,
        "{signal}: the run ended first ({stopped_at} ms)"
    );
    // What a kill between an atomic write and its rename leaves (it happens
    // at random in the run above): resume must clear it.
    std::fs::write(out.join("fields/.flow_000016.vti.4242.7.tmp"), b"partial").unwrap();
    // The earlier call's wall time, made 1000 s, counts in the run's total
    // (SIGTERM and SIGINT stop at the checkpoint, so all of it).
    let mut earlier = summary(&out);
    let stopped = code.is_some();
    let before = if stopped {
        earlier["wall_seconds"] = 1000.0.into();
        std::fs::write(out.join("summary.json"), earlier.to_string()).unwrap();
        1000.0
    } else {
        // SIGKILL: the summary rewritten at the last checkpoint (a multiple
        // of 0.3 ms) stands, with the wall time to there, which the resume
        // counts.
        let t = earlier["time_ms"].as_f64().unwrap();
        assert!(
            t > 0.29 && ((t / every).round() * every - t).abs() < 1e-6 && t <= stopped_at,
            "{signal}: summary at {t} ms, killed at {stopped_at} ms"
        );
        let w = earlier["wall_seconds"].as_f64().unwrap();
        assert!(w > 0.0, "{signal}: summary wall {w} s");
        w
    };
    let started = std::time::Instant::now();
    let o = resume(&out, "1", &[]);
    let took = started.elapsed().as_secs_f64();
    assert_ok(&o, "resume");
    let total = summary(&out)["wall_seconds"].as_f64().unwrap();
    assert!(
        total > before && total < before + took,
        "{signal}: wall {total} s, earlier {before} s, this call {took} s"
    );
    let (a, b) = (reference(), outputs(&out));
    assert!(*a == b, "{signal}: {}", diff(a, &b));
    stderr(&o)
}

#[test]
fn sigterm_exits_143_with_a_checkpoint_and_resume_finishes_identically() {
    signal_then_resume("-TERM", Some(143), "interrupted");
}

#[test]
fn sigint_exits_130_with_a_checkpoint_and_resume_finishes_identically() {
    signal_then_resume("-INT", Some(130), "interrupted");
}

/// SIGKILL leaves rows written after the last checkpoint (and `summary.json`
/// saying `running`, as rewritten at that checkpoint: its time and wall
/// seconds); `--resume` cuts the rows off, goes on from the checkpoint and
/// counts the killed call's wall time to it.
#[test]
fn sigkill_then_resume_continues_from_the_last_checkpoint_identically() {
    let log = signal_then_resume("-KILL", None, "running");
    assert!(log.contains("written after the checkpoint"), "{log}");
}

/// Finish a short run and return its folder, for the refusals below.
fn finished_run(d: &Path, name: &str, text: &str) -> PathBuf {
    let sub = d.join(name);
    std::fs::create_dir_all(&sub).unwrap();
    let cfg = write_config(&sub, text);
    let out = sub.join("out");
    assert_ok(&run_case(&cfg, &out, "1", &[]), name);
    out
}

fn assert_refused(o: &Output, needle: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains(needle), "wanted {needle:?} in: {e}");
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn damaged_truncated_and_foreign_checkpoints_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let text = case(0.1, &particle("projection"), "");
    let out = finished_run(d.path(), "a", &text);
    let newest = out.join("checkpoint.bin");
    let prev = out.join("checkpoint.prev.bin");
    let good = std::fs::read(&newest).unwrap();
    let good_prev = std::fs::read(&prev).unwrap();
    let history = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let flip = |b: &[u8]| {
        let mut b = b.to_vec();
        let k = b.len() / 2;
        b[k] ^= 0x40;
        b
    };

    // Only the newest damaged: the previous one serves, and the log says so.
    std::fs::write(&newest, flip(&good)).unwrap();
    let o = resume(&out, "1", &[]);
    assert_ok(&o, "resume from the previous checkpoint");
    let e = stderr(&o);
    assert!(e.contains("damaged") && e.contains("previous"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("history.csv")).unwrap(),
        history
    );

    // Both damaged: refused, the damage named.
    std::fs::write(&newest, flip(&good)).unwrap();
    std::fs::write(&prev, flip(&good_prev)).unwrap();
    assert_refused(&resume(&out, "1", &[]), "damaged checkpoint");

    // Truncated, no previous one.
    std::fs::remove_file(&prev).unwrap();
    std::fs::write(&newest, &good[..good.len() - 100]).unwrap();
    assert_refused(&resume(&out, "1", &[]), "truncated checkpoint");

    // Not a checkpoint at all.
    std::fs::write(&newest, b"hello").unwrap();
    assert_refused(&resume(&out, "1", &[]), "not an rbcflow checkpoint");

    // Foreign: another config's checkpoint.
    let other = finished_run(
        d.path(),
        "b",
        &case(0.1, &particle("projection"), "safety = 0.4"),
    );
    std::fs::copy(other.join("checkpoint.bin"), &newest).unwrap();
    assert_refused(&resume(&out, "1", &[]), "another configuration");

    // None at all.
    std::fs::remove_file(&newest).unwrap();
    assert_refused(&resume(&out, "1", &[]), "no checkpoint");
    // The outputs were not touched by any of the refusals.
    assert_eq!(
        std::fs::read_to_string(out.join("history.csv")).unwrap(),
        history
    );
}

#[test]
fn resume_refuses_other_keys_an_earlier_end_and_a_folder_that_is_no_run() {
    let d = tempfile::tempdir().unwrap();
    let out = finished_run(d.path(), "a", &case(0.1, &particle("constraint"), ""));
    assert_refused(
        &resume(&out, "1", &["--set", "fluid.max_velocity_m_s=0.1"]),
        "fluid.max_velocity_m_s",
    );
    assert_refused(
        &resume(&out, "1", &["--set", "time.end_ms=0.05"]),
        "time.end_ms",
    );
    assert_refused(&resume(&d.path().join("nowhere"), "1", &[]), "nowhere");
    // The same end: nothing to do, still completed.
    let o = resume(&out, "1", &[]);
    assert_ok(&o, "resume at the end");
    assert_eq!(summary(&out)["status"], "completed");
    // --resume goes alone (no config, --out or --force).
    let o = run(&["run", "x.toml", "--resume", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn checkpoint_every_ms_must_be_positive() {
    for bad in ["0", "-1", "nan"] {
        let o = run(&[
            "run",
            "--check",
            "--set",
            &format!("output.checkpoint_every_ms={bad}"),
        ]);
        assert_refused(&o, "output.checkpoint_every_ms");
    }
}

/// The library API: with a checkpoint at every output (wall cadence zero),
/// a simulation rebuilt from the checkpoint file goes on bit for bit as the
/// one that ran on.
#[test]
fn library_resume_from_the_checkpoint_file_continues_bit_for_bit() {
    use rbcflow::config::Config;
    use rbcflow::io::Recorder;
    use rbcflow::simulation::{Checkpointer, Simulation, checkpoint};
    use std::sync::atomic::AtomicBool;
    let cfg = Config::from_toml_with_overrides(&cell_case(0.2, "semi-implicit"), &[]).unwrap();
    let d = tempfile::tempdir().unwrap();
    let (full, half) = (d.path().join("full"), d.path().join("half"));
    let stop = AtomicBool::new(false);
    let mut quiet = |_: f64, _: u64| {};
    std::fs::create_dir_all(&full).unwrap();
    let mut sim = Simulation::new(cfg.clone()).unwrap();
    let mut rec = Recorder::new(&full, true).unwrap();
    sim.run(&mut rec, &stop, &mut quiet).unwrap();
    drop(rec);

    std::fs::create_dir_all(&half).unwrap();
    let mut short = cfg.clone();
    short.time.end_ms = 0.1;
    let mut sim = Simulation::new(short).unwrap();
    let mut rec = Recorder::new(&half, true).unwrap();
    let mut ck = Checkpointer::new(&half, &sim, None);
    ck.wall_every = Duration::ZERO;
    sim.run_from(None, &mut rec, &stop, &mut quiet, Some(&mut ck))
        .unwrap();
    // At the start, at the 10 output times, at the end.
    assert_eq!(ck.written, 12);
    drop(rec);

    // The resolved config (dt filled in), run further.
    let mut resolved = sim.config.clone();
    resolved.time.end_ms = 0.2;
    let l = checkpoint::load(&half, &resolved).unwrap();
    assert!(l.fell_back.is_none());
    let mut sim = Simulation::with_exact_dt(resolved, l.payload.dt).unwrap();
    sim.restore(&l.payload).unwrap();
    let (mut rec, cut) = Recorder::resume(&half, l.payload.outputs).unwrap();
    assert_eq!(cut, [0, 0]);
    sim.run_from(Some(l.payload.lp), &mut rec, &stop, &mut quiet, None)
        .unwrap();
    drop(rec);
    for f in ["history.csv", "shapes.csv"] {
        let (a, b) = (
            std::fs::read_to_string(full.join(f)).unwrap(),
            std::fs::read_to_string(half.join(f)).unwrap(),
        );
        assert!(a == b, "{f} differs");
    }
    // A snapshot of another config is refused by restore.
    let mut other = cfg.clone();
    other.cells.clear();
    let mut sim = Simulation::new(other).unwrap();
    assert!(sim.restore(&l.payload).is_err());
}

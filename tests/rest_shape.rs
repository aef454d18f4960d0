//! Resting shapes by both ways: direct energy minimisation and deflation in
//! quiescent fluid by the immersed boundary method (the paper's way). The
//! paper's long axes: 7.65 um (s* = 0.481, biconcave), 6.825 um (s* = 0.9).

use rbcflow::config::CellConfig;
use rbcflow::membrane::geometry;
use rbcflow::membrane::{MembraneParams, RestShape, rest_shape};
use rbcflow::rest_ib::{
    IbDeflateOptions, IbRestShape, deflate_in_fluid, deflate_in_fluid_watch, deflate_in_fluid_with,
    outline_distance,
};
use std::time::Instant;

fn paper_cell(s: f64) -> CellConfig {
    rbcflow::presets::paper_cell([0.0, 0.0], 0.0, s, 1.0)
}

fn energy_way(s: f64) -> RestShape {
    rest_shape(&MembraneParams::paper(76, s, 1.0).unwrap()).unwrap()
}

fn within(x: f64, want: f64, rel: f64) -> bool {
    (x - want).abs() <= rel * want.abs()
}

/// Relative tolerances of one IB rest-shape check (each set from its
/// measured value, written at the call).
struct Tol {
    /// IB long axis vs the paper's.
    long_paper: f64,
    /// IB long axis vs the minimiser's.
    long_energy: f64,
    /// IB short axis vs the minimiser's.
    short_energy: f64,
    /// Largest outline distance (m) from the minimiser's outline.
    outline: f64,
}

/// Measures of an IB rest shape against the paper and the minimiser.
struct IbMeasures {
    long_paper: f64,
    long_energy: f64,
    short_energy: f64,
    area: f64,
    outline: f64,
}

fn measure_ib(s: f64, long_um: f64, r: &IbRestShape, wall: f64) -> IbMeasures {
    let p = MembraneParams::paper(76, s, 1.0).unwrap();
    let e = energy_way(s);
    let (long, short) = geometry::axis_lengths(&r.nodes);
    let area = geometry::area(&r.nodes);
    let m = IbMeasures {
        long_paper: long / (long_um * 1e-6) - 1.0,
        long_energy: long / e.long_axis - 1.0,
        short_energy: short / e.short_axis - 1.0,
        area: area / p.area_target - 1.0,
        outline: outline_distance(&r.nodes, &e.nodes),
    };
    println!(
        "s* = {s}: IB long {:.5} um ({:+.3} % from the paper's {long_um}, {:+.3} % from the minimiser's {:.5}), \
         short {:.5} um ({:+.3} % from {:.5}), biconcave {}, area/s_e - 1 {:.2e}, outline distance {:.2} nm | \
         {:.3} ms simulated, {} steps, dt {:.3e} s, grid {:?}, converged {}, {:.1} s wall",
        long * 1e6,
        100.0 * m.long_paper,
        100.0 * m.long_energy,
        e.long_axis * 1e6,
        short * 1e6,
        100.0 * m.short_energy,
        e.short_axis * 1e6,
        geometry::is_concave(&r.nodes),
        m.area,
        m.outline * 1e9,
        r.time * 1e3,
        r.steps,
        r.dt,
        r.grid,
        r.converged,
        wall
    );
    m
}

/// Check the IB shape against the paper and the minimiser, with the stop
/// test's area tolerance `area_tol`.
fn check_ib(s: f64, biconcave: bool, r: &IbRestShape, m: &IbMeasures, tol: &Tol, area_tol: f64) {
    let e = energy_way(s);
    assert!(
        r.converged,
        "IB deflation did not settle by {} ms",
        r.time * 1e3
    );
    assert!(
        m.long_paper.abs() < tol.long_paper,
        "IB long axis vs paper {:e}",
        m.long_paper
    );
    assert!(
        m.long_energy.abs() < tol.long_energy,
        "IB vs minimiser long axis {:e}",
        m.long_energy
    );
    assert!(
        m.short_energy.abs() < tol.short_energy,
        "IB vs minimiser short axis {:e}",
        m.short_energy
    );
    assert_eq!(geometry::is_concave(&r.nodes), biconcave);
    assert_eq!(e.biconcave, biconcave);
    // The stop test's contract (the IB area only shrinks towards s_e).
    assert!(m.area.abs() < area_tol, "area/s_e - 1 = {:e}", m.area);
    assert!(m.outline < tol.outline, "outline distance {:e}", m.outline);
}

/// The minimiser against the paper (also in the unit tests): measured
/// +0.038 % (s* = 0.481) and +0.028 % (0.9); tolerances 0.1 % and 0.08 %.
#[test]
fn energy_way_gives_the_paper_long_axes() {
    for (s, long, tol, bic) in [(0.481, 7.65, 1e-3, true), (0.9, 6.825, 8e-4, false)] {
        let e = energy_way(s);
        println!(
            "s* = {s}: long {:.5} um ({:+.4} %)",
            e.long_axis * 1e6,
            100.0 * (e.long_axis / (long * 1e-6) - 1.0)
        );
        assert!(
            within(e.long_axis, long * 1e-6, tol),
            "{s}: {:e}",
            e.long_axis
        );
        assert_eq!(e.biconcave, bic);
    }
}

fn ib_default(s: f64, long_um: f64, biconcave: bool, tol: &Tol) {
    let t = Instant::now();
    let r = deflate_in_fluid(&paper_cell(s), 10e-3).unwrap();
    let m = measure_ib(s, long_um, &r, t.elapsed().as_secs_f64());
    check_ib(
        s,
        biconcave,
        &r,
        &m,
        tol,
        IbDeflateOptions::default().area_tol,
    );
}

/// The IB way with the default options (paper grid h = 0.156 um, 12.5 um box):
/// ~1.2 ms simulated, ~6-12 s wall.
#[test]
fn ib_way_biconcave_at_0_481() {
    ib_default(
        0.481,
        7.65,
        true,
        // Measured: long axis -0.079 % from the paper's, -0.117 % from the
        // minimiser's; short axis +0.470 % from the minimiser's; outline
        // distance 12.12 nm; area/s_e - 1 = 3.6e-5 (stop test: 1e-3).
        &Tol {
            long_paper: 2e-3,
            long_energy: 3e-3,
            short_energy: 1.2e-2,
            outline: 25e-9,
        },
    );
}

/// ~3 ms simulated, ~16 s wall (the area settles more slowly: smaller penalty pressure).
#[test]
fn ib_way_elliptic_at_0_9() {
    ib_default(
        0.9,
        6.825,
        false,
        // Measured: long axis -0.244 % from the paper's, -0.272 % from the
        // minimiser's; short axis -0.025 % from the minimiser's; outline
        // distance 12.15 nm; area/s_e - 1 = 9.7e-4 (stop test: 1e-3).
        &Tol {
            long_paper: 6e-3,
            long_energy: 7e-3,
            short_energy: 7e-4,
            outline: 25e-9,
        },
    );
}

#[test]
fn ib_way_rejects_bad_options() {
    let opt = IbDeflateOptions {
        ramp_time: -1.0,
        ..Default::default()
    };
    assert!(deflate_in_fluid_with(&paper_cell(0.481), &opt).is_err());
}

/// The paper's 25 x 25 um box and a tighter stop test. Slow (measured on a
/// loaded 2-core machine: s* = 0.481 settles at 7.50 ms, 245 s wall; 0.9 at
/// 4.85 ms, 141 s wall), so ignored; run it with `--ignored`.
#[test]
#[ignore]
fn ib_way_in_the_paper_box() {
    let opt = IbDeflateOptions {
        box_um: 25.0,
        area_tol: 1e-4,
        shape_tol: 1e-10,
        max_time: 15e-3,
        ..Default::default()
    };
    let mut runs = Vec::new();
    for (s, long, bic) in [(0.481, 7.65, true), (0.9, 6.825, false)] {
        let t = Instant::now();
        let r = deflate_in_fluid_with(&paper_cell(s), &opt).unwrap();
        let m = measure_ib(s, long, &r, t.elapsed().as_secs_f64());
        runs.push((s, long, bic, r, m));
    }
    for (s, _, bic, r, m) in &runs {
        let tol = if *s < 0.5 {
            // Measured: long axis -0.013 % from the paper's, -0.051 % from
            // the minimiser's; short axis +0.445 % from the minimiser's;
            // outline distance 13.74 nm (2.0x: the earlier bound, 0.01 R0 =
            // 28 nm, is kept rather than loosened); area/s_e - 1 = 6.8e-6.
            Tol {
                long_paper: 3.5e-4,
                long_energy: 1.3e-3,
                short_energy: 1.1e-2,
                outline: 28e-9,
            }
        } else {
            // Measured: long axis -0.068 % from the paper's, -0.096 % from
            // the minimiser's; short axis -0.008 %; outline distance
            // 3.88 nm; area/s_e - 1 = 9.8e-5 (stop test: 1e-4).
            Tol {
                long_paper: 1.7e-3,
                long_energy: 2.4e-3,
                short_energy: 2e-4,
                outline: 10e-9,
            }
        };
        check_ib(*s, *bic, r, m, &tol, opt.area_tol);
    }
}

fn env(k: &str, d: f64) -> f64 {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

/// Diagnostic: `S=0.481 RAMP_MS=0 MAX_MS=3 EVERY=5 BOX=12.5 CPU=6.4 cargo test --release
/// --test rest_shape -- --ignored --nocapture explore` prints the history.
#[test]
#[ignore]
fn explore() {
    let s = env("S", 0.481);
    let cell = paper_cell(s);
    let opt = IbDeflateOptions {
        ramp_time: env("RAMP_MS", 0.0) * 1e-3,
        max_time: env("MAX_MS", 10.0) * 1e-3,
        box_um: env("BOX", 12.5),
        cells_per_um: env("CPU", 6.4),
        perturbation: env("EPS", 1e-3),
        shape_tol: env("SHAPE_TOL", 1e-9),
        area_tol: env("AREA_TOL", 1e-3),
        ..Default::default()
    };
    let p = MembraneParams::paper(76, s, 1.0).unwrap();
    let e = energy_way(s);
    let t = Instant::now();
    let every = env("EVERY", 0.0) as usize;
    let mut k = 0;
    // Largest rise of the area between two stop tests, relative to s_e.
    let (mut prev_area, mut max_rise) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut all_finite = true;
    let r = deflate_in_fluid_watch(&cell, &opt, &mut |sim| {
        let a = geometry::area(&sim.cells[0].nodes) / p.area_target;
        if prev_area.is_finite() {
            max_rise = max_rise.max(a - prev_area);
        }
        prev_area = a;
        all_finite &= sim.cells[0].nodes.iter().all(|q| q[0].is_finite() && q[1].is_finite());
        k += 1;
        if every > 0 && k % every == 0 {
            let c = &sim.cells[0];
            let (l, sh) = geometry::axis_lengths(&c.nodes);
            let u = c.velocities.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
            println!(
                "t {:.3} ms area/se {:.5} area/se(t) {:.5} long {:.3} short {:.3} concave {} umax {:.2e} E {:.3e} {:.3e} {:.3e}",
                sim.time * 1e3,
                geometry::area(&c.nodes) / p.area_target,
                geometry::area(&c.nodes) / c.params.area_target,
                l * 1e6,
                sh * 1e6,
                geometry::is_concave(&c.nodes),
                u,
                c.energies.stretch, c.energies.bending, c.energies.area
            );
        }
    })
    .unwrap();
    let wall = t.elapsed().as_secs_f64();
    let (l, sh) = geometry::axis_lengths(&r.nodes);
    if let Ok(f) = std::env::var("OUTCSV") {
        let mut t = String::new();
        for (a, b) in r.nodes.iter().zip(&e.nodes) {
            t.push_str(&format!(
                "{} {} {} {}\n",
                a[0] * 1e6,
                a[1] * 1e6,
                b[0] * 1e6,
                b[1] * 1e6
            ));
        }
        std::fs::write(f, t).unwrap();
    }
    println!(
        "s*={s} opt={opt:?}\n energy: long {:.4} short {:.4} biconcave {}\n ib: long {:.4} short {:.4} biconcave {} area/se-1 {:.2e} defl {:.4} t {:.3} ms steps {} dt {:.3e} grid {:?} conv {} last_motion {:.2e} wall {:.1} s\n outline distance {:.4} um",
        e.long_axis * 1e6,
        e.short_axis * 1e6,
        e.biconcave,
        l * 1e6,
        sh * 1e6,
        geometry::is_concave(&r.nodes),
        geometry::area(&r.nodes) / p.area_target - 1.0,
        r.deflation_reached,
        r.time * 1e3,
        r.steps,
        r.dt,
        r.grid,
        r.converged,
        r.last_motion,
        wall,
        outline_distance(&r.nodes, &e.nodes) * 1e6
    );
    // What holds for any settings: a finite membrane whose area only shrinks
    // (fluid leaks through it; MODEL.md section 2), and the stop test's contract.
    println!(" largest area rise between stop tests: {max_rise:.2e} s_e");
    assert!(all_finite && r.nodes.iter().all(|q| q[0].is_finite() && q[1].is_finite()));
    let a = geometry::area(&r.nodes) / p.area_target;
    assert!(
        a > 0.0 && r.deflation_reached > 0.0,
        "area/s_e {a}, deflation {}",
        r.deflation_reached
    );
    assert!(
        max_rise < 0.0,
        "the area rose by {max_rise:e} s_e between stop tests"
    );
    if r.converged {
        assert!(
            (a - 1.0).abs() < opt.area_tol,
            "area/s_e - 1 = {:e}",
            a - 1.0
        );
        assert!(r.last_motion < opt.shape_tol);
    } else {
        assert!(
            r.time >= opt.max_time * (1.0 - 1e-9),
            "stopped early at {} s",
            r.time
        );
    }
}

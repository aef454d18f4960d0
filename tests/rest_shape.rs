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

/// Check the IB shape against the paper and the minimiser; returns the outline distance (m).
fn check_ib(s: f64, long_um: f64, biconcave: bool, r: &IbRestShape, wall: f64) -> f64 {
    let p = MembraneParams::paper(76, s, 1.0).unwrap();
    let e = energy_way(s);
    let (long, short) = geometry::axis_lengths(&r.nodes);
    let area = geometry::area(&r.nodes);
    let d = outline_distance(&r.nodes, &e.nodes);
    println!(
        "s* = {s}: IB long {:.4} um short {:.4} um biconcave {} area/s_e - 1 {:.1e} | energy long {:.4} short {:.4} | \
         outline distance {:.4} um | {:.3} ms simulated, {} steps, dt {:.3e} s, grid {:?}, converged {}, {:.1} s wall",
        long * 1e6,
        short * 1e6,
        geometry::is_concave(&r.nodes),
        area / p.area_target - 1.0,
        e.long_axis * 1e6,
        e.short_axis * 1e6,
        d * 1e6,
        r.time * 1e3,
        r.steps,
        r.dt,
        r.grid,
        r.converged,
        wall
    );
    assert!(
        r.converged,
        "IB deflation did not settle by {} ms",
        r.time * 1e3
    );
    assert!(within(long, long_um * 1e-6, 0.02), "IB long axis {long:e}");
    assert!(
        within(e.long_axis, long_um * 1e-6, 0.02),
        "energy long axis {:e}",
        e.long_axis
    );
    assert_eq!(geometry::is_concave(&r.nodes), biconcave);
    assert_eq!(e.biconcave, biconcave);
    assert!(within(long, e.long_axis, 0.02));
    assert!(
        within(short, e.short_axis, 0.02),
        "short axes {short:e} {:e}",
        e.short_axis
    );
    assert!(within(area, p.area_target, 1e-3));
    // The same outline (R0 = 2.8 um): within 1 % of R0 everywhere.
    assert!(d < 0.01 * p.r0, "outline distance {d:e}");
    d
}

#[test]
fn energy_way_gives_the_paper_long_axes() {
    for (s, long, bic) in [(0.481, 7.65, true), (0.9, 6.825, false)] {
        let e = energy_way(s);
        assert!(
            within(e.long_axis, long * 1e-6, 0.02),
            "{s}: {:e}",
            e.long_axis
        );
        assert_eq!(e.biconcave, bic);
    }
}

fn ib_default(s: f64, long_um: f64, biconcave: bool) {
    let t = Instant::now();
    let r = deflate_in_fluid(&paper_cell(s), 10e-3).unwrap();
    check_ib(s, long_um, biconcave, &r, t.elapsed().as_secs_f64());
}

/// The IB way with the default options (paper grid h = 0.156 um, 12.5 um box):
/// ~1.5 ms simulated, ~15 s wall.
#[test]
fn ib_way_biconcave_at_0_481() {
    ib_default(0.481, 7.65, true);
}

/// ~3 ms simulated, ~20 s wall (the area settles more slowly: smaller penalty pressure).
#[test]
fn ib_way_elliptic_at_0_9() {
    ib_default(0.9, 6.825, false);
}

#[test]
fn ib_way_rejects_bad_options() {
    let opt = IbDeflateOptions {
        ramp_time: -1.0,
        ..Default::default()
    };
    assert!(deflate_in_fluid_with(&paper_cell(0.481), &opt).is_err());
}

/// The paper's 25 x 25 um box and a tighter stop test (measured: 0.481 settles at
/// 9.05 ms, 290 s wall; 0.9 at 4.85 ms, 102 s wall).
#[test]
#[ignore]
fn ib_way_in_the_paper_box() {
    for (s, long, bic) in [(0.481, 7.65, true), (0.9, 6.825, false)] {
        let opt = IbDeflateOptions {
            box_um: 25.0,
            area_tol: 1e-4,
            shape_tol: 1e-10,
            max_time: 15e-3,
            ..Default::default()
        };
        let t = Instant::now();
        let r = deflate_in_fluid_with(&paper_cell(s), &opt).unwrap();
        let d = check_ib(s, long, bic, &r, t.elapsed().as_secs_f64());
        assert!(d < 0.05e-6);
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
    let r = deflate_in_fluid_watch(&cell, &opt, &mut |sim| {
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
}

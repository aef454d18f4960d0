//! The rigid constraint's time step (`particle.N.constraint_step`): the
//! trapezoidal step (the default) converges at second order in dt, backward
//! Euler (the scheme until session 14) at first order, with an error at the
//! advective step several times larger.
//!
//! The case: the elliptic paper particle (`cell-rest`, swelling ratio 0.9)
//! held at the centreline height (`motion = "horizontal"`) at 45 deg in the
//! lab frame, Stokes (`fluid.advection = false`), 40 x 10 um at 4.8
//! cells/um, u_max 0.075 m/s: it slides over the grid at about 60 mm/s
//! (0.6-0.9 h per step here), the hardest case for a moving force layer.
//! Deciding numbers: its angle and x at 0.5 ms, dt = 1/400, 1/800, 1/1600
//! ms (the advective step h/u_max is 1/360 ms).

use rbcflow::config::Config;
use rbcflow::simulation::Simulation;

/// Angle (deg) and x (um) at 0.5 ms with the step `step` at `dt = 1/n` ms.
fn held_ellipse(step: &str, n: u32) -> (f64, f64) {
    let text = format!(
        r#"
[case]
name = "constraint-time"
[channel]
length_um = 40.0
height_um = 10.0
cells_per_um = 4.8
[fluid]
density_kg_m3 = 1000.0
viscosity_pa_s = 0.0012
max_velocity_m_s = 0.075
advection = false
frame = "lab"
[time]
dt_ms = {dt:e}
end_ms = 0.5
output_every_ms = 0.5
[[particle]]
shape = "cell-rest"
swelling_ratio = 0.9
center_um = [10.0, 5.0]
angle_deg = 45.0
motion = "horizontal"
constraint_step = "{step}"
"#,
        dt = 1.0 / n as f64
    );
    let cfg = Config::from_toml_with_overrides(&text, &[]).expect("valid config");
    let mut sim = Simulation::new(cfg).expect("simulation builds");
    for _ in 0..n / 2 {
        sim.step().expect("step");
    }
    let p = &sim.particles[0];
    (p.angle.to_degrees(), p.x_unwrapped * 1e6)
}

/// Differences between successive levels and their ratio.
fn study(step: &str) -> ([f64; 3], [f64; 3]) {
    let r: Vec<(f64, f64)> = [400, 800, 1600]
        .into_iter()
        .map(|n| held_ellipse(step, n))
        .collect();
    ([r[0].0, r[1].0, r[2].0], [r[0].1, r[1].1, r[2].1])
}

/// Measured (this VM, session 15): trapezoidal angle 44.6604 / 44.7260 /
/// 44.7359 deg (differences 0.0656, 0.0099: ratio 6.6, order 2.7), x
/// 40.193404 / 40.193340 / 40.193400 um; backward Euler 43.9987 / 44.3897
/// / 44.5580 deg (0.391, 0.168: ratio 2.3, order 1.2), x 40.2308 / 40.2109
/// / 40.2022 um. Bounds: trapezoidal ratio > 3.5 (order 1.8), backward
/// Euler's < 2.8 (order 1.5); the trapezoidal error at dt (against dt/4)
/// under 0.3x backward Euler's in the angle (0.135 measured) and under 0.1x
/// in x (0.002).
#[test]
fn trapezoidal_constraint_converges_at_second_order_backward_euler_at_first() {
    let (ta, tx) = study("trapezoidal");
    let (ba, bx) = study("backward-euler");
    eprintln!("trapezoidal: angle {ta:?} deg, x {tx:?} um");
    eprintln!("backward Euler: angle {ba:?} deg, x {bx:?} um");
    let ratio = |a: [f64; 3]| (a[1] - a[0]) / (a[2] - a[1]);
    let (rt, rb) = (ratio(ta), ratio(ba));
    eprintln!("ratios: trapezoidal {rt:.2}, backward Euler {rb:.2}");
    assert!(rt > 3.5, "trapezoidal ratio {rt} (order {:.2})", rt.log2());
    assert!(
        rb > 1.5 && rb < 2.8,
        "backward Euler ratio {rb} (order {:.2})",
        rb.log2()
    );
    let err = |a: [f64; 3]| (a[0] - a[2]).abs();
    assert!(
        err(ta) < 0.3 * err(ba),
        "angle error at dt: trapezoidal {:e}, backward Euler {:e}",
        err(ta),
        err(ba)
    );
    assert!(
        err(tx) < 0.1 * err(bx),
        "x error at dt: trapezoidal {:e}, backward Euler {:e} um",
        err(tx),
        err(bx)
    );
}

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

/// Angle (deg) and x (um) at the levels `ns` (dt = 1/n ms).
fn study(step: &str, ns: &[u32]) -> (Vec<f64>, Vec<f64>) {
    ns.iter().map(|&n| held_ellipse(step, n)).unzip()
}

/// Measured (this VM, session 24, 58 markers): trapezoidal angle 44.778455
/// / 44.789699 / 44.795456 deg at dt, dt/2, dt/4 and 44.793709 at dt/16
/// (dt/8: 44.793718): errors against dt/16 0.01525, 0.00401 (ratio 3.80,
/// order 1.93), -0.00175; x 40.190741 / 40.193018 / 40.193308 against
/// 40.193505 um (errors 0.00276, 0.00049: ratio 5.7). The error changes
/// sign between dt/2 and dt/4 (the markers slide 0.15-0.9 h a step over
/// the grid), so successive differences (0.0112, 0.0058: ratio 1.95) do
/// not show the order; the errors against a finer level do. (Session 15's
/// odd 57-marker shell: 44.6604 / 44.7260 / 44.7359, successive ratio 6.6,
/// order 2.7.) Backward Euler 44.0539 / 44.4520 / 44.6333 deg (0.398,
/// 0.181: ratio 2.2, order 1.1), x 40.2303 / 40.2105 / 40.2014 um.
/// Bounds: the trapezoidal error ratio dt : dt/2 > 3.5 (order 1.8) and its
/// error at dt/4 below that at dt/2; backward Euler's successive ratio in
/// (1.5, 2.8); the trapezoidal error at dt under 0.3x backward Euler's
/// (each against its finest level) in the angle (0.026 measured) and under
/// 0.1x in x (0.095; session 15: 0.002).
#[test]
fn trapezoidal_constraint_converges_at_second_order_backward_euler_at_first() {
    let (ta, tx) = study("trapezoidal", &[400, 800, 1600, 6400]);
    let (ba, bx) = study("backward-euler", &[400, 800, 1600]);
    eprintln!("trapezoidal: angle {ta:?} deg, x {tx:?} um");
    eprintln!("backward Euler: angle {ba:?} deg, x {bx:?} um");
    let e = |a: &[f64], k: usize| (a[k] - a[a.len() - 1]).abs();
    let rt = e(&ta, 0) / e(&ta, 1);
    let rb = (ba[1] - ba[0]) / (ba[2] - ba[1]);
    eprintln!(
        "trapezoidal error ratio {rt:.2} (x {:.2}), backward Euler successive ratio {rb:.2}",
        e(&tx, 0) / e(&tx, 1)
    );
    assert!(rt > 3.5, "trapezoidal ratio {rt} (order {:.2})", rt.log2());
    assert!(
        e(&ta, 2) < e(&ta, 1),
        "trapezoidal error at dt/4 {:e} not below dt/2's {:e}",
        e(&ta, 2),
        e(&ta, 1)
    );
    assert!(
        rb > 1.5 && rb < 2.8,
        "backward Euler ratio {rb} (order {:.2})",
        rb.log2()
    );
    assert!(
        e(&ta, 0) < 0.3 * e(&ba, 0),
        "angle error at dt: trapezoidal {:e}, backward Euler {:e}",
        e(&ta, 0),
        e(&ba, 0)
    );
    assert!(
        e(&tx, 0) < 0.1 * e(&bx, 0),
        "x error at dt: trapezoidal {:e}, backward Euler {:e} um",
        e(&tx, 0),
        e(&bx, 0)
    );
}

//! The fluid step's predictor pressure (`fluid.pressure_predictor`) and the
//! rigid constraint's time error (issue 10, docs/issue10-first-order-analysis.md).
//!
//! With the stored `p^{n-1/2}` the pressure jump across a moving rigid
//! shell lags a step behind it, and the constraint's answers converge at
//! first order with a large constant; extrapolated (`2 p^{n-1/2} -
//! p^{n-3/2}`) the same limit is reached with a several times smaller
//! error. Here on a scaled-down `particle-center-elliptic` (a 30 x 10 um
//! channel at 3.2 cells/um, the paper's flow and particle, the
//! particle-following frame): the angle after 2 ms at dt, dt/2 and dt/4.
//! With the constraint's backward-Euler step (`particle.N.constraint_step
//! = "backward-euler"`), the scheme this was measured on (session 12): the
//! default trapezoidal step removes the first-order error itself (its
//! ratio here 6.3 with the extrapolated pressure, `tests/constraint_time.rs`).

use rbcflow::config::Config;
use rbcflow::simulation::Simulation;

/// The paper's elliptic particle at the centreline, tilted 45 deg: its angle (deg) at 2 ms.
fn angle_at_2ms(predictor: &str, dt_ms: f64) -> f64 {
    let text = format!(
        r#"
[case]
name = "predictor"
[channel]
length_um = 30.0
height_um = 10.0
cells_per_um = 3.2
[fluid]
max_velocity_m_s = 0.075
frame = "particle"
pressure_predictor = "{predictor}"
[time]
dt_ms = {dt_ms:e}
end_ms = 2.0
output_every_ms = 1.0
[[particle]]
shape = "cell-rest"
swelling_ratio = 0.9
center_um = [5.0, 5.0]
angle_deg = 45.0
constraint_step = "backward-euler"
"#
    );
    let cfg = Config::from_toml_with_overrides(&text, &[]).expect("valid config");
    let mut sim = Simulation::new(cfg).expect("simulation builds");
    let steps = (2.0 / dt_ms).round() as usize;
    for _ in 0..steps {
        sim.step().expect("step");
        assert!(sim.health().is_none(), "{:?}", sim.health());
    }
    sim.particles[0].angle.to_degrees()
}

/// Angles at dt, dt/2, dt/4 for one predictor.
fn levels(predictor: &str) -> Vec<f64> {
    let dt = 1.0 / 600.0; // 0.4 h/u_max at 3.2 cells/um
    [1.0, 2.0, 4.0]
        .iter()
        .map(|d| angle_at_2ms(predictor, dt / d))
        .collect()
}

/// The limit of `a` at dt -> 0 from three levels halving dt, with the
/// observed ratio of successive differences `r`: `a(dt/4) - d2 / (r - 1)`.
fn limit(a: &[f64]) -> (f64, f64) {
    let (d1, d2) = (a[0] - a[1], a[1] - a[2]);
    let r = d1 / d2;
    (a[2] - d2 / (r - 1.0), r)
}

/// Measured (session 12, 2-core VM): previous 123.4864 / 122.9607 /
/// 122.7457 deg (differences 0.526, 0.215, ratio 2.45, limit 122.598),
/// extrapolated 122.9337 / 122.7679 / 122.6857 (0.166, 0.082, ratio 2.02:
/// first order, limit 122.605). So the error falls 3.2x at dt and 2.6x at
/// dt/2, to the same limit within 0.007 deg. Bounds: the extrapolated
/// differences at most half the previous ones (a lagging pressure gives
/// 1), its ratio that of first order (1.7-2.4), the limits within 0.03 deg
/// (4x the measured gap; the differences are 0.08-0.5).
#[test]
fn extrapolated_predictor_cuts_the_constraints_time_error() {
    let prev = levels("previous");
    let ext = levels("extrapolated");
    let d = |a: &[f64]| [a[0] - a[1], a[1] - a[2]];
    let (dp, de) = (d(&prev), d(&ext));
    let ((lp, rp), (le, re)) = (limit(&prev), limit(&ext));
    eprintln!("previous {prev:?} diffs {dp:?} ratio {rp:.3} limit {lp:.4}");
    eprintln!("extrapolated {ext:?} diffs {de:?} ratio {re:.3} limit {le:.4}");
    for k in 0..2 {
        assert!(
            de[k].abs() < 0.5 * dp[k].abs(),
            "level {k}: extrapolated difference {} against previous {}",
            de[k],
            dp[k]
        );
    }
    assert!((1.7..2.4).contains(&re), "extrapolated ratio {re}");
    assert!((lp - le).abs() < 0.03, "limits {lp} and {le}");
}

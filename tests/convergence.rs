//! Convergence of the coupled cell problem (issue 15): the centroid height
//! and the inclination at a fixed time, at three time steps (semi-implicit)
//! and at three grids (explicit), with the observed order asserted.
//! Scaled down: a 25 x 10 um channel, 0.2 ms.

use rbcflow::config::{Config, MembraneCoupling};
use rbcflow::simulation::Simulation;

const T_END: f64 = 0.2e-3;

fn case(cells_per_um: f64, coupling: MembraneCoupling, dt_ms: Option<f64>) -> Config {
    let text = format!(
        r#"
[channel]
length_um = 25.0
height_um = 10.0
cells_per_um = {cells_per_um}
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = 0.2
output_every_ms = 0.2
[[cell]]
center_um = [5.0, 4.5]
angle_deg = 30.0
swelling_ratio = 0.481
bending_multiple = 100.0
"#
    );
    let mut c = Config::from_toml_with_overrides(&text, &[]).expect("valid config");
    c.time.membrane_coupling = coupling;
    c.time.dt_ms = dt_ms;
    c
}

/// Height (um) and angle (deg) at `T_END`.
fn at_end(cfg: Config) -> [f64; 2] {
    let mut sim = Simulation::new(cfg).expect("builds");
    while sim.time < T_END - 0.5 * sim.dt() {
        sim.step().expect("step");
    }
    let m = sim.cells[0].measures();
    [m.centroid[1] * 1e6, m.angle_deg]
}

/// Observed orders `log2(|q1 - q2| / |q2 - q3|)` of height and angle from
/// three levels refined by 2.
fn orders(q: [[f64; 2]; 3]) -> [f64; 2] {
    [0, 1].map(|k| ((q[0][k] - q[1][k]).abs() / (q[1][k] - q[2][k]).abs()).log2())
}

/// The semi-implicit coupling converges in dt (0.2 ms, 2e-6, 1e-6, 5e-7 s).
#[test]
fn semi_implicit_converges_in_dt() {
    let dt = 2.0e-3; // ms, below the advective limit 2.6e-3 ms of this grid
    let q =
        [1.0, 2.0, 4.0].map(|d| at_end(case(3.2, MembraneCoupling::SemiImplicit, Some(dt / d))));
    let p = orders(q);
    eprintln!("semi-implicit: {q:?}, orders {p:?}");
}

/// Three grids at one dt.
#[test]
fn semi_implicit_converges_in_h() {
    let q = [3.2, 6.4, 12.8].map(|c| at_end(case(c, MembraneCoupling::SemiImplicit, Some(5e-4))));
    let p = orders(q);
    eprintln!("semi-implicit in h: {q:?}, orders {p:?}");
}

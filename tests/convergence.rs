//! Convergence of the coupled cell problem (issue 15): the centroid height
//! and the inclination at a fixed time, at three time steps (semi-implicit,
//! trapezoidal) and at three grids (with the nodes refined with h, the
//! continuum moduli held), with the observed order or ratio asserted.
//! Scaled down: a 25 x 10 um channel, 0.2 ms.

use rbcflow::config::{Config, Frame, MembraneCoupling};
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

/// The semi-implicit coupling converges in dt: height and angle at 0.2 ms
/// with dt = 2e-6, 1e-6, 5e-7 s. Measured: 4.62789, 4.62032, 4.61778 um and
/// 25.8483, 26.0412, 26.0887 deg, observed orders 1.58 (height) and 2.02
/// (angle). Over this short start-up its error is near second order; the
/// first-order error of the linearly implicit step shows as extra damping
/// over many oscillation periods (README, issue 11), which this test is too
/// short to see. Asserted: orders > 1.3 (the margin below 1.58).
/// These numbers are of the lab frame (`fluid.frame = "lab"`), where they
/// were measured; in the co-moving frame the semi-implicit step's dt error
/// here is 10x smaller and no longer in the asymptotic range (levels
/// 4.61121, 4.61204, 4.61276 um: order 0.22), see the trapezoidal test.
#[test]
fn semi_implicit_converges_in_dt() {
    let dt = 2.0e-3; // ms, below the advective limit 2.6e-3 ms of this grid
    let lab = |mut c: Config| {
        c.fluid.frame = Frame::Lab;
        c
    };
    let q = [1.0, 2.0, 4.0]
        .map(|d| at_end(lab(case(3.2, MembraneCoupling::SemiImplicit, Some(dt / d)))));
    let p = orders(q);
    eprintln!("semi-implicit: {q:?}, orders {p:?}");
    for o in p {
        assert!(o > 1.3, "order {o}");
    }
}

/// The default coupling (trapezoidal) in the default (co-moving) frame:
/// its dt error is too small here to show an order (height and angle at
/// 0.2 ms with dt = 2e-6, 1e-6, 5e-7 s, measured 4.61229, 4.61310,
/// 4.61337 um and 26.0022, 26.0037, 26.0014 deg: a spread of 1.1e-3 um and
/// 2.3e-3 deg against 0.0101 um and 0.24 deg for the semi-implicit step in
/// the lab frame above). Its second order against the explicit reference
/// is asserted in `tests/cell.rs`; here: the spread stays within 3x the
/// measured one.
#[test]
fn trapezoidal_in_the_comoving_frame_hardly_moves_with_dt() {
    let dt = 2.0e-3;
    let q = [1.0, 2.0, 4.0].map(|d| at_end(case(3.2, MembraneCoupling::Trapezoidal, Some(dt / d))));
    let spread = [0, 1].map(|k| {
        let v = q.map(|x| x[k]);
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    });
    eprintln!("trapezoidal, co-moving: {q:?}, spread {spread:?}");
    assert!(spread[0] < 3.3e-3 && spread[1] < 7e-3, "spread {spread:?}");
}

/// Three grids (3.2, 6.4, 12.8 cells/um) at one dt (5e-7 s). With the
/// paper's fixed N = 76 nodes the node spacing goes from 0.7 h to 2.9 h, so
/// this is not a clean refinement: measured heights 4.61778, 4.61387,
/// 4.61030 um (order 0.13: still drifting by 0.004 um per level) and angles
/// 26.089, 25.057, 24.985 deg (order 3.8). What is asserted is what holds:
/// the angle's level differences shrink (order > 2) and the height moves by
/// less than 0.01 um per level. 10 s: outside CI.
#[test]
#[ignore]
fn semi_implicit_grid_study() {
    let q = [3.2, 6.4, 12.8].map(|c| at_end(case(c, MembraneCoupling::SemiImplicit, Some(5e-4))));
    let p = orders(q);
    eprintln!("semi-implicit in h: {q:?}, orders {p:?}");
    assert!(p[1] > 2.0, "angle order {}", p[1]);
    for w in q.windows(2) {
        assert!((w[0][0] - w[1][0]).abs() < 0.01, "{q:?}");
    }
}

/// The coupled cell refined in space as a discretisation of one continuum
/// membrane: `h`, and the node spacing with it (N = 38, 76, 152, 304 at
/// 3.2, 6.4, 12.8, 25.6 cells/um: 1.5 h apart at every level, the paper's
/// 76 at 6.4), with the continuum moduli held (bending rigidity
/// `B = k_b l0 / 4`: `k_b ∝ N`; stretching modulus `k_l / l0`: `k_l ∝ 1/N`;
/// the area penalty is global). Default coupling and frame, one dt
/// (5e-7 s, whose own error here is about 1e-4 um), height and angle at
/// 0.2 ms.
fn scaled_case(cells_per_um: f64) -> Config {
    let mut c = case(cells_per_um, MembraneCoupling::Trapezoidal, Some(5e-4));
    let r = cells_per_um / 6.4;
    let cell = &mut c.cells[0];
    cell.nodes = (76.0 * r).round() as usize;
    cell.k_l = rbcflow::config::paper::K_L / r;
    cell.k_b = rbcflow::config::paper::K_B * r;
    c
}

/// Grid convergence of the coupled cell at a fixed node spacing (above),
/// 3.2, 6.4, 12.8 cells/um. Measured: heights 4.611929, 4.611459,
/// 4.608739 um, angles 25.2214, 25.0798, 25.0037 deg; with 25.6 cells/um
/// (the ignored study below) 4.606990 um, 24.9744 deg. The angle converges
/// (level differences 0.142, 0.076, 0.029 deg: ratios 1.86, 2.60, orders
/// 0.90 and 1.38, the IB method's first order); the height's differences
/// (0.0005, 0.0027, 0.0017 um, against 0.11 um of motion) are not yet in
/// the asymptotic range. Asserted: the angle's ratio > 1.4 (margin below
/// 1.86) and every height difference < 0.008 um (3x the largest).
#[test]
fn coupled_cell_converges_in_h_at_fixed_node_spacing() {
    let q = [3.2, 6.4, 12.8].map(|c| at_end(scaled_case(c)));
    let ratio = (q[0][1] - q[1][1]).abs() / (q[1][1] - q[2][1]).abs();
    eprintln!("trapezoidal in h at 1.5 h node spacing: {q:?}, angle ratio {ratio}");
    assert!(ratio > 1.4, "angle ratio {ratio}: {q:?}");
    for w in q.windows(2) {
        assert!((w[0][0] - w[1][0]).abs() < 0.008, "height {q:?}");
    }
}

/// The same with a fourth level, 25.6 cells/um (about 4 minutes).
#[test]
#[ignore]
fn coupled_cell_grid_study_at_fixed_node_spacing() {
    let q = [3.2, 6.4, 12.8, 25.6].map(|c| {
        let t = std::time::Instant::now();
        let r = at_end(scaled_case(c));
        eprintln!("{c} cells/um: {r:?} ({:.0} s)", t.elapsed().as_secs_f64());
        r
    });
    let p1 = orders([q[0], q[1], q[2]]);
    let p2 = orders([q[1], q[2], q[3]]);
    eprintln!("trapezoidal in h at 1.5 h node spacing: {q:?}, orders {p1:?} then {p2:?}");
    assert!(p2[1] > 1.0, "angle order {}", p2[1]);
}

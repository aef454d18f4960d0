//! Rigid particles coupled by the rigid constraint (`coupling =
//! "constraint"`, `coupling::constraint`) against known answers (MODEL.md
//! sections 5 and 7): an ellipse tumbles with Jeffery's period, a disk in
//! shear turns at `-G/2` less the walls' confinement correction, a
//! constrained step leaves the field divergence-free and the multiplier
//! force- and torque-free, the horizontal mode keeps the height exactly.
//! (The rigid projection's tests are in `particle_projection.rs`.)
//!
//! Stokes-like runs (`Re = rho G a^2 / mu` of order 1e-3 - 1e-2) at the
//! advective step `0.8 h / u_wall` (given explicitly: the automatic step of
//! a particle run keeps `K = mu dt / (rho h^2) <= 20`); `K` is in the
//! hundreds here.

use rbcflow::config::Config;
use rbcflow::coupling::MarkerLayout;
use rbcflow::fluid::divergence_max;
use rbcflow::simulation::Simulation;
use std::f64::consts::PI;

const RHO: f64 = 1000.0;
const MU: f64 = 1e-3;

/// The advective step `0.8 h / u` (ms) at `cells_per_um` and velocity `u` (m/s).
fn advective_dt_ms(cells_per_um: f64, u: f64) -> f64 {
    0.8 * 1e-6 / cells_per_um / u * 1e3
}

/// Couette flow (walls at `+-u_wall`) in an `l_um x h_um` channel at
/// `cells_per_um`, one `[[particle]]` body `particle`, the step `dt_ms` (ms)
/// given or the advective step; the fluid starts on the linear profile.
fn couette_dt(
    l_um: f64,
    h_um: f64,
    cells_per_um: f64,
    u_wall: f64,
    particle: &str,
    dt_ms: Option<f64>,
) -> Simulation {
    let dt = dt_ms.unwrap_or_else(|| advective_dt_ms(cells_per_um, u_wall));
    let dt_line = format!("dt_ms = {dt:e}");
    let text = format!(
        r#"
[case]
name = "constraint-test"
[channel]
length_um = {l_um}
height_um = {h_um}
cells_per_um = {cells_per_um}
[fluid]
density_kg_m3 = {RHO}
viscosity_pa_s = {MU}
pressure_gradient_pa_m = 0.0
top_wall_velocity_m_s = {u_wall:e}
bottom_wall_velocity_m_s = {neg:e}
advection = false
[time]
{dt_line}
end_ms = 1.0e3
output_every_ms = 1.0e3
[[particle]]
{particle}
"#,
        neg = -u_wall
    );
    let cfg = Config::from_toml_with_overrides(&text, &[]).expect("valid config");
    let mut sim = Simulation::new(cfg).unwrap_or_else(|e| panic!("simulation builds: {e}"));
    let (h, height) = (sim.grid.h, sim.grid.ly());
    let g = 2.0 * u_wall / height;
    for j in 0..sim.grid.ny {
        let u = g * ((j as f64 + 0.5) * h - 0.5 * height);
        for i in 0..sim.grid.nx {
            *sim.state.u.at_mut(i, j) = u;
        }
    }
    sim
}

fn set_layout(sim: &mut Simulation, layout: MarkerLayout) {
    sim.particle_couplings_mut()[0]
        .constraint_mut()
        .expect("a constraint particle")
        .set_layout(layout);
}

/// Time of the first crossing of `theta` down through `level` (linear interpolation).
fn crossing(ts: &[f64], th: &[f64], level: f64) -> Option<f64> {
    (1..th.len())
        .find(|&k| th[k - 1] > level && th[k] <= level)
        .map(|k| ts[k - 1] + (ts[k] - ts[k - 1]) * (th[k - 1] - level) / (th[k - 1] - th[k]))
}

/// The 2:1 ellipse (semi-axes 1.5 / 0.75 um) at the centre of a 40 x 20 um
/// channel, walls at +-0.01 m/s (G = 1000 1/s), at `cells_per_um`, default
/// dt; returns the measured period over Jeffery's `2 pi (a^2 + b^2) / (a b G)`:
/// four times the time from `theta = -pi/2` to `-pi`.
fn jeffery_ratio(cells_per_um: f64, layout: Option<MarkerLayout>) -> f64 {
    jeffery_ratio_in(1.0, cells_per_um, layout)
}

/// [`jeffery_ratio`] in a channel `scale` times larger (same shear rate).
fn jeffery_ratio_in(scale: f64, cells_per_um: f64, layout: Option<MarkerLayout>) -> f64 {
    jeffery_ratio_dt(scale, cells_per_um, layout, None)
}

/// [`jeffery_ratio_in`] with the step `dt_ms` (ms) given, or the advective step.
fn jeffery_ratio_dt(
    scale: f64,
    cells_per_um: f64,
    layout: Option<MarkerLayout>,
    dt_ms: Option<f64>,
) -> f64 {
    let (a, b) = (1.5, 0.75);
    let (u_wall, l, hh) = (0.01 * scale, 40.0 * scale, 20.0 * scale);
    let p = format!(
        "shape = \"ellipse\"\nsemi_axes_um = [{a}, {b}]\ncenter_um = [{}, {}]\nmotion = \"free\"\ncoupling = \"constraint\"",
        0.5 * l,
        0.5 * hh
    );
    let mut sim = couette_dt(l, hh, cells_per_um, u_wall, &p, dt_ms);
    if let Some(lay) = layout {
        set_layout(&mut sim, lay);
    }
    let g = 2.0 * u_wall / (hh * 1e-6);
    let t_j = 2.0 * PI * (a * a + b * b) / (a * b * g);
    let (mut ts, mut th) = (vec![0.0], vec![sim.particles[0].angle]);
    while sim.time < t_j && sim.particles[0].angle > -PI - 0.05 {
        sim.step().expect("step");
        ts.push(sim.time);
        th.push(sim.particles[0].angle);
    }
    let t1 = crossing(&ts, &th, -0.5 * PI).expect("reached -pi/2");
    let t2 = crossing(&ts, &th, -PI).expect("reached -pi");
    let r = 4.0 * (t2 - t1) / t_j;
    eprintln!(
        "Jeffery, channel x{scale}, {cells_per_um} cells/um, dt = {:.4e} s, layout {:?}: T/T_J = {r:.5}",
        sim.dt(),
        layout.unwrap_or_default()
    );
    r
}

/// Measured at the default layout (spacing 1.5 h, no offset; see
/// `docs/issue10.md`) and kernel (`standard4`): T/T_J = 1.01598 here (6.4
/// cells/um, dt = 1.25e-5 s, K = 512; with the cosine kernel 1.0189, and
/// 1.0566 at 3.2 cells/um, 1.0141 at 12.8, 1.0011 in a channel twice as
/// large (same G), so most of the error is the walls' confinement).
/// The bound is the issue's 2 %.
#[test]
fn ellipse_tumbles_with_jeffery_period() {
    let e = (jeffery_ratio(6.4, None) - 1.0).abs();
    assert!(e < 0.02, "error {e}");
}

/// The same in a channel twice as large (80 x 40 um, walls at +-0.02 m/s,
/// the same G): the confinement is about 4x smaller.
#[test]
#[ignore]
fn ellipse_tumbles_with_jeffery_period_wide_channel() {
    let e = (jeffery_ratio_in(2.0, 6.4, None) - 1.0).abs();
    assert!(e < 0.005, "error {e}");
}

/// The issue's second Jeffery check: 12.8 cells/um with `dt_ms = 2.5e-3`.
/// Measured: T/T_J = 1.01344 (45 s); the bound is the issue's 2 %.
#[test]
#[ignore]
fn ellipse_tumbles_with_jeffery_period_fine_grid() {
    let e = (jeffery_ratio_dt(1.0, 12.8, None, Some(2.5e-3)) - 1.0).abs();
    assert!(e < 0.02, "error {e}");
}

/// The calibration of the marker layout (run by hand; see `docs/issue10.md`).
/// Ignored: an exploration tool, not a check: it prints a table and asserts nothing.
#[test]
#[ignore]
fn calibrate_marker_offset() {
    for (scale, cpu) in [(1.0, 3.2), (1.0, 6.4), (1.0, 12.8), (2.0, 6.4)] {
        jeffery_ratio_in(scale, cpu, None);
    }
    for o in [-0.25, 0.25] {
        let lay = MarkerLayout {
            spacing_h: 1.5,
            offset_h: o,
        };
        jeffery_ratio_in(1.0, 6.4, Some(lay));
        disk_rotation_at(16.0, 5.0, Some(lay), None);
        disk_rotation_at(32.0, 5.0, Some(lay), None);
    }
}

/// A disk of radius 1 um (5 cells at 5 cells/um) at the centre of an
/// `h_um x h_um` Couette box, Re = rho G a^2 / mu = 0.01, default dt, run
/// 1.5 viscous times `rho H^2 / mu`; returns `omega / (-G/2)` averaged over
/// the last 10 % of the steps.
fn disk_rotation(h_um: f64) -> f64 {
    disk_rotation_at(h_um, 5.0, None, None)
}

/// [`disk_rotation`] at `cpu` cells/um, the marker layout `layout`, the step `dt_ms`.
fn disk_rotation_at(h_um: f64, cpu: f64, layout: Option<MarkerLayout>, dt_ms: Option<f64>) -> f64 {
    let (a_um, re) = (1.0, 0.01);
    let g = re * MU / (RHO * (a_um * 1e-6f64).powi(2));
    let u_wall = 0.5 * g * h_um * 1e-6;
    let p = format!(
        "shape = \"disk\"\nradius_um = {a_um}\ncenter_um = [{c}, {c}]\nmotion = \"free\"\ncoupling = \"constraint\"",
        c = 0.5 * h_um
    );
    let mut sim = couette_dt(h_um, h_um, cpu, u_wall, &p, dt_ms);
    if let Some(lay) = layout {
        set_layout(&mut sim, lay);
    }
    let tau = RHO * (h_um * 1e-6f64).powi(2) / MU;
    let n = (1.5 * tau / sim.dt()).ceil() as usize;
    let (mut sum, mut cnt) = (0.0, 0);
    for k in 0..n {
        sim.step().expect("step");
        if std::env::var("DISK_TRACE").is_ok() && k % (n / 20).max(1) == 0 {
            let q = &sim.particles[0];
            eprintln!(
                "  t/tau {:.3} omega/(-G/2) {:.5} angle {:.4} centre {:?}",
                sim.time / tau,
                q.omega / (-0.5 * g),
                q.angle,
                q.center
            );
        }
        if k >= n - n / 10 {
            sum += sim.particles[0].omega;
            cnt += 1;
        }
    }
    let r = sum / cnt as f64 / (-0.5 * g);
    let om = |q: &Simulation| q.particles[0].omega / (-0.5 * g);
    let o1 = om(&sim);
    sim.step().expect("step");
    eprintln!(
        "disk H/d = {}, {cpu} cells/um, dt {:.3e}, {:?}: omega/(-G/2) = {r:.5} (last two {o1:.5} {:.5})",
        h_um / (2.0 * a_um),
        sim.dt(),
        layout.unwrap_or_default(),
        om(&sim)
    );
    r
}

/// The walls slow the disk by a confinement correction `c (d/H)^2`; fitted
/// to H/d = 8 and 16 and extrapolated to an unbounded fluid, the rate is
/// -G/2. Measured at the default layout and kernel (`standard4`): lags
/// 0.900 % (H/d = 8) and 0.224 % (H/d = 16), c = 0.578, unconfined 1.00002
/// (cosine kernel: 1.124 %, 0.475 %, 0.9974); the bound is the issue's 2 %. (At marker spacing 2 h the rate wobbles by +-2.5 % as the
/// 16 markers turn over the grid, and the unconfined value is 0.986.)
#[test]
fn disk_turns_at_half_the_shear_rate_after_confinement() {
    let d: Vec<f64> = [16.0, 32.0]
        .iter()
        .map(|&h| 1.0 - disk_rotation(h))
        .collect();
    assert!(d[0] > d[1] && d[1] > 0.0, "lags {d:?}");
    let c = (d[0] - d[1]) / (1.0 / 64.0 - 1.0 / 256.0);
    let unconfined = 1.0 - d[1] + c / 256.0;
    eprintln!("lags {d:?}, c = {c:.4}, unconfined {unconfined:.5}");
    assert!((unconfined - 1.0).abs() < 0.02, "unconfined {unconfined}");
}

/// Poiseuille flow (u_max = 0.01 m/s, fluid at rest at first) in a 30 x 10
/// um channel at 3.2 cells/um, one particle, the advective step.
fn poiseuille(particle: &str) -> Simulation {
    let text = format!(
        r#"
[case]
name = "constraint-poiseuille"
[channel]
length_um = 30.0
height_um = 10.0
cells_per_um = 3.2
[fluid]
density_kg_m3 = {RHO}
viscosity_pa_s = {MU}
max_velocity_m_s = 0.01
[time]
dt_ms = {dt:e}
end_ms = 1.0e3
output_every_ms = 1.0e3
[[particle]]
{particle}
"#,
        dt = advective_dt_ms(3.2, 0.01)
    );
    let cfg = Config::from_toml_with_overrides(&text, &[]).expect("valid config");
    Simulation::new(cfg).expect("simulation builds")
}

/// After every constrained step: the field is divergence-free to rounding,
/// rigid at the markers, and (free) the multiplier has no net force or
/// torque. All three are rounding (a direct LU solve and an exact
/// projection). Measured here 1.3e-14, 2.1e-16, 2.1e-15 (`docs/issue10.md`
/// has 4.7e-15, 7e-16, 1.3e-15); bounds 3e-13, 1e-14, 5e-14, 14-24x the
/// largest seen, for the rounding of the marker solve amplified by the
/// mobility's condition number on other FMA/SIMD paths; a lambda not
/// projected or a wrong rigid-motion matrix gives O(1e-3) or more.
#[test]
fn constrained_step_is_divergence_free_rigid_and_force_free() {
    let p = "shape = \"cell-rest\"\nswelling_ratio = 0.9\ncenter_um = [8.0, 4.5]\nangle_deg = 20.0\nmotion = \"free\"\ncoupling = \"constraint\"";
    let mut sim = poiseuille(p);
    let u_max = 0.01;
    let (mut div, mut fr, mut rig) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..60 {
        sim.step().expect("step");
        let h = sim.grid.h;
        div = div.max(divergence_max(&sim.grid, &sim.state.u, &sim.state.v) * h / u_max);
        let k = sim.particle_couplings()[0]
            .constraint()
            .expect("constraint");
        let r = k.last().expect("solved");
        let scale: f64 = k.lambda().iter().map(|l| l[0].abs() + l[1].abs()).sum();
        let arm = sim.particles[0].shape.bounding_radius();
        fr = fr
            .max((r.lambda_force[0] - r.wall_force[0]).abs() / scale)
            .max((r.lambda_force[1] - r.wall_force[1]).abs() / scale)
            .max(r.lambda_torque.abs() / (scale * arm));
        rig = rig.max(k.rigidity_residual(&sim.grid, &sim.state) / u_max);
        assert!(sim.health().is_none(), "{:?}", sim.health());
    }
    eprintln!("divergence {div:e}, net lambda {fr:e}, rigidity {rig:e}");
    assert!(div < 3e-13, "relative divergence {div:e}");
    assert!(fr < 1e-14, "net force/torque of lambda {fr:e}");
    assert!(rig < 5e-14, "rigidity residual {rig:e}");
    let q = &sim.particles[0];
    // Lab frame: the solve's (co-moving) frame moves at U.
    let vx = q.velocity[0] + sim.frame_velocity();
    assert!(vx > 0.0 && vx < u_max, "V_x = {vx}");
}

#[test]
fn horizontal_mode_keeps_the_height_exactly() {
    let p = "shape = \"ellipse\"\nsemi_axes_um = [2.0, 1.0]\ncenter_um = [8.0, 3.5]\nangle_deg = 45.0\nmotion = \"horizontal\"\ncoupling = \"constraint\"";
    let mut sim = poiseuille(p);
    let (y0, x0, th0) = (
        sim.particles[0].center[1],
        sim.particles[0].x_unwrapped,
        sim.particles[0].angle,
    );
    let n = (1.0e-4 / sim.dt()) as usize; // one viscous time rho H^2 / mu
    let mut worst = 0.0f64;
    for _ in 0..n {
        sim.step().expect("step");
        let q = &sim.particles[0];
        assert_eq!(
            q.center[1].to_bits(),
            y0.to_bits(),
            "height {}",
            q.center[1]
        );
        assert_eq!(q.velocity[1], 0.0);
        let r = sim.particle_couplings()[0]
            .constraint()
            .and_then(|k| k.last())
            .expect("solved");
        // The x force and the torque of lambda vanish; its y force holds the height.
        let scale = r.lambda_force[1].abs();
        worst = worst.max(r.lambda_force[0].abs() / scale);
        assert!(r.lambda_force[0].abs() < 1e-12 * scale, "{r:?}");
    }
    eprintln!("horizontal: |sum lambda_x| / |sum lambda_y| <= {worst:e}");
    let q = &sim.particles[0];
    assert!(
        q.x_unwrapped + sim.frame_shift() - x0 > 1e-7,
        "x moved by {}",
        q.x_unwrapped + sim.frame_shift() - x0
    );
    // Below the centreline the shear is positive: the particle turns clockwise.
    assert!(q.angle < th0 - 1e-3, "angle moved by {}", q.angle - th0);
    assert!(q.holding_force[1].abs() > 0.0);
}

/// Marker spacing: the disk's rate over the last 10 % of the run, and its
/// wobble as the markers turn over the grid (run by hand with
/// `DISK_TRACE=1`; measured in `docs/issue10.md`). Ignored: an exploration
/// tool, not a check: it prints a table and asserts nothing.
#[test]
#[ignore]
fn explore_disk_layout() {
    for sp in [1.0, 1.25, 1.5, 1.75, 2.0] {
        let lay = MarkerLayout {
            spacing_h: sp,
            offset_h: 0.0,
        };
        disk_rotation_at(16.0, 5.0, Some(lay), None);
    }
}

/// The markers keep the body's symmetries at 6.4, 7, 10 and 12.8 cells/um:
/// the count is even; every marker's half-turn image about the centroid is
/// a marker (the presets' bodies are centrally symmetric), to rounding; and
/// for an ellipse, whose outline starts on its long axis, so are its mirror
/// images about both axes. (At 12.8 cells/um the plain
/// `ceil(length / spacing)` gave the presets' bodies 151 markers: one tip
/// without one.) The presets' outlines start at the resting membrane's
/// first node, off the axes, so their mirror images miss by up to a
/// fraction of the spacing (0.044 um at 6.4 cells/um).
#[test]
fn markers_keep_the_bodys_symmetries() {
    use rbcflow::coupling::body_markers;
    use rbcflow::setup::particle_shape;
    let mut worst = 0.0_f64;
    for (name, shape) in [
        ("particle-offcenter-elliptic", None),
        ("particle-offcenter-biconcave", None),
        (
            "ellipse 1.5 x 0.75 um",
            Some(rbcflow::rigid::Shape::ellipse(1.5e-6, 0.75e-6).unwrap()),
        ),
    ] {
        let mirrors: &[[f64; 2]] = if shape.is_some() {
            &[[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0]]
        } else {
            &[[-1.0, -1.0]]
        };
        let shape = shape.unwrap_or_else(|| {
            let cfg = rbcflow::presets::get(name).expect("preset");
            particle_shape(0, &cfg.particles[0]).expect("shape")
        });
        let c = shape.centroid();
        let size = shape.long_axis();
        for cells_per_um in [6.4, 12.8, 10.0, 7.0] {
            let h = 1e-6 / cells_per_um;
            let m = body_markers(&shape, h, MarkerLayout::DEFAULT);
            assert_eq!(
                m.len() % 2,
                0,
                "{name} at {cells_per_um}: {} markers",
                m.len()
            );
            for sign in mirrors {
                for p in &m {
                    let q = [
                        c[0] + sign[0] * (p[0] - c[0]),
                        c[1] + sign[1] * (p[1] - c[1]),
                    ];
                    let d = m
                        .iter()
                        .map(|r| (r[0] - q[0]).hypot(r[1] - q[1]))
                        .fold(f64::MAX, f64::min);
                    worst = worst.max(d / size);
                }
            }
        }
    }
    eprintln!("worst image mismatch {worst:e} of the long axis");
    // Measured 2.7e-10, the biconcave resting shape's own symmetry (its
    // solver's tolerance; the elliptic one 5.5e-12).
    assert!(
        worst < 3e-9,
        "a marker's image is {worst:e} long axes from any marker"
    );
}

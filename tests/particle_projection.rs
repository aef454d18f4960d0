//! Rigid particles coupled by the rigid projection (`coupling =
//! "projection"`; the constraint coupling's tests are in `particle.rs`) against known
//! answers (MODEL.md sections 5 and 7): a disk in simple shear turns at
//! `-G/2`, an ellipse tumbles with Jeffery's period, the horizontal mode keeps
//! the height, a free particle in Poiseuille flow stays sane.
//!
//! All runs are at low Reynolds number `Re = rho G a^2 / mu` and use the
//! scale-freeness of Stokes flow: lengths in um, a small grid, a step a small
//! fraction of the shear time `1/G`.

use rbcflow::config::Config;
use rbcflow::simulation::Simulation;
use std::f64::consts::PI;
use std::time::Instant;

const RHO: f64 = 1000.0;
const MU: f64 = 1e-3;

/// Simple shear (Couette, top wall +U, bottom -U, no pressure gradient) in an
/// `l_um x h_um` channel with `cells_per_um`, one particle (`particle` is the
/// body of a `[[particle]]` table), shear rate `g` (1/s), step `dt` (s). The
/// fluid starts on the exact linear profile `u = G (y - H/2)` when
/// `linear_start`, else at rest.
#[allow(clippy::too_many_arguments)] // a test fixture: each argument is one physical knob
fn couette(
    l_um: f64,
    h_um: f64,
    cells_per_um: f64,
    g: f64,
    dt: f64,
    particle: &str,
    linear_start: bool,
    advection: bool,
) -> Simulation {
    let u_wall = 0.5 * g * h_um * 1e-6;
    let text = format!(
        r#"
[case]
name = "particle-test"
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
advection = {advection}
[time]
dt_ms = {dt_ms:e}
end_ms = 1.0e3
output_every_ms = 1.0e3
[[particle]]
{particle}
"#,
        neg = -u_wall,
        dt_ms = dt * 1e3
    );
    let cfg = Config::from_toml_with_overrides(&text, &[]).expect("valid config");
    let mut sim = Simulation::new(cfg).unwrap_or_else(|e| panic!("simulation builds: {e}"));
    let (h, height) = (sim.grid.h, sim.grid.ly());
    if !linear_start {
        return sim;
    }
    for j in 0..sim.grid.ny {
        let y = (j as f64 + 0.5) * h;
        let u = g * (y - 0.5 * height);
        for i in 0..sim.grid.nx {
            *sim.state.u.at_mut(i, j) = u;
        }
    }
    sim
}

/// Disk of radius `a_um` at the centre of a square `h_um` channel in shear
/// `g`; run `t_end` (s); return `omega / (-G/2)` averaged over the last 10%.
fn disk_rotation(
    h_um: f64,
    a_um: f64,
    cells_per_um: f64,
    g: f64,
    dt: f64,
    t_end: f64,
    linear_start: bool,
) -> f64 {
    let p = format!(
        "shape = \"disk\"\nradius_um = {a_um}\ncenter_um = [{c}, {c}]\nangle_deg = 0.0\nmotion = \"free\"\ncoupling = \"projection\"",
        c = 0.5 * h_um
    );
    let mut sim = couette(h_um, h_um, cells_per_um, g, dt, &p, linear_start, true);
    let n = (t_end / dt).ceil() as usize;
    let (mut sum, mut cnt) = (0.0, 0);
    for k in 0..n {
        sim.step().expect("step");
        if k >= n - n / 10 {
            sum += sim.particles[0].omega;
            cnt += 1;
        }
    }
    sum / cnt as f64 / (-0.5 * g)
}

/// Time of the first crossing of `theta` down through `level` by linear interpolation.
fn crossing(ts: &[f64], th: &[f64], level: f64) -> Option<f64> {
    (1..th.len())
        .find(|&k| th[k - 1] > level && th[k] <= level)
        .map(|k| ts[k - 1] + (ts[k] - ts[k - 1]) * (th[k - 1] - level) / (th[k - 1] - th[k]))
}

/// Ellipse `a x b` (um) at the centre of an `l_um x h_um` channel in shear
/// `g`; returns the measured period over Jeffery's: the time from
/// `theta = -pi/2` to `-pi` (a quarter period, by the symmetry of Jeffery's
/// orbit) times four.
#[allow(clippy::too_many_arguments)]
fn jeffery_ratio(l_um: f64, h_um: f64, a: f64, b: f64, cells_per_um: f64, g: f64, dt: f64) -> f64 {
    let p = format!(
        "shape = \"ellipse\"\nsemi_axes_um = [{a}, {b}]\ncenter_um = [{cx}, {cy}]\nangle_deg = 0.0\nmotion = \"free\"\ncoupling = \"projection\"",
        cx = 0.5 * l_um,
        cy = 0.5 * h_um
    );
    let mut sim = couette(l_um, h_um, cells_per_um, g, dt, &p, true, false);
    let t_j = 2.0 * PI * (a * a + b * b) / (a * b * g);
    let (mut ts, mut th) = (vec![0.0], vec![sim.particles[0].angle]);
    while sim.time < 1.0 * t_j && sim.particles[0].angle > -PI - 0.05 {
        sim.step().expect("step");
        ts.push(sim.time);
        th.push(sim.particles[0].angle);
    }
    let t1 = crossing(&ts, &th, -0.5 * PI).expect("reached -pi/2");
    let t2 = crossing(&ts, &th, -PI).expect("reached -pi");
    4.0 * (t2 - t1) / t_j
}

/// Step `dt` (s) at the viscous number `K = mu dt / (rho h^2)` for `cells_per_um`.
///
/// The rigid projection follows an implicit (Crank–Nicolson) viscous step
/// over the whole box, which relaxes the velocity inside the particle over
/// about `sqrt(K)` cells before the projection restores it: the body is
/// smeared by `O(sqrt(mu dt / rho))`, which made an ellipse tumble 7% fast at
/// `K = 8` (and it grows with `K`). The accuracy tests keep `K` small.
fn dt_for(cells_per_um: f64, k: f64) -> f64 {
    let h = 1e-6 / cells_per_um;
    k * RHO * h * h / MU
}

/// Disk (radius 1 um, H/d = 8) in Couette flow, Re = 0.01, K = DISK_K.
fn disk_case(cells_per_um: f64) -> f64 {
    disk_case_in(16.0, cells_per_um)
}

/// Viscous number of the disk runs: the projection smears the body over
/// about `sqrt(K)` cells, so it is kept small.
const DISK_K: f64 = 0.5;

/// A disk of radius 1 um at the centre of an `h_um x h_um` Couette box,
/// Re = rho G a^2 / mu = 0.01, K = DISK_K; returns omega / (-G/2).
fn disk_case_in(h_um: f64, cells_per_um: f64) -> f64 {
    let (a_um, re) = (1.0, 0.01);
    let g = re * MU / (RHO * (a_um * 1e-6f64).powi(2));
    let tau = RHO * (h_um * 1e-6f64).powi(2) / MU;
    let t = Instant::now();
    let r = disk_rotation(
        h_um,
        a_um,
        cells_per_um,
        g,
        dt_for(cells_per_um, DISK_K),
        1.5 * tau,
        true,
    );
    eprintln!(
        "disk a = {} h, H/d = {}, Re = {re}: omega/(-G/2) = {r:.5} ({:.2} s)",
        a_um * cells_per_um,
        h_um / (2.0 * a_um),
        t.elapsed().as_secs_f64()
    );
    r
}

/// With the rigid projection at K = 0.5, measured (H/d = 8): 0.99773 at
/// a = 1.5 h, 0.99608 at a = 3 h; the walls' confinement correction alone is
/// about 0.65 % here (next test). (The removed carried-multiplier coupling
/// gave 0.9902 and 0.9935, shrinking towards the confined value with h; the
/// projection's smearing hides that trend, so no order is claimed here.)
#[test]
fn disk_in_shear_turns_at_half_the_shear_rate() {
    let (r1, r2) = (disk_case(1.5), disk_case(3.0));
    let (e1, e2) = ((r1 - 1.0).abs(), (r2 - 1.0).abs());
    assert!(e1 < 0.01 && e2 < 0.01, "errors {e1} {e2}");
}

/// The remaining lag is the walls' confinement correction, not a numerical
/// error: it scales as (d/H)^2 (measured 1.54 %, 0.392 %, 0.117 % at H/d = 4,
/// 8, 16 with a = 3h: ratios 3.94, 3.35), and the unconfined extrapolation is
/// -G/2 within 0.1 % (measured 0.99975).
#[test]
fn disk_lag_is_the_confinement_correction() {
    let d: Vec<f64> = [8.0, 16.0, 32.0]
        .iter()
        .map(|&h| 1.0 - disk_case_in(h, 3.0))
        .collect();
    assert!(d[0] > d[1] && d[1] > d[2] && d[2] > 0.0, "lags {d:?}");
    for w in d.windows(2) {
        let q = w[0] / w[1];
        assert!(
            (2.5..6.0).contains(&q),
            "lag ratio {q} (4 for (d/H)^2), lags {d:?}"
        );
    }
    // 1 - c (d/H)^2 fitted to H/d = 8 and 16, extrapolated to H -> infinity.
    let c = (d[1] - d[2]) / (1.0 / 64.0 - 1.0 / 256.0);
    let unconfined = 1.0 - d[2] + c / 256.0;
    eprintln!("lags {d:?}, c = {c:.4}, unconfined {unconfined:.5}");
    assert!((unconfined - 1.0).abs() < 1e-3, "unconfined {unconfined}");
}

#[test]
#[ignore]
fn disk_in_shear_fine_grid() {
    let e = (disk_case(12.0) - 1.0).abs();
    assert!(e < 0.01, "error {e}");
}

/// Ellipse 2 x 1 um (aspect ratio 2) at the centre of a 24 x 24 um box
/// (H / 2a = 6), Re = rho G a^2 / mu = 0.1 with the advection term off
/// (Stokes, as Jeffery; with it on the period is ~1.5% longer at Re = 0.1), K = 0.5.
fn ellipse_case(cells_per_um: f64) -> f64 {
    ellipse_case_at(cells_per_um, 0.5, 0.1)
}

/// [`ellipse_case`] at the viscous number `k`.
fn ellipse_case_at(cells_per_um: f64, k: f64, re: f64) -> f64 {
    let (a, b, l) = (2.0, 1.0, 24.0);
    let g = re * MU / (RHO * (a * 1e-6f64).powi(2));
    let t = Instant::now();
    let r = jeffery_ratio(l, l, a, b, cells_per_um, g, dt_for(cells_per_um, k));
    eprintln!(
        "ellipse b = {} h, K = {k}, Re = {re}: T/T_Jeffery = {r:.5} ({:.2} s)",
        b * cells_per_um,
        t.elapsed().as_secs_f64()
    );
    r
}

/// The projected ellipse's period against K and Re (run by hand). Ignored:
/// an exploration tool, not a check: it prints a table and asserts nothing.
#[test]
#[ignore]
fn explore_jeffery_vs_k() {
    for (k, re) in [
        (0.5, 0.1),
        (2.0, 0.1),
        (8.0, 0.1),
        (8.0, 0.02),
        (32.0, 0.02),
    ] {
        ellipse_case_at(4.0, k, re);
    }
}

#[test]
fn ellipse_in_shear_tumbles_with_jeffery_period() {
    // Measured T/T_J = 0.986 at b = 3 h and 0.9985 at 4 h (errors 1.4e-2,
    // 1.5e-3); bounds 3x those, and the error must fall with h (it falls
    // 9x here, more than an order would give: the 3 h ellipse is at the
    // edge of resolution, so no order is claimed).
    let e1 = (ellipse_case(3.0) - 1.0).abs();
    let e2 = (ellipse_case(4.0) - 1.0).abs();
    assert!(e1 < 0.042, "error at b = 3 h: {e1}");
    assert!(e2 < 0.0045, "error at b = 4 h: {e2}");
    assert!(e2 < 0.5 * e1, "errors {e1} -> {e2}");
}

#[test]
#[ignore]
fn ellipse_in_shear_fine_grid() {
    let e = (ellipse_case(6.0) - 1.0).abs();
    assert!(e < 0.03, "error {e}");
}

/// Poiseuille flow (u_max = 0.01 m/s) from rest in a 30 x 10 um channel,
/// `cells_per_um`, one particle, K = 2.
fn poiseuille(particle: &str, cells_per_um: f64) -> Simulation {
    let text = format!(
        r#"
[case]
name = "particle-poiseuille"
[channel]
length_um = 30.0
height_um = 10.0
cells_per_um = {cells_per_um}
[fluid]
density_kg_m3 = {RHO}
viscosity_pa_s = {MU}
max_velocity_m_s = 0.01
[time]
dt_ms = {dt_ms:e}
end_ms = 1.0e3
output_every_ms = 1.0e3
[[particle]]
{particle}
"#,
        dt_ms = dt_for(cells_per_um, 2.0) * 1e3
    );
    let cfg = Config::from_toml_with_overrides(&text, &[]).expect("valid config");
    Simulation::new(cfg).expect("simulation builds")
}

#[test]
fn horizontal_mode_keeps_the_height_exactly() {
    let p = "shape = \"ellipse\"\nsemi_axes_um = [2.0, 1.0]\ncenter_um = [8.0, 3.5]\nangle_deg = 45.0\nmotion = \"horizontal\"\ncoupling = \"projection\"";
    let mut sim = poiseuille(p, 4.0);
    let (y0, x0, th0) = (
        sim.particles[0].center[1],
        sim.particles[0].x_unwrapped,
        sim.particles[0].angle,
    );
    let n = (1.0e-4 / sim.dt()) as usize; // one viscous time rho H^2 / mu
    for _ in 0..n {
        sim.step().expect("step");
        let q = &sim.particles[0];
        assert_eq!(
            q.center[1].to_bits(),
            y0.to_bits(),
            "height changed to {}",
            q.center[1]
        );
        assert_eq!(q.velocity[1], 0.0);
        assert!(sim.health().is_none(), "{:?}", sim.health());
    }
    let q = &sim.particles[0];
    assert!(
        q.x_unwrapped + sim.frame_shift() - x0 > 1e-7,
        "x moved by {}",
        q.x_unwrapped + sim.frame_shift() - x0
    );
    assert!(
        (q.angle - th0).abs() > 1e-3,
        "angle moved by {}",
        q.angle - th0
    );
    // Below the centreline the shear is positive: the particle turns clockwise.
    assert!(q.angle < th0);
    // The holding force is what keeps the height: it is not zero here.
    assert!(q.holding_force[1].abs() > 0.0);
}

#[test]
fn free_particle_in_poiseuille_stays_sane() {
    let p = "shape = \"cell-rest\"\nswelling_ratio = 0.9\ncenter_um = [8.0, 4.0]\nangle_deg = 20.0\nmotion = \"free\"\ncoupling = \"projection\"";
    let mut sim = poiseuille(p, 3.2);
    let u_max = 0.01;
    let x0 = sim.particles[0].x_unwrapped;
    let n = (2.0e-4 / sim.dt()) as usize;
    let rho = RHO;
    let mut worst_hold = 0.0_f64;
    for _ in 0..n {
        sim.step().expect("step");
        let q = &sim.particles[0];
        assert!(sim.health().is_none(), "{:?}", sim.health());
        for v in [
            q.center[0],
            q.center[1],
            q.angle,
            q.velocity[0],
            q.velocity[1],
            q.omega,
            q.force[0],
            q.force[1],
            q.torque,
        ] {
            assert!(v.is_finite());
        }
        let gaps = q.wall_gaps(&sim.grid).expect("walls");
        assert!(gaps[0] > 0.0 && gaps[1] > 0.0, "gaps {gaps:?}");
        let vx = q.velocity[0] + sim.frame_velocity();
        assert!(vx < u_max, "V_x = {vx} (lab)");
        // Free and neutrally buoyant: the projection moves no momentum.
        let scale = q.mass(rho) * u_max / sim.dt();
        worst_hold = worst_hold.max(q.holding_force[0].abs().max(q.holding_force[1].abs()) / scale);
        // Rounding: measured <= 1.1e-15. Bound 2e-14: the holding force is
        // zero in arithmetic, here the rounding of the stencil's momentum
        // sums (hundreds of terms), with room for other FMA/SIMD paths; a
        // held mode gives O(1e-2) or more.
        assert!(
            q.holding_force[0].abs() < 2e-14 * scale && q.holding_force[1].abs() < 2e-14 * scale,
            "holding {:?} vs {scale:e}",
            q.holding_force
        );
    }
    let q = &sim.particles[0];
    let dx = q.x_unwrapped + sim.frame_shift() - x0;
    eprintln!(
        "holding force <= {worst_hold:e} of m u_max / dt; dx {dx:e} m of u_max t {:e} m",
        u_max * sim.time
    );
    assert!(
        dx > 0.0 && dx < u_max * sim.time,
        "dx = {dx}, u_max t = {}",
        u_max * sim.time
    );
    assert!(q.velocity[0] + sim.frame_velocity() > 0.0);
}

/// Cost and stability at the paper's setting (`particle-center-elliptic`,
/// at the automatic step), 2 ms. Ignored: an exploration tool, not a
/// check: it prints a table and asserts nothing (a step that returns an
/// error still fails it).
#[test]
#[ignore]
fn paper_particle_cost() {
    {
        let mut cfg = rbcflow::presets::get("particle-center-elliptic").expect("preset");
        cfg.time.end_ms = 2.0;
        cfg.particles[0].coupling = rbcflow::config::ParticleCoupling::Projection;
        cfg.time.dt_ms = None;
        let mut sim = Simulation::new(cfg).expect("builds");
        let k = MU * 1.2 * sim.dt() / (RHO * sim.grid.h * sim.grid.h);
        let t = Instant::now();
        while sim.time < 2e-3 - 1e-12 {
            sim.step().expect("step");
        }
        let w = t.elapsed().as_secs_f64();
        let q = &sim.particles[0];
        eprintln!(
            "projection: K = {k:.1}, {} steps, {:.3} wall s per simulated ms, V = {:?} omega = {:e}, angle {:.5}, health {:?}",
            sim.state.steps,
            w / (sim.time * 1e3),
            q.velocity,
            q.omega,
            q.angle,
            sim.health()
        );
    }
}

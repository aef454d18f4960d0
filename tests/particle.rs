//! Rigid particles (fictitious domain / rigid projection) against known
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
/// fluid starts on the exact linear profile `u = G (y - H/2)`.
fn couette(
    l_um: f64,
    h_um: f64,
    cells_per_um: f64,
    g: f64,
    dt: f64,
    particle: &str,
    linear_start: bool,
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
advection = true
[time]
dt_ms = {dt_ms:e}
end_ms = 1.0e6
output_every_ms = 1.0e6
[[particle]]
{particle}
"#,
        neg = -u_wall,
        dt_ms = dt * 1e3
    );
    let cfg = Config::from_toml_with_overrides(&text, &[]).expect("valid config");
    let mut sim = Simulation::new(cfg).expect("simulation builds");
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
        "shape = \"disk\"\nradius_um = {a_um}\ncenter_um = [{c}, {c}]\nangle_deg = 0.0\nmotion = \"free\"",
        c = 0.5 * h_um
    );
    let mut sim = couette(h_um, h_um, cells_per_um, g, dt, &p, linear_start);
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
/// `theta = -pi/2` to `-3 pi/2` (half a period) doubled.
fn jeffery_ratio(l_um: f64, h_um: f64, a: f64, b: f64, cells_per_um: f64, g: f64, dt: f64) -> f64 {
    let p = format!(
        "shape = \"ellipse\"\nsemi_axes_um = [{a}, {b}]\ncenter_um = [{cx}, {cy}]\nangle_deg = 0.0\nmotion = \"free\"",
        cx = 0.5 * l_um,
        cy = 0.5 * h_um
    );
    let mut sim = couette(l_um, h_um, cells_per_um, g, dt, &p, true);
    let t_j = 2.0 * PI * (a * a + b * b) / (a * b * g);
    let (mut ts, mut th) = (vec![0.0], vec![sim.particles[0].angle]);
    while sim.time < 1.0 * t_j && sim.particles[0].angle > -1.5 * PI - 0.05 {
        sim.step().expect("step");
        ts.push(sim.time);
        th.push(sim.particles[0].angle);
    }
    let t1 = crossing(&ts, &th, -0.5 * PI).expect("reached -pi/2");
    let t2 = crossing(&ts, &th, -1.5 * PI).expect("reached -3 pi/2");
    2.0 * (t2 - t1) / t_j
}

#[test]
#[ignore]
fn probe() {
    // viscous number K = mu dt / (rho h^2)
    for (cpu, gg, dtf) in [
        (4.0, 1.0e4, 0.005),
        (4.0, 1.0e4, 0.0025),
        (4.0, 1.0e4, 0.00125),
        (4.0, 1.0e4, 0.000625),
        (6.0, 1.0e4, 0.00125),
    ] {
        let t = Instant::now();
        let h = 1e-6 / cpu;
        let k = MU * dtf / gg / (RHO * h * h);
        let r = jeffery_ratio(16.0, 16.0, 2.0, 1.0, cpu, gg, dtf / gg);
        eprintln!(
            "ellipse cpu={cpu} G={gg:e} dtG={dtf} K={k:.3}: T/TJ = {r:.5}  ({:.2} s)",
            t.elapsed().as_secs_f64()
        );
    }
}

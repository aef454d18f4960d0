//! Whole-run physics checks of the coupled problem (issue 15): mirror
//! symmetry about the centreline, the global momentum budget with walls, and
//! one thread against two. Scaled down (a 25 x 10 um channel at half the
//! paper's resolution) so that each takes about a second.

use rbcflow::config::{Config, MembraneCoupling};
use rbcflow::simulation::{RunStatus, Simulation};

const H_UM: f64 = 10.0;

/// Mirror-test bounds for the particle (um, deg). Rounding: measured 7.1e-15
/// um (8 ulp of the ~4 um heights), 4.2e-14 deg on two threads, 5.9e-14 deg
/// on one (earlier 3.6e-15 um, 1.6e-14 deg). Bounds 1e-13 um, 1e-12 deg
/// (14x, 17x the largest seen): 150 steps of rounding that
/// differs between the run and its mirror (sums taken in the other order),
/// with room for other FMA/SIMD paths; a start that is not the mirror image
/// is 1.3e-6 deg off after one step.
const PARTICLE_MIRROR: (f64, f64) = (1e-13, 1e-12);

/// Lab vs co-moving frame bounds (um, deg, um of x), 3x the measured frame
/// dependence of the discretisation on this coarse grid (3.2 cells/um):
/// cell 4.3e-3 um, 0.073 deg, 6.8e-3 um after travelling 5.9 um; particle
/// 8.2e-3 um, 0.058 deg, 4.2e-3 um after 12.3 um. A missing shift of x by
/// `U t` would be off by microns, a fluid not started at `-U` by far more.
const FRAME_CELL: (f64, f64, f64) = (0.013, 0.22, 0.02);
const FRAME_PARTICLE: (f64, f64, f64) = (0.025, 0.18, 0.013);
/// Particle-following vs co-moving frame, constraint (default kernel
/// `standard4`), 150 steps at the automatic (advective) step (um, deg, um):
/// 3x the measured 2.67e-2 um, 0.189 deg, x 8.9e-2 um after 28.8 um (the
/// co-moving frame's first-order time error; with the cosine kernel 3.2e-2
/// um, 0.269 deg, 8.9e-2 um; at the earlier K <= 20 step 6.7e-3 um, 0.058
/// deg, 5.1e-3 um).
const FRAME_FOLLOW: (f64, f64, f64) = (0.08, 0.57, 0.27);

/// Frame speed of the mirror test (m/s): near a body's speed at y = 3.8 um.
const MIRROR_FRAME_M_S: f64 = 0.06;

/// One-vs-two-thread bounds for the particle (um, deg). Rounding: measured 0
/// um, 1.1e-14 deg (earlier 1.8e-15 um, 5.3e-14 deg). Bounds 5e-14 um, 1e-12
/// deg (28x, 19x the largest seen): the two-band step sums in another order,
/// and other FMA/SIMD paths round differently; a band seam error gives
/// O(1e-3) or more.
const PARTICLE_THREADS: (f64, f64) = (5e-14, 1e-12);

/// The small channel with one body table (`[[cell]]` or `[[particle]]` text).
fn case(body: &str) -> Config {
    let text = format!(
        r#"
[channel]
length_um = 25.0
height_um = {H_UM}
cells_per_um = 3.2
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = 1.0
output_every_ms = 1.0
{body}
"#
    );
    Config::from_toml_with_overrides(&text, &[]).expect("valid config")
}

fn cell(y_um: f64, angle_deg: f64) -> String {
    format!(
        "[[cell]]\ncenter_um = [5.0, {y_um}]\nangle_deg = {angle_deg}\nswelling_ratio = 0.481\nbending_multiple = 100.0"
    )
}

fn particle(y_um: f64, angle_deg: f64) -> String {
    format!(
        "[[particle]]\nshape = \"cell-rest\"\nswelling_ratio = 0.9\ncenter_um = [5.0, {y_um}]\nangle_deg = {angle_deg}"
    )
}

/// Height (um) and angle (deg) of the body after each of `steps` steps.
fn track(cfg: Config, steps: usize) -> Vec<(f64, f64)> {
    run(Simulation::new(cfg).expect("builds"), steps)
}

fn run(mut sim: Simulation, steps: usize) -> Vec<(f64, f64)> {
    (0..steps)
        .map(|_| {
            sim.step().expect("step");
            body_pose(&sim)
        })
        .collect()
}

fn body_pose(sim: &Simulation) -> (f64, f64) {
    if let Some(c) = sim.cells.first() {
        let m = c.measures();
        (m.centroid[1] * 1e6, m.angle_deg)
    } else {
        let p = &sim.particles[0];
        (p.center[1] * 1e6, p.angle.to_degrees())
    }
}

/// Largest |y + y' - H| (um) and |angle + angle'| (deg) of a run and its mirror image.
fn mirror_error(a: &[(f64, f64)], b: &[(f64, f64)]) -> (f64, f64) {
    a.iter().zip(b).fold((0.0f64, 0.0f64), |(ey, ea), (p, q)| {
        (ey.max((p.0 + q.0 - H_UM).abs()), ea.max((p.1 + q.1).abs()))
    })
}

/// The mirror image of `sim`'s body about the centreline, as a second
/// simulation of the same config: the cell's nodes reflected `(x, H - y)`
/// (order reversed to stay counter-clockwise, node 0 kept), the particle's
/// polygon reflected in its body frame and its angle negated.
fn mirrored(cfg: Config) -> Simulation {
    let a = Simulation::new(cfg.clone()).expect("builds");
    let mut b = Simulation::new(cfg).expect("builds");
    let h = a.grid.ly();
    if let Some(c) = a.cells.first() {
        let n = c.nodes.len();
        b.cells[0].nodes = (0..n)
            .map(|k| {
                let p = c.nodes[(n - k) % n];
                [p[0], h - p[1]]
            })
            .collect();
    } else {
        let p = &a.particles[0];
        let q = &mut b.particles[0];
        if let rbcflow::rigid::Shape::Polygon { points } = &p.shape {
            let n = points.len();
            let reflected = (0..n)
                .map(|k| {
                    let v = points[(n - k) % n];
                    [v[0], -v[1]]
                })
                .collect();
            q.shape = rbcflow::rigid::Shape::polygon(reflected).expect("a polygon");
        }
        q.center = [p.center[0], h - p.center[1]];
        q.angle = -p.angle;
    }
    b
}

/// A start mirrored about the centreline gives the mirrored history, to
/// rounding: the channel, the drive and the scheme are symmetric about it
/// (rows j <-> ny - 1 - j). The mirror must be made of the body's own nodes:
/// the resting shapes' nodes are NOT mirror-symmetric (the minimiser lets
/// them slide along the contour: node 0 of the s* = 0.9 shape sits 0.04 um
/// off its long axis), so a start at `-theta` is not the mirror image of a
/// start at `theta` (measured: 1.9e-4 um and 3e-3 deg apart after 150 steps
/// for a cell, 1.3e-6 deg after one step for a particle).
#[test]
fn mirrored_starts_give_mirrored_histories() {
    let steps = 150;
    // Explicit: rounding, measured 5.3e-15 um, 1.8e-13 deg (one thread
    // 3.6e-15 um, 8.2e-14 deg; earlier 3.5e-13 deg); bounds 1e-13 um, 5e-12 deg (19x, 14x the largest seen) for 150
    // steps of rounding that differs between the two runs, with room for
    // other FMA/SIMD paths (a start that is not the mirror image is 1.9e-4
    // um and 3e-3 deg off). Semi-implicit: measured 3.5e-10 um, 2.5e-8 deg
    // (one thread 3.5e-10 um, 9.9e-9 deg; its stiffness is a finite difference of
    // the forces, step 1e-5 l0, and its positive eigenvalues are clipped:
    // rounding differences of the two runs' sums come out of K amplified);
    // bounds about 3x.
    for (coupling, tol_um, tol_deg) in [
        (MembraneCoupling::Explicit, 1e-13, 5e-12),
        (MembraneCoupling::SemiImplicit, 1.1e-9, 7.5e-8),
    ] {
        let mut cfg = case(&cell(3.8, 30.0));
        cfg.time.membrane_coupling = coupling;
        // The co-moving frame at a given speed: the speed chosen from the
        // start would differ between the two starts at rounding level.
        cfg.fluid.frame_velocity_m_s = Some(MIRROR_FRAME_M_S);
        let ha = track(cfg.clone(), steps);
        let hb = run(mirrored(cfg), steps);
        let moved = (ha[steps - 1].0 - 3.8).abs() + (ha[steps - 1].1 - 30.0).abs();
        let (ey, ea) = mirror_error(&ha, &hb);
        eprintln!("cell {coupling:?}: mirror errors {ey:e} um, {ea:e} deg (moved {moved:.3})");
        assert!(
            moved > 1e-3,
            "the cell must move for the test to mean anything"
        );
        assert!(ey < tol_um && ea < tol_deg, "{ey:e} um, {ea:e} deg");
    }
    let mut cfg = case(&particle(3.8, 30.0));
    cfg.fluid.frame_velocity_m_s = Some(MIRROR_FRAME_M_S);
    let (ha, hb) = (track(cfg.clone(), steps), run(mirrored(cfg), steps));
    let (ey, ea) = mirror_error(&ha, &hb);
    eprintln!("particle: mirror errors {ey:e} um, {ea:e} deg");
    assert!(
        ey < PARTICLE_MIRROR.0 && ea < PARTICLE_MIRROR.1,
        "{ey:e} um, {ea:e} deg"
    );
}

/// A mirror-symmetric body on the centreline at 0 degrees stays there: an
/// s* = 0.9 cell whose nodes start on the ellipse of its resting long and
/// short axes at `phi_k = 2 pi k / N` (symmetric under k -> N - k; it relaxes
/// towards its resting shape as it goes; explicit coupling, the reference),
/// and an ellipse particle.
#[test]
fn a_symmetric_body_on_the_centreline_stays_there() {
    let body = cell(H_UM / 2.0, 0.0).replace("0.481", "0.9");
    let mut cfg = case(&body);
    cfg.time.membrane_coupling = MembraneCoupling::Explicit;
    let mut sim = Simulation::new(cfg).expect("builds");
    let (cx, cy) = (5e-6, 0.5 * sim.grid.ly());
    let (a, b) = (3.4135e-6, 1.9743e-6);
    let n = sim.cells[0].nodes.len();
    sim.cells[0].nodes = (0..n)
        .map(|k| {
            let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            [cx + a * t.cos(), cy + b * t.sin()]
        })
        .collect();
    let cell_history = run(sim, 150);
    let ellipse =
        "[[particle]]\nshape = \"ellipse\"\nsemi_axes_um = [3.0, 1.5]\ncenter_um = [5.0, 5.0]";
    let particle_history = track(case(ellipse), 150);
    // Rounding (the operations are mirror-symmetric in arithmetic only):
    // measured cell 7.1e-15 um, 3.6e-13 deg on two threads, 2.7e-14 um,
    // 4.3e-13 deg on one (earlier 2.3e-14 um, 5.3e-13 deg); ellipse 0 um,
    // 2.8e-15 deg on two threads, 0 um, 1.3e-14 deg on one. Bounds: cell
    // 3e-13 um, 1e-11 deg (11x, 19x the largest seen), ellipse 1e-14 um (~11
    // ulp of 5 um), 3e-13 deg (23x), for 150 steps of rounding with room for
    // other FMA/SIMD paths; an asymmetric stencil or wall gives O(1e-6).
    for (what, hist, tol_um, tol_deg) in [
        ("cell", cell_history, 3e-13, 1e-11),
        ("ellipse", particle_history, 1e-14, 3e-13),
    ] {
        let (ey, ea) = mirror_error(&hist, &hist);
        eprintln!("{what} on the centreline: |2y - H| {ey:e} um, |2 angle| {ea:e} deg");
        assert!(ey < tol_um && ea < tol_deg, "{what}: {ey:e} um, {ea:e} deg");
    }
}

/// The fluid's x-momentum changes by the drive minus the wall shear, step by
/// step: `rho sum (u^{n+1} - u^n) h^2 = dt (f_p L H - tau_bottom L - tau_top L)`
/// with the Crank–Nicolson wall shear `mu sum_i 2 (u_{i,0} + u_{i,ny-1})/h h`
/// averaged over the step (`u_wall = -U` in the co-moving frame); the membrane's and the projection's forces carry no
/// net momentum.
#[test]
fn momentum_budget_with_walls() {
    for (what, body, coupling) in [
        ("no body", String::new(), MembraneCoupling::Explicit),
        ("explicit cell", cell(4.5, 30.0), MembraneCoupling::Explicit),
        (
            "semi-implicit cell",
            cell(4.5, 30.0),
            MembraneCoupling::SemiImplicit,
        ),
        ("particle", particle(4.5, 30.0), MembraneCoupling::Explicit),
    ] {
        let mut cfg = case(&body);
        cfg.time.membrane_coupling = coupling;
        let mut sim = Simulation::new(cfg).expect("builds");
        let g = sim.grid.clone();
        let (rho, mu) = (
            sim.config.fluid.density_kg_m3,
            sim.config.fluid.viscosity_pa_s,
        );
        let f_p = sim.derived.body_force;
        let dt = sim.dt();
        let momentum = |s: &Simulation| -> f64 {
            (0..g.ny)
                .map(|j| s.state.u.row(j).iter().sum::<f64>())
                .sum::<f64>()
                * rho
                * g.h
                * g.h
        };
        // In the co-moving frame (the default) both walls move at -U.
        let u_wall = -sim.frame_velocity();
        let wall = |s: &Simulation| -> f64 {
            (0..g.nx)
                .map(|i| s.state.u.at(i, 0) + s.state.u.at(i, g.ny - 1) - 2.0 * u_wall)
                .sum::<f64>()
                * 2.0
                * mu
        };
        let drive = f_p * g.lx() * g.ly();
        let mut worst = 0.0f64;
        for _ in 0..200 {
            let (p0, w0) = (momentum(&sim), wall(&sim));
            sim.step().expect("step");
            let (p1, w1) = (momentum(&sim), wall(&sim));
            let budget = dt * (drive - 0.5 * (w0 + w1));
            worst = worst.max(((p1 - p0) - budget).abs() / (dt * drive));
        }
        eprintln!("{what}: momentum budget residual {worst:e} of the drive per step");
        // Measured: no body 3.0e-14, explicit cell 9.1e-14, particle 2.4e-14
        // on two threads; 2.5e-14, 1.2e-13, 2.6e-14 on one: rounding of the
        // momentum sums over the 80 x 32 u points; bound 2e-12 (17x the
        // largest), with room
        // for other FMA/SIMD paths (a missing wall-shear term or a net IB
        // force gives O(1e-3) or more). Semi-implicit cell 4.7e-10 (one and
        // two threads): its force F^n + K dX has a net part, because
        // the finite-difference, eigenvalue-clipped K has no exact
        // translation null space (a known defect of that scheme, pinned as it
        // is; see the README); bound 1.5e-9 (3.2x).
        let tol = if coupling == MembraneCoupling::SemiImplicit
            && !body.is_empty()
            && what.contains("cell")
        {
            1.5e-9
        } else {
            2e-12
        };
        assert!(worst < tol, "{what}: {worst:e}");
    }
}

/// A whole run on one thread and on two agrees to rounding (the two-band
/// fluid step solves the same equations in another order), for a cell and a
/// particle.
#[test]
fn one_thread_and_two_agree() {
    for body in [cell(4.5, 30.0), particle(4.5, 30.0)] {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| track(case(&body), 150))
        };
        let (a, b) = (run(1), run(2));
        let (ey, ea) = a.iter().zip(&b).fold((0.0f64, 0.0f64), |(ey, ea), (p, q)| {
            (ey.max((p.0 - q.0).abs()), ea.max((p.1 - q.1).abs()))
        });
        eprintln!("1 vs 2 threads: {ey:e} um, {ea:e} deg");
        // Rounding. Cell (the default, trapezoidal coupling): measured
        // 5.1e-14 um, 7.5e-12 deg; bounds 1e-12 um, 1.5e-10 deg (20x), for
        // the two-band step's other order of sums carried through the Newton
        // iterations, with room for other FMA/SIMD paths. Particle:
        // PARTICLE_THREADS.
        let tol = if body.contains("[[cell]]") {
            (1e-12, 1.5e-10)
        } else {
            PARTICLE_THREADS
        };
        assert!(ey < tol.0 && ea < tol.1, "{body}: {ey:e} um, {ea:e} deg");
    }
}

/// The lab-frame x (um) of two runs' bodies at their end, from their
/// summaries: how far apart they are, and how far `b`'s travelled from 5 um.
fn lab_x_gap(a: &Simulation, b: &Simulation) -> (f64, f64) {
    let (sa, sb) = (
        a.summary(RunStatus::Completed, None, 0.0),
        b.summary(RunStatus::Completed, None, 0.0),
    );
    let (xa, xb) = (
        sa.bodies[0].final_center_um[0],
        sb.bodies[0].final_center_um[0],
    );
    ((xa - xb).abs(), xb - 5.0)
}

/// Galilean invariance: the co-moving frame (the default) and the lab frame
/// solve the same problem, so a run in each gives the same lab-frame
/// history up to the discretisation's frame dependence (the body sits at
/// other places on the grid). Cell (explicit coupling, the reference: its
/// time error is negligible, so what differs is the frame alone; 1500
/// steps) and free particle (the projection, 150 steps); the lab x must
/// agree too. The rigid constraint's frames are compared in the next test
/// (in the lab frame its body slides 0.64 h per step over the grid and
/// carries that translation's first-order time error, `docs/issue10.md`).
#[test]
fn comoving_and_lab_frames_agree() {
    let projected = format!("{}\ncoupling = \"projection\"", particle(3.8, 30.0));
    for (what, body) in [("cell", cell(3.8, 30.0)), ("particle", projected)] {
        let mut cfg = case(&body);
        let steps = if what == "cell" {
            cfg.time.membrane_coupling = MembraneCoupling::Explicit;
            1500
        } else {
            150
        };
        let mut lab = cfg.clone();
        lab.fluid.frame = rbcflow::config::Frame::Lab;
        let mut a = Simulation::new(cfg).expect("builds");
        let mut b = Simulation::new(lab).expect("builds");
        assert!(a.frame_velocity() > 0.05 && b.frame_velocity() == 0.0);
        let (mut ey, mut ea) = (0.0f64, 0.0f64);
        for _ in 0..steps {
            a.step().expect("step");
            b.step().expect("step");
            let (pa, pb) = (body_pose(&a), body_pose(&b));
            ey = ey.max((pa.0 - pb.0).abs());
            ea = ea.max((pa.1 - pb.1).abs());
        }
        let (ex, moved) = lab_x_gap(&a, &b);
        eprintln!(
            "{what}: lab vs co-moving: {ey:e} um, {ea:e} deg, x {ex:e} um (moved {moved:.3} um)"
        );
        assert!(
            moved > 2.0,
            "{what}: the body must travel for the test to mean anything"
        );
        let (ty, ta, tx) = if what == "cell" {
            FRAME_CELL
        } else {
            FRAME_PARTICLE
        };
        assert!(
            ey < ty && ea < ta && ex < tx,
            "{what}: {ey:e} um, {ea:e} deg, x {ex:e} um"
        );
    }
}

/// The particle-following frame (`fluid.frame = "particle"`) solves the
/// same problem as the co-moving frame: with the rigid constraint, 150
/// steps, the lab-frame height, angle and x agree up to the frame
/// dependence of the discretisation, and in its frame the particle's
/// centre stays at its starting x on the grid (within `dt |dV_x| / 2` per
/// step) while the co-moving frame's particle slides over the grid.
#[test]
fn particle_frame_keeps_the_particle_in_place_and_agrees_with_the_comoving_frame() {
    // Measured: 0.0683 h after the second step (the start-up transient's
    // acceleration), 5.1e-4 h from the 30th step on (at the earlier K <= 20
    // step 0.0155 h and 1.6e-4 h).
    let cfg = case(&format!(
        "{}\ncoupling = \"constraint\"",
        particle(3.8, 30.0)
    ));
    let mut fol = cfg.clone();
    fol.fluid.frame = rbcflow::config::Frame::Particle;
    let mut a = Simulation::new(cfg).expect("builds");
    let mut b = Simulation::new(fol).expect("builds");
    assert_eq!(a.frame_velocity(), b.frame_velocity());
    let h = b.grid.h;
    let (xa0, xb0) = (a.particles[0].x_unwrapped, b.particles[0].x_unwrapped);
    let (mut ey, mut ea, mut drift, mut late) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for step in 0..150 {
        a.step().expect("step");
        b.step().expect("step");
        let (pa, pb) = (body_pose(&a), body_pose(&b));
        ey = ey.max((pa.0 - pb.0).abs());
        ea = ea.max((pa.1 - pb.1).abs());
        let d = (b.particles[0].x_unwrapped - xb0).abs() / h;
        if step > 0 {
            drift = drift.max(d);
        }
        if step >= 30 {
            late = late.max(d);
        }
    }
    let slid = (a.particles[0].x_unwrapped - xa0).abs() / h;
    let (ex, moved) = lab_x_gap(&a, &b);
    eprintln!(
        "particle frame vs co-moving: {ey:e} um, {ea:e} deg, x {ex:e} um (moved \
         {moved:.3} um); drift {drift:e} h, from step 30 {late:e} h (co-moving: {slid:.3} h)"
    );
    assert!(moved > 2.0 && slid > 1.0, "the particle must travel");
    assert!(
        drift < 0.2 && late < 1.5e-3,
        "drift {drift:e} h, {late:e} h"
    );
    assert!(
        ey < FRAME_FOLLOW.0 && ea < FRAME_FOLLOW.1 && ex < FRAME_FOLLOW.2,
        "{ey:e} um, {ea:e} deg, x {ex:e} um"
    );
}

/// The paper's biconcave particle (a non-convex polygon, the
/// `particle-center-biconcave` preset as it stands: rigid constraint in the
/// particle-following frame, 640 x 64), 60 steps from its start at 45 deg and from its mirror image
/// (the polygon's own vertices reflected, at -45 deg): the histories are
/// mirror images to rounding (the polygon's signed distance, stencil and
/// moments in a run), and the particle moves. The rest polygon is not
/// exactly symmetric about its axes: the angle alone negated gives 6.8e-7
/// um and 8.3e-5 deg.
#[test]
fn biconcave_particle_preset_runs_mirror_symmetric() {
    let cfg = rbcflow::presets::get("particle-center-biconcave").expect("preset");
    assert_eq!(cfg.particles[0].center_um[1], H_UM / 2.0);
    let a = track(cfg.clone(), 60);
    let b = run(mirrored(cfg.clone()), 60);
    let (ey, ea) = mirror_error(&a, &b);
    let last = a[a.len() - 1];
    let (dy, da) = (
        (last.0 - H_UM / 2.0).abs(),
        (last.1 - cfg.particles[0].angle_deg).abs(),
    );
    eprintln!("biconcave preset: mirror {ey:e} um, {ea:e} deg; moved {dy:e} um, turned {da:e} deg");
    // Measured: 1.60e-2 um, 6.20e-2 deg in 60 steps (50 us of flow; with the
    // projection at its K-limited step 1.35e-3 um, 1.64e-3 deg).
    assert!(
        dy > 1e-4 && da > 1e-4,
        "it must move: {dy:e} um, {da:e} deg"
    );
    assert!(
        ey < PARTICLE_MIRROR.0 && ea < PARTICLE_MIRROR.1,
        "{ey:e} um, {ea:e} deg"
    );
}

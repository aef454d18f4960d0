//! The reused constraint solve (`particle.N.constraint_solve = "reused"`):
//! the factorisation of the markers' step mobility kept across steps and the
//! solution refined against the fluid's exact response until the rigidity
//! residual is below `particle.N.constraint_tolerance`.

use rbcflow::config::{CONSTRAINT_TOLERANCE_DEFAULT, ConstraintSolve, Frame};
use rbcflow::fluid::divergence_max;
use rbcflow::presets;
use rbcflow::simulation::Simulation;

fn centre_elliptic(solve: ConstraintSolve, frame: Frame) -> Simulation {
    let mut cfg = presets::get("particle-center-elliptic").expect("preset");
    cfg.particles[0].constraint_solve = solve;
    cfg.fluid.frame = frame;
    cfg.time.end_ms = 1.0;
    Simulation::new(cfg).expect("builds")
}

/// `particle-center-elliptic` over 300 steps (0.125 ms), direct and reused,
/// side by side, in the comoving frame (of fixed speed: the field and the
/// rigid motion stay in one frame across a step's end, which the rigidity
/// check needs). After every reused step the velocity at the markers is
/// rigid to the tolerance (the residual is at most `tol` times the markers'
/// velocity scale, itself under `2 u_max`: bound `2 tol u_max`; without the
/// refinements the residual of a factorisation one step old is about 1e-5
/// of the scale, measured) and the field divergence-free to rounding; the
/// reused run follows the direct one (measured: rigidity 2.0e-9 of u_max;
/// centre within 3.4e-17 m, angle within 1.9e-11 rad: bounds 1e-12 m,
/// 1e-10 rad); and the
/// factorisation is reused (measured 1.8 steps per factorisation: the
/// markers cross the grid at the particle's slip, about 0.1 h a step, and
/// the residual of an old factorisation grows with that).
#[test]
fn a_reused_solve_is_rigid_to_its_tolerance_and_follows_the_direct_one() {
    let mut direct = centre_elliptic(ConstraintSolve::Direct, Frame::Comoving);
    let mut reused = centre_elliptic(ConstraintSolve::Reused, Frame::Comoving);
    let u_max = reused.derived.u_max;
    let (mut rig, mut div, mut dx, mut da) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for _ in 0..300 {
        direct.step().expect("direct step");
        reused.step().expect("reused step");
        let k = reused.particle_couplings()[0]
            .constraint()
            .expect("constraint");
        rig = rig.max(k.rigidity_residual(&reused.grid, &reused.state) / u_max);
        let h = reused.grid.h;
        div = div.max(divergence_max(&reused.grid, &reused.state.u, &reused.state.v) * h / u_max);
        let (p, q) = (&direct.particles[0], &reused.particles[0]);
        dx = dx
            .max((p.x_unwrapped - q.x_unwrapped).abs())
            .max((p.center[1] - q.center[1]).abs());
        da = da.max((p.angle - q.angle).abs());
    }
    let s = reused.particle_couplings()[0]
        .constraint()
        .expect("constraint")
        .solve_stats();
    eprintln!(
        "rigidity {rig:e} of u_max, divergence {div:e}, centre {dx:e} m, angle {da:e} rad; {s:?}"
    );
    assert!(
        rig <= 2.0 * CONSTRAINT_TOLERANCE_DEFAULT,
        "rigidity residual {rig:e}"
    );
    assert!(div < 3e-13, "relative divergence {div:e}");
    assert!(dx < 1e-12, "centres differ by {dx:e} m");
    assert!(da < 1e-10, "angles differ by {da:e} rad");
    assert_eq!(s.steps, 300);
    assert!(s.steps_per_factorisation() > 1.5, "{s:?}");
    assert!(s.refinements_per_step() > 0.5, "{s:?}");
    let d = direct.particle_couplings()[0]
        .constraint()
        .expect("constraint");
    assert_eq!(d.solve_stats().factorisations, 300, "direct: one per step");
}

/// In the preset's particle-following frame the markers stay nearly where
/// they are on the grid and a factorisation lasts longer: measured 5.8 steps
/// per factorisation and 1.8 refinements per step over the first 300
/// steps (about 7 at 12.8 cells/um, where `rbcflow run` measured 96 against
/// 173 wall s per simulated ms direct; README, *Exact rigid constraint*, Cost).
#[test]
fn in_the_particle_frame_a_factorisation_serves_several_steps() {
    let mut sim = centre_elliptic(ConstraintSolve::Reused, Frame::Particle);
    for _ in 0..300 {
        sim.step().expect("step");
    }
    let s = sim.particle_couplings()[0]
        .constraint()
        .expect("constraint")
        .solve_stats();
    eprintln!("{s:?}");
    assert!(s.steps_per_factorisation() > 2.5, "{s:?}");
    assert!(s.max_refinements <= 5, "{s:?}");
}

/// Where an old factorisation serves badly (`particle-offcenter-biconcave`:
/// the first residual 7e-3 of the scale at one step of age, measured) a
/// miss drops it for 1, 2, 4, ... 64 steps, so that the reused solve does
/// about a direct one's work (before that rule: 569 factorisations and 1427
/// refinements in 576 steps at 12.8 cells/um, 1.5x the direct cost):
/// measured 239 factorisations and 18 refinements in 240 steps here; bounds
/// 0.9 and 0.2 per step. It follows the direct run as closely as the
/// centreline one.
#[test]
fn a_factorisation_that_serves_badly_is_dropped_for_a_while() {
    let run = |solve| {
        let mut cfg = presets::get("particle-offcenter-biconcave").expect("preset");
        cfg.particles[0].constraint_solve = solve;
        cfg.time.end_ms = 1.0;
        let mut sim = Simulation::new(cfg).expect("builds");
        for _ in 0..240 {
            sim.step().expect("step");
        }
        sim
    };
    let (d, r) = (run(ConstraintSolve::Direct), run(ConstraintSolve::Reused));
    let s = r.particle_couplings()[0]
        .constraint()
        .expect("constraint")
        .solve_stats();
    let (p, q) = (&d.particles[0], &r.particles[0]);
    let dy = (p.center[1] - q.center[1]).abs();
    let da = (p.angle - q.angle).abs();
    eprintln!("{s:?}; centre height {dy:e} m, angle {da:e} rad");
    assert!(s.factorisations as f64 >= 0.9 * s.steps as f64, "{s:?}");
    assert!((s.refinements as f64) <= 0.2 * s.steps as f64, "{s:?}");
    assert!(dy < 1e-12 && da < 1e-10, "{dy:e} m, {da:e} rad");
}

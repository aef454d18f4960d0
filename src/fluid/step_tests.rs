//! The versions of the step agree: the fused sweeps with the pass-by-pass
//! reference, the two-band parallel step with the serial one, and
//! concurrent parallel steps with a step alone.

use super::{FluidParams, FluidSolver, FluidState, PressurePredictor};
use crate::grid::{Field, Grid};
use crate::testutil::with_timeout;

/// Largest difference over the largest value, interior points.
fn rel_diff(a: &Field, b: &Field) -> f64 {
    let mut num = 0.0_f64;
    let mut den = 0.0_f64;
    for j in 0..a.rows {
        for (x, y) in a.row(j).iter().zip(b.row(j)) {
            num = num.max((x - y).abs());
            den = den.max(y.abs());
        }
    }
    num / den
}

/// The fused sweeps between walls reproduce the pass-by-pass step to
/// rounding: moving walls, a body force, a localised force blob, advection.
#[test]
fn fused_sweeps_match_the_pass_by_pass_step() {
    with_timeout(60, || {
        let (nx, ny) = (48, 20);
        let h = 1e-5 / ny as f64;
        let g = Grid::new(nx, ny, h, false);
        let params = FluidParams {
            density: 1000.0,
            viscosity: 1.2e-3,
            dt: 2e-8,
            body_force_x: 7.2e6,
            wall_bottom: -0.05,
            wall_top: 0.1,
            advection: true,
            pressure_predictor: PressurePredictor::Previous,
        };
        let mut fu = g.new_u();
        let mut fv = g.new_v();
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = g.u_pos(i, j);
                let r2 = ((x - 4e-6).powi(2) + (y - 4e-6).powi(2)) / 4e-12;
                *fu.at_mut(i, j) = 3e7 * (-r2).exp();
            }
        }
        for j in 1..ny {
            for i in 0..nx {
                let (x, y) = g.v_pos(i, j);
                let r2 = ((x - 6e-6).powi(2) + (y - 6e-6).powi(2)) / 4e-12;
                *fv.at_mut(i, j) = -2e7 * (-r2).exp();
            }
        }
        let mut passes = FluidSolver::new(&g, params.clone());
        let mut b = FluidState::at_rest(&g);
        for _ in 0..40 {
            passes.step_passes(&mut b, Some((&fu, &fv)));
        }
        // One thread (inverse FFTs inside sweep 3) and two (after it).
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut fused = FluidSolver::new(&g, params.clone());
            let mut a = FluidState::at_rest(&g);
            pool.install(|| {
                for _ in 0..40 {
                    fused.step_walls(&mut a, Some((&fu, &fv)));
                }
            });
            check_close(&g, &mut fused, &a, &mut passes, &b);
        }
    });
}

/// The walled test case of the split and boost tests: a 40 x `ny` channel
/// 10 um high, walls at 0.02 and -0.03 m/s, drive, advection, dt = 5e-8 s,
/// and a force pair of two Gaussian blobs of peak `amp` (N/m^3) on u and
/// `-amp / 2` on v.
fn walled_blob_case(ny: usize, amp: f64) -> (Grid, FluidParams, Field, Field) {
    let nx = 40;
    let g = Grid::new(nx, ny, 1e-5 / ny as f64, false);
    let params = FluidParams {
        density: 1000.0,
        viscosity: 1.2e-3,
        dt: 5e-8,
        body_force_x: 7.2e6,
        wall_bottom: 0.02,
        wall_top: -0.03,
        advection: true,
        pressure_predictor: PressurePredictor::Previous,
    };
    let mut fu = g.new_u();
    let mut fv = g.new_v();
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = g.u_pos(i, j);
            *fu.at_mut(i, j) = amp * (-((x - 3e-6).powi(2) + (y - 5e-6).powi(2)) / 4e-12).exp();
            let (x, y) = g.v_pos(i, j);
            *fv.at_mut(i, j) =
                -0.5 * amp * (-((x - 6e-6).powi(2) + (y - 6e-6).powi(2)) / 4e-12).exp();
        }
    }
    (g, params, fu, fv)
}

/// The two-band parallel step is deterministic and the same for any pool
/// of two threads or more, and agrees with the serial step to rounding
/// over many steps (walls moving, a localised force, advection).
#[test]
fn split_step_matches_the_serial_step() {
    with_timeout(60, || {
        let (g, params, fu, fv) = walled_blob_case(13, 2e7);
        let (nx, ny) = (g.nx, g.ny);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut solver = FluidSolver::new(&g, params.clone());
            let mut state = FluidState::at_rest(&g);
            pool.install(|| {
                for _ in 0..60 {
                    solver.step(&mut state, Some((&fu, &fv)));
                }
            });
            let p = solver.pressure(&state);
            (state, p)
        };
        let (one, p1) = run(1);
        let (two, p2) = run(2);
        assert!(
            one.v.max_abs() > 1e-3 * one.u.max_abs(),
            "the flow must be 2D"
        );
        let (du, dv, dp) = (
            rel_diff(&two.u, &one.u),
            rel_diff(&two.v, &one.v),
            rel_diff(&p2, &p1),
        );
        eprintln!("two threads vs one: u {du:e}, v {dv:e}, p {dp:e}");
        // Rounding bounds: the bands' spike solves round differently from
        // the serial Thomas sweep. Measured u 1.1e-15, v 1.4e-15, p 7.2e-15;
        // bounds 2e-14, 2e-14, 2e-13 (14-28x).
        assert!(
            du < 2e-14 && dv < 2e-14 && dp < 2e-13,
            "u {du:e}, v {dv:e}, p {dp:e}"
        );
        for i in 0..nx {
            assert_eq!(two.v.at(i, 0), 0.0);
            assert_eq!(two.v.at(i, ny), 0.0);
        }
        for threads in [2, 3] {
            let (again, pa) = run(threads);
            assert!(
                again.u.data == two.u.data && again.v.data == two.v.data && pa.data == p2.data,
                "{threads} threads differ from 2"
            );
        }
        // The split step on one thread: the caller sweeps both bands in turn.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let mut solver = FluidSolver::new(&g, params.clone());
        let mut state = FluidState::at_rest(&g);
        pool.install(|| {
            for _ in 0..60 {
                solver.fill_velocity_ghosts(&mut state);
                solver.step_walls_split(&mut state, Some((&fu, &fv)));
                state.has_prev = true;
                state.steps += 1;
            }
        });
        let p = solver.pressure(&state);
        assert!(
            state.u.data == two.u.data && state.v.data == two.v.data && p.data == p2.data,
            "the split step on one thread differs from two"
        );
    });
}

/// Several callers stepping their own solvers on one two-thread pool at
/// once (from outside the pool, and from inside a parallel iterator of
/// it) neither deadlock nor disturb each other: every run ends with the
/// result of a run alone.
#[test]
fn concurrent_split_steps_are_independent() {
    with_timeout(60, || {
        let (nx, ny) = (32, 10);
        let g = Grid::new(nx, ny, 1e-5 / ny as f64, false);
        let params = FluidParams {
            density: 1000.0,
            viscosity: 1.2e-3,
            dt: 5e-8,
            body_force_x: 7.2e6,
            wall_bottom: 0.0,
            wall_top: 0.05,
            advection: true,
            pressure_predictor: PressurePredictor::Previous,
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let run = || {
            let mut solver = FluidSolver::new(&g, params.clone());
            let mut state = FluidState::at_rest(&g);
            pool.install(|| {
                for _ in 0..30 {
                    solver.step(&mut state, None);
                }
            });
            state.u.data
        };
        let alone = run();
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..3).map(|_| s.spawn(run)).collect();
            for h in handles {
                assert!(h.join().unwrap() == alone, "a concurrent run differs");
            }
        });
        let inside: Vec<Vec<f64>> = pool.install(|| {
            use rayon::prelude::*;
            (0..4)
                .into_par_iter()
                .map(|_| {
                    let mut solver = FluidSolver::new(&g, params.clone());
                    let mut state = FluidState::at_rest(&g);
                    for _ in 0..30 {
                        solver.step(&mut state, None);
                    }
                    state.u.data
                })
                .collect()
        });
        assert!(inside.iter().all(|u| *u == alone), "a nested run differs");
    });
}

fn check_close(
    g: &Grid,
    fused: &mut FluidSolver,
    a: &FluidState,
    passes: &mut FluidSolver,
    b: &FluidState,
) {
    let nx = g.nx;
    let ny = g.ny;
    let (du, dv) = (rel_diff(&a.u, &b.u), rel_diff(&a.v, &b.v));
    eprintln!("fused vs passes: u {du:e}, v {dv:e}");
    // Rounding bounds: the fused sweeps add the same terms in another order
    // (and, on one thread, do the inverse FFTs inside sweep 3). Measured
    // u 6.4e-16, v 8.1e-15; bounds 2e-14 (30x) and 1e-13 (12x).
    assert!(du < 2e-14 && dv < 1e-13, "u {du:e}, v {dv:e}");
    assert!(a.v.max_abs() > 1e-3 * a.u.max_abs(), "the flow must be 2D");
    // Pressure: same up to rounding (both pin the same k = 0 value).
    let (pa, pb) = (fused.pressure(a), passes.pressure(b));
    let dp = rel_diff(&pa, &pb);
    eprintln!("fused vs passes: p {dp:e}");
    // Measured 2.9e-14 (the pressure is recovered from the step's
    // differences); bound 5e-13 (17x).
    assert!(dp < 5e-13, "p {dp:e}");
    for i in 0..nx {
        assert_eq!(a.v.at(i, 0), 0.0);
        assert_eq!(a.v.at(i, ny), 0.0);
    }
}

/// A Galilean boost by `c` leaves exactly the advection history a step from
/// the shifted velocity computes: from a discretely divergence-free `u^n`
/// (walls moving, a force blob, advection, 20 steps), one step then
/// [`FluidSolver::boost`] gives the history `N(u^n - c)` of a fresh step
/// from `u^n - c` with the walls shifted by `-c`, to rounding; the velocity
/// falls by `c` and the walls by `c`.
#[test]
fn boost_shifts_the_advection_history_exactly() {
    let ny = 16;
    let (g, params, fu, fv) = walled_blob_case(ny, 4e8);
    let force = Some((&fu, &fv));
    let mut solver = FluidSolver::new(&g, params.clone());
    let mut s = FluidState::at_rest(&g);
    for _ in 0..20 {
        solver.step(&mut s, force);
    }
    assert!(s.v.max_abs() > 1e-2 * s.u.max_abs(), "the flow must be 2D");
    let c = 0.037;
    let mut fresh = s.clone();
    fresh.has_prev = false;
    fresh.nu_prev = g.new_u();
    fresh.nv_prev = g.new_v();
    for u in &mut fresh.u.data {
        *u -= c;
    }
    let mut moved = FluidSolver::new(
        &g,
        FluidParams {
            wall_bottom: params.wall_bottom - c,
            wall_top: params.wall_top - c,
            ..params.clone()
        },
    );
    moved.step(&mut fresh, force);
    let (u0, v0) = (s.u.clone(), s.v.clone());
    solver.step(&mut s, force);
    let u1 = s.u.clone();
    solver.boost(&mut s, c, (&u0, &v0));
    let (eu, ev) = (
        rel_diff(&s.nu_prev, &fresh.nu_prev),
        rel_diff(&s.nv_prev, &fresh.nv_prev),
    );
    let mut ex = 0.0f64;
    for j in 0..ny {
        for (a, b) in s.u.row(j).iter().zip(u1.row(j)) {
            ex = ex.max((a - (b - c)).abs());
        }
    }
    eprintln!("boost: history u {eu:e}, v {ev:e}; velocity {ex:e} m/s");
    // Measured 9.6e-16 (u) and 6.4e-16 (v) of max |N|; without the
    // `- c D u` term the history is off by about c |D u| / |N|.
    assert!(eu < 3e-15 && ev < 3e-15, "history {eu:e} {ev:e}");
    assert!(ex == 0.0, "velocity {ex:e}");
    let p = solver.params();
    assert!(p.wall_bottom == params.wall_bottom - c && p.wall_top == params.wall_top - c);
}

//! Tests of the rigid projection and of the particle coupling built on it.

mod projector {
    use super::super::*;

    use crate::testutil::Lcg;

    const H: f64 = 1.5625e-7;

    fn grid() -> Grid {
        Grid::new(96, 48, H, false)
    }

    fn shapes() -> Vec<Shape> {
        let bean: Vec<[f64; 2]> = vec![
            [-3.0, -0.8],
            [-1.0, -1.3],
            [1.2, -1.1],
            [3.2, -0.4],
            [2.8, 0.9],
            [0.5, 0.4], // concave dent
            [-1.5, 1.2],
            [-3.3, 0.6],
        ]
        .into_iter()
        .map(|p| [p[0] * 1e-6, p[1] * 1e-6])
        .collect();
        vec![
            Shape::disk(2.0e-6).unwrap(),
            Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap(),
            Shape::polygon(bean).unwrap(),
        ]
    }

    fn random_fields(g: &Grid, rng: &mut Lcg, amp: f64) -> (Field, Field) {
        let mut u = g.new_u();
        let mut v = g.new_v();
        for j in 0..g.ny {
            for i in 0..g.nx {
                *u.at_mut(i, j) = rng.sym_amp(amp);
            }
        }
        for j in 1..g.ny {
            for i in 0..g.nx {
                *v.at_mut(i, j) = rng.sym_amp(amp);
            }
        }
        (u, v)
    }

    fn min_image(d: f64, l: f64) -> f64 {
        d - l * (d / l + 0.5).floor()
    }

    /// Total momentum change and its scale: (dPx, dPy, dL, scale_P, scale_L).
    fn changes(g: &Grid, c: [f64; 2], u0: &Field, v0: &Field, u: &Field, v: &Field) -> [f64; 5] {
        let mut out = [0.0; 5];
        for j in 0..g.ny {
            for i in 0..g.nx {
                let ry = g.u_pos(i, j).1 - c[1];
                let du = u.at(i, j) - u0.at(i, j);
                out[0] += du;
                out[2] -= ry * du;
                out[3] += u0.at(i, j).abs();
                out[4] += (ry * u0.at(i, j)).abs();
            }
        }
        for j in 0..g.v_rows() {
            for i in 0..g.nx {
                let (x, _) = g.v_pos(i, j);
                let rx = min_image(x - c[0], g.lx());
                let dv = v.at(i, j) - v0.at(i, j);
                out[1] += dv;
                out[2] += rx * dv;
                out[3] += v0.at(i, j).abs();
                out[4] += (rx * v0.at(i, j)).abs();
            }
        }
        out
    }

    #[test]
    fn indicator_shape_and_limits() {
        assert_eq!(smoothed_indicator(-2.0, 1.0), 1.0);
        assert_eq!(smoothed_indicator(1.0, 1.0), 0.0);
        eprintln!(
            "chi(0) - 1/2 {:e}, chi(-0.999999) - 1 {:e}, worst odd symmetry {:e}",
            smoothed_indicator(0.0, 1.0) - 0.5,
            smoothed_indicator(-0.999999, 1.0) - 1.0,
            (0..10)
                .map(|k| 0.1 * k as f64)
                .map(|d| (smoothed_indicator(d, 1.0) + smoothed_indicator(-d, 1.0) - 1.0).abs())
                .fold(0.0, f64::max)
        );
        assert!((smoothed_indicator(0.0, 1.0) - 0.5).abs() < 1e-15);
        assert!((smoothed_indicator(-0.999999, 1.0) - 1.0).abs() < 1e-12);
        // Odd symmetry about 1/2.
        for k in 0..10 {
            let d = 0.1 * k as f64;
            assert!((smoothed_indicator(d, 1.0) + smoothed_indicator(-d, 1.0) - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn projection_conserves_momentum_for_random_fields() {
        let g = grid();
        let mut rng = Lcg(42);
        let mut proj = RigidProjector::new();
        let ly = g.ly();
        let centres = [
            [0.37 * g.lx(), 0.45 * ly],
            [0.3 * H, 0.5 * ly],           // straddles the seam (left side)
            [g.lx() - 1.7 * H, 0.55 * ly], // straddles the seam (right side)
        ];
        for shape in shapes() {
            for &c in &centres {
                let angle = rng.sym_amp(3.0);
                let (u0, v0) = random_fields(&g, &mut rng, 0.1);
                let (mut u, mut v) = (u0.clone(), v0.clone());
                let n = proj.build_stencil(&g, &shape, c, angle).unwrap();
                assert!(n > 100);
                let (rho, dt) = (1000.0, 1e-6);
                let res = proj.project(Motion::Free, &mut u, &mut v, rho, dt).unwrap();
                let [dpx, dpy, dl, sp, sl] = changes(&g, c, &u0, &v0, &u, &v);
                // Scales restricted to the stencil region would be tighter: use chi-weighted ones.
                let (mut spc, mut slc) = (0.0, 0.0);
                for e in &proj.entries {
                    let val = if e.is_v {
                        v0.data[e.idx]
                    } else {
                        u0.data[e.idx]
                    };
                    spc += e.chi * val.abs();
                    slc += e.chi * val.abs() * e.rx.hypot(e.ry);
                }
                assert!(spc > 0.0 && sp >= spc && sl > 0.0);
                eprintln!(
                    "momentum change / scale: {:.2e} {:.2e} {:.2e}; lambda: {:.2e} {:.2e} {:.2e}",
                    dpx.abs() / spc,
                    dpy.abs() / spc,
                    dl.abs() / slc,
                    res.lambda_force[0].abs() / (rho * H * H / dt * spc),
                    res.lambda_force[1].abs() / (rho * H * H / dt * spc),
                    res.lambda_torque.abs() / (rho * H * H / dt * slc)
                );
                // Measured at most 1.7e-16 of the chi-weighted scales (all
                // nine placements, both shapes): rounding; bound 3x that.
                let tol = 5e-16;
                assert!(dpx.abs() < tol * spc, "dPx {dpx} vs {spc}");
                assert!(dpy.abs() < tol * spc, "dPy {dpy} vs {spc}");
                assert!(dl.abs() < tol * slc, "dL {dl} vs {slc}");
                let k = rho * H * H / dt;
                assert!(res.lambda_force[0].abs() < tol * k * spc);
                assert!(res.lambda_force[1].abs() < tol * k * spc);
                assert!(res.lambda_torque.abs() < tol * k * slc);
                // The field did change.
                let mut changed = 0;
                for j in 0..g.ny {
                    for i in 0..g.nx {
                        if u.at(i, j) != u0.at(i, j) {
                            changed += 1;
                        }
                    }
                }
                assert!(changed > 50);
                // Wall rows of v are untouched.
                for i in 0..g.nx {
                    assert_eq!(v.at(i, 0), 0.0);
                    assert_eq!(v.at(i, g.ny), 0.0);
                }
            }
        }
    }

    fn rigid_at(vel: [f64; 2], om: f64, rx: f64, ry: f64) -> [f64; 2] {
        [vel[0] - om * ry, vel[1] + om * rx]
    }

    #[test]
    fn rigid_field_is_unchanged_and_inside_is_rigid() {
        let g = grid();
        let mut rng = Lcg(7);
        let mut proj = RigidProjector::new();
        for shape in shapes() {
            for &cx in &[0.6 * g.lx(), 0.4 * H] {
                let c = [cx, 0.5 * g.ly()];
                let angle = rng.sym_amp(3.0);
                let vel = [0.03, -0.02];
                let om = 2.0e4; // omega R ~ 0.07 m/s
                let mut u = g.new_u();
                let mut v = g.new_v();
                for j in 0..g.ny {
                    for i in 0..g.nx {
                        let (x, y) = g.u_pos(i, j);
                        *u.at_mut(i, j) =
                            rigid_at(vel, om, min_image(x - c[0], g.lx()), y - c[1])[0];
                    }
                }
                for j in 1..g.ny {
                    for i in 0..g.nx {
                        let (x, y) = g.v_pos(i, j);
                        *v.at_mut(i, j) =
                            rigid_at(vel, om, min_image(x - c[0], g.lx()), y - c[1])[1];
                    }
                }
                let (u0, v0) = (u.clone(), v.clone());
                proj.build_stencil(&g, &shape, c, angle).unwrap();
                let res = proj
                    .project(Motion::Free, &mut u, &mut v, 1000.0, 1e-6)
                    .unwrap();
                let du = u
                    .data
                    .iter()
                    .zip(&u0.data)
                    .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
                let dv = v
                    .data
                    .iter()
                    .zip(&v0.data)
                    .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
                eprintln!(
                    "rigid field: dV {:.2e} {:.2e} m/s, domega/omega {:.2e}, du {du:.2e} dv {dv:.2e}",
                    (res.velocity[0] - vel[0]).abs(),
                    (res.velocity[1] - vel[1]).abs(),
                    (res.omega - om).abs() / om
                );
                // Measured: |dV| <= 1.7e-16 m/s, |domega|/omega <= 2.6e-15,
                // field changes <= 2.9e-16 m/s (rounding); bounds 3x.
                assert!((res.velocity[0] - vel[0]).abs() < 5e-16);
                assert!((res.velocity[1] - vel[1]).abs() < 5e-16);
                assert!((res.omega - om).abs() < 8e-15 * om);
                assert!(du < 9e-16 && dv < 9e-16, "field changed by {du:e}, {dv:e}");

                // Random field: where chi = 1 the result is exactly rigid.
                let (mut u, mut v) = random_fields(&g, &mut rng, 0.1);
                let res = proj
                    .project(Motion::Free, &mut u, &mut v, 1000.0, 1e-6)
                    .unwrap();
                let mut full = 0;
                let mut worst = 0.0_f64;
                for e in proj.entries.iter().filter(|e| e.chi == 1.0) {
                    full += 1;
                    let want = rigid_at(res.velocity, res.omega, e.rx, e.ry);
                    let (got, w) = if e.is_v {
                        (v.data[e.idx], want[1])
                    } else {
                        (u.data[e.idx], want[0])
                    };
                    worst = worst.max((got - w).abs() / w.abs().max(1e-3));
                    // Measured at most 6.9e-15 (relative, floor 1e-3 m/s); bound 3x.
                    assert!((got - w).abs() <= 2e-14 * w.abs().max(1e-3), "{got} vs {w}");
                }
                eprintln!("inside rigid: worst {worst:.2e} of {full} points");
                assert!(full > 50);
            }
        }
    }

    #[test]
    fn horizontal_mode_holds_vy_and_conserves_the_rest() {
        let g = grid();
        let mut rng = Lcg(99);
        let mut proj = RigidProjector::new();
        let shape = Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap();
        let c = [0.2 * H, 0.5 * g.ly()];
        proj.build_stencil(&g, &shape, c, 0.3).unwrap();
        let (u0, mut v0) = random_fields(&g, &mut rng, 0.1);
        // A net downward flow so that the holding force is clearly nonzero.
        for j in 1..g.ny {
            for i in 0..g.nx {
                *v0.at_mut(i, j) -= 0.05;
            }
        }
        let (mut u, mut v) = (u0.clone(), v0.clone());
        let res = proj
            .project(Motion::Horizontal, &mut u, &mut v, 1000.0, 1e-6)
            .unwrap();
        assert_eq!(res.velocity[1], 0.0);
        let [dpx, dpy, dl, _, _] = changes(&g, c, &u0, &v0, &u, &v);
        let spc: f64 = proj.entries.iter().map(|e| e.chi * 0.1).sum();
        eprintln!(
            "dpx {:e}, dL {:e}, dpy {:e} (of the scale)",
            dpx.abs() / spc,
            dl.abs() / (spc * 5e-6),
            dpy / spc
        );
        // Rounding: measured 2.8e-18 (dp_x) and 4.0e-17 (dL) of the scale.
        // Bounds 1e-16 and 1e-15: the rounding of the sums of the changes
        // over the ~4600 u and v points (only the few hundred in the stencil
        // change, each by ~0.1 with an error of an ulp), with room for other
        // FMA/SIMD paths; a rigid-mode error gives O(1e-2) or more.
        assert!(dpx.abs() < 1e-16 * spc);
        assert!(dl.abs() < 1e-15 * spc * 5e-6);
        assert!(dpy > 0.01 * spc, "vertical momentum is removed: {dpy}");
        assert!(res.lambda_force[1] > 0.0);
    }

    #[test]
    fn smoothed_area_converges() {
        let shape = Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap();
        let mut errs = Vec::new();
        for &refine in &[1usize, 2, 4] {
            let h = H / refine as f64;
            let g = Grid::new(96 * refine, 48 * refine, h, false);
            let mut proj = RigidProjector::new();
            let mut worst = 0.0_f64;
            for k in 0..5 {
                let c = [
                    0.5 * g.lx() + 0.137 * k as f64 * H,
                    0.5 * g.ly() + 0.291 * k as f64 * H,
                ];
                proj.build_stencil(&g, &shape, c, 0.4 * k as f64).unwrap();
                let [au, av] = proj.chi_area();
                let a = shape.area();
                worst = worst.max((au - a).abs() / a).max((av - a).abs() / a);
            }
            errs.push(worst);
        }
        eprintln!("smoothed area errors {errs:?}");
        // A discretisation error: measured 6.5e-4, 1.6e-4, 4.0e-5 (second
        // order); bounds about 3x the coarsest and the finest.
        assert!(errs[0] < 2e-3, "{errs:?}");
        assert!(errs[2] < errs[0] && errs[2] < 1.2e-4, "{errs:?}");
    }

    /// The lattice bounds only skip points whose indicator is certainly 0 or
    /// 1: the stencil equals the one from the exact distance at every point
    /// of the box (a non-convex polygon, an ellipse and a disk, several poses).
    #[test]
    fn distance_bounds_leave_the_stencil_exact() {
        let g = Grid::new(96, 48, H, false);
        let shapes = [
            Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap(),
            Shape::ellipse(3.5e-6, 1.2e-6).unwrap(),
            Shape::disk(2e-6).unwrap(),
        ];
        let eps = H;
        for shape in &shapes {
            {
                let mut proj = RigidProjector::new();
                for k in 0..6 {
                    let c = [
                        0.5 * g.lx() + 0.37 * k as f64 * H,
                        0.5 * g.ly() + 0.23 * k as f64 * H,
                    ];
                    let angle = 0.7 * k as f64;
                    proj.build_stencil(&g, shape, c, angle).unwrap();
                    let (cs, sn) = (angle.cos(), angle.sin());
                    let mut expected = 0;
                    for (is_v, sx, sy, j0) in [(false, 0.0, 0.5, 0), (true, 0.5, 0.0, 1)] {
                        for j in j0..g.ny as i64 {
                            for i in 0..g.nx as i64 {
                                let (rx, ry) =
                                    ((i as f64 + sx) * H - c[0], (j as f64 + sy) * H - c[1]);
                                let body = [cs * rx + sn * ry, -sn * rx + cs * ry];
                                let chi = smoothed_indicator(shape.signed_distance(body), eps);
                                let got = proj
                                    .entries
                                    .iter()
                                    .find(|e| e.is_v == is_v && e.i == i && e.j == j);
                                match got {
                                    Some(e) => assert_eq!(e.chi, chi, "({i}, {j}) v {is_v}"),
                                    None => assert_eq!(chi, 0.0, "({i}, {j}) v {is_v} missing"),
                                }
                                expected += (chi > 0.0) as usize;
                            }
                        }
                    }
                    assert_eq!(proj.len(), expected);
                }
            }
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let g = grid();
        let mut proj = RigidProjector::new();
        let (mut u, mut v) = (g.new_u(), g.new_v());
        assert!(
            proj.project(Motion::Free, &mut u, &mut v, 1000.0, 1e-6)
                .is_err()
        );
        let big = Shape::ellipse(0.6 * g.lx(), 1e-6).unwrap();
        assert!(matches!(
            proj.build_stencil(&g, &big, [0.0, 0.5 * g.ly()], 0.0),
            Err(RigidError::ParticleTooLarge { .. })
        ));
        let small = Shape::disk(2e-6).unwrap();
        assert!(matches!(
            proj.build_stencil(&g, &small, [f64::NAN, 0.0], 0.0),
            Err(RigidError::NotFinite { .. })
        ));
        proj.build_stencil(&g, &small, [1e-6, 3e-6], 0.0).unwrap();
        let mut wrong = Field::zeros(g.nx, g.ny);
        assert!(matches!(
            proj.project(Motion::Free, &mut u, &mut wrong, 1000.0, 1e-6),
            Err(RigidError::FieldShape { which: "v", .. })
        ));
        let tiny = Shape::disk(0.1 * H).unwrap();
        proj.build_stencil(
            &g,
            &tiny,
            [0.5 * g.lx() + 0.5 * H, 0.5 * g.ly() + 0.5 * H],
            0.0,
        )
        .unwrap();
        assert!(matches!(
            proj.project(Motion::Free, &mut u, &mut v, 1000.0, 1e-6),
            Err(RigidError::SingularProjection { .. })
        ));
    }
}

mod particle {
    use super::super::*;
    use crate::rigid::WallRepulsion;

    const H: f64 = 1.5625e-7;
    const RHO: f64 = 1000.0;
    const DT: f64 = 1e-6;

    use crate::testutil::Lcg;

    fn grid() -> Grid {
        Grid::new(96, 48, H, false)
    }

    fn cell() -> Shape {
        Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap()
    }

    fn lowest_outline_y(p: &Particle) -> f64 {
        p.outline_world(720)
            .iter()
            .fold(f64::INFINITY, |m, q| m.min(q[1]))
    }

    /// Each step, impose a uniform downward fluid velocity `-vdown` (and a
    /// shear in x), then constrain and advance.
    fn push_down(p: &mut Particle, g: &Grid, vdown: f64, steps: usize) -> f64 {
        let (mut u, mut v) = (g.new_u(), g.new_v());
        let mut k = ProjectionCoupling::new();
        let mut min_gap = f64::INFINITY;
        for _ in 0..steps {
            for j in 0..g.ny {
                for i in 0..g.nx {
                    *u.at_mut(i, j) = 0.02;
                }
            }
            for j in 1..g.ny {
                for i in 0..g.nx {
                    *v.at_mut(i, j) = -vdown;
                }
            }
            k.constrain(p, g, &mut u, &mut v, RHO, DT).unwrap();
            p.advance(g, DT);
            let gap = p.wall_gaps(g).unwrap()[0];
            assert!(gap > 0.0, "gap {gap}");
            assert!(lowest_outline_y(p) >= 0.0);
            min_gap = min_gap.min(gap);
        }
        min_gap
    }

    #[test]
    fn top_wall_repels_too() {
        let g = grid();
        let s = cell();
        let b = s.support([0.0, 1.0]);
        let mut p = Particle::new(
            s,
            [0.3 * g.lx(), g.ly() - b - 2.5 * H],
            0.0,
            Motion::Free,
            &g,
        )
        .unwrap();
        let (mut u, mut v) = (g.new_u(), g.new_v());
        let mut k = ProjectionCoupling::new();
        let mut min_top = f64::MAX;
        for _ in 0..1000 {
            for j in 1..g.ny {
                for i in 0..g.nx {
                    *v.at_mut(i, j) = 0.05;
                }
            }
            k.constrain(&mut p, &g, &mut u, &mut v, RHO, DT).unwrap();
            p.advance(&g, DT);
            let top = p.wall_gaps(&g).unwrap()[1];
            min_top = min_top.min(top / p.repulsion.range);
            assert!(top > 0.3 * p.repulsion.range, "{top}");
        }
        eprintln!("smallest top gap {min_top:.4} of the range");
        assert!(p.wall_force[1] < 0.0);
    }

    #[test]
    fn horizontal_mode_keeps_the_height() {
        let g = grid();
        let mut rng = Lcg(3);
        let y0 = 0.43 * g.ly();
        let mut p = Particle::new(cell(), [0.9 * g.lx(), y0], 0.2, Motion::Horizontal, &g).unwrap();
        let (mut u, mut v) = (g.new_u(), g.new_v());
        let mut k = ProjectionCoupling::new();
        for _ in 0..300 {
            for j in 0..g.ny {
                for i in 0..g.nx {
                    *u.at_mut(i, j) = 0.05 + rng.sym_amp(0.02);
                }
            }
            for j in 1..g.ny {
                for i in 0..g.nx {
                    *v.at_mut(i, j) = -0.03 + rng.sym_amp(0.02);
                }
            }
            let res = k.constrain(&mut p, &g, &mut u, &mut v, RHO, DT).unwrap();
            assert_eq!(res.velocity[1], 0.0);
            assert_eq!(p.velocity[1], 0.0);
            p.advance(&g, DT);
            assert_eq!(p.center[1], y0);
            // Holding force balances the downward push: F_y = -F_hold,y.
            assert!(p.holding_force[1] > 0.0);
            assert_eq!(p.force[1], -p.holding_force[1]);
        }
        // It moved along x across the seam; x_unwrapped keeps going.
        assert!(p.x_unwrapped > g.lx());
        assert!(p.center[0] >= 0.0 && p.center[0] < g.lx());
        assert!((p.x_unwrapped.rem_euclid(g.lx()) - p.center[0]).abs() < 1e-12);
    }

    #[test]
    fn free_particle_force_is_newtons_law() {
        let g = grid();
        let mut p =
            Particle::new(cell(), [0.5 * g.lx(), 0.5 * g.ly()], 0.7, Motion::Free, &g).unwrap();
        let (mut u, mut v) = (g.new_u(), g.new_v());
        let mut k = ProjectionCoupling::new();
        for j in 0..g.ny {
            for i in 0..g.nx {
                *u.at_mut(i, j) = 0.01;
            }
        }
        k.constrain(&mut p, &g, &mut u, &mut v, RHO, DT).unwrap();
        assert!((p.velocity[0] - 0.01).abs() < 1e-15);
        let m = p.mass(RHO);
        let f0 = m * 0.01 / DT;
        eprintln!(
            "V_x {:e}, F_x {:e}, holding {:e}, torque {:e} (relative)",
            (p.velocity[0] - 0.01).abs(),
            (p.force[0] - f0).abs() / f0,
            p.holding_force[0].abs() / f0,
            p.torque.abs() / (f0 * 1e-6)
        );
        // Rounding: measured F 0, holding 1.3e-14, torque 5.3e-17 (relative).
        // Bounds 1e-13, 2e-13 and 1e-15: F = m dV / dt inherits V_x's
        // rounding (1.3e-16 m/s of 0.01, 1.3e-14 relative) and the holding
        // force is a sum over the stencil of terms of that size, 10-15x that;
        // the torque is the sum of arms x lambda that cancel exactly in
        // arithmetic (~20x). A missing mass or a wrong dt gives O(1).
        assert!((p.force[0] - m * 0.01 / DT).abs() < 1e-13 * m * 0.01 / DT);
        assert!(p.holding_force[0].abs() < 2e-13 * m * 0.01 / DT);
        assert!(p.torque.abs() < 1e-15 * m * 0.01 / DT * 1e-6);
        assert!((p.moment_of_inertia(RHO) - RHO * p.shape.polar_moment()).abs() == 0.0);
    }

    #[test]
    fn wall_repulsion_stops_a_pushed_particle() {
        let g = grid();
        let s = cell();
        let b = s.support([0.0, -1.0]);
        let mut p = Particle::new(s, [0.5 * g.lx(), b + 3.0 * H], 0.0, Motion::Free, &g).unwrap();
        let min_gap = push_down(&mut p, &g, 0.05, 2000);
        // The soft force alone holds it: equilibrium at ((r - d)/r)^2 = 0.05 M / (F0 dt), d ~ 0.6 r.
        eprintln!(
            "smallest gap {:.4} of the range",
            min_gap / p.repulsion.range
        );
        assert!(min_gap > 0.4 * p.repulsion.range, "{min_gap}");
        assert!(p.wall_force[1] > 0.0);
        // Tilted, with the repulsion made negligible: the safeguard still holds it off the wall.
        let s = cell();
        let tilt: f64 = 0.5;
        let lo = s.support([-tilt.sin(), -tilt.cos()]);
        let mut p = Particle::new(s, [0.1 * H, lo + 2.5 * H], tilt, Motion::Free, &g)
            .unwrap()
            .with_repulsion(WallRepulsion::new(2.0 * H, 1e-12).unwrap());
        let min_gap = push_down(&mut p, &g, 0.05, 2000);
        let floor = WallRepulsion::SAFEGUARD_FLOOR * p.repulsion.range;
        eprintln!(
            "tilted: smallest gap {:.5} of the safeguard floor",
            min_gap / floor
        );
        assert!(
            min_gap > 0.99 * floor && min_gap < 1.01 * floor,
            "{min_gap}"
        );
    }
}

//! Tests of `rigid::particle`: motion, Newton's law, the wall repulsion and its load.
use super::*;

const H: f64 = 1.5625e-7;
const DT: f64 = 1e-6;

fn grid() -> Grid {
    Grid::new(96, 48, H, false)
}

fn cell() -> Shape {
    Shape::cell_rest_standin(7e-6, 1.6e-11).unwrap()
}

/// A free disk of radius 2 um at the centre of `g`, at rest.
fn centred_disk(g: &Grid) -> Particle {
    Particle::new(
        Shape::disk(2e-6).unwrap(),
        [0.5 * g.lx(), 0.5 * g.ly()],
        0.0,
        Motion::Free,
        g,
    )
    .unwrap()
}

/// A free particle of shape `s` at height `y` (m) and angle `angle` (rad)
/// in the middle of `g`, with a repulsion of range 0.25 h (out of range
/// 0.5 h from a wall).
fn with_short_repulsion(g: &Grid, s: &Shape, y: f64, angle: f64) -> Particle {
    let short = WallRepulsion::new(0.25 * H, 5e-3).unwrap();
    Particle::with_wall_repulsion(s.clone(), [0.5 * g.lx(), y], angle, Motion::Free, g, short)
        .unwrap()
}

/// The lowest of 20000 outline points of `p` (brute force).
fn lowest_outline_point(p: &Particle) -> [f64; 2] {
    let pts = p.outline_world(20000);
    pts.iter()
        .fold(pts[0], |m, q| if q[1] < m[1] { *q } else { m })
}

/// The wall load acts at the boundary point nearest each wall: a tilted
/// ellipse 0.5 h above the bottom wall gets `F_y = F(d)` and the torque
/// `r_x F(d)` of its lowest outline point (found here by brute force over
/// 20000 outline points), which turns the tip away from the wall; its
/// change with the motion is the force at the gap the contact point's
/// velocity leaves after `dt` (against a moved particle's exact load);
/// near the top wall the signs flip; out of range, nothing.
#[test]
fn wall_load_acts_at_the_contact_point() {
    let g = grid();
    let s = Shape::ellipse(3.4e-6, 2.0e-6).unwrap();
    let tilt: f64 = -1.0;
    let lo = s.support([-tilt.sin(), -tilt.cos()]);
    let long = WallRepulsion::new(2.0 * H, 5e-3).unwrap();
    let at = |y: f64, angle: f64| with_short_repulsion(&g, &s, y, angle);
    let p = at(lo + 0.5 * H, tilt);
    // Not in range of a 0.25 h repulsion at 0.5 h: nothing.
    assert_eq!(p.wall_load(&g, DT), WallLoad::default());
    let p = p.with_repulsion(long);
    let l = p.wall_load(&g, DT);
    let low = lowest_outline_point(&p);
    let (d, rx) = (low[1], low[0] - p.center[0]);
    let fd = p.repulsion.force(d);
    eprintln!(
        "F_y {:e} vs {fd:e} N/m; T {:e} vs {:e} N",
        l.l0[1],
        l.l0[2],
        rx * fd
    );
    // The outline sampling puts `low` within one spacing (0.9 nm) of the
    // exact support point along x: measured 2.9e-4 relative in T,
    // 2.8e-7 in F.
    assert!(
        l.l0[0] == 0.0 && (l.l0[1] - fd).abs() < 1e-6 * fd,
        "{l:?} vs {fd}"
    );
    assert!(
        (l.l0[2] - rx * fd).abs() < 1e-3 * (rx * fd).abs(),
        "{l:?} vs {}",
        rx * fd
    );
    // Tilted by -1 rad (clockwise), the lowest point is on the +x side:
    // a push up there turns the body counter-clockwise, tip off the wall.
    assert!(rx > 0.0 && l.l0[2] > 0.0);
    // The linear part: the load of the particle moved by W dt, small W.
    let w = [0.0, -2e-4, -50.0];
    let moved = at(lo + 0.5 * H + w[1] * DT, tilt + w[2] * DT).with_repulsion(long);
    let exact = moved.wall_load(&g, DT).l0;
    let lin = l.at(w);
    let change = (exact[1] - l.l0[1]).abs();
    eprintln!(
        "linearised {:e}, moved {:e} N/m (change {change:e})",
        lin[1], exact[1]
    );
    // Second order in the move (the quadratic F and the turning arm):
    // measured 5.4e-4 of the change.
    assert!(
        (lin[1] - exact[1]).abs() < 1e-2 * change,
        "{lin:?} vs {exact:?}"
    );
    assert!(l.c[1][1] < 0.0 && (l.c[1][2] - rx * l.c[1][1]).abs() < 1e-3 * l.c[1][2].abs());
    // The mirror image under the top wall: force down, torque of the other sign.
    let q = at(g.ly() - lo - 0.5 * H, -tilt).with_repulsion(long);
    let lq = q.wall_load(&g, DT);
    assert!(
        (lq.l0[1] + l.l0[1]).abs() < 1e-12 * l.l0[1]
            && (lq.l0[2] + l.l0[2]).abs() < 1e-12 * l.l0[2],
        "{lq:?}"
    );
}

/// The squeeze-film correction resists the contact point's wall-normal
/// velocity, implicitly: for a tilted ellipse 0.5 h above the bottom wall
/// (the repulsion out of range), `L(W) = C W` with `C = -zeta_c a a^T`,
/// `a = (0, 1, r_x)`: a body moving towards the wall (or turning its tip
/// into it) is pushed back in proportion, one moving along it feels
/// nothing, and `zeta_c` is the [`Lubrication`] law at the exact gap and
/// the ellipse's radius of curvature there; off, nothing.
#[test]
fn lubrication_resists_the_contact_points_normal_velocity() {
    let g = grid();
    let s = Shape::ellipse(3.4e-6, 2.0e-6).unwrap();
    let tilt: f64 = -1.0;
    let lo = s.support([-tilt.sin(), -tilt.cos()]);
    let lub = Lubrication::new(1.2e-3, 2.0 * H).unwrap();
    let p = with_short_repulsion(&g, &s, lo + 0.5 * H, tilt);
    assert_eq!(p.wall_load(&g, DT), WallLoad::default());
    let p = p.with_lubrication(Some(lub));
    let l = p.wall_load(&g, DT);
    let [d, _] = p.wall_gaps(&g).unwrap();
    assert!((d - 0.5 * H).abs() < 1e-9 * H, "{d}");
    let radius = s.curvature_radius([-tilt.sin(), -tilt.cos()]);
    let zeta = lub.resistance(d, radius);
    let rx = lowest_outline_point(&p)[0] - p.center[0];
    eprintln!(
        "zeta {zeta:e} N s/m^2 at d = {d:e} m, R = {radius:e} m; C {:?}",
        l.c
    );
    assert_eq!(l.l0, [0.0; 3]);
    assert!(zeta > 0.0);
    // C = -zeta a a^T (the contact arm from the outline: 2.9e-4 as above).
    assert!((l.c[1][1] + zeta).abs() < 1e-12 * zeta);
    assert!((l.c[1][2] + zeta * rx).abs() < 1e-3 * zeta * rx.abs());
    assert!((l.c[2][2] + zeta * rx * rx).abs() < 2e-3 * zeta * rx * rx);
    assert!(l.c[0].iter().all(|&c| c == 0.0));
    // Towards the wall: pushed back; along it: nothing.
    assert!(l.at([0.0, -1e-3, 0.0])[1] > 0.0);
    assert_eq!(l.at([1e-3, 0.0, 0.0]), [0.0; 3]);
    // Out of the cutoff: nothing.
    let far = Particle::new(s, [0.5 * g.lx(), 0.5 * g.ly()], tilt, Motion::Free, &g)
        .unwrap()
        .with_lubrication(Some(lub));
    assert_eq!(far.wall_load(&g, DT), WallLoad::default());
}

#[test]
fn tumbling_angle_is_unwrapped_and_motion_is_second_order() {
    let g = Grid::new(96, 96, H, true);
    let mut p = centred_disk(&g);
    let om = 1.0e5;
    p.set_velocity([0.0, 0.0], om).unwrap();
    for _ in 0..100 {
        p.advance(&g, DT);
    }
    assert!((p.angle - 100.0 * DT * om).abs() < 1e-12);
    assert!(p.angle > 2.0 * std::f64::consts::PI);
    // Linearly varying velocity: the trapezoidal rule is exact.
    let mut q = centred_disk(&g);
    let y0 = q.center[1];
    let acc = 1.0e3; // m/s^2
    for n in 1..=50 {
        q.velocity = [0.0, acc * n as f64 * DT];
        q.advance(&g, DT);
    }
    let t = 50.0 * DT;
    assert!((q.center[1] - y0 - 0.5 * acc * t * t).abs() < 1e-18);
    // A smooth velocity V_y = a sin(w t) over one period at 20, 40, 80
    // steps: the position error against (a/w)(1 - cos w t) falls 4x
    // per halving (measured ratios 4.00, 4.00).
    let (a, w) = (1.0e-3, 2.0 * std::f64::consts::PI / 1e-4);
    let err = |steps: usize| {
        let dt = 1e-4 / steps as f64;
        let mut q = centred_disk(&g);
        let y0 = q.center[1];
        for n in 1..=steps / 4 {
            q.velocity = [0.0, a * (w * n as f64 * dt).sin()];
            q.advance(&g, dt);
        }
        let t = (steps / 4) as f64 * dt;
        (q.center[1] - y0 - a / w * (1.0 - (w * t).cos())).abs()
    };
    let e = [20, 40, 80].map(err);
    eprintln!("trapezoidal position errors {e:?}");
    for k in 0..2 {
        let r = e[k] / e[k + 1];
        assert!((3.9..4.1).contains(&r), "ratio {r}, errors {e:?}");
    }
}

#[test]
fn fits_in_channel_reports_clearance() {
    let g = grid();
    let s = cell();
    let b = s.support([0.0, -1.0]);
    let err = Particle::new(s, [0.5 * g.lx(), b + 1.0 * H], 0.0, Motion::Free, &g).unwrap_err();
    match err {
        RigidError::DoesNotFit { clearance, needed } => {
            eprintln!(
                "clearance error {:e} m, needed {:e} m",
                clearance - H,
                needed - 2.0 * H
            );
            // Rounding: measured 2.6e-23 m (1 ulp of H) and 0. Bound
            // 1e-21 m: ~5 ulp of the ~1 um positions and supports the
            // clearance is a difference of; a wrong support gives O(H).
            assert!((clearance - H).abs() < 1e-21);
            assert!((needed - 2.0 * H).abs() < 1e-21);
        }
        e => panic!("wrong error {e}"),
    }
    assert!(Particle::new(cell(), [f64::INFINITY, 1e-6], 0.0, Motion::Free, &g).is_err());
    // Periodic in y: no walls, always fits.
    let gp = Grid::new(96, 48, H, true);
    assert!(Particle::new(cell(), [0.0, 0.0], 0.0, Motion::Free, &gp).is_ok());
    assert!(WallRepulsion::new(-1.0, 1.0).is_err());
}

#[test]
fn signed_distance_world_uses_minimum_image() {
    let g = grid();
    let p = Particle::new(
        Shape::disk(1e-6).unwrap(),
        [0.2 * H, 0.5 * g.ly()],
        0.0,
        Motion::Free,
        &g,
    )
    .unwrap();
    let d = p.signed_distance_world(&g, [g.lx() - 0.8 * H, 0.5 * g.ly()]);
    eprintln!("minimum-image distance error {:e} m", d - (H - 1e-6));
    // Rounding: measured 4.2e-22 m. Bound 1e-20 m: ~6 ulp of the box
    // length (15 um) the minimum image subtracts; no image gives 15 um.
    assert!((d - (H - 1e-6)).abs() < 1e-20, "{d}");
}

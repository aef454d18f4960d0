//! Tests of the time-step policy and the derived numbers.

use super::*;
use crate::config::paper;

fn small() -> Config {
    Config::from_toml_with_overrides(
        r#"
[channel]
length_um = 20.0
height_um = 10.0
cells_per_um = 1.6
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = 1.0
output_every_ms = 0.05
"#,
        &[],
    )
    .unwrap()
}

fn limit(kind: LimitKind, seconds: f64, estimate: bool) -> DtLimit {
    DtLimit::new(kind, "test", seconds, estimate)
}

/// The automatic step is `safety x` the smallest binding limit, shortened to
/// land exactly on the output times; information limits do not bind.
#[test]
fn automatic_dt_lands_on_the_output_times() {
    let mut cfg = small();
    let limits = [
        limit(LimitKind::Stability, 3e-6, false),
        limit(LimitKind::Accuracy, 2e-6, false),
        limit(LimitKind::Info, 1e-9, true),
    ];
    let dt = choose_dt(&mut cfg, &limits).unwrap();
    // 0.8 x 2e-6 = 1.6e-6 s; 5e-5 s / 1.6e-6 = 31.25 -> 32 steps per output.
    assert_eq!(dt, 5e-5 / 32.0);
    assert_eq!(cfg.time.dt_ms, Some(s_to_ms(dt)));
    let n = ms_to_s(cfg.time.output_every_ms) / dt;
    assert!((n - n.round()).abs() < 1e-9, "{n} steps per output");
}

/// A given step beyond a stability limit is refused naming `time.dt_ms` and
/// the limit; beyond an accuracy or information limit it is accepted;
/// `skip_stability_check` lets it past estimates only.
#[test]
fn a_given_dt_is_checked_against_stability_only() {
    let limits = [
        limit(LimitKind::Stability, 1e-6, true),
        limit(LimitKind::Accuracy, 1e-7, false),
        limit(LimitKind::Info, 1e-8, false),
    ];
    let mut cfg = small();
    cfg.time.dt_ms = Some(5e-4);
    assert_eq!(choose_dt(&mut cfg, &limits).unwrap(), ms_to_s(5e-4));
    cfg.time.dt_ms = Some(2e-3);
    let e = choose_dt(&mut cfg, &limits).unwrap_err();
    assert_eq!(e.key, "time.dt_ms");
    assert!(
        e.message.contains("allowed range (0, 1.0000e-3]"),
        "{}",
        e.message
    );
    cfg.time.skip_stability_check = true;
    assert_eq!(choose_dt(&mut cfg, &limits).unwrap(), ms_to_s(2e-3));
    let hard = [limit(LimitKind::Stability, 1e-6, false)];
    assert!(choose_dt(&mut cfg, &hard).is_err());
}

/// The drive by u_max, by Re and by the pressure gradient give the same
/// Poiseuille flow: f = 8 mu u_max / H^2 = 12 mu U / H^2, Re = rho U H / mu.
#[test]
fn the_three_drives_agree() {
    let by_umax = derive(&small()).unwrap();
    // Exact: f = 8 x 1.2e-3 x 0.075 / (1e-5)^2 = 7.2e6 N/m^3, Re = 1000 x 0.05 x 1e-5 / 1.2e-3.
    eprintln!(
        "f {:e}, Re {:e}, G {:e} (relative)",
        by_umax.body_force / 7.2e6 - 1.0,
        by_umax.reynolds - 0.5 / 1.2,
        by_umax.wall_shear_rate / 3e4 - 1.0
    );
    // Each is a few operations on the literals, exact but for rounding:
    // measured f 2.2e-16 (1 ulp), Re 5.6e-17 (1 ulp), G 0; bounds of a
    // few hundred ulp (5e-14 relative, 1e-14 on Re ~ 0.42).
    assert!((by_umax.body_force - 7.2e6).abs() < 5e-14 * 7.2e6);
    assert!((by_umax.reynolds - 0.5 / 1.2).abs() < 1e-14);
    assert!((by_umax.wall_shear_rate - 3.0e4).abs() < 5e-14 * 3e4);
    let mut c = small();
    c.fluid.max_velocity_m_s = None;
    c.fluid.reynolds = Some(by_umax.reynolds);
    let by_re = derive(&c).unwrap();
    eprintln!("f by Re {:e}", by_re.body_force / by_umax.body_force - 1.0);
    // Measured 0; a few hundred ulp as above.
    assert!((by_re.body_force - by_umax.body_force).abs() < 5e-14 * by_umax.body_force);
    c.fluid.reynolds = None;
    c.fluid.pressure_gradient_pa_m = Some(7.2e6);
    let by_f = derive(&c).unwrap();
    assert!((by_f.u_max - 0.075).abs() < 1e-15);
    assert_eq!((by_f.nx, by_f.ny), (32, 16));
}

/// The paper's R0 is the same number in um and in m.
#[test]
fn paper_radius_in_um_and_m_agree() {
    assert!((paper::RADIUS_UM * 1e-6 - paper::RADIUS_M).abs() <= f64::EPSILON * paper::RADIUS_M);
}

/// Keys of bodies in errors are spelled as `--set` takes them.
#[test]
fn body_errors_name_the_set_key() {
    let mut c = small();
    c.cells
        .push(crate::presets::paper_cell([5.0, 5.0], 0.0, 0.481, 1.0));
    c.cells[0].swelling_ratio = 2.0;
    let e = cell_params(0, &c.cells[0]).unwrap_err();
    assert_eq!(e.key, "cell.0.swelling_ratio");
    let mut p = crate::presets::paper_particle([5.0, 5.0], 0.0, 0.9, crate::config::Motion::Free);
    p.radius_um = Some(1.0);
    let g = Grid::new(32, 16, 6.25e-7, false);
    let e = build_particle(0, &p, &g, 1.2e-3).err().unwrap();
    assert_eq!(e.key, "particle.0.radius_um");
}

/// `particle.N.wall_repulsion_range_h`: the range is that many grid
/// spacings (2 by default); outside [0.25, 8] it is refused naming the key
/// and the range; a start closer to a wall than a larger range is refused.
#[test]
fn wall_repulsion_range_is_a_checked_key() {
    let g = Grid::new(32, 16, 6.25e-7, false);
    let mut p = crate::presets::paper_particle([5.0, 5.0], 0.0, 0.9, crate::config::Motion::Free);
    let range = |p: &crate::config::ParticleConfig| {
        build_particle(0, p, &g, 1.2e-3).unwrap().repulsion.range
    };
    assert_eq!(range(&p), 2.0 * g.h);
    p.wall_repulsion_range_h = 1.0;
    assert_eq!(range(&p), g.h);
    for bad in [0.0, 0.1, 9.0, f64::NAN] {
        p.wall_repulsion_range_h = bad;
        let e = build_particle(0, &p, &g, 1.2e-3).err().unwrap();
        assert_eq!(e.key, "particle.0.wall_repulsion_range_h");
        assert!(e.to_string().contains("[0.25, 8]"), "{e}");
    }
    // The elliptic particle (half height 2.07 um at 0 deg) at y = 3 um in
    // this 10 um channel (h = 0.625 um): 0.93 um of clearance fits 1 h,
    // not 8 h.
    p.center_um = [5.0, 3.0];
    p.wall_repulsion_range_h = 1.0;
    assert!(build_particle(0, &p, &g, 1.2e-3).is_ok());
    p.wall_repulsion_range_h = 8.0;
    let e = build_particle(0, &p, &g, 1.2e-3).err().unwrap();
    assert_eq!(e.key, "particle.0.center_um");
}

/// `particle.N.lubrication` / `lubrication_cutoff_h`: "squeeze" by default,
/// with the fluid's viscosity and the cutoff in grid spacings (2 by
/// default); "off": none; a cutoff outside [0.25, 8] is refused naming the
/// key and the range (even with the correction off); a non-positive
/// viscosity names `fluid.viscosity_pa_s`.
#[test]
fn lubrication_keys_are_checked() {
    use crate::config::{LubricationModel, ParticleConfig};
    let g = Grid::new(32, 16, 6.25e-7, false);
    let toml = "shape = \"ellipse\"\nsemi_axes_um = [2.0, 1.0]\ncenter_um = [5.0, 5.0]\n";
    let mut p: ParticleConfig = toml::from_str(toml).unwrap();
    let l = build_particle(0, &p, &g, 1.2e-3)
        .unwrap()
        .lubrication
        .unwrap();
    assert_eq!((l.viscosity, l.cutoff), (1.2e-3, 2.0 * g.h));
    p.lubrication_cutoff_h = 1.5;
    let l = build_particle(0, &p, &g, 1.2e-3)
        .unwrap()
        .lubrication
        .unwrap();
    assert_eq!((l.viscosity, l.cutoff), (1.2e-3, 1.5 * g.h));
    p.lubrication = LubricationModel::Off;
    assert_eq!(build_particle(0, &p, &g, 1.2e-3).unwrap().lubrication, None);
    for bad in [0.0, 0.2, 8.5, f64::NAN, f64::INFINITY] {
        for model in [LubricationModel::Squeeze, LubricationModel::Off] {
            p.lubrication = model;
            p.lubrication_cutoff_h = bad;
            let e = build_particle(0, &p, &g, 1.2e-3).err().unwrap();
            assert_eq!(e.key, "particle.0.lubrication_cutoff_h");
            assert!(e.to_string().contains("[0.25, 8]"), "{e}");
        }
    }
    p.lubrication = LubricationModel::Squeeze;
    p.lubrication_cutoff_h = 2.0;
    let e = build_particle(0, &p, &g, 0.0).err().unwrap();
    assert_eq!(e.key, "fluid.viscosity_pa_s");
}

/// The co-moving frame: its speed is the mean undisturbed speed over the
/// body's start span, the walls and the fluid move at `-U`, the particle
/// starts at `-U` (at rest in the lab); a frame speed in the lab frame is
/// refused with the key; the lab frame leaves everything as it was.
#[test]
fn comoving_frame_is_set_up_from_the_bodies() {
    let body =
        "[[particle]]\nshape = \"ellipse\"\nsemi_axes_um = [1.5, 0.75]\ncenter_um = [5.0, 3.0]";
    let text = |extra: &str| {
        format!(
            "[channel]\nlength_um = 20.0\nheight_um = 10.0\ncells_per_um = 1.6\n[fluid]\nmax_velocity_m_s = 0.075\n{extra}\n[time]\nend_ms = 1.0\noutput_every_ms = 0.05\n{body}\n"
        )
    };
    let cfg = Config::from_toml_with_overrides(&text(""), &[]).unwrap();
    let m = build(cfg).unwrap();
    let p = &m.particles[0];
    let span = y_span(&p.outline_world(OUTLINE_POINTS));
    // An ellipse at 0 deg spans y = 3 +- 0.75 um (to the outline's sampling).
    assert!((span[0] - 2.25e-6).abs() < 1e-12 && (span[1] - 3.75e-6).abs() < 1e-12);
    let want = frame::mean_undisturbed_speed(span[0], span[1], m.derived.height, 0.075, [0.0, 0.0]);
    assert_eq!(m.frame_velocity, want);
    // 4 u_max y (H - y) / H^2 at 3 um is 0.063 m/s; the span average is a little less.
    assert!(want > 0.062 && want < 0.063, "{want}");
    assert_eq!(m.solver.params().wall_bottom, -want);
    assert_eq!(m.solver.params().wall_top, -want);
    assert!(m.state.u.data.iter().all(|&u| u == -want));
    assert_eq!(p.velocity, [-want, 0.0]);
    assert_eq!(m.config.fluid.frame_velocity_m_s, Some(want));

    let lab = Config::from_toml_with_overrides(&text("frame = \"lab\""), &[]).unwrap();
    let m = build(lab).unwrap();
    assert_eq!(m.frame_velocity, 0.0);
    assert_eq!(m.solver.params().wall_bottom, 0.0);
    assert!(m.state.u.data.iter().all(|&u| u == 0.0));
    assert_eq!(m.config.fluid.frame_velocity_m_s, None);

    let bad =
        Config::from_toml_with_overrides(&text("frame = \"lab\"\nframe_velocity_m_s = 0.05"), &[])
            .unwrap();
    let e = build(bad).err().expect("refused").to_string();
    assert!(e.contains("fluid.frame_velocity_m_s"), "{e}");
    let fast = Config::from_toml_with_overrides(&text("frame_velocity_m_s = 1e3"), &[]).unwrap();
    let e = build(fast).err().expect("refused").to_string();
    assert!(
        e.contains("fluid.frame_velocity_m_s") && e.contains("allowed"),
        "{e}"
    );

    // The particle-following frame starts as the co-moving one ...
    let fol = Config::from_toml_with_overrides(&text("frame = \"particle\""), &[]).unwrap();
    let m = build(fol).unwrap();
    assert_eq!(m.frame_velocity, want);
    assert_eq!(m.solver.params().wall_bottom, -want);
    assert_eq!(m.config.fluid.frame_velocity_m_s, Some(want));
    // ... and follows exactly one particle, no cell.
    let cell = "\n[[cell]]\ncenter_um = [12.0, 6.0]";
    for extra in [
        cell.to_string(),
        format!("\n{body}").replace("5.0, 3.0", "14.0, 6.0"),
    ] {
        let t = format!("{}{extra}", text("frame = \"particle\""));
        let two = Config::from_toml_with_overrides(&t, &[]).unwrap();
        let e = build(two).err().expect("refused").to_string();
        assert!(
            e.contains("fluid.frame") && e.contains("exactly one"),
            "{e}"
        );
    }
}

/// The small channel with one ellipse (default keys) and the particle
/// keys `extra` (TOML lines) added to it.
fn with_ellipse(extra: &str) -> Result<Config, crate::config::ConfigError> {
    let mut t = small().to_toml();
    t.push_str(
        "\n[[particle]]\nshape = \"ellipse\"\nsemi_axes_um = [2.0, 1.0]\ncenter_um = [10.0, 5.0]\n",
    );
    t.push_str(extra);
    Config::from_toml_with_overrides(&t, &[])
}

/// `particle.N.marker_spacing_h`: 1.5 h by default, written to the resolved
/// config (so it enters the checkpoint hash), handed to the constraint's
/// marker layout as given; values outside [0.5, 4] (and NaN, inf) refused
/// naming the key and the range, before any work.
#[test]
fn marker_spacing_key_is_checked() {
    let with = |extra: &str| with_ellipse(extra).unwrap();
    let spacing = |m: &Model| match &m.particle_couplings[0] {
        ParticleScheme::Constraint(c) => c.layout().spacing_h,
        ParticleScheme::Projection(_) => panic!("the default coupling is the constraint"),
    };
    let m = build(with("")).unwrap();
    assert_eq!(spacing(&m), 1.5);
    assert!(m.config.to_toml().contains("marker_spacing_h = 1.5"));
    let m = build(with("marker_spacing_h = 1.75\n")).unwrap();
    assert_eq!(spacing(&m), 1.75);
    for bad in ["0.4", "4.5", "nan", "inf", "-1.0"] {
        let e = build(with(&format!("marker_spacing_h = {bad}\n")))
            .err()
            .unwrap();
        assert_eq!(e.key, "particle.0.marker_spacing_h", "{bad}");
        assert!(e.to_string().contains("[0.5, 4]"), "{e}");
    }
}

/// `fluid.pressure_predictor` left out: `extrapolated` with a particle
/// coupled by the constraint, else `previous`; filled into the resolved
/// config and handed to the solver; a given value is kept; a misspelt one
/// is refused naming the key.
#[test]
fn pressure_predictor_defaults_by_the_coupling() {
    use crate::fluid::PressurePredictor::{Extrapolated, Previous};
    let text = |extra: &str, body: &str| {
        format!(
            "[channel]\nlength_um = 20.0\nheight_um = 10.0\ncells_per_um = 1.6\n[fluid]\nmax_velocity_m_s = 0.075\n{extra}\n[time]\nend_ms = 1.0\noutput_every_ms = 0.05\n{body}\n"
        )
    };
    let particle = |coupling: &str| {
        format!(
            "[[particle]]\nshape = \"ellipse\"\nsemi_axes_um = [1.5, 0.75]\ncenter_um = [5.0, 5.0]\ncoupling = \"{coupling}\""
        )
    };
    for (extra, body, want) in [
        ("", particle("constraint"), Extrapolated),
        ("", particle("projection"), Previous),
        ("", String::new(), Previous),
        (
            "pressure_predictor = \"previous\"",
            particle("constraint"),
            Previous,
        ),
        (
            "pressure_predictor = \"extrapolated\"",
            String::new(),
            Extrapolated,
        ),
    ] {
        let cfg = Config::from_toml_with_overrides(&text(extra, &body), &[]).unwrap();
        let m = build(cfg).unwrap();
        assert_eq!(
            m.config.fluid.pressure_predictor,
            Some(want),
            "{extra} {body}"
        );
        assert_eq!(m.solver.params().pressure_predictor, want);
    }
    let e = Config::from_toml_with_overrides(&text("pressure_predictor = \"next\"", ""), &[])
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("fluid.pressure_predictor") && e.contains("extrapolated"),
        "{e}"
    );
}

/// `particle.N.constraint_step`: `trapezoidal` by default and written to
/// the resolved config (the checkpoint hash sees it), `backward-euler`
/// handed to the constraint as given; a misspelt one refused naming the key
/// and the allowed values.
#[test]
fn constraint_step_key_is_checked() {
    use crate::config::ConstraintStep;
    let with = with_ellipse;
    let step = |m: &Model| match &m.particle_couplings[0] {
        ParticleScheme::Constraint(c) => c.step(),
        ParticleScheme::Projection(_) => panic!("the default coupling is the constraint"),
    };
    let m = build(with("").unwrap()).unwrap();
    assert_eq!(step(&m), ConstraintStep::Trapezoidal);
    assert!(
        m.config
            .to_toml()
            .contains("constraint_step = \"trapezoidal\"")
    );
    let m = build(with("constraint_step = \"backward-euler\"\n").unwrap()).unwrap();
    assert_eq!(step(&m), ConstraintStep::BackwardEuler);
    let e = with("constraint_step = \"implicit\"\n")
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("constraint_step") && e.contains("trapezoidal") && e.contains("backward-euler"),
        "{e}"
    );
}

/// `particle.N.constraint_solve` and `particle.N.constraint_tolerance`:
/// `direct` and 1e-8 by default and then not written to the resolved config
/// (the runs from before the keys keep their checkpoint hash), written when
/// set; a tolerance out of range refused before any work, naming the key.
#[test]
fn constraint_solve_keys_are_checked() {
    use crate::config::ConstraintSolve;
    let with = with_ellipse;
    let solve = |m: &Model| match &m.particle_couplings[0] {
        ParticleScheme::Constraint(c) => c.solve_mode(),
        ParticleScheme::Projection(_) => panic!("the default coupling is the constraint"),
    };
    let m = build(with("").unwrap()).unwrap();
    assert_eq!(solve(&m), ConstraintSolve::Direct);
    let toml = m.config.to_toml();
    assert!(!toml.contains("constraint_solve") && !toml.contains("constraint_tolerance"));
    let m = build(with("constraint_solve = \"reused\"\nconstraint_tolerance = 1e-10\n").unwrap())
        .unwrap();
    assert_eq!(solve(&m), ConstraintSolve::Reused);
    let toml = m.config.to_toml();
    assert!(toml.contains("constraint_solve = \"reused\""), "{toml}");
    assert!(
        toml.contains("constraint_tolerance = 0.0000000001"),
        "{toml}"
    );
    for bad in ["0.0", "1e-13", "1e-3", "nan"] {
        let e = build(with(&format!("constraint_tolerance = {bad}\n")).unwrap())
            .err()
            .expect("refused");
        assert_eq!(e.key, "particle.0.constraint_tolerance", "{bad}");
    }
    let e = with("constraint_solve = \"iterative\"\n")
        .expect_err("refused")
        .to_string();
    assert!(e.contains("direct") && e.contains("reused"), "{e}");
}

//! The paper's cases (and a few validation flows) as built-in configs.

use crate::config::{
    CaseSection, CellConfig, Channel, Config, ConstraintSolve, Fluid, Frame, IbSection,
    InitialShape, KernelKind, LubricationModel, MembraneCoupling, Motion, OutputSection,
    ParticleConfig, ParticleCoupling, ShapeKind, Time, paper,
};

/// The paper's channel: 100 x `height_um` um, 64 points per 10 um, plasma.
fn paper_channel(name: &str, height_um: f64, end_ms: f64, output_every_ms: f64) -> Config {
    Config {
        case: CaseSection { name: name.into() },
        channel: Channel {
            length_um: paper::LENGTH_UM,
            height_um,
            cells_per_um: paper::CELLS_PER_UM,
        },
        fluid: Fluid {
            density_kg_m3: paper::DENSITY_KG_M3,
            viscosity_pa_s: paper::VISCOSITY_PA_S,
            reynolds: None,
            max_velocity_m_s: Some(paper::MAX_VELOCITY_M_S),
            pressure_gradient_pa_m: None,
            top_wall_velocity_m_s: 0.0,
            bottom_wall_velocity_m_s: 0.0,
            advection: true,
            frame: Frame::default(),
            frame_velocity_m_s: None,
            pressure_predictor: None,
        },
        time: Time {
            dt_ms: None,
            end_ms,
            output_every_ms,
            safety: 0.8,
            skip_stability_check: false,
            membrane_coupling: MembraneCoupling::default(),
        },
        ib: IbSection::default(),
        output: OutputSection::default(),
        cells: vec![],
        particles: vec![],
    }
}

/// A paper cell.
pub fn paper_cell(center_um: [f64; 2], angle_deg: f64, s: f64, kb: f64) -> CellConfig {
    CellConfig {
        center_um,
        angle_deg,
        swelling_ratio: s,
        bending_multiple: kb,
        nodes: paper::NODES,
        radius_um: paper::RADIUS_UM,
        k_l: paper::K_L,
        k_b: paper::K_B,
        k_s: paper::K_S,
        initial_shape: InitialShape::Rest,
    }
}

/// A paper particle: a cell's resting shape taken rigid.
pub fn paper_particle(
    center_um: [f64; 2],
    angle_deg: f64,
    s: f64,
    motion: Motion,
) -> ParticleConfig {
    ParticleConfig {
        shape: ShapeKind::CellRest,
        radius_um: None,
        semi_axes_um: None,
        swelling_ratio: Some(s),
        center_um,
        angle_deg,
        motion,
        coupling: ParticleCoupling::default(),
        kernel: KernelKind::Standard4,
        wall_repulsion_range_h: crate::config::WALL_RANGE_H_DEFAULT,
        wall_repulsion_stiffness_n_m: crate::config::WALL_STIFFNESS_DEFAULT,
        lubrication: LubricationModel::default(),
        lubrication_cutoff_h: crate::config::LUBRICATION_CUTOFF_H_DEFAULT,
        marker_spacing_h: crate::config::MARKER_SPACING_H_DEFAULT,
        constraint_step: Default::default(),
        constraint_solve: Default::default(),
        constraint_tolerance: crate::config::CONSTRAINT_TOLERANCE_DEFAULT,
    }
}

fn kb_name(kb: f64) -> String {
    if kb < 1.0 {
        format!("{kb}")
    } else {
        format!("{}", kb as u64)
    }
}

/// Every preset: name, one-line description, config.
pub fn all() -> Vec<(String, String, Config)> {
    let mut v = vec![];
    let mut c = paper_channel("channel-poiseuille", 10.0, 1.0, 0.1);
    c.fluid.max_velocity_m_s = None;
    c.fluid.reynolds = Some(0.4167);
    v.push((
        "channel-poiseuille".into(),
        "the paper's 100 x 10 um channel at Re = 0.4167, no body, from rest for 1 ms".into(),
        c,
    ));
    let mut c = paper_channel("couette", 10.0, 1.0, 0.1);
    c.fluid.max_velocity_m_s = None;
    c.fluid.pressure_gradient_pa_m = Some(0.0);
    c.fluid.top_wall_velocity_m_s = 0.075;
    v.push((
        "couette".into(),
        "simple shear: top wall at 0.075 m/s, no pressure gradient, 1 ms".into(),
        c,
    ));
    for s in [paper::SWELLING_BICONCAVE, paper::SWELLING_ELLIPTIC] {
        for kb in [0.1, 1.0, 10.0, 100.0] {
            let name = format!("rbc-center-s{s}-kb{}", kb_name(kb));
            let mut c = paper_channel(&name, paper::HEIGHT_UM, 30.0, 0.05);
            c.cells.push(paper_cell([5.0, 5.0], 45.0, s, kb));
            v.push((
                name,
                format!(
                    "RBC s* = {s}, {} k_b, 100 x 10 um, start (5, 5) um at 45 deg",
                    kb_name(kb)
                ),
                c,
            ));
        }
    }
    for s in [paper::SWELLING_BICONCAVE, paper::SWELLING_ELLIPTIC] {
        for kb in [0.1, 1.0, 10.0, 100.0] {
            let name = format!("rbc-offcenter-s{s}-kb{}", kb_name(kb));
            let mut c = paper_channel(&name, paper::HEIGHT_UM, 30.0, 0.05);
            c.cells.push(paper_cell([5.0, 3.0], 0.0, s, kb));
            v.push((
                name,
                format!(
                    "RBC s* = {s}, {} k_b, 100 x 10 um, start (5, 3) um at 0 deg",
                    kb_name(kb)
                ),
                c,
            ));
        }
    }
    for s in [paper::SWELLING_BICONCAVE, paper::SWELLING_ELLIPTIC] {
        let name = format!("rbc-wide-s{s}-kb100");
        let mut c = paper_channel(&name, 2.0 * paper::HEIGHT_UM, 30.0, 0.05);
        c.cells.push(paper_cell([5.0, 10.0], 45.0, s, 100.0));
        v.push((
            name,
            format!("RBC s* = {s}, 100 k_b, 100 x 20 um, start (5, 10) um at 45 deg"),
            c,
        ));
    }
    for (shape, s) in [
        ("biconcave", paper::SWELLING_BICONCAVE),
        ("elliptic", paper::SWELLING_ELLIPTIC),
    ] {
        let cases: [(&str, f64, [f64; 2], Motion, &str); 4] = [
            (
                "center",
                paper::HEIGHT_UM,
                [5.0, 5.0],
                Motion::Free,
                "centreline (5, 5) um",
            ),
            (
                "wide",
                20.0,
                [5.0, 10.0],
                Motion::Free,
                "20 um channel, (5, 10) um",
            ),
            (
                "offcenter",
                10.0,
                [5.0, 3.5],
                Motion::Free,
                "off the centreline (5, 3.5) um (the paper gives no point)",
            ),
            (
                "constrained",
                10.0,
                [5.0, 5.0],
                Motion::Horizontal,
                "centreline, x-translation and rotation only",
            ),
        ];
        for (kind, height, center, motion, what) in cases {
            let name = format!("particle-{kind}-{shape}");
            let mut c = paper_channel(&name, height, 1500.0, 0.5);
            let mut p = paper_particle(center, 45.0, s, motion);
            if motion == Motion::Horizontal {
                // Held on the grid, a factorisation of the markers' mobility
                // serves hundreds of steps: 6 in 720 (biconcave) and 3
                // (elliptic), 14.3 -> 9.4 and 18.1 -> 8.7 wall s per
                // simulated ms, the histories the same to the printed
                // digits (README, "Exact rigid constraint", cost).
                p.constraint_solve = ConstraintSolve::Reused;
            }
            // The constraint's time error is 4x smaller with the body held
            // on the grid (docs/issue10.md, session 7).
            c.fluid.frame = Frame::Particle;
            c.particles.push(p);
            v.push((
                name,
                format!("rigid {shape} particle (s* = {s}), {what}, 45 deg, 1500 ms"),
                c,
            ));
        }
    }
    v
}

/// The preset called `name`.
pub fn get(name: &str) -> Option<Config> {
    all().into_iter().find(|p| p.0 == name).map(|p| p.2)
}

/// The names of all presets, in the order of [`all`].
pub fn names() -> Vec<String> {
    all().into_iter().map(|p| p.0).collect()
}

/// The embedded default of `rbcflow run`: the paper's headline cell
/// (`rbc-center-s0.481-kb100`) for its first 10 ms (the default coupling
/// and frame: trapezoidal, co-moving).
pub fn default_config() -> Config {
    let mut c = get("rbc-center-s0.481-kb100").expect("preset exists");
    c.case.name = "default".into();
    c.time.end_ms = 10.0;
    c.time.output_every_ms = 0.1;
    c
}

//! The bodies of a config: cells and particles, their checks (walls,
//! overlaps, key names).

use super::bounds::*;
use crate::config::{
    CONSTRAINT_TOLERANCE_LIMITS, CellConfig, ConfigError, InitialShape, KernelKind,
    LUBRICATION_CUTOFF_H_LIMITS, LubricationModel, MARKER_SPACING_H_LIMITS, ParticleConfig,
    ShapeKind, WALL_RANGE_H_LIMITS, WALL_STIFFNESS_LIMITS, config_error, finite, in_range, paper,
    positive,
};
use crate::grid::Grid;
use crate::ib::min_wall_distance;
use crate::membrane::cell::Cell;
use crate::membrane::{MembraneParams, rest_shape};
use crate::rigid::{Lubrication, Particle, Shape, WallRepulsion};

/// Bodies may not overlap: no outline point of one inside another (x periodic).
pub(super) fn check_overlaps(
    grid: &Grid,
    cells: &[Cell],
    particles: &[Particle],
) -> Result<(), ConfigError> {
    let outlines: Vec<(String, Vec<[f64; 2]>)> = cells
        .iter()
        .enumerate()
        .map(|(i, c)| (format!("cell.{i}.center_um"), c.nodes.clone()))
        .chain(
            particles
                .iter()
                .enumerate()
                .map(|(i, p)| (format!("particle.{i}.center_um"), p.outline_unwrapped())),
        )
        .collect();
    let lx = grid.lx();
    for (a, (ka, pa)) in outlines.iter().enumerate() {
        for (kb, pb) in &outlines[a + 1..] {
            let hit = [-lx, 0.0, lx].iter().any(|&sx| {
                pa.iter().any(|q| inside(pb, [q[0] + sx, q[1]]))
                    || pb.iter().any(|q| inside(pa, [q[0] - sx, q[1]]))
            });
            if hit {
                return Err(config_error(
                    kb.clone(),
                    format!("the body overlaps the one of `{ka}`: move one of them"),
                ));
            }
        }
    }
    Ok(())
}

/// Whether `p` is inside the closed polygon `poly` (crossing number).
fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut c = false;
    for (k, a) in poly.iter().enumerate() {
        let b = poly[(k + 1) % poly.len()];
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                c = !c;
            }
        }
    }
    c
}

/// Membrane constants of a `[[cell]]` table, with errors naming its keys.
pub fn cell_params(i: usize, c: &CellConfig) -> Result<MembraneParams, ConfigError> {
    let key = |k: &str| format!("cell.{i}.{k}");
    in_range(&key("swelling_ratio"), c.swelling_ratio, 0.05, 1.0)?;
    positive(&key("radius_um"), c.radius_um)?;
    in_range(&key("radius_um"), c.radius_um, 1e-3, 1e3)?;
    // Energies per unit depth (J/m); the paper's are 5e-8, 5e-10 and 1e-5:
    // the ranges leave 6+ decades each way and keep the forces finite.
    in_range(&key("k_l"), c.k_l, 1e-15, 1.0)?;
    in_range(&key("k_s"), c.k_s, 1e-15, 1.0)?;
    in_range(&key("k_b"), c.k_b, 0.0, 1.0)?;
    in_range(&key("bending_multiple"), c.bending_multiple, 0.0, 1e6)?;
    if !(8..=MAX_NODES).contains(&c.nodes) {
        return Err(config_error(
            key("nodes"),
            format!("= {}: allowed range [8, {MAX_NODES}]", c.nodes),
        ));
    }
    MembraneParams::new(
        c.radius_um * 1e-6,
        c.nodes,
        c.swelling_ratio,
        c.k_l,
        c.k_b * c.bending_multiple,
        c.k_s,
    )
    .map_err(|e| config_error(format!("cell.{i}"), e.to_string()))
}

pub fn build_cell(
    i: usize,
    c: &CellConfig,
    grid: &Grid,
    kernel: KernelKind,
) -> Result<Cell, ConfigError> {
    let key = |k: &str| format!("cell.{i}.{k}");
    let params = cell_params(i, c)?;
    finite(&key("angle_deg"), c.angle_deg)?;
    let shape = match c.initial_shape {
        InitialShape::Rest => {
            rest_shape(&params)
                .map_err(|e| config_error(key("swelling_ratio"), format!("no resting shape: {e}")))?
                .nodes
        }
        InitialShape::Circle => (0..c.nodes)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / c.nodes as f64;
                [params.r0 * t.cos(), params.r0 * t.sin()]
            })
            .collect(),
    };
    let center = [c.center_um[0] * 1e-6, c.center_um[1] * 1e-6];
    if !(center[0].is_finite() && center[1].is_finite()) {
        return Err(config_error(key("center_um"), "must be finite"));
    }
    let cell = Cell::new(
        format!("cell{i}"),
        params,
        kernel,
        &shape,
        center,
        c.angle_deg.to_radians(),
    )
    .map_err(|e| config_error(format!("cell.{i}"), e.to_string()))?;
    let gap = min_wall_distance(grid, &cell.nodes);
    let need = 2.0 * grid.h;
    if gap < need {
        return Err(config_error(
            key("center_um"),
            format!(
                "= [{}, {}]: the cell comes {:.3} um from a wall, but the delta kernel needs {:.3} um (2h); \
                 its y must keep the outline within [{:.3}, {:.3}] um",
                c.center_um[0],
                c.center_um[1],
                gap * 1e6,
                need * 1e6,
                need * 1e6,
                (grid.ly() - need) * 1e6
            ),
        ));
    }
    Ok(cell)
}

/// The rigid shape of a `[[particle]]` table.
pub fn particle_shape(i: usize, p: &ParticleConfig) -> Result<Shape, ConfigError> {
    let key = |k: &str| format!("particle.{i}.{k}");
    let bad = |k: &str, e: crate::rigid::RigidError| config_error(key(k), e.to_string());
    let unused = |k: &str, set: bool, for_shape: &str| {
        if set {
            Err(config_error(
                key(k),
                format!(
                    "is not used by shape = {:?}; it belongs to shape = \"{for_shape}\" (remove it)",
                    p.shape
                ),
            ))
        } else {
            Ok(())
        }
    };
    if p.shape != ShapeKind::Disk {
        unused("radius_um", p.radius_um.is_some(), "disk")?;
    }
    if p.shape != ShapeKind::Ellipse {
        unused("semi_axes_um", p.semi_axes_um.is_some(), "ellipse")?;
    }
    if p.shape != ShapeKind::CellRest {
        unused("swelling_ratio", p.swelling_ratio.is_some(), "cell-rest")?;
    }
    match p.shape {
        ShapeKind::Disk => {
            let r = p.radius_um.ok_or_else(|| {
                config_error(key("radius_um"), "is required for shape = \"disk\"")
            })?;
            Shape::disk(r * 1e-6).map_err(|e| bad("radius_um", e))
        }
        ShapeKind::Ellipse => {
            let [a, b] = p.semi_axes_um.ok_or_else(|| {
                config_error(
                    key("semi_axes_um"),
                    "is required for shape = \"ellipse\" ([a, b] in um)",
                )
            })?;
            Shape::ellipse(a * 1e-6, b * 1e-6).map_err(|e| bad("semi_axes_um", e))
        }
        ShapeKind::CellRest => {
            let s = p.swelling_ratio.ok_or_else(|| {
                config_error(
                    key("swelling_ratio"),
                    "is required for shape = \"cell-rest\" (0.481: biconcave, 0.9: elliptic)",
                )
            })?;
            in_range(&key("swelling_ratio"), s, 0.05, 1.0)?;
            let params = MembraneParams::paper(paper::NODES, s, 1.0)
                .map_err(|e| config_error(key("swelling_ratio"), e.to_string()))?;
            let rest = rest_shape(&params).map_err(|e| {
                config_error(key("swelling_ratio"), format!("no resting shape: {e}"))
            })?;
            Shape::polygon(rest.nodes).map_err(|e| bad("swelling_ratio", e))
        }
    }
}

/// The particle of `[[particle]]` number `i` on `grid`, in a fluid of
/// viscosity `viscosity` (Pa s, for the lubrication correction).
pub fn build_particle(
    i: usize,
    p: &ParticleConfig,
    grid: &Grid,
    viscosity: f64,
) -> Result<Particle, ConfigError> {
    let key = |k: &str| format!("particle.{i}.{k}");
    let shape = particle_shape(i, p)?;
    finite(&key("angle_deg"), p.angle_deg)?;
    let [lo, hi] = WALL_RANGE_H_LIMITS;
    in_range(
        &key("wall_repulsion_range_h"),
        p.wall_repulsion_range_h,
        lo,
        hi,
    )?;
    let center = [p.center_um[0] * 1e-6, p.center_um[1] * 1e-6];
    let [lo, hi] = WALL_STIFFNESS_LIMITS;
    let stiffness = p.wall_repulsion_stiffness_n_m;
    in_range(&key("wall_repulsion_stiffness_n_m"), stiffness, lo, hi)?;
    let [lo, hi] = LUBRICATION_CUTOFF_H_LIMITS;
    in_range(&key("lubrication_cutoff_h"), p.lubrication_cutoff_h, lo, hi)?;
    let [lo, hi] = MARKER_SPACING_H_LIMITS;
    in_range(&key("marker_spacing_h"), p.marker_spacing_h, lo, hi)?;
    let [lo, hi] = CONSTRAINT_TOLERANCE_LIMITS;
    in_range(&key("constraint_tolerance"), p.constraint_tolerance, lo, hi)?;
    let lubrication = match p.lubrication {
        LubricationModel::Off => None,
        LubricationModel::Squeeze => Some(
            Lubrication::new(viscosity, p.lubrication_cutoff_h * grid.h)
                .map_err(|e| config_error("fluid.viscosity_pa_s", e.to_string()))?,
        ),
    };
    let repulsion = WallRepulsion::with_range_h(grid, p.wall_repulsion_range_h, stiffness);
    Particle::with_wall_repulsion(
        shape,
        center,
        p.angle_deg.to_radians(),
        p.motion,
        grid,
        repulsion,
    )
    .map(|q| q.with_lubrication(lubrication))
    .map_err(|e| config_error(key("center_um"), e.to_string()))
}

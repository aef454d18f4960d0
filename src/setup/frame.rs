//! The co-moving frame: its speed, chosen once from the bodies' start (the
//! particle-following frame starts there and is boosted every step by the
//! simulation, [`crate::fluid::FluidSolver::boost`]).
//!
//! The flow is solved in a frame moving at a constant `U` along x (walls at
//! `u_wall - U`, fluid starting at `-U`); positions and velocities are
//! written in the lab frame (`x_lab = x + U t`, `u_lab = u + U`). `U` is the
//! mean over the bodies of the undisturbed flow averaged across each body's
//! initial height span, so that the bodies stay nearly still on the grid.

use crate::config::{Config, ConfigError, Frame, config_error};

/// Mean of the undisturbed lab flow
/// `u(y) = u_b + (u_t - u_b) y / H + 4 u_max y (H - y) / H^2` (m/s)
/// over `y` in `[y0, y1]` (m), for a channel of height `H` (m), Poiseuille
/// centreline speed `u_max` and wall speeds `u_b`, `u_t` (m/s); the point
/// value where `y1 - y0` vanishes.
pub fn mean_undisturbed_speed(y0: f64, y1: f64, height: f64, u_max: f64, walls: [f64; 2]) -> f64 {
    let [ub, ut] = walls;
    let at =
        |y: f64| ub + (ut - ub) * y / height + 4.0 * u_max * y * (height - y) / (height * height);
    let w = y1 - y0;
    if w.abs() <= 1e-12 * height {
        return at(0.5 * (y0 + y1));
    }
    // Antiderivative of u: u_b y + (u_t - u_b) y^2 / (2H) + 4 u_max (H y^2 / 2 - y^3 / 3) / H^2.
    let prim = |y: f64| {
        ub * y
            + (ut - ub) * y * y / (2.0 * height)
            + 4.0 * u_max * (height * y * y / 2.0 - y * y * y / 3.0) / (height * height)
    };
    (prim(y1) - prim(y0)) / w
}

/// The frame speed `U` (m/s) for `config`, given each body's initial height
/// span `[y_min, y_max]` (m): 0 in the lab frame or without bodies;
/// `fluid.frame_velocity_m_s` where given; else the mean over the bodies of
/// [`mean_undisturbed_speed`] over their spans.
pub fn frame_velocity(
    config: &Config,
    height: f64,
    u_max: f64,
    spans: &[[f64; 2]],
) -> Result<f64, ConfigError> {
    let f = &config.fluid;
    if f.frame == Frame::Particle && (config.particles.len() != 1 || !config.cells.is_empty()) {
        return Err(config_error(
            "fluid.frame",
            format!(
                "= \"particle\" follows one particle: it needs exactly one [[particle]] and no \
                 [[cell]] (here {} particles, {} cells); use \"comoving\" or \"lab\"",
                config.particles.len(),
                config.cells.len()
            ),
        ));
    }
    match (f.frame, f.frame_velocity_m_s) {
        (Frame::Lab, Some(_)) => Err(config_error(
            "fluid.frame_velocity_m_s",
            "is not used with fluid.frame = \"lab\": leave it out or set fluid.frame = \
             \"comoving\" or \"particle\"",
        )),
        (Frame::Lab, None) => Ok(0.0),
        (Frame::Comoving | Frame::Particle, Some(u)) => {
            if !u.is_finite() || u.abs() > super::bounds::MAX_VELOCITY_M_S {
                return Err(config_error(
                    "fluid.frame_velocity_m_s",
                    format!(
                        "= {u}: allowed range [-{0}, {0}] m/s",
                        super::bounds::MAX_VELOCITY_M_S
                    ),
                ));
            }
            Ok(u)
        }
        (Frame::Comoving | Frame::Particle, None) => {
            if spans.is_empty() {
                return Ok(0.0);
            }
            let walls = [f.bottom_wall_velocity_m_s, f.top_wall_velocity_m_s];
            let sum: f64 = spans
                .iter()
                .map(|s| mean_undisturbed_speed(s[0], s[1], height, u_max, walls))
                .sum();
            Ok(sum / spans.len() as f64)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_speed_matches_quadrature_and_limits() {
        let (h, um, walls) = (10e-6, 0.075, [0.01, -0.02]);
        let (y0, y1) = (2.2e-6, 7.8e-6);
        let n = 20000;
        let q: f64 = (0..n)
            .map(|i| {
                let y = y0 + (i as f64 + 0.5) * (y1 - y0) / n as f64;
                walls[0] + (walls[1] - walls[0]) * y / h + 4.0 * um * y * (h - y) / (h * h)
            })
            .sum::<f64>()
            / n as f64;
        let m = mean_undisturbed_speed(y0, y1, h, um, walls);
        // Midpoint rule error ~ (dy)^2 u''/24 ~ 1e-13 here.
        eprintln!("mean speed vs quadrature {:e}", (m - q).abs());
        assert!((m - q).abs() < 1e-10, "{m} vs {q}");
        // A point span gives the point value; the whole channel the mean 2/3 u_max + wall mean.
        let c = mean_undisturbed_speed(5e-6, 5e-6, h, um, [0.0, 0.0]);
        let all = mean_undisturbed_speed(0.0, h, h, um, [0.0, 0.0]);
        let (ec, ea) = ((c - um).abs(), (all - 2.0 / 3.0 * um).abs());
        eprintln!("point span {ec:e} m/s, whole channel {ea:e} m/s");
        assert!(ec < 1e-15 && ea < 1e-15, "{ec:e} {ea:e}");
    }
}

//! The derived numbers of a config: grid, drive, advective limit.

use super::bounds::*;
use crate::config::{
    Config, ConfigError, config_error, finite, in_range, ms_to_s, positive, s_to_ms, whole_cells,
};
use crate::fluid::{body_force_for_u_max, poiseuille_u_max};

/// Derived numbers of a validated config (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct Derived {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell side (m).
    pub h: f64,
    /// Channel height (m).
    pub height: f64,
    /// Driving body force (N/m^3).
    pub body_force: f64,
    /// Poiseuille centreline velocity of the drive alone (m/s).
    pub u_max: f64,
    /// Nominal Reynolds number rho U_mean H / mu of the drive.
    pub reynolds: f64,
    /// Wall shear rate of the Poiseuille flow, 4 u_max / H (1/s).
    pub wall_shear_rate: f64,
    /// Velocity scale for the advective limit (m/s).
    pub velocity_scale: f64,
    /// Advective limit on dt, h / velocity_scale (s); infinite at rest.
    pub dt_advective: f64,
}

/// Check every value of the channel, fluid, time and output sections; return
/// the derived numbers. Does not choose dt.
pub fn derive(config: &Config) -> Result<Derived, ConfigError> {
    check_case_name(&config.case.name)?;
    let c = &config.channel;
    positive("channel.length_um", c.length_um)?;
    positive("channel.height_um", c.height_um)?;
    positive("channel.cells_per_um", c.cells_per_um)?;
    let nx = whole_cells("channel.length_um", c.length_um * c.cells_per_um)?;
    let ny = whole_cells("channel.height_um", c.height_um * c.cells_per_um)?;
    if !nx.is_multiple_of(2) {
        return Err(config_error(
            "channel.length_um",
            format!("gives {nx} cells along x; the FFT layout needs an even number"),
        ));
    }
    if nx < 8 || ny < 8 {
        return Err(config_error(
            "channel.cells_per_um",
            format!("gives a {nx} x {ny} grid; at least 8 cells each way are needed"),
        ));
    }
    let bytes = fluid_bytes(nx, ny);
    if nx > MAX_CELLS_ALONG || ny > MAX_CELLS_ALONG || bytes > MAX_BYTES {
        return Err(config_error(
            "channel.cells_per_um",
            format!(
                "gives a {nx} x {ny} grid, about {:.1} GiB for the fluid alone; allowed: at most \
                 {MAX_CELLS_ALONG} cells each way and {:.0} GiB (a smaller channel or a coarser grid)",
                bytes / GIB,
                MAX_BYTES / GIB
            ),
        ));
    }
    let h = 1e-6 / c.cells_per_um;
    let height = c.height_um * 1e-6;
    let f = &config.fluid;
    // Water is 1000 kg/m^3 and 1e-3 Pa s; the ranges leave decades each way
    // and keep rho/dt and mu/h^2 finite.
    in_range("fluid.density_kg_m3", f.density_kg_m3, 1e-3, 1e5)?;
    in_range("fluid.viscosity_pa_s", f.viscosity_pa_s, 1e-7, 1e3)?;
    finite("fluid.top_wall_velocity_m_s", f.top_wall_velocity_m_s)?;
    finite("fluid.bottom_wall_velocity_m_s", f.bottom_wall_velocity_m_s)?;
    let drives = [
        ("fluid.reynolds", f.reynolds),
        ("fluid.max_velocity_m_s", f.max_velocity_m_s),
        ("fluid.pressure_gradient_pa_m", f.pressure_gradient_pa_m),
    ];
    let set: Vec<&str> = drives
        .iter()
        .filter(|d| d.1.is_some())
        .map(|d| d.0)
        .collect();
    if set.len() != 1 {
        let what = if set.is_empty() {
            "no drive is given".to_string()
        } else {
            format!("conflicting drives {}", set.join(", "))
        };
        return Err(config_error(
            "fluid",
            format!(
                "{what}: give exactly one of `fluid.reynolds`, `fluid.max_velocity_m_s`, \
                 `fluid.pressure_gradient_pa_m` (0 for a flow driven by the walls alone)"
            ),
        ));
    }
    let (mu, rho) = (f.viscosity_pa_s, f.density_kg_m3);
    let body_force = if let Some(re) = f.reynolds {
        finite("fluid.reynolds", re)?;
        // Poiseuille: the mean velocity is f H^2 / (12 mu).
        let u_mean = re * mu / (rho * height);
        12.0 * mu * u_mean / (height * height)
    } else if let Some(um) = f.max_velocity_m_s {
        finite("fluid.max_velocity_m_s", um)?;
        body_force_for_u_max(um, height, mu)
    } else {
        let g = f.pressure_gradient_pa_m.unwrap_or(0.0);
        finite("fluid.pressure_gradient_pa_m", g)?;
        g
    };
    let u_max = poiseuille_u_max(body_force, height, mu);
    let reynolds = rho * (u_max / 1.5) * height / mu;
    let velocity_scale = u_max
        .abs()
        .max(f.top_wall_velocity_m_s.abs())
        .max(f.bottom_wall_velocity_m_s.abs());
    if velocity_scale.is_nan() || velocity_scale > MAX_VELOCITY_M_S {
        let key = set.first().copied().unwrap_or("fluid");
        let key = if u_max.abs() <= MAX_VELOCITY_M_S {
            if f.top_wall_velocity_m_s.abs() > MAX_VELOCITY_M_S {
                "fluid.top_wall_velocity_m_s"
            } else {
                "fluid.bottom_wall_velocity_m_s"
            }
        } else {
            key
        };
        return Err(config_error(
            key,
            format!(
                "gives a velocity scale of {velocity_scale:.4e} m/s; allowed at most \
                 {MAX_VELOCITY_M_S} m/s (the paper's flow: 0.075 m/s)"
            ),
        ));
    }
    let dt_advective = if velocity_scale > 0.0 {
        h / velocity_scale
    } else {
        f64::INFINITY
    };
    let t = &config.time;
    positive("time.end_ms", t.end_ms)?;
    positive("time.output_every_ms", t.output_every_ms)?;
    if !(t.safety > 0.0 && t.safety <= 1.0) {
        return Err(config_error(
            "time.safety",
            format!("= {}: allowed range (0, 1]", t.safety),
        ));
    }
    if let Some(dt) = t.dt_ms {
        positive("time.dt_ms", dt)?;
        if ms_to_s(dt) > dt_advective {
            return Err(config_error(
                "time.dt_ms",
                format!(
                    "= {dt} ms is beyond the explicit advection limit h / u_max = {:.4e} ms \
                     (u_max = {velocity_scale:.4} m/s, h = {:.4e} um); allowed range (0, {:.4e}] \
                     (or leave it out to have it chosen)",
                    s_to_ms(dt_advective),
                    h * 1e6,
                    s_to_ms(dt_advective)
                ),
            ));
        }
        if dt > t.end_ms {
            return Err(config_error(
                "time.dt_ms",
                format!("= {dt} ms exceeds time.end_ms = {} ms", t.end_ms),
            ));
        }
    }
    if let Some(s) = config.output.checkpoint_every_ms {
        positive("output.checkpoint_every_ms", s)?;
    }
    if let Some(s) = config.output.shapes_every_ms {
        positive("output.shapes_every_ms", s)?;
    }
    if let Some(f) = config.output.fields_every_ms
        && !(f.is_finite() && f > 0.0 && f <= t.end_ms)
    {
        return Err(config_error(
            "output.fields_every_ms",
            format!("= {f}: allowed range (0, time.end_ms = {}]", t.end_ms),
        ));
    }
    Ok(Derived {
        nx,
        ny,
        h,
        height,
        body_force,
        u_max,
        reynolds,
        wall_shear_rate: 4.0 * u_max / height,
        velocity_scale,
        dt_advective,
    })
}

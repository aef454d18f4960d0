//! Health checks of a running simulation: a folded membrane, a non-finite
//! or runaway velocity, and where the runaway is.

use super::Simulation;
use crate::config::s_to_ms;
use crate::membrane::geometry;

impl Simulation {
    /// A short reason if the state is no longer sound, else `None`.
    pub fn health(&self) -> Option<String> {
        for c in &self.cells {
            let a = geometry::area(&c.nodes);
            if !a.is_finite() || a <= 0.0 {
                return Some(format!(
                    "{}: the membrane folded or blew up (area {a:e}) at t = {:.6} ms",
                    c.name,
                    s_to_ms(self.time)
                ));
            }
        }
        if !self.state.u.all_finite() || !self.state.v.all_finite() {
            return Some(format!(
                "non-finite velocity at t = {:.6} ms",
                s_to_ms(self.time)
            ));
        }
        let vmax = self.state.u.max_abs().max(self.state.v.max_abs());
        let scale = self.velocity_scale();
        if vmax > 100.0 * scale {
            return Some(format!(
                "velocity {vmax:.3e} m/s exceeds 100 x the flow scale {scale:.3e} m/s at t = {:.6} ms{}",
                s_to_ms(self.time),
                self.nearest_body_to_peak()
            ));
        }
        None
    }

    /// Where the largest |u| is and which body is nearest to it, for the
    /// divergence message: the distance to the nearest membrane node or
    /// particle centre.
    fn nearest_body_to_peak(&self) -> String {
        let (mut best, mut at) = (-1.0, [0.0; 2]);
        let h = self.grid.h;
        for (f, off) in [(&self.state.u, [0.0, 0.5]), (&self.state.v, [0.5, 0.0])] {
            for j in 0..f.rows {
                for (i, x) in f.row(j).iter().enumerate() {
                    if x.abs() > best || x.is_nan() {
                        best = if x.is_nan() { f64::INFINITY } else { x.abs() };
                        at = [(i as f64 + off[0]) * h, (j as f64 + off[1]) * h];
                    }
                }
            }
        }
        let lx = self.grid.lx();
        let dist = |c: [f64; 2]| {
            let dx = (c[0] - at[0]).rem_euclid(lx);
            let dx = dx.min(lx - dx);
            (dx * dx + (c[1] - at[1]).powi(2)).sqrt()
        };
        let bodies = self
            .cells
            .iter()
            .map(|c| {
                let d = c
                    .nodes
                    .iter()
                    .map(|&n| dist(n))
                    .fold(f64::INFINITY, f64::min);
                (c.name.clone(), d)
            })
            .chain(
                self.particles
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (format!("particle{i}"), dist(p.center))),
            );
        let near = bodies.min_by(|a, b| a.1.total_cmp(&b.1));
        match near {
            Some((name, d)) => format!(
                "; largest at ({:.2}, {:.2}) um (frame), {:.2} um from {name}",
                at[0] * 1e6,
                at[1] * 1e6,
                d * 1e6
            ),
            None => String::new(),
        }
    }

    /// The velocity scale a healthy run stays within 100 x of (m/s): the
    /// flow's (drive and walls), or, where larger, the membranes' elastic
    /// scale `(k_l + k_b + k_s) / mu` (force per length over viscosity), so
    /// that a cell relaxing in fluid at rest is not taken for a blow-up.
    pub fn velocity_scale(&self) -> f64 {
        let mu = self.config.fluid.viscosity_pa_s;
        let elastic = self
            .cells
            .iter()
            .map(|c| (c.params.k_l + c.params.k_b + c.params.k_s) / mu)
            .fold(0.0, f64::max);
        self.derived.velocity_scale.max(elastic).max(1e-12)
    }
}

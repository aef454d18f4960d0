//! The ParaView field outputs of a run (`output.fields_every_ms`,
//! [`crate::io::vtk`]): their budget, schedule and sampling.

use super::*;
/// The ParaView field outputs (`output.fields_every_ms`, [`crate::io::vtk`]).
impl Simulation {
    /// The field output times of a run (`output.fields_every_ms`): t = 0
    /// and every interval, at most one per step ([`Simulation::fields_due`];
    /// none at an end between two field times).
    fn field_output_count(&self) -> u64 {
        let Some(every) = self.config.output.fields_every_ms else {
            return 0;
        };
        let end = self.config.time.end_ms;
        let steps = total_steps(end, self.dt()) as f64;
        let k = (end / every * (1.0 + 1e-9)).floor();
        (k + 1.0).min(steps + 1.0) as u64
    }

    /// The number of field outputs, the estimated bytes of one, and of all
    /// (with the collection).
    fn field_estimate(&self) -> (u64, f64, f64) {
        let bodies: Vec<(usize, bool)> = self
            .cells
            .iter()
            .map(|c| (c.nodes.len(), true))
            .chain(
                self.particles
                    .iter()
                    .map(|p| (p.outline_unwrapped().len(), false)),
            )
            .collect();
        let n = self.field_output_count();
        let each = estimate_output_bytes(self.grid.nx, self.grid.ny, &bodies);
        // The collection: about 90 bytes per dataset, at its largest.
        let total = n as f64 * (each + 90.0 * (1 + bodies.len()) as f64);
        (n, each, total)
    }

    /// One line for the run log on the field outputs, if any.
    pub fn describe_fields(&self) -> Option<String> {
        let every = self.config.output.fields_every_ms?;
        let (n, each, total) = self.field_estimate();
        Some(format!(
            "ParaView fields every {every} ms: {n} outputs of about {:.3} MB, {:.3} GB in all \
             (fields/, fields.pvd)",
            each / 1e6,
            total / 1e9
        ))
    }

    /// Refuse a field output cadence whose files would be too many or too
    /// large in all ([`MAX_FIELD_OUTPUTS`], [`MAX_FIELD_BYTES`]), with the
    /// estimate in the message.
    pub(super) fn check_field_budget(&self) -> Result<(), SimError> {
        let Some(every) = self.config.output.fields_every_ms else {
            return Ok(());
        };
        let (n, each, total) = self.field_estimate();
        if n > MAX_FIELD_OUTPUTS || total > MAX_FIELD_BYTES {
            return Err(crate::config::config_error(
                "output.fields_every_ms",
                format!(
                    "= {every} ms gives {n} field outputs of about {:.3} MB each, {:.3} GB in all; \
                     at most {MAX_FIELD_OUTPUTS} outputs and {:.0} GB: a larger \
                     output.fields_every_ms or a shorter time.end_ms",
                    each / 1e6,
                    total / 1e9,
                    MAX_FIELD_BYTES / 1e9
                ),
            )
            .into());
        }
        Ok(())
    }

    /// What separates the written (lab) frame from the solver's frame: for
    /// a frame moving at `U`, `x_m = U * time`, `u_m_s = U` (zero in the lab frame).
    pub fn frame_offset(&self) -> FrameOffset {
        FrameOffset {
            x_m: self.frame_shift(),
            u_m_s: self.frame_velocity,
        }
    }

    /// Whether a field output is due now: at t = 0 and every
    /// `output.fields_every_ms` (not at an end between two field times, so
    /// that a run extended by `--resume` writes what a longer run writes).
    pub(super) fn fields_due(&self, tol: f64) -> bool {
        self.field_schedule
            .is_some_and(|f| self.time + tol >= f.next_s)
    }

    /// Write the ParaView field files of the current time ([`crate::io::vtk`])
    /// and move the schedule on. The pressure is the solver's `p^{n-1/2}`
    /// with zero mean, without the driving gradient.
    pub fn write_fields(&mut self, rec: &mut Recorder) -> Result<(), IoError> {
        let Some(mut sched) = self.field_schedule else {
            return Ok(());
        };
        let every = ms_to_s(self.config.output.fields_every_ms.unwrap_or(f64::INFINITY));
        let (u, v) = (&self.state.u, &self.state.v);
        let velocity = cell_centre_velocity(&self.grid, u, v);
        let params = self.solver.params();
        let walls = [params.wall_bottom, params.wall_top];
        let drive_pa_m = params.body_force_x;
        let vorticity = vorticity_centres(&self.grid, u, v, walls);
        let pressure = zero_mean_cells(&self.solver.pressure(&self.state));
        let flow = FlowField {
            nx: self.grid.nx,
            ny: self.grid.ny,
            h: self.grid.h,
            velocity: &velocity,
            pressure: &pressure,
            vorticity: &vorticity,
            drive_pa_m,
        };
        // Membrane forces at the written positions (the cells keep those of
        // the last step's start).
        let forces: Vec<Vec<[f64; 2]>> = self
            .cells
            .iter()
            .map(|c| {
                let mut f = vec![[0.0; 2]; c.nodes.len()];
                if crate::membrane::forces(&c.params, &c.nodes, &mut f).is_err() {
                    f.fill([f64::NAN; 2]);
                }
                f
            })
            .collect();
        let outlines: Vec<(String, Vec<[f64; 2]>)> = self
            .particles
            .iter()
            .enumerate()
            .map(|(i, p)| (format!("particle{i}"), particle_outline(p)))
            .collect();
        let bodies: Vec<BodyOutline> = self
            .cells
            .iter()
            .zip(&forces)
            .map(|(c, f)| BodyOutline {
                name: &c.name,
                points: &c.nodes,
                // Node 0 is the marked node (`Cell::nodes`).
                membrane: Some((0, f)),
            })
            .chain(outlines.iter().map(|(name, pts)| BodyOutline {
                name,
                points: pts,
                membrane: None,
            }))
            .collect();
        let offset = self.frame_offset();
        rec.fields()?
            .write(sched.written, s_to_ms(self.time), offset, &flow, &bodies)?;
        sched.written += 1;
        let tol = 1e-9 * self.dt();
        while sched.next_s <= self.time + tol {
            sched.next_s += every;
        }
        self.field_schedule = Some(sched);
        Ok(())
    }
}

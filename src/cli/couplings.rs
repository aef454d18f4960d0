//! `rbcflow bench --couplings-ms`: the headline cell with each membrane
//! coupling, timed in one process against a bare fluid step; `--particle-ms`:
//! the centreline elliptic particle with both particle couplings.

use super::{CliError, thread_pool};
use crate::config::{Config, ConstraintSolve, Frame, MembraneCoupling, ParticleCoupling};
use crate::fluid::FluidSolver;
use crate::presets;
use crate::simulation::Simulation;
use anyhow::Result;
use std::time::Instant;

/// Wall seconds per simulated ms of the headline cell with each membrane
/// coupling (explicit, semi-implicit, trapezoidal), and each step against a
/// bare fluid step of the same grid and dt timed right before it.
pub(super) fn bench_couplings(ms: f64, threads: usize, json: bool) -> Result<i32> {
    if !(ms > 0.0 && ms.is_finite()) {
        return Err(CliError::Input("--couplings-ms must be positive".into()).into());
    }
    let pool = thread_pool(Some(threads))?;
    let mut rows = vec![];
    for (name, kind) in [
        ("explicit", MembraneCoupling::Explicit),
        ("semi-implicit", MembraneCoupling::SemiImplicit),
        ("trapezoidal", MembraneCoupling::Trapezoidal),
    ] {
        let mut cfg = presets::get("rbc-center-s0.481-kb100").expect("preset exists");
        cfg.time.membrane_coupling = kind;
        rows.push(pool.install(|| time_run(name, cfg, ms))?);
    }
    let base = rows[0].per_ms;
    if json {
        let v: Vec<_> = rows
            .iter()
            .map(|r| {
                let mut o = r.json("speedup_vs_explicit", base);
                o["coupling_summary"] = serde_json::json!(r.newton);
                o
            })
            .collect();
        outln!(
            "{}",
            serde_json::json!({
                "case": "rbc-center-s0.481-kb100", "simulated_ms": ms, "threads": threads,
                "couplings": v,
            })
        );
    } else {
        for r in &rows {
            let newton = r.newton.as_ref().map_or(String::new(), |n| {
                format!(
                    "; Newton {:.2} mean, {} max per step",
                    n.newton_iterations_mean, n.newton_iterations_max
                )
            });
            outln!("{}{newton}", r.line(14, base, "explicit"));
        }
    }
    Ok(0)
}

/// One timed run: wall seconds per simulated ms over `ms` simulated ms, ms
/// per step, against the bare fluid step of the same grid and dt (no body,
/// median of 5 x 40 steps, timed right before it).
struct Row {
    name: &'static str,
    dt: f64,
    per_ms: f64,
    ms_step: f64,
    ms_fluid: f64,
    newton: Option<crate::coupling::CouplingSummary>,
    solve: Option<crate::coupling::constraint_solve::SolveStats>,
}

impl Row {
    /// The row as JSON, with its speed-up over `base` (wall s per simulated
    /// ms) under `speedup_key`.
    fn json(&self, speedup_key: &str, base: f64) -> serde_json::Value {
        let mut o = serde_json::json!({
            "coupling": self.name, "dt_s": self.dt, "wall_s_per_ms": self.per_ms,
            "ms_per_step": self.ms_step, "bare_fluid_ms_per_step": self.ms_fluid,
            "step_in_fluid_steps": self.ms_step / self.ms_fluid,
        });
        o[speedup_key] = serde_json::json!(base / self.per_ms);
        o
    }

    /// The row as a line: the name padded to `width`, the speed against
    /// `base` (wall s per simulated ms) named `base_name`.
    fn line(&self, width: usize, base: f64, base_name: &str) -> String {
        format!(
            "{:width$} dt = {:.4e} s: {:.3} wall s per simulated ms ({:.2}x {base_name}); \
             {:.3} ms/step = {:.2} bare fluid steps ({:.3} ms)",
            self.name,
            self.dt,
            self.per_ms,
            base / self.per_ms,
            self.ms_step,
            self.ms_step / self.ms_fluid,
            self.ms_fluid
        )
    }
}

fn time_run(name: &'static str, mut cfg: Config, ms: f64) -> Result<Row> {
    cfg.time.end_ms = ms;
    cfg.time.output_every_ms = ms;
    let mut sim = Simulation::new(cfg)?;
    let mut solver = FluidSolver::new(&sim.grid, sim.solver.params().clone());
    let mut state = sim.state.clone();
    let mut fl = vec![];
    for _ in 0..5 {
        let t0 = Instant::now();
        for _ in 0..40 {
            solver.step(&mut state, None);
        }
        fl.push(t0.elapsed().as_secs_f64() * 1e3 / 40.0);
    }
    fl.sort_by(f64::total_cmp);
    let t0 = Instant::now();
    while sim.time < ms * 1e-3 - 0.5 * sim.dt() {
        sim.step().map_err(anyhow::Error::msg)?;
    }
    let wall = t0.elapsed().as_secs_f64();
    Ok(Row {
        name,
        dt: sim.dt(),
        per_ms: wall / (sim.time * 1e3),
        ms_step: wall * 1e3 / sim.state.steps as f64,
        ms_fluid: fl[2],
        newton: sim.cell_couplings().first().and_then(|c| c.summary()),
        solve: sim
            .particle_couplings()
            .first()
            .and_then(|k| k.constraint())
            .and_then(|c| c.reused_stats()),
    })
}

/// `rbcflow bench --particle-ms`: `particle-center-elliptic` with the
/// rigid constraint at its default step and with the projection at
/// K = mu dt/(rho h^2) = 16, in one process, each against a bare fluid step
/// of its own dt; `reps` runs of each, alternating, medians reported.
pub(super) fn bench_particle(ms: f64, threads: usize, reps: usize, json: bool) -> Result<i32> {
    if !(ms > 0.0 && ms.is_finite()) {
        return Err(CliError::Input("--particle-ms must be positive".into()).into());
    }
    let pool = thread_pool(Some(threads))?;
    let base = presets::get("particle-center-elliptic").expect("preset exists");
    let mut projected = base.clone();
    projected.particles[0].coupling = ParticleCoupling::Projection;
    // The projection's own frame and its K = 16 step (the dt it needs, README).
    projected.fluid.frame = Frame::Comoving;
    let h = 1e-6 / base.channel.cells_per_um;
    projected.time.dt_ms =
        Some(16.0 * base.fluid.density_kg_m3 * h * h / base.fluid.viscosity_pa_s * 1e3);
    let mut reused = base.clone();
    reused.particles[0].constraint_solve = ConstraintSolve::Reused;
    let cases = [
        ("constraint", base),
        ("projection K=16", projected),
        ("constraint, reused", reused),
    ];
    let mut runs: Vec<Vec<Row>> = vec![vec![], vec![], vec![]];
    for _ in 0..reps.max(1) {
        for (k, (name, cfg)) in cases.iter().enumerate() {
            runs[k].push(pool.install(|| time_run(name, cfg.clone(), ms))?);
        }
    }
    let median = |rs: &mut Vec<Row>| -> Row {
        rs.sort_by(|a, b| a.per_ms.total_cmp(&b.per_ms));
        rs.swap_remove(rs.len() / 2)
    };
    let rows: Vec<Row> = runs.iter_mut().map(median).collect();
    let base = rows[1].per_ms;
    if json {
        let v: Vec<_> = rows
            .iter()
            .map(|r| {
                let mut o = r.json("speedup_vs_projection", base);
                if let Some(s) = r.solve {
                    o["constraint_solve"] = serde_json::json!(s);
                }
                o
            })
            .collect();
        outln!(
            "{}",
            serde_json::json!({
                "case": "particle-center-elliptic", "simulated_ms": ms, "threads": threads,
                "reps": reps.max(1), "couplings": v,
            })
        );
    } else {
        for r in &rows {
            let solve = r.solve.map_or(String::new(), |s| {
                format!(
                    "; {:.2} refinements per step, {:.2} steps per factorisation",
                    s.refinements_per_step(),
                    s.steps_per_factorisation()
                )
            });
            outln!("{}{solve}", r.line(18, base, "the projection's"));
        }
    }
    Ok(0)
}

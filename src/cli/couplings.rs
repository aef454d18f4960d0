//! `rbcflow bench --couplings-ms`: the headline cell with each membrane
//! coupling, timed in one process against a bare fluid step.

use super::{CliError, thread_pool};
use crate::config::MembraneCoupling;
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
    struct Row {
        name: &'static str,
        dt: f64,
        per_ms: f64,
        ms_step: f64,
        ms_fluid: f64,
        newton: Option<crate::coupling::CouplingSummary>,
    }
    let mut rows = vec![];
    for (name, kind) in [
        ("explicit", MembraneCoupling::Explicit),
        ("semi-implicit", MembraneCoupling::SemiImplicit),
        ("trapezoidal", MembraneCoupling::Trapezoidal),
    ] {
        let mut cfg = presets::get("rbc-center-s0.481-kb100").expect("preset exists");
        cfg.time.membrane_coupling = kind;
        cfg.time.end_ms = ms;
        cfg.time.output_every_ms = ms;
        let row = pool.install(|| -> Result<Row> {
            let mut sim = Simulation::new(cfg)?;
            // The bare fluid step of this grid and dt (no body), median of 5 x 40.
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
                newton: sim.cell_couplings()[0].summary(),
            })
        })?;
        rows.push(row);
    }
    if json {
        let v: Vec<_> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "coupling": r.name, "dt_s": r.dt, "wall_s_per_ms": r.per_ms,
                    "ms_per_step": r.ms_step, "bare_fluid_ms_per_step": r.ms_fluid,
                    "step_in_fluid_steps": r.ms_step / r.ms_fluid,
                    "speedup_vs_explicit": rows[0].per_ms / r.per_ms,
                    "coupling_summary": r.newton,
                })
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
            outln!(
                "{:14} dt = {:.4e} s: {:.3} wall s per simulated ms ({:.2}x explicit); \
                 {:.3} ms/step = {:.2} bare fluid steps ({:.3} ms){newton}",
                r.name,
                r.dt,
                r.per_ms,
                rows[0].per_ms / r.per_ms,
                r.ms_step,
                r.ms_step / r.ms_fluid,
                r.ms_fluid
            );
        }
    }
    Ok(0)
}

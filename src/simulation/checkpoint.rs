//! Checkpoints of a run and its restart, bit for bit.
//!
//! A checkpoint ([`SimSnapshot`]) holds everything a step carries to the
//! next: the fluid state (velocities with their ghost layers, `p_hat`, the
//! advection history of AB2, the step counter), every cell (nodes, forces,
//! velocities, energies) and what its coupling carries (the semi-implicit
//! step's stiffness reference, the trapezoidal step's last and midpoint
//! velocities and Newton statistics, the wall note), every particle (pose,
//! unwrapped x, velocities, forces, the start-of-step velocities of its
//! trapezoidal position update) and what its coupling carries (the
//! trapezoidal constraint's last markers and multipliers; a reused
//! constraint solve's factorisation markers, statistics and backoff), the time, the exact `dt`, the smallest
//! particle-wall gap, the loop's counters ([`LoopState`]) and the byte
//! lengths of `history.csv` and `shapes.csv` (at the end of a run whose
//! last step is no output time, also the counters and lengths from before
//! the row the loop records there, [`SimSnapshot::final_row`], so that a run
//! extended past that end equals one that ran on). What the config determines
//! (grid, factorisations, the Green's table, the bodies' constants, the
//! couplings' options, the particle schemes' caches) is rebuilt from
//! `config.toml`. The envelope (magic, versions, config hash, checksum) is
//! [`crate::io::checkpoint`]'s.
//!
//! [`Checkpointer`] writes them from the loop ([`Simulation::run_from`]):
//! at the start, at output times once `output.checkpoint_every_ms` of
//! simulated time or [`Checkpointer::wall_every`] of wall time has passed,
//! at the step where a signal stopped the run, and at the end, always after
//! the rows are flushed (and synced), so the files and the checkpoint agree.

use super::{SimError, Simulation, total_steps};
use crate::config::{Config, ms_to_s, s_to_ms};
use crate::coupling::constraint_solve::ReusedCarry;
use crate::coupling::{CellCouplingState, ConstraintCarry};
use crate::fluid::FluidSnapshot;
use crate::io::Recorder;
use crate::io::checkpoint::{
    CheckpointError, LoadedCheckpoint, config_hash, encode, read_checkpoint, write_checkpoint,
};
use crate::io::vtk::FieldSchedule;
use crate::membrane::cell::CellSnapshot;
use crate::rigid::particle::ParticleSnapshot;
use crate::setup::{DtLimit, LimitKind};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The loop's own counters: steps taken, the next output time and the next
/// snapshot time (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopState {
    /// Steps taken.
    pub step: u64,
    /// Next output time (s).
    pub next_out: f64,
    /// Next `shapes.csv` snapshot time (s).
    pub next_shape: f64,
}

impl LoopState {
    /// The counters `step`, `next_out`, `next_shape`.
    pub fn new(step: u64, next_out: f64, next_shape: f64) -> Self {
        Self {
            step,
            next_out,
            next_shape,
        }
    }
}

/// The state of a run at a step boundary (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimSnapshot {
    /// Simulated time (s).
    pub time: f64,
    /// The time step (s), exactly.
    pub dt: f64,
    /// Smallest particle-wall gap so far (m).
    pub min_wall_gap: f64,
    /// The frame's speed now (m/s) and how far it has moved (m, `U t`; `sum
    /// U dt` in the particle-following frame, where both change).
    pub frame: [f64; 2],
    /// The loop's counters.
    pub lp: LoopState,
    /// Where the field outputs stand (`output.fields_every_ms`).
    pub fields: Option<FieldSchedule>,
    /// Byte lengths of `history.csv` and `shapes.csv` (none without bodies).
    pub outputs: Option<[u64; 2]>,
    /// The fluid.
    pub fluid: FluidSnapshot,
    /// The cells.
    pub cells: Vec<CellSnapshot>,
    /// Their couplings.
    pub cell_couplings: Vec<CellCouplingState>,
    /// The particles.
    pub particles: Vec<ParticleSnapshot>,
    /// Their couplings: the trapezoidal constraint's last markers and
    /// multipliers (none for the projection, whose stencil is a cache of
    /// the pose).
    pub particle_couplings: Vec<Option<ConstraintCarry>>,
    /// The time-step limits the run started with, for its summary (a
    /// stability estimate depends on the step it is probed at, which
    /// `config.toml`'s `time.dt_ms` need not give).
    pub dt_limits: Vec<LimitRecord>,
    /// Set at the end of a run whose last step was no output time (the loop
    /// records a row there all the same): the counters and lengths from
    /// before that row, which a run extended past this end goes on from, as
    /// one that ran on at once would not have written it.
    pub final_row: Option<FinalRow>,
    /// Worker threads of the run that wrote it (one thread and two or more
    /// round differently: bit-identity needs the same kind of count).
    pub threads: usize,
    /// Per particle, what a reused constraint solve carries
    /// (`particle.N.constraint_solve = "reused"`: the markers of its
    /// factorisation, its statistics; none otherwise). Last, so that a
    /// format-5 checkpoint, which has none, reads as one with an empty list
    /// ([`crate::io::checkpoint`]).
    pub reused_solves: Vec<Option<ReusedCarry>>,
}

/// A [`DtLimit`] as plain data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LimitRecord {
    /// 0 stability, 1 accuracy, 2 information.
    pub kind: u8,
    /// What it guards.
    pub what: String,
    /// The limit (s).
    pub seconds: f64,
    /// The limit (ms).
    pub ms: f64,
    /// Whether it is an estimate.
    pub estimate: bool,
}

impl LimitRecord {
    fn of(l: &DtLimit) -> Self {
        Self {
            kind: match l.kind {
                LimitKind::Stability => 0,
                LimitKind::Accuracy => 1,
                LimitKind::Info => 2,
            },
            what: l.what.clone(),
            seconds: l.seconds,
            ms: l.ms,
            estimate: l.estimate,
        }
    }

    fn limit(&self) -> Result<DtLimit, String> {
        Ok(DtLimit {
            kind: match self.kind {
                0 => LimitKind::Stability,
                1 => LimitKind::Accuracy,
                2 => LimitKind::Info,
                k => return Err(format!("unknown time-step limit kind {k}")),
            },
            what: self.what.clone(),
            seconds: self.seconds,
            ms: self.ms,
            estimate: self.estimate,
        })
    }
}

/// The loop's counters and the outputs' lengths before the row of a run's
/// end at no output time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalRow {
    /// The counters.
    pub lp: LoopState,
    /// The lengths of `history.csv` and `shapes.csv`.
    pub outputs: Option<[u64; 2]>,
}

impl SimSnapshot {
    /// Whether a run to `end_ms` goes past this snapshot's step.
    pub fn goes_on_to(&self, end_ms: f64) -> bool {
        total_steps(end_ms, self.dt) > self.lp.step
    }

    /// For a run going on past the end this snapshot was taken at: take
    /// the counters and lengths from before the end's extra row, if there
    /// is one; says whether there was.
    pub fn drop_final_row(&mut self) -> bool {
        match self.final_row.take() {
            Some(f) => {
                self.lp = f.lp;
                self.outputs = f.outputs;
                true
            }
            None => false,
        }
    }
}

/// How a run continued from a checkpoint, for the provenance.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Resumed {
    /// The checkpoint file used.
    pub checkpoint: String,
    /// Its simulated time (ms).
    pub time_ms: f64,
    /// Its step.
    pub step: u64,
    /// Why the newest checkpoint was passed over, if it was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fell_back: Option<String>,
    /// The crate version that wrote the checkpoint.
    pub written_by: String,
    /// The provenance of the run before (from its `summary.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub earlier: Option<serde_json::Value>,
}

/// The hash a checkpoint is tied to: the resolved config's TOML with
/// `time.end_ms` left out (a run may be extended).
pub fn checkpoint_config_hash(config: &Config) -> u64 {
    let mut c = config.clone();
    c.time.end_ms = 0.0;
    config_hash(&c.to_toml())
}

/// Read the checkpoint of the run folder `dir` for `config` (the one in
/// `dir/config.toml`, with the end time of the resumed run): the newest, or
/// the previous one where the newest is damaged; refused when it belongs to
/// another config or lies past `time.end_ms`.
pub fn load(dir: &Path, config: &Config) -> Result<LoadedCheckpoint<SimSnapshot>, String> {
    let l: LoadedCheckpoint<SimSnapshot> = read_checkpoint(dir, checkpoint_config_hash(config))
        .map_err(|e| match e {
            e @ CheckpointError::Missing { .. } => e.to_string(),
            e => format!(
                "{}: {e}",
                dir.join(crate::io::checkpoint::CHECKPOINT_FILE).display()
            ),
        })?;
    let mut l = l;
    let s = &mut l.payload;
    let total = total_steps(config.time.end_ms, s.dt);
    if !(s.dt > 0.0 && s.dt.is_finite()) || total < s.lp.step {
        return Err(format!(
            "time.end_ms = {} ms is before the checkpoint's time {} ms (step {}); \
             give --set time.end_ms=... at or after it",
            config.time.end_ms,
            s_to_ms(s.time),
            s.lp.step
        ));
    }
    if s.goes_on_to(config.time.end_ms) {
        s.drop_final_row();
    }
    Ok(l)
}

impl Simulation {
    /// Build the simulation of `config` with the exact time step `dt` (s) of
    /// a checkpoint (see [`crate::setup::build_with_dt`]).
    pub fn with_exact_dt(config: Config, dt: f64) -> Result<Self, SimError> {
        Ok(Self::from_model(crate::setup::build_with_dt(
            config,
            Some(dt),
        )?))
    }

    /// The state now, with the loop's counters `lp` and the outputs' lengths.
    pub fn snapshot(&self, lp: &LoopState, outputs: Option<[u64; 2]>) -> SimSnapshot {
        SimSnapshot {
            time: self.time,
            dt: self.dt(),
            min_wall_gap: self.min_wall_gap,
            frame: [self.frame_velocity, self.frame_shift()],
            lp: *lp,
            fields: self.field_schedule,
            outputs,
            fluid: self.state.snapshot(),
            cells: self.cells.iter().map(|c| c.snapshot()).collect(),
            cell_couplings: self.cell_couplings.iter().map(|k| k.carried()).collect(),
            particles: self.particles.iter().map(|p| p.snapshot()).collect(),
            particle_couplings: self
                .particle_couplings
                .iter()
                .map(|k| k.carried())
                .collect(),
            dt_limits: self.dt_limits.iter().map(LimitRecord::of).collect(),
            final_row: None,
            threads: rayon::current_num_threads(),
            reused_solves: self
                .particle_couplings
                .iter()
                .map(|k| k.constraint().and_then(|c| c.reused_carried()))
                .collect(),
        }
    }

    /// Continue from `s`, a snapshot of a simulation of the same config;
    /// says what does not fit (then the state is not to be used).
    pub fn restore(&mut self, s: &SimSnapshot) -> Result<(), String> {
        if s.dt.to_bits() != self.dt().to_bits() {
            return Err(format!(
                "the checkpoint's dt {:e} s is not this run's {:e} s",
                s.dt,
                self.dt()
            ));
        }
        if s.cells.len() != self.cells.len()
            || s.cell_couplings.len() != self.cells.len()
            || s.particles.len() != self.particles.len()
            || s.particle_couplings.len() != self.particles.len()
        {
            return Err(format!(
                "the checkpoint has {} cells and {} particles, the config {} and {}",
                s.cells.len(),
                s.particles.len(),
                self.cells.len(),
                self.particles.len()
            ));
        }
        if s.outputs.is_some() != self.has_bodies() {
            return Err("the checkpoint's history files do not fit the bodies".into());
        }
        let limits = s
            .dt_limits
            .iter()
            .map(LimitRecord::limit)
            .collect::<Result<Vec<_>, _>>()?;
        self.state.restore(&s.fluid)?;
        for (c, cs) in self.cells.iter_mut().zip(&s.cells) {
            c.restore(cs)?;
        }
        for (k, ks) in self.cell_couplings.iter_mut().zip(&s.cell_couplings) {
            k.restore(ks)?;
        }
        for (p, ps) in self.particles.iter_mut().zip(&s.particles) {
            p.restore(ps);
        }
        for (k, ks) in self
            .particle_couplings
            .iter_mut()
            .zip(&s.particle_couplings)
        {
            k.restore(ks)?;
        }
        for (k, r) in self.particle_couplings.iter_mut().zip(&s.reused_solves) {
            if let (Some(c), Some(r)) = (k.constraint_mut(), r) {
                c.restore_reused(r);
            }
        }
        if s.fields.is_some() != self.field_schedule.is_some() {
            return Err("the checkpoint's field outputs do not fit output.fields_every_ms".into());
        }
        self.field_schedule = s.fields;
        self.time = s.time;
        self.min_wall_gap = s.min_wall_gap;
        // The walls move at the lab's speed less the frame's.
        self.solver
            .add_wall_velocity(self.frame_velocity - s.frame[0]);
        self.frame_velocity = s.frame[0];
        if let Some(f) = self.follow.as_mut() {
            f.offset = s.frame[1];
        }
        self.dt_limits = limits;
        Ok(())
    }
}

/// What to do after each checkpoint, with the simulation as it stands there.
pub type AfterCheckpoint = Box<dyn FnMut(&Simulation)>;

/// Writes a run's checkpoints into its folder (see the module docs).
pub struct Checkpointer {
    dir: PathBuf,
    hash: u64,
    /// Simulated interval between checkpoints (s), `output.checkpoint_every_ms`.
    every: Option<f64>,
    /// Next simulated time one is due (s).
    next: f64,
    /// Wall time between checkpoints (at the next output time after it).
    pub wall_every: Duration,
    last_wall: Instant,
    /// Checkpoints written.
    pub written: u64,
    /// Set by the loop before the end's row at no output time.
    final_row: Option<FinalRow>,
    /// Called after each checkpoint ([`Checkpointer::after_each`]).
    after: Option<AfterCheckpoint>,
}

impl std::fmt::Debug for Checkpointer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Checkpointer")
            .field("dir", &self.dir)
            .field("every", &self.every)
            .field("next", &self.next)
            .field("written", &self.written)
            .finish_non_exhaustive()
    }
}

impl Checkpointer {
    /// Default wall time between checkpoints: 10 minutes.
    pub const WALL_EVERY: Duration = Duration::from_secs(600);

    /// Checkpoints of `sim` into `dir`, the next one due after `sim.time`;
    /// `from`: the snapshot `sim` was restored from, if it was (its
    /// [`SimSnapshot::final_row`] is kept while the run does not go past it).
    pub fn new(dir: &Path, sim: &Simulation, from: Option<&SimSnapshot>) -> Self {
        let every = sim.config.output.checkpoint_every_ms.map(ms_to_s);
        let next = match every {
            Some(e) => ((sim.time / e + 1e-9).floor() + 1.0) * e,
            None => f64::INFINITY,
        };
        Self {
            dir: dir.to_path_buf(),
            hash: checkpoint_config_hash(&sim.config),
            every,
            next,
            wall_every: Self::WALL_EVERY,
            last_wall: Instant::now(),
            written: 0,
            final_row: from.and_then(|s| s.final_row.clone()),
            after: None,
        }
    }

    /// Call `f` after each checkpoint is written (the CLI rewrites
    /// `summary.json` there, so that a run killed without a word still says
    /// where it stood and what it had cost, and its resume counts that).
    pub fn after_each(mut self, f: impl FnMut(&Simulation) + 'static) -> Self {
        self.after = Some(Box::new(f));
        self
    }

    /// The loop is about to record the row of the run's end at no output
    /// time: note the counters `lp` and the lengths of the files before it
    /// (for the end's checkpoint, see [`SimSnapshot::final_row`]).
    pub fn before_final_row(&mut self, lp: LoopState, rec: &Recorder) {
        self.final_row = Some(FinalRow {
            lp,
            outputs: rec.lengths(),
        });
    }

    /// At an output time: write one if due (not at the end's extra row:
    /// the end's checkpoint follows).
    pub fn at_output(
        &mut self,
        sim: &Simulation,
        lp: &LoopState,
        rec: &mut Recorder,
    ) -> Result<(), SimError> {
        if self.final_row.is_some() {
            return Ok(());
        }
        let tol = 1e-9 * sim.dt();
        let due_sim = sim.time + tol >= self.next;
        if due_sim || self.last_wall.elapsed() >= self.wall_every {
            self.write(sim, lp, rec)?;
        }
        Ok(())
    }

    /// Write one now: the rows synced first, then `checkpoint.bin` (the
    /// previous one kept as `checkpoint.prev.bin`).
    pub fn write(
        &mut self,
        sim: &Simulation,
        lp: &LoopState,
        rec: &mut Recorder,
    ) -> Result<(), SimError> {
        rec.flush(true)?;
        let mut snap = sim.snapshot(lp, rec.lengths());
        snap.final_row.clone_from(&self.final_row);
        let bytes = encode(self.hash, &snap);
        write_checkpoint(&self.dir, &bytes).map_err(SimError::Io)?;
        if let Some(e) = self.every {
            let tol = 1e-9 * sim.dt();
            while self.next <= sim.time + tol {
                self.next += e;
            }
        }
        self.last_wall = Instant::now();
        self.written += 1;
        if let Some(f) = self.after.as_mut() {
            f(sim);
        }
        Ok(())
    }
}

//! Parameter sweeps (`rbcflow sweep`): a spec ([`spec`]) expands into
//! points, each an ordinary run in its own folder `OUT/points/<name>/`,
//! whose state is read from the folder alone ([`point_state`]), so that a
//! sweep stopped at any moment finishes by running it again. The points'
//! list is kept in `OUT/points.json` ([`PointsFile`]): `--task ID` and
//! `--collect` read the same indices as the listing. [`slurm`] writes the
//! array job; [`collect`] tabulates the finished points.

pub mod collect;
pub mod slurm;
pub mod spec;

pub use spec::{Axis, Base, Combine, Point, SweepSpec};

use crate::config::ConfigError;
use crate::io::IoError;
use crate::simulation::{SimError, Simulation};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Errors of a sweep's mechanics.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The spec is malformed: the key at fault and what is allowed.
    #[error("sweep spec error in `{key}`: {message}")]
    Spec {
        /// Dotted key in the spec (`sweep.base`, `axes."cell.0.swelling_ratio"`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A file cannot be read.
    #[error("cannot read {path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
    /// A point's config is refused by the normal config checks.
    #[error("point {index} ({name}): {source}")]
    Point {
        /// The point's index.
        index: usize,
        /// The point's folder name.
        name: String,
        /// The config error (it names the key).
        source: ConfigError,
    },
    /// `OUT/points.json` lists other points than the spec makes now.
    #[error(
        "{path} lists other points than this spec makes (the spec changed since the sweep \
         started): give another --out, or remove the folder"
    )]
    Changed {
        /// The `points.json` file.
        path: PathBuf,
    },
    /// Writing a file failed.
    #[error(transparent)]
    Io(#[from] IoError),
}

impl SweepError {
    /// True for bad input (exit code 2): everything but a failed write.
    pub fn is_input(&self) -> bool {
        !matches!(self, SweepError::Io(_))
    }
}

/// The files of a sweep's output folder.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The output folder.
    pub out: PathBuf,
}

impl Layout {
    /// The layout of `out`.
    pub fn new(out: &Path) -> Self {
        Self {
            out: out.to_path_buf(),
        }
    }

    /// `OUT/points/<name>`: the point's run folder.
    pub fn point_dir(&self, name: &str) -> PathBuf {
        self.out.join("points").join(name)
    }

    /// `OUT/configs/<name>.toml`: the point's config (base + overrides).
    pub fn config_path(&self, name: &str) -> PathBuf {
        self.out.join("configs").join(format!("{name}.toml"))
    }

    /// `OUT/logs/<name>.log`: the point's run log (appended to).
    pub fn log_path(&self, name: &str) -> PathBuf {
        self.out.join("logs").join(format!("{name}.log"))
    }

    /// `OUT/points.json`.
    pub fn points_json(&self) -> PathBuf {
        self.out.join("points.json")
    }

    /// `OUT/status.json`: the last local sweep's outcome per point.
    pub fn status_json(&self) -> PathBuf {
        self.out.join("status.json")
    }
}

/// What a point's folder says about it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PointState {
    /// `summary.json` says `completed`: nothing to do.
    Completed,
    /// `summary.json` says `diverged`: rerunning would diverge again; it
    /// counts as failed (remove the folder to try again).
    Diverged,
    /// A checkpoint and no completed summary: continue with `--resume`.
    Resume,
    /// Nothing usable: start afresh.
    Fresh,
}

/// The `status` of `DIR/summary.json`, if it has one.
pub fn summary_status(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("status")?.as_str().map(str::to_string)
}

/// The state of the point whose run folder is `dir`.
pub fn point_state(dir: &Path) -> PointState {
    match summary_status(dir).as_deref() {
        Some("completed") => PointState::Completed,
        Some("diverged") => PointState::Diverged,
        _ if dir.join("checkpoint.bin").exists() || dir.join("checkpoint.prev.bin").exists() => {
            PointState::Resume
        }
        _ => PointState::Fresh,
    }
}

/// One point as `points.json` lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointEntry {
    /// 0-based index (the Slurm array task id).
    pub index: usize,
    /// Folder name under `OUT/points/`.
    pub name: String,
    /// The point's own overrides (`key=VALUE`).
    pub overrides: Vec<String>,
}

/// `OUT/points.json`: the sweep's points, so that `--task` and `--collect`
/// use the indices of the listing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointsFile {
    /// Sweep name.
    pub sweep: String,
    /// The axes' keys, in order.
    pub axes: Vec<String>,
    /// The fixed overrides of every point.
    pub sets: Vec<String>,
    /// The points.
    pub points: Vec<PointEntry>,
}

impl PointsFile {
    /// The listing of `spec`'s `points`.
    pub fn of(spec: &SweepSpec, points: &[Point]) -> Self {
        Self {
            sweep: spec.name.clone(),
            axes: spec.axes.iter().map(|a| a.key.clone()).collect(),
            sets: spec.sets.clone(),
            points: points
                .iter()
                .map(|p| PointEntry {
                    index: p.index,
                    name: p.name.clone(),
                    overrides: p.overrides(),
                })
                .collect(),
        }
    }

    /// Write it to `layout`'s `points.json`, refusing to replace a listing
    /// of other points (the spec changed under a started sweep).
    pub fn write_checked(&self, layout: &Layout) -> Result<(), SweepError> {
        let path = layout.points_json();
        if let Ok(text) = std::fs::read_to_string(&path)
            && let Ok(old) = serde_json::from_str::<PointsFile>(&text)
        {
            if old.points != self.points || old.sets != self.sets {
                return Err(SweepError::Changed { path });
            }
            if old == *self {
                return Ok(());
            }
        }
        crate::io::ensure_dir(&layout.out)?;
        crate::io::write_json(&path, self)?;
        Ok(())
    }
}

/// What a point will cost, from its built simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointCost {
    /// Time steps to the end.
    pub steps: f64,
    /// Estimated wall seconds on one thread ([`Simulation::estimate`]).
    pub wall_seconds: f64,
    /// Estimated memory (bytes): the fluid and the Green's table
    /// (`setup::bounds`), without the binary's own.
    pub bytes: f64,
}

/// Check `point` through the same path as `rbcflow run --check` (read the
/// config, build the simulation: every bound and body check) and estimate
/// its cost. Returns the point's config (before resolution) as TOML text,
/// to run.
pub fn check_point(
    spec: &SweepSpec,
    base_text: &str,
    point: &Point,
) -> Result<(String, PointCost), SweepError> {
    let cfg = spec.config_of(base_text, point)?;
    let text = cfg.to_toml();
    let as_point = |source| SweepError::Point {
        index: point.index,
        name: point.name.clone(),
        source,
    };
    let sim = match Simulation::new(cfg) {
        Ok(s) => s,
        Err(SimError::Config(e)) => return Err(as_point(e)),
        Err(SimError::Io(e)) => return Err(SweepError::Io(e)),
    };
    let (steps, wall_seconds) = sim.estimate();
    Ok((
        text,
        PointCost {
            steps,
            wall_seconds,
            bytes: memory_bytes(&sim),
        },
    ))
}

/// The memory a run of `sim` plans for (bytes): the fluid
/// ([`crate::setup::fluid_bytes`]) and, with implicit couplings, the
/// Green's table ([`crate::setup::green_bytes`]) at the width its bodies need.
pub fn memory_bytes(sim: &Simulation) -> f64 {
    use crate::coupling::constraint::ConstraintCoupling;
    use crate::coupling::green::GreenMobility;
    let g = &sim.grid;
    let cells = sim
        .cells
        .iter()
        .filter(|_| sim.config.time.membrane_coupling.is_implicit())
        .map(|c| GreenMobility::half_width_for(g, crate::membrane::geometry::perimeter(&c.nodes)));
    let particles = sim
        .particles
        .iter()
        .zip(sim.particle_couplings())
        .filter(|(_, k)| k.needs_mobility())
        .map(|(p, _)| ConstraintCoupling::table_half_width(g, &p.shape));
    let table = cells
        .chain(particles)
        .max()
        .map_or(0.0, |w| crate::setup::green_bytes(g.ny, w));
    crate::setup::fluid_bytes(g.nx, g.ny) + table
}

/// `seconds` as `H:MM:SS` (hours may exceed 24), for listings.
pub fn hms(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// [`check_point`] for each of `points`, in parallel (rayon's pool: the
/// check builds each point, about a second for a cell); the costs in the
/// order given, or the error of the first point (in that order) that fails.
pub fn check_points(
    spec: &SweepSpec,
    base_text: &str,
    points: &[&Point],
) -> Result<Vec<PointCost>, SweepError> {
    use rayon::prelude::*;
    let results: Vec<Result<PointCost, SweepError>> = points
        .par_iter()
        .map(|p| check_point(spec, base_text, p).map(|(_, c)| c))
        .collect();
    results.into_iter().collect()
}

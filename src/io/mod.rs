//! Output files: every file is written atomically (a temporary file in the
//! same folder, then a rename), so a reader never sees half a file and a
//! crash never destroys what was there.

use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Errors of the output layer.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The output folder could not be made.
    #[error("cannot create output folder {path}: {source}")]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Write `bytes` to `path` atomically: `path.tmp` first, then rename over `path`.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let wrap = |source| IoError::Write {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, bytes).map_err(wrap)?;
    std::fs::rename(&tmp, path).map_err(wrap)
}

/// Make the output folder (and parents).
pub fn ensure_dir(dir: &Path) -> Result<(), IoError> {
    std::fs::create_dir_all(dir).map_err(|source| IoError::Folder {
        path: dir.to_path_buf(),
        source,
    })
}

/// Header of `history.csv`. Units: um, degrees, J/m (energies per unit depth),
/// m/s, rad/s, N/m (force per unit depth), N (torque per unit depth).
pub const HISTORY_HEADER: &str = "time_ms,body,x_um,y_um,angle_deg,area_um2,perimeter_um,\
stretch_energy,bending_energy,area_energy,vx_m_s,vy_m_s,angular_velocity_rad_s,force_x,force_y,torque";

/// Header of `shapes.csv`.
pub const SHAPES_HEADER: &str = "time_ms,body,node,x_um,y_um";

/// One row of `history.csv`; `None` fields are left empty (not defined for that body).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HistoryRow {
    /// Time (ms).
    pub time_ms: f64,
    /// Body name, e.g. `cell0`, `particle0`.
    pub body: String,
    /// Mass centre (um); x unwrapped (keeps growing downstream).
    pub x_um: f64,
    /// Mass centre height (um).
    pub y_um: f64,
    /// Inclination (degrees): (-90, 90] for a cell, unwrapped for a particle.
    pub angle_deg: f64,
    /// Area (um^2).
    pub area_um2: f64,
    /// Perimeter (um).
    pub perimeter_um: f64,
    /// Membrane stretch energy (J/m).
    pub stretch_energy: Option<f64>,
    /// Membrane bending energy (J/m).
    pub bending_energy: Option<f64>,
    /// Area penalty energy (J/m).
    pub area_energy: Option<f64>,
    /// Mass-centre velocity (m/s).
    pub vx_m_s: f64,
    /// Mass-centre velocity (m/s).
    pub vy_m_s: f64,
    /// Angular velocity (rad/s).
    pub angular_velocity_rad_s: f64,
    /// Hydrodynamic force (N/m).
    pub force_x: Option<f64>,
    /// Hydrodynamic force (N/m).
    pub force_y: Option<f64>,
    /// Hydrodynamic torque (N).
    pub torque: Option<f64>,
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.9e}")).unwrap_or_default()
}

impl HistoryRow {
    fn write_to(&self, s: &mut String) {
        let _ = writeln!(
            s,
            "{:.6},{},{:.6},{:.6},{:.4},{:.6},{:.6},{},{},{},{:.6e},{:.6e},{:.6e},{},{},{}",
            self.time_ms,
            self.body,
            self.x_um,
            self.y_um,
            self.angle_deg,
            self.area_um2,
            self.perimeter_um,
            opt(self.stretch_energy),
            opt(self.bending_energy),
            opt(self.area_energy),
            self.vx_m_s,
            self.vy_m_s,
            self.angular_velocity_rad_s,
            opt(self.force_x),
            opt(self.force_y),
            opt(self.torque),
        );
    }
}

/// Collects the growing outputs (histories, snapshots) in memory and writes them
/// atomically, at most every `flush_every` seconds of wall time and at the end.
pub struct Recorder {
    dir: PathBuf,
    history: String,
    shapes: String,
    has_bodies: bool,
    last_flush: std::time::Instant,
    /// Wall seconds between flushes.
    pub flush_every: f64,
}

impl Recorder {
    /// A recorder writing into `dir` (which must exist).
    pub fn new(dir: &Path, has_bodies: bool) -> Self {
        Self {
            dir: dir.to_path_buf(),
            history: format!("{HISTORY_HEADER}\n"),
            shapes: format!("{SHAPES_HEADER}\n"),
            has_bodies,
            last_flush: std::time::Instant::now(),
            flush_every: 5.0,
        }
    }

    /// Add a history row.
    pub fn history(&mut self, row: &HistoryRow) {
        row.write_to(&mut self.history);
    }

    /// Add a snapshot of a body's outline (nodes in m).
    pub fn shape(&mut self, time_ms: f64, body: &str, nodes: &[[f64; 2]]) {
        for (k, p) in nodes.iter().enumerate() {
            let _ = writeln!(
                self.shapes,
                "{time_ms:.6},{body},{k},{:.6},{:.6}",
                p[0] * 1e6,
                p[1] * 1e6
            );
        }
    }

    /// Write the files if `flush_every` has passed (or `force`).
    pub fn flush(&mut self, force: bool) -> Result<(), IoError> {
        if !force && self.last_flush.elapsed().as_secs_f64() < self.flush_every {
            return Ok(());
        }
        if self.has_bodies {
            atomic_write(&self.dir.join("history.csv"), self.history.as_bytes())?;
            atomic_write(&self.dir.join("shapes.csv"), self.shapes.as_bytes())?;
        }
        self.last_flush = std::time::Instant::now();
        Ok(())
    }
}

/// Write `profile.csv`: `y_um,u_m_s`, one row per cell row.
pub fn write_profile(dir: &Path, h: f64, profile: &[f64]) -> Result<(), IoError> {
    let mut s = String::from("y_um,u_m_s\n");
    for (j, u) in profile.iter().enumerate() {
        let _ = writeln!(s, "{:.6},{:.9e}", (j as f64 + 0.5) * h * 1e6, u);
    }
    atomic_write(&dir.join("profile.csv"), s.as_bytes())
}

/// Write any serialisable value as pretty JSON.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let text = serde_json::to_string_pretty(value).expect("summary serialises");
    atomic_write(path, format!("{text}\n").as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.txt");
        atomic_write(&p, b"one").unwrap();
        atomic_write(&p, b"two").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
        assert!(!d.path().join("a.txt.tmp").exists());
    }

    #[test]
    fn history_rows_have_the_header_columns() {
        let mut s = String::new();
        HistoryRow {
            body: "cell0".into(),
            ..Default::default()
        }
        .write_to(&mut s);
        assert_eq!(
            s.trim_end().split(',').count(),
            HISTORY_HEADER.split(',').count()
        );
    }
}

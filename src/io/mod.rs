//! Output files: every file is written atomically (a temporary file in the
//! same folder, then a rename), so a reader never sees half a file and a
//! crash never destroys what was there.

pub use crate::diagnostics::HistoryRow;
use serde::Serialize;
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

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.9e}")).unwrap_or_default()
}

impl HistoryRow {
    /// The row's fields as written, in the order of [`HISTORY_HEADER`].
    fn fields(&self) -> [String; 16] {
        [
            format!("{:.6}", self.time_ms),
            self.body.clone(),
            format!("{:.6}", self.x_um),
            format!("{:.6}", self.y_um),
            format!("{:.4}", self.angle_deg),
            format!("{:.6}", self.area_um2),
            format!("{:.6}", self.perimeter_um),
            opt(self.stretch_energy),
            opt(self.bending_energy),
            opt(self.area_energy),
            format!("{:.6e}", self.vx_m_s),
            format!("{:.6e}", self.vy_m_s),
            format!("{:.6e}", self.angular_velocity_rad_s),
            opt(self.force_x),
            opt(self.force_y),
            opt(self.torque),
        ]
    }
}

/// A CSV table built in memory with the `csv` crate.
struct Table(csv::Writer<Vec<u8>>);

impl Table {
    fn new(header: &str) -> Self {
        let mut w = csv::Writer::from_writer(vec![]);
        w.write_record(header.split(','))
            .expect("writing to memory cannot fail");
        Self(w)
    }

    fn row<I, T>(&mut self, fields: I)
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        self.0
            .write_record(fields)
            .expect("writing to memory cannot fail");
    }

    fn bytes(&mut self) -> &[u8] {
        self.0.flush().expect("flushing to memory cannot fail");
        self.0.get_ref()
    }
}

/// Collects the growing outputs (histories, snapshots) in memory and writes them
/// atomically, at most every `flush_every` seconds of wall time and at the end.
pub struct Recorder {
    dir: PathBuf,
    history: Table,
    shapes: Table,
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
            history: Table::new(HISTORY_HEADER),
            shapes: Table::new(SHAPES_HEADER),
            has_bodies,
            last_flush: std::time::Instant::now(),
            flush_every: 5.0,
        }
    }

    /// Add a history row.
    pub fn history(&mut self, row: &HistoryRow) {
        self.history.row(row.fields());
    }

    /// Add a snapshot of a body's outline (nodes in m).
    pub fn shape(&mut self, time_ms: f64, body: &str, nodes: &[[f64; 2]]) {
        let t = format!("{time_ms:.6}");
        for (k, p) in nodes.iter().enumerate() {
            self.shapes.row([
                t.clone(),
                body.to_string(),
                k.to_string(),
                format!("{:.6}", p[0] * 1e6),
                format!("{:.6}", p[1] * 1e6),
            ]);
        }
    }

    /// Write the files if `flush_every` has passed (or `force`).
    pub fn flush(&mut self, force: bool) -> Result<(), IoError> {
        if !force && self.last_flush.elapsed().as_secs_f64() < self.flush_every {
            return Ok(());
        }
        if self.has_bodies {
            atomic_write(&self.dir.join("history.csv"), self.history.bytes())?;
            atomic_write(&self.dir.join("shapes.csv"), self.shapes.bytes())?;
        }
        self.last_flush = std::time::Instant::now();
        Ok(())
    }
}

/// Write `profile.csv`: `y_um,u_m_s`, one row per cell row.
pub fn write_profile(dir: &Path, h: f64, profile: &[f64]) -> Result<(), IoError> {
    let mut t = Table::new("y_um,u_m_s");
    for (j, u) in profile.iter().enumerate() {
        t.row([
            format!("{:.6}", (j as f64 + 0.5) * h * 1e6),
            format!("{u:.9e}"),
        ]);
    }
    atomic_write(&dir.join("profile.csv"), t.bytes())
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
        let mut t = Table::new(HISTORY_HEADER);
        t.row(
            HistoryRow {
                body: "cell0".into(),
                stretch_energy: Some(1.5e-11),
                ..Default::default()
            }
            .fields(),
        );
        let text = String::from_utf8(t.bytes().to_vec()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], HISTORY_HEADER);
        assert_eq!(
            lines[1],
            "0.000000,cell0,0.000000,0.000000,0.0000,0.000000,0.000000,1.500000000e-11,,,\
             0.000000e0,0.000000e0,0.000000e0,,,"
        );
    }
}

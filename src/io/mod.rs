//! Output files, written so that nothing is lost on failure:
//!
//! * whole files (`config.toml`, `summary.json`, `profile.csv`) atomically:
//!   a uniquely named temporary file in the same folder, fsync, rename over
//!   the target, fsync of the folder ([`atomic_write`]);
//! * the growing histories (`history.csv`, `shapes.csv`) appended at each
//!   output time in whole rows and synced every few seconds of wall time
//!   ([`Recorder`]): a killed run leaves parseable files that lack at most the
//!   last output interval;
//! * the ParaView field files (`fields/`, `fields.pvd`), each written
//!   whole with [`atomic_write`] ([`vtk`]);
//! * the output folder claimed by one run at a time ([`OutputDir`]: a lock
//!   file), and a folder holding another run's outputs refused unless the
//!   caller clears it.

pub mod checkpoint;
mod resume;
pub mod run_data;

pub use crate::diagnostics::HistoryRow;
use serde::Serialize;
use std::fs::{File, OpenOptions};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pub mod plots;
pub mod report;
pub mod vtk;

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
    /// Another run holds the folder.
    #[error(
        "output folder {path} is in use by another run ({holder}); if that run is gone, remove {lock}"
    )]
    Locked {
        /// The folder.
        path: PathBuf,
        /// What the lock file says.
        holder: String,
        /// The lock file.
        lock: PathBuf,
    },
    /// A file to continue is not as the checkpoint left it.
    #[error("cannot continue {path}: {message}")]
    Resume {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The folder holds another run's outputs.
    #[error(
        "output folder {path} holds the outputs of another run ({found}); choose another --out, or pass --force to clear them"
    )]
    NotEmpty {
        /// The folder.
        path: PathBuf,
        /// The output files found.
        found: String,
    },
}

/// Counter that makes temporary names unique within the process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Write `bytes` to `path` atomically: a temporary file
/// `.NAME.PID.N.tmp` in the same folder, synced, renamed over `path`, and the
/// folder synced, so a reader sees the old file or the new one, never half a
/// file, and two writers never share a temporary file.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let wrap = |source| IoError::Write {
        path: path.to_path_buf(),
        source,
    };
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        sync_dir(dir)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(wrap)
}

/// Remove the temporary files [`atomic_write`] leaves in `dir` when its
/// process is killed between writing and renaming (`.NAME.PID.N.tmp`);
/// returns how many. Only for a folder this run holds the lock of.
pub fn remove_stale_temps(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .filter_map(Result::ok)
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n.starts_with('.') && n.ends_with(".tmp") && n.matches('.').count() >= 4
        })
        .filter(|e| std::fs::remove_file(e.path()).is_ok())
        .count()
}

/// fsync a folder (its entries: a rename is durable after this).
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    File::open(dir)?.sync_all()
}

/// Make the output folder (and parents).
pub fn ensure_dir(dir: &Path) -> Result<(), IoError> {
    std::fs::create_dir_all(dir).map_err(|source| IoError::Folder {
        path: dir.to_path_buf(),
        source,
    })
}

/// The files a run writes into its folder.
pub const RUN_FILES: [&str; 7] = [
    "config.toml",
    "summary.json",
    "history.csv",
    "shapes.csv",
    "profile.csv",
    checkpoint::CHECKPOINT_FILE,
    checkpoint::PREVIOUS_FILE,
];

/// The field outputs of a run in `dir` (besides [`RUN_FILES`]):
/// [`vtk::PVD_FILE`] and the `.vti`, `.vtp` files in [`vtk::FIELDS_DIR`].
pub fn field_outputs(dir: &Path) -> Vec<PathBuf> {
    let pvd = Some(dir.join(vtk::PVD_FILE)).filter(|p| p.exists());
    let files = std::fs::read_dir(dir.join(vtk::FIELDS_DIR))
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "vti" || x == "vtp"));
    pvd.into_iter().chain(files).collect()
}

/// Name of the lock file of a claimed output folder.
pub const LOCK_FILE: &str = ".rbcflow.lock";

/// An output folder claimed by this run: created if missing, locked against a
/// second writer (the lock file is made with `create_new`, so of two runs
/// only one gets it; it is removed when this value is dropped), and checked
/// for another run's outputs.
#[derive(Debug)]
pub struct OutputDir {
    path: PathBuf,
    lock: PathBuf,
}

impl OutputDir {
    /// Claim `path`. A folder with another run's outputs is refused, unless
    /// `force`, which removes them (only the files a run writes). A lock left
    /// by a process that no longer exists (Linux: no `/proc/PID`) is taken over.
    pub fn claim(path: &Path, force: bool) -> Result<Self, IoError> {
        let dir = Self::lock(path)?;
        let mut found: Vec<&str> = RUN_FILES
            .iter()
            .copied()
            .filter(|f| path.join(f).exists())
            .collect();
        let fields = field_outputs(path);
        if !fields.is_empty() {
            found.push("field files (fields.pvd, fields/)");
        }
        if !found.is_empty() {
            if !force {
                return Err(IoError::NotEmpty {
                    path: path.to_path_buf(),
                    found: found.join(", "),
                });
            }
            let files = found
                .into_iter()
                .filter(|f| RUN_FILES.contains(f))
                .map(|f| path.join(f));
            for f in files.chain(fields) {
                std::fs::remove_file(&f).map_err(|source| IoError::Write { path: f, source })?;
            }
            // The folder goes too if nothing else is in it.
            let _ = std::fs::remove_dir(path.join(vtk::FIELDS_DIR));
        }
        Ok(dir)
    }

    /// Claim an existing run folder to continue the run in it (`--resume`):
    /// the lock only, its outputs kept.
    pub fn claim_to_resume(path: &Path) -> Result<Self, IoError> {
        if !path.is_dir() {
            return Err(IoError::Folder {
                path: path.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such folder"),
            });
        }
        Self::lock(path)
    }

    /// Make `path` and take its lock file.
    fn lock(path: &Path) -> Result<Self, IoError> {
        ensure_dir(path)?;
        let lock = path.join(LOCK_FILE);
        let me = format!("pid {}", std::process::id());
        let take = |lock: &Path| {
            OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(lock)
                .and_then(|mut f| f.write_all(me.as_bytes()))
        };
        if let Err(e) = take(&lock) {
            if e.kind() != std::io::ErrorKind::AlreadyExists {
                return Err(IoError::Write {
                    path: lock,
                    source: e,
                });
            }
            let holder = std::fs::read_to_string(&lock).unwrap_or_default();
            let alive = holder
                .strip_prefix("pid ")
                .and_then(|p| p.trim().parse::<u32>().ok())
                .is_none_or(|pid| {
                    !Path::new("/proc").is_dir() || Path::new(&format!("/proc/{pid}")).exists()
                });
            if alive {
                return Err(IoError::Locked {
                    path: path.to_path_buf(),
                    holder,
                    lock,
                });
            }
            let _ = std::fs::remove_file(&lock);
            take(&lock).map_err(|source| IoError::Write {
                path: lock.clone(),
                source,
            })?;
        }
        Ok(Self {
            path: path.to_path_buf(),
            lock,
        })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.lock);
    }
}

/// Header of `history.csv`. Units: um, degrees, J/m (energies per unit depth),
/// m/s, rad/s, N/m (force per unit depth), N (torque per unit depth).
pub const HISTORY_HEADER: &str = "time_ms,body,x_um,y_um,angle_deg,area_um2,perimeter_um,\
stretch_energy_j_m,bending_energy_j_m,area_energy_j_m,vx_m_s,vy_m_s,angular_velocity_rad_s,\
force_x_n_m,force_y_n_m,torque_n";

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

    /// An empty table (no header): rows to append to a file that has one.
    fn rows() -> Self {
        Self(csv::Writer::from_writer(vec![]))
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

    /// Hand out the rows written so far and start empty.
    fn take(&mut self) -> Vec<u8> {
        let w = std::mem::replace(&mut self.0, csv::Writer::from_writer(vec![]));
        w.into_inner().expect("flushing to memory cannot fail")
    }
}

/// A growing CSV file: header written at creation, rows appended in whole
/// batches.
struct Appender {
    path: PathBuf,
    file: File,
    pending: Table,
    /// Bytes in the file after the last flush.
    len: u64,
}

impl Appender {
    fn create(path: PathBuf, header: &str) -> Result<Self, IoError> {
        let wrap = |source| IoError::Write {
            path: path.clone(),
            source,
        };
        let mut file = File::create(&path).map_err(wrap)?;
        let head = Table::new(header).bytes().to_vec();
        file.write_all(&head).map_err(wrap)?;
        Ok(Self {
            file,
            path,
            pending: Table::rows(),
            len: head.len() as u64,
        })
    }

    /// Append the pending rows in one write; fsync if `sync`.
    fn flush(&mut self, sync: bool) -> Result<(), IoError> {
        let bytes = self.pending.take();
        let wrap = |source| IoError::Write {
            path: self.path.clone(),
            source,
        };
        if !bytes.is_empty() {
            self.file.write_all(&bytes).map_err(wrap)?;
            self.len += bytes.len() as u64;
        }
        if sync {
            self.file.sync_data().map_err(wrap)?;
        }
        Ok(())
    }
}

/// Writes the growing outputs (histories, snapshots): rows are appended at
/// every [`Recorder::flush`] (the loop calls it at each output time) and
/// synced to disk at most every `sync_every` seconds of wall time and at the
/// end.
pub struct Recorder {
    files: Option<[Appender; 2]>,
    dir: PathBuf,
    fields: Option<vtk::FieldWriter>,
    last_sync: std::time::Instant,
    /// Wall seconds between syncs to disk.
    pub sync_every: f64,
}

impl Recorder {
    /// A recorder writing `history.csv` and `shapes.csv` into `dir` (which
    /// must exist) when `has_bodies`; the files are created with their headers.
    pub fn new(dir: &Path, has_bodies: bool) -> Result<Self, IoError> {
        let files = if has_bodies {
            Some([
                Appender::create(dir.join("history.csv"), HISTORY_HEADER)?,
                Appender::create(dir.join("shapes.csv"), SHAPES_HEADER)?,
            ])
        } else {
            None
        };
        Ok(Self {
            files,
            dir: dir.to_path_buf(),
            fields: None,
            last_sync: std::time::Instant::now(),
            sync_every: 5.0,
        })
    }

    /// Add a history row.
    pub fn history(&mut self, row: &HistoryRow) {
        if let Some([h, _]) = &mut self.files {
            h.pending.row(row.fields());
        }
    }

    /// Add a snapshot of a body's outline (nodes in m).
    pub fn shape(&mut self, time_ms: f64, body: &str, nodes: &[[f64; 2]]) {
        let Some([_, s]) = &mut self.files else {
            return;
        };
        let t = format!("{time_ms:.6}");
        for (k, p) in nodes.iter().enumerate() {
            s.pending.row([
                t.clone(),
                body.to_string(),
                k.to_string(),
                format!("{:.6}", p[0] * 1e6),
                format!("{:.6}", p[1] * 1e6),
            ]);
        }
    }

    /// The writer of the ParaView field files of this run folder, made
    /// (with `fields/`) on first use.
    pub fn fields(&mut self) -> Result<&mut vtk::FieldWriter, IoError> {
        if self.fields.is_none() {
            self.fields = Some(vtk::FieldWriter::new(&self.dir)?);
        }
        Ok(self.fields.as_mut().expect("just made"))
    }

    /// Go on with the field files already in this run folder, `written`
    /// outputs of which belong to the state resumed from
    /// ([`vtk::FieldWriter::resume`]).
    pub fn resume_fields(&mut self, written: u64) -> Result<(), IoError> {
        self.fields = Some(vtk::FieldWriter::resume(&self.dir, written)?);
        Ok(())
    }

    /// Append what was recorded; sync to disk if `sync_every` has passed (or `force`).
    pub fn flush(&mut self, force: bool) -> Result<(), IoError> {
        let sync = force || self.last_sync.elapsed().as_secs_f64() >= self.sync_every;
        if let Some(files) = &mut self.files {
            for f in files {
                f.flush(sync)?;
            }
        }
        if sync {
            self.last_sync = std::time::Instant::now();
        }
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
        let names: Vec<_> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        // A folder that does not exist: an error, nothing left behind.
        assert!(atomic_write(&d.path().join("no/such/b.txt"), b"x").is_err());
    }

    /// One run at a time per folder; another run's outputs are refused
    /// unless forced (which removes only run files); the lock goes with the run.
    #[test]
    fn output_folder_is_claimed_once_and_old_outputs_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("run");
        let first = OutputDir::claim(&p, false).unwrap();
        assert!(matches!(
            OutputDir::claim(&p, false),
            Err(IoError::Locked { .. })
        ));
        std::fs::write(p.join("summary.json"), "{}").unwrap();
        std::fs::write(p.join("notes.txt"), "mine").unwrap();
        drop(first);
        assert!(!p.join(LOCK_FILE).exists());
        assert!(matches!(
            OutputDir::claim(&p, false),
            Err(IoError::NotEmpty { .. })
        ));
        let again = OutputDir::claim(&p, true).unwrap();
        assert!(!p.join("summary.json").exists() && p.join("notes.txt").exists());
        drop(again);
        // Field files count as a run's outputs; forced, they go, and their
        // folder with them when nothing else is in it.
        std::fs::create_dir(p.join("fields")).unwrap();
        std::fs::write(p.join("fields/flow_000000.vti"), "x").unwrap();
        std::fs::write(p.join("fields/notes.txt"), "mine").unwrap();
        assert!(matches!(
            OutputDir::claim(&p, false),
            Err(IoError::NotEmpty { found, .. }) if found == "field files (fields.pvd, fields/)"
        ));
        std::fs::write(p.join("fields.pvd"), "x").unwrap();
        drop(OutputDir::claim(&p, true).unwrap());
        assert!(!p.join("fields.pvd").exists() && !p.join("fields/flow_000000.vti").exists());
        // Not a run's file: kept, and its folder with it.
        assert!(p.join("fields/notes.txt").exists());
        std::fs::remove_file(p.join("fields/notes.txt")).unwrap();
        std::fs::write(p.join("fields/cell0_000000.vtp"), "x").unwrap();
        drop(OutputDir::claim(&p, true).unwrap());
        assert!(!p.join("fields").exists());
        // A stale lock of a process that does not exist is taken over.
        std::fs::write(p.join(LOCK_FILE), "pid 4294967294").unwrap();
        assert!(OutputDir::claim(&p, false).is_ok());
    }

    /// The growing files are parseable after every flush: whole rows only.
    #[test]
    fn recorder_appends_whole_rows() {
        let d = tempfile::tempdir().unwrap();
        let mut r = Recorder::new(d.path(), true).unwrap();
        let row = HistoryRow {
            body: "cell0".into(),
            ..Default::default()
        };
        r.history(&row);
        r.flush(false).unwrap();
        let text = std::fs::read_to_string(d.path().join("history.csv")).unwrap();
        assert_eq!(text.lines().count(), 2);
        r.history(&row);
        r.shape(0.5, "cell0", &[[1e-6, 2e-6]]);
        r.flush(true).unwrap();
        let text = std::fs::read_to_string(d.path().join("history.csv")).unwrap();
        assert_eq!(text.lines().count(), 3);
        assert!(text.ends_with('\n'));
        let shapes = std::fs::read_to_string(d.path().join("shapes.csv")).unwrap();
        assert_eq!(
            shapes,
            format!("{SHAPES_HEADER}\n0.500000,cell0,0,1.000000,2.000000\n")
        );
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

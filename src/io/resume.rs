//! Continuing a run's growing files (`--resume`): `history.csv` and
//! `shapes.csv` cut back to the lengths a checkpoint recorded, then appended
//! to as by a fresh [`Recorder`].

use super::{Appender, IoError, Recorder, Table};
use std::fs::OpenOptions;
use std::io::Seek as _;
use std::path::{Path, PathBuf};

impl Appender {
    /// Open an existing file to append to, cut back to its first `len` bytes
    /// (rows written after the checkpoint that recorded `len`); also the
    /// bytes cut.
    fn reopen(path: PathBuf, len: u64) -> Result<(Self, u64), IoError> {
        let wrap = |source| IoError::Write {
            path: path.clone(),
            source,
        };
        if !path.is_file() {
            return Err(IoError::Resume {
                path,
                message: "it is missing".into(),
            });
        }
        let mut file = OpenOptions::new().write(true).open(&path).map_err(wrap)?;
        let have = file.metadata().map_err(wrap)?.len();
        if have < len {
            return Err(IoError::Resume {
                path,
                message: format!(
                    "it has {have} bytes, fewer than the {len} the checkpoint recorded"
                ),
            });
        }
        file.set_len(len).map_err(wrap)?;
        file.sync_data().map_err(wrap)?;
        file.seek(std::io::SeekFrom::End(0)).map_err(wrap)?;
        Ok((
            Self {
                file,
                path,
                pending: Table::rows(),
                len,
            },
            have - len,
        ))
    }
}

impl Recorder {
    /// Continue the outputs of a run in `dir` (`--resume`): `history.csv`
    /// and `shapes.csv` cut back to `lengths` (bytes, as a checkpoint
    /// recorded them) and appended to; `None` for a run without bodies.
    /// Also the bytes cut from each (rows a killed run wrote after its
    /// last checkpoint).
    pub fn resume(dir: &Path, lengths: Option<[u64; 2]>) -> Result<(Self, [u64; 2]), IoError> {
        // A killed run may have left its atomic writes' temporaries.
        super::remove_stale_temps(dir);
        super::remove_stale_temps(&dir.join(super::vtk::FIELDS_DIR));
        let (files, cut) = match lengths {
            Some([h, s]) => {
                let (h, ch) = Appender::reopen(dir.join("history.csv"), h)?;
                let (s, cs) = Appender::reopen(dir.join("shapes.csv"), s)?;
                (Some([h, s]), [ch, cs])
            }
            None => (None, [0, 0]),
        };
        let rec = Self {
            files,
            dir: dir.to_path_buf(),
            fields: None,
            last_sync: std::time::Instant::now(),
            sync_every: 5.0,
        };
        Ok((rec, cut))
    }

    /// Byte lengths of `history.csv` and `shapes.csv` after the last flush
    /// (`None` without bodies).
    pub fn lengths(&self) -> Option<[u64; 2]> {
        self.files.as_ref().map(|[h, s]| [h.len, s.len])
    }
}

#[cfg(test)]
mod tests {
    use super::super::{HistoryRow, SHAPES_HEADER};
    use super::*;

    /// The temporaries of a killed writer go on resume; nothing else does.
    #[test]
    fn stale_temporaries_are_removed_and_nothing_else() {
        let d = tempfile::tempdir().unwrap();
        for f in [
            ".history.csv.123.4.tmp",
            ".flow_000016.vti.99.52.tmp",
            "keep.csv",
            ".hidden",
        ] {
            std::fs::write(d.path().join(f), b"x").unwrap();
        }
        assert_eq!(super::super::remove_stale_temps(d.path()), 2);
        let mut left: Vec<String> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, [".hidden", "keep.csv"]);
    }

    /// A resumed recorder cuts the files back to the recorded lengths and
    /// appends after them; a file shorter than recorded is refused.
    #[test]
    fn recorder_resumes_at_the_recorded_lengths() {
        let d = tempfile::tempdir().unwrap();
        let row = HistoryRow {
            body: "cell0".into(),
            ..Default::default()
        };
        let mut r = Recorder::new(d.path(), true).unwrap();
        r.history(&row);
        r.flush(true).unwrap();
        let lens = r.lengths().unwrap();
        let at_checkpoint = std::fs::read(d.path().join("history.csv")).unwrap();
        assert_eq!(lens[0], at_checkpoint.len() as u64);
        // Rows after the checkpoint (a killed run's), then the resume.
        r.history(&row);
        r.shape(1.0, "cell0", &[[0.0, 0.0]]);
        r.flush(true).unwrap();
        drop(r);
        let (mut r, cut) = Recorder::resume(d.path(), Some(lens)).unwrap();
        assert!(cut[0] > 0 && cut[1] > 0, "{cut:?}");
        assert_eq!(
            std::fs::read(d.path().join("history.csv")).unwrap(),
            at_checkpoint
        );
        r.history(&row);
        r.flush(true).unwrap();
        let text = std::fs::read_to_string(d.path().join("history.csv")).unwrap();
        assert_eq!(text.lines().count(), 3);
        assert_eq!(r.lengths().unwrap()[0], text.len() as u64);
        assert_eq!(
            std::fs::read_to_string(d.path().join("shapes.csv")).unwrap(),
            format!("{SHAPES_HEADER}\n")
        );
        drop(r);
        assert!(matches!(
            Recorder::resume(d.path(), Some([lens[0] + 10_000, lens[1]])),
            Err(IoError::Resume { .. })
        ));
        let (r, cut) = Recorder::resume(d.path(), None).unwrap();
        assert!(r.lengths().is_none() && cut == [0, 0]);
    }
}

//! The checkpoint file: a versioned, checksummed envelope around a
//! serialised payload (the simulation's state, defined by `simulation`).
//!
//! Layout (little-endian):
//!
//! | bytes | what |
//! | --- | --- |
//! | 16 | magic [`MAGIC`] |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 2 + n | crate version that wrote it (length, UTF-8) |
//! | 8 | hash of the resolved config it belongs to ([`config_hash`]) |
//! | 8 | payload length |
//! | n | payload ([`postcard`]: f64s as their 8 bytes, so they round-trip exactly) |
//! | 4 | CRC-32 of everything before it |
//!
//! [`write_checkpoint`] writes `checkpoint.bin` atomically
//! ([`super::atomic_write`]) after renaming the previous one to
//! `checkpoint.prev.bin`; [`read_checkpoint`] falls back to that one when
//! the newest is missing or damaged.

use super::{IoError, atomic_write};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// First bytes of a checkpoint file.
pub const MAGIC: &[u8; 16] = b"rbcflow-ckpt\0\r\n\x1a";
/// Version of the layout and of the payload's encoding.
pub const FORMAT_VERSION: u32 = 6;
/// The one older version read: format 5's payload is format 6's without its
/// last field, a list (the simulation's `reused_solves`), which
/// postcard writes as its length (a varint) and its items; [`decode`]
/// appends an empty one (the byte 0). A payload type read from format 5
/// must so end in a list it may find empty.
pub const PREVIOUS_FORMAT_VERSION: u32 = 5;
/// Name of the newest checkpoint in a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// Name of the one before it.
pub const PREVIOUS_FILE: &str = "checkpoint.prev.bin";

/// Why a checkpoint cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// No checkpoint file.
    #[error("no checkpoint in {dir} (neither {CHECKPOINT_FILE} nor {PREVIOUS_FILE})")]
    Missing {
        /// The run folder.
        dir: PathBuf,
    },
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not a checkpoint file (wrong magic).
    #[error("not an rbcflow checkpoint (bad magic bytes)")]
    Magic,
    /// Written in another format version.
    #[error(
        "checkpoint format version {found}, this build reads versions \
         {PREVIOUS_FORMAT_VERSION} and {FORMAT_VERSION} \
         (written by another build of rbcflow: run the case again from the start)"
    )]
    Version {
        /// The file's version.
        found: u32,
    },
    /// Shorter than its header says.
    #[error("truncated checkpoint ({len} bytes; the header asks for {need})")]
    Truncated {
        /// Bytes present.
        len: usize,
        /// Bytes needed.
        need: usize,
    },
    /// The checksum does not match: the file was damaged.
    #[error("damaged checkpoint: checksum {found:08x}, computed {computed:08x}")]
    Checksum {
        /// Stored checksum.
        found: u32,
        /// Checksum of the bytes.
        computed: u32,
    },
    /// The payload does not decode.
    #[error("checkpoint payload does not decode: {0}")]
    Payload(String),
    /// It belongs to another configuration.
    #[error(
        "the checkpoint belongs to another configuration (config hash {found:016x}, this run's {expected:016x})"
    )]
    Foreign {
        /// The checkpoint's config hash.
        found: u64,
        /// The config's.
        expected: u64,
    },
}

impl CheckpointError {
    /// Whether the file itself is damaged (so an older one may still serve),
    /// rather than missing or belonging elsewhere.
    pub fn is_damage(&self) -> bool {
        matches!(
            self,
            Self::Magic
                | Self::Version { .. }
                | Self::Truncated { .. }
                | Self::Checksum { .. }
                | Self::Payload(_)
        )
    }
}

/// What the envelope says besides the payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckpointHeader {
    /// Crate version that wrote it.
    pub crate_version: String,
    /// Hash of the resolved config.
    pub config_hash: u64,
}

/// 64-bit FNV-1a hash of `text` (the resolved config's TOML): stable across
/// builds and platforms.
pub fn config_hash(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The file bytes of a checkpoint of `payload` for the config of hash `config_hash`.
pub fn encode<T: Serialize>(config_hash: u64, payload: &T) -> Vec<u8> {
    let body = postcard::to_stdvec(payload).expect("the state serialises");
    let version = env!("CARGO_PKG_VERSION").as_bytes();
    let mut out = Vec::with_capacity(body.len() + 64);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(version.len() as u16).to_le_bytes());
    out.extend_from_slice(version);
    out.extend_from_slice(&config_hash.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&body);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// A cursor over the file bytes that reports truncation.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], CheckpointError> {
        let need = self.at.saturating_add(n);
        if need > self.bytes.len() {
            return Err(CheckpointError::Truncated {
                len: self.bytes.len(),
                need,
            });
        }
        let s = &self.bytes[self.at..need];
        self.at = need;
        Ok(s)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], CheckpointError> {
        Ok(self.take(N)?.try_into().expect("length checked"))
    }
}

/// Check and decode checkpoint bytes (magic, version, length, checksum,
/// payload); the config hash is returned, not checked.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<(CheckpointHeader, T), CheckpointError> {
    let mut r = Reader { bytes, at: 0 };
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(CheckpointError::Magic);
    }
    r.take(MAGIC.len())?;
    let found = u32::from_le_bytes(r.array()?);
    if found != FORMAT_VERSION && found != PREVIOUS_FORMAT_VERSION {
        return Err(CheckpointError::Version { found });
    }
    let format = found;
    let vlen = u16::from_le_bytes(r.array()?) as usize;
    let version = String::from_utf8_lossy(r.take(vlen)?).into_owned();
    let config_hash = u64::from_le_bytes(r.array()?);
    let plen = u64::from_le_bytes(r.array()?);
    let plen = usize::try_from(plen).unwrap_or(usize::MAX);
    let body = r.take(plen)?;
    let end = r.at;
    let found = u32::from_le_bytes(r.array()?);
    let computed = crc32fast::hash(&bytes[..end]);
    if found != computed {
        return Err(CheckpointError::Checksum { found, computed });
    }
    if r.at != bytes.len() {
        return Err(CheckpointError::Payload(format!(
            "{} bytes after the checksum",
            bytes.len() - r.at
        )));
    }
    let upgraded;
    let body = if format == PREVIOUS_FORMAT_VERSION {
        upgraded = [body, &[0u8]].concat();
        &upgraded[..]
    } else {
        body
    };
    let payload =
        postcard::from_bytes(body).map_err(|e| CheckpointError::Payload(e.to_string()))?;
    Ok((
        CheckpointHeader {
            crate_version: version,
            config_hash,
        },
        payload,
    ))
}

/// Write `bytes` as `dir/checkpoint.bin`, the old one (if any) renamed to
/// `checkpoint.prev.bin` first; atomic and synced.
pub fn write_checkpoint(dir: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let newest = dir.join(CHECKPOINT_FILE);
    if newest.exists() {
        let prev = dir.join(PREVIOUS_FILE);
        std::fs::rename(&newest, &prev).map_err(|source| IoError::Write { path: prev, source })?;
    }
    // atomic_write syncs the folder, and so the rename too.
    atomic_write(&newest, bytes)
}

/// A checkpoint read back: its header, payload, the file it came from, and
/// why the newest one was passed over, if it was.
#[derive(Debug)]
pub struct LoadedCheckpoint<T> {
    /// The envelope.
    pub header: CheckpointHeader,
    /// The payload.
    pub payload: T,
    /// The file it came from.
    pub path: PathBuf,
    /// Why `checkpoint.bin` was not used (the previous one was), if so.
    pub fell_back: Option<String>,
}

fn load_one<T: DeserializeOwned>(
    path: &Path,
    expected_hash: u64,
) -> Result<(CheckpointHeader, T), CheckpointError> {
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let (header, payload) = decode::<T>(&bytes)?;
    if header.config_hash != expected_hash {
        return Err(CheckpointError::Foreign {
            found: header.config_hash,
            expected: expected_hash,
        });
    }
    Ok((header, payload))
}

/// Read the newest usable checkpoint of `dir` for the config of hash
/// `expected_hash`: `checkpoint.bin`, or `checkpoint.prev.bin` when the
/// newest is missing or damaged. A foreign checkpoint is refused (no fall
/// back: the folder belongs to another run).
pub fn read_checkpoint<T: DeserializeOwned>(
    dir: &Path,
    expected_hash: u64,
) -> Result<LoadedCheckpoint<T>, CheckpointError> {
    let newest = dir.join(CHECKPOINT_FILE);
    let prev = dir.join(PREVIOUS_FILE);
    let first = if newest.exists() {
        match load_one::<T>(&newest, expected_hash) {
            Ok((header, payload)) => {
                return Ok(LoadedCheckpoint {
                    header,
                    payload,
                    path: newest,
                    fell_back: None,
                });
            }
            Err(e) if e.is_damage() || matches!(e, CheckpointError::Read { .. }) => e,
            Err(e) => return Err(e),
        }
    } else if prev.exists() {
        CheckpointError::Missing {
            dir: dir.to_path_buf(),
        }
    } else {
        return Err(CheckpointError::Missing {
            dir: dir.to_path_buf(),
        });
    };
    if !prev.exists() {
        return Err(first);
    }
    match load_one::<T>(&prev, expected_hash) {
        Ok((header, payload)) => Ok(LoadedCheckpoint {
            header,
            payload,
            path: prev,
            fell_back: Some(match first {
                CheckpointError::Missing { .. } => format!("{CHECKPOINT_FILE} is missing"),
                e => format!("{CHECKPOINT_FILE}: {e}"),
            }),
        }),
        // Report the newest file's problem: that is the one a user looks at.
        Err(_) => Err(first),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct State {
        x: Vec<f64>,
        n: u64,
        note: Option<String>,
    }

    fn state() -> State {
        State {
            x: vec![
                0.1,
                -0.0,
                f64::INFINITY,
                1e-310,
                f64::MIN_POSITIVE,
                1.0 / 3.0,
            ],
            n: 42,
            note: Some("cell0".into()),
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let bytes = encode(7, &state());
        let (h, s): (_, State) = decode(&bytes).unwrap();
        assert_eq!(h.config_hash, 7);
        assert_eq!(h.crate_version, env!("CARGO_PKG_VERSION"));
        for (a, b) in s.x.iter().zip(&state().x) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert_eq!(s, state());
        // NaN keeps its bits too.
        let nan = f64::from_bits(0x7ff8_0000_dead_beef);
        let (_, back): (_, f64) = decode(&encode(0, &nan)).unwrap();
        assert_eq!(back.to_bits(), nan.to_bits());
    }

    /// Format 5 is format 6 without the payload's last list: written as
    /// format 5 (the list dropped, header and checksum its own), it reads
    /// as the state with that list empty; format 4 is refused.
    #[test]
    fn a_format_5_checkpoint_reads_with_its_last_list_empty() {
        #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        struct V6 {
            s: State,
            added: Vec<Option<[f64; 2]>>,
        }
        let v6 = V6 {
            s: state(),
            added: vec![],
        };
        let old = |version: u32| {
            let mut b = encode(9, &v6);
            b.truncate(b.len() - 4);
            // The empty list is the payload's last byte.
            assert_eq!(b.pop(), Some(0));
            let at = MAGIC.len();
            b[at..at + 4].copy_from_slice(&version.to_le_bytes());
            let vlen = u16::from_le_bytes([b[at + 4], b[at + 5]]) as usize;
            let len_at = at + 6 + vlen + 8;
            let plen = u64::from_le_bytes(b[len_at..len_at + 8].try_into().unwrap()) - 1;
            b[len_at..len_at + 8].copy_from_slice(&plen.to_le_bytes());
            let crc = crc32fast::hash(&b);
            b.extend_from_slice(&crc.to_le_bytes());
            b
        };
        let (h, back): (_, V6) = decode(&old(PREVIOUS_FORMAT_VERSION)).unwrap();
        assert_eq!(h.config_hash, 9);
        assert_eq!(back, v6);
        let e = decode::<V6>(&old(4)).unwrap_err();
        assert!(matches!(e, CheckpointError::Version { found: 4 }), "{e}");
        // A list that is not empty stays: format 6 reads as written.
        let full = V6 {
            s: state(),
            added: vec![Some([1.0, 2.0]), None],
        };
        let (_, back): (_, V6) = decode(&encode(9, &full)).unwrap();
        assert_eq!(back, full);
    }

    #[test]
    fn every_flipped_byte_and_every_truncation_is_caught() {
        let bytes = encode(7, &state());
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x20;
            assert!(decode::<State>(&b).is_err(), "flip at {i} not seen");
        }
        for n in 0..bytes.len() {
            let e = decode::<State>(&bytes[..n]).unwrap_err();
            assert!(e.is_damage(), "{e}");
        }
        let mut b = bytes.clone();
        let k = b.len() - 10;
        b[k] ^= 1;
        assert!(matches!(
            decode::<State>(&b),
            Err(CheckpointError::Checksum { .. })
        ));
        assert!(matches!(
            decode::<State>(b"not a checkpoint at all"),
            Err(CheckpointError::Magic)
        ));
    }

    #[test]
    fn the_previous_checkpoint_is_kept_and_serves_when_the_newest_is_damaged() {
        let d = tempfile::tempdir().unwrap();
        let mut s = state();
        write_checkpoint(d.path(), &encode(9, &s)).unwrap();
        s.n = 43;
        write_checkpoint(d.path(), &encode(9, &s)).unwrap();
        let l: LoadedCheckpoint<State> = read_checkpoint(d.path(), 9).unwrap();
        assert_eq!((l.payload.n, l.fell_back.is_none()), (43, true));
        // Damage the newest: the previous one serves, and says why.
        let p = d.path().join(CHECKPOINT_FILE);
        let mut b = std::fs::read(&p).unwrap();
        b[30] ^= 0xff;
        std::fs::write(&p, &b).unwrap();
        let l: LoadedCheckpoint<State> = read_checkpoint(d.path(), 9).unwrap();
        assert_eq!(l.payload.n, 42);
        assert!(l.fell_back.unwrap().contains("damaged"));
        // Another config's checkpoint is refused outright.
        write_checkpoint(d.path(), &encode(9, &s)).unwrap();
        assert!(matches!(
            read_checkpoint::<State>(d.path(), 10),
            Err(CheckpointError::Foreign { .. })
        ));
        // Nothing there.
        let e = tempfile::tempdir().unwrap();
        assert!(matches!(
            read_checkpoint::<State>(e.path(), 9),
            Err(CheckpointError::Missing { .. })
        ));
        assert_eq!(config_hash("a"), 0xaf63_dc4c_8601_ec8c);
    }
}

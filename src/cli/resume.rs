//! `rbcflow run --resume DIR`: the pieces that differ from a fresh run (the
//! config from `DIR/config.toml`, the folder claimed as it is, the
//! checkpoint read and checked, the outputs cut back to it); the run itself
//! is `run`'s.

use super::CliError;
use crate::config::{Config, s_to_ms};
use crate::io::checkpoint::LoadedCheckpoint;
use crate::io::{IoError, OutputDir, Recorder};
use crate::simulation::checkpoint::load as load_checkpoint;
use crate::simulation::{Resumed, SimSnapshot};
use anyhow::Result;
use std::path::Path;

/// The only key `--set` may change on `--resume`.
const END_KEY: &str = "time.end_ms";

/// The run's config, `DIR/config.toml`, with only `--set time.end_ms=...`
/// applied: any other key would change the run, and is refused.
pub(super) fn load_config(dir: &Path, sets: &[String]) -> Result<Config> {
    for s in sets {
        let key = s.split_once('=').map_or(s.as_str(), |(k, _)| k).trim();
        if key != END_KEY {
            return Err(CliError::Input(format!(
                "--resume takes only `--set {END_KEY}=...` (to run further); `{key}` would \
                 change the run, whose config is {}",
                dir.join("config.toml").display()
            ))
            .into());
        }
    }
    let path = dir.join("config.toml");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        CliError::Input(format!(
            "cannot resume {}: cannot read {}: {e}",
            dir.display(),
            path.display()
        ))
    })?;
    Ok(Config::from_toml_with_overrides(&text, sets)?)
}

/// Claim the run folder (its lock) with its outputs kept.
pub(super) fn claim(dir: &Path) -> Result<OutputDir> {
    OutputDir::claim_to_resume(dir).map_err(|e| match e {
        IoError::Locked { .. } | IoError::Folder { .. } => CliError::Input(e.to_string()).into(),
        e => e.into(),
    })
}

/// The checkpoint to continue from (bad input when missing, damaged beyond
/// the previous one, foreign, or past the end).
pub(super) fn load(dir: &Path, config: &Config) -> Result<LoadedCheckpoint<SimSnapshot>> {
    load_checkpoint(dir, config)
        .map_err(|e| CliError::Input(format!("cannot resume {}: {e}", dir.display())).into())
}

/// The outputs cut back to the checkpoint, to append to.
pub(super) fn recorder(dir: &Path, l: &LoadedCheckpoint<SimSnapshot>) -> Result<Recorder> {
    let (rec, [h, s]) = Recorder::resume(dir, l.payload.outputs).map_err(|e| match e {
        IoError::Resume { .. } => {
            anyhow::Error::from(CliError::Input(format!("cannot resume: {e}")))
        }
        e => e.into(),
    })?;
    let mut rec = rec;
    if let Some(f) = l.payload.fields {
        rec.resume_fields(f.written)?;
    }
    if h + s > 0 {
        log!(
            "  cut {h} bytes of history.csv and {s} of shapes.csv written after the checkpoint \
             (or the row of the end, at no output time, that a longer run has not)"
        );
    }
    Ok(rec)
}

/// Say where the run goes on from.
pub(super) fn log_resume(l: &LoadedCheckpoint<SimSnapshot>) {
    if let Some(why) = &l.fell_back {
        log!(
            "  warning: {why}; using the previous checkpoint {}",
            l.path.display()
        );
    }
    if l.header.crate_version != env!("CARGO_PKG_VERSION") {
        log!(
            "  warning: the checkpoint was written by rbcflow {}, this is {}",
            l.header.crate_version,
            env!("CARGO_PKG_VERSION")
        );
    }
    let threads = rayon::current_num_threads();
    // One thread and two or more round differently (the two-band fluid step).
    if (l.payload.threads == 1) != (threads == 1) {
        log!(
            "  warning: the checkpoint was written on {} thread(s), this run has {threads}: \
             the rest of the run rounds differently from one that ran on",
            l.payload.threads
        );
    }
    log!(
        "  resuming from {} at t = {:.6} ms (step {})",
        l.path.display(),
        s_to_ms(l.payload.time),
        l.payload.lp.step
    );
}

/// The provenance's note of the resume, with the earlier run's provenance
/// (from `earlier`, the [`earlier_summary`] about to be replaced).
pub(super) fn provenance(
    l: &LoadedCheckpoint<SimSnapshot>,
    earlier: Option<&serde_json::Value>,
) -> Resumed {
    let earlier = earlier.and_then(|v| v.get("provenance").cloned());
    Resumed {
        checkpoint: l
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        time_ms: s_to_ms(l.payload.time),
        step: l.payload.lp.step,
        fell_back: l.fell_back.clone(),
        written_by: l.header.crate_version.clone(),
        earlier,
    }
}

/// Wall seconds the earlier calls of a resumed run spent in the time loop up
/// to the checkpoint: the `wall_seconds` of `earlier`, the
/// [`earlier_summary`] about to be replaced (itself the total of its
/// calls), scaled by the checkpoint's
/// share of the time that summary reached (1 when the earlier call stopped
/// at its checkpoint, as SIGTERM and SIGINT make it). 0 where that summary
/// is missing or unreadable, or the earlier call was killed before writing
/// its last one (it then says "running" with 0 s): the total is then a
/// lower bound.
pub(super) fn earlier_wall_seconds(
    l: &LoadedCheckpoint<SimSnapshot>,
    earlier: Option<&serde_json::Value>,
) -> f64 {
    let Some(v) = earlier else {
        return 0.0;
    };
    let get = |k: &str| v.get(k).and_then(|x| x.as_f64()).filter(|x| x.is_finite());
    match (get("wall_seconds"), get("time_ms")) {
        (Some(w), Some(t)) if w > 0.0 && t > 0.0 => w * (s_to_ms(l.payload.time) / t).min(1.0),
        _ => 0.0,
    }
}

/// `DIR/summary.json` as written by the call a resume continues, if it
/// reads (read once, before the resumed call replaces it).
pub(super) fn earlier_summary(dir: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

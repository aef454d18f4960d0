//! Reading a run folder back: `history.csv`, `shapes.csv`, `summary.json`
//! and `config.toml` into [`BodySeries`] and the facts the classification
//! needs. Reads runs of older versions too (unknown columns and keys are
//! ignored; a missing `shapes.csv` gives series without outlines).

use crate::diagnostics::classify::{ClassifyContext, Health};
use crate::diagnostics::series::{BodyKind, BodySeries, Snapshot};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A cell's wall contact reach (grid spacings): its 4-point kernel's
/// support reaches 2h, so nearer a wall the wall's no-slip rows take part
/// of its spread force.
const CELL_CONTACT_REACH_H: f64 = 2.0;

/// Errors reading a run folder.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// A file is missing or unreadable.
    #[error("cannot read {path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
}

fn file_err(path: &Path, message: impl std::fmt::Display) -> ReadError {
    ReadError::File {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

/// A run folder's outputs.
#[derive(Debug, Clone)]
pub struct RunData {
    /// The folder.
    pub dir: PathBuf,
    /// Case name (`summary.json`, else `config.toml`, else the folder name).
    pub case: String,
    /// `config.toml` as a TOML table (empty when absent).
    pub config: toml::Table,
    /// `summary.json` (null when absent).
    pub summary: serde_json::Value,
    /// One series per body, in the order of first appearance.
    pub bodies: Vec<BodySeries>,
}

impl RunData {
    /// A number from `config.toml` by dotted path (`channel.height_um`,
    /// `particle.0.motion` is not a number: see [`RunData::config_str`]).
    pub fn config_f64(&self, key: &str) -> Option<f64> {
        let v = lookup(&self.config, key)?;
        v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
    }

    /// A string from `config.toml` by dotted path.
    pub fn config_str(&self, key: &str) -> Option<String> {
        lookup(&self.config, key)?.as_str().map(str::to_string)
    }

    /// Channel height (um): `config.toml`, else the paper's 10 um.
    pub fn channel_height_um(&self) -> f64 {
        self.config_f64("channel.height_um").unwrap_or(10.0)
    }

    /// Grid spacing (um).
    pub fn h_um(&self) -> f64 {
        1.0 / self.config_f64("channel.cells_per_um").unwrap_or(6.4)
    }

    /// The classification context of body `index` (its health from the
    /// series and `summary.json`).
    pub fn context(&self, index: usize) -> ClassifyContext {
        let s = &self.bodies[index];
        let height = self.channel_height_um();
        let area_drift = match s.area_um2.first() {
            Some(&a0) if a0 > 0.0 => s
                .area_um2
                .iter()
                .map(|a| (a / a0 - 1.0).abs() * 100.0)
                .fold(0.0, f64::max),
            _ => 0.0,
        };
        let gap = s
            .shapes
            .iter()
            .flat_map(|snap| snap.nodes_um.iter())
            .map(|p| p[1].min(height - p[1]))
            .fold(f64::INFINITY, f64::min);
        let summary_gap = self.summary.get("min_wall_gap_um").and_then(|v| v.as_f64());
        let kind_index = s
            .name
            .trim_start_matches(|c: char| c.is_ascii_alphabetic())
            .to_string();
        let horizontal = s.kind == BodyKind::Particle
            && self
                .config_str(&format!("particle.{kind_index}.motion"))
                .as_deref()
                == Some("horizontal");
        let reach_h = if s.kind == BodyKind::Particle {
            let key = |k: &str| format!("particle.{kind_index}.{k}");
            let range = self
                .config_f64(&key("wall_repulsion_range_h"))
                .unwrap_or(crate::config::WALL_RANGE_H_DEFAULT);
            // The lubrication is the constraint coupling's (the default).
            let lubricated = self.config_str(&key("lubrication")).as_deref() != Some("off")
                && self.config_str(&key("coupling")).as_deref() != Some("projection");
            let cutoff = self
                .config_f64(&key("lubrication_cutoff_h"))
                .unwrap_or(crate::config::LUBRICATION_CUTOFF_H_DEFAULT);
            if lubricated { range.max(cutoff) } else { range }
        } else {
            CELL_CONTACT_REACH_H
        };
        ClassifyContext {
            channel_height_um: height,
            h_um: self.h_um(),
            contact_reach_um: reach_h * self.h_um(),
            horizontal,
            health: Health {
                status: self
                    .summary
                    .get("status")
                    .and_then(|v| v.as_str())
                    .unwrap_or("unknown")
                    .to_string(),
                area_drift_percent: area_drift,
                min_wall_gap_um: summary_gap.or(gap.is_finite().then_some(gap)),
                relative_divergence: self
                    .summary
                    .get("relative_divergence")
                    .and_then(|v| v.as_f64()),
                // Decided by the classification, which knows the rule.
                wall_contact: false,
            },
        }
    }
}

fn lookup<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = match v {
            toml::Value::Table(t) => t.get(p)?,
            toml::Value::Array(a) => a.get(p.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(v)
}

/// Read a run folder (it must hold `history.csv`).
pub fn read_run(dir: &Path) -> Result<RunData, ReadError> {
    let hist = dir.join("history.csv");
    let mut bodies = read_history(&hist)?;
    let shapes = dir.join("shapes.csv");
    if shapes.exists() {
        let mut snaps = read_shapes(&shapes)?;
        for b in &mut bodies {
            if let Some(s) = snaps.remove(&b.name) {
                b.shapes = s;
            }
        }
    }
    let config = match std::fs::read_to_string(dir.join("config.toml")) {
        Ok(text) => toml::from_str(&text).map_err(|e| file_err(&dir.join("config.toml"), e))?,
        Err(_) => toml::Table::new(),
    };
    let summary = match std::fs::read_to_string(dir.join("summary.json")) {
        Ok(text) => {
            serde_json::from_str(&text).map_err(|e| file_err(&dir.join("summary.json"), e))?
        }
        Err(_) => serde_json::Value::Null,
    };
    let case = summary
        .get("case")
        .and_then(|v| v.as_str())
        .map(str::to_string)
        .or_else(|| {
            lookup(&config, "case.name")
                .and_then(|v| v.as_str())
                .map(str::to_string)
        })
        .unwrap_or_else(|| {
            dir.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
    Ok(RunData {
        dir: dir.to_path_buf(),
        case,
        config,
        summary,
        bodies,
    })
}

fn column(headers: &csv::StringRecord, name: &str) -> Option<usize> {
    headers.iter().position(|h| h == name)
}

fn number(rec: &csv::StringRecord, i: Option<usize>) -> f64 {
    i.and_then(|i| rec.get(i))
        .and_then(|s| s.trim().parse::<f64>().ok())
        .unwrap_or(f64::NAN)
}

/// `history.csv` into one series per body (cells' angles unwrapped).
pub fn read_history(path: &Path) -> Result<Vec<BodySeries>, ReadError> {
    let mut rdr = csv::Reader::from_path(path).map_err(|e| file_err(path, e))?;
    let headers = rdr.headers().map_err(|e| file_err(path, e))?.clone();
    let need =
        |n: &str| column(&headers, n).ok_or_else(|| file_err(path, format!("no `{n}` column")));
    let (it, ib, iy) = (need("time_ms")?, need("body")?, need("y_um")?);
    let (ix, ia) = (column(&headers, "x_um"), column(&headers, "angle_deg"));
    let iarea = column(&headers, "area_um2");
    let (ivx, ivy) = (column(&headers, "vx_m_s"), column(&headers, "vy_m_s"));
    let iw = column(&headers, "angular_velocity_rad_s");
    let mut bodies: Vec<BodySeries> = Vec::new();
    for rec in rdr.records() {
        // A run killed mid-write leaves at most a partial last row: stop there.
        let Ok(rec) = rec else { break };
        if rec.len() != headers.len() {
            break;
        }
        let name = rec.get(ib).unwrap_or("");
        let k = match bodies.iter().position(|b| b.name == name) {
            Some(k) => k,
            None => {
                bodies.push(BodySeries::new(name));
                bodies.len() - 1
            }
        };
        let b = &mut bodies[k];
        b.time_ms.push(number(&rec, Some(it)));
        b.x_um.push(number(&rec, ix));
        b.y_um.push(number(&rec, Some(iy)));
        b.angle_deg.push(number(&rec, ia));
        b.area_um2.push(number(&rec, iarea));
        b.vx_m_s.push(number(&rec, ivx));
        b.vy_m_s.push(number(&rec, ivy));
        b.omega_rad_s.push(number(&rec, iw));
    }
    for b in &mut bodies {
        if b.kind == BodyKind::Cell {
            b.unwrap_axis_angle();
        }
    }
    Ok(bodies)
}

/// `shapes.csv` into outlines per body.
pub fn read_shapes(path: &Path) -> Result<BTreeMap<String, Vec<Snapshot>>, ReadError> {
    let mut rdr = csv::Reader::from_path(path).map_err(|e| file_err(path, e))?;
    let headers = rdr.headers().map_err(|e| file_err(path, e))?.clone();
    let need =
        |n: &str| column(&headers, n).ok_or_else(|| file_err(path, format!("no `{n}` column")));
    let (it, ib, ix, iy) = (
        need("time_ms")?,
        need("body")?,
        need("x_um")?,
        need("y_um")?,
    );
    let mut out: BTreeMap<String, Vec<Snapshot>> = BTreeMap::new();
    for rec in rdr.records() {
        let Ok(rec) = rec else { break };
        if rec.len() != headers.len() {
            break;
        }
        let t = number(&rec, Some(it));
        let list = out
            .entry(rec.get(ib).unwrap_or("").to_string())
            .or_default();
        let p = [number(&rec, Some(ix)), number(&rec, Some(iy))];
        match list.last_mut() {
            Some(s) if s.time_ms == t => s.nodes_um.push(p),
            _ => list.push(Snapshot {
                time_ms: t,
                nodes_um: vec![p],
            }),
        }
    }
    Ok(out)
}

/// Classify every body of the run in `dir`.
pub fn classify_run(
    dir: &Path,
) -> Result<(RunData, Vec<crate::diagnostics::classify::Classification>), ReadError> {
    let run = read_run(dir)?;
    let out = (0..run.bodies.len())
        .map(|k| crate::diagnostics::classify::classify(&run.bodies[k], &run.context(k)))
        .collect();
    Ok((run, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The contact reach comes from the run's own contact keys: the
    /// off-centre biconcave body passing 0.27–0.29 um from the wall is in
    /// wall contact with the default reach (2h = 0.3125 um at 6.4
    /// cells/um, `i22-offc-biconcave-cycle`) and not with range and
    /// lubrication cutoff at 1h (0.156 um, `i23-offc-biconcave-contact128`),
    /// where the old fixed 2h flagged both. Bounds: the reach exact to
    /// rounding (1e-12 um).
    #[test]
    fn the_contact_reach_is_the_runs_own() {
        let runs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/runs");
        for (name, reach_h, contact) in [
            ("i22-offc-biconcave-cycle", 2.0, true),
            ("i23-offc-biconcave-contact128", 1.0, false),
        ] {
            let (run, c) = classify_run(&runs.join(name)).expect("read docs/runs");
            let ctx = run.context(0);
            assert!(
                (ctx.contact_reach_um - reach_h * ctx.h_um).abs() < 1e-12,
                "{name}: {ctx:?}"
            );
            let gap = ctx.health.min_wall_gap_um.expect("a gap");
            assert!(gap > 0.25 && gap < 0.30, "{name}: gap {gap}");
            assert_eq!(c[0].health.wall_contact, contact, "{name}: {:?}", c[0]);
        }
    }
}

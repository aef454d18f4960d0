//! The sweep spec file (TOML): a base config, fixed overrides, and axes
//! whose values combine into points.
//!
//! ```toml
//! [sweep]
//! name = "regime-map"
//! base = "rbc-center-s0.481-kb1"      # a preset, or base_config = "case.toml"
//! combine = "cross"                    # or "zip"
//! set = ["time.end_ms=30"]             # fixed overrides (optional)
//! [axes]
//! "cell.0.bending_multiple" = [0.1, 1, 10, 100]
//! "cell.0.swelling_ratio" = { from = 0.45, to = 0.95, step = 0.05 }
//! "channel.height_um" = { values = [10, 20] }
//! "fluid.max_velocity_m_s" = { from = 0.01, to = 1, count = 3, scale = "log" }
//! ```
//!
//! The axes keep their order in the file (read through the keys' positions
//! in the text): with `cross` the first axis varies slowest.

use super::SweepError;
use crate::config::Config;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Most points a sweep may have.
pub const MAX_POINTS: usize = 100_000;

/// Most values one range axis may produce.
const MAX_AXIS_VALUES: usize = MAX_POINTS;

/// How the axes combine into points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Every combination (the Cartesian product; first axis slowest).
    #[default]
    Cross,
    /// The i-th values of all axes together (all axes of one length).
    Zip,
}

/// Where the points' config starts from.
#[derive(Debug, Clone, PartialEq)]
pub enum Base {
    /// A built-in case (`rbcflow presets`).
    Preset(String),
    /// A config file (absolute, or relative to the working folder once
    /// resolved against the spec's folder).
    File(PathBuf),
}

/// One axis: a config key and its values (TOML scalars).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Dotted key as `--set` takes it (`cell.0.swelling_ratio`).
    pub key: String,
    /// Its values, in order.
    pub values: Vec<toml::Value>,
}

/// A parsed sweep spec.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// Sweep name (default output folder `sweeps/<name>`).
    pub name: String,
    /// The base config.
    pub base: Base,
    /// How the axes combine.
    pub combine: Combine,
    /// Overrides for every point, before the point's own.
    pub sets: Vec<String>,
    /// The axes in file order.
    pub axes: Vec<Axis>,
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// 0-based index (the Slurm array task id).
    pub index: usize,
    /// Folder name, from its values (`bending_multiple=0.1,swelling_ratio=0.45`).
    pub name: String,
    /// The point's `(key, value)` pairs, one per axis.
    pub values: Vec<(String, toml::Value)>,
}

impl Point {
    /// The point's own overrides as `--set` strings (`key=VALUE`).
    pub fn overrides(&self) -> Vec<String> {
        self.values
            .iter()
            .map(|(k, v)| format!("{k}={}", value_text(v)))
            .collect()
    }
}

/// A value as TOML text (`0.45`, `10`, `"explicit"`, `true`).
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => float_text(*f),
        other => other.to_string(),
    }
}

/// A float as the shortest TOML text that reads back to it (`1.0`,
/// `0.45`, `1e-7`).
fn float_text(f: f64) -> String {
    if f.is_nan() {
        "nan".into()
    } else if f.is_infinite() {
        if f > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        // Debug prints `1e-7`, `1e20`, `0.45`, `1.0`: TOML reads them all.
        format!("{f:?}")
    }
}

/// A value for a folder name: numbers without a trailing `.0`.
fn value_label(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    sweep: RawSweep,
    #[serde(default)]
    axes: BTreeMap<String, toml::Spanned<RawAxis>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    name: String,
    base: Option<String>,
    base_config: Option<String>,
    #[serde(default)]
    combine: Combine,
    #[serde(default)]
    set: Vec<String>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawAxis {
    List(Vec<toml::Value>),
    Table(RawAxisTable),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAxisTable {
    values: Option<Vec<toml::Value>>,
    from: Option<f64>,
    to: Option<f64>,
    step: Option<f64>,
    count: Option<usize>,
    scale: Option<String>,
}

fn spec_err(key: impl Into<String>, message: impl Into<String>) -> SweepError {
    SweepError::Spec {
        key: key.into(),
        message: message.into(),
    }
}

/// Round to 12 significant digits (range values without float drift:
/// `0.45 + 10 * 0.05` is `0.95`).
pub fn round12(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

impl RawAxisTable {
    fn values(self, key: &str) -> Result<Vec<toml::Value>, SweepError> {
        let k = format!("axes.\"{key}\"");
        match (self.values, self.from, self.to) {
            (Some(v), None, None) if self.step.is_none() && self.count.is_none() => Ok(v),
            (None, Some(from), Some(to)) => {
                if !from.is_finite() || !to.is_finite() {
                    return Err(spec_err(k, "`from` and `to` must be finite"));
                }
                let nums = match (self.step, self.count) {
                    (Some(step), None) => {
                        if self.scale.is_some() {
                            return Err(spec_err(k, "`scale` goes with `count`, not `step`"));
                        }
                        step_range(&k, from, to, step)?
                    }
                    (None, Some(count)) => count_range(&k, from, to, count, self.scale.as_deref())?,
                    _ => {
                        return Err(spec_err(
                            k,
                            "a range takes `from`, `to` and one of `step` or `count`",
                        ));
                    }
                };
                Ok(nums.into_iter().map(toml::Value::Float).collect())
            }
            _ => Err(spec_err(
                k,
                "an axis is a list of values, `{ values = [...] }`, `{ from, to, step }` or \
                 `{ from, to, count[, scale = \"log\"] }`",
            )),
        }
    }
}

/// `from, from + step, ...` up to `to` inclusive (to a 1e-9 step tolerance).
fn step_range(k: &str, from: f64, to: f64, step: f64) -> Result<Vec<f64>, SweepError> {
    if !(step.is_finite() && step != 0.0) || (to - from) * step < 0.0 {
        return Err(spec_err(
            k,
            format!("`step` = {step} must be finite, non-zero and lead from {from} to {to}"),
        ));
    }
    let n = ((to - from) / step + 1e-9).floor();
    if n + 1.0 > MAX_AXIS_VALUES as f64 {
        return Err(spec_err(
            k,
            format!(
                "the range has {} values: at most {MAX_AXIS_VALUES}",
                n + 1.0
            ),
        ));
    }
    Ok((0..=n as usize)
        .map(|i| round12(from + i as f64 * step))
        .collect())
}

/// `count` values from `from` to `to` (both included), evenly or
/// logarithmically spaced.
fn count_range(
    k: &str,
    from: f64,
    to: f64,
    count: usize,
    scale: Option<&str>,
) -> Result<Vec<f64>, SweepError> {
    if !(1..=MAX_AXIS_VALUES).contains(&count) {
        return Err(spec_err(
            k,
            format!("`count` = {count}: allowed range [1, {MAX_AXIS_VALUES}]"),
        ));
    }
    let log = match scale {
        None | Some("linear") => false,
        Some("log") => true,
        Some(s) => {
            return Err(spec_err(
                k,
                format!("`scale` = {s:?}: allowed values \"linear\", \"log\""),
            ));
        }
    };
    if log && !(from > 0.0 && to > 0.0) {
        return Err(spec_err(k, "a log scale needs `from` and `to` > 0"));
    }
    if count == 1 {
        return Ok(vec![from]);
    }
    let last = (count - 1) as f64;
    Ok((0..count)
        .map(|i| match i {
            0 => from,
            i if i == count - 1 => to,
            i if log => round12(from * (to / from).powf(i as f64 / last)),
            i => round12(from + (to - from) * i as f64 / last),
        })
        .collect())
}

impl SweepSpec {
    /// Read a spec file; a `base_config` is resolved against its folder.
    pub fn read(path: &Path) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|e| SweepError::File {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let mut spec = Self::parse(&text)?;
        if let Base::File(f) = &mut spec.base
            && f.is_relative()
        {
            *f = path.parent().unwrap_or(Path::new("")).join(&*f);
        }
        Ok(spec)
    }

    /// Parse spec text (a relative `base_config` is left as written).
    pub fn parse(text: &str) -> Result<Self, SweepError> {
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            spec_err("", format!("not a valid sweep spec: {msg}"))
        })?;
        let s = raw.sweep;
        if s.name.is_empty()
            || !s
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '+'))
            || s.name.starts_with('.')
        {
            return Err(spec_err(
                "sweep.name",
                format!(
                    "= {:?}: letters, digits, '-', '_', '.', '+' (it names sweeps/<name>), not \
                     starting with '.'",
                    s.name
                ),
            ));
        }
        let base = match (s.base, s.base_config) {
            (Some(p), None) => Base::Preset(p),
            (None, Some(f)) => Base::File(PathBuf::from(f)),
            _ => {
                return Err(spec_err(
                    "sweep.base",
                    "give exactly one of `base` (a preset) and `base_config` (a file)",
                ));
            }
        };
        // File order: the axes sorted by where their values stand in the text.
        let mut axes: Vec<(usize, String, RawAxis)> = raw
            .axes
            .into_iter()
            .map(|(k, v)| (v.span().start, k, v.into_inner()))
            .collect();
        axes.sort_by_key(|a| a.0);
        let mut out = Vec::with_capacity(axes.len());
        for (_, key, raw) in axes {
            let values = match raw {
                RawAxis::List(v) => v,
                RawAxis::Table(t) => t.values(&key)?,
            };
            if values.is_empty() {
                return Err(spec_err(format!("axes.\"{key}\""), "an axis needs values"));
            }
            if let Some(bad) = values.iter().find(|v| {
                !matches!(
                    v,
                    toml::Value::Float(_)
                        | toml::Value::Integer(_)
                        | toml::Value::String(_)
                        | toml::Value::Boolean(_)
                )
            }) {
                return Err(spec_err(
                    format!("axes.\"{key}\""),
                    format!("`{bad}`: axis values are numbers, strings or booleans"),
                ));
            }
            out.push(Axis { key, values });
        }
        if out.is_empty() {
            return Err(spec_err("axes", "a sweep needs at least one axis"));
        }
        Ok(Self {
            name: s.name,
            base,
            combine: s.combine,
            sets: s.set,
            axes: out,
        })
    }

    /// The number of points (bounded by [`MAX_POINTS`]).
    pub fn count(&self) -> Result<usize, SweepError> {
        let lens: Vec<usize> = self.axes.iter().map(|a| a.values.len()).collect();
        let n = match self.combine {
            Combine::Cross => lens
                .iter()
                .try_fold(1usize, |acc, &l| acc.checked_mul(l))
                .unwrap_or(usize::MAX),
            Combine::Zip => {
                if let Some(a) = self.axes.iter().find(|a| a.values.len() != lens[0]) {
                    return Err(spec_err(
                        format!("axes.\"{}\"", a.key),
                        format!(
                            "combine = \"zip\" needs axes of one length: `{}` has {}, `{}` has {}",
                            self.axes[0].key,
                            lens[0],
                            a.key,
                            a.values.len()
                        ),
                    ));
                }
                lens[0]
            }
        };
        if n > MAX_POINTS {
            return Err(spec_err(
                "axes",
                format!("the sweep has {n} points: at most {MAX_POINTS}"),
            ));
        }
        Ok(n)
    }

    /// The points, in order.
    pub fn points(&self) -> Result<Vec<Point>, SweepError> {
        let n = self.count()?;
        let labels = self.axis_labels();
        let mut used = std::collections::HashSet::new();
        let mut points = Vec::with_capacity(n);
        for index in 0..n {
            let picks: Vec<usize> = match self.combine {
                Combine::Zip => vec![index; self.axes.len()],
                Combine::Cross => {
                    let mut rest = index;
                    let mut picks = vec![0; self.axes.len()];
                    for (k, a) in self.axes.iter().enumerate().rev() {
                        picks[k] = rest % a.values.len();
                        rest /= a.values.len();
                    }
                    picks
                }
            };
            let values: Vec<(String, toml::Value)> = self
                .axes
                .iter()
                .zip(&picks)
                .map(|(a, &i)| (a.key.clone(), a.values[i].clone()))
                .collect();
            let mut name = values
                .iter()
                .zip(&labels)
                .map(|((_, v), l)| format!("{l}={}", safe(&value_label(v))))
                .collect::<Vec<_>>()
                .join(",");
            if name.len() > 180 {
                // ASCII only (`safe`): any byte is a character boundary.
                name.truncate(180);
            }
            if !used.insert(name.clone()) {
                name = format!("{name}-{index}");
                used.insert(name.clone());
            }
            points.push(Point {
                index,
                name,
                values,
            });
        }
        Ok(points)
    }

    /// Each axis's label in folder names: the last key component, or the
    /// whole key where two axes share their last component.
    pub fn axis_labels(&self) -> Vec<String> {
        let last = |k: &str| k.rsplit('.').next().unwrap_or(k).to_string();
        self.axes
            .iter()
            .map(|a| {
                let l = last(&a.key);
                let shared = self.axes.iter().filter(|b| last(&b.key) == l).count() > 1;
                safe(if shared { &a.key } else { &l })
            })
            .collect()
    }

    /// The base config's TOML text.
    pub fn base_text(&self) -> Result<String, SweepError> {
        match &self.base {
            Base::Preset(p) => crate::presets::get(p).map(|c| c.to_toml()).ok_or_else(|| {
                spec_err(
                    "sweep.base",
                    format!(
                        "unknown preset `{p}`; `rbcflow presets` lists them: {}",
                        crate::presets::names().join(", ")
                    ),
                )
            }),
            Base::File(f) => std::fs::read_to_string(f).map_err(|e| SweepError::File {
                path: f.clone(),
                message: e.to_string(),
            }),
        }
    }

    /// Every override of `point`: the fixed ones, then the point's own.
    pub fn sets_of(&self, point: &Point) -> Vec<String> {
        let mut s = self.sets.clone();
        s.extend(point.overrides());
        s
    }

    /// The config of `point` (base + fixed sets + the point's values),
    /// read through [`Config::from_toml_with_overrides`]: a bad key or
    /// value is an error naming the key and the point.
    pub fn config_of(&self, base_text: &str, point: &Point) -> Result<Config, SweepError> {
        Config::from_toml_with_overrides(base_text, &self.sets_of(point)).map_err(|source| {
            SweepError::Point {
                index: point.index,
                name: point.name.clone(),
                source,
            }
        })
    }
}

/// Keep letters, digits and `-_.+=`; anything else becomes `_`.
fn safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '+' | '=') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
#[path = "spec_tests.rs"]
mod tests;

//! `rbcflow sweep --slurm` and `--collect`: the array job script and the
//! results (the mechanics in [`crate::sweep::slurm`],
//! [`crate::sweep::collect`] and [`crate::io::plots::regime_map`]).

use super::CliError;
use super::sweep::{SweepArgs, sweep_err};
use crate::io::plots::Format;
use crate::io::plots::regime_map::{self, MapAxis, MapPoint};
use crate::io::{atomic_write, ensure_dir, write_json};
use crate::sweep::collect::{Table, escape};
use crate::sweep::slurm::{self, SlurmJob};
use crate::sweep::{Layout, Point, PointsFile, SweepSpec, check_points, hms};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// `--collect`: `OUT/table.csv`, `table.json`, the regime map(s) and
/// `map.html`.
pub(super) fn collect(spec: &SweepSpec, points: &[Point], layout: &Layout) -> Result<i32> {
    PointsFile::of(spec, points)
        .write_checked(layout)
        .map_err(sweep_err)?;
    let table = crate::sweep::collect::collect(spec, points, layout);
    atomic_write(&layout.out.join("table.csv"), table.csv().as_bytes())?;
    write_json(&layout.out.join("table.json"), &table.json())?;
    let maps = maps(spec, &table, &layout.out)?;
    let mut html = format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>sweep {0}</title>\n\
         <style>body{{font-family:sans-serif}} table{{border-collapse:collapse;font-size:12px}} \
         td,th{{border:1px solid #ccc;padding:2px 5px}}</style></head><body>\n<h1>sweep {0}</h1>\n",
        escape(&spec.name)
    );
    for svg in &maps {
        let text = std::fs::read_to_string(svg)
            .with_context(|| format!("cannot read {}", svg.display()))?;
        // The SVG inline, without its XML declaration.
        let start = text.find("<svg").unwrap_or(0);
        html.push_str(&format!("<div>{}</div>\n", &text[start..]));
    }
    html.push_str(&table.html());
    html.push_str("</body></html>\n");
    atomic_write(&layout.out.join("map.html"), html.as_bytes())?;
    let done = table
        .rows
        .iter()
        .filter(|r| r.status == "completed")
        .count();
    log!(
        "sweep {}: {} rows ({} completed); wrote table.csv, table.json, {} map(s), map.html in {}",
        spec.name,
        table.rows.len(),
        done,
        maps.len(),
        layout.out.display()
    );
    Ok(0)
}

/// The regime maps over the first two axes: one, or one per value of the
/// further axes (`map-<values>.svg`). Returns the SVGs.
fn maps(spec: &SweepSpec, table: &Table, out: &Path) -> Result<Vec<PathBuf>> {
    let axis = |k: usize| {
        spec.axes.get(k).map(|a| {
            let mut values: Vec<toml::Value> = Vec::new();
            for v in &a.values {
                if !values.contains(v) {
                    values.push(v.clone());
                }
            }
            MapAxis {
                label: a.key.clone(),
                values,
            }
        })
    };
    let Some(x) = axis(0) else { return Ok(vec![]) };
    let y = axis(1);
    // Group the rows by the values of the axes after the first two (the
    // first body of each point).
    let mut groups: Vec<(String, Vec<MapPoint>)> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for r in &table.rows {
        if !seen.insert(r.index) {
            continue;
        }
        let key = r
            .values
            .iter()
            .zip(&table.labels)
            .skip(2)
            .map(|(v, l)| format!("{l}={}", crate::sweep::spec::value_text(v)))
            .collect::<Vec<_>>()
            .join(",");
        let p = MapPoint {
            x: r.values[0].clone(),
            y: r.values.get(1).cloned(),
            label: r.map_label(),
        };
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(p),
            None => groups.push((key, vec![p])),
        }
    }
    let mut svgs = Vec::new();
    for (key, pts) in &groups {
        let safe: String = key
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-_.+=,".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let stem = if key.is_empty() {
            out.join("map")
        } else {
            out.join(format!("map-{safe}"))
        };
        let title = if key.is_empty() {
            format!("sweep {}: outcomes", spec.name)
        } else {
            format!("sweep {}: outcomes at {key}", spec.name)
        };
        svgs.push(regime_map::draw(
            &stem,
            &title,
            &x,
            y.as_ref(),
            pts,
            Format::Svg,
        )?);
        regime_map::draw(&stem, &title, &x, y.as_ref(), pts, Format::Png)?;
    }
    Ok(svgs)
}

/// An absolute path (the folder made first where it must exist).
fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("cannot make {} absolute", p.display()))
}

/// `--slurm`: check every point, write `OUT/sweep.sbatch` (and
/// `points.json`); with `--submit` hand it to `sbatch`.
pub(super) fn slurm(
    args: &SweepArgs,
    spec: &SweepSpec,
    base: &str,
    points: &[Point],
    layout: &Layout,
) -> Result<i32> {
    let time_given = match &args.time_per_run {
        Some(t) => Some(slurm::parse_time(t).map_err(sweep_err)?),
        None => None,
    };
    if args.max_concurrent == Some(0) {
        return Err(CliError::Input("`--max-concurrent` must be at least 1".into()).into());
    }
    let (mut wall, mut bytes) = (0.0f64, 0.0f64);
    let all: Vec<&Point> = points.iter().collect();
    for cost in check_points(spec, base, &all).map_err(sweep_err)? {
        wall = wall.max(cost.wall_seconds);
        bytes = bytes.max(cost.bytes);
    }
    PointsFile::of(spec, points)
        .write_checked(layout)
        .map_err(sweep_err)?;
    ensure_dir(&layout.out.join("slurm"))?;
    let job = SlurmJob {
        name: spec.name.clone(),
        points: points.len(),
        time_s: time_given.unwrap_or_else(|| slurm::time_limit_s(wall)),
        mem_mib: slurm::mem_mib(bytes),
        exe: std::env::current_exe().context("cannot find this binary")?,
        spec: absolute(&args.spec)?,
        out: absolute(&layout.out)?,
        partition: args.partition.clone(),
        account: args.account.clone(),
        max_concurrent: args.max_concurrent,
    };
    let path = layout.out.join("sweep.sbatch");
    atomic_write(&path, slurm::script(&job).as_bytes())?;
    log!(
        "sweep {}: wrote {} ({} array tasks, --time={} (the costliest point ~{}), --mem={}M)",
        spec.name,
        path.display(),
        job.points,
        slurm::format_time(job.time_s),
        hms(wall),
        job.mem_mib
    );
    if !args.submit {
        return Ok(0);
    }
    let output = match std::process::Command::new("sbatch")
        .arg("--parsable")
        .arg(&path)
        .output()
    {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            anyhow::bail!(
                "--submit: `sbatch` is not on PATH (is Slurm installed here?); the script is {}",
                path.display()
            )
        }
        Err(e) => return Err(e).context("cannot run sbatch"),
    };
    let stdout = String::from_utf8_lossy(&output.stdout);
    if !output.status.success() {
        anyhow::bail!(
            "sbatch {} failed ({}): {}",
            path.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let id = slurm::parse_job_id(&stdout)
        .with_context(|| format!("sbatch printed no job id: {stdout:?}"))?;
    outln!("{id}");
    log!("submitted array job {id}");
    Ok(0)
}

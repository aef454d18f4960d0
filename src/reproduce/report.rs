//! The reproduction's report: per figure group the paper's kind of figures
//! (histories of height and inclination, outline strips, the particle's
//! angular velocity over 0–20 ms, the held particle's angle) made from the
//! dt runs, each case's row, and per case with several levels a figure of
//! its levels; written as `report.html` and `figures/*.svg|png`.

use super::cases::{Group, PaperCase};
use super::outputs::{CaseResult, judged_level, key_numbers, measured, verdict_counts};
use crate::diagnostics::series::BodySeries;
use crate::io::IoError;
use crate::io::plots::histories::{HistoryCase, Quantity, history_figure};
use crate::io::plots::snapshots::{SnapshotRow, SnapshotStrip, Times};
use crate::io::plots::{Format, Plot, PlotError, write_plot};
use crate::io::report::{Figure, Report, ReportCase, ReportGroup, write_report};
use std::path::{Path, PathBuf};

/// Errors making the report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A figure could not be drawn or written.
    #[error("figure {name}: {source}")]
    Plot {
        /// The figure.
        name: String,
        /// The cause.
        source: PlotError,
    },
    /// The page could not be written.
    #[error(transparent)]
    Io(#[from] IoError),
}

/// Outlines per row in a strip.
const SNAPSHOTS_PER_ROW: usize = 6;

/// The rigid body's outline in its own frame (um), for a particle case.
fn body_outline_um(case: &PaperCase) -> Option<Vec<[f64; 2]>> {
    let p = case.config.particles.first()?;
    let shape = crate::setup::particle_shape(0, p).ok()?;
    Some(
        shape
            .outline(64)
            .iter()
            .map(|q| [q[0] * 1e6, q[1] * 1e6])
            .collect(),
    )
}

/// Where `figure` goes: inline in the page and as `figures/<stem>.svg|png`.
fn figure(
    out: &Path,
    stem: &str,
    caption: &str,
    plot: &impl Plot,
    written: &mut Vec<PathBuf>,
) -> Result<Figure, ReportError> {
    let err = |source| ReportError::Plot {
        name: stem.to_string(),
        source,
    };
    let files = write_plot(
        plot,
        &out.join("figures").join(stem),
        &[Format::Svg, Format::Png],
    )
    .map_err(err)?;
    written.extend(files);
    Figure::from_plot(caption, plot).map_err(err)
}

fn group_figures(
    out: &Path,
    group: Group,
    cases: &[(&PaperCase, &BodySeries, f64)],
    written: &mut Vec<PathBuf>,
) -> Result<Vec<Figure>, ReportError> {
    if cases.is_empty() {
        return Ok(vec![]);
    }
    let key = format!("{group:?}").to_lowercase();
    let hist: Vec<HistoryCase> = cases
        .iter()
        .map(|(c, s, _)| HistoryCase {
            label: &c.name,
            series: s,
        })
        .collect();
    let mut figs = Vec::new();
    let quantities: &[Quantity] = match group {
        Group::ParticleConstrained => &[Quantity::Angle],
        Group::ParticleOffCentre => &[Quantity::Height, Quantity::AngularVelocity],
        _ => &[Quantity::Height, Quantity::Angle],
    };
    let f = history_figure(group.title(), &hist, quantities, None);
    figs.push(figure(
        out,
        &format!("{key}-history"),
        &format!("{}: histories at dt", group.title()),
        &f,
        written,
    )?);
    if group == Group::ParticleCentre {
        let f = history_figure(
            "Angular velocity and height, 0-20 ms",
            &hist,
            &[Quantity::Height, Quantity::AngularVelocity],
            Some((0.0, 20.0)),
        );
        figs.push(figure(
            out,
            &format!("{key}-omega-0-20ms"),
            "Height and angular velocity over 0-20 ms (the paper's figure 10)",
            &f,
            written,
        )?);
    }
    if group != Group::ParticleConstrained {
        let rows: Vec<SnapshotRow> = cases
            .iter()
            .map(|(c, s, h)| match body_outline_um(c) {
                Some(o) => {
                    SnapshotRow::from_rigid(&c.name, s, &o, *h, &Times::Even(SNAPSHOTS_PER_ROW))
                }
                None => SnapshotRow::from_series(&c.name, s, *h, &Times::Even(SNAPSHOTS_PER_ROW)),
            })
            .collect();
        let strip = SnapshotStrip::new(
            &format!("{}: outlines (red dot: the marked node)", group.title()),
            rows,
        );
        figs.push(figure(
            out,
            &format!("{key}-snapshots"),
            "Outlines at evenly spaced times, true aspect ratio, x in the lab frame",
            &strip,
            written,
        )?);
    }
    Ok(figs)
}

fn level_figure(
    out: &Path,
    r: &CaseResult,
    is_particle: bool,
    written: &mut Vec<PathBuf>,
) -> Result<Option<Figure>, ReportError> {
    if r.series.len() < 2 {
        return Ok(None);
    }
    let labels: Vec<String> = r
        .levels
        .iter()
        .map(|l| format!("dt/{} = {:.4e} ms", l.divisor, l.dt_ms))
        .collect();
    let hist: Vec<HistoryCase> = labels
        .iter()
        .zip(&r.series)
        .map(|(l, s)| HistoryCase {
            label: l,
            series: s,
        })
        .collect();
    let q: &[Quantity] = if is_particle {
        &[Quantity::Height, Quantity::AngularVelocity]
    } else {
        &[Quantity::Height, Quantity::Angle]
    };
    let f = history_figure(&format!("{}: time-step levels", r.name), &hist, q, None);
    Ok(Some(figure(
        out,
        &format!("{}-levels", r.name),
        &format!("{} at each time-step level", r.name),
        &f,
        written,
    )?))
}

/// The machine, for the report: CPU model and cores.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cpu}, {cores} cores")
}

/// Write `report.html` and its figures into `out`; returns the files.
pub fn write(
    out: &Path,
    cases: &[PaperCase],
    results: &[CaseResult],
    wall_s: f64,
    command: &str,
) -> Result<Vec<PathBuf>, ReportError> {
    let mut written = Vec::new();
    let mut groups = Vec::new();
    for g in Group::ALL {
        let members: Vec<(&PaperCase, &CaseResult)> = cases
            .iter()
            .zip(results)
            .filter(|(c, _)| c.group == g)
            .collect();
        if members.is_empty() {
            continue;
        }
        let series: Vec<(&PaperCase, &BodySeries, f64)> = members
            .iter()
            .filter_map(|(c, r)| Some((*c, r.series.first()?, r.channel_height_um)))
            .collect();
        let figures = group_figures(out, g, &series, &mut written)?;
        let mut rows = Vec::new();
        for (c, r) in &members {
            let outcome = match judged_level(r) {
                Some(l) => format!("{}: {}", l.classification.outcome.label(), measured(r)),
                None => "not run".into(),
            };
            let figs = level_figure(out, r, g.is_particle(), &mut written)?
                .into_iter()
                .collect();
            rows.push(ReportCase {
                name: c.name.clone(),
                paper: c.paper.to_string(),
                outcome,
                numbers: key_numbers(r),
                convergence: r.assessment.convergence.clone(),
                verdict: r.assessment.verdict,
                wall_s: r.wall_s,
                figures: figs,
            });
        }
        groups.push(ReportGroup {
            title: g.title().to_string(),
            text: String::new(),
            figures,
            cases: rows,
        });
    }
    let report = Report {
        title: "rbcflow: reproduction of Shi, Yu, Pan & Glowinski, section 3".into(),
        generated_utc: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
        command: command.to_string(),
        machine: machine(),
        total_wall_s: wall_s,
        intro: vec![
            "Each case of the paper's section 3 run at the default time step (and at dt/2, dt/4 where asked), classified from its history and outlines, its deciding numbers compared across the levels, and judged against the paper's statement (see the README, 'Reproducing the paper').".into(),
            format!("{} cases: {}.", results.len(), verdict_counts(results)),
        ],
        groups,
        notes: vec![
            "Verdict rules: src/reproduce/verdict.rs; classification thresholds: src/diagnostics/rules.rs.".into(),
            "Wall time: of the reproduce calls that made these runs (a resumed reproduction adds its calls); each case's own is the sum of its runs' wall times.".into(),
        ],
    };
    let page = out.join("report.html");
    write_report(&page, &report)?;
    written.push(page);
    Ok(written)
}

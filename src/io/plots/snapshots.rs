//! Snapshot strips: a body's outline drawn at chosen times along the
//! channel, as the paper's snapshot figures (figures 5, 8, 13 of Shi et al.),
//! one row per case, stacked.
//!
//! Every row is drawn at one scale, equal in x and y (1 µm across = 1 µm
//! up: the true aspect ratio), with the channel walls (y = 0 and y = H, µm)
//! as thick lines and the centreline as a thin grey one. The x axis is the
//! lab-frame x (µm, unwrapped). Where the chosen outlines lie close together
//! (their x span at most [`SnapshotStrip::max_lab_span_um`]) a row is one
//! panel of lab-frame x and each outline has its time (ms) written above it;
//! otherwise (a long run: outlines hundreds of µm apart) each outline gets a
//! panel of its own, all panels of one width in µm (so of one scale), its
//! x ticks still lab-frame, its time above it. Node 0, the marked membrane
//! node, is a filled red dot, so that tank-treading and tumbling show.

use super::common::{OrDraw, Plot, PlotError, font};
use crate::diagnostics::series::{BodySeries, Snapshot};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Which outlines to draw.
#[derive(Debug, Clone, PartialEq)]
pub enum Times {
    /// The outlines nearest these times (ms); repeats dropped.
    Explicit(Vec<f64>),
    /// This many outlines, evenly spaced in time over the run (first and
    /// last included).
    Even(usize),
}

/// How a row is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// One lab-frame panel when the outlines span at most
    /// [`SnapshotStrip::max_lab_span_um`], else one panel per outline.
    Auto,
    /// Always one lab-frame panel.
    Lab,
    /// Always one panel per outline.
    Panels,
}

/// One case's row: the outlines to draw and the channel they are in.
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotRow {
    /// Row title (case name, what it shows).
    pub label: String,
    /// Channel height H (µm): walls at y = 0 and y = H.
    pub channel_height_um: f64,
    /// The outlines (µm, lab frame), in time order.
    pub shapes: Vec<Snapshot>,
}

impl SnapshotRow {
    /// A row of `series`' outlines chosen by `times`.
    pub fn from_series(
        label: &str,
        series: &BodySeries,
        channel_height_um: f64,
        times: &Times,
    ) -> Self {
        Self {
            label: label.to_string(),
            channel_height_um,
            shapes: choose(&series.shapes, times),
        }
    }

    /// A row of a rigid particle's outlines (see [`rigid_snapshots`])
    /// chosen by `times`.
    pub fn from_rigid(
        label: &str,
        series: &BodySeries,
        body_outline_um: &[[f64; 2]],
        channel_height_um: f64,
        times: &Times,
    ) -> Self {
        Self {
            label: label.to_string(),
            channel_height_um,
            shapes: choose(&rigid_snapshots(series, body_outline_um), times),
        }
    }
}

/// A rigid particle's outlines, one per history row: `body_outline_um`
/// (the outline in the body frame, µm, about the mass centre, at angle 0;
/// its point 0 is drawn as the marked node) turned by the row's angle
/// (degrees, counter-clockwise) and moved to its centre `(x_um, y_um)`.
/// A particle's run writes no `shapes.csv`; this gives its snapshots.
/// Rows with a non-finite centre or angle are left out.
pub fn rigid_snapshots(series: &BodySeries, body_outline_um: &[[f64; 2]]) -> Vec<Snapshot> {
    let n = series
        .time_ms
        .len()
        .min(series.x_um.len())
        .min(series.y_um.len())
        .min(series.angle_deg.len());
    (0..n)
        .filter(|&i| {
            [
                series.time_ms[i],
                series.x_um[i],
                series.y_um[i],
                series.angle_deg[i],
            ]
            .iter()
            .all(|v| v.is_finite())
        })
        .map(|i| {
            let (s, c) = series.angle_deg[i].to_radians().sin_cos();
            let (x, y) = (series.x_um[i], series.y_um[i]);
            Snapshot {
                time_ms: series.time_ms[i],
                nodes_um: body_outline_um
                    .iter()
                    .map(|p| [x + c * p[0] - s * p[1], y + s * p[0] + c * p[1]])
                    .collect(),
            }
        })
        .collect()
}

/// The outlines of `shapes` chosen by `times` (nearest in time; outlines
/// without any finite node are never chosen).
pub fn choose(shapes: &[Snapshot], times: &Times) -> Vec<Snapshot> {
    let usable: Vec<&Snapshot> = shapes
        .iter()
        .filter(|s| s.time_ms.is_finite() && s.nodes_um.iter().any(|p| finite(*p)))
        .collect();
    if usable.is_empty() {
        return Vec::new();
    }
    let wanted: Vec<f64> = match times {
        Times::Explicit(t) => t.clone(),
        Times::Even(n) => {
            let (t0, t1) = (usable[0].time_ms, usable[usable.len() - 1].time_ms);
            let n = (*n).max(1);
            (0..n)
                .map(|i| {
                    if n == 1 {
                        t0
                    } else {
                        t0 + (t1 - t0) * i as f64 / (n - 1) as f64
                    }
                })
                .collect()
        }
    };
    let mut picked: Vec<usize> = wanted
        .iter()
        .filter(|t| t.is_finite())
        .filter_map(|&t| {
            (0..usable.len()).min_by(|&a, &b| {
                let da = (usable[a].time_ms - t).abs();
                let db = (usable[b].time_ms - t).abs();
                da.total_cmp(&db)
            })
        })
        .collect();
    picked.sort_unstable();
    picked.dedup();
    picked.into_iter().map(|i| usable[i].clone()).collect()
}

fn finite(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// A figure of stacked snapshot rows (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotStrip {
    /// Figure title.
    pub title: String,
    /// The rows, top to bottom.
    pub rows: Vec<SnapshotRow>,
    /// Figure width (px); the height follows from the scale.
    pub width_px: u32,
    /// Lab frame or one panel per outline.
    pub layout: Layout,
    /// Largest x span (µm) [`Layout::Auto`] draws as one lab-frame panel.
    pub max_lab_span_um: f64,
    /// Largest scale (px per µm), so that a short row is not drawn huge.
    pub max_px_per_um: f64,
}

const LEFT: f64 = 62.0;
const RIGHT: f64 = 16.0;
const GAP: f64 = 10.0;
const TITLE_H: f64 = 30.0;
const ROW_TITLE_H: f64 = 22.0;
const TIME_H: f64 = 18.0;
const XAXIS_H: f64 = 42.0;

/// A row's panels: x ranges (µm) and the outlines in each.
struct RowPlan<'a> {
    row: &'a SnapshotRow,
    panels: Vec<((f64, f64), Vec<Shape>)>,
    lab: bool,
}

/// One outline's finite nodes, its time and its centroid x.
struct Shape {
    time_ms: f64,
    nodes: Vec<(f64, f64)>,
    marked: Option<(f64, f64)>,
    cx: f64,
}

impl SnapshotStrip {
    /// A strip of `rows`, 1100 px wide, laid out automatically.
    pub fn new(title: &str, rows: Vec<SnapshotRow>) -> Self {
        Self {
            title: title.to_string(),
            rows,
            width_px: 1100,
            layout: Layout::Auto,
            max_lab_span_um: 150.0,
            max_px_per_um: 30.0,
        }
    }

    fn plans(&self) -> Vec<RowPlan<'_>> {
        let mut plans = Vec::new();
        for row in &self.rows {
            let shapes: Vec<Shape> = row
                .shapes
                .iter()
                .filter_map(|s| {
                    let nodes: Vec<(f64, f64)> = s
                        .nodes_um
                        .iter()
                        .filter(|p| finite(**p))
                        .map(|p| (p[0], p[1]))
                        .collect();
                    if nodes.is_empty() {
                        return None;
                    }
                    let cx = nodes.iter().map(|p| p.0).sum::<f64>() / nodes.len() as f64;
                    let marked = s
                        .nodes_um
                        .first()
                        .filter(|p| finite(**p))
                        .map(|p| (p[0], p[1]));
                    Some(Shape {
                        time_ms: s.time_ms,
                        nodes,
                        marked,
                        cx,
                    })
                })
                .collect();
            if shapes.is_empty() {
                continue;
            }
            let xs = shapes.iter().flat_map(|s| s.nodes.iter().map(|p| p.0));
            let (lo, hi) = super::common::finite_range(xs).unwrap_or((0.0, 1.0));
            let lab = match self.layout {
                Layout::Lab => true,
                Layout::Panels => false,
                Layout::Auto => hi - lo <= self.max_lab_span_um || shapes.len() == 1,
            };
            let pad = 1.0;
            let panels = if lab {
                vec![((lo - pad, hi + pad), shapes)]
            } else {
                let half = shapes
                    .iter()
                    .flat_map(|s| s.nodes.iter().map(move |p| (p.0 - s.cx).abs()))
                    .fold(0.0, f64::max)
                    + pad;
                shapes
                    .into_iter()
                    .map(|s| ((s.cx - half, s.cx + half), vec![s]))
                    .collect()
            };
            plans.push(RowPlan { row, panels, lab });
        }
        plans
    }

    /// The common scale (px per µm).
    fn scale(&self, plans: &[RowPlan<'_>]) -> f64 {
        let mut s = self.max_px_per_um;
        for p in plans {
            let n = p.panels.len() as f64;
            let data: f64 = p.panels.iter().map(|(r, _)| r.1 - r.0).sum();
            let avail = self.width_px as f64 - LEFT - RIGHT - GAP * (n - 1.0);
            if data > 0.0 {
                s = s.min(avail / data);
            }
        }
        s.max(0.05)
    }

    fn row_height(row: &SnapshotRow, scale: f64) -> f64 {
        ROW_TITLE_H + 2.0 * TIME_H + row.channel_height_um.max(0.0) * scale + XAXIS_H
    }
}

/// Width (px) of a 12 px label (DejaVu Sans: about 0.6 em a character).
fn label_px(label: &str) -> f64 {
    label.chars().count() as f64 * 7.2
}

fn fmt_time(t: f64) -> String {
    let s = format!("{t:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

impl Plot for SnapshotStrip {
    fn size(&self) -> (u32, u32) {
        let plans = self.plans();
        let scale = self.scale(&plans);
        let h: f64 = plans.iter().map(|p| Self::row_height(p.row, scale)).sum();
        (self.width_px, (TITLE_H + h.max(40.0)).ceil() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let plans = self.plans();
        if plans.is_empty() {
            return Err(PlotError::NoData("no outline with a finite node".into()));
        }
        if let Some(r) = self
            .rows
            .iter()
            .find(|r| !(r.channel_height_um.is_finite() && r.channel_height_um > 0.0))
        {
            return Err(PlotError::Layout(format!(
                "channel height {} µm of row `{}`",
                r.channel_height_um, r.label
            )));
        }
        let scale = self.scale(&plans);
        area.draw(&Text::new(self.title.clone(), (10, 6), font(18.0)))
            .or_draw()?;
        let mut top = TITLE_H;
        for plan in &plans {
            let h_um = plan.row.channel_height_um;
            let row_h = Self::row_height(plan.row, scale);
            let time_h = 2.0 * TIME_H;
            area.draw(&Text::new(
                plan.row.label.clone(),
                (10, top as i32 + 2),
                font(15.0),
            ))
            .or_draw()?;
            let plot_top = top + ROW_TITLE_H + time_h;
            let plot_h = h_um * scale;
            // One label style per row: the longest that fits every panel.
            let room = plan.panels[0].0.1 - plan.panels[0].0.0;
            let widest = plan
                .panels
                .iter()
                .flat_map(|(_, sh)| sh.iter().map(|s| fmt_time(s.time_ms).len()))
                .max()
                .unwrap_or(0) as f64;
            let style = if plan.lab {
                0
            } else if (widest + 7.0) * 7.2 < room * scale + GAP {
                2
            } else if (widest + 3.0) * 7.2 < room * scale + GAP {
                1
            } else {
                0
            };
            let mut x_px = LEFT;
            for (k, (range, shapes)) in plan.panels.iter().enumerate() {
                let w_px = (range.1 - range.0) * scale;
                let left = if k == 0 { LEFT } else { 0.0 };
                let sub = area.clone().shrink(
                    ((x_px - left) as i32, plot_top as i32),
                    (
                        (w_px + left).round() as u32,
                        (plot_h + XAXIS_H - 16.0).round() as u32,
                    ),
                );
                draw_panel(&sub, *range, h_um, shapes, left as u32, k == 0, plan.lab)?;
                // Times above the outlines.
                let mut last_px = f64::NEG_INFINITY;
                let mut lift = false;
                for s in shapes {
                    let px = x_px + (s.cx - range.0) * scale;
                    let t = fmt_time(s.time_ms);
                    let label = match style {
                        0 => t,
                        1 => format!("{t} ms"),
                        _ => format!("t = {t} ms"),
                    };
                    let half = label_px(&label) / 2.0;
                    // A label that would touch the one before goes one line up.
                    lift = px - half < last_px && !lift;
                    let y = plot_top - TIME_H * if lift { 2.0 } else { 1.0 };
                    area.draw(&Text::new(
                        label,
                        ((px - half) as i32, y as i32 + 2),
                        font(12.0),
                    ))
                    .or_draw()?;
                    if !lift {
                        last_px = px + half;
                    }
                }
                x_px += w_px + GAP;
            }
            let axis = if plan.lab {
                "x (µm, lab frame); numbers above the outlines: time (ms); red dot: node 0"
            } else {
                "x (µm, lab frame; one panel per time, all at one scale); red dot: node 0"
            };
            area.draw(&Text::new(
                axis,
                (LEFT as i32, (top + row_h - 18.0) as i32),
                font(12.0),
            ))
            .or_draw()?;
            top += row_h;
        }
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    range: (f64, f64),
    h_um: f64,
    shapes: &[Shape],
    y_label_px: u32,
    first: bool,
    lab: bool,
) -> Result<(), PlotError> {
    let mut chart = ChartBuilder::on(area)
        .margin(0)
        .x_label_area_size(26)
        .y_label_area_size(y_label_px)
        .build_cartesian_2d(range.0..range.1, 0.0..h_um)
        .or_draw()?;
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh()
        .x_labels(if lab { 10 } else { 0 })
        .x_label_formatter(&|v| format!("{v:.0}"))
        .label_style(font(11.0));
    if first {
        mesh.y_labels(3)
            .y_desc("y (µm)")
            .y_label_formatter(&|v| format!("{v:.0}"));
    } else {
        mesh.y_labels(0);
    }
    mesh.draw().or_draw()?;
    if !lab {
        // One tick per panel, at a whole µm near its middle (panels' own
        // ticks would crowd their neighbours').
        let x = ((range.0 + range.1) / 2.0).round();
        let label = format!("{x:.0}");
        let dx = -(label.len() as f64 * 3.3) as i32;
        let tick = EmptyElement::at((x, 0.0))
            + PathElement::new(vec![(0, 0), (0, 5)], BLACK)
            + Text::new(label, (dx, 8), font(11.0));
        chart.draw_series(std::iter::once(tick)).or_draw()?;
    }
    let grey = RGBColor(170, 170, 170);
    chart
        .draw_series(LineSeries::new(
            [(range.0, h_um / 2.0), (range.1, h_um / 2.0)],
            grey.stroke_width(1),
        ))
        .or_draw()?;
    for y in [0.0, h_um] {
        chart
            .draw_series(LineSeries::new(
                [(range.0, y), (range.1, y)],
                BLACK.stroke_width(3),
            ))
            .or_draw()?;
    }
    let blue = RGBColor(31, 90, 160);
    for s in shapes {
        if s.nodes.len() >= 3 {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    s.nodes.clone(),
                    blue.mix(0.15).filled(),
                )))
                .or_draw()?;
        }
        let mut closed = s.nodes.clone();
        closed.push(s.nodes[0]);
        chart
            .draw_series(LineSeries::new(closed, blue.stroke_width(2)))
            .or_draw()?;
        if let Some(m) = s.marked {
            chart
                .draw_series(std::iter::once(Circle::new(m, 4, RED.filled())))
                .or_draw()?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;

//! Time histories: one or more panels of lines against time, one line per
//! case, as the paper's history figures (Shi et al. figures 6, 7: cell
//! height y (µm) and inclination (degrees) against time (ms), centred and
//! off-centre, both swelling ratios and bending constants; figure 9 wide
//! channel; figures 10, 12, 14: particle height over up to 1500 ms and its
//! angle; figure 11: angular velocity (rad/s) over 0-20 ms; figure 15: the
//! constrained particle's angle).
//!
//! Every axis label carries its unit. A line's colour is the same in every
//! panel of a figure, and the one legend is drawn below the panels, so it
//! covers no data. Runs of different lengths share the x axis (the longest
//! run's span, or a chosen window). NaN values break a line (a gap); a
//! lone point is drawn as a dot; lines longer than the panel is wide are
//! thinned keeping each pixel column's extremes.

use super::common::{
    OrDraw, Plot, PlotError, colour, draw_legend, finite_range, finite_segments, font,
    legend_height, padded, thin,
};
use crate::diagnostics::series::BodySeries;
use plotters::coord::Shift;
use plotters::prelude::*;

/// A quantity of a [`BodySeries`] plotted against time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Mass-centre height y (µm).
    Height,
    /// Inclination (degrees), continuous.
    Angle,
    /// Angular velocity (rad/s).
    AngularVelocity,
    /// Mass-centre x (µm), unwrapped.
    X,
    /// Area (µm²).
    Area,
}

impl Quantity {
    /// The y-axis label, with its unit.
    pub fn axis_label(self) -> &'static str {
        match self {
            Quantity::Height => "height y (µm)",
            Quantity::Angle => "inclination (deg)",
            Quantity::AngularVelocity => "angular velocity (rad/s)",
            Quantity::X => "x (µm)",
            Quantity::Area => "area (µm²)",
        }
    }

    /// The column of `s`.
    pub fn values(self, s: &BodySeries) -> &[f64] {
        match self {
            Quantity::Height => &s.y_um,
            Quantity::Angle => &s.angle_deg,
            Quantity::AngularVelocity => &s.omega_rad_s,
            Quantity::X => &s.x_um,
            Quantity::Area => &s.area_um2,
        }
    }
}

/// One case's series and the name the legend gives it.
#[derive(Debug, Clone, Copy)]
pub struct HistoryCase<'a> {
    /// Legend label (e.g. `s* = 0.481, 10 k_b`).
    pub label: &'a str,
    /// The body's series.
    pub series: &'a BodySeries,
}

/// One line of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend label; lines of one label share a colour across panels.
    pub label: String,
    /// x values.
    pub x: Vec<f64>,
    /// y values (as many as x; the extra of the longer is ignored).
    pub y: Vec<f64>,
}

/// One panel: axes and lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption above the panel (may be empty).
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The lines.
    pub lines: Vec<Line>,
    /// Fixed x range; else the lines' finite range.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; else the lines' finite range, padded 5 %.
    pub y_range: Option<(f64, f64)>,
    /// Grey horizontal reference lines (e.g. the centreline, y = H/2).
    pub guides: Vec<f64>,
}

impl Panel {
    /// `quantity` against time (ms) for each case, over `window_ms` when
    /// given (which also fixes the x range), else over each whole run.
    pub fn from_cases(
        quantity: Quantity,
        cases: &[HistoryCase<'_>],
        window_ms: Option<(f64, f64)>,
    ) -> Self {
        let lines = cases
            .iter()
            .map(|c| {
                let s = c.series;
                let r = match window_ms {
                    Some((t0, t1)) => s.window(t0, t1),
                    None => 0..s.len(),
                };
                let v = quantity.values(s);
                let r = r.start.min(v.len())..r.end.min(v.len());
                Line {
                    label: c.label.to_string(),
                    x: s.time_ms[r.clone()].to_vec(),
                    y: v[r].to_vec(),
                }
            })
            .collect();
        Self {
            title: String::new(),
            x_label: "time (ms)".into(),
            y_label: quantity.axis_label().into(),
            lines,
            x_range: window_ms,
            y_range: None,
            guides: Vec::new(),
        }
    }

    fn has_data(&self) -> bool {
        self.lines
            .iter()
            .any(|l| !finite_segments(&l.x, &l.y).is_empty())
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let pts: Vec<(f64, f64)> = self
            .lines
            .iter()
            .flat_map(|l| finite_segments(&l.x, &l.y).into_iter().flatten())
            .collect();
        let x = match self.x_range {
            Some(r) if r.0.is_finite() && r.1.is_finite() && r.1 > r.0 => r,
            _ => finite_range(pts.iter().map(|p| p.0))
                .map(|r| if r.1 > r.0 { r } else { padded(r, 0.05) })
                .unwrap_or((0.0, 1.0)),
        };
        let y = match self.y_range {
            Some(r) if r.0.is_finite() && r.1.is_finite() && r.1 > r.0 => r,
            _ => {
                let inside = pts.iter().filter(|p| p.0 >= x.0 && p.0 <= x.1).map(|p| p.1);
                finite_range(inside)
                    .map(|r| padded(r, 0.05))
                    .unwrap_or((0.0, 1.0))
            }
        };
        (x, y)
    }
}

/// A figure of panels in a grid with one legend below them.
#[derive(Debug, Clone, PartialEq)]
pub struct LineFigure {
    /// Figure title (may be empty).
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row (at least 1).
    pub columns: usize,
    /// Size of one panel (px).
    pub panel_px: (u32, u32),
}

/// `quantities` of `cases` against time, one panel per quantity stacked in
/// one column (a window in ms limits and fixes the time axis).
pub fn history_figure(
    title: &str,
    cases: &[HistoryCase<'_>],
    quantities: &[Quantity],
    window_ms: Option<(f64, f64)>,
) -> LineFigure {
    LineFigure {
        title: title.to_string(),
        panels: quantities
            .iter()
            .map(|&q| Panel::from_cases(q, cases, window_ms))
            .collect(),
        columns: 1,
        panel_px: (900, 330),
    }
}

/// One `quantity` in several titled panels (e.g. the paper's figure 6: a
/// panel per bending constant, a line per swelling ratio), `columns` panels
/// a row. Lines of one label share a colour in every panel, so a legend
/// entry such as `s* = 0.481` means the same in each.
pub fn panels_figure(
    title: &str,
    panels: &[(&str, &[HistoryCase<'_>])],
    quantity: Quantity,
    window_ms: Option<(f64, f64)>,
    columns: usize,
) -> LineFigure {
    let columns = columns.max(1);
    LineFigure {
        title: title.to_string(),
        panels: panels
            .iter()
            .map(|(t, cases)| Panel {
                title: t.to_string(),
                ..Panel::from_cases(quantity, cases, window_ms)
            })
            .collect(),
        columns,
        panel_px: (
            if columns == 1 {
                900
            } else {
                1100 / columns as u32
            }
            .max(300),
            330,
        ),
    }
}

const TITLE_H: u32 = 32;
const LEGEND_FONT: f64 = 14.0;

impl LineFigure {
    /// Distinct line labels in first-seen order (the legend; its index is
    /// the colour).
    pub fn labels(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for l in self.panels.iter().flat_map(|p| &p.lines) {
            if !out.contains(&l.label) {
                out.push(l.label.clone());
            }
        }
        out
    }

    fn grid(&self) -> (usize, usize) {
        let cols = self.columns.clamp(1, self.panels.len().max(1));
        (cols, self.panels.len().div_ceil(cols).max(1))
    }

    fn title_h(&self) -> u32 {
        if self.title.is_empty() { 0 } else { TITLE_H }
    }
}

impl Plot for LineFigure {
    fn size(&self) -> (u32, u32) {
        let (cols, rows) = self.grid();
        let w = cols as u32 * self.panel_px.0;
        let legend = legend_height(&self.labels(), w, LEGEND_FONT);
        (w, self.title_h() + rows as u32 * self.panel_px.1 + legend)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        if !self.panels.iter().any(Panel::has_data) {
            return Err(PlotError::NoData(format!(
                "no finite point in figure `{}`",
                self.title
            )));
        }
        let (pw, ph) = self.panel_px;
        if pw < 200 || ph < 150 {
            return Err(PlotError::Layout(format!(
                "panel {pw} x {ph} px is too small"
            )));
        }
        let labels = self.labels();
        let (cols, rows) = self.grid();
        if !self.title.is_empty() {
            area.draw(&Text::new(self.title.clone(), (10, 6), font(18.0)))
                .or_draw()?;
        }
        let top = self.title_h();
        for (k, panel) in self.panels.iter().enumerate() {
            let (r, c) = (k / cols, k % cols);
            let sub = area
                .clone()
                .shrink((c as u32 * pw, top + r as u32 * ph), (pw, ph));
            draw_panel(&sub, panel, &labels)?;
        }
        let (w, _) = self.size();
        let legend = area.clone().shrink(
            (0, top + rows as u32 * ph),
            (w, legend_height(&labels, w, LEGEND_FONT)),
        );
        draw_legend(&legend, &labels, LEGEND_FONT)
    }
}

fn fmt_tick(v: f64, span: f64) -> String {
    let digits = if span >= 20.0 {
        0
    } else if span >= 2.0 {
        1
    } else if span >= 0.2 {
        2
    } else {
        3
    };
    format!("{v:.digits$}")
}

/// How often a line turns back in y (sign changes of its steps).
fn reversals(pts: &[(f64, f64)]) -> usize {
    let mut last = 0.0f64;
    let mut n = 0;
    for w in pts.windows(2) {
        let d = w[1].1 - w[0].1;
        if d != 0.0 {
            if d * last < 0.0 {
                n += 1;
            }
            last = d;
        }
    }
    n
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    labels: &[String],
) -> Result<(), PlotError> {
    let ((x0, x1), (y0, y1)) = panel.ranges();
    let mut builder = ChartBuilder::on(area);
    builder
        .margin_left(8)
        .margin_right(20)
        .margin_top(8)
        .margin_bottom(4)
        .x_label_area_size(44)
        .y_label_area_size(70);
    if !panel.title.is_empty() {
        builder.caption(panel.title.clone(), font(15.0));
    }
    let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).or_draw()?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_desc(panel.x_label.clone())
        .y_desc(panel.y_label.clone())
        .x_labels(8)
        .y_labels(6)
        .x_label_formatter(&|v| fmt_tick(*v, xs))
        .y_label_formatter(&|v| fmt_tick(*v, ys))
        .label_style(font(13.0))
        .axis_desc_style(font(14.0))
        .draw()
        .or_draw()?;
    for &g in panel.guides.iter().filter(|g| g.is_finite()) {
        chart
            .draw_series(LineSeries::new(
                [(x0, g), (x1, g)],
                RGBColor(150, 150, 150).stroke_width(1),
            ))
            .or_draw()?;
    }
    let (pw, _) = area.dim_in_pixel();
    let mut any = false;
    for line in &panel.lines {
        let i = labels.iter().position(|l| *l == line.label).unwrap_or(0);
        let c = colour(i);
        for seg in finite_segments(&line.x, &line.y) {
            any = true;
            if seg.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(seg[0], 3, c.filled())))
                    .or_draw()?;
            } else {
                // A bitmap draws a thick line as a polygon with mitred joins,
                // which spike at the sharp turns of a dense line: dense lines
                // are drawn 1 px wide.
                let pts = thin(&seg, pw as usize);
                let width = if reversals(&pts) * 20 > pw as usize {
                    1
                } else {
                    2
                };
                chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(width)))
                    .or_draw()?;
            }
        }
    }
    if !any {
        let (w, h) = area.dim_in_pixel();
        area.draw(&Text::new(
            "no data",
            (w as i32 / 2 - 25, h as i32 / 2),
            font(14.0),
        ))
        .or_draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests;

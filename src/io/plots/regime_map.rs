//! The regime map of a sweep: one marker per point over two axes, its
//! colour and shape by outcome (`rbcflow sweep --collect`). A numeric axis
//! whose values span more than 20x is drawn on a log scale; an axis of
//! strings or booleans by category.

use super::{FAMILY, Format, path_for, register_font};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// A figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The figure's file.
    pub path: PathBuf,
    /// The cause.
    pub message: String,
}

/// One axis of the map: its label and its values in order (distinct).
#[derive(Debug, Clone, PartialEq)]
pub struct MapAxis {
    /// Axis title (the config key).
    pub label: String,
    /// The values the points take.
    pub values: Vec<toml::Value>,
}

/// One marker.
#[derive(Debug, Clone, PartialEq)]
pub struct MapPoint {
    /// Value on the x axis.
    pub x: toml::Value,
    /// Value on the y axis (none for a one-axis sweep).
    pub y: Option<toml::Value>,
    /// The outcome (or status) label; it picks the marker.
    pub label: String,
}

/// The outcome labels in a fixed order, so that a label keeps its marker
/// from map to map; others follow in order of appearance.
const KNOWN: [&str; 15] = [
    "parachute",
    "slipper",
    "snaking",
    "vacillating-breathing",
    "damped-oscillation",
    "centreline-oscillation",
    "breakaway",
    "tumbling",
    "equilibrium",
    "constrained-settled",
    "constrained-tumbling",
    "unsettled",
    "incomplete",
    "diverged",
    "missing",
];

const PALETTE: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
    RGBColor(0, 0, 0),
    RGBColor(255, 187, 120),
];

/// Colour and marker outline (pixel offsets) of the `k`-th label.
fn style(label: &str, k: usize) -> (RGBColor, Vec<(i32, i32)>) {
    let color = match label {
        "missing" => RGBColor(200, 200, 200),
        "diverged" | "incomplete" => RGBColor(0, 0, 0),
        _ => PALETTE[k % PALETTE.len()],
    };
    let r = 7.0;
    let poly = |n: usize, phase: f64, r: f64| -> Vec<(i32, i32)> {
        (0..n)
            .map(|i| {
                let a = phase + std::f64::consts::TAU * i as f64 / n as f64;
                ((r * a.cos()).round() as i32, (r * a.sin()).round() as i32)
            })
            .collect()
    };
    let shape = match k % 5 {
        0 => poly(20, 0.0, r),
        1 => poly(4, std::f64::consts::FRAC_PI_4, r * 1.25),
        2 => poly(3, -std::f64::consts::FRAC_PI_2, r * 1.3),
        3 => poly(4, 0.0, r * 1.3),
        _ => poly(3, std::f64::consts::FRAC_PI_2, r * 1.3),
    };
    (color, shape)
}

/// A number with at most 6 significant digits, without trailing zeros.
fn short(x: f64) -> String {
    let r: f64 = format!("{x:.5e}").parse().unwrap_or(x);
    format!("{r}")
}

/// How an axis maps its values to plot positions.
struct Scale {
    log: bool,
    /// The numeric values' positions (empty for categories).
    values: Vec<f64>,
    categories: Option<Vec<String>>,
    lo: f64,
    hi: f64,
}

impl Scale {
    fn of(axis: Option<&MapAxis>) -> Self {
        let Some(axis) = axis else {
            return Self {
                log: false,
                values: vec![],
                categories: Some(vec![String::new()]),
                lo: -0.5,
                hi: 0.5,
            };
        };
        let nums: Option<Vec<f64>> = axis
            .values
            .iter()
            .map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .collect();
        match nums {
            Some(n) if !n.is_empty() => {
                let (min, max) = n
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                        (a.min(x), b.max(x))
                    });
                let log = min > 0.0 && max / min > 20.0;
                let (a, b) = if log {
                    (min.log10(), max.log10())
                } else {
                    (min, max)
                };
                let pad = if b > a {
                    0.06 * (b - a)
                } else {
                    (0.1 * a.abs()).max(0.5)
                };
                let mut values: Vec<f64> =
                    n.iter().map(|&x| if log { x.log10() } else { x }).collect();
                values.sort_by(f64::total_cmp);
                values.dedup();
                Self {
                    log,
                    values,
                    categories: None,
                    lo: a - pad,
                    hi: b + pad,
                }
            }
            _ => {
                let cats: Vec<String> = axis.values.iter().map(text_of).collect();
                Self {
                    log: false,
                    values: vec![],
                    lo: -0.5,
                    hi: cats.len() as f64 - 0.5,
                    categories: Some(cats),
                }
            }
        }
    }

    fn position(&self, v: Option<&toml::Value>) -> f64 {
        let Some(v) = v else { return 0.0 };
        if let Some(c) = &self.categories {
            let t = text_of(v);
            return c.iter().position(|x| *x == t).unwrap_or(0) as f64;
        }
        let x = v
            .as_float()
            .or_else(|| v.as_integer().map(|i| i as f64))
            .unwrap_or(0.0);
        if self.log { x.log10() } else { x }
    }

    /// Tick positions: the axis values where they are few (at most 15),
    /// else 11 evenly spaced.
    fn keys(&self) -> Vec<f64> {
        match &self.categories {
            Some(c) => (0..c.len()).map(|i| i as f64).collect(),
            None if self.values.len() <= 15 => self.values.clone(),
            None => (0..=10)
                .map(|i| self.lo + (self.hi - self.lo) * i as f64 / 10.0)
                .collect(),
        }
    }

    fn tick(&self, p: f64) -> String {
        match &self.categories {
            Some(c) => {
                let i = p.round();
                if (p - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < c.len() {
                    c[i as usize].clone()
                } else {
                    String::new()
                }
            }
            None if self.log => short(10f64.powf(p)),
            None => short(p),
        }
    }
}

fn text_of(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => short(*f),
        other => other.to_string(),
    }
}

/// The labels in marker order: the known ones first, then the others.
fn label_order(points: &[MapPoint]) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    for p in points {
        if !seen.contains(&p.label) {
            seen.push(p.label.clone());
        }
    }
    let mut out: Vec<String> = KNOWN
        .iter()
        .filter(|k| seen.iter().any(|s| s == *k))
        .map(|k| k.to_string())
        .collect();
    out.extend(seen.into_iter().filter(|s| !KNOWN.contains(&s.as_str())));
    out
}

/// The marker index of each label: its place in [`KNOWN`], or after them.
fn marker_index(label: &str, order: &[String]) -> usize {
    KNOWN
        .iter()
        .position(|k| *k == label)
        .unwrap_or_else(|| KNOWN.len() + order.iter().position(|o| o == label).unwrap_or(0))
}

const WIDTH: u32 = 900;
const HEIGHT: u32 = 600;
const LEGEND: u32 = 220;

fn draw_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x: &MapAxis,
    y: Option<&MapAxis>,
    points: &[MapPoint],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (plot, legend) = root.split_horizontally(WIDTH - LEGEND);
    let (xs, ys) = (Scale::of(Some(x)), Scale::of(y));
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, (FAMILY, 18))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(xs.lo..xs.hi, ys.lo..ys.hi)
        .map_err(e)?;
    let x_desc = format!("{}{}", x.label, if xs.log { " (log)" } else { "" });
    let y_desc = y.map_or(String::new(), |a| {
        format!("{}{}", a.label, if ys.log { " (log)" } else { "" })
    });
    // The axes with their titles; the ticks (at the axis values) drawn here.
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(0)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style((FAMILY, 15))
        .draw()
        .map_err(e)?;
    let grid = RGBColor(220, 220, 220);
    let font = (FAMILY, 13).into_font();
    for p in xs.keys() {
        chart
            .draw_series(LineSeries::new([(p, ys.lo), (p, ys.hi)], grid))
            .map_err(e)?;
        let (px, py) = chart.backend_coord(&(p, ys.lo));
        let style = TextStyle::from(font.clone()).pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(xs.tick(p), (px, py + 6), style))
            .map_err(e)?;
    }
    for p in ys.keys() {
        chart
            .draw_series(LineSeries::new([(xs.lo, p), (xs.hi, p)], grid))
            .map_err(e)?;
        let (px, py) = chart.backend_coord(&(xs.lo, p));
        let style = TextStyle::from(font.clone()).pos(Pos::new(HPos::Right, VPos::Center));
        root.draw(&Text::new(ys.tick(p), (px - 6, py), style))
            .map_err(e)?;
    }
    let order = label_order(points);
    for label in &order {
        let (color, shape) = style(label, marker_index(label, &order));
        chart
            .draw_series(points.iter().filter(|p| p.label == *label).map(|p| {
                EmptyElement::at((xs.position(Some(&p.x)), ys.position(p.y.as_ref())))
                    + Polygon::new(shape.clone(), color.filled())
            }))
            .map_err(e)?;
    }
    for (k, label) in order.iter().enumerate() {
        let (color, shape) = style(label, marker_index(label, &order));
        let at = (20, 60 + 26 * k as i32);
        legend
            .draw(
                &(EmptyElement::at(at)
                    + Polygon::new(shape, color.filled())
                    + Text::new(label.clone(), (16, -8), (FAMILY, 14).into_font())),
            )
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Draw the map to `stem` with `format`'s extension; returns the path.
pub fn draw(
    stem: &Path,
    title: &str,
    x: &MapAxis,
    y: Option<&MapAxis>,
    points: &[MapPoint],
    format: Format,
) -> Result<PathBuf, PlotError> {
    register_font();
    let path = path_for(stem, format);
    let err = |message: String| PlotError {
        path: path.clone(),
        message,
    };
    match format {
        Format::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, (WIDTH, HEIGHT)).into_drawing_area();
                draw_on(&root, title, x, y, points).map_err(err)?;
            }
            crate::io::atomic_write(&path, text.as_bytes()).map_err(|e| err(e.to_string()))?;
        }
        Format::Png => {
            // The encoder writes the file: draw to a temporary name (with the
            // extension, which picks the encoder), then rename it over.
            let tmp = path.with_extension(format!("tmp-{}.png", std::process::id()));
            {
                let root = BitMapBackend::new(&tmp, (WIDTH, HEIGHT)).into_drawing_area();
                draw_on(&root, title, x, y, points).map_err(err)?;
            }
            std::fs::rename(&tmp, &path).map_err(|e| err(e.to_string()))?;
        }
    }
    Ok(path)
}

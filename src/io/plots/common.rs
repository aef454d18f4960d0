//! The layer every figure shares: a figure is a [`Plot`] (its size in
//! pixels and how it draws itself on any plotters backend); [`to_svg`]
//! renders it to SVG text (for inlining in HTML), [`to_png`] to PNG bytes,
//! and [`write_plot`] to `stem.svg` / `stem.png`, each written atomically.
//! Also the pieces the figure kinds share: the colour palette, finite
//! ranges with padding, splitting a line at its NaNs, thinning long lines,
//! and a legend drawn below a plot area (so that it covers no data).

use super::{FAMILY, Format, path_for, register_font};
use crate::io::{IoError, atomic_write};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Errors making a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// There is nothing to draw (no finite point, no outline).
    #[error("nothing to draw: {0}")]
    NoData(String),
    /// The figure's size or layout is impossible.
    #[error("bad figure layout: {0}")]
    Layout(String),
    /// The plotting backend failed.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
    /// A file could not be written.
    #[error(transparent)]
    Io(#[from] IoError),
}

/// Map any displayable backend error into [`PlotError::Draw`].
pub(crate) trait OrDraw<T> {
    /// The result with its error as [`PlotError::Draw`].
    fn or_draw(self) -> Result<T, PlotError>;
}

impl<T, E: std::fmt::Display> OrDraw<T> for Result<T, E> {
    fn or_draw(self) -> Result<T, PlotError> {
        self.map_err(|e| PlotError::Draw(e.to_string()))
    }
}

/// A figure: its size and how it draws itself on a drawing area of that size.
pub trait Plot {
    /// Width and height (pixels; SVG user units).
    fn size(&self) -> (u32, u32);
    /// Draw on `area` (already filled white, of [`Plot::size`]).
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

fn check_size(p: &impl Plot) -> Result<(u32, u32), PlotError> {
    let (w, h) = p.size();
    if w == 0 || h == 0 || w > 20_000 || h > 20_000 {
        return Err(PlotError::Layout(format!("figure size {w} x {h} px")));
    }
    Ok((w, h))
}

/// Render a figure to SVG text.
pub fn to_svg(p: &impl Plot) -> Result<String, PlotError> {
    register_font();
    let size = check_size(p)?;
    let mut text = String::new();
    {
        let area = SVGBackend::with_string(&mut text, size).into_drawing_area();
        area.fill(&WHITE).or_draw()?;
        p.draw(&area)?;
        area.present().or_draw()?;
    }
    Ok(text)
}

/// Render a figure to PNG bytes (RGB, of [`Plot::size`]).
pub fn to_png(p: &impl Plot) -> Result<Vec<u8>, PlotError> {
    register_font();
    let (w, h) = check_size(p)?;
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let area = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        area.fill(&WHITE).or_draw()?;
        p.draw(&area)?;
        area.present().or_draw()?;
    }
    let img = image::RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| PlotError::Encode("buffer size".into()))?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| PlotError::Encode(e.to_string()))?;
    Ok(out.into_inner())
}

/// Render a figure in each of `formats` to `stem` with the format's
/// extension (atomically); returns the files written.
pub fn write_plot(
    p: &impl Plot,
    stem: &Path,
    formats: &[Format],
) -> Result<Vec<PathBuf>, PlotError> {
    let mut written = Vec::new();
    for &f in formats {
        let bytes = match f {
            Format::Svg => to_svg(p)?.into_bytes(),
            Format::Png => to_png(p)?,
        };
        let path = path_for(stem, f);
        atomic_write(&path, &bytes)?;
        written.push(path);
    }
    Ok(written)
}

/// Line colours (Tableau 10, distinguishable in print and on screen).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Colour of line `i` (the palette, cycled).
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Text style of `size` pixels in the bundled font.
pub fn font(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}

/// The finite range of `values`, or `None` when none is finite.
pub fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

/// `(lo, hi)` widened by `frac` of its span on each side; a zero span is
/// widened by 5 % of |lo| each side (by 1 when it is 0).
pub fn padded(range: (f64, f64), frac: f64) -> (f64, f64) {
    let (lo, hi) = range;
    let span = hi - lo;
    if span > 0.0 && span.is_finite() {
        (lo - frac * span, hi + frac * span)
    } else {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
        (lo - d, hi + d)
    }
}

/// The runs of consecutive finite points of `(x, y)`.
pub fn finite_segments(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            cur.push((a, b));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Thin a segment to at most about `2 * buckets` points keeping each
/// bucket's first, minimum, maximum and last point (so an oscillation's
/// envelope survives): keeps inline SVG small for long runs.
pub fn thin(seg: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    if seg.len() <= 4 * buckets.max(1) {
        return seg.to_vec();
    }
    let per = seg.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(4 * buckets);
    for chunk in seg.chunks(per) {
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[imin].1 {
                imin = i;
            }
            if p.1 > chunk[imax].1 {
                imax = i;
            }
        }
        let mut idx = [0, imin.min(imax), imin.max(imax), chunk.len() - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for i in idx {
            if i != last {
                out.push(chunk[i]);
                last = i;
            }
        }
    }
    out
}

/// Height (pixels) a legend of `labels` needs below a plot of `width` px.
pub fn legend_height(labels: &[String], width: u32, font_px: f64) -> u32 {
    legend_rows(labels, width, font_px).len() as u32 * (font_px * 1.5) as u32 + 8
}

fn text_width(label: &str, font_px: f64) -> f64 {
    // DejaVu Sans averages about 0.6 em per character.
    label.chars().count() as f64 * font_px * 0.6
}

fn legend_rows(labels: &[String], width: u32, font_px: f64) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut used = f64::INFINITY;
    for (i, l) in labels.iter().enumerate() {
        let w = 30.0 + text_width(l, font_px) + 20.0;
        if used + w > width as f64 - 20.0 {
            rows.push(Vec::new());
            used = 0.0;
        }
        if let Some(r) = rows.last_mut() {
            r.push(i);
        }
        used += w;
    }
    rows
}

/// Draw a legend (a coloured swatch and the label per entry, wrapped into
/// rows) on `area`, which lies below the plot areas.
pub fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    labels: &[String],
    font_px: f64,
) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    let line_h = (font_px * 1.5) as i32;
    for (r, row) in legend_rows(labels, w, font_px).iter().enumerate() {
        let mut x = 10.0;
        let y = 4 + r as i32 * line_h + line_h / 2;
        for &i in row {
            let c = colour(i);
            area.draw(&PathElement::new(
                vec![(x as i32, y), (x as i32 + 24, y)],
                c.stroke_width(3),
            ))
            .or_draw()?;
            area.draw(&Text::new(
                labels[i].clone(),
                (x as i32 + 30, y - (font_px * 0.6) as i32),
                font(font_px),
            ))
            .or_draw()?;
            x += 30.0 + text_width(&labels[i], font_px) + 20.0;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_segments() {
        assert_eq!(finite_range([f64::NAN, 1.0, 3.0]), Some((1.0, 3.0)));
        assert_eq!(finite_range([f64::NAN]), None);
        let (lo, hi) = padded((2.0, 2.0), 0.05);
        assert!(lo < 2.0 && hi > 2.0);
        let (lo, hi) = padded((0.0, 0.0), 0.05);
        assert!(lo < 0.0 && hi > 0.0);
        let s = finite_segments(&[0.0, 1.0, 2.0, 3.0], &[1.0, f64::NAN, 2.0, 3.0]);
        assert_eq!(s.len(), 2);
        assert_eq!(s[1].len(), 2);
    }

    #[test]
    fn thinning_keeps_extremes() {
        let seg: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, (i as f64 * 0.37).sin()))
            .collect();
        let t = thin(&seg, 200);
        assert!(t.len() <= 800 && t.len() > 200);
        let max = t.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        eprintln!("thinned to {} points, max {max}", t.len());
        assert!(max > 0.999);
        assert_eq!(t.first(), seg.first());
        assert_eq!(t.last(), seg.last());
    }
}

//! Tests of the histories figures (synthetic series).

use super::*;
use crate::io::plots::common::{to_png, to_svg};

fn series(n: usize, dt: f64, phase: f64) -> BodySeries {
    let mut s = BodySeries::new("cell0");
    for i in 0..n {
        let t = i as f64 * dt;
        s.time_ms.push(t);
        s.y_um.push(5.0 + 0.3 * (t + phase).sin());
        s.angle_deg.push(45.0 * (0.5 * t).cos());
        s.omega_rad_s.push(100.0 * (t * 2.0).sin());
        s.x_um.push(65.0 * t);
        s.area_um2.push(11.8);
    }
    s
}

#[test]
fn lines_axes_and_legend() {
    let (a, b) = (series(500, 0.1, 0.0), series(200, 0.1, 1.0));
    let cases = [
        HistoryCase {
            label: "case A",
            series: &a,
        },
        HistoryCase {
            label: "case B",
            series: &b,
        },
    ];
    let f = history_figure(
        "test",
        &cases,
        &[Quantity::Height, Quantity::Angle, Quantity::AngularVelocity],
        None,
    );
    let svg = to_svg(&f).unwrap();
    assert!(svg.contains("<svg"));
    for l in [
        "time (ms)",
        "height y (µm)",
        "inclination (deg)",
        "angular velocity (rad/s)",
    ] {
        assert!(svg.contains(l), "{l}");
    }
    assert!(svg.contains("case A") && svg.contains("case B"));
    // 3 panels x 2 lines, plus 2 legend swatches (paths).
    let polylines = svg.matches("<polyline").count();
    assert!(polylines >= 6, "{polylines}");
    let png = to_png(&f).unwrap();
    let img = image::load_from_memory(&png).unwrap();
    assert_eq!((img.width(), img.height()), f.size());
    assert_eq!(f.size().0, 900);
    // The time axis is the longest run's.
    assert!((f.panels[0].ranges().0.1 - 49.9).abs() < 1e-9);
}

#[test]
fn window_limits_time() {
    let a = series(500, 0.1, 0.0);
    let f = history_figure(
        "w",
        &[HistoryCase {
            label: "a",
            series: &a,
        }],
        &[Quantity::AngularVelocity],
        Some((0.0, 20.0)),
    );
    assert_eq!(f.panels[0].lines[0].x.len(), 201);
    assert_eq!(f.panels[0].ranges().0, (0.0, 20.0));
}

#[test]
fn odd_data_never_panics() {
    let empty = BodySeries::new("cell0");
    let cases = [HistoryCase {
        label: "e",
        series: &empty,
    }];
    let f = history_figure("empty", &cases, &[Quantity::Height], None);
    assert!(matches!(to_svg(&f), Err(PlotError::NoData(_))));
    let mut nan = series(10, 1.0, 0.0);
    nan.y_um.iter_mut().for_each(|v| *v = f64::NAN);
    let cases = [HistoryCase {
        label: "nan",
        series: &nan,
    }];
    let f = history_figure("nan", &cases, &[Quantity::Height], None);
    assert!(to_svg(&f).is_err());
    // One point, a constant, a NaN gap and a short column: drawn.
    let one = series(1, 1.0, 0.0);
    let mut flat = series(10, 1.0, 0.0);
    flat.y_um.iter_mut().for_each(|v| *v = 5.0);
    flat.y_um[4] = f64::NAN;
    flat.angle_deg.truncate(3);
    let cases = [
        HistoryCase {
            label: "one",
            series: &one,
        },
        HistoryCase {
            label: "flat",
            series: &flat,
        },
    ];
    let f = history_figure("odd", &cases, &[Quantity::Height, Quantity::Angle], None);
    assert!(to_svg(&f).is_ok());
    assert!(to_png(&f).is_ok());
    let mut none = f.clone();
    none.panels.clear();
    assert!(to_svg(&none).is_err());
    let mut tiny = f;
    tiny.panel_px = (10, 10);
    assert!(to_png(&tiny).is_err());
}

#[test]
fn panels_share_colours_by_label() {
    let (a, b, c) = (
        series(100, 0.1, 0.0),
        series(100, 0.1, 1.0),
        series(50, 0.2, 2.0),
    );
    let left = [
        HistoryCase {
            label: "s* = 0.481",
            series: &a,
        },
        HistoryCase {
            label: "s* = 0.9",
            series: &b,
        },
    ];
    let right = [HistoryCase {
        label: "s* = 0.9",
        series: &c,
    }];
    let f = panels_figure(
        "two panels",
        &[("10 k_b", &left), ("100 k_b", &right)],
        Quantity::Angle,
        None,
        2,
    );
    assert_eq!(
        f.labels(),
        vec!["s* = 0.481".to_string(), "s* = 0.9".to_string()]
    );
    assert_eq!(f.size().0, 2 * 550);
    let svg = to_svg(&f).unwrap();
    assert!(svg.contains("10 k_b") && svg.contains("100 k_b"));
    // s* = 0.9's colour (palette 1) in both panels and the legend.
    let orange = "#FF7F0E";
    assert!(
        svg.matches(orange).count() >= 3,
        "{}",
        svg.matches(orange).count()
    );
}

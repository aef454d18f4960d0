//! Tests of the snapshots figures (synthetic series).

use super::*;
use crate::io::plots::common::{to_png, to_svg};

fn ellipse(t: f64, cx: f64) -> Snapshot {
    let nodes = (0..40)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 40.0 + t;
            [cx + 3.5 * a.cos(), 5.0 + 1.2 * a.sin()]
        })
        .collect();
    Snapshot {
        time_ms: t,
        nodes_um: nodes,
    }
}

fn series(spacing: f64, n: usize) -> BodySeries {
    let mut s = BodySeries::new("cell0");
    s.shapes = (0..n)
        .map(|i| ellipse(i as f64, 5.0 + spacing * i as f64))
        .collect();
    s
}

#[test]
fn choose_even_and_explicit() {
    let s = series(10.0, 11);
    let c = choose(&s.shapes, &Times::Even(3));
    let t: Vec<f64> = c.iter().map(|s| s.time_ms).collect();
    assert_eq!(t, vec![0.0, 5.0, 10.0]);
    let c = choose(&s.shapes, &Times::Explicit(vec![2.2, 2.4, 9.0, f64::NAN]));
    let t: Vec<f64> = c.iter().map(|s| s.time_ms).collect();
    assert_eq!(t, vec![2.0, 9.0]);
    assert!(choose(&[], &Times::Even(4)).is_empty());
}

#[test]
fn true_aspect_and_layouts() {
    // Close outlines: one lab-frame panel; far apart: one panel each.
    let near = SnapshotRow::from_series("near", &series(8.0, 5), 10.0, &Times::Even(5));
    let far = SnapshotRow::from_series("far", &series(300.0, 5), 10.0, &Times::Even(5));
    let strip = SnapshotStrip::new("test", vec![near, far]);
    let plans = strip.plans();
    assert!(plans[0].lab);
    assert_eq!(plans[0].panels.len(), 1);
    assert!(!plans[1].lab);
    assert_eq!(plans[1].panels.len(), 5);
    let widths: Vec<f64> = plans[1].panels.iter().map(|(r, _)| r.1 - r.0).collect();
    assert!(widths.iter().all(|w| (w - widths[0]).abs() < 1e-9));
    let svg = to_svg(&strip).unwrap();
    assert!(svg.starts_with("<svg") || svg.contains("<svg"));
    assert!(svg.contains("y (µm)"));
    assert!(svg.contains("x (µm"));
    // 10 outlines, each a closed polyline, plus walls and centrelines.
    assert!(svg.matches("<polyline").count() >= 10);
    assert!(svg.matches("<circle").count() >= 10);
    let png = to_png(&strip).unwrap();
    let img = image::load_from_memory(&png).unwrap();
    assert_eq!((img.width(), img.height()), strip.size());
}

#[test]
fn odd_data_never_panics() {
    let empty = SnapshotStrip::new("e", vec![]);
    assert!(matches!(to_svg(&empty), Err(PlotError::NoData(_))));
    let mut s = series(5.0, 2);
    s.shapes[0].nodes_um = vec![[f64::NAN, 1.0]];
    s.shapes[1].nodes_um = vec![[3.0, 4.0]];
    let row = SnapshotRow::from_series("one node", &s, 10.0, &Times::Even(3));
    let one = SnapshotStrip::new("single", vec![row.clone()]);
    assert!(to_svg(&one).is_ok());
    assert!(to_png(&one).is_ok());
    let mut bad = row;
    bad.channel_height_um = f64::NAN;
    assert!(to_svg(&SnapshotStrip::new("bad", vec![bad])).is_err());
}

#[test]
fn rigid_outlines_turn_with_the_angle() {
    let mut s = BodySeries::new("particle0");
    s.time_ms = vec![0.0, 1.0, 2.0];
    s.x_um = vec![5.0, 70.0, f64::NAN];
    s.y_um = vec![5.0, 4.0, 5.0];
    s.angle_deg = vec![0.0, 90.0, 0.0];
    let body = [[3.0, 0.0], [0.0, 1.0], [-3.0, 0.0], [0.0, -1.0]];
    let snaps = rigid_snapshots(&s, &body);
    assert_eq!(snaps.len(), 2);
    assert_eq!(snaps[0].nodes_um[0], [8.0, 5.0]);
    let p = snaps[1].nodes_um[0];
    assert!((p[0] - 70.0).abs() < 1e-12 && (p[1] - 7.0).abs() < 1e-12);
    let row = SnapshotRow::from_rigid("p", &s, &body, 10.0, &Times::Even(5));
    assert_eq!(row.shapes.len(), 2);
    assert!(to_svg(&SnapshotStrip::new("rigid", vec![row])).is_ok());
}

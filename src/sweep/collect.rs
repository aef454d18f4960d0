//! `rbcflow sweep --collect`: every point's folder read back and classified
//! ([`crate::io::run_data::classify_run`]) into one table, one row per
//! point and body (a point not run yet: one row, status `missing`).

use super::spec::{Point, value_text};
use super::{Layout, SweepSpec, summary_status};
use std::collections::{BTreeMap, BTreeSet};

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Point index.
    pub index: usize,
    /// Point name (its folder under `points/`).
    pub name: String,
    /// The point's axis values, in axis order.
    pub values: Vec<toml::Value>,
    /// Body name (empty where the point has no history).
    pub body: String,
    /// `summary.json`'s status, or `missing` without one.
    pub status: String,
    /// `summary.json`'s `wall_seconds`.
    pub wall_seconds: Option<f64>,
    /// The outcome label, where classified.
    pub outcome: Option<String>,
    /// Settled, where classified.
    pub settled: Option<bool>,
    /// The classification's numbers.
    pub metrics: BTreeMap<String, f64>,
    /// Largest area drift (percent).
    pub area_drift_percent: Option<f64>,
    /// Smallest wall gap (um).
    pub min_wall_gap_um: Option<f64>,
}

impl Row {
    /// What the regime map shows: the outcome of a completed run, else the
    /// status (`missing`, `running`, `interrupted`, `diverged`).
    pub fn map_label(&self) -> String {
        match (&self.outcome, self.status.as_str()) {
            (Some(o), "completed") => o.clone(),
            _ => self.status.clone(),
        }
    }
}

/// The sweep's table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The axes' keys.
    pub axes: Vec<String>,
    /// The axes' short labels (as in the folder names).
    pub labels: Vec<String>,
    /// The rows, by point index.
    pub rows: Vec<Row>,
    /// Every metric name that occurs (the union, sorted).
    pub metric_keys: Vec<String>,
}

/// Read every point of `spec` under `layout`.
pub fn collect(spec: &SweepSpec, points: &[Point], layout: &Layout) -> Table {
    let mut rows = Vec::new();
    for p in points {
        let dir = layout.point_dir(&p.name);
        let status = summary_status(&dir).unwrap_or_else(|| "missing".into());
        let wall_seconds = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v.get("wall_seconds").and_then(|w| w.as_f64()));
        let values: Vec<toml::Value> = p.values.iter().map(|(_, v)| v.clone()).collect();
        let blank = Row {
            index: p.index,
            name: p.name.clone(),
            values: values.clone(),
            body: String::new(),
            status: status.clone(),
            wall_seconds,
            outcome: None,
            settled: None,
            metrics: BTreeMap::new(),
            area_drift_percent: None,
            min_wall_gap_um: None,
        };
        let classified = (status != "missing")
            .then(|| crate::io::run_data::classify_run(&dir).ok())
            .flatten()
            .filter(|(_, c)| !c.is_empty());
        match classified {
            None => rows.push(blank),
            Some((_, classes)) => rows.extend(classes.into_iter().map(|c| Row {
                body: c.body,
                outcome: Some(c.outcome.label().to_string()),
                settled: Some(c.settled),
                metrics: c.metrics,
                area_drift_percent: Some(c.health.area_drift_percent),
                min_wall_gap_um: c.health.min_wall_gap_um,
                ..blank.clone()
            })),
        }
    }
    let metric_keys: BTreeSet<String> = rows
        .iter()
        .flat_map(|r| r.metrics.keys().cloned())
        .collect();
    Table {
        axes: spec.axes.iter().map(|a| a.key.clone()).collect(),
        labels: spec.axis_labels(),
        rows,
        metric_keys: metric_keys.into_iter().collect(),
    }
}

/// A number as a table cell (shortest round-trip text).
fn num(x: f64) -> String {
    format!("{x}")
}

impl Table {
    /// The column names: index, name, one per axis (its key), body,
    /// status, wall_seconds, outcome, settled, the metrics, the health.
    pub fn columns(&self) -> Vec<String> {
        let mut c: Vec<String> = vec!["index".into(), "name".into()];
        c.extend(self.axes.iter().cloned());
        c.extend(
            ["body", "status", "wall_seconds", "outcome", "settled"]
                .iter()
                .map(|s| s.to_string()),
        );
        c.extend(self.metric_keys.iter().cloned());
        c.extend(["area_drift_percent".into(), "min_wall_gap_um".into()]);
        c
    }

    /// Each row's cells as JSON values (null where absent), in column order.
    pub fn cells(&self) -> Vec<Vec<serde_json::Value>> {
        use serde_json::Value as J;
        let f = |x: Option<f64>| x.filter(|v| v.is_finite()).map_or(J::Null, J::from);
        let s = |x: &str| J::String(x.to_string());
        self.rows
            .iter()
            .map(|r| {
                let mut c = vec![J::from(r.index), s(&r.name)];
                c.extend(r.values.iter().map(|v| match v {
                    toml::Value::Float(x) => J::from(*x),
                    toml::Value::Integer(i) => J::from(*i),
                    toml::Value::Boolean(b) => J::from(*b),
                    toml::Value::String(t) => s(t),
                    other => s(&value_text(other)),
                }));
                c.push(s(&r.body));
                c.push(s(&r.status));
                c.push(f(r.wall_seconds));
                c.push(r.outcome.as_deref().map_or(J::Null, s));
                c.push(r.settled.map_or(J::Null, J::from));
                c.extend(
                    self.metric_keys
                        .iter()
                        .map(|k| f(r.metrics.get(k).copied())),
                );
                c.push(f(r.area_drift_percent));
                c.push(f(r.min_wall_gap_um));
                c
            })
            .collect()
    }

    /// The table as CSV (blank where absent).
    pub fn csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        let _ = w.write_record(self.columns());
        for row in self.cells() {
            let cells: Vec<String> = row
                .iter()
                .map(|v| match v {
                    serde_json::Value::Null => String::new(),
                    serde_json::Value::String(s) => s.clone(),
                    serde_json::Value::Number(n) => n.as_f64().map_or(n.to_string(), |x| {
                        if n.is_f64() { num(x) } else { n.to_string() }
                    }),
                    other => other.to_string(),
                })
                .collect();
            let _ = w.write_record(cells);
        }
        String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
    }

    /// The table as JSON: `{"columns": [...], "rows": [{column: value}]}`.
    pub fn json(&self) -> serde_json::Value {
        let cols = self.columns();
        let rows: Vec<serde_json::Value> = self
            .cells()
            .into_iter()
            .map(|r| serde_json::Value::Object(cols.iter().cloned().zip(r).collect()))
            .collect();
        serde_json::json!({"columns": cols, "rows": rows})
    }

    /// The table as an HTML `<table>` (text escaped).
    pub fn html(&self) -> String {
        let mut h = String::from("<table>\n<tr>");
        for c in self.columns() {
            h.push_str(&format!("<th>{}</th>", escape(&c)));
        }
        h.push_str("</tr>\n");
        for row in self.cells() {
            h.push_str("<tr>");
            for v in row {
                let t = match v {
                    serde_json::Value::Null => String::new(),
                    serde_json::Value::String(s) => s,
                    other => other.to_string(),
                };
                h.push_str(&format!("<td>{}</td>", escape(&t)));
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n");
        h
    }
}

/// Escape `&`, `<`, `>`, `"` for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_not_run_are_missing_rows_and_the_map_draws() {
        let spec = SweepSpec::parse(
            "[sweep]\nname = \"t\"\nbase = \"couette\"\n[axes]\n\"a.x\" = [0.1, 10]\n\
             \"a.y\" = [\"p\", \"q\"]\n\"a.z\" = [true]\n",
        )
        .unwrap();
        let points = spec.points().unwrap();
        let d = tempfile::tempdir().unwrap();
        let t = collect(&spec, &points, &Layout::new(d.path()));
        assert_eq!(t.rows.len(), 4);
        assert!(
            t.rows
                .iter()
                .all(|r| r.status == "missing" && r.map_label() == "missing")
        );
        let csv = t.csv();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next().unwrap(),
            "index,name,a.x,a.y,a.z,body,status,wall_seconds,outcome,settled,\
             area_drift_percent,min_wall_gap_um"
        );
        assert_eq!(
            lines.next().unwrap(),
            "0,\"x=0.1,y=p,z=true\",0.1,p,true,,missing,,,,,"
        );
        let j = t.json();
        assert_eq!(j["rows"][3]["a.y"], "q");
        assert!(j["rows"][3]["outcome"].is_null());
        assert!(t.html().contains("<td>x=10,y=q,z=true</td>"));
        use crate::io::plots::{Format, regime_map};
        let axis = |k: usize| regime_map::MapAxis {
            label: spec.axes[k].key.clone(),
            values: spec.axes[k].values.clone(),
        };
        let pts: Vec<regime_map::MapPoint> = t
            .rows
            .iter()
            .map(|r| regime_map::MapPoint {
                x: r.values[0].clone(),
                y: Some(r.values[1].clone()),
                label: r.map_label(),
            })
            .collect();
        let stem = d.path().join("map");
        let svg =
            regime_map::draw(&stem, "t", &axis(0), Some(&axis(1)), &pts, Format::Svg).unwrap();
        let text = std::fs::read_to_string(svg).unwrap();
        assert!(text.contains("<svg") && text.contains("missing"));
        let png = regime_map::draw(&stem, "t", &axis(0), None, &pts, Format::Png).unwrap();
        assert!(std::fs::read(png).unwrap().starts_with(b"\x89PNG"));
    }
}

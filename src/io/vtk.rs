//! ParaView field outputs (`output.fields_every_ms`): VTK XML files written
//! by hand.
//!
//! At each field output time `n` (0, 1, 2, ...) the run writes, each file
//! with [`atomic_write`]:
//!
//! * `fields/flow_NNNNNN.vti`: the flow on the grid, ImageData of `nx x ny`
//!   cells, lengths in um, cell data at the cell centres: `velocity` (m/s,
//!   `(u, v, 0)` averaged from the faces), `pressure` (Pa, the periodic part:
//!   see [`FlowField::pressure`]), `vorticity` (1/s, `dv/dx - du/dy`);
//! * `fields/cellK_NNNNNN.vtp`: each cell's membrane, PolyData, one closed
//!   polyline through its nodes, point data `node_index`, `marked` (1 at
//!   node 0, the tracked node, else 0), `force` (N/m, `-dE/dX` at the
//!   written positions);
//! * `fields/particleK_NNNNNN.vtp`: each particle's outline, the same
//!   without `marked` and `force`;
//! * `fields.pvd` in the run folder: the ParaView collection of every file
//!   written so far (`timestep` in ms, `part` 0 the flow, 1.. the bodies),
//!   rewritten after every output so it is always whole.
//!
//! Every file's FieldData holds `TimeValue` (ms), `length_unit_m` (1e-6:
//! lengths are in um, as in `history.csv`), and for a body
//! `unwrap_shift_um`: the body is written shifted by whole periods so that
//! its mean x lies in the box, and adding this shift to its x gives the
//! unwrapped x of `shapes.csv`.
//!
//! Arrays are base64 binary (`format="binary"`, a `UInt64` byte count
//! before the little-endian values), Float64 for exact round trips: about
//! 10.7 bytes per value: measured 2.19 MB per flow file on the paper's
//! 640 x 64 grid, 8.0 kB per 76-node membrane.
//!
//! Why by hand rather than with the `vtkio` crate: its last release is from
//! 2021 (0.6.3; 0.7 is still a release candidate), it brings nom 3,
//! quick-xml 0.22 and, by default, C compression libraries into a build that
//! has none, and it has no model of the `.pvd` collection, which needs
//! writing by hand anyway. The two dataset types used here take a hundred
//! lines; the tests read every file back with VTK's own readers.
//!
//! Resuming: the run keeps where the outputs stand in a [`FieldSchedule`]
//! (`Simulation::field_schedule`, for a checkpoint to save), and
//! [`FieldWriter::resume`] goes on with the collection of the outputs that
//! schedule had written.
//!
//! Co-moving frames: [`FrameOffset`] shifts the grid's origin and the body
//! points along x and adds a velocity to `u`, so a solver working in a
//! moving frame writes lab quantities; it is zero in the lab frame.

use super::{IoError, atomic_write, ensure_dir};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Name of the collection file, in the run folder.
pub const PVD_FILE: &str = "fields.pvd";

/// Name of the folder of the field files, in the run folder.
pub const FIELDS_DIR: &str = "fields";

/// Largest total size of the field files of a run (bytes), checked before
/// the run from [`estimate_output_bytes`].
pub const MAX_FIELD_BYTES: f64 = 10e9;

/// Largest number of field output times of a run (the collection is
/// rewritten after each one).
pub const MAX_FIELD_OUTPUTS: u64 = 10_000;

/// What separates the written (lab) frame from the solver's: the written x
/// is the solver's plus `x_m`, the written `u` the solver's plus `u_m_s`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameOffset {
    /// Shift of x (m): the grid origin and every body point.
    pub x_m: f64,
    /// Shift of the x-velocity (m/s).
    pub u_m_s: f64,
}

/// The flow at one time, on the cells of an `nx x ny` grid of side `h`.
/// Every slice has `nx * ny` values, x fastest.
#[derive(Debug, Clone, Copy)]
pub struct FlowField<'a> {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell side (m).
    pub h: f64,
    /// Velocity at the cell centres (m/s), solver frame.
    pub velocity: &'a [[f64; 2]],
    /// Pressure at the cell centres (Pa): the solver's periodic pressure
    /// `p^{n-1/2}` (half a step behind the velocity) with zero mean; the
    /// driving gradient is not in it (the lab pressure is `pressure -
    /// drive_pa_m * x` plus a constant, `drive_pa_m` in the FieldData).
    pub pressure: &'a [f64],
    /// Vorticity at the cell centres (1/s).
    pub vorticity: &'a [f64],
    /// The driving body force `-dp/dx` (Pa/m), for the FieldData.
    pub drive_pa_m: f64,
}

/// A body's outline at one time.
#[derive(Debug, Clone)]
pub struct BodyOutline<'a> {
    /// Body name (`cell0`, `particle1`): the file name's stem.
    pub name: &'a str,
    /// Points (m), solver frame, x unwrapped.
    pub points: &'a [[f64; 2]],
    /// For a cell: the tracked node's index and the node forces (N/m).
    pub membrane: Option<(usize, &'a [[f64; 2]])>,
}

/// Where the field outputs stand: how many were written and when the next
/// is due. Part of the run state (a checkpoint keeps it: it serialises).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FieldSchedule {
    /// Field outputs written so far (the next file index).
    pub written: u64,
    /// Simulated time of the next output (s).
    pub next_s: f64,
}

/// One dataset of the collection.
#[derive(Debug, Clone, PartialEq)]
struct PvdEntry {
    time_ms: f64,
    part: usize,
    file: String,
}

/// Writes the field files of a run and keeps its collection.
#[derive(Debug)]
pub struct FieldWriter {
    root: PathBuf,
    entries: Vec<PvdEntry>,
}

impl FieldWriter {
    /// A writer into `root/fields/` (made if missing) and `root/fields.pvd`.
    pub fn new(root: &Path) -> Result<Self, IoError> {
        ensure_dir(&root.join(FIELDS_DIR))?;
        Ok(Self {
            root: root.to_path_buf(),
            entries: vec![],
        })
    }

    /// A writer that goes on with the collection already in `root`, for a
    /// run resumed from a state that had written `written` field outputs:
    /// the datasets of outputs `0..written` are kept, any later ones (written
    /// after that state was saved) dropped, to be written again. Without a
    /// collection it starts empty.
    pub fn resume(root: &Path, written: u64) -> Result<Self, IoError> {
        let mut w = Self::new(root)?;
        let Ok(text) = std::fs::read_to_string(root.join(PVD_FILE)) else {
            return Ok(w);
        };
        for line in text.lines().map(str::trim) {
            if !line.starts_with("<DataSet ") {
                continue;
            }
            let attr = |k: &str| {
                let pat = format!(" {k}=\"");
                let i = line.find(&pat)? + pat.len();
                Some(&line[i..i + line[i..].find('"')?])
            };
            let time_ms = attr("timestep").and_then(|s| s.parse().ok());
            let part = attr("part").and_then(|s| s.parse().ok());
            let (Some(time_ms), Some(part), Some(file)) = (time_ms, part, attr("file")) else {
                continue;
            };
            // The output index: the digits between the last '_' and the extension.
            let index = file
                .rsplit_once('_')
                .and_then(|(_, r)| r.split('.').next())
                .and_then(|s| s.parse::<u64>().ok());
            if index.is_some_and(|i| i < written) {
                w.entries.push(PvdEntry {
                    time_ms,
                    part,
                    file: file.to_string(),
                });
            }
        }
        Ok(w)
    }

    /// Write output `index` at `time_ms`: the flow, every body, then the
    /// collection with them added.
    pub fn write(
        &mut self,
        index: u64,
        time_ms: f64,
        offset: FrameOffset,
        flow: &FlowField,
        bodies: &[BodyOutline],
    ) -> Result<(), IoError> {
        let mut new = vec![];
        let name = format!("{FIELDS_DIR}/flow_{index:06}.vti");
        atomic_write(
            &self.root.join(&name),
            image_data(time_ms, offset, flow).as_bytes(),
        )?;
        new.push(PvdEntry {
            time_ms,
            part: 0,
            file: name,
        });
        let period = flow.nx as f64 * flow.h;
        for (k, b) in bodies.iter().enumerate() {
            let name = format!("{FIELDS_DIR}/{}_{index:06}.vtp", safe_name(b.name));
            atomic_write(
                &self.root.join(&name),
                poly_data(time_ms, offset, period, b).as_bytes(),
            )?;
            new.push(PvdEntry {
                time_ms,
                part: k + 1,
                file: name,
            });
        }
        self.entries.extend(new);
        atomic_write(&self.root.join(PVD_FILE), self.collection().as_bytes())
    }

    /// The `.pvd` text of the entries so far.
    fn collection(&self) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <Collection>\n",
        );
        for e in &self.entries {
            let _ = writeln!(
                s,
                "    <DataSet timestep=\"{:.6}\" group=\"\" part=\"{}\" file=\"{}\"/>",
                e.time_ms, e.part, e.file
            );
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        s
    }
}

/// A body name kept to `[A-Za-z0-9_-]` for a file name.
fn safe_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A number as VTK's XML attributes take it (shortest round-trip form).
fn num(x: f64) -> String {
    format!("{x:e}")
}

/// The `.vti` text of the flow.
fn image_data(time_ms: f64, offset: FrameOffset, f: &FlowField) -> String {
    let n = f.nx * f.ny;
    assert!(
        f.velocity.len() == n && f.pressure.len() == n && f.vorticity.len() == n,
        "flow field arrays must have nx * ny values"
    );
    let h_um = f.h * 1e6;
    let mut s = header("ImageData");
    let _ = writeln!(
        s,
        "  <ImageData WholeExtent=\"0 {} 0 {} 0 0\" Origin=\"{} 0 0\" Spacing=\"{} {} {}\">",
        f.nx,
        f.ny,
        num(offset.x_m * 1e6),
        num(h_um),
        num(h_um),
        num(h_um)
    );
    field_data(&mut s, time_ms, &[("drive_pa_m", f.drive_pa_m)]);
    let _ = writeln!(s, "    <Piece Extent=\"0 {} 0 {} 0 0\">", f.nx, f.ny);
    s.push_str("      <CellData Scalars=\"pressure\" Vectors=\"velocity\">\n");
    let vel: Vec<f64> = f
        .velocity
        .iter()
        .flat_map(|v| [v[0] + offset.u_m_s, v[1], 0.0])
        .collect();
    float_array(&mut s, "velocity", 3, &vel);
    float_array(&mut s, "pressure", 1, f.pressure);
    float_array(&mut s, "vorticity", 1, f.vorticity);
    s.push_str("      </CellData>\n    </Piece>\n  </ImageData>\n</VTKFile>\n");
    s
}

/// The whole periods (m) to add to a body's x so that its mean x lies in
/// `[0, period)`.
fn wrap_shift(points: &[[f64; 2]], period: f64) -> f64 {
    let mean = points.iter().map(|p| p[0]).sum::<f64>() / points.len().max(1) as f64;
    -(mean / period).floor() * period
}

/// A body's points as written, `(x, y, 0)` in um, lab frame, shifted by
/// whole periods so that their mean x lies in the box, and the shift (um)
/// that gives back the unwrapped lab x.
fn lab_points_um(points: &[[f64; 2]], offset: FrameOffset, period: f64) -> (Vec<f64>, f64) {
    let shift = wrap_shift(points, period);
    let xyz = points
        .iter()
        .flat_map(|p| [(p[0] + shift + offset.x_m) * 1e6, p[1] * 1e6, 0.0])
        .collect();
    (xyz, -shift * 1e6)
}

/// The `.vtp` text of a body.
fn poly_data(time_ms: f64, offset: FrameOffset, period: f64, b: &BodyOutline) -> String {
    let n = b.points.len();
    let (pts, unwrap_um) = lab_points_um(b.points, offset, period);
    let mut s = header("PolyData");
    s.push_str("  <PolyData>\n");
    field_data(&mut s, time_ms, &[("unwrap_shift_um", unwrap_um)]);
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"1\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("      <PointData>\n");
    let index: Vec<i64> = (0..n as i64).collect();
    int_array(&mut s, "node_index", &index);
    if let Some((marked, force)) = b.membrane {
        assert_eq!(force.len(), n, "one force per node");
        let m: Vec<u8> = (0..n).map(|k| u8::from(k == marked)).collect();
        data_array(&mut s, "UInt8", "marked", 1, &m);
        let f: Vec<f64> = force.iter().flat_map(|f| [f[0], f[1], 0.0]).collect();
        float_array(&mut s, "force", 3, &f);
    }
    s.push_str("      </PointData>\n      <Points>\n");
    float_array(&mut s, "Points", 3, &pts);
    s.push_str("      </Points>\n      <Lines>\n");
    // One closed polyline: the first point again at the end.
    let conn: Vec<i64> = (0..n as i64).chain([0]).collect();
    int_array(&mut s, "connectivity", &conn);
    int_array(&mut s, "offsets", &[n as i64 + 1]);
    s.push_str("      </Lines>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}

fn header(kind: &str) -> String {
    format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"{kind}\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
    )
}

/// `TimeValue` (ms, to 1e-6 as in `history.csv`), `length_unit_m` and
/// `extra` as one-value FieldData arrays.
fn field_data(s: &mut String, time_ms: f64, extra: &[(&str, f64)]) {
    let time_ms = format!("{time_ms:.6}").parse().unwrap_or(time_ms);
    s.push_str("    <FieldData>\n");
    for (name, v) in [("TimeValue", time_ms), ("length_unit_m", 1e-6)]
        .into_iter()
        .chain(extra.iter().copied())
    {
        let _ = writeln!(
            s,
            "      <DataArray type=\"Float64\" Name=\"{name}\" NumberOfTuples=\"1\" \
             format=\"ascii\">{}</DataArray>",
            num(v)
        );
    }
    s.push_str("    </FieldData>\n");
}

/// Values that go into a binary DataArray as little-endian bytes.
trait LeBytes: Copy {
    fn put(self, out: &mut Vec<u8>);
}

impl LeBytes for f64 {
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl LeBytes for i64 {
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl LeBytes for u8 {
    fn put(self, out: &mut Vec<u8>) {
        out.push(self);
    }
}

fn float_array(s: &mut String, name: &str, comps: usize, v: &[f64]) {
    data_array(s, "Float64", name, comps, v);
}

fn int_array(s: &mut String, name: &str, v: &[i64]) {
    data_array(s, "Int64", name, 1, v);
}

/// A binary DataArray: base64 of the byte count (UInt64) and the values.
fn data_array<T: LeBytes>(s: &mut String, ty: &str, name: &str, comps: usize, v: &[T]) {
    let size = std::mem::size_of_val(v);
    let mut bytes = Vec::with_capacity(8 + size);
    bytes.extend_from_slice(&(size as u64).to_le_bytes());
    for &x in v {
        x.put(&mut bytes);
    }
    let _ = write!(
        s,
        "        <DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" \
         format=\"binary\">"
    );
    base64_into(s, &bytes);
    s.push_str("</DataArray>\n");
}

/// Standard base64 (RFC 4648, with padding) of `bytes`, appended to `s`.
fn base64_into(s: &mut String, bytes: &[u8]) {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    s.reserve(base64_len(bytes.len()));
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
}

/// Length of the base64 text of `n` bytes.
fn base64_len(n: usize) -> usize {
    n.div_ceil(3) * 4
}

/// Bytes of one binary array of `values` values of `size` bytes, with its
/// tag (about 120 bytes).
fn array_bytes(values: usize, size: usize) -> usize {
    base64_len(8 + values * size) + 120
}

/// Estimated bytes of one field output (the flow and the bodies, not the
/// collection): `nx x ny` cells, and per body its points and whether it is
/// a cell (with `marked` and `force`).
pub fn estimate_output_bytes(nx: usize, ny: usize, bodies: &[(usize, bool)]) -> f64 {
    let cells = nx * ny;
    let mut total = 1000 + array_bytes(3 * cells, 8) + 2 * array_bytes(cells, 8);
    for &(n, membrane) in bodies {
        // Points, node_index, connectivity, offsets.
        total += 1000
            + array_bytes(3 * n, 8)
            + array_bytes(n, 8)
            + array_bytes(n + 1, 8)
            + array_bytes(1, 8);
        if membrane {
            total += array_bytes(n, 1) + array_bytes(3 * n, 8);
        }
    }
    total as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            let mut s = String::new();
            base64_into(&mut s, raw.as_bytes());
            assert_eq!(s, enc);
            assert_eq!(base64_len(raw.len()), enc.len());
        }
    }

    /// The files are written, the collection lists them all after each
    /// output, the estimate is close to the real size, and a body is
    /// wrapped into the box with the shift recorded.
    #[test]
    fn writer_writes_files_and_a_growing_collection() {
        let d = tempfile::tempdir().unwrap();
        let mut w = FieldWriter::new(d.path()).unwrap();
        let (nx, ny) = (8, 4);
        let vel = vec![[1.0, 2.0]; nx * ny];
        let p = vec![0.5; nx * ny];
        let flow = FlowField {
            nx,
            ny,
            h: 1e-6,
            velocity: &vel,
            pressure: &p,
            vorticity: &p,
            drive_pa_m: 3.0,
        };
        let pts = [[9.5e-6, 1e-6], [10.5e-6, 1e-6], [10e-6, 2e-6]];
        let force = [[1.0, 0.0]; 3];
        let bodies = [BodyOutline {
            name: "cell0",
            points: &pts,
            membrane: Some((0, &force)),
        }];
        for k in 0..2 {
            w.write(k, k as f64 * 0.5, FrameOffset::default(), &flow, &bodies)
                .unwrap();
        }
        let pvd = std::fs::read_to_string(d.path().join(PVD_FILE)).unwrap();
        assert_eq!(pvd.matches("<DataSet ").count(), 4, "{pvd}");
        assert!(pvd.contains("file=\"fields/cell0_000001.vtp\""));
        let vti = std::fs::read(d.path().join("fields/flow_000001.vti")).unwrap();
        let est = estimate_output_bytes(nx, ny, &[]);
        eprintln!("flow file {} bytes, estimate {est}", vti.len());
        assert!((vti.len() as f64) < est && est < 2.0 * vti.len() as f64 + 2000.0);
        let vtp = std::fs::read_to_string(d.path().join("fields/cell0_000000.vtp")).unwrap();
        // Mean x 10 um in a period of 8 um: shifted by -8 um.
        assert!(
            vtp.contains("Name=\"unwrap_shift_um\" NumberOfTuples=\"1\" format=\"ascii\">8e0<")
        );
        let est = estimate_output_bytes(0, 0, &[(3, true)]);
        eprintln!("body file {} bytes, estimate {est}", vtp.len());
        assert!((vtp.len() as f64) < est, "{} vs {est}", vtp.len());
        // Nothing else in the folders (no temporary files left).
        assert_eq!(
            std::fs::read_dir(d.path().join(FIELDS_DIR))
                .unwrap()
                .count(),
            4
        );
        // Resumed after output 0 (output 1 written after the saved state):
        // output 1 again, listed once.
        let mut w = FieldWriter::resume(d.path(), 1).unwrap();
        assert_eq!(w.entries.len(), 2);
        w.write(1, 0.5, FrameOffset::default(), &flow, &bodies)
            .unwrap();
        assert_eq!(
            std::fs::read_to_string(d.path().join(PVD_FILE)).unwrap(),
            pvd
        );
    }

    /// A frame offset moves the grid origin and the bodies along x and adds
    /// to u only.
    #[test]
    fn frame_offset_shifts_origin_points_and_u() {
        let vel = [[1.0, 2.0]; 16];
        let zero = [0.0; 16];
        let flow = FlowField {
            nx: 4,
            ny: 4,
            h: 1e-6,
            velocity: &vel,
            pressure: &zero,
            vorticity: &zero,
            drive_pa_m: 0.0,
        };
        let off = FrameOffset {
            x_m: 10e-6,
            u_m_s: 0.5,
        };
        let moved = image_data(0.0, off, &flow);
        assert!(moved.contains("Origin=\"1e1 0 0\""), "{moved}");
        let shifted = [[1.5, 2.0]; 16];
        let lab = image_data(
            0.0,
            FrameOffset::default(),
            &FlowField {
                velocity: &shifted,
                ..flow
            },
        );
        assert!(lab.contains("Origin=\"0e0 0 0\""));
        assert_eq!(
            moved.replace("Origin=\"1e1 0 0\"", "Origin=\"0e0 0 0\""),
            lab
        );
        // Points: wrapped by whole periods in the solver frame, then shifted.
        let pts = [[13e-6, 1e-6], [14e-6, 1e-6], [13.5e-6, 2e-6]];
        let (xyz, unwrap_um) = lab_points_um(&pts, off, 4e-6);
        assert!((unwrap_um - 12.0).abs() < 1e-9, "{unwrap_um}");
        for (q, p) in xyz.chunks(3).zip(&pts) {
            assert!((q[0] + unwrap_um - (p[0] + off.x_m) * 1e6).abs() < 1e-9);
            assert!((10.0..14.0).contains(&q[0]) && q[1] == p[1] * 1e6 && q[2] == 0.0);
        }
    }
}

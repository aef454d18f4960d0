//! A run's outputs as time series, in output units (ms, um, degrees): what
//! the classification and the figures read. `io::run_data` fills them from
//! `history.csv` and `shapes.csv`.

/// What kind of body a series belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyKind {
    /// A deformable cell (`cellN`).
    Cell,
    /// A rigid particle (`particleN`).
    Particle,
}

/// One outline of `shapes.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Time (ms).
    pub time_ms: f64,
    /// Nodes (um), lab frame, x unwrapped; node 0 is the marked node.
    pub nodes_um: Vec<[f64; 2]>,
}

/// One body's history: equal-length columns, one entry per output time.
#[derive(Debug, Clone, PartialEq)]
pub struct BodySeries {
    /// Body name (`cell0`, `particle0`).
    pub name: String,
    /// Cell or particle.
    pub kind: BodyKind,
    /// Time (ms).
    pub time_ms: Vec<f64>,
    /// Mass centre x (um), unwrapped.
    pub x_um: Vec<f64>,
    /// Mass centre height (um).
    pub y_um: Vec<f64>,
    /// Inclination (degrees), made continuous: a cell's angle (written in
    /// (-90, 90]) is unwrapped modulo 180 deg, a particle's is as written.
    pub angle_deg: Vec<f64>,
    /// Area (um^2).
    pub area_um2: Vec<f64>,
    /// Mass-centre velocity x (m/s).
    pub vx_m_s: Vec<f64>,
    /// Mass-centre velocity y (m/s).
    pub vy_m_s: Vec<f64>,
    /// Angular velocity (rad/s): a particle's rigid rate, a cell's
    /// node-averaged rotation rate (counts tank-treading).
    pub omega_rad_s: Vec<f64>,
    /// Outlines, in time order (may be empty).
    pub shapes: Vec<Snapshot>,
}

impl BodySeries {
    /// An empty series for `name` (kind from the name's prefix).
    pub fn new(name: &str) -> Self {
        let kind = if name.starts_with("particle") {
            BodyKind::Particle
        } else {
            BodyKind::Cell
        };
        Self {
            name: name.to_string(),
            kind,
            time_ms: Vec::new(),
            x_um: Vec::new(),
            y_um: Vec::new(),
            angle_deg: Vec::new(),
            area_um2: Vec::new(),
            vx_m_s: Vec::new(),
            vy_m_s: Vec::new(),
            omega_rad_s: Vec::new(),
            shapes: Vec::new(),
        }
    }

    /// Number of output times.
    pub fn len(&self) -> usize {
        self.time_ms.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.time_ms.is_empty()
    }

    /// Last output time (ms), 0 when empty.
    pub fn end_ms(&self) -> f64 {
        self.time_ms.last().copied().unwrap_or(0.0)
    }

    /// Make a cell's inclination continuous: each step's jump is taken
    /// modulo 180 deg into (-90, 90].
    pub fn unwrap_axis_angle(&mut self) {
        for i in 1..self.angle_deg.len() {
            let prev = self.angle_deg[i - 1];
            let mut a = self.angle_deg[i];
            while a - prev > 90.0 {
                a -= 180.0;
            }
            while a - prev <= -90.0 {
                a += 180.0;
            }
            self.angle_deg[i] = a;
        }
    }

    /// Indices of the rows with `t0 <= time_ms <= t1`.
    pub fn window(&self, t0: f64, t1: f64) -> std::ops::Range<usize> {
        let lo = self.time_ms.partition_point(|&t| t < t0 - 1e-9);
        let hi = self.time_ms.partition_point(|&t| t <= t1 + 1e-9);
        lo..hi.max(lo)
    }
}

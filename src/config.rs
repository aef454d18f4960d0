//! Typed run configuration (TOML), units in the key names, validation with
//! errors that name the key and the allowed range.
//!
//! A config is read as a TOML table, `--set a.b.c=VALUE` overrides are applied
//! to the table (VALUE is a TOML value; a bare word is taken as a string), and
//! the result is deserialised with unknown keys rejected and every choice
//! (coupling, kernel, shape, motion) checked against its allowed values as a
//! serde enum. `setup` then checks every value and fills in what was left to
//! the code (the time step), giving the fully resolved config that is written
//! next to the output. The paper's numbers live here, in [`paper`].

use serde::{Deserialize, Serialize};
use std::fmt;

/// A configuration error: the offending key (dotted path) and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ConfigError {
    /// Dotted key path, e.g. `time.dt_ms` (empty when the whole file is at fault).
    pub key: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "config error: {}", self.message)
        } else {
            write!(f, "config error in `{}`: {}", self.key, self.message)
        }
    }
}

fn err(key: impl Into<String>, message: impl Into<String>) -> ConfigError {
    ConfigError {
        key: key.into(),
        message: message.into(),
    }
}

/// The paper's numbers (Shi, Yu, Pan & Glowinski, section 2), in one place:
/// the config defaults, the presets and `MembraneParams::paper` read them here.
pub mod paper {
    /// Plasma density (kg/m^3): 1.00 g/cm^3.
    pub const DENSITY_KG_M3: f64 = 1000.0;
    /// Plasma viscosity (Pa s): 0.012 g/(cm s).
    pub const VISCOSITY_PA_S: f64 = 1.2e-3;
    /// Poiseuille centreline velocity of the presets (m/s): Re = 0.4167 in the 10 um channel.
    pub const MAX_VELOCITY_M_S: f64 = 0.075;
    /// Channel period (um).
    pub const LENGTH_UM: f64 = 100.0;
    /// Channel height (um); the wide case has twice this.
    pub const HEIGHT_UM: f64 = 10.0;
    /// Grid cells per um: 64 points per 10 um.
    pub const CELLS_PER_UM: f64 = 6.4;
    /// Radius of the cell's circle before deflation, R0 (um), as configs give it.
    pub const RADIUS_UM: f64 = 2.8;
    /// The same R0 in metres, as the model uses it (`RADIUS_UM` times 1e-6 is
    /// this to rounding; a test checks it).
    pub const RADIUS_M: f64 = 2.8e-6;
    /// Membrane nodes (the count at which the resting shapes have the paper's long axes).
    pub const NODES: usize = 76;
    /// Spring constant k_l (J/m, energy per unit depth).
    pub const K_L: f64 = 5e-8;
    /// Bending constant k_b (J/m).
    pub const K_B: f64 = 5e-10;
    /// Area penalty k_s (J/m).
    pub const K_S: f64 = 1e-5;
    /// Swelling ratio of the biconcave cell.
    pub const SWELLING_BICONCAVE: f64 = 0.481;
    /// Swelling ratio of the elliptic cell.
    pub const SWELLING_ELLIPTIC: f64 = 0.9;
}

/// Seconds of a time given in ms (config times are in ms, the model's in s).
pub fn ms_to_s(ms: f64) -> f64 {
    ms * 1e-3
}

/// Milliseconds of a time given in s.
pub fn s_to_ms(s: f64) -> f64 {
    s * 1e3
}

/// Metres of a length given in um.
pub fn um_to_m(um: f64) -> f64 {
    um * 1e-6
}

/// How the membrane is coupled to the fluid (`time.membrane_coupling`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MembraneCoupling {
    /// Peskin's explicit coupling: dt limited by the membrane stiffness.
    Explicit,
    /// Linearly implicit on the Lagrangian side: dt limited by advection only
    /// (first order in dt: it damps the cell's oscillations).
    SemiImplicit,
    /// Trapezoidal rule on the membrane force with midpoint transfers, solved
    /// by Newton iterations on the exact residual: second order in dt, dt
    /// limited by advection only (the default; with the co-moving frame it
    /// adds no damping of its own, docs/issue11.md).
    #[default]
    Trapezoidal,
}

impl MembraneCoupling {
    /// True for the schemes that need the fluid's linear step and its
    /// Green's-function table (the implicit ones).
    pub fn is_implicit(self) -> bool {
        self != MembraneCoupling::Explicit
    }
}

/// Which regularised delta kernel to use (`ib.kernel`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KernelKind {
    /// `phi(r) = (1 + cos(pi r / 2)) / 4` for `|r| < 2`.
    #[default]
    Cosine4,
    /// Peskin's standard 4-point kernel.
    Standard4,
}

/// A cell's start shape (`cell.N.initial_shape`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InitialShape {
    /// The deflated resting shape, made by energy minimisation.
    #[default]
    Rest,
    /// The circle of radius R0, to deflate in the fluid.
    Circle,
}

/// A particle's shape (`particle.N.shape`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeKind {
    /// A disk of `radius_um`.
    Disk,
    /// An ellipse of `semi_axes_um = [a, b]`, a along the body's long axis.
    Ellipse,
    /// A cell's resting shape of `swelling_ratio`, taken rigid.
    CellRest,
}

/// How a particle may move (`particle.N.motion`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Motion {
    /// Free, neutrally buoyant: translation in x and y, rotation.
    #[default]
    Free,
    /// Held at its height: `V_y = 0` (the centre height never changes), free
    /// to translate in x and to rotate; the holding force is reported.
    Horizontal,
}

/// How a particle is coupled to the fluid (`particle.N.coupling`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ParticleCoupling {
    /// The momentum-conserving rigid projection after each fluid step
    /// (Patankar), kept for comparison: the implicit viscous step smears the
    /// body over about `sqrt(K)` cells, `K = mu dt / (rho h^2)`, its answers
    /// move with K and the written field is not divergence-free at the body.
    Projection,
    /// The rigid constraint (the default): marker forces and rigid motion
    /// solved with the exact step mobility (Kallemov et al. 2016), so the
    /// end-of-step velocity is rigid at the markers and divergence-free.
    /// Second order in dt with the default trapezoidal step
    /// (`particle.N.constraint_step`, `docs/issue10.md`).
    #[default]
    Constraint,
}

/// `[case]`: a name for the run (used for the default output folder).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSection {
    /// Case name.
    #[serde(default = "default_case_name")]
    pub name: String,
}

fn default_case_name() -> String {
    "custom".into()
}

impl Default for CaseSection {
    fn default() -> Self {
        Self {
            name: default_case_name(),
        }
    }
}

/// `[channel]`: the periodic channel and its grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    /// Period along x (um).
    pub length_um: f64,
    /// Distance between the walls (um).
    pub height_um: f64,
    /// Grid cells per um (the paper: 6.4, i.e. 64 points per 10 um).
    pub cells_per_um: f64,
}

/// `[fluid]`: plasma properties and the drive (exactly one of the three drive keys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Density (kg/m^3).
    #[serde(default = "default_density")]
    pub density_kg_m3: f64,
    /// Dynamic viscosity (Pa s).
    #[serde(default = "default_viscosity")]
    pub viscosity_pa_s: f64,
    /// Drive by Reynolds number `rho U_mean H / mu`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reynolds: Option<f64>,
    /// Drive by the Poiseuille centreline velocity (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_velocity_m_s: Option<f64>,
    /// Drive by the pressure gradient `-dp/dx` applied as a body force (Pa/m = N/m^3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_gradient_pa_m: Option<f64>,
    /// Tangential velocity of the top wall (m/s).
    #[serde(default)]
    pub top_wall_velocity_m_s: f64,
    /// Tangential velocity of the bottom wall (m/s).
    #[serde(default)]
    pub bottom_wall_velocity_m_s: f64,
    /// Include the nonlinear advection term (off: unsteady Stokes).
    #[serde(default = "yes")]
    pub advection: bool,
    /// The frame the flow is solved in (`fluid.frame`): "comoving" (default),
    /// "lab" or "particle". Outputs are in the lab frame either way.
    #[serde(default)]
    pub frame: Frame,
    /// Speed of the co-moving frame along x (m/s); left out, the bodies'
    /// initial mean undisturbed speed (`setup::frame`). Not with `frame =
    /// "lab"`; with `"particle"` the frame's starting speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_velocity_m_s: Option<f64>,
    /// The pressure in the fluid step's predictor (`fluid.pressure_predictor`);
    /// left out, `extrapolated` with a constraint-coupled particle, else
    /// `previous` (`setup` fills it into the resolved config).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_predictor: Option<PressurePredictor>,
}

/// The pressure gradient the fluid step's momentum predictor uses
/// (`fluid.pressure_predictor`); the projection then corrects it, so both
/// give a divergence-free field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PressurePredictor {
    /// The stored `p^{n-1/2}` (incremental pressure correction).
    #[default]
    Previous,
    /// `2 p^{n-1/2} - p^{n-3/2}` (the first step: `p^{n-1/2}`): the pressure
    /// jump across a moving rigid shell is not left a step behind, which cuts
    /// the constraint's time error 2-4x (docs/issue10-first-order-analysis.md).
    Extrapolated,
}

/// The reference frame of the flow solve (`fluid.frame`).
///
/// The periodic channel is Galilean invariant: in a frame moving at a
/// constant `U` along x the walls move at `-U`, the fluid starts at `-U`
/// (at rest in the lab) and nothing else changes. Solving there keeps the
/// bodies nearly still on the grid; in the lab frame a cell crosses 0.6-0.8
/// grid cells per step at the advective dt, and that (not the coupling) is
/// what damped the centreline cell's oscillation at first order
/// (docs/issue11.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// Moving with the bodies' initial undisturbed speed (or `fluid.frame_velocity_m_s`).
    #[default]
    Comoving,
    /// The walls' (lab) frame.
    Lab,
    /// Following the one particle along x: it starts as `comoving`, and after
    /// every step the frame is boosted (a Galilean shift of the fluid, the
    /// walls, the advection history and the particle) by the particle's x
    /// velocity in the frame plus its drift from its start over the step, so
    /// that its centre stays at its starting x on the grid and its
    /// translation does not sweep its boundary over the grid (what gives the
    /// rigid constraint its first-order time error, docs/issue10.md). Needs
    /// exactly one `[[particle]]` and no `[[cell]]`.
    Particle,
}

fn default_density() -> f64 {
    paper::DENSITY_KG_M3
}
fn default_viscosity() -> f64 {
    paper::VISCOSITY_PA_S
}
fn yes() -> bool {
    true
}

/// `[time]`: step, end and output cadence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Time {
    /// Time step (ms); left out, the code chooses the largest stable one (see the run log).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_ms: Option<f64>,
    /// Simulated end time (ms).
    pub end_ms: f64,
    /// Interval between history rows and snapshots (ms).
    pub output_every_ms: f64,
    /// Safety factor on the stability limits when dt is chosen automatically, in (0, 1].
    #[serde(default = "default_safety")]
    pub safety: f64,
    /// Accept a given `dt_ms` beyond the estimated stability limits of the
    /// immersed-boundary coupling (a warning is printed; for experiments).
    #[serde(default)]
    pub skip_stability_check: bool,
    /// Membrane coupling: "trapezoidal" (default; second order, dt limited by
    /// advection only), "explicit" (Peskin; dt limited by the membrane
    /// stiffness) or "semi-implicit" (linearly implicit, first order).
    #[serde(default)]
    pub membrane_coupling: MembraneCoupling,
}

fn default_safety() -> f64 {
    0.8
}

/// `[ib]`: immersed boundary options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct IbSection {
    /// Regularised delta kernel of the cells' membrane nodes: "cosine4"
    /// (Peskin's 4-point cosine, the default) or "standard4". A particle's
    /// markers have their own, `particle.N.kernel`.
    #[serde(default)]
    pub kernel: KernelKind,
}

/// `[output]`: what is written besides the histories.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Interval between ParaView field outputs (ms): the flow, the membranes
    /// and the particle outlines as VTK XML files in `fields/`, listed in
    /// `fields.pvd` (see `io::vtk`); left out, none are written. In
    /// `(0, time.end_ms]`, and the run is refused if the files would exceed
    /// `io::vtk::MAX_FIELD_BYTES` in all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fields_every_ms: Option<f64>,
    /// Interval between membrane / outline snapshots in `shapes.csv` (ms); default: every output step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shapes_every_ms: Option<f64>,
    /// Simulated interval between checkpoints (`checkpoint.bin`, for
    /// `rbcflow run --resume`), at the next output time (ms); default: every
    /// 10 minutes of wall time, and always at the start, on SIGINT/SIGTERM
    /// and at the end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every_ms: Option<f64>,
}

/// One `[[cell]]`: a red blood cell (spring membrane, immersed boundary).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellConfig {
    /// Initial mass centre (um).
    pub center_um: [f64; 2],
    /// Initial inclination of the long axis (degrees).
    #[serde(default)]
    pub angle_deg: f64,
    /// Swelling ratio s* = s_e / (pi R0^2), in (0, 1].
    #[serde(default = "default_swelling")]
    pub swelling_ratio: f64,
    /// Bending constant as a multiple of k_b.
    #[serde(default = "one")]
    pub bending_multiple: f64,
    /// Membrane nodes.
    #[serde(default = "default_nodes")]
    pub nodes: usize,
    /// Radius of the circle before deflation, R0 (um).
    #[serde(default = "default_r0")]
    pub radius_um: f64,
    /// Spring constant k_l (J/m, energy per unit depth).
    #[serde(default = "default_kl")]
    pub k_l: f64,
    /// Bending constant k_b (J/m), before `bending_multiple`.
    #[serde(default = "default_kb")]
    pub k_b: f64,
    /// Area penalty k_s (J/m).
    #[serde(default = "default_ks")]
    pub k_s: f64,
    /// Start shape: "rest" (the deflated resting shape, made by energy
    /// minimisation) or "circle" (radius R0, to deflate in the fluid).
    #[serde(default)]
    pub initial_shape: InitialShape,
}

fn default_swelling() -> f64 {
    paper::SWELLING_BICONCAVE
}
fn one() -> f64 {
    1.0
}
fn default_nodes() -> usize {
    paper::NODES
}
fn default_r0() -> f64 {
    paper::RADIUS_UM
}
fn default_kl() -> f64 {
    paper::K_L
}
fn default_kb() -> f64 {
    paper::K_B
}
fn default_ks() -> f64 {
    paper::K_S
}

#[path = "config_particle.rs"]
mod particle;
pub use particle::*;

/// The whole run configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// `[case]`.
    #[serde(default)]
    pub case: CaseSection,
    /// `[channel]`.
    pub channel: Channel,
    /// `[fluid]`.
    pub fluid: Fluid,
    /// `[time]`.
    pub time: Time,
    /// `[ib]`.
    #[serde(default)]
    pub ib: IbSection,
    /// `[output]`.
    #[serde(default)]
    pub output: OutputSection,
    /// `[[cell]]` tables.
    #[serde(default, rename = "cell", skip_serializing_if = "Vec::is_empty")]
    pub cells: Vec<CellConfig>,
    /// `[[particle]]` tables.
    #[serde(default, rename = "particle", skip_serializing_if = "Vec::is_empty")]
    pub particles: Vec<ParticleConfig>,
}

impl Config {
    /// Parse TOML text with `--set` overrides, rejecting unknown keys.
    pub fn from_toml_with_overrides(text: &str, sets: &[String]) -> Result<Self, ConfigError> {
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| err("", format!("not valid TOML: {e}")))?;
        for s in sets {
            apply_override(&mut table, s)?;
        }
        // Deserialise with the path of the offending key kept for the message.
        serde_path_to_error::deserialize::<_, Config>(toml::Value::Table(table)).map_err(|e| {
            let path = e.path().to_string().replace('[', ".").replace(']', "");
            let inner = e.into_inner().to_string();
            // The value deserialiser appends its own "in `...`" line: keep the first.
            let msg = inner.lines().next().unwrap_or("").to_string();
            let key = if path == "." { key_hint(&msg) } else { path };
            err(key, msg)
        })
    }

    /// The config as TOML text (rerunnable as is).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a Config always serialises")
    }
}

/// `value` must be finite and > 0.
pub fn positive(key: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(err(key, format!("= {value}: must be positive and finite")))
    }
}

/// `value` must be finite.
pub fn finite(key: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(err(key, format!("= {value}: must be finite")))
    }
}

/// `value` must be in `[lo, hi]`.
pub fn in_range(key: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(err(key, format!("= {value}: allowed range [{lo}, {hi}]")))
    }
}

/// A configuration error for `key` (for the layers that check bodies).
pub fn config_error(key: impl Into<String>, message: impl Into<String>) -> ConfigError {
    err(key, message)
}

pub(crate) fn whole_cells(key: &str, cells: f64) -> Result<usize, ConfigError> {
    let n = cells.round();
    if (cells - n).abs() > 1e-6 * cells.max(1.0) || n < 1.0 {
        return Err(err(
            key,
            format!(
                "times channel.cells_per_um gives {cells} cells: the grid must divide the channel \
                 into a whole number of cells"
            ),
        ));
    }
    Ok(n as usize)
}

/// Find the key that a serde message names (`unknown field `x``, `missing field `y``).
fn key_hint(msg: &str) -> String {
    let mut parts = msg.split('`');
    parts.next();
    parts.next().unwrap_or("").to_string()
}

/// Apply one `a.b.c=VALUE` override to a TOML table. Numeric segments index arrays
/// of tables (`cell.0.bending_multiple=10`).
pub fn apply_override(table: &mut toml::Table, spec: &str) -> Result<(), ConfigError> {
    let (path, raw) = spec.split_once('=').ok_or_else(|| {
        err(
            "--set",
            format!("`{spec}` is not KEY=VALUE (e.g. --set time.end_ms=0.5)"),
        )
    })?;
    let path = path.trim();
    let raw = raw.trim();
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let segs: Vec<&str> = path.split('.').collect();
    if segs.iter().any(|s| s.is_empty()) {
        return Err(err(path, "empty segment in the key path"));
    }
    let mut root = toml::Value::Table(std::mem::take(table));
    let res = set_path(&mut root, &segs, value, path);
    if let toml::Value::Table(t) = root {
        *table = t;
    }
    res
}

fn set_path(
    cur: &mut toml::Value,
    segs: &[&str],
    value: toml::Value,
    path: &str,
) -> Result<(), ConfigError> {
    let (seg, rest) = (segs[0], &segs[1..]);
    let slot = match cur {
        toml::Value::Table(t) => t
            .entry(seg.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new())),
        toml::Value::Array(a) => {
            let i: usize = seg
                .parse()
                .map_err(|_| err(path, format!("`{seg}` must be an index into the array")))?;
            let len = a.len();
            a.get_mut(i).ok_or_else(|| {
                err(
                    path,
                    format!("index {i} is out of range (the array has {len})"),
                )
            })?
        }
        _ => {
            return Err(err(
                path,
                format!("`{seg}` is inside a value that is not a table"),
            ));
        }
    };
    if rest.is_empty() {
        *slot = value;
        Ok(())
    } else {
        set_path(slot, rest, value, path)
    }
}

#[cfg(test)]
#[path = "config_tests.rs"]
mod tests;

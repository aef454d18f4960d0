//! `[[particle]]`: a rigid particle's configuration, its defaults and the
//! allowed ranges of its keys (split from `config.rs` for length).

use super::{KernelKind, Motion, ParticleCoupling, ShapeKind};
use serde::{Deserialize, Serialize};

/// One `[[particle]]`: a rigid, neutrally buoyant particle (fictitious domain).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleConfig {
    /// "disk", "ellipse" or "cell-rest" (a cell's resting shape taken rigid).
    pub shape: ShapeKind,
    /// Disk radius (um).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_um: Option<f64>,
    /// Ellipse semi-axes [a, b] (um), a along the body's long axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub semi_axes_um: Option<[f64; 2]>,
    /// For "cell-rest": swelling ratio of the resting shape (0.481 biconcave, 0.9 elliptic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swelling_ratio: Option<f64>,
    /// Initial mass centre (um).
    pub center_um: [f64; 2],
    /// Initial inclination (degrees).
    #[serde(default)]
    pub angle_deg: f64,
    /// "free" or "horizontal" (x-translation and rotation only).
    #[serde(default)]
    pub motion: Motion,
    /// "constraint" (default): the rigid constraint solved with the step
    /// mobility; "projection": the rigid projection after each fluid step.
    #[serde(default)]
    pub coupling: ParticleCoupling,
    /// The delta kernel of the constraint's markers (`particle.N.kernel`;
    /// the projection has no markers and ignores it). Default `standard4`:
    /// its marker shell depends 10x less on where it sits on the grid than
    /// the cosine kernel's (angle of `particle-center-elliptic` at 1 ms over
    /// four sub-cell start positions: 0.075 deg spread against 0.885).
    #[serde(default = "default_particle_kernel")]
    pub kernel: KernelKind,
    /// Range of the wall repulsion in grid spacings h
    /// (`particle.N.wall_repulsion_range_h`, default 2, allowed [0.25, 8]):
    /// the outline is pushed off a wall it comes nearer than this.
    #[serde(default = "default_wall_range_h")]
    pub wall_repulsion_range_h: f64,
    /// Force of the wall repulsion at contact, `F(0)` (N/m per unit depth;
    /// `particle.N.wall_repulsion_stiffness_n_m`, default 5e-3, allowed
    /// [1e-6, 10]); it falls as `((range - d)/range)^2` to 0 at the range.
    #[serde(default = "default_wall_stiffness")]
    pub wall_repulsion_stiffness_n_m: f64,
    /// The squeeze-film correction in a sub-grid wall gap
    /// (`particle.N.lubrication`: "squeeze" (default) or "off"; the
    /// constraint coupling's, the projection has none): below the cutoff
    /// gap the contact point's wall-normal velocity meets the unresolved
    /// part of the 2D squeeze-film resistance (`rigid::lubrication`).
    #[serde(default)]
    pub lubrication: LubricationModel,
    /// Its cutoff gap in grid spacings (`particle.N.lubrication_cutoff_h`,
    /// default 2, allowed [0.25, 8]).
    #[serde(default = "default_lubrication_cutoff_h")]
    pub lubrication_cutoff_h: f64,
    /// Arc-length spacing of the constraint's boundary markers in grid
    /// spacings (`particle.N.marker_spacing_h`, default
    /// [`MARKER_SPACING_H_DEFAULT`], allowed [0.5, 4]; the projection has
    /// no markers and ignores it). Always written to the resolved config,
    /// so that it enters a checkpoint's config hash.
    #[serde(default = "default_marker_spacing_h")]
    pub marker_spacing_h: f64,
    /// The constraint's time step (`particle.N.constraint_step`:
    /// "trapezoidal" (default) or "backward-euler"; the projection ignores
    /// it). Always written to the resolved config, so that it enters a
    /// checkpoint's config hash.
    #[serde(default)]
    pub constraint_step: ConstraintStep,
    /// How the constraint's system is solved each step
    /// (`particle.N.constraint_solve`: "direct" (default) or "reused"; the
    /// projection ignores it). Written to the resolved config only when not
    /// the default, so that the runs before it keep their config hash.
    #[serde(default, skip_serializing_if = "ConstraintSolve::is_direct")]
    pub constraint_solve: ConstraintSolve,
    /// The rigidity residual a `"reused"` solve stops at, relative to the
    /// markers' velocity scale (`particle.N.constraint_tolerance`, default
    /// [`CONSTRAINT_TOLERANCE_DEFAULT`], allowed
    /// [`CONSTRAINT_TOLERANCE_LIMITS`]). Written only when not the default.
    #[serde(
        default = "default_constraint_tolerance",
        skip_serializing_if = "is_default_constraint_tolerance"
    )]
    pub constraint_tolerance: f64,
}

/// How the rigid constraint's saddle-point system is solved each step
/// (`particle.N.constraint_solve`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ConstraintSolve {
    /// The markers' step mobility `M` assembled from the Green's table and
    /// factored at every step: exact to rounding.
    #[default]
    Direct,
    /// The factorisation of `M` from an earlier step reused, and the
    /// solution refined against the fluid's exact linear response (one
    /// linear fluid step per refinement) until the rigidity residual is
    /// below `particle.N.constraint_tolerance`; `M` is assembled and
    /// factored again when a step needed more than
    /// [`CONSTRAINT_REUSE_REFINEMENTS`] refinements (see
    /// `coupling::constraint`).
    Reused,
}

impl ConstraintSolve {
    fn is_direct(&self) -> bool {
        *self == Self::Direct
    }
}

/// Default of `particle.N.constraint_tolerance`: the rigidity residual (m/s)
/// over the markers' velocity scale where a reused solve stops.
pub const CONSTRAINT_TOLERANCE_DEFAULT: f64 = 1e-8;
/// Allowed range of `particle.N.constraint_tolerance`: below 1e-12 rounding
/// may decide (a direct solve leaves about 1e-14), above 1e-4 the particle
/// is visibly not rigid.
pub const CONSTRAINT_TOLERANCE_LIMITS: [f64; 2] = [1e-12, 1e-4];
/// A reused solve's factorisation is renewed at the next step once a step
/// has needed more refinements than this.
pub const CONSTRAINT_REUSE_REFINEMENTS: usize = 2;
/// A reused factorisation whose first residual in a step is above this
/// (relative to the markers' velocity scale) is dropped at once: the step
/// goes on with a fresh one, and the next steps factor afresh, 1, 2, 4, ...
/// up to [`CONSTRAINT_MAX_BACKOFF`] of them after each such miss in a row
/// (`particle-offcenter-biconcave`: 7e-3 at one step of age, where
/// `particle-center-elliptic` has 2e-6 to 1e-5, and 1.4e-3 at ten steps;
/// at 1e-4 the centreline case's start missed too, 3.3 against 5.8 steps
/// per factorisation; session 21).
pub const CONSTRAINT_POOR_RESIDUAL: f64 = 1e-3;
/// The longest run of direct steps after a miss of a reused factorisation.
pub const CONSTRAINT_MAX_BACKOFF: u32 = 64;
/// At most this many refinements in one step; the next one is made with a
/// fresh factorisation, which is exact.
pub const CONSTRAINT_MAX_REFINEMENTS: usize = 4;

fn default_constraint_tolerance() -> f64 {
    CONSTRAINT_TOLERANCE_DEFAULT
}

fn is_default_constraint_tolerance(t: &f64) -> bool {
    *t == CONSTRAINT_TOLERANCE_DEFAULT
}

/// How the rigid constraint's marker forces enter a step
/// (`particle.N.constraint_step`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ConstraintStep {
    /// The step's force is the mean of the last step's marker forces at
    /// their markers and the new ones at the predicted end-of-step pose,
    /// where the end-of-step velocity is rigid (the trapezoidal rule, as the
    /// Crank–Nicolson viscous term): second order in dt (measured,
    /// `docs/issue10.md`, session 15).
    #[default]
    Trapezoidal,
    /// The whole force is the new one at the predicted mid-step pose (the
    /// scheme of sessions 5–14, kept for comparison): first order in dt, its
    /// error growing with how far the body's boundary moves over the grid
    /// per step.
    BackwardEuler,
}

/// The wall-gap lubrication model of a particle (`particle.N.lubrication`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LubricationModel {
    /// None: the gap's flow is what the grid resolves, the repulsion the contact.
    Off,
    /// The unresolved squeeze-film resistance below the cutoff gap (the default).
    #[default]
    Squeeze,
}

fn default_marker_spacing_h() -> f64 {
    MARKER_SPACING_H_DEFAULT
}

/// Default spacing of a constrained particle's markers, in grid spacings.
/// 1.5 h: a disk in shear rotates at 0.786 / 0.989 / 0.967 of -G/2 at
/// 1.0 / 1.5 / 2.0 h (before the confinement correction), and at 1 - 1.25 h
/// its rotation depends strongly on where it sits on the grid
/// (`docs/issue10.md`); 1.75 h passes the same checks (`docs/issue10-contact.md`).
pub const MARKER_SPACING_H_DEFAULT: f64 = 1.5;
/// Allowed range of `particle.N.marker_spacing_h`: below 0.5 h the
/// markers' step mobility is singular in practice (ill-conditioned already
/// at 1 h), above 4 h the shell leaks (a disk wobbles by +-2.5 % at 2 h).
pub const MARKER_SPACING_H_LIMITS: [f64; 2] = [0.5, 4.0];

fn default_lubrication_cutoff_h() -> f64 {
    LUBRICATION_CUTOFF_H_DEFAULT
}

/// Default cutoff gap of the lubrication correction, in grid spacings.
pub const LUBRICATION_CUTOFF_H_DEFAULT: f64 = 2.0;
/// Allowed range of `particle.N.lubrication_cutoff_h`.
pub const LUBRICATION_CUTOFF_H_LIMITS: [f64; 2] = [0.25, 8.0];

fn default_particle_kernel() -> KernelKind {
    KernelKind::Standard4
}

fn default_wall_range_h() -> f64 {
    WALL_RANGE_H_DEFAULT
}

fn default_wall_stiffness() -> f64 {
    WALL_STIFFNESS_DEFAULT
}

/// Default force of a particle's wall repulsion at contact (N/m).
pub const WALL_STIFFNESS_DEFAULT: f64 = 5e-3;
/// Allowed range of `particle.N.wall_repulsion_stiffness_n_m` (N/m).
pub const WALL_STIFFNESS_LIMITS: [f64; 2] = [1e-6, 10.0];

/// Default range of a particle's wall repulsion, in grid spacings.
pub const WALL_RANGE_H_DEFAULT: f64 = 2.0;
/// Allowed range of `particle.N.wall_repulsion_range_h`.
pub const WALL_RANGE_H_LIMITS: [f64; 2] = [0.25, 8.0];

//! The run configuration (`onsager run --config FILE.toml`): domain, mesh refinement,
//! time stepping, output, model parameters and initial conditions. Unknown keys are
//! rejected; [`RunConfig::validate`] reports every bad value at once.
//!
//! A `[flow]` section couples the model (which must declare density and viscosity) to
//! incompressible flow; its boundaries must agree with the domain's (see
//! [`FlowConfig`]).
//!
//! Initial conditions are a list of shapes, each assigning values to named model
//! fields; later shapes override earlier ones through a smoothed indicator
//! `χ = ½ (1 − tanh(2 d / W))` of the signed distance `d` to the shape (negative
//! inside) and interface width `W` (χ goes from 0.88 to 0.12 over `W`):
//! `ψ ← (1 − χ) ψ + χ v`. A `background` shape has `χ = 1` everywhere.
//!
//! ```toml
//! [domain]
//! geometry = "axisymmetric"
//! hi = [60e-9, 80e-9]
//! base_cells = [24, 32]   # whole blocks of mesh.block_cells (default 8)
//!
//! [initial]
//! width = 1e-9
//! [[initial.shapes]]
//! kind = "background"
//! values = { phi = 0.0 }
//! [[initial.shapes]]
//! kind = "sphere"
//! centre = [0.0, 20e-9]
//! radius = 10e-9
//! values = { phi = 1.0 }
//!
//! [flow]                  # optional: couple the model to incompressible flow (2D)
//! boundary = [["symmetry", "free_slip"], ["no_slip", "free_slip"]]
//! forcing = "mu_grad_phi"
//! surface_tension = 2.98  # the largest σ, for the capillary time-step limit
//! ```

use crate::flow::advection::Limiter;
use crate::flow::mac::FlowBoundary;
use crate::mesh::{self, BlockLayout, Boundary, Domain, Forest, GHOSTS};
use crate::model::{ForcingForm, ModelInfo};
use crate::solver::{Integrator, RegridPolicy, StepOptions};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Every problem found in a configuration, one per line.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError(pub Vec<String>);

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "invalid configuration:")?;
        for e in &self.0 {
            write!(f, "\n  - {e}")?;
        }
        Ok(())
    }
}
impl std::error::Error for ConfigError {}

/// A whole run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// The computational box and its boundaries.
    pub domain: DomainConfig,
    /// Adaptive refinement.
    #[serde(default)]
    pub mesh: MeshConfig,
    /// Time stepping.
    #[serde(default)]
    pub time: TimeConfig,
    /// Output files.
    #[serde(default)]
    pub output: OutputConfig,
    /// Model parameters overriding the declared defaults, by name (the model's units).
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// Initial fields.
    pub initial: InitialConfig,
    /// Incompressible flow coupled to the model (absent: no flow, the model fields
    /// evolve by their own equations alone).
    #[serde(default)]
    pub flow: Option<FlowConfig>,
}

/// Kind of a domain side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    /// Impermeable wall: zero normal flux and `n·∇ψ = 0`.
    Wall,
    /// Mirror symmetry: the axis r = 0 of an axisymmetric domain.
    Symmetry,
    /// Periodic: the side is glued to the opposite one.
    Periodic,
}

impl BoundaryKind {
    /// The mesh layer's boundary.
    pub fn boundary(self) -> Boundary {
        match self {
            BoundaryKind::Wall => Boundary::Wall,
            BoundaryKind::Symmetry => Boundary::SymmetryAxis,
            BoundaryKind::Periodic => Boundary::Periodic,
        }
    }
}

/// Coordinate system of the domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Geometry {
    /// Plain Cartesian coordinates.
    Cartesian,
    /// Axisymmetric (r, z): axis 0 is r ≥ 0; volumes per radian.
    Axisymmetric,
}

impl Geometry {
    /// The mesh layer's metric.
    pub fn metric(self) -> mesh::Geometry {
        match self {
            Geometry::Cartesian => mesh::Geometry::Cartesian,
            Geometry::Axisymmetric => mesh::Geometry::Axisymmetric,
        }
    }
}

/// The box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainConfig {
    /// `cartesian` or `axisymmetric` (then axis 0 is r ≥ 0, axis 1 is z). Default
    /// `cartesian`.
    #[serde(default = "default_geometry")]
    pub geometry: Geometry,
    /// Lower corner, m, one entry per dimension. Default: the origin.
    #[serde(default)]
    pub lo: Option<Vec<f64>>,
    /// Upper corner, m, one entry per dimension. Required.
    pub hi: Vec<f64>,
    /// Level-0 cells per axis (each a positive multiple of `mesh.block_cells`).
    /// Required.
    pub base_cells: Vec<usize>,
    /// Per axis `[low side, high side]`, each `wall`, `symmetry` or `periodic`.
    /// Default: walls, except `symmetry` at r = 0 in axisymmetric geometry.
    #[serde(default)]
    pub boundary: Option<Vec<[BoundaryKind; 2]>>,
}

fn default_geometry() -> Geometry {
    Geometry::Cartesian
}

/// Refinement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshConfig {
    /// Cells per block side (even, at least 4); every level-0 block holds
    /// `block_cells^D` cells. Default 8.
    #[serde(default = "default_block_cells")]
    pub block_cells: usize,
    /// Deepest refinement level above the base grid. Default 0 (uniform).
    #[serde(default)]
    pub max_level: u8,
    /// Regrid every this many steps; 0 never. Default 5.
    #[serde(default = "default_regrid_every")]
    pub regrid_every: u64,
    /// Refine where a phase field lies strictly inside `[low, high]`. Default
    /// `[0.01, 0.99]`.
    #[serde(default = "default_band")]
    pub band: [f64; 2],
    /// Refine where any field jumps by more than this across a cell face (≈ `h |∇ψ|`,
    /// in the field's units). Default: off.
    #[serde(default)]
    pub gradient_threshold: Option<f64>,
    /// Buffer of cells around flagged cells within which a block is refined (at most
    /// 2, the ghost width). Default 2.
    #[serde(default = "default_buffer")]
    pub buffer: usize,
}

fn default_block_cells() -> usize {
    8
}
fn default_regrid_every() -> u64 {
    5
}
fn default_band() -> [f64; 2] {
    [0.01, 0.99]
}
fn default_buffer() -> usize {
    2
}

impl Default for MeshConfig {
    fn default() -> Self {
        MeshConfig {
            block_cells: default_block_cells(),
            max_level: 0,
            regrid_every: default_regrid_every(),
            band: default_band(),
            gradient_threshold: None,
            buffer: default_buffer(),
        }
    }
}

/// Time stepping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeConfig {
    /// End time, s. Default 1e-9.
    #[serde(default = "default_t_end")]
    pub t_end: f64,
    /// Stop after this many steps even before `t_end`. Default: no limit.
    #[serde(default)]
    pub max_steps: Option<u64>,
    /// `forward_euler`, `ssp_rk2` or `ssp_rk3`. Default `ssp_rk3`.
    #[serde(default)]
    pub integrator: Integrator,
    /// Fraction of the stable explicit step, in (0, 1]. Default 0.9.
    #[serde(default = "default_cfl")]
    pub cfl: f64,
    /// Upper bound on Δt, s. Default: none.
    #[serde(default)]
    pub dt_max: Option<f64>,
    /// Fixed Δt instead of the automatic one, s. Default: automatic.
    #[serde(default)]
    pub dt_fixed: Option<f64>,
    /// Recompute the automatic Δt every this many steps. Default 1.
    #[serde(default = "one")]
    pub dt_every: u64,
}

fn default_t_end() -> f64 {
    1e-9
}
fn default_cfl() -> f64 {
    0.9
}
fn one() -> u64 {
    1
}

impl Default for TimeConfig {
    fn default() -> Self {
        TimeConfig {
            t_end: default_t_end(),
            max_steps: None,
            integrator: Integrator::default(),
            cfl: default_cfl(),
            dt_max: None,
            dt_fixed: None,
            dt_every: 1,
        }
    }
}

/// Output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Number of VTK files written at equal time intervals over `[0, t_end]` (plus
    /// the initial state); 0 none. Default 10.
    #[serde(default = "default_vtk_frames")]
    pub vtk_frames: u64,
    /// Append a CSV row every this many steps (and at every VTK time); 0 only at
    /// VTK times. Default 10.
    #[serde(default = "default_csv_every")]
    pub csv_every: u64,
    /// Write a checkpoint every this many steps and at the end; 0 only at the end.
    /// Default 0.
    #[serde(default)]
    pub checkpoint_every: u64,
}

fn default_vtk_frames() -> u64 {
    10
}
fn default_csv_every() -> u64 {
    10
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            vtk_frames: default_vtk_frames(),
            csv_every: default_csv_every(),
            checkpoint_every: 0,
        }
    }
}

/// Flow boundary condition of a domain side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlowBoundaryKind {
    /// Impermeable wall, `u = 0` (a `wall` side of the domain).
    NoSlip,
    /// Impermeable wall with zero tangential shear stress (a `wall` side).
    FreeSlip,
    /// The symmetry axis r = 0: `u_r = 0`, zero radial gradients (a `symmetry` side).
    Symmetry,
    /// Glued to the opposite side (a `periodic` side).
    Periodic,
}

impl FlowBoundaryKind {
    /// The flow solver's boundary.
    pub fn boundary(self) -> FlowBoundary {
        match self {
            FlowBoundaryKind::NoSlip => FlowBoundary::NoSlip,
            FlowBoundaryKind::FreeSlip => FlowBoundary::FreeSlip,
            FlowBoundaryKind::Symmetry => FlowBoundary::SymmetryAxis,
            FlowBoundaryKind::Periodic => FlowBoundary::Periodic,
        }
    }

    /// The config name.
    pub fn name(self) -> &'static str {
        match self {
            FlowBoundaryKind::NoSlip => "no_slip",
            FlowBoundaryKind::FreeSlip => "free_slip",
            FlowBoundaryKind::Symmetry => "symmetry",
            FlowBoundaryKind::Periodic => "periodic",
        }
    }

    /// Whether this flow condition can sit on a domain side of kind `mesh`: walls
    /// take no-slip or free-slip, the axis and periodic sides their own kind.
    pub fn fits(self, mesh: BoundaryKind) -> bool {
        match self {
            FlowBoundaryKind::NoSlip | FlowBoundaryKind::FreeSlip => mesh == BoundaryKind::Wall,
            FlowBoundaryKind::Symmetry => mesh == BoundaryKind::Symmetry,
            FlowBoundaryKind::Periodic => mesh == BoundaryKind::Periodic,
        }
    }

    /// The default flow condition of a domain side: no-slip on walls.
    pub fn default_for(mesh: BoundaryKind) -> Self {
        match mesh {
            BoundaryKind::Wall => FlowBoundaryKind::NoSlip,
            BoundaryKind::Symmetry => FlowBoundaryKind::Symmetry,
            BoundaryKind::Periodic => FlowBoundaryKind::Periodic,
        }
    }
}

impl BoundaryKind {
    /// The config name.
    pub fn name(self) -> &'static str {
        match self {
            BoundaryKind::Wall => "wall",
            BoundaryKind::Symmetry => "symmetry",
            BoundaryKind::Periodic => "periodic",
        }
    }
}

/// Incompressible flow (2D Cartesian or axisymmetric): a projection step per time
/// step (advection, implicit viscous step, pressure Poisson equation, correction),
/// driven by the model's capillary forcing and optional gravity, carrying every model
/// field. The model must declare density and viscosity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowConfig {
    /// Per axis `[low side, high side]`, each `no_slip`, `free_slip` (on `wall`
    /// sides of `domain.boundary`), `symmetry` (on the axis) or `periodic` (on
    /// periodic sides). Default: `no_slip` on every wall, the domain's kind elsewhere.
    #[serde(default)]
    pub boundary: Option<Vec<[FlowBoundaryKind; 2]>>,
    /// Form of the capillary (Korteweg) forcing: `mu_grad_phi` (`Σ μ_ψ ∇ψ`, default)
    /// or `phi_grad_mu` (`−Σ ψ ∇μ_ψ`); they differ by a gradient absorbed into the
    /// pressure.
    #[serde(default)]
    pub forcing: ForcingForm,
    /// Gravitational acceleration `[g_r, g_z]` (or `[g_x, g_y]`), m/s²; the body force
    /// is `ρ g`. Default `[0, 0]`. In axisymmetric geometry `g_r` must be 0.
    #[serde(default)]
    pub gravity: [f64; 2],
    /// Advective Courant number `C` of the flow, `Δt ≤ C h/|u|`, in (0, 1]
    /// (`≤ 0.25` keeps bounded advected fields bounded). Default 0.25.
    #[serde(default = "default_flow_cfl")]
    pub cfl: f64,
    /// Relative residual of the implicit viscous solve, in (0, 1). Default 1e-8.
    #[serde(default = "default_solver_tolerance")]
    pub viscous_tolerance: f64,
    /// Relative residual of the pressure solve, in (0, 1): the projected velocity's
    /// divergence norm is at most this fraction of the predicted one. Default 1e-8.
    #[serde(default = "default_solver_tolerance")]
    pub pressure_tolerance: f64,
    /// Iteration cap of each multigrid-preconditioned Krylov solve (≥ 1); a solve
    /// that does not converge within it stops the run. Default 200.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// Flux limiter of the advection of the model fields and the momentum:
    /// `upwind`, `minmod`, `van_leer`, `monotonized_central`, `koren` or `superbee`.
    /// Default `monotonized_central`.
    #[serde(default = "default_limiter")]
    pub limiter: Limiter,
    /// Surface tension for the capillary time-step limit (Brackbill, Kothe & Zemach
    /// 1992) `Δt ≤ sqrt(ρ̄ h³/(2π σ))`, J/m²: the largest σ of the model's interfaces
    /// (`onsager interfaces <model>`). Default: no capillary limit.
    #[serde(default)]
    pub surface_tension: Option<f64>,
    /// Uniform initial velocity `[u_r, u_z]` (or `[u_x, u_y]`) on every interior
    /// face, m/s, then projected onto the divergence-free fields (its normal
    /// component vanishes on walls and the axis). Default `[0, 0]`.
    #[serde(default)]
    pub initial_velocity: [f64; 2],
}

fn default_flow_cfl() -> f64 {
    0.25
}
fn default_solver_tolerance() -> f64 {
    1e-8
}
fn default_max_iterations() -> usize {
    200
}
fn default_limiter() -> Limiter {
    Limiter::MonotonizedCentral
}

impl Default for FlowConfig {
    fn default() -> Self {
        FlowConfig {
            boundary: None,
            forcing: ForcingForm::default(),
            gravity: [0.0; 2],
            cfl: default_flow_cfl(),
            viscous_tolerance: default_solver_tolerance(),
            pressure_tolerance: default_solver_tolerance(),
            max_iterations: default_max_iterations(),
            limiter: default_limiter(),
            surface_tension: None,
            initial_velocity: [0.0; 2],
        }
    }
}

const SIDE: [&str; 2] = ["low", "high"];

/// Initial conditions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialConfig {
    /// Interface width `W`, m (> 0): the 88 %–12 % distance of the tanh profile.
    pub width: f64,
    /// Shapes in order, later ones overriding earlier ones.
    pub shapes: Vec<Shape>,
}

/// One shape of the initial condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// The whole domain.
    Background {
        /// Field name → value.
        values: BTreeMap<String, f64>,
    },
    /// The half-space `x_axis < below` (or `x_axis > above`).
    HalfSpace {
        /// Axis index; default the last one (z).
        #[serde(default)]
        axis: Option<usize>,
        /// Inside where the coordinate is below this, m.
        #[serde(default)]
        below: Option<f64>,
        /// Inside where the coordinate is above this, m.
        #[serde(default)]
        above: Option<f64>,
        /// Override of the interface width, m.
        #[serde(default)]
        width: Option<f64>,
        /// Field name → value.
        values: BTreeMap<String, f64>,
    },
    /// A sphere (disc in 2D Cartesian, sphere in axisymmetric) of centre and radius.
    Sphere {
        /// Centre, m, one entry per dimension.
        centre: Vec<f64>,
        /// Radius, m (> 0).
        radius: f64,
        /// Override of the interface width, m.
        #[serde(default)]
        width: Option<f64>,
        /// Field name → value.
        values: BTreeMap<String, f64>,
    },
}

impl Shape {
    fn values(&self) -> &BTreeMap<String, f64> {
        match self {
            Shape::Background { values }
            | Shape::HalfSpace { values, .. }
            | Shape::Sphere { values, .. } => values,
        }
    }

    /// The smoothed indicator χ at `x` with default width `w`.
    pub fn indicator(&self, x: &[f64], w: f64) -> f64 {
        let (d, w) = match self {
            Shape::Background { .. } => return 1.0,
            Shape::HalfSpace {
                axis,
                below,
                above,
                width,
                ..
            } => {
                let a = axis.unwrap_or(x.len() - 1);
                let d = match (below, above) {
                    (Some(h), _) => x[a] - h,
                    (None, Some(h)) => h - x[a],
                    (None, None) => f64::INFINITY,
                };
                (d, width.unwrap_or(w))
            }
            Shape::Sphere {
                centre,
                radius,
                width,
                ..
            } => {
                let r2: f64 = x.iter().zip(centre).map(|(x, c)| (x - c) * (x - c)).sum();
                (r2.sqrt() - radius, width.unwrap_or(w))
            }
        };
        0.5 * (1.0 - (2.0 * d / w).tanh())
    }
}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

impl RunConfig {
    /// Parse TOML (unknown keys and wrong types are errors with line numbers).
    pub fn from_toml_str(s: &str) -> Result<Self, ConfigError> {
        toml::from_str(s).map_err(|e| ConfigError(vec![e.to_string()]))
    }

    /// Every problem with this configuration for a `dim`-dimensional run of the
    /// model described by `info`.
    pub fn validate(&self, info: &ModelInfo, dim: usize) -> Result<(), ConfigError> {
        let mut e = Vec::new();
        let d = &self.domain;
        let lo = d.lo.clone().unwrap_or(vec![0.0; dim]);
        if lo.len() != dim {
            e.push(format!(
                "domain.lo has {} entries, the run is {dim}-dimensional",
                lo.len()
            ));
        }
        if d.hi.len() != dim {
            e.push(format!(
                "domain.hi has {} entries, the run is {dim}-dimensional",
                d.hi.len()
            ));
        }
        if d.base_cells.len() != dim {
            e.push(format!(
                "domain.base_cells has {} entries, the run is {dim}-dimensional",
                d.base_cells.len()
            ));
        }
        for (a, (l, h)) in lo.iter().zip(&d.hi).enumerate() {
            if !(l.is_finite() && h.is_finite() && h > l) {
                e.push(format!(
                    "domain: axis {a} has size {} m (hi {h} − lo {l}); it must be positive",
                    h - l
                ));
            }
        }
        let bc = self.mesh.block_cells;
        let block_ok = bc.is_multiple_of(2) && bc >= 2 * GHOSTS;
        if !block_ok {
            e.push(format!(
                "mesh.block_cells {bc} must be even and at least {}",
                2 * GHOSTS
            ));
        }
        for (a, &n) in d.base_cells.iter().enumerate() {
            if n == 0 {
                e.push(format!("domain.base_cells[{a}] is 0; it must be positive"));
            } else if block_ok && !n.is_multiple_of(bc) {
                e.push(format!(
                    "domain.base_cells[{a}] = {n} is not a whole number of blocks of \
                     mesh.block_cells = {bc}"
                ));
            }
        }
        if let Some(b) = &d.boundary {
            if b.len() != dim {
                e.push(format!(
                    "domain.boundary has {} entries, the run is {dim}-dimensional",
                    b.len()
                ));
            }
        }
        if let Some(b) = &d.boundary {
            for (a, sides) in b.iter().enumerate() {
                let p = sides.map(|s| s == BoundaryKind::Periodic);
                if p[0] != p[1] {
                    e.push(format!(
                        "domain.boundary[{a}]: periodic must be set on both sides"
                    ));
                }
            }
        }
        if d.geometry == Geometry::Axisymmetric {
            if dim != 2 {
                e.push(format!(
                    "domain: axisymmetric geometry needs 2 dimensions (r, z), not {dim}"
                ));
            }
            if lo.first().is_some_and(|&r| r < 0.0) {
                e.push(format!(
                    "domain.lo[0] = {} m: r must be non-negative",
                    lo[0]
                ));
            }
            if d.boundary
                .as_ref()
                .is_some_and(|b| b.first().is_some_and(|s| s[0] == BoundaryKind::Periodic))
            {
                e.push("domain.boundary[0]: the r axis cannot be periodic".into());
            }
        }
        let m = &self.mesh;
        if m.band[0].partial_cmp(&m.band[1]) != Some(std::cmp::Ordering::Less) {
            e.push(format!(
                "mesh.band [{}, {}] must have low < high",
                m.band[0], m.band[1]
            ));
        }
        if let Some(t) = m.gradient_threshold {
            if !positive(t) {
                e.push(format!("mesh.gradient_threshold {t} must be positive"));
            }
        }
        if m.max_level > mesh::MAX_LEVEL {
            e.push(format!(
                "mesh.max_level {} above the supported {}",
                m.max_level,
                mesh::MAX_LEVEL
            ));
        }
        if m.buffer > GHOSTS {
            e.push(format!(
                "mesh.buffer {} above the ghost width {GHOSTS}",
                m.buffer
            ));
        }
        let t = &self.time;
        if !positive(t.t_end) {
            e.push(format!("time.t_end {} s must be positive", t.t_end));
        }
        if !(t.cfl > 0.0 && t.cfl <= 1.0) {
            e.push(format!("time.cfl {} must lie in (0, 1]", t.cfl));
        }
        for (k, v) in [("time.dt_max", t.dt_max), ("time.dt_fixed", t.dt_fixed)] {
            if let Some(v) = v {
                if !positive(v) {
                    e.push(format!("{k} {v} s must be positive"));
                }
            }
        }
        if t.dt_every == 0 {
            e.push("time.dt_every must be at least 1".into());
        }
        for (name, v) in &self.params {
            if !info.params.iter().any(|p| p.name == name) {
                let known: Vec<_> = info.params.iter().map(|p| p.name).collect();
                e.push(format!(
                    "params.{name}: model `{}` has no such parameter (known: {})",
                    info.name,
                    known.join(", ")
                ));
            } else if !v.is_finite() {
                e.push(format!("params.{name} = {v} must be finite"));
            }
        }
        let ic = &self.initial;
        if !positive(ic.width) {
            e.push(format!("initial.width {} m must be positive", ic.width));
        }
        let known: Vec<&str> = info.fields.iter().map(|f| f.name).collect();
        for (i, s) in ic.shapes.iter().enumerate() {
            for (name, v) in s.values() {
                if !known.contains(&name.as_str()) {
                    let dep = info.dependent.iter().any(|d| d.name == name);
                    e.push(if dep {
                        format!(
                            "initial.shapes[{i}]: `{name}` is a dependent field of `{}`; set the independent ones ({})",
                            info.name,
                            known.join(", ")
                        )
                    } else {
                        format!(
                            "initial.shapes[{i}]: model `{}` has no field `{name}` (fields: {})",
                            info.name,
                            known.join(", ")
                        )
                    });
                }
                if !v.is_finite() {
                    e.push(format!(
                        "initial.shapes[{i}].values.{name} = {v} must be finite"
                    ));
                }
            }
            match s {
                Shape::Background { .. } => {}
                Shape::HalfSpace {
                    axis,
                    below,
                    above,
                    width,
                    ..
                } => {
                    if axis.is_some_and(|a| a >= dim) {
                        e.push(format!(
                            "initial.shapes[{i}]: axis {} out of range for {dim} dimensions",
                            axis.unwrap()
                        ));
                    }
                    if below.is_some() == above.is_some() {
                        e.push(format!("initial.shapes[{i}]: a half_space needs exactly one of `below`, `above`"));
                    }
                    if width.is_some_and(|w| !positive(w)) {
                        e.push(format!("initial.shapes[{i}]: width must be positive"));
                    }
                }
                Shape::Sphere {
                    centre,
                    radius,
                    width,
                    ..
                } => {
                    if centre.len() != dim {
                        e.push(format!("initial.shapes[{i}]: centre has {} entries, the run is {dim}-dimensional", centre.len()));
                    }
                    if !positive(*radius) {
                        e.push(format!(
                            "initial.shapes[{i}]: radius {radius} m must be positive"
                        ));
                    }
                    if width.is_some_and(|w| !positive(w)) {
                        e.push(format!("initial.shapes[{i}]: width must be positive"));
                    }
                }
            }
        }
        for f in &known {
            let covered = ic
                .shapes
                .iter()
                .any(|s| matches!(s, Shape::Background { values } if values.contains_key(*f)));
            if !covered {
                e.push(format!(
                    "initial: field `{f}` has no value in a `background` shape"
                ));
            }
        }
        self.validate_flow(info, dim, &mut e);
        if e.is_empty() {
            Ok(())
        } else {
            Err(ConfigError(e))
        }
    }

    /// The domain of a `D`-dimensional run (call [`RunConfig::validate`] first).
    pub fn domain<const D: usize>(&self) -> Result<Domain<D>, ConfigError> {
        let d = &self.domain;
        if d.hi.len() != D || d.base_cells.len() != D {
            return Err(ConfigError(vec![format!(
                "domain needs {D} entries per axis"
            )]));
        }
        let lo = d.lo.clone().unwrap_or(vec![0.0; D]);
        let out = Domain {
            lo: std::array::from_fn(|a| lo[a]),
            hi: std::array::from_fn(|a| d.hi[a]),
            geometry: d.geometry.metric(),
            boundaries: {
                let kinds = self.boundary_kinds(D);
                std::array::from_fn(|a| kinds[a].map(BoundaryKind::boundary))
            },
        };
        out.validate()
            .map_err(|e| ConfigError(vec![format!("domain: {e}")]))?;
        Ok(out)
    }

    /// The kind of every domain side, `[axis][side]`, defaults included (walls,
    /// except `symmetry` at r = 0 in axisymmetric geometry).
    pub fn boundary_kinds(&self, dim: usize) -> Vec<[BoundaryKind; 2]> {
        let d = &self.domain;
        let r0 =
            d.lo.as_ref()
                .and_then(|l| l.first().copied())
                .unwrap_or(0.0);
        (0..dim)
            .map(|a| match &d.boundary {
                Some(b) if a < b.len() => b[a],
                _ if a == 0 && d.geometry == Geometry::Axisymmetric && r0 == 0.0 => {
                    [BoundaryKind::Symmetry, BoundaryKind::Wall]
                }
                _ => [BoundaryKind::Wall; 2],
            })
            .collect()
    }

    /// The flow condition of every side, `[axis][side]`, defaults included (no-slip
    /// on walls); `None` without a `[flow]` section.
    pub fn flow_boundary_kinds(&self) -> Option<Vec<[FlowBoundaryKind; 2]>> {
        let flow = self.flow.as_ref()?;
        let mesh = self.boundary_kinds(2);
        Some(match &flow.boundary {
            Some(b) => b.clone(),
            None => mesh
                .iter()
                .map(|s| s.map(FlowBoundaryKind::default_for))
                .collect(),
        })
    }

    /// The flow solver's boundaries `[axis][side]` (call [`RunConfig::validate`]
    /// first); `None` without a `[flow]` section.
    pub fn flow_boundaries(&self) -> Option<[[FlowBoundary; 2]; 2]> {
        let kinds = self.flow_boundary_kinds()?;
        (kinds.len() == 2).then(|| std::array::from_fn(|a| kinds[a].map(|k| k.boundary())))
    }

    fn validate_flow(&self, info: &ModelInfo, dim: usize, e: &mut Vec<String>) {
        let Some(f) = &self.flow else {
            return;
        };
        if !info.has_flow {
            e.push(format!(
                "flow: model `{}` declares no density and viscosity, so it cannot be coupled \
                 to the flow; remove the [flow] section",
                info.name
            ));
        }
        if dim != 2 {
            e.push(format!(
                "flow: the coupled flow solver is 2D (Cartesian or axisymmetric), the run is \
                 {dim}-dimensional"
            ));
            return;
        }
        let mesh = self.boundary_kinds(2);
        if let Some(b) = &f.boundary {
            if b.len() != 2 {
                e.push(format!(
                    "flow.boundary has {} entries, the run is 2-dimensional",
                    b.len()
                ));
            } else {
                for (a, sides) in b.iter().enumerate() {
                    for (s, k) in sides.iter().enumerate() {
                        if !k.fits(mesh[a][s]) {
                            let allowed = match mesh[a][s] {
                                BoundaryKind::Wall => "no_slip or free_slip",
                                BoundaryKind::Symmetry => "symmetry",
                                BoundaryKind::Periodic => "periodic",
                            };
                            e.push(format!(
                                "flow.boundary[{a}][{s}] (axis {a}, {} side) is `{}` but \
                                 domain.boundary there is `{}`; it must be {allowed}",
                                SIDE[s],
                                k.name(),
                                mesh[a][s].name()
                            ));
                        }
                    }
                }
            }
        }
        let g = f.gravity;
        if g.iter().any(|v| !v.is_finite()) {
            e.push(format!("flow.gravity {g:?} m/s² must be finite"));
        } else if self.domain.geometry == Geometry::Axisymmetric && g[0] != 0.0 {
            e.push(format!(
                "flow.gravity[0] = {} m/s²: in axisymmetric geometry gravity must lie along \
                 the axis (g_r = 0)",
                g[0]
            ));
        }
        if !(f.cfl > 0.0 && f.cfl <= 1.0) {
            e.push(format!("flow.cfl {} must lie in (0, 1]", f.cfl));
        }
        for (k, v) in [
            ("flow.viscous_tolerance", f.viscous_tolerance),
            ("flow.pressure_tolerance", f.pressure_tolerance),
        ] {
            if !(v > 0.0 && v < 1.0) {
                e.push(format!("{k} {v} must lie in (0, 1)"));
            }
        }
        if f.max_iterations == 0 {
            e.push("flow.max_iterations must be at least 1".into());
        }
        if let Some(s) = f.surface_tension {
            if !positive(s) {
                e.push(format!("flow.surface_tension {s} J/m² must be positive"));
            }
        }
        let u = f.initial_velocity;
        if u.iter().any(|v| !v.is_finite()) {
            e.push(format!("flow.initial_velocity {u:?} m/s must be finite"));
        } else if mesh[0][0] == BoundaryKind::Symmetry && u[0] != 0.0 {
            e.push(format!(
                "flow.initial_velocity[0] = {} m/s: a radial velocity is not allowed with a \
                 symmetry axis (u_r = 0 at r = 0)",
                u[0]
            ));
        }
    }

    /// The level-0 forest: `base_cells / block_cells` root blocks per axis (call
    /// [`RunConfig::validate`] first).
    pub fn forest<const D: usize>(&self) -> Result<Forest<D>, ConfigError> {
        let domain = self.domain::<D>()?;
        let bc = self.mesh.block_cells;
        let roots: [usize; D] = std::array::from_fn(|a| self.domain.base_cells[a] / bc.max(1));
        let layout = if bc.is_multiple_of(2) && bc >= 2 * GHOSTS {
            BlockLayout::new(bc)
        } else {
            return Err(ConfigError(vec![format!(
                "mesh.block_cells {bc} must be even and at least {}",
                2 * GHOSTS
            )]));
        };
        Forest::uniform(domain, roots, layout, 0)
            .map_err(|e| ConfigError(vec![format!("mesh: {e}")]))
    }

    /// Stepping options.
    pub fn step_options(&self) -> StepOptions {
        StepOptions {
            integrator: self.time.integrator,
            cfl: self.time.cfl,
            dt_max: self.time.dt_max.unwrap_or(f64::INFINITY),
            dt_fixed: self.time.dt_fixed,
            dt_every: self.time.dt_every,
            regrid_every: if self.mesh.max_level > 0 {
                self.mesh.regrid_every
            } else {
                0
            },
        }
    }

    /// Refinement policy (none for a uniform mesh).
    pub fn regrid_policy(&self) -> Option<RegridPolicy> {
        (self.mesh.max_level > 0).then_some(RegridPolicy {
            max_level: self.mesh.max_level,
            band: self.mesh.band,
            gradient_threshold: self.mesh.gradient_threshold,
            buffer: self.mesh.buffer,
        })
    }

    /// The initial fields at `x` into `out` (independent fields of `info`, in order).
    pub fn initial_value(&self, info: &ModelInfo, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for s in &self.initial.shapes {
            let chi = s.indicator(x, self.initial.width);
            for (name, v) in s.values() {
                if let Some(k) = info.fields.iter().position(|f| f.name == name) {
                    out[k] = (1.0 - chi) * out[k] + chi * v;
                }
            }
        }
    }
}

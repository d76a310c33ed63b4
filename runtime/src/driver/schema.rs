//! The run configuration's schema (`onsager run --config FILE.toml`): domain, mesh
//! refinement, time stepping, output, model parameters, initial conditions
//! ([`super::initial`]) and the optional `[flow]` section; and what the driver builds
//! from it: the domain and level-0 forest, the stepping options, the refinement policy
//! and the coupling's [`CoupledSettings`]. Unknown keys are rejected;
//! [`RunConfig::validate`] ([`super::validate`]) reports every bad value at once.
//!
//! The domain and flow boundaries and the geometry are the mesh and flow layers' own
//! enums ([`Boundary`], [`Geometry`], [`FlowBoundary`]), deserialised by their names
//! (`wall`, `symmetry`, `periodic`; `no_slip`, `free_slip`; `cartesian`,
//! `axisymmetric`).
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

use super::initial::InitialConfig;
use super::validate::ConfigError;
use crate::flow::advection::Limiter;
use crate::flow::coupled::{CoupledSettings, Splitting};
use crate::flow::mac::FlowBoundary;
use crate::flow::multigrid::Smoother;
use crate::flow::timestep::CapillaryLimit;
use crate::mesh::{BlockLayout, Boundary, Domain, Forest, Geometry, GHOSTS};
use crate::model::{ForcingForm, Model};
use crate::solver::{Integrator, RegridPolicy, StepOptions};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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
    /// The wetting diagnostics of spec §8 as CSV columns of every row (2D: the triple
    /// junction, its angles, base radius, contact-line speed, compositions, phase
    /// volumes; see [`crate::analysis::WettingTracker`]); absent: none.
    #[serde(default)]
    pub wetting: Option<crate::analysis::WettingProbeSpec>,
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
    pub boundary: Option<Vec<[Boundary; 2]>>,
}

/// The default flow condition of a domain side: no-slip on walls, the side's own
/// kind on the axis and periodic sides.
pub fn default_flow_boundary(mesh: Boundary) -> FlowBoundary {
    match mesh {
        Boundary::Wall => FlowBoundary::NoSlip,
        Boundary::SymmetryAxis => FlowBoundary::SymmetryAxis,
        Boundary::Periodic => FlowBoundary::Periodic,
    }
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
    /// The memory the mesh may plan to use, GiB: a grid whose estimate exceeds it is
    /// refused before allocation ([`super::estimate`]; the environment variable
    /// `ONSAGER_MEMORY_LIMIT_GIB` overrides it). Default: 75 % of physical memory.
    #[serde(default)]
    pub memory_limit_gib: Option<f64>,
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
            memory_limit_gib: None,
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
    /// Stop when the run has taken this many steps, counted from t = 0 (so a resumed
    /// run stops where the uninterrupted one would), even before `t_end`. Default: no
    /// limit.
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
    /// Write a checkpoint every this many steps and at the end (and on SIGINT or
    /// SIGTERM, when the caller asks the run to stop); 0 only at the end. Default 100.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: u64,
    /// How the `.vtu` frames store their arrays: `binary` (appended base64, corner
    /// points shared within a leaf block) or `ascii`. Default `binary`.
    #[serde(default)]
    pub vtk_format: crate::io::vtk::VtuEncoding,
}

fn default_vtk_frames() -> u64 {
    10
}
fn default_csv_every() -> u64 {
    10
}
fn default_checkpoint_every() -> u64 {
    100
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            vtk_frames: default_vtk_frames(),
            csv_every: default_csv_every(),
            checkpoint_every: default_checkpoint_every(),
            vtk_format: crate::io::vtk::VtuEncoding::default(),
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
    pub boundary: Option<Vec<[FlowBoundary; 2]>>,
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
    /// The criterion of the capillary limit (needs `surface_tension`):
    /// `brackbill` (default), the inviscid `sqrt(ρ̄ h³/(2π σ))`, or
    /// `galusinski_vigneaux`, `½ (C₂ τ_μ + sqrt((C₂ τ_μ)² + 4 C₁ τ_ρ²))` with
    /// `τ_μ = μ_min h/σ`, `τ_ρ = sqrt(ρ̄ h³/σ)`, `C₁ = 0.01`, `C₂ = 10` (Galusinski &
    /// Vigneaux 2008; the implicit viscous step damps the shortest capillary waves),
    /// `μ_min` the smallest viscosity of the initial state (`runtime::flow::timestep`).
    #[serde(default)]
    pub capillary_limit: CapillaryLimit,
    /// Uniform initial velocity `[u_r, u_z]` (or `[u_x, u_y]`) on every interior
    /// face, m/s, then projected onto the divergence-free fields (its normal
    /// component vanishes on walls and the axis). Default `[0, 0]`.
    #[serde(default)]
    pub initial_velocity: [f64; 2],
    /// Model sub-steps: with a cap `n ≥ 1`, `Δt` is bound by the flow's limits alone
    /// and the model integrates each flow step by `⌈Δt/Δt_model⌉ ≤ n` equal explicit
    /// sub-steps of at most its own stable step (a stiff diffusion or Cahn–Hilliard
    /// limit far below the capillary one); a step that would need more stops the run.
    /// Default: none, the model's stable step binds `Δt` too.
    #[serde(default)]
    pub model_substeps: Option<u32>,
    /// How a step composes advection, model and flow (`runtime::flow::coupled`,
    /// `Splitting`): `lie` (default: advection by the step's starting velocity, the
    /// backward-Euler flow step; first order in Δt) or `second_order` (the flow
    /// step's variable-step BDF2, advection by the velocity extrapolated to the
    /// middle of each chunk of model sub-steps, alternating with them; a chunk
    /// moves the fields at most 0.05 of a cell).
    #[serde(default)]
    pub splitting: Splitting,
    /// The Gauss–Seidel ordering of the viscous and pressure multigrid smoothers:
    /// `multicolour` (default: a greedy colouring, the rows of a colour in parallel
    /// and stored by colour; the same bits on any thread count and, split over MPI
    /// ranks, on any number of ranks) or `lexicographic` (serial, in grid order; the
    /// default before 18 Dec, different bits at the solvers' tolerance; a run with it
    /// does not split over ranks).
    #[serde(default = "default_smoother")]
    pub smoother: Smoother,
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
fn default_smoother() -> Smoother {
    Smoother::Multicolour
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
            capillary_limit: CapillaryLimit::Brackbill,
            initial_velocity: [0.0; 2],
            model_substeps: None,
            splitting: Splitting::Lie,
            smoother: default_smoother(),
        }
    }
}

impl RunConfig {
    /// Parse TOML (unknown keys and wrong types are errors with line numbers).
    pub fn from_toml_str(s: &str) -> Result<Self, ConfigError> {
        toml::from_str(s).map_err(|e| ConfigError(vec![e.to_string()]))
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
            geometry: d.geometry,
            boundaries: {
                let sides = self.boundaries(D);
                std::array::from_fn(|a| sides[a])
            },
        };
        out.validate()
            .map_err(|e| ConfigError(vec![format!("domain: {e}")]))?;
        Ok(out)
    }

    /// Every domain side, `[axis][side]`, defaults included (walls, except the
    /// symmetry axis at r = 0 in axisymmetric geometry).
    pub fn boundaries(&self, dim: usize) -> Vec<[Boundary; 2]> {
        let d = &self.domain;
        let r0 =
            d.lo.as_ref()
                .and_then(|l| l.first().copied())
                .unwrap_or(0.0);
        (0..dim)
            .map(|a| match &d.boundary {
                Some(b) if a < b.len() => b[a],
                _ if a == 0 && d.geometry == Geometry::Axisymmetric && r0 == 0.0 => {
                    [Boundary::SymmetryAxis, Boundary::Wall]
                }
                _ => [Boundary::Wall; 2],
            })
            .collect()
    }

    /// The flow condition of every side, `[axis][side]`, defaults included (no-slip
    /// on walls); `None` without a `[flow]` section.
    pub fn flow_boundary_list(&self) -> Option<Vec<[FlowBoundary; 2]>> {
        let flow = self.flow.as_ref()?;
        let mesh = self.boundaries(2);
        Some(match &flow.boundary {
            Some(b) => b.clone(),
            None => mesh.iter().map(|s| s.map(default_flow_boundary)).collect(),
        })
    }

    /// The flow solver's boundaries `[axis][side]` (call [`RunConfig::validate`]
    /// first); `None` without a `[flow]` section.
    pub fn flow_boundaries(&self) -> Option<[[FlowBoundary; 2]; 2]> {
        let sides = self.flow_boundary_list()?;
        (sides.len() == 2).then(|| std::array::from_fn(|a| sides[a]))
    }

    /// The coupling's settings of a `[flow]` section (call [`RunConfig::validate`]
    /// first), with `rho` and `mu`, the density and viscosity ranges of the capillary
    /// time-step limit, from the initial state; `None` without a `[flow]` section.
    pub fn coupled_settings(&self, rho: [f64; 2], mu: [f64; 2]) -> Option<CoupledSettings> {
        let f = self.flow.as_ref()?;
        Some(CoupledSettings {
            boundary: self.flow_boundaries()?,
            forcing: f.forcing,
            gravity: f.gravity,
            limiter: f.limiter,
            viscous_tolerance: f.viscous_tolerance,
            pressure_tolerance: f.pressure_tolerance,
            max_iterations: f.max_iterations,
            cfl: f.cfl,
            rho,
            surface_tension: f.surface_tension,
            capillary: f.capillary_limit,
            mu_min: match f.capillary_limit {
                CapillaryLimit::Brackbill => None,
                CapillaryLimit::GalusinskiVigneaux => Some(mu[0]),
            },
            ceiling: self.time.dt_max,
            regrid_every: self.step_options().regrid_every,
            model_substeps: f.model_substeps,
            splitting: f.splitting,
            smoother: f.smoother,
        })
    }

    /// Set the configuration's `[params]` on `model` (call [`RunConfig::validate`]
    /// first, which checks the names).
    pub fn apply_params<const D: usize, M: Model<D> + ?Sized>(
        &self,
        model: &mut M,
    ) -> Result<(), ConfigError> {
        for (name, &v) in &self.params {
            model
                .set_param(name, v)
                .map_err(|e| ConfigError(vec![format!("params.{name}: {e}")]))?;
        }
        Ok(())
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
}

//! The contract between a generated model and the runtime: static metadata
//! (fields, constraints, parameters, laws) and allocation-free point kernels
//! evaluated at cell centres or faces from gathered values and gradients.
//!
//! With `f(ψ, ∇ψ)` the free-energy density, the runtime computes for every
//! independent field
//!
//! ```text
//! μ_ψ = δF/δψ = ∂f/∂ψ − ∇·(∂f/∂∇ψ)
//! ```
//!
//! from [`Model::local_potential`] at cell centres and the divergence of
//! [`Model::gradient_flux`] on faces (the divergence is the geometry's), then
//! advances `∂ψ/∂t = −M_ψ μ_ψ` for Allen–Cahn fields and
//! `∂ψ/∂t = −∇·J_ψ` with the face flux [`Model::conserved_flux`] for conserved
//! ones.
//!
//! A generated model may also provide block sweeps ([`Model::sweep_potentials`],
//! [`Model::sweep_rates`]): the same discretisation as the runtime's point-kernel
//! path (`solver::operators`) on one block's interior, as straight loops over rows
//! that read the block's values through constant strides ([`SweepBlock`]), and
//! the ghost cells those loops read ([`SweepReach`]).

pub use crate::mesh::GhostReach;

/// What kind of unknown a field is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// Non-conserved order parameter, evolved by Allen–Cahn.
    Phase,
    /// Conserved quantity, evolved by the divergence of a flux.
    Species,
}

/// An independent field.
#[derive(Clone, Copy, Debug)]
pub struct FieldInfo {
    /// Name as declared.
    pub name: &'static str,
    /// Kind.
    pub kind: FieldKind,
    /// Whether its energy has a gradient term (so μ needs a divergence).
    pub has_gradient_energy: bool,
}

/// A dependent field `ψ = constant + Σ coeff_k ψ_k` over independent field indices.
#[derive(Clone, Copy, Debug)]
pub struct DependentInfo {
    /// Name as declared.
    pub name: &'static str,
    /// Kind of the fields it is built from.
    pub kind: FieldKind,
    /// Constant term.
    pub constant: f64,
    /// `(coefficient, independent field index)` pairs.
    pub terms: &'static [(f64, usize)],
}

impl DependentInfo {
    /// The dependent value from the independent values.
    pub fn value(&self, independent: &[f64]) -> f64 {
        self.terms
            .iter()
            .fold(self.constant, |acc, &(c, k)| acc + c * independent[k])
    }
}

/// A model parameter.
#[derive(Clone, Copy, Debug)]
pub struct ParamInfo {
    /// Name as declared.
    pub name: &'static str,
    /// Declared default.
    pub default: f64,
    /// Doc comment (meaning and units).
    pub doc: &'static str,
}

/// One derived equation in readable form.
#[derive(Clone, Copy, Debug)]
pub struct DerivedEquation {
    /// What it is (e.g. `δG/δphi_L`).
    pub name: &'static str,
    /// Plain-text form.
    pub text: &'static str,
    /// LaTeX form.
    pub latex: &'static str,
}

/// Operation counts of one generated kernel.
#[derive(Clone, Copy, Debug)]
pub struct KernelStats {
    /// Kernel name.
    pub name: &'static str,
    /// Weighted operation count of the derived expressions before simplification.
    pub ops_derived: usize,
    /// After e-graph simplification.
    pub ops_simplified: usize,
    /// After common-subexpression elimination (the emitted straight-line code).
    pub ops_emitted: usize,
}

/// Which equivalent form of the capillary (Korteweg) forcing to evaluate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForcingForm {
    /// `F = −Σ ψ ∇μ_ψ`.
    PhiGradMu,
    /// `F = Σ μ_ψ ∇ψ` (differs by a gradient absorbed into the pressure).
    #[default]
    MuGradPhi,
}

/// Static description of a model.
#[derive(Clone, Copy, Debug)]
pub struct ModelInfo {
    /// Model name.
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Independent fields, in kernel order.
    pub fields: &'static [FieldInfo],
    /// Dependent fields.
    pub dependent: &'static [DependentInfo],
    /// Parameters, in declaration order.
    pub params: &'static [ParamInfo],
    /// Whether the model declares density and viscosity.
    pub has_flow: bool,
    /// Every derived equation.
    pub equations: &'static [DerivedEquation],
    /// Operation counts per kernel.
    pub stats: &'static [KernelStats],
    /// Wall time of derivation + simplification + CSE + emission in the macro, seconds.
    pub derive_seconds: f64,
}

/// The state gathered at one evaluation point (a cell centre or a face).
///
/// `value` and `grad` are indexed by independent field; `potential` and
/// `grad_potential` hold μ_ψ and ∇μ_ψ where the caller has them (zero otherwise).
#[derive(Clone, Copy, Debug)]
pub struct Point<'a, const D: usize> {
    /// Field values ψ_k.
    pub value: &'a [f64],
    /// Field gradients ∇ψ_k.
    pub grad: &'a [[f64; D]],
    /// Potentials μ_k = δF/δψ_k.
    pub potential: &'a [f64],
    /// Potential gradients ∇μ_k.
    pub grad_potential: &'a [[f64; D]],
    /// Coordinates (r, z) in axisymmetric geometry.
    pub coord: [f64; D],
}

impl<'a, const D: usize> Point<'a, D> {
    /// The point of field values and gradients `value`, `grad` with potentials
    /// and potential gradients `potential`, `grad_potential`, at the origin
    /// (place it with [`Point::at`]).
    pub fn new(
        value: &'a [f64],
        grad: &'a [[f64; D]],
        potential: &'a [f64],
        grad_potential: &'a [[f64; D]],
    ) -> Self {
        Point {
            value,
            grad,
            potential,
            grad_potential,
            coord: [0.0; D],
        }
    }

    /// The same point at the coordinates `coord`.
    pub fn at(self, coord: [f64; D]) -> Self {
        Point { coord, ..self }
    }
}

/// Error from setting a parameter by name.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamError {
    /// No parameter has this name.
    Unknown(String),
    /// The value is NaN or infinite.
    NotFinite(String),
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamError::Unknown(n) => write!(f, "unknown parameter `{n}`"),
            ParamError::NotFinite(n) => write!(f, "parameter `{n}` must be finite"),
        }
    }
}
impl std::error::Error for ParamError {}

/// A state outside the domain of a model's expressions: an operation whose
/// argument violates what it needs (`ln` and real-power bases > 0, `sqrt` ≥ 0,
/// divisors ≠ 0), named in terms of the model's own expression.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DomainError {
    /// The operation as written in the model, e.g. `ln(x_C)`.
    pub operation: &'static str,
    /// What it needs, e.g. `x_C > 0`.
    pub requirement: &'static str,
    /// The argument, e.g. `x_C`.
    pub argument: &'static str,
    /// The argument's value at the rejected state.
    pub value: f64,
}

impl std::fmt::Display for DomainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} needs {}, got {} = {}",
            self.operation, self.requirement, self.argument, self.value
        )
    }
}
impl std::error::Error for DomainError {}

/// Which of a model's two compilations of its block sweeps runs: `0` not yet
/// decided, `1` the AVX2 one, `2` the baseline one (SSE2 on x86-64).
static WIDE_SIMD: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// Whether the generated block sweeps run their AVX2 compilation: the processor has
/// AVX2 and [`set_wide_simd`] did not turn it off. Both compilations perform the
/// same IEEE operations (no fused multiply–add), so they give the same bits.
#[inline]
pub fn wide_simd() -> bool {
    use std::sync::atomic::Ordering;
    match WIDE_SIMD.load(Ordering::Relaxed) {
        1 => true,
        2 => false,
        _ => {
            #[cfg(target_arch = "x86_64")]
            let has = std::arch::is_x86_feature_detected!("avx2");
            #[cfg(not(target_arch = "x86_64"))]
            let has = false;
            WIDE_SIMD.store(if has { 1 } else { 2 }, Ordering::Relaxed);
            has
        }
    }
}

/// Allows (`true`, where the processor has AVX2) or forbids (`false`) the AVX2
/// compilation of the block sweeps from now on, process-wide: the baseline one is
/// the wide one's twin in the tests.
pub fn set_wide_simd(allow: bool) {
    #[cfg(target_arch = "x86_64")]
    let has = allow && std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    let has = {
        let _ = allow;
        false
    };
    WIDE_SIMD.store(
        if has { 1 } else { 2 },
        std::sync::atomic::Ordering::Relaxed,
    );
}

/// One block's interior as a generated sweep reads it: `n^D` interior cells, each
/// component `cells` values long with interior cell 0 at offset `first` and a unit
/// step along axis `a` of `strides[a]` values, and the metric hoisted into
/// per-index arrays (the coordinate along axis `a` of a cell depends on its index
/// along `a` only), so that `V`, `A` and the kernel points are the products the
/// block's geometry forms per cell:
///
/// ```text
/// Cartesian:     V = e₀[i] e₁[j],      A₀ = e₁[j],          A₁ = e₀[i]
/// axisymmetric:  V = ρ[i] e₁[j],       A₀ = |f₀[i]| e₁[j],   A₁ = ρ[i]
/// ```
///
/// with `e_a` the cell extents, `f_a` the low-face coordinates and
/// `ρ = (r_hi − r_lo)|r_hi + r_lo|/2` the radial factor per column.
#[derive(Clone, Copy, Debug)]
pub struct SweepBlock<'a, const D: usize> {
    /// Interior cells per axis.
    pub n: usize,
    /// Values per component (ghosts included).
    pub cells: usize,
    /// Offset of interior cell 0 within a component.
    pub first: usize,
    /// Offset step per unit index along each axis.
    pub strides: [usize; D],
    /// `1/Δx_a`, the factor of the normal two-point face gradient.
    pub inv_dx: [f64; D],
    /// `0.5/Δx_a`, the factor of the centred cell gradient.
    pub half_inv_dx: [f64; D],
    /// `[axis][side]`: whether that block face is a wall or the axis (zero flux).
    pub zero_flux: [[bool; 2]; D],
    /// The coordinate metric.
    pub geometry: crate::mesh::Geometry,
    /// Cell extent `hi − lo` per index along each axis (`n` values).
    pub extent: [&'a [f64]; D],
    /// Cell centroid coordinate per index along each axis (`n` values).
    pub centroid: [&'a [f64]; D],
    /// Low-face coordinate per face index along each axis (`n + 1` values).
    pub face: [&'a [f64]; D],
    /// Axisymmetric radial factor `(r_hi − r_lo)|r_hi + r_lo|/2` per index along
    /// axis 0 (`n` values; unused in Cartesian geometry).
    pub radial: &'a [f64],
}

/// The ghost cells a model's block sweeps read ([`Model::sweep_reach`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SweepReach {
    /// Of the state ψ (read by both sweeps).
    pub state: GhostReach,
    /// Of the potentials μ (read by the rate sweep of a model with conserved
    /// fields).
    pub potential: GhostReach,
}

impl SweepReach {
    /// Every ghost cell of both.
    pub const FULL: SweepReach = SweepReach {
        state: GhostReach::FULL,
        potential: GhostReach::FULL,
    };
}

/// What a model is, whatever the dimension it runs in: its metadata and its
/// parameters by name. A supertrait of [`Model<D>`], so a caller reads or sets a
/// parameter without naming a dimension (`m.param("kappa")`, no turbofish).
pub trait ModelDescription: Send + Sync {
    /// Static metadata. For a generated model, the derived equations and the
    /// kernel statistics are those of its 2D derivation (every model has one).
    fn info(&self) -> &'static ModelInfo;
    /// The current value of a parameter.
    fn param(&self, name: &str) -> Option<f64>;
    /// Set a parameter by name.
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError>;
}

/// A phase-field model in `D` dimensions, as the runtime drives it: the point
/// kernels (the dimension-free part is [`ModelDescription`]).
///
/// Every kernel is pointwise, allocation-free and writes into caller-provided
/// slices whose length is the number of independent fields `n = info().fields.len()`.
pub trait Model<const D: usize>: ModelDescription {
    /// Bulk free-energy density f_bulk(ψ) (J/m³ for the reference model).
    fn bulk_energy(&self, p: &Point<D>) -> f64;
    /// Total free-energy density f = f_bulk + f_grad.
    fn energy_density(&self, p: &Point<D>) -> f64;
    /// `out[k] = ∂f/∂ψ_k` (constraints substituted).
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]);
    /// `out[k] = ∂f/∂∇ψ_k`, the gradient-energy flux evaluated on faces.
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]);
    /// `out[k] = M_k` for Allen–Cahn fields, 0 for conserved ones.
    fn allen_cahn_mobility(&self, p: &Point<D>, out: &mut [f64]);
    /// `out[k]`: the rate flux `s J_k` of conserved fields (0 for Allen–Cahn ones),
    /// `J_k = −Σ_j L_kj ∇μ_j`, so that `∂ψ_k/∂t = −∇·out[k]`.
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]);
    /// `out[k * n + j] = L_kj`, the Onsager matrix without the rate factor `s`
    /// (zero outside conserved groups), `n` fields.
    fn onsager_matrix(&self, p: &Point<D>, out: &mut [f64]);
    /// Density ρ(ψ); 0 if the model has no flow.
    fn density(&self, p: &Point<D>) -> f64;
    /// Viscosity μ(ψ); 0 if the model has no flow.
    fn viscosity(&self, p: &Point<D>) -> f64;
    /// Capillary forcing per unit volume from the potentials, in the chosen form.
    fn capillary_forcing(&self, p: &Point<D>, form: ForcingForm) -> [f64; D];
    /// Whether the state is inside the domain of every partial operation of the
    /// model's expressions (generated models check each `ln`, real power, `sqrt`
    /// and division); the first violated condition otherwise.
    fn check_domain(&self, p: &Point<D>) -> Result<(), DomainError> {
        let _ = p;
        Ok(())
    }
    /// Whether [`Model::sweep_potentials`] and [`Model::sweep_rates`] are generated
    /// for this dimension (otherwise the runtime evaluates the point kernels).
    fn has_block_sweeps(&self) -> bool {
        false
    }
    /// The ghost cells [`Model::sweep_potentials`] and [`Model::sweep_rates`] read,
    /// of the state and of the potentials: the runtime fills only those on the
    /// blocks it sweeps. Every ghost cell by default; a generated model reports the
    /// reach of its emitted stencils (one layer without corners for a five-point
    /// Laplacian).
    fn sweep_reach(&self) -> SweepReach {
        SweepReach::FULL
    }
    /// The potentials `μ_k = ∂f/∂ψ_k − (1/V) Σ_faces ±A (∂f/∂∇ψ_k)·n` of every
    /// interior cell of one block into `mu` (same layout as `u`, ghosts of `u`
    /// filled, ghosts of `mu` untouched), with zero flux on the block faces
    /// `b.zero_flux` and every other face evaluated from the ghosts. `rows` is
    /// scratch for the row buffers of face fluxes. Returns whether it ran (`false`:
    /// no sweep, nothing written).
    fn sweep_potentials(
        &self,
        b: &SweepBlock<D>,
        u: &[f64],
        mu: &mut [f64],
        rows: &mut Vec<f64>,
    ) -> bool {
        let _ = (b, u, mu, rows);
        false
    }
    /// The rates `∂ψ_k/∂t = −M_k μ_k − (1/V) Σ_faces ±A J_k·n` of every interior
    /// cell of one block into `rate`. With `mu = Some(μ)` (ghosts filled) the
    /// potentials are read; with `None` (a model without conserved fields) they are
    /// computed in the same sweep and never stored. Returns whether it ran.
    fn sweep_rates(
        &self,
        b: &SweepBlock<D>,
        u: &[f64],
        mu: Option<&[f64]>,
        rate: &mut [f64],
        rows: &mut Vec<f64>,
    ) -> bool {
        let _ = (b, u, mu, rate, rows);
        false
    }
}

impl<M: ModelDescription + ?Sized> ModelDescription for Box<M> {
    fn info(&self) -> &'static ModelInfo {
        (**self).info()
    }
    fn param(&self, name: &str) -> Option<f64> {
        (**self).param(name)
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        (**self).set_param(name, value)
    }
}

/// A boxed model (e.g. `Box<dyn Model<D>>` from a registry) is a model, so the
/// generic driver runs models chosen at run time.
impl<const D: usize, M: Model<D> + ?Sized> Model<D> for Box<M> {
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        (**self).bulk_energy(p)
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        (**self).energy_density(p)
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        (**self).local_potential(p, out)
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        (**self).gradient_flux(p, out)
    }
    fn allen_cahn_mobility(&self, p: &Point<D>, out: &mut [f64]) {
        (**self).allen_cahn_mobility(p, out)
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        (**self).conserved_flux(p, out)
    }
    fn onsager_matrix(&self, p: &Point<D>, out: &mut [f64]) {
        (**self).onsager_matrix(p, out)
    }
    fn density(&self, p: &Point<D>) -> f64 {
        (**self).density(p)
    }
    fn viscosity(&self, p: &Point<D>) -> f64 {
        (**self).viscosity(p)
    }
    fn capillary_forcing(&self, p: &Point<D>, form: ForcingForm) -> [f64; D] {
        (**self).capillary_forcing(p, form)
    }
    fn check_domain(&self, p: &Point<D>) -> Result<(), DomainError> {
        (**self).check_domain(p)
    }
    fn has_block_sweeps(&self) -> bool {
        (**self).has_block_sweeps()
    }
    fn sweep_reach(&self) -> SweepReach {
        (**self).sweep_reach()
    }
    fn sweep_potentials(
        &self,
        b: &SweepBlock<D>,
        u: &[f64],
        mu: &mut [f64],
        rows: &mut Vec<f64>,
    ) -> bool {
        (**self).sweep_potentials(b, u, mu, rows)
    }
    fn sweep_rates(
        &self,
        b: &SweepBlock<D>,
        u: &[f64],
        mu: Option<&[f64]>,
        rate: &mut [f64],
        rows: &mut Vec<f64>,
    ) -> bool {
        (**self).sweep_rates(b, u, mu, rate, rows)
    }
}

//! onsager: phase-field models from a free energy.
//!
//! Write a model with [`model!`], then run it from a run configuration in two lines
//! ([`run`], [`run_toml`]), or give a binary of your own crate the whole `onsager`
//! command line for your models with [`cli::main_with`]:
//!
//! ```no_run
//! use onsager::Registered;
//! # onsager::model! { /// A double well.
//! #   pub struct MyModel; phase phi; energy bulk = phi.powi(2) * (1 - phi).powi(2);
//! #   energy gradient = norm_sq(grad(phi)) / 2; evolve phi = allen_cahn(1); }
//! fn main() -> std::process::ExitCode {
//!     onsager::cli::main_with(&[MyModel::ENTRY.named("my-model")])
//! }
//! ```
#![warn(missing_docs)]
pub use onsager_codegen as codegen;
pub use onsager_runtime as runtime;

pub mod cli;
mod run;
pub mod sensitivity;
pub mod study;
mod verify;

pub use run::{load_config, run, run_entry, run_toml};
pub use runtime::driver::{RunConfig, RunError, RunSummary};
pub use runtime::registry::{ModelEntry, Registered};
pub mod tutorial;

/// Paths that generated code names; not a stable API.
#[doc(hidden)]
pub use onsager_runtime::__private;

/// Declare a phase-field model from its free energy and mobilities.
///
/// The macro derives the variational derivatives `δF/δψ = ∂f/∂ψ − ∇·(∂f/∂∇ψ)`
/// (constraints substituted first), the Onsager fluxes and the capillary forcing,
/// simplifies them with equality saturation, and expands to a model type
/// implementing [`runtime::Model`] for `D = 2`, and for `D = 1` and `D = 3` where
/// the model's expressions exist in that dimension (`coord(1)` or `grad(f)[1]`
/// have no 1D meaning).
///
/// # Syntax
///
/// Every item ends with `;`; a doc comment `///` attaches to the next item.
///
/// | item | meaning |
/// |---|---|
/// | `pub struct Name;` | the generated type (visibility and name), exactly one |
/// | `param P = 1.5;` | a parameter with its default: a constant expression of literals, `PI` and earlier parameters |
/// | `phase phi;` | a non-conserved order parameter |
/// | `species x;` | a conserved field |
/// | `dependent z = 1 - x - y;` | a field eliminated by a constant plus a sum of independent fields with literal coefficients |
/// | `species x in (0, 1);`, `phase phi in [0, 1];`, `dependent z = 1 - x in (0, 1);` | the field's declared domain, open `( )` or closed `[ ]`, literal ends (without one, ℝ) |
/// | `fn P(p) = p.powi(2);` | a helper over scalar arguments, inlined where called; may use parameters, fields and earlier `let`s and `fn`s |
/// | `let G = P(phi) * x;` | a binding (scalar or vector) for the items after it |
/// | `energy bulk = …;` | the bulk free-energy density (required) |
/// | `energy gradient = …;` | the gradient free-energy density (0 if absent) |
/// | `evolve phi = allen_cahn(M);` | `∂φ/∂t = −M δF/δφ` |
/// | `evolve c = diffusion(M);` or `cahn_hilliard(M)` | `∂c/∂t = −∇·J`, `J = −M ∇μ` (an optional second argument is the rate factor `s`) |
/// | `evolve (x, y) = onsager(L, s);` | `∂x_i/∂t = −∇·(s J_i)`, `J_i = −Σ_j L_ij ∇μ_j`, with `L` a matrix `[[L11, L12], [L12, L22]]` or `substitutional([x, y, z], [M_x, M_y, M_z])` (the group's fields in order, then the dependent one) |
/// | `density = …;` and `viscosity = …;` | the flow coupling (both or neither) |
///
/// Expressions: numbers (integers are `f64`), names, `PI`, `+ - * /`, unary `-`,
/// parentheses; `ln exp sqrt tanh abs sin cos` (one argument), `min max pow atan2
/// powi` (two; `powi`'s exponent an integer literal), the methods `x.ln()` …
/// `x.powi(3) x.powf(y) x.min(y) x.max(y) x.atan2(y)`; `if a <= b { e } else { e }`
/// with `< <= > >=` and `else if` chains; `coord(0)`, `coord(1)` (r and z in
/// axisymmetric geometry); vectors: `grad(f)` of any field (through the constraint
/// for a dependent one), `[a, b]`, `dot(u, v)`, `norm_sq(v)`, `v[i]`, `u + v`,
/// `s * v`, `v / s`. `^` is Rust's xor and is rejected. Names starting with `mu_`
/// are reserved for the potentials.
///
/// Every malformed construct is a compile error on its token, all at once.
///
/// # Soundness checks
///
/// Over the declared domain (parameters at their defaults) the macro requires
/// every `ln` argument and real-power base > 0, `sqrt` argument ≥ 0 and divisor
/// ≠ 0; Allen–Cahn and scalar mobilities and rate factors ≥ 0; a symmetric,
/// positive semi-definite Onsager matrix; and a gradient energy convex in ∇ψ. Each
/// is proven by interval arithmetic or the law's structure (a substitutional
/// matrix with every `x_k M_k ≥ 0`), else decided at 256 seeded states of the
/// domain: a violating state is a compile error on the offending token that names
/// the state. `Name::SOUNDNESS` lists every claim with how it was settled.
///
/// # Generated items
///
/// For `pub struct Name;`: `Name { pub params: NameParams }` with `Default`,
/// `Name::new(params)`, `Name::NAME` and `Name::DESCRIPTION`; `NameParams` with one
/// `pub f64` per parameter, serde `Serialize`/`Deserialize` (unknown fields
/// rejected, missing ones defaulted) and `Default` = the declared defaults; and
/// `Name::SOURCE`, the macro body as written; `impl ModelDescription for Name`
/// (parameter access by name, and in `info()` the fields, parameters, derived
/// equations and op counts of the 2D derivation; no dimension to name); and
/// `impl Model<D> for Name` with allocation-free `#[inline]` kernels and
/// `check_domain`, which names the first `ln`, real power, `sqrt` or division whose
/// argument is outside its domain. `Name::verify(states, seed)` runs the generated
/// verification harness on the 2D kernels (against a reference twin evaluating
/// the unsimplified derivation, finite differences, a Taylor test, the Onsager
/// fluxes and one dissipating step) and returns a report with `.assert_ok()`.
///
/// # Example
///
/// ```
/// use onsager::runtime::{Model, ModelDescription, Point};
///
/// onsager::model! {
///     /// A regular-solution binary with a phase field.
///     pub struct Binary;
///
///     /// Interaction energy.
///     param W = 2.0;
///     /// Thermal energy RT.
///     param RT = 1.0;
///     /// Gradient-energy coefficient.
///     param kappa = 0.5 * W;
///
///     /// Order parameter.
///     phase phi;
///     /// Mole fraction of B.
///     species x in (0, 1);
///     /// Mole fraction of A.
///     dependent y = 1 - x in (0, 1);
///
///     fn h(p) = p.powi(2) * (3 - 2 * p);
///     let mixing = RT * (x * ln(x) + y * ln(y)) + W * x * y;
///
///     energy bulk = mixing + h(phi) * x + phi.powi(2) * (1 - phi).powi(2);
///     energy gradient = kappa / 2 * norm_sq(grad(phi));
///
///     evolve phi = allen_cahn(1);
///     evolve x = diffusion(x * y);
/// }
///
/// let m = Binary::default();
/// assert_eq!(Binary::NAME, "Binary");
/// assert_eq!(m.param("kappa"), Some(1.0));
/// let (value, grad) = ([0.5, 0.25], [[0.0; 2]; 2]);
/// let p = Point::new(&value, &grad, &[0.0; 2], &grad);
/// // f = RT (x ln x + y ln y) + W x y + h(φ) x + φ²(1 − φ)² at φ = 1/2, x = 1/4
/// let (x, y) = (0.25f64, 0.75f64);
/// let f = x * x.ln() + y * y.ln() + 2.0 * x * y + 0.5 * x + 0.0625;
/// assert!((m.bulk_energy(&p) - f).abs() < 1e-14);
/// assert!(m.check_domain(&p).is_ok());
/// // x = 1 leaves the domain of ln(y):
/// let out = Point { value: &[0.5, 1.0], ..p };
/// assert_eq!(
///     m.check_domain(&out).unwrap_err().to_string(),
///     "ln(y) needs y > 0, got y = 0"
/// );
/// // The generated harness: emitted kernels against the unsimplified derivation,
/// // finite differences, the Taylor test and one dissipating step.
/// Binary::default().verify(50, 7).assert_ok();
/// ```
pub use onsager_dsl::model;

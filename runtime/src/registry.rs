//! A model as the command line and the facade's `run` find it: its name, the
//! constructors of its default instance in each dimension its `model!` lowers in,
//! its generated verification harness, and optionally an embedded default run
//! configuration. Every `model!` type implements [`Registered`], whose
//! [`Registered::ENTRY`] is that entry under the type's own name.

use crate::harness::{Fault, VerifyReport};
use crate::model::Model;

/// The generated verification harness of a model at its default parameters,
/// optionally with a fault injected into one emitted kernel output.
pub type Verifier = fn(states: usize, seed: u64, fault: Option<Fault>) -> VerifyReport;

/// A model of a registry: a name, constructors of its default instance, its
/// verification harness and its embedded configuration.
#[derive(Clone, Copy)]
pub struct ModelEntry {
    /// The name used on the command line (`dissolutive-wetting`, …).
    pub name: &'static str,
    /// The model in 1D, if it lowers in 1D.
    pub new_1d: Option<fn() -> Box<dyn Model<1>>>,
    /// The model in 2D (every `model!` lowers in 2D).
    pub new_2d: fn() -> Box<dyn Model<2>>,
    /// The model in 3D, if it lowers in 3D.
    pub new_3d: Option<fn() -> Box<dyn Model<3>>>,
    /// The generated harness (`Name::verify`).
    pub verify: Verifier,
    /// The run configuration (TOML) `onsager run NAME` uses without `--config`.
    pub default_config: Option<&'static str>,
    /// The roles of parameters and phases in the interface tool's estimates,
    /// `(role, name)` (`crate::interface::estimates::ROLES`: `V_m`, `liquid`,
    /// `eps2.L`, …). The macro declares `V_m`, the rate factor of a substitutional
    /// `onsager(…, V_m)` law when it is a parameter; the command line's
    /// `--param-map ROLE=NAME` overrides.
    pub roles: &'static [(&'static str, &'static str)],
    /// The `model!` body as written (`Name::SOURCE`): what
    /// `onsager_codegen::dsl::lower::lower_str` lowers to the declaration the
    /// kernels were derived from, for passes run outside the macro (the
    /// parameter sensitivities of `onsager interfaces --fit`).
    pub source: &'static str,
}

impl ModelEntry {
    /// The same entry under another command-line name.
    pub const fn named(self, name: &'static str) -> Self {
        Self { name, ..self }
    }

    /// The same entry with an embedded default run configuration (TOML).
    pub const fn with_default_config(self, toml: &'static str) -> Self {
        Self {
            default_config: Some(toml),
            ..self
        }
    }

    /// The same entry with these roles (replacing the declared ones).
    pub const fn with_roles(self, roles: &'static [(&'static str, &'static str)]) -> Self {
        Self { roles, ..self }
    }

    /// The model's one-line description (its doc comment in the DSL).
    pub fn description(&self) -> &'static str {
        (self.new_2d)().info().description
    }

    /// The dimensions the model is generated for, lowest first.
    pub fn dimensions(&self) -> Vec<usize> {
        let mut dims = Vec::with_capacity(3);
        if self.new_1d.is_some() {
            dims.push(1);
        }
        dims.push(2);
        if self.new_3d.is_some() {
            dims.push(3);
        }
        dims
    }
}

impl std::fmt::Debug for ModelEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelEntry")
            .field("name", &self.name)
            .field("has_1d", &self.new_1d.is_some())
            .field("has_3d", &self.new_3d.is_some())
            .field("has_default_config", &self.default_config.is_some())
            .finish()
    }
}

/// A `model!` type: its registry entry, named after the type (rename it with
/// [`ModelEntry::named`]). The macro implements it.
pub trait Registered {
    /// The entry: the dimensions the model lowers in, its harness, no embedded
    /// configuration.
    const ENTRY: ModelEntry;
}

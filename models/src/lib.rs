//! The built-in onsager models, each written in the `model!` DSL, and a registry
//! of them by the names the command line uses.
#![warn(missing_docs)]

use onsager::Model;

// The model modules compile once the `model!` macro lands; until then they stay
// out of the build.
// pub mod allen_cahn;
// pub mod anisotropic;
// pub mod cahn_hilliard;
// pub mod dissolutive_wetting;
// pub mod wbm;

// pub use allen_cahn::AllenCahn;
// pub use anisotropic::Anisotropic;
// pub use cahn_hilliard::CahnHilliard;
// pub use dissolutive_wetting::DissolutiveWetting;
// pub use wbm::Wbm;

/// A built-in model: its command-line name and constructors of its default
/// instance in each dimension it supports.
#[derive(Clone, Copy)]
pub struct ModelEntry {
    /// The name used on the command line (`dissolutive-wetting`, …).
    pub name: &'static str,
    /// The model in 1D, if it lowers in 1D.
    pub new_1d: Option<fn() -> Box<dyn Model<1>>>,
    /// The model in 2D (every built-in model has it).
    pub new_2d: fn() -> Box<dyn Model<2>>,
    /// The model in 3D, if it lowers in 3D.
    pub new_3d: Option<fn() -> Box<dyn Model<3>>>,
}

impl ModelEntry {
    /// The model's one-line description (its doc comment in the DSL).
    pub fn description(&self) -> &'static str {
        (self.new_2d)().info().description
    }
}

impl std::fmt::Debug for ModelEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelEntry")
            .field("name", &self.name)
            .field("has_1d", &self.new_1d.is_some())
            .field("has_3d", &self.new_3d.is_some())
            .finish()
    }
}

/// Every built-in model, in a fixed order.
pub fn builtin() -> &'static [ModelEntry] {
    &BUILTIN
}

/// The built-in model of a command-line name.
pub fn find(name: &str) -> Option<&'static ModelEntry> {
    builtin().iter().find(|e| e.name == name)
}

static BUILTIN: [ModelEntry; 0] = [];

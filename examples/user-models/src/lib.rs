//! Two models written as a user of onsager writes them, outside the built-in set:
//! a logarithmic (Flory–Huggins) Cahn–Hilliard and a two-order-parameter
//! (two-grain) Allen–Cahn, and the registry that gives them the whole `onsager`
//! command line (`src/main.rs`).
#![warn(missing_docs)]

use onsager::{ModelEntry, Registered};

onsager::model! {
    /// Flory–Huggins Cahn–Hilliard: f = c ln c + (1 − c) ln(1 − c) + χ c (1 − c), spinodal for χ > 2.
    pub struct FloryHuggins;

    /// Flory–Huggins interaction parameter χ (in units of k_B T per site).
    param chi = 3.0;
    /// Gradient-energy coefficient κ.
    param kappa = 1.0e-3;
    /// Mobility prefactor M.
    param M = 1.0;

    /// Volume fraction of the polymer.
    species c in (0, 1);

    energy bulk = c * ln(c) + (1 - c) * ln(1 - c) + chi * c * (1 - c);
    energy gradient = kappa / 2 * norm_sq(grad(c));

    // The degenerate mobility M c (1 − c), ≥ 0 on the declared domain.
    evolve c = cahn_hilliard(M * c * (1 - c));
}

onsager::model! {
    /// Two-grain Allen–Cahn (Fan–Chen): f = Σ(−α/2 η_i² + β/4 η_i⁴) + γ η₁² η₂², two non-conserved order parameters.
    pub struct TwoGrain;

    /// Quadratic coefficient α.
    param alpha = 1.0;
    /// Quartic coefficient β.
    param beta = 1.0;
    /// Grain–grain interaction γ (> β/2 keeps the grains apart).
    param gamma = 1.5;
    /// Gradient-energy coefficient κ.
    param kappa = 1.0e-3;
    /// Relaxation rate L.
    param L = 1.0;

    /// Order parameter of grain 1.
    phase eta1;
    /// Order parameter of grain 2.
    phase eta2;

    energy bulk = -alpha / 2 * (eta1.powi(2) + eta2.powi(2))
        + beta / 4 * (eta1.powi(4) + eta2.powi(4))
        + gamma * eta1.powi(2) * eta2.powi(2);
    energy gradient = kappa / 2 * (norm_sq(grad(eta1)) + norm_sq(grad(eta2)));

    evolve eta1 = allen_cahn(L);
    evolve eta2 = allen_cahn(L);
}

/// The spinodal decomposition of a 40 % blend from seeded noise (2D, periodic).
pub const FLORY_HUGGINS_SPINODAL: &str = include_str!("../configs/flory_huggins_spinodal.toml");

/// Grain growth from seeded noise around η = 0 (2D, periodic).
pub const TWO_GRAIN_COARSENING: &str = include_str!("../configs/two_grain_coarsening.toml");

/// This crate's models under their command-line names, each with its embedded run.
pub fn models() -> [ModelEntry; 2] {
    [
        FloryHuggins::ENTRY
            .named("flory-huggins")
            .with_default_config(FLORY_HUGGINS_SPINODAL),
        TwoGrain::ENTRY
            .named("two-grain")
            .with_default_config(TWO_GRAIN_COARSENING),
    ]
}

//! Allen–Cahn with a double well, in nondimensional units:
//! `f = W φ²(1 − φ)² + κ/2 |∇φ|²`, `∂φ/∂t = −M δF/δφ`.

onsager_dsl::model! {
    /// Allen–Cahn with a double well W φ²(1 − φ)².
    pub struct AllenCahn;

    /// Double-well height W (energy per volume).
    param W = 1.0;
    /// Gradient-energy coefficient κ (energy per length).
    param kappa = 1.0;
    /// Allen–Cahn mobility M (volume per energy per time).
    param M = 1.0;

    /// Order parameter.
    phase phi;

    energy bulk = W * phi.powi(2) * (1 - phi).powi(2);
    energy gradient = kappa / 2 * norm_sq(grad(phi));

    evolve phi = allen_cahn(M);
}

//! Binary Cahn–Hilliard with a double well, in nondimensional units:
//! `f = W c²(1 − c)² + κ/2 |∇c|²`, `∂c/∂t = ∇·(M ∇μ)`, `μ = δF/δc`.

onsager_dsl::model! {
    /// Binary Cahn–Hilliard with a double well W c²(1 − c)².
    pub struct CahnHilliard;

    /// Double-well height W (energy per volume).
    param W = 1.0;
    /// Gradient-energy coefficient κ (energy per length).
    param kappa = 1.0;
    /// Mobility M (volume per energy, times length² per time).
    param M = 1.0;

    /// Concentration (mole fraction of the second component).
    species c;

    energy bulk = W * c.powi(2) * (1 - c).powi(2);
    energy gradient = kappa / 2 * norm_sq(grad(c));

    evolve c = cahn_hilliard(M);
}

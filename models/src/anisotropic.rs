//! A phase field with four-fold anisotropic gradient energy, nondimensional:
//!
//! ```text
//! f = W φ²(1 − φ)² + κ/2 a(θ)² |∇φ|²,   a(θ) = 1 + ε₄ cos 4θ,   θ = atan2(φ_y, φ_x)
//! ```
//!
//! `cos 4θ = (φ_x⁴ − 6 φ_x² φ_y² + φ_y⁴) / |∇φ|⁴` exactly; the model replaces
//! `|∇φ|⁴` by `(φ_x² + φ_y² + ξ²)²` with a small ξ, so that `a` and the
//! non-linear flux `∂f/∂∇φ` stay smooth where `∇φ = 0` and the angle is
//! undefined (the 0/0 that anisotropy kernels such as MOOSE's guard by
//! skipping small gradients). At `|∇φ| ≫ ξ` it is `1 + ε₄ cos 4θ` to relative
//! order `ξ²/|∇φ|²`.

onsager_dsl::model! {
    /// Allen–Cahn with four-fold anisotropic gradient energy a(θ)²|∇φ|²/2.
    pub struct Anisotropic;

    /// Double-well height W (energy per volume).
    param W = 1.0;
    /// Isotropic gradient-energy coefficient κ (energy per length).
    param kappa = 1.0;
    /// Anisotropy strength ε₄ (dimensionless).
    param eps4 = 0.05;
    /// Gradient regularisation ξ (inverse length): the angle is smoothed where |∇φ| ≲ ξ.
    param xi = 1.0e-3;
    /// Allen–Cahn mobility M.
    param M = 1.0;

    /// Order parameter.
    phase phi;

    let gx = grad(phi)[0];
    let gy = grad(phi)[1];
    let q = gx.powi(2) + gy.powi(2) + xi.powi(2);
    let a = 1 + eps4 * (gx.powi(4) - 6 * gx.powi(2) * gy.powi(2) + gy.powi(4)) / q.powi(2);

    energy bulk = W * phi.powi(2) * (1 - phi).powi(2);
    energy gradient = kappa / 2 * a.powi(2) * norm_sq(grad(phi));

    evolve phi = allen_cahn(M);
}

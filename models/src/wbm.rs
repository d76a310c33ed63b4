//! The Wheeler–Boettinger–McFadden binary-alloy solidification model
//! (Phys. Rev. A 45, 7424, 1992), with `phi = 1` the solid and `c` the mole
//! fraction of B:
//!
//! ```text
//! f = (1 − p(φ)) f_L(c) + p(φ) f_S(c) + W(c) g(φ) + ε²/2 |∇φ|²
//! f_i(c) = (1 − c) G_A^i + c G_B^i + R T / V_m (c ln c + (1 − c) ln(1 − c))
//! G_j^L = 0,  G_j^S = L_j (T − T_j) / T_j          (liquid reference, linearised)
//! W(c) = (1 − c) W_A + c W_B,  g = φ²(1 − φ)²,  p = φ³(10 − 15φ + 6φ²)
//! ∂φ/∂t = −M_φ δF/δφ,   ∂c/∂t = ∇·(M_c ∇ δF/δc)
//! M_c = V_m D(φ) c (1 − c) / (R T),   D(φ) = D_L + p(φ)(D_S − D_L)
//! ```
//!
//! `M_c` is the mobility for which the flux inside a bulk phase is Fick's
//! `−D ∇c`, since there `∂μ/∂c = R T / (V_m c (1 − c))`. The defaults are
//! illustrative Ni–Cu-like values: melting points and latent heats of Ni (A) and
//! Cu (B), interface energies σ_A = 0.37 J/m², σ_B = 0.29 J/m² and a width
//! δ_A = 10 nm, through `ε² = 6 σ_A δ_A`, `W_A = 3 σ_A / δ_A`, `W_B = 18 σ_B² / ε²`
//! (the 1D profile `φ = 1/(1 + e^{−x/δ})` of `W g + ε²/2 φ'²` has width
//! `δ = ε/√(2W)` and energy `σ = ε √(2W) / 6`).

onsager_dsl::model! {
    /// Wheeler–Boettinger–McFadden binary-alloy solidification (phase field + concentration).
    pub struct Wbm;

    /// Temperature, K.
    param T = 1574;
    /// Gas constant, J/(mol K).
    param R = 8.314;
    /// Molar volume, m³/mol.
    param V_m = 7.42e-6;
    /// Melting temperature of A, K.
    param T_A = 1728;
    /// Melting temperature of B, K.
    param T_B = 1358;
    /// Latent heat of A per volume, J/m³.
    param L_A = 2.35e9;
    /// Latent heat of B per volume, J/m³.
    param L_B = 1.728e9;
    /// Double-well height of A, W_A = 3 σ_A / δ_A, J/m³.
    param W_A = 1.11e8;
    /// Double-well height of B, W_B = 18 σ_B² / ε², J/m³.
    param W_B = 6.8189e7;
    /// Gradient-energy coefficient ε² = 6 σ_A δ_A, J/m.
    param eps2 = 2.22e-8;
    /// Allen–Cahn mobility M_φ, m³/(J s) (illustrative).
    param M_phi = 1.0;
    /// Solute diffusivity in the liquid, m²/s.
    param D_L = 1.0e-9;
    /// Solute diffusivity in the solid, m²/s.
    param D_S = 1.0e-13;

    /// Solid fraction (1 in the solid, 0 in the liquid).
    phase phi in [0, 1];
    /// Mole fraction of B.
    species c in (0, 1);

    fn p(s) = s.powi(3) * (10 - 15 * s + 6 * s.powi(2));
    fn g(s) = s.powi(2) * (1 - s).powi(2);
    fn ideal(ga, gb) = (1 - c) * ga + c * gb + R * T / V_m * (c * ln(c) + (1 - c) * ln(1 - c));
    let dG_A = L_A * (T - T_A) / T_A;
    let dG_B = L_B * (T - T_B) / T_B;

    energy bulk = (1 - p(phi)) * ideal(0, 0) + p(phi) * ideal(dG_A, dG_B)
        + ((1 - c) * W_A + c * W_B) * g(phi);
    energy gradient = eps2 / 2 * norm_sq(grad(phi));

    evolve phi = allen_cahn(M_phi);
    evolve c = diffusion(V_m * (D_L + p(phi) * (D_S - D_L)) * c * (1 - c) / (R * T));
}

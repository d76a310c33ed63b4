//! A variant of the reference dissolutive-wetting model whose binary edges are
//! invariant: on the edge `φ_k = 0` of a pair ij the free energy is exactly the
//! reference model's restriction to that edge, and its first variation into the
//! third phase vanishes there, so the binary-edge profile is an exact 1D
//! equilibrium and σ_ij is the binary-edge quadrature (1.791 / 2.084 / 4.085
//! J/m² for Table 1) wherever that path is a minimum. Parameters, mobilities,
//! density and viscosity are the reference's.
//!
//! ```text
//! f = [ Σ_m h_m(φ) Ĝ^m(x) + R T Σ_j x_j ln x_j
//!       + Σ_{ij} W_ij φ_i² φ_j² (1 + 4 φ_k) + W_LSV φ_L² φ_S² φ_V² ] / V_m
//!   + Σ_{ij} (eps_i² + eps_j²)/2 (1 + 4 φ_k) |φ_i ∇φ_j − φ_j ∇φ_i|²
//! h_k = P(φ_k) + 30 φ_i φ_j φ_k² (φ_k (φ_i + φ_j) + φ_i φ_j),  Ĝ^m = Σ_j x_j °G_j^m
//! ```
//!
//! (sums over the pairs ij with k the third phase). `Σ_m h_m = 1` identically
//! under `φ_L + φ_S + φ_V = 1`, so the common mixing energy is written once.
//!
//! Why the reference model's edges are not invariant: off the ij edge along the
//! direction that keeps φ_i : φ_j (`φ_k = η`, `φ_i, φ_j → (1 − η) φ_i, (1 − η) φ_j`,
//! tangent to the simplex; on the edge the first variation vanishes in every
//! direction iff it vanishes along this one and the edge's own Euler–Lagrange
//! equation holds), the reference's terms change at first order in η by
//! `−4η W_ij φ_i² φ_j²` (its barrier), by `η P'(φ_L)(Ĝ^V − φ_L Ĝ^L − φ_S Ĝ^S)` on LS
//! and `−η φ_i P'(φ_i)(Ĝ^i − Ĝ^V)` on iV (its weights `(P_L, P_S, 1 − P_L − P_S)`),
//! and by `−η (ε_i² + ε_j²)|∇φ_i|² − (ε_i² φ_i − ε_j² φ_j) ∇φ_i·∇η` (its gradient
//! energy); they do not cancel on the edge profile (the reference's relaxed
//! paths hold 6–30 % of the third phase). Here each term is made stationary
//! along that direction:
//!
//! - `(φ_i ∇φ_j − φ_j ∇φ_i)` is homogeneous of degree 2 in `(φ_i, φ_j)` with no
//!   term in ∇η, so the pair's gradient term scales by `(1 − η)⁴ (1 + 4η)`, and
//!   the barrier `φ_i² φ_j² (1 + 4φ_k)` likewise; `(1 − η)⁴ (1 + 4η) = 1 − 10 η² +
//!   O(η³)`: no first-order change. The other two pairs' terms are quadratic in
//!   `(φ_k, ∇φ_k)`. On the edge `|φ_i ∇φ_j − φ_j ∇φ_i|² = |∇φ_i|²` and
//!   `1 + 4φ_k = 1`, so the gradient energy is `(ε_i² + ε_j²)/2 |∇φ_i|²` and the
//!   barrier `W_ij φ_i² φ_j²`, the reference's.
//! - `h_m` equals the reference's weights on every edge (`P(φ_j) = 1 − P(φ_i)`);
//!   the correction `30 φ_i φ_j φ_k³ (φ_i + φ_j)` cancels the first-order change
//!   `−φ_k P'(φ_k)` of `P(φ_k)` off the edges ik and jk, and `30 (φ_i φ_j φ_k)²`
//!   (second order on every edge) restores `Σ_m h_m = 1`.
//!
//! The derivation with the second variation, and the measured σ, third-phase
//! maxima and angles, are in `docs/variants.md`.

onsager_dsl::model! {
    /// The reference model with an interpolation, barrier and gradient energy that keep the binary edges invariant.
    pub struct EdgeInvariantWetting;

    /// °G_A^L, molar Gibbs energy of pure A in the liquid, J/mol.
    param G_A_L = -5.0e3;
    /// °G_A^S = −°G_A^L / 2, pure A in the solid, J/mol.
    param G_A_S = -0.5 * G_A_L;
    /// °G_B^L = −°G_A^L / 2, pure B in the liquid, J/mol.
    param G_B_L = -0.5 * G_A_L;
    /// °G_C^L = −°G_A^L / 2, pure C in the liquid, J/mol.
    param G_C_L = -0.5 * G_A_L;
    /// °G_C^S = −°G_A^L / 2, pure C in the solid, J/mol.
    param G_C_S = -0.5 * G_A_L;
    /// °G_A^V = −°G_A^L, pure A in the vapor, J/mol.
    param G_A_V = -G_A_L;
    /// °G_B^S = °G_A^L / 4, pure B in the solid, J/mol.
    param G_B_S = 0.25 * G_A_L;
    /// °G_B^V = −2 °G_A^L, pure B in the vapor, J/mol.
    param G_B_V = -2 * G_A_L;
    /// °G_C^V = °G_A^L / 2, pure C in the vapor, J/mol.
    param G_C_V = 0.5 * G_A_L;
    /// Temperature, K.
    param T = 450;
    /// Gas constant, J/(mol K).
    param R = 8.31;
    /// Molar volume, m³/mol.
    param V_m = 1.0e-5;
    /// Liquid–solid barrier height W_LS, J/mol.
    param W_LS = 1.24e5;
    /// Liquid–vapor barrier height W_LV, J/mol.
    param W_LV = 1.54e5;
    /// Solid–vapor barrier height W_SV, J/mol.
    param W_SV = 3.22e5;
    /// Three-phase barrier W_LSV, J/mol (not in Table 1: 0 unless a run sets it).
    param W_LSV = 0;
    /// Gradient-energy coefficient eps_L², J/m.
    param eps_L2 = 7.38e-11;
    /// Gradient-energy coefficient eps_S², J/m.
    param eps_S2 = 4.32e-9;
    /// Gradient-energy coefficient eps_V², J/m.
    param eps_V2 = 4.54e-9;
    /// Mobility of A in the liquid M_A^L, mol m²/(J s).
    param M_A_L = 2.67e-13;
    /// Mobility of B in the liquid M_B^L, mol m²/(J s).
    param M_B_L = 2.67e-13;
    /// Mobility of C in the liquid M_C^L, mol m²/(J s).
    param M_C_L = 2.67e-13;
    /// Mobility of A in the solid M_A^S = 1e-3 M_A^L, mol m²/(J s).
    param M_A_S = 1e-3 * M_A_L;
    /// Mobility of B in the solid M_B^S = 1e-3 M_B^L, mol m²/(J s).
    param M_B_S = 1e-3 * M_B_L;
    /// Mobility of C in the solid M_C^S = 1e-3 M_C^L, mol m²/(J s).
    param M_C_S = 1e-3 * M_C_L;
    /// Mobility of A in the vapor M_A^V = M_A^L, mol m²/(J s).
    param M_A_V = M_A_L;
    /// Mobility of B in the vapor M_B^V = M_B^L, mol m²/(J s).
    param M_B_V = M_B_L;
    /// Mobility of C in the vapor M_C^V = M_C^L, mol m²/(J s).
    param M_C_V = M_C_L;
    /// Allen–Cahn mobility of phi_L, m³/(J s).
    param M_phiL = 5.0;
    /// Allen–Cahn mobility of phi_S, m³/(J s).
    param M_phiS = 5.0;
    /// Liquid viscosity μ_L, Pa s.
    param eta_L = 4.0e-3;
    /// Vapor viscosity μ_V = μ_L, Pa s.
    param eta_V = 4.0e-3;
    /// Solid viscosity μ_S = 1e5 μ_L, Pa s.
    param eta_S = 1e5 * eta_L;
    /// Liquid density ρ_L, kg/m³.
    param rho_L = 8.9e3;
    /// Solid density ρ_S = ρ_L, kg/m³.
    param rho_S = rho_L;
    /// Vapor density ρ_V = ρ_L / 10, kg/m³.
    param rho_V = 0.1 * rho_L;

    /// Liquid phase field.
    phase phi_L in [0, 1];
    /// Solid phase field.
    phase phi_S in [0, 1];
    /// Vapor phase field.
    dependent phi_V = 1 - phi_L - phi_S in [0, 1];
    /// Mole fraction of A.
    species x_A in (0, 1);
    /// Mole fraction of B.
    species x_B in (0, 1);
    /// Mole fraction of C.
    dependent x_C = 1 - x_A - x_B in (0, 1);

    fn P(p) = p.powi(3) * (10 - 15 * p + 6 * p.powi(2));
    // h_k: P(φ_k) on the edges ik and jk, 0 to second order on the edge ij.
    fn h(k, i, j) = P(k) + 30 * i * j * k.powi(2) * (k * (i + j) + i * j);
    fn g_ref(ga, gb, gc) = x_A * ga + x_B * gb + x_C * gc;
    let mixing = R * T * (x_A * ln(x_A) + x_B * ln(x_B) + x_C * ln(x_C));
    let h_L = h(phi_L, phi_S, phi_V);
    let h_S = h(phi_S, phi_L, phi_V);
    let h_V = h(phi_V, phi_L, phi_S);

    energy bulk = (h_L * g_ref(G_A_L, G_B_L, G_C_L)
        + h_S * g_ref(G_A_S, G_B_S, G_C_S)
        + h_V * g_ref(G_A_V, G_B_V, G_C_V)
        + mixing
        + W_LS * phi_L.powi(2) * phi_S.powi(2) * (1 + 4 * phi_V)
        + W_LV * phi_L.powi(2) * phi_V.powi(2) * (1 + 4 * phi_S)
        + W_SV * phi_S.powi(2) * phi_V.powi(2) * (1 + 4 * phi_L)
        + W_LSV * phi_L.powi(2) * phi_S.powi(2) * phi_V.powi(2)) / V_m;
    energy gradient = (eps_L2 + eps_S2) / 2 * (1 + 4 * phi_V)
            * norm_sq(phi_L * grad(phi_S) - phi_S * grad(phi_L))
        + (eps_L2 + eps_V2) / 2 * (1 + 4 * phi_S)
            * norm_sq(phi_L * grad(phi_V) - phi_V * grad(phi_L))
        + (eps_S2 + eps_V2) / 2 * (1 + 4 * phi_L)
            * norm_sq(phi_S * grad(phi_V) - phi_V * grad(phi_S));

    evolve phi_L = allen_cahn(M_phiL);
    evolve phi_S = allen_cahn(M_phiS);
    evolve (x_A, x_B) = onsager(
        substitutional(
            [x_A, x_B, x_C],
            [
                M_A_L * phi_L + M_A_S * phi_S + M_A_V * phi_V,
                M_B_L * phi_L + M_B_S * phi_S + M_B_V * phi_V,
                M_C_L * phi_L + M_C_S * phi_S + M_C_V * phi_V
            ]
        ),
        V_m
    );

    density = rho_L * phi_L + rho_S * phi_S + rho_V * phi_V;
    viscosity = if phi_S <= 0.8 {
        eta_L * phi_L + eta_V * phi_V
    } else {
        eta_V + 0.5 * (eta_S - eta_V) * (1 + tanh(2 * PI * (phi_S - 0.8) / 0.6))
    };
}

//! The reference dissolutive-wetting model (`dissolutive_wetting`, Table 1) with
//! its triple-junction penalty `W_LSV φ_L² φ_S² φ_V²` chosen non-zero:
//! `W_LSV = 9e6 J/mol`; every other term and default is the reference's.
//!
//! Why a penalty, and why this value. With `W_LSV = 0` the pair barrier
//! `W_ij φ_i² φ_j²` has the first variation `−W_ij φ_i φ_j` into the third phase
//! (moving off the ij edge by `φ_k = δ`, `φ_i, φ_j` each down by `δ/2`), so a
//! third phase adsorbs inside every interface (6 % in LS, 10 % in LV, a 30 %
//! liquid layer in SV) and lowers σ to 1.700 / 1.881 / 2.982 J/m² (θ_Young 47.0°).
//! The penalty is second order in the third phase (`W_LSV φ_i² φ_j² δ²` on the
//! edge), so it cannot remove the adsorption, only bound it: at the centre of an
//! interface the linear drive `W_ij δ/4` meets the curvature `W_LSV δ²/16`,
//! `δ ~ 2 W_ij / W_LSV`. The source reports θ_YE = 14.53° (from its σ of
//! 2.06 / 2.16 / 4.15 J/m²); `onsager interfaces dissolutive-wetting --param
//! W_LSV=…` gave θ_Young = 23.4°, 20.2°, 17.3°, 14.45° at 6, 7, 8, 9 × 10⁶ J/mol,
//! so 9e6 is the round value that restores the source's contact angle (σ, third
//! phase maxima and angles as measured are in README and `docs/variants.md`).
//! A larger penalty pushes the σ further up towards the binary-edge bound
//! (1.791 / 2.084 / 4.085 J/m²): at 1e8, σ_SV > σ_LS + σ_LV and the liquid wets
//! the solid completely (no Young angle).

onsager_dsl::model! {
    /// The reference model with the triple-junction penalty W_LSV = 9e6 J/mol chosen.
    pub struct TripleJunctionWetting;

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
    /// Three-phase barrier W_LSV, J/mol: 9e6, the round value at which θ_Young
    /// is the source's 14.5° (see the file's header).
    param W_LSV = 9.0e6;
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
    fn g_ideal(ga, gb, gc) = x_A * ga + x_B * gb + x_C * gc
        + R * T * (x_A * ln(x_A) + x_B * ln(x_B) + x_C * ln(x_C));
    let G_L = g_ideal(G_A_L, G_B_L, G_C_L);
    let G_S = g_ideal(G_A_S, G_B_S, G_C_S);
    let G_V = g_ideal(G_A_V, G_B_V, G_C_V);

    energy bulk = ((1 - P(phi_L) - P(phi_S)) * G_V + P(phi_L) * G_L + P(phi_S) * G_S
        + W_LS * phi_L.powi(2) * phi_S.powi(2)
        + W_LV * phi_L.powi(2) * phi_V.powi(2)
        + W_SV * phi_S.powi(2) * phi_V.powi(2)
        + W_LSV * phi_L.powi(2) * phi_S.powi(2) * phi_V.powi(2)) / V_m;
    energy gradient = eps_L2 / 2 * norm_sq(grad(phi_L))
        + eps_S2 / 2 * norm_sq(grad(phi_S))
        + eps_V2 / 2 * norm_sq(grad(phi_V));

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

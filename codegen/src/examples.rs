//! Model declarations built with the IR API: the reference dissolutive-wetting
//! model (ternary A–B–C, three phases L–S–V, with flow; spec §2–§5) and the two
//! textbook double-well models, for tests and benchmarks.
//!
//! Parameter choices of [`dissolutive_wetting`]: the nine standard molar Gibbs
//! energies °G_j^i are separate parameters `G_j_i` (j ∈ A, B, C; i ∈ L, S, V) whose
//! defaults are Table 1's multiples of °G_A^L = −5.0e3 J/mol; the gradient
//! coefficients are `eps_i` with `eps_i²` the tabulated ε_i² (so the default of
//! `eps_L` is √7.38e-11); the species mobilities are nine parameters `M_j_i`; the
//! viscosities are `eta_i` (the `mu_` prefix is reserved for potentials), the
//! densities `rho_i`; `W_LSV` defaults to 0.

use crate::expr::{vector, Cmp, Expr};
use crate::model::{
    Evolution, FieldDecl, FieldKind, Flow, LinearConstraint, Mobility, ModelSpec, ParamDecl,
};

fn field(name: &str, kind: FieldKind, doc: &str) -> FieldDecl {
    FieldDecl {
        name: crate::expr::name(name),
        kind,
        doc: doc.to_string(),
    }
}

fn param(name: &str, default: f64, doc: &str) -> ParamDecl {
    ParamDecl {
        name: crate::expr::name(name),
        default,
        doc: doc.to_string(),
    }
}

/// `1 − a − b` as a constraint.
fn complement(a: &str, b: &str) -> FieldKind {
    FieldKind::Dependent(LinearConstraint {
        constant: 1.0,
        terms: vec![(-1.0, crate::expr::name(a)), (-1.0, crate::expr::name(b))],
    })
}

/// The phase interpolation `P(p) = p³ (10 − 15 p + 6 p²)`.
pub fn interpolation(p: Expr) -> Expr {
    p.clone().powi(3) * (10.0 - 15.0 * p.clone() + 6.0 * p.powi(2))
}

/// The °G_A^L of Table 1 (J/mol), the unit of every standard Gibbs energy default.
pub const G_A_L_DEFAULT: f64 = -5.0e3;

/// The standard molar Gibbs energies `(parameter, default)` of Table 1.
pub fn standard_gibbs_defaults() -> [(&'static str, f64); 9] {
    let g = G_A_L_DEFAULT;
    [
        ("G_A_L", g),
        ("G_B_L", -0.5 * g),
        ("G_C_L", -0.5 * g),
        ("G_A_S", -0.5 * g),
        ("G_B_S", 0.25 * g),
        ("G_C_S", -0.5 * g),
        ("G_A_V", -g),
        ("G_B_V", -2.0 * g),
        ("G_C_V", 0.5 * g),
    ]
}

/// The reference model of spec §2–§5 in `dim` dimensions (2 for the
/// axisymmetric runs): independent `phi_L`, `phi_S`, `x_A`, `x_B`; dependent
/// `phi_V = 1 − phi_L − phi_S` and `x_C = 1 − x_A − x_B`; bulk energy G_m/V_m,
/// gradient energy Σ_i ε_i²/2 |∇phi_i|², Allen–Cahn laws with `M_phi_L`,
/// `M_phi_S`, the substitutional Onsager group (x_A, x_B) with
/// `M_j = M_j^L phi_L + M_j^S phi_S + M_j^V phi_V` and rate factor V_m, and the
/// density and piecewise viscosity of eqs. 10–11.
pub fn dissolutive_wetting(dim: usize) -> ModelSpec {
    let f = Expr::field;
    let p = Expr::param;
    let fields = vec![
        field("phi_L", FieldKind::Phase, "liquid phase field"),
        field("phi_S", FieldKind::Phase, "solid phase field"),
        field("phi_V", complement("phi_L", "phi_S"), "vapor phase field"),
        field("x_A", FieldKind::Species, "mole fraction of A"),
        field("x_B", FieldKind::Species, "mole fraction of B"),
        field("x_C", complement("x_A", "x_B"), "mole fraction of C"),
    ];
    let mut params: Vec<ParamDecl> = standard_gibbs_defaults()
        .iter()
        .map(|(n, v)| {
            let (j, i) = (&n[2..3], &n[4..5]);
            param(
                n,
                *v,
                &format!("standard molar Gibbs energy of {j} in phase {i} (J/mol)"),
            )
        })
        .collect();
    let m_liquid = 2.67e-13;
    params.extend([
        param("T", 450.0, "temperature (K)"),
        param("R", 8.31, "gas constant (J/(mol K))"),
        param("V_m", 1.0e-5, "molar volume (m^3/mol)"),
        param("W_LS", 1.24e5, "L–S double-well height (J/mol)"),
        param("W_LV", 1.54e5, "L–V double-well height (J/mol)"),
        param("W_SV", 3.22e5, "S–V double-well height (J/mol)"),
        param("W_LSV", 0.0, "three-phase term (J/mol)"),
        param(
            "eps_L",
            7.38e-11_f64.sqrt(),
            "gradient coefficient ε_L, ε_L² in J/m",
        ),
        param(
            "eps_S",
            4.32e-9_f64.sqrt(),
            "gradient coefficient ε_S, ε_S² in J/m",
        ),
        param(
            "eps_V",
            4.54e-9_f64.sqrt(),
            "gradient coefficient ε_V, ε_V² in J/m",
        ),
    ]);
    for (phase, m) in [("L", m_liquid), ("S", 1e-3 * m_liquid), ("V", m_liquid)] {
        for j in ["A", "B", "C"] {
            params.push(param(
                &format!("M_{j}_{phase}"),
                m,
                &format!("mobility of {j} in phase {phase} (mol m^2/(J s))"),
            ));
        }
    }
    params.extend([
        param("M_phi_L", 5.0, "Allen–Cahn mobility of phi_L (m^3/(J s))"),
        param("M_phi_S", 5.0, "Allen–Cahn mobility of phi_S (m^3/(J s))"),
        param("eta_L", 4.0e-3, "liquid viscosity (Pa s)"),
        param("eta_S", 1e5 * 4.0e-3, "solid viscosity (Pa s)"),
        param("eta_V", 4.0e-3, "vapor viscosity (Pa s)"),
        param("rho_L", 8.9e3, "liquid density (kg/m^3)"),
        param("rho_S", 8.9e3, "solid density (kg/m^3)"),
        param("rho_V", 0.1 * 8.9e3, "vapor density (kg/m^3)"),
    ]);

    let (phi_l, phi_s, phi_v) = (f("phi_L"), f("phi_S"), f("phi_V"));
    let x = [f("x_A"), f("x_B"), f("x_C")];
    let entropy = p("R") * p("T") * Expr::sum(x.iter().map(|xj| xj.clone() * xj.clone().ln()));
    let phase_gibbs = |i: &str| {
        Expr::sum(
            ["A", "B", "C"]
                .iter()
                .zip(&x)
                .map(|(j, xj)| xj.clone() * p(&format!("G_{j}_{i}"))),
        ) + entropy.clone()
    };
    let (p_l, p_s) = (interpolation(phi_l.clone()), interpolation(phi_s.clone()));
    let sq = |e: &Expr| e.clone().powi(2);
    let g_m = (1.0 - p_l.clone() - p_s.clone()) * phase_gibbs("V")
        + p_l * phase_gibbs("L")
        + p_s * phase_gibbs("S")
        + p("W_LS") * sq(&phi_l) * sq(&phi_s)
        + p("W_LV") * sq(&phi_l) * sq(&phi_v)
        + p("W_SV") * sq(&phi_s) * sq(&phi_v)
        + p("W_LSV") * sq(&phi_l) * sq(&phi_s) * sq(&phi_v);
    let bulk = g_m / p("V_m");
    let gradient = Expr::sum(["L", "S", "V"].iter().map(|i| {
        p(&format!("eps_{i}")).powi(2) / 2.0 * vector::grad_norm_sq(&format!("phi_{i}"), dim)
    }));

    let species_mobility = |j: &str| {
        p(&format!("M_{j}_L")) * phi_l.clone()
            + p(&format!("M_{j}_S")) * phi_s.clone()
            + p(&format!("M_{j}_V")) * phi_v.clone()
    };
    let evolution = vec![
        Evolution::AllenCahn {
            field: crate::expr::name("phi_L"),
            mobility: p("M_phi_L"),
        },
        Evolution::AllenCahn {
            field: crate::expr::name("phi_S"),
            mobility: p("M_phi_S"),
        },
        Evolution::Conserved {
            fields: vec![crate::expr::name("x_A"), crate::expr::name("x_B")],
            mobility: Mobility::Substitutional {
                fractions: x.to_vec(),
                mobilities: ["A", "B", "C"]
                    .iter()
                    .map(|j| species_mobility(j))
                    .collect(),
            },
            scale: p("V_m"),
        },
    ];

    let density =
        p("rho_L") * phi_l.clone() + p("rho_S") * phi_s.clone() + p("rho_V") * phi_v.clone();
    // Eq. 11: a linear mixture while the solid fraction is at most 0.8, then a
    // tanh ramp to the solid's viscosity.
    let ramp = p("eta_V")
        + 0.5
            * (p("eta_S") - p("eta_V"))
            * (1.0 + (2.0 * std::f64::consts::PI * (phi_s.clone() - 0.8) / 0.6).tanh());
    let viscosity = Expr::select(
        Cmp::Le,
        phi_s,
        Expr::num(0.8),
        p("eta_L") * phi_l + p("eta_V") * phi_v,
        ramp,
    );

    ModelSpec {
        name: "dissolutive_wetting".to_string(),
        dim,
        fields,
        params,
        bulk,
        gradient,
        evolution,
        flow: Some(Flow { density, viscosity }),
    }
}

/// Allen–Cahn with a double well: f = W φ²(1−φ)² + κ/2 |∇φ|², ∂φ/∂t = −M δF/δφ.
pub fn allen_cahn_double_well(dim: usize) -> ModelSpec {
    let phi = Expr::field("phi");
    ModelSpec {
        name: "allen_cahn_double_well".to_string(),
        dim,
        fields: vec![field("phi", FieldKind::Phase, "order parameter")],
        params: vec![
            param("W", 1.0, "double-well height"),
            param("kappa", 1.0, "gradient coefficient"),
            param("M", 1.0, "Allen–Cahn mobility"),
        ],
        bulk: Expr::param("W") * phi.clone().powi(2) * (1.0 - phi).powi(2),
        gradient: Expr::param("kappa") / 2.0 * vector::grad_norm_sq("phi", dim),
        evolution: vec![Evolution::AllenCahn {
            field: crate::expr::name("phi"),
            mobility: Expr::param("M"),
        }],
        flow: None,
    }
}

/// Cahn–Hilliard with a double well: f = W c²(1−c)² + κ/2 |∇c|², ∂c/∂t = ∇·(M ∇μ).
pub fn cahn_hilliard_double_well(dim: usize) -> ModelSpec {
    let c = Expr::field("c");
    ModelSpec {
        name: "cahn_hilliard_double_well".to_string(),
        dim,
        fields: vec![field("c", FieldKind::Species, "concentration")],
        params: vec![
            param("W", 1.0, "double-well height"),
            param("kappa", 1.0, "gradient coefficient"),
            param("M", 1.0, "mobility"),
        ],
        bulk: Expr::param("W") * c.clone().powi(2) * (1.0 - c).powi(2),
        gradient: Expr::param("kappa") / 2.0 * vector::grad_norm_sq("c", dim),
        evolution: vec![Evolution::Conserved {
            fields: vec![crate::expr::name("c")],
            mobility: Mobility::Scalar(Expr::param("M")),
            scale: Expr::num(1.0),
        }],
        flow: None,
    }
}

//! The reference ternary three-phase dissolutive-wetting model (spec §2–§5), by
//! hand: `f = G_m / V_m + Σ_i eps_i²/2 |∇phi_i|²` with `phi_V = 1 − phi_L − phi_S`,
//! `x_C = 1 − x_A − x_B` substituted before differentiating.
//!
//! Independent fields in kernel order: `phi_L, phi_S, x_A, x_B`.

use onsager_runtime::model::{
    DomainError, FieldInfo, FieldKind, ForcingForm, Model, ModelDescription, ModelInfo, ParamError,
    Point,
};

use super::{check_ln, hand_params, interp_p, interp_p_prime, param_infos};

hand_params! {
    /// Spec Table 1 (W_LSV = 0), under the names of the `model!` declaration.
    pub struct Params {
        G_A_L = -5.0e3;
        G_A_S = -0.5 * G_A_L;
        G_B_L = -0.5 * G_A_L;
        G_C_L = -0.5 * G_A_L;
        G_C_S = -0.5 * G_A_L;
        G_A_V = -G_A_L;
        G_B_S = 0.25 * G_A_L;
        G_B_V = -2.0 * G_A_L;
        G_C_V = 0.5 * G_A_L;
        T = 450.0;
        R = 8.31;
        V_m = 1.0e-5;
        W_LS = 1.24e5;
        W_LV = 1.54e5;
        W_SV = 3.22e5;
        W_LSV = 0.0;
        eps_L2 = 7.38e-11;
        eps_S2 = 4.32e-9;
        eps_V2 = 4.54e-9;
        M_A_L = 2.67e-13;
        M_B_L = 2.67e-13;
        M_C_L = 2.67e-13;
        M_A_S = 1e-3 * M_A_L;
        M_B_S = 1e-3 * M_B_L;
        M_C_S = 1e-3 * M_C_L;
        M_A_V = M_A_L;
        M_B_V = M_B_L;
        M_C_V = M_C_L;
        M_phiL = 5.0;
        M_phiS = 5.0;
        eta_L = 4.0e-3;
        eta_V = 4.0e-3;
        eta_S = 1e5 * eta_L;
        rho_L = 8.9e3;
        rho_S = rho_L;
        rho_V = 0.1 * rho_L;
    }
}

/// The independent state `(phi_L, phi_S, x_A, x_B)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Liquid phase field.
    pub phi_l: f64,
    /// Solid phase field.
    pub phi_s: f64,
    /// Mole fraction of A.
    pub x_a: f64,
    /// Mole fraction of B.
    pub x_b: f64,
}

impl State {
    /// From the kernel-ordered value slice.
    #[inline]
    pub fn from_values(v: &[f64]) -> Self {
        State {
            phi_l: v[0],
            phi_s: v[1],
            x_a: v[2],
            x_b: v[3],
        }
    }
    /// `phi_V = 1 − phi_L − phi_S`.
    #[inline]
    pub fn phi_v(&self) -> f64 {
        1.0 - self.phi_l - self.phi_s
    }
    /// `x_C = 1 − x_A − x_B`.
    #[inline]
    pub fn x_c(&self) -> f64 {
        1.0 - self.x_a - self.x_b
    }
}

/// The linear (reference-state) part of `G_m^i`: `Σ_j x_j °G_j^i`, for phase
/// `i` given by its three `°G`.
#[inline]
fn reference_part(s: &State, g: [f64; 3]) -> f64 {
    s.x_a * g[0] + s.x_b * g[1] + s.x_c() * g[2]
}

#[inline]
fn g_liquid(p: &Params) -> [f64; 3] {
    [p.G_A_L, p.G_B_L, p.G_C_L]
}
#[inline]
fn g_solid(p: &Params) -> [f64; 3] {
    [p.G_A_S, p.G_B_S, p.G_C_S]
}
#[inline]
fn g_vapor(p: &Params) -> [f64; 3] {
    [p.G_A_V, p.G_B_V, p.G_C_V]
}

/// The ideal mixing energy `R T Σ x ln x`, common to the three phases.
#[inline]
fn mixing(p: &Params, s: &State) -> f64 {
    let xc = s.x_c();
    p.R * p.T * (s.x_a * s.x_a.ln() + s.x_b * s.x_b.ln() + xc * xc.ln())
}

/// The molar Gibbs energy `G_m` (spec eq. 2), J/mol.
#[inline]
pub fn molar_gibbs(p: &Params, s: &State) -> f64 {
    let (pl, ps) = (interp_p(s.phi_l), interp_p(s.phi_s));
    let (l, sv, v) = (s.phi_l, s.phi_s, s.phi_v());
    let mix = mixing(p, s);
    (1.0 - pl - ps) * (reference_part(s, g_vapor(p)) + mix)
        + pl * (reference_part(s, g_liquid(p)) + mix)
        + ps * (reference_part(s, g_solid(p)) + mix)
        + p.W_LS * l * l * sv * sv
        + p.W_LV * l * l * v * v
        + p.W_SV * sv * sv * v * v
        + p.W_LSV * l * l * sv * sv * v * v
}

/// The bulk free-energy density `G_m / V_m`, J/m³.
#[inline]
pub fn bulk_energy(p: &Params, s: &State) -> f64 {
    molar_gibbs(p, s) / p.V_m
}

/// `∂(G_m/V_m)/∂(phi_L, phi_S, x_A, x_B)` with `phi_V` and `x_C` substituted.
///
/// With `Ĝ^i = Σ_j x_j °G_j^i` and `P' = 30p²(1−p)²` (the mixing energy is the
/// same in every phase and the weights sum to one, so it drops out of the phase
/// derivatives):
///
/// ```text
/// ∂G_m/∂phi_L = P'(phi_L)(Ĝ^L − Ĝ^V) + 2 W_LS phi_L phi_S² + 2 W_LV phi_L phi_V (phi_V − phi_L)
///             − 2 W_SV phi_S² phi_V + 2 W_LSV phi_L phi_S² phi_V (phi_V − phi_L)
/// ∂G_m/∂x_A   = Σ_i w_i (°G_A^i − °G_C^i) + R T (ln x_A − ln x_C),  w = (1−P_L−P_S, P_L, P_S)
/// ```
#[inline]
pub fn bulk_derivatives(p: &Params, s: &State) -> [f64; 4] {
    let (l, sv, v) = (s.phi_l, s.phi_s, s.phi_v());
    let (gl, gs, gv) = (g_liquid(p), g_solid(p), g_vapor(p));
    let (hl, hs, hv) = (
        reference_part(s, gl),
        reference_part(s, gs),
        reference_part(s, gv),
    );
    let d_phi_l =
        interp_p_prime(l) * (hl - hv) + 2.0 * p.W_LS * l * sv * sv + 2.0 * p.W_LV * l * v * (v - l)
            - 2.0 * p.W_SV * sv * sv * v
            + 2.0 * p.W_LSV * l * sv * sv * v * (v - l);
    let d_phi_s = interp_p_prime(sv) * (hs - hv)
        + 2.0 * p.W_LS * l * l * sv
        + 2.0 * p.W_SV * sv * v * (v - sv)
        - 2.0 * p.W_LV * l * l * v
        + 2.0 * p.W_LSV * l * l * sv * v * (v - sv);
    let (pl, ps) = (interp_p(l), interp_p(sv));
    let w = [1.0 - pl - ps, pl, ps];
    let gs_all = [gv, gl, gs];
    let rt = p.R * p.T;
    let ln_c = s.x_c().ln();
    let mut d_x_a = rt * (s.x_a.ln() - ln_c);
    let mut d_x_b = rt * (s.x_b.ln() - ln_c);
    for (wi, g) in w.iter().zip(gs_all.iter()) {
        d_x_a += wi * (g[0] - g[2]);
        d_x_b += wi * (g[1] - g[2]);
    }
    [
        d_phi_l / p.V_m,
        d_phi_s / p.V_m,
        d_x_a / p.V_m,
        d_x_b / p.V_m,
    ]
}

/// `∂f_grad/∂∇(phi_L, phi_S)`: `eps_L² ∇phi_L + eps_V² (∇phi_L + ∇phi_S)` and
/// `eps_S² ∇phi_S + eps_V² (∇phi_L + ∇phi_S)` (from `∇phi_V = −∇phi_L − ∇phi_S`);
/// zero for the species.
#[inline]
pub fn gradient_flux<const D: usize>(p: &Params, grad: &[[f64; D]]) -> [[f64; D]; 4] {
    let mut out = [[0.0; D]; 4];
    for a in 0..D {
        let sum = grad[0][a] + grad[1][a];
        out[0][a] = p.eps_L2 * grad[0][a] + p.eps_V2 * sum;
        out[1][a] = p.eps_S2 * grad[1][a] + p.eps_V2 * sum;
    }
    out
}

/// The gradient energy `Σ_i eps_i²/2 |∇phi_i|²`.
#[inline]
pub fn gradient_energy<const D: usize>(p: &Params, grad: &[[f64; D]]) -> f64 {
    let mut e = 0.0;
    for (&gl, &gs) in grad[0].iter().zip(&grad[1]) {
        let gv = -gl - gs;
        e += 0.5 * (p.eps_L2 * gl * gl + p.eps_S2 * gs * gs + p.eps_V2 * gv * gv);
    }
    e
}

/// The species mobilities `M_j = M_j^L phi_L + M_j^S phi_S + M_j^V phi_V`, j = A, B, C.
#[inline]
pub fn species_mobilities(p: &Params, s: &State) -> [f64; 3] {
    let (l, sv, v) = (s.phi_l, s.phi_s, s.phi_v());
    [
        p.M_A_L * l + p.M_A_S * sv + p.M_A_V * v,
        p.M_B_L * l + p.M_B_S * sv + p.M_B_V * v,
        p.M_C_L * l + p.M_C_S * sv + p.M_C_V * v,
    ]
}

/// The Onsager matrix over `(x_A, x_B)`, spec eqs. 15–17 written out.
#[inline]
pub fn onsager_matrix(p: &Params, s: &State) -> [[f64; 2]; 2] {
    let [ma, mb, mc] = species_mobilities(p, s);
    let (xa, xb, xc) = (s.x_a, s.x_b, s.x_c());
    let laa = (1.0 - xa) * (1.0 - xa) * xa * ma + xa * xa * xb * mb + xa * xa * xc * mc;
    let lbb = xb * xb * xa * ma + (1.0 - xb) * (1.0 - xb) * xb * mb + xb * xb * xc * mc;
    let lab = -(1.0 - xa) * xa * xb * ma - xa * xb * (1.0 - xb) * mb + xa * xc * xb * mc;
    [[laa, lab], [lab, lbb]]
}

/// `ρ = ρ_L phi_L + ρ_S phi_S + ρ_V phi_V` (spec eq. 10).
#[inline]
pub fn density(p: &Params, s: &State) -> f64 {
    p.rho_L * s.phi_l + p.rho_S * s.phi_s + p.rho_V * s.phi_v()
}

/// The piecewise viscosity of spec eq. 11 (η for μ).
#[inline]
pub fn viscosity(p: &Params, s: &State) -> f64 {
    if s.phi_s <= 0.8 {
        p.eta_L * s.phi_l + p.eta_V * s.phi_v()
    } else {
        p.eta_V
            + 0.5
                * (p.eta_S - p.eta_V)
                * (1.0 + (2.0 * std::f64::consts::PI * (s.phi_s - 0.8) / 0.6).tanh())
    }
}

/// The hand-written model.
#[derive(Clone, Debug, Default)]
pub struct HandDissolutiveWetting {
    /// Its parameters.
    pub params: Params,
}

static FIELDS: [FieldInfo; 4] = [
    FieldInfo {
        name: "phi_L",
        kind: FieldKind::Phase,
        has_gradient_energy: true,
    },
    FieldInfo {
        name: "phi_S",
        kind: FieldKind::Phase,
        has_gradient_energy: true,
    },
    FieldInfo {
        name: "x_A",
        kind: FieldKind::Species,
        has_gradient_energy: false,
    },
    FieldInfo {
        name: "x_B",
        kind: FieldKind::Species,
        has_gradient_energy: false,
    },
];

static DEPENDENT: [onsager_runtime::model::DependentInfo; 2] = [
    onsager_runtime::model::DependentInfo {
        name: "phi_V",
        kind: FieldKind::Phase,
        constant: 1.0,
        terms: &[(-1.0, 0), (-1.0, 1)],
    },
    onsager_runtime::model::DependentInfo {
        name: "x_C",
        kind: FieldKind::Species,
        constant: 1.0,
        terms: &[(-1.0, 2), (-1.0, 3)],
    },
];

impl ModelDescription for HandDissolutiveWetting {
    fn info(&self) -> &'static ModelInfo {
        static INFO: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
        INFO.get_or_init(|| ModelInfo {
            name: "HandDissolutiveWetting",
            description: "hand-written reference dissolutive-wetting model",
            fields: &FIELDS,
            dependent: &DEPENDENT,
            params: param_infos!(Params),
            has_flow: true,
            equations: &[],
            stats: &[],
            derive_seconds: 0.0,
        })
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.params.get(name)
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        self.params.set(name, value)
    }
}

impl<const D: usize> Model<D> for HandDissolutiveWetting {
    #[inline]
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        bulk_energy(&self.params, &State::from_values(p.value))
    }
    #[inline]
    fn energy_density(&self, p: &Point<D>) -> f64 {
        bulk_energy(&self.params, &State::from_values(p.value))
            + gradient_energy(&self.params, p.grad)
    }
    #[inline]
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        out[..4].copy_from_slice(&bulk_derivatives(
            &self.params,
            &State::from_values(p.value),
        ));
    }
    #[inline]
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[..4].copy_from_slice(&gradient_flux(&self.params, p.grad));
    }
    #[inline]
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[..4].copy_from_slice(&[self.params.M_phiL, self.params.M_phiS, 0.0, 0.0]);
    }
    #[inline]
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        let l = onsager_matrix(&self.params, &State::from_values(p.value));
        let gm = p.grad_potential;
        out[0] = [0.0; D];
        out[1] = [0.0; D];
        for a in 0..D {
            out[2][a] = -self.params.V_m * (l[0][0] * gm[2][a] + l[0][1] * gm[3][a]);
            out[3][a] = -self.params.V_m * (l[1][0] * gm[2][a] + l[1][1] * gm[3][a]);
        }
    }
    #[inline]
    fn onsager_matrix(&self, p: &Point<D>, out: &mut [f64]) {
        let l = onsager_matrix(&self.params, &State::from_values(p.value));
        out[..16].fill(0.0);
        for i in 0..2 {
            for j in 0..2 {
                out[(i + 2) * 4 + j + 2] = l[i][j];
            }
        }
    }
    #[inline]
    fn density(&self, p: &Point<D>) -> f64 {
        density(&self.params, &State::from_values(p.value))
    }
    #[inline]
    fn viscosity(&self, p: &Point<D>) -> f64 {
        viscosity(&self.params, &State::from_values(p.value))
    }
    fn capillary_forcing(&self, p: &Point<D>, form: ForcingForm) -> [f64; D] {
        super::capillary_forcing(p, 4, form)
    }
    /// The ideal mixing energy needs `x_A, x_B, x_C > 0`.
    fn check_domain(&self, p: &Point<D>) -> Result<(), DomainError> {
        let s = State::from_values(p.value);
        check_ln("ln(x_A)", "x_A", "x_A > 0", s.x_a)?;
        check_ln("ln(x_B)", "x_B", "x_B > 0", s.x_b)?;
        check_ln("ln(x_C)", "x_C", "x_C > 0", s.x_c())
    }
}

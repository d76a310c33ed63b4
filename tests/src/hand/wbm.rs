//! The Wheeler–Boettinger–McFadden binary-alloy solidification model by hand,
//! with `phi = 1` the solid and `c` the mole fraction of B:
//!
//! ```text
//! f = (1 − p(φ)) f_L(c) + p(φ) f_S(c) + W(c) g(φ) + ε²/2 |∇φ|²
//! f_L(c) = R T / V_m (c ln c + (1 − c) ln(1 − c))
//! f_S(c) = f_L(c) + (1 − c) ΔG_A + c ΔG_B,   ΔG_j = L_j (T − T_j) / T_j
//! W(c) = (1 − c) W_A + c W_B,  g = φ²(1 − φ)²,  p = φ³(10 − 15φ + 6φ²)
//! ∂φ/∂t = −M_φ δF/δφ,   ∂c/∂t = ∇·(M_c ∇ δF/δc),   M_c = V_m D(φ) c (1 − c) / (R T)
//! D(φ) = D_L + p(φ) (D_S − D_L)
//! ```

use onsager_runtime::model::{
    DomainError, FieldInfo, FieldKind, ForcingForm, Model, ModelDescription, ModelInfo, ParamError,
    Point,
};

use super::{double_well, double_well_prime, hand_params, interp_p, interp_p_prime, param_infos};

hand_params! {
    /// The defaults of the `model!` declaration.
    pub struct Params {
        T = 1574.0;
        R = 8.314;
        V_m = 7.42e-6;
        T_A = 1728.0;
        T_B = 1358.0;
        L_A = 2.35e9;
        L_B = 1.728e9;
        W_A = 1.11e8;
        W_B = 6.8189e7;
        eps2 = 2.22e-8;
        M_phi = 1.0;
        D_L = 1.0e-9;
        D_S = 1.0e-13;
    }
}

fn latent(p: &Params) -> (f64, f64) {
    (p.L_A * (p.T - p.T_A) / p.T_A, p.L_B * (p.T - p.T_B) / p.T_B)
}

/// The bulk density `(1 − p) f_L + p f_S + W(c) g`.
pub fn bulk_energy(p: &Params, phi: f64, c: f64) -> f64 {
    let mix = p.R * p.T / p.V_m * (c * c.ln() + (1.0 - c) * (1.0 - c).ln());
    let (dga, dgb) = latent(p);
    let f_l = mix;
    let f_s = mix + (1.0 - c) * dga + c * dgb;
    let pp = interp_p(phi);
    (1.0 - pp) * f_l + pp * f_s + ((1.0 - c) * p.W_A + c * p.W_B) * double_well(phi)
}

/// `∂f/∂φ = p'(φ)((1 − c)ΔG_A + c ΔG_B) + W(c) g'(φ)`,
/// `∂f/∂c = p(φ)(ΔG_B − ΔG_A) + R T / V_m (ln c − ln(1 − c)) + (W_B − W_A) g(φ)`.
pub fn bulk_derivatives(p: &Params, phi: f64, c: f64) -> [f64; 2] {
    let (dga, dgb) = latent(p);
    let w = (1.0 - c) * p.W_A + c * p.W_B;
    [
        interp_p_prime(phi) * ((1.0 - c) * dga + c * dgb) + w * double_well_prime(phi),
        interp_p(phi) * (dgb - dga)
            + p.R * p.T / p.V_m * (c.ln() - (1.0 - c).ln())
            + (p.W_B - p.W_A) * double_well(phi),
    ]
}

/// `M_c = V_m D(φ) c (1 − c) / (R T)`.
pub fn solute_mobility(p: &Params, phi: f64, c: f64) -> f64 {
    let d = p.D_L + interp_p(phi) * (p.D_S - p.D_L);
    p.V_m * d * c * (1.0 - c) / (p.R * p.T)
}

/// The hand-written model.
#[derive(Clone, Debug, Default)]
pub struct HandWbm {
    /// Its parameters.
    pub params: Params,
}

static FIELDS: [FieldInfo; 2] = [
    FieldInfo {
        name: "phi",
        kind: FieldKind::Phase,
        has_gradient_energy: true,
    },
    FieldInfo {
        name: "c",
        kind: FieldKind::Species,
        has_gradient_energy: false,
    },
];

impl ModelDescription for HandWbm {
    fn info(&self) -> &'static ModelInfo {
        static INFO: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
        INFO.get_or_init(|| ModelInfo {
            name: "HandWbm",
            description: "hand-written Wheeler–Boettinger–McFadden",
            fields: &FIELDS,
            dependent: &[],
            params: param_infos!(Params),
            has_flow: false,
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

impl<const D: usize> Model<D> for HandWbm {
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        bulk_energy(&self.params, p.value[0], p.value[1])
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        let g2: f64 = p.grad[0].iter().map(|g| g * g).sum();
        bulk_energy(&self.params, p.value[0], p.value[1]) + 0.5 * self.params.eps2 * g2
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        out[..2].copy_from_slice(&bulk_derivatives(&self.params, p.value[0], p.value[1]));
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad[0].map(|g| self.params.eps2 * g);
        out[1] = [0.0; D];
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[..2].copy_from_slice(&[self.params.M_phi, 0.0]);
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        let m = solute_mobility(&self.params, p.value[0], p.value[1]);
        out[0] = [0.0; D];
        out[1] = p.grad_potential[1].map(|g| -m * g);
    }
    fn onsager_matrix(&self, p: &Point<D>, out: &mut [f64]) {
        let m = solute_mobility(&self.params, p.value[0], p.value[1]);
        out[..4].copy_from_slice(&[0.0, 0.0, 0.0, m]);
    }
    fn density(&self, _p: &Point<D>) -> f64 {
        0.0
    }
    fn viscosity(&self, _p: &Point<D>) -> f64 {
        0.0
    }
    fn capillary_forcing(&self, p: &Point<D>, form: ForcingForm) -> [f64; D] {
        super::capillary_forcing(p, 2, form)
    }
    /// The mixing energy needs `c > 0` and `1 − c > 0`.
    fn check_domain(&self, p: &Point<D>) -> Result<(), DomainError> {
        super::check_ln("ln(c)", "c", "c > 0", p.value[1])?;
        super::check_ln("ln(1 - c)", "1 - c", "1 - c > 0", 1.0 - p.value[1])
    }
}

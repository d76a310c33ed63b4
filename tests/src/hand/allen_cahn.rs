//! Allen–Cahn by hand: `f = W φ²(1 − φ)² + κ/2 |∇φ|²`, `∂φ/∂t = −M δF/δφ`.

use onsager_runtime::model::{
    FieldInfo, FieldKind, ForcingForm, Model, ModelDescription, ModelInfo, ParamError, Point,
};

use super::{double_well, double_well_prime, hand_params, param_infos};

hand_params! {
    /// Nondimensional defaults of the `model!` declaration.
    pub struct Params {
        W = 1.0;
        kappa = 1.0;
        M = 1.0;
    }
}

/// `∂f/∂φ = 2 W φ (1 − φ)(1 − 2φ)`.
pub fn bulk_derivative(p: &Params, phi: f64) -> f64 {
    p.W * double_well_prime(phi)
}

/// The hand-written model.
#[derive(Clone, Debug, Default)]
pub struct HandAllenCahn {
    /// Its parameters.
    pub params: Params,
}

static FIELDS: [FieldInfo; 1] = [FieldInfo {
    name: "phi",
    kind: FieldKind::Phase,
    has_gradient_energy: true,
}];

impl ModelDescription for HandAllenCahn {
    fn info(&self) -> &'static ModelInfo {
        static INFO: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
        INFO.get_or_init(|| ModelInfo {
            name: "HandAllenCahn",
            description: "hand-written Allen–Cahn",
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

impl<const D: usize> Model<D> for HandAllenCahn {
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        self.params.W * double_well(p.value[0])
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        let g2: f64 = p.grad[0].iter().map(|g| g * g).sum();
        self.params.W * double_well(p.value[0]) + 0.5 * self.params.kappa * g2
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        out[0] = bulk_derivative(&self.params, p.value[0]);
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad[0].map(|g| self.params.kappa * g);
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = self.params.M;
    }
    fn conserved_flux(&self, _p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = [0.0; D];
    }
    fn onsager_matrix(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn density(&self, _p: &Point<D>) -> f64 {
        0.0
    }
    fn viscosity(&self, _p: &Point<D>) -> f64 {
        0.0
    }
    fn capillary_forcing(&self, p: &Point<D>, form: ForcingForm) -> [f64; D] {
        super::capillary_forcing(p, 1, form)
    }
}

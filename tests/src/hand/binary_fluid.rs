//! The two-phase Cahn–Hilliard fluid by hand: `f = (3σ/ℓ) c²(1 − c)² + 3σℓ |∇c|²`,
//! `J = −M ∇μ`, `ρ = ρ₀ + (ρ₁ − ρ₀) clamp(c, 0, 1)`, `η = η₀ + (η₁ − η₀) clamp(c, 0, 1)`.

use onsager_runtime::model::{
    FieldInfo, FieldKind, ForcingForm, Model, ModelDescription, ModelInfo, ParamError, Point,
};

use super::{double_well, double_well_prime, hand_params, param_infos};

hand_params! {
    /// The defaults of the `model!` declaration.
    pub struct Params {
        sigma = 1.0;
        ell = 0.01;
        M = 1.0;
        rho_0 = 1.0;
        rho_1 = 1.0;
        eta_0 = 1.0;
        eta_1 = 1.0;
    }
}

/// The hand-written model.
#[derive(Clone, Debug, Default)]
pub struct HandBinaryFluid {
    /// Its parameters.
    pub params: Params,
}

impl HandBinaryFluid {
    /// Double-well height `W = 3σ/ℓ`.
    fn w(&self) -> f64 {
        3.0 * self.params.sigma / self.params.ell
    }
    /// Gradient coefficient `κ = 6σℓ`.
    fn kappa(&self) -> f64 {
        6.0 * self.params.sigma * self.params.ell
    }
}

static FIELDS: [FieldInfo; 1] = [FieldInfo {
    name: "c",
    kind: FieldKind::Species,
    has_gradient_energy: true,
}];

impl ModelDescription for HandBinaryFluid {
    fn info(&self) -> &'static ModelInfo {
        static INFO: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
        INFO.get_or_init(|| ModelInfo {
            name: "HandBinaryFluid",
            description: "hand-written two-phase Cahn–Hilliard fluid",
            fields: &FIELDS,
            dependent: &[],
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

impl<const D: usize> Model<D> for HandBinaryFluid {
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        self.w() * double_well(p.value[0])
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        let g2: f64 = p.grad[0].iter().map(|g| g * g).sum();
        self.w() * double_well(p.value[0]) + 0.5 * self.kappa() * g2
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        out[0] = self.w() * double_well_prime(p.value[0]);
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad[0].map(|g| self.kappa() * g);
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad_potential[0].map(|g| -self.params.M * g);
    }
    fn onsager_matrix(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = self.params.M;
    }
    fn density(&self, p: &Point<D>) -> f64 {
        let c = p.value[0].clamp(0.0, 1.0);
        self.params.rho_0 + (self.params.rho_1 - self.params.rho_0) * c
    }
    fn viscosity(&self, p: &Point<D>) -> f64 {
        let c = p.value[0].clamp(0.0, 1.0);
        self.params.eta_0 + (self.params.eta_1 - self.params.eta_0) * c
    }
    fn capillary_forcing(&self, p: &Point<D>, form: ForcingForm) -> [f64; D] {
        super::capillary_forcing(p, 1, form)
    }
}

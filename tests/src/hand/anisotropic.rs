//! A phase field with four-fold anisotropic gradient energy by hand:
//!
//! ```text
//! f = W φ²(1 − φ)² + κ/2 a² |∇φ|²,   a = 1 + ε₄ c₄,
//! c₄ = (φ_x⁴ − 6 φ_x² φ_y² + φ_y⁴) / (φ_x² + φ_y² + ξ²)²
//! ```
//!
//! `c₄` is `cos 4θ` with `θ = atan2(φ_y, φ_x)` (exactly, at ξ = 0), regularised by
//! ξ so that `∂f/∂∇φ` is smooth at `∇φ = 0` where the angle is undefined:
//!
//! ```text
//! ∂f/∂φ_x = κ a² φ_x + κ a |∇φ|² ε₄ ∂c₄/∂φ_x,
//! ∂c₄/∂φ_x = (4φ_x³ − 12 φ_x φ_y²)/q² − 4 φ_x n₄/q³,   q = φ_x² + φ_y² + ξ²
//! ```
//! and symmetrically in y; higher axes (3D) enter `|∇φ|²` only.

use onsager_runtime::model::{
    DomainError, FieldInfo, FieldKind, ForcingForm, Model, ModelDescription, ModelInfo, ParamError,
    Point,
};

use super::{double_well, double_well_prime, hand_params, param_infos};

hand_params! {
    /// Nondimensional defaults of the `model!` declaration.
    pub struct Params {
        W = 1.0;
        kappa = 1.0;
        eps4 = 0.05;
        xi = 1.0e-3;
        M = 1.0;
    }
}

fn components<const D: usize>(g: &[f64; D]) -> (f64, f64, f64) {
    let gx = g[0];
    let gy = if D > 1 { g[1] } else { 0.0 };
    let s: f64 = g.iter().map(|v| v * v).sum();
    (gx, gy, s)
}

/// `a = 1 + ε₄ c₄` (regularised).
pub fn anisotropy<const D: usize>(p: &Params, g: &[f64; D]) -> f64 {
    let (gx, gy, _) = components(g);
    let q = gx * gx + gy * gy + p.xi * p.xi;
    let n4 = gx.powi(4) - 6.0 * gx * gx * gy * gy + gy.powi(4);
    1.0 + p.eps4 * n4 / (q * q)
}

/// The gradient energy `κ/2 a² |∇φ|²`.
pub fn gradient_energy<const D: usize>(p: &Params, g: &[f64; D]) -> f64 {
    let (_, _, s) = components(g);
    let a = anisotropy(p, g);
    0.5 * p.kappa * a * a * s
}

/// `∂f/∂∇φ`.
pub fn gradient_flux<const D: usize>(p: &Params, g: &[f64; D]) -> [f64; D] {
    let (gx, gy, s) = components(g);
    let q = gx * gx + gy * gy + p.xi * p.xi;
    let n4 = gx.powi(4) - 6.0 * gx * gx * gy * gy + gy.powi(4);
    let a = 1.0 + p.eps4 * n4 / (q * q);
    let dc_dx = (4.0 * gx.powi(3) - 12.0 * gx * gy * gy) / (q * q) - 4.0 * gx * n4 / (q * q * q);
    let dc_dy = (4.0 * gy.powi(3) - 12.0 * gx * gx * gy) / (q * q) - 4.0 * gy * n4 / (q * q * q);
    let mut out = [0.0; D];
    for (a_idx, o) in out.iter_mut().enumerate() {
        *o = p.kappa * a * a * g[a_idx];
    }
    out[0] += p.kappa * a * s * p.eps4 * dc_dx;
    if D > 1 {
        out[1] += p.kappa * a * s * p.eps4 * dc_dy;
    }
    out
}

/// The hand-written model.
#[derive(Clone, Debug, Default)]
pub struct HandAnisotropic {
    /// Its parameters.
    pub params: Params,
}

static FIELDS: [FieldInfo; 1] = [FieldInfo {
    name: "phi",
    kind: FieldKind::Phase,
    has_gradient_energy: true,
}];

impl ModelDescription for HandAnisotropic {
    fn info(&self) -> &'static ModelInfo {
        static INFO: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
        INFO.get_or_init(|| ModelInfo {
            name: "HandAnisotropic",
            description: "hand-written anisotropic Allen–Cahn",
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

impl<const D: usize> Model<D> for HandAnisotropic {
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        self.params.W * double_well(p.value[0])
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        self.params.W * double_well(p.value[0]) + gradient_energy(&self.params, &p.grad[0])
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        out[0] = self.params.W * double_well_prime(p.value[0]);
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = gradient_flux(&self.params, &p.grad[0]);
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
    /// The regularised `cos 4θ` divides by `q² = (φ_x² + φ_y² + ξ²)²`.
    fn check_domain(&self, p: &Point<D>) -> Result<(), DomainError> {
        let (gx, gy, _) = components(&p.grad[0]);
        let q = gx * gx + gy * gy + self.params.xi * self.params.xi;
        if q != 0.0 {
            Ok(())
        } else {
            Err(DomainError {
                operation: "c4 / q^2",
                requirement: "q^2 != 0",
                argument: "q^2",
                value: q * q,
            })
        }
    }
}

//! Small hand-written models for the solver tests: linear diffusion, double-well
//! Allen–Cahn and Cahn–Hilliard, each a `Model<D>` for every `D`.
#![allow(dead_code)]

use onsager_runtime::model::{FieldInfo, FieldKind, ModelInfo, ParamError};
use onsager_runtime::{ForcingForm, Model, Point};

fn info(name: &'static str, fields: &'static [FieldInfo]) -> ModelInfo {
    ModelInfo {
        name,
        description: "test model",
        fields,
        dependent: &[],
        params: &[],
        has_flow: false,
        equations: &[],
        stats: &[],
        derive_seconds: 0.0,
    }
}

static DIFFUSION: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
static ALLEN_CAHN: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
static CAHN_HILLIARD: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();

/// `f = c²/2`, `J = −D ∇μ`: `∂c/∂t = D ∇²c`.
#[derive(Clone, Debug)]
pub struct Diffusion {
    pub d: f64,
}

/// `f = W φ²(1−φ)² + κ/2 |∇φ|²`, `∂φ/∂t = −M μ`.
#[derive(Clone, Debug)]
pub struct AllenCahn {
    pub w: f64,
    pub kappa: f64,
    pub m: f64,
}

/// `f = W c²(1−c)² + κ/2 |∇c|²`, `∂c/∂t = ∇·(L ∇μ)`.
#[derive(Clone, Debug)]
pub struct CahnHilliard {
    pub w: f64,
    pub kappa: f64,
    pub l: f64,
}

fn no_param(name: &str) -> Result<(), ParamError> {
    Err(ParamError::Unknown(name.to_string()))
}

macro_rules! common {
    () => {
        fn param(&self, _name: &str) -> Option<f64> {
            None
        }
        fn set_param(&mut self, name: &str, _value: f64) -> Result<(), ParamError> {
            no_param(name)
        }
        fn onsager_matrix(&self, _p: &Point<D>, out: &mut [f64]) {
            out.fill(0.0);
        }
        fn density(&self, _p: &Point<D>) -> f64 {
            0.0
        }
        fn viscosity(&self, _p: &Point<D>) -> f64 {
            0.0
        }
        fn capillary_forcing(&self, _p: &Point<D>, _form: ForcingForm) -> [f64; D] {
            [0.0; D]
        }
    };
}

fn grad2<const D: usize>(g: &[f64; D]) -> f64 {
    g.iter().map(|x| x * x).sum()
}

impl<const D: usize> Model<D> for Diffusion {
    fn info(&self) -> &'static ModelInfo {
        DIFFUSION.get_or_init(|| {
            info(
                "diffusion",
                &[FieldInfo {
                    name: "c",
                    kind: FieldKind::Species,
                    has_gradient_energy: false,
                }],
            )
        })
    }
    common!();
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        0.5 * p.value[0] * p.value[0]
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        0.5 * p.value[0] * p.value[0]
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        out[0] = p.value[0];
    }
    fn gradient_flux(&self, _p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = [0.0; D];
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad_potential[0].map(|g| -self.d * g);
    }
}

impl<const D: usize> Model<D> for AllenCahn {
    fn info(&self) -> &'static ModelInfo {
        ALLEN_CAHN.get_or_init(|| {
            info(
                "allen_cahn",
                &[FieldInfo {
                    name: "phi",
                    kind: FieldKind::Phase,
                    has_gradient_energy: true,
                }],
            )
        })
    }
    common!();
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        let v = p.value[0];
        self.w * v * v * (1.0 - v) * (1.0 - v)
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        self.bulk_energy(p) + 0.5 * self.kappa * grad2(&p.grad[0])
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        let v = p.value[0];
        out[0] = 2.0 * self.w * v * (1.0 - v) * (1.0 - 2.0 * v);
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad[0].map(|g| self.kappa * g);
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = self.m;
    }
    fn conserved_flux(&self, _p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = [0.0; D];
    }
}

impl<const D: usize> Model<D> for CahnHilliard {
    fn info(&self) -> &'static ModelInfo {
        CAHN_HILLIARD.get_or_init(|| {
            info(
                "cahn_hilliard",
                &[FieldInfo {
                    name: "c",
                    kind: FieldKind::Species,
                    has_gradient_energy: true,
                }],
            )
        })
    }
    common!();
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        let v = p.value[0];
        self.w * v * v * (1.0 - v) * (1.0 - v)
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        self.bulk_energy(p) + 0.5 * self.kappa * grad2(&p.grad[0])
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        let v = p.value[0];
        out[0] = 2.0 * self.w * v * (1.0 - v) * (1.0 - 2.0 * v);
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad[0].map(|g| self.kappa * g);
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad_potential[0].map(|g| -self.l * g);
    }
}

//! The triple-junction variant of the reference model by hand: the reference's
//! hand kernels (`dissolutive_wetting`, whose `W_LSV φ_L² φ_S² φ_V²` term and its
//! derivatives `2 W_LSV φ_L φ_S² φ_V (φ_V − φ_L)`, … are written out there) with
//! the default `W_LSV = 9e6 J/mol` that the variant chooses.

use onsager_runtime::model::{
    DomainError, ForcingForm, Model, ModelDescription, ModelInfo, ParamError, ParamInfo, Point,
};

use super::dissolutive_wetting::{HandDissolutiveWetting, Params};

/// The variant's W_LSV, J/mol.
pub const W_LSV: f64 = 9.0e6;

/// The hand-written triple-junction variant.
#[derive(Clone, Debug)]
pub struct HandTripleJunctionWetting {
    /// The reference hand model carrying the parameters.
    pub reference: HandDissolutiveWetting,
}

impl Default for HandTripleJunctionWetting {
    fn default() -> Self {
        HandTripleJunctionWetting {
            reference: HandDissolutiveWetting {
                params: Params {
                    W_LSV,
                    ..Params::default()
                },
            },
        }
    }
}

impl ModelDescription for HandTripleJunctionWetting {
    fn info(&self) -> &'static ModelInfo {
        static PARAMS: std::sync::OnceLock<Vec<ParamInfo>> = std::sync::OnceLock::new();
        static INFO: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
        INFO.get_or_init(|| {
            let d = HandTripleJunctionWetting::default().reference.params;
            let params = PARAMS.get_or_init(|| {
                Params::NAMES
                    .iter()
                    .map(|&name| ParamInfo {
                        name,
                        default: d.get(name).unwrap(),
                        doc: "",
                    })
                    .collect()
            });
            ModelInfo {
                name: "HandTripleJunctionWetting",
                description: "hand-written triple-junction dissolutive-wetting variant",
                params,
                ..*self.reference.info()
            }
        })
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.reference.param(name)
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        self.reference.set_param(name, value)
    }
}

impl<const D: usize> Model<D> for HandTripleJunctionWetting {
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        Model::<D>::bulk_energy(&self.reference, p)
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        Model::<D>::energy_density(&self.reference, p)
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        Model::<D>::local_potential(&self.reference, p, out)
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        Model::<D>::gradient_flux(&self.reference, p, out)
    }
    fn allen_cahn_mobility(&self, p: &Point<D>, out: &mut [f64]) {
        Model::<D>::allen_cahn_mobility(&self.reference, p, out)
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        Model::<D>::conserved_flux(&self.reference, p, out)
    }
    fn onsager_matrix(&self, p: &Point<D>, out: &mut [f64]) {
        Model::<D>::onsager_matrix(&self.reference, p, out)
    }
    fn density(&self, p: &Point<D>) -> f64 {
        Model::<D>::density(&self.reference, p)
    }
    fn viscosity(&self, p: &Point<D>) -> f64 {
        Model::<D>::viscosity(&self.reference, p)
    }
    fn capillary_forcing(&self, p: &Point<D>, form: ForcingForm) -> [f64; D] {
        Model::<D>::capillary_forcing(&self.reference, p, form)
    }
    fn check_domain(&self, p: &Point<D>) -> Result<(), DomainError> {
        Model::<D>::check_domain(&self.reference, p)
    }
}

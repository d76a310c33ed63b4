//! The parameter sensitivities of a registered model's energy density,
//! `∂f_bulk/∂p`, `∂f_grad/∂p` and `∂²f_bulk/∂ψ∂p`, derived by
//! [`codegen::sensitivity`](onsager_codegen::sensitivity) from the model's own
//! `model!` body (`ModelEntry::source`, lowered in 1D) and evaluated through the
//! IR interpreter: the slow, exact path, which the interface tool's envelope
//! theorem ([`onsager_runtime::interface::sensitivity`]) reads through
//! [`EnergySensitivity`].

use onsager_codegen::dsl::lower::lower_str;
use onsager_codegen::interp::{eval_all, Env};
use onsager_codegen::sensitivity::{energy_parameters, sensitivities, ParameterSensitivity};
use onsager_codegen::ModelSpec;
use onsager_runtime::interface::{EnergySensitivity, InterfaceError};
use onsager_runtime::Model;

/// The sensitivities of one model's energy to a list of its parameters.
pub struct InterpretedSensitivity {
    spec: ModelSpec,
    names: Vec<String>,
    fields: Vec<String>,
    gradient_reads: Vec<String>,
    sens: Vec<ParameterSensitivity>,
    /// `[∂f_bulk/∂p_k…, ∂f_grad/∂p_k…]`.
    energy: Vec<onsager_codegen::Expr>,
    /// `∂²f_bulk/∂ψ_i∂p_k`, parameter-major.
    mixed: Vec<onsager_codegen::Expr>,
    env: Env,
}

fn lower(source: &str) -> Result<ModelSpec, String> {
    lower_str(source, 1)
        .map(|l| l.spec)
        .map_err(|e| format!("the model's source does not lower in 1D: {e}"))
}

/// The parameters the energy density of a model's source reads, in declaration
/// order (the others have no effect on σ).
pub fn energy_parameter_names(source: &str) -> Result<Vec<String>, String> {
    Ok(energy_parameters(&lower(source)?)
        .iter()
        .map(|n| n.to_string())
        .collect())
}

impl InterpretedSensitivity {
    /// The sensitivities to `params` of the model whose `model!` body is `source`.
    pub fn new(source: &str, params: &[String]) -> Result<Self, String> {
        let spec = lower(source)?;
        let refs: Vec<&str> = params.iter().map(String::as_str).collect();
        let sens = sensitivities(&spec, &refs).map_err(|e| e.to_string())?;
        let fields: Vec<String> = spec.independent().map(|f| f.name.to_string()).collect();
        let gradient = onsager_codegen::constraint::eliminate_dependents(&spec.gradient, &spec)
            .map_err(|e| e.to_string())?;
        let gradient_reads = fields
            .iter()
            .filter(|f| {
                onsager_codegen::diff::depends_on(
                    &gradient,
                    &onsager_codegen::Var::Field(onsager_codegen::expr::name(f)),
                )
            })
            .cloned()
            .collect();
        let mut energy: Vec<_> = sens.iter().map(|s| s.bulk.clone()).collect();
        energy.extend(sens.iter().map(|s| s.gradient.clone()));
        let mixed = sens
            .iter()
            .flat_map(|s| s.bulk_field.iter().map(|(_, e)| e.clone()))
            .collect();
        let env = Env::with_param_defaults(&spec);
        Ok(InterpretedSensitivity {
            spec,
            names: params.to_vec(),
            fields,
            gradient_reads,
            sens,
            energy,
            mixed,
            env,
        })
    }

    /// The derived sensitivities, in parameter order.
    pub fn derived(&self) -> &[ParameterSensitivity] {
        &self.sens
    }

    fn env_at(&self, values: &[f64], grads: &[f64]) -> Env {
        let mut env = self.env.clone();
        for (k, name) in self.fields.iter().enumerate() {
            env.set_field(name, values[k]);
            env.set_grad(name, 0, grads[k]);
        }
        env
    }
}

fn failed(e: impl std::fmt::Display) -> InterfaceError {
    InterfaceError::SensitivityFailed(e.to_string())
}

impl EnergySensitivity for InterpretedSensitivity {
    fn parameters(&self) -> &[String] {
        &self.names
    }

    fn gradient_energy_reads(&self) -> &[String] {
        &self.gradient_reads
    }

    fn bind(&mut self, model: &dyn Model<1>) -> Result<(), InterfaceError> {
        let info = model.info();
        let model_fields: Vec<&str> = info.fields.iter().map(|f| f.name).collect();
        if model_fields != self.fields.iter().map(String::as_str).collect::<Vec<_>>() {
            return Err(failed(format!(
                "the model's fields {model_fields:?} are not those of its source {:?}",
                self.fields
            )));
        }
        for p in &self.spec.params {
            let v = model.param(&p.name).ok_or_else(|| {
                failed(format!(
                    "the model has no parameter `{}` of its source",
                    p.name
                ))
            })?;
            self.env.set_param(&p.name, v);
        }
        Ok(())
    }

    fn energy(
        &self,
        values: &[f64],
        grads: &[f64],
        bulk: &mut [f64],
        gradient: &mut [f64],
    ) -> Result<(), InterfaceError> {
        let out = eval_all(&self.energy, &self.env_at(values, grads)).map_err(failed)?;
        let n = self.names.len();
        bulk.copy_from_slice(&out[..n]);
        gradient.copy_from_slice(&out[n..]);
        Ok(())
    }

    fn bulk_field(&self, values: &[f64], out: &mut [f64]) -> Result<(), InterfaceError> {
        let zero = vec![0.0; values.len()];
        let v = eval_all(&self.mixed, &self.env_at(values, &zero)).map_err(failed)?;
        out.copy_from_slice(&v);
        Ok(())
    }
}

//! Parameter sensitivities of the free-energy density: for each chosen parameter
//! `p` the exact symbolic `∂f_bulk/∂p`, `∂f_grad/∂p` and the mixed derivatives
//! `∂²f_bulk/∂ψ_k ∂p` over the independent fields ψ_k (dependents eliminated
//! through their constraints), the integrands of the envelope theorem
//!
//! ```text
//! dσ/dp = ∫ [ ∂f/∂p − Σ_j (dμ_j/dp) x_j − dω_eq/dp ] dz
//! ```
//!
//! over a relaxed 1D profile, with `dμ/dp` from the linearised common-tangent
//! conditions, which need `∂²f_bulk/∂x_j ∂p`.
//!
//! Parameters are leaves of the IR, independent of one another: a parameter
//! whose default the model writes in terms of another (`G_A_S = −0.5 G_A_L`) is
//! its own leaf once lowered, so `∂f/∂G_A_L` does not see `G_A_S` move.

use std::fmt;

use crate::constraint::{eliminate_dependents, ConstraintError};
use crate::diff::{depends_on, derivative, DiffError};
use crate::expr::{Expr, Name, Var};
use crate::model::ModelSpec;

/// The derivatives of the energy density with respect to one parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterSensitivity {
    /// The parameter.
    pub param: Name,
    /// `∂f_bulk/∂p` over the independent fields.
    pub bulk: Expr,
    /// `∂f_grad/∂p` over the independent fields and their gradients.
    pub gradient: Expr,
    /// `∂²f_bulk/∂ψ_k ∂p` for every independent field ψ_k, in declaration order.
    pub bulk_field: Vec<(Name, Expr)>,
    /// The independent fields whose values `∂f_grad/∂p` reads (gradients aside):
    /// empty when the gradient coefficients are constants.
    pub gradient_reads_fields: Vec<Name>,
}

/// Why the sensitivities could not be derived.
#[derive(Clone, Debug, PartialEq)]
pub enum SensitivityError {
    /// The model declares no parameter of this name.
    UnknownParameter {
        /// The name asked for.
        name: String,
        /// The model's parameters.
        known: Vec<Name>,
    },
    /// A dependent field's constraint is malformed.
    Constraint(ConstraintError),
    /// A derivative could not be formed.
    Diff(DiffError),
}

impl fmt::Display for SensitivityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SensitivityError::UnknownParameter { name, known } => {
                let known: Vec<&str> = known.iter().map(|n| &**n).collect();
                write!(
                    f,
                    "the model has no parameter `{name}`; its parameters are {}",
                    known.join(", ")
                )
            }
            SensitivityError::Constraint(e) => write!(f, "{e}"),
            SensitivityError::Diff(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SensitivityError {}

impl From<ConstraintError> for SensitivityError {
    fn from(e: ConstraintError) -> Self {
        SensitivityError::Constraint(e)
    }
}

impl From<DiffError> for SensitivityError {
    fn from(e: DiffError) -> Self {
        SensitivityError::Diff(e)
    }
}

/// The parameters the energy density reads (bulk or gradient), in declaration
/// order: the only ones with a non-zero sensitivity of σ.
pub fn energy_parameters(spec: &ModelSpec) -> Vec<Name> {
    spec.params
        .iter()
        .filter(|p| {
            let v = Var::Param(p.name.clone());
            depends_on(&spec.bulk, &v) || depends_on(&spec.gradient, &v)
        })
        .map(|p| p.name.clone())
        .collect()
}

/// The sensitivities of `spec`'s energy to each of `params`, in that order.
pub fn sensitivities(
    spec: &ModelSpec,
    params: &[&str],
) -> Result<Vec<ParameterSensitivity>, SensitivityError> {
    let bulk = eliminate_dependents(&spec.bulk, spec)?;
    let gradient = eliminate_dependents(&spec.gradient, spec)?;
    let fields: Vec<Name> = spec.independent().map(|f| f.name.clone()).collect();
    params
        .iter()
        .map(|&name| {
            let decl = spec
                .params
                .iter()
                .find(|p| &*p.name == name)
                .ok_or_else(|| SensitivityError::UnknownParameter {
                    name: name.to_string(),
                    known: spec.params.iter().map(|p| p.name.clone()).collect(),
                })?;
            let p = Var::Param(decl.name.clone());
            let d_bulk = derivative(&bulk, &p)?;
            let d_gradient = derivative(&gradient, &p)?;
            let bulk_field = fields
                .iter()
                .map(|k| Ok((k.clone(), derivative(&d_bulk, &Var::Field(k.clone()))?)))
                .collect::<Result<Vec<_>, DiffError>>()?;
            let gradient_reads_fields = fields
                .iter()
                .filter(|k| depends_on(&d_gradient, &Var::Field((*k).clone())))
                .cloned()
                .collect();
            Ok(ParameterSensitivity {
                param: decl.name.clone(),
                bulk: d_bulk,
                gradient: d_gradient,
                bulk_field,
                gradient_reads_fields,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraint::eliminate_dependents;
    use crate::dsl::lower::lower_file;
    use crate::interp::{eval, Env};

    const REFERENCE: &str = include_str!("../../models/src/dissolutive_wetting.rs");

    /// A state inside the reference model's domain, from a seeded sequence.
    fn state(env: &mut Env, k: u64) {
        let u = |i: u64| {
            let mut z = (k * 7 + i).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            z = (z ^ (z >> 31)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            (z >> 11) as f64 / (1u64 << 53) as f64
        };
        let (a, s) = (0.1 + 0.5 * u(1), 0.05 + 0.3 * u(2));
        env.set_field("phi_L", a).set_field("phi_S", s);
        env.set_field("x_A", 0.05 + 0.6 * u(3))
            .set_field("x_B", 0.05 + 0.3 * u(4));
        env.set_grad("phi_L", 0, 1e8 * (u(5) - 0.5))
            .set_grad("phi_S", 0, 1e8 * (u(6) - 0.5));
    }

    /// Central difference of `e` in the leaf set by `set`, step `h`, against `d`.
    fn check(e: &Expr, d: &Expr, env: &Env, set: &dyn Fn(&mut Env, f64), x0: f64, what: &str) {
        let h = 1e-5 * x0.abs().max(1e-3);
        let mut ep = env.clone();
        set(&mut ep, x0 + h);
        let mut em = env.clone();
        set(&mut em, x0 - h);
        let fd = (eval(e, &ep).unwrap() - eval(e, &em).unwrap()) / (2.0 * h);
        let exact = eval(d, env).unwrap();
        let scale = eval(e, env).unwrap().abs() / x0.abs().max(1e-3) + exact.abs();
        assert!(
            (fd - exact).abs() <= 1e-6 * scale.max(1e-300),
            "{what}: symbolic {exact:e} against central difference {fd:e}"
        );
    }

    #[test]
    fn the_reference_energy_sensitivities_match_central_differences() {
        let spec = lower_file(REFERENCE, 1).unwrap().spec;
        let names = energy_parameters(&spec);
        let listed: Vec<&str> = names.iter().map(|n| &**n).collect();
        // Every °G, R T, V_m, the four barriers and the three gradient coefficients;
        // no mobility, density or viscosity.
        assert_eq!(
            listed,
            [
                "G_A_L", "G_A_S", "G_B_L", "G_C_L", "G_C_S", "G_A_V", "G_B_S", "G_B_V", "G_C_V",
                "T", "R", "V_m", "W_LS", "W_LV", "W_SV", "W_LSV", "eps_L2", "eps_S2", "eps_V2"
            ]
        );
        let sens = sensitivities(&spec, &listed).unwrap();
        let bulk = eliminate_dependents(&spec.bulk, &spec).unwrap();
        let gradient = eliminate_dependents(&spec.gradient, &spec).unwrap();
        for k in 0..8 {
            let mut env = Env::with_param_defaults(&spec);
            // W_LSV = 0 by default: its sensitivity is checked away from zero too.
            env.set_param("W_LSV", 2.0e5);
            state(&mut env, k);
            for s in &sens {
                let p = s.param.to_string();
                let p0 = env.param(&p).unwrap();
                let set = |e: &mut Env, v: f64| {
                    e.set_param(&p, v);
                };
                check(&bulk, &s.bulk, &env, &set, p0, &format!("∂f_bulk/∂{p}"));
                check(
                    &gradient,
                    &s.gradient,
                    &env,
                    &set,
                    p0,
                    &format!("∂f_grad/∂{p}"),
                );
                assert!(s.gradient_reads_fields.is_empty(), "{p}");
                for (field, mixed) in &s.bulk_field {
                    let f0 = env.field(field).unwrap();
                    let f = field.to_string();
                    let set_field = |e: &mut Env, v: f64| {
                        e.set_field(&f, v);
                    };
                    check(
                        &s.bulk,
                        mixed,
                        &env,
                        &set_field,
                        f0,
                        &format!("∂²f/∂{f}∂{p}"),
                    );
                }
            }
        }
    }

    #[test]
    fn unknown_parameters_are_named_with_the_known_ones() {
        let spec = lower_file(REFERENCE, 1).unwrap().spec;
        let e = sensitivities(&spec, &["W_LS", "W_XY"]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("`W_XY`") && msg.contains("W_LSV"), "{msg}");
    }
}

//! The capillary (Korteweg) body force of the momentum equation from the
//! chemical potentials μ_ψ = δF/δψ, in either of two forms that differ by a
//! gradient absorbed into the pressure: `F = −Σ_ψ ψ ∇μ_ψ` or `F = Σ_ψ μ_ψ ∇ψ`.

use crate::diff::smart;
use crate::expr::{Expr, Name, Node};
use crate::model::potential_name;

/// Which of the two equivalent forms of the capillary forcing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForcingForm {
    /// `F = −Σ ψ ∇μ_ψ`.
    PhiGradMu,
    /// `F = Σ μ_ψ ∇ψ`.
    MuGradPhi,
}

/// The `dim` components of the forcing over the independent `fields`, with μ_ψ
/// read as `Field(potential_name(ψ))` and ∂_a μ_ψ as `Grad(potential_name(ψ), a)`.
pub fn capillary_forcing(fields: &[Name], form: ForcingForm, dim: usize) -> Vec<Expr> {
    (0..dim)
        .map(|a| {
            let terms = fields.iter().map(|psi| {
                let mu = potential_name(psi);
                match form {
                    ForcingForm::PhiGradMu => smart::mul(
                        Expr::new(Node::Field(psi.clone())),
                        Expr::new(Node::Grad(mu, a)),
                    ),
                    ForcingForm::MuGradPhi => smart::mul(
                        Expr::new(Node::Field(mu)),
                        Expr::new(Node::Grad(psi.clone(), a)),
                    ),
                }
            });
            match form {
                ForcingForm::PhiGradMu => smart::neg(smart::sum(terms)),
                ForcingForm::MuGradPhi => smart::sum(terms),
            }
        })
        .collect()
}

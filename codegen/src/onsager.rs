//! Onsager fluxes of conserved fields: the substitutional (lattice-fixed,
//! vacancy-free) mobility matrix `L_ij = Σ_k (δ_ik − x_i)(δ_jk − x_j) x_k M_k` over
//! the N − 1 independent of N mole fractions, and the fluxes `J_i = −Σ_j L_ij ∇μ_j`.

use std::fmt;

use crate::diff::smart;
use crate::expr::Expr;

/// Why an Onsager matrix could not be built.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OnsagerError {
    /// Fewer than two components.
    TooFewComponents(usize),
    /// Different numbers of fractions and mobilities.
    LengthMismatch {
        /// Number of fractions.
        fractions: usize,
        /// Number of mobilities.
        mobilities: usize,
    },
}

impl fmt::Display for OnsagerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OnsagerError::TooFewComponents(n) => write!(
                f,
                "a substitutional mobility needs at least 2 components, {n} given"
            ),
            OnsagerError::LengthMismatch {
                fractions,
                mobilities,
            } => write!(
                f,
                "{fractions} mole fractions but {mobilities} species mobilities"
            ),
        }
    }
}

impl std::error::Error for OnsagerError {}

/// `δ_ik − x_i`
fn projector(i: usize, k: usize, x: &[Expr]) -> Expr {
    if i == k {
        smart::sub(Expr::num(1.0), x[i].clone())
    } else {
        smart::neg(x[i].clone())
    }
}

/// The (N−1)×(N−1) matrix `L_ij = Σ_k (δ_ik − x_i)(δ_jk − x_j) x_k M_k` from N mole
/// fractions (the last one dependent) and N species mobilities. Symmetric by
/// construction: entries with j < i are the same `Expr` as L_ji.
///
/// It is positive semi-definite wherever x_k ≥ 0 and M_k ≥ 0: `vᵀLv = Σ_k x_k M_k
/// (v_k − Σ_i x_i v_i)²` with v_{N−1} = 0.
pub fn substitutional_matrix(
    fractions: &[Expr],
    mobilities: &[Expr],
) -> Result<Vec<Vec<Expr>>, OnsagerError> {
    let n = fractions.len();
    if mobilities.len() != n {
        return Err(OnsagerError::LengthMismatch {
            fractions: n,
            mobilities: mobilities.len(),
        });
    }
    if n < 2 {
        return Err(OnsagerError::TooFewComponents(n));
    }
    let m = n - 1;
    let weights: Vec<Expr> = (0..n)
        .map(|k| smart::mul(fractions[k].clone(), mobilities[k].clone()))
        .collect();
    // The upper triangle j ≥ i; the lower one reuses the same expressions.
    let upper: Vec<Vec<Expr>> = (0..m)
        .map(|i| {
            (i..m)
                .map(|j| {
                    smart::sum((0..n).map(|k| {
                        smart::mul(
                            smart::mul(projector(i, k, fractions), projector(j, k, fractions)),
                            weights[k].clone(),
                        )
                    }))
                })
                .collect()
        })
        .collect();
    Ok((0..m)
        .map(|i| {
            (0..m)
                .map(|j| {
                    if j >= i {
                        upper[i][j - i].clone()
                    } else {
                        upper[j][i - j].clone()
                    }
                })
                .collect()
        })
        .collect())
}

/// `J_i[a] = −Σ_j L_ij ∂_a μ_j`, with `grad_potentials[j][a] = ∂_a μ_j`.
pub fn onsager_fluxes(l: &[Vec<Expr>], grad_potentials: &[Vec<Expr>]) -> Vec<Vec<Expr>> {
    let dim = grad_potentials.first().map_or(0, |g| g.len());
    l.iter()
        .map(|row| {
            (0..dim)
                .map(|a| {
                    smart::neg(smart::sum(
                        row.iter()
                            .zip(grad_potentials)
                            .map(|(lij, g)| smart::mul(lij.clone(), g[a].clone())),
                    ))
                })
                .collect()
        })
        .collect()
}

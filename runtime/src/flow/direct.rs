//! The slow twin of the multigrid solves: faer's sparse direct Cholesky factorisation
//! `A = L Lᵀ` of the same assembled matrix, used as the reference on small meshes.

use super::sparse::CsrMatrix;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Col, Side};

/// Why a direct solve failed.
#[derive(Clone, Debug, PartialEq)]
pub struct DirectError(pub String);

impl std::fmt::Display for DirectError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "sparse direct solve: {}", self.0)
    }
}

impl std::error::Error for DirectError {}

/// Solve the symmetric positive definite system `A x = b` by sparse Cholesky.
pub fn solve_spd(a: &CsrMatrix, b: &[f64]) -> Result<Vec<f64>, DirectError> {
    solve_pinned(a, b, None)
}

/// Solve `A x = b` for `A` symmetric positive semi-definite with the constants as its
/// null space and `b ⊥ 1`: the last unknown is pinned to zero (its row and column
/// dropped), which leaves an SPD system; the caller fixes the level.
pub fn solve_constant_null_space(a: &CsrMatrix, b: &[f64]) -> Result<Vec<f64>, DirectError> {
    solve_pinned(a, b, Some(a.nrows() - 1))
}

fn solve_pinned(a: &CsrMatrix, b: &[f64], pinned: Option<usize>) -> Result<Vec<f64>, DirectError> {
    let n = a.nrows();
    let m = if pinned.is_some() { n - 1 } else { n };
    let keep = |i: usize| pinned != Some(i);
    let triplets: Vec<Triplet<usize, usize, f64>> = a
        .triplets()
        .into_iter()
        .filter(|&(i, j, _)| keep(i) && keep(j))
        .map(|(i, j, v)| Triplet::new(i, j, v))
        .collect();
    let mat = SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &triplets)
        .map_err(|e| DirectError(format!("{e:?}")))?;
    let llt = mat
        .sp_cholesky(Side::Lower)
        .map_err(|e| DirectError(format!("{e:?}")))?;
    let rhs = Col::<f64>::from_fn(m, |i| b[i]);
    let x = llt.solve(&rhs);
    let mut out: Vec<f64> = (0..m).map(|i| x[i]).collect();
    if pinned.is_some() {
        out.push(0.0);
    }
    Ok(out)
}

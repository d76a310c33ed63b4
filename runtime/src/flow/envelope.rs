//! The direct solve on the coarsest multigrid level: the Cholesky factor `L Lᵀ = Π A Πᵀ`
//! of a sparse symmetric positive definite matrix in envelope (profile) storage, row
//! `i` of `L` kept from its first non-zero column `f_i` of `Π A Πᵀ` to the diagonal
//! (Cholesky fills nothing outside the envelope), with `Π` the reverse Cuthill–McKee
//! ordering, which makes the envelope of a grid operator about as wide as the grid's
//! shorter side. The cost is `Σ_i (i − f_i)²` rather than the `n³/3` of a dense
//! factor: on the 15 × 20 root grid of the main job (300 pressure, ~600 velocity
//! unknowns) the dense factor it replaces took about a quarter of the run (perf).
//! Its twin is faer's sparse Cholesky (`runtime/tests/flow_forest_solvers.rs`).
//!
//! When the constants are the null space (pure Neumann pressure), the last unknown is
//! pinned (its row and column replaced by the identity), which leaves an SPD system
//! whose solution for `b ⊥ 1` differs from the solution on `1^⊥` by a constant; the
//! mean is removed after the solve, so the result is that solution to round-off.

use super::sparse::CsrMatrix;

/// The envelope Cholesky factor of `Π A Πᵀ` (see the module documentation).
#[derive(Clone, Debug)]
pub struct EnvelopeCholesky {
    /// `order[k]`: the unknown of `A` in position `k` of the reordered system.
    order: Vec<usize>,
    /// `first[k]`: the first stored column of row `k` of `L`.
    first: Vec<usize>,
    /// `L[k][first[k]..=k]` at `values[start[k]..start[k + 1]]`.
    start: Vec<usize>,
    values: Vec<f64>,
    constant_null_space: bool,
}

/// The reverse Cuthill–McKee ordering of the (symmetric) pattern of `a`: breadth-first
/// from an unknown of least degree, neighbours by increasing degree then index, each
/// component in turn, reversed.
pub fn reverse_cuthill_mckee(a: &CsrMatrix) -> Vec<usize> {
    let n = a.nrows();
    let neighbours = |i: usize| a.row(i).map(|(j, _)| j).filter(move |&j| j != i);
    let degree: Vec<usize> = (0..n).map(|i| neighbours(i).count()).collect();
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&i| (degree[i], i));
    let mut visited = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut next = Vec::new();
    for &root in &by_degree {
        if visited[root] {
            continue;
        }
        visited[root] = true;
        let mut head = order.len();
        order.push(root);
        while head < order.len() {
            let i = order[head];
            head += 1;
            next.clear();
            next.extend(neighbours(i).filter(|&j| !visited[j]));
            next.sort_by_key(|&j| (degree[j], j));
            for &j in &next {
                visited[j] = true;
                order.push(j);
            }
        }
    }
    order.reverse();
    order
}

impl EnvelopeCholesky {
    /// Factor `a` (symmetric positive definite, or semi-definite with the constants as
    /// its null space when `constant_null_space`).
    pub fn new(a: &CsrMatrix, constant_null_space: bool) -> Self {
        let n = a.nrows();
        let order = reverse_cuthill_mckee(a);
        let mut position = vec![0usize; n];
        for (k, &i) in order.iter().enumerate() {
            position[i] = k;
        }
        let pinned = constant_null_space.then(|| n - 1);
        // The envelope of the reordered lower triangle.
        let mut first: Vec<usize> = (0..n).collect();
        for (i, &k) in position.iter().enumerate() {
            if pinned == Some(i) {
                continue;
            }
            for (j, _) in a.row(i) {
                if pinned == Some(j) {
                    continue;
                }
                let l = position[j];
                if l < k {
                    first[k] = first[k].min(l);
                }
            }
        }
        let mut start = vec![0usize; n + 1];
        for k in 0..n {
            start[k + 1] = start[k] + (k - first[k] + 1);
        }
        let mut values = vec![0.0; start[n]];
        for (i, &k) in position.iter().enumerate() {
            if pinned == Some(i) {
                values[start[k + 1] - 1] = 1.0;
                continue;
            }
            for (j, v) in a.row(i) {
                if pinned == Some(j) {
                    continue;
                }
                let l = position[j];
                if l <= k {
                    values[start[k] + l - first[k]] += v;
                }
            }
        }
        // Row by row: L_kl = (A_kl − Σ_m L_km L_lm) / L_ll over the common envelope.
        for k in 0..n {
            let fk = first[k];
            for l in fk..=k {
                let fl = first[l];
                let m0 = fk.max(fl);
                let mut s = values[start[k] + l - fk];
                for m in m0..l {
                    s -= values[start[k] + m - fk] * values[start[l] + m - fl];
                }
                if l < k {
                    values[start[k] + l - fk] = s / values[start[l + 1] - 1];
                } else {
                    assert!(
                        s > 0.0,
                        "coarsest operator is not positive definite (pivot {s:e})"
                    );
                    values[start[k + 1] - 1] = s.sqrt();
                }
            }
        }
        Self {
            order,
            first,
            start,
            values,
            constant_null_space,
        }
    }

    /// Entries stored in the factor (its envelope).
    pub fn stored(&self) -> usize {
        self.values.len()
    }

    /// `x = A⁻¹ b` (on `1^⊥` when the constants are the null space; `b ⊥ 1` then).
    pub fn solve(&self, b: &[f64], x: &mut [f64]) {
        let n = self.order.len();
        let mut y: Vec<f64> = self.order.iter().map(|&i| b[i]).collect();
        if self.constant_null_space {
            y[self.order.iter().position(|&i| i == n - 1).expect("pinned")] = 0.0;
        }
        for k in 0..n {
            let fk = self.first[k];
            let row = &self.values[self.start[k]..self.start[k + 1]];
            let s: f64 = row[..k - fk]
                .iter()
                .zip(&y[fk..k])
                .map(|(l, y)| l * y)
                .sum();
            y[k] = (y[k] - s) / row[k - fk];
        }
        for k in (0..n).rev() {
            let fk = self.first[k];
            let row = &self.values[self.start[k]..self.start[k + 1]];
            y[k] /= row[k - fk];
            let yk = y[k];
            for (ym, l) in y[fk..k].iter_mut().zip(&row[..k - fk]) {
                *ym -= l * yk;
            }
        }
        for (k, &i) in self.order.iter().enumerate() {
            x[i] = y[k];
        }
        if self.constant_null_space {
            let mean = x.iter().sum::<f64>() / n as f64;
            x.iter_mut().for_each(|v| *v -= mean);
        }
    }
}

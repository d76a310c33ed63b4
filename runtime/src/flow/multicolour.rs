//! Multicolour Gauss–Seidel for `A x = b` with `A` sparse: a greedy colouring of the
//! graph of `A` (unknowns `i`, `j` adjacent when `A_ij ≠ 0` or `A_ji ≠ 0`, every
//! unknown the smallest colour none of its lower-numbered neighbours has) splits the
//! unknowns into independent sets, and one sweep updates the sets in turn,
//! `x_i ← (b_i − Σ_{j≠i} A_ij x_j) / A_ii` for every `i` of a set at once. Within a
//! set no update reads another, so the rows of a set are split across threads and
//! every `x_i` is computed by one task in the fixed order of its row: the result is
//! the same for any thread count. A sweep is ordinary Gauss–Seidel for the ordering
//! "by colour, then by index", so a forward sweep before and a backward sweep (the
//! colours in reverse) after a coarse correction keep the V-cycle symmetric.
//!
//! The colouring depends only on the pattern, so it is computed once per operator
//! pattern. On the structured stencils of the flow operators the greedy colouring in
//! index order is red–black for the 5-point pressure stencil and a few colours for
//! the Galerkin and viscous stencils (`Colouring::colours`).

use super::sparse::CsrMatrix;
use rayon::prelude::*;

/// Rows of a colour below this count are updated serially (a rayon task costs about
/// as much as a few thousand multiply–adds).
const PARALLEL_ROWS: usize = 256;

/// The unknowns of a matrix grouped into independent sets, each in increasing order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Colouring {
    /// `rows[ptr[c]..ptr[c + 1]]`: the unknowns of colour `c`, increasing.
    ptr: Vec<usize>,
    rows: Vec<usize>,
}

impl Colouring {
    /// The greedy colouring of the graph of `a` (the pattern symmetrised) in index
    /// order.
    pub fn greedy(a: &CsrMatrix) -> Self {
        let n = a.nrows();
        assert_eq!(n, a.ncols(), "a colouring needs a square matrix");
        // The symmetrised adjacency: row i's columns and the rows that have i.
        let mut transposed: Vec<Vec<usize>> = vec![Vec::new(); n];
        for i in 0..n {
            for (j, _) in a.row(i) {
                if j != i {
                    transposed[j].push(i);
                }
            }
        }
        let mut colour = vec![usize::MAX; n];
        let mut taken: Vec<usize> = Vec::new();
        for i in 0..n {
            taken.clear();
            let neighbours = a
                .row(i)
                .map(|(j, _)| j)
                .chain(transposed[i].iter().copied());
            for j in neighbours {
                if j != i && colour[j] != usize::MAX {
                    taken.push(colour[j]);
                }
            }
            taken.sort_unstable();
            taken.dedup();
            let c = taken
                .iter()
                .enumerate()
                .find(|&(k, &c)| k != c)
                .map_or(taken.len(), |(k, _)| k);
            colour[i] = c;
        }
        let count = colour.iter().map(|&c| c + 1).max().unwrap_or(0);
        let mut ptr = vec![0usize; count + 1];
        for &c in &colour {
            ptr[c + 1] += 1;
        }
        for c in 0..count {
            ptr[c + 1] += ptr[c];
        }
        let mut next = ptr.clone();
        let mut rows = vec![0usize; n];
        for (i, &c) in colour.iter().enumerate() {
            rows[next[c]] = i;
            next[c] += 1;
        }
        Self { ptr, rows }
    }

    /// Number of colours.
    pub fn colours(&self) -> usize {
        self.ptr.len() - 1
    }

    /// The unknowns of colour `c`, increasing.
    pub fn colour(&self, c: usize) -> &[usize] {
        &self.rows[self.ptr[c]..self.ptr[c + 1]]
    }

    /// Whether no two unknowns of one colour are coupled by `a` (a check for tests).
    pub fn is_proper(&self, a: &CsrMatrix) -> bool {
        let mut colour = vec![usize::MAX; a.nrows()];
        for c in 0..self.colours() {
            for &i in self.colour(c) {
                colour[i] = c;
            }
        }
        colour.iter().all(|&c| c != usize::MAX)
            && (0..a.nrows()).all(|i| a.row(i).all(|(j, _)| j == i || colour[j] != colour[i]))
    }

    /// One multicolour Gauss–Seidel sweep for `A x = b`: the colours in increasing
    /// order (forward) or decreasing order (`backward`); `scratch` is resized as
    /// needed.
    pub fn sweep(
        &self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
        backward: bool,
        scratch: &mut Vec<f64>,
    ) {
        let update = |x: &[f64], i: usize| {
            let mut s = b[i];
            let mut d = 0.0;
            for (j, v) in a.row(i) {
                if j == i {
                    d = v;
                } else {
                    s -= v * x[j];
                }
            }
            s / d
        };
        let mut one = |c: usize| {
            let rows = self.colour(c);
            if rows.len() < PARALLEL_ROWS {
                for &i in rows {
                    x[i] = update(x, i);
                }
                return;
            }
            scratch.resize(rows.len(), 0.0);
            let xs: &[f64] = x;
            scratch
                .par_iter_mut()
                .zip(rows.par_iter())
                .for_each(|(s, &i)| *s = update(xs, i));
            for (&i, &s) in rows.iter().zip(scratch.iter()) {
                x[i] = s;
            }
        };
        if backward {
            (0..self.colours()).rev().for_each(&mut one);
        } else {
            (0..self.colours()).for_each(&mut one);
        }
    }
}

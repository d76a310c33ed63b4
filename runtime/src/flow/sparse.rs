//! Compressed sparse row matrices: the assembled form of the flow operators, with the
//! products a Galerkin hierarchy needs (`A x`, `Pᵀ`, `A P`, `Pᵀ A P`), and the
//! symbolic form of a product ([`ProductPattern`]) whose values are refilled when the
//! factors' values change but not their patterns.
//!
//! Threads: `A x` and the refills are row/slot parallel, every output value computed
//! by one task in a fixed summation order, so the result is the same for any thread
//! count (and the same as the serial products, which sum in the same order).

use rayon::prelude::*;

/// Rows below this count are multiplied serially (a rayon task costs about as much
/// as a few thousand multiply–adds).
const PARALLEL_ROWS: usize = 4096;

/// Element-wise vector loops this long or longer run in parallel (a fork and join
/// costs what some ten thousand element updates do). Each element is computed alone,
/// so the bits do not depend on it.
pub const PARALLEL_ELEMENTS: usize = 1 << 14;

/// `f(y_i, x_i)` for every `i` (`y` and `x` of one length), in parallel from
/// [`PARALLEL_ELEMENTS`] on.
pub fn zip_update(y: &mut [f64], x: &[f64], f: impl Fn(&mut f64, f64) + Sync + Send) {
    assert_eq!(y.len(), x.len(), "vectors of one length");
    if y.len() < PARALLEL_ELEMENTS {
        y.iter_mut().zip(x).for_each(|(y, &x)| f(y, x));
    } else {
        y.par_iter_mut()
            .zip(x.par_iter())
            .for_each(|(y, &x)| f(y, x));
    }
}

/// `y_i = x_{index_i}` for every `i`, in parallel from [`PARALLEL_ELEMENTS`] on.
pub fn gather_into(y: &mut [f64], x: &[f64], index: &[usize]) {
    assert_eq!(y.len(), index.len(), "one index per element");
    if y.len() < PARALLEL_ELEMENTS {
        y.iter_mut().zip(index).for_each(|(y, &i)| *y = x[i]);
    } else {
        y.par_iter_mut()
            .zip(index.par_iter())
            .for_each(|(y, &i)| *y = x[i]);
    }
}

/// A real sparse matrix in compressed sparse row form, columns sorted within a row,
/// duplicates summed.
#[derive(Clone, Debug, PartialEq)]
pub struct CsrMatrix {
    nrows: usize,
    ncols: usize,
    row_ptr: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl CsrMatrix {
    /// The matrix `Σ v e_i e_jᵀ` over the triplets `(i, j, v)`; repeated entries add.
    pub fn from_triplets(
        nrows: usize,
        ncols: usize,
        mut triplets: Vec<(usize, usize, f64)>,
    ) -> Self {
        // Stable (short slices sorted sequentially inside): repeated entries add in
        // their given order.
        triplets.par_sort_by_key(|t| (t.0, t.1));
        let mut row_ptr = vec![0usize; nrows + 1];
        let mut cols = Vec::with_capacity(triplets.len());
        let mut vals: Vec<f64> = Vec::with_capacity(triplets.len());
        let mut last: Option<(usize, usize)> = None;
        for (i, j, v) in triplets {
            assert!(
                i < nrows && j < ncols,
                "triplet ({i}, {j}) outside {nrows}×{ncols}"
            );
            if last == Some((i, j)) {
                *vals.last_mut().expect("a previous entry") += v;
            } else {
                cols.push(j);
                vals.push(v);
                row_ptr[i + 1] += 1;
                last = Some((i, j));
            }
        }
        for i in 0..nrows {
            row_ptr[i + 1] += row_ptr[i];
        }
        Self {
            nrows,
            ncols,
            row_ptr,
            cols,
            vals,
        }
    }

    /// The stored values in row-major order (the pattern fixed).
    pub fn values(&self) -> &[f64] {
        &self.vals
    }

    /// The stored values, to refill in place (the pattern fixed).
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.vals
    }

    /// Whether `self` and `other` store the same entries (values aside).
    pub fn same_pattern(&self, other: &Self) -> bool {
        self.nrows == other.nrows
            && self.ncols == other.ncols
            && self.row_ptr == other.row_ptr
            && self.cols == other.cols
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.vals.len()
    }

    /// The index in [`CsrMatrix::values`] of row `i`'s first stored entry.
    pub fn row_start(&self, i: usize) -> usize {
        self.row_ptr[i]
    }

    /// The stored entries `(column, value)` of row `i`.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.row_ptr[i]..self.row_ptr[i + 1];
        self.cols[r.clone()]
            .iter()
            .copied()
            .zip(self.vals[r].iter().copied())
    }

    /// Every stored entry `(row, column, value)` in row-major order.
    pub fn triplets(&self) -> Vec<(usize, usize, f64)> {
        (0..self.nrows)
            .flat_map(|i| self.row(i).map(move |(j, v)| (i, j, v)))
            .collect()
    }

    /// Entry `(i, j)` (zero if not stored).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let r = self.row_ptr[i]..self.row_ptr[i + 1];
        match self.cols[r.clone()].binary_search(&j) {
            Ok(k) => self.vals[r.start + k],
            Err(_) => 0.0,
        }
    }

    /// The diagonal `A_ii`.
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.nrows).map(|i| self.get(i, i)).collect()
    }

    /// `y = A x`.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        assert_eq!(x.len(), self.ncols);
        assert_eq!(y.len(), self.nrows);
        let row = |(i, yi): (usize, &mut f64)| {
            *yi = self.row(i).map(|(j, v)| v * x[j]).sum();
        };
        if self.nrows < PARALLEL_ROWS {
            y.iter_mut().enumerate().for_each(row);
        } else {
            y.par_iter_mut().enumerate().for_each(row);
        }
    }

    /// `Aᵀ`.
    pub fn transpose(&self) -> Self {
        let t = self
            .triplets()
            .into_iter()
            .map(|(i, j, v)| (j, i, v))
            .collect();
        Self::from_triplets(self.ncols, self.nrows, t)
    }

    /// `A B` (row-by-row accumulation into a dense marker).
    pub fn matmul(&self, b: &Self) -> Self {
        assert_eq!(self.ncols, b.nrows);
        let mut acc = vec![0.0; b.ncols];
        let mut seen = vec![usize::MAX; b.ncols];
        let mut touched = Vec::new();
        let mut triplets = Vec::new();
        for i in 0..self.nrows {
            touched.clear();
            for (k, a_ik) in self.row(i) {
                for (j, b_kj) in b.row(k) {
                    if seen[j] != i {
                        seen[j] = i;
                        acc[j] = 0.0;
                        touched.push(j);
                    }
                    acc[j] += a_ik * b_kj;
                }
            }
            touched.sort_unstable();
            for &j in &touched {
                triplets.push((i, j, acc[j]));
            }
        }
        Self::from_triplets(self.nrows, b.ncols, triplets)
    }

    /// The symbolic product `self · b` ([`ProductPattern`]).
    pub fn product_pattern(&self, b: &Self) -> ProductPattern {
        ProductPattern::new(self, b)
    }

    /// The Galerkin coarse operator `Pᵀ A P`.
    pub fn galerkin(&self, p: &Self) -> Self {
        p.transpose().matmul(&self.matmul(p))
    }

    /// Largest `|A_ij − A_ji|` relative to the largest `|A_ij|`.
    pub fn asymmetry(&self) -> f64 {
        let scale = self.vals.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let t = self.transpose();
        let mut worst = 0.0f64;
        for i in 0..self.nrows {
            for (j, v) in self.row(i) {
                worst = worst.max((v - t.get(i, j)).abs());
            }
            for (j, v) in t.row(i) {
                worst = worst.max((v - self.get(i, j)).abs());
            }
        }
        if scale > 0.0 {
            worst / scale
        } else {
            0.0
        }
    }
}

/// The product `C = A B` of two matrices of fixed patterns: the pattern of `C` (that
/// of [`CsrMatrix::matmul`], structural zeros kept) and, for every stored entry
/// `C_ij`, the pairs of value slots `(A_ik, B_kj)` it sums, in the order `matmul`
/// adds them (`k` along row `i` of `A`), so a refill reproduces `matmul` bit for bit.
#[derive(Clone, Debug)]
pub struct ProductPattern {
    /// `C` with zero values.
    product: CsrMatrix,
    /// `pairs[pair_ptr[s]..pair_ptr[s + 1]]`: the `(A slot, B slot)` pairs of slot `s`.
    pair_ptr: Vec<usize>,
    pairs: Vec<(u32, u32)>,
    a_nnz: usize,
    b_nnz: usize,
}

impl ProductPattern {
    fn new(a: &CsrMatrix, b: &CsrMatrix) -> Self {
        assert_eq!(a.ncols, b.nrows);
        assert!(
            a.nnz() <= u32::MAX as usize && b.nnz() <= u32::MAX as usize,
            "too many entries for 32-bit slots"
        );
        // Per row of C: the columns touched (sorted) and, per column, its (A slot,
        // B slot) pairs in accumulation order; rows in parallel chunks, concatenated
        // in row order (the pattern does not depend on the thread count).
        struct Rows {
            lengths: Vec<usize>,
            cols: Vec<usize>,
            pair_counts: Vec<usize>,
            pairs: Vec<(u32, u32)>,
        }
        // `seen[j] == i`: column `j` already touched in row `i` (reused across rows).
        let rows = |seen: &mut Vec<usize>, range: std::ops::Range<usize>| {
            let mut touched = Vec::new();
            let mut row_pairs: Vec<(usize, u32, u32)> = Vec::new();
            let mut out = Rows {
                lengths: Vec::with_capacity(range.len()),
                cols: Vec::new(),
                pair_counts: Vec::new(),
                pairs: Vec::new(),
            };
            for i in range {
                touched.clear();
                row_pairs.clear();
                for sa in a.row_ptr[i]..a.row_ptr[i + 1] {
                    let k = a.cols[sa];
                    for sb in b.row_ptr[k]..b.row_ptr[k + 1] {
                        let j = b.cols[sb];
                        if seen[j] != i {
                            seen[j] = i;
                            touched.push(j);
                        }
                        row_pairs.push((j, sa as u32, sb as u32));
                    }
                }
                touched.sort_unstable();
                // Stable: the pairs of one column keep their accumulation order.
                row_pairs.sort_by_key(|p| p.0);
                let mut at = 0;
                for &j in &touched {
                    out.cols.push(j);
                    let first = out.pairs.len();
                    while at < row_pairs.len() && row_pairs[at].0 == j {
                        out.pairs.push((row_pairs[at].1, row_pairs[at].2));
                        at += 1;
                    }
                    out.pair_counts.push(out.pairs.len() - first);
                }
                out.lengths.push(touched.len());
            }
            out
        };
        let chunks: Vec<Rows> = if a.nrows < PARALLEL_ROWS {
            vec![rows(&mut vec![usize::MAX; b.ncols], 0..a.nrows)]
        } else {
            let chunk = PARALLEL_ROWS / 4;
            (0..a.nrows.div_ceil(chunk))
                .into_par_iter()
                .map_init(
                    || vec![usize::MAX; b.ncols],
                    |seen, c| rows(seen, c * chunk..((c + 1) * chunk).min(a.nrows)),
                )
                .collect()
        };
        let mut row_ptr = Vec::with_capacity(a.nrows + 1);
        row_ptr.push(0usize);
        let mut cols = Vec::new();
        let mut pair_ptr = vec![0usize];
        let mut pairs = Vec::new();
        for chunk in chunks {
            for len in chunk.lengths {
                row_ptr.push(row_ptr.last().expect("row 0") + len);
            }
            for count in chunk.pair_counts {
                pair_ptr.push(pair_ptr.last().expect("slot 0") + count);
            }
            cols.extend(chunk.cols);
            pairs.extend(chunk.pairs);
        }
        let nnz = cols.len();
        Self {
            product: CsrMatrix {
                nrows: a.nrows,
                ncols: b.ncols,
                row_ptr,
                cols,
                vals: vec![0.0; nnz],
            },
            pair_ptr,
            pairs,
            a_nnz: a.nnz(),
            b_nnz: b.nnz(),
        }
    }

    /// The product with zero values (its pattern).
    pub fn pattern(&self) -> &CsrMatrix {
        &self.product
    }

    /// `c = a b` for factors with the patterns this was built from; `c` must have the
    /// product's pattern (e.g. a clone of [`ProductPattern::pattern`]).
    pub fn refill(&self, a: &CsrMatrix, b: &CsrMatrix, c: &mut CsrMatrix) {
        assert!(
            a.nnz() == self.a_nnz && b.nnz() == self.b_nnz && c.nnz() == self.product.nnz(),
            "factors or product do not have the pattern of the symbolic product"
        );
        let (av, bv) = (&a.vals, &b.vals);
        let slot = |(s, c): (usize, &mut f64)| {
            let mut acc = 0.0;
            for &(sa, sb) in &self.pairs[self.pair_ptr[s]..self.pair_ptr[s + 1]] {
                acc += av[sa as usize] * bv[sb as usize];
            }
            *c = acc;
        };
        if c.nrows < PARALLEL_ROWS {
            c.vals.iter_mut().enumerate().for_each(slot);
        } else {
            c.vals.par_iter_mut().enumerate().for_each(slot);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{gather_into, zip_update, CsrMatrix, PARALLEL_ELEMENTS, PARALLEL_ROWS};

    /// A sparse `rows × cols` matrix with 1–6 entries per row at pseudo-random columns
    /// (a fixed linear congruential sequence) and values.
    fn scattered(rows: usize, cols: usize, seed: u64) -> CsrMatrix {
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            state >> 33
        };
        let mut triplets = Vec::new();
        for i in 0..rows {
            for _ in 0..1 + next() % 6 {
                let j = next() as usize % cols;
                triplets.push((i, j, (next() % 1000) as f64 / 37.0 - 13.0));
            }
        }
        CsrMatrix::from_triplets(rows, cols, triplets)
    }

    /// The symbolic product built in row chunks on 1, 2 and 3 threads (sizes below
    /// and past the parallel threshold) against the serial `matmul`: the same
    /// pattern, and the refilled values bit for bit (the same accumulation order).
    #[test]
    fn product_pattern_equals_matmul_on_any_thread_count() {
        for (rows, inner, cols) in [
            (37, 50, 41),
            (PARALLEL_ROWS - 1, 900, 700),
            (3 * PARALLEL_ROWS + 17, 5000, 6000),
        ] {
            let a = scattered(rows, inner, 11 + rows as u64);
            let b = scattered(inner, cols, 23 + cols as u64);
            let want = a.matmul(&b);
            for threads in [1, 2, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("pool");
                let (pattern, mut c) = pool.install(|| {
                    let pattern = a.product_pattern(&b);
                    let c = pattern.pattern().clone();
                    (pattern, c)
                });
                pattern.refill(&a, &b, &mut c);
                let case = format!("{rows}×{inner}·{inner}×{cols}, {threads} threads");
                assert_eq!(c.row_ptr, want.row_ptr, "{case}");
                assert_eq!(c.cols, want.cols, "{case}");
                let bits = |m: &CsrMatrix| m.vals.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&c), bits(&want), "{case}");
            }
        }
    }

    /// The parallel element-wise loops (two threads, lengths past the threshold)
    /// against the plain serial loops, bit for bit.
    #[test]
    fn parallel_element_loops_equal_the_serial_loops() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("pool");
        for n in [
            7,
            PARALLEL_ELEMENTS - 1,
            PARALLEL_ELEMENTS,
            3 * PARALLEL_ELEMENTS + 5,
        ] {
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let y0: Vec<f64> = (0..n).map(|i| (i as f64 * 1.13).cos()).collect();
            let index: Vec<usize> = (0..n).map(|i| (i * 7919) % n).collect();
            let (mut y, mut g) = (y0.clone(), vec![0.0; n]);
            pool.install(|| {
                zip_update(&mut y, &x, |y, x| *y = x - 0.3 * *y);
                gather_into(&mut g, &x, &index);
            });
            let want: Vec<u64> = y0
                .iter()
                .zip(&x)
                .map(|(y, x)| (x - 0.3 * y).to_bits())
                .collect();
            let got: Vec<u64> = y.iter().map(|v| v.to_bits()).collect();
            assert_eq!(got, want, "zip_update, n = {n}");
            assert!(
                g.iter()
                    .zip(&index)
                    .all(|(g, &i)| g.to_bits() == x[i].to_bits()),
                "gather_into, n = {n}"
            );
        }
    }
}

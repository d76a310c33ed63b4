//! The variable-density pressure operator `L p = ∇·(ρ⁻¹∇p) = D β G p` on the forest's
//! composite MAC grid, assembled as the symmetric positive semi-definite
//! `A = −V D β G` with `pᵀ A p = Σ_f W_f β_f (G p)_f²` (`W_f = A_f δ_f`), the same
//! form as the uniform [`super::poisson`] operator: `β_f = 1/ρ_f` with `ρ_f` the
//! mean of the density over the face control volume (the two half cells along the
//! normal, weighted by their lengths: the mass of the face's momentum and the
//! series resistance of the two half cells to the flux `β ∂p`). The constants are
//! the null space (walls, axis and periodic sides fix no pressure level).

use super::forest_mac::CompositeGrid;
use super::poisson::remove_mean;
use super::sparse::CsrMatrix;
use rayon::prelude::*;

/// The assembled composite pressure operator of one forest and density field.
#[derive(Clone, Debug)]
pub struct CompositePressure {
    /// `A = −V D β G`.
    pub matrix: CsrMatrix,
    /// `β_f = 1/ρ_f` at every velocity unknown.
    pub face_beta: Vec<f64>,
    /// Cell volumes.
    pub cell_volumes: Vec<f64>,
}

impl CompositePressure {
    /// Assemble `−V ∇·(ρ⁻¹∇p)` for the cell densities `rho`.
    pub fn new(grid: &CompositeGrid, rho: &[f64]) -> Self {
        assert_eq!(rho.len(), grid.cell_count());
        if let Some(k) = rho.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
            panic!(
                "density ρ = {} at cell {k} (centre {:?}) is not positive and finite",
                rho[k],
                grid.cell_centre(k)
            );
        }
        let face_beta: Vec<f64> = grid.face_mean(rho).iter().map(|r| 1.0 / r).collect();
        let mut triplets = Vec::with_capacity(4 * face_beta.len() + grid.cell_count());
        for (f, &beta) in grid.faces().iter().zip(&face_beta) {
            // W_f β_f (G p)² with (G p) = (p₊ − p₋)/δ: coefficient A_f β_f / δ.
            let w = f.area * beta / f.distance;
            let (m, p) = (f.minus, f.plus);
            triplets.extend([(m, m, w), (p, p, w), (m, p, -w), (p, m, -w)]);
        }
        let n = grid.cell_count();
        triplets.extend((0..n).map(|i| (i, i, 0.0)));
        Self {
            matrix: CsrMatrix::from_triplets(n, n, triplets),
            face_beta,
            cell_volumes: grid.cell_volumes(),
        }
    }

    /// The operator's pattern for `grid` (values those of the unit density).
    fn pattern(grid: &CompositeGrid) -> Self {
        Self::new(grid, &vec![1.0; grid.cell_count()])
    }

    /// Right-hand side `b = −V s` of `A p = b` for `∇·(ρ⁻¹∇p) = s`, projected onto
    /// `1^⊥` (the compatibility condition of the Neumann problem).
    pub fn rhs(&self, source: &[f64]) -> Vec<f64> {
        let mut b: Vec<f64> = source
            .iter()
            .zip(&self.cell_volumes)
            .map(|(s, v)| -v * s)
            .collect();
        remove_mean(&mut b);
        b
    }

    /// Shift `p` to zero volume mean.
    pub fn fix_mean(&self, p: &mut [f64]) {
        let vol: f64 = self.cell_volumes.iter().sum();
        let mean = p
            .iter()
            .zip(&self.cell_volumes)
            .map(|(p, v)| p * v)
            .sum::<f64>()
            / vol;
        p.iter_mut().for_each(|x| *x -= mean);
    }

    /// `L p = D β G p` from the composite divergence and gradient (the matrix-free
    /// twin of `−V⁻¹ A p`).
    pub fn apply_unassembled(&self, grid: &CompositeGrid, p: &[f64]) -> Vec<f64> {
        let flux: Vec<f64> = grid
            .gradient(p)
            .iter()
            .zip(&self.face_beta)
            .map(|(g, b)| g * b)
            .collect();
        grid.divergence(&flux)
    }
}

/// Rayon tasks of the refill take at least this many values.
const MIN_TASK: usize = 1024;

/// The pressure operator of one grid, its pattern built once and its values refilled
/// per density field: entry `A_ij = Σ_f ± A_f β_f/δ_f` over the faces between cells
/// `i` and `j` (all faces of `i` on the diagonal), summed in the order of
/// [`CompositePressure::new`] (the twin).
#[derive(Clone, Debug)]
pub struct PressureAssembly {
    operator: CompositePressure,
    /// `A_f` and `δ_f` of every face.
    faces: Vec<(f64, f64)>,
    /// `terms[term_ptr[s]..term_ptr[s + 1]]`: `(face, ±1)` of value slot `s`.
    term_ptr: Vec<usize>,
    terms: Vec<(u32, f64)>,
}

impl PressureAssembly {
    /// The symbolic operator of `grid`.
    pub fn new(grid: &CompositeGrid) -> Self {
        let operator = CompositePressure::pattern(grid);
        assert!(
            grid.velocity_len() <= u32::MAX as usize,
            "too many faces for 32-bit face indices"
        );
        let faces: Vec<_> = grid.faces().iter().map(|f| (f.area, f.distance)).collect();
        let mut triplets = Vec::with_capacity(4 * faces.len());
        for (k, f) in grid.faces().iter().enumerate() {
            let (k, m, p) = (k as u32, f.minus, f.plus);
            triplets.extend([
                (m, m, k, 1.0),
                (p, p, k, 1.0),
                (m, p, k, -1.0),
                (p, m, k, -1.0),
            ]);
        }
        // Stable: the faces of one entry keep the twin's summation order (its
        // trailing `+ 0.0` on the diagonal leaves a sum of positive terms unchanged).
        triplets.sort_by_key(|t| (t.0, t.1));
        let matrix = &operator.matrix;
        let mut term_ptr = Vec::with_capacity(matrix.nnz() + 1);
        let mut terms = Vec::with_capacity(triplets.len());
        let mut at = 0;
        for i in 0..matrix.nrows() {
            for (j, _) in matrix.row(i) {
                term_ptr.push(terms.len());
                while at < triplets.len() && (triplets[at].0, triplets[at].1) == (i, j) {
                    terms.push((triplets[at].2, triplets[at].3));
                    at += 1;
                }
            }
        }
        term_ptr.push(terms.len());
        assert_eq!(at, triplets.len(), "every face term in the pattern");
        Self {
            operator,
            faces,
            term_ptr,
            terms,
        }
    }

    /// The operator for the cell densities `rho` (as [`CompositePressure::new`]),
    /// refilling the values in place.
    pub fn refill(&mut self, grid: &CompositeGrid, rho: &[f64]) -> &CompositePressure {
        assert_eq!(rho.len(), grid.cell_count());
        assert_eq!(
            rho.len(),
            self.operator.cell_volumes.len(),
            "the grid of this assembly"
        );
        if let Some(k) = rho.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
            panic!(
                "density ρ = {} at cell {k} (centre {:?}) is not positive and finite",
                rho[k],
                grid.cell_centre(k)
            );
        }
        let faces = &self.faces;
        // β_f = 1/ρ_f with ρ_f the face mean.
        grid.face_mean_into(rho, &mut self.operator.face_beta);
        self.operator
            .face_beta
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .for_each(|b| *b = 1.0 / *b);
        let beta = &self.operator.face_beta;
        let (term_ptr, terms) = (&self.term_ptr, &self.terms);
        self.operator
            .matrix
            .values_mut()
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .enumerate()
            .for_each(|(s, v)| {
                let mut sum = 0.0;
                for &(f, sign) in &terms[term_ptr[s]..term_ptr[s + 1]] {
                    let f = f as usize;
                    // W_f β_f (G p)² with (G p) = (p₊ − p₋)/δ: coefficient A_f β_f / δ.
                    let (area, distance) = faces[f];
                    sum += sign * (area * beta[f] / distance);
                }
                *v = sum;
            });
        &self.operator
    }

    /// The operator of the last refill.
    pub fn operator(&self) -> &CompositePressure {
        &self.operator
    }
}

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

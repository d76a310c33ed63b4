//! The variable-density pressure operator `L p = ∇·(ρ⁻¹ ∇p) = D β G p` on the MAC grid,
//! assembled in its symmetric positive semi-definite form `A = −V L`:
//! `pᵀ A p = Σ_f W_f β_f (G p)_f²`, with `W_f = A_f h` the face control volume, in
//! Cartesian and axisymmetric metric alike.
//!
//! The face coefficient is `β_f = 1/ρ_f` with `ρ_f = (ρ₋ + ρ₊)/2`, the arithmetic
//! mean of the density (the harmonic mean of `ρ⁻¹`). Two reasons: the face velocity's
//! control volume straddles the two cells in halves, so its mass is the arithmetic
//! mean, and the projection `u = u* − Δt β G p` must use the same `ρ_f` as the
//! momentum equation on that face; and for the flux `β ∂p` across a density jump the
//! two half-cells are resistances `ρ h/2` in series, which add (the harmonic mean of
//! `β`), so the light phase does not leak pressure gradient into the heavy one.
//!
//! Walls and the axis carry zero normal flux (`n·∇p = 0`). With no periodic-free
//! Dirichlet condition the constants are the null space: the right-hand side is
//! projected onto `1^⊥` and the solution is fixed to zero volume mean.

use super::mac::MacGrid;
use super::sparse::CsrMatrix;

/// The assembled pressure operator of one grid and density field.
#[derive(Clone, Debug)]
pub struct PressureOperator {
    /// The grid.
    pub grid: MacGrid,
    /// `A = −V D β G`, symmetric positive semi-definite, constants in its null space.
    pub matrix: CsrMatrix,
    /// `β_f = 1/ρ_f` at every velocity unknown (stacked face order).
    pub face_beta: Vec<f64>,
    /// Cell volumes.
    pub cell_volumes: Vec<f64>,
}

impl PressureOperator {
    /// Assemble `−V ∇·(ρ⁻¹∇p)` for the cell densities `rho` (cell order).
    pub fn new(grid: &MacGrid, rho: &[f64]) -> Self {
        assert_eq!(rho.len(), grid.cell_count());
        assert!(
            rho.iter().all(|r| r.is_finite() && *r > 0.0),
            "density must be positive"
        );
        let face_beta: Vec<f64> = grid
            .face_mean_arithmetic(rho)
            .iter()
            .map(|r| 1.0 / r)
            .collect();
        let mut triplets = Vec::new();
        for (k, &beta) in face_beta.iter().enumerate() {
            let (c, f, t) = grid.velocity_location(k);
            let (m, p) = match grid.face_cells(c, f, t) {
                (Some(m), Some(p)) => (m, p),
                _ => unreachable!("velocity unknowns are interior or periodic faces"),
            };
            // W_f β_f (G p)² with (G p) = (p₊ − p₋)/h: coefficient A_f β_f / h.
            let w = grid.face_area(c, f, t) * beta / grid.h[c];
            triplets.extend([(m, m, w), (p, p, w), (m, p, -w), (p, m, -w)]);
        }
        let n = grid.cell_count();
        for i in 0..n {
            // Keep every diagonal stored (a 1-cell-wide grid would otherwise miss one).
            triplets.push((i, i, 0.0));
        }
        Self {
            grid: grid.clone(),
            matrix: CsrMatrix::from_triplets(n, n, triplets),
            face_beta,
            cell_volumes: grid.cell_volumes(),
        }
    }

    /// Whether the constants are in the null space (no side fixes the pressure level:
    /// always true for walls, the axis and periodic sides).
    pub fn has_constant_null_space(&self) -> bool {
        true
    }

    /// Right-hand side `b = −V s` of `A p = b` for `∇·(ρ⁻¹∇p) = s`, projected onto
    /// `1^⊥` (the compatibility condition `Σ V s = 0` of the Neumann problem).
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
        let mean: f64 = p
            .iter()
            .zip(&self.cell_volumes)
            .map(|(p, v)| p * v)
            .sum::<f64>()
            / vol;
        p.iter_mut().for_each(|x| *x -= mean);
    }

    /// `L p = ∇·(ρ⁻¹∇p)` evaluated directly from the MAC divergence and gradient (the
    /// matrix-free twin of `−V⁻¹ A p`).
    pub fn apply_unassembled(&self, p: &[f64]) -> Vec<f64> {
        let g = self.grid.gradient(p);
        let flux: Vec<f64> = g.iter().zip(&self.face_beta).map(|(g, b)| g * b).collect();
        self.grid.divergence(&flux)
    }
}

/// Subtract the arithmetic mean (projection onto `1^⊥` in the Euclidean product).
pub fn remove_mean(b: &mut [f64]) {
    let mean = b.iter().sum::<f64>() / b.len() as f64;
    b.iter_mut().for_each(|x| *x -= mean);
}

//! The implicit viscous operator `(ρ/Δt) u − ∇·[μ(∇u + ∇uᵀ)]` (with the axisymmetric
//! hoop term `+2μ u_r/r²`) on the forest's composite MAC grid, assembled, as on the
//! uniform grid ([`super::viscous`]), as the Hessian of the discrete dissipation
//! `Φ(u) = ½ Σ_c V_c 2μ_c [(∂_0 u_0)² + (∂_1 u_1)²]_c + ½ Σ_n V_n μ_n γ_n²
//!        + ½ Σ_f W_f 2μ_f (u_r/r)²_f` plus the mass `½ Σ_f W_f (ρ_f/Δt) u_f²`, so it is
//! symmetric positive definite by construction whatever interpolation the strains
//! use at coarse–fine interfaces; CG applies.
//!
//! - Normal strains at cell centres: `(u(high face) − u(low face))/h`, a coarse
//!   cell's face over fine cells taking the area-weighted mean of the fine unknowns
//!   (the storage convention of [`super::forest_mac`]).
//! - Shear strains `γ = ∂_1 u_0 + ∂_0 u_1` at cell corners, level by level: a corner
//!   of depth-`d` cells with only depth-`d` cells (or the outside) around it is the
//!   uniform grid's node (volume: a quarter of each depth-`d` cell around it,
//!   viscosity: their harmonic mean); a corner touching finer cells is left to the
//!   finer level. A fine corner on a straight coarse–fine interface of normal `n`
//!   couples the fine tangential velocity `u_t` of the fine face next to it to the
//!   coarse `u_t` at the coarse cell centre row, `∂_n u_t ≈ ±(u_coarse − u_fine)/(1.5 h)`,
//!   with `u_coarse` the coarse face through the corner, or for a corner halfway
//!   along a coarse face the two coarse faces on either side with half the weight
//!   each; its volume is `1.5 h × h` (the fine half cell plus the coarse half cell),
//!   its viscosity the series (harmonic) mean of the fine and the coarse cells, and
//!   `∂_t u_n` the difference of the two fine interface faces. These links give every
//!   tangential face the same total conductance on both sides, so a uniform shear
//!   stress has zero discrete divergence across a straight interface (two-layer
//!   Couette flow with the layers crossing the refinement is exact). Corners of the
//!   refined region (neither case) use the uniform stencil at their depth with the
//!   interpolated values of [`CompositeGrid::velocity_form`]: locally first order,
//!   at isolated points.
//! - Boundaries as on the uniform grid: no-slip walls by the odd mirror about the
//!   wall velocity (a wall corner keeps its in-domain quarters), free-slip walls and
//!   the axis carry no shear stress (their corners drop out).

use super::forest_mac::{CompositeGrid, Form, Slot};
use super::mac::FlowBoundary;
use super::sparse::CsrMatrix;
use crate::mesh::Geometry;
use std::collections::BTreeSet;

/// The assembled composite viscous operator.
#[derive(Clone, Debug)]
pub struct CompositeViscous {
    /// Symmetric positive definite matrix, rows weighted by the face volumes.
    pub matrix: CsrMatrix,
    /// The moving-wall contribution to the right-hand side.
    pub boundary_rhs: Vec<f64>,
    /// Face control volumes `W_f`.
    pub face_volumes: Vec<f64>,
    /// `ρ_f/Δt` at every velocity unknown (zeros for the steady operator).
    pub face_mass: Vec<f64>,
}

fn harmonic(values: &[f64]) -> f64 {
    values.len() as f64 / values.iter().map(|m| 1.0 / m).sum::<f64>()
}

impl CompositeViscous {
    /// Assemble for the cell viscosities `mu` and, if given, the cell densities and the
    /// time step of the mass term `ρ/Δt` (`None`: the steady operator).
    pub fn new(grid: &CompositeGrid, mu: &[f64], mass: Option<(&[f64], f64)>) -> Self {
        assert_eq!(mu.len(), grid.cell_count());
        assert!(
            mu.iter().all(|m| m.is_finite() && *m > 0.0),
            "viscosity must be positive"
        );
        let nu = grid.velocity_len();
        let face_volumes = grid.face_volumes();
        let face_mass = match mass {
            Some((rho, dt)) => grid.face_mean(rho).iter().map(|r| r / dt).collect(),
            None => vec![0.0; nu],
        };
        let mut triplets: Vec<(usize, usize, f64)> = Vec::new();
        let mut boundary_rhs = vec![0.0; nu];
        let mut add = |w: f64, form: &Form| {
            for &(a, va) in &form.terms {
                for &(b, vb) in &form.terms {
                    triplets.push((a, b, w * va * vb));
                }
                boundary_rhs[a] -= w * form.constant * va;
            }
        };
        let axisym = grid.geometry == Geometry::Axisymmetric;
        // Normal strains at cell centres, weight 2μ V.
        for (k, cell) in grid.cells().iter().enumerate() {
            let (d, g) = (cell.depth, cell.index);
            let h = grid.cell_size(d);
            let w = 2.0 * mu[k] * grid.cell_volume(k);
            for c in 0..2 {
                let mut up = g;
                up[c] += 1;
                let e = Form::combine(&[
                    (1.0 / h[c], grid.velocity_form(c, d, up)),
                    (-1.0 / h[c], grid.velocity_form(c, d, g)),
                ]);
                add(w, &e);
            }
        }
        // Shear strains at the corners of every depth.
        let mut nodes = BTreeSet::new();
        for cell in grid.cells() {
            let n = grid.cells_per_axis(cell.depth);
            for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let mut k = [cell.index[0] + di, cell.index[1] + dj];
                for a in 0..2 {
                    if grid.periodic(a) {
                        k[a] = k[a].rem_euclid(n[a]);
                    }
                }
                nodes.insert((cell.depth, k));
            }
        }
        for &(d, k) in &nodes {
            let n = grid.cells_per_axis(d);
            let h = grid.cell_size(d);
            let on_slip_boundary = (0..2).any(|a| {
                !grid.periodic(a)
                    && (k[a] == 0 || k[a] == n[a])
                    && matches!(
                        grid.boundaries[a][usize::from(k[a] == n[a])],
                        FlowBoundary::FreeSlip | FlowBoundary::SymmetryAxis
                    )
            });
            if on_slip_boundary {
                continue;
            }
            // slots[q0][q1]: the depth-d cell slot k − 1 + q.
            let slots: [[Slot; 2]; 2] =
                [0, 1].map(|q0| [0, 1].map(|q1| grid.slot(d, [k[0] - 1 + q0, k[1] - 1 + q1])));
            let flat: Vec<Slot> = slots.iter().flatten().copied().collect();
            if flat.contains(&Slot::Finer) {
                continue;
            }
            let same: Vec<f64> = flat
                .iter()
                .filter_map(|s| match s {
                    Slot::Same(id) => Some(mu[*id]),
                    Slot::Outside | Slot::Coarser(_) | Slot::Finer => None,
                })
                .collect();
            if same.is_empty() {
                continue;
            }
            let radius = if axisym {
                grid.lo[0] + k[0] as f64 * h[0]
            } else {
                1.0
            };
            let vf = |a: usize, pos: [i64; 2]| grid.velocity_form(a, d, pos);
            // ∂_t u_n at the corner for n the normal of a possible interface.
            let tangential_difference = |nrm: usize| {
                let t = 1 - nrm;
                let mut minus = k;
                minus[t] -= 1;
                Form::combine(&[(1.0 / h[t], vf(nrm, k)), (-1.0 / h[t], vf(nrm, minus))])
            };
            let interface = (0..2).find_map(|nrm| {
                (0..2).find_map(|sigma: usize| {
                    let at = |qn: usize, qt: usize| {
                        if nrm == 0 {
                            slots[qn][qt]
                        } else {
                            slots[qt][qn]
                        }
                    };
                    let coarse_side = [at(sigma, 0), at(sigma, 1)];
                    let fine_side = [at(1 - sigma, 0), at(1 - sigma, 1)];
                    let coarse_ok = coarse_side
                        .iter()
                        .all(|s| matches!(s, Slot::Coarser(_) | Slot::Outside))
                        && coarse_side.iter().any(|s| matches!(s, Slot::Coarser(_)));
                    let fine_ok = fine_side
                        .iter()
                        .all(|s| matches!(s, Slot::Same(_) | Slot::Outside));
                    (coarse_ok && fine_ok).then_some((nrm, sigma, coarse_side))
                })
            });
            match interface {
                Some((nrm, sigma, coarse_side)) => {
                    let t = 1 - nrm;
                    let mut fine_pos = k;
                    fine_pos[nrm] = k[nrm] - 1 + (1 - sigma) as i64;
                    let fine = vf(t, fine_pos);
                    let coarse_row = (k[nrm] - 1 + sigma as i64) >> 1;
                    let links: Vec<(f64, i64)> = if k[t] & 1 == 0 {
                        vec![(1.0, k[t] >> 1)]
                    } else {
                        vec![(0.5, k[t] >> 1), (0.5, (k[t] >> 1) + 1)]
                    };
                    let sign = if sigma == 1 { 1.0 } else { -1.0 };
                    let dn = 1.5 * h[nrm];
                    let mut coarse_mu: Vec<f64> = Vec::new();
                    let mut seen = Vec::new();
                    for s in coarse_side {
                        if let Slot::Coarser(id) = s {
                            if !seen.contains(&id) {
                                seen.push(id);
                                coarse_mu.push(mu[id]);
                            }
                        }
                    }
                    let mu_link = 1.5 / (0.5 / harmonic(&same) + 1.0 / harmonic(&coarse_mu));
                    let volume = same.len() as f64 / 2.0 * h[t] * dn * radius;
                    let dtun = tangential_difference(nrm);
                    for (wl, kt) in links {
                        let mut cpos = [0; 2];
                        cpos[t] = kt;
                        cpos[nrm] = coarse_row;
                        let coarse = grid.velocity_form(t, d - 1, cpos);
                        let gamma = Form::combine(&[
                            (sign / dn, coarse),
                            (-sign / dn, fine.clone()),
                            (1.0, dtun.clone()),
                        ]);
                        if !gamma.terms.is_empty() {
                            add(wl * volume * mu_link, &gamma);
                        }
                    }
                }
                None => {
                    let volume = same.len() as f64 / 4.0 * h[0] * h[1] * radius;
                    let gamma = Form::combine(&[
                        (1.0 / h[1], vf(0, k)),
                        (-1.0 / h[1], vf(0, [k[0], k[1] - 1])),
                        (1.0, tangential_difference(1)),
                    ]);
                    if !gamma.terms.is_empty() {
                        add(volume * harmonic(&same), &gamma);
                    }
                }
            }
        }
        // Hoop strain u_r/r on r-faces and the mass term, both diagonal.
        let mu_face = grid.face_mean(mu);
        for (k, f) in grid.faces().iter().enumerate() {
            let mut dg = face_volumes[k] * face_mass[k];
            if f.axis == 0 && axisym {
                let r = f.centre[0];
                dg += face_volumes[k] * 2.0 * mu_face[k] / (r * r);
            }
            triplets.push((k, k, dg));
        }
        Self {
            matrix: CsrMatrix::from_triplets(nu, nu, triplets),
            boundary_rhs,
            face_volumes,
            face_mass,
        }
    }

    /// Right-hand side for the face source `s` (per unit volume): `W ⊙ s` plus the
    /// moving-wall terms.
    pub fn rhs(&self, source: &[f64]) -> Vec<f64> {
        source
            .iter()
            .zip(&self.face_volumes)
            .zip(&self.boundary_rhs)
            .map(|((s, w), b)| s * w + b)
            .collect()
    }
}

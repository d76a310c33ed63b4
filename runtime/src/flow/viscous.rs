//! The implicit viscous operator `(ρ/Δt) u − ∇·[μ(∇u + ∇uᵀ)]` on the MAC grid,
//! coupled in its two components and with the axisymmetric hoop term `+2μ u_r/r²`.
//!
//! It is assembled as the Hessian of the discrete dissipation
//! `Φ(u) = ½ Σ_c V_c 2μ_c [(∂_r u_r)² + (∂_z u_z)²]_c + ½ Σ_n V_n μ_n (∂_z u_r + ∂_r u_z)²_n
//!        + ½ Σ_f W_f 2μ_f (u_r/r)²_f`
//! (normal strains at cell centres, the shear strain at cell corners, the hoop strain
//! `e_θθ = u_r/r` on the r-faces), plus the mass `½ Σ_f W_f (ρ_f/Δt) u_f²`. This is the
//! discrete form of `∫ 2μ e(u):e(u) dV`, so the matrix is symmetric positive
//! definite by construction: row `f` is the momentum equation multiplied by the face
//! control volume `W_f = A_f h` (the right weighting; without it the axisymmetric rows
//! are not symmetric), and its first variation reproduces, divided by `W_f`,
//! `(1/r)∂_r(2μ r ∂_r u_r) + ∂_z(μ(∂_z u_r + ∂_r u_z)) − 2μu_r/r²` and its z twin.
//!
//! Viscosities: the normal stresses use the cell value; the shear stress at a corner
//! uses the harmonic mean of the (up to four) cells around it. Across a layer the
//! shear stress is continuous and the strain jumps, so the cells act as resistances in
//! series: for an interface on a cell face the harmonic mean makes the two-layer shear
//! flow exact, while an arithmetic mean would let the 1e5-times stiffer phase dictate
//! the corner and slow the fluid next to it. The hoop term uses the arithmetic mean of
//! the two cells of the r-face (it is a normal stress, like the cell terms).
//!
//! Boundaries: a no-slip wall's corner sits on the wall with half (a quarter in a
//! corner) of its control volume, and its shear strain uses the odd mirror about the
//! wall velocity, `(u₀ − (2U − u₀))/h`; free-slip walls and the axis carry zero shear
//! stress (the corner drops out, weight `r = 0` on the axis in any case).

use super::mac::{FlowBoundary, MacGrid};
use super::sparse::CsrMatrix;
use crate::mesh::geometry::Geometry;

/// A linear form `Σ coef u_idx + constant` of the velocity unknowns.
#[derive(Clone, Debug, Default)]
struct Form {
    terms: Vec<(usize, f64)>,
    constant: f64,
}

/// The assembled viscous operator of one grid, viscosity, density and time step.
#[derive(Clone, Debug)]
pub struct ViscousOperator {
    /// The grid.
    pub grid: MacGrid,
    /// Symmetric positive definite matrix, rows weighted by the face volumes.
    pub matrix: CsrMatrix,
    /// The moving-wall contribution to the right-hand side.
    pub boundary_rhs: Vec<f64>,
    /// Face control volumes `W_f` (stacked velocity order).
    pub face_volumes: Vec<f64>,
    /// `ρ_f/Δt` at every velocity unknown (zeros for the steady operator).
    pub face_mass: Vec<f64>,
}

/// Harmonic mean `n / Σ μ⁻¹` of the cells around every corner node, indexed
/// `[J * nodes_0 + I]` with the node range `0..n` on periodic axes and `0..=n`
/// otherwise.
pub fn node_viscosity_harmonic(grid: &MacGrid, mu: &[f64]) -> Vec<f64> {
    let nodes = node_counts(grid);
    let mut out = Vec::with_capacity(nodes[0] * nodes[1]);
    for jn in 0..nodes[1] {
        for i_n in 0..nodes[0] {
            let mut inv = 0.0;
            let mut count = 0.0;
            for dj in [-1i64, 0] {
                for di in [-1i64, 0] {
                    if let (Some(i), Some(j)) = (
                        wrap_cell(grid, 0, i_n as i64 + di),
                        wrap_cell(grid, 1, jn as i64 + dj),
                    ) {
                        inv += 1.0 / mu[grid.cell(i, j)];
                        count += 1.0;
                    }
                }
            }
            out.push(count / inv);
        }
    }
    out
}

fn node_counts(grid: &MacGrid) -> [usize; 2] {
    [0, 1].map(|a| {
        if grid.periodic(a) {
            grid.n[a]
        } else {
            grid.n[a] + 1
        }
    })
}

fn wrap_cell(grid: &MacGrid, axis: usize, k: i64) -> Option<usize> {
    let n = grid.n[axis] as i64;
    if grid.periodic(axis) {
        Some(k.rem_euclid(n) as usize)
    } else if (0..n).contains(&k) {
        Some(k as usize)
    } else {
        None
    }
}

/// Value of component `c` at face coordinate `f` and cell coordinate `t` along the
/// other axis, `t` possibly one outside the grid (mirror about the wall).
fn tangential_value(grid: &MacGrid, c: usize, f: i64, t: i64) -> Form {
    let o = 1 - c;
    let n = grid.n[o] as i64;
    let unknown = |t: usize| grid.velocity_index(c, f, t);
    if let Some(tt) = wrap_cell(grid, o, t) {
        return Form {
            terms: unknown(tt).map(|k| vec![(k, 1.0)]).unwrap_or_default(),
            constant: 0.0,
        };
    }
    let (side, mirror) = if t < 0 {
        (0, 0usize)
    } else {
        (1, (n - 1) as usize)
    };
    let inner = unknown(mirror);
    match grid.boundaries[o][side] {
        FlowBoundary::NoSlip => Form {
            terms: inner.map(|k| vec![(k, -1.0)]).unwrap_or_default(),
            // The normal velocity of a wall face is zero whatever the wall moves.
            constant: if grid.face_unknown(c, f).is_some() {
                2.0 * grid.wall_velocity[o][side]
            } else {
                0.0
            },
        },
        FlowBoundary::FreeSlip | FlowBoundary::SymmetryAxis => Form {
            terms: inner.map(|k| vec![(k, 1.0)]).unwrap_or_default(),
            constant: 0.0,
        },
        FlowBoundary::Periodic => unreachable!("periodic axes wrap"),
    }
}

fn difference(plus: Form, minus: Form, h: f64) -> Form {
    let mut terms: Vec<(usize, f64)> = plus.terms.iter().map(|&(k, v)| (k, v / h)).collect();
    terms.extend(minus.terms.iter().map(|&(k, v)| (k, -v / h)));
    Form {
        terms,
        constant: (plus.constant - minus.constant) / h,
    }
}

impl ViscousOperator {
    /// Assemble for the cell viscosities `mu` and, if given, the cell densities and the
    /// time step of the mass term `ρ/Δt` (`None`: the steady operator).
    pub fn new(grid: &MacGrid, mu: &[f64], mass: Option<(&[f64], f64)>) -> Self {
        assert_eq!(mu.len(), grid.cell_count());
        assert!(
            mu.iter().all(|m| m.is_finite() && *m > 0.0),
            "viscosity must be positive"
        );
        let nu = grid.velocity_len();
        let face_volumes = grid.face_volumes();
        let face_mass = match mass {
            Some((rho, dt)) => grid
                .face_mean_arithmetic(rho)
                .iter()
                .map(|r| r / dt)
                .collect(),
            None => vec![0.0; nu],
        };
        let mut triplets: Vec<(usize, usize, f64)> = Vec::new();
        let mut boundary_rhs = vec![0.0; nu];
        let mut add = |w: f64, form: &Form, triplets: &mut Vec<(usize, usize, f64)>| {
            for &(a, va) in &form.terms {
                for &(b, vb) in &form.terms {
                    triplets.push((a, b, w * va * vb));
                }
                boundary_rhs[a] -= w * form.constant * va;
            }
        };
        // Normal strains e_cc = (u_c(f+1) − u_c(f))/h_c at cell centres, weight 2μ V.
        for j in 0..grid.n[1] {
            for i in 0..grid.n[0] {
                let w = 2.0 * mu[grid.cell(i, j)] * grid.cell_volume(i, j);
                for c in 0..2 {
                    let (f, t) = if c == 0 { (i as i64, j) } else { (j as i64, i) };
                    let unit = |f: i64| Form {
                        terms: grid
                            .velocity_index(c, f, t)
                            .map(|k| vec![(k, 1.0)])
                            .unwrap_or_default(),
                        constant: 0.0,
                    };
                    let e = difference(unit(f + 1), unit(f), grid.h[c]);
                    add(w, &e, &mut triplets);
                }
            }
        }
        // Shear strain γ = ∂_1 u_0 + ∂_0 u_1 at corner nodes, weight μ_n V_n.
        let nodes = node_counts(grid);
        let mu_node = node_viscosity_harmonic(grid, mu);
        for jn in 0..nodes[1] {
            for i_n in 0..nodes[0] {
                let mut vol = grid.h[0] * grid.h[1];
                if grid.geometry == Geometry::Axisymmetric {
                    vol *= grid.lo[0] + i_n as f64 * grid.h[0];
                }
                for (a, k) in [(0usize, i_n), (1usize, jn)] {
                    if !grid.periodic(a) && (k == 0 || k == grid.n[a]) {
                        let side = if k == 0 { 0 } else { 1 };
                        match grid.boundaries[a][side] {
                            FlowBoundary::NoSlip => vol *= 0.5,
                            FlowBoundary::FreeSlip | FlowBoundary::SymmetryAxis => vol = 0.0,
                            FlowBoundary::Periodic => unreachable!("periodic axes wrap"),
                        }
                    }
                }
                if vol == 0.0 {
                    continue;
                }
                let (ii, jj) = (i_n as i64, jn as i64);
                let du0 = difference(
                    tangential_value(grid, 0, ii, jj),
                    tangential_value(grid, 0, ii, jj - 1),
                    grid.h[1],
                );
                let du1 = difference(
                    tangential_value(grid, 1, jj, ii),
                    tangential_value(grid, 1, jj, ii - 1),
                    grid.h[0],
                );
                let mut gamma = du0;
                gamma.terms.extend(du1.terms);
                gamma.constant += du1.constant;
                if gamma.terms.is_empty() {
                    continue;
                }
                add(mu_node[jn * nodes[0] + i_n] * vol, &gamma, &mut triplets);
            }
        }
        // Hoop strain u_r/r on r-faces and the mass term, both diagonal.
        let mu_face = grid.face_mean_arithmetic(mu);
        for k in 0..nu {
            let (c, f, t) = grid.velocity_location(k);
            let mut d = face_volumes[k] * face_mass[k];
            if c == 0 && grid.geometry == Geometry::Axisymmetric {
                let r = grid.face_centre(c, f, t)[0];
                d += face_volumes[k] * 2.0 * mu_face[k] / (r * r);
            }
            triplets.push((k, k, d));
        }
        Self {
            grid: grid.clone(),
            matrix: CsrMatrix::from_triplets(nu, nu, triplets),
            boundary_rhs,
            face_volumes,
            face_mass,
        }
    }

    /// Right-hand side for the face source `s` (per unit volume, e.g.
    /// `ρ u^n/Δt + f`): `W ⊙ s` plus the moving-wall terms.
    pub fn rhs(&self, source: &[f64]) -> Vec<f64> {
        source
            .iter()
            .zip(&self.face_volumes)
            .zip(&self.boundary_rhs)
            .map(|((s, w), b)| s * w + b)
            .collect()
    }
}

//! The implicit viscous operator `(ρ/Δt) u − ∇·[μ(∇u + ∇uᵀ)]` (with the axisymmetric
//! hoop term `+2μ u_r/r²`) on the forest's composite MAC grid, assembled, as on the
//! uniform grid ([`super::viscous`]), as the Hessian of the discrete dissipation
//! `Φ(u) = ½ Σ_c V_c 2μ_c [(∂_0 u_0)² + (∂_1 u_1)²]_c + ½ Σ_l (1 − c_l/2) w_l μ_l γ_l²
//!        + ½ Σ_f W_f 2μ_f (u_r/r)²_f` plus the mass `½ Σ_f W_f (ρ_f/Δt) u_f²`, so it is
//! symmetric positive definite by construction whatever interpolation the strains
//! use at coarse–fine interfaces; CG applies.
//!
//! - Normal strains at cell centres: `(u(high face) − u(low face))/h`, a coarse
//!   cell's face over fine cells taking the area-weighted mean of the fine unknowns
//!   (the storage convention of [`super::forest_mac`]).
//! - Shear strains `γ = ∂_1 u_0 + ∂_0 u_1` on *links*. Every velocity unknown `u_a`
//!   owns its face control volume (along `a` from one cell centre to the other,
//!   across `a` the face's extent; faces on walls and the axis, zero, own the half
//!   cell next to them); these tile the domain per component, across coarse–fine
//!   interfaces too. Two volumes of `u_a` stacked along `o = 1 − a` whose facing
//!   edges overlap form a link: the strain `∂_o u_a = (u_Q − u_P)/δ` between their
//!   centres, on the rectangle of the overlap along `a` by `δ` along `o`, with the
//!   series (length-weighted harmonic) mean of the viscosities of the cells it
//!   crosses; a no-slip wall gives a link to the odd mirror of the volume next to it.
//!   Each face volume's edge is covered exactly once by links, so the links of one
//!   family telescope: `Σ_links w ∂_o u_a` depends on the wall values only, and a
//!   uniform shear stress has zero discrete divergence on any composite grid. A
//!   link of the `u_0` family completes its `γ` with the `∂_0 u_1` of the `u_1`
//!   links averaged over its rectangle (weights: overlap areas), and vice versa;
//!   each family enters with weight `1 − c/2`, `c` the fraction of its rectangle
//!   that the other family covers (1 inside the domain). On a uniform grid both
//!   families' rectangles are the corner nodes' dual cells and this is exactly the
//!   uniform operator (tested entry by entry); across a coarse–fine interface it
//!   keeps the stress balance of a straight or cornered interface (two-layer Couette
//!   flow whose layers cross the refinement is exact to round-off) at the price of
//!   a wider coupling there.
//! - Boundaries as on the uniform grid: no-slip walls by the odd mirror about the
//!   wall velocity, free-slip walls and the axis carry no shear stress (no link).

use super::forest_mac::{CompositeGrid, Form};
use super::mac::FlowBoundary;
use super::sparse::CsrMatrix;
use crate::mesh::Geometry;
use rayon::prelude::*;
use std::collections::HashMap;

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

impl CompositeViscous {
    /// Assemble for the cell viscosities `mu` and, if given, the cell densities and the
    /// time step of the mass term `ρ/Δt` (`None`: the steady operator).
    pub fn new(grid: &CompositeGrid, mu: &[f64], mass: Option<(&[f64], f64)>) -> Self {
        check_coefficients(grid, mu, mass);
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
        for (k, m) in mu.iter().enumerate() {
            let w = 2.0 * m * grid.cell_volume(k);
            for c in 0..2 {
                add(w, &normal_strain(grid, k, c));
            }
        }
        // Shear strains on the links of both families.
        for term in shear_terms(grid, mu) {
            add(term.weight * term.mu, &term.gamma);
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

/// The normal strain `∂_c u_c = (u(high face) − u(low face))/h_c` of cell `k` as a
/// form of the velocity unknowns.
fn normal_strain(grid: &CompositeGrid, k: usize, c: usize) -> Form {
    let cell = &grid.cells()[k];
    let (d, g) = (cell.depth, cell.index);
    let h = grid.cell_size(d);
    let mut up = g;
    up[c] += 1;
    Form::combine(&[
        (1.0 / h[c], grid.velocity_form(c, d, up)),
        (-1.0 / h[c], grid.velocity_form(c, d, g)),
    ])
}

/// Panics unless `mu` (and `ρ`, `Δt` of the mass term) are positive and finite and
/// sized for `grid`.
fn check_coefficients(grid: &CompositeGrid, mu: &[f64], mass: Option<(&[f64], f64)>) {
    assert_eq!(mu.len(), grid.cell_count());
    for (name, field) in [("viscosity μ", Some(mu)), ("density ρ", mass.map(|m| m.0))] {
        let Some(field) = field else { continue };
        if let Some(k) = field.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            panic!(
                "{name} = {} at cell {k} (centre {:?}) is not positive and finite",
                field[k],
                grid.cell_centre(k)
            );
        }
    }
    if let Some((rho, dt)) = mass {
        assert_eq!(rho.len(), grid.cell_count());
        assert!(
            dt.is_finite() && dt > 0.0,
            "time step Δt = {dt} is not positive and finite"
        );
    }
}

/// Rayon tasks of the refills take at least this many values.
const MIN_TASK: usize = 1024;

/// Index of the weight of a quadratic term in [`ViscousAssembly`].
type TermIndex = u32;

/// The geometry of a face that its diagonal entry (mass, hoop strain) needs.
#[derive(Clone, Copy, Debug)]
struct FaceCoefficients {
    volume: f64,
    /// The face radius of an axisymmetric r-face (the hoop strain `u_r/r`).
    hoop_radius: Option<f64>,
}

/// The composite viscous operator of one grid, split into a symbolic part built once
/// (the CSR pattern and, for every stored entry, the quadratic terms it sums) and a
/// numeric refill per coefficient field ([`ViscousAssembly::refill`]).
///
/// The matrix is `Σ_t w_t (∇_u s_t)(∇_u s_t)ᵀ + diag(W (ρ_f/Δt + 2μ_f/r²))` over the
/// strains `s_t` of the dissipation; each weight `w_t` is one coefficient times the
/// viscosity of its term: `2 V_c μ_c` for the normal strains of cell `c`, `w_l μ_l`
/// for a shear link with `μ_l` the series mean of [`LinkMean`]. An entry is therefore
/// `Σ w_t a_t b_t` over its (term, coefficient pair) list, summed in the order
/// [`CompositeViscous::new`] (the twin) adds them, so a refill reproduces it.
#[derive(Clone, Debug)]
pub struct ViscousAssembly {
    operator: CompositeViscous,
    /// Volume of every cell (the normal-strain weights `2 V_c μ_c`, indices `0..n_c`).
    cell_volumes: Vec<f64>,
    /// Weight coefficient and viscosity mean of every shear term (indices after the
    /// cells).
    shear: Vec<(f64, LinkMean)>,
    /// Every face (diagonal weights, indices after the shear terms).
    faces: Vec<FaceCoefficients>,
    /// `w_t` of every term for the current coefficients.
    weights: Vec<f64>,
    /// The face means of `μ` of the last refill (the hoop strain's `μ_f`).
    face_mu: Vec<f64>,
    /// `entries[entry_ptr[s]..entry_ptr[s + 1]]`: `(term, a, b)` of value slot `s`.
    entry_ptr: Vec<usize>,
    entries: Vec<(TermIndex, f64, f64)>,
    /// `rhs_terms[rhs_ptr[i]..rhs_ptr[i + 1]]`: `(term, constant, a)` of the
    /// moving-wall right-hand side of row `i`, `−Σ w_t c_t a`.
    rhs_ptr: Vec<usize>,
    rhs_terms: Vec<(TermIndex, f64, f64)>,
}

impl ViscousAssembly {
    /// The symbolic operator of `grid` (the numbers of the unit viscosity, steady).
    pub fn new(grid: &CompositeGrid) -> Self {
        let nc = grid.cell_count();
        let nu = grid.velocity_len();
        let unit = vec![1.0; nc];
        let shear = shear_terms(grid, &unit);
        assert!(
            nc + shear.len() + nu <= TermIndex::MAX as usize,
            "too many terms for 32-bit term indices"
        );
        // (row, column, term, a, b) in the order of CompositeViscous::new.
        let mut triplets: Vec<(usize, usize, TermIndex, f64, f64)> = Vec::new();
        let mut rhs: Vec<(usize, TermIndex, f64, f64)> = Vec::new();
        let mut add = |t: usize, form: &Form| {
            for &(a, va) in &form.terms {
                for &(b, vb) in &form.terms {
                    triplets.push((a, b, t as TermIndex, va, vb));
                }
                // A zero constant subtracts a zero from the twin's right-hand side.
                if form.constant != 0.0 {
                    rhs.push((a, t as TermIndex, form.constant, va));
                }
            }
        };
        let cell_volumes = (0..nc).map(|k| grid.cell_volume(k)).collect();
        let strains: Vec<[Form; 2]> = (0..nc)
            .into_par_iter()
            .map(|k| [0, 1].map(|c| normal_strain(grid, k, c)))
            .collect();
        for (k, pair) in strains.iter().enumerate() {
            for form in pair {
                add(k, form);
            }
        }
        for (i, term) in shear.iter().enumerate() {
            add(nc + i, &term.gamma);
        }
        let axisym = grid.geometry == Geometry::Axisymmetric;
        let face_volumes = grid.face_volumes();
        let mut faces = Vec::with_capacity(nu);
        for (k, f) in grid.faces().iter().enumerate() {
            triplets.push((k, k, (nc + shear.len() + k) as TermIndex, 1.0, 1.0));
            faces.push(FaceCoefficients {
                volume: face_volumes[k],
                hoop_radius: (f.axis == 0 && axisym).then_some(f.centre[0]),
            });
        }
        // Stable: the terms of one entry keep the twin's summation order.
        triplets.par_sort_by_key(|t| (t.0, t.1));
        rhs.par_sort_by_key(|t| t.0);
        let mut row_triplets = Vec::with_capacity(nu);
        let mut entry_ptr = vec![0];
        let mut entries = Vec::with_capacity(triplets.len());
        let mut last = None;
        for &(i, j, t, a, b) in &triplets {
            if last != Some((i, j)) {
                if last.is_some() {
                    entry_ptr.push(entries.len());
                }
                row_triplets.push((i, j, 0.0));
                last = Some((i, j));
            }
            entries.push((t, a, b));
        }
        entry_ptr.push(entries.len());
        let mut rhs_ptr = vec![0usize; nu + 1];
        for &(i, ..) in &rhs {
            rhs_ptr[i + 1] += 1;
        }
        for i in 0..nu {
            rhs_ptr[i + 1] += rhs_ptr[i];
        }
        let rhs_terms = rhs.iter().map(|&(_, t, c, a)| (t, c, a)).collect();
        let weights = vec![0.0; nc + shear.len() + nu];
        let mut assembly = Self {
            operator: CompositeViscous {
                matrix: CsrMatrix::from_triplets(nu, nu, row_triplets),
                boundary_rhs: vec![0.0; nu],
                face_volumes,
                face_mass: vec![0.0; nu],
            },
            cell_volumes,
            shear: shear.iter().map(|t| (t.weight, t.mean)).collect(),
            faces,
            weights,
            face_mu: vec![0.0; nu],
            entry_ptr,
            entries,
            rhs_ptr,
            rhs_terms,
        };
        assert_eq!(
            assembly.entry_ptr.len(),
            assembly.operator.matrix.nnz() + 1,
            "one entry list per stored value"
        );
        assembly.refill(grid, &unit, None);
        assembly
    }

    /// The operator for the cell viscosities `mu` and, if given, the cell densities
    /// and time step of the mass term (as [`CompositeViscous::new`]), refilling the
    /// values in place.
    pub fn refill(
        &mut self,
        grid: &CompositeGrid,
        mu: &[f64],
        mass: Option<(&[f64], f64)>,
    ) -> &CompositeViscous {
        check_coefficients(grid, mu, mass);
        assert_eq!(
            mu.len(),
            self.cell_volumes.len(),
            "the grid of this assembly"
        );
        let faces = &self.faces;
        let op = &mut self.operator;
        match mass {
            Some((rho, dt)) => {
                grid.face_mean_into(rho, &mut op.face_mass);
                op.face_mass
                    .par_iter_mut()
                    .with_min_len(MIN_TASK)
                    .for_each(|m| *m /= dt);
            }
            None => op.face_mass.iter_mut().for_each(|m| *m = 0.0),
        }
        if grid.geometry == Geometry::Axisymmetric {
            grid.face_mean_into(mu, &mut self.face_mu);
        }
        let face_mu = &self.face_mu;
        let nc = self.cell_volumes.len();
        let (normal, rest) = self.weights.split_at_mut(nc);
        let (shear, diagonal) = rest.split_at_mut(self.shear.len());
        normal
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .zip(self.cell_volumes.par_iter())
            .enumerate()
            .for_each(|(k, (w, v))| *w = 2.0 * mu[k] * v);
        shear
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .zip(self.shear.par_iter())
            .for_each(|(w, (weight, mean))| *w = weight * mean.eval(mu));
        let face_mass = &op.face_mass;
        diagonal
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .zip(faces.par_iter())
            .enumerate()
            .for_each(|(k, (w, f))| {
                let mut dg = f.volume * face_mass[k];
                if let Some(r) = f.hoop_radius {
                    dg += f.volume * 2.0 * face_mu[k] / (r * r);
                }
                *w = dg;
            });
        let weights = &self.weights;
        let (entry_ptr, entries) = (&self.entry_ptr, &self.entries);
        op.matrix
            .values_mut()
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .enumerate()
            .for_each(|(s, v)| {
                let mut sum = 0.0;
                for &(t, a, b) in &entries[entry_ptr[s]..entry_ptr[s + 1]] {
                    sum += weights[t as usize] * a * b;
                }
                *v = sum;
            });
        let (rhs_ptr, rhs_terms) = (&self.rhs_ptr, &self.rhs_terms);
        op.boundary_rhs
            .par_iter_mut()
            .with_min_len(MIN_TASK)
            .enumerate()
            .for_each(|(i, r)| {
                let mut sum = 0.0;
                for &(t, c, a) in &rhs_terms[rhs_ptr[i]..rhs_ptr[i + 1]] {
                    sum -= weights[t as usize] * c * a;
                }
                *r = sum;
            });
        &self.operator
    }

    /// The operator of the last refill.
    pub fn operator(&self) -> &CompositeViscous {
        &self.operator
    }
}

/// A face control volume of the velocity component `a` in half-finest-cell units:
/// along `a` from the centre of the cell below to the centre of the cell above the
/// face (the wall for a wall face), along `o = 1 − a` the face's extent.
#[derive(Clone, Copy, Debug)]
struct FaceVolume {
    value: Option<usize>,
    along: [i64; 3],
    cells: [Option<usize>; 2],
    across: [i64; 2],
}

/// A shear link: the strain `∂_o u_a` between two face volumes stacked along `o`
/// (or between one and its mirror across a wall), over the rectangle `region`
/// (`[axis][lo, hi]`, units) that spans their overlap along `a` and runs from one
/// face centre to the other along `o`.
#[derive(Clone, Debug)]
struct Link {
    region: [[i64; 2]; 2],
    strain: Form,
    volume: f64,
    mu: f64,
    /// How `mu` follows from the cell viscosities.
    mean: LinkMean,
}

/// The cells (at most two) of one face volume over part of its along-range, with
/// their widths: the harmonic mean `Σ w / Σ (w/μ_c)` of [`part_viscosity`].
#[derive(Clone, Copy, Debug)]
struct PartMean {
    cells: [Option<(usize, f64)>; 2],
}

impl PartMean {
    fn eval(&self, mu: &[f64]) -> f64 {
        let (mut w, mut inv) = (0.0, 0.0);
        for &(c, width) in self.cells.iter().flatten() {
            w += width;
            inv += width / mu[c];
        }
        w / inv
    }
}

/// The viscosity of a link: one part (a mirror link) or the series mean
/// `(l_p + l_q)/(l_p/μ_p + l_q/μ_q)` of the parts of its two face volumes.
#[derive(Clone, Copy, Debug)]
enum LinkMean {
    Part(PartMean),
    Series {
        lp: f64,
        lq: f64,
        p: PartMean,
        q: PartMean,
    },
}

impl LinkMean {
    fn eval(&self, mu: &[f64]) -> f64 {
        match self {
            LinkMean::Part(part) => part.eval(mu),
            LinkMean::Series { lp, lq, p, q } => (lp + lq) / (lp / p.eval(mu) + lq / q.eval(mu)),
        }
    }
}

struct Units {
    /// Physical length of one unit per axis.
    unit: [f64; 2],
    /// Domain length in units per axis.
    length: [i64; 2],
    /// Cell size in units per depth.
    finest: u8,
}

impl Units {
    fn new(grid: &CompositeGrid) -> Self {
        let finest = grid.max_depth();
        let n = grid.cells_per_axis(finest);
        let h = grid.cell_size(finest);
        Self {
            unit: [0.5 * h[0], 0.5 * h[1]],
            length: [2 * n[0], 2 * n[1]],
            finest,
        }
    }

    fn size(&self, depth: u8) -> i64 {
        2i64 << (self.finest - depth)
    }
}

fn face_volumes(grid: &CompositeGrid, units: &Units, a: usize) -> Vec<FaceVolume> {
    let o = 1 - a;
    let mut out = Vec::new();
    for (k, f) in grid.faces().iter().enumerate() {
        if f.axis != a {
            continue;
        }
        let s = units.size(f.depth);
        let sm = units.size(grid.cells()[f.minus].depth);
        let sp = units.size(grid.cells()[f.plus].depth);
        let at = f.index[a] * s;
        out.push(FaceVolume {
            value: Some(k),
            along: [at - sm / 2, at, at + sp / 2],
            cells: [Some(f.minus), Some(f.plus)],
            across: [f.index[o] * s, (f.index[o] + 1) * s],
        });
    }
    if !grid.periodic(a) {
        let n = |d: u8| grid.cells_per_axis(d)[a];
        for (c, cell) in grid.cells().iter().enumerate() {
            let s = units.size(cell.depth);
            let across = [cell.index[o] * s, (cell.index[o] + 1) * s];
            if cell.index[a] == 0 {
                out.push(FaceVolume {
                    value: None,
                    along: [0, 0, s / 2],
                    cells: [None, Some(c)],
                    across,
                });
            }
            if cell.index[a] == n(cell.depth) - 1 {
                let l = units.length[a];
                out.push(FaceVolume {
                    value: None,
                    along: [l - s / 2, l, l],
                    cells: [Some(c), None],
                    across,
                });
            }
        }
    }
    out
}

fn value_form(v: &FaceVolume) -> Form {
    match v.value {
        Some(k) => Form {
            terms: vec![(k, 1.0)],
            constant: 0.0,
        },
        None => Form::default(),
    }
}

/// The cells of `v` over the along-range `[lo, hi]` with their widths.
fn part_mean(v: &FaceVolume, lo: i64, hi: i64) -> PartMean {
    let mut cells = [None; 2];
    for (side, cell) in v.cells.iter().enumerate() {
        if let Some(c) = cell {
            let (a, b) = (v.along[side], v.along[side + 1]);
            let width = (hi.min(b) - lo.max(a)).max(0) as f64;
            cells[side] = Some((*c, width));
        }
    }
    PartMean { cells }
}

/// Width-weighted harmonic mean of the viscosity of the cells of `v` over the
/// along-range `[lo, hi]`.
fn part_viscosity(v: &FaceVolume, lo: i64, hi: i64, mu: &[f64]) -> f64 {
    let (mut w, mut inv) = (0.0, 0.0);
    for (side, cell) in v.cells.iter().enumerate() {
        if let Some(c) = cell {
            let (a, b) = (v.along[side], v.along[side + 1]);
            let width = (hi.min(b) - lo.max(a)).max(0) as f64;
            w += width;
            inv += width / mu[*c];
        }
    }
    w / inv
}

fn shifts(periodic: bool, length: i64) -> Vec<i64> {
    if periodic {
        vec![-length, 0, length]
    } else {
        vec![0]
    }
}

/// The links of component `a` along `o` (see [`Link`]).
fn links(grid: &CompositeGrid, units: &Units, a: usize, mu: &[f64]) -> Vec<Link> {
    let o = 1 - a;
    let cvs = face_volumes(grid, units, a);
    let (lo_len, la) = (units.length[o], units.length[a]);
    let axisym = grid.geometry == Geometry::Axisymmetric;
    let phys = |axis: usize, u: i64| grid.lo[axis] + u as f64 * units.unit[axis];
    // Face volumes by the low end of their extent across, sorted along.
    let mut by_low: HashMap<i64, Vec<usize>> = HashMap::new();
    for (i, v) in cvs.iter().enumerate() {
        by_low.entry(v.across[0]).or_default().push(i);
    }
    let mut out = Vec::new();
    for v in &cvs {
        let mid = (v.across[0] + v.across[1]) / 2;
        let mut top = v.across[1];
        if grid.periodic(o) {
            top = top.rem_euclid(lo_len);
        }
        // Mirror links across walls normal to o.
        for side in 0..2 {
            let at_wall = !grid.periodic(o)
                && if side == 0 {
                    v.across[0] == 0
                } else {
                    v.across[1] == lo_len
                };
            if !at_wall {
                continue;
            }
            match grid.boundaries[o][side] {
                FlowBoundary::NoSlip => {}
                FlowBoundary::FreeSlip | FlowBoundary::SymmetryAxis => continue,
                FlowBoundary::Periodic => unreachable!("periodic axes wrap"),
            }
            let half = (v.across[1] - v.across[0]) / 2;
            let dist = 2.0 * half as f64 * units.unit[o];
            let wall_u = grid.wall_velocity[o][side];
            let sign = if side == 0 { 1.0 } else { -1.0 };
            // ∂_o u_a = ±(u − (2U − u))/dist; a wall face stays zero.
            let strain = match v.value {
                Some(k) => Form {
                    terms: vec![(k, sign * 2.0 / dist)],
                    constant: -sign * 2.0 * wall_u / dist,
                },
                None => Form::default(),
            };
            let region_across = if side == 0 { [0, mid] } else { [mid, lo_len] };
            let mut region = [[0; 2]; 2];
            region[a] = [v.along[0], v.along[2]];
            region[o] = region_across;
            let width = (v.along[2] - v.along[0]) as f64 * units.unit[a];
            let radius = if !axisym {
                1.0
            } else if a == 0 {
                phys(0, v.along[1])
            } else {
                phys(0, if side == 0 { 0 } else { lo_len })
            };
            out.push(Link {
                region,
                strain,
                volume: width * 0.5 * dist * radius,
                mu: part_viscosity(v, v.along[0], v.along[2], mu),
                mean: LinkMean::Part(part_mean(v, v.along[0], v.along[2])),
            });
        }
        let Some(above) = by_low.get(&top) else {
            continue;
        };
        for &j in above {
            let q = &cvs[j];
            for sh in shifts(grid.periodic(a), la) {
                let lo = v.along[0].max(q.along[0] + sh);
                let hi = v.along[2].min(q.along[2] + sh);
                if hi <= lo {
                    continue;
                }
                let q_mid = (q.across[0] + q.across[1]) / 2 + (v.across[1] - q.across[0]);
                let (lp, lq) = (v.across[1] - mid, q_mid - v.across[1]);
                let dist = (lp + lq) as f64 * units.unit[o];
                let mut qs = *q;
                for x in &mut qs.along {
                    *x += sh;
                }
                let strain =
                    Form::combine(&[(1.0 / dist, value_form(q)), (-1.0 / dist, value_form(v))]);
                let mu_p = part_viscosity(v, lo, hi, mu);
                let mu_q = part_viscosity(&qs, lo, hi, mu);
                let mu_link = (lp + lq) as f64 / (lp as f64 / mu_p + lq as f64 / mu_q);
                let mut region = [[0; 2]; 2];
                region[a] = [lo, hi];
                region[o] = [mid, q_mid];
                let radius = if !axisym {
                    1.0
                } else if a == 0 {
                    // The radius of the lower r-face (the uniform grid's corner
                    // radius), kept inside the overlap.
                    phys(0, v.along[1].clamp(lo, hi))
                } else {
                    phys(0, v.across[1])
                };
                out.push(Link {
                    region,
                    strain,
                    volume: (hi - lo) as f64 * units.unit[a] * dist * radius,
                    mu: mu_link,
                    mean: LinkMean::Series {
                        lp: lp as f64,
                        lq: lq as f64,
                        p: part_mean(v, lo, hi),
                        q: part_mean(&qs, lo, hi),
                    },
                });
            }
        }
    }
    out
}

/// Overlap area (units²) of two regions, across periodic images.
fn overlap(grid: &CompositeGrid, units: &Units, r: &[[i64; 2]; 2], s: &[[i64; 2]; 2]) -> i64 {
    let mut total = 0;
    for sx in shifts(grid.periodic(0), units.length[0]) {
        for sy in shifts(grid.periodic(1), units.length[1]) {
            let wx = r[0][1].min(s[0][1] + sx) - r[0][0].max(s[0][0] + sx);
            let wy = r[1][1].min(s[1][1] + sy) - r[1][0].max(s[1][0] + sy);
            if wx > 0 && wy > 0 {
                total += wx * wy;
            }
        }
    }
    total
}

/// One term `½ w μ γ²` of the shear dissipation.
struct ShearTerm {
    /// `w`: the link volume times `1 − c/2`.
    weight: f64,
    /// The link viscosity for the `mu` given to [`shear_terms`].
    mu: f64,
    /// How the link viscosity follows from the cell viscosities.
    mean: LinkMean,
    gamma: Form,
}

/// The shear dissipation `½ Σ w μ γ²` ([`ShearTerm`]s): links of `u_0` along
/// axis 1 (`∂_1 u_0`) and of `u_1` along axis 0 (`∂_0 u_1`), each completed by the
/// other family's strain averaged over its region, each family weighted
/// `1 − c/2` with `c` the fraction of its region the other family covers.
fn shear_terms(grid: &CompositeGrid, mu: &[f64]) -> Vec<ShearTerm> {
    let units = Units::new(grid);
    let (first, second) = rayon::join(|| links(grid, &units, 0, mu), || links(grid, &units, 1, mu));
    let families = [first, second];
    // Buckets of the second family's regions.
    let extent = families
        .iter()
        .flatten()
        .flat_map(|l| (0..2).map(move |ax| l.region[ax][1] - l.region[ax][0]))
        .max()
        .unwrap_or(1)
        .max(1);
    let nb = [0, 1].map(|ax| (units.length[ax] + extent - 1) / extent);
    // The buckets a half-open range [lo, hi) touches (wrapped on periodic axes).
    let touched = |ax: usize, lo: i64, hi: i64| -> Vec<i64> {
        let mut out: Vec<i64> = (lo..hi)
            .map(|x| {
                let x = if grid.periodic(ax) {
                    x.rem_euclid(units.length[ax])
                } else {
                    x.clamp(0, units.length[ax] - 1)
                };
                (x / extent).min(nb[ax] - 1)
            })
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    };
    let mut buckets: HashMap<[i64; 2], Vec<usize>> = HashMap::new();
    for (m, l) in families[1].iter().enumerate() {
        for bx in touched(0, l.region[0][0], l.region[0][1]) {
            for by in touched(1, l.region[1][0], l.region[1][1]) {
                buckets.entry([bx, by]).or_default().push(m);
            }
        }
    }
    let area = |r: &[[i64; 2]; 2]| ((r[0][1] - r[0][0]) * (r[1][1] - r[1][0])) as f64;
    // The overlapping pairs per first-family link, in link order.
    let (units_ref, families_ref) = (&units, &families);
    let pairs: Vec<(usize, usize, f64)> = families[0]
        .par_iter()
        .enumerate()
        .flat_map_iter(|(l, link)| {
            let mut cand = Vec::new();
            for bx in touched(0, link.region[0][0], link.region[0][1]) {
                for by in touched(1, link.region[1][0], link.region[1][1]) {
                    if let Some(ms) = buckets.get(&[bx, by]) {
                        cand.extend_from_slice(ms);
                    }
                }
            }
            cand.sort_unstable();
            cand.dedup();
            cand.into_iter().filter_map(move |m| {
                let ov = overlap(grid, units_ref, &link.region, &families_ref[1][m].region);
                (ov > 0).then_some((l, m, ov as f64))
            })
        })
        .collect();
    let mut other: [Vec<Vec<(f64, Form)>>; 2] = [
        vec![Vec::new(); families[0].len()],
        vec![Vec::new(); families[1].len()],
    ];
    let mut coverage = [vec![0.0; families[0].len()], vec![0.0; families[1].len()]];
    for &(l, m, ov) in &pairs {
        let (al, am) = (area(&families[0][l].region), area(&families[1][m].region));
        other[0][l].push((ov / al, families[1][m].strain.clone()));
        other[1][m].push((ov / am, families[0][l].strain.clone()));
        coverage[0][l] += ov / al;
        coverage[1][m] += ov / am;
    }
    let mut out = Vec::new();
    for fam in 0..2 {
        for (i, link) in families[fam].iter().enumerate() {
            let mut parts = vec![(1.0, link.strain.clone())];
            parts.append(&mut other[fam][i]);
            let gamma = Form::combine(&parts);
            if gamma.terms.is_empty() || link.volume == 0.0 {
                continue;
            }
            out.push(ShearTerm {
                weight: (1.0 - 0.5 * coverage[fam][i]) * link.volume,
                mu: link.mu,
                mean: link.mean,
                gamma,
            });
        }
    }
    out
}

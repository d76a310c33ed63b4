//! The marker-and-cell discretisation on the composite (leaf) grid of a 2D adaptive
//! block forest: pressure at every leaf cell centre, the normal velocity `u_a` on every
//! leaf face normal to axis `a`, the divergence `(D u)_c = (1/V_c) Σ_f ±A_f u_f` and
//! the gradient `(G p)_f = (p₊ − p₋)/δ_f`, with `δ_f` the distance between the two
//! cell centres along the normal.
//!
//! The unknowns at a coarse–fine interface are the FINE faces: a coarse cell face
//! covered by two fine cells carries no unknown of its own, and its flux is the sum
//! `Σ A_f u_f` of the fine fluxes through it (its value, stored for the rest of the
//! code, is their area-weighted mean, [`crate::mesh::restrict_faces_conservative`]'s
//! semantics). Why:
//! - the coarse cell's divergence is then exactly the net flux of the fine faces, so
//!   `Σ_c V_c (D u)_c` telescopes across levels and a projected velocity is
//!   divergence-free cell by cell on both sides of the interface;
//! - `D` and `G` stay adjoint in the face-volume inner product: with `W_f = A_f δ_f`,
//!   `Σ_c V_c p_c (D u)_c = Σ_f A_f u_f (p₋ − p₊) = −Σ_f W_f (G p)_f u_f` holds to
//!   round-off, so `−V D β G` is symmetric positive semi-definite and solvable by
//!   multigrid-preconditioned CG;
//! - once `D` is fixed by conservation, adjointness forces `G` at a coarse–fine face
//!   to be the two-point difference between the fine cell and the coarse cell
//!   (`δ_f = 1.5 h_fine`). Its weakness: the coarse centre is offset tangentially by
//!   `±h_fine/2` from the fine face, so the flux of a pressure gradient tangential to
//!   the interface carries an `O(1)` error of alternating sign on the two fine faces
//!   (their sum, the coarse flux, is accurate). Walls and the axis carry no unknown.
//!
//! Cells and faces are addressed by *depth*: a depth-`d` cell has size
//! `(hi − lo)/(base · 2^d)`; a forest leaf of level `l` with `n = m·2^s` cells per axis
//! (`m` odd) holds depth `l + s` cells, `base = roots · m`. A coarser composite grid
//! ([`CompositeGrid::coarsen`]) replaces every deepest cell by its parent, which is
//! first the forest with its finest blocks merged into their parents and, once
//! uniform, the root blocks with half the cells — the multigrid hierarchy.

use super::mac::FlowBoundary;
use crate::mesh::{BlockData, Boundary, FaceData, Forest, Geometry, IVec};
use rayon::prelude::*;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// The hasher of the grid's cell and face lookups: the multiply–rotate mix of
/// rustc's `FxHasher`, a few instructions per key word where the default SipHash
/// costs tens. The keys are the grid's own indices (no adversary) and the maps are
/// only queried, never iterated, so the outputs do not depend on it.
#[derive(Clone, Copy, Default)]
struct IndexHasher(u64);

impl Hasher for IndexHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    // Integer slices (`[i64; 2]`) arrive here as their bytes: one round per 8.
    fn write(&mut self, bytes: &[u8]) {
        for word in bytes.chunks(8) {
            let mut w = [0u8; 8];
            w[..word.len()].copy_from_slice(word);
            self.write_u64(u64::from_le_bytes(w));
        }
    }

    fn write_u8(&mut self, i: u8) {
        self.write_u64(u64::from(i));
    }

    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x517c_c1b7_2722_0a95);
    }

    fn write_i64(&mut self, i: i64) {
        self.write_u64(i as u64);
    }

    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }
}

/// A lookup keyed by grid indices.
type IndexMap<K> = HashMap<K, usize, BuildHasherDefault<IndexHasher>>;

/// A leaf cell: its depth and its global index at that depth.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CompositeCell {
    /// Depth (cell size `(hi − lo)/(base · 2^depth)`).
    pub depth: u8,
    /// Global cell index at that depth.
    pub index: [i64; 2],
}

/// A velocity unknown: a leaf face and the two cells it separates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompositeFace {
    /// The normal axis.
    pub axis: usize,
    /// Depth of the (finer) cells whose face it is.
    pub depth: u8,
    /// Global index at that depth of the cell whose low face it is (wrapped).
    pub index: [i64; 2],
    /// Cell on the low side.
    pub minus: usize,
    /// Cell on the high side.
    pub plus: usize,
    /// Area (per radian in the axisymmetric metric).
    pub area: f64,
    /// Distance `δ_f` between the two cell centres along the normal.
    pub distance: f64,
    /// Face centre.
    pub centre: [f64; 2],
}

/// Why a composite grid could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum CompositeError {
    /// The flow boundary of a side does not match the mesh boundary (walls are
    /// no-slip or free-slip, the axis and periodic sides must agree).
    BoundaryMismatch {
        /// The axis.
        axis: usize,
        /// The side (0 low, 1 high).
        side: usize,
    },
}

impl std::fmt::Display for CompositeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CompositeError::BoundaryMismatch { axis, side } => write!(
                f,
                "axis {axis} side {side}: the flow boundary does not match the mesh boundary \
                 (a mesh wall is no-slip or free-slip; axis and periodic sides must agree)"
            ),
        }
    }
}

impl std::error::Error for CompositeError {}

/// A linear form `Σ coef u_k + constant` of the velocity unknowns.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Form {
    /// `(unknown, coefficient)` pairs (repeats add).
    pub terms: Vec<(usize, f64)>,
    /// The constant part (moving walls).
    pub constant: f64,
}

impl Form {
    fn unit(k: usize) -> Self {
        Form {
            terms: vec![(k, 1.0)],
            constant: 0.0,
        }
    }

    /// `Σ w_i F_i`.
    pub fn combine(parts: &[(f64, Form)]) -> Self {
        let mut out = Form::default();
        for (w, f) in parts {
            out.terms.extend(f.terms.iter().map(|&(k, v)| (k, w * v)));
            out.constant += w * f.constant;
        }
        out
    }

    /// Value for the unknowns `u`.
    pub fn eval(&self, u: &[f64]) -> f64 {
        self.terms.iter().map(|&(k, v)| v * u[k]).sum::<f64>() + self.constant
    }
}

/// What occupies a depth-`d` cell slot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// Outside the domain (across a non-periodic side).
    Outside,
    /// A leaf cell of that depth.
    Same(usize),
    /// Inside a coarser leaf cell.
    Coarser(usize),
    /// Covered by finer leaf cells.
    Finer,
}

#[derive(Clone, Debug, PartialEq)]
struct BlockMap {
    n: usize,
    first: Vec<(u8, [i64; 2])>,
}

/// The composite MAC grid (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct CompositeGrid {
    /// Low corner of the domain.
    pub lo: [f64; 2],
    /// High corner of the domain.
    pub hi: [f64; 2],
    /// Cartesian or axisymmetric (axis 0 = r).
    pub geometry: Geometry,
    /// `boundaries[axis][side]`.
    pub boundaries: [[FlowBoundary; 2]; 2],
    /// Tangential velocity of a no-slip wall, `wall_velocity[axis][side]` for the wall
    /// normal to `axis`.
    pub wall_velocity: [[f64; 2]; 2],
    base: [i64; 2],
    cells: Vec<CompositeCell>,
    cell_lookup: IndexMap<(u8, [i64; 2])>,
    faces: Vec<CompositeFace>,
    face_lookup: IndexMap<(usize, u8, [i64; 2])>,
    blocks: Option<BlockMap>,
}

fn matches(mesh: Boundary, flow: FlowBoundary) -> bool {
    match flow {
        FlowBoundary::NoSlip | FlowBoundary::FreeSlip => mesh == Boundary::Wall,
        FlowBoundary::SymmetryAxis => mesh == Boundary::SymmetryAxis,
        FlowBoundary::Periodic => mesh == Boundary::Periodic,
    }
}

impl CompositeGrid {
    /// The composite grid of the leaves of `forest` with the flow boundaries
    /// `boundaries[axis][side]`; cells in leaf order, block-local order within a leaf
    /// (axis 0 fastest).
    pub fn from_forest(
        forest: &Forest<2>,
        boundaries: [[FlowBoundary; 2]; 2],
    ) -> Result<Self, CompositeError> {
        let domain = forest.domain();
        for (axis, sides) in boundaries.iter().enumerate() {
            for (side, &b) in sides.iter().enumerate() {
                if !matches(domain.boundaries[axis][side], b) {
                    return Err(CompositeError::BoundaryMismatch { axis, side });
                }
            }
        }
        let n = forest.layout().n;
        let s = n.trailing_zeros() as u8;
        let roots = forest.roots();
        let base = [0, 1].map(|a| ((roots[a] * n) >> s) as i64);
        let mut cells = Vec::with_capacity(forest.len() * n * n);
        let mut first = Vec::with_capacity(forest.len());
        for key in forest.leaves() {
            let depth = key.level + s;
            let f = [key.coords.0[0] * n as i64, key.coords.0[1] * n as i64];
            first.push((depth, f));
            for j in 0..n as i64 {
                for i in 0..n as i64 {
                    cells.push(CompositeCell {
                        depth,
                        index: [f[0] + i, f[1] + j],
                    });
                }
            }
        }
        Ok(Self::build(
            domain.lo,
            domain.hi,
            domain.geometry,
            boundaries,
            base,
            cells,
            Some(BlockMap { n, first }),
        ))
    }

    fn build(
        lo: [f64; 2],
        hi: [f64; 2],
        geometry: Geometry,
        boundaries: [[FlowBoundary; 2]; 2],
        base: [i64; 2],
        cells: Vec<CompositeCell>,
        blocks: Option<BlockMap>,
    ) -> Self {
        let cell_lookup = cells
            .iter()
            .enumerate()
            .map(|(k, c)| ((c.depth, c.index), k))
            .collect();
        let mut g = Self {
            lo,
            hi,
            geometry,
            boundaries,
            wall_velocity: [[0.0; 2]; 2],
            base,
            cells,
            cell_lookup,
            faces: Vec::new(),
            face_lookup: IndexMap::default(),
            blocks,
        };
        let mut faces = Vec::new();
        for (c, cell) in g.cells.iter().enumerate() {
            let d = cell.depth;
            let h = g.cell_size(d);
            for a in 0..2 {
                for side in [-1i64, 1] {
                    let mut q = cell.index;
                    q[a] += side;
                    let (minus, plus, distance, at) = match g.slot(d, q) {
                        Slot::Outside | Slot::Finer => continue,
                        Slot::Same(other) => {
                            if side == 1 {
                                continue;
                            }
                            (other, c, h[a], cell.index)
                        }
                        Slot::Coarser(other) => {
                            assert_eq!(
                                g.cells[other].depth + 1,
                                d,
                                "composite grid not 2:1 balanced at cell {:?}",
                                cell
                            );
                            if side == -1 {
                                (other, c, 1.5 * h[a], cell.index)
                            } else {
                                let mut f = cell.index;
                                f[a] += 1;
                                (c, other, 1.5 * h[a], g.wrap_face(a, d, f))
                            }
                        }
                    };
                    let (clo, chi) = g.cell_bounds(d, at);
                    let area = geometry.face_area(clo, chi, a, clo[a]);
                    let mut centre = [0.0; 2];
                    centre[a] = clo[a];
                    centre[1 - a] = 0.5 * (clo[1 - a] + chi[1 - a]);
                    faces.push(CompositeFace {
                        axis: a,
                        depth: d,
                        index: at,
                        minus,
                        plus,
                        area,
                        distance,
                        centre,
                    });
                }
            }
        }
        g.face_lookup = faces
            .iter()
            .enumerate()
            .map(|(k, f)| ((f.axis, f.depth, f.index), k))
            .collect();
        g.faces = faces;
        g
    }

    /// The grid with every deepest cell replaced by its parent, or `None` if the
    /// result would have fewer than two cells along an axis at its deepest level.
    pub fn coarsen(&self) -> Option<Self> {
        let dmax = self.cells.iter().map(|c| c.depth).max()?;
        if dmax == 0 || self.cells_per_axis(dmax - 1).iter().any(|&n| n < 2) {
            return None;
        }
        let mut cells = Vec::with_capacity(self.cells.len());
        let mut seen = std::collections::HashSet::new();
        for c in &self.cells {
            if c.depth == dmax {
                let p = CompositeCell {
                    depth: dmax - 1,
                    index: c.index.map(|x| x >> 1),
                };
                if seen.insert(p.index) {
                    cells.push(p);
                }
            } else {
                cells.push(*c);
            }
        }
        let mut g = Self::build(
            self.lo,
            self.hi,
            self.geometry,
            self.boundaries,
            self.base,
            cells,
            None,
        );
        g.wall_velocity = self.wall_velocity;
        Some(g)
    }

    /// Cells per axis at `depth`.
    pub fn cells_per_axis(&self, depth: u8) -> [i64; 2] {
        self.base.map(|b| b << depth)
    }

    /// Cell size at `depth`.
    pub fn cell_size(&self, depth: u8) -> [f64; 2] {
        let n = self.cells_per_axis(depth);
        [0, 1].map(|a| (self.hi[a] - self.lo[a]) / n[a] as f64)
    }

    /// Whether `axis` is periodic.
    pub fn periodic(&self, axis: usize) -> bool {
        self.boundaries[axis][0] == FlowBoundary::Periodic
    }

    /// Corners `(lo, hi)` of the depth-`d` cell `c` (any index, no wrapping).
    pub fn cell_bounds(&self, d: u8, c: [i64; 2]) -> ([f64; 2], [f64; 2]) {
        let h = self.cell_size(d);
        let lo = [0, 1].map(|a| self.lo[a] + c[a] as f64 * h[a]);
        let hi = [0, 1].map(|a| self.lo[a] + (c[a] + 1) as f64 * h[a]);
        (lo, hi)
    }

    /// The depth-`d` cell index `c` wrapped across periodic sides, `None` outside.
    pub fn wrap_cell(&self, d: u8, c: [i64; 2]) -> Option<[i64; 2]> {
        let n = self.cells_per_axis(d);
        let mut out = c;
        for a in 0..2 {
            if self.periodic(a) {
                out[a] = c[a].rem_euclid(n[a]);
            } else if !(0..n[a]).contains(&c[a]) {
                return None;
            }
        }
        Some(out)
    }

    fn wrap_face(&self, a: usize, d: u8, f: [i64; 2]) -> [i64; 2] {
        let mut out = f;
        if self.periodic(a) {
            out[a] = f[a].rem_euclid(self.cells_per_axis(d)[a]);
        }
        out
    }

    /// What occupies the depth-`d` slot `c`.
    pub fn slot(&self, d: u8, c: [i64; 2]) -> Slot {
        let Some(c) = self.wrap_cell(d, c) else {
            return Slot::Outside;
        };
        for k in 0..=d {
            if let Some(&id) = self.cell_lookup.get(&(d - k, c.map(|x| x >> k))) {
                return if k == 0 {
                    Slot::Same(id)
                } else {
                    Slot::Coarser(id)
                };
            }
        }
        Slot::Finer
    }

    /// The leaf cells.
    pub fn cells(&self) -> &[CompositeCell] {
        &self.cells
    }

    /// The velocity unknowns.
    pub fn faces(&self) -> &[CompositeFace] {
        &self.faces
    }

    /// Number of pressure unknowns.
    pub fn cell_count(&self) -> usize {
        self.cells.len()
    }

    /// Number of velocity unknowns.
    pub fn velocity_len(&self) -> usize {
        self.faces.len()
    }

    /// Deepest cell depth.
    pub fn max_depth(&self) -> u8 {
        self.cells.iter().map(|c| c.depth).max().unwrap_or(0)
    }

    /// The cell of depth `d` and index `c` (wrapped), if it is a leaf cell.
    pub fn find_cell(&self, d: u8, c: [i64; 2]) -> Option<usize> {
        let c = self.wrap_cell(d, c)?;
        self.cell_lookup.get(&(d, c)).copied()
    }

    /// The unknown on the face normal to `a` that is the low face of the depth-`d`
    /// cell `f` (wrapped), if it is one.
    pub fn find_face(&self, a: usize, d: u8, f: [i64; 2]) -> Option<usize> {
        let mut f = self.wrap_face(a, d, f);
        let o = 1 - a;
        if self.periodic(o) {
            f[o] = f[o].rem_euclid(self.cells_per_axis(d)[o]);
        }
        self.face_lookup.get(&(a, d, f)).copied()
    }

    /// Volume of cell `k`.
    pub fn cell_volume(&self, k: usize) -> f64 {
        let c = self.cells[k];
        let (lo, hi) = self.cell_bounds(c.depth, c.index);
        self.geometry.cell_volume(lo, hi)
    }

    /// Volumes of every cell.
    pub fn cell_volumes(&self) -> Vec<f64> {
        (0..self.cells.len()).map(|k| self.cell_volume(k)).collect()
    }

    /// Centre of cell `k`.
    pub fn cell_centre(&self, k: usize) -> [f64; 2] {
        let c = self.cells[k];
        let (lo, hi) = self.cell_bounds(c.depth, c.index);
        [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])]
    }

    /// Face control volumes `W_f = A_f δ_f`: the weight that makes `D` and `−G`
    /// adjoint; per axis they tile the domain.
    pub fn face_volumes(&self) -> Vec<f64> {
        self.faces.iter().map(|f| f.area * f.distance).collect()
    }

    /// Face values of a cell field weighted by the two half-cell lengths along the
    /// normal, `(h₋ q₋ + h₊ q₊)/(h₋ + h₊)`: the mean over the face control volume
    /// (the arithmetic mean between cells of one depth).
    pub fn face_mean(&self, cell_values: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.faces.len()];
        self.face_mean_into(cell_values, &mut out);
        out
    }

    /// [`CompositeGrid::face_mean`] into `out` (one value per face), without
    /// allocating; face-parallel, each value computed alone, so the same for any
    /// thread count.
    pub fn face_mean_into(&self, cell_values: &[f64], out: &mut [f64]) {
        assert_eq!(cell_values.len(), self.cells.len());
        assert_eq!(out.len(), self.faces.len());
        out.par_iter_mut()
            .with_min_len(1024)
            .zip(self.faces.par_iter())
            .for_each(|(m, f)| {
                let hm = self.cell_size(self.cells[f.minus].depth)[f.axis];
                let hp = self.cell_size(self.cells[f.plus].depth)[f.axis];
                *m = (hm * cell_values[f.minus] + hp * cell_values[f.plus]) / (hm + hp);
            });
    }

    /// Discrete divergence `(D u)_c = (1/V_c) Σ_f ±A_f u_f`.
    pub fn divergence(&self, u: &[f64]) -> Vec<f64> {
        assert_eq!(u.len(), self.faces.len());
        let mut div = vec![0.0; self.cells.len()];
        for (f, &uf) in self.faces.iter().zip(u) {
            let flux = f.area * uf;
            div[f.minus] += flux;
            div[f.plus] -= flux;
        }
        for (k, d) in div.iter_mut().enumerate() {
            *d /= self.cell_volume(k);
        }
        div
    }

    /// Discrete gradient `(G p)_f = (p₊ − p₋)/δ_f`.
    pub fn gradient(&self, p: &[f64]) -> Vec<f64> {
        assert_eq!(p.len(), self.cells.len());
        self.faces
            .iter()
            .map(|f| (p[f.plus] - p[f.minus]) / f.distance)
            .collect()
    }

    /// The velocity component `a` at the depth-`d` face position `f` (the low face of
    /// depth-`d` cell slot `f`) as a linear form of the unknowns: the unknown itself;
    /// zero on a wall or the axis; the area-weighted mean of the finer faces covering
    /// it; inside coarser cells the bilinear interpolation of the coarser values
    /// (linear along the normal, `3/4, 1/4` across); across a wall the mirror (odd
    /// about the wall velocity for no-slip, even for free-slip and the axis).
    pub fn velocity_form(&self, a: usize, d: u8, f: [i64; 2]) -> Form {
        self.velocity_form_bounded(a, d, f, 8)
    }

    fn velocity_form_bounded(&self, a: usize, d: u8, f: [i64; 2], budget: u32) -> Form {
        assert!(
            budget > 0,
            "velocity interpolation does not terminate at {f:?}"
        );
        let o = 1 - a;
        let n = self.cells_per_axis(d);
        let mut f = self.wrap_face(a, d, f);
        if self.periodic(o) {
            f[o] = f[o].rem_euclid(n[o]);
        }
        if !self.periodic(a) && (f[a] <= 0 || f[a] >= n[a]) {
            return Form::default();
        }
        if !(0..n[o]).contains(&f[o]) {
            let side = usize::from(f[o] >= n[o]);
            let mut inner = f;
            inner[o] = if side == 0 {
                -1 - f[o]
            } else {
                2 * n[o] - 1 - f[o]
            };
            let base = self.velocity_form_bounded(a, d, inner, budget - 1);
            return match self.boundaries[o][side] {
                FlowBoundary::NoSlip => Form {
                    terms: base.terms.iter().map(|&(k, v)| (k, -v)).collect(),
                    constant: 2.0 * self.wall_velocity[o][side] - base.constant,
                },
                FlowBoundary::FreeSlip | FlowBoundary::SymmetryAxis => base,
                FlowBoundary::Periodic => unreachable!("periodic axes wrap"),
            };
        }
        if let Some(&k) = self.face_lookup.get(&(a, d, f)) {
            return Form::unit(k);
        }
        let mut below = f;
        below[a] -= 1;
        let sides = [self.slot(d, below), self.slot(d, f)];
        let finer = sides.contains(&Slot::Finer);
        let coarser = sides.iter().all(|s| matches!(s, Slot::Coarser(_)));
        if finer {
            let parts: Vec<(f64, Form)> = (0..2)
                .map(|b| {
                    let mut ff = [2 * f[0], 2 * f[1]];
                    ff[o] += b;
                    let (clo, chi) = self.cell_bounds(d + 1, ff);
                    let area = self.geometry.face_area(clo, chi, a, clo[a]);
                    (area, self.velocity_form_bounded(a, d + 1, ff, budget - 1))
                })
                .collect();
            let total: f64 = parts.iter().map(|p| p.0).sum();
            let parts: Vec<(f64, Form)> = if total > 0.0 {
                parts.into_iter().map(|(w, f)| (w / total, f)).collect()
            } else {
                parts.into_iter().map(|(_, f)| (0.5, f)).collect()
            };
            return Form::combine(&parts);
        }
        assert!(
            coarser && d > 0,
            "face {f:?} normal to {a} at depth {d} between {sides:?} is neither an unknown \
             nor covered"
        );
        let t = f[o] >> 1;
        let t_other = if f[o] & 1 == 1 { t + 1 } else { t - 1 };
        let along: Vec<(f64, i64)> = if f[a] & 1 == 0 {
            vec![(1.0, f[a] >> 1)]
        } else {
            vec![(0.5, f[a] >> 1), (0.5, (f[a] >> 1) + 1)]
        };
        let mut parts = Vec::new();
        for &(wa, fa) in &along {
            for (wt, tt) in [(0.75, t), (0.25, t_other)] {
                let mut fc = [0; 2];
                fc[a] = fa;
                fc[o] = tt;
                parts.push((
                    wa * wt,
                    self.velocity_form_bounded(a, d - 1, fc, budget - 1),
                ));
            }
        }
        Form::combine(&parts)
    }

    fn block_map(&self) -> &BlockMap {
        self.blocks
            .as_ref()
            .expect("block storage exists only for a grid built from a forest")
    }

    /// The cell of leaf `leaf` at block-local index `i`.
    pub fn block_cell(&self, leaf: usize, i: IVec<2>) -> usize {
        let n = self.block_map().n;
        leaf * n * n + i.0[1] as usize * n + i.0[0] as usize
    }

    /// Cell values as one single-component [`BlockData`] per leaf (interior only).
    pub fn cells_to_blocks(&self, p: &[f64]) -> Vec<BlockData<2>> {
        let bm = self.block_map();
        let layout = crate::mesh::BlockLayout::new(bm.n);
        (0..bm.first.len())
            .map(|leaf| {
                let mut b = BlockData::zeros(layout, 1);
                for i in layout.interior().iter() {
                    b.set(0, i, p[self.block_cell(leaf, i)]);
                }
                b
            })
            .collect()
    }

    /// The cell vector of per-leaf block data (component 0, interior).
    pub fn cells_from_blocks(&self, data: &[BlockData<2>]) -> Vec<f64> {
        let bm = self.block_map();
        assert_eq!(data.len(), bm.first.len(), "one block per leaf");
        let layout = crate::mesh::BlockLayout::<2>::new(bm.n);
        let mut out = vec![0.0; self.cells.len()];
        for (leaf, b) in data.iter().enumerate() {
            for i in layout.interior().iter() {
                out[self.block_cell(leaf, i)] = b.get(0, i);
            }
        }
        out
    }

    /// The velocity unknowns as one single-component [`FaceData`] per leaf:
    /// `get(0, a, i)` is `u_a` on the low face of cell `i` normal to `a`, for the
    /// interior faces (`0 ≤ i_a ≤ n`); a coarse face on a coarse–fine interface holds
    /// the area-weighted mean of the fine unknowns, wall and axis faces zero.
    pub fn faces_to_blocks(&self, u: &[f64]) -> Vec<FaceData<2>> {
        assert_eq!(u.len(), self.faces.len());
        let bm = self.block_map();
        let layout = crate::mesh::BlockLayout::new(bm.n);
        bm.first
            .iter()
            .map(|&(d, first)| {
                let mut fd = FaceData::zeros(layout, 1);
                for a in 0..2 {
                    for i in fd.interior_faces(a).iter() {
                        let g = [first[0] + i.0[0], first[1] + i.0[1]];
                        fd.set(0, a, i, self.velocity_form(a, d, g).eval(u));
                    }
                }
                fd
            })
            .collect()
    }

    /// The cell-centred velocity `[u_0, u_1, 0]` of every cell (the cell order, three
    /// components per cell) from the velocity unknowns `u`: each component the mean of
    /// the cell's two faces normal to it, as [`Self::faces_to_blocks`] holds them.
    pub fn cell_velocity(&self, u: &[f64]) -> Vec<f64> {
        let faces = self.faces_to_blocks(u);
        let layout = crate::mesh::BlockLayout::<2>::new(self.block_map().n);
        let mut out = vec![0.0; 3 * self.cells.len()];
        for (leaf, fd) in faces.iter().enumerate() {
            for i in layout.interior().iter() {
                let c = self.block_cell(leaf, i);
                for a in 0..2 {
                    let hi = i + IVec::unit(a, 1);
                    out[3 * c + a] = 0.5 * (fd.get(0, a, i) + fd.get(0, a, hi));
                }
            }
        }
        out
    }

    /// The velocity unknowns read from per-leaf face data (each from the finer side
    /// at a coarse–fine interface).
    pub fn faces_from_blocks(&self, data: &[FaceData<2>]) -> Vec<f64> {
        let bm = self.block_map();
        assert_eq!(data.len(), bm.first.len(), "one block per leaf");
        let n = bm.n;
        self.faces
            .iter()
            .map(|f| {
                let (cell, shift) = if self.cells[f.plus].depth == f.depth {
                    (f.plus, 0)
                } else {
                    (f.minus, 1)
                };
                let leaf = cell / (n * n);
                let local = cell % (n * n);
                let mut i = IVec([(local % n) as i64, (local / n) as i64]);
                i.0[f.axis] += shift;
                data[leaf].get(0, f.axis, i)
            })
            .collect()
    }
}

//! The finite-volume graph of a 2:1-balanced set of quadtree (octree) leaf cells:
//! cell volumes, face areas in the geometry's form (axisymmetric: `V = 2π r h_r h_z`,
//! `A_r = 2π r_f h_z`, `A_z = 2π r h_r`), and linear stencils for the values either side
//! of each face, so that a face gradient is the two-point difference
//! `(ψ₊ − ψ₋)/d` with both points on the face normal through the face centre.
//!
//! At a coarse–fine face the coarse-side value is a ghost at the mirror of the fine
//! cell centre, from the quadratic through the two fine cells inward and the coarse
//! value moved transversally to the fine centre's line:
//! `g = (2/3) ψ_f1 − (1/5) ψ_f2 + (8/15) (ψ_c + Σ_t δ_t ∂_t ψ_c)`.
//! Faces are stored once, on the fine side, so the coarse cell's flux is the
//! area-weighted sum of its fine faces' fluxes (refluxing by construction) and the
//! update conserves to round-off.

use std::collections::HashMap;

/// Kind of a domain side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    /// Impermeable wall: zero normal flux and `n·∇ψ = 0`.
    Wall,
    /// Mirror symmetry (the axis r = 0 in axisymmetric geometry): even reflection.
    Symmetry,
    /// Periodic: the side is glued to the opposite one (Cartesian axes only).
    Periodic,
}

/// Coordinate system of the domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Geometry {
    /// Plain Cartesian coordinates.
    Cartesian,
    /// Axisymmetric (r, z), `D = 2`, axis 0 is r ≥ 0, volumes per full turn (2π r).
    Axisymmetric,
}

/// The box the leaves tile: level-0 cells of size `(hi − lo)/base_cells`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain<const D: usize> {
    /// Lower corner (m).
    pub lo: [f64; D],
    /// Upper corner (m).
    pub hi: [f64; D],
    /// Number of level-0 cells per axis.
    pub base_cells: [usize; D],
    /// Coordinate system.
    pub geometry: Geometry,
    /// `boundary[axis][0]` is the low side, `[axis][1]` the high side.
    pub boundary: [[BoundaryKind; 2]; D],
}

/// Error describing an invalid domain or leaf set.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshError(pub String);

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "mesh: {}", self.0)
    }
}
impl std::error::Error for MeshError {}

impl<const D: usize> Domain<D> {
    /// Check sizes, periodic pairing and axisymmetric requirements.
    pub fn validate(&self) -> Result<(), MeshError> {
        for a in 0..D {
            if self.hi[a].partial_cmp(&self.lo[a]) != Some(std::cmp::Ordering::Greater)
                || !self.lo[a].is_finite()
                || !self.hi[a].is_finite()
            {
                return Err(MeshError(format!(
                    "axis {a}: upper bound {} must be finite and above lower bound {}",
                    self.hi[a], self.lo[a]
                )));
            }
            if self.base_cells[a] == 0 {
                return Err(MeshError(format!("axis {a}: base_cells must be positive")));
            }
            let p = self.boundary[a].map(|b| b == BoundaryKind::Periodic);
            if p[0] != p[1] {
                return Err(MeshError(format!(
                    "axis {a}: periodic must be set on both sides"
                )));
            }
        }
        if self.geometry == Geometry::Axisymmetric {
            if D != 2 {
                return Err(MeshError("axisymmetric geometry needs D = 2 (r, z)".into()));
            }
            if self.lo[0] < 0.0 {
                return Err(MeshError(format!(
                    "axisymmetric: r must be non-negative, lower bound is {}",
                    self.lo[0]
                )));
            }
            if self.boundary[0][0] == BoundaryKind::Periodic {
                return Err(MeshError(
                    "axisymmetric: the r axis cannot be periodic".into(),
                ));
            }
        }
        Ok(())
    }

    /// Cell size along each axis at `level`.
    pub fn cell_size(&self, level: u8) -> [f64; D] {
        std::array::from_fn(|a| {
            (self.hi[a] - self.lo[a]) / (self.base_cells[a] as f64) / (1u64 << level) as f64
        })
    }

    /// Number of cells along `axis` at `level`.
    pub fn cells_along(&self, axis: usize, level: u8) -> i64 {
        (self.base_cells[axis] as i64) << level
    }

    /// Centre of a cell.
    pub fn centre(&self, key: &CellKey<D>) -> [f64; D] {
        let h = self.cell_size(key.level);
        std::array::from_fn(|a| self.lo[a] + (key.index[a] as f64 + 0.5) * h[a])
    }

    /// Volume centroid of a cell: the centre, except `r̄ = (2/3)(r₊³ − r₋³)/(r₊² − r₋²)`
    /// in axisymmetric geometry, so that `V u(x̄)` is the integral of a linear `u`.
    pub fn centroid(&self, key: &CellKey<D>) -> [f64; D] {
        let mut x = self.centre(key);
        if self.geometry == Geometry::Axisymmetric {
            let h = self.cell_size(key.level)[0];
            let (lo, hi) = (x[0] - 0.5 * h, x[0] + 0.5 * h);
            x[0] = 2.0 / 3.0 * (hi * hi + hi * lo + lo * lo) / (hi + lo);
        }
        x
    }

    /// Volume of a cell (axisymmetric: per full turn).
    pub fn volume(&self, key: &CellKey<D>) -> f64 {
        let h = self.cell_size(key.level);
        let v: f64 = h.iter().product();
        match self.geometry {
            Geometry::Cartesian => v,
            Geometry::Axisymmetric => 2.0 * std::f64::consts::PI * self.centre(key)[0] * v,
        }
    }

    /// Area of the face of `key` normal to `axis` on `side` (0 low, 1 high).
    pub fn face_area(&self, key: &CellKey<D>, axis: usize, side: usize) -> f64 {
        let h = self.cell_size(key.level);
        let t: f64 = (0..D).filter(|&b| b != axis).map(|b| h[b]).product();
        match self.geometry {
            Geometry::Cartesian => t,
            Geometry::Axisymmetric => {
                let c = self.centre(key);
                let r = if axis == 0 {
                    c[0] + (side as f64 - 0.5) * h[0]
                } else {
                    c[0]
                };
                2.0 * std::f64::consts::PI * r * t
            }
        }
    }

    /// The level-0 cells, in Morton order.
    pub fn base_leaves(&self) -> Vec<CellKey<D>> {
        let total: usize = self.base_cells.iter().product();
        let mut v: Vec<CellKey<D>> = (0..total)
            .map(|mut lin| {
                let index = std::array::from_fn(|a| {
                    let i = lin % self.base_cells[a];
                    lin /= self.base_cells[a];
                    i as i64
                });
                CellKey { level: 0, index }
            })
            .collect();
        sort_morton(&mut v);
        v
    }

    /// The id of the level-0 cell that contains `key` (row-major, axis 0 fastest).
    pub fn root_id(&self, key: &CellKey<D>) -> usize {
        let mut id = 0usize;
        for a in (0..D).rev() {
            id = id * self.base_cells[a] + (key.index[a] >> key.level) as usize;
        }
        id
    }
}

/// A leaf cell: refinement level and integer index on that level.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CellKey<const D: usize> {
    /// Refinement level, 0 the base grid.
    pub level: u8,
    /// Index per axis on that level.
    pub index: [i64; D],
}

/// Deepest level a key may have (Morton codes interleave 20 bits per axis).
pub const MAX_LEVEL: u8 = 16;

impl<const D: usize> CellKey<D> {
    /// The parent (level − 1).
    pub fn parent(&self) -> CellKey<D> {
        CellKey {
            level: self.level - 1,
            index: self.index.map(|i| i >> 1),
        }
    }

    /// The `2^D` children, child `c` with bit `a` of `c` the offset along axis `a`.
    pub fn children(&self) -> impl Iterator<Item = CellKey<D>> + '_ {
        (0..1usize << D).map(move |c| CellKey {
            level: self.level + 1,
            index: std::array::from_fn(|a| 2 * self.index[a] + ((c >> a) & 1) as i64),
        })
    }

    /// Morton code of the lower corner at the finest resolution.
    pub fn morton(&self) -> u128 {
        let shift = (MAX_LEVEL + 4 - self.level) as u32;
        let mut code = 0u128;
        for bit in (0..40u32).rev() {
            for a in (0..D).rev() {
                let v = ((self.index[a] as u128) << shift) >> bit & 1;
                code = (code << 1) | v;
            }
        }
        code
    }
}

/// Sort leaves along the Morton curve (unique for non-overlapping cells).
pub fn sort_morton<const D: usize>(leaves: &mut [CellKey<D>]) {
    leaves.sort_by_key(|k| k.morton());
}

/// What lies across one side of a cell.
#[derive(Clone, Debug, PartialEq)]
pub enum Neighbour {
    /// A leaf of the same level.
    Same(u32),
    /// A leaf one level coarser.
    Coarser(u32),
    /// The `2^(D−1)` leaves one level finer that touch the side.
    Finer(Vec<u32>),
    /// The domain boundary.
    Boundary(BoundaryKind),
}

/// A compressed row list of linear stencils `Σ w_i ψ[cell_i]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stencils {
    offsets: Vec<u32>,
    entries: Vec<(u32, f64)>,
}

impl Stencils {
    fn new() -> Self {
        Stencils {
            offsets: vec![0],
            entries: Vec::new(),
        }
    }

    fn push(&mut self, mut terms: Vec<(u32, f64)>) {
        terms.sort_by_key(|t| t.0);
        let mut merged: Vec<(u32, f64)> = Vec::with_capacity(terms.len());
        for (c, w) in terms {
            match merged.last_mut() {
                Some(last) if last.0 == c => last.1 += w,
                _ => merged.push((c, w)),
            }
        }
        self.entries.extend(merged);
        self.offsets.push(self.entries.len() as u32);
    }

    /// Row `r` as `(cell, weight)` pairs.
    #[inline]
    pub fn row(&self, r: usize) -> &[(u32, f64)] {
        &self.entries[self.offsets[r] as usize..self.offsets[r + 1] as usize]
    }

    /// Apply row `r` to field `k` of a cell-major state with `n` fields.
    #[inline]
    pub fn apply(&self, r: usize, state: &[f64], n: usize, k: usize) -> f64 {
        self.row(r)
            .iter()
            .fold(0.0, |acc, &(c, w)| acc + w * state[c as usize * n + k])
    }
}

/// One face between two leaf cells.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face<const D: usize> {
    /// Normal axis; the normal points from `lo` to `hi`.
    pub axis: usize,
    /// Cell on the low side.
    pub lo: u32,
    /// Cell on the high side.
    pub hi: u32,
    /// Area (axisymmetric: per full turn).
    pub area: f64,
    /// Distance between the two points whose values the side stencils give.
    pub distance: f64,
    /// Face centre.
    pub centre: [f64; D],
}

/// The compiled finite-volume graph of a leaf set.
#[derive(Clone, Debug)]
pub struct CellMesh<const D: usize> {
    /// The domain.
    pub domain: Domain<D>,
    /// Leaves in Morton order; cell `c` is `leaves[c]`.
    pub leaves: Vec<CellKey<D>>,
    /// Cell centres.
    pub centres: Vec<[f64; D]>,
    /// Cell volumes.
    pub volumes: Vec<f64>,
    /// Faces, each stored once (on the finer side at coarse–fine interfaces).
    pub faces: Vec<Face<D>>,
    /// Row `f`: value on the low side of face `f`.
    pub face_lo: Stencils,
    /// Row `f`: value on the high side of face `f`.
    pub face_hi: Stencils,
    /// Row `c * D + a`: ∂ψ/∂x_a at the centre of cell `c`.
    pub cell_grad: Stencils,
    /// Faces of each cell with the sign of its outward normal (+1 if the cell is `lo`).
    cell_face_offsets: Vec<u32>,
    cell_face_entries: Vec<(u32, f64)>,
    /// Smallest cell size along any axis.
    pub h_min: [f64; D],
    index: HashMap<CellKey<D>, u32>,
}

impl<const D: usize> CellMesh<D> {
    /// Compile the graph of `leaves`, which must tile the domain and be 2:1 balanced
    /// across faces. The leaves are reordered along the Morton curve.
    pub fn new(domain: Domain<D>, mut leaves: Vec<CellKey<D>>) -> Result<Self, MeshError> {
        domain.validate()?;
        sort_morton(&mut leaves);
        let mut index = HashMap::with_capacity(leaves.len());
        let mut covered = 0.0f64;
        let total: f64 = domain.base_cells.iter().map(|&b| b as f64).product();
        for (c, k) in leaves.iter().enumerate() {
            if k.level > MAX_LEVEL {
                return Err(MeshError(format!("level {} above {MAX_LEVEL}", k.level)));
            }
            for a in 0..D {
                if k.index[a] < 0 || k.index[a] >= domain.cells_along(a, k.level) {
                    return Err(MeshError(format!("leaf {k:?} outside the domain")));
                }
            }
            if index.insert(*k, c as u32).is_some() {
                return Err(MeshError(format!("leaf {k:?} listed twice")));
            }
            covered += 1.0 / (1u64 << (D as u32 * k.level as u32)) as f64;
        }
        if (covered - total).abs() > 1e-9 * total {
            return Err(MeshError(format!(
                "leaves cover {covered} of {total} base cells"
            )));
        }
        let centres: Vec<[f64; D]> = leaves.iter().map(|k| domain.centre(k)).collect();
        let volumes: Vec<f64> = leaves.iter().map(|k| domain.volume(k)).collect();
        let mut mesh = CellMesh {
            domain,
            leaves,
            centres,
            volumes,
            faces: Vec::new(),
            face_lo: Stencils::new(),
            face_hi: Stencils::new(),
            cell_grad: Stencils::new(),
            cell_face_offsets: Vec::new(),
            cell_face_entries: Vec::new(),
            h_min: [f64::INFINITY; D],
            index,
        };
        mesh.build()?;
        Ok(mesh)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.leaves.len()
    }

    /// Whether there are no cells.
    pub fn is_empty(&self) -> bool {
        self.leaves.is_empty()
    }

    /// The cell id of a leaf key.
    pub fn cell_of(&self, key: &CellKey<D>) -> Option<u32> {
        self.index.get(key).copied()
    }

    /// Faces of cell `c` with the sign (+1 outward along +axis, −1 otherwise).
    #[inline]
    pub fn cell_faces(&self, c: usize) -> &[(u32, f64)] {
        &self.cell_face_entries
            [self.cell_face_offsets[c] as usize..self.cell_face_offsets[c + 1] as usize]
    }

    /// Number of cells per level, index = level.
    pub fn cells_per_level(&self) -> Vec<usize> {
        let max = self.leaves.iter().map(|k| k.level).max().unwrap_or(0) as usize;
        let mut v = vec![0; max + 1];
        for k in &self.leaves {
            v[k.level as usize] += 1;
        }
        v
    }

    fn wrap(&self, axis: usize, level: u8, j: i64) -> Option<i64> {
        let n = self.domain.cells_along(axis, level);
        if (0..n).contains(&j) {
            Some(j)
        } else if self.domain.boundary[axis][0] == BoundaryKind::Periodic {
            Some(j.rem_euclid(n))
        } else {
            None
        }
    }

    /// What lies across `side` (0 low, 1 high) of cell `c` along `axis`.
    pub fn neighbour(&self, c: usize, axis: usize, side: usize) -> Result<Neighbour, MeshError> {
        let k = self.leaves[c];
        let step = if side == 1 { 1 } else { -1 };
        let Some(j) = self.wrap(axis, k.level, k.index[axis] + step) else {
            return Ok(Neighbour::Boundary(self.domain.boundary[axis][side]));
        };
        let mut nk = k;
        nk.index[axis] = j;
        if let Some(&n) = self.index.get(&nk) {
            return Ok(Neighbour::Same(n));
        }
        if nk.level > 0 {
            if let Some(&n) = self.index.get(&nk.parent()) {
                return Ok(Neighbour::Coarser(n));
            }
        }
        let inward = if side == 1 { 0 } else { 1 };
        let mut fine = Vec::with_capacity(1 << (D - 1));
        for ch in nk.children() {
            if ((ch.index[axis] - 2 * nk.index[axis]) as usize) != inward {
                continue;
            }
            match self.index.get(&ch) {
                Some(&n) => fine.push(n),
                None => {
                    return Err(MeshError(format!(
                        "leaves not 2:1 balanced (or not tiling) next to {k:?} along axis {axis}"
                    )))
                }
            }
        }
        Ok(Neighbour::Finer(fine))
    }

    /// Value at the neighbouring point across `side` and its distance from the centre,
    /// for centre-gradient stencils (walls and symmetry: even mirror).
    pub(crate) fn side_sample(
        &self,
        c: usize,
        axis: usize,
        side: usize,
    ) -> Result<(Vec<(u32, f64)>, f64), MeshError> {
        let h = self.domain.cell_size(self.leaves[c].level)[axis];
        Ok(match self.neighbour(c, axis, side)? {
            Neighbour::Same(n) => (vec![(n, 1.0)], h),
            Neighbour::Coarser(n) => (vec![(n, 1.0)], 1.5 * h),
            Neighbour::Finer(v) => {
                let w = 1.0 / v.len() as f64;
                (v.into_iter().map(|n| (n, w)).collect(), 0.75 * h)
            }
            Neighbour::Boundary(_) => (vec![(c as u32, 1.0)], h),
        })
    }

    /// `∂ψ/∂x_axis` at the centre of `c` from the quadratic through the centre and
    /// one sample either side at distances `d₋`, `d₊`.
    fn centre_gradient(&self, c: usize, axis: usize) -> Result<Vec<(u32, f64)>, MeshError> {
        let (vl, dl) = self.side_sample(c, axis, 0)?;
        let (vr, dr) = self.side_sample(c, axis, 1)?;
        let den = dl * dr * (dl + dr);
        let mut t: Vec<(u32, f64)> = Vec::new();
        t.extend(vr.into_iter().map(|(n, w)| (n, w * dl * dl / den)));
        t.extend(vl.into_iter().map(|(n, w)| (n, -w * dr * dr / den)));
        t.push((c as u32, (dr * dr - dl * dl) / den));
        Ok(t)
    }

    fn build(&mut self) -> Result<(), MeshError> {
        let n = self.leaves.len();
        for c in 0..n {
            let h = self.domain.cell_size(self.leaves[c].level);
            for (m, h) in self.h_min.iter_mut().zip(h) {
                *m = m.min(h);
            }
        }
        let mut grads: Vec<Vec<(u32, f64)>> = Vec::with_capacity(n * D);
        for c in 0..n {
            for a in 0..D {
                grads.push(self.centre_gradient(c, a)?);
            }
        }
        let mut faces = Vec::new();
        let mut lo_rows = Vec::new();
        let mut hi_rows = Vec::new();
        for c in 0..n {
            let k = self.leaves[c];
            let h = self.domain.cell_size(k.level);
            let centre = self.centres[c];
            for a in 0..D {
                for side in 0..2 {
                    let mut fc = centre;
                    fc[a] += (side as f64 - 0.5) * h[a];
                    let area = self.domain.face_area(&k, a, side);
                    match self.neighbour(c, a, side)? {
                        Neighbour::Same(m) if side == 1 => {
                            faces.push(Face {
                                axis: a,
                                lo: c as u32,
                                hi: m,
                                area,
                                distance: h[a],
                                centre: fc,
                            });
                            lo_rows.push(vec![(c as u32, 1.0)]);
                            hi_rows.push(vec![(m, 1.0)]);
                        }
                        Neighbour::Coarser(m) => {
                            let ghost = self.coarse_ghost(c, m as usize, a, side, &grads)?;
                            let (lo, hi, lo_row, hi_row) = if side == 1 {
                                (c as u32, m, vec![(c as u32, 1.0)], ghost)
                            } else {
                                (m, c as u32, ghost, vec![(c as u32, 1.0)])
                            };
                            faces.push(Face {
                                axis: a,
                                lo,
                                hi,
                                area,
                                distance: h[a],
                                centre: fc,
                            });
                            lo_rows.push(lo_row);
                            hi_rows.push(hi_row);
                        }
                        Neighbour::Same(_) | Neighbour::Finer(_) | Neighbour::Boundary(_) => {}
                    }
                }
            }
        }
        for r in lo_rows {
            self.face_lo.push(r);
        }
        for r in hi_rows {
            self.face_hi.push(r);
        }
        for g in grads {
            self.cell_grad.push(g);
        }
        let mut per_cell: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        for (f, face) in faces.iter().enumerate() {
            per_cell[face.lo as usize].push((f as u32, 1.0));
            per_cell[face.hi as usize].push((f as u32, -1.0));
        }
        self.cell_face_offsets = Vec::with_capacity(n + 1);
        self.cell_face_offsets.push(0);
        for list in per_cell {
            self.cell_face_entries.extend(list);
            self.cell_face_offsets
                .push(self.cell_face_entries.len() as u32);
        }
        self.faces = faces;
        Ok(())
    }

    /// Ghost value at the mirror of fine cell `f`'s centre across its `side` face,
    /// which touches the coarser cell `m`.
    fn coarse_ghost(
        &self,
        f: usize,
        m: usize,
        axis: usize,
        side: usize,
        grads: &[Vec<(u32, f64)>],
    ) -> Result<Vec<(u32, f64)>, MeshError> {
        // Quadratic through the fine centre (−h/2), the sample inward (its sibling, or
        // the average of that sibling's children) and the transversally moved coarse
        // centre (+h), evaluated at the ghost point +h/2; units of the fine size h.
        let h = self.domain.cell_size(self.leaves[f].level)[axis];
        let (inner, d_in) = match self.neighbour(f, axis, 1 - side)? {
            Neighbour::Same(s) => (vec![(s, 1.0)], h),
            Neighbour::Finer(v) => {
                let w = 1.0 / v.len() as f64;
                (v.into_iter().map(|n| (n, w)).collect::<Vec<_>>(), 0.75 * h)
            }
            other => {
                return Err(MeshError(format!(
                    "fine cell {:?} has no sibling inward ({other:?})",
                    self.leaves[f]
                )))
            }
        };
        let (x1, x2, x3, x) = (-0.5, -0.5 - d_in / h, 1.0, 0.5);
        let l1 = (x - x2) * (x - x3) / ((x1 - x2) * (x1 - x3));
        let l2 = (x - x1) * (x - x3) / ((x2 - x1) * (x2 - x3));
        let wc = (x - x1) * (x - x2) / ((x3 - x1) * (x3 - x2));
        let mut t = vec![(f as u32, l1)];
        t.extend(inner.into_iter().map(|(n, w)| (n, w * l2)));
        t.push((m as u32, wc));
        for b in (0..D).filter(|&b| b != axis) {
            let delta = self.centres[f][b] - self.centres[m][b];
            t.extend(grads[m * D + b].iter().map(|&(n, w)| (n, wc * delta * w)));
        }
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn domain(geometry: Geometry) -> Domain<2> {
        Domain {
            lo: [0.0, 0.0],
            hi: [1.0, 2.0],
            base_cells: [2, 4],
            geometry,
            boundary: [[BoundaryKind::Symmetry, BoundaryKind::Wall]; 2],
        }
    }

    #[test]
    fn axisymmetric_volumes_sum_to_cylinder() {
        let d = domain(Geometry::Axisymmetric);
        let leaves: Vec<_> = d
            .base_leaves()
            .iter()
            .flat_map(|k| k.children().collect::<Vec<_>>())
            .collect();
        let m = CellMesh::new(d, leaves).unwrap();
        let v: f64 = m.volumes.iter().sum();
        let exact = std::f64::consts::PI * 1.0 * 2.0;
        assert!((v - exact).abs() < 1e-13 * exact);
    }

    #[test]
    fn unbalanced_leaves_are_rejected() {
        let d = domain(Geometry::Cartesian);
        let mut leaves = d.base_leaves();
        let first = leaves.remove(0);
        let mut kids: Vec<_> = first.children().collect();
        let grand: Vec<_> = kids.pop().unwrap().children().collect();
        leaves.extend(kids);
        let mut g = grand;
        let deep: Vec<_> = g.pop().unwrap().children().collect();
        leaves.extend(g);
        leaves.extend(deep);
        assert!(CellMesh::new(d, leaves).is_err());
    }
}

//! Cell-centred finite-volume fields of a 2D adaptive forest as functions of
//! position: each field's value at the centres of the finest cells (the leaf value
//! where the leaf is that fine, a coarser leaf's value plus its central-difference
//! gradient times the offset — the reconstruction of
//! [`crate::flow::diagnostics::half_contour`]), bilinear between those centres, so
//! that in the finest level (where the interfaces are kept) `φ(x)` interpolates the
//! cell values themselves and is continuous everywhere; mirrored across a symmetry
//! axis and constant in the normal direction within half a cell of a wall
//! (`n·∇φ = 0`). Integrals `∫ φ dV` are cell sums with the cell volumes of the
//! metric (`2π r dr dz` in axisymmetric geometry).

use std::f64::consts::PI;

use super::AnalysisError;
use crate::flow::diagnostics::{half_contour, Contour, Lattice};
use crate::flow::forest_mac::CompositeGrid;
use crate::flow::mac::FlowBoundary;
use crate::mesh::{BlockData, Boundary, Forest, Geometry};
use crate::model::ModelInfo;

/// Named cell-centred fields on the leaf cells of a forest (module documentation).
#[derive(Clone, Debug)]
pub struct CellFields {
    grid: CompositeGrid,
    names: Vec<String>,
    values: Vec<Vec<f64>>,
    lattices: Vec<Lattice>,
}

/// The flow boundary whose composite grid has the same cells: walls are walls.
fn flow_boundary(b: Boundary) -> FlowBoundary {
    match b {
        Boundary::Wall => FlowBoundary::FreeSlip,
        Boundary::SymmetryAxis => FlowBoundary::SymmetryAxis,
        Boundary::Periodic => FlowBoundary::Periodic,
    }
}

impl CellFields {
    /// Fields given as one value per leaf cell in (leaf, block-local cell) order,
    /// axis 0 fastest within a block — the order of the VTU files and of
    /// [`CompositeGrid::from_forest`].
    pub fn new(forest: &Forest<2>, fields: Vec<(String, Vec<f64>)>) -> Result<Self, AnalysisError> {
        let b = forest.domain().boundaries;
        let boundaries = [0, 1].map(|a| [0, 1].map(|s| flow_boundary(b[a][s])));
        let grid = CompositeGrid::from_forest(forest, boundaries)
            .map_err(|e| AnalysisError::Mesh(e.to_string()))?;
        let mut names = Vec::with_capacity(fields.len());
        let mut values = Vec::with_capacity(fields.len());
        let mut lattices = Vec::with_capacity(fields.len());
        for (name, v) in fields {
            if v.len() != grid.cell_count() {
                return Err(AnalysisError::Mesh(format!(
                    "field `{name}` has {} values for {} cells",
                    v.len(),
                    grid.cell_count()
                )));
            }
            lattices.push(Lattice::new(&grid, &v));
            names.push(name);
            values.push(v);
        }
        Ok(CellFields {
            grid,
            names,
            values,
            lattices,
        })
    }

    /// The model's independent fields (one component of `blocks` each, in
    /// `info.fields` order) and its dependent fields, plus the cell arrays `extra`
    /// (e.g. the cell-centred velocity components), in the order of [`Self::new`].
    pub fn from_blocks(
        forest: &Forest<2>,
        blocks: &[BlockData<2>],
        info: &ModelInfo,
        extra: Vec<(String, Vec<f64>)>,
    ) -> Result<Self, AnalysisError> {
        let layout = forest.layout();
        let cells = || {
            forest
                .ids()
                .flat_map(move |id| layout.interior().iter().map(move |c| (id, c)))
        };
        let mut fields: Vec<(String, Vec<f64>)> = info
            .fields
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let v = cells().map(|(id, c)| blocks[id.0].get(k, c)).collect();
                (f.name.to_string(), v)
            })
            .collect();
        let n = info.fields.len();
        let mut state = vec![0.0; n];
        for dep in info.dependent {
            let v = cells()
                .map(|(id, c)| {
                    for (k, s) in state.iter_mut().enumerate() {
                        *s = blocks[id.0].get(k, c);
                    }
                    dep.value(&state)
                })
                .collect();
            fields.push((dep.name.to_string(), v));
        }
        fields.extend(extra);
        Self::new(forest, fields)
    }

    /// The index of the field `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The index of the field `name`, or [`AnalysisError::MissingField`].
    pub fn require(&self, name: &str) -> Result<usize, AnalysisError> {
        self.index(name).ok_or_else(|| AnalysisError::MissingField {
            name: name.to_string(),
            known: self.names.clone(),
        })
    }

    /// The field names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The composite grid of the leaf cells.
    pub fn grid(&self) -> &CompositeGrid {
        &self.grid
    }

    /// The cell values of field `k`.
    pub fn cell_values(&self, k: usize) -> &[f64] {
        &self.values[k]
    }

    /// Low and high corners of the domain.
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        (self.grid.lo, self.grid.hi)
    }

    /// The coordinate metric.
    pub fn geometry(&self) -> Geometry {
        self.grid.geometry
    }

    /// The finest cell size.
    pub fn finest_spacing(&self) -> [f64; 2] {
        self.grid.cell_size(self.grid.max_depth())
    }

    /// Whether axis `a`'s low side is a symmetry axis.
    pub fn mirrored_low(&self, a: usize) -> bool {
        self.grid.boundaries[a][0] == FlowBoundary::SymmetryAxis
    }

    /// Whether `x` lies in the closed domain.
    pub fn contains(&self, x: [f64; 2]) -> bool {
        (0..2).all(|a| x[a] >= self.grid.lo[a] && x[a] <= self.grid.hi[a])
    }

    /// Whether `x` lies between the outermost finest cell centres on every side
    /// that is not a symmetry axis (where the interpolant interpolates rather than
    /// extends the nearest values).
    pub fn within_centres(&self, x: [f64; 2]) -> bool {
        let lat = &self.lattices[0];
        (0..2).all(|a| {
            let first = lat.lo[a] + 0.5 * lat.h[a];
            let last = lat.lo[a] + (lat.n[a] as f64 - 0.5) * lat.h[a];
            (lat.mirror[a][0] || x[a] >= first) && (lat.mirror[a][1] || x[a] <= last)
        })
    }

    /// The finest-lattice node index along axis `a` of the (possibly out-of-range)
    /// index `q`: mirrored across a symmetry axis, clamped at a wall.
    fn node(lat: &Lattice, a: usize, q: i64) -> i64 {
        let n = lat.n[a];
        let q = if q < 0 && lat.mirror[a][0] {
            -1 - q
        } else if q >= n && lat.mirror[a][1] {
            2 * n - 1 - q
        } else {
            q
        };
        q.clamp(0, n - 1)
    }

    /// The four node values around `x` and the offsets `(t, u) ∈ [0, 1)²` from the
    /// lower-left node.
    fn corners(&self, k: usize, x: [f64; 2]) -> ([f64; 4], f64, f64) {
        let lat = &self.lattices[k];
        let s = [0, 1].map(|a| (x[a] - lat.lo[a]) / lat.h[a] - 0.5);
        let i = [s[0].floor(), s[1].floor()];
        let (t, u) = (s[0] - i[0], s[1] - i[1]);
        let (i0, j0) = (i[0] as i64, i[1] as i64);
        let v = |di: i64, dj: i64| {
            let p = Self::node(lat, 0, i0 + di);
            let q = Self::node(lat, 1, j0 + dj);
            lat.values[(q * lat.n[0] + p) as usize]
        };
        ([v(0, 0), v(1, 0), v(0, 1), v(1, 1)], t, u)
    }

    /// `φ_k(x)`, bilinear between the finest cell centres.
    pub fn value(&self, k: usize, x: [f64; 2]) -> f64 {
        let ([v00, v10, v01, v11], t, u) = self.corners(k, x);
        (1.0 - t) * (1.0 - u) * v00 + t * (1.0 - u) * v10 + (1.0 - t) * u * v01 + t * u * v11
    }

    /// `∇φ_k(x)` of the bilinear interpolant.
    pub fn gradient(&self, k: usize, x: [f64; 2]) -> [f64; 2] {
        let ([v00, v10, v01, v11], t, u) = self.corners(k, x);
        let h = self.lattices[k].h;
        [
            ((1.0 - u) * (v10 - v00) + u * (v11 - v01)) / h[0],
            ((1.0 - t) * (v01 - v00) + t * (v11 - v10)) / h[1],
        ]
    }

    /// The finest-lattice values of field `k`: `(n, lo, h, values)` with node
    /// `(i, j)` at `lo + (i + ½, j + ½) h`, axis 0 fastest.
    pub fn lattice(&self, k: usize) -> ([i64; 2], [f64; 2], [f64; 2], &[f64]) {
        let lat = &self.lattices[k];
        (lat.n, lat.lo, lat.h, &lat.values)
    }

    /// `∫ φ_k dV` over the domain (the full body of revolution, `2π ∫ φ r dr dz`, in
    /// axisymmetric geometry).
    pub fn integral(&self, k: usize) -> f64 {
        let per_radian: f64 = (0..self.grid.cell_count())
            .map(|c| self.values[k][c] * self.grid.cell_volume(c))
            .sum();
        match self.grid.geometry {
            Geometry::Cartesian => per_radian,
            Geometry::Axisymmetric => 2.0 * PI * per_radian,
        }
    }

    /// `∫ φ_k x_a dV / ∫ φ_k dV` (cell-centre quadrature).
    pub fn centroid(&self, k: usize) -> [f64; 2] {
        crate::flow::diagnostics::centroid(&self.grid, &self.values[k])
    }

    /// The `φ_k = ½` contour (marching squares on the same finest lattice).
    pub fn half_contour(&self, k: usize) -> Contour {
        half_contour(&self.grid, &self.values[k])
    }
}

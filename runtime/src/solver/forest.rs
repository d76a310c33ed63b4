//! The bridge from the block forest ([`crate::mesh::Forest`]) to the solver's cell
//! graph: every interior cell `i` of leaf block `(l, c)` is the leaf cell
//! `(l, c·n + i)` of a cell-level quadtree over `roots · n` level-0 cells (2:1 block
//! balance implies 2:1 cell balance, and refined blocks refine every cell, so sibling
//! cells are complete), and field data move between `Vec<BlockData>` parallel to the
//! forest's leaves and the solver's cell-major arrays.

use super::cells::{BoundaryKind, CellKey, CellMesh, Domain, Geometry, MeshError};
use crate::mesh::{BlockData, Boundary, Forest, Geometry as MeshGeometry};

/// The solver's domain of a forest (volumes per full turn in axisymmetric geometry,
/// i.e. 2π times the mesh layer's per-radian metric).
pub fn domain_of<const D: usize>(forest: &Forest<D>) -> Domain<D> {
    let d = forest.domain();
    let n = forest.layout().n;
    Domain {
        lo: d.lo,
        hi: d.hi,
        base_cells: forest.roots().map(|r| r * n),
        geometry: match d.geometry {
            MeshGeometry::Cartesian => Geometry::Cartesian,
            MeshGeometry::Axisymmetric => Geometry::Axisymmetric,
        },
        boundary: d.boundaries.map(|sides| {
            sides.map(|b| match b {
                Boundary::Wall => BoundaryKind::Wall,
                Boundary::SymmetryAxis => BoundaryKind::Symmetry,
                Boundary::Periodic => BoundaryKind::Periodic,
            })
        }),
    }
}

/// The leaf cells of every leaf block, block by block in forest order, each block's
/// cells axis 0 fastest.
pub fn cell_keys<const D: usize>(forest: &Forest<D>) -> Vec<CellKey<D>> {
    let layout = forest.layout();
    let n = layout.n as i64;
    let mut out = Vec::with_capacity(forest.len() * layout.interior_cells());
    for key in forest.leaves() {
        for i in layout.interior().iter() {
            out.push(CellKey {
                level: key.level,
                index: std::array::from_fn(|a| key.coords.0[a] * n + i.0[a]),
            });
        }
    }
    out
}

/// The compiled cell graph of the forest's leaves.
pub fn cell_mesh<const D: usize>(forest: &Forest<D>) -> Result<CellMesh<D>, MeshError> {
    CellMesh::new(domain_of(forest), cell_keys(forest))
}

/// `map[b * n^D + j]` is the cell id in `mesh` of interior cell `j` (axis 0 fastest)
/// of leaf block `b`.
pub fn block_cell_ids<const D: usize>(
    forest: &Forest<D>,
    mesh: &CellMesh<D>,
) -> Result<Vec<u32>, MeshError> {
    cell_keys(forest)
        .iter()
        .map(|k| {
            mesh.cell_of(k)
                .ok_or_else(|| MeshError(format!("cell {k:?} of the forest is not in the mesh")))
        })
        .collect()
}

/// Cell-major data (`state[cell * ncomp + k]`) from block data (interior cells).
pub fn gather<const D: usize>(
    forest: &Forest<D>,
    mesh: &CellMesh<D>,
    blocks: &[BlockData<D>],
) -> Result<Vec<f64>, MeshError> {
    if blocks.len() != forest.len() {
        return Err(MeshError(format!(
            "{} blocks for {} leaves",
            blocks.len(),
            forest.len()
        )));
    }
    let ncomp = blocks.first().map_or(0, |b| b.ncomp());
    let ids = block_cell_ids(forest, mesh)?;
    let per = forest.layout().interior_cells();
    let mut state = vec![0.0; mesh.len() * ncomp];
    for (b, data) in blocks.iter().enumerate() {
        for (j, i) in forest.layout().interior().iter().enumerate() {
            let c = ids[b * per + j] as usize;
            for k in 0..ncomp {
                state[c * ncomp + k] = data.get(k, i);
            }
        }
    }
    Ok(state)
}

/// Write cell-major data back into the interior cells of block data.
pub fn scatter<const D: usize>(
    forest: &Forest<D>,
    mesh: &CellMesh<D>,
    state: &[f64],
    blocks: &mut [BlockData<D>],
) -> Result<(), MeshError> {
    if blocks.len() != forest.len() {
        return Err(MeshError(format!(
            "{} blocks for {} leaves",
            blocks.len(),
            forest.len()
        )));
    }
    let ids = block_cell_ids(forest, mesh)?;
    let per = forest.layout().interior_cells();
    for (b, data) in blocks.iter_mut().enumerate() {
        let ncomp = data.ncomp();
        for (j, i) in forest.layout().interior().iter().enumerate() {
            let c = ids[b * per + j] as usize;
            for k in 0..ncomp {
                data.set(k, i, state[c * ncomp + k]);
            }
        }
    }
    Ok(())
}

//! Geometric multigrid over the adaptive forest's hierarchy of composite grids as a
//! preconditioner for conjugate gradients: the coarser grids replace the deepest
//! cells by their parents ([`CompositeGrid::coarsen`]: the finest blocks merged into
//! their parents level by level, then the uniform root blocks with half the cells),
//! the prolongation `P` copies every unknown the two grids share and interpolates
//! the others from the parent level (bilinear in cell coordinates for pressure and
//! across the normal for face velocities, `3/4, 1/4`; linear along the normal for
//! face velocities), the coarse operators are Galerkin, `A_c = Pᵀ A P`, so they are
//! symmetric positive (semi-)definite whenever `A` is and carry the 1e5 viscosity and
//! the density jumps without any rediscretisation (see [`super::multigrid`] for the
//! measurements that chose Galerkin).
//!
//! Measured in `benches/flow_forest_multigrid.rs` (axisymmetric drop on a solid, ρ
//! ratio 10, μ ratio 1e5, 2 × 2 roots of 16² cells refined 0–4 times around the
//! interfaces, 1 024 to 89 344 cells, 2 symmetric Gauss–Seidel sweeps, to 1e-8):
//! 6–8 pressure and 10–15 viscous iterations, nearly independent of the level (with
//! the lexicographic smoother, the default; on 80 steps of the main job the
//! multicolour one took 7.50 viscous and 5.00 pressure iterations per solve against
//! 7.53 and 5.00, `onsager run --stats`).
//!
//! The prolongations are built once per forest; a new coefficient field (ρ, μ, Δt)
//! only recomputes the Galerkin products ([`CompositeMultigrid::update`]); each solve
//! returns its iteration count.

use super::forest_mac::{CompositeGrid, Slot};
use super::multigrid::{pcg, Multigrid, MultigridOptions, SolveStats, Unknowns};
use super::sparse::CsrMatrix;
use crate::mesh::Partition;

/// The prolongation of cell values from `coarse = fine.coarsen()` to `fine`.
pub fn cell_prolongation(fine: &CompositeGrid, coarse: &CompositeGrid) -> CsrMatrix {
    let mut triplets = Vec::new();
    for (k, cell) in fine.cells().iter().enumerate() {
        if let Some(c) = coarse.find_cell(cell.depth, cell.index) {
            triplets.push((k, c, 1.0));
            continue;
        }
        let d = cell.depth - 1;
        let parent = cell.index.map(|x| x >> 1);
        let pc = coarse
            .find_cell(d, parent)
            .expect("the parent of a coarsened cell is a coarse leaf");
        let toward = cell.index.map(|x| if x & 1 == 1 { 1 } else { -1 });
        let neighbour = |s0: i64, s1: i64| {
            coarse.find_cell(d, [parent[0] + s0 * toward[0], parent[1] + s1 * toward[1]])
        };
        match (neighbour(1, 0), neighbour(0, 1), neighbour(1, 1)) {
            (Some(n0), Some(n1), Some(n01)) => {
                triplets.extend([
                    (k, pc, 9.0 / 16.0),
                    (k, n0, 3.0 / 16.0),
                    (k, n1, 3.0 / 16.0),
                    (k, n01, 1.0 / 16.0),
                ]);
            }
            (Some(n0), Some(n1), None) => triplets.extend([
                (k, pc, 10.0 / 16.0),
                (k, n0, 3.0 / 16.0),
                (k, n1, 3.0 / 16.0),
            ]),
            (Some(n), None, _) | (None, Some(n), _) => {
                triplets.extend([(k, pc, 0.75), (k, n, 0.25)])
            }
            (None, None, _) => triplets.push((k, pc, 1.0)),
        }
    }
    CsrMatrix::from_triplets(fine.cell_count(), coarse.cell_count(), triplets)
}

/// The prolongation of face velocities from `coarse = fine.coarsen()` to `fine`.
pub fn face_prolongation(fine: &CompositeGrid, coarse: &CompositeGrid) -> CsrMatrix {
    let mut triplets = Vec::new();
    for (k, face) in fine.faces().iter().enumerate() {
        let (a, d, f) = (face.axis, face.depth, face.index);
        if let Some(c) = coarse.find_face(a, d, f) {
            triplets.push((k, c, 1.0));
            continue;
        }
        let o = 1 - a;
        let dc = d - 1;
        let along: Vec<(f64, i64)> = if f[a] & 1 == 0 {
            vec![(1.0, f[a] >> 1)]
        } else {
            vec![(0.5, f[a] >> 1), (0.5, (f[a] >> 1) + 1)]
        };
        let t = f[o] >> 1;
        let t_other = if f[o] & 1 == 1 { t + 1 } else { t - 1 };
        for &(wa, fa) in &along {
            let at = |tt: i64| {
                let mut fc = [0; 2];
                fc[a] = fa;
                fc[o] = tt;
                coarse.find_face(a, dc, fc)
            };
            // A wall or axis face is zero: its weight is dropped.
            let Some(main) = at(t) else { continue };
            match at(t_other) {
                Some(other) => triplets.extend([(k, main, 0.75 * wa), (k, other, 0.25 * wa)]),
                None => triplets.push((k, main, wa)),
            }
        }
    }
    CsrMatrix::from_triplets(fine.velocity_len(), coarse.velocity_len(), triplets)
}

/// The composite grids of the hierarchy, finest first, down to at most
/// `coarsest_unknowns` unknowns of the given kind or until no coarsening remains.
pub fn hierarchy(
    grid: &CompositeGrid,
    unknowns: Unknowns,
    options: MultigridOptions,
) -> Vec<CompositeGrid> {
    let size = |g: &CompositeGrid| match unknowns {
        Unknowns::Cells => g.cell_count(),
        Unknowns::FaceVelocity => g.velocity_len(),
    };
    let mut grids = vec![grid.clone()];
    while size(grids.last().expect("finest")) > options.coarsest_unknowns {
        match grids.last().expect("finest").coarsen() {
            Some(c) => grids.push(c),
            None => break,
        }
    }
    grids
}

/// Where each part's unknowns start when the leaves the grid was built from are split
/// by `leaves` (`starts[p]..starts[p + 1]` are part `p`'s rows, `p` in rank order):
/// the cells are in leaf order, so part `p` owns its leaves' cells; a face is emitted
/// with its finer cell (the high cell between equal depths) and the faces are in the
/// order of their emitting cells, so part `p` owns the faces of its cells — the
/// velocity rows of a rank are those of its blocks, as its pressure rows are.
pub fn unknown_starts(grid: &CompositeGrid, leaves: &Partition, unknowns: Unknowns) -> Vec<usize> {
    let cells = grid.cells();
    let per_leaf = cells.len() / leaves.leaves().max(1);
    assert_eq!(
        per_leaf * leaves.leaves(),
        cells.len(),
        "the partition is of the leaves the grid was built from"
    );
    let cell_part = |k: usize| leaves.owner(k / per_leaf);
    let owners: Vec<usize> = match unknowns {
        Unknowns::Cells => (0..cells.len()).map(cell_part).collect(),
        Unknowns::FaceVelocity => grid
            .faces()
            .iter()
            .map(|f| {
                let emitter = if cells[f.minus].depth > cells[f.plus].depth {
                    f.minus
                } else {
                    f.plus
                };
                cell_part(emitter)
            })
            .collect(),
    };
    assert!(
        owners.windows(2).all(|w| w[0] <= w[1]),
        "the unknowns are in the order of their leaves"
    );
    let parts = leaves.ranges().len();
    (0..=parts)
        .map(|p| owners.partition_point(|&o| o < p))
        .collect()
}

/// A multigrid hierarchy over the forest, with the Krylov solve it preconditions.
#[derive(Clone, Debug)]
pub struct CompositeMultigrid {
    multigrid: Multigrid,
    options: MultigridOptions,
    depths: Vec<u8>,
}

impl CompositeMultigrid {
    /// Build the prolongations of `grid`'s hierarchy and the Galerkin operators of the
    /// fine operator `a`.
    pub fn new(
        grid: &CompositeGrid,
        a: &CsrMatrix,
        unknowns: Unknowns,
        options: MultigridOptions,
    ) -> Self {
        let grids = hierarchy(grid, unknowns, options);
        let prolongations = grids
            .windows(2)
            .map(|w| match unknowns {
                Unknowns::Cells => cell_prolongation(&w[0], &w[1]),
                Unknowns::FaceVelocity => face_prolongation(&w[0], &w[1]),
            })
            .collect();
        Self {
            multigrid: Multigrid::from_prolongations(a, prolongations, options),
            options,
            depths: grids.iter().map(CompositeGrid::max_depth).collect(),
        }
    }

    /// Recompute the Galerkin operators for a new fine operator on the same forest.
    pub fn update(&mut self, a: &CsrMatrix) {
        self.multigrid.update(a);
    }

    /// A new fine operator of the same pattern for the finest level only
    /// ([`Multigrid::update_finest`]).
    pub fn update_finest(&mut self, a: &CsrMatrix) {
        self.multigrid.update_finest(a);
    }

    /// Unknowns per level, finest first.
    pub fn level_sizes(&self) -> Vec<usize> {
        self.multigrid.level_sizes()
    }

    /// Deepest cell depth per level, finest first.
    pub fn level_depths(&self) -> &[u8] {
        &self.depths
    }

    /// The V-cycle as a preconditioner.
    pub fn preconditioner(&self) -> &Multigrid {
        &self.multigrid
    }

    /// Solve `A x = b` by multigrid-preconditioned CG from the initial guess `x`, to
    /// `‖b − A x‖ ≤ tol ‖b‖` (on `1^⊥` when the constants are the null space).
    pub fn solve(
        &self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
        tol: f64,
        max_iterations: usize,
    ) -> SolveStats {
        pcg(
            a,
            b,
            x,
            &self.multigrid,
            tol,
            max_iterations,
            self.options.constant_null_space,
        )
    }
}

/// Whether every pair of face-adjacent leaf cells differs by at most one depth (the
/// cell form of the forest's 2:1 balance), checked by brute force.
pub fn is_balanced(grid: &CompositeGrid) -> bool {
    grid.cells().iter().all(|c| {
        (0..2).all(|a| {
            [-1i64, 1].iter().all(|&s| {
                let mut q = c.index;
                q[a] += s;
                match grid.slot(c.depth, q) {
                    Slot::Outside | Slot::Same(_) => true,
                    Slot::Coarser(id) => grid.cells()[id].depth + 1 == c.depth,
                    Slot::Finer => {
                        let q2 = q.map(|x| 2 * x);
                        grid.find_cell(c.depth + 1, q2).is_some()
                    }
                }
            })
        })
    })
}

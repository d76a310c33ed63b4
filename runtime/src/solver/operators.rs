//! The semi-discrete right-hand side of a model on a block forest, block by block:
//! `μ_k = ∂f/∂ψ_k − (1/V) Σ_faces ±A (∂f/∂∇ψ_k)·n`, then
//! `∂ψ_k/∂t = −M_k μ_k − (1/V) Σ_faces ±A J_k·n + s_k(x, t)`, with face values the
//! mean of the two side values, the normal face gradient the two-point difference
//! `(ψ_i − ψ_{i−1})/Δx` and the transverse face gradient the mean of the two cells'
//! centre gradients `(ψ_{i+1} − ψ_{i−1})/(2Δx)`. Point kernels are evaluated at cell
//! volume centroids and at face centres (the centroid of the upper cell moved onto
//! the face).
//!
//! Every block is swept with structured loops over its interior, reading its ghost
//! layers ([`GhostPlan`] of [`crate::mesh`], the values of [`crate::mesh::fill_ghosts`] with every field
//! even across walls and the axis), filled by [`GhostPlan::fill_each`] in the task
//! that then computes the block, while its lines are in cache; centre
//! gradients are taken on the interior and its first ghost ring, and the potentials'
//! ghosts are filled before `∇μ`. Walls and the symmetry axis have zero normal flux
//! (the natural boundary condition `n·∂f/∂∇ψ = 0`, `n·J = 0`). On a coarse–fine face
//! the coarse block's flux `A Φ` is replaced by the sum of the fine blocks' fluxes
//! through the faces covering it (refluxing), for the gradient-energy flux and the
//! conserved flux alike, so `Σ V ∂ψ/∂t` telescopes to round-off. Each block's result
//! is computed by one task, so nothing depends on the thread count.
//!
//! A model with generated block sweeps ([`Model::has_block_sweeps`]) has every
//! block whose faces are all walls, the axis or same-level neighbours evaluated by
//! its sweeps (the same discretisation, equal to the point path to the sign of a
//! zero; [`RhsPath::Point`] forces the point path, its slow twin); blocks on a
//! coarse–fine interface, on either side, keep the point path, which stores the
//! face fluxes the refluxing reads. In [`rates`] the swept blocks have only the
//! ghosts their sweeps read filled ([`Model::sweep_reach`], a plan restricted
//! once per forest and model, [`GhostPlan::restricted`]): for a five-point
//! stencil one layer without corners instead of the whole two-layer ring.

use crate::mesh::{
    BlockData, BlockGeometry, BlockId, BlockLayout, Boundary, Face, Forest, GhostPlan, GhostReach,
    IBox, IVec, Neighbour, Parity, Side,
};
use crate::model::{FieldKind, Model, Point, SweepBlock, SweepReach};
use rayon::prelude::*;
use std::collections::BTreeSet;
use std::ops::Range;
use std::sync::Arc;

/// Largest number of independent fields the point-kernel stack arrays hold.
pub const MAX_FIELDS: usize = 32;

/// An optional manufactured source `s(x, t)`, written per field into `out`.
pub type Source<const D: usize> = dyn Fn([f64; D], f64, &mut [f64]) + Send + Sync;

/// What lies across one face of a leaf, as the operator needs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaceRole {
    /// A wall or the symmetry axis: zero normal flux.
    Boundary,
    /// A leaf of the same level (possibly itself, periodic).
    Same,
    /// A coarser leaf: this block is the fine side.
    Coarser,
    /// Finer leaves: this block's fluxes there are refluxed.
    Finer,
}

/// One coarse cell face on a coarse–fine interface: where its flux lives in the
/// coarse block and where the covering fine fluxes live.
#[derive(Clone, Debug, PartialEq)]
struct RefluxFace {
    axis: usize,
    /// Index of the coarse face within its axis' face array.
    coarse: usize,
    /// `(fine leaf, index of the fine face within its axis' face array)`.
    fine: Vec<(usize, usize)>,
}

/// One fine face flux on a coarse–fine face between an evaluated leaf and another
/// (another rank's).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct FluxLink {
    /// The other side's leaf: the fine leaf of a flux read, the coarse leaf of a
    /// flux sent.
    pub foreign_leaf: usize,
    /// The flux array holding it: a foreign slot (`owned + j`) when read, an owned
    /// slot when sent.
    pub slot: usize,
    /// The flux's index in that array, `(axis · n + k) · faces + face`.
    pub index: usize,
}

/// What a right-hand side evaluated on some leaves (one rank's) needs from the
/// others: the ghost fill of the evaluated blocks, and on the coarse–fine faces
/// between them the fine leaves' face fluxes, sent to the coarse side.
pub(crate) trait Exchange<const D: usize> {
    /// The halo of the evaluated blocks `data` for components `comps`: the blocks
    /// of the other leaves whose interior cells the workspace's plan over slots
    /// reads (slot `data.len() + j` is the `j`-th), their values for `comps`
    /// received from their owners (none for the whole forest).
    fn halo(&mut self, data: &[BlockData<D>], comps: &[(usize, Parity)]) -> &[BlockData<D>];

    /// Sends the face fluxes of `own` (the evaluated blocks' flux arrays) that
    /// the workspace's `flux_sends` list and sets those its `flux_reads` list in
    /// `foreign` (the foreign fine leaves' flux arrays).
    fn fine_fluxes(&mut self, own: &[&[f64]], foreign: &mut [Vec<f64>]);
}

/// The whole forest evaluated in one place: no halo, nothing foreign.
struct Whole;

impl<const D: usize> Exchange<D> for Whole {
    fn halo(&mut self, _data: &[BlockData<D>], _comps: &[(usize, Parity)]) -> &[BlockData<D>] {
        &[]
    }

    fn fine_fluxes(&mut self, _own: &[&[f64]], foreign: &mut [Vec<f64>]) {
        debug_assert!(foreign.is_empty(), "the whole forest has no foreign leaves");
    }
}

/// Which implementation evaluates the right-hand side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RhsPath {
    /// The model's generated block sweeps where it has them and the block is
    /// uniform around; the point kernels elsewhere.
    #[default]
    Sweep,
    /// The point kernels everywhere (the slow twin).
    Point,
}

/// The metric of one block in the per-index form of [`SweepBlock`], each value
/// the one [`BlockGeometry`] gives the cells and faces.
#[derive(Clone, Debug)]
struct SweepMetric<const D: usize> {
    extent: [Vec<f64>; D],
    centroid: [Vec<f64>; D],
    face: [Vec<f64>; D],
    radial: Vec<f64>,
}

impl<const D: usize> SweepMetric<D> {
    fn new(geom: &BlockGeometry<D>) -> Self {
        let n = geom.n as i64;
        let along = |a: usize, i: i64| IVec::<D>::unit(a, i);
        SweepMetric {
            extent: std::array::from_fn(|a| {
                (0..n)
                    .map(|i| geom.cell_hi(along(a, i))[a] - geom.cell_lo(along(a, i))[a])
                    .collect()
            }),
            centroid: std::array::from_fn(|a| {
                (0..n).map(|i| geom.cell_centroid(along(a, i))[a]).collect()
            }),
            face: std::array::from_fn(|a| (0..=n).map(|i| geom.cell_lo(along(a, i))[a]).collect()),
            // As `Geometry::cell_volume` forms it: (r_hi − r_lo)|r_hi + r_lo|/2.
            radial: (0..n)
                .map(|i| {
                    let (lo, hi) = (geom.cell_lo(along(0, i))[0], geom.cell_hi(along(0, i))[0]);
                    0.5 * (hi - lo) * (hi + lo).abs()
                })
                .collect(),
        }
    }

    fn block<'a>(
        &'a self,
        layout: BlockLayout<D>,
        geom: &BlockGeometry<D>,
        roles: &[FaceRole; 12],
    ) -> SweepBlock<'a, D> {
        SweepBlock {
            n: layout.n,
            cells: layout.cells_with_ghosts(),
            first: layout.offset(IVec([0; D])),
            strides: std::array::from_fn(|a| layout.stride(a)),
            inv_dx: std::array::from_fn(|a| 1.0 / geom.dx[a]),
            half_inv_dx: std::array::from_fn(|a| 0.5 / geom.dx[a]),
            zero_flux: std::array::from_fn(|a| {
                [
                    roles[2 * a] == FaceRole::Boundary,
                    roles[2 * a + 1] == FaceRole::Boundary,
                ]
            }),
            geometry: geom.geometry,
            extent: std::array::from_fn(|a| &self.extent[a][..]),
            centroid: std::array::from_fn(|a| &self.centroid[a][..]),
            face: std::array::from_fn(|a| &self.face[a][..]),
            radial: &self.radial,
        }
    }
}

/// Per-block scratch of one right-hand-side evaluation.
#[derive(Clone, Debug)]
struct BlockScratch<const D: usize> {
    /// Centre gradients of ψ, `[k · cells + offset]`.
    grad: Vec<[f64; D]>,
    /// Centre gradients of μ.
    grad_mu: Vec<[f64; D]>,
    /// Face fluxes `A F·n`, `[(axis · n + k) · faces + face]`.
    flux: Vec<f64>,
    /// Refluxed coarse values, `[entry · n + k]`.
    reflux: Vec<f64>,
    /// Row buffers of a block sweep.
    rows: Vec<f64>,
}

/// Scratch arrays of the right-hand side on one forest and the forest's face
/// topology; built once per mesh (rebuilt on regrid).
#[derive(Clone, Debug)]
pub struct Workspace<const D: usize> {
    n: usize,
    layout: BlockLayout<D>,
    /// Metric of each leaf.
    pub geometry: Vec<BlockGeometry<D>>,
    /// Per leaf, `(volume, centroid)` of every interior cell in [`IBox::iter`] order.
    cell_metric: Vec<Vec<(f64, [f64; D])>>,
    /// Per leaf, `(area, kernel point)` of every face, axis after axis, each in
    /// [`IBox::iter`] order of [`face_box`].
    face_metric: Vec<Vec<(f64, [f64; D])>>,
    /// `roles[block][2 · axis + side]`.
    pub roles: Vec<[FaceRole; 12]>,
    reflux: Vec<Vec<RefluxFace>>,
    /// The flux arrays of the other ranks' fine leaves whose face fluxes the owned
    /// coarse blocks reflux, in leaf order (flux slot `owned + j`), set on the
    /// faces refluxing reads.
    foreign_flux: Vec<Vec<f64>>,
    /// The foreign fine fluxes the owned coarse blocks read.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub(crate) flux_reads: Vec<FluxLink>,
    /// The owned fine fluxes coarse blocks elsewhere read.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub(crate) flux_sends: Vec<FluxLink>,
    scratch: Vec<BlockScratch<D>>,
    /// Potentials μ: after [`potentials`], and after [`rates`] of a model with
    /// conserved fields (ghosts filled, on the swept blocks those the sweep reads);
    /// after [`rates`] of a model without, only on the blocks of the point path
    /// (the fused sweep keeps μ in registers).
    pub potential: Vec<BlockData<D>>,
    /// The compiled ghost fill of the forest.
    pub ghosts: GhostPlan<D>,
    /// Per-block buffers of the ghost fill.
    pub ghost_scratch: Vec<Vec<f64>>,
    /// Per leaf, the metric as the block sweeps read it.
    sweep_metric: Vec<SweepMetric<D>>,
    /// Which implementation [`rates`] and [`potentials`] use.
    pub path: RhsPath,
    /// The ghost plans of [`rates`] on the swept blocks, derived from `ghosts`.
    sweep_ghosts: Option<SweepGhosts<D>>,
}

/// `ghosts` restricted on the swept blocks to a model's [`SweepReach`], of the
/// state and of the potentials, with what it was derived from.
#[derive(Clone, Debug)]
struct SweepGhosts<const D: usize> {
    /// `(ghosts.id(), reach, swept)`.
    key: (u64, SweepReach, Vec<bool>),
    state: Arc<GhostPlan<D>>,
    potential: Arc<GhostPlan<D>>,
}

/// The faces normal to `axis` bounding interior cells: `[0, n]` along `axis`, `[0, n)`
/// across.
pub fn face_box<const D: usize>(layout: BlockLayout<D>, axis: usize) -> IBox<D> {
    let mut b = layout.interior();
    b.hi.0[axis] += 1;
    b
}

fn faces_per_axis<const D: usize>(layout: BlockLayout<D>) -> usize {
    (layout.n + 1) * layout.n.pow(D as u32 - 1)
}

/// What lies across every face of every leaf.
pub fn face_roles<const D: usize>(forest: &Forest<D>) -> Vec<[FaceRole; 12]> {
    assert!(D <= 6, "at most 6 dimensions");
    forest
        .ids()
        .map(|id| {
            let mut r = [FaceRole::Boundary; 12];
            for face in Face::all::<D>() {
                r[2 * face.axis + face.side.index()] = match forest.face_neighbour(id, face) {
                    Neighbour::Boundary(Boundary::Wall | Boundary::SymmetryAxis) => {
                        FaceRole::Boundary
                    }
                    Neighbour::Boundary(Boundary::Periodic) | Neighbour::Same(_) => FaceRole::Same,
                    Neighbour::Coarser(_) => FaceRole::Coarser,
                    Neighbour::Finer(_) => FaceRole::Finer,
                };
            }
            r
        })
        .collect()
}

impl<const D: usize> Workspace<D> {
    /// Sized for `forest` and `n` fields.
    ///
    /// # Panics
    /// If `n > MAX_FIELDS`.
    pub fn new(forest: &Forest<D>, n: usize) -> Self {
        Self::for_leaves(forest, n, 0..forest.len(), GhostPlan::new(forest))
    }

    /// Sized for the leaves `owned` of `forest` alone (one rank's: every per-leaf
    /// array is indexed by `leaf − owned.start`), with `ghosts` the ghost plan of
    /// those leaves over slots ([`GhostPlan::for_leaves`]). The coarse–fine faces
    /// between owned and other leaves are listed as [`FluxLink`]s, in the order of
    /// [`Forest::coarse_fine_faces`], field by field, fine face by fine face.
    ///
    /// # Panics
    /// If `n > MAX_FIELDS` or `owned` is not a range of leaves.
    pub(crate) fn for_leaves(
        forest: &Forest<D>,
        n: usize,
        owned: Range<usize>,
        ghosts: GhostPlan<D>,
    ) -> Self {
        assert!(n <= MAX_FIELDS, "at most {MAX_FIELDS} fields");
        assert!(owned.end <= forest.len(), "owned leaves outside the forest");
        let layout = forest.layout();
        let nf = faces_per_axis(layout);
        let faces = forest.coarse_fine_faces();
        let foreign_fine: Vec<usize> = faces
            .iter()
            .filter(|cf| owned.contains(&cf.coarse.0))
            .flat_map(|cf| cf.fine.iter().map(|(fid, _)| fid.0))
            .filter(|leaf| !owned.contains(leaf))
            .collect::<BTreeSet<usize>>()
            .into_iter()
            .collect();
        let slot = |leaf: usize| -> usize {
            if owned.contains(&leaf) {
                leaf - owned.start
            } else {
                owned.len()
                    + foreign_fine
                        .binary_search(&leaf)
                        .expect("every foreign fine leaf is listed")
            }
        };
        let mut reflux: Vec<Vec<RefluxFace>> = vec![Vec::new(); owned.len()];
        let (mut flux_reads, mut flux_sends) = (Vec::new(), Vec::new());
        for cf in &faces {
            let a = cf.face.axis;
            let fb = face_box(layout, a);
            let fine: Vec<(usize, usize)> = cf
                .fine
                .iter()
                .map(|&(fid, cell)| {
                    let f = match cf.face.side {
                        Side::Hi => cell,
                        Side::Lo => cell + IVec::unit(a, 1),
                    };
                    (fid.0, fb.linear_index(f))
                })
                .collect();
            let coarse_owned = owned.contains(&cf.coarse.0);
            for k in 0..n {
                for &(leaf, f) in &fine {
                    let index = (a * n + k) * nf + f;
                    match (coarse_owned, owned.contains(&leaf)) {
                        (true, false) => flux_reads.push(FluxLink {
                            foreign_leaf: leaf,
                            slot: slot(leaf),
                            index,
                        }),
                        (false, true) => flux_sends.push(FluxLink {
                            foreign_leaf: cf.coarse.0,
                            slot: slot(leaf),
                            index,
                        }),
                        (true, true) | (false, false) => {}
                    }
                }
            }
            if !coarse_owned {
                continue;
            }
            let coarse_face = match cf.face.side {
                Side::Lo => cf.coarse_cell,
                Side::Hi => cf.coarse_cell + IVec::unit(a, 1),
            };
            reflux[cf.coarse.0 - owned.start].push(RefluxFace {
                axis: a,
                coarse: fb.linear_index(coarse_face),
                fine: fine.into_iter().map(|(leaf, f)| (slot(leaf), f)).collect(),
            });
        }
        let cells = layout.cells_with_ghosts();
        let scratch = reflux
            .iter()
            .map(|r| BlockScratch {
                grad: vec![[0.0; D]; n * cells],
                grad_mu: vec![[0.0; D]; n * cells],
                flux: vec![0.0; D * n * faces_per_axis(layout)],
                reflux: vec![0.0; r.len() * n],
                rows: Vec::new(),
            })
            .collect();
        let geometry: Vec<BlockGeometry<D>> =
            owned.clone().map(|b| forest.geometry(BlockId(b))).collect();
        let cell_metric = geometry
            .iter()
            .map(|g| {
                layout
                    .interior()
                    .iter()
                    .map(|c| (g.cell_volume(c), g.cell_centroid(c)))
                    .collect()
            })
            .collect();
        let face_metric = geometry
            .iter()
            .map(|g| {
                (0..D)
                    .flat_map(|a| {
                        face_box(layout, a)
                            .iter()
                            .map(move |i| (g.face_area(i, a), face_point(g, i, a)))
                    })
                    .collect()
            })
            .collect();
        let sweep_metric = geometry.iter().map(SweepMetric::new).collect();
        Workspace {
            n,
            layout,
            geometry,
            cell_metric,
            face_metric,
            roles: face_roles(forest)[owned.clone()].to_vec(),
            reflux,
            foreign_flux: vec![vec![0.0; D * n * nf]; foreign_fine.len()],
            flux_reads,
            flux_sends,
            scratch,
            potential: vec![BlockData::zeros(layout, n); owned.len()],
            ghosts,
            ghost_scratch: vec![Vec::new(); owned.len()],
            sweep_metric,
            path: RhsPath::default(),
            sweep_ghosts: None,
        }
    }
}

/// The parities of `n` fields for [`crate::mesh::fill_ghosts`]: all even.
pub fn even_components(n: usize) -> Vec<(usize, Parity)> {
    (0..n).map(|k| (k, Parity::EVEN)).collect()
}

/// The point where the kernels are evaluated on face `i` (low face of cell `i`)
/// normal to `axis`: the cell centroid moved onto the face.
#[inline]
pub fn face_point<const D: usize>(geom: &BlockGeometry<D>, i: IVec<D>, axis: usize) -> [f64; D] {
    let mut x = geom.cell_centroid(i);
    x[axis] = geom.cell_lo(i)[axis];
    x
}

/// Centre gradients `(u_{c+e} − u_{c−e})/(2Δx)` of every component of `u` on the
/// interior and its first ghost ring into `out` (`[k · cells + offset]`).
fn centre_gradients<const D: usize>(
    u: &BlockData<D>,
    geom: &BlockGeometry<D>,
    n: usize,
    out: &mut [[f64; D]],
) {
    let layout = u.layout();
    let cells = layout.cells_with_ghosts();
    let strides: [usize; D] = std::array::from_fn(|a| layout.stride(a));
    let inv: [f64; D] = std::array::from_fn(|a| 0.5 / geom.dx[a]);
    let ring = layout.interior().grow(1);
    for k in 0..n {
        let uk = u.component(k);
        let gk = &mut out[k * cells..(k + 1) * cells];
        for_rows(layout, ring, |o, len| {
            for o in o..o + len {
                for a in 0..D {
                    gk[o][a] = (uk[o + strides[a]] - uk[o - strides[a]]) * inv[a];
                }
            }
        });
    }
}

/// Calls `row(offset, len)` for every run of cells of `b` along axis 0, in
/// [`IBox::iter`] order.
#[inline]
pub(super) fn for_rows<const D: usize>(
    layout: BlockLayout<D>,
    b: IBox<D>,
    mut row: impl FnMut(usize, usize),
) {
    let mut rows = b;
    rows.hi.0[0] = rows.lo.0[0] + 1;
    let len = (b.hi.0[0] - b.lo.0[0]).max(0) as usize;
    for start in rows.iter() {
        row(layout.offset(start), len);
    }
}

/// The runs of cells of `b` along axis 0 in [`IBox::iter`] order: their common
/// length and each run's first cell with its offset.
#[inline]
fn rows_of<const D: usize>(
    layout: BlockLayout<D>,
    b: IBox<D>,
) -> (usize, impl Iterator<Item = (IVec<D>, usize)>) {
    let mut rows = b;
    rows.hi.0[0] = rows.lo.0[0] + 1;
    let len = (b.hi.0[0] - b.lo.0[0]).max(0) as usize;
    (len, rows.iter().map(move |s| (s, layout.offset(s))))
}

/// Face sample of component `k`: the mean value and the gradient (normal two-point,
/// transverse the mean of the two centre gradients) on the low face of the cell at
/// offset `hi` normal to `axis`.
#[inline(always)]
fn face_sample<const D: usize>(
    u: &[f64],
    grad: &[[f64; D]],
    lo: usize,
    hi: usize,
    axis: usize,
    inv_dx: f64,
) -> (f64, [f64; D]) {
    let mut g: [f64; D] = std::array::from_fn(|b| 0.5 * (grad[lo][b] + grad[hi][b]));
    g[axis] = (u[hi] - u[lo]) * inv_dx;
    (0.5 * (u[lo] + u[hi]), g)
}

/// Evaluates `$body` with the field count `$n` rebound to a constant for the common
/// counts, so the per-field loops of the sweeps inlined into it unroll and their
/// bounds checks fold (the same arithmetic for every count).
macro_rules! with_field_count {
    ($n:ident, $body:expr) => {
        match $n {
            1 => {
                let $n = 1;
                $body
            }
            2 => {
                let $n = 2;
                $body
            }
            3 => {
                let $n = 3;
                $body
            }
            4 => {
                let $n = 4;
                $body
            }
            _ => $body,
        }
    };
}

/// Which flux a face sweep evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FluxKind {
    /// `∂f/∂∇ψ` from ψ.
    GradientEnergy,
    /// The conserved flux from ψ and μ.
    Conserved,
}

/// The face fluxes `A F·n` of one block for every field into `flux`; zero on walls
/// and the axis.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn block_fluxes<const D: usize, M: Model<D>>(
    model: &M,
    kind: FluxKind,
    u: &BlockData<D>,
    grad: &[[f64; D]],
    mu: &BlockData<D>,
    grad_mu: &[[f64; D]],
    geom: &BlockGeometry<D>,
    face_metric: &[(f64, [f64; D])],
    roles: &[FaceRole; 12],
    n: usize,
    flux: &mut [f64],
) {
    let layout = u.layout();
    let cells = layout.cells_with_ghosts();
    let nf = faces_per_axis(layout);
    let mut value = [0.0; MAX_FIELDS];
    let mut g = [[0.0; D]; MAX_FIELDS];
    let mut pot = [0.0; MAX_FIELDS];
    let mut gpot = [[0.0; D]; MAX_FIELDS];
    let mut out = [[0.0; D]; MAX_FIELDS];
    for axis in 0..D {
        let s = layout.stride(axis);
        let inv_dx = 1.0 / geom.dx[axis];
        let top = layout.n as i64;
        let zero_lo = roles[2 * axis] == FaceRole::Boundary;
        let zero_hi = roles[2 * axis + 1] == FaceRole::Boundary;
        let mut first = 0;
        let (len, rows) = rows_of(layout, face_box(layout, axis));
        for (start, row) in rows {
            for j in 0..len {
                let f = first + j;
                let slot = |k: usize| (axis * n + k) * nf + f;
                let x = if axis == 0 {
                    start.0[0] + j as i64
                } else {
                    start.0[axis]
                };
                if (zero_lo && x == 0) || (zero_hi && x == top) {
                    for k in 0..n {
                        flux[slot(k)] = 0.0;
                    }
                    continue;
                }
                let hi = row + j;
                let lo = hi - s;
                for k in 0..n {
                    let r = k * cells..(k + 1) * cells;
                    (value[k], g[k]) =
                        face_sample(u.component(k), &grad[r.clone()], lo, hi, axis, inv_dx);
                    if kind == FluxKind::Conserved {
                        (pot[k], gpot[k]) =
                            face_sample(mu.component(k), &grad_mu[r], lo, hi, axis, inv_dx);
                    }
                }
                let (area, coord) = face_metric[axis * nf + f];
                let p = Point {
                    value: &value[..n],
                    grad: &g[..n],
                    potential: &pot[..n],
                    grad_potential: &gpot[..n],
                    coord,
                };
                match kind {
                    FluxKind::GradientEnergy => model.gradient_flux(&p, &mut out[..n]),
                    FluxKind::Conserved => model.conserved_flux(&p, &mut out[..n]),
                }
                for k in 0..n {
                    flux[slot(k)] = area * out[k][axis];
                }
            }
            first += len;
        }
    }
}

/// The refluxed coarse fluxes of every coarse–fine face of every block: the fine
/// face fluxes covering each coarse face added in face order, those of foreign
/// fine leaves received first.
fn gather_reflux<const D: usize>(ws: &mut Workspace<D>, x: &mut impl Exchange<D>) {
    let n = ws.n;
    let nf = faces_per_axis(ws.layout);
    {
        let own: Vec<&[f64]> = ws.scratch.iter().map(|s| &s.flux[..]).collect();
        x.fine_fluxes(&own, &mut ws.foreign_flux);
    }
    let fluxes: Vec<&[f64]> = ws
        .scratch
        .iter()
        .map(|s| &s.flux[..])
        .chain(ws.foreign_flux.iter().map(|f| &f[..]))
        .collect();
    let values: Vec<Vec<f64>> = ws
        .reflux
        .par_iter()
        .map(|entries| {
            let mut v = Vec::with_capacity(entries.len() * n);
            for e in entries {
                for k in 0..n {
                    let sum = e.fine.iter().fold(0.0, |acc, &(b, f)| {
                        acc + fluxes[b][(e.axis * n + k) * nf + f]
                    });
                    v.push(sum);
                }
            }
            v
        })
        .collect();
    for (s, v) in ws.scratch.iter_mut().zip(values) {
        s.reflux.copy_from_slice(&v);
    }
}

/// Writes the refluxed values into a coarse block's flux array.
fn apply_reflux<const D: usize>(
    entries: &[RefluxFace],
    scratch: &mut BlockScratch<D>,
    n: usize,
    nf: usize,
) {
    for (j, e) in entries.iter().enumerate() {
        for k in 0..n {
            scratch.flux[(e.axis * n + k) * nf + e.coarse] = scratch.reflux[j * n + k];
        }
    }
}

/// Positions of faces in a block's flux array.
struct FaceIndex<const D: usize> {
    /// `strides[axis][b]`: step of the face index per unit of coordinate `b`.
    strides: [[usize; D]; D],
    n: usize,
    nf: usize,
}

impl<const D: usize> FaceIndex<D> {
    fn new(layout: BlockLayout<D>, n: usize) -> Self {
        let strides = std::array::from_fn(|axis| {
            let shape = face_box(layout, axis).shape();
            let mut st = [0usize; D];
            let mut m = 1usize;
            for (b, s) in st.iter_mut().enumerate() {
                *s = m;
                m *= shape.0[b] as usize;
            }
            st
        });
        FaceIndex {
            strides,
            n,
            nf: faces_per_axis(layout),
        }
    }

    /// The index of the low face normal to each axis of cell `c` (its high face is
    /// `strides[axis][axis]` further on); along axis 0 every index steps by one.
    #[inline]
    fn low_faces(&self, c: IVec<D>) -> [usize; D] {
        std::array::from_fn(|axis| {
            let st = &self.strides[axis];
            (0..D).map(|b| c.0[b] as usize * st[b]).sum::<usize>()
        })
    }

    /// [`FaceIndex::divergence`] from the cell's [`FaceIndex::low_faces`].
    #[inline(always)]
    fn divergence_at(&self, flux: &[f64], k: usize, lo: [usize; D], volume: f64) -> f64 {
        let mut s = 0.0;
        for axis in 0..D {
            let base = (axis * self.n + k) * self.nf;
            s += flux[base + lo[axis] + self.strides[axis][axis]] - flux[base + lo[axis]];
        }
        s / volume
    }
}

/// Whether any field of the model has gradient energy / is conserved.
fn needs<const D: usize, M: Model<D>>(model: &M) -> (bool, bool) {
    let info = model.info();
    (
        info.fields.iter().any(|f| f.has_gradient_energy),
        info.fields.iter().any(|f| f.kind == FieldKind::Species),
    )
}

/// The potentials `μ_k = ∂f/∂ψ_k − (1/V) Σ_faces ±A (∂f/∂∇ψ_k)·n` of one block's
/// interior cells into `mu`, from its face fluxes (refluxed) and centre gradients.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn potential_cells<const D: usize, M: Model<D>>(
    model: &M,
    gradient_energy: bool,
    layout: BlockLayout<D>,
    n: usize,
    s: &BlockScratch<D>,
    ub: &BlockData<D>,
    cm: &[(f64, [f64; D])],
    mu: &mut BlockData<D>,
) {
    let cells = layout.cells_with_ghosts();
    let fi = FaceIndex::new(layout, n);
    let mut value = [0.0; MAX_FIELDS];
    let mut g = [[0.0; D]; MAX_FIELDS];
    let zeros = [0.0; MAX_FIELDS];
    let zgrad = [[0.0; D]; MAX_FIELDS];
    let mut out = [0.0; MAX_FIELDS];
    let mut ci = 0;
    let (len, rows) = rows_of(layout, layout.interior());
    for (start, row) in rows {
        let lo0 = fi.low_faces(start);
        for j in 0..len {
            let o = row + j;
            for k in 0..n {
                value[k] = ub.component(k)[o];
                g[k] = s.grad[k * cells + o];
            }
            let (v, coord) = cm[ci];
            ci += 1;
            let p = Point {
                value: &value[..n],
                grad: &g[..n],
                potential: &zeros[..n],
                grad_potential: &zgrad[..n],
                coord,
            };
            model.local_potential(&p, &mut out[..n]);
            let lo = lo0.map(|f| f + j);
            for (k, &local) in out[..n].iter().enumerate() {
                let div = if gradient_energy {
                    fi.divergence_at(&s.flux, k, lo, v)
                } else {
                    0.0
                };
                mu.component_mut(k)[o] = local - div;
            }
        }
    }
}

/// Which blocks the model's sweeps evaluate: none on [`RhsPath::Point`] or for a
/// model without sweeps, otherwise every block whose faces are all walls, the axis
/// or same-level neighbours (the others store the face fluxes refluxing reads).
fn swept_blocks<const D: usize, M: Model<D>>(model: &M, ws: &Workspace<D>) -> Vec<bool> {
    let on = match ws.path {
        RhsPath::Sweep => model.has_block_sweeps(),
        RhsPath::Point => false,
    };
    ws.roles
        .iter()
        .map(|r| {
            on && r[..2 * D].iter().all(|role| match role {
                FaceRole::Boundary | FaceRole::Same => true,
                FaceRole::Coarser | FaceRole::Finer => false,
            })
        })
        .collect()
}

/// The ghost plans of the state and of the potentials for [`rates`] with the
/// blocks `swept`: `ws.ghosts` restricted on those to the model's
/// [`Model::sweep_reach`] (built on first use and again whenever the plan, the
/// reach or the swept blocks change); `None` when no block is swept or the sweeps
/// read every ghost.
fn sweep_ghost_plans<const D: usize, M: Model<D>>(
    model: &M,
    ws: &mut Workspace<D>,
    swept: &[bool],
) -> Option<(Arc<GhostPlan<D>>, Arc<GhostPlan<D>>)> {
    let reach = model.sweep_reach();
    if reach == SweepReach::FULL || !swept.contains(&true) {
        return None;
    }
    let id = ws.ghosts.id();
    let current = ws
        .sweep_ghosts
        .as_ref()
        .is_some_and(|g| g.key.0 == id && g.key.1 == reach && g.key.2 == swept);
    if !current {
        let on = |r: GhostReach| {
            move |i: usize| match swept.get(i) {
                Some(true) => r,
                Some(false) | None => GhostReach::FULL,
            }
        };
        ws.sweep_ghosts = Some(SweepGhosts {
            state: Arc::new(ws.ghosts.restricted(on(reach.state))),
            potential: Arc::new(ws.ghosts.restricted(on(reach.potential))),
            key: (id, reach, swept.to_vec()),
        });
    }
    ws.sweep_ghosts
        .as_ref()
        .map(|g| (Arc::clone(&g.state), Arc::clone(&g.potential)))
}

/// Potentials `μ_k = ∂f/∂ψ_k − ∇·(∂f/∂∇ψ_k)` at every interior cell into
/// `ws.potential` (ghosts not filled). Fills the ghosts of `u` first; leaves the
/// centre gradients of ψ in the workspace for the blocks on the point path.
///
/// A block none of whose faces is refluxed has its potentials computed in the same
/// task as its gradients and fluxes, while they are in cache; the others after the
/// fine fluxes have been gathered. The arithmetic is the same either way.
pub fn potentials<const D: usize, M: Model<D>>(
    model: &M,
    forest: &Forest<D>,
    u: &mut [BlockData<D>],
    ws: &mut Workspace<D>,
) {
    debug_assert_eq!(u.len(), forest.len());
    let swept = swept_blocks(model, ws);
    fill_and_potentials(model, u, ws, None, &mut Whole, &swept, None);
}

/// The rates a fused sweep writes: the output blocks, the time and the source.
type FusedRates<'a, const D: usize> = (&'a mut [BlockData<D>], f64, Option<&'a Source<D>>);

/// [`potentials`], block by block filling the ghosts of `u` (by `ghosts`, or
/// `ws.ghosts` if `None`) and computing in one task ([`GhostPlan::fill_each`]):
/// on the blocks `swept`, the model's potential
/// sweep, or with `fused` (a model without conserved fields) its fused rate sweep
/// into the rate blocks (then μ is not stored there); the others' potentials by
/// the point kernels.
fn fill_and_potentials<const D: usize, M: Model<D>>(
    model: &M,
    u: &mut [BlockData<D>],
    ws: &mut Workspace<D>,
    ghosts: Option<&GhostPlan<D>>,
    x: &mut impl Exchange<D>,
    swept: &[bool],
    fused: Option<FusedRates<'_, D>>,
) {
    let n = ws.n;
    let layout = ws.layout;
    let nf = faces_per_axis(layout);
    let (gradient_energy, _) = needs(model);
    let (mut rate_of, time, source): (Vec<Option<&mut BlockData<D>>>, _, _) = match fused {
        Some((rate, time, source)) => (rate.iter_mut().map(Some).collect(), time, source),
        None => (u.iter().map(|_| None).collect(), 0.0, None),
    };
    let per_block = ws
        .potential
        .par_iter_mut()
        .zip(ws.scratch.par_iter_mut())
        .zip(ws.geometry.par_iter())
        .zip(ws.face_metric.par_iter())
        .zip(ws.roles.par_iter())
        .zip(ws.cell_metric.par_iter())
        .zip(ws.reflux.par_iter())
        .zip(ws.sweep_metric.par_iter())
        .zip(swept.par_iter())
        .zip(rate_of.par_iter_mut());
    let comps = even_components(n);
    let halo = x.halo(u, &comps);
    let ghosts = ghosts.unwrap_or(&ws.ghosts);
    ghosts.fill_each_with_halo(
        u,
        halo,
        &comps,
        per_block,
        |ub, (((((((((mu, s), geom), fm), roles), cm), entries), sm), &swept), rb)| {
            if swept {
                let b = sm.block(layout, geom, roles);
                match rb {
                    Some(rb) => {
                        let ran = model.sweep_rates(
                            &b,
                            ub.as_slice(),
                            None,
                            rb.as_mut_slice(),
                            &mut s.rows,
                        );
                        assert!(
                            ran,
                            "a model without conserved fields sweeps its rates fused"
                        );
                        add_source(layout, n, time, source, cm, rb);
                    }
                    None => {
                        let ran = model.sweep_potentials(
                            &b,
                            ub.as_slice(),
                            mu.as_mut_slice(),
                            &mut s.rows,
                        );
                        assert!(ran, "a model with block sweeps sweeps its potentials");
                    }
                }
                return;
            }
            centre_gradients(ub, geom, n, &mut s.grad);
            if gradient_energy {
                with_field_count!(
                    n,
                    block_fluxes(
                        model,
                        FluxKind::GradientEnergy,
                        ub,
                        &s.grad,
                        ub,
                        &s.grad,
                        geom,
                        fm,
                        roles,
                        n,
                        &mut s.flux,
                    )
                );
            }
            if !gradient_energy || entries.is_empty() {
                with_field_count!(
                    n,
                    potential_cells(model, gradient_energy, layout, n, s, ub, cm, mu)
                );
            }
        },
    );
    if !gradient_energy {
        return;
    }
    gather_reflux(ws, x);
    ws.potential
        .par_iter_mut()
        .zip(ws.scratch.par_iter_mut())
        .zip(u.par_iter())
        .zip(ws.cell_metric.par_iter())
        .zip(ws.reflux.par_iter())
        .filter(|(_, entries)| !entries.is_empty())
        .for_each(|((((mu, s), ub), cm), entries)| {
            apply_reflux(entries, s, n, nf);
            with_field_count!(
                n,
                potential_cells(model, gradient_energy, layout, n, s, ub, cm, mu)
            );
        });
}

/// The rates `∂ψ_k/∂t = −M_k μ_k − (1/V) Σ_faces ±A J_k·n + s_k` of one block's
/// interior cells into `rb`, from its conserved face fluxes (refluxed) when
/// `conserved`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rate_cells<const D: usize, M: Model<D>>(
    model: &M,
    conserved: bool,
    layout: BlockLayout<D>,
    n: usize,
    time: f64,
    source: Option<&Source<D>>,
    s: &BlockScratch<D>,
    ub: &BlockData<D>,
    mb: &BlockData<D>,
    cm: &[(f64, [f64; D])],
    rb: &mut BlockData<D>,
) {
    let cells = layout.cells_with_ghosts();
    let fi = FaceIndex::new(layout, n);
    let mut value = [0.0; MAX_FIELDS];
    let mut g = [[0.0; D]; MAX_FIELDS];
    let mut pot = [0.0; MAX_FIELDS];
    let mut gpot = [[0.0; D]; MAX_FIELDS];
    let mut mob = [0.0; MAX_FIELDS];
    let mut src = [0.0; MAX_FIELDS];
    let mut ci = 0;
    let (len, rows) = rows_of(layout, layout.interior());
    for (start, row) in rows {
        let lo0 = fi.low_faces(start);
        for j in 0..len {
            let o = row + j;
            for k in 0..n {
                value[k] = ub.component(k)[o];
                g[k] = s.grad[k * cells + o];
                pot[k] = mb.component(k)[o];
                gpot[k] = if conserved {
                    s.grad_mu[k * cells + o]
                } else {
                    [0.0; D]
                };
            }
            let (v, x) = cm[ci];
            ci += 1;
            let p = Point {
                value: &value[..n],
                grad: &g[..n],
                potential: &pot[..n],
                grad_potential: &gpot[..n],
                coord: x,
            };
            model.allen_cahn_mobility(&p, &mut mob[..n]);
            if let Some(sf) = source {
                sf(x, time, &mut src[..n]);
            }
            let lo = lo0.map(|f| f + j);
            for k in 0..n {
                let div = if conserved {
                    fi.divergence_at(&s.flux, k, lo, v)
                } else {
                    0.0
                };
                rb.component_mut(k)[o] = -mob[k] * pot[k] - div + src[k];
            }
        }
    }
}

/// Adds the source `s(x, t)` at every interior cell of a swept block to its rates
/// (after the sweep: `(−M μ − ∇·J) + s`, the point path's order).
fn add_source<const D: usize>(
    layout: BlockLayout<D>,
    n: usize,
    time: f64,
    source: Option<&Source<D>>,
    cm: &[(f64, [f64; D])],
    rb: &mut BlockData<D>,
) {
    let Some(sf) = source else {
        return;
    };
    let mut src = [0.0; MAX_FIELDS];
    for (c, &(_, x)) in layout.interior().iter().zip(cm) {
        sf(x, time, &mut src[..n]);
        let o = layout.offset(c);
        for (k, &s) in src[..n].iter().enumerate() {
            rb.component_mut(k)[o] += s;
        }
    }
}

/// The rate `∂ψ/∂t` of every field at every interior cell into `rate` (one block per
/// leaf, `n` components; ghosts untouched). Fills the ghosts of `u`: all of them on
/// the blocks of the point path, on the swept blocks those the sweeps read
/// ([`Model::sweep_reach`]; the others keep their values).
///
/// As in [`potentials`], a block without refluxed faces has its rates computed in
/// the task that computes its conserved fluxes. For a model without conserved
/// fields, the swept blocks' potentials are computed in the fused rate sweep and
/// not stored in `ws.potential`.
pub fn rates<const D: usize, M: Model<D>>(
    model: &M,
    forest: &Forest<D>,
    u: &mut [BlockData<D>],
    time: f64,
    source: Option<&Source<D>>,
    ws: &mut Workspace<D>,
    rate: &mut [BlockData<D>],
) {
    debug_assert_eq!(u.len(), forest.len());
    rates_on(model, u, time, source, ws, &mut Whole, rate);
}

/// [`rates`] of the blocks `u` of the workspace's leaves (one rank's, see
/// [`Workspace::for_leaves`]), the ghosts and foreign fine fluxes brought by `x`:
/// the same operations as on the whole forest.
pub(crate) fn rates_on<const D: usize, M: Model<D>>(
    model: &M,
    u: &mut [BlockData<D>],
    time: f64,
    source: Option<&Source<D>>,
    ws: &mut Workspace<D>,
    x: &mut impl Exchange<D>,
    rate: &mut [BlockData<D>],
) {
    debug_assert_eq!(u.len(), ws.geometry.len());
    let n = ws.n;
    let layout = ws.layout;
    let nf = faces_per_axis(layout);
    let (_, conserved) = needs(model);
    let swept = swept_blocks(model, ws);
    let plans = sweep_ghost_plans(model, ws, &swept);
    let (state_ghosts, potential_ghosts) = match &plans {
        Some((s, p)) => (Some(&**s), Some(&**p)),
        None => (None, None),
    };
    if !conserved {
        fill_and_potentials(
            model,
            u,
            ws,
            state_ghosts,
            x,
            &swept,
            Some((&mut *rate, time, source)),
        );
        let u: &[BlockData<D>] = u;
        let mu = &ws.potential;
        rate.par_iter_mut()
            .zip(ws.scratch.par_iter_mut())
            .zip(u.par_iter())
            .zip(mu.par_iter())
            .zip(ws.cell_metric.par_iter())
            .zip(swept.par_iter())
            .filter(|(_, &swept)| !swept)
            .for_each(|(((((rb, s), ub), mb), cm), _)| {
                with_field_count!(
                    n,
                    rate_cells(model, false, layout, n, time, source, s, ub, mb, cm, rb)
                );
            });
        return;
    }
    fill_and_potentials(model, u, ws, state_ghosts, x, &swept, None);
    let u: &[BlockData<D>] = u;
    // The ghosts of μ, filled block by block in the task of its rates.
    let per_block = rate
        .par_iter_mut()
        .zip(ws.scratch.par_iter_mut())
        .zip(u.par_iter())
        .zip(ws.geometry.par_iter())
        .zip(ws.face_metric.par_iter())
        .zip(ws.roles.par_iter())
        .zip(ws.cell_metric.par_iter())
        .zip(ws.reflux.par_iter())
        .zip(ws.sweep_metric.par_iter())
        .zip(swept.par_iter());
    let comps = even_components(n);
    let halo = x.halo(&ws.potential, &comps);
    potential_ghosts.unwrap_or(&ws.ghosts).fill_each_with_halo(
        &mut ws.potential,
        halo,
        &comps,
        per_block,
        |mb, (((((((((rb, s), ub), geom), fm), roles), cm), entries), sm), &swept)| {
            if swept {
                let b = sm.block(layout, geom, roles);
                let ran = model.sweep_rates(
                    &b,
                    ub.as_slice(),
                    Some(mb.as_slice()),
                    rb.as_mut_slice(),
                    &mut s.rows,
                );
                assert!(ran, "a model with block sweeps sweeps its rates");
                add_source(layout, n, time, source, cm, rb);
                return;
            }
            centre_gradients(mb, geom, n, &mut s.grad_mu);
            with_field_count!(
                n,
                block_fluxes(
                    model,
                    FluxKind::Conserved,
                    ub,
                    &s.grad,
                    mb,
                    &s.grad_mu,
                    geom,
                    fm,
                    roles,
                    n,
                    &mut s.flux,
                )
            );
            if entries.is_empty() {
                with_field_count!(
                    n,
                    rate_cells(model, true, layout, n, time, source, s, ub, mb, cm, rb)
                );
            }
        },
    );
    gather_reflux(ws, x);
    let mu = &ws.potential;
    rate.par_iter_mut()
        .zip(ws.scratch.par_iter_mut())
        .zip(u.par_iter())
        .zip(mu.par_iter())
        .zip(ws.cell_metric.par_iter())
        .zip(ws.reflux.par_iter())
        .filter(|(_, entries)| !entries.is_empty())
        .for_each(|(((((rb, s), ub), mb), cm), entries)| {
            apply_reflux(entries, s, n, nf);
            with_field_count!(
                n,
                rate_cells(model, true, layout, n, time, source, s, ub, mb, cm, rb)
            );
        });
}

/// `Σ_c V_c g(block, c)` over the interiors, summed per block then in block order.
pub fn volume_sum<const D: usize>(
    forest: &Forest<D>,
    g: impl Fn(usize, IVec<D>) -> f64 + Sync,
) -> f64 {
    let partial: Vec<f64> = (0..forest.len())
        .into_par_iter()
        .map(|b| block_volume_sum(forest, b, |c| g(b, c)))
        .collect();
    partial.iter().sum()
}

/// `Σ_c V_c g(c)` over the interior of leaf `b`, in cell order: the per-block
/// partial of [`volume_sum`].
pub fn block_volume_sum<const D: usize>(
    forest: &Forest<D>,
    b: usize,
    g: impl Fn(IVec<D>) -> f64,
) -> f64 {
    let geom = forest.geometry(crate::mesh::BlockId(b));
    forest
        .layout()
        .interior()
        .iter()
        .fold(0.0, |acc, c| acc + geom.cell_volume(c) * g(c))
}

/// Whether block `roles` owns its face `i` normal to `axis` in the energy sum: every
/// face inside the block, the low block face unless across it lies a boundary or a
/// finer leaf, and the high block face only across a coarser leaf (each face of the
/// mesh is then counted once, coarse–fine faces on their fine side).
fn owns_face<const D: usize>(
    roles: &[FaceRole; 12],
    layout: BlockLayout<D>,
    axis: usize,
    i: IVec<D>,
) -> bool {
    let x = i.0[axis];
    if x == 0 {
        matches!(roles[2 * axis], FaceRole::Same | FaceRole::Coarser)
    } else if x == layout.n as i64 {
        roles[2 * axis + 1] == FaceRole::Coarser
    } else {
        true
    }
}

/// Total free energy `∫ f dV` of `u` (ghosts filled) in the discrete form whose
/// variation the potentials are: `Σ_c V_c f_bulk(ψ_c) + Σ_faces A Δx f_grad(ψ_f, n ∂_nψ)`,
/// with `f_grad = f − f_bulk` evaluated on each face with its normal gradient only
/// (so `κ|∇ψ|²/2` becomes the sum over axes of `κ (∂_aψ)²/2` on the faces normal to
/// `a`); walls and the axis carry no face term. On meshes without coarse–fine faces,
/// explicit Allen–Cahn and Cahn–Hilliard steps are discrete gradient flows of exactly
/// this quantity.
pub fn total_energy<const D: usize, M: Model<D>>(
    model: &M,
    forest: &Forest<D>,
    u: &[BlockData<D>],
    roles: &[[FaceRole; 12]],
) -> f64 {
    let partial: Vec<f64> = (0..forest.len())
        .into_par_iter()
        .map(|b| block_energy(model, forest, b, &u[b], &roles[b]))
        .collect();
    partial.iter().sum()
}

/// The free energy of leaf `b` with data `ub` (ghosts filled) and face roles
/// `roles`: its cells' bulk terms in cell order, then the face terms it owns, axis
/// by axis — the per-block partial of [`total_energy`].
pub fn block_energy<const D: usize, M: Model<D>>(
    model: &M,
    forest: &Forest<D>,
    b: usize,
    ub: &BlockData<D>,
    roles: &[FaceRole; 12],
) -> f64 {
    let n = model.info().fields.len();
    let layout = forest.layout();
    let geom = forest.geometry(crate::mesh::BlockId(b));
    let zeros = [0.0; MAX_FIELDS];
    let zgrad = [[0.0; D]; MAX_FIELDS];
    let mut value = [0.0; MAX_FIELDS];
    let mut g = [[0.0; D]; MAX_FIELDS];
    let mut e = 0.0;
    for c in layout.interior().iter() {
        let o = layout.offset(c);
        for (k, v) in value[..n].iter_mut().enumerate() {
            *v = ub.component(k)[o];
        }
        let p = Point {
            value: &value[..n],
            grad: &zgrad[..n],
            potential: &zeros[..n],
            grad_potential: &zgrad[..n],
            coord: geom.cell_centroid(c),
        };
        e += geom.cell_volume(c) * model.bulk_energy(&p);
    }
    for axis in 0..D {
        let s = layout.stride(axis);
        for i in face_box(layout, axis).iter() {
            if !owns_face(roles, layout, axis, i) {
                continue;
            }
            let hi = layout.offset(i);
            let lo = hi - s;
            for k in 0..n {
                let (a, z) = (ub.component(k)[lo], ub.component(k)[hi]);
                value[k] = 0.5 * (a + z);
                g[k] = [0.0; D];
                g[k][axis] = (z - a) / geom.dx[axis];
            }
            let p = Point {
                value: &value[..n],
                grad: &g[..n],
                potential: &zeros[..n],
                grad_potential: &zgrad[..n],
                coord: face_point(&geom, i, axis),
            };
            e += geom.face_area(i, axis)
                * geom.dx[axis]
                * (model.energy_density(&p) - model.bulk_energy(&p));
        }
    }
    e
}

//! The block forest: a grid of `roots[0] × … × roots[D−1]` level-0 blocks covering a
//! box, each refined as a 2^D-tree, whose leaves are kept in one vector sorted by
//! (root, Morton key) so any contiguous range of it is a compact piece of the domain
//! (the MPI partition). A leaf at level `l` is named by its global block coordinates
//! at that level, `c ∈ [0, roots · 2^l)`. The forest is topology and metric only:
//! it owns no field data (callers keep e.g. `Vec<BlockData<D>>` parallel to
//! [`Forest::leaves`]).

use super::block::BlockLayout;
use super::geometry::{BlockGeometry, Geometry};
use super::index::{morton_encode, neighbour_offsets, Face, IVec, Side, MAX_LEVEL};
use std::cmp::Ordering;
use std::fmt;
use std::ops::Range;

/// What lies beyond one side of the domain.
/// Serialised (run configurations) as `wall`, `symmetry` and `periodic`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// An impermeable wall: zero normal flux, `n·∇u = 0` (even mirror ghosts).
    Wall,
    /// The axis `r = 0` of an axisymmetric domain: even mirror ghosts for scalars,
    /// odd for the radial vector component.
    #[serde(rename = "symmetry")]
    SymmetryAxis,
    /// Wraps to the opposite side (must be set on both sides of the axis).
    Periodic,
}

/// The physical box, its boundaries and its metric.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Domain<const D: usize> {
    /// Low corner.
    #[serde(with = "serde_arrays")]
    pub lo: [f64; D],
    /// High corner.
    #[serde(with = "serde_arrays")]
    pub hi: [f64; D],
    /// `boundaries[axis][side.index()]`.
    #[serde(with = "serde_arrays")]
    pub boundaries: [[Boundary; 2]; D],
    /// Coordinate metric.
    pub geometry: Geometry,
}

mod serde_arrays {
    use serde::de::Error;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer, T: Serialize, const D: usize>(
        v: &[T; D],
        s: S,
    ) -> Result<S::Ok, S::Error> {
        v.as_slice().serialize(s)
    }

    pub fn deserialize<'de, De: Deserializer<'de>, T: Deserialize<'de>, const D: usize>(
        d: De,
    ) -> Result<[T; D], De::Error> {
        let v = Vec::<T>::deserialize(d)?;
        let n = v.len();
        v.try_into()
            .map_err(|_| De::Error::custom(format!("expected {D} entries, found {n}")))
    }
}

/// A malformed mesh description.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    /// The domain box is empty or not finite along an axis.
    EmptyDomain {
        /// The axis.
        axis: usize,
    },
    /// Periodic on one side of an axis only.
    HalfPeriodic {
        /// The axis.
        axis: usize,
    },
    /// Axisymmetric metric with `r < 0` in the domain.
    NegativeRadius,
    /// A symmetry axis somewhere other than `r = 0` of an axisymmetric domain.
    MisplacedSymmetryAxis {
        /// The axis.
        axis: usize,
        /// The side.
        side: Side,
    },
    /// No root block along an axis.
    NoRoots {
        /// The axis.
        axis: usize,
    },
    /// A block size that is odd or smaller than two ghost widths.
    BadBlockSize(usize),
    /// Leaves that do not tile the domain exactly, or violate 2:1 balance.
    Invariant(String),
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::EmptyDomain { axis } => {
                write!(f, "domain is empty or not finite along axis {axis}")
            }
            MeshError::HalfPeriodic { axis } => {
                write!(f, "axis {axis} is periodic on one side only")
            }
            MeshError::NegativeRadius => {
                write!(f, "axisymmetric domain reaches r < 0 (its low r must be ≥ 0)")
            }
            MeshError::MisplacedSymmetryAxis { axis, side } => write!(
                f,
                "symmetry axis on the {side:?} side of axis {axis}: only r = 0 of an axisymmetric domain may be one"
            ),
            MeshError::NoRoots { axis } => write!(f, "no root block along axis {axis}"),
            MeshError::BadBlockSize(n) => write!(
                f,
                "block size {n} must be even and at least {}",
                2 * super::block::GHOSTS
            ),
            MeshError::Invariant(s) => write!(f, "invalid forest: {s}"),
        }
    }
}

impl std::error::Error for MeshError {}

impl<const D: usize> Domain<D> {
    /// Checks the description.
    pub fn validate(&self) -> Result<(), MeshError> {
        for axis in 0..D {
            let ext = self.hi[axis] - self.lo[axis];
            if !(ext.is_finite() && ext > 0.0) {
                return Err(MeshError::EmptyDomain { axis });
            }
            let [lo, hi] = self.boundaries[axis];
            if (lo == Boundary::Periodic) != (hi == Boundary::Periodic) {
                return Err(MeshError::HalfPeriodic { axis });
            }
            for side in [Side::Lo, Side::Hi] {
                if self.boundaries[axis][side.index()] == Boundary::SymmetryAxis {
                    let at_axis = self.geometry == Geometry::Axisymmetric
                        && axis == 0
                        && side == Side::Lo
                        && self.lo[0] == 0.0;
                    if !at_axis {
                        return Err(MeshError::MisplacedSymmetryAxis { axis, side });
                    }
                }
            }
        }
        if self.geometry == Geometry::Axisymmetric && self.lo[0] < 0.0 {
            return Err(MeshError::NegativeRadius);
        }
        Ok(())
    }

    /// The boundary beyond `face`.
    pub fn boundary(&self, face: Face) -> Boundary {
        self.boundaries[face.axis][face.side.index()]
    }
}

/// A block of the 2^D-tree: its level and global block coordinates at that level.
///
/// Ordered by root (axis D−1 slowest, axis 0 fastest), then by the Morton key of its
/// position inside the root, then by level (an ancestor before its descendants), so
/// the leaves of a forest sorted by key are in space-filling-curve order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct BlockKey<const D: usize> {
    /// Refinement level (0 for a root block).
    pub level: u8,
    /// Global block coordinates at `level`.
    pub coords: IVec<D>,
}

impl<const D: usize> BlockKey<D> {
    /// Root block `coords`.
    pub fn root(coords: IVec<D>) -> Self {
        BlockKey { level: 0, coords }
    }

    /// The root block containing this one.
    pub fn root_coords(&self) -> IVec<D> {
        self.coords.coarsen(self.level as u32)
    }

    /// The parent (`None` for a root).
    pub fn parent(&self) -> Option<Self> {
        (self.level > 0).then(|| BlockKey {
            level: self.level - 1,
            coords: self.coords.parent(),
        })
    }

    /// Child `b ∈ [0, 2^D)` (bit `a` of `b` = offset along axis `a`).
    pub fn child(&self, b: usize) -> Self {
        BlockKey {
            level: self.level + 1,
            coords: self.coords.child(b),
        }
    }

    /// The 2^D children in Morton order.
    pub fn children(&self) -> impl Iterator<Item = Self> + '_ {
        (0..1usize << D).map(move |b| self.child(b))
    }

    /// The ancestor at `level ≤ self.level`.
    pub fn ancestor(&self, level: u8) -> Self {
        BlockKey {
            level,
            coords: self.coords.coarsen((self.level - level) as u32),
        }
    }

    /// Whether `self` is `other` or one of its ancestors.
    pub fn is_ancestor_or_self(&self, other: &Self) -> bool {
        self.level <= other.level && other.ancestor(self.level) == *self
    }

    /// Morton key of the position inside the root at [`MAX_LEVEL`] resolution (the
    /// slow twin of the ordering, which compares without interleaving).
    pub fn morton(&self) -> u64 {
        let local = self.coords - self.root_coords().refine(self.level as u32);
        let shifted = local.refine((MAX_LEVEL - self.level) as u32);
        morton_encode::<D>(shifted.0.map(|c| c as u32))
    }
}

impl<const D: usize> Ord for BlockKey<D> {
    fn cmp(&self, other: &Self) -> Ordering {
        let (ra, rb) = (self.root_coords(), other.root_coords());
        for a in (0..D).rev() {
            match ra.0[a].cmp(&rb.0[a]) {
                Ordering::Equal => {}
                o => return o,
            }
        }
        // Z-order of the two blocks' first cells at the deeper level, without
        // interleaving: the axis whose coordinates differ in the most significant
        // bit decides (a higher axis wins a tie, its bit being more significant in
        // the Morton key).
        let level = self.level.max(other.level);
        let (x, y) = (
            self.coords.refine((level - self.level) as u32),
            other.coords.refine((level - other.level) as u32),
        );
        let mut decisive = None;
        let mut top = 0u64;
        for a in 0..D {
            let diff = (x.0[a] ^ y.0[a]) as u64;
            // msb(diff) < msb(top) ⇔ diff < top ∧ diff < diff ⊕ top.
            if diff != 0 && !(diff < top && diff < (diff ^ top)) {
                decisive = Some(a);
                top = diff;
            }
        }
        match decisive {
            Some(a) => x.0[a].cmp(&y.0[a]),
            None => self.level.cmp(&other.level),
        }
    }
}

impl<const D: usize> PartialOrd for BlockKey<D> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Index of a leaf in [`Forest::leaves`]; invalidated by any change of the forest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BlockId(pub usize);

/// What lies across one face of a leaf.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Neighbour {
    /// The domain boundary (never `Periodic`: periodic faces have block neighbours).
    Boundary(Boundary),
    /// One leaf of the same level.
    Same(BlockId),
    /// One coarser leaf covering the whole face.
    Coarser(BlockId),
    /// The finer leaves touching the face, in Morton order (2^(D−1) of them in a
    /// balanced forest).
    Finer(Vec<BlockId>),
}

/// The leaves in a neighbour region of a block (see [`Forest::touching_leaves`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Touching {
    /// The region is outside the domain across this face (the first such axis).
    Boundary(Face),
    /// The leaves touching the block, sorted by id; one leaf if it is as coarse as
    /// or coarser than the block.
    Leaves(Vec<BlockId>),
}

/// A refinement decision for one leaf.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mark {
    /// Replace by its 2^D children.
    Refine,
    /// Leave as it is (unless balance refines it).
    Keep,
    /// Merge with its siblings into the parent, if all of them are leaves marked
    /// `Coarsen` and balance allows it.
    Coarsen,
}

/// One coarse cell face on a coarse–fine interface and the fine faces covering it
/// (for refluxing: the coarse flux through it is replaced by the sum of the fine
/// fluxes, `A_c F_c ← Σ A_f F_f`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CoarseFineFace<const D: usize> {
    /// The coarse leaf.
    pub coarse: BlockId,
    /// The coarse leaf's face on which the cell face lies.
    pub face: Face,
    /// The coarse interior cell (block-local) whose face it is.
    pub coarse_cell: IVec<D>,
    /// The 2^(D−1) fine interior cells (block-local, each in its leaf) across the
    /// face; each one's face `face.opposite()` is part of the coarse face.
    pub fine: Vec<(BlockId, IVec<D>)>,
}

/// A 2^D-tree forest over a root grid (see the module documentation).
/// Serialises as its domain, roots, layout and leaves; deserialising re-checks every
/// invariant ([`Forest::from_leaves`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "ForestRepr<D>", into = "ForestRepr<D>")]
pub struct Forest<const D: usize> {
    domain: Domain<D>,
    roots: [usize; D],
    layout: BlockLayout<D>,
    leaves: Vec<BlockKey<D>>,
}

/// The serialised form of a [`Forest`].
#[derive(Clone, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct ForestRepr<const D: usize> {
    domain: Domain<D>,
    #[serde(with = "serde_arrays")]
    roots: [usize; D],
    layout: BlockLayout<D>,
    leaves: Vec<BlockKey<D>>,
}

impl<const D: usize> From<Forest<D>> for ForestRepr<D> {
    fn from(f: Forest<D>) -> Self {
        ForestRepr {
            domain: f.domain,
            roots: f.roots,
            layout: f.layout,
            leaves: f.leaves,
        }
    }
}

impl<const D: usize> TryFrom<ForestRepr<D>> for Forest<D> {
    type Error = MeshError;
    fn try_from(r: ForestRepr<D>) -> Result<Self, MeshError> {
        Forest::from_leaves(r.domain, r.roots, r.layout, r.leaves)
    }
}

impl<const D: usize> Forest<D> {
    /// Every root block a leaf, refined uniformly to `level`.
    pub fn uniform(
        domain: Domain<D>,
        roots: [usize; D],
        layout: BlockLayout<D>,
        level: u8,
    ) -> Result<Self, MeshError> {
        domain.validate()?;
        if !layout.n.is_multiple_of(2) || layout.n < 2 * super::block::GHOSTS {
            return Err(MeshError::BadBlockSize(layout.n));
        }
        for (axis, &r) in roots.iter().enumerate() {
            if r == 0 {
                return Err(MeshError::NoRoots { axis });
            }
        }
        if level > MAX_LEVEL {
            return Err(MeshError::Invariant(format!(
                "level {level} above MAX_LEVEL"
            )));
        }
        let per_axis = IVec(roots.map(|r| (r as i64) << level));
        let mut leaves: Vec<BlockKey<D>> = super::index::IBox::new(IVec::zero(), per_axis)
            .iter()
            .map(|coords| BlockKey { level, coords })
            .collect();
        leaves.sort();
        Ok(Forest {
            domain,
            roots,
            layout,
            leaves,
        })
    }

    /// A forest with the given leaves (sorted here), checked by
    /// [`Forest::check_invariants`].
    pub fn from_leaves(
        domain: Domain<D>,
        roots: [usize; D],
        layout: BlockLayout<D>,
        mut leaves: Vec<BlockKey<D>>,
    ) -> Result<Self, MeshError> {
        let base = Self::uniform(domain, roots, layout, 0)?;
        leaves.sort();
        let f = Forest { leaves, ..base };
        f.check_invariants().map_err(MeshError::Invariant)?;
        Ok(f)
    }

    /// The physical domain.
    pub fn domain(&self) -> &Domain<D> {
        &self.domain
    }

    /// Root blocks per axis.
    pub fn roots(&self) -> [usize; D] {
        self.roots
    }

    /// The block shape shared by every leaf.
    pub fn layout(&self) -> BlockLayout<D> {
        self.layout
    }

    /// The leaves in (root, Morton) order; position = [`BlockId`].
    pub fn leaves(&self) -> &[BlockKey<D>] {
        &self.leaves
    }

    /// Number of leaves.
    pub fn len(&self) -> usize {
        self.leaves.len()
    }

    /// Whether there is no leaf (never, for a valid forest).
    pub fn is_empty(&self) -> bool {
        self.leaves.is_empty()
    }

    /// The key of leaf `id`.
    pub fn key(&self, id: BlockId) -> BlockKey<D> {
        self.leaves[id.0]
    }

    /// Ids of all leaves.
    pub fn ids(&self) -> impl Iterator<Item = BlockId> {
        (0..self.leaves.len()).map(BlockId)
    }

    /// Deepest leaf level.
    pub fn max_level(&self) -> u8 {
        self.leaves.iter().map(|k| k.level).max().unwrap_or(0)
    }

    /// Leaf with exactly this key.
    pub fn find(&self, key: &BlockKey<D>) -> Option<BlockId> {
        self.leaves.binary_search(key).ok().map(BlockId)
    }

    /// The leaf equal to `key` or an ancestor of it, if any (else `key` is refined
    /// or outside the domain).
    pub fn covering(&self, key: &BlockKey<D>) -> Option<BlockId> {
        let p = self.leaves.partition_point(|k| k <= key);
        if p == 0 {
            return None;
        }
        self.leaves[p - 1]
            .is_ancestor_or_self(key)
            .then_some(BlockId(p - 1))
    }

    /// The leaves that are `key` or its descendants: a contiguous id range.
    pub fn descendants(&self, key: &BlockKey<D>) -> Range<usize> {
        let start = self.leaves.partition_point(|k| k < key);
        let mut end = start;
        while end < self.leaves.len() && key.is_ancestor_or_self(&self.leaves[end]) {
            end += 1;
        }
        start..end
    }

    /// Blocks per axis at `level`, `roots · 2^level`.
    pub fn blocks_per_axis(&self, level: u8) -> IVec<D> {
        IVec(self.roots.map(|r| (r as i64) << level))
    }

    /// Cells per axis at `level`, `roots · 2^level · n`.
    pub fn cells_per_axis(&self, level: u8) -> IVec<D> {
        self.blocks_per_axis(level) * self.layout.n as i64
    }

    /// Cell size at `level`.
    pub fn cell_size(&self, level: u8) -> [f64; D] {
        let cells = self.cells_per_axis(level);
        std::array::from_fn(|a| (self.domain.hi[a] - self.domain.lo[a]) / cells.0[a] as f64)
    }

    /// Maps a (block or cell) coordinate `c` of an index space with `extent` points
    /// per axis into it across periodic boundaries; `Err(face)` if it leaves the
    /// domain across a non-periodic face.
    pub fn wrap(&self, c: IVec<D>, extent: IVec<D>) -> Result<IVec<D>, Face> {
        let mut out = c;
        for a in 0..D {
            let e = extent.0[a];
            let x = c.0[a];
            if (0..e).contains(&x) {
                continue;
            }
            let side = if x < 0 { Side::Lo } else { Side::Hi };
            if self.domain.boundaries[a][side.index()] == Boundary::Periodic {
                out.0[a] = x.rem_euclid(e);
            } else {
                return Err(Face { axis: a, side });
            }
        }
        Ok(out)
    }

    /// The leaves inside the neighbour region `key.coords + offset` (at `key`'s
    /// level; `offset ∈ {−1, 0, 1}^D`, faces, edges or corners) that touch `key`.
    pub fn touching_leaves(&self, key: &BlockKey<D>, offset: IVec<D>) -> Touching {
        let region = match self.wrap(key.coords + offset, self.blocks_per_axis(key.level)) {
            Ok(c) => BlockKey {
                level: key.level,
                coords: c,
            },
            Err(face) => return Touching::Boundary(face),
        };
        let mut out = Vec::new();
        self.collect_touching(&region, offset, &mut out);
        out.sort();
        out.dedup();
        Touching::Leaves(out)
    }

    fn collect_touching(&self, region: &BlockKey<D>, offset: IVec<D>, out: &mut Vec<BlockId>) {
        if let Some(id) = self.covering(region) {
            out.push(id);
            return;
        }
        if region.level >= MAX_LEVEL {
            return;
        }
        for b in 0..1usize << D {
            // A child touches the block behind `−offset` if, along every axis with a
            // non-zero offset, it sits on the side facing the block.
            let touches = (0..D).all(|a| {
                let bit = (b >> a) & 1;
                match offset.0[a] {
                    1 => bit == 0,
                    -1 => bit == 1,
                    _ => true,
                }
            });
            if touches {
                self.collect_touching(&region.child(b), offset, out);
            }
        }
    }

    /// What lies across `face` of leaf `id`.
    pub fn face_neighbour(&self, id: BlockId, face: Face) -> Neighbour {
        let key = self.key(id);
        match self.touching_leaves(&key, face.direction()) {
            Touching::Boundary(f) => Neighbour::Boundary(self.domain.boundary(f)),
            Touching::Leaves(ids) => {
                let first = self.key(ids[0]);
                match first.level.cmp(&key.level) {
                    Ordering::Equal => Neighbour::Same(ids[0]),
                    Ordering::Less => Neighbour::Coarser(ids[0]),
                    Ordering::Greater => Neighbour::Finer(ids),
                }
            }
        }
    }

    /// The metric of block `key`.
    pub fn block_geometry(&self, key: &BlockKey<D>) -> BlockGeometry<D> {
        BlockGeometry {
            geometry: self.domain.geometry,
            origin: self.domain.lo,
            first: key.coords * self.layout.n as i64,
            dx: self.cell_size(key.level),
            n: self.layout.n,
        }
    }

    /// The metric of leaf `id`.
    pub fn geometry(&self, id: BlockId) -> BlockGeometry<D> {
        self.block_geometry(&self.key(id))
    }

    /// Checks that the leaves are strictly sorted, lie in the domain, tile it
    /// exactly (no overlap, total measure equal to the root grid's) and are 2:1
    /// balanced across faces, edges and corners (periodic included).
    pub fn check_invariants(&self) -> Result<(), String> {
        let total: u128 = self.roots.iter().map(|&r| r as u128).product::<u128>()
            << (D as u32 * MAX_LEVEL as u32);
        let mut measure: u128 = 0;
        for (i, k) in self.leaves.iter().enumerate() {
            if k.level > MAX_LEVEL {
                return Err(format!("leaf {k:?} deeper than MAX_LEVEL"));
            }
            let per = self.blocks_per_axis(k.level);
            if !(0..D).all(|a| (0..per.0[a]).contains(&k.coords.0[a])) {
                return Err(format!("leaf {k:?} outside the domain"));
            }
            if i > 0 {
                let prev = &self.leaves[i - 1];
                if prev >= k {
                    return Err(format!("leaves {prev:?} and {k:?} out of order"));
                }
                if prev.is_ancestor_or_self(k) {
                    return Err(format!("leaf {prev:?} overlaps {k:?}"));
                }
            }
            measure += 1u128 << (D as u32 * (MAX_LEVEL - k.level) as u32);
        }
        if measure != total {
            return Err(format!(
                "leaves cover {measure} of {total} finest units of the domain"
            ));
        }
        for k in &self.leaves {
            for off in neighbour_offsets::<D>() {
                if let Touching::Leaves(ids) = self.touching_leaves(k, off) {
                    for id in ids {
                        let l = self.key(id).level;
                        if l.abs_diff(k.level) > 1 {
                            return Err(format!(
                                "leaves {k:?} and {:?} touch across {off:?} but differ by more than one level",
                                self.key(id)
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// The forest after applying `marks` (one per leaf): refinements first, then
    /// whatever further refinement 2:1 balance (faces, edges and corners) requires,
    /// then the coarsenings that keep the balance, greedily, deepest families first
    /// and in Morton order within a level. A leaf
    /// changes by at most one level, so the old and new forests nest cell by cell
    /// within one level.
    ///
    /// # Panics
    /// If `marks.len() != self.len()`.
    pub fn adapt(&self, marks: &[Mark]) -> Self {
        assert_eq!(marks.len(), self.len(), "one mark per leaf");
        let mut leaves = Vec::with_capacity(self.len());
        for (k, m) in self.leaves.iter().zip(marks) {
            if *m == Mark::Refine && k.level < MAX_LEVEL {
                leaves.extend(k.children());
            } else {
                leaves.push(*k);
            }
        }
        leaves.sort();
        let mut f = Forest {
            leaves,
            ..self.clone()
        };
        f.balance();
        // Coarsen families whose members are all still leaves marked Coarsen.
        let mut candidates: Vec<BlockKey<D>> = Vec::new();
        let mut i = 0;
        while i < self.len() {
            let k = self.leaves[i];
            let fam = 1usize << D;
            if marks[i] == Mark::Coarsen && k.level > 0 && k.coords.child_index() == 0 {
                let parent = k.parent().expect("level > 0");
                let whole = i + fam <= self.len()
                    && (0..fam).all(|j| {
                        self.leaves[i + j] == parent.child(j) && marks[i + j] == Mark::Coarsen
                    });
                if whole {
                    candidates.push(parent);
                    i += fam;
                    continue;
                }
            }
            i += 1;
        }
        // Deepest families first, so a coarsening is never refused because of a finer
        // neighbour that is itself about to be coarsened.
        candidates.sort_by(|a, b| b.level.cmp(&a.level).then(a.cmp(b)));
        for parent in candidates {
            let range = f.descendants(&parent);
            if range.len() != 1 << D
                || !f.leaves[range.clone()]
                    .iter()
                    .all(|k| k.level == parent.level + 1)
            {
                continue;
            }
            let balanced = neighbour_offsets::<D>().into_iter().all(|off| {
                match f.touching_leaves(&parent, off) {
                    Touching::Boundary(_) => true,
                    Touching::Leaves(ids) => {
                        ids.iter().all(|&id| f.key(id).level <= parent.level + 1)
                    }
                }
            });
            if balanced {
                f.leaves.splice(range, [parent]);
            }
        }
        f
    }

    /// Refines until every pair of touching leaves differs by at most one level.
    fn balance(&mut self) {
        loop {
            let mut coarse: Vec<usize> = Vec::new();
            for k in &self.leaves {
                for off in neighbour_offsets::<D>() {
                    if let Touching::Leaves(ids) = self.touching_leaves(k, off) {
                        for id in ids {
                            if self.key(id).level + 1 < k.level {
                                coarse.push(id.0);
                            }
                        }
                    }
                }
            }
            if coarse.is_empty() {
                return;
            }
            coarse.sort_unstable();
            coarse.dedup();
            let mut next = Vec::with_capacity(self.leaves.len() + coarse.len() * (1 << D));
            let mut c = coarse.iter().peekable();
            for (i, k) in self.leaves.iter().enumerate() {
                if c.peek() == Some(&&i) {
                    c.next();
                    next.extend(k.children());
                } else {
                    next.push(*k);
                }
            }
            next.sort();
            self.leaves = next;
        }
    }

    /// Every coarse cell face on a coarse–fine interface, in (coarse leaf, face,
    /// cell) order.
    pub fn coarse_fine_faces(&self) -> Vec<CoarseFineFace<D>> {
        let n = self.layout.n as i64;
        let mut out = Vec::new();
        for id in self.ids() {
            let key = self.key(id);
            for face in Face::all::<D>() {
                if !matches!(self.face_neighbour(id, face), Neighbour::Finer(_)) {
                    continue;
                }
                let mut cells = self.layout.interior();
                let at = match face.side {
                    Side::Lo => 0,
                    Side::Hi => n - 1,
                };
                cells.lo.0[face.axis] = at;
                cells.hi.0[face.axis] = at + 1;
                for cell in cells.iter() {
                    let ghost = key.coords * n + cell + face.direction();
                    let mut fine = Vec::with_capacity(1 << (D - 1));
                    for b in 0..1usize << D {
                        let bit = (b >> face.axis) & 1;
                        let facing = match face.side {
                            Side::Hi => 0,
                            Side::Lo => 1,
                        };
                        if bit != facing {
                            continue;
                        }
                        let g = self
                            .wrap(ghost.child(b), self.cells_per_axis(key.level + 1))
                            .expect("a finer neighbour exists, so the face is inside");
                        let fk = BlockKey {
                            level: key.level + 1,
                            coords: g.map(|x| x.div_euclid(n)),
                        };
                        let fid = self
                            .find(&fk)
                            .expect("balanced forest: fine neighbour is a leaf");
                        fine.push((fid, g - fk.coords * n));
                    }
                    out.push(CoarseFineFace {
                        coarse: id,
                        face,
                        coarse_cell: cell,
                        fine,
                    });
                }
            }
        }
        out
    }
}

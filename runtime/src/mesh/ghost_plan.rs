//! Ghost cells of every leaf from a plan compiled once per forest: the values of the
//! composite field ([`super::ghost`]) — a copy where the neighbour has the same
//! level, the volume-weighted mean `Σ V_f u_f / Σ V_f` of the covered finer cells, the
//! limited linear reconstruction of the covering coarser cell averaged over the ghost
//! cell, mirror images across walls and the axis (`u(−x) = ±u(x)`, the sign set per
//! component by its [`Parity`]) and wrapped images across periodic sides — with every
//! leaf lookup, index and metric resolved when the plan is built ([`mirror_image`],
//! the one resolution of an image), so a fill is a gather of interior values
//! followed by the same floating-point operations in the same order as the
//! cell-by-cell evaluation of [`Composite::ghost_value`](super::Composite) (equal bit
//! for bit, `tests/solver_blocks.rs`).
//!
//! [`GhostPlan::fill`] gathers every block's ghost values into buffers and then
//! writes them, two passes over the forest; [`GhostPlan::fill_each`] fills each
//! block's ghosts straight from its neighbours' interiors and hands the block to
//! the caller's computation in the same task, one pass with the block and its
//! neighbours' edges still in cache (equal bit for bit: the same values by the same
//! operations, only stored without the detour through a buffer).
//!
//! [`GhostPlan::restricted`] keeps, block by block, only the ghosts within a
//! [`GhostReach`] (the cells a computation reads: one layer without corners for a
//! five-point stencil), the same recipes with the others dropped, so what it fills
//! equals the full fill there bit for bit and leaves the rest as it was.
//!
//! [`GhostPlan::for_leaves`] plans one contiguous range of leaves (a rank's) over
//! local slots — the owned leaves, then a halo of the other leaves whose interior
//! cells the plan reads, listed with those cells — so a distributed fill needs only
//! those cells' values sent and then runs this same plan.

use super::block::{BlockData, BlockLayout, GHOSTS};
use super::forest::{BlockKey, Forest, Touching};
use super::geometry::{BlockGeometry, Geometry};
use super::ghost::{ghost_region, mirror_image, Mirrors, Parity};
use super::index::{neighbour_offsets, IVec};
use super::transfer::{restrict_conservative, LinearReconstruction};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

/// The ghost cells of a block a computation reads: those within `width` layers of
/// the interior along every axis, and of those the cells outside the interior along
/// two or more axes (edges and corners of the ring) only with `corners`. A ghost
/// cell `c` lies `d_a(c) = max(−c_a, c_a − n + 1, 0)` layers out along axis `a`; it
/// is in the reach when `max_a d_a ≤ width` and, without `corners`, at most one
/// `d_a > 0`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct GhostReach {
    /// Ghost layers read, at most [`GHOSTS`].
    pub width: usize,
    /// Whether cells outside the interior along more than one axis are read.
    pub corners: bool,
}

impl GhostReach {
    /// Every ghost cell of the ring.
    pub const FULL: GhostReach = GhostReach {
        width: GHOSTS,
        corners: true,
    };
    /// No ghost cell.
    pub const NONE: GhostReach = GhostReach {
        width: 0,
        corners: false,
    };

    /// The cells read by either reach.
    pub fn union(self, other: GhostReach) -> GhostReach {
        GhostReach {
            width: self.width.max(other.width),
            corners: self.corners || other.corners,
        }
    }

    /// Whether block-local cell `c` of `layout` (a ghost or interior cell) is in the
    /// reach; every interior cell is.
    pub fn contains<const D: usize>(self, layout: BlockLayout<D>, c: IVec<D>) -> bool {
        let n = layout.n as i64;
        let out: Vec<i64> = (0..D)
            .map(|a| (-c.0[a]).max(c.0[a] - n + 1).max(0))
            .collect();
        let across = out.iter().filter(|&&d| d > 0).count();
        out.iter().all(|&d| d <= self.width as i64) && (self.corners || across <= 1)
    }
}

/// The source of [`GhostPlan`] identities: plans built by separate calls get
/// different ones (a clone keeps its plan's, the same recipes).
static NEXT_PLAN: AtomicU64 = AtomicU64::new(0);

/// Where the composite average of one cell of one level comes from.
#[derive(Clone, Debug, PartialEq)]
enum Average {
    /// A leaf cell at this level or coarser: `(leaf, offset in a component)`.
    Cell(u32, u32),
    /// Covered by finer leaves: the clamped volume-weighted mean of the children.
    Mean(Vec<(f64, Average)>),
}

/// The limited linear reconstruction of one coarse cell `[lo, hi]`.
#[derive(Clone, Debug, PartialEq)]
struct Reconstruction<const D: usize> {
    lo: [f64; D],
    hi: [f64; D],
    mean: Average,
    /// `(centroid coordinate along a, mirrors crossed, average)` of the face
    /// neighbours.
    lower: Vec<(f64, Mirrors, Average)>,
    upper: Vec<(f64, Mirrors, Average)>,
}

/// How one ghost cell is filled.
#[derive(Clone, Debug, PartialEq)]
enum Recipe<const D: usize> {
    /// The composite average of its image.
    Value(Mirrors, Average),
    /// The average of reconstruction `index` (of this block's list) over `[lo, hi]`.
    SubCell {
        mirrors: Mirrors,
        index: u32,
        lo: [f64; D],
        hi: [f64; D],
    },
}

/// The plan of one leaf.
#[derive(Clone, Debug, Default)]
struct BlockPlan<const D: usize> {
    /// `(ghost offset, source leaf, source offset)`: same-level copies.
    copies: Vec<(u32, u32, u32)>,
    /// The copies merged into runs of consecutive ghost and source offsets from one
    /// leaf, in the same order: `(ghost offset, source leaf, source offset, length)`.
    runs: Vec<(u32, u32, u32, u32)>,
    /// `(ghost offset, recipe)`.
    cells: Vec<(u32, Recipe<D>)>,
    reconstructions: Vec<Reconstruction<D>>,
}

/// The compiled ghost fill of one forest (see the module documentation).
#[derive(Clone, Debug)]
pub struct GhostPlan<const D: usize> {
    geometry: Geometry,
    layout: BlockLayout<D>,
    /// Values per component of a block, ghosts included.
    cells: usize,
    plans: Vec<BlockPlan<D>>,
    /// Which build this plan is ([`GhostPlan::id`]).
    id: u64,
}

struct Builder<'a, const D: usize> {
    forest: &'a Forest<D>,
    n: i64,
}

impl<const D: usize> Builder<'_, D> {
    fn level_geometry(&self, level: u8) -> BlockGeometry<D> {
        BlockGeometry {
            first: IVec::zero(),
            ..self.forest.block_geometry(&BlockKey {
                level,
                coords: IVec::zero(),
            })
        }
    }

    fn key_of(&self, level: u8, g: IVec<D>) -> BlockKey<D> {
        BlockKey {
            level,
            coords: g.map(|x| x.div_euclid(self.n)),
        }
    }

    /// Mirrors `Composite::average`.
    fn average(&self, level: u8, g: IVec<D>) -> Average {
        match self.forest.covering(&self.key_of(level, g)) {
            Some(id) => {
                let lk = self.forest.key(id);
                let cell = g.coarsen((level - lk.level) as u32) - lk.coords * self.n;
                Average::Cell(id.0 as u32, self.forest.layout().offset(cell) as u32)
            }
            None => {
                let geom = self.level_geometry(level + 1);
                Average::Mean(
                    (0..1usize << D)
                        .map(|b| {
                            let c = g.child(b);
                            (geom.cell_volume(c), self.average(level + 1, c))
                        })
                        .collect(),
                )
            }
        }
    }

    /// Mirrors `Composite::reconstruction`.
    fn reconstruction(&self, level: u8, c: IVec<D>) -> Reconstruction<D> {
        let geom = self.level_geometry(level);
        let side = |a: usize, s: i64| {
            let nb = c + IVec::unit(a, s);
            let (img, mirrors) = mirror_image(self.forest, level, nb);
            (geom.cell_centroid(nb)[a], mirrors, self.average(level, img))
        };
        Reconstruction {
            lo: geom.cell_lo(c),
            hi: geom.cell_hi(c),
            mean: self.average(level, c),
            lower: (0..D).map(|a| side(a, -1)).collect(),
            upper: (0..D).map(|a| side(a, 1)).collect(),
        }
    }

    /// Mirrors `Composite::ghost_value_memo` for ghost `g` of `level`.
    fn recipe(
        &self,
        level: u8,
        g: IVec<D>,
        plan: &mut BlockPlan<D>,
        memo: &mut BTreeMap<(u8, IVec<D>), u32>,
    ) -> Recipe<D> {
        let (img, mirrors) = mirror_image(self.forest, level, g);
        match self.forest.covering(&self.key_of(level, img)) {
            Some(id) if self.forest.key(id).level < level => {
                let m = self.forest.key(id).level;
                let c = img.coarsen((level - m) as u32);
                let index = *memo.entry((m, c)).or_insert_with(|| {
                    plan.reconstructions.push(self.reconstruction(m, c));
                    (plan.reconstructions.len() - 1) as u32
                });
                let geom = self.level_geometry(level);
                Recipe::SubCell {
                    mirrors,
                    index,
                    lo: geom.cell_lo(img),
                    hi: geom.cell_hi(img),
                }
            }
            _ => Recipe::Value(mirrors, self.average(level, img)),
        }
    }

    fn block(&self, i: usize) -> BlockPlan<D> {
        let layout = self.forest.layout();
        let key = self.forest.leaves()[i];
        let mut plan = BlockPlan::default();
        let mut memo = BTreeMap::new();
        for off in neighbour_offsets::<D>() {
            let region = ghost_region(layout, off);
            let same = match self.forest.touching_leaves(&key, off) {
                Touching::Leaves(ids)
                    if ids.len() == 1 && self.forest.key(ids[0]).level == key.level =>
                {
                    Some(ids[0])
                }
                _ => None,
            };
            for c in region.iter() {
                let dst = layout.offset(c) as u32;
                match same {
                    Some(nid) => plan.copies.push((
                        dst,
                        nid.0 as u32,
                        layout.offset(c - off * self.n) as u32,
                    )),
                    None => {
                        let r =
                            self.recipe(key.level, key.coords * self.n + c, &mut plan, &mut memo);
                        plan.cells.push((dst, r));
                    }
                }
            }
        }
        plan.runs = runs_of(&plan.copies);
        plan
    }
}

/// Same-level copies `(ghost offset, source leaf, source offset)` merged into runs
/// of consecutive ghost and source offsets from one leaf, in the same order.
fn runs_of(copies: &[(u32, u32, u32)]) -> Vec<(u32, u32, u32, u32)> {
    let mut runs: Vec<(u32, u32, u32, u32)> = Vec::new();
    for &(dst, leaf, src) in copies {
        match runs.last_mut() {
            Some((g, l, o, len)) if *l == leaf && *g + *len == dst && *o + *len == src => {
                *len += 1;
            }
            _ => runs.push((dst, leaf, src, 1)),
        }
    }
    runs
}

/// Calls `f(leaf, offset)` for every leaf cell the average reads.
fn average_cells(a: &Average, f: &mut impl FnMut(u32, u32)) {
    match a {
        Average::Cell(b, o) => f(*b, *o),
        Average::Mean(children) => {
            for (_, c) in children {
                average_cells(c, f);
            }
        }
    }
}

/// Renames the leaves the average reads by `slot`.
fn remap_average(a: &mut Average, slot: &impl Fn(u32) -> u32) {
    match a {
        Average::Cell(b, _) => *b = slot(*b),
        Average::Mean(children) => {
            for (_, c) in children {
                remap_average(c, slot);
            }
        }
    }
}

impl<const D: usize> BlockPlan<D> {
    /// Asserts what [`GhostPlan::fill_each`] relies on: every value written is a
    /// ghost cell and every value read an interior cell of a block of `layout`.
    fn check(&self, layout: BlockLayout<D>) {
        let mut interior = vec![false; layout.cells_with_ghosts()];
        for c in layout.interior().iter() {
            interior[layout.offset(c)] = true;
        }
        let ghost = |o: u32| (o as usize) < interior.len() && !interior[o as usize];
        for &(g, _, o, len) in &self.runs {
            assert!(
                (0..len).all(|j| ghost(g + j) && interior[(o + j) as usize]),
                "a same-level run writes a ghost cell from an interior cell"
            );
        }
        for (g, _) in &self.cells {
            assert!(ghost(*g), "a recipe writes a ghost cell");
        }
        self.source_cells(&mut |_, o| {
            assert!(
                (o as usize) < interior.len() && interior[o as usize],
                "a ghost value reads an interior cell"
            );
        });
    }

    /// Calls `f(leaf, offset)` for every leaf cell the fill of this block reads.
    fn source_cells(&self, f: &mut impl FnMut(u32, u32)) {
        for &(_, leaf, o) in &self.copies {
            f(leaf, o);
        }
        for (_, r) in &self.cells {
            match r {
                Recipe::Value(_, a) => average_cells(a, f),
                Recipe::SubCell { .. } => {}
            }
        }
        for r in &self.reconstructions {
            average_cells(&r.mean, f);
            for (_, _, a) in r.lower.iter().chain(&r.upper) {
                average_cells(a, f);
            }
        }
    }

    /// The plan of the ghosts at the offsets `keep[offset]` alone: the same copies
    /// and recipes in the same order with the others dropped, the runs merged again
    /// from the kept copies, and the reconstructions the kept sub-cell recipes
    /// read, in their first use's order, renumbered (each reconstruction is
    /// evaluated on its own, so every kept ghost gets the same value bit for bit).
    fn restricted(&self, keep: &[bool]) -> BlockPlan<D> {
        let copies: Vec<(u32, u32, u32)> = self
            .copies
            .iter()
            .copied()
            .filter(|&(g, _, _)| keep[g as usize])
            .collect();
        let mut renamed = vec![u32::MAX; self.reconstructions.len()];
        let mut reconstructions = Vec::new();
        let mut cells = Vec::new();
        for (g, r) in self.cells.iter().filter(|(g, _)| keep[*g as usize]) {
            let recipe = match r {
                Recipe::Value(..) => r.clone(),
                Recipe::SubCell {
                    mirrors,
                    index,
                    lo,
                    hi,
                } => {
                    let i = *index as usize;
                    if renamed[i] == u32::MAX {
                        renamed[i] = reconstructions.len() as u32;
                        reconstructions.push(self.reconstructions[i].clone());
                    }
                    Recipe::SubCell {
                        mirrors: *mirrors,
                        index: renamed[i],
                        lo: *lo,
                        hi: *hi,
                    }
                }
            };
            cells.push((*g, recipe));
        }
        BlockPlan {
            runs: runs_of(&copies),
            copies,
            cells,
            reconstructions,
        }
    }

    /// Renames every leaf the fill reads by `slot`.
    fn remap(&mut self, slot: &impl Fn(u32) -> u32) {
        for (_, leaf, _) in &mut self.copies {
            *leaf = slot(*leaf);
        }
        for (_, leaf, _, _) in &mut self.runs {
            *leaf = slot(*leaf);
        }
        for (_, r) in &mut self.cells {
            match r {
                Recipe::Value(_, a) => remap_average(a, slot),
                Recipe::SubCell { .. } => {}
            }
        }
        for r in &mut self.reconstructions {
            remap_average(&mut r.mean, slot);
            for (_, _, a) in r.lower.iter_mut().chain(&mut r.upper) {
                remap_average(a, slot);
            }
        }
    }
}

/// The ghost fill of one contiguous range of leaves over local slots
/// ([`GhostPlan::for_leaves`]).
#[derive(Clone, Debug)]
pub struct LocalGhostPlan<const D: usize> {
    /// The plan over the slots: slot `i < owned.len()` is leaf `owned.start + i`,
    /// slot `owned.len() + j` is `halo[j]` (whose ghosts it does not fill).
    pub plan: GhostPlan<D>,
    /// The owned leaves.
    pub owned: Range<usize>,
    /// The other leaves the fill reads, in leaf order, each with the offsets
    /// ([`BlockLayout::offset`](super::BlockLayout::offset), ascending) of the
    /// interior cells read; the same in every component.
    pub halo: Vec<(usize, Vec<u32>)>,
}

impl<const D: usize> LocalGhostPlan<D> {
    /// The slot of leaf `leaf`, if it is owned or in the halo.
    pub fn slot(&self, leaf: usize) -> Option<usize> {
        if self.owned.contains(&leaf) {
            return Some(leaf - self.owned.start);
        }
        self.halo
            .binary_search_by_key(&leaf, |(l, _)| *l)
            .ok()
            .map(|j| self.owned.len() + j)
    }
}

/// The slots a fill reads: the blocks whose ghosts it fills, then the halo blocks
/// whose interiors it only reads (slot `filled.len() + j` is `halo[j]`).
#[derive(Clone, Copy)]
struct Slots<'a, const D: usize> {
    filled: &'a [BlockData<D>],
    halo: &'a [BlockData<D>],
}

impl<const D: usize> Slots<'_, D> {
    #[inline]
    fn get(&self, slot: usize) -> &BlockData<D> {
        match self.filled.get(slot) {
            Some(b) => b,
            None => &self.halo[slot - self.filled.len()],
        }
    }
}

/// The composite average `a` of the interior values `value(leaf, offset)`.
fn eval_average(a: &Average, value: &impl Fn(u32, u32) -> f64) -> f64 {
    match a {
        Average::Cell(b, o) => value(*b, *o),
        Average::Mean(children) => {
            restrict_conservative(children.iter().map(|(v, c)| (*v, eval_average(c, value))))
        }
    }
}

/// The limited linear reconstructions of `plan` for component parity `parity`
/// from the interior values `value(leaf, offset)`, appended to `out`.
fn eval_reconstructions<const D: usize>(
    geometry: Geometry,
    plan: &BlockPlan<D>,
    parity: Parity,
    value: &impl Fn(u32, u32) -> f64,
    out: &mut Vec<LinearReconstruction<D>>,
) {
    out.extend(plan.reconstructions.iter().map(|r| {
        let side = |s: &[(f64, Mirrors, Average)]| -> [(f64, f64); D] {
            std::array::from_fn(|a| {
                let (x, mirrors, avg) = &s[a];
                (*x, mirrors.sign(parity) * eval_average(avg, value))
            })
        };
        LinearReconstruction::new(
            geometry,
            r.lo,
            r.hi,
            eval_average(&r.mean, value),
            side(&r.lower),
            side(&r.upper),
        )
    }));
}

/// The value of one ghost cell by `recipe` (see [`Recipe`]).
fn eval_recipe<const D: usize>(
    geometry: Geometry,
    recipe: &Recipe<D>,
    parity: Parity,
    recs: &[LinearReconstruction<D>],
    value: &impl Fn(u32, u32) -> f64,
) -> f64 {
    match recipe {
        Recipe::Value(mirrors, a) => mirrors.sign(parity) * eval_average(a, value),
        Recipe::SubCell {
            mirrors,
            index,
            lo,
            hi,
        } => mirrors.sign(parity) * recs[*index as usize].sub_cell_average(geometry, *lo, *hi),
    }
}

/// The values of every block during [`GhostPlan::fill_each`], by the base pointer
/// of each block's storage: the task of block `i` writes only ghost cells of
/// block `i` and reads only interior cells (of any block) — every plan is checked
/// for it when built ([`BlockPlan::check`]) — so no value is written by one task
/// while another reads or writes it.
struct SharedValues {
    base: Vec<*mut f64>,
    cells: usize,
}

// SAFETY: the tasks sharing the pointers touch disjoint values for writing and
// never read a written one (see the type's documentation).
unsafe impl Sync for SharedValues {}

impl SharedValues {
    /// Interior value `offset` of component `k` of block `b`.
    ///
    /// # Safety
    /// `(b, offset)` an interior cell of a block of the plan, `k` one of its
    /// components.
    #[inline]
    unsafe fn interior(&self, b: u32, k: usize, offset: u32) -> f64 {
        self.base[b as usize]
            .add(k * self.cells + offset as usize)
            .read()
    }

    /// The start of component `k` of block `b`.
    #[inline]
    fn component(&self, b: u32, k: usize) -> *mut f64 {
        self.base[b as usize].wrapping_add(k * self.cells)
    }
}

/// A pointer to the blocks themselves, shared by the tasks of
/// [`GhostPlan::fill_each`] after their own block's ghosts are written.
struct SharedBlocks<const D: usize>(*const BlockData<D>);

// SAFETY: a task turns the pointer into a shared reference to its own block only
// once no task writes that block's values any more.
unsafe impl<const D: usize> Sync for SharedBlocks<D> {}

impl<const D: usize> GhostPlan<D> {
    /// The plan of `forest`.
    pub fn new(forest: &Forest<D>) -> Self {
        let b = Builder {
            forest,
            n: forest.layout().n as i64,
        };
        let layout = forest.layout();
        let plans: Vec<BlockPlan<D>> = (0..forest.len())
            .into_par_iter()
            .map(|i| b.block(i))
            .collect();
        plans.par_iter().for_each(|p| p.check(layout));
        GhostPlan {
            geometry: forest.domain().geometry,
            layout,
            cells: layout.cells_with_ghosts(),
            plans,
            id: NEXT_PLAN.fetch_add(1, Ordering::Relaxed),
        }
    }

    /// The plan of the leaves `owned` alone, over local slots (see
    /// [`LocalGhostPlan`]): the same recipes as [`GhostPlan::new`] for those
    /// leaves, with every leaf they read renamed to its slot, so a fill from slots
    /// holding the same values as the leaves gives the same ghosts bit for bit.
    ///
    /// # Panics
    /// If `owned` is not a range of `forest`'s leaves.
    pub fn for_leaves(forest: &Forest<D>, owned: Range<usize>) -> LocalGhostPlan<D> {
        assert!(owned.end <= forest.len(), "owned leaves outside the forest");
        let b = Builder {
            forest,
            n: forest.layout().n as i64,
        };
        let mut plans: Vec<BlockPlan<D>> =
            owned.clone().into_par_iter().map(|i| b.block(i)).collect();
        let mut read: BTreeMap<u32, BTreeSet<u32>> = BTreeMap::new();
        for plan in &plans {
            plan.source_cells(&mut |leaf, o| {
                if !owned.contains(&(leaf as usize)) {
                    read.entry(leaf).or_default().insert(o);
                }
            });
        }
        let halo: Vec<(usize, Vec<u32>)> = read
            .into_iter()
            .map(|(leaf, cells)| (leaf as usize, cells.into_iter().collect()))
            .collect();
        let (start, count) = (owned.start as u32, owned.len() as u32);
        let slot = |leaf: u32| -> u32 {
            if (start..start + count).contains(&leaf) {
                leaf - start
            } else {
                let j = halo
                    .binary_search_by_key(&(leaf as usize), |(l, _)| *l)
                    .expect("every leaf read is owned or in the halo");
                count + j as u32
            }
        };
        plans.par_iter_mut().for_each(|p| p.remap(&slot));
        plans.extend(halo.iter().map(|_| BlockPlan::default()));
        plans.par_iter().for_each(|p| p.check(forest.layout()));
        LocalGhostPlan {
            plan: GhostPlan {
                geometry: forest.domain().geometry,
                layout: forest.layout(),
                cells: forest.layout().cells_with_ghosts(),
                plans,
                id: NEXT_PLAN.fetch_add(1, Ordering::Relaxed),
            },
            owned,
            halo,
        }
    }

    /// This plan filling, of leaf (or slot) `i`, only the ghosts in `reach(i)`:
    /// what [`GhostPlan::fill`] and [`GhostPlan::fill_each`] write with it equals
    /// what they write with this plan there, bit for bit, and the other ghosts are
    /// left as they were. The restricted plan has an identity of its own.
    pub fn restricted(&self, reach: impl Fn(usize) -> GhostReach + Sync) -> GhostPlan<D> {
        let layout = self.layout;
        let plans = self
            .plans
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let r = reach(i);
                if r == GhostReach::FULL {
                    return p.clone();
                }
                let mut keep = vec![false; self.cells];
                for c in layout.with_ghosts().iter() {
                    keep[layout.offset(c)] = r.contains(layout, c);
                }
                p.restricted(&keep)
            })
            .collect();
        GhostPlan {
            geometry: self.geometry,
            layout,
            cells: self.cells,
            plans,
            id: NEXT_PLAN.fetch_add(1, Ordering::Relaxed),
        }
    }

    /// The identity of this plan: distinct for plans built by separate calls of
    /// [`GhostPlan::new`], [`GhostPlan::for_leaves`] or [`GhostPlan::restricted`],
    /// shared by clones (so a cache of plans derived from this one can tell it
    /// apart from a replacement).
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The ghost values of leaf `i`, component after component of `comps`, copies
    /// then cells.
    fn values(&self, i: usize, data: Slots<'_, D>, comps: &[(usize, Parity)], out: &mut Vec<f64>) {
        let plan = &self.plans[i];
        out.clear();
        let mut recs = Vec::with_capacity(plan.reconstructions.len());
        for &(k, parity) in comps {
            out.reserve(plan.copies.len() + plan.cells.len());
            for &(_, b, o, len) in &plan.runs {
                // Runs of one or two (the side columns of one or two ghost
                // layers) are most of them: moves, not a call into `memcpy`.
                match &data.get(b as usize).component(k)[o as usize..][..len as usize] {
                    [x] => out.push(*x),
                    [x, y] => {
                        out.push(*x);
                        out.push(*y);
                    }
                    run => out.extend_from_slice(run),
                }
            }
            let value = |b: u32, o: u32| data.get(b as usize).component(k)[o as usize];
            recs.clear();
            eval_reconstructions(self.geometry, plan, parity, &value, &mut recs);
            out.extend(
                plan.cells
                    .iter()
                    .map(|(_, r)| eval_recipe(self.geometry, r, parity, &recs, &value)),
            );
        }
    }

    /// Fills the ghost cells of every leaf for components `comps` (index, parity),
    /// using `scratch` (one buffer per leaf, kept between calls). Parallel over
    /// blocks; the result does not depend on the thread count.
    ///
    /// # Panics
    /// If `data` does not have one block per leaf of the planned forest.
    pub fn fill(
        &self,
        data: &mut [BlockData<D>],
        comps: &[(usize, Parity)],
        scratch: &mut Vec<Vec<f64>>,
    ) {
        assert_eq!(data.len(), self.plans.len(), "one block per leaf");
        self.fill_with_halo(data, &[], comps, scratch);
    }

    /// [`GhostPlan::fill`] of a plan over slots ([`GhostPlan::for_leaves`]): fills
    /// the ghost cells of `data` (the owned slots) reading the interiors of `data`
    /// and of `halo` (the halo slots, whose ghosts are left as they are).
    ///
    /// # Panics
    /// If `data` and `halo` together do not have one block per slot, or `halo`
    /// blocks are not halo slots (their plans are not empty).
    pub fn fill_with_halo(
        &self,
        data: &mut [BlockData<D>],
        halo: &[BlockData<D>],
        comps: &[(usize, Parity)],
        scratch: &mut Vec<Vec<f64>>,
    ) {
        assert_eq!(
            data.len() + halo.len(),
            self.plans.len(),
            "one block per slot"
        );
        debug_assert!(self.plans[data.len()..]
            .iter()
            .all(|p| p.copies.is_empty() && p.cells.is_empty()));
        scratch.resize(data.len(), Vec::new());
        {
            let slots = Slots {
                filled: &*data,
                halo,
            };
            scratch
                .par_iter_mut()
                .enumerate()
                .for_each(|(i, out)| self.values(i, slots, comps, out));
        }
        data.par_iter_mut()
            .zip(scratch.par_iter())
            .zip(self.plans.par_iter())
            .for_each(|((block, values), plan)| {
                let per = plan.copies.len() + plan.cells.len();
                for (j, &(k, _)) in comps.iter().enumerate() {
                    let v = &values[j * per..(j + 1) * per];
                    let dst = block.component_mut(k);
                    let (mut cv, rv) = v.split_at(plan.copies.len());
                    for &(o, _, _, len) in &plan.runs {
                        let (run, rest) = cv.split_at(len as usize);
                        match (&mut dst[o as usize..][..len as usize], run) {
                            ([a], [x]) => *a = *x,
                            ([a, b], [x, y]) => {
                                *a = *x;
                                *b = *y;
                            }
                            (d, r) => d.copy_from_slice(r),
                        }
                        cv = rest;
                    }
                    for ((o, _), &x) in plan.cells.iter().zip(rv) {
                        dst[*o as usize] = x;
                    }
                }
            });
    }
    /// The ghosts of block `i` for `comps`, written in place from the interiors.
    ///
    /// # Safety
    /// `values` holds the blocks of this plan (each with `self.cells` values per
    /// component and every component of `comps`), and no other task writes block
    /// `i` or any interior value meanwhile.
    unsafe fn fill_block(&self, i: usize, values: &SharedValues, comps: &[(usize, Parity)]) {
        let plan = &self.plans[i];
        let mut recs = Vec::new();
        for &(k, parity) in comps {
            let dst = values.component(i as u32, k);
            for &(g, b, o, len) in &plan.runs {
                let src = values.component(b, k).add(o as usize);
                let to = dst.add(g as usize);
                // Runs of one or two (the side columns of one or two ghost
                // layers) are most of them: moves, not a call into `memcpy`.
                match len {
                    1 => to.write(src.read()),
                    2 => {
                        to.write(src.read());
                        to.add(1).write(src.add(1).read());
                    }
                    _ => std::ptr::copy_nonoverlapping(src, to, len as usize),
                }
            }
            if plan.cells.is_empty() {
                continue;
            }
            let value = |b: u32, o: u32| values.interior(b, k, o);
            recs.clear();
            eval_reconstructions(self.geometry, plan, parity, &value, &mut recs);
            for (g, r) in &plan.cells {
                dst.add(*g as usize)
                    .write(eval_recipe(self.geometry, r, parity, &recs, &value));
            }
        }
    }

    /// Asks the cache for the lines the same-level copies of block `i` read (one
    /// per run, and one per eight values of a longer run), so that their misses
    /// overlap the computation of the block before it. Reads nothing.
    #[inline]
    fn prefetch_sources(&self, i: usize, values: &SharedValues, comps: &[(usize, Parity)]) {
        #[cfg(target_arch = "x86_64")]
        for &(k, _) in comps {
            for &(_, b, o, len) in &self.plans[i].runs {
                let src = values.component(b, k).wrapping_add(o as usize);
                for j in (0..len as usize).step_by(8) {
                    // SAFETY: a prefetch is a hint; it neither reads nor faults.
                    unsafe {
                        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                            src.wrapping_add(j).cast::<i8>(),
                        );
                    }
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (i, values, comps);
    }

    /// Fills the ghost cells of every leaf for components `comps` (index, parity)
    /// and calls `f(block, item)` on each leaf's block (ghosts filled) with its item
    /// of `per_block`, in the same task: one pass over the forest, each block's
    /// ghosts copied straight from its neighbours' interiors. The ghosts are those
    /// of [`GhostPlan::fill`] bit for bit. Parallel over blocks; nothing depends on
    /// the thread count.
    ///
    /// # Panics
    /// If `data` or `per_block` does not have one entry per leaf of the planned
    /// forest, or a block has another layout or lacks a component of `comps`.
    pub fn fill_each<T, I, F>(
        &self,
        data: &mut [BlockData<D>],
        comps: &[(usize, Parity)],
        per_block: I,
        f: F,
    ) where
        T: Send,
        I: IndexedParallelIterator<Item = T>,
        F: Fn(&BlockData<D>, T) + Sync + Send,
    {
        self.fill_each_with_halo(data, &[], comps, per_block, f);
    }

    /// [`GhostPlan::fill_each`] of a plan over slots ([`GhostPlan::for_leaves`]):
    /// fills the ghosts of `data` (the owned slots) reading the interiors of `data`
    /// and of `halo` (the halo slots, which are only read), and calls `f` on each
    /// owned block with its item of `per_block` (one per owned block).
    ///
    /// # Panics
    /// If `data` and `halo` together do not have one block per slot, `per_block`
    /// not one item per block of `data`, a halo slot's plan is not empty, or a
    /// block has another layout or lacks a component of `comps`.
    pub fn fill_each_with_halo<T, I, F>(
        &self,
        data: &mut [BlockData<D>],
        halo: &[BlockData<D>],
        comps: &[(usize, Parity)],
        per_block: I,
        f: F,
    ) where
        T: Send,
        I: IndexedParallelIterator<Item = T>,
        F: Fn(&BlockData<D>, T) + Sync + Send,
    {
        assert_eq!(
            data.len() + halo.len(),
            self.plans.len(),
            "one block per slot"
        );
        assert_eq!(per_block.len(), data.len(), "one item per filled block");
        assert!(
            self.plans[data.len()..]
                .iter()
                .all(|p| p.runs.is_empty() && p.cells.is_empty()),
            "the halo slots' ghosts are not filled"
        );
        let components = comps.iter().map(|&(k, _)| k + 1).max().unwrap_or(0);
        for b in data.iter().chain(halo) {
            assert!(
                b.layout().cells_with_ghosts() == self.cells && b.ncomp() >= components,
                "every block has the planned layout and the components filled"
            );
        }
        let values = SharedValues {
            base: data
                .iter_mut()
                .map(|b| b.as_mut_slice().as_mut_ptr())
                // The halo blocks are only read: their plans write nothing.
                .chain(halo.iter().map(|b| b.as_slice().as_ptr().cast_mut()))
                .collect(),
            cells: self.cells,
        };
        let data_len = data.len();
        let blocks = SharedBlocks(data.as_ptr());
        let (values, blocks) = (&values, &blocks);
        (0..data.len())
            .into_par_iter()
            .zip(per_block)
            .for_each(|(i, item)| {
                // SAFETY: the plans were checked to write only ghost cells of their
                // own block and to read only interior cells, and the halo slots' to
                // write nothing; the blocks were checked to hold every component at
                // the planned layout; only this task writes block `i`, and it has
                // finished writing before the shared reference to it is made.
                let block = unsafe {
                    self.fill_block(i, values, comps);
                    &*blocks.0.add(i)
                };
                if i + 1 < data_len {
                    self.prefetch_sources(i + 1, values, comps);
                }
                f(block, item);
            });
    }
}

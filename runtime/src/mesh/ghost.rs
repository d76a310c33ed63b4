//! Ghost cells of every leaf from the composite field (the union of the leaves'
//! interiors): a copy where the neighbour has the same level, the volume-weighted
//! mean of the covered fine cells where it is finer, the limited linear
//! reconstruction of the covering coarse cell (conservative: its children average
//! to the coarse value) where it is coarser, and mirror images across walls and the
//! symmetry axis (`u(−x) = ±u(x)`, the sign set per component by its [`Parity`]) or
//! wrapped images across periodic boundaries. Ghost values depend on interior values
//! only, so the fill has no ordering between blocks and is deterministic.
//!
//! [`fill_ghosts`] compiles a [`GhostPlan`] of the forest and fills from it;
//! [`fill_ghosts_cellwise`] evaluates every ghost cell through [`Composite`], its slow
//! twin (equal bit for bit). Both find images by [`mirror_image`].

use super::block::{BlockData, BlockLayout, GHOSTS};
use super::forest::{BlockKey, Boundary, Forest, Touching};
use super::geometry::BlockGeometry;
use super::ghost_plan::GhostPlan;
use super::index::{neighbour_offsets, IBox, IVec};
use super::transfer::{restrict_conservative, LinearReconstruction};
use rayon::prelude::*;
use std::collections::BTreeMap;

/// How a component transforms under the mirror image across a wall or the symmetry
/// axis: bit `a` set means odd (sign flip) across boundaries normal to axis `a` (the
/// `a` component of a vector: zero normal velocity; the radial velocity at `r = 0`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Parity(pub u8);

impl Parity {
    /// Even across every boundary (scalars: `n·∇u = 0`).
    pub const EVEN: Parity = Parity(0);

    /// Odd across boundaries normal to `axis`, even across the others.
    pub fn odd_across(axis: usize) -> Parity {
        Parity(1 << axis)
    }

    /// Whether odd across boundaries normal to `axis`.
    pub fn is_odd_across(self, axis: usize) -> bool {
        (self.0 >> axis) & 1 == 1
    }
}

/// The axes (bit `a` for axis `a`) across whose walls or symmetry axis an image was
/// mirrored: a component of parity `p` takes the sign `(−1)^{|mirrors ∩ p|}` there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Mirrors(pub u8);

impl Mirrors {
    /// `±1`, the sign of a component of `parity` at the image.
    pub fn sign(self, parity: Parity) -> f64 {
        if (self.0 & parity.0).count_ones() % 2 == 1 {
            -1.0
        } else {
            1.0
        }
    }
}

/// Maps global cell `g` of `level` into the domain: wrapped across periodic
/// boundaries, mirrored (`g ↦ −1 − g`, `g ↦ 2N − 1 − g`) across walls and the
/// symmetry axis; returns the image and the axes mirrored across.
pub fn mirror_image<const D: usize>(
    forest: &Forest<D>,
    level: u8,
    g: IVec<D>,
) -> (IVec<D>, Mirrors) {
    let extent = forest.cells_per_axis(level);
    let mut out = g;
    let mut mirrors = 0u8;
    for a in 0..D {
        let (x, e) = (g.0[a], extent.0[a]);
        let side = if x < 0 {
            0
        } else if x >= e {
            1
        } else {
            continue;
        };
        match forest.domain().boundaries[a][side] {
            Boundary::Periodic => out.0[a] = x.rem_euclid(e),
            Boundary::Wall | Boundary::SymmetryAxis => {
                out.0[a] = if side == 0 { -1 - x } else { 2 * e - 1 - x };
                mirrors |= 1 << a;
            }
        }
    }
    (out, Mirrors(mirrors))
}

/// Read access to the composite field of a forest and its per-leaf data.
#[derive(Clone, Copy, Debug)]
pub struct Composite<'a, const D: usize> {
    forest: &'a Forest<D>,
    data: &'a [BlockData<D>],
}

impl<'a, const D: usize> Composite<'a, D> {
    /// The composite of `data[id]` on leaf `id`.
    ///
    /// # Panics
    /// If `data.len() != forest.len()`.
    pub fn new(forest: &'a Forest<D>, data: &'a [BlockData<D>]) -> Self {
        assert_eq!(data.len(), forest.len(), "one BlockData per leaf");
        Composite { forest, data }
    }

    /// The metric of the whole of `level` (global cell indices).
    pub fn level_geometry(&self, level: u8) -> BlockGeometry<D> {
        BlockGeometry {
            first: IVec::zero(),
            ..self.forest.block_geometry(&BlockKey {
                level,
                coords: IVec::zero(),
            })
        }
    }

    /// Maps global cell `g` of `level` into the domain: wrapped across periodic
    /// boundaries, mirrored (`g ↦ −1 − g`, `g ↦ 2N − 1 − g`) across walls and the
    /// symmetry axis; returns the image and the sign of the component's value there.
    pub fn resolve(&self, level: u8, g: IVec<D>, parity: Parity) -> (IVec<D>, f64) {
        let (image, mirrors) = mirror_image(self.forest, level, g);
        (image, mirrors.sign(parity))
    }

    /// The composite average of component `comp` over global cell `g` of `level`
    /// (inside the domain): the covering leaf's cell if it is at `level` or coarser
    /// (piecewise constant), else the volume-weighted mean of the children.
    pub fn average(&self, comp: usize, level: u8, g: IVec<D>) -> f64 {
        let n = self.forest.layout().n as i64;
        let key = BlockKey {
            level,
            coords: g.map(|x| x.div_euclid(n)),
        };
        match self.forest.covering(&key) {
            Some(id) => {
                let lk = self.forest.key(id);
                let cell = g.coarsen((level - lk.level) as u32) - lk.coords * n;
                self.data[id.0].get(comp, cell)
            }
            None => {
                let geom = self.level_geometry(level + 1);
                restrict_conservative((0..1usize << D).map(|b| {
                    let c = g.child(b);
                    (geom.cell_volume(c), self.average(comp, level + 1, c))
                }))
            }
        }
    }

    /// The limited linear reconstruction in global cell `c` of `level`, from the
    /// composite averages of its face neighbours (mirrored or wrapped as needed).
    pub fn reconstruction(
        &self,
        comp: usize,
        parity: Parity,
        level: u8,
        c: IVec<D>,
    ) -> LinearReconstruction<D> {
        let geom = self.level_geometry(level);
        let side = |a: usize, s: i64| {
            let nb = c + IVec::unit(a, s);
            let (img, sign) = self.resolve(level, nb, parity);
            (
                geom.cell_centroid(nb)[a],
                sign * self.average(comp, level, img),
            )
        };
        LinearReconstruction::new(
            geom.geometry,
            geom.cell_lo(c),
            geom.cell_hi(c),
            self.average(comp, level, c),
            std::array::from_fn(|a| side(a, -1)),
            std::array::from_fn(|a| side(a, 1)),
        )
    }

    /// The value a ghost (or any) cell `g` of `level` takes: its in-domain image's
    /// composite average if covered at `level` or finer, else the coarse cell's
    /// reconstruction averaged over the image cell; times the parity sign.
    pub fn ghost_value(&self, comp: usize, parity: Parity, level: u8, g: IVec<D>) -> f64 {
        self.ghost_value_memo(comp, parity, level, g, &mut ReconstructionMemo::new())
    }

    /// [`Composite::ghost_value`] reusing the coarse reconstructions already in
    /// `memo` (the fine ghosts of one coarse cell share it); same result bit for bit.
    pub fn ghost_value_memo(
        &self,
        comp: usize,
        parity: Parity,
        level: u8,
        g: IVec<D>,
        memo: &mut ReconstructionMemo<D>,
    ) -> f64 {
        let (img, sign) = self.resolve(level, g, parity);
        let n = self.forest.layout().n as i64;
        let key = BlockKey {
            level,
            coords: img.map(|x| x.div_euclid(n)),
        };
        match self.forest.covering(&key) {
            Some(id) if self.forest.key(id).level < level => {
                let m = self.forest.key(id).level;
                let c = img.coarsen((level - m) as u32);
                let rec = *memo
                    .0
                    .entry((comp, parity, m, c))
                    .or_insert_with(|| self.reconstruction(comp, parity, m, c));
                let geom = self.level_geometry(level);
                sign * rec.sub_cell_average(geom.geometry, geom.cell_lo(img), geom.cell_hi(img))
            }
            _ => sign * self.average(comp, level, img),
        }
    }
}

/// Reconstructions of coarse cells by (component, parity, level, cell).
#[derive(Clone, Debug, Default)]
pub struct ReconstructionMemo<const D: usize>(
    BTreeMap<(usize, Parity, u8, IVec<D>), LinearReconstruction<D>>,
);

impl<const D: usize> ReconstructionMemo<D> {
    /// An empty memo.
    pub fn new() -> Self {
        ReconstructionMemo(BTreeMap::new())
    }
}

/// The ghost cells of a block in the neighbour region `offset ∈ {−1, 0, 1}^D`
/// (block-local indices).
pub fn ghost_region<const D: usize>(layout: BlockLayout<D>, offset: IVec<D>) -> IBox<D> {
    let (n, g) = (layout.n as i64, GHOSTS as i64);
    let mut b = IBox::new(IVec::zero(), IVec::zero());
    for a in 0..D {
        let (lo, hi) = match offset.0[a] {
            -1 => (-g, 0),
            0 => (0, n),
            _ => (n, n + g),
        };
        b.lo.0[a] = lo;
        b.hi.0[a] = hi;
    }
    b
}

/// The ghost values of leaf `i` for `comps`, in (region, component, cell) order.
fn block_ghosts<const D: usize>(
    composite: &Composite<'_, D>,
    i: usize,
    comps: &[(usize, Parity)],
) -> Vec<f64> {
    let forest = composite.forest;
    let layout = forest.layout();
    let key = forest.leaves()[i];
    let n = layout.n as i64;
    let mut out = Vec::new();
    let mut memo = ReconstructionMemo::new();
    for off in neighbour_offsets::<D>() {
        let region = ghost_region(layout, off);
        let same = match forest.touching_leaves(&key, off) {
            Touching::Leaves(ids) if ids.len() == 1 && forest.key(ids[0]).level == key.level => {
                Some(ids[0])
            }
            _ => None,
        };
        for &(comp, parity) in comps {
            match same {
                Some(nid) => {
                    let src = &composite.data[nid.0];
                    out.extend(region.iter().map(|c| src.get(comp, c - off * n)));
                }
                None => out.extend(region.iter().map(|c| {
                    composite.ghost_value_memo(
                        comp,
                        parity,
                        key.level,
                        key.coords * n + c,
                        &mut memo,
                    )
                })),
            }
        }
    }
    out
}

/// Fills the ghost cells of every leaf for components `comps` (index, parity) from
/// the interiors (see the module documentation) by a [`GhostPlan`] of `forest`.
/// Parallel over blocks; the result does not depend on the thread count.
///
/// # Panics
/// If `data.len() != forest.len()`.
pub fn fill_ghosts<const D: usize>(
    forest: &Forest<D>,
    data: &mut [BlockData<D>],
    comps: &[(usize, Parity)],
) {
    assert_eq!(data.len(), forest.len(), "one BlockData per leaf");
    GhostPlan::new(forest).fill(data, comps, &mut Vec::new());
}

/// [`fill_ghosts`] evaluated cell by cell through [`Composite::ghost_value_memo`]:
/// its slow twin.
///
/// # Panics
/// If `data.len() != forest.len()`.
pub fn fill_ghosts_cellwise<const D: usize>(
    forest: &Forest<D>,
    data: &mut [BlockData<D>],
    comps: &[(usize, Parity)],
) {
    let ghosts: Vec<Vec<f64>> = {
        let composite = Composite::new(forest, data);
        (0..forest.len())
            .into_par_iter()
            .map(|i| block_ghosts(&composite, i, comps))
            .collect()
    };
    let layout = forest.layout();
    data.par_iter_mut().zip(ghosts).for_each(|(block, values)| {
        let mut it = values.into_iter();
        for off in neighbour_offsets::<D>() {
            let region = ghost_region(layout, off);
            for &(comp, _) in comps {
                for c in region.iter() {
                    block.set(comp, c, it.next().expect("one value per ghost cell"));
                }
            }
        }
    });
}

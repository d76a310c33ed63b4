//! Plain, slow twins of the optimised mesh operations, for tests: the composite
//! painted onto a uniform grid at the finest level (each leaf cell replicated into
//! the finest cells it covers), averages by brute-force sums over that grid,
//! neighbours by testing every pair of leaves for a shared face, and ghost values
//! from the uniform grid. They share only the maths of one cell
//! ([`LinearReconstruction`], [`Geometry`]) with the fast versions, not the lookups.

use super::block::{BlockData, GHOSTS};
use super::forest::{BlockId, Boundary, Forest, Neighbour};
use super::geometry::{BlockGeometry, Geometry};
use super::ghost::{ghost_region, Parity};
use super::index::{neighbour_offsets, Face, IBox, IVec, Side};
use super::transfer::LinearReconstruction;

/// The composite of a forest's data on a uniform grid at its finest level.
#[derive(Clone, Debug)]
pub struct UniformComposite<const D: usize> {
    finest: u8,
    n: i64,
    cells: IBox<D>,
    boundaries: [[Boundary; 2]; D],
    geometry: Geometry,
    origin: [f64; D],
    dx_finest: [f64; D],
    /// `values[comp][linear index]`.
    values: Vec<Vec<f64>>,
    /// Level of the leaf covering each finest cell.
    leaf_level: Vec<u8>,
}

impl<const D: usize> UniformComposite<D> {
    /// Paints every leaf's interior onto the finest uniform grid.
    pub fn new(forest: &Forest<D>, data: &[BlockData<D>]) -> Self {
        let finest = forest.max_level();
        let n = forest.layout().n as i64;
        let cells = IBox::new(IVec::zero(), forest.cells_per_axis(finest));
        let ncomp = data.first().map_or(0, BlockData::ncomp);
        let mut values = vec![vec![f64::NAN; cells.len()]; ncomp];
        let mut leaf_level = vec![u8::MAX; cells.len()];
        for (key, block) in forest.leaves().iter().zip(data) {
            let k = (finest - key.level) as u32;
            for c in forest.layout().interior().iter() {
                let g = key.coords * n + c;
                let sub = IBox::new(g.refine(k), (g + IVec::splat(1)).refine(k));
                for f in sub.iter() {
                    let li = cells.linear_index(f);
                    leaf_level[li] = key.level;
                    for (comp, vals) in values.iter_mut().enumerate() {
                        vals[li] = block.get(comp, c);
                    }
                }
            }
        }
        let d = forest.domain();
        UniformComposite {
            finest,
            n,
            cells,
            boundaries: d.boundaries,
            geometry: d.geometry,
            origin: d.lo,
            dx_finest: forest.cell_size(finest),
            values,
            leaf_level,
        }
    }

    fn level_geometry(&self, level: u8) -> BlockGeometry<D> {
        let k = (self.finest - level) as i32;
        BlockGeometry {
            geometry: self.geometry,
            origin: self.origin,
            first: IVec::zero(),
            dx: self.dx_finest.map(|d| d * 2f64.powi(k)),
            n: self.n as usize,
        }
    }

    /// The finest cells inside global cell `g` of `level`.
    fn finest_cells(&self, level: u8, g: IVec<D>) -> IBox<D> {
        let k = (self.finest - level) as u32;
        IBox::new(g.refine(k), (g + IVec::splat(1)).refine(k))
    }

    /// `Σ V u / Σ V` over the finest cells inside global cell `g` of `level`.
    pub fn average(&self, comp: usize, level: u8, g: IVec<D>) -> f64 {
        let geom = self.level_geometry(self.finest);
        let (mut vol, mut sum) = (0.0, 0.0);
        for f in self.finest_cells(level, g).iter() {
            let v = geom.cell_volume(f);
            vol += v;
            sum += v * self.values[comp][self.cells.linear_index(f)];
        }
        sum / vol
    }

    /// `Σ V u` over the domain.
    pub fn total(&self, comp: usize) -> f64 {
        let geom = self.level_geometry(self.finest);
        self.cells
            .iter()
            .map(|f| geom.cell_volume(f) * self.values[comp][self.cells.linear_index(f)])
            .sum()
    }

    /// Mirror or wrap of global cell `g` at `level` into the domain, and its sign.
    fn image(&self, level: u8, g: IVec<D>, parity: Parity) -> (IVec<D>, f64) {
        let k = (self.finest - level) as u32;
        let mut out = g;
        let mut sign = 1.0;
        for a in 0..D {
            let e = self.cells.hi.0[a] >> k;
            let x = g.0[a];
            let side = if x < 0 {
                0
            } else if x >= e {
                1
            } else {
                continue;
            };
            if self.boundaries[a][side] == Boundary::Periodic {
                out.0[a] = if side == 0 { x + e } else { x - e };
            } else {
                out.0[a] = if side == 0 { -1 - x } else { 2 * e - 1 - x };
                if parity.is_odd_across(a) {
                    sign = -sign;
                }
            }
        }
        (out, sign)
    }

    /// The ghost value of global cell `g` at `level` by brute force: the average over
    /// the image if it is covered at `level` or finer; else the reconstruction of the
    /// covering coarse cell with neighbours averaged from the uniform grid.
    pub fn ghost_value(&self, comp: usize, parity: Parity, level: u8, g: IVec<D>) -> f64 {
        let (img, sign) = self.image(level, g, parity);
        let first = self.finest_cells(level, img).lo;
        let m = self.leaf_level[self.cells.linear_index(first)];
        if m >= level {
            return sign * self.average(comp, level, img);
        }
        let c = img.coarsen((level - m) as u32);
        let geom = self.level_geometry(m);
        let side = |a: usize, s: i64| {
            let nb = c + IVec::unit(a, s);
            let (im, sg) = self.image(m, nb, parity);
            (geom.cell_centroid(nb)[a], sg * self.average(comp, m, im))
        };
        let rec = LinearReconstruction::new(
            self.geometry,
            geom.cell_lo(c),
            geom.cell_hi(c),
            self.average(comp, m, c),
            std::array::from_fn(|a| side(a, -1)),
            std::array::from_fn(|a| side(a, 1)),
        );
        let fine = self.level_geometry(level);
        sign * rec.sub_cell_average(self.geometry, fine.cell_lo(img), fine.cell_hi(img))
    }
}

/// `data` with every ghost cell of `comps` recomputed by brute force from the
/// uniform composite.
pub fn fill_ghosts_reference<const D: usize>(
    forest: &Forest<D>,
    data: &[BlockData<D>],
    comps: &[(usize, Parity)],
) -> Vec<BlockData<D>> {
    let uni = UniformComposite::new(forest, data);
    let n = forest.layout().n as i64;
    let mut out = data.to_vec();
    for (key, block) in forest.leaves().iter().zip(out.iter_mut()) {
        for off in neighbour_offsets::<D>() {
            for c in ghost_region(forest.layout(), off).iter() {
                for &(comp, parity) in comps {
                    block.set(
                        comp,
                        c,
                        uni.ghost_value(comp, parity, key.level, key.coords * n + c),
                    );
                }
            }
        }
    }
    debug_assert!(GHOSTS as i64 <= n);
    out
}

/// `Σ V u` of component `comp` over every leaf interior, in leaf order.
pub fn total<const D: usize>(forest: &Forest<D>, data: &[BlockData<D>], comp: usize) -> f64 {
    forest
        .ids()
        .map(|id| {
            let geom = forest.geometry(id);
            forest
                .layout()
                .interior()
                .iter()
                .map(|c| geom.cell_volume(c) * data[id.0].get(comp, c))
                .sum::<f64>()
        })
        .sum()
}

/// The extent of leaf `id` in units of finest-possible blocks at `level`.
fn extent<const D: usize>(forest: &Forest<D>, id: BlockId, level: u8) -> IBox<D> {
    let k = forest.key(id);
    let s = (level - k.level) as u32;
    IBox::new(k.coords.refine(s), (k.coords + IVec::splat(1)).refine(s))
}

/// What lies across `face` of leaf `id`, by testing every leaf (and its periodic
/// images) for a face of positive measure shared with it.
pub fn face_neighbour_reference<const D: usize>(
    forest: &Forest<D>,
    id: BlockId,
    face: Face,
) -> Neighbour {
    let level = forest.max_level();
    let me = extent(forest, id, level);
    let total = forest.blocks_per_axis(level);
    let a = face.axis;
    let plane = match face.side {
        Side::Lo => me.lo.0[a],
        Side::Hi => me.hi.0[a],
    };
    let outside = plane == 0 || plane == total.0[a];
    let boundary = forest.domain().boundary(face);
    if outside && boundary != Boundary::Periodic {
        return Neighbour::Boundary(boundary);
    }
    let mut found = Vec::new();
    for other in forest.ids() {
        let ex = extent(forest, other, level);
        for shift in [-1i64, 0, 1] {
            if shift != 0 && !outside {
                continue;
            }
            let sx = ex.shift(IVec::unit(a, shift * total.0[a]));
            let touches_plane = match face.side {
                Side::Lo => sx.hi.0[a] == plane,
                Side::Hi => sx.lo.0[a] == plane,
            };
            let overlaps = (0..D)
                .filter(|&b| b != a)
                .all(|b| sx.lo.0[b].max(me.lo.0[b]) < sx.hi.0[b].min(me.hi.0[b]));
            if touches_plane && overlaps {
                found.push(other);
            }
        }
    }
    found.sort();
    found.dedup();
    let my = forest.key(id).level;
    let theirs = forest.key(found[0]).level;
    if theirs == my {
        Neighbour::Same(found[0])
    } else if theirs < my {
        Neighbour::Coarser(found[0])
    } else {
        Neighbour::Finer(found)
    }
}

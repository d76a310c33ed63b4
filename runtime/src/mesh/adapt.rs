//! Where the mesh must be fine, and regridding to it. A cell is flagged when a phase
//! field lies inside the interface band `(band_lo, band_hi)` or when a watched field
//! jumps by more than its threshold across one of the cell's faces; a leaf is refined
//! (to `max_level`) if a flagged cell lies within `buffer` cells of its interior,
//! and coarsened (to `min_level`) otherwise; [`stable_coarsening`] keeps a family
//! whose would-be parent is itself flagged (the parent's buffer reaches twice as far
//! as its children's, so such a family would be refined again at the next regrid).
//! Data move conservatively: copies where
//! a leaf is unchanged, [`prolong_conservative`] into new children,
//! [`restrict_block`] into new parents.

use super::block::{BlockData, GHOSTS};
use super::forest::{Forest, Mark};
use super::ghost::{fill_ghosts, Composite, Parity};
use super::index::IVec;
use super::transfer::{prolong_conservative, restrict_block};
use rayon::prelude::*;

/// Refinement criteria.
#[derive(Clone, Debug, PartialEq)]
pub struct RefinementCriteria {
    /// Components that are phase fields (interface band indicator).
    pub phase_components: Vec<usize>,
    /// The interface band: a phase value strictly inside `(band.0, band.1)` flags
    /// its cell. Default `(0.01, 0.99)`.
    pub band: (f64, f64),
    /// `(component, threshold)`: `|u_i − u_j| > threshold` across a face flags both
    /// cells.
    pub gradient: Vec<(usize, f64)>,
    /// Cells of buffer around flagged cells, at most [`GHOSTS`] (the indicator reads
    /// the filled ghost layers, not further neighbours).
    pub buffer: usize,
    /// No leaf coarser than this.
    pub min_level: u8,
    /// No leaf finer than this.
    pub max_level: u8,
}

impl Default for RefinementCriteria {
    fn default() -> Self {
        RefinementCriteria {
            phase_components: Vec::new(),
            band: (0.01, 0.99),
            gradient: Vec::new(),
            buffer: GHOSTS,
            min_level: 0,
            max_level: 3,
        }
    }
}

/// Whether leaf data (ghosts filled) hold a flagged cell within `buffer` cells of the
/// interior.
pub fn block_flagged<const D: usize>(block: &BlockData<D>, criteria: &RefinementCriteria) -> bool {
    let layout = block.layout();
    let buffer = criteria.buffer.min(GHOSTS) as i64;
    let window = layout.interior().grow(buffer);
    let all = layout.with_ghosts();
    let (lo, hi) = criteria.band;
    window.iter().any(|c| {
        criteria.phase_components.iter().any(|&p| {
            let v = block.get(p, c);
            v > lo && v < hi
        }) || criteria.gradient.iter().any(|&(comp, thr)| {
            let u = block.get(comp, c);
            (0..D).any(|a| {
                [-1, 1].into_iter().any(|s| {
                    let nb = c + IVec::unit(a, s);
                    all.contains(nb) && (block.get(comp, nb) - u).abs() > thr
                })
            })
        })
    })
}

/// One mark per leaf from the criteria (data with ghosts filled).
pub fn refinement_marks<const D: usize>(
    forest: &Forest<D>,
    data: &[BlockData<D>],
    criteria: &RefinementCriteria,
) -> Vec<Mark> {
    data.par_iter()
        .zip(forest.leaves().par_iter())
        .map(|(block, key)| {
            if key.level < criteria.min_level {
                Mark::Refine
            } else if key.level > criteria.max_level {
                Mark::Coarsen
            } else if block_flagged(block, criteria) {
                if key.level < criteria.max_level {
                    Mark::Refine
                } else {
                    Mark::Keep
                }
            } else if key.level > criteria.min_level {
                Mark::Coarsen
            } else {
                Mark::Keep
            }
        })
        .collect()
}

/// Turns the `Coarsen` marks of every family of sibling leaves into `Keep` where the
/// parent block they would merge into — interior the conservative restriction of the
/// children, ghosts the composite ghost values at the parent's level — would itself be
/// flagged by `criteria` (so the next regrid would refine it again). `data` must have
/// its ghosts filled; `parities[c]` is the parity of component `c`.
pub fn stable_coarsening<const D: usize>(
    forest: &Forest<D>,
    data: &[BlockData<D>],
    parities: &[Parity],
    criteria: &RefinementCriteria,
    marks: &mut [Mark],
) {
    let fam = 1usize << D;
    let layout = forest.layout();
    let n = layout.n as i64;
    let comps: Vec<usize> = (0..parities.len()).collect();
    let composite = Composite::new(forest, data);
    let starts: Vec<usize> = (0..forest.len())
        .filter(|&i| {
            let k = forest.leaves()[i];
            k.level > 0
                && k.coords.child_index() == 0
                && i + fam <= forest.len()
                && (0..fam).all(|j| {
                    forest.leaves()[i + j] == k.parent().expect("level > 0").child(j)
                        && marks[i + j] == Mark::Coarsen
                })
        })
        .collect();
    let keep: Vec<bool> = starts
        .par_iter()
        .map(|&i| {
            let parent = forest.leaves()[i].parent().expect("level > 0");
            let mut block = BlockData::zeros(layout, parities.len());
            for j in 0..fam {
                let id = super::forest::BlockId(i + j);
                restrict_block(
                    &data[i + j].view(),
                    &forest.geometry(id),
                    j,
                    &mut block.view_mut(),
                    &comps,
                );
            }
            for c in layout.with_ghosts().iter() {
                if layout.interior().contains(c) {
                    continue;
                }
                for (comp, &parity) in parities.iter().enumerate() {
                    let v =
                        composite.ghost_value(comp, parity, parent.level, parent.coords * n + c);
                    block.set(comp, c, v);
                }
            }
            block_flagged(&block, criteria)
        })
        .collect();
    for (&i, k) in starts.iter().zip(keep) {
        if k {
            marks[i..i + fam].fill(Mark::Keep);
        }
    }
}

/// The data of `new` from the data of `old` (ghosts filled for every component, one
/// parity per component), interiors only: copies, one-level prolongations and
/// restrictions; any other relation (several levels) falls back to the composite
/// reconstruction, still conservative. Ghosts of the result are left as copied or
/// zero; fill them before use.
pub fn transfer<const D: usize>(
    old: &Forest<D>,
    old_data: &[BlockData<D>],
    new: &Forest<D>,
    parities: &[Parity],
) -> Vec<BlockData<D>> {
    let layout = new.layout();
    let ncomp = parities.len();
    let comps: Vec<usize> = (0..ncomp).collect();
    let composite = Composite::new(old, old_data);
    new.leaves()
        .par_iter()
        .map(|key| {
            if let Some(id) = old.find(key) {
                return old_data[id.0].clone();
            }
            let mut out = BlockData::zeros(layout, ncomp);
            let fine_geom = new.block_geometry(key);
            if let Some(pid) = old.covering(key) {
                let pk = old.key(pid);
                if pk.level + 1 == key.level {
                    prolong_conservative(
                        &old_data[pid.0].view(),
                        &old.geometry(pid),
                        key.coords.child_index(),
                        &mut out.view_mut(),
                        &fine_geom,
                        &comps,
                    );
                    return out;
                }
            } else {
                let range = old.descendants(key);
                let one_level = range.len() == 1 << D
                    && old.leaves()[range.clone()]
                        .iter()
                        .all(|k| k.level == key.level + 1);
                if one_level {
                    for id in range {
                        let ck = old.leaves()[id];
                        restrict_block(
                            &old_data[id].view(),
                            &old.block_geometry(&ck),
                            ck.coords.child_index(),
                            &mut out.view_mut(),
                            &comps,
                        );
                    }
                    return out;
                }
            }
            let n = layout.n as i64;
            for c in layout.interior().iter() {
                for (comp, &parity) in parities.iter().enumerate() {
                    let v = composite.ghost_value(comp, parity, key.level, key.coords * n + c);
                    out.set(comp, c, v);
                }
            }
            out
        })
        .collect()
}

/// One regrid step: fills the ghosts of `data` (every component; `parities[c]` for
/// component `c`), marks leaves by `criteria`, adapts the forest (balanced), moves
/// the data conservatively and fills the new ghosts.
pub fn regrid<const D: usize>(
    forest: &Forest<D>,
    data: &mut [BlockData<D>],
    parities: &[Parity],
    criteria: &RefinementCriteria,
) -> (Forest<D>, Vec<BlockData<D>>) {
    let comps: Vec<(usize, Parity)> = parities.iter().copied().enumerate().collect();
    fill_ghosts(forest, data, &comps);
    let marks = refinement_marks(forest, data, criteria);
    let new = forest.adapt(&marks);
    let mut new_data = transfer(forest, data, &new, parities);
    fill_ghosts(&new, &mut new_data, &comps);
    (new, new_data)
}

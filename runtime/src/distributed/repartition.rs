//! Moving block data to the owners of a new partition of the same forest: the
//! leaves of `old_p ∩ new_q` go from rank `p` to rank `q` as one message of their
//! whole storage (every component, ghosts included, in leaf order), so nothing is
//! recomputed and every value arrives bit for bit; the leaves a rank keeps are
//! moved, not copied.

use super::{send_and_receive, tags, RankForest};
use crate::mesh::{BlockData, Partition};
use mpi::traits::Communicator;
use std::ops::Range;

fn intersect(a: &Range<usize>, b: &Range<usize>) -> Range<usize> {
    a.start.max(b.start)..a.end.min(b.end).max(a.start.max(b.start))
}

/// The data `data` (one block of `ncomp` components per leaf of `rf`'s part) moved
/// to the parts of `to`, and the view of the new layout (a collective: every rank
/// calls it with the same partitions).
///
/// # Panics
/// If `to` does not partition the same leaves over the same ranks, or `data` does
/// not match the owned leaves.
pub fn repartition<C: Communicator, const D: usize>(
    comm: &C,
    rf: &RankForest<D>,
    to: Partition,
    data: Vec<BlockData<D>>,
    ncomp: usize,
) -> (RankForest<D>, Vec<BlockData<D>>) {
    rf.check_data(&data, ncomp);
    let new = RankForest::for_rank(rf.rank(), rf.partition().parts(), rf.forest().clone(), to)
        .unwrap_or_else(|e| panic!("repartition: {e}"));
    let (old_own, new_own) = (rf.owned(), new.owned());
    let layout = rf.forest().layout();
    let per_block = ncomp * layout.cells_with_ghosts();
    let ranks = rf.partition().parts();
    let me = rf.rank();
    let packed: Vec<(usize, Vec<f64>)> = (0..ranks)
        .filter(|&q| q != me)
        .filter_map(|q| {
            let moving = intersect(&old_own, &new.partition().range(q));
            (!moving.is_empty()).then(|| {
                let mut buf = Vec::with_capacity(moving.len() * per_block);
                for leaf in moving {
                    buf.extend_from_slice(data[leaf - old_own.start].as_slice());
                }
                (q, buf)
            })
        })
        .collect();
    let mut incoming: Vec<(usize, Range<usize>, Vec<f64>)> = (0..ranks)
        .filter(|&p| p != me)
        .filter_map(|p| {
            let arriving = intersect(&rf.partition().range(p), &new_own);
            (!arriving.is_empty()).then(|| {
                let len = arriving.len() * per_block;
                (p, arriving, vec![0.0; len])
            })
        })
        .collect();
    send_and_receive(
        comm,
        packed.iter().map(|(q, buf)| (*q, buf.as_slice())),
        incoming
            .iter_mut()
            .map(|(p, _, buf)| (*p, buf.as_mut_slice())),
        tags::BLOCKS,
    );
    let mut slots: Vec<Option<BlockData<D>>> = vec![None; new_own.len()];
    let kept = intersect(&old_own, &new_own);
    for (i, block) in data.into_iter().enumerate() {
        let leaf = old_own.start + i;
        if kept.contains(&leaf) {
            slots[leaf - new_own.start] = Some(block);
        }
    }
    for (_, arriving, buf) in incoming {
        for (leaf, values) in arriving.zip(buf.chunks_exact(per_block)) {
            let mut block = BlockData::zeros(layout, ncomp);
            block.as_mut_slice().copy_from_slice(values);
            slots[leaf - new_own.start] = Some(block);
        }
    }
    let blocks = slots
        .into_iter()
        .enumerate()
        .map(|(i, b)| {
            b.unwrap_or_else(|| panic!("leaf {} arrived from no rank", new_own.start + i))
        })
        .collect();
    (new, blocks)
}

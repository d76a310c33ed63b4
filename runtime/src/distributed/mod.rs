//! The block forest split across MPI ranks (feature `mpi`, rsmpi over the system's
//! MPI): every rank keeps the whole forest's topology (a few words per leaf) and
//! owns the field data of one contiguous Morton range of leaves
//! ([`Partition`]), [`RankForest`]. On top of it:
//!
//! - [`ghost`]: the ghost fill of the owned blocks, equal bit for bit to the serial
//!   [`fill_ghosts`](crate::mesh::fill_ghosts) — the serial plan of the owned leaves
//!   ([`GhostPlan::for_leaves`](crate::mesh::GhostPlan::for_leaves)) run after
//!   non-blocking sends and receives of exactly the interior cells it reads on
//!   other ranks (no second copy of the interpolation rules);
//! - [`repartition`](mod@repartition): block data (every component, ghosts
//!   included) moved to the owners of a new partition;
//! - [`reduce`]: sums whose terms are per-block partials gathered and added in
//!   Morton order (bit-identical to the serial sums, which add the same partials in
//!   the same order), exact minima and maxima, and the first non-finite value
//!   naming its rank, block, cell and field;
//! - [`simulation`]: the explicit phase-field step of the owned blocks
//!   ([`DistributedSimulation`]), the serial integrator and right-hand side with
//!   ghosts and fine fluxes exchanged, equal bit for bit to the serial
//!   [`Simulation`](crate::solver::Simulation).
//!
//! Every collective here is called by every rank of the communicator, in the same
//! order, with the same forest and partition.

pub mod ghost;
pub mod reduce;
pub mod repartition;
pub mod simulation;

pub use ghost::DistributedGhosts;
pub use reduce::{
    any_rank, distributed_total_energy, distributed_volume_sum, first_non_finite, global_max,
    global_min, ordered_sum, NonFiniteCell,
};
pub use repartition::repartition;
pub use simulation::DistributedSimulation;

use crate::mesh::{BlockData, Forest, Partition};
use mpi::datatype::{Partition as Parts, PartitionMut};
use mpi::traits::{Communicator, CommunicatorCollectives, Destination, Source};
use mpi::Count;
use std::ops::Range;

/// Message tags, one per kind of exchange (matching is also ordered per pair).
pub(crate) mod tags {
    /// The values of the cells a rank's ghost plan reads on another rank.
    pub const GHOST_VALUES: i32 = 18_02;
    /// Whole blocks moving to a new owner.
    pub const BLOCKS: i32 = 18_03;
    /// Fine face fluxes sent to the owner of the coarse side (refluxing).
    pub const FINE_FLUXES: i32 = 18_04;
    /// The halo entries of a distributed sparse matrix–vector product or sweep.
    pub const HALO_VALUES: i32 = 18_05;
    /// The running sum of an index-ordered reduction, passed up the ranks.
    pub const RUNNING_SUM: i32 = 18_06;
    /// The greedy colours of the rows a higher rank's rows couple to.
    pub const COLOURS: i32 = 18_07;
    /// The rows of a matrix another rank's product reaches.
    pub const HALO_ROWS: i32 = 18_08;
}

/// Every rank's list for every other: `lists[q]` goes to rank `q`, and entry `q` of
/// the result is what rank `q` sent this rank (one all-to-all of the counts and one
/// of the lists; a collective). How a rank tells the owners which of their entries
/// it reads.
pub(crate) fn exchange_lists<C: Communicator>(comm: &C, lists: &[Vec<u64>]) -> Vec<Vec<u64>> {
    let ranks = comm.size() as usize;
    assert_eq!(lists.len(), ranks, "one list per rank");
    let send_counts: Vec<Count> = lists.iter().map(|r| r.len() as Count).collect();
    let mut recv_counts: Vec<Count> = vec![0; ranks];
    comm.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
    let displs = |counts: &[Count]| -> Vec<Count> {
        counts
            .iter()
            .scan(0, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect()
    };
    let flat: Vec<u64> = lists.concat();
    let mut incoming = vec![0u64; recv_counts.iter().map(|&c| c as usize).sum()];
    let (send_displs, recv_displs) = (displs(&send_counts), displs(&recv_counts));
    {
        let send = Parts::new(&flat[..], &send_counts[..], &send_displs[..]);
        let mut recv = PartitionMut::new(&mut incoming[..], &recv_counts[..], &recv_displs[..]);
        comm.all_to_all_varcount_into(&send, &mut recv);
    }
    let mut at = 0usize;
    recv_counts
        .iter()
        .map(|&count| {
            let list = incoming[at..at + count as usize].to_vec();
            at += count as usize;
            list
        })
        .collect()
}

/// Sends every `(peer, values)` of `sends` and receives every `(peer, buffer)` of
/// `receives` (each buffer its message's length) under `tag`: non-blocking, every
/// message waited for before it returns.
pub(crate) fn send_and_receive<'a, C: Communicator>(
    comm: &C,
    sends: impl IntoIterator<Item = (usize, &'a [f64])>,
    receives: impl IntoIterator<Item = (usize, &'a mut [f64])>,
    tag: i32,
) {
    mpi::request::scope(|scope| {
        let mut pending = Vec::new();
        for (peer, buf) in receives {
            pending.push(
                comm.process_at_rank(peer as i32)
                    .immediate_receive_into_with_tag(scope, buf, tag),
            );
        }
        for (peer, buf) in sends {
            pending.push(
                comm.process_at_rank(peer as i32)
                    .immediate_send_with_tag(scope, buf, tag),
            );
        }
        for request in pending {
            request.wait();
        }
    });
}

/// One rank's view of a partitioned forest: the whole topology, the partition and
/// this rank's place in it.
#[derive(Clone, Debug, PartialEq)]
pub struct RankForest<const D: usize> {
    forest: Forest<D>,
    partition: Partition,
    rank: usize,
}

/// Why a forest, partition and communicator do not fit together.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LayoutError {
    /// The partition has a different number of parts than the communicator ranks.
    Parts {
        /// Parts of the partition.
        parts: usize,
        /// Ranks of the communicator.
        ranks: usize,
    },
    /// The partition covers a different number of leaves than the forest has.
    Leaves {
        /// Leaves partitioned.
        partitioned: usize,
        /// Leaves of the forest.
        forest: usize,
    },
}

impl std::fmt::Display for LayoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LayoutError::Parts { parts, ranks } => write!(
                f,
                "a partition into {parts} parts on a communicator of {ranks} ranks"
            ),
            LayoutError::Leaves {
                partitioned,
                forest,
            } => write!(
                f,
                "a partition of {partitioned} leaves for a forest of {forest} leaves"
            ),
        }
    }
}

impl std::error::Error for LayoutError {}

impl<const D: usize> RankForest<D> {
    /// The view of rank `comm.rank()` of `forest` split by `partition`, one part
    /// per rank.
    pub fn new<C: Communicator>(
        comm: &C,
        forest: Forest<D>,
        partition: Partition,
    ) -> Result<Self, LayoutError> {
        Self::for_rank(
            comm.rank() as usize,
            comm.size() as usize,
            forest,
            partition,
        )
    }

    /// The view of rank `rank` of `ranks` (no communicator needed).
    pub fn for_rank(
        rank: usize,
        ranks: usize,
        forest: Forest<D>,
        partition: Partition,
    ) -> Result<Self, LayoutError> {
        if partition.parts() != ranks {
            return Err(LayoutError::Parts {
                parts: partition.parts(),
                ranks,
            });
        }
        if partition.leaves() != forest.len() {
            return Err(LayoutError::Leaves {
                partitioned: partition.leaves(),
                forest: forest.len(),
            });
        }
        Ok(RankForest {
            forest,
            partition,
            rank,
        })
    }

    /// The whole forest.
    pub fn forest(&self) -> &Forest<D> {
        &self.forest
    }

    /// The partition over the ranks.
    pub fn partition(&self) -> &Partition {
        &self.partition
    }

    /// This rank.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// The leaves this rank owns (its data are one block per leaf, in this order).
    pub fn owned(&self) -> Range<usize> {
        self.partition.range(self.rank)
    }

    /// The owned blocks of a whole forest's data (one block per leaf), cloned.
    ///
    /// # Panics
    /// If `all` does not have one block per leaf.
    pub fn owned_part(&self, all: &[BlockData<D>]) -> Vec<BlockData<D>> {
        assert_eq!(all.len(), self.forest.len(), "one block per leaf");
        all[self.owned()].to_vec()
    }

    /// Checks that `data` holds one block of this forest's layout per owned leaf,
    /// all with `ncomp` components.
    pub(crate) fn check_data(&self, data: &[BlockData<D>], ncomp: usize) {
        assert_eq!(
            data.len(),
            self.owned().len(),
            "rank {}: one block per owned leaf",
            self.rank
        );
        for (i, b) in data.iter().enumerate() {
            assert!(
                b.layout() == self.forest.layout() && b.ncomp() == ncomp,
                "rank {}: block of leaf {} has {} components of another layout, not {ncomp}",
                self.rank,
                self.owned().start + i,
                b.ncomp()
            );
        }
    }
}

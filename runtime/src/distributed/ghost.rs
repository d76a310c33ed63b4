//! The ghost fill of one rank's blocks across ranks: the serial plan of the owned
//! leaves over local slots ([`GhostPlan::for_leaves`]) reads interior cells of
//! other ranks' leaves (same-level copies, the children of a covered cell's
//! volume-weighted mean, a coarse cell and its face neighbours for the limited
//! linear reconstruction). Those cells are named once, when the exchange is set up,
//! to their owners; every fill then sends and receives exactly their values with
//! non-blocking point-to-point messages, writes them into halo copies of the
//! foreign blocks, and runs the serial plan: the same floating-point operations on
//! the same values, so the ghosts equal the serial fill's bit for bit.

use super::{exchange_lists, send_and_receive, tags, RankForest};
use crate::mesh::{BlockData, GhostPlan, LocalGhostPlan, Parity};
use mpi::traits::Communicator;

/// The cells one rank sends to (or receives from) one peer, in message order: per
/// leaf, the ascending offsets of its interior cells; per fill, every component
/// of these cells, leaf after leaf, component after component.
#[derive(Clone, Debug, Default, PartialEq)]
struct Exchange {
    peer: usize,
    /// `(leaf, offsets)`: owned leaves when sending, halo entries when receiving.
    cells: Vec<(usize, Vec<u32>)>,
}

impl Exchange {
    fn len(&self, comps: usize) -> usize {
        comps * self.cells.iter().map(|(_, c)| c.len()).sum::<usize>()
    }
}

/// The ghost exchange of one rank (see the module documentation): the local plan,
/// the halo copies of foreign blocks it reads, and the per-peer cell lists.
#[derive(Clone, Debug)]
pub struct DistributedGhosts<const D: usize> {
    local: LocalGhostPlan<D>,
    halo: Vec<BlockData<D>>,
    sends: Vec<Exchange>,
    receives: Vec<Exchange>,
    scratch: Vec<Vec<f64>>,
}

impl<const D: usize> DistributedGhosts<D> {
    /// Plans this rank's fill and tells every owner which of its cells it reads
    /// (a collective: every rank calls it with the same forest and partition).
    pub fn new<C: Communicator>(comm: &C, rf: &RankForest<D>) -> Self {
        let ranks = comm.size() as usize;
        let local = GhostPlan::for_leaves(rf.forest(), rf.owned());
        // The halo is in leaf order and owners increase along the leaves: one run
        // of halo entries per owner.
        let mut receives: Vec<Exchange> = Vec::new();
        for (leaf, cells) in &local.halo {
            let owner = rf.partition().owner(*leaf);
            assert_ne!(owner, rf.rank(), "a halo leaf is owned elsewhere");
            match receives.last_mut() {
                Some(e) if e.peer == owner => e.cells.push((*leaf, cells.clone())),
                _ => receives.push(Exchange {
                    peer: owner,
                    cells: vec![(*leaf, cells.clone())],
                }),
            }
        }
        // The requests, `[leaf, count, offsets…]` per leaf.
        let mut requests: Vec<Vec<u64>> = vec![Vec::new(); ranks];
        for e in &receives {
            let r = &mut requests[e.peer];
            for (leaf, cells) in &e.cells {
                r.push(*leaf as u64);
                r.push(cells.len() as u64);
                r.extend(cells.iter().map(|&o| o as u64));
            }
        }
        let incoming = exchange_lists(comm, &requests);
        let mut sends = Vec::new();
        for (peer, list) in incoming.iter().enumerate() {
            if list.is_empty() {
                continue;
            }
            let mut cells = Vec::new();
            let mut i = 0;
            while i < list.len() {
                let (leaf, n) = (list[i] as usize, list[i + 1] as usize);
                assert!(
                    rf.owned().contains(&leaf),
                    "rank {} asked rank {} for leaf {leaf}, which it does not own",
                    peer,
                    rf.rank()
                );
                cells.push((
                    leaf,
                    list[i + 2..i + 2 + n].iter().map(|&o| o as u32).collect(),
                ));
                i += 2 + n;
            }
            sends.push(Exchange { peer, cells });
        }
        DistributedGhosts {
            local,
            halo: Vec::new(),
            sends,
            receives,
            scratch: Vec::new(),
        }
    }

    /// The ranks this one receives ghost sources from, in rank order.
    pub fn source_ranks(&self) -> Vec<usize> {
        self.receives.iter().map(|e| e.peer).collect()
    }

    /// The number of interior values (per component) this rank receives per fill.
    pub fn received_cells(&self) -> usize {
        self.receives.iter().map(|e| e.len(1)).sum()
    }

    /// The plan of the owned leaves over local slots (owned, then halo).
    pub fn local_plan(&self) -> &LocalGhostPlan<D> {
        &self.local
    }

    /// The halo blocks after [`DistributedGhosts::exchange`]: the cells the local
    /// plan reads hold the owners' values, the others are unspecified.
    pub fn halo(&self) -> &[BlockData<D>] {
        &self.halo
    }

    /// Fills the ghost cells of the owned blocks `data` (one per owned leaf, in
    /// leaf order) for components `comps` (index, parity): the same values as
    /// [`fill_ghosts`](crate::mesh::fill_ghosts) on the whole forest, bit for bit.
    /// A collective over the ranks that share ghost sources.
    ///
    /// # Panics
    /// If `data` does not have one block per owned leaf.
    pub fn fill<C: Communicator>(
        &mut self,
        comm: &C,
        data: &mut [BlockData<D>],
        comps: &[(usize, Parity)],
    ) {
        self.exchange(comm, data, comps);
        self.local
            .plan
            .fill_with_halo(data, &self.halo, comps, &mut self.scratch);
    }

    /// Sends the interior cells of `data` (the owned blocks) that other ranks' plans
    /// read and receives those this rank's plan reads into the halo blocks, for
    /// components `comps`: the exchange half of [`DistributedGhosts::fill`].
    ///
    /// # Panics
    /// If `data` does not have one block per owned leaf.
    pub fn exchange<C: Communicator>(
        &mut self,
        comm: &C,
        data: &[BlockData<D>],
        comps: &[(usize, Parity)],
    ) {
        assert_eq!(
            data.len(),
            self.local.owned.len(),
            "one block per owned leaf"
        );
        // A rank without blocks reads nothing (its plan and halo are empty).
        if let Some(first) = data.first() {
            let (layout, ncomp) = (first.layout(), first.ncomp());
            if self.halo.len() != self.local.halo.len()
                || self.halo.first().is_some_and(|b| b.ncomp() != ncomp)
            {
                self.halo = vec![BlockData::zeros(layout, ncomp); self.local.halo.len()];
            }
        }
        let start = self.local.owned.start;
        let packed: Vec<Vec<f64>> = self
            .sends
            .iter()
            .map(|e| {
                let mut buf = Vec::with_capacity(e.len(comps.len()));
                for (leaf, cells) in &e.cells {
                    let block = &data[leaf - start];
                    for &(k, _) in comps {
                        let values = block.component(k);
                        buf.extend(cells.iter().map(|&o| values[o as usize]));
                    }
                }
                buf
            })
            .collect();
        let mut received: Vec<Vec<f64>> = self
            .receives
            .iter()
            .map(|e| vec![0.0; e.len(comps.len())])
            .collect();
        send_and_receive(
            comm,
            self.sends
                .iter()
                .map(|e| e.peer)
                .zip(packed.iter().map(Vec::as_slice)),
            self.receives
                .iter()
                .map(|e| e.peer)
                .zip(received.iter_mut().map(Vec::as_mut_slice)),
            tags::GHOST_VALUES,
        );
        // Halo entry j is slot owned.len() + j; the receives list the halo in order.
        let mut j = 0;
        for (buf, e) in received.iter().zip(&self.receives) {
            let mut values = buf.iter();
            for (leaf, cells) in &e.cells {
                debug_assert_eq!(self.local.halo[j].0, *leaf);
                let block = &mut self.halo[j];
                for &(k, _) in comps {
                    let dst = block.component_mut(k);
                    for &o in cells {
                        dst[o as usize] = *values.next().expect("one value per cell");
                    }
                }
                j += 1;
            }
        }
    }
}

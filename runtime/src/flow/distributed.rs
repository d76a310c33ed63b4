//! Multigrid-preconditioned conjugate gradients with every level's unknowns split over
//! the MPI ranks (feature `mpi`): rank `p` owns the contiguous rows
//! `starts[p]..starts[p + 1]` of a level ([`RowPartition`]) — of its operator `A_l`,
//! of the restriction `R_l` into it and of the prolongation `P_l` onto it — and reads
//! the entries of other ranks' unknowns that its rows couple to (its halo) after
//! non-blocking sends and receives ([`DistributedCsr`]).
//!
//! Every operation is the serial multicolour V-cycle's ([`super::multigrid`],
//! [`super::multicolour`]) on the same values in the same order, so the iterates, the
//! iteration count and the residual equal the serial solve's bit for bit on any number
//! of ranks:
//!
//! - the smoother is multicolour Gauss–Seidel on the serial greedy colouring, computed
//!   rank after rank (rank `p` colours its rows once the ranks below have sent the
//!   colours of the rows its rows couple to; for a structurally symmetric operator —
//!   the MAC and Galerkin operators are — these are all the lower-numbered neighbours
//!   the serial colouring reads); after a colour's rows are updated, their new values
//!   go to the ranks that read them, so the next colour reads current values;
//! - `x_i ← (b_i − Σ_{j≠i} A_ij x_j) / A_ii` and `(A x)_i = Σ_j A_ij x_j` are summed
//!   in the serial row's column order;
//! - the Krylov inner products and the mean removed on `1^⊥` are summed in index order
//!   by passing the running sum from rank to rank (exactly the serial left-to-right
//!   `Σ`, at the cost of one message latency per rank and reduction; a tree of fixed
//!   blocks would scale but change the serial bits);
//! - the coarsest level is gathered onto every rank and solved there by the same
//!   envelope Cholesky factor.
//!
//! The hierarchy is built by [`DistributedMultigrid::from_parts`] from the ranks'
//! rows of the fine operator and of the transfers: the Galerkin operators
//! `A_{l+1} = R_l (A_l P_l)` by distributed sparse products, each rank fetching the
//! rows its rows reach on other ranks. [`DistributedMultigrid::from_serial`] takes
//! those rows from a serial hierarchy (every rank holds it while it builds);
//! [`DistributedMultigrid::from_hierarchy`] cuts every level of a serial hierarchy
//! without a product, and [`DistributedMultigrid::refill_from_hierarchy`] takes its
//! new values without a message — what [`SplitSolves`] does for a coupled run whose
//! every rank holds the whole flow state. The assembly of the fine operator and of
//! the transfers from a rank's own blocks is not done yet.

use super::envelope::EnvelopeCholesky;
use super::forest_projection::KrylovSolves;
use super::multigrid::{Multigrid, MultigridOptions, SolveStats, Unknowns};
use super::sparse::CsrMatrix;
use crate::distributed::{exchange_lists, send_and_receive, tags};
use mpi::collective::SystemOperation;
use mpi::datatype::PartitionMut;
use mpi::topology::SimpleCommunicator;
use mpi::traits::{Communicator, CommunicatorCollectives, Destination, Root, Source};
use mpi::Count;
use rayon::prelude::*;
use std::ops::Range;

/// Rows of a product below this count are computed serially (as in
/// [`CsrMatrix::mul_vec`]; the bits do not depend on it).
const PARALLEL_ROWS: usize = 256;

/// Contiguous ranges of `0..n`, one per rank, in rank order: rank `p` owns
/// `starts[p]..starts[p + 1]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RowPartition {
    starts: Vec<usize>,
}

/// Why a distributed hierarchy cannot be built from the arguments given.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DistributedSolverError {
    /// Range starts that do not begin at 0 or decrease.
    Starts(Vec<usize>),
    /// A number of row partitions other than the number of levels.
    Levels {
        /// Partitions given.
        partitions: usize,
        /// Levels of the hierarchy.
        levels: usize,
    },
    /// A partition of a level into a number of parts other than the ranks.
    Parts {
        /// The level (0 the finest).
        level: usize,
        /// Parts of its partition.
        parts: usize,
        /// Ranks of the communicator.
        ranks: usize,
    },
    /// A partition of a level covering a number of rows other than its unknowns.
    Rows {
        /// The level (0 the finest).
        level: usize,
        /// Rows partitioned.
        partitioned: usize,
        /// Unknowns of the level.
        unknowns: usize,
    },
}

impl std::fmt::Display for DistributedSolverError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DistributedSolverError::Starts(s) => write!(
                f,
                "row ranges must start at 0 and not decrease, got starts {s:?}"
            ),
            DistributedSolverError::Levels { partitions, levels } => write!(
                f,
                "{partitions} row partitions for a hierarchy of {levels} levels"
            ),
            DistributedSolverError::Parts {
                level,
                parts,
                ranks,
            } => write!(
                f,
                "level {level} is split into {parts} parts on a communicator of {ranks} ranks"
            ),
            DistributedSolverError::Rows {
                level,
                partitioned,
                unknowns,
            } => write!(
                f,
                "level {level} has {unknowns} unknowns, its partition covers {partitioned}"
            ),
        }
    }
}

impl std::error::Error for DistributedSolverError {}

impl RowPartition {
    /// The ranges `starts[p]..starts[p + 1]` (`starts[0] = 0`, non-decreasing; the
    /// last entry is the number of rows).
    pub fn from_starts(starts: Vec<usize>) -> Result<Self, DistributedSolverError> {
        if starts.first() != Some(&0) || starts.windows(2).any(|w| w[1] < w[0]) {
            return Err(DistributedSolverError::Starts(starts));
        }
        Ok(Self { starts })
    }

    /// `n` rows in `parts` ranges whose lengths differ by at most one.
    pub fn even(n: usize, parts: usize) -> Self {
        assert!(parts > 0, "at least one part");
        Self {
            starts: (0..=parts).map(|p| p * n / parts).collect(),
        }
    }

    /// Number of parts.
    pub fn parts(&self) -> usize {
        self.starts.len() - 1
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        *self.starts.last().expect("at least one start")
    }

    /// The rows of part `p`.
    pub fn range(&self, p: usize) -> Range<usize> {
        self.starts[p]..self.starts[p + 1]
    }

    /// The part that owns row `i` (`i < rows()`).
    pub fn owner(&self, i: usize) -> usize {
        debug_assert!(i < self.rows());
        self.starts[1..].partition_point(|&end| end <= i)
    }

    /// The rows per part, as MPI counts.
    fn counts(&self) -> Vec<Count> {
        self.starts
            .windows(2)
            .map(|w| (w[1] - w[0]) as Count)
            .collect()
    }

    /// The starts of the parts but the end, as MPI displacements.
    fn displacements(&self) -> Vec<Count> {
        self.starts[..self.parts()]
            .iter()
            .map(|&s| s as Count)
            .collect()
    }
}

/// The entries one rank sends to (or receives from) one peer, in message order:
/// owned offsets when sending, halo offsets when receiving.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Exchange {
    peer: usize,
    offsets: Vec<usize>,
}

/// One exchange pattern of a halo: what this rank sends and receives, per peer in
/// rank order.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
struct HaloPattern {
    sends: Vec<Exchange>,
    receives: Vec<Exchange>,
}

impl HaloPattern {
    /// The sub-pattern of the entries `keep_owned` (sent) and `keep_halo` (received)
    /// select; both sides must select the same entries of each message.
    fn filtered(
        &self,
        keep_owned: impl Fn(usize) -> bool,
        keep_halo: impl Fn(usize) -> bool,
    ) -> Self {
        let filter = |list: &[Exchange], keep: &dyn Fn(usize) -> bool| {
            list.iter()
                .map(|e| Exchange {
                    peer: e.peer,
                    offsets: e.offsets.iter().copied().filter(|&o| keep(o)).collect(),
                })
                .filter(|e| !e.offsets.is_empty())
                .collect()
        };
        Self {
            sends: filter(&self.sends, &keep_owned),
            receives: filter(&self.receives, &keep_halo),
        }
    }

    /// Send the owned entries `x[..owned]` the peers read and receive this rank's halo
    /// entries `x[owned..]` (non-blocking, every message waited for).
    fn exchange<C: Communicator>(&self, comm: &C, x: &mut [f64], owned: usize) {
        if self.sends.is_empty() && self.receives.is_empty() {
            return;
        }
        let packed: Vec<Vec<f64>> = self
            .sends
            .iter()
            .map(|e| e.offsets.iter().map(|&o| x[o]).collect())
            .collect();
        let mut received: Vec<Vec<f64>> = self
            .receives
            .iter()
            .map(|e| vec![0.0; e.offsets.len()])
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
            tags::HALO_VALUES,
        );
        for (buf, e) in received.iter().zip(&self.receives) {
            for (&o, &v) in e.offsets.iter().zip(buf) {
                x[owned + o] = v;
            }
        }
    }
}

/// The rows one rank owns of a sparse matrix whose columns index a vector split by
/// a [`RowPartition`]: column indices local, the owned columns first
/// (`0..owned_columns`) and the halo after them in increasing global order, each row's
/// entries in the serial matrix's column order.
#[derive(Clone, Debug)]
pub struct DistributedCsr {
    /// How the rows, and the vector the matrix multiplies, are split.
    row_partition: RowPartition,
    column_partition: RowPartition,
    rows: Range<usize>,
    owned_columns: Range<usize>,
    row_ptr: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    /// The global index of every halo entry, increasing.
    halo_columns: Vec<usize>,
    halo: HaloPattern,
}

/// Rows given by their stored entries `(global column, value)`, in column order.
type Rows = Vec<Vec<(usize, f64)>>;

impl DistributedCsr {
    /// This rank's rows of `a` (rows split by `rows`, the vector it multiplies by
    /// `columns`), with its halo exchange set up (a collective: every rank calls it,
    /// with the same partitions). Only this rank's rows of `a` are read.
    pub fn from_global<C: Communicator>(
        comm: &C,
        a: &CsrMatrix,
        rows: &RowPartition,
        columns: &RowPartition,
    ) -> Self {
        let rank = comm.rank() as usize;
        assert_eq!(rows.rows(), a.nrows(), "the row partition covers the rows");
        assert_eq!(
            columns.rows(),
            a.ncols(),
            "the column partition covers the columns"
        );
        let owned: Rows = rows.range(rank).map(|i| a.row(i).collect()).collect();
        Self::from_owned_rows(comm, owned, rows, columns)
    }

    /// The matrix whose rows of this rank (`rows.range(rank)`) are `owned`, each
    /// `(global column, value)` in column order (a collective, as
    /// [`DistributedCsr::from_global`]).
    pub fn from_owned_rows<C: Communicator>(
        comm: &C,
        owned: Rows,
        rows: &RowPartition,
        columns: &RowPartition,
    ) -> Self {
        let rank = comm.rank() as usize;
        let (own_rows, own_cols) = (rows.range(rank), columns.range(rank));
        assert_eq!(owned.len(), own_rows.len(), "one entry list per owned row");
        let mut halo_columns: Vec<usize> = owned
            .iter()
            .flatten()
            .map(|&(j, _)| j)
            .filter(|j| !own_cols.contains(j))
            .collect();
        halo_columns.sort_unstable();
        halo_columns.dedup();
        let local = |j: usize| {
            if own_cols.contains(&j) {
                j - own_cols.start
            } else {
                own_cols.len() + halo_columns.binary_search(&j).expect("a halo column")
            }
        };
        let mut row_ptr = vec![0];
        let (mut cols, mut vals) = (Vec::new(), Vec::new());
        for row in &owned {
            for &(j, v) in row {
                assert!(j < columns.rows(), "column {j} outside the columns");
                cols.push(local(j));
                vals.push(v);
            }
            row_ptr.push(cols.len());
        }
        let halo = halo_pattern(comm, &halo_columns, columns);
        Self {
            row_partition: rows.clone(),
            column_partition: columns.clone(),
            rows: own_rows,
            owned_columns: own_cols,
            row_ptr,
            cols,
            vals,
            halo_columns,
            halo,
        }
    }

    /// Whether this rank's rows of `a` store the entries this matrix stores (the same
    /// columns in the same order). Local: no message.
    fn same_pattern_as(&self, a: &CsrMatrix) -> bool {
        a.nrows() == self.row_partition.rows()
            && a.ncols() == self.column_partition.rows()
            && self.rows.clone().enumerate().all(|(i, row)| {
                let r = self.row_ptr[i]..self.row_ptr[i + 1];
                r.len() == a.row(row).count()
                    && self.cols[r]
                        .iter()
                        .zip(a.row(row))
                        .all(|(&j, (k, _))| self.global_column(j) == k)
            })
    }

    /// Take the values of this rank's rows of `a`, which store this matrix's entries
    /// ([`DistributedCsr::same_pattern_as`], checked by the caller). Local: no message.
    fn refill_from_global(&mut self, a: &CsrMatrix) {
        debug_assert!(self.same_pattern_as(a), "the pattern was checked");
        let mut at = 0;
        for row in self.rows.clone() {
            for (_, v) in a.row(row) {
                self.vals[at] = v;
                at += 1;
            }
        }
    }

    /// The global column of local column `j`.
    fn global_column(&self, j: usize) -> usize {
        let owned = self.owned_columns.len();
        if j < owned {
            self.owned_columns.start + j
        } else {
            self.halo_columns[j - owned]
        }
    }

    /// Owned row `i` (local) as `(global column, value)`, in column order.
    fn global_row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.row_ptr[i]..self.row_ptr[i + 1];
        self.cols[r.clone()]
            .iter()
            .zip(&self.vals[r])
            .map(|(&j, &v)| (self.global_column(j), v))
    }

    /// Every stored entry `(global row, global column, value)` of the owned rows,
    /// row by row in column order.
    pub fn triplets(&self) -> Vec<(usize, usize, f64)> {
        (0..self.rows.len())
            .flat_map(|i| {
                self.global_row(i)
                    .map(move |(j, v)| (self.rows.start + i, j, v))
            })
            .collect()
    }

    /// `A B` with `B`'s rows split as `A`'s columns (a collective): the rows of `B`
    /// that this rank's rows of `A` reach on other ranks are fetched (along `A`'s
    /// halo exchange, reversed), and each row is accumulated as
    /// [`CsrMatrix::matmul`] accumulates it, so the owned rows equal the serial
    /// product's bit for bit.
    pub fn matmul<C: Communicator>(&self, comm: &C, b: &DistributedCsr) -> DistributedCsr {
        assert_eq!(
            self.column_partition, b.row_partition,
            "B's rows are split as A's columns"
        );
        let fetched = self.fetch_rows(comm, b);
        let owned = self.owned_columns.len();
        let mut product: Rows = Vec::with_capacity(self.rows.len());
        let mut acc: std::collections::BTreeMap<usize, f64> = Default::default();
        for i in 0..self.rows.len() {
            acc.clear();
            let r = self.row_ptr[i]..self.row_ptr[i + 1];
            for (&k, &a_ik) in self.cols[r.clone()].iter().zip(&self.vals[r]) {
                let mut add = |j: usize, b_kj: f64| {
                    let e = acc.entry(j).or_insert(0.0);
                    *e += a_ik * b_kj;
                };
                if k < owned {
                    b.global_row(k).for_each(|(j, v)| add(j, v));
                } else {
                    fetched[k - owned].iter().for_each(|&(j, v)| add(j, v));
                }
            }
            product.push(acc.iter().map(|(&j, &v)| (j, v)).collect());
        }
        DistributedCsr::from_owned_rows(comm, product, &self.row_partition, &b.column_partition)
    }

    /// The rows of `b` at this rank's halo columns, in halo order, from their owners
    /// (the entries as `[column, value, …]` in f64: columns are exact below 2⁵³).
    fn fetch_rows<C: Communicator>(&self, comm: &C, b: &DistributedCsr) -> Rows {
        let owned = self.owned_columns.len();
        // The lengths first, along the halo exchange.
        let mut lengths = vec![0.0; owned + self.halo_len()];
        for (i, l) in lengths[..owned].iter_mut().enumerate() {
            *l = (b.row_ptr[i + 1] - b.row_ptr[i]) as f64;
        }
        self.halo.exchange(comm, &mut lengths, owned);
        let packed: Vec<Vec<f64>> = self
            .halo
            .sends
            .iter()
            .map(|e| {
                e.offsets
                    .iter()
                    .flat_map(|&o| b.global_row(o).flat_map(|(j, v)| [j as f64, v]))
                    .collect()
            })
            .collect();
        let mut received: Vec<Vec<f64>> = self
            .halo
            .receives
            .iter()
            .map(|e| {
                let n: f64 = e.offsets.iter().map(|&o| lengths[owned + o]).sum();
                vec![0.0; 2 * n as usize]
            })
            .collect();
        send_and_receive(
            comm,
            self.halo
                .sends
                .iter()
                .map(|e| e.peer)
                .zip(packed.iter().map(Vec::as_slice)),
            self.halo
                .receives
                .iter()
                .map(|e| e.peer)
                .zip(received.iter_mut().map(Vec::as_mut_slice)),
            tags::HALO_ROWS,
        );
        let mut rows: Rows = vec![Vec::new(); self.halo_len()];
        for (buf, e) in received.iter().zip(&self.halo.receives) {
            let mut values = buf.chunks_exact(2);
            for &o in &e.offsets {
                let n = lengths[owned + o] as usize;
                rows[o] = values
                    .by_ref()
                    .take(n)
                    .map(|jv| (jv[0] as usize, jv[1]))
                    .collect();
            }
        }
        rows
    }

    /// The whole matrix on every rank (a collective; for the coarsest level, whose
    /// factor every rank holds).
    pub fn gathered<C: Communicator>(&self, comm: &C) -> CsrMatrix {
        let ranks = comm.size() as usize;
        let local: Vec<f64> = self
            .triplets()
            .into_iter()
            .flat_map(|(i, j, v)| [i as f64, j as f64, v])
            .collect();
        let mut counts: Vec<Count> = vec![0; ranks];
        comm.all_gather_into(&(local.len() as Count), &mut counts[..]);
        let displs: Vec<Count> = counts
            .iter()
            .scan(0, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect();
        let mut all = vec![0.0; counts.iter().map(|&c| c as usize).sum()];
        {
            let mut recv = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
            comm.all_gather_varcount_into(&local[..], &mut recv);
        }
        let triplets = all
            .chunks_exact(3)
            .map(|t| (t[0] as usize, t[1] as usize, t[2]))
            .collect();
        CsrMatrix::from_triplets(
            self.row_partition.rows(),
            self.column_partition.rows(),
            triplets,
        )
    }

    /// The global rows this rank owns.
    pub fn rows(&self) -> Range<usize> {
        self.rows.clone()
    }

    /// The number of halo entries (other ranks' unknowns) this rank's rows read.
    pub fn halo_len(&self) -> usize {
        self.halo_columns.len()
    }

    /// The ranks this rank receives halo entries from, in rank order.
    pub fn halo_peers(&self) -> Vec<usize> {
        self.halo.receives.iter().map(|e| e.peer).collect()
    }

    /// The length of a vector with the halo: owned entries, then the halo.
    fn extended_len(&self) -> usize {
        self.owned_columns.len() + self.halo_columns.len()
    }

    /// `y = A x` on the owned rows from an extended `x` whose halo is current.
    fn mul_extended(&self, x: &[f64], y: &mut [f64]) {
        debug_assert_eq!(x.len(), self.extended_len());
        let row = |(i, yi): (usize, &mut f64)| {
            let r = self.row_ptr[i]..self.row_ptr[i + 1];
            *yi = self.cols[r.clone()]
                .iter()
                .zip(&self.vals[r])
                .map(|(&j, &v)| v * x[j])
                .sum();
        };
        if y.len() < PARALLEL_ROWS {
            y.iter_mut().enumerate().for_each(row);
        } else {
            y.par_iter_mut().enumerate().for_each(row);
        }
    }

    /// `y = A x` on the owned rows from the owned entries of `x` (a collective: the
    /// halo is exchanged first).
    pub fn mul_vec<C: Communicator>(&self, comm: &C, x: &[f64], y: &mut [f64]) {
        assert_eq!(x.len(), self.owned_columns.len(), "the owned entries of x");
        assert_eq!(y.len(), self.rows.len(), "one value per owned row");
        let mut extended = vec![0.0; self.extended_len()];
        extended[..x.len()].copy_from_slice(x);
        self.halo.exchange(comm, &mut extended, x.len());
        self.mul_extended(&extended, y);
    }
}

/// The exchange that fills the halo `halo_columns` (global indices, increasing) of
/// a vector split by `columns`: the halo runs owner by owner, each owner is told
/// which of its entries this rank reads (one all-to-all of counts and one of lists).
fn halo_pattern<C: Communicator>(
    comm: &C,
    halo_columns: &[usize],
    columns: &RowPartition,
) -> HaloPattern {
    let ranks = comm.size() as usize;
    let rank = comm.rank() as usize;
    let mut receives: Vec<Exchange> = Vec::new();
    let mut requests: Vec<Vec<u64>> = vec![Vec::new(); ranks];
    for (k, &j) in halo_columns.iter().enumerate() {
        let owner = columns.owner(j);
        debug_assert_ne!(owner, rank, "a halo column is owned elsewhere");
        match receives.last_mut() {
            Some(e) if e.peer == owner => e.offsets.push(k),
            _ => receives.push(Exchange {
                peer: owner,
                offsets: vec![k],
            }),
        }
        requests[owner].push((j - columns.range(owner).start) as u64);
    }
    let own = columns.range(rank).len();
    let mut sends = Vec::new();
    for (peer, list) in exchange_lists(comm, &requests).into_iter().enumerate() {
        if list.is_empty() {
            continue;
        }
        let offsets: Vec<usize> = list.iter().map(|&o| o as usize).collect();
        assert!(
            offsets.iter().all(|&o| o < own),
            "rank {peer} asked rank {rank} for an entry it does not own"
        );
        sends.push(Exchange { peer, offsets });
    }
    HaloPattern { sends, receives }
}

/// `Σ_k terms_k` over the terms of every rank in rank order, left to right: rank 0
/// sums its terms, every next rank continues from the running sum it receives, the
/// last broadcasts the total (the serial `Iterator::sum` over the whole vector, bit
/// for bit).
fn ordered_sum<C: Communicator>(comm: &C, terms: impl Iterator<Item = f64>) -> f64 {
    let (rank, size) = (comm.rank(), comm.size());
    let partial = if rank == 0 {
        terms.sum::<f64>()
    } else {
        let (start, _) = comm
            .process_at_rank(rank - 1)
            .receive_with_tag::<f64>(tags::RUNNING_SUM);
        terms.fold(start, |s, t| s + t)
    };
    if rank + 1 < size {
        comm.process_at_rank(rank + 1)
            .send_with_tag(&partial, tags::RUNNING_SUM);
    }
    let mut total = partial;
    comm.process_at_rank(size - 1).broadcast_into(&mut total);
    total
}

/// `aᵀ b` over the ranks' owned entries, in index order.
fn dot<C: Communicator>(comm: &C, a: &[f64], b: &[f64]) -> f64 {
    ordered_sum(comm, a.iter().zip(b).map(|(a, b)| a * b))
}

/// `v ← v − mean(v)`, the mean over all `n` entries summed in index order.
fn remove_mean<C: Communicator>(comm: &C, v: &mut [f64], n: usize) {
    let m = ordered_sum(comm, v.iter().copied()) / n as f64;
    v.iter_mut().for_each(|x| *x -= m);
}

/// One smoothed level: the operator's owned rows, and for the sweep the same rows
/// stored by colour as [`ColourOrdered`](super::multicolour::ColourOrdered) stores
/// them — owned unknown `order[p]` at position `p`, the positions of colour `c`
/// contiguous, each row's off-diagonal entries in their original order with owned
/// columns renumbered to positions (halo columns keep their index after the owned
/// ones), the diagonal apart — and per colour the exchange of its new values.
#[derive(Clone, Debug)]
struct SmoothedLevel {
    a: DistributedCsr,
    /// `colour_ptr[c]..colour_ptr[c + 1]`: the positions of colour `c`.
    colour_ptr: Vec<usize>,
    /// The owned (local) row at every position.
    order: Vec<usize>,
    row_ptr: Vec<usize>,
    cols: Vec<u32>,
    vals: Vec<f64>,
    /// `A_ii` at every position (0 if not stored, as in the serial sweep).
    diagonal: Vec<f64>,
    /// Where `vals[k]` and `diagonal[p]` are in `a`'s values (for a refill).
    value_source: Vec<usize>,
    diagonal_source: Vec<Option<usize>>,
    /// The exchange of colour `c`'s new values, sends addressed by position.
    colour_halos: Vec<HaloPattern>,
}

impl SmoothedLevel {
    /// The greedy colouring of `a`'s rows in index order, rank after rank (see the
    /// module documentation), and the per-colour exchanges.
    fn new<C: Communicator>(comm: &C, a: DistributedCsr) -> Self {
        let rank = comm.rank() as usize;
        let owned = a.rows.len();
        assert_eq!(
            a.rows, a.owned_columns,
            "a smoothed operator is square with rows and columns split alike"
        );
        let mut colour = vec![usize::MAX; owned + a.halo_len()];
        for e in a.halo.receives.iter().filter(|e| e.peer < rank) {
            let (list, _) = comm
                .process_at_rank(e.peer as i32)
                .receive_vec_with_tag::<u64>(tags::COLOURS);
            assert_eq!(list.len(), e.offsets.len(), "one colour per halo entry");
            for (&o, &c) in e.offsets.iter().zip(&list) {
                colour[owned + o] = c as usize;
            }
        }
        let mut diagonal = vec![0.0; owned];
        let mut taken = Vec::new();
        for i in 0..owned {
            taken.clear();
            let r = a.row_ptr[i]..a.row_ptr[i + 1];
            for (&j, &v) in a.cols[r.clone()].iter().zip(&a.vals[r]) {
                if j == i {
                    diagonal[i] = v;
                } else if colour[j] != usize::MAX {
                    taken.push(colour[j]);
                }
            }
            taken.sort_unstable();
            taken.dedup();
            colour[i] = taken
                .iter()
                .enumerate()
                .find(|&(k, &c)| k != c)
                .map_or(taken.len(), |(k, _)| k);
        }
        for e in a.halo.sends.iter().filter(|e| e.peer > rank) {
            let list: Vec<u64> = e.offsets.iter().map(|&o| colour[o] as u64).collect();
            comm.process_at_rank(e.peer as i32)
                .send_with_tag(&list[..], tags::COLOURS);
        }
        // Every halo entry's colour (those of higher ranks are needed to split the
        // exchanges by colour): one exchange, colours as f64 (exact below 2⁵³).
        let mut as_values: Vec<f64> = colour.iter().map(|&c| c as f64).collect();
        a.halo.exchange(comm, &mut as_values, owned);
        for (c, &v) in colour[owned..].iter_mut().zip(&as_values[owned..]) {
            *c = v as usize;
        }
        let local_count = colour[..owned].iter().map(|&c| c + 1).max().unwrap_or(0) as u64;
        let mut count = 0u64;
        comm.all_reduce_into(&local_count, &mut count, SystemOperation::max());
        let count = count as usize;
        let mut colour_ptr = vec![0usize; count + 1];
        for &c in &colour[..owned] {
            colour_ptr[c + 1] += 1;
        }
        for c in 0..count {
            colour_ptr[c + 1] += colour_ptr[c];
        }
        let mut next = colour_ptr.clone();
        let mut order = vec![0usize; owned];
        let mut position = vec![0usize; owned];
        for (i, &c) in colour[..owned].iter().enumerate() {
            order[next[c]] = i;
            position[i] = next[c];
            next[c] += 1;
        }
        assert!(
            u32::try_from(a.extended_len()).is_ok(),
            "positions are stored as u32"
        );
        let mut row_ptr = vec![0];
        let (mut cols, mut vals, mut value_source) = (Vec::new(), Vec::new(), Vec::new());
        let mut diagonal_source = vec![None; owned];
        for &i in &order {
            let r = a.row_ptr[i]..a.row_ptr[i + 1];
            for (k, (&j, &v)) in r.clone().zip(a.cols[r.clone()].iter().zip(&a.vals[r])) {
                if j != i {
                    cols.push(if j < owned { position[j] } else { j } as u32);
                    vals.push(v);
                    value_source.push(k);
                } else {
                    diagonal_source[i] = Some(k);
                }
            }
            row_ptr.push(cols.len());
        }
        let diagonal = order.iter().map(|&i| diagonal[i]).collect();
        let diagonal_source = order.iter().map(|&i| diagonal_source[i]).collect();
        let colour_halos = (0..count)
            .map(|c| {
                let mut pattern = a
                    .halo
                    .filtered(|o| colour[o] == c, |o| colour[owned + o] == c);
                for e in &mut pattern.sends {
                    e.offsets.iter_mut().for_each(|o| *o = position[*o]);
                }
                pattern
            })
            .collect();
        Self {
            a,
            colour_ptr,
            order,
            row_ptr,
            cols,
            vals,
            diagonal,
            value_source,
            diagonal_source,
            colour_halos,
        }
    }

    /// Take the values of `a` (the serial level operator), whose rows of this rank
    /// have this level's pattern (checked by the caller). Local: no message.
    fn refill(&mut self, a: &CsrMatrix) {
        self.a.refill_from_global(a);
        for (v, &k) in self.vals.iter_mut().zip(&self.value_source) {
            *v = self.a.vals[k];
        }
        for (d, k) in self.diagonal.iter_mut().zip(&self.diagonal_source) {
            *d = k.map_or(0.0, |k| self.a.vals[k]);
        }
    }

    /// Number of colours.
    fn colours(&self) -> usize {
        self.colour_ptr.len() - 1
    }

    /// `sweeps` multicolour Gauss–Seidel sweeps for `A x = b` on the extended `x`
    /// (owned entries, then the halo, which must be current), the colours in
    /// increasing (forward) or decreasing (`backward`) order; the halo stays current.
    fn sweeps<C: Communicator>(
        &self,
        comm: &C,
        b: &[f64],
        x: &mut [f64],
        sweeps: usize,
        backward: bool,
    ) {
        let owned = b.len();
        let bp: Vec<f64> = self.order.iter().map(|&i| b[i]).collect();
        let mut xp: Vec<f64> = self.order.iter().map(|&i| x[i]).collect();
        xp.extend_from_slice(&x[owned..]);
        let count = self.colours();
        for _ in 0..sweeps {
            for k in 0..count {
                let c = if backward { count - 1 - k } else { k };
                for p in self.colour_ptr[c]..self.colour_ptr[c + 1] {
                    let mut s = bp[p];
                    let r = self.row_ptr[p]..self.row_ptr[p + 1];
                    for (&q, &v) in self.cols[r.clone()].iter().zip(&self.vals[r]) {
                        s -= v * xp[q as usize];
                    }
                    xp[p] = s / self.diagonal[p];
                }
                self.colour_halos[c].exchange(comm, &mut xp, owned);
            }
        }
        for (&i, &v) in self.order.iter().zip(&xp) {
            x[i] = v;
        }
        x[owned..].copy_from_slice(&xp[owned..]);
    }
}

/// The serial hierarchy's V-cycle with every level split over the ranks (see the
/// module documentation).
#[derive(Clone, Debug)]
pub struct DistributedMultigrid {
    levels: Vec<SmoothedLevel>,
    restrictions: Vec<DistributedCsr>,
    prolongations: Vec<DistributedCsr>,
    coarse: EnvelopeCholesky,
    /// The coarsest operator's rows (its factor is of the gathered whole).
    coarsest: DistributedCsr,
    sweeps: usize,
    constant_null_space: bool,
}

impl DistributedMultigrid {
    /// The hierarchy of `serial`'s fine operator and transfers with level `l`'s
    /// unknowns split by `partitions[l]` (finest first, one per level, the coarsest
    /// included: its right-hand side is gathered from these ranges), the coarse
    /// operators computed split ([`DistributedMultigrid::from_parts`]). A collective.
    /// The smoother is multicolour whatever `serial`'s options say; the sweeps and the
    /// null space are `serial`'s. Its twin is `serial` with
    /// [`Smoother::Multicolour`](super::multigrid::Smoother).
    pub fn from_serial<C: Communicator>(
        comm: &C,
        serial: &Multigrid,
        partitions: Vec<RowPartition>,
    ) -> Result<Self, DistributedSolverError> {
        check_partitions(comm, serial, &partitions)?;
        let fine = DistributedCsr::from_global(
            comm,
            &serial.operators()[0],
            &partitions[0],
            &partitions[0],
        );
        let (prolongations, restrictions) = sliced_transfers(comm, serial, &partitions);
        Ok(Self::from_parts(
            comm,
            fine,
            prolongations,
            restrictions,
            serial.options(),
        ))
    }

    /// `serial` itself split over the ranks: every level's operator (stale coarse
    /// levels of [`Multigrid::update_finest`] included) and transfer sliced by
    /// `partitions` as in [`DistributedMultigrid::from_serial`], no product computed —
    /// for a run whose every rank holds the serial hierarchy anyway. A collective.
    pub fn from_hierarchy<C: Communicator>(
        comm: &C,
        serial: &Multigrid,
        partitions: Vec<RowPartition>,
    ) -> Result<Self, DistributedSolverError> {
        check_partitions(comm, serial, &partitions)?;
        let operators = serial
            .operators()
            .iter()
            .zip(&partitions)
            .map(|(a, p)| DistributedCsr::from_global(comm, a, p, p))
            .collect();
        let (prolongations, restrictions) = sliced_transfers(comm, serial, &partitions);
        Ok(Self::from_levels(
            comm,
            operators,
            prolongations,
            restrictions,
            serial.options(),
        ))
    }

    /// The hierarchy of the fine operator `fine` for the prolongations `P_l` (from
    /// level `l + 1` to level `l`, finest first) and restrictions `R_l = P_lᵀ`, each
    /// split over the ranks: the Galerkin operators `A_{l+1} = R_l (A_l P_l)` by
    /// distributed products ([`DistributedCsr::matmul`], the serial hierarchy's
    /// operators bit for bit), every level but the coarsest coloured and stored for the
    /// sweep, the coarsest gathered onto every rank and factored there. A collective.
    /// The smoother is multicolour; `options` gives the sweeps and the null space.
    pub fn from_parts<C: Communicator>(
        comm: &C,
        fine: DistributedCsr,
        prolongations: Vec<DistributedCsr>,
        restrictions: Vec<DistributedCsr>,
        options: MultigridOptions,
    ) -> Self {
        assert_eq!(
            prolongations.len(),
            restrictions.len(),
            "one restriction per prolongation"
        );
        let mut operators = vec![fine];
        for (p, r) in prolongations.iter().zip(&restrictions) {
            let finer = operators.last().expect("the finest level");
            let coarse = r.matmul(comm, &finer.matmul(comm, p));
            operators.push(coarse);
        }
        Self::from_levels(comm, operators, prolongations, restrictions, options)
    }

    /// The hierarchy of the given operators (finest first, one more than the
    /// transfers): every level but the coarsest coloured, the coarsest gathered and
    /// factored on every rank. A collective.
    fn from_levels<C: Communicator>(
        comm: &C,
        mut operators: Vec<DistributedCsr>,
        prolongations: Vec<DistributedCsr>,
        restrictions: Vec<DistributedCsr>,
        options: MultigridOptions,
    ) -> Self {
        assert_eq!(
            operators.len(),
            prolongations.len() + 1,
            "one operator per level"
        );
        let coarsest = operators.pop().expect("at least one level");
        let coarse = EnvelopeCholesky::new(&coarsest.gathered(comm), options.constant_null_space);
        let levels = operators
            .into_iter()
            .map(|a| SmoothedLevel::new(comm, a))
            .collect();
        Self {
            levels,
            restrictions,
            prolongations,
            coarse,
            coarsest,
            sweeps: options.sweeps,
            constant_null_space: options.constant_null_space,
        }
    }

    /// Take the values of `serial`'s operators (every level; the transfers are the
    /// same for a hierarchy of the same grid) where every rank's rows of every level
    /// have this hierarchy's pattern, and factor the coarsest level again; whether
    /// they had on every rank (if not, nothing is changed and the caller builds anew
    /// with [`DistributedMultigrid::from_hierarchy`]). A collective (one reduction):
    /// the bits are those [`DistributedMultigrid::from_hierarchy`] builds.
    pub fn refill_from_hierarchy<C: Communicator>(&mut self, comm: &C, serial: &Multigrid) -> bool {
        let operators = serial.operators();
        let fits = operators.len() == self.levels.len() + 1
            && self
                .levels
                .iter()
                .zip(operators)
                .all(|(l, a)| l.a.same_pattern_as(a))
            && self.coarsest.same_pattern_as(&operators[self.levels.len()]);
        let mut all = 0u8;
        comm.all_reduce_into(&u8::from(!fits), &mut all, SystemOperation::max());
        if all != 0 {
            return false;
        }
        for (level, a) in self.levels.iter_mut().zip(operators) {
            level.refill(a);
        }
        let coarsest = &operators[self.levels.len()];
        self.coarsest.refill_from_global(coarsest);
        // The serial coarsest operator is the gathered one, entry for entry.
        self.coarse = EnvelopeCholesky::new(coarsest, self.constant_null_space);
        true
    }

    /// This rank's rows of level `level`'s operator (0 the finest).
    pub fn level_operator(&self, level: usize) -> &DistributedCsr {
        self.levels.get(level).map_or(&self.coarsest, |l| &l.a)
    }

    /// The global rows this rank owns on the finest level.
    pub fn owned_rows(&self) -> Range<usize> {
        self.operator().rows()
    }

    /// Number of colours of every smoothed level (the same on every rank).
    pub fn colours(&self) -> Vec<usize> {
        self.levels.iter().map(SmoothedLevel::colours).collect()
    }

    /// The colour of every owned row of smoothed level `level` (for comparison with
    /// the serial [`Colouring`](super::multicolour::Colouring)).
    pub fn owned_colours(&self, level: usize) -> Vec<usize> {
        let l = &self.levels[level];
        let mut colour = vec![usize::MAX; l.order.len()];
        for c in 0..l.colours() {
            for &i in &l.order[l.colour_ptr[c]..l.colour_ptr[c + 1]] {
                colour[i] = c;
            }
        }
        colour
    }

    /// The finest level's operator, this rank's rows.
    pub fn operator(&self) -> &DistributedCsr {
        &self.levels.first().expect("at least two levels").a
    }

    fn vcycle<C: Communicator>(&self, comm: &C, level: usize, b: &[f64], x: &mut [f64]) {
        if level == self.levels.len() {
            let p = &self.coarsest.row_partition;
            let mut whole_b = vec![0.0; p.rows()];
            {
                let (counts, displs) = (p.counts(), p.displacements());
                let mut recv = PartitionMut::new(&mut whole_b[..], &counts[..], &displs[..]);
                comm.all_gather_varcount_into(b, &mut recv);
            }
            let mut whole_x = vec![0.0; p.rows()];
            self.coarse.solve(&whole_b, &mut whole_x);
            x.copy_from_slice(&whole_x[p.range(comm.rank() as usize)]);
            return;
        }
        let smoothed = &self.levels[level];
        let owned = b.len();
        let mut xe = vec![0.0; smoothed.a.extended_len()];
        smoothed.sweeps(comm, b, &mut xe, self.sweeps, false);
        let mut r = vec![0.0; owned];
        smoothed.a.mul_extended(&xe, &mut r);
        r.iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
        let restriction = &self.restrictions[level];
        let mut rc = vec![0.0; restriction.rows.len()];
        restriction.mul_vec(comm, &r, &mut rc);
        let mut ec = vec![0.0; rc.len()];
        self.vcycle(comm, level + 1, &rc, &mut ec);
        let mut e = vec![0.0; owned];
        self.prolongations[level].mul_vec(comm, &ec, &mut e);
        xe[..owned].iter_mut().zip(&e).for_each(|(x, e)| *x += e);
        smoothed.a.halo.exchange(comm, &mut xe, owned);
        smoothed.sweeps(comm, b, &mut xe, self.sweeps, true);
        x.copy_from_slice(&xe[..owned]);
    }

    /// `z = M⁻¹ r`, one V-cycle on the owned entries (a collective).
    pub fn apply<C: Communicator>(&self, comm: &C, r: &[f64], z: &mut [f64]) {
        self.vcycle(comm, 0, r, z);
    }

    /// Preconditioned conjugate gradients for `A x = b` (the finest operator, owned
    /// entries of `b` and of the initial guess `x`) to `‖b − A x‖ ≤ tol ‖b‖`, the
    /// serial [`pcg`](super::multigrid::pcg) step for step (a collective).
    pub fn solve<C: Communicator>(
        &self,
        comm: &C,
        b: &[f64],
        x: &mut [f64],
        tol: f64,
        max_iterations: usize,
    ) -> SolveStats {
        let a = self.operator();
        let n = a.row_partition.rows();
        let null = self.constant_null_space;
        let owned = b.len();
        assert_eq!(owned, a.rows.len(), "the owned entries of b");
        let norm_b = dot(comm, b, b).sqrt();
        if norm_b == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return SolveStats {
                iterations: 0,
                relative_residual: 0.0,
                converged: true,
            };
        }
        let mut r = vec![0.0; owned];
        a.mul_vec(comm, x, &mut r);
        r.iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
        if null {
            remove_mean(comm, &mut r, n);
        }
        let mut z = vec![0.0; owned];
        self.apply(comm, &r, &mut z);
        if null {
            remove_mean(comm, &mut z, n);
        }
        let mut p = z.clone();
        let mut rz = dot(comm, &r, &z);
        let mut q = vec![0.0; owned];
        let mut rel = dot(comm, &r, &r).sqrt() / norm_b;
        let mut it = 0;
        while rel > tol && it < max_iterations {
            a.mul_vec(comm, &p, &mut q);
            let alpha = rz / dot(comm, &p, &q);
            x.iter_mut().zip(&p).for_each(|(x, p)| *x += alpha * p);
            r.iter_mut().zip(&q).for_each(|(r, q)| *r -= alpha * q);
            it += 1;
            rel = dot(comm, &r, &r).sqrt() / norm_b;
            if rel <= tol {
                break;
            }
            self.apply(comm, &r, &mut z);
            if null {
                remove_mean(comm, &mut z, n);
            }
            let rz_new = dot(comm, &r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            p.iter_mut().zip(&z).for_each(|(p, z)| *p = z + beta * *p);
        }
        let converged = rel <= tol;
        // The recursive residual drifts from the true one; report the true one.
        a.mul_vec(comm, x, &mut r);
        r.iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
        if null {
            remove_mean(comm, &mut r, n);
        }
        let rel = dot(comm, &r, &r).sqrt() / norm_b;
        SolveStats {
            iterations: it,
            relative_residual: rel,
            converged,
        }
    }
}

/// `partitions` split every level of `serial` over `comm`'s ranks.
fn check_partitions<C: Communicator>(
    comm: &C,
    serial: &Multigrid,
    partitions: &[RowPartition],
) -> Result<(), DistributedSolverError> {
    let levels = serial.levels();
    if partitions.len() != levels {
        return Err(DistributedSolverError::Levels {
            partitions: partitions.len(),
            levels,
        });
    }
    let ranks = comm.size() as usize;
    for (level, (p, a)) in partitions.iter().zip(serial.operators()).enumerate() {
        if p.parts() != ranks {
            return Err(DistributedSolverError::Parts {
                level,
                parts: p.parts(),
                ranks,
            });
        }
        if p.rows() != a.nrows() {
            return Err(DistributedSolverError::Rows {
                level,
                partitioned: p.rows(),
                unknowns: a.nrows(),
            });
        }
    }
    Ok(())
}

/// This rank's rows of `serial`'s prolongations (rows of level `l`, columns of
/// `l + 1`) and restrictions (the reverse).
fn sliced_transfers<C: Communicator>(
    comm: &C,
    serial: &Multigrid,
    partitions: &[RowPartition],
) -> (Vec<DistributedCsr>, Vec<DistributedCsr>) {
    let prolongations = serial
        .prolongations()
        .iter()
        .enumerate()
        .map(|(l, p)| DistributedCsr::from_global(comm, p, &partitions[l], &partitions[l + 1]))
        .collect();
    let restrictions = serial
        .restrictions()
        .iter()
        .enumerate()
        .map(|(l, r)| DistributedCsr::from_global(comm, r, &partitions[l + 1], &partitions[l]))
        .collect();
    (prolongations, restrictions)
}

/// The projection step's two Krylov solves split over the ranks of a run whose every
/// rank holds the whole flow state ([`KrylovSolves`]): each rank keeps the split
/// hierarchy of the serial one ([`DistributedMultigrid::from_hierarchy`], every level
/// cut evenly by rows), takes the serial operators' new values when they change
/// ([`DistributedMultigrid::refill_from_hierarchy`]; built anew after a
/// [`KrylovSolves::reset`] or where a pattern changed), solves on its rows and
/// gathers the iterate onto every rank — the serial multicolour solve bit for bit.
/// The solves talk on a duplicate of the run's communicator, so their messages never
/// meet the run's own.
pub struct SplitSolves {
    comm: SimpleCommunicator,
    /// The split hierarchy of (cells, faces) and the serial version it was built from.
    hierarchies: [Option<(u64, DistributedMultigrid)>; 2],
}

impl SplitSolves {
    /// The solves over `comm`'s ranks (a collective: it duplicates `comm`).
    pub fn new<C: Communicator>(comm: &C) -> Self {
        Self {
            comm: comm.duplicate(),
            hierarchies: [None, None],
        }
    }
}

impl KrylovSolves for SplitSolves {
    fn solve(
        &mut self,
        unknowns: Unknowns,
        version: u64,
        mg: &Multigrid,
        b: &[f64],
        x: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> SolveStats {
        let slot = match unknowns {
            Unknowns::Cells => 0,
            Unknowns::FaceVelocity => 1,
        };
        let ranks = self.comm.size() as usize;
        let refilled = match &mut self.hierarchies[slot] {
            Some((v, _)) if *v == version => true,
            Some((v, split)) => {
                *v = version;
                split.refill_from_hierarchy(&self.comm, mg)
            }
            None => false,
        };
        if !refilled {
            let partitions = mg
                .level_sizes()
                .into_iter()
                .map(|n| RowPartition::even(n, ranks))
                .collect();
            let split = DistributedMultigrid::from_hierarchy(&self.comm, mg, partitions)
                .expect("even partitions of the hierarchy's own levels");
            self.hierarchies[slot] = Some((version, split));
        }
        let (_, split) = self.hierarchies[slot].as_ref().expect("built above");
        let rows = split.owned_rows();
        let mut owned = x[rows.clone()].to_vec();
        let stats = split.solve(&self.comm, &b[rows], &mut owned, tolerance, max_iterations);
        let p = &split.operator().row_partition;
        let (counts, displs) = (p.counts(), p.displacements());
        let mut whole = PartitionMut::new(x, &counts[..], &displs[..]);
        self.comm.all_gather_varcount_into(&owned[..], &mut whole);
        stats
    }

    fn reset(&mut self) {
        self.hierarchies = [None, None];
    }
}

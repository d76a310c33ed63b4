//! Global reductions over the ranks in a fixed order: a sum is the per-block
//! partials of every leaf gathered onto every rank and added in Morton (leaf)
//! order, the order the serial sums
//! ([`volume_sum`](crate::solver::operators::volume_sum),
//! [`total_energy`](crate::solver::operators::total_energy)) add the same
//! partials, so the results are equal bit for bit whatever the number of ranks; a
//! minimum is exact in any order; the first non-finite interior value is the one
//! of the lowest leaf, as the serial check finds it, with the rank that owns it.

use super::RankForest;
use crate::mesh::{BlockData, IVec};
use crate::model::Model;
use crate::solver::operators::{block_energy, block_volume_sum, FaceRole};
use mpi::collective::SystemOperation;
use mpi::datatype::PartitionMut;
use mpi::traits::{Communicator, CommunicatorCollectives};
use mpi::Count;

/// `Σ_b partial_b` over every leaf in leaf order, from this rank's `partials` of
/// its owned leaves (in order): gathered onto every rank and added there, left to
/// right, as `Iterator::sum` adds the serial partials.
///
/// # Panics
/// If `partials` does not have one value per owned leaf.
pub fn ordered_sum<C: Communicator, const D: usize>(
    comm: &C,
    rf: &RankForest<D>,
    partials: &[f64],
) -> f64 {
    gather_partials(comm, rf, partials).iter().sum()
}

/// Every leaf's partial, in leaf order, on every rank.
fn gather_partials<C: Communicator, const D: usize>(
    comm: &C,
    rf: &RankForest<D>,
    partials: &[f64],
) -> Vec<f64> {
    assert_eq!(
        partials.len(),
        rf.owned().len(),
        "one partial per owned leaf"
    );
    let counts: Vec<Count> = rf
        .partition()
        .ranges()
        .iter()
        .map(|r| r.len() as Count)
        .collect();
    let displs: Vec<Count> = rf
        .partition()
        .ranges()
        .iter()
        .map(|r| r.start as Count)
        .collect();
    let mut all = vec![0.0; rf.forest().len()];
    let mut recv = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
    comm.all_gather_varcount_into(partials, &mut recv);
    all
}

/// The minimum of `x` over the ranks (exact: the order does not matter).
pub fn global_min<C: Communicator>(comm: &C, x: f64) -> f64 {
    let mut out = 0.0;
    comm.all_reduce_into(&x, &mut out, SystemOperation::min());
    out
}

/// The maximum of `x` over the ranks (exact: the order does not matter).
pub fn global_max<C: Communicator>(comm: &C, x: f64) -> f64 {
    let mut out = 0.0;
    comm.all_reduce_into(&x, &mut out, SystemOperation::max());
    out
}

/// Whether `local` is true on any rank (exact: a maximum of 0s and 1s).
pub fn any_rank<C: Communicator>(comm: &C, local: bool) -> bool {
    let mut out = 0u32;
    comm.all_reduce_into(&u32::from(local), &mut out, SystemOperation::max());
    out > 0
}

/// `Σ_c V_c g(leaf, c)` over every interior cell, `g` evaluated on the owned
/// leaves: the per-block partials of
/// [`volume_sum`](crate::solver::operators::volume_sum) in its order, so the same
/// bits.
pub fn distributed_volume_sum<C: Communicator, const D: usize>(
    comm: &C,
    rf: &RankForest<D>,
    g: impl Fn(usize, IVec<D>) -> f64,
) -> f64 {
    let partials: Vec<f64> = rf
        .owned()
        .map(|b| block_volume_sum(rf.forest(), b, |c| g(b, c)))
        .collect();
    ordered_sum(comm, rf, &partials)
}

/// The total free energy
/// [`total_energy`](crate::solver::operators::total_energy) of the owned blocks
/// `u` (ghosts filled),
/// with the face roles of the whole forest: the same bits.
pub fn distributed_total_energy<C: Communicator, M: Model<D>, const D: usize>(
    comm: &C,
    rf: &RankForest<D>,
    model: &M,
    u: &[BlockData<D>],
    roles: &[[FaceRole; 12]],
) -> f64 {
    let start = rf.owned().start;
    let partials: Vec<f64> = rf
        .owned()
        .map(|b| block_energy(model, rf.forest(), b, &u[b - start], &roles[b]))
        .collect();
    ordered_sum(comm, rf, &partials)
}

/// The first non-finite interior value over the ranks.
#[derive(Clone, Debug, PartialEq)]
pub struct NonFiniteCell {
    /// The rank owning the block.
    pub rank: usize,
    /// The leaf (block id, in forest order).
    pub block: usize,
    /// The leaf's refinement level.
    pub level: u8,
    /// The global cell index at that level.
    pub cell: Vec<i64>,
    /// The field (component index).
    pub field: usize,
    /// The field's name.
    pub name: String,
    /// The value found (NaN or ±∞).
    pub value: f64,
}

impl std::fmt::Display for NonFiniteCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "non-finite value {} of field `{}` in cell level {} index {:?} (block {}, rank {})",
            self.value, self.name, self.level, self.cell, self.block, self.rank
        )
    }
}

/// The first non-finite interior value in (block, cell, field) order — the order of
/// the serial check — over every rank's owned blocks `data`, on every rank;
/// `names[k]` names field `k`.
///
/// # Panics
/// If `data` does not have one block per owned leaf, or `names` is shorter than
/// the blocks' components.
pub fn first_non_finite<C: Communicator, const D: usize>(
    comm: &C,
    rf: &RankForest<D>,
    data: &[BlockData<D>],
    names: &[&str],
) -> Option<NonFiniteCell> {
    let interior = rf.forest().layout().interior();
    let start = rf.owned().start;
    let found = data.iter().enumerate().find_map(|(i, b)| {
        assert!(names.len() >= b.ncomp(), "a name per field");
        interior.iter().find_map(|c| {
            (0..b.ncomp())
                .find(|&k| !b.get(k, c).is_finite())
                .map(|k| (start + i, c, k, b.get(k, c)))
        })
    });
    // `[found, block, field, value bits, cell…]` from every rank, in rank order.
    const HEAD: usize = 4;
    let mut record = vec![0u64; HEAD + D];
    if let Some((block, c, k, v)) = found {
        record[0] = 1;
        record[1] = block as u64;
        record[2] = k as u64;
        record[3] = v.to_bits();
        for a in 0..D {
            record[HEAD + a] = c.0[a] as u64;
        }
    }
    let ranks = rf.partition().parts();
    let mut all = vec![0u64; ranks * record.len()];
    comm.all_gather_into(&record[..], &mut all[..]);
    // Ranks own increasing leaf ranges: the first rank with a find has the lowest.
    let (rank, r) = all
        .chunks_exact(record.len())
        .enumerate()
        .find(|(_, r)| r[0] == 1)?;
    let block = r[1] as usize;
    let key = rf.forest().leaves()[block];
    let n = rf.forest().layout().n as i64;
    let local = IVec::<D>(std::array::from_fn(|a| r[HEAD + a] as i64));
    Some(NonFiniteCell {
        rank,
        block,
        level: key.level,
        cell: (key.coords * n + local).0.to_vec(),
        field: r[2] as usize,
        name: names[r[2] as usize].to_string(),
        value: f64::from_bits(r[3]),
    })
}

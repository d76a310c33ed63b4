//! The distributed forest under `mpirun -n N` (N = 1, 2, 3): every rank builds the
//! whole forest and the whole seeded field itself, so the serial operation is its
//! independent reference, and compares what it owns after the distributed one bit
//! for bit — the ghost fill on uniform and adapted (2:1 balanced) forests with
//! coarse–fine faces across rank boundaries, axis, walls and periodic sides; every
//! value of every block after repartitions; the ordered sums (volume integral, free
//! energy) and the minimum; the first non-finite value with its rank, block, cell
//! and field; N explicit steps of a Cahn–Hilliard and an Allen–Cahn model (2D
//! axisymmetric and periodic, 3D) against the serial `Simulation` — every Δt, every
//! value, the totals and their conservation, also with regrids and repartitions
//! every other step — and the step's non-finite stop and input check; the
//! multigrid-preconditioned CG of the flow split over the ranks against the serial
//! multicolour solve (`distributed_flow`). A harness-less binary: MPI is initialised once per process. Exits 1,
//! naming the block and cell, if any check fails on any rank.

mod distributed_flow;
mod flow_forest_common;
mod mesh_common;
mod solver_models;

use mesh_common::{axisymmetric, cartesian_periodic, cube, random_field, random_forest};
use mpi::collective::SystemOperation;
use mpi::traits::{Communicator, CommunicatorCollectives};
use onsager_runtime::distributed::{
    distributed_total_energy, distributed_volume_sum, first_non_finite, global_min, repartition,
    DistributedGhosts, DistributedSimulation, RankForest,
};
use onsager_runtime::mesh::ghost::ghost_region;
use onsager_runtime::mesh::index::neighbour_offsets;
use onsager_runtime::mesh::{
    fill_ghosts, BlockData, BlockLayout, Forest, IVec, Neighbour, Parity, Partition,
};
use onsager_runtime::solver::operators::{face_roles, total_energy, volume_sum};
use onsager_runtime::solver::{Integrator, RegridPolicy, Simulation, SolverError, Totals};
use onsager_runtime::Model;

type Check = Result<(), String>;

/// The first value of `got` (leaf `leaf`) whose bits differ from `want`'s.
fn compare<const D: usize>(
    what: &str,
    forest: &Forest<D>,
    leaf: usize,
    got: &BlockData<D>,
    want: &BlockData<D>,
) -> Check {
    if got.ncomp() != want.ncomp() {
        return Err(format!(
            "{what}: leaf {leaf} has {} components, not {}",
            got.ncomp(),
            want.ncomp()
        ));
    }
    for k in 0..want.ncomp() {
        for c in forest.layout().with_ghosts().iter() {
            let (g, w) = (got.get(k, c), want.get(k, c));
            if g.to_bits() != w.to_bits() {
                return Err(format!(
                    "{what}: leaf {leaf} ({:?}) component {k} cell {:?}: {g:e}, serial {w:e}",
                    forest.key(onsager_runtime::mesh::BlockId(leaf)),
                    c.0
                ));
            }
        }
    }
    Ok(())
}

/// Keeps the first error of a sequence of checks.
fn keep_first(first: &mut Option<String>, r: Check) {
    if let (true, Err(e)) = (first.is_none(), r) {
        *first = Some(e);
    }
}

/// A partition whose cuts differ from the balanced one: leaf `i` weighs `1 + 3 (i mod 5)`.
fn skewed<const D: usize>(forest: &Forest<D>, parts: usize) -> Partition {
    let w: Vec<u64> = (0..forest.len()).map(|i| 1 + 3 * (i as u64 % 5)).collect();
    Partition::balanced(&w, parts)
}

/// Every leaf on the last rank.
fn all_on_last<const D: usize>(forest: &Forest<D>, parts: usize) -> Partition {
    let mut ranges = vec![0..0; parts];
    ranges[parts - 1] = 0..forest.len();
    Partition::from_ranges(ranges, forest.len()).expect("a partition")
}

/// The whole seeded field with every ghost at −7 (a value no fill produces).
fn seeded<const D: usize>(forest: &Forest<D>, ncomp: usize, seed: u64) -> Vec<BlockData<D>> {
    let mut data = random_field(forest, ncomp, seed);
    for b in &mut data {
        for off in neighbour_offsets::<D>() {
            for c in ghost_region(forest.layout(), off).iter() {
                for k in 0..ncomp {
                    b.set(k, c, -7.0);
                }
            }
        }
    }
    data
}

/// Coarse–fine faces whose two sides lie on different ranks.
fn crossing_coarse_fine<const D: usize>(forest: &Forest<D>, p: &Partition) -> usize {
    let mut count = 0;
    for id in forest.ids() {
        for face in onsager_runtime::mesh::Face::all::<D>() {
            if let Neighbour::Finer(fine) = forest.face_neighbour(id, face) {
                count += fine
                    .iter()
                    .filter(|f| p.owner(f.0) != p.owner(id.0))
                    .count();
            }
        }
    }
    count
}

/// The distributed ghost fill of `forest` under `partition` against the serial one,
/// twice (the second after changing every interior value, reusing the exchange).
fn ghost_fill<const D: usize, C: Communicator>(
    comm: &C,
    name: &str,
    forest: &Forest<D>,
    partition: Partition,
) -> Check {
    let comps = [
        (0, Parity::EVEN),
        (1, Parity::odd_across(0)),
        (2, Parity::odd_across(D - 1)),
    ];
    let rf = RankForest::new(comm, forest.clone(), partition).map_err(|e| e.to_string())?;
    let mut ghosts = DistributedGhosts::new(comm, &rf);
    // A mismatch is recorded, not returned: the other ranks still call the
    // collectives that follow.
    let mut first = None;
    let mut whole = seeded(forest, 3, 7 + forest.len() as u64);
    let mut local = rf.owned_part(&whole);
    for round in 0..2 {
        if round == 1 {
            // u ↦ 1 − 2u on the interiors, on both sides.
            for b in whole.iter_mut().chain(local.iter_mut()) {
                for c in forest.layout().interior().iter() {
                    for k in 0..3 {
                        b.set(k, c, 1.0 - 2.0 * b.get(k, c));
                    }
                }
            }
        }
        let mut serial = whole.clone();
        fill_ghosts(forest, &mut serial, &comps);
        ghosts.fill(comm, &mut local, &comps);
        for (i, leaf) in rf.owned().enumerate() {
            let r = compare(
                &format!("{name}, fill {round}, rank {}", rf.rank()),
                forest,
                leaf,
                &local[i],
                &serial[leaf],
            );
            keep_first(&mut first, r);
        }
    }
    first.map_or(Ok(()), Err)
}

/// Data spread by one partition, moved through others and back: every value of
/// every block as the whole field has it.
fn repartitions<const D: usize, C: Communicator>(
    comm: &C,
    name: &str,
    forest: &Forest<D>,
) -> Check {
    let parts = comm.size() as usize;
    let mut whole = seeded(forest, 3, 11);
    fill_ghosts(
        forest,
        &mut whole,
        &[(0, Parity::EVEN), (1, Parity::EVEN), (2, Parity::EVEN)],
    );
    let layouts = [
        Partition::by_cells(forest, parts),
        skewed(forest, parts),
        all_on_last(forest, parts),
        Partition::by_cells(forest, parts),
    ];
    let mut rf =
        RankForest::new(comm, forest.clone(), layouts[0].clone()).map_err(|e| e.to_string())?;
    let mut local = rf.owned_part(&whole);
    // Recorded, not returned, as in `ghost_fill`.
    let mut first = None;
    for (step, to) in layouts.iter().enumerate().skip(1) {
        let (next, moved) = repartition(comm, &rf, to.clone(), local, 3);
        rf = next;
        local = moved;
        for (i, leaf) in rf.owned().enumerate() {
            let r = compare(
                &format!("{name}, repartition {step}, rank {}", rf.rank()),
                forest,
                leaf,
                &local[i],
                &whole[leaf],
            );
            keep_first(&mut first, r);
        }
    }
    first.map_or(Ok(()), Err)
}

/// The ordered sums and the minimum against the serial ones, bit for bit (the
/// distributed results are the same on every rank, so every rank returns alike).
fn reductions<C: Communicator>(
    comm: &C,
    name: &str,
    forest: &Forest<2>,
    partition: Partition,
) -> Check {
    let model = solver_models::AllenCahn {
        w: 1.3,
        kappa: 0.02,
        m: 1.0,
    };
    let rf = RankForest::new(comm, forest.clone(), partition).map_err(|e| e.to_string())?;
    let mut whole = random_field(forest, 1, 23);
    let mut local = rf.owned_part(&whole);
    fill_ghosts(forest, &mut whole, &[(0, Parity::EVEN)]);
    DistributedGhosts::new(comm, &rf).fill(comm, &mut local, &[(0, Parity::EVEN)]);
    let start = rf.owned().start;
    let roles = face_roles(forest);
    let pairs = [
        (
            "∫ φ dV",
            volume_sum(forest, |b, c| whole[b].get(0, c)),
            distributed_volume_sum(comm, &rf, |b, c| local[b - start].get(0, c)),
        ),
        (
            "∫ φ² sin(7φ) dV",
            volume_sum(forest, |b, c| {
                let x = whole[b].get(0, c);
                x * x * (7.0 * x).sin()
            }),
            distributed_volume_sum(comm, &rf, |b, c| {
                let x = local[b - start].get(0, c);
                x * x * (7.0 * x).sin()
            }),
        ),
        (
            "free energy",
            total_energy(&model, forest, &whole, &roles),
            distributed_total_energy(comm, &rf, &model, &local, &roles),
        ),
    ];
    for (what, serial, distributed) in pairs {
        if serial.to_bits() != distributed.to_bits() {
            return Err(format!(
                "{name}: {what} is {distributed:e} on rank {}, serial {serial:e}",
                rf.rank()
            ));
        }
    }
    let interior = forest.layout().interior();
    let min_of = |blocks: &[BlockData<2>]| {
        blocks
            .iter()
            .flat_map(|b| interior.iter().map(move |c| b.get(0, c)))
            .fold(f64::INFINITY, f64::min)
    };
    let (serial, distributed) = (min_of(&whole), global_min(comm, min_of(&local)));
    if serial.to_bits() != distributed.to_bits() {
        return Err(format!(
            "{name}: min φ is {distributed:e}, serial {serial:e}"
        ));
    }
    Ok(())
}

/// The first non-finite value found over the ranks against the serial scan, for
/// NaN and ±∞ planted in turn in blocks across the forest (the result is the same
/// on every rank, so every rank returns alike).
fn non_finite<C: Communicator>(comm: &C, forest: &Forest<2>, partition: Partition) -> Check {
    let names = ["phi", "x_A"];
    let rf = RankForest::new(comm, forest.clone(), partition.clone()).map_err(|e| e.to_string())?;
    let clean = random_field(forest, 2, 5);
    if let Some(found) = first_non_finite(comm, &rf, &rf.owned_part(&clean), &names) {
        return Err(format!("a finite field reported {found}"));
    }
    let n = forest.len();
    let plants: [(usize, IVec<2>, usize, f64); 3] = [
        (n - 1, IVec([3, 1]), 1, f64::NAN),
        (n / 2, IVec([0, 2]), 0, f64::INFINITY),
        (n / 3, IVec([2, 3]), 1, f64::NEG_INFINITY),
    ];
    let mut dirty = clean.clone();
    for (k, &(leaf, cell, field, value)) in plants.iter().enumerate() {
        dirty[leaf].set(field, cell, value);
        // Also a later cell of the same block, which the search must not report.
        dirty[leaf].set(0, IVec([3, 3]), f64::NAN);
        // The serial order: block, then cell, then field.
        let (want_leaf, want_cell, want_field) = dirty
            .iter()
            .enumerate()
            .find_map(|(b, d)| {
                forest.layout().interior().iter().find_map(|c| {
                    (0..2)
                        .find(|&k| !d.get(k, c).is_finite())
                        .map(|k| (b, c, k))
                })
            })
            .expect("a planted value");
        let got = first_non_finite(comm, &rf, &rf.owned_part(&dirty), &names)
            .ok_or_else(|| format!("plant {k}: no non-finite value found"))?;
        let key = forest.key(onsager_runtime::mesh::BlockId(want_leaf));
        let want_global = (key.coords * forest.layout().n as i64 + want_cell)
            .0
            .to_vec();
        let ok = got.block == want_leaf
            && got.rank == partition.owner(want_leaf)
            && got.cell == want_global
            && got.level == key.level
            && got.field == want_field
            && got.name == names[want_field]
            && got.value.to_bits() == dirty[want_leaf].get(want_field, want_cell).to_bits();
        if !ok {
            return Err(format!(
                "plant {k}: reported {got}; expected block {want_leaf} (rank {}), cell {want_global:?}, field {}",
                partition.owner(want_leaf),
                names[want_field]
            ));
        }
        if !got.to_string().contains(&format!("rank {}", got.rank)) {
            return Err(format!("the message does not name the rank: {got}"));
        }
    }
    Ok(())
}

/// The bits of the totals that must agree: `∫ f dV`, then `∫ ψ_k dV` per species.
fn total_bits(t: &Totals) -> Vec<u64> {
    std::iter::once(t.free_energy)
        .chain(t.species.iter().map(|(_, v)| *v))
        .map(f64::to_bits)
        .collect()
}

/// `steps` steps of `model` from `whole` on `forest` split by `partition`
/// ([`DistributedSimulation`]) against the serial [`Simulation`] on every rank:
/// each step's Δt, every value of every owned block (ghosts included) and the
/// totals, bit for bit; the species totals conserved to 1e-12 relative (the
/// refluxed fluxes telescope), as serially.
#[allow(clippy::too_many_arguments)]
fn phase_field_steps<M: Model<D> + Clone, const D: usize, C: Communicator>(
    comm: &C,
    name: &str,
    model: M,
    forest: &Forest<D>,
    partition: Partition,
    integrator: Integrator,
    steps: usize,
    whole: Vec<BlockData<D>>,
    regrid: Option<(RegridPolicy, u64)>,
) -> Check {
    let rf = RankForest::new(comm, forest.clone(), partition).map_err(|e| e.to_string())?;
    let owned = rf.owned_part(&whole);
    let mut serial =
        Simulation::new(model.clone(), forest.clone(), whole).map_err(|e| e.to_string())?;
    serial.options.integrator = integrator;
    let mut dist =
        DistributedSimulation::new(comm, model, rf, owned).map_err(|e| format!("{name}: {e}"))?;
    dist.options.integrator = integrator;
    if let Some((policy, every)) = regrid {
        serial.regrid = Some(policy);
        serial.options.regrid_every = every;
        dist.regrid = Some(policy);
        dist.options.regrid_every = every;
    }
    // Regrids that changed the forest, and the leaves of the forests stepped.
    let (mut changes, mut repartitions, mut leaves) = (0, 0, vec![forest.len()]);
    let rank = dist.rank_forest().rank();
    // Mismatches are recorded, not returned: the other ranks still call the
    // collectives that follow.
    let mut first = None;
    let mut crossing = 0u64;
    comm.all_reduce_into(
        &(dist.received_fine_fluxes() as u64),
        &mut crossing,
        SystemOperation::sum(),
    );
    if comm.size() > 1 && crossing == 0 {
        keep_first(
            &mut first,
            Err(format!("{name}: no fine face flux crosses a rank boundary")),
        );
    }
    let initial = serial.totals();
    if total_bits(&dist.totals(comm)) != total_bits(&initial) {
        keep_first(
            &mut first,
            Err(format!("{name}, rank {rank}: initial totals differ")),
        );
    }
    for s in 1..=steps {
        let previous = serial.forest().clone();
        let previous_partition = dist.rank_forest().partition().clone();
        let want = serial
            .advance(f64::INFINITY)
            .map_err(|e| format!("{name}: serial step {s}: {e}"))?;
        let got = dist
            .advance(comm, f64::INFINITY)
            .map_err(|e| format!("{name}: distributed step {s}: {e}"))?;
        if got.to_bits() != want.to_bits() {
            keep_first(
                &mut first,
                Err(format!(
                    "{name}, rank {rank}: step {s} Δt {got:e}, serial {want:e}"
                )),
            );
        }
        if dist.rank_forest().forest() != serial.forest() {
            return Err(format!(
                "{name}, rank {rank}: after step {s} a forest of {} leaves, serial {}",
                dist.rank_forest().forest().len(),
                serial.forest().len()
            ));
        }
        if *serial.forest() != previous {
            changes += 1;
            leaves.push(serial.forest().len());
            let inherited = previous_partition.inherited(&previous, serial.forest());
            if *dist.rank_forest().partition() != inherited {
                repartitions += 1;
            }
        }
        for (i, leaf) in dist.rank_forest().owned().enumerate() {
            let r = compare(
                &format!("{name}, step {s}, rank {rank}"),
                serial.forest(),
                leaf,
                &dist.blocks()[i],
                &serial.blocks()[leaf],
            );
            keep_first(&mut first, r);
        }
        let (got, want) = (dist.totals(comm), serial.totals());
        if total_bits(&got) != total_bits(&want) || got.cells_per_level != want.cells_per_level {
            keep_first(
                &mut first,
                Err(format!(
                    "{name}, rank {rank}: step {s} totals {:?}, serial {:?}",
                    (got.free_energy, &got.species),
                    (want.free_energy, &want.species)
                )),
            );
        }
        for ((species, now), (_, then)) in got.species.iter().zip(&initial.species) {
            let drift = (now - then).abs() / then.abs();
            if drift.is_nan() || drift > 1e-12 {
                keep_first(
                    &mut first,
                    Err(format!(
                        "{name}: ∫ {species} dV drifted by {drift:e} (relative) in {s} steps"
                    )),
                );
            }
        }
        // Every rank stops after the first step with a mismatch on any rank: the
        // runs have parted, and later steps (regrids included) would only repeat it.
        let mut parted = 0u32;
        comm.all_reduce_into(
            &u32::from(first.is_some()),
            &mut parted,
            SystemOperation::max(),
        );
        if parted > 0 {
            break;
        }
    }
    if regrid.is_some() && (changes == 0 || (comm.size() > 1 && repartitions == 0)) {
        keep_first(
            &mut first,
            Err(format!(
                "{name}: {changes} regrids changed the forest, {repartitions} repartitioned it"
            )),
        );
    }
    if rank == 0 && regrid.is_some() {
        println!(
            "  {name}: {changes} regrids changed the forest (leaves {leaves:?}), \
             {repartitions} repartitioned it"
        );
    }
    if dist.time().to_bits() != serial.time().to_bits() || dist.step_count() != steps as u64 {
        keep_first(
            &mut first,
            Err(format!(
                "{name}: clock {} after {} steps, serial {}",
                dist.time(),
                dist.step_count(),
                serial.time()
            )),
        );
    }
    first.map_or(Ok(()), Err)
}

/// `c = ½ + 0.4 tanh((30 − |x − centre|)/3)` at every interior cell centroid.
fn drop_field(forest: &Forest<2>, centre: [f64; 2]) -> Vec<BlockData<2>> {
    forest
        .ids()
        .map(|id| {
            let geom = forest.geometry(id);
            let mut b = BlockData::zeros(forest.layout(), 1);
            for c in forest.layout().interior().iter() {
                let x = geom.cell_centroid(c);
                let r = ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2)).sqrt();
                b.set(0, c, 0.5 + 0.4 * ((30.0 - r) / 3.0).tanh());
            }
            b
        })
        .collect()
}

/// A NaN planted in the initial state: the distributed step stops with the serial
/// step's error (field, cell, block, coordinates, time, step), on every rank.
fn non_finite_step<C: Communicator>(comm: &C, forest: &Forest<2>, partition: Partition) -> Check {
    let model = solver_models::CahnHilliard {
        w: 1.0,
        kappa: 0.5,
        l: 1.0,
    };
    let mut whole = random_field(forest, 1, 41);
    let leaf = 2 * forest.len() / 3;
    whole[leaf].set(0, IVec([1, 2]), f64::NAN);
    let rf = RankForest::new(comm, forest.clone(), partition).map_err(|e| e.to_string())?;
    let owned = rf.owned_part(&whole);
    let mut serial = Simulation::new(model.clone(), forest.clone(), whole).unwrap();
    serial.options.dt_fixed = Some(1e-3);
    let mut dist = DistributedSimulation::new(comm, model, rf, owned).map_err(|e| e.to_string())?;
    dist.options.dt_fixed = Some(1e-3);
    let want = serial
        .advance(f64::INFINITY)
        .expect_err("a NaN in the state stops the serial step");
    match dist.advance(comm, f64::INFINITY) {
        Err(got @ SolverError::NonFinite { .. }) if got.to_string() == want.to_string() => Ok(()),
        Err(got) => Err(format!("distributed error «{got}», serial «{want}»")),
        Ok(dt) => Err(format!("a step of {dt:e} over a NaN, serial «{want}»")),
    }
}

/// Block data that do not fit on one rank: an error on every rank, naming it.
fn invalid_data<C: Communicator>(comm: &C, forest: &Forest<2>, partition: Partition) -> Check {
    let model = solver_models::AllenCahn {
        w: 1.3,
        kappa: 0.02,
        m: 1.0,
    };
    let rf = RankForest::new(comm, forest.clone(), partition).map_err(|e| e.to_string())?;
    let last = rf.rank() + 1 == rf.partition().parts();
    let mut owned = rf.owned_part(&random_field(forest, 1, 3));
    if last {
        owned.pop();
    }
    match DistributedSimulation::new(comm, model, rf, owned) {
        Err(SolverError::Invalid(m)) if !last || m.contains("blocks of data") => Ok(()),
        Err(e) => Err(format!("unexpected error «{e}»")),
        Ok(_) => Err("missing block data accepted".into()),
    }
}

fn main() {
    let universe = mpi::initialize().expect("MPI is initialised once per process");
    let world = universe.world();
    let (rank, parts) = (world.rank() as usize, world.size() as usize);
    let uniform_axi = Forest::uniform(axisymmetric(), [3, 4], BlockLayout::new(4), 1).unwrap();
    let uniform_periodic =
        Forest::uniform(cartesian_periodic(), [3, 2], BlockLayout::new(4), 1).unwrap();
    let adapted_axi = random_forest(axisymmetric(), [3, 4], 4, 3, 4, 31);
    let adapted_periodic = random_forest(cartesian_periodic(), [3, 4], 4, 2, 3, 32);
    let adapted_cube = random_forest(cube(), [2, 2, 2], 4, 2, 2, 33);
    let mut results: Vec<(String, Check)> = Vec::new();
    let mut check = |name: &str, r: Check| results.push((name.to_string(), r));

    for (name, f) in [
        ("uniform axisymmetric", &uniform_axi),
        ("uniform periodic", &uniform_periodic),
        ("adapted axisymmetric", &adapted_axi),
        ("adapted periodic", &adapted_periodic),
    ] {
        for (cut, p) in [
            ("balanced", Partition::by_cells(f, parts)),
            ("skewed", skewed(f, parts)),
        ] {
            let label = format!("ghost fill, {name}, {cut}");
            if parts > 1 && name.starts_with("adapted") && crossing_coarse_fine(f, &p) == 0 {
                check(
                    &label,
                    Err("no coarse–fine face crosses a rank boundary".into()),
                );
                continue;
            }
            let r = ghost_fill(&world, &label, f, p);
            check(&label, r);
        }
    }
    let p = Partition::by_cells(&adapted_cube, parts);
    let r = ghost_fill(
        &world,
        "ghost fill, adapted 3D cube, balanced",
        &adapted_cube,
        p,
    );
    check("ghost fill, adapted 3D cube, balanced", r);
    let r = ghost_fill(
        &world,
        "ghost fill, all on the last rank",
        &adapted_axi,
        all_on_last(&adapted_axi, parts),
    );
    check("ghost fill, all on the last rank", r);

    check(
        "repartition, adapted axisymmetric",
        repartitions(&world, "adapted axisymmetric", &adapted_axi),
    );
    check(
        "repartition, adapted 3D cube",
        repartitions(&world, "adapted 3D cube", &adapted_cube),
    );

    for (cut, p) in [
        ("balanced", Partition::by_cells(&adapted_axi, parts)),
        ("skewed", skewed(&adapted_axi, parts)),
    ] {
        let label = format!("ordered reductions, adapted axisymmetric, {cut}");
        let r = reductions(&world, &label, &adapted_axi, p);
        check(&label, r);
    }
    check(
        "non-finite check",
        non_finite(&world, &adapted_periodic, skewed(&adapted_periodic, parts)),
    );

    // The phase-field step on adapted forests whose coarse–fine faces cross rank
    // boundaries (checked above for these forests and cuts).
    let cahn_hilliard = solver_models::CahnHilliard {
        w: 1.0,
        kappa: 0.5,
        l: 1.0,
    };
    let allen_cahn = solver_models::AllenCahn {
        w: 1.3,
        kappa: 0.5,
        m: 1.0,
    };
    for (cut, p) in [
        ("balanced", Partition::by_cells(&adapted_axi, parts)),
        ("skewed", skewed(&adapted_axi, parts)),
    ] {
        let label = format!("Cahn–Hilliard steps, SSP-RK3, adapted axisymmetric, {cut}");
        let r = phase_field_steps(
            &world,
            &label,
            cahn_hilliard.clone(),
            &adapted_axi,
            p,
            Integrator::SspRk3,
            6,
            random_field(&adapted_axi, 1, 51),
            None,
        );
        check(&label, r);
    }
    for (cut, p) in [
        ("balanced", Partition::by_cells(&adapted_periodic, parts)),
        ("skewed", skewed(&adapted_periodic, parts)),
    ] {
        let label = format!("Allen–Cahn steps, SSP-RK2, adapted periodic, {cut}");
        let r = phase_field_steps(
            &world,
            &label,
            allen_cahn.clone(),
            &adapted_periodic,
            p,
            Integrator::SspRk2,
            6,
            random_field(&adapted_periodic, 1, 52),
            None,
        );
        check(&label, r);
    }
    let label = "Allen–Cahn steps, forward Euler, adapted axisymmetric, skewed";
    let r = phase_field_steps(
        &world,
        label,
        allen_cahn.clone(),
        &adapted_axi,
        skewed(&adapted_axi, parts),
        Integrator::ForwardEuler,
        4,
        random_field(&adapted_axi, 1, 53),
        None,
    );
    check(label, r);
    let p = Partition::by_cells(&adapted_cube, parts);
    let label = "Cahn–Hilliard steps, SSP-RK3, adapted 3D cube, balanced";
    if parts > 1 && crossing_coarse_fine(&adapted_cube, &p) == 0 {
        check(
            label,
            Err("no coarse–fine face crosses a rank boundary".into()),
        );
    } else {
        let r = phase_field_steps(
            &world,
            label,
            cahn_hilliard.clone(),
            &adapted_cube,
            p,
            Integrator::SspRk3,
            3,
            random_field(&adapted_cube, 1, 54),
            None,
        );
        check(label, r);
    }
    // With regrids every other step: a drop `c = ½ + 0.4 tanh((30 − |x − x₀|)/3)`
    // (smooth, refined at its rim, coarsened elsewhere) on the random forests.
    let policy = RegridPolicy {
        max_level: 3,
        band: [0.0, 0.0],
        gradient_threshold: Some(0.05),
        buffer: 1,
    };
    let label = "Cahn–Hilliard steps with regrids, SSP-RK3, adapted axisymmetric, skewed";
    let r = phase_field_steps(
        &world,
        label,
        cahn_hilliard.clone(),
        &adapted_axi,
        skewed(&adapted_axi, parts),
        Integrator::SspRk3,
        6,
        drop_field(&adapted_axi, [0.0, 40.0]),
        Some((policy, 2)),
    );
    check(label, r);
    let label = "Allen–Cahn steps with regrids, SSP-RK2, adapted periodic, skewed";
    let r = phase_field_steps(
        &world,
        label,
        allen_cahn.clone(),
        &adapted_periodic,
        skewed(&adapted_periodic, parts),
        Integrator::SspRk2,
        6,
        drop_field(&adapted_periodic, [-5.0, 40.0]),
        Some((policy, 2)),
    );
    check(label, r);
    check(
        "phase-field step, non-finite value",
        non_finite_step(&world, &adapted_axi, skewed(&adapted_axi, parts)),
    );
    check(
        "phase-field step, invalid block data",
        invalid_data(
            &world,
            &adapted_axi,
            Partition::by_cells(&adapted_axi, parts),
        ),
    );
    for (label, r) in distributed_flow::multigrid_checks(&world) {
        check(&label, r);
    }
    for (label, r) in distributed_flow::projection_checks(&world) {
        check(&label, r);
    }
    // A check fails if it fails on any rank.
    let local: Vec<u32> = results.iter().map(|(_, r)| u32::from(r.is_err())).collect();
    let mut global = vec![0u32; local.len()];
    world.all_reduce_into(&local[..], &mut global[..], SystemOperation::max());
    for ((name, r), &failed) in results.iter().zip(&global) {
        match r {
            Err(e) => println!("test {name} ... FAILED on rank {rank} of {parts}: {e}"),
            Ok(()) if rank == 0 && failed == 0 => println!("test {name} ... ok"),
            Ok(()) if rank == 0 => println!("test {name} ... FAILED on another rank"),
            Ok(()) => {}
        }
    }
    let failed = global.iter().filter(|&&f| f > 0).count();
    if rank == 0 {
        println!("\n{parts} ranks");
        println!(
            "distributed: {} passed, {failed} failed",
            global.len() - failed
        );
    }
    if failed > 0 {
        // MPI_Finalize before the exit status.
        drop(world);
        drop(universe);
        std::process::exit(1);
    }
}

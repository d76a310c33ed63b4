//! The flow's multigrid-preconditioned CG split over MPI ranks
//! (`flow::distributed::DistributedMultigrid`) against the serial multicolour solve
//! of the same hierarchy, timed alternately (in alternating order) in one run: on the axisymmetric
//! drop-on-solid problems of the forest multigrid bench (density ratio 10, viscosity
//! ratio 1e5, to 1e-8), the finest level's rows cut by the leaves' Morton ranges
//! (`Partition::by_cells`, `unknown_starts`), the coarser levels' evenly. Every rank
//! runs the serial solve on its own copy at the same time (so with one rayon thread
//! per rank each serial solve has one core, as each rank's share does), and the
//! slowest rank's time counts. Prints one JSON object per problem: unknowns, levels,
//! the smoother's colours per level, iterations, the median serial and distributed solve times, their ratio, and
//! whether the distributed iterate equals the serial one bit for bit (exit status 1
//! if not).
//!
//! ```sh
//! cargo build --release -p onsager-runtime --features mpi --example distributed_solve
//! RAYON_NUM_THREADS=1 mpirun -n 2 target/release/examples/distributed_solve [--levels L] [--repeat R]
//! ```

#[path = "../benches/common/drop_on_solid.rs"]
mod drop_on_solid;

use drop_on_solid::{forest, problems};
use mpi::collective::SystemOperation;
use mpi::traits::{Communicator, CommunicatorCollectives};
use onsager_runtime::flow::distributed::{DistributedMultigrid, RowPartition};
use onsager_runtime::flow::forest_multigrid::{unknown_starts, CompositeMultigrid};
use onsager_runtime::flow::multigrid::{MultigridOptions, Smoother};
use onsager_runtime::mesh::Partition;
use std::time::Instant;

/// Reads `--name value` (a positive integer) from the arguments, else `default`.
fn arg(args: &[String], name: &str, default: usize) -> usize {
    match args.iter().position(|a| a == name) {
        None => default,
        Some(i) => args
            .get(i + 1)
            .and_then(|v| v.parse().ok())
            .filter(|&v: &usize| v > 0)
            .unwrap_or_else(|| {
                eprintln!("error: {name} takes a positive integer");
                std::process::exit(2)
            }),
    }
}

/// The slowest rank's seconds for `run`, all ranks starting together.
fn timed<C: Communicator>(comm: &C, run: impl FnOnce()) -> f64 {
    comm.barrier();
    let start = Instant::now();
    run();
    let local = start.elapsed().as_secs_f64();
    let mut slowest = 0.0;
    comm.all_reduce_into(&local, &mut slowest, SystemOperation::max());
    slowest
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let levels = arg(&args, "--levels", 3);
    let repeat = arg(&args, "--repeat", 5);
    let universe = mpi::initialize().expect("MPI is initialised once per process");
    let world = universe.world();
    let (rank, ranks) = (world.rank() as usize, world.size() as usize);
    // The finest rows by the leaves' Morton ranges (a rank's rows are its blocks'
    // unknowns), the coarser levels evenly.
    let leaves = Partition::by_cells(&forest(levels), ranks);
    for (name, p) in ["pressure", "viscous"].into_iter().zip(problems(levels)) {
        let options = MultigridOptions {
            smoother: Smoother::Multicolour,
            ..p.options
        };
        let serial = CompositeMultigrid::new(&p.grid, &p.matrix, p.unknowns, options);
        let finest = RowPartition::from_starts(unknown_starts(&p.grid, &leaves, p.unknowns))
            .expect("non-decreasing");
        let partitions = std::iter::once(finest)
            .chain(
                serial.level_sizes()[1..]
                    .iter()
                    .map(|&n| RowPartition::even(n, ranks)),
            )
            .collect();
        let dm = DistributedMultigrid::from_serial(&world, serial.preconditioner(), partitions)
            .expect("one partition per level");
        let rows = dm.owned_rows();
        let (mut serial_s, mut split_s) = (Vec::new(), Vec::new());
        let (mut x_serial, mut x_split) = (Vec::new(), Vec::new());
        let (mut it_serial, mut it_split) = (0, 0);
        for k in 0..repeat {
            // The order alternates, so that neither solve always runs on the caches
            // and clock the other left.
            for first in [k % 2 == 0, k % 2 != 0] {
                if first {
                    serial_s.push(timed(&world, || {
                        x_serial = vec![0.0; p.rhs.len()];
                        it_serial = serial
                            .solve(&p.matrix, &p.rhs, &mut x_serial, 1e-8, 500)
                            .iterations;
                    }));
                } else {
                    split_s.push(timed(&world, || {
                        x_split = vec![0.0; rows.len()];
                        it_split = dm
                            .solve(&world, &p.rhs[rows.clone()], &mut x_split, 1e-8, 500)
                            .iterations;
                    }));
                }
            }
        }
        let local_equal = u32::from(
            it_serial == it_split
                && x_split
                    .iter()
                    .zip(&x_serial[rows.clone()])
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
        );
        let mut equal = 0u32;
        world.all_reduce_into(&local_equal, &mut equal, SystemOperation::min());
        let (s, d) = (median(serial_s), median(split_s));
        if rank == 0 {
            println!(
                "{{\"problem\": \"{name}\", \"ranks\": {ranks}, \"unknowns\": {}, \"levels\": {}, \"colours\": {:?}, \"iterations\": {it_split}, \"serial_s\": {s:.4e}, \"distributed_s\": {d:.4e}, \"serial_over_distributed\": {:.3}, \"bit_identical\": {}}}",
                p.rhs.len(),
                serial.level_sizes().len(),
                dm.colours(),
                s / d,
                equal == 1
            );
        }
        if equal != 1 {
            if rank == 0 {
                eprintln!(
                    "error: the {name} solve split over {ranks} ranks differs from the serial one"
                );
            }
            drop(world);
            drop(universe);
            std::process::exit(1);
        }
    }
}

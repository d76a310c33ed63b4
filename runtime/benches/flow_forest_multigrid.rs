//! Multigrid-preconditioned CG over the adaptive forest's hierarchy for the flow
//! operators on an axisymmetric drop-on-solid set-up (density ratio 10, viscosity
//! ratio 1e5), the forest refined around the drop's interface and the solid surface:
//! time of one solve to 1e-8 and of the hierarchy setup against faer's sparse
//! Cholesky of the same matrix, then the iteration counts against the refinement
//! level, measured in this run.

#[path = "common/drop_on_solid.rs"]
mod drop_on_solid;

use criterion::{BenchmarkId, Criterion};
use drop_on_solid::{problems, Problem};
use onsager_runtime::flow::direct;
use onsager_runtime::flow::forest_multigrid::CompositeMultigrid;
use std::time::Duration;

fn solve(p: &Problem, mg: &CompositeMultigrid) -> usize {
    let mut x = vec![0.0; p.rhs.len()];
    let stats = mg.solve(&p.matrix, &p.rhs, &mut x, 1e-8, 500);
    assert!(stats.converged, "{stats:?}");
    stats.iterations
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .configure_from_args();
    for levels in [2usize] {
        for (name, p) in ["pressure", "viscous"].into_iter().zip(problems(levels)) {
            let mut group = c.benchmark_group(format!("forest_{name}"));
            let mg = CompositeMultigrid::new(&p.grid, &p.matrix, p.unknowns, p.options);
            group.bench_function(BenchmarkId::new("setup", levels), |b| {
                b.iter(|| CompositeMultigrid::new(&p.grid, &p.matrix, p.unknowns, p.options))
            });
            group.bench_function(BenchmarkId::new("mg_pcg_solve", levels), |b| {
                b.iter(|| solve(&p, &mg))
            });
            group.bench_function(BenchmarkId::new("faer_cholesky_solve", levels), |b| {
                b.iter(|| {
                    if p.options.constant_null_space {
                        direct::solve_constant_null_space(&p.matrix, &p.rhs).unwrap()
                    } else {
                        direct::solve_spd(&p.matrix, &p.rhs).unwrap()
                    }
                })
            });
            group.finish();
        }
    }
    c.final_summary();
    println!(
        "MG-PCG iterations to 1e-8 on the adapted forest (axisymmetric, ρ ratio 10, μ ratio 1e5):"
    );
    println!("levels  leaves  cells  faces  mg levels  pressure  viscous");
    for levels in 0..=4usize {
        let [pp, vp] = problems(levels);
        let mgp = CompositeMultigrid::new(&pp.grid, &pp.matrix, pp.unknowns, pp.options);
        let mgv = CompositeMultigrid::new(&vp.grid, &vp.matrix, vp.unknowns, vp.options);
        println!(
            "{levels:6}  {:6}  {:5}  {:5}  {:9}  {:8}  {:7}",
            pp.grid.cell_count() / 256,
            pp.grid.cell_count(),
            vp.grid.velocity_len(),
            mgp.level_sizes().len(),
            solve(&pp, &mgp),
            solve(&vp, &mgv)
        );
    }
}

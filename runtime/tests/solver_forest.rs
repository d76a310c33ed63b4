//! The solver on the block forest: the cell graph of a forest's leaf blocks has the
//! mesh layer's metric (volumes agree with `BlockGeometry::cell_volume`, a second
//! implementation, times 2π), block data round-trip exactly through the cell-major
//! arrays, and diffusion MMS on adapted axisymmetric forests is second order.

use onsager_runtime::mesh::{
    BlockData, BlockLayout, Boundary, Domain as MeshDomain, Forest, Geometry, IVec, Mark,
};
use onsager_runtime::solver::forest::{cell_mesh, gather, scatter};
use onsager_runtime::solver::{Simulation, StepOptions};
use std::f64::consts::PI;
use std::sync::Arc;

#[path = "solver_models/mod.rs"]
mod solver_models;
use solver_models::Diffusion;

fn forest(n: usize) -> Forest<2> {
    let domain = MeshDomain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [
            [Boundary::SymmetryAxis, Boundary::Wall],
            [Boundary::Wall, Boundary::Wall],
        ],
        geometry: Geometry::Axisymmetric,
    };
    let f = Forest::uniform(domain, [1, 1], BlockLayout::new(n), 1).unwrap();
    let marks: Vec<Mark> = f
        .ids()
        .map(|id| {
            let g = f.geometry(id);
            let c = g.cell_centre(IVec([n as i64 / 2, n as i64 / 2]));
            if (c[0] - 0.3).powi(2) + (c[1] - 0.6).powi(2) < 0.3f64.powi(2) {
                Mark::Refine
            } else {
                Mark::Keep
            }
        })
        .collect();
    f.adapt(&marks)
}

#[test]
fn metric_and_data_agree_with_the_mesh_layer() {
    let f = forest(4);
    let mesh = cell_mesh(&f).unwrap();
    assert_eq!(mesh.len(), f.len() * 16);
    assert!(
        mesh.cells_per_level().len() == 3,
        "two levels of blocks: {:?}",
        mesh.cells_per_level()
    );
    let mut blocks: Vec<BlockData<2>> = Vec::new();
    for id in f.ids() {
        let g = f.geometry(id);
        let mut b = BlockData::zeros(f.layout(), 2);
        for i in f.layout().interior().iter() {
            let x = g.cell_centre(i);
            b.set(0, i, x[0] + 3.0 * x[1]);
            b.set(1, i, 2.0 * PI * g.cell_volume(i));
        }
        blocks.push(b);
    }
    let state = gather(&f, &mesh, &blocks).unwrap();
    for c in 0..mesh.len() {
        let x = mesh.centres[c];
        assert_eq!(state[2 * c], x[0] + 3.0 * x[1]);
        let v = state[2 * c + 1];
        assert!(
            (v - mesh.volumes[c]).abs() <= 1e-14 * v,
            "{v} vs {}",
            mesh.volumes[c]
        );
    }
    let mut back: Vec<BlockData<2>> = blocks
        .iter()
        .map(|b| BlockData::zeros(b.layout(), 2))
        .collect();
    scatter(&f, &mesh, &state, &mut back).unwrap();
    for (a, b) in blocks.iter().zip(&back) {
        for i in f.layout().interior().iter() {
            assert_eq!(a.get(0, i).to_bits(), b.get(0, i).to_bits());
        }
    }
}

#[test]
fn diffusion_mms_on_adapted_forests_is_second_order() {
    // c = 1 + ½ cos(πr) cos(πz) e^{−t} with the analytic source; the error at t = T of
    // the solution on forests of 2×2 level-1 blocks of n×n cells, those near a disc refined, n = 8, 16, 32.
    let d = 0.7;
    let t_end = 0.02;
    let exact =
        |x: [f64; 2], t: f64| 1.0 + 0.5 * (PI * x[0]).cos() * (PI * x[1]).cos() * (-t).exp();
    let source = move |x: [f64; 2], t: f64, out: &mut [f64]| {
        let (cr, sr, cz) = ((PI * x[0]).cos(), (PI * x[0]).sin(), (PI * x[1]).cos());
        let g = 0.5 * (-t).exp();
        let lap = g * cz * (-PI * PI * cr - PI * sr / x[0]) - g * PI * PI * cr * cz;
        out[0] = -g * cr * cz - d * lap;
    };
    let mut errors = Vec::new();
    for n in [8, 16, 32] {
        let f = forest(n);
        let mesh = cell_mesh(&f).unwrap();
        assert!(
            mesh.cells_per_level().len() == 3,
            "{:?}",
            mesh.cells_per_level()
        );
        let u: Vec<f64> = mesh.centres.iter().map(|&x| exact(x, 0.0)).collect();
        let mut sim = Simulation::new(Diffusion { d }, mesh, u).unwrap();
        sim.options = StepOptions {
            cfl: 0.8,
            ..StepOptions::default()
        };
        sim.set_source(Arc::new(source));
        sim.run_until(t_end, u64::MAX).unwrap();
        let m = sim.mesh();
        let (mut e2, mut v) = (0.0, 0.0);
        for c in 0..m.len() {
            let e = sim.state()[c] - exact(m.centres[c], t_end);
            e2 += m.volumes[c] * e * e;
            v += m.volumes[c];
        }
        errors.push((e2 / v).sqrt());
    }
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("forest diffusion MMS errors {errors:?}, orders {orders:?}");
    for p in &orders {
        assert!((p - 2.0).abs() <= 0.2, "orders {orders:?}");
    }
}

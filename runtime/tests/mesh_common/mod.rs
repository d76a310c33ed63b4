//! Shared builders for the mesh tests: domains, seeded random forests and fields.
#![allow(dead_code)]

use onsager_runtime::mesh::{
    BlockData, BlockLayout, Boundary, Domain, Forest, Geometry, IVec, Mark,
};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A proptest runner with a fixed seed and no persistence: deterministic cases.
pub fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]))
}

/// The spec's 60 nm × 80 nm axisymmetric domain: axis at r = 0, walls elsewhere.
pub fn axisymmetric() -> Domain<2> {
    Domain {
        lo: [0.0, 0.0],
        hi: [60.0, 80.0],
        boundaries: [
            [Boundary::SymmetryAxis, Boundary::Wall],
            [Boundary::Wall, Boundary::Wall],
        ],
        geometry: Geometry::Axisymmetric,
    }
}

/// A Cartesian box periodic along x, walls along y.
pub fn cartesian_periodic() -> Domain<2> {
    Domain {
        lo: [-30.0, 0.0],
        hi: [30.0, 80.0],
        boundaries: [
            [Boundary::Periodic, Boundary::Periodic],
            [Boundary::Wall, Boundary::Wall],
        ],
        geometry: Geometry::Cartesian,
    }
}

/// A Cartesian cube with walls, periodic along z.
pub fn cube() -> Domain<3> {
    Domain {
        lo: [0.0; 3],
        hi: [1.0, 1.0, 2.0],
        boundaries: [
            [Boundary::Wall, Boundary::Wall],
            [Boundary::Wall, Boundary::Wall],
            [Boundary::Periodic, Boundary::Periodic],
        ],
        geometry: Geometry::Cartesian,
    }
}

/// `steps` rounds of random marks (refine/keep/coarsen) below `max_level`.
pub fn random_forest<const D: usize>(
    domain: Domain<D>,
    roots: [usize; D],
    n: usize,
    max_level: u8,
    steps: usize,
    seed: u64,
) -> Forest<D> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut f = Forest::uniform(domain, roots, BlockLayout::new(n), 0).expect("valid domain");
    for _ in 0..steps {
        let marks = random_marks(&f, max_level, &mut rng);
        f = f.adapt(&marks);
    }
    f
}

/// Random marks: refine with probability 0.35 (below `max_level`), coarsen 0.35.
pub fn random_marks<const D: usize>(
    f: &Forest<D>,
    max_level: u8,
    rng: &mut ChaCha8Rng,
) -> Vec<Mark> {
    f.leaves()
        .iter()
        .map(|k| {
            let x: f64 = rng.gen();
            if x < 0.35 && k.level < max_level {
                Mark::Refine
            } else if x < 0.7 {
                Mark::Coarsen
            } else {
                Mark::Keep
            }
        })
        .collect()
}

/// Per-leaf data with `ncomp` components set cell by cell by `f(leaf geometry, cell)`;
/// ghosts left at zero.
pub fn field<const D: usize>(
    forest: &Forest<D>,
    ncomp: usize,
    f: impl Fn(usize, [f64; D], [f64; D], [f64; D]) -> f64,
) -> Vec<BlockData<D>> {
    forest
        .ids()
        .map(|id| {
            let geom = forest.geometry(id);
            let mut b = BlockData::zeros(forest.layout(), ncomp);
            for c in forest.layout().interior().iter() {
                for comp in 0..ncomp {
                    let v = f(
                        comp,
                        geom.cell_lo(c),
                        geom.cell_hi(c),
                        geom.cell_centroid(c),
                    );
                    b.set(comp, c, v);
                }
            }
            b
        })
        .collect()
}

/// Uniform random values in `[0, 1)` per interior cell, seeded.
pub fn random_field<const D: usize>(
    forest: &Forest<D>,
    ncomp: usize,
    seed: u64,
) -> Vec<BlockData<D>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = field(forest, ncomp, |_, _, _, _| 0.0);
    for b in &mut data {
        for c in forest.layout().interior().iter() {
            for comp in 0..ncomp {
                b.set(comp, c, rng.gen::<f64>());
            }
        }
    }
    data
}

/// Every interior value of every block.
pub fn interior_values<const D: usize>(forest: &Forest<D>, data: &[BlockData<D>]) -> Vec<f64> {
    let mut out = Vec::new();
    for b in data {
        for comp in 0..b.ncomp() {
            out.extend(
                forest
                    .layout()
                    .interior()
                    .iter()
                    .map(|c: IVec<D>| b.get(comp, c)),
            );
        }
    }
    out
}

//! Shared builders for the forest flow tests: domains with their flow boundaries and
//! seeded random adapted forests.
#![allow(dead_code)]

use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::mesh::{BlockLayout, Boundary, Domain, Forest, Geometry, Mark};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A domain and the flow boundary of each side.
#[derive(Clone, Copy, Debug)]
pub struct Case {
    /// Name for messages.
    pub name: &'static str,
    /// The mesh domain.
    pub domain: Domain<2>,
    /// Flow boundaries.
    pub flow: [[FlowBoundary; 2]; 2],
}

/// Walls, periodic and axisymmetric variants over the rectangles the tests use.
pub fn cases() -> Vec<Case> {
    use Boundary::{Periodic, SymmetryAxis, Wall};
    use FlowBoundary as F;
    let d = |b: [[Boundary; 2]; 2], g: Geometry| Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.5],
        boundaries: b,
        geometry: g,
    };
    vec![
        Case {
            name: "cartesian walls",
            domain: d([[Wall, Wall], [Wall, Wall]], Geometry::Cartesian),
            flow: [[F::NoSlip, F::FreeSlip], [F::NoSlip, F::NoSlip]],
        },
        Case {
            name: "cartesian periodic x",
            domain: d([[Periodic, Periodic], [Wall, Wall]], Geometry::Cartesian),
            flow: [[F::Periodic, F::Periodic], [F::NoSlip, F::FreeSlip]],
        },
        Case {
            name: "cartesian doubly periodic",
            domain: d(
                [[Periodic, Periodic], [Periodic, Periodic]],
                Geometry::Cartesian,
            ),
            flow: [[F::Periodic, F::Periodic], [F::Periodic, F::Periodic]],
        },
        Case {
            name: "axisymmetric",
            domain: d([[SymmetryAxis, Wall], [Wall, Wall]], Geometry::Axisymmetric),
            flow: [[F::SymmetryAxis, F::NoSlip], [F::NoSlip, F::FreeSlip]],
        },
        Case {
            name: "axisymmetric periodic z",
            domain: d(
                [[SymmetryAxis, Wall], [Periodic, Periodic]],
                Geometry::Axisymmetric,
            ),
            flow: [[F::SymmetryAxis, F::NoSlip], [F::Periodic, F::Periodic]],
        },
    ]
}

/// `steps` rounds of seeded random refine/keep/coarsen marks below `max_level`.
pub fn random_forest(
    domain: Domain<2>,
    roots: [usize; 2],
    n: usize,
    max_level: u8,
    steps: usize,
    seed: u64,
) -> Forest<2> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut f = Forest::uniform(domain, roots, BlockLayout::new(n), 0).expect("valid domain");
    for _ in 0..steps {
        let marks: Vec<Mark> = f
            .leaves()
            .iter()
            .map(|k| {
                let x: f64 = rng.gen();
                if x < 0.45 && k.level < max_level {
                    Mark::Refine
                } else if x < 0.6 {
                    Mark::Coarsen
                } else {
                    Mark::Keep
                }
            })
            .collect();
        f = f.adapt(&marks);
    }
    f
}

/// The composite grid of `forest` for `case`.
pub fn grid(case: &Case, forest: &Forest<2>) -> CompositeGrid {
    CompositeGrid::from_forest(forest, case.flow).expect("boundaries match")
}

/// Seeded uniform values in `[-1, 1)`.
pub fn random_vec(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.gen::<f64>() * 2.0 - 1.0).collect()
}

/// Euclidean dot product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// `run` in a fresh rayon pool of each thread count, its results in that order.
pub fn in_pools<T: Send>(threads: &[usize], run: impl Fn() -> T + Send + Sync) -> Vec<T> {
    threads
        .iter()
        .map(|&n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("pool")
                .install(&run)
        })
        .collect()
}

/// The bits of every value, for byte-for-byte comparisons.
pub fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// A drop-like two-phase field over a solid layer: `(ρ, μ)` with ratios 10 and 1e5.
pub fn coefficients(g: &CompositeGrid) -> (Vec<f64>, Vec<f64>) {
    (0..g.cell_count())
        .map(|k| {
            let x = g.cell_centre(k);
            let solid = x[1] < 0.3;
            let drop = x[0] * x[0] + (x[1] - 0.3).powi(2) < 0.4 * 0.4;
            let rho = if solid || drop { 1.0 } else { 0.1 };
            let mu = if solid {
                1e5
            } else if drop {
                1.0
            } else {
                0.1
            };
            (rho, mu)
        })
        .unzip()
}

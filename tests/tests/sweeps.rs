//! The generated block sweeps against their slow twin, the runtime's point-kernel
//! path (`RhsPath::Point`), for every built-in model: the right-hand side
//! `∂ψ/∂t` and the potentials μ on uniform and randomly adapted forests,
//! Cartesian (periodic and walled) and axisymmetric, from random states inside
//! each model's domain; and the swept right-hand side byte for byte the same on one
//! and on two threads.
//!
//! Tolerance: none (`==` on every value). A sweep evaluates the same IEEE-754
//! operations on the same operands in the same order as the point path (the same
//! compiled kernel statements, the metric products `BlockGeometry` forms, face
//! means and differences and the divergence summed axis after axis); Rust contracts
//! no multiply–add without being asked, so the only difference the order leaves is
//! the sign of a zero sum, and `==` does not see it.

use onsager::runtime::mesh::{BlockData, BlockLayout, Boundary, Domain, Forest, Geometry, Mark};
use onsager::runtime::model::{Model, Point};
use onsager::runtime::solver::operators::{potentials, rates, FaceRole, RhsPath, Workspace};
use rand::{Rng, SeedableRng};

/// The unit square with walls or periodic sides (Cartesian), or axis and walls
/// (axisymmetric).
fn domain(geometry: Geometry, periodic: bool) -> Domain<2> {
    let boundaries = match (geometry, periodic) {
        (Geometry::Cartesian, true) => [[Boundary::Periodic; 2]; 2],
        (Geometry::Cartesian, false) => [[Boundary::Wall; 2]; 2],
        (Geometry::Axisymmetric, _) => [
            [Boundary::SymmetryAxis, Boundary::Wall],
            [Boundary::Wall; 2],
        ],
    };
    Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries,
        geometry,
    }
}

/// 32² level-0 cells in blocks of 8, refined at random `times` times.
fn forest(geometry: Geometry, periodic: bool, times: usize, rng: &mut impl Rng) -> Forest<2> {
    let mut f = Forest::uniform(domain(geometry, periodic), [4, 4], BlockLayout::new(8), 0)
        .expect("a valid forest");
    for _ in 0..times {
        let marks: Vec<Mark> = f
            .ids()
            .map(|_| {
                if rng.gen_bool(0.3) {
                    Mark::Refine
                } else {
                    Mark::Keep
                }
            })
            .collect();
        f = f.adapt(&marks);
    }
    f
}

/// Independent values in [0.15, 0.35] cell by cell: every dependent field
/// `1 − Σ ψ` of a built-in model stays above 0.3, every mole fraction inside (0, 1).
fn random_state(model: &dyn Model<2>, f: &Forest<2>, rng: &mut impl Rng) -> Vec<BlockData<2>> {
    let n = model.info().fields.len();
    let data: Vec<BlockData<2>> = f
        .ids()
        .map(|_| {
            let mut b = BlockData::zeros(f.layout(), n);
            for c in f.layout().interior().iter() {
                for k in 0..n {
                    b.set(k, c, rng.gen_range(0.15..0.35));
                }
            }
            b
        })
        .collect();
    // The state is inside the model's domain at every cell.
    let zeros = vec![0.0; n];
    let zgrad = vec![[0.0; 2]; n];
    for b in &data {
        for c in f.layout().interior().iter() {
            let v: Vec<f64> = (0..n).map(|k| b.get(k, c)).collect();
            let p = Point::new(&v, &zgrad, &zeros, &zgrad);
            model
                .check_domain(&p)
                .unwrap_or_else(|e| panic!("{}: state outside the domain: {e}", model.info().name));
        }
    }
    data
}

/// The rates and potentials of `u` on `path` (the operators take a sized model, and
/// a boxed registry model is one).
#[allow(clippy::borrowed_box)]
fn evaluate(
    model: &Box<dyn Model<2>>,
    f: &Forest<2>,
    u: &[BlockData<2>],
    path: RhsPath,
) -> (Vec<BlockData<2>>, Vec<BlockData<2>>) {
    let n = model.info().fields.len();
    let mut ws = Workspace::new(f, n);
    ws.path = path;
    let mut u = u.to_vec();
    let mut rate = vec![BlockData::zeros(f.layout(), n); f.len()];
    rates(model, f, &mut u, 0.0, None, &mut ws, &mut rate);
    potentials(model, f, &mut u, &mut ws);
    (rate, ws.potential)
}

/// Every interior value of every component equal (`==`), or the first that is not.
fn assert_equal(what: &str, f: &Forest<2>, n: usize, a: &[BlockData<2>], b: &[BlockData<2>]) {
    let mut count = 0;
    for (block, (x, y)) in a.iter().zip(b).enumerate() {
        for c in f.layout().interior().iter() {
            for k in 0..n {
                let (p, q) = (x.get(k, c), y.get(k, c));
                assert!(
                    p == q,
                    "{what}: block {block} cell {c:?} field {k}: sweep {p:e} ≠ point {q:e}"
                );
                count += 1;
            }
        }
    }
    assert!(count > 0);
}

/// Blocks whose faces are all walls, the axis or same-level neighbours (the ones
/// the sweeps evaluate).
fn uniform_around(f: &Forest<2>) -> usize {
    let ws = Workspace::new(f, 1);
    ws.roles
        .iter()
        .filter(|r| {
            r[..4]
                .iter()
                .all(|role| matches!(role, FaceRole::Boundary | FaceRole::Same))
        })
        .count()
}

fn sweep_equals_point(geometry: Geometry, periodic: bool, refinements: usize, seed: u64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let f = forest(geometry, periodic, refinements, &mut rng);
    let swept = uniform_around(&f);
    if refinements > 0 {
        assert!(
            swept > 0 && swept < f.len(),
            "an adapted forest with swept and point-path blocks ({swept} of {})",
            f.len()
        );
    } else {
        assert_eq!(swept, f.len());
    }
    for entry in onsager_models::builtin() {
        let model = (entry.new_2d)();
        assert!(model.has_block_sweeps(), "{} has sweeps in 2D", entry.name);
        let n = model.info().fields.len();
        let u = random_state(&*model, &f, &mut rng);
        let (rate_sweep, mu_sweep) = evaluate(&model, &f, &u, RhsPath::Sweep);
        let (rate_point, mu_point) = evaluate(&model, &f, &u, RhsPath::Point);
        let what = format!(
            "{} {geometry:?} periodic {periodic}, {} leaves",
            entry.name,
            f.len()
        );
        assert_equal(&format!("{what}: rates"), &f, n, &rate_sweep, &rate_point);
        assert_equal(&format!("{what}: potentials"), &f, n, &mu_sweep, &mu_point);
        // The comparison is not vacuous: the rates are not all zero.
        assert!(rate_point
            .iter()
            .any(|b| b.as_slice().iter().any(|v| *v != 0.0)));
    }
}

#[test]
fn sweeps_equal_the_point_path_on_uniform_cartesian_forests() {
    sweep_equals_point(Geometry::Cartesian, true, 0, 1);
    sweep_equals_point(Geometry::Cartesian, false, 0, 2);
}

#[test]
fn sweeps_equal_the_point_path_on_uniform_axisymmetric_forests() {
    sweep_equals_point(Geometry::Axisymmetric, false, 0, 3);
}

#[test]
fn sweeps_equal_the_point_path_on_adapted_cartesian_forests() {
    sweep_equals_point(Geometry::Cartesian, true, 2, 4);
    sweep_equals_point(Geometry::Cartesian, false, 2, 5);
}

#[test]
fn sweeps_equal_the_point_path_on_adapted_axisymmetric_forests() {
    sweep_equals_point(Geometry::Axisymmetric, false, 2, 6);
}

#[test]
fn swept_rates_are_byte_identical_on_one_and_two_threads() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let f = forest(Geometry::Axisymmetric, false, 2, &mut rng);
    for entry in onsager_models::builtin() {
        let model = (entry.new_2d)();
        let u = random_state(&*model, &f, &mut rng);
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a thread pool")
                .install(|| evaluate(&model, &f, &u, RhsPath::Sweep).0)
        };
        let (one, two) = (on(1), on(2));
        for (a, b) in one.iter().zip(&two) {
            let bits =
                |d: &BlockData<2>| d.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(a), bits(b), "{}: 1 vs 2 threads", entry.name);
        }
    }
}

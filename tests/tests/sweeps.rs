//! The generated block sweeps against their slow twin, the runtime's point-kernel
//! path (`RhsPath::Point`), for every built-in model: the right-hand side
//! `∂ψ/∂t` and the potentials μ on uniform and randomly adapted forests,
//! Cartesian (periodic and walled) and axisymmetric, from random states inside
//! each model's domain, every ghost the runtime does not fill for a sweep left NaN;
//! and the swept right-hand side byte for byte the same on one and on two threads,
//! and with the sweeps' AVX2 compilation and their baseline one.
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

/// Every ghost cell of every component of `data` set to NaN.
fn poison_ghosts(f: &Forest<2>, data: &mut [BlockData<2>]) {
    let layout = f.layout();
    for b in data {
        for c in layout.with_ghosts().iter() {
            if !layout.interior().contains(c) {
                for k in 0..b.ncomp() {
                    b.set(k, c, f64::NAN);
                }
            }
        }
    }
}

/// The rates and potentials of `u` on `path` (the operators take a sized model, and
/// a boxed registry model is one). The ghosts of `u` and of the potentials start as
/// NaN: a sweep that read a ghost the runtime did not fill for it (outside its
/// [`Model::sweep_reach`]) would carry a NaN into its results.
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
    poison_ghosts(f, &mut ws.potential);
    let mut u = u.to_vec();
    poison_ghosts(f, &mut u);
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
fn the_built_in_sweeps_read_one_ghost_layer_and_allen_cahn_no_corner() {
    // Every emitted stencil reaches the neighbouring cells only (face values and
    // differences, transverse centred gradients); Allen–Cahn's five-point
    // Laplacian reads no corner, and a model without conserved fields no μ.
    for entry in onsager_models::builtin() {
        let model = (entry.new_2d)();
        let r = model.sweep_reach();
        assert_eq!(r.state.width, 1, "{}: {r:?}", entry.name);
        let conserved = model
            .info()
            .fields
            .iter()
            .any(|f| f.kind == onsager::runtime::model::FieldKind::Species);
        assert_eq!(
            r.potential.width,
            usize::from(conserved),
            "{}: {r:?}",
            entry.name
        );
    }
    let ac = (onsager_models::find("allen-cahn").expect("built in").new_2d)();
    assert!(!ac.sweep_reach().state.corners, "{:?}", ac.sweep_reach());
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

/// A model that claims its sweeps read no ghost of the state: the sweeps of the
/// model inside, everything else passed through.
struct ClaimsNoGhosts(Box<dyn Model<2>>);

impl onsager::runtime::model::ModelDescription for ClaimsNoGhosts {
    fn info(&self) -> &'static onsager::runtime::model::ModelInfo {
        self.0.info()
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.0.param(name)
    }
    fn set_param(
        &mut self,
        name: &str,
        value: f64,
    ) -> Result<(), onsager::runtime::model::ParamError> {
        self.0.set_param(name, value)
    }
}

impl Model<2> for ClaimsNoGhosts {
    fn bulk_energy(&self, p: &Point<2>) -> f64 {
        self.0.bulk_energy(p)
    }
    fn energy_density(&self, p: &Point<2>) -> f64 {
        self.0.energy_density(p)
    }
    fn local_potential(&self, p: &Point<2>, out: &mut [f64]) {
        self.0.local_potential(p, out)
    }
    fn gradient_flux(&self, p: &Point<2>, out: &mut [[f64; 2]]) {
        self.0.gradient_flux(p, out)
    }
    fn allen_cahn_mobility(&self, p: &Point<2>, out: &mut [f64]) {
        self.0.allen_cahn_mobility(p, out)
    }
    fn conserved_flux(&self, p: &Point<2>, out: &mut [[f64; 2]]) {
        self.0.conserved_flux(p, out)
    }
    fn onsager_matrix(&self, p: &Point<2>, out: &mut [f64]) {
        self.0.onsager_matrix(p, out)
    }
    fn density(&self, p: &Point<2>) -> f64 {
        self.0.density(p)
    }
    fn viscosity(&self, p: &Point<2>) -> f64 {
        self.0.viscosity(p)
    }
    fn capillary_forcing(
        &self,
        p: &Point<2>,
        form: onsager::runtime::model::ForcingForm,
    ) -> [f64; 2] {
        self.0.capillary_forcing(p, form)
    }
    fn has_block_sweeps(&self) -> bool {
        self.0.has_block_sweeps()
    }
    fn sweep_reach(&self) -> onsager::runtime::model::SweepReach {
        onsager::runtime::model::SweepReach {
            state: onsager::runtime::model::GhostReach::NONE,
            ..self.0.sweep_reach()
        }
    }
    fn sweep_potentials(
        &self,
        b: &onsager::runtime::model::SweepBlock<2>,
        u: &[f64],
        mu: &mut [f64],
        rows: &mut Vec<f64>,
    ) -> bool {
        self.0.sweep_potentials(b, u, mu, rows)
    }
    fn sweep_rates(
        &self,
        b: &onsager::runtime::model::SweepBlock<2>,
        u: &[f64],
        mu: Option<&[f64]>,
        rate: &mut [f64],
        rows: &mut Vec<f64>,
    ) -> bool {
        self.0.sweep_rates(b, u, mu, rate, rows)
    }
}

#[test]
fn a_sweep_reading_a_ghost_outside_its_reach_is_caught() {
    // The negative twin of the NaN ghosts: with the state's ghosts left unfilled
    // on the swept blocks, the swept rates are NaN wherever a stencil reaches the
    // ring, while the point-path blocks of the adapted forest stay finite.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let f = forest(Geometry::Cartesian, true, 1, &mut rng);
    let entry = onsager_models::find("allen-cahn").expect("built in");
    let model: Box<dyn Model<2>> = Box::new(ClaimsNoGhosts((entry.new_2d)()));
    let u = random_state(&*model, &f, &mut rng);
    let (rate, _) = evaluate(&model, &f, &u, RhsPath::Sweep);
    let ws = Workspace::new(&f, 1);
    let mut nan_blocks = 0;
    for (b, r) in rate.iter().zip(&ws.roles) {
        let swept = r[..4]
            .iter()
            .all(|role| matches!(role, FaceRole::Boundary | FaceRole::Same));
        let nan = f
            .layout()
            .interior()
            .iter()
            .filter(|c| c.0[0] == 0)
            .all(|c| b.get(0, c).is_nan());
        assert_eq!(nan, swept, "NaN rates exactly on the swept blocks' edges");
        nan_blocks += usize::from(nan);
    }
    assert!(nan_blocks > 0 && nan_blocks < f.len());
}

#[test]
fn avx2_and_baseline_sweeps_are_byte_identical() {
    // The AVX2 compilation of the sweeps (four lanes) against the baseline one
    // (SSE2's two on x86-64): the same IEEE operations, no fused multiply–add, so
    // the same bits. The switch is process-wide; the other tests of this file
    // compare against the point path, which either compilation equals.
    use onsager::runtime::model::{set_wide_simd, wide_simd};
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        set_wide_simd(true);
        assert!(wide_simd(), "AVX2 is detected and allowed");
    } else {
        eprintln!("no AVX2 on this processor: only the baseline sweeps run");
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    for (geometry, periodic) in [(Geometry::Cartesian, true), (Geometry::Axisymmetric, false)] {
        let f = forest(geometry, periodic, 1, &mut rng);
        for entry in onsager_models::builtin() {
            let model = (entry.new_2d)();
            let u = random_state(&*model, &f, &mut rng);
            set_wide_simd(false);
            assert!(!wide_simd());
            let (rate_base, mu_base) = evaluate(&model, &f, &u, RhsPath::Sweep);
            set_wide_simd(true);
            let (rate_wide, mu_wide) = evaluate(&model, &f, &u, RhsPath::Sweep);
            let bits = |d: &[BlockData<2>]| {
                d.iter()
                    .flat_map(|b| b.as_slice().iter().map(|v| v.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(
                bits(&rate_base),
                bits(&rate_wide),
                "{} {geometry:?}: rates",
                entry.name
            );
            assert_eq!(
                bits(&mu_base),
                bits(&mu_wide),
                "{} {geometry:?}: potentials",
                entry.name
            );
        }
    }
}

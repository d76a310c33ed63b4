//! Advection on the block forest: the limiters' division-free increments equal
//! `½φ(r)Δ_D`; the block rate equals the face-by-face slow twin on random adapted
//! forests; `Σ V ψ` is conserved to round-off over many SSP-RK2 steps (Cartesian and
//! axisymmetric, solenoidal and not); a [0, 1] field stays in [0, 1] under a
//! stream-function velocity at the CFL limit; a smooth profile translated over a
//! period converges at second order; upwind at CFL 1 translates exactly by one cell
//! per step; results are byte-identical for 1, 2 and 4 threads.

mod mesh_common;

use mesh_common::{axisymmetric, cartesian_periodic, cube, random_field, random_forest, runner};
use onsager_runtime::flow::advection::{
    advection_rate_reference, Advection, AdvectionForm, Limiter,
};
use onsager_runtime::flow::timestep::{stable_step, TimestepOptions};
use onsager_runtime::mesh::{
    fill_ghosts, BlockData, BlockLayout, Boundary, Domain, FaceData, Forest, Geometry, IVec, Mark,
    Parity,
};
use onsager_runtime::solver::integrate::{step, Stages};
use onsager_runtime::solver::Integrator;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const LIMITERS: [Limiter; 6] = [
    Limiter::Upwind,
    Limiter::Minmod,
    Limiter::VanLeer,
    Limiter::MonotonizedCentral,
    Limiter::Koren,
    Limiter::Superbee,
];

/// The unit square with walls.
fn walled_box() -> Domain<2> {
    Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [[Boundary::Wall; 2]; 2],
        geometry: Geometry::Cartesian,
    }
}

/// The unit square `r, z ∈ [0, 1]` about the axis `r = 0`.
fn axisymmetric_box() -> Domain<2> {
    Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [
            [Boundary::SymmetryAxis, Boundary::Wall],
            [Boundary::Wall, Boundary::Wall],
        ],
        geometry: Geometry::Axisymmetric,
    }
}

/// `[0, lx] × [0, ly]`, periodic both ways.
fn periodic_box(lx: f64, ly: f64) -> Domain<2> {
    Domain {
        lo: [0.0, 0.0],
        hi: [lx, ly],
        boundaries: [[Boundary::Periodic; 2]; 2],
        geometry: Geometry::Cartesian,
    }
}

/// Face velocities from the volume flux `q(axis, lo, hi)` through each face
/// (`lo`, `hi` its corners, `lo[axis] = hi[axis]`): `u = q/A` (0 where `A = 0`).
fn velocity_from_flux(
    forest: &Forest<2>,
    q: impl Fn(usize, [f64; 2], [f64; 2]) -> f64,
) -> Vec<FaceData<2>> {
    forest
        .ids()
        .map(|id| {
            let geom = forest.geometry(id);
            let mut u = FaceData::zeros(forest.layout(), 1);
            for axis in 0..2 {
                for i in u.interior_faces(axis).iter() {
                    let (lo, mut hi) = (geom.cell_lo(i), geom.cell_hi(i));
                    hi[axis] = lo[axis];
                    let area = geom.face_area(i, axis);
                    let v = if area > 0.0 {
                        q(axis, lo, hi) / area
                    } else {
                        0.0
                    };
                    u.set(0, axis, i, v);
                }
            }
            u
        })
        .collect()
}

/// The discretely solenoidal velocity of the stream function `psi`: the flux through
/// a face is the difference of `psi` between its ends, `q_r = ψ(z₁) − ψ(z₀)`,
/// `q_z = −(ψ(r₁) − ψ(r₀))`, so the net flux out of every cell telescopes to zero
/// (per radian in axisymmetric geometry, where `psi` is Stokes' stream function).
fn stream_velocity(forest: &Forest<2>, psi: impl Fn([f64; 2]) -> f64) -> Vec<FaceData<2>> {
    velocity_from_flux(forest, |axis, lo, hi| match axis {
        0 => psi(hi) - psi(lo),
        _ => -(psi(hi) - psi(lo)),
    })
}

/// A recirculating stream function vanishing on the boundary of `[lo, hi]`.
fn vortex(domain: &Domain<2>) -> impl Fn([f64; 2]) -> f64 {
    let (lo, hi) = (domain.lo, domain.hi);
    move |x: [f64; 2]| {
        let s = |a: usize| (std::f64::consts::PI * (x[a] - lo[a]) / (hi[a] - lo[a])).sin();
        0.2 * (hi[0] - lo[0]) * (s(0) * s(1)).powi(2)
    }
}

/// A smooth non-solenoidal velocity (its flux is `A · g(face centre)`).
fn compressing_velocity(forest: &Forest<2>) -> Vec<FaceData<2>> {
    let (lo, hi) = (forest.domain().lo, forest.domain().hi);
    velocity_from_flux(forest, |axis, a, b| {
        let x: [f64; 2] = std::array::from_fn(|k| ((a[k] + b[k]) / 2.0 - lo[k]) / (hi[k] - lo[k]));
        let g = match axis {
            0 => (3.0 * x[0] + 1.0).sin() * (2.0 * x[1]).cos() + 0.3,
            _ => (2.0 * x[0]).cos() * (5.0 * x[1] + 0.5).sin() - 0.2,
        };
        let area = forest_area(forest.domain().geometry, axis, a, b);
        area * g
    })
}

/// The area of the face with corners `a`, `b` (per radian in axisymmetric geometry).
fn forest_area(geometry: Geometry, axis: usize, a: [f64; 2], b: [f64; 2]) -> f64 {
    let t = 1 - axis;
    let span = b[t] - a[t];
    match geometry {
        Geometry::Cartesian => span,
        Geometry::Axisymmetric => match axis {
            0 => a[0] * span,
            _ => 0.5 * (b[0] * b[0] - a[0] * a[0]),
        },
    }
}

/// Random face velocities in `[−1, 1)`, independent on every stored face (so the
/// two copies of a shared face differ: ownership decides).
fn random_velocity<const D: usize>(forest: &Forest<D>, seed: u64) -> Vec<FaceData<D>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    forest
        .ids()
        .map(|_| {
            let mut u = FaceData::zeros(forest.layout(), 1);
            for axis in 0..D {
                for i in u.interior_faces(axis).iter() {
                    u.set(0, axis, i, rng.gen_range(-1.0..1.0));
                }
            }
            u
        })
        .collect()
}

/// Per-leaf values of `f(centroid, lo, hi)`.
fn field(
    forest: &Forest<2>,
    ncomp: usize,
    f: impl Fn(usize, [f64; 2], [f64; 2]) -> f64,
) -> Vec<BlockData<2>> {
    forest
        .ids()
        .map(|id| {
            let geom = forest.geometry(id);
            let mut b = BlockData::zeros(forest.layout(), ncomp);
            for c in forest.layout().interior().iter() {
                for comp in 0..ncomp {
                    b.set(comp, c, f(comp, geom.cell_lo(c), geom.cell_hi(c)));
                }
            }
            b
        })
        .collect()
}

/// `Σ V ψ` of `comp` with Neumaier's compensated summation (so the measured drift is
/// the scheme's, not the sum's).
fn total(forest: &Forest<2>, data: &[BlockData<2>], comp: usize) -> f64 {
    let (mut sum, mut carry) = (0.0f64, 0.0f64);
    for id in forest.ids() {
        let geom = forest.geometry(id);
        for c in forest.layout().interior().iter() {
            let x = geom.cell_volume(c) * data[id.0].get(comp, c);
            let t = sum + x;
            carry += if sum.abs() >= x.abs() {
                (sum - t) + x
            } else {
                (x - t) + sum
            };
            sum = t;
        }
    }
    sum + carry
}

/// Every stored value of `data`, block after block (for comparisons).
fn pack(data: &[BlockData<2>]) -> Vec<f64> {
    data.iter()
        .flat_map(|b| b.as_slice().iter().copied())
        .collect()
}

/// One advection problem: forest, operator, velocity, ghost parities.
struct Problem {
    forest: Forest<2>,
    advection: Advection<2>,
    velocity: Vec<FaceData<2>>,
    parities: Vec<(usize, Parity)>,
}

impl Problem {
    fn new(forest: Forest<2>, limiter: Limiter, velocity: Vec<FaceData<2>>, ncomp: usize) -> Self {
        let advection = Advection::new(&forest, limiter, AdvectionForm::Conservative);
        Problem {
            forest,
            advection,
            velocity,
            parities: (0..ncomp).map(|c| (c, Parity::EVEN)).collect(),
        }
    }

    /// `steps` steps of `dt` with `integrator`, from `data` in place.
    fn run(&self, integrator: Integrator, dt: f64, steps: usize, data: &mut [BlockData<2>]) {
        let mut stages = Stages::like(data);
        let mut t = 0.0;
        for _ in 0..steps {
            step(integrator, t, dt, data, &mut stages, |t, y, k| {
                fill_ghosts(&self.forest, y, &self.parities);
                self.advection.rate(&self.forest, y, &self.velocity, t, k)
            })
            .expect("finite rates");
            t += dt;
        }
    }

    /// The step at Courant number `cfl`.
    fn dt(&self, cfl: f64) -> f64 {
        let options = TimestepOptions {
            cfl,
            ..TimestepOptions::default()
        };
        stable_step(&self.forest, &self.velocity, &options)
            .expect("a flow")
            .dt
    }
}

fn interior_range(forest: &Forest<2>, data: &[BlockData<2>], comp: usize) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for b in data {
        for c in forest.layout().interior().iter() {
            lo = lo.min(b.get(comp, c));
            hi = hi.max(b.get(comp, c));
        }
    }
    (lo, hi)
}

#[test]
fn limiter_values_at_hand_computed_ratios() {
    // φ(0.5), φ(1), φ(2) from each limiter's formula by hand.
    let cases = [
        (Limiter::Upwind, [0.0, 0.0, 0.0]),
        (Limiter::Minmod, [0.5, 1.0, 1.0]),
        (Limiter::VanLeer, [2.0 / 3.0, 1.0, 4.0 / 3.0]),
        (Limiter::MonotonizedCentral, [0.75, 1.0, 1.5]),
        (Limiter::Koren, [5.0 / 6.0, 1.0, 4.0 / 3.0]),
        (Limiter::Superbee, [1.0, 1.0, 2.0]),
    ];
    for (limiter, expected) in cases {
        for (r, e) in [0.5, 1.0, 2.0].into_iter().zip(expected) {
            let phi = limiter.phi(r);
            assert!(
                (phi - e).abs() < 1e-15,
                "{limiter:?} φ({r}) = {phi}, expected {e}"
            );
        }
        assert_eq!(limiter.phi(-1.0), 0.0, "{limiter:?} at an extremum");
    }
}

#[test]
fn unlimited_koren_face_value_is_exact_for_quadratic_cell_averages() {
    // Averages of p(x) = x² + 3x over unit cells [k − 1, k]; the κ = 1/3 face value
    // from three averages is the exact point value for a quadratic, both upwind
    // directions (r ≈ 0.9, inside the unlimited branch).
    let p = |x: f64| x * x + 3.0 * x;
    let avg = |k: f64| (k.powi(3) - (k - 1.0).powi(3)) / 3.0 + 3.0 * (k - 0.5);
    for k in [8.0, 9.0, 12.0] {
        let (a, b, c, d) = (avg(k - 1.0), avg(k), avg(k + 1.0), avg(k + 2.0));
        // Face at x = k between cells k and k + 1.
        let right_going = Limiter::Koren.face_value(1.0, a, b, c, d);
        assert!(
            (right_going - p(k)).abs() < 1e-12,
            "{right_going} vs {}",
            p(k)
        );
        // Mirror: flow to the left reads the cells from the right.
        let (e, f) = (avg(k + 1.0), avg(k + 2.0));
        // (far-left −9 is never read when the flow goes left.)
        let left_going = Limiter::Koren.face_value(-1.0, -9.0, e, f, avg(k + 3.0));
        let exact = p(k + 1.0);
        assert!(
            (left_going - exact).abs() < 1e-12,
            "{left_going} vs {exact}"
        );
    }
}

#[test]
fn limiter_increment_is_half_phi_of_the_ratio_times_the_downwind_difference() {
    // The division-free increment against ½ φ(Δ_U/Δ_D) Δ_D, and the TVD region
    // 0 ≤ φ ≤ 2, φ ≤ 2r.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..20000 {
        let up: f64 = rng.gen_range(-2.0..2.0);
        let down: f64 = rng.gen_range(-2.0..2.0);
        for limiter in LIMITERS {
            let r = up / down;
            let phi = limiter.phi(r);
            assert!((0.0..=2.0).contains(&phi), "{limiter:?} φ({r}) = {phi}");
            assert!(
                phi <= 2.0 * r.max(0.0) + 1e-15,
                "{limiter:?} φ({r}) = {phi} > 2r"
            );
            let slow = 0.5 * phi * down;
            let fast = limiter.increment(up, down);
            assert!(
                (fast - slow).abs() <= 1e-15 * (1.0 + slow.abs()),
                "{limiter:?}: increment({up}, {down}) = {fast}, ½φΔ = {slow}"
            );
        }
    }
}

#[test]
fn block_rate_equals_the_face_by_face_slow_twin_on_random_adapted_forests() {
    // Random forests, fields and independent random velocities on every stored face;
    // the twin shares only the limiter formula. 1e-13 relative to the largest rate
    // (the two differ in summation order and in composite averages of one value).
    runner(12)
        .run(
            &(any::<u64>(), 1usize..4, 0usize..3, 0usize..6, any::<bool>()),
            |(seed, steps, kind, lim, advective)| {
                let (domain, n) = match kind {
                    0 => (cartesian_periodic(), 4),
                    1 => (axisymmetric(), 4),
                    _ => (walled_box(), 8),
                };
                let f = random_forest(domain, [3, 4], n, 3, steps, seed);
                let mut data = random_field(&f, 2, seed ^ 0xf1e1d);
                let velocity = random_velocity(&f, seed ^ 0x7e10c);
                let parities = [Parity::EVEN, Parity::odd_across(0)];
                let comps = [(0, parities[0]), (1, parities[1])];
                fill_ghosts(&f, &mut data, &comps);
                let form = if advective {
                    AdvectionForm::Advective
                } else {
                    AdvectionForm::Conservative
                };
                let limiter = LIMITERS[lim];
                let advection = Advection::new(&f, limiter, form);
                let mut fast = data.clone();
                advection
                    .rate(&f, &data, &velocity, 0.0, &mut fast)
                    .expect("finite");
                let slow = advection_rate_reference(&f, &data, &velocity, &parities, limiter, form);
                let (mut worst, mut scale) = (0.0f64, 0.0f64);
                for (a, b) in fast.iter().zip(&slow) {
                    for comp in 0..2 {
                        for c in f.layout().interior().iter() {
                            worst = worst.max((a.get(comp, c) - b.get(comp, c)).abs());
                            scale = scale.max(b.get(comp, c).abs());
                        }
                    }
                }
                prop_assert!(scale > 0.0);
                prop_assert!(
                    worst <= 1e-13 * scale,
                    "{limiter:?} {form:?}: max difference {worst} of {scale}"
                );
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn block_rate_equals_the_slow_twin_in_three_dimensions() {
    // The cube of the mesh tests (walls, periodic along z), random adapted forests.
    // One root refined, then its first child: levels 0, 1 and 2 touch.
    let root = Forest::uniform(cube(), [1, 1, 2], BlockLayout::new(4), 0).unwrap();
    let l1 = root.adapt(&[Mark::Refine, Mark::Keep]);
    let mut marks = vec![Mark::Keep; l1.len()];
    marks[0] = Mark::Refine;
    let built = l1.adapt(&marks);
    let forests = [
        built,
        random_forest(cube(), [1, 1, 2], 4, 2, 3, 1),
        random_forest(cube(), [1, 1, 2], 4, 2, 3, 2),
    ];
    for (seed, f) in forests.into_iter().enumerate() {
        let seed = seed as u64;
        let lim = 2 + seed as usize;
        assert!(f.max_level() > 0);
        let mut data = random_field(&f, 1, seed);
        let velocity = random_velocity(&f, seed ^ 0x3d);
        fill_ghosts(&f, &mut data, &[(0, Parity::EVEN)]);
        let limiter = LIMITERS[lim];
        let form = AdvectionForm::Conservative;
        let mut fast = data.clone();
        Advection::new(&f, limiter, form)
            .rate(&f, &data, &velocity, 0.0, &mut fast)
            .expect("finite");
        let slow = advection_rate_reference(&f, &data, &velocity, &[Parity::EVEN], limiter, form);
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for (a, b) in fast.iter().zip(&slow) {
            for c in f.layout().interior().iter() {
                worst = worst.max((a.get(0, c) - b.get(0, c)).abs());
                scale = scale.max(b.get(0, c).abs());
            }
        }
        assert!(
            scale > 0.0 && worst <= 1e-13 * scale,
            "{limiter:?}: {worst} of {scale}"
        );
    }
}

#[test]
fn total_is_conserved_to_round_off_over_many_steps_on_adapted_forests() {
    // Relative drift of Σ V ψ after 40 SSP-RK2 steps at CFL 0.25, for a solenoidal
    // and a compressing velocity, Cartesian (walls, periodic) and axisymmetric.
    for (kind, seed) in [(0usize, 3u64), (1, 5), (2, 8), (0, 13), (1, 21), (2, 34)] {
        let domain = match kind {
            0 => walled_box(),
            1 => axisymmetric_box(),
            _ => cartesian_periodic(),
        };
        let forest = random_forest(domain, [2, 2], 8, 3, 3, seed);
        assert!(forest.max_level() > 0 && !forest.coarse_fine_faces().is_empty());
        for solenoidal in [true, false] {
            let velocity = if solenoidal {
                stream_velocity(&forest, vortex(&domain))
            } else {
                compressing_velocity(&forest)
            };
            let p = Problem::new(forest.clone(), Limiter::MonotonizedCentral, velocity, 2);
            let mut data = random_field(&forest, 2, seed);
            let initial = data.clone();
            let before = [total(&forest, &data, 0), total(&forest, &data, 1)];
            let dt = p.dt(0.25);
            p.run(Integrator::SspRk2, dt, 40, &mut data);
            let moved = pack(&data)
                .iter()
                .zip(pack(&initial))
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(moved > 0.1, "the field moved: {moved}");
            for (comp, before) in before.into_iter().enumerate() {
                let after = total(&forest, &data, comp);
                let drift = (after - before).abs() / before.abs();
                assert!(
                    drift <= 1e-13,
                    "kind {kind} seed {seed} solenoidal {solenoidal}: drift {drift:e}"
                );
            }
        }
    }
}

#[test]
fn compressing_flow_changes_a_constant_only_in_the_conservative_form() {
    // ψ = 1: the conservative rate is −∇·u (independent of the limiter), the
    // advective one vanishes to round-off.
    let forest = random_forest(walled_box(), [2, 2], 8, 2, 2, 4);
    let velocity = compressing_velocity(&forest);
    let mut ones = field(&forest, 1, |_, _, _| 1.0);
    fill_ghosts(&forest, &mut ones, &[(0, Parity::EVEN)]);
    let rates = |form| {
        let a = Advection::new(&forest, Limiter::Koren, form);
        let mut out = ones.clone();
        a.rate(&forest, &ones, &velocity, 0.0, &mut out).unwrap();
        out
    };
    let conservative = rates(AdvectionForm::Conservative);
    let advective = rates(AdvectionForm::Advective);
    let (mut largest, mut residual) = (0.0f64, 0.0f64);
    for (c, a) in conservative.iter().zip(&advective) {
        for i in forest.layout().interior().iter() {
            largest = largest.max(c.get(0, i).abs());
            residual = residual.max(a.get(0, i).abs());
        }
    }
    assert!(largest > 0.1, "the velocity compresses: {largest}");
    assert!(residual <= 1e-12 * largest, "advective form: {residual}");
}

#[test]
fn unit_interval_field_stays_in_the_unit_interval_under_a_stream_function_velocity() {
    // A disc indicator (exact 0 and 1) plus a random [0, 1] field, 80 SSP-RK2 steps at
    // the CFL limit 1/(2D) of the TVD bound, every limiter, uniform and adapted,
    // Cartesian and axisymmetric. The bound holds to round-off: 1e-14.
    for (domain, adapted) in [
        (walled_box(), false),
        (walled_box(), true),
        (axisymmetric_box(), false),
        (axisymmetric_box(), true),
    ] {
        let forest = if adapted {
            random_forest(domain, [2, 2], 8, 2, 3, 17)
        } else {
            Forest::uniform(domain, [2, 2], BlockLayout::new(8), 1).unwrap()
        };
        for limiter in LIMITERS {
            let velocity = stream_velocity(&forest, vortex(&domain));
            let p = Problem::new(forest.clone(), limiter, velocity, 2);
            let mut data = field(&forest, 2, |comp, lo, hi| {
                let x = [(lo[0] + hi[0]) / 2.0 - 0.35, (lo[1] + hi[1]) / 2.0 - 0.5];
                match comp {
                    0 => f64::from(x[0] * x[0] + x[1] * x[1] < 0.04),
                    _ => 0.0,
                }
            });
            let noise = random_field(&forest, 1, 99);
            for (b, r) in data.iter_mut().zip(&noise) {
                for c in forest.layout().interior().iter() {
                    b.set(1, c, r.get(0, c));
                }
            }
            let initial = data.clone();
            let dt = p.dt(0.25);
            p.run(Integrator::SspRk2, dt, 80, &mut data);
            let mut change: f64 = 0.0;
            for (a, b) in data.iter().zip(&initial) {
                for c in forest.layout().interior().iter() {
                    change = change.max((a.get(0, c) - b.get(0, c)).abs());
                }
            }
            assert!(change > 0.3, "{limiter:?}: the disc moved ({change})");
            for comp in 0..2 {
                let (lo, hi) = interior_range(&forest, &data, comp);
                assert!(
                    lo >= -1e-14 && hi <= 1.0 + 1e-14,
                    "{limiter:?} adapted {adapted} {:?} comp {comp}: range [{lo:e}, {hi}]",
                    domain.geometry
                );
            }
        }
    }
}

/// The cell average of `sin(2πx/L)` over `[x0, x1]`.
fn sine_average(x0: f64, x1: f64, l: f64) -> f64 {
    let k = 2.0 * std::f64::consts::PI / l;
    ((k * x0).cos() - (k * x1).cos()) / (k * (x1 - x0))
}

/// The volume-weighted L1 error after translating `sin(2πx)` once around the periodic
/// unit interval (`u = (1, 0)`, CFL 0.4, SSP-RK2) on `forest`.
fn translation_error(forest: &Forest<2>, limiter: Limiter) -> f64 {
    let velocity = velocity_from_flux(forest, |axis, lo, hi| match axis {
        0 => hi[1] - lo[1],
        _ => 0.0,
    });
    let p = Problem::new(forest.clone(), limiter, velocity, 1);
    let mut data = field(forest, 1, |_, lo, hi| sine_average(lo[0], hi[0], 1.0));
    let exact = data.clone();
    let h = forest.cell_size(forest.max_level())[0];
    let steps = (1.0 / (0.4 * h)).round() as usize;
    p.run(Integrator::SspRk2, 1.0 / steps as f64, steps, &mut data);
    let (mut err, mut vol) = (0.0, 0.0);
    for id in forest.ids() {
        let geom = forest.geometry(id);
        for c in forest.layout().interior().iter() {
            let v = geom.cell_volume(c);
            err += v * (data[id.0].get(0, c) - exact[id.0].get(0, c)).abs();
            vol += v;
        }
    }
    err / vol
}

#[test]
fn smooth_translation_converges_at_second_order_on_a_uniform_periodic_forest() {
    // 32, 64, 128 cells per period; the observed L1 order between the two finest
    // pairs must be 2 ± 0.2 for the second-order limiters (the clipping of the two
    // extrema costs a little).
    let mut all = Vec::new();
    for limiter in [
        Limiter::VanLeer,
        Limiter::MonotonizedCentral,
        Limiter::Koren,
    ] {
        let errors: Vec<f64> = (0..3u8)
            .map(|level| {
                let f =
                    Forest::uniform(periodic_box(1.0, 0.25), [4, 1], BlockLayout::new(8), level)
                        .unwrap();
                translation_error(&f, limiter)
            })
            .collect();
        let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
        eprintln!("uniform {limiter:?}: L1 errors {errors:?}, orders {orders:?}");
        // Koren's unlimited interpolation is third order: its pre-asymptotic order
        // may exceed 2 (its error must then be the smallest, checked below).
        let top = if limiter == Limiter::Koren { 2.5 } else { 2.2 };
        assert!(
            (1.8..=top).contains(&orders[1]),
            "{limiter:?}: errors {errors:?}, orders {orders:?}"
        );
        all.push(errors);
    }
    // κ = 1/3 (Koren) is more accurate than the centred MC slope at every resolution.
    assert!(all[2].iter().zip(&all[1]).all(|(k, mc)| k < mc), "{all:?}");
}

#[test]
fn smooth_translation_converges_at_second_order_on_an_adapted_periodic_forest() {
    // A refined band of blocks (refined once more per resolution, keeping the pattern);
    // coarse–fine faces make it locally first order, the L1 order must stay ≥ 1.8.
    let base = Forest::uniform(periodic_box(1.0, 0.25), [4, 1], BlockLayout::new(8), 0).unwrap();
    let marks: Vec<Mark> = base
        .leaves()
        .iter()
        .map(|k| {
            if k.coords.0[0] == 1 {
                Mark::Refine
            } else {
                Mark::Keep
            }
        })
        .collect();
    let mut f = base.adapt(&marks);
    let mut errors = Vec::new();
    for _ in 0..3 {
        assert!(!f.coarse_fine_faces().is_empty());
        errors.push(translation_error(&f, Limiter::MonotonizedCentral));
        f = f.adapt(&vec![Mark::Refine; f.len()]);
    }
    let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    eprintln!("adapted MC: L1 errors {errors:?}, orders {orders:?}");
    assert!(orders[1] >= 1.8, "errors {errors:?}, orders {orders:?}");
}

#[test]
fn upwind_at_cfl_one_translates_by_exactly_one_cell_per_step() {
    // u = (1, 0), h = 1/32, Δt = h: forward Euler upwind is the shift ψ_i ← ψ_{i−1};
    // across block and periodic boundaries, after 40 steps (1e-14 absolute: the
    // update ψ_i − (ψ_i − ψ_{i−1}) rounds).
    let f = Forest::uniform(periodic_box(1.0, 0.25), [4, 1], BlockLayout::new(8), 0).unwrap();
    let velocity = velocity_from_flux(&f, |axis, lo, hi| match axis {
        0 => hi[1] - lo[1],
        _ => 0.0,
    });
    let p = Problem::new(f.clone(), Limiter::Upwind, velocity, 1);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let cells = 32i64;
    let profile: Vec<f64> = (0..cells * 8).map(|_| rng.gen()).collect();
    let value_at = |g: IVec<2>| profile[(g.0[0].rem_euclid(cells) + cells * g.0[1]) as usize];
    let at_shift = |s: i64| {
        let mut d = field(&f, 1, |_, _, _| 0.0);
        for id in f.ids() {
            let key = f.key(id);
            for c in f.layout().interior().iter() {
                let g = key.coords * 8 + c;
                d[id.0].set(0, c, value_at(g - IVec([s, 0])));
            }
        }
        d
    };
    let mut data = at_shift(0);
    let h = f.cell_size(0)[0];
    assert_eq!(h, 1.0 / 32.0);
    p.run(Integrator::ForwardEuler, h, 40, &mut data);
    let expected = at_shift(40);
    for (a, b) in data.iter().zip(&expected) {
        for c in f.layout().interior().iter() {
            assert!((a.get(0, c) - b.get(0, c)).abs() <= 1e-14, "cell {c:?}");
        }
    }
}

#[test]
fn steps_are_byte_identical_for_one_two_and_four_threads() {
    let domain = axisymmetric_box();
    let forest = random_forest(domain, [2, 2], 8, 3, 3, 7);
    let velocity = stream_velocity(&forest, vortex(&domain));
    let p = Problem::new(forest.clone(), Limiter::Koren, velocity, 2);
    let initial = random_field(&forest, 2, 3);
    let dt = p.dt(0.25);
    let runs: Vec<Vec<u64>> = [1, 2, 4]
        .into_iter()
        .map(|threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut data = initial.clone();
                p.run(Integrator::SspRk3, dt, 5, &mut data);
                pack(&data).iter().map(|x| x.to_bits()).collect()
            })
        })
        .collect();
    assert!(runs[0] == runs[1] && runs[1] == runs[2]);
    assert!(
        runs[0]
            != pack(&initial)
                .iter()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
    );
}

#[test]
fn a_non_finite_velocity_stops_with_the_field_cell_and_time() {
    let forest = Forest::uniform(walled_box(), [2, 2], BlockLayout::new(4), 0).unwrap();
    let mut velocity = random_velocity(&forest, 1);
    velocity[3].set(0, 1, IVec([2, 1]), f64::NAN);
    let mut data = random_field(&forest, 2, 2);
    fill_ghosts(&forest, &mut data, &[(0, Parity::EVEN), (1, Parity::EVEN)]);
    let a = Advection::new(&forest, Limiter::VanLeer, AdvectionForm::Conservative);
    let mut out = data.clone();
    let e = a
        .rate(&forest, &data, &velocity, 2.5, &mut out)
        .unwrap_err();
    // Face (2, 1) normal to y bounds cells (2, 0) and (2, 1) of leaf 3; the first in
    // (component, cell) order is component 0, cell (2, 0).
    assert_eq!((e.component, e.block, e.cell.clone()), (0, 3, vec![2, 0]));
    let msg = e.to_string();
    assert!(msg.contains("field 0") && msg.contains("t = 2.5"), "{msg}");
}

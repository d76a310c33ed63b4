//! The BinaryFluid model coupled to the flow on adapted forests, each figure against
//! something independent: a planar interface at rest stays at rest (its force is an
//! exact discrete gradient) in both forcing forms; `Σ V c` is conserved by coupled
//! steps with a nonzero flow and regridding; the Laplace pressure jump of a drop
//! against `σ/R` (2D) and `2σ/R` (axisymmetric); the capillary face force of the
//! generated kernel against the hand evaluation of `μ ∇c` and `−c ∇μ` on a smooth
//! field; a passive drop translated across regrids keeps the uniform velocity
//! exactly; identical bytes with 1 and 2 rayon threads; errors name field and cell;
//! model sub-steps at rest equal the phase simulation's own steps bit for bit and
//! conserve `Σ V c`.

use onsager_models::{BinaryFluid, CahnHilliard};
use onsager_runtime::flow::coupled::{CoupledError, CoupledSettings, CoupledSimulation};
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::timestep::Limit;
use onsager_runtime::mesh::{BlockId, BlockLayout, Boundary, Domain, Forest, Geometry, IVec};
use onsager_runtime::solver::{Integrator, RegridPolicy, Simulation};
use onsager_runtime::{ForcingForm, ModelDescription};
use std::f64::consts::PI;

const SIGMA: f64 = 1.0;

/// The unit square: walls (or the axis at `r = 0`) unless `periodic_x`.
fn domain(geometry: Geometry, periodic_x: bool) -> Domain<2> {
    let x = if periodic_x {
        [Boundary::Periodic; 2]
    } else {
        match geometry {
            Geometry::Cartesian => [Boundary::Wall; 2],
            Geometry::Axisymmetric => [Boundary::SymmetryAxis, Boundary::Wall],
        }
    };
    Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [x, [Boundary::Wall; 2]],
        geometry,
    }
}

/// The flow boundaries of [`domain`], walls `wall`.
fn flow_boundaries(d: &Domain<2>, wall: FlowBoundary) -> [[FlowBoundary; 2]; 2] {
    d.boundaries.map(|sides| {
        sides.map(|b| match b {
            Boundary::Wall => wall,
            Boundary::SymmetryAxis => FlowBoundary::SymmetryAxis,
            Boundary::Periodic => FlowBoundary::Periodic,
        })
    })
}

fn binary_fluid(sigma: f64, ell: f64, mobility: f64, viscosity: f64) -> BinaryFluid {
    let mut m = BinaryFluid::default();
    for (name, v) in [
        ("sigma", sigma),
        ("ell", ell),
        ("M", mobility),
        ("rho_0", 1.0),
        ("rho_1", 1.0),
        ("eta_0", viscosity),
        ("eta_1", viscosity),
    ] {
        m.set_param(name, v).unwrap();
    }
    m
}

/// The planar profile `½[1 + tanh(s/(2ℓ))]` at signed distance `s` into phase 1.
fn profile(s: f64, ell: f64) -> f64 {
    0.5 * (1.0 + (s / (2.0 * ell)).tanh())
}

/// Refine where `c` jumps by more than 1 % across a face, two cells of buffer.
fn policy(max_level: u8) -> RegridPolicy {
    RegridPolicy {
        max_level,
        band: [0.0, 1.0],
        gradient_threshold: Some(0.01),
        buffer: 2,
    }
}

struct Setup {
    domain: Domain<2>,
    wall: FlowBoundary,
    roots: [usize; 2],
    n: usize,
    max_level: u8,
    model: BinaryFluid,
    forcing: ForcingForm,
}

impl Setup {
    fn build(
        self,
        initial: impl Fn([f64; 2]) -> f64,
        regrid_every: u64,
    ) -> CoupledSimulation<BinaryFluid> {
        let base = Forest::uniform(self.domain, self.roots, BlockLayout::new(self.n), 0).unwrap();
        let sigma = self.model.param("sigma").unwrap();
        let phase = Simulation::with_initial(
            self.model,
            base,
            Some(policy(self.max_level)),
            move |x, out| out[0] = initial(x),
        )
        .unwrap();
        let mut options = CoupledSettings::new(flow_boundaries(&self.domain, self.wall));
        options.regrid_every = regrid_every;
        options.forcing = self.forcing;
        options.surface_tension = Some(sigma);
        CoupledSimulation::new(phase, options).unwrap()
    }
}

fn drop_at(centre: [f64; 2], radius: f64, ell: f64) -> impl Fn([f64; 2]) -> f64 {
    move |x| {
        let r = ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2)).sqrt();
        profile(radius - r, ell)
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// `Σ V c` over the composite grid.
fn total(sim: &CoupledSimulation<BinaryFluid>) -> f64 {
    let c = sim.cell_field(0);
    (0..c.len()).map(|k| sim.grid().cell_volume(k) * c[k]).sum()
}

/// `Σ V c` equals `m0` to 1e-12 relative.
fn assert_conserved(sim: &CoupledSimulation<BinaryFluid>, m0: f64) {
    let m = total(sim);
    assert!(
        (m - m0).abs() <= 1e-12 * m0,
        "Σ V c drifted by {:e} relative at t = {}",
        (m - m0) / m0,
        sim.time()
    );
}

fn finest_depth_cells(sim: &CoupledSimulation<BinaryFluid>) -> usize {
    let g = sim.grid();
    g.cells()
        .iter()
        .filter(|c| c.depth == g.max_depth())
        .count()
}

#[test]
fn planar_interface_at_rest_stays_at_rest_in_both_forms() {
    // Periodic along x, the interface y = 1/2 in a refined band: the force depends on
    // y alone, a discrete gradient that the balanced pressure absorbs exactly, across
    // the coarse–fine faces (normal to y) too.
    let ell = 1.0 / 64.0;
    for forcing in [ForcingForm::PhiGradMu, ForcingForm::MuGradPhi] {
        let d = domain(Geometry::Cartesian, true);
        let mut sim = Setup {
            domain: d,
            wall: FlowBoundary::NoSlip,
            roots: [8, 8],
            n: 4,
            max_level: 1,
            model: binary_fluid(SIGMA, ell, 1e-4, 0.1),
            forcing,
        }
        .build(move |x| profile(x[1] - 0.5, ell), 0);
        assert!(
            finest_depth_cells(&sim) < sim.grid().cell_count(),
            "the forest is adapted"
        );
        let force = max_abs(&sim.body_force().unwrap());
        assert!(force > 1.0, "a capillary force to balance ({force})");
        let tol = sim.settings().pressure_tolerance;
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let r = sim.step().unwrap();
            // The velocity an unbalanced force would give in one step is Δt F/ρ.
            worst = worst.max(max_abs(sim.velocity()) / (r.dt * force));
        }
        assert!(
            worst <= 10.0 * tol,
            "{forcing:?}: max|u| / (Δt max|F|/ρ) = {worst:e} above 10 × the solver \
             tolerance {tol:e}"
        );
    }
}

#[test]
fn drop_spurious_velocity_in_both_forms_is_small_and_decays() {
    // The initial tanh profile is not the discrete equilibrium (μ varies across the
    // interface): spurious currents are driven by the non-gradient part of the
    // discrete force and die out as Cahn–Hilliard makes μ uniform. Measured: both
    // forms peak at capillary number 6.6e-4 and fall to 5.9e-5 after 120 steps (on a
    // uniform grid the forms differ by the discrete gradient G(cμ), see below).
    let (ell, radius, eta) = (1.0 / 32.0, 0.25, 0.1);
    for forcing in [ForcingForm::PhiGradMu, ForcingForm::MuGradPhi] {
        let mut sim = Setup {
            domain: domain(Geometry::Cartesian, false),
            wall: FlowBoundary::NoSlip,
            roots: [8, 8],
            n: 4,
            max_level: 0,
            model: binary_fluid(SIGMA, ell, 1e-4, eta),
            forcing,
        }
        .build(drop_at([0.5, 0.5], radius, ell), 0);
        let mut capillary_numbers = Vec::new();
        for _ in 0..120 {
            sim.step().unwrap();
            capillary_numbers.push(eta * max_abs(sim.velocity()) / SIGMA);
        }
        let peak = capillary_numbers.iter().cloned().fold(0.0, f64::max);
        let last = *capillary_numbers.last().unwrap();
        println!(
            "{forcing:?}: spurious capillary number peak {peak:.3e}, after 120 steps {last:.3e}"
        );
        assert!(peak < 1e-3, "{forcing:?}: peak {peak:e}");
        assert!(
            last < 0.5 * peak,
            "{forcing:?}: {last:e} has not decayed from {peak:e}"
        );
    }
}

#[test]
fn the_forms_agree_on_a_uniform_grid_up_to_the_pressure_lag() {
    // Between cells of one depth, μ_f (G c)_f + c_f (G μ)_f = (G cμ)_f exactly (face
    // means arithmetic): the forms differ by a discrete gradient. The incremental
    // pressure absorbs it up to its change over one step, G((cμ)ⁿ − (cμ)ⁿ⁻¹), which
    // the implicit viscous step sees before the projection: measured 9.0e-6 of
    // max|u| after 15 steps, the same with solver tolerances 1e-7 and 1e-10.
    let (ell, eta) = (1.0 / 32.0, 0.1);
    let velocities: Vec<Vec<f64>> = [ForcingForm::PhiGradMu, ForcingForm::MuGradPhi]
        .into_iter()
        .map(|forcing| {
            let mut sim = Setup {
                domain: domain(Geometry::Cartesian, false),
                wall: FlowBoundary::NoSlip,
                roots: [8, 8],
                n: 4,
                max_level: 0,
                model: binary_fluid(SIGMA, ell, 1e-5, eta),
                forcing,
            }
            .build(drop_at([0.5, 0.5], 0.3, ell), 0);
            for _ in 0..15 {
                sim.step().unwrap();
            }
            sim.velocity().to_vec()
        })
        .collect();
    let scale = max_abs(&velocities[1]);
    let distance = velocities[0]
        .iter()
        .zip(&velocities[1])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(eta * scale / SIGMA < 1e-3, "spurious capillary number");
    assert!(
        distance <= 1e-4 * scale,
        "forms differ by {distance:e}, max|u| {scale:e}"
    );
}

#[test]
fn total_concentration_is_conserved_with_flow_and_regridding() {
    let ell = 1.0 / 64.0;
    let d = domain(Geometry::Cartesian, true);
    let mut sim = Setup {
        domain: d,
        wall: FlowBoundary::NoSlip,
        roots: [8, 8],
        n: 4,
        max_level: 1,
        model: binary_fluid(SIGMA, ell, 1e-6, 0.1),
        forcing: ForcingForm::MuGradPhi,
    }
    .build(drop_at([0.4, 0.45], 0.2, ell), 2);
    // A shear with a vortex, made divergence-free by the projection.
    let faces = sim.grid().faces().to_vec();
    for (u, f) in sim.velocity_mut().iter_mut().zip(&faces) {
        let [x, y] = f.centre;
        *u = match f.axis {
            0 => (PI * y).sin() + 0.5 * (2.0 * PI * x).cos() * y,
            _ => 0.3 * (2.0 * PI * x).sin() * y * (1.0 - y),
        };
    }
    sim.project_velocity().unwrap();
    let u0 = max_abs(sim.velocity());
    assert!(u0 > 1.0);
    let m0 = total(&sim);
    let mut regrids = 0;
    for _ in 0..80 {
        let r = sim.step().unwrap();
        if r.regridded {
            regrids += 1;
            // Divergence-free on the new grid, relative to the flux scale Σ V |u|/h.
            let h = sim.grid().cell_size(sim.grid().max_depth())[0];
            let scale = max_abs(sim.velocity()) / h
                * (0..sim.grid().cell_count())
                    .map(|k| sim.grid().cell_volume(k).powi(2))
                    .sum::<f64>()
                    .sqrt();
            let div = sim.divergence_norm();
            assert!(
                div <= 1e-9 * scale,
                "divergence {div:e} after a regrid (scale {scale:e})"
            );
        }
        assert_conserved(&sim, m0);
    }
    assert!(regrids > 0, "the drop moved across the mesh");
    assert!(max_abs(sim.velocity()) > 0.1 * u0, "the flow was carried");
}

#[test]
fn passive_drop_translated_across_regrids_keeps_the_uniform_velocity() {
    // σ → 0: no force, c a passive scalar; a uniform u = (1, 0) between free-slip walls
    // is an exact steady flow, which the velocity transfer (interpolation, area means)
    // and the projection after each regrid must keep exactly.
    let ell = 1.0 / 64.0;
    let d = domain(Geometry::Cartesian, true);
    let mut sim = Setup {
        domain: d,
        wall: FlowBoundary::FreeSlip,
        roots: [8, 8],
        n: 4,
        max_level: 1,
        model: binary_fluid(1e-12, ell, 1e-12, 0.1),
        forcing: ForcingForm::MuGradPhi,
    }
    .build(drop_at([0.3, 0.5], 0.15, ell), 2);
    let faces = sim.grid().faces().to_vec();
    for (u, f) in sim.velocity_mut().iter_mut().zip(&faces) {
        *u = if f.axis == 0 { 1.0 } else { 0.0 };
    }
    let m0 = total(&sim);
    let first = sim.phase().forest().clone();
    let mut regrids = 0;
    for _ in 0..40 {
        let r = sim.step().unwrap();
        regrids += usize::from(r.regridded);
        for (u, f) in sim.velocity().iter().zip(sim.grid().faces()) {
            let want = if f.axis == 0 { 1.0 } else { 0.0 };
            assert!(
                (u - want).abs() <= 1e-9,
                "u_{} = {u} at {:?}",
                f.axis,
                f.centre
            );
        }
    }
    assert!(
        regrids > 0 && *sim.phase().forest() != first,
        "the mesh followed the drop"
    );
    let m = total(&sim);
    assert!((m - m0).abs() <= 1e-12 * m0);
}

/// Volume means of the mechanical pressure inside `r < R/2` and outside `r > 3R/2`.
fn pressure_jump(sim: &mut CoupledSimulation<BinaryFluid>, centre: [f64; 2], radius: f64) -> f64 {
    let p = sim.mechanical_pressure();
    let (mut inside, mut v_in, mut outside, mut v_out) = (0.0, 0.0, 0.0, 0.0);
    for (k, pk) in p.iter().enumerate() {
        let x = sim.grid().cell_centre(k);
        let v = sim.grid().cell_volume(k);
        let r = ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2)).sqrt();
        if r < 0.5 * radius {
            inside += v * pk;
            v_in += v;
        } else if r > 1.5 * radius {
            outside += v * pk;
            v_out += v;
        }
    }
    inside / v_in - outside / v_out
}

#[test]
fn laplace_pressure_jump_of_a_drop_in_2d_and_axisymmetric() {
    // ℓ = R/8 resolved by two cells (h = ℓ/2): measured at t = 0 in 2D, +0.65 %
    // (−4.1 % with h = ℓ; +1.6 % with h = ℓ/4, the O((ℓ/R)²) of the diffuse drop).
    let (ell, radius) = (1.0 / 32.0, 0.25);
    for (geometry, centre, law) in [
        (Geometry::Cartesian, [0.5, 0.5], SIGMA / radius),
        (Geometry::Axisymmetric, [0.0, 0.5], 2.0 * SIGMA / radius),
    ] {
        for forcing in [ForcingForm::MuGradPhi, ForcingForm::PhiGradMu] {
            let mut sim = Setup {
                domain: domain(geometry, false),
                wall: FlowBoundary::NoSlip,
                roots: [8, 8],
                n: 4,
                max_level: 1,
                model: binary_fluid(SIGMA, ell, 1e-4, 0.1),
                forcing,
            }
            .build(drop_at(centre, radius, ell), 0);
            assert!(finest_depth_cells(&sim) < sim.grid().cell_count());
            for _ in 0..10 {
                sim.step().unwrap();
            }
            let jump = pressure_jump(&mut sim, centre, radius);
            println!("{geometry:?} {forcing:?}: jump {jump:.5} against {law:.5}");
            assert!(
                (jump - law).abs() <= 0.02 * law,
                "{geometry:?} {forcing:?}: pressure jump {jump} against {law}"
            );
        }
    }
}

/// `c = a + b cos(πx) cos(πy)` (zero normal derivative on every side of the unit
/// square, and even about the axis), its gradient and Laplacian in `geometry`.
fn smooth_field(geometry: Geometry, x: [f64; 2]) -> (f64, [f64; 2], f64) {
    let (a, b) = (0.45, 0.3);
    let (cx, sx, cy, sy) = (
        (PI * x[0]).cos(),
        (PI * x[0]).sin(),
        (PI * x[1]).cos(),
        (PI * x[1]).sin(),
    );
    let c = a + b * cx * cy;
    let grad = [-b * PI * sx * cy, -b * PI * cx * sy];
    let mut laplacian = -2.0 * PI * PI * b * cx * cy;
    if geometry == Geometry::Axisymmetric {
        // + (1/r) ∂c/∂r.
        laplacian += grad[0] / x[0];
    }
    (c, grad, laplacian)
}

/// Set every cell to the mean of `f` over it in the metric's volume (3 × 3 Gauss
/// points, weight `r` in the axisymmetric metric): the finite-volume operators act
/// on cell means, and the centroid value differs from the mean of an `r`-weighted
/// cell on the axis by `O(h²)` in `c`, an `O(1)` share of the two-point flux there.
fn set_cell_averages(phase: &mut Simulation<2, BinaryFluid>, f: impl Fn([f64; 2]) -> f64) {
    let (nodes, weights) = (
        [-(0.6f64).sqrt(), 0.0, (0.6f64).sqrt()],
        [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0],
    );
    let forest = phase.forest().clone();
    let axisymmetric = forest.domain().geometry == Geometry::Axisymmetric;
    let interior = forest.layout().interior();
    for (id, block) in forest.ids().zip(phase.blocks_mut()) {
        let geom = forest.geometry(id);
        for c in interior.iter() {
            let (lo, hi) = (geom.cell_lo(c), geom.cell_hi(c));
            let (mut sum, mut volume) = (0.0, 0.0);
            for (xi, wi) in nodes.iter().zip(weights) {
                for (yj, wj) in nodes.iter().zip(weights) {
                    let x = [
                        0.5 * (lo[0] + hi[0]) + 0.5 * (hi[0] - lo[0]) * xi,
                        0.5 * (lo[1] + hi[1]) + 0.5 * (hi[1] - lo[1]) * yj,
                    ];
                    let w = wi * wj * if axisymmetric { x[0] } else { 1.0 };
                    sum += w * f(x);
                    volume += w;
                }
            }
            block.set(0, c, sum / volume);
        }
    }
}

#[test]
fn capillary_face_force_matches_the_hand_evaluation_at_second_order() {
    // μ = W(2c − 6c² + 4c³) − κ∇²c, ∇μ = [W(2 − 12c + 12c²)] ∇c − κ ∇∇²c; the
    // face force of the generated kernel against μ∇c and −c∇μ at the face centres.
    let (ell, sigma) = (0.1, 0.8);
    let (w, kappa) = (3.0 * sigma / ell, 6.0 * sigma * ell);
    for geometry in [Geometry::Cartesian, Geometry::Axisymmetric] {
        let mut errors = Vec::new();
        for level in [1u8, 2, 3] {
            let d = domain(geometry, false);
            let base = Forest::uniform(d, [2, 2], BlockLayout::new(8), level).unwrap();
            let mut phase = Simulation::with_initial(
                binary_fluid(sigma, ell, 1.0, 1.0),
                base,
                None,
                |_, out| out[0] = 0.0,
            )
            .unwrap();
            set_cell_averages(&mut phase, |x| smooth_field(geometry, x).0);
            let mut sim = CoupledSimulation::new(
                phase,
                CoupledSettings::new(flow_boundaries(&d, FlowBoundary::NoSlip)),
            )
            .unwrap();
            let faces = sim.grid().faces().to_vec();
            let mut worst = [0.0f64; 2];
            let mut scale = [0.0f64; 2];
            for (k, form) in [ForcingForm::MuGradPhi, ForcingForm::PhiGradMu]
                .into_iter()
                .enumerate()
            {
                let force = sim.capillary_force(form);
                for (f, got) in faces.iter().zip(&force) {
                    let x = f.centre;
                    // Faces within two coarse cells of a wall are left out: there the
                    // runtime's potential is first order in the wall cell of the
                    // axisymmetric metric (measured: its error at r = 1 − h/2 falls
                    // only from 1.0e-2 to 3.6e-3 from 32 to 64 cells), so its
                    // difference across the last face does not converge; the force
                    // assembly is what this test checks.
                    let margin = 2.0 / 32.0;
                    if x.iter().any(|&xi| xi < margin || xi > 1.0 - margin) {
                        continue;
                    }
                    let (c, grad, lap) = smooth_field(geometry, x);
                    let mu = w * (2.0 * c - 6.0 * c * c + 4.0 * c.powi(3)) - kappa * lap;
                    // ∇(∇²c) by central differences of the exact Laplacian (step 1e-5).
                    let e = 1e-5;
                    let mut xp = x;
                    let mut xm = x;
                    xp[f.axis] += e;
                    xm[f.axis] -= e;
                    let dlap =
                        (smooth_field(geometry, xp).2 - smooth_field(geometry, xm).2) / (2.0 * e);
                    let dmu = w * (2.0 - 12.0 * c + 12.0 * c * c) * grad[f.axis] - kappa * dlap;
                    let want = match form {
                        ForcingForm::MuGradPhi => mu * grad[f.axis],
                        ForcingForm::PhiGradMu => -c * dmu,
                    };
                    worst[k] = worst[k].max((got - want).abs());
                    scale[k] = scale[k].max(want.abs());
                }
            }
            errors.push([worst[0] / scale[0], worst[1] / scale[1]]);
        }
        println!("{geometry:?}: relative max errors {errors:?}");
        for form in 0..2 {
            // The face force is a product of centred two-point differences and face
            // averages of smooth fields: O(h²). Measured from 32 to 64 to 128 cells:
            // orders 1.97–1.99 in both forms and geometries, the finest errors 1.8e-4
            // to 3.0e-4 of the largest force.
            let fine = errors[2][form];
            assert!(fine < 5e-4, "{geometry:?} form {form}: error {fine}");
            for w in errors.windows(2) {
                let order = (w[0][form] / w[1][form]).log2();
                assert!(
                    (order - 2.0).abs() <= 0.1,
                    "{geometry:?} form {form}: order {order} ({errors:?})"
                );
            }
        }
    }
}

fn run_in_pool(threads: usize) -> (Vec<u64>, Vec<u64>, Vec<u64>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let ell = 1.0 / 64.0;
        let mut sim = Setup {
            domain: domain(Geometry::Axisymmetric, false),
            wall: FlowBoundary::NoSlip,
            roots: [8, 8],
            n: 4,
            max_level: 1,
            model: binary_fluid(SIGMA, ell, 1e-4, 0.1),
            forcing: ForcingForm::MuGradPhi,
        }
        .build(drop_at([0.0, 0.45], 0.2, ell), 2);
        let faces = sim.grid().faces().to_vec();
        for (u, f) in sim.velocity_mut().iter_mut().zip(&faces) {
            *u = if f.axis == 1 {
                1.0 - f.centre[0].powi(2)
            } else {
                0.0
            };
        }
        sim.project_velocity().unwrap();
        for _ in 0..6 {
            sim.step().unwrap();
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (
            bits(sim.velocity()),
            bits(sim.pressure()),
            bits(&sim.cell_field(0)),
        )
    })
}

#[test]
fn coupled_steps_are_byte_identical_with_one_and_two_threads() {
    assert_eq!(run_in_pool(1), run_in_pool(2));
}

#[test]
fn a_non_finite_field_stops_the_run_naming_the_field_cell_and_time() {
    let ell = 1.0 / 32.0;
    let mut sim = Setup {
        domain: domain(Geometry::Cartesian, false),
        wall: FlowBoundary::NoSlip,
        roots: [2, 2],
        n: 8,
        max_level: 0,
        model: binary_fluid(SIGMA, ell, 1e-4, 0.1),
        forcing: ForcingForm::MuGradPhi,
    }
    .build(drop_at([0.5, 0.5], 0.25, ell), 0);
    sim.step().unwrap();
    let (block, cell) = (1, IVec([3, 4]));
    let forest = sim.phase().forest();
    let h = forest.cell_size(0)[0];
    // The poisoned cell's centre from the forest's geometry, not from the error;
    // by hand: leaf 1 is the root block at x ∈ [½, 1), y ∈ [0, ½) (Morton order), so
    // the cell is the root level's (11, 4).
    let centre = forest.geometry(BlockId(block)).cell_centre(cell);
    assert_eq!(centre, [11.5 * h, 4.5 * h]);
    let t_before = sim.time();
    sim.phase_mut().blocks_mut()[block].set(0, cell, f64::NAN);
    let e = sim.step().unwrap_err();
    let text = e.to_string();
    assert!(text.contains("`c`"), "{text}");
    // The advection step meets the NaN first: the first non-finite rate in (leaf,
    // cell) order is the poisoned cell's or a face neighbour's (its upwind flux
    // reads the poisoned value), in the first stage, at the step's start.
    let CoupledError::Advection { field, error } = &e else {
        panic!("not the advection's non-finite rate: {e:?}");
    };
    assert_eq!(field, "c");
    assert_eq!(error.block, block, "{error:?}");
    let offset: i64 = (0..2).map(|a| (error.cell[a] - cell.0[a]).abs()).sum();
    assert!(offset <= 1, "cell {:?} vs poisoned {cell:?}", error.cell);
    let distance: f64 = (0..2).map(|a| (error.centre[a] - centre[a]).abs()).sum();
    assert!(
        (distance - offset as f64 * h).abs() < 1e-12,
        "centre {:?} vs poisoned {centre:?}",
        error.centre
    );
    assert_eq!(error.time, t_before, "{error:?}");
    // The message names them.
    for part in [
        format!("{:?}", error.cell),
        format!("leaf {block}"),
        format!("t = {t_before}"),
    ] {
        assert!(text.contains(&part), "{part} not in: {text}");
    }
}

#[test]
fn a_model_without_flow_is_rejected() {
    let d = domain(Geometry::Cartesian, false);
    let base = Forest::uniform(d, [2, 2], BlockLayout::new(8), 0).unwrap();
    let phase =
        Simulation::with_initial(CahnHilliard::default(), base, None, |_, out| out[0] = 0.5)
            .unwrap();
    let e = CoupledSimulation::new(
        phase,
        CoupledSettings::new(flow_boundaries(&d, FlowBoundary::NoSlip)),
    )
    .err()
    .expect("an error");
    assert!(matches!(e, CoupledError::BadInput(_)), "{e:?}");
    assert!(e.to_string().contains("density"), "{e}");
}

#[test]
fn density_and_viscosity_are_the_clipped_linear_laws_at_cells() {
    let ell = 1.0 / 32.0;
    let mut model = binary_fluid(SIGMA, ell, 1e-4, 0.1);
    model.set_param("rho_1", 3.0).unwrap();
    model.set_param("eta_1", 0.5).unwrap();
    let mut sim = Setup {
        domain: domain(Geometry::Axisymmetric, false),
        wall: FlowBoundary::NoSlip,
        roots: [2, 2],
        n: 8,
        max_level: 0,
        model,
        forcing: ForcingForm::MuGradPhi,
    }
    .build(drop_at([0.0, 0.5], 0.25, ell), 0);
    for _ in 0..3 {
        sim.step().unwrap();
    }
    let (c, rho, mu) = (sim.cell_field(0), sim.density(), sim.viscosity());
    assert!(c.iter().any(|&c| c > 0.99) && c.iter().any(|&c| c < 0.01));
    for k in 0..c.len() {
        let clipped = c[k].clamp(0.0, 1.0);
        assert!((rho[k] - (1.0 + 2.0 * clipped)).abs() <= 1e-14 * rho[k]);
        assert!((mu[k] - (0.1 + 0.4 * clipped)).abs() <= 1e-14 * mu[k]);
    }
}

/// A drop whose Cahn–Hilliard step (mobility `mobility`) binds far below the
/// capillary step, on an adapted forest, forward Euler (with `u ≡ 0` an advection
/// step is then the identity bit for bit: `c + Δt·0 = c`).
fn substep_phase(mobility: f64) -> Simulation<2, BinaryFluid> {
    let ell = 1.0 / 64.0;
    let d = domain(Geometry::Cartesian, false);
    let base = Forest::uniform(d, [8, 8], BlockLayout::new(4), 0).unwrap();
    let init = drop_at([0.5, 0.5], 0.25, ell);
    let mut phase = Simulation::with_initial(
        binary_fluid(SIGMA, ell, mobility, 0.1),
        base,
        Some(policy(1)),
        move |x, out| out[0] = init(x),
    )
    .unwrap();
    phase.options.integrator = Integrator::ForwardEuler;
    phase
}

/// [`substep_phase`] coupled at rest, no-slip walls, model sub-steps of at most `max`.
fn substep_drop(mobility: f64, max: Option<u32>) -> CoupledSimulation<BinaryFluid> {
    let phase = substep_phase(mobility);
    let d = *phase.forest().domain();
    let mut options = CoupledSettings::new(flow_boundaries(&d, FlowBoundary::NoSlip));
    options.surface_tension = Some(SIGMA);
    options.model_substeps = max;
    CoupledSimulation::new(phase, options).unwrap()
}

/// Component 0 of every interior cell, leaf by leaf.
fn interior_values(phase: &Simulation<2, BinaryFluid>) -> Vec<f64> {
    let interior = phase.forest().layout().interior();
    phase
        .blocks()
        .iter()
        .flat_map(|b| interior.iter().map(move |i| b.get(0, i)))
        .collect()
}

#[test]
fn model_substeps_at_rest_equal_phase_only_steps_bit_for_bit() {
    // At `u ≡ 0` (the state at construction) step 1 is the identity and step 3 does
    // not touch `c`: the coupled step is the model's `n` sub-steps of `Δt/n`, which a
    // phase simulation alone, from the same state, takes as `n` steps of `Δt/n`.
    let mobility = 1e-3;
    let mut sim = substep_drop(mobility, Some(1000));
    assert!(
        finest_depth_cells(&sim) < sim.grid().cell_count(),
        "the forest is adapted"
    );
    let start = interior_values(sim.phase());
    let flow_only = sim.stable_step().unwrap();
    assert_eq!(flow_only.binding, Limit::Capillary);
    assert_eq!(flow_only.limit(Limit::PhaseField), None);
    let r = sim.step().unwrap();
    assert_eq!(r.dt, flow_only.dt);
    let n = r.model_substeps;
    assert!(
        n > 1,
        "the model's step {:e} binds below Δt = {:e}",
        r.model_dt,
        r.dt
    );
    assert_eq!(f64::from(n), (r.dt / r.model_dt).ceil());
    assert!(r.dt / f64::from(n) <= r.model_dt);
    let mut alone = substep_phase(mobility);
    assert_eq!(interior_values(&alone), start);
    alone.options.dt_fixed = Some(r.dt / f64::from(n));
    for _ in 0..n {
        alone.advance(f64::INFINITY).unwrap();
    }
    let (coupled, phase_only) = (interior_values(sim.phase()), interior_values(&alone));
    assert_eq!(coupled.len(), phase_only.len());
    for (k, (a, b)) in coupled.iter().zip(&phase_only).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "cell {k}: {a} vs {b}");
    }
    let moved = coupled
        .iter()
        .zip(&start)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(moved > 1e-6, "the model moved c by {moved:e}");
    // One phase step per coupled step, ending at Δt.
    assert_eq!(sim.phase().step_count(), 1);
    assert_eq!(sim.time(), r.dt);
    // Without sub-steps the model's step binds the coupled one instead.
    let mut bound = substep_drop(mobility, None);
    let r1 = bound.step().unwrap();
    assert_eq!(r1.binding, Limit::PhaseField);
    assert_eq!(r1.model_substeps, 1);
    assert_eq!(r1.dt, r.model_dt);
}

#[test]
fn model_substeps_conserve_total_concentration_and_respect_the_maximum() {
    let mobility = 1e-3;
    let mut sim = substep_drop(mobility, Some(1000));
    sim.phase_mut().options.integrator = Integrator::SspRk3;
    let m0 = total(&sim);
    let mut substeps = 0;
    for _ in 0..10 {
        let r = sim.step().unwrap();
        substeps += r.model_substeps;
        assert_conserved(&sim, m0);
    }
    assert!(substeps > 10, "{substeps} sub-steps in 10 steps");
    // A maximum below ⌈Δt/Δt_model⌉ stops the step before it changes anything.
    let mut capped = substep_drop(mobility, Some(1));
    let before = capped.cell_field(0);
    let e = capped.step().unwrap_err();
    assert!(
        matches!(e, CoupledError::Substeps { max: 1, needed, .. } if needed > 1.0),
        "{e:?}"
    );
    assert_eq!(capped.cell_field(0), before);
    assert_eq!(capped.time(), 0.0);
}

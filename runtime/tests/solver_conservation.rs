//! Conservation: the total `∫ c dV` of a conserved field drifts by at most 1e-12
//! relative over 1000 steps with regridding every 3 steps (refluxing at coarse–fine
//! faces and conservative transfer), Cartesian periodic and axisymmetric.

mod solver_models;

use onsager_runtime::mesh::{Forest, Geometry};
use onsager_runtime::solver::{Integrator, RegridPolicy, Simulation, StepOptions};
use onsager_runtime::Model;
use solver_models::{base_forest, unit_square, CahnHilliard, Diffusion};

fn run_drift<M: Model<2>>(model: M, base: Forest<2>, initial: impl Fn([f64; 2], &mut [f64])) {
    let policy = RegridPolicy {
        max_level: 2,
        band: [0.01, 0.99],
        gradient_threshold: Some(0.02),
        buffer: 1,
    };
    let mut sim = Simulation::with_initial(model, base, Some(policy), initial).unwrap();
    sim.options = StepOptions {
        integrator: Integrator::SspRk2,
        cfl: 0.9,
        regrid_every: 3,
        ..StepOptions::default()
    };
    let m0 = sim.totals().species[0].1;
    let mut changes = 0;
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        let before = sim.forest().leaves().to_vec();
        sim.advance(f64::INFINITY).unwrap();
        if sim.forest().leaves() != before.as_slice() {
            changes += 1;
        }
        let m = sim.totals().species[0].1;
        worst = worst.max(((m - m0) / m0).abs());
    }
    eprintln!(
        "{}: {changes} mesh changes, cells per level {:?}, worst relative drift {worst:e}",
        sim.model.info().name,
        sim.cells_per_level()
    );
    assert!(
        changes >= 3,
        "the test must exercise regridding ({changes} changes)"
    );
    assert!(worst <= 1e-12, "relative mass drift {worst:e}");
}

#[test]
fn diffusion_axisymmetric_mass_is_conserved_across_regrids() {
    let domain = base_forest(unit_square(Geometry::Axisymmetric, false), [8, 8], 4);
    run_drift(Diffusion { d: 1.0 }, domain, |x, out| {
        let r = (x[0] * x[0] + (x[1] - 0.5).powi(2)).sqrt();
        out[0] = 1.0 + 0.5 * (1.0 - ((r - 0.25) / 0.03).tanh());
    });
}

#[test]
fn cahn_hilliard_periodic_mass_is_conserved_across_regrids() {
    let domain = base_forest(unit_square(Geometry::Cartesian, true), [8, 8], 4);
    // A profile about three times wider than the equilibrium interface: uphill diffusion
    // sharpens it, so the steep region (and the refined one with it) changes over the
    // run.
    run_drift(
        CahnHilliard {
            w: 1.0,
            kappa: 1e-4,
            l: 1.0,
        },
        domain,
        |x, out| {
            let r = ((x[0] - 0.4).powi(2) + (x[1] - 0.55).powi(2)).sqrt();
            out[0] = 0.5 * (1.0 - ((r - 0.22) / 0.04).tanh());
        },
    );
}

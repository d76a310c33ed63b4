//! Free energy is non-increasing for Allen–Cahn and Cahn–Hilliard without flow, from
//! seeded random initial data, on uniform Cartesian (periodic) and axisymmetric
//! block forests: the discrete energy is the one whose variation the potentials are, so each
//! explicit step within the stable Δt is a discrete gradient-flow step.

mod solver_models;

use onsager_runtime::mesh::{BlockData, Geometry};
use onsager_runtime::solver::{Integrator, Simulation, StepOptions};
use onsager_runtime::Model;
use rand::{Rng, SeedableRng};
use solver_models::{base_forest, unit_square, AllenCahn, CahnHilliard};

fn check<M: Model<2>>(
    model: M,
    geometry: Geometry,
    integrator: Integrator,
    steps: usize,
    seed: u64,
) {
    let forest = base_forest(
        unit_square(geometry, geometry == Geometry::Cartesian),
        [24, 24],
        8,
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let state: Vec<BlockData<2>> = forest
        .ids()
        .map(|_| {
            let mut b = BlockData::zeros(forest.layout(), 1);
            for c in forest.layout().interior().iter() {
                b.set(0, c, 0.5 + rng.gen_range(-0.3..0.3));
            }
            b
        })
        .collect();
    let mut sim = Simulation::new(model, forest, state).unwrap();
    sim.options = StepOptions {
        integrator,
        cfl: 0.9,
        ..StepOptions::default()
    };
    let mut e = sim.totals().free_energy;
    let e0 = e;
    for s in 0..steps {
        sim.advance(f64::INFINITY).unwrap();
        let next = sim.totals().free_energy;
        assert!(
            next <= e + 1e-13 * e.abs(),
            "{} {geometry:?} {integrator:?}: energy rose at step {s}: {e:e} -> {next:e}",
            sim.model.info().name
        );
        e = next;
    }
    eprintln!(
        "{} {geometry:?} {integrator:?}: energy {e0:e} -> {e:e}",
        sim.model.info().name
    );
    assert!(
        e < 0.9 * e0,
        "the run must dissipate energy ({e0:e} -> {e:e})"
    );
}

const AC: AllenCahn = AllenCahn {
    w: 1.0,
    kappa: 1e-3,
    m: 1.0,
};
const CH: CahnHilliard = CahnHilliard {
    w: 1.0,
    kappa: 1e-3,
    l: 1.0,
};

#[test]
fn allen_cahn_energy_decreases() {
    for g in [Geometry::Cartesian, Geometry::Axisymmetric] {
        for (i, integ) in [Integrator::ForwardEuler, Integrator::SspRk3]
            .into_iter()
            .enumerate()
        {
            check(AC, g, integ, 200, 7 + i as u64);
        }
    }
}

#[test]
fn cahn_hilliard_energy_decreases() {
    for g in [Geometry::Cartesian, Geometry::Axisymmetric] {
        for (i, integ) in [Integrator::ForwardEuler, Integrator::SspRk2]
            .into_iter()
            .enumerate()
        {
            check(CH, g, integ, 300, 11 + i as u64);
        }
    }
}

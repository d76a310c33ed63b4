//! Non-finite values, and finite states outside the model's domain, stop the run with
//! an error naming the field (or the violated condition), the cell (level, index,
//! block, coordinates) and the time.

mod solver_models;

use onsager_runtime::mesh::{
    BlockData, BlockId, BlockLayout, Boundary, Domain, Forest, Geometry, IVec,
};
use onsager_runtime::solver::{Integrator, Simulation, SolverError, StepOptions};
use solver_models::{AllenCahn, IdealSolution};

/// A 2 × 1 box of 8 × 4 cells in blocks of 4.
fn forest() -> Forest<2> {
    let d = Domain {
        lo: [0.0, 0.0],
        hi: [2.0, 1.0],
        boundaries: [[Boundary::Wall; 2]; 2],
        geometry: Geometry::Cartesian,
    };
    Forest::uniform(d, [2, 1], BlockLayout::new(4), 0).unwrap()
}

fn filled(f: &Forest<2>, v: impl Fn([f64; 2]) -> f64) -> Vec<BlockData<2>> {
    f.ids()
        .map(|id| {
            let g = f.geometry(id);
            let mut b = BlockData::zeros(f.layout(), 1);
            for c in f.layout().interior().iter() {
                b.set(0, c, v(g.cell_centroid(c)));
            }
            b
        })
        .collect()
}

const MODEL: AllenCahn = AllenCahn {
    w: 1.0,
    kappa: 1e-2,
    m: 1.0,
};

#[test]
fn injected_nan_is_reported_with_field_cell_and_time() {
    let f = forest();
    let mut state = filled(&f, |_| 0.5);
    // Cell (1, 2) of the second block: global cell (5, 2).
    let bad = IVec([1, 2]);
    state[1].set(0, bad, f64::NAN);
    let centre = f.geometry(BlockId(1)).cell_centroid(bad);
    let mut sim = Simulation::new(MODEL, f, state).unwrap();
    sim.set_clock(2.5, 7, 0.1);
    match sim.check_finite() {
        Err(SolverError::NonFinite {
            field,
            level,
            cell,
            block,
            coord,
            time,
            step,
            ..
        }) => {
            assert_eq!(field, "phi");
            assert_eq!((level, &cell[..], block), (0, &[5i64, 2][..], 1));
            assert_eq!(coord, centre.to_vec());
            assert_eq!((time, step), (2.5, 7));
        }
        other => panic!("expected a non-finite error, got {other:?}"),
    }
    let msg = sim.check_finite().unwrap_err().to_string();
    for part in ["`phi`", "[5, 2]", "(block 1)", "time 2.5e0", "step 7"] {
        assert!(msg.contains(part), "message `{msg}` lacks `{part}`");
    }
}

#[test]
fn explicit_instability_stops_the_run() {
    let f = forest();
    let state = filled(&f, |x| 0.5 + 0.1 * (3.0 * x[0]).sin());
    let mut sim = Simulation::new(MODEL, f, state).unwrap();
    sim.options = StepOptions {
        integrator: Integrator::ForwardEuler,
        dt_fixed: Some(50.0),
        ..StepOptions::default()
    };
    let err = sim.run_until(1e6, 10_000).unwrap_err();
    let SolverError::NonFinite {
        field, time, step, ..
    } = &err
    else {
        panic!("expected a non-finite error, got {err:?}");
    };
    assert_eq!(field, "phi");
    assert_eq!(*time, 50.0 * *step as f64);
    // It stopped at the first bad step: the state was finite one step earlier.
    assert!(*step >= 1);
    eprintln!("{err}");
}

#[test]
fn finite_state_outside_the_domain_is_reported_with_cell_and_time() {
    let f = forest();
    let bad = IVec([2, 3]);
    let mut state = filled(&f, |_| 0.5);
    state[0].set(0, bad, -0.25);
    let centre = f.geometry(BlockId(0)).cell_centroid(bad);
    let mut sim = Simulation::new(IdealSolution { d: 1.0 }, f, state).unwrap();
    sim.set_clock(1.5, 3, 0.1);
    sim.check_finite().expect("the state is finite");
    match sim.check_domain() {
        Err(SolverError::OutsideDomain {
            error,
            level,
            cell,
            block,
            coord,
            time,
            step,
        }) => {
            assert_eq!(
                (error.requirement, error.argument, error.value),
                ("c > 0", "c", -0.25)
            );
            assert_eq!((level, &cell[..], block), (0, &[2i64, 3][..], 0));
            assert_eq!(coord, centre.to_vec());
            assert_eq!((time, step), (1.5, 3));
        }
        other => panic!("expected an outside-domain error, got {other:?}"),
    }
    let msg = sim.check_domain().unwrap_err().to_string();
    for part in [
        "ln(c) needs c > 0, got c = -0.25",
        "[2, 3]",
        "(block 0)",
        "step 3",
    ] {
        assert!(msg.contains(part), "message `{msg}` lacks `{part}`");
    }
}

#[test]
fn a_step_that_overshoots_below_zero_stops_the_run() {
    // A spike c = 1 among c = 0.01 with forward Euler at λ = DΔt/h² = 1/2: the spike
    // becomes 1 + λ(4·0.01 − 4) = −0.98, finite, so only the domain check sees it.
    let f = forest();
    let spike = IVec([2, 1]);
    let mut state = filled(&f, |_| 0.01);
    state[0].set(0, spike, 1.0);
    let h = 0.25;
    let mut sim = Simulation::new(IdealSolution { d: 1.0 }, f, state).unwrap();
    sim.options.integrator = Integrator::ForwardEuler;
    sim.options.dt_fixed = Some(0.5 * h * h);
    let err = sim.advance(f64::INFINITY).unwrap_err();
    let SolverError::OutsideDomain {
        error, cell, step, ..
    } = err
    else {
        panic!("expected an outside-domain error, got {err:?}");
    };
    assert_eq!((&cell[..], step), (&[2i64, 1][..], 1));
    let expected = 1.0 + 0.5 * (4.0 * 0.01 - 4.0);
    assert!(
        (error.value - expected).abs() <= 1e-12,
        "{} vs {expected}",
        error.value
    );
}

#[test]
fn states_inside_the_domain_pass_the_check() {
    let f = forest();
    let state = filled(&f, |x| 0.2 + 0.1 * x[0]);
    let mut sim = Simulation::new(IdealSolution { d: 1.0 }, f, state).unwrap();
    sim.options.dt_fixed = Some(1e-4);
    for _ in 0..5 {
        sim.advance(f64::INFINITY)
            .expect("a positive profile stays positive");
    }
    sim.check_domain().expect("inside the domain");
}

//! Non-finite values stop the run with an error naming the field, the cell (level,
//! index, block, coordinates) and the time.

mod solver_models;

use onsager_runtime::solver::{
    BoundaryKind, CellMesh, Domain, Geometry, Integrator, Simulation, SolverError, StepOptions,
};
use solver_models::AllenCahn;

fn domain() -> Domain<2> {
    Domain {
        lo: [0.0, 0.0],
        hi: [2.0, 1.0],
        base_cells: [8, 4],
        geometry: Geometry::Cartesian,
        boundary: [[BoundaryKind::Wall; 2]; 2],
    }
}

const MODEL: AllenCahn = AllenCahn {
    w: 1.0,
    kappa: 1e-2,
    m: 1.0,
};

#[test]
fn injected_nan_is_reported_with_field_cell_and_time() {
    let d = domain();
    let mesh = CellMesh::new(d, d.base_leaves()).unwrap();
    let bad = 13;
    let mut state = vec![0.5; mesh.len()];
    state[bad] = f64::NAN;
    let key = mesh.leaves[bad];
    let centre = mesh.centres[bad];
    let mut sim = Simulation::new(MODEL, mesh, state).unwrap();
    sim.set_clock(2.5, 7, 0.1);
    match sim.check_finite() {
        Err(SolverError::NonFinite {
            field,
            cell,
            coord,
            time,
            step,
            ..
        }) => {
            assert_eq!(field, "phi");
            assert_eq!((cell.level, &cell.index[..2]), (key.level, &key.index[..]));
            assert_eq!(coord, centre.to_vec());
            assert_eq!((time, step), (2.5, 7));
        }
        other => panic!("expected a non-finite error, got {other:?}"),
    }
    let msg = sim.check_finite().unwrap_err().to_string();
    for part in ["`phi`", &format!("{:?}", key.index), "time 2.5e0", "step 7"] {
        assert!(msg.contains(part), "message `{msg}` lacks `{part}`");
    }
}

#[test]
fn explicit_instability_stops_the_run() {
    let d = domain();
    let mesh = CellMesh::new(d, d.base_leaves()).unwrap();
    let state: Vec<f64> = mesh
        .centres
        .iter()
        .map(|x| 0.5 + 0.1 * (3.0 * x[0]).sin())
        .collect();
    let mut sim = Simulation::new(MODEL, mesh, state).unwrap();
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

//! Method of manufactured solutions: diffusion and Allen–Cahn on uniform and adapted
//! block forests, Cartesian and axisymmetric, with analytic source terms; the observed order
//! of the volume-weighted L2 error over three resolutions must be 2 ± 0.2 (the
//! machinery, `solver_models::mms`, is shared with the generated models' MMS in
//! `tests/tests/mms_generated.rs`).

mod solver_models;

use onsager_runtime::mesh::Geometry;
use solver_models::mms::{assert_second_order, mms_forest, run, Mode};
use solver_models::{AllenCahn, Diffusion};
use std::sync::Arc;

const T_END: f64 = 0.02;

fn diffusion_case(geometry: Geometry, adapted: bool) -> Vec<f64> {
    let d = 0.7;
    let u = Mode::cos(1.0, 0.5);
    [8, 16, 32]
        .into_iter()
        .map(|n| {
            let source = Arc::new(move |x: [f64; 2], t: f64, out: &mut [f64]| {
                out[0] = u.dt(x, t) - d * u.laplacian(geometry, x, t);
            });
            let exact =
                Arc::new(move |x: [f64; 2], t: f64, out: &mut [f64]| out[0] = u.value(x, t));
            run(
                Diffusion { d },
                mms_forest(geometry, n, adapted),
                T_END,
                exact,
                source,
            )[0]
        })
        .collect()
}

fn allen_cahn_case(geometry: Geometry, adapted: bool) -> Vec<f64> {
    let m = AllenCahn {
        w: 2.0,
        kappa: 0.5,
        m: 1.5,
    };
    let u = Mode::cos(0.5, 0.4);
    [8, 16, 32]
        .into_iter()
        .map(|n| {
            let mm = m.clone();
            let source = Arc::new(move |x: [f64; 2], t: f64, out: &mut [f64]| {
                let v = u.value(x, t);
                let fp = 2.0 * mm.w * v * (1.0 - v) * (1.0 - 2.0 * v);
                out[0] = u.dt(x, t) + mm.m * (fp - mm.kappa * u.laplacian(geometry, x, t));
            });
            let exact =
                Arc::new(move |x: [f64; 2], t: f64, out: &mut [f64]| out[0] = u.value(x, t));
            run(
                m.clone(),
                mms_forest(geometry, n, adapted),
                T_END,
                exact,
                source,
            )[0]
        })
        .collect()
}

#[test]
fn diffusion_cartesian_uniform() {
    assert_second_order(
        "diffusion cartesian uniform",
        &diffusion_case(Geometry::Cartesian, false),
    );
}

#[test]
fn diffusion_cartesian_adapted() {
    assert_second_order(
        "diffusion cartesian adapted",
        &diffusion_case(Geometry::Cartesian, true),
    );
}

#[test]
fn diffusion_axisymmetric_uniform() {
    assert_second_order(
        "diffusion axisymmetric uniform",
        &diffusion_case(Geometry::Axisymmetric, false),
    );
}

#[test]
fn diffusion_axisymmetric_adapted() {
    assert_second_order(
        "diffusion axisymmetric adapted",
        &diffusion_case(Geometry::Axisymmetric, true),
    );
}

#[test]
fn allen_cahn_cartesian_uniform() {
    assert_second_order(
        "allen-cahn cartesian uniform",
        &allen_cahn_case(Geometry::Cartesian, false),
    );
}

#[test]
fn allen_cahn_cartesian_adapted() {
    assert_second_order(
        "allen-cahn cartesian adapted",
        &allen_cahn_case(Geometry::Cartesian, true),
    );
}

#[test]
fn allen_cahn_axisymmetric_uniform() {
    assert_second_order(
        "allen-cahn axisymmetric uniform",
        &allen_cahn_case(Geometry::Axisymmetric, false),
    );
}

#[test]
fn allen_cahn_axisymmetric_adapted() {
    assert_second_order(
        "allen-cahn axisymmetric adapted",
        &allen_cahn_case(Geometry::Axisymmetric, true),
    );
}

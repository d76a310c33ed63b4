//! Method of manufactured solutions: diffusion and Allen–Cahn on uniform and adapted
//! block forests, Cartesian and axisymmetric, with analytic source terms; the observed order
//! of the volume-weighted L2 error over three resolutions must be 2 ± 0.2.

mod solver_models;

use onsager_runtime::mesh::Geometry;
use onsager_runtime::solver::{Integrator, Simulation, StepOptions};
use onsager_runtime::Model;
use solver_models::{
    base_forest, integrate, refine_where, sample, unit_square, AllenCahn, Diffusion,
};
use std::f64::consts::PI;
use std::sync::Arc;

const T_END: f64 = 0.02;

/// Cells per block side.
const BLOCK: usize = 4;

/// The manufactured field `a + b cos(πx) cos(πy) e^{−t}` (x = r in axisymmetric
/// geometry): zero normal derivative on every wall and on the axis.
#[derive(Clone, Copy)]
struct Manufactured {
    a: f64,
    b: f64,
    geometry: Geometry,
}

impl Manufactured {
    fn value(&self, x: [f64; 2], t: f64) -> f64 {
        self.a + self.b * (PI * x[0]).cos() * (PI * x[1]).cos() * (-t).exp()
    }
    fn dt(&self, x: [f64; 2], t: f64) -> f64 {
        -(self.value(x, t) - self.a)
    }
    /// The geometry's Laplacian: Cartesian `∂²_x + ∂²_y`; axisymmetric
    /// `(1/r) ∂_r(r ∂_r) + ∂²_z`.
    fn laplacian(&self, x: [f64; 2], t: f64) -> f64 {
        let g = self.b * (-t).exp();
        let (cx, sx, cy) = ((PI * x[0]).cos(), (PI * x[0]).sin(), (PI * x[1]).cos());
        let radial = match self.geometry {
            Geometry::Cartesian => 0.0,
            Geometry::Axisymmetric => -PI * sx / x[0],
        };
        g * cy * (-PI * PI * cx + radial) - g * PI * PI * cx * cy
    }
}

fn l2_error<M: Model<2>>(sim: &Simulation<2, M>, exact: impl Fn([f64; 2]) -> f64) -> f64 {
    let f = sim.forest();
    let e2 = integrate(f, |b, c, x| (sim.blocks()[b].get(0, c) - exact(x)).powi(2));
    let v = integrate(f, |_, _, _| 1.0);
    (e2 / v).sqrt()
}

type SourceFn = Arc<dyn Fn([f64; 2], f64, &mut [f64]) + Send + Sync>;

fn run<M: Model<2>>(
    model: M,
    geometry: Geometry,
    n: usize,
    adapted: bool,
    u: Manufactured,
    source: SourceFn,
) -> f64 {
    let mut forest = base_forest(unit_square(geometry, false), [n, n], BLOCK);
    if adapted {
        // The quadrant r < 1/2, z > 1/2 one level finer at every resolution: its
        // coarse–fine faces at r = 1/2 and z = 1/2 cross the steepest part of u.
        forest = refine_where(&forest, |x| x[0] < 0.5 && x[1] > 0.5);
        assert_eq!(forest.max_level(), 1);
        assert!(!forest.coarse_fine_faces().is_empty());
    }
    let state = sample(&forest, |x| u.value(x, 0.0));
    let mut sim = Simulation::new(model, forest, state).unwrap();
    sim.options = StepOptions {
        integrator: Integrator::SspRk3,
        cfl: 0.8,
        ..StepOptions::default()
    };
    sim.set_source(source);
    sim.run_until(T_END, u64::MAX).unwrap();
    assert_eq!(sim.time(), T_END);
    l2_error(&sim, |x| u.value(x, T_END))
}

fn assert_second_order(name: &str, errors: &[f64]) {
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("{name}: errors {errors:?}, observed orders {orders:?}");
    for p in &orders {
        assert!(
            (p - 2.0).abs() <= 0.2,
            "{name}: observed order {p} (errors {errors:?})"
        );
    }
}

fn diffusion_case(geometry: Geometry, adapted: bool) -> Vec<f64> {
    let d = 0.7;
    let u = Manufactured {
        a: 1.0,
        b: 0.5,
        geometry,
    };
    [8, 16, 32]
        .into_iter()
        .map(|n| {
            let source = Arc::new(move |x: [f64; 2], t: f64, out: &mut [f64]| {
                out[0] = u.dt(x, t) - d * u.laplacian(x, t);
            });
            run(Diffusion { d }, geometry, n, adapted, u, source)
        })
        .collect()
}

fn allen_cahn_case(geometry: Geometry, adapted: bool) -> Vec<f64> {
    let m = AllenCahn {
        w: 2.0,
        kappa: 0.5,
        m: 1.5,
    };
    let u = Manufactured {
        a: 0.5,
        b: 0.4,
        geometry,
    };
    [8, 16, 32]
        .into_iter()
        .map(|n| {
            let mm = m.clone();
            let source = Arc::new(move |x: [f64; 2], t: f64, out: &mut [f64]| {
                let v = u.value(x, t);
                let fp = 2.0 * mm.w * v * (1.0 - v) * (1.0 - 2.0 * v);
                out[0] = u.dt(x, t) + mm.m * (fp - mm.kappa * u.laplacian(x, t));
            });
            run(m.clone(), geometry, n, adapted, u, source)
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

//! Small hand-written models for the solver tests: linear diffusion, double-well
//! Allen–Cahn and Cahn–Hilliard, each a `Model<D>` for every `D`.
#![allow(dead_code)]

pub mod mms;

use onsager_runtime::model::{DomainError, FieldInfo, FieldKind, ModelInfo, ParamError};
use onsager_runtime::{ForcingForm, Model, ModelDescription, Point};

fn info(name: &'static str, fields: &'static [FieldInfo]) -> ModelInfo {
    ModelInfo {
        name,
        description: "test model",
        fields,
        dependent: &[],
        params: &[],
        has_flow: false,
        equations: &[],
        stats: &[],
        derive_seconds: 0.0,
    }
}

static DIFFUSION: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
static ALLEN_CAHN: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
static CAHN_HILLIARD: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();
static IDEAL_SOLUTION: std::sync::OnceLock<ModelInfo> = std::sync::OnceLock::new();

/// `f = c²/2`, `J = −D ∇μ`: `∂c/∂t = D ∇²c`.
#[derive(Clone, Debug)]
pub struct Diffusion {
    pub d: f64,
}

/// `f = W φ²(1−φ)² + κ/2 |∇φ|²`, `∂φ/∂t = −M μ`.
#[derive(Clone, Debug)]
pub struct AllenCahn {
    pub w: f64,
    pub kappa: f64,
    pub m: f64,
}

/// `f = W c²(1−c)² + κ/2 |∇c|²`, `∂c/∂t = ∇·(L ∇μ)`.
#[derive(Clone, Debug)]
pub struct CahnHilliard {
    pub w: f64,
    pub kappa: f64,
    pub l: f64,
}

/// `f = c ln c`, `J = −D c ∇μ = −D ∇c` written in its simplified form, which (like a
/// kernel simplified under the fact `c > 0`) stays finite for `c ≤ 0`, where `ln c` and
/// so the model are undefined; `check_domain` requires `c > 0`.
#[derive(Clone, Debug)]
pub struct IdealSolution {
    pub d: f64,
}

fn no_param(name: &str) -> Result<(), ParamError> {
    Err(ParamError::Unknown(name.to_string()))
}

/// The parameter methods of a model without parameters.
macro_rules! no_params {
    () => {
        fn param(&self, _name: &str) -> Option<f64> {
            None
        }
        fn set_param(&mut self, name: &str, _value: f64) -> Result<(), ParamError> {
            no_param(name)
        }
    };
}

macro_rules! common {
    () => {
        fn onsager_matrix(&self, _p: &Point<D>, out: &mut [f64]) {
            out.fill(0.0);
        }
        fn density(&self, _p: &Point<D>) -> f64 {
            0.0
        }
        fn viscosity(&self, _p: &Point<D>) -> f64 {
            0.0
        }
        fn capillary_forcing(&self, _p: &Point<D>, _form: ForcingForm) -> [f64; D] {
            [0.0; D]
        }
    };
}

fn grad2<const D: usize>(g: &[f64; D]) -> f64 {
    g.iter().map(|x| x * x).sum()
}

impl ModelDescription for Diffusion {
    no_params!();
    fn info(&self) -> &'static ModelInfo {
        DIFFUSION.get_or_init(|| {
            info(
                "diffusion",
                &[FieldInfo {
                    name: "c",
                    kind: FieldKind::Species,
                    has_gradient_energy: false,
                }],
            )
        })
    }
}

impl<const D: usize> Model<D> for Diffusion {
    common!();
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        0.5 * p.value[0] * p.value[0]
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        0.5 * p.value[0] * p.value[0]
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        out[0] = p.value[0];
    }
    fn gradient_flux(&self, _p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = [0.0; D];
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad_potential[0].map(|g| -self.d * g);
    }
}

impl ModelDescription for AllenCahn {
    no_params!();
    fn info(&self) -> &'static ModelInfo {
        ALLEN_CAHN.get_or_init(|| {
            info(
                "allen_cahn",
                &[FieldInfo {
                    name: "phi",
                    kind: FieldKind::Phase,
                    has_gradient_energy: true,
                }],
            )
        })
    }
}

impl<const D: usize> Model<D> for AllenCahn {
    common!();
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        let v = p.value[0];
        self.w * v * v * (1.0 - v) * (1.0 - v)
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        self.bulk_energy(p) + 0.5 * self.kappa * grad2(&p.grad[0])
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        let v = p.value[0];
        out[0] = 2.0 * self.w * v * (1.0 - v) * (1.0 - 2.0 * v);
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad[0].map(|g| self.kappa * g);
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = self.m;
    }
    fn conserved_flux(&self, _p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = [0.0; D];
    }
}

impl ModelDescription for IdealSolution {
    no_params!();
    fn info(&self) -> &'static ModelInfo {
        IDEAL_SOLUTION.get_or_init(|| {
            info(
                "ideal_solution",
                &[FieldInfo {
                    name: "c",
                    kind: FieldKind::Species,
                    has_gradient_energy: false,
                }],
            )
        })
    }
}

impl<const D: usize> Model<D> for IdealSolution {
    common!();
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        p.value[0] * p.value[0].ln()
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        self.bulk_energy(p)
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        out[0] = p.value[0].ln() + 1.0;
    }
    fn gradient_flux(&self, _p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = [0.0; D];
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad[0].map(|g| -self.d * g);
    }
    fn check_domain(&self, p: &Point<D>) -> Result<(), DomainError> {
        if p.value[0] > 0.0 {
            Ok(())
        } else {
            Err(DomainError {
                operation: "ln(c)",
                requirement: "c > 0",
                argument: "c",
                value: p.value[0],
            })
        }
    }
}

impl ModelDescription for CahnHilliard {
    no_params!();
    fn info(&self) -> &'static ModelInfo {
        CAHN_HILLIARD.get_or_init(|| {
            info(
                "cahn_hilliard",
                &[FieldInfo {
                    name: "c",
                    kind: FieldKind::Species,
                    has_gradient_energy: true,
                }],
            )
        })
    }
}

impl<const D: usize> Model<D> for CahnHilliard {
    common!();
    fn bulk_energy(&self, p: &Point<D>) -> f64 {
        let v = p.value[0];
        self.w * v * v * (1.0 - v) * (1.0 - v)
    }
    fn energy_density(&self, p: &Point<D>) -> f64 {
        self.bulk_energy(p) + 0.5 * self.kappa * grad2(&p.grad[0])
    }
    fn local_potential(&self, p: &Point<D>, out: &mut [f64]) {
        let v = p.value[0];
        out[0] = 2.0 * self.w * v * (1.0 - v) * (1.0 - 2.0 * v);
    }
    fn gradient_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad[0].map(|g| self.kappa * g);
    }
    fn allen_cahn_mobility(&self, _p: &Point<D>, out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn conserved_flux(&self, p: &Point<D>, out: &mut [[f64; D]]) {
        out[0] = p.grad_potential[0].map(|g| -self.l * g);
    }
}

use onsager_runtime::mesh::{BlockData, BlockLayout, Boundary, Domain, Forest, Geometry, Mark};

/// The unit square with walls, or in axisymmetric geometry the symmetry axis at
/// r = 0 and walls elsewhere; `periodic` makes every side periodic (Cartesian only).
pub fn unit_square(geometry: Geometry, periodic: bool) -> Domain<2> {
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

/// The level-0 forest of `base[a]` cells per axis in blocks of `block` cells.
pub fn base_forest(domain: Domain<2>, base: [usize; 2], block: usize) -> Forest<2> {
    Forest::uniform(
        domain,
        [base[0] / block, base[1] / block],
        BlockLayout::new(block),
        0,
    )
    .unwrap()
}

/// `forest` with every leaf for which `refine(block centre)` holds split once.
pub fn refine_where(forest: &Forest<2>, refine: impl Fn([f64; 2]) -> bool) -> Forest<2> {
    let marks: Vec<Mark> = forest
        .ids()
        .map(|id| {
            let g = forest.geometry(id);
            let n = forest.layout().n as i64;
            let (lo, hi) = (
                g.cell_lo(onsager_runtime::mesh::IVec([0, 0])),
                g.cell_hi(onsager_runtime::mesh::IVec([n - 1, n - 1])),
            );
            if refine([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])]) {
                Mark::Refine
            } else {
                Mark::Keep
            }
        })
        .collect();
    forest.adapt(&marks)
}

/// One block per leaf with `f(centroid)` in component 0 of every interior cell.
pub fn sample(forest: &Forest<2>, f: impl Fn([f64; 2]) -> f64) -> Vec<BlockData<2>> {
    forest
        .ids()
        .map(|id| {
            let g = forest.geometry(id);
            let mut b = BlockData::zeros(forest.layout(), 1);
            for c in forest.layout().interior().iter() {
                b.set(0, c, f(g.cell_centroid(c)));
            }
            b
        })
        .collect()
}

/// `Σ_b Σ_c V g(block, cell, centroid)` over the interiors.
pub fn integrate(
    forest: &Forest<2>,
    g: impl Fn(usize, onsager_runtime::mesh::IVec<2>, [f64; 2]) -> f64,
) -> f64 {
    let mut s = 0.0;
    for id in forest.ids() {
        let geom = forest.geometry(id);
        for c in forest.layout().interior().iter() {
            s += geom.cell_volume(c) * g(id.0, c, geom.cell_centroid(c));
        }
    }
    s
}

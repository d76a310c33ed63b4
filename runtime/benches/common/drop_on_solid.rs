//! The axisymmetric drop-on-solid flow problems of the forest multigrid bench and of
//! the distributed-solve example: the forest refined around the drop's interface and
//! the solid surface, density ratio 10, viscosity ratio 1e5.
#![allow(dead_code)]

use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::forest_pressure::CompositePressure;
use onsager_runtime::flow::forest_viscous::CompositeViscous;
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::multigrid::{MultigridOptions, Unknowns};
use onsager_runtime::flow::sparse::CsrMatrix;
use onsager_runtime::mesh::{BlockLayout, Boundary, Domain, Forest, Geometry, IVec, Mark};

const SOLID: f64 = 0.3;
const RADIUS: f64 = 0.4;

/// `(ρ, μ)` at a point: solid below `z = 0.3` (ρ 1, μ 1e5), drop of radius 0.4 on it
/// (ρ 1, μ 1), vapour (ρ 0.1, μ 0.1).
fn coefficients(x: [f64; 2]) -> (f64, f64) {
    let solid = x[1] < SOLID;
    let drop = x[0] * x[0] + (x[1] - SOLID).powi(2) < RADIUS * RADIUS;
    let rho = if solid || drop { 1.0 } else { 0.1 };
    let mu = if solid {
        1e5
    } else if drop {
        1.0
    } else {
        0.1
    };
    (rho, mu)
}

/// The forest of 2 × 2 roots of 16² cells refined `levels` times on every block
/// within one block diagonal of the drop's interface or the solid surface.
pub fn forest(levels: usize) -> Forest<2> {
    let domain = Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [
            [Boundary::SymmetryAxis, Boundary::Wall],
            [Boundary::Wall, Boundary::Wall],
        ],
        geometry: Geometry::Axisymmetric,
    };
    let mut f = Forest::uniform(domain, [2, 2], BlockLayout::new(16), 0).unwrap();
    for _ in 0..levels {
        let marks: Vec<Mark> = f
            .ids()
            .map(|id| {
                let g = f.geometry(id);
                let lo = g.cell_lo(IVec([0, 0]));
                let size = 16.0 * g.dx[0];
                let c = [lo[0] + 0.5 * size, lo[1] + 0.5 * size];
                let to_drop = ((c[0] * c[0] + (c[1] - SOLID).powi(2)).sqrt() - RADIUS).abs();
                let to_solid = (c[1] - SOLID).abs();
                if to_drop.min(to_solid) < size {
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

/// One linear system and what its hierarchy needs.
pub struct Problem {
    pub grid: CompositeGrid,
    pub matrix: CsrMatrix,
    pub rhs: Vec<f64>,
    pub unknowns: Unknowns,
    pub options: MultigridOptions,
}

/// The pressure and viscous (ρ/Δt mass, Δt = 1e-2) problems of `levels`, with a
/// smooth right-hand side.
pub fn problems(levels: usize) -> [Problem; 2] {
    let boundaries = [
        [FlowBoundary::SymmetryAxis, FlowBoundary::NoSlip],
        [FlowBoundary::NoSlip, FlowBoundary::FreeSlip],
    ];
    let grid = CompositeGrid::from_forest(&forest(levels), boundaries).unwrap();
    let (rho, mu): (Vec<f64>, Vec<f64>) = (0..grid.cell_count())
        .map(|k| coefficients(grid.cell_centre(k)))
        .unzip();
    let p = CompositePressure::new(&grid, &rho);
    let source: Vec<f64> = (0..grid.cell_count())
        .map(|k| {
            let x = grid.cell_centre(k);
            (3.0 * x[0]).sin() * (2.0 * x[1]).cos()
        })
        .collect();
    let pressure = Problem {
        grid: grid.clone(),
        rhs: p.rhs(&source),
        matrix: p.matrix,
        unknowns: Unknowns::Cells,
        options: MultigridOptions {
            constant_null_space: true,
            ..Default::default()
        },
    };
    let v = CompositeViscous::new(&grid, &mu, Some((&rho, 1e-2)));
    let force: Vec<f64> = grid
        .faces()
        .iter()
        .map(|f| (4.0 * f.centre[0]).cos() * (1.0 + f.centre[1]) * (f.axis as f64 + 0.5))
        .collect();
    let viscous = Problem {
        grid,
        rhs: v.rhs(&force),
        matrix: v.matrix,
        unknowns: Unknowns::FaceVelocity,
        options: MultigridOptions::default(),
    };
    [pressure, viscous]
}

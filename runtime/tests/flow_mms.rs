//! Manufactured solutions for the pressure and viscous operators: the discrete solution
//! of `∇·(ρ⁻¹∇p) = s` and of `(ρ/Δt)u − ∇·[μ(∇u+∇uᵀ)] = f`, with `s` and `f` derived
//! from chosen smooth `p`, `u`, `ρ`, `μ`, converges at second order in Cartesian and
//! axisymmetric metric. The sources use the analytic gradients of the fields; the
//! outer divergence of the stress is a fourth-order central difference with step
//! 1e-3 (error ~1e-10, far below the discretisation error). The same manufactured
//! solutions on the adapted composite grid (`flow::validation`'s strip, band and
//! patch layouts, coarse–fine faces normal and parallel to the walls, two levels with
//! corners): there the viscous operator is first order (its coarse–fine links are
//! exact for the Couette and Poiseuille profiles, not for a velocity varying along
//! the interface), and the pressure operator's two-point coarse–fine gradient is
//! first order in the flux where `p` varies along the interface; the orders per
//! layout are stated at the tests. A second-order coarse–fine treatment of either is
//! not implemented.

use onsager_runtime::flow::direct;
use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::forest_pressure::CompositePressure;
use onsager_runtime::flow::forest_viscous::CompositeViscous;
use onsager_runtime::flow::mac::{FlowBoundary, MacGrid};
use onsager_runtime::flow::poisson::PressureOperator;
use onsager_runtime::flow::validation::{layout_forest, Layout};
use onsager_runtime::flow::viscous::ViscousOperator;
use onsager_runtime::mesh::geometry::Geometry;
use onsager_runtime::mesh::{Boundary, Domain};
use std::f64::consts::PI;

use FlowBoundary::{FreeSlip, NoSlip, SymmetryAxis};

const SIZES: [usize; 3] = [16, 32, 64];

fn order(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

fn assert_second_order(name: &str, errors: &[f64]) {
    let orders = order(errors);
    println!("{name}: errors {errors:?}, observed orders {orders:.3?}");
    for o in orders {
        assert!((o - 2.0).abs() <= 0.2, "{name}: observed order {o}");
    }
}

/// Volume-weighted relative L2 error.
fn rel_l2(num: &[f64], exact: &[f64], weights: &[f64]) -> f64 {
    let e: f64 = num
        .iter()
        .zip(exact)
        .zip(weights)
        .map(|((a, b), w)| w * (a - b).powi(2))
        .sum();
    let n: f64 = exact.iter().zip(weights).map(|(b, w)| w * b * b).sum();
    (e / n).sqrt()
}

fn pressure_error(n: usize, geometry: Geometry) -> f64 {
    let bc = match geometry {
        Geometry::Cartesian => [[NoSlip, FreeSlip], [NoSlip, NoSlip]],
        Geometry::Axisymmetric => [[SymmetryAxis, NoSlip], [NoSlip, FreeSlip]],
    };
    let g = MacGrid::new([n, n], [0.0, 0.0], [1.0, 1.0], geometry, bc).unwrap();
    // p = cos πx cos πy satisfies n·∇p = 0 on every side; ρ varies by a factor 2.
    let p = |x: [f64; 2]| (PI * x[0]).cos() * (PI * x[1]).cos();
    let rho = |x: [f64; 2]| 1.0 + 0.5 * x[0] * x[0] + 0.5 * x[1];
    let source = |x: [f64; 2]| {
        let (r, z) = (x[0], x[1]);
        let pr = -PI * (PI * r).sin() * (PI * z).cos();
        let pz = -PI * (PI * r).cos() * (PI * z).sin();
        let lap_cart = -2.0 * PI * PI * p(x);
        let lap = match geometry {
            Geometry::Cartesian => lap_cart,
            Geometry::Axisymmetric => lap_cart + pr / r,
        };
        let beta = 1.0 / rho(x);
        let (rho_r, rho_z) = (r, 0.5);
        beta * lap - beta * beta * (rho_r * pr + rho_z * pz)
    };
    let centres: Vec<[f64; 2]> = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .map(|(i, j)| g.cell_centre(i, j))
        .collect();
    let rho_c: Vec<f64> = centres.iter().map(|&x| rho(x)).collect();
    let s: Vec<f64> = centres.iter().map(|&x| source(x)).collect();
    let op = PressureOperator::new(&g, &rho_c);
    let mut ph = direct::solve_constant_null_space(&op.matrix, &op.rhs(&s)).unwrap();
    op.fix_mean(&mut ph);
    let mut exact: Vec<f64> = centres.iter().map(|&x| p(x)).collect();
    op.fix_mean(&mut exact);
    rel_l2(&ph, &exact, &op.cell_volumes)
}

#[test]
fn pressure_operator_second_order() {
    for geometry in [Geometry::Cartesian, Geometry::Axisymmetric] {
        let errors: Vec<f64> = SIZES.iter().map(|&n| pressure_error(n, geometry)).collect();
        assert_second_order(&format!("pressure {geometry:?}"), &errors);
    }
}

type Field = fn([f64; 2]) -> [f64; 2];
type Grad = fn([f64; 2]) -> [[f64; 2]; 2];

/// A manufactured velocity: values and gradient `∂_b u_a = grad[a][b]`.
struct Manufactured {
    u: Field,
    grad: Grad,
    mu: fn([f64; 2]) -> f64,
    rho: fn([f64; 2]) -> f64,
    dt: f64,
}

impl Manufactured {
    /// `(ρ/Δt)u − ∇·σ`, `σ = μ(∇u + ∇uᵀ)`, with the axisymmetric hoop stress.
    fn force(&self, x: [f64; 2], geometry: Geometry) -> [f64; 2] {
        let sigma = |y: [f64; 2]| -> [[f64; 2]; 2] {
            let g = (self.grad)(y);
            let m = (self.mu)(y);
            [
                [2.0 * m * g[0][0], m * (g[0][1] + g[1][0])],
                [m * (g[0][1] + g[1][0]), 2.0 * m * g[1][1]],
            ]
        };
        let axisym = geometry == Geometry::Axisymmetric;
        // r-weighted flux r σ for the axisymmetric divergence (1/r)∂_r(r σ_r·).
        let weighted = |y: [f64; 2], a: usize, b: usize| {
            let s = sigma(y)[a][b];
            if axisym && b == 0 {
                y[0] * s
            } else {
                s
            }
        };
        let d = 1e-3;
        let deriv = |a: usize, b: usize| {
            let at = |k: f64| {
                let mut y = x;
                y[b] += k * d;
                weighted(y, a, b)
            };
            (8.0 * (at(1.0) - at(-1.0)) - (at(2.0) - at(-2.0))) / (12.0 * d)
        };
        let mut div = [0.0; 2];
        for (a, da) in div.iter_mut().enumerate() {
            let radial = deriv(a, 0);
            *da = if axisym { radial / x[0] } else { radial } + deriv(a, 1);
        }
        let u = (self.u)(x);
        if axisym {
            div[0] -= 2.0 * (self.mu)(x) * u[0] / (x[0] * x[0]);
        }
        let m = (self.rho)(x) / self.dt;
        [m * u[0] - div[0], m * u[1] - div[1]]
    }
}

fn viscous_error(n: usize, geometry: Geometry, case: &Manufactured) -> f64 {
    let bc = match geometry {
        Geometry::Cartesian => [[NoSlip, FreeSlip], [NoSlip, NoSlip]],
        Geometry::Axisymmetric => [[SymmetryAxis, NoSlip], [NoSlip, NoSlip]],
    };
    let g = MacGrid::new([n, n], [0.0, 0.0], [1.0, 1.0], geometry, bc).unwrap();
    let centres: Vec<[f64; 2]> = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .map(|(i, j)| g.cell_centre(i, j))
        .collect();
    let mu: Vec<f64> = centres.iter().map(|&x| (case.mu)(x)).collect();
    let rho: Vec<f64> = centres.iter().map(|&x| (case.rho)(x)).collect();
    let op = ViscousOperator::new(&g, &mu, Some((&rho, case.dt)));
    let faces = g.face_centres();
    let f: Vec<f64> = faces
        .iter()
        .map(|&(c, x)| case.force(x, geometry)[c])
        .collect();
    let uh = direct::solve_spd(&op.matrix, &op.rhs(&f)).unwrap();
    let exact: Vec<f64> = faces.iter().map(|&(c, x)| (case.u)(x)[c]).collect();
    rel_l2(&uh, &exact, &op.face_volumes)
}

#[test]
fn viscous_operator_second_order_cartesian() {
    // u_x = 0 on x = 0, 1 and y = 0, 1; u_y = 0 on x = 0, y = 0, 1 and ∂_x u_y = 0
    // on the free-slip side x = 1.
    let case = Manufactured {
        u: |x| {
            [
                (PI * x[0]).sin() * (PI * x[1]).sin(),
                (0.5 * PI * x[0]).sin() * (PI * x[1]).sin(),
            ]
        },
        grad: |x| {
            let (sx, cx, sy, cy) = (
                (PI * x[0]).sin(),
                (PI * x[0]).cos(),
                (PI * x[1]).sin(),
                (PI * x[1]).cos(),
            );
            let (sh, ch) = ((0.5 * PI * x[0]).sin(), (0.5 * PI * x[0]).cos());
            [
                [PI * cx * sy, PI * sx * cy],
                [0.5 * PI * ch * sy, PI * sh * cy],
            ]
        },
        mu: |x| 1.0 + 0.5 * (x[0] + 2.0 * x[1]).sin(),
        rho: |x| 1.0 + 0.2 * x[0],
        dt: 0.1,
    };
    let errors: Vec<f64> = SIZES
        .iter()
        .map(|&n| viscous_error(n, Geometry::Cartesian, &case))
        .collect();
    assert_second_order("viscous Cartesian", &errors);
}

#[test]
fn viscous_operator_second_order_axisymmetric() {
    // u_r odd in r and zero at r = 1 and z = 0, 1; u_z even in r, zero at r = 1 and
    // z = 0, 1.
    let case = Manufactured {
        u: |x| {
            [
                (PI * x[0]).sin() * (PI * x[1]).sin(),
                (1.0 - x[0] * x[0]) * (PI * x[1]).sin(),
            ]
        },
        grad: |x| {
            let (sr, cr, sz, cz) = (
                (PI * x[0]).sin(),
                (PI * x[0]).cos(),
                (PI * x[1]).sin(),
                (PI * x[1]).cos(),
            );
            [
                [PI * cr * sz, PI * sr * cz],
                [-2.0 * x[0] * sz, PI * (1.0 - x[0] * x[0]) * cz],
            ]
        },
        mu: |x| 1.0 + 0.5 * x[0] * x[0] + 0.3 * x[1],
        rho: |x| 1.0 + 0.2 * x[1],
        dt: 0.1,
    };
    let errors: Vec<f64> = SIZES
        .iter()
        .map(|&n| viscous_error(n, Geometry::Axisymmetric, &case))
        .collect();
    assert_second_order("viscous axisymmetric", &errors);
}

/// The unit square with the boundaries of the uniform cases (`bc` per side).
fn composite_grid(
    geometry: Geometry,
    bc: [[FlowBoundary; 2]; 2],
    layout: Layout,
    n: usize,
) -> CompositeGrid {
    let mesh = |b: FlowBoundary| match b {
        SymmetryAxis => Boundary::SymmetryAxis,
        _ => Boundary::Wall,
    };
    let domain = Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [
            [mesh(bc[0][0]), mesh(bc[0][1])],
            [mesh(bc[1][0]), mesh(bc[1][1])],
        ],
        geometry,
    };
    CompositeGrid::from_forest(&layout_forest(domain, layout, n).unwrap(), bc).unwrap()
}

fn composite_viscous_error(g: &CompositeGrid, geometry: Geometry, case: &Manufactured) -> f64 {
    let centres: Vec<[f64; 2]> = (0..g.cell_count()).map(|k| g.cell_centre(k)).collect();
    let mu: Vec<f64> = centres.iter().map(|&x| (case.mu)(x)).collect();
    let rho: Vec<f64> = centres.iter().map(|&x| (case.rho)(x)).collect();
    let op = CompositeViscous::new(g, &mu, Some((&rho, case.dt)));
    let f: Vec<f64> = g
        .faces()
        .iter()
        .map(|face| case.force(face.centre, geometry)[face.axis])
        .collect();
    let uh = direct::solve_spd(&op.matrix, &op.rhs(&f)).unwrap();
    let exact: Vec<f64> = g
        .faces()
        .iter()
        .map(|face| (case.u)(face.centre)[face.axis])
        .collect();
    rel_l2(&uh, &exact, &op.face_volumes)
}

/// The Cartesian and axisymmetric manufactured velocities of the uniform tests.
fn viscous_cases() -> [(Geometry, [[FlowBoundary; 2]; 2], Manufactured); 2] {
    [
        (
            Geometry::Cartesian,
            [[NoSlip, FreeSlip], [NoSlip, NoSlip]],
            Manufactured {
                u: |x| {
                    [
                        (PI * x[0]).sin() * (PI * x[1]).sin(),
                        (0.5 * PI * x[0]).sin() * (PI * x[1]).sin(),
                    ]
                },
                grad: |x| {
                    let (sx, cx, sy, cy) = (
                        (PI * x[0]).sin(),
                        (PI * x[0]).cos(),
                        (PI * x[1]).sin(),
                        (PI * x[1]).cos(),
                    );
                    let (sh, ch) = ((0.5 * PI * x[0]).sin(), (0.5 * PI * x[0]).cos());
                    [
                        [PI * cx * sy, PI * sx * cy],
                        [0.5 * PI * ch * sy, PI * sh * cy],
                    ]
                },
                mu: |x| 1.0 + 0.5 * (x[0] + 2.0 * x[1]).sin(),
                rho: |x| 1.0 + 0.2 * x[0],
                dt: 0.1,
            },
        ),
        (
            Geometry::Axisymmetric,
            [[SymmetryAxis, NoSlip], [NoSlip, NoSlip]],
            Manufactured {
                u: |x| {
                    [
                        (PI * x[0]).sin() * (PI * x[1]).sin(),
                        (1.0 - x[0] * x[0]) * (PI * x[1]).sin(),
                    ]
                },
                grad: |x| {
                    let (sr, cr, sz, cz) = (
                        (PI * x[0]).sin(),
                        (PI * x[0]).cos(),
                        (PI * x[1]).sin(),
                        (PI * x[1]).cos(),
                    );
                    [
                        [PI * cr * sz, PI * sr * cz],
                        [-2.0 * x[0] * sz, PI * (1.0 - x[0] * x[0]) * cz],
                    ]
                },
                mu: |x| 1.0 + 0.5 * x[0] * x[0] + 0.3 * x[1],
                rho: |x| 1.0 + 0.2 * x[1],
                dt: 0.1,
            },
        ),
    ]
}

/// Blocks of `n × n` cells on the 4 × 4 roots: 16, 32, 64 root cells across.
const COMPOSITE_SIZES: [usize; 3] = [4, 8, 16];

#[test]
fn viscous_operator_on_the_adapted_composite_grid() {
    for (geometry, bc, case) in viscous_cases() {
        for layout in Layout::ADAPTED {
            let errors: Vec<f64> = COMPOSITE_SIZES
                .iter()
                .map(|&n| {
                    composite_viscous_error(
                        &composite_grid(geometry, bc, layout, n),
                        geometry,
                        &case,
                    )
                })
                .collect();
            let orders = order(&errors);
            let name = layout.name();
            println!(
                "viscous {geometry:?} {name}: errors {errors:?}, observed orders {orders:.3?}"
            );
            // First order: the composite stencil's coarse–fine links (the telescoping
            // face volumes of `forest_viscous`) are exact for the linear and parabolic
            // profiles of Couette and Poiseuille flow, not for a velocity varying along
            // the interface. Measured: 16 → 32 root cells 1.15–1.46, 32 → 64 0.86–1.17
            // over the layouts and geometries; finest errors 3.3e-4 to 5.5e-4.
            let last = orders[orders.len() - 1];
            assert!(
                (last - 1.0).abs() <= 0.3,
                "{geometry:?} {name}: order {last}"
            );
            for &o in &orders {
                assert!((0.7..=1.6).contains(&o), "{geometry:?} {name}: order {o}");
            }
            let finest = errors[errors.len() - 1];
            assert!(finest < 1e-3, "{geometry:?} {name}: error {finest:e}");
        }
    }
}

fn composite_pressure_error(g: &CompositeGrid, geometry: Geometry) -> f64 {
    let p = |x: [f64; 2]| (PI * x[0]).cos() * (PI * x[1]).cos();
    let rho = |x: [f64; 2]| 1.0 + 0.5 * x[0] * x[0] + 0.5 * x[1];
    let source = |x: [f64; 2]| {
        let (r, z) = (x[0], x[1]);
        let pr = -PI * (PI * r).sin() * (PI * z).cos();
        let pz = -PI * (PI * r).cos() * (PI * z).sin();
        let lap_cart = -2.0 * PI * PI * p(x);
        let lap = match geometry {
            Geometry::Cartesian => lap_cart,
            Geometry::Axisymmetric => lap_cart + pr / r,
        };
        let beta = 1.0 / rho(x);
        beta * lap - beta * beta * (r * pr + 0.5 * pz)
    };
    let centres: Vec<[f64; 2]> = (0..g.cell_count()).map(|k| g.cell_centre(k)).collect();
    let rho_c: Vec<f64> = centres.iter().map(|&x| rho(x)).collect();
    let s: Vec<f64> = centres.iter().map(|&x| source(x)).collect();
    let op = CompositePressure::new(g, &rho_c);
    let mut ph = direct::solve_constant_null_space(&op.matrix, &op.rhs(&s)).unwrap();
    op.fix_mean(&mut ph);
    let mut exact: Vec<f64> = centres.iter().map(|&x| p(x)).collect();
    op.fix_mean(&mut exact);
    rel_l2(&ph, &exact, &op.cell_volumes)
}

/// The coarse–fine flux of the pressure operator is the two-point difference between
/// the fine and the coarse cell centre (conservative and adjoint to the divergence,
/// see `forest_mac`): second order where the gradient of `p` along the interface
/// vanishes (the strip's `x = ½`, where `∂_y p = −π cos πx sin πy = 0`), first order
/// in the flux otherwise. The stated orders, per layout, from the measurements here
/// (16, 32, 64 root cells, ρ varying by a factor 2, both geometries): strip
/// 2.004–2.010; band 0.726–0.821; patch 1.204–1.729 (the patch's level-1 strip
/// interface is second order, its level-2 patch first order, so its order falls
/// toward 1 with `h`).
#[test]
fn pressure_operator_on_the_adapted_composite_grid() {
    for (geometry, bc) in [
        (Geometry::Cartesian, [[NoSlip, FreeSlip], [NoSlip, NoSlip]]),
        (
            Geometry::Axisymmetric,
            [[SymmetryAxis, NoSlip], [NoSlip, FreeSlip]],
        ),
    ] {
        for (layout, band) in [
            (Layout::Strip, [1.9, 2.1]),
            (Layout::Band, [0.6, 1.0]),
            (Layout::Patch, [1.0, 1.9]),
        ] {
            let errors: Vec<f64> = COMPOSITE_SIZES
                .iter()
                .map(|&n| {
                    composite_pressure_error(&composite_grid(geometry, bc, layout, n), geometry)
                })
                .collect();
            let orders = order(&errors);
            let name = layout.name();
            println!(
                "pressure {geometry:?} {name}: errors {errors:?}, observed orders {orders:.3?}"
            );
            for &o in &orders {
                assert!(
                    (band[0]..=band[1]).contains(&o),
                    "{geometry:?} {name}: order {o}, stated {band:?}"
                );
            }
        }
    }
}

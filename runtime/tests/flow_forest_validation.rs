//! Flow validation on adapted forests, all solves multigrid-PCG over the forest
//! hierarchy (problems and measures in `flow::validation`): Poiseuille flow in a
//! plane channel and a pipe (steady viscous solve under a body force against the
//! analytic parabola: L2 error ≤ 1e-3 relative at the finest size, observed order
//! 2 ± 0.2 over block sizes 4, 8, 16 with the same tree), two-layer Couette flow with
//! a 1e5 viscosity ratio against the piecewise-linear profile (within
//! `COUETTE_TOLERANCE` of the wall velocity: exact up to the solve) on forests whose refinement crosses the layer interface,
//! `adapted_vs_uniform`: the adapted answer equals the uniform answer at the finest
//! resolution to the discretisation error, and the order of the pressure Poisson
//! solve on the same forests.

mod flow_forest_common;

use flow_forest_common::Case;
use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::forest_multigrid::CompositeMultigrid;
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::multigrid::{MultigridOptions, Unknowns};
use onsager_runtime::flow::validation as v;
use onsager_runtime::flow::validation::{
    couette, grid, max_distance, observed_orders, poiseuille, relative_l2_distance, uniform_forest,
    Channel, Layout, COUETTE_TOLERANCE, COUETTE_WALL_SPEED,
};
use onsager_runtime::mesh::{Boundary, Domain, Geometry};

const TOL: f64 = 1e-12;

/// The composite grid of `channel` with `layout` and blocks of `n × n` cells.
fn layout_grid(channel: Channel, layout: Layout, n: usize) -> CompositeGrid {
    grid(channel, &v::forest(channel, layout, n).unwrap()).unwrap()
}

#[test]
fn poiseuille_plane_and_pipe_on_adapted_forests() {
    for channel in Channel::ALL {
        for layout in Layout::ADAPTED {
            let name = layout.name();
            let mut errors = Vec::new();
            for n in [4, 8, 16] {
                let r = poiseuille(channel, &layout_grid(channel, layout, n)).unwrap();
                println!(
                    "{} {name} n = {n}: error {:.3e}, transverse {:.1e}, {} iterations",
                    channel.name(),
                    r.l2_error,
                    r.max_transverse,
                    r.iterations
                );
                errors.push(r.l2_error);
            }
            let orders = observed_orders(&errors);
            println!("{} {name}: orders {orders:?}", channel.name());
            assert!(
                *errors.last().unwrap() <= 1e-3,
                "{} {name}: {errors:?}",
                channel.name()
            );
            for o in orders {
                assert!(
                    (o - 2.0).abs() <= 0.2,
                    "{} {name}: observed order {o}",
                    channel.name()
                );
            }
        }
    }
}

/// Every layout crosses the layer interface `y = 1/2` with coarse–fine faces: the
/// strip's vertical interfaces, the band's horizontal ones around it (within each
/// layer), the patch's two levels with corners.
#[test]
fn two_layer_couette_on_adapted_forests() {
    for layout in Layout::ADAPTED {
        let name = layout.name();
        for n in [4, 8] {
            for (lo, hi) in [(1.0, 1e5), (1e5, 1.0)] {
                let mut g = layout_grid(Channel::Plane, layout, n);
                let err = couette(&mut g, lo, hi).unwrap().max_error;
                println!("couette {name} n = {n}, μ = ({lo:e}, {hi:e}): max error {err:.2e}");
                assert!(err <= COUETTE_TOLERANCE, "{name} n = {n}: {err:e}");
            }
        }
    }
}

/// The adapted answer equals the uniform answer at the adapted forest's finest
/// resolution to the discretisation error: closer to it than the uniform answer at
/// the coarsest resolution is to the exact solution (Poiseuille, patch layout with
/// two levels and corners), and within `COUETTE_TOLERANCE` of the wall velocity for
/// Couette (strip layout, μ ratio 1e5: both answers are exact up to the solve).
#[test]
fn adapted_vs_uniform() {
    let n = 8;
    for channel in Channel::ALL {
        let layout = Layout::Patch;
        let adapted = layout_grid(channel, layout, n);
        let fine = grid(
            channel,
            &uniform_forest(channel, n, layout.levels()).unwrap(),
        )
        .unwrap();
        let coarse = layout_grid(channel, Layout::Uniform, n);
        let ua = poiseuille(channel, &adapted).unwrap().velocity;
        let uf = poiseuille(channel, &fine).unwrap().velocity;
        let coarse_error = poiseuille(channel, &coarse).unwrap().l2_error;
        let d = relative_l2_distance(&adapted, &ua, &fine, &uf).unwrap();
        println!(
            "{}: adapted vs uniform {d:.2e}, coarse discretisation error {coarse_error:.2e}",
            channel.name()
        );
        assert!(
            d <= coarse_error,
            "{}: {d:e} vs {coarse_error:e}",
            channel.name()
        );
    }
    let layout = Layout::Strip;
    let mut adapted = layout_grid(Channel::Plane, layout, n);
    let mut fine = grid(
        Channel::Plane,
        &uniform_forest(Channel::Plane, n, layout.levels()).unwrap(),
    )
    .unwrap();
    for (lo, hi) in [(1.0, 1e5), (1e5, 1.0)] {
        let ua = couette(&mut adapted, lo, hi).unwrap().velocity;
        let uf = couette(&mut fine, lo, hi).unwrap().velocity;
        let max = max_distance(&adapted, &ua, &fine, &uf).unwrap() / COUETTE_WALL_SPEED;
        println!("couette μ = ({lo:e}, {hi:e}): adapted vs uniform max {max:.2e} of U");
        assert!(max <= COUETTE_TOLERANCE, "{max:e}");
    }
}

/// `∇·∇p = s` with walls (`n·∇p = 0`) for `p = cos πx cos πy` (plane) and
/// `p = cos πr cos 2πz` (axisymmetric, `s = −π sin πr / r − 5π² p`), solved by
/// MG-PCG on the adapted forests: relative L2 error of `p` at the cell centres.
fn pressure_error(g: &CompositeGrid) -> f64 {
    use onsager_runtime::flow::forest_pressure::CompositePressure;
    use std::f64::consts::PI;
    let exact = |x: [f64; 2]| match g.geometry {
        Geometry::Cartesian => (PI * x[0]).cos() * (PI * x[1]).cos(),
        Geometry::Axisymmetric => (PI * x[0]).cos() * (2.0 * PI * x[1]).cos(),
    };
    let source = |x: [f64; 2]| match g.geometry {
        Geometry::Cartesian => -2.0 * PI * PI * exact(x),
        Geometry::Axisymmetric => {
            -PI * (PI * x[0]).sin() / x[0] * (2.0 * PI * x[1]).cos() - 5.0 * PI * PI * exact(x)
        }
    };
    let op = CompositePressure::new(g, &vec![1.0; g.cell_count()]);
    let s: Vec<f64> = (0..g.cell_count())
        .map(|k| source(g.cell_centre(k)))
        .collect();
    let b = op.rhs(&s);
    let options = MultigridOptions {
        constant_null_space: true,
        ..Default::default()
    };
    let mg = CompositeMultigrid::new(g, &op.matrix, Unknowns::Cells, options);
    let mut p = vec![0.0; g.cell_count()];
    let stats = mg.solve(&op.matrix, &b, &mut p, TOL, 200);
    assert!(stats.converged, "{stats:?}");
    op.fix_mean(&mut p);
    let mut e: Vec<f64> = (0..g.cell_count())
        .map(|k| exact(g.cell_centre(k)))
        .collect();
    op.fix_mean(&mut e);
    let v = &op.cell_volumes;
    let num: f64 = (0..p.len()).map(|k| v[k] * (p[k] - e[k]).powi(2)).sum();
    let den: f64 = (0..p.len()).map(|k| v[k] * e[k].powi(2)).sum();
    (num / den).sqrt()
}

/// The pressure operator's coarse–fine flux is the two-point difference between the
/// fine and the coarse cell centre (forced by conservation and adjointness, see
/// `forest_mac`): exact to second order where the pressure gradient along the
/// interface vanishes (Cartesian strip: `∂_y p = 0` on `x = 1/2`; asserted order
/// 2 ± 0.2), first order in the flux otherwise. Measured here: Cartesian band
/// (horizontal interfaces, `∂_x p ≠ 0` along them) orders 0.72, 0.76; Cartesian patch
/// 1.40, 1.16; axisymmetric strip, band, patch 2.01/2.00, 2.01/2.00, 1.97/1.89.
/// Asserted: order 2 ± 0.2 on the Cartesian strip and on every axisymmetric layout
/// (there the along-interface gradient of this `p` is small where the interfaces
/// lie); at least 0.6 on the Cartesian band and patch, whose first-order flux error
/// along the interfaces has not reached its asymptotic order 1 at these sizes.
#[test]
fn pressure_poisson_on_adapted_forests() {
    let walls = |geometry| Case {
        name: "walls",
        domain: Domain {
            lo: [0.0, 0.0],
            hi: [1.0, 1.0],
            boundaries: [
                [
                    if geometry == Geometry::Axisymmetric {
                        Boundary::SymmetryAxis
                    } else {
                        Boundary::Wall
                    },
                    Boundary::Wall,
                ],
                [Boundary::Wall, Boundary::Wall],
            ],
            geometry,
        },
        flow: [
            [
                if geometry == Geometry::Axisymmetric {
                    FlowBoundary::SymmetryAxis
                } else {
                    FlowBoundary::NoSlip
                },
                FlowBoundary::NoSlip,
            ],
            [FlowBoundary::NoSlip, FlowBoundary::NoSlip],
        ],
    };
    for geometry in [Geometry::Cartesian, Geometry::Axisymmetric] {
        let case = walls(geometry);
        for layout in Layout::ADAPTED {
            let name = layout.name();
            let errors: Vec<f64> = [4, 8, 16]
                .iter()
                .map(|&n| {
                    pressure_error(
                        &CompositeGrid::from_forest(
                            &v::layout_forest(case.domain, layout, n).unwrap(),
                            case.flow,
                        )
                        .unwrap(),
                    )
                })
                .collect();
            let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
            println!("pressure {geometry:?} {name}: errors {errors:?}, orders {orders:?}");
            for &o in &orders {
                assert!(o >= 0.6, "{geometry:?} {name}: order {o}");
                if geometry == Geometry::Axisymmetric || name == "strip" {
                    assert!((o - 2.0).abs() <= 0.2, "{name}: order {o}");
                }
            }
        }
    }
}

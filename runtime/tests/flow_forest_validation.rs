//! Flow validation on adapted forests, all solves multigrid-PCG over the forest
//! hierarchy: Poiseuille flow in a plane channel and a pipe (steady viscous solve
//! under a body force against the analytic parabola: L2 error ≤ 1e-3 relative at the
//! finest size, observed order 2 ± 0.2 over block sizes 4, 8, 16 with the same tree),
//! two-layer Couette flow with a 1e5 viscosity ratio against the piecewise-linear
//! profile (≤ 1e-3 of the wall velocity) on forests whose refinement crosses the layer
//! interface, `adapted_vs_uniform`: the adapted answer equals the uniform answer at
//! the finest resolution to the discretisation error, and the order of the pressure
//! Poisson solve on the same forests.

mod flow_forest_common;

use flow_forest_common::{refine_where, Case};
use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::forest_multigrid::CompositeMultigrid;
use onsager_runtime::flow::forest_viscous::CompositeViscous;
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::multigrid::{MultigridOptions, Unknowns};
use onsager_runtime::mesh::{BlockLayout, Boundary, Domain, Forest, Geometry};

const TOL: f64 = 1e-12;

/// The steady viscous solve `−∇·[μ(∇u+∇uᵀ)] = f` by MG-PCG.
fn steady(g: &CompositeGrid, mu: &[f64], force: &[f64]) -> Vec<f64> {
    let op = CompositeViscous::new(g, mu, None);
    let b = op.rhs(force);
    let mg = CompositeMultigrid::new(
        g,
        &op.matrix,
        Unknowns::FaceVelocity,
        MultigridOptions::default(),
    );
    let mut u = vec![0.0; g.velocity_len()];
    let stats = mg.solve(&op.matrix, &b, &mut u, TOL, 400);
    assert!(stats.converged, "{stats:?}");
    u
}

fn plane_case() -> Case {
    Case {
        name: "plane channel",
        domain: Domain {
            lo: [0.0, 0.0],
            hi: [1.0, 1.0],
            boundaries: [
                [Boundary::Periodic, Boundary::Periodic],
                [Boundary::Wall, Boundary::Wall],
            ],
            geometry: Geometry::Cartesian,
        },
        flow: [
            [FlowBoundary::Periodic, FlowBoundary::Periodic],
            [FlowBoundary::NoSlip, FlowBoundary::NoSlip],
        ],
    }
}

fn pipe_case() -> Case {
    Case {
        name: "pipe",
        domain: Domain {
            lo: [0.0, 0.0],
            hi: [1.0, 1.0],
            boundaries: [
                [Boundary::SymmetryAxis, Boundary::Wall],
                [Boundary::Periodic, Boundary::Periodic],
            ],
            geometry: Geometry::Axisymmetric,
        },
        flow: [
            [FlowBoundary::SymmetryAxis, FlowBoundary::NoSlip],
            [FlowBoundary::Periodic, FlowBoundary::Periodic],
        ],
    }
}

/// Refinement layouts (block-centre predicates, applied in turn): `(name, [level 1,
/// level 2])` regions in the unit square.
type Region = fn([f64; 2]) -> bool;
fn layouts() -> Vec<(&'static str, Vec<Region>)> {
    vec![
        ("strip", vec![|x| x[0] < 0.5]),
        ("band", vec![|x| x[1] > 0.25 && x[1] < 0.75]),
        (
            "patch",
            vec![|x| x[0] < 0.5, |x| {
                x[0] < 0.25 && x[1] > 0.25 && x[1] < 0.75
            }],
        ),
    ]
}

fn forest(case: &Case, n: usize, regions: &[Region]) -> Forest<2> {
    let mut f = Forest::uniform(case.domain, [4, 4], BlockLayout::new(n), 0).unwrap();
    for r in regions {
        f = refine_where(f, 1, r);
    }
    f
}

/// The analytic axial velocity `u(G, μ, x)`.
type Profile = fn(f64, f64, [f64; 2]) -> f64;

/// `(relative L2 error of the axial component, max |transverse component|, u)`.
fn poiseuille_error(_case: &Case, g: &CompositeGrid) -> (f64, f64, Vec<f64>) {
    let (mu, gforce) = (0.7, 1.3);
    let (axial, exact): (usize, Profile) = match g.geometry {
        Geometry::Cartesian => (0, |gf, mu, x| gf * x[1] * (1.0 - x[1]) / (2.0 * mu)),
        Geometry::Axisymmetric => (1, |gf, mu, x| gf * (1.0 - x[0] * x[0]) / (4.0 * mu)),
    };
    let force: Vec<f64> = g
        .faces()
        .iter()
        .map(|f| if f.axis == axial { gforce } else { 0.0 })
        .collect();
    let u = steady(g, &vec![mu; g.cell_count()], &force);
    let w = g.face_volumes();
    let (mut num, mut den, mut transverse) = (0.0, 0.0, 0.0f64);
    for (k, f) in g.faces().iter().enumerate() {
        if f.axis == axial {
            let e = exact(gforce, mu, f.centre);
            num += w[k] * (u[k] - e).powi(2);
            den += w[k] * e * e;
        } else {
            transverse = transverse.max(u[k].abs());
        }
    }
    ((num / den).sqrt(), transverse, u)
}

#[test]
fn poiseuille_plane_and_pipe_on_adapted_forests() {
    for case in [plane_case(), pipe_case()] {
        for (name, regions) in layouts() {
            let mut errors = Vec::new();
            for n in [4, 8, 16] {
                let g = CompositeGrid::from_forest(&forest(&case, n, &regions), case.flow).unwrap();
                let (e, t, _) = poiseuille_error(&case, &g);
                println!(
                    "{} {name} n = {n}: error {e:.3e}, transverse {t:.1e}",
                    case.name
                );
                errors.push(e);
            }
            let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
            println!("{} {name}: orders {orders:?}", case.name);
            assert!(
                *errors.last().unwrap() <= 1e-3,
                "{} {name}: {errors:?}",
                case.name
            );
            for o in orders {
                assert!(
                    (o - 2.0).abs() <= 0.2,
                    "{} {name}: observed order {o}",
                    case.name
                );
            }
        }
    }
}

/// Max |u − u_exact| / U for layers of viscosity `mu_low` (y < 1/2) and `mu_high`,
/// bottom wall at rest, top wall moving at `U`.
fn couette_error(g: &mut CompositeGrid, mu_low: f64, mu_high: f64) -> (f64, Vec<f64>) {
    let (a, wall_u) = (0.5, 1.0);
    g.wall_velocity[1][1] = wall_u;
    let mu: Vec<f64> = (0..g.cell_count())
        .map(|k| {
            if g.cell_centre(k)[1] < a {
                mu_low
            } else {
                mu_high
            }
        })
        .collect();
    let u = steady(g, &mu, &vec![0.0; g.velocity_len()]);
    let tau = wall_u / (a / mu_low + (1.0 - a) / mu_high);
    let exact = |y: f64| {
        if y < a {
            tau * y / mu_low
        } else {
            tau * a / mu_low + tau * (y - a) / mu_high
        }
    };
    let err = g
        .faces()
        .iter()
        .zip(&u)
        .map(|(f, &v)| if f.axis == 0 { (v - exact(f.centre[1])).abs() } else { v.abs() } / wall_u)
        .fold(0.0, f64::max);
    (err, u)
}

/// Every layout crosses the layer interface `y = 1/2` with coarse–fine faces: the
/// strip's vertical interfaces, the band's horizontal ones around it (within each
/// layer), the patch's two levels with corners.
#[test]
fn two_layer_couette_on_adapted_forests() {
    let case = plane_case();
    for (name, regions) in layouts() {
        for n in [4, 8] {
            for (lo, hi) in [(1.0, 1e5), (1e5, 1.0)] {
                let mut g =
                    CompositeGrid::from_forest(&forest(&case, n, &regions), case.flow).unwrap();
                let (err, _) = couette_error(&mut g, lo, hi);
                println!("couette {name} n = {n}, μ = ({lo:e}, {hi:e}): max error {err:.2e}");
                assert!(err <= 1e-3, "{name} n = {n}: {err:e}");
            }
        }
    }
}

/// The uniform grid's (all cells at depth `uniform.max_depth()`) velocity at the
/// centre of the adapted face `(a, d, f)`: the face through it if the depths agree,
/// else the mean of the two uniform faces on either side of the centre point.
fn uniform_at(uniform: &CompositeGrid, v: &[f64], a: usize, d: u8, f: [i64; 2]) -> f64 {
    let levels = uniform.max_depth() - d;
    if levels == 0 {
        return v[uniform
            .find_face(a, d, f)
            .expect("a face of the uniform grid")];
    }
    let k = 1i64 << levels;
    let o = 1 - a;
    let mut lo = [0; 2];
    lo[a] = f[a] * k;
    lo[o] = f[o] * k + k / 2 - 1;
    let mut hi = lo;
    hi[o] += 1;
    let at = |p: [i64; 2]| {
        uniform
            .find_face(a, uniform.max_depth(), p)
            .map_or(0.0, |i| v[i])
    };
    0.5 * (at(lo) + at(hi))
}

/// `‖u − v‖ / ‖v‖` in the adapted grid's face-volume norm, `v` the uniform answer
/// at the adapted face centres.
fn distance_to_uniform(
    adapted: &CompositeGrid,
    u: &[f64],
    uniform: &CompositeGrid,
    v: &[f64],
) -> f64 {
    let w = adapted.face_volumes();
    let (mut num, mut den) = (0.0, 0.0);
    for (k, f) in adapted.faces().iter().enumerate() {
        let vk = uniform_at(uniform, v, f.axis, f.depth, f.index);
        num += w[k] * (u[k] - vk).powi(2);
        den += w[k] * vk * vk;
    }
    (num / den).sqrt()
}

/// The adapted answer equals the uniform answer at the adapted forest's finest
/// resolution to the discretisation error: closer to it than the uniform answer at
/// the coarsest resolution is to the exact solution (Poiseuille, patch layout with
/// two levels and corners), and within 1e-3 of the wall velocity for Couette (strip
/// layout, μ ratio 1e5).
#[test]
fn adapted_vs_uniform() {
    for case in [plane_case(), pipe_case()] {
        let n = 8;
        let (_, regions) = layouts().remove(2);
        let adapted = CompositeGrid::from_forest(&forest(&case, n, &regions), case.flow).unwrap();
        let fine_forest = Forest::uniform(case.domain, [4, 4], BlockLayout::new(n), 2).unwrap();
        let fine = CompositeGrid::from_forest(&fine_forest, case.flow).unwrap();
        let coarse_forest = Forest::uniform(case.domain, [4, 4], BlockLayout::new(n), 0).unwrap();
        let coarse = CompositeGrid::from_forest(&coarse_forest, case.flow).unwrap();
        let (_, _, ua) = poiseuille_error(&case, &adapted);
        let (_, _, uf) = poiseuille_error(&case, &fine);
        let (coarse_error, _, _) = poiseuille_error(&case, &coarse);
        let d = distance_to_uniform(&adapted, &ua, &fine, &uf);
        println!(
            "{}: adapted vs uniform {d:.2e}, coarse discretisation error {coarse_error:.2e}",
            case.name
        );
        assert!(
            d <= coarse_error,
            "{}: {d:e} vs {coarse_error:e}",
            case.name
        );
    }
    let case = plane_case();
    let (_, regions) = layouts().remove(0);
    let mut adapted = CompositeGrid::from_forest(&forest(&case, 8, &regions), case.flow).unwrap();
    let mut fine = CompositeGrid::from_forest(
        &Forest::uniform(case.domain, [4, 4], BlockLayout::new(8), 1).unwrap(),
        case.flow,
    )
    .unwrap();
    for (lo, hi) in [(1.0, 1e5), (1e5, 1.0)] {
        let (_, ua) = couette_error(&mut adapted, lo, hi);
        let (_, uf) = couette_error(&mut fine, lo, hi);
        let max = adapted
            .faces()
            .iter()
            .zip(&ua)
            .map(|(f, u)| (u - uniform_at(&fine, &uf, f.axis, f.depth, f.index)).abs())
            .fold(0.0, f64::max);
        println!("couette μ = ({lo:e}, {hi:e}): adapted vs uniform max {max:.2e} of U");
        assert!(max <= 1e-3, "{max:e}");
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
/// Every layout must converge at least at order 0.6.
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
        for (name, regions) in layouts() {
            let errors: Vec<f64> = [4, 8, 16]
                .iter()
                .map(|&n| {
                    pressure_error(
                        &CompositeGrid::from_forest(&forest(&case, n, &regions), case.flow)
                            .unwrap(),
                    )
                })
                .collect();
            let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
            println!("pressure {geometry:?} {name}: errors {errors:?}, orders {orders:?}");
            for &o in &orders {
                assert!(o >= 0.6, "{geometry:?} {name}: order {o}");
                if geometry == Geometry::Cartesian && name == "strip" {
                    assert!((o - 2.0).abs() <= 0.2, "{name}: order {o}");
                }
            }
        }
    }
}

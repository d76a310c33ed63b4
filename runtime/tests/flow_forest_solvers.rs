//! Multigrid-preconditioned CG over the forest hierarchy against faer's sparse direct
//! solver on small random adapted forests (1e-8 relative): the pressure operator
//! with a density ratio of 10 and the viscous operator with a viscosity ratio of 1e5,
//! with and without the mass term; the projection leaves a velocity divergence-free
//! to the solver's tolerance; reusing the hierarchy for new coefficients gives the
//! same answer, bit for bit, as a fresh one. Both smoothers (multicolour and its
//! lexicographic twin) converge to the direct answer; the multicolour solve is the
//! same bit for bit on one and two threads, and its colour-ordered sweeps equal the
//! strided sweeps over unknowns in grid order bit for bit on every level; the
//! coarsest level's envelope Cholesky solve equals faer's. The unknowns a leaf
//! partition gives each part are the cells inside its leaves and faces of those cells.

mod flow_forest_common;

use flow_forest_common::{
    bits, cases, coefficients, dot, grid, in_pools, random_forest, random_vec,
};
use onsager_runtime::flow::direct;
use onsager_runtime::flow::envelope::EnvelopeCholesky;
use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::forest_multigrid::{unknown_starts, CompositeMultigrid};
use onsager_runtime::flow::forest_pressure::CompositePressure;
use onsager_runtime::flow::forest_viscous::CompositeViscous;
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::multicolour::{ColourOrdered, Colouring, PARALLEL_ENTRIES};
use onsager_runtime::flow::multigrid::{MultigridOptions, Smoother, Unknowns};
use onsager_runtime::mesh::{BlockId, IVec, Partition};

fn norm(v: &[f64]) -> f64 {
    dot(v, v).sqrt()
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(a, b)| a - b).collect();
    norm(&d) / norm(b)
}

fn pressure_options() -> MultigridOptions {
    MultigridOptions {
        constant_null_space: true,
        ..Default::default()
    }
}

const SMOOTHERS: [Smoother; 2] = [Smoother::Multicolour, Smoother::Lexicographic];

#[test]
fn pressure_multigrid_matches_direct() {
    for case in cases() {
        for seed in 0..2u64 {
            let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 100 + seed);
            let g = grid(&case, &forest);
            let (rho, _) = coefficients(&g);
            let op = CompositePressure::new(&g, &rho);
            let b = op.rhs(&random_vec(g.cell_count(), seed));
            let mut xd = direct::solve_constant_null_space(&op.matrix, &b).unwrap();
            op.fix_mean(&mut xd);
            for smoother in SMOOTHERS {
                let options = MultigridOptions {
                    smoother,
                    ..pressure_options()
                };
                let mg = CompositeMultigrid::new(&g, &op.matrix, Unknowns::Cells, options);
                let mut x = vec![0.0; b.len()];
                let stats = mg.solve(&op.matrix, &b, &mut x, 1e-12, 200);
                assert!(stats.converged, "{} {smoother:?}: {stats:?}", case.name);
                op.fix_mean(&mut x);
                let err = rel_diff(&x, &xd);
                println!(
                    "{} seed {seed} {smoother:?}: {} cells, levels {:?}, {} iterations, MG vs direct {err:.1e}",
                    case.name,
                    g.cell_count(),
                    mg.level_sizes(),
                    stats.iterations
                );
                assert!(err <= 1e-8, "{} {smoother:?}: {err:e}", case.name);
            }
        }
    }
}

#[test]
fn viscous_multigrid_matches_direct() {
    for case in cases() {
        let steady_ok = !case
            .flow
            .iter()
            .all(|s| s.iter().all(|&b| b == FlowBoundary::Periodic));
        for seed in 0..2u64 {
            let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 200 + seed);
            let mut g = grid(&case, &forest);
            g.wall_velocity[1][1] = 0.7;
            let (rho, mu) = coefficients(&g);
            for mass in [Some((rho.as_slice(), 1e-3)), None] {
                if mass.is_none() && !steady_ok {
                    continue;
                }
                let op = CompositeViscous::new(&g, &mu, mass);
                assert!(op.matrix.asymmetry() < 1e-14, "{}", case.name);
                let b = op.rhs(&random_vec(g.velocity_len(), seed));
                let xd = direct::solve_spd(&op.matrix, &b).unwrap();
                for smoother in SMOOTHERS {
                    let options = MultigridOptions {
                        smoother,
                        ..Default::default()
                    };
                    let mg =
                        CompositeMultigrid::new(&g, &op.matrix, Unknowns::FaceVelocity, options);
                    let mut x = vec![0.0; b.len()];
                    let stats = mg.solve(&op.matrix, &b, &mut x, 1e-12, 500);
                    assert!(stats.converged, "{} {smoother:?}: {stats:?}", case.name);
                    let err = rel_diff(&x, &xd);
                    println!(
                        "{} seed {seed} mass {} {smoother:?}: {} unknowns, colours {:?}, {} iterations, MG vs direct {err:.1e}",
                        case.name,
                        mass.is_some(),
                        g.velocity_len(),
                        mg.preconditioner().colours(),
                        stats.iterations
                    );
                    assert!(err <= 1e-8, "{} {smoother:?}: {err:e}", case.name);
                }
            }
        }
    }
}

#[test]
fn projection_is_divergence_free_to_the_solver_tolerance() {
    let tol = 1e-10;
    for case in cases() {
        let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 300);
        let g = grid(&case, &forest);
        let (rho, _) = coefficients(&g);
        let dt = 0.01;
        let op = CompositePressure::new(&g, &rho);
        let mg = CompositeMultigrid::new(&g, &op.matrix, Unknowns::Cells, pressure_options());
        let mut u = random_vec(g.velocity_len(), 301);
        let v = &op.cell_volumes;
        let weighted = |d: &[f64]| norm(&d.iter().zip(v).map(|(d, v)| d * v).collect::<Vec<_>>());
        let div_star = g.divergence(&u);
        let before = weighted(&div_star);
        let s: Vec<f64> = div_star.iter().map(|d| d / dt).collect();
        let b = op.rhs(&s);
        let mut phi = vec![0.0; g.cell_count()];
        let stats = mg.solve(&op.matrix, &b, &mut phi, tol, 200);
        assert!(stats.converged);
        let grad = g.gradient(&phi);
        for k in 0..u.len() {
            u[k] -= dt * op.face_beta[k] * grad[k];
        }
        let after = weighted(&g.divergence(&u));
        println!(
            "{}: ‖V D u*‖ = {before:.2e}, ‖V D u‖ = {after:.2e} ({} iterations)",
            case.name, stats.iterations
        );
        assert!(
            after <= 1.01 * tol * before,
            "{}: {after:e} vs {before:e}",
            case.name
        );
    }
}

#[test]
fn reused_hierarchy_equals_fresh_one() {
    let case = cases()[3];
    let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 400);
    let g = grid(&case, &forest);
    let (rho, mu) = coefficients(&g);
    let op1 = CompositeViscous::new(&g, &mu, Some((&rho, 1e-2)));
    let mu2: Vec<f64> = mu.iter().map(|m| m * 3.0).collect();
    let op2 = CompositeViscous::new(&g, &mu2, Some((&rho, 1e-3)));
    let mut reused =
        CompositeMultigrid::new(&g, &op1.matrix, Unknowns::FaceVelocity, Default::default());
    reused.update(&op2.matrix);
    let fresh =
        CompositeMultigrid::new(&g, &op2.matrix, Unknowns::FaceVelocity, Default::default());
    let b = op2.rhs(&random_vec(g.velocity_len(), 401));
    let mut x1 = vec![0.0; b.len()];
    let mut x2 = vec![0.0; b.len()];
    let s1 = reused.solve(&op2.matrix, &b, &mut x1, 1e-10, 200);
    let s2 = fresh.solve(&op2.matrix, &b, &mut x2, 1e-10, 200);
    assert!(s1.converged && s1.iterations > 0);
    assert_eq!(s1, s2);
    assert_eq!(x1, x2);
}

/// The drop-on-solid coefficients on a forest large enough that the colours of the
/// finest level are updated in parallel (a colour of more than `PARALLEL_ENTRIES` entries).
fn large_viscous_case() -> (CompositeGrid, CompositeViscous) {
    let case = cases()[3];
    let forest = random_forest(case.domain, [4, 4], 16, 2, 3, 500);
    let g = grid(&case, &forest);
    let (rho, mu) = coefficients(&g);
    let op = CompositeViscous::new(&g, &mu, Some((&rho, 1e-3)));
    (g, op)
}

/// The multicolour hierarchies of `large_viscous_case`'s viscous operator and of the
/// pressure operator of the same density, with their unknowns.
fn multicolour_hierarchies(
    g: &CompositeGrid,
    op: &CompositeViscous,
) -> [(Unknowns, CompositeMultigrid); 2] {
    let rho = coefficients(g).0;
    let pop = CompositePressure::new(g, &rho);
    let multicolour = |o: MultigridOptions| MultigridOptions {
        smoother: Smoother::Multicolour,
        ..o
    };
    [
        (
            Unknowns::FaceVelocity,
            CompositeMultigrid::new(
                g,
                &op.matrix,
                Unknowns::FaceVelocity,
                multicolour(MultigridOptions::default()),
            ),
        ),
        (
            Unknowns::Cells,
            CompositeMultigrid::new(
                g,
                &pop.matrix,
                Unknowns::Cells,
                multicolour(pressure_options()),
            ),
        ),
    ]
}

#[test]
fn colourings_are_proper_on_every_level() {
    let (g, op) = large_viscous_case();
    for (unknowns, mg) in multicolour_hierarchies(&g, &op) {
        let ops = mg.preconditioner().operators();
        let colours = mg.preconditioner().colours();
        assert_eq!(colours.len(), ops.len() - 1, "every level but the coarsest");
        for (level, (a, &count)) in ops.iter().zip(&colours).enumerate() {
            let c = Colouring::greedy(a);
            assert!(c.is_proper(a), "{unknowns:?} level {level}");
            assert_eq!(c.colours(), count);
            let total: usize = (0..c.colours()).map(|k| c.colour(k).len()).sum();
            assert_eq!(total, a.nrows(), "every unknown coloured once");
        }
        println!(
            "{unknowns:?}: sizes {:?}, colours {colours:?}",
            mg.level_sizes()
        );
    }
}

#[test]
fn a_coloured_sweep_matches_a_hand_computed_red_black_sweep() {
    // A path graph 0 - 1 - 2 - 3: red–black, and one forward sweep from zero for the
    // Laplacian [2 −1; −1 2 −1; …] with b = 1 gives x_even = 1/2 first, then
    // x_odd = (1 + x_left + x_right)/2 — by hand: x = [1/2, 1, 1/2, 3/4].
    use onsager_runtime::flow::sparse::CsrMatrix;
    let mut t = Vec::new();
    for i in 0..4usize {
        t.push((i, i, 2.0));
        if i > 0 {
            t.push((i, i - 1, -1.0));
            t.push((i - 1, i, -1.0));
        }
    }
    let a = CsrMatrix::from_triplets(4, 4, t);
    let c = Colouring::greedy(&a);
    assert_eq!(c.colours(), 2);
    assert_eq!(c.colour(0), &[0, 2]);
    assert_eq!(c.colour(1), &[1, 3]);
    let mut x = vec![0.0; 4];
    c.sweep(&a, &[1.0; 4], &mut x, false, &mut Vec::new());
    assert_eq!(x, vec![0.5, 1.0, 0.5, 0.75]);
    // Backward: odd first, x_odd = 1/2 with x = 0 (x_3 = 1/2 too), then x_even.
    let mut y = vec![0.0; 4];
    c.sweep(&a, &[1.0; 4], &mut y, true, &mut Vec::new());
    assert_eq!(y, vec![0.75, 0.5, 1.0, 0.5]);
}

/// On every level of both hierarchies: the colour-ordered sweeps in pools of 1 and 2
/// threads, and as one region on 1–5 plain threads meeting at the region's barriers
/// (`sweeps_spread` with a runner of scoped threads), against the strided sweeps bit
/// for bit.
#[test]
fn colour_ordered_sweeps_equal_the_strided_sweeps_on_every_level() {
    let (g, op) = large_viscous_case();
    let mut checked = 0;
    let mut spread = 0;
    let mut parallel = 0;
    for (unknowns, mg) in multicolour_hierarchies(&g, &op) {
        let ops = mg.preconditioner().operators();
        for (level, a) in ops[..ops.len() - 1].iter().enumerate() {
            let c = Colouring::greedy(a);
            let ordered = ColourOrdered::new(&c, a);
            parallel += (0..ordered.colours())
                .filter(|&k| ordered.colour_entries(k) >= PARALLEL_ENTRIES)
                .count();
            let b = random_vec(a.nrows(), 700 + level as u64);
            let x0 = random_vec(a.nrows(), 800 + level as u64);
            for (sweeps, backward) in [(1, false), (2, false), (1, true), (2, true)] {
                let mut strided = x0.clone();
                for _ in 0..sweeps {
                    c.sweep(a, &b, &mut strided, backward, &mut Vec::new());
                }
                let runs = in_pools(&[1, 2], || {
                    let mut x = x0.clone();
                    ordered.sweeps(&b, &mut x, sweeps, backward);
                    bits(&x)
                });
                for r in &runs {
                    assert_eq!(
                        r,
                        &bits(&strided),
                        "{unknowns:?} level {level}, {sweeps} sweeps, backward {backward}"
                    );
                }
                for threads in 1..=5 {
                    let mut x = x0.clone();
                    ordered.sweeps_spread(&b, &mut x, sweeps, backward, |region| {
                        std::thread::scope(|s| {
                            for t in 0..threads {
                                s.spawn(move || region(t, threads));
                            }
                        });
                    });
                    assert_eq!(
                        bits(&x),
                        bits(&strided),
                        "{unknowns:?} level {level}, {sweeps} sweeps, backward {backward}, \
                         spread on {threads} threads"
                    );
                    spread += 1;
                }
                checked += 1;
            }
        }
    }
    // A refill with new values of the same pattern equals a fresh build.
    let (rho2, mu2) = coefficients(&g);
    let mu2: Vec<f64> = mu2.iter().map(|m| 3.0 * m).collect();
    let op2 = CompositeViscous::new(&g, &mu2, Some((&rho2, 2e-3)));
    let c = Colouring::greedy(&op.matrix);
    let mut refilled = ColourOrdered::new(&c, &op.matrix);
    refilled.refill(&op2.matrix);
    let fresh = ColourOrdered::new(&c, &op2.matrix);
    let b = random_vec(op.matrix.nrows(), 900);
    let (mut x1, mut x2) = (vec![0.0; b.len()], vec![0.0; b.len()]);
    refilled.sweeps(&b, &mut x1, 2, false);
    fresh.sweeps(&b, &mut x2, 2, false);
    assert_eq!(bits(&x1), bits(&x2));
    assert!(checked >= 8, "{checked} level/sweep cases");
    assert!(spread >= 40, "{spread} level/sweep/thread cases spread");
    assert!(parallel > 0, "no colour is swept in parallel");
}

#[test]
fn multicolour_solve_is_the_same_on_one_and_two_threads() {
    let (g, op) = large_viscous_case();
    let c = Colouring::greedy(&op.matrix);
    let ordered = ColourOrdered::new(&c, &op.matrix);
    let largest = (0..c.colours())
        .map(|k| ordered.colour_entries(k))
        .max()
        .unwrap();
    assert!(
        largest >= PARALLEL_ENTRIES,
        "the parallel path is exercised ({largest} entries)"
    );
    let b = op.rhs(&random_vec(g.velocity_len(), 501));
    let runs = in_pools(&[1, 2], || {
        let options = MultigridOptions {
            smoother: Smoother::Multicolour,
            ..Default::default()
        };
        let mg = CompositeMultigrid::new(&g, &op.matrix, Unknowns::FaceVelocity, options);
        let mut x = vec![0.0; b.len()];
        let stats = mg.solve(&op.matrix, &b, &mut x, 1e-10, 200);
        assert!(stats.converged, "{stats:?}");
        (stats.iterations, bits(&x))
    });
    println!(
        "{} unknowns, {} iterations on 1 and 2 threads",
        g.velocity_len(),
        runs[0].0
    );
    assert_eq!(runs[0], runs[1]);
}

#[test]
fn envelope_cholesky_equals_faer_on_the_coarsest_levels() {
    let (g, op) = large_viscous_case();
    let rho = coefficients(&g).0;
    let pop = CompositePressure::new(&g, &rho);
    for (a, unknowns, options) in [
        (
            &op.matrix,
            Unknowns::FaceVelocity,
            MultigridOptions::default(),
        ),
        (&pop.matrix, Unknowns::Cells, pressure_options()),
    ] {
        let mg = CompositeMultigrid::new(&g, a, unknowns, options);
        let ops = mg.preconditioner().operators();
        // Every level up to a few thousand unknowns (the coarsest included).
        for a in ops.iter().filter(|a| a.nrows() <= 5000) {
            let n = a.nrows();
            let mut b = random_vec(n, 502);
            let null = options.constant_null_space;
            if null {
                let m = b.iter().sum::<f64>() / n as f64;
                b.iter_mut().for_each(|v| *v -= m);
            }
            let f = EnvelopeCholesky::new(a, null);
            let mut x = vec![0.0; n];
            f.solve(&b, &mut x);
            let mut xd = if null {
                direct::solve_constant_null_space(a, &b).unwrap()
            } else {
                direct::solve_spd(a, &b).unwrap()
            };
            if null {
                let m = xd.iter().sum::<f64>() / n as f64;
                xd.iter_mut().for_each(|v| *v -= m);
            }
            let err = rel_diff(&x, &xd);
            println!(
                "{unknowns:?}: {n} unknowns, envelope {} of {} dense entries, vs faer {err:.1e}",
                f.stored(),
                n * (n + 1) / 2
            );
            assert!(err <= 1e-10, "{unknowns:?} n = {n}: {err:e}");
            if n >= 500 {
                assert!(f.stored() < n * (n + 1) / 4, "the envelope is sparse");
            }
        }
    }
}

#[test]
fn unknown_starts_give_every_part_the_unknowns_of_its_leaves() {
    let mut checked = 0;
    for case in cases() {
        for seed in 0..2u64 {
            let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 600 + seed);
            let g = grid(&case, &forest);
            for parts in 1..=4 {
                let leaves = Partition::by_cells(&forest, parts);
                let cells = unknown_starts(&g, &leaves, Unknowns::Cells);
                let faces = unknown_starts(&g, &leaves, Unknowns::FaceVelocity);
                assert_eq!((cells[0], cells[parts]), (0, g.cell_count()));
                assert_eq!((faces[0], faces[parts]), (0, g.velocity_len()));
                for p in 0..parts {
                    // A cell of part p lies inside one of part p's leaf blocks.
                    for k in cells[p]..cells[p + 1] {
                        let x = g.cell_centre(k);
                        let inside = leaves.range(p).any(|leaf| {
                            let b = forest.geometry(BlockId(leaf));
                            let lo = b.cell_lo(IVec([0, 0]));
                            (0..2).all(|a| {
                                let hi = lo[a] + b.n as f64 * b.dx[a];
                                lo[a] < x[a] && x[a] < hi
                            })
                        });
                        assert!(
                            inside,
                            "{}: cell {k} is not in a leaf of part {p}",
                            case.name
                        );
                    }
                    // A face of part p separates at least one cell of part p.
                    let own = cells[p]..cells[p + 1];
                    for (f, face) in g.faces()[faces[p]..faces[p + 1]].iter().enumerate() {
                        assert!(
                            own.contains(&face.minus) || own.contains(&face.plus),
                            "{}: face {} of part {p} touches no cell of it",
                            case.name,
                            faces[p] + f
                        );
                    }
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, cases().len() * 2 * 4);
}

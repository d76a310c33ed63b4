//! Ghost filling: the optimised fill equals the brute-force fill from a uniform
//! composite, linear fields are reproduced exactly where the limiter is inactive,
//! mirror images carry the component's parity, and the result is byte-identical for
//! 1 and 2 threads.

mod mesh_common;

use mesh_common::{
    axisymmetric, cartesian_periodic, cube, field, random_field, random_forest, runner,
};
use onsager_runtime::mesh::ghost::ghost_region;
use onsager_runtime::mesh::index::neighbour_offsets;
use onsager_runtime::mesh::reference::fill_ghosts_reference;
use onsager_runtime::mesh::{fill_ghosts, BlockData, BlockKey, Forest, IVec, Parity};
use proptest::prelude::*;

/// Largest |fast − reference| over every ghost cell of `comps`.
fn max_ghost_difference<const D: usize>(
    f: &Forest<D>,
    a: &[BlockData<D>],
    b: &[BlockData<D>],
    comps: &[(usize, Parity)],
) -> f64 {
    let mut worst: f64 = 0.0;
    for (x, y) in a.iter().zip(b) {
        for off in neighbour_offsets::<D>() {
            for c in ghost_region(f.layout(), off).iter() {
                for &(comp, _) in comps {
                    worst = worst.max((x.get(comp, c) - y.get(comp, c)).abs());
                }
            }
        }
    }
    worst
}

#[test]
fn ghost_fill_equals_the_uniform_composite_reference_2d() {
    // Values in [0, 1); the two fills differ only in summation order: 1e-13 absolute.
    runner(16)
        .run(
            &(any::<u64>(), 1usize..5, 0usize..3),
            |(seed, steps, kind)| {
                let domain = if kind == 0 {
                    cartesian_periodic()
                } else {
                    axisymmetric()
                };
                let n = if kind == 2 { 8 } else { 4 };
                let f = random_forest(domain, [3, 4], n, 3, steps, seed);
                let mut data = random_field(&f, 2, seed ^ 0x5eed);
                let comps = [(0, Parity::EVEN), (1, Parity::odd_across(0))];
                let reference = fill_ghosts_reference(&f, &data, &comps);
                fill_ghosts(&f, &mut data, &comps);
                let d = max_ghost_difference(&f, &data, &reference, &comps);
                prop_assert!(d < 1e-13, "max difference {d}");
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn ghost_fill_equals_the_uniform_composite_reference_3d() {
    runner(4)
        .run(&(any::<u64>(), 1usize..3), |(seed, steps)| {
            let f = random_forest(cube(), [1, 1, 2], 4, 2, steps, seed);
            let mut data = random_field(&f, 1, seed);
            let comps = [(0, Parity::odd_across(1))];
            let reference = fill_ghosts_reference(&f, &data, &comps);
            fill_ghosts(&f, &mut data, &comps);
            let d = max_ghost_difference(&f, &data, &reference, &comps);
            prop_assert!(d < 1e-13, "max difference {d}");
            Ok(())
        })
        .unwrap();
}

#[test]
fn mirror_ghosts_carry_the_parity_at_the_axis_and_walls() {
    let f = random_forest(axisymmetric(), [3, 4], 4, 2, 3, 5);
    let mut data = random_field(&f, 2, 6);
    fill_ghosts(
        &f,
        &mut data,
        &[(0, Parity::EVEN), (1, Parity::odd_across(0))],
    );
    let n = f.layout().n as i64;
    let mut checked = 0;
    for id in f.ids() {
        let k = f.key(id);
        let b = &data[id.0];
        if k.coords.0[0] == 0 {
            for j in 0..n {
                for g in 0..2 {
                    let (ghost, image) = (IVec([-1 - g, j]), IVec([g, j]));
                    assert_eq!(b.get(0, ghost), b.get(0, image));
                    assert_eq!(b.get(1, ghost), -b.get(1, image));
                    checked += 1;
                }
            }
        }
        if k.coords.0[1] == f.blocks_per_axis(k.level).0[1] - 1 {
            for i in 0..n {
                // The top wall is normal to z: both components even there.
                assert_eq!(b.get(1, IVec([i, n])), b.get(1, IVec([i, n - 1])));
                assert_eq!(b.get(0, IVec([i, n + 1])), b.get(0, IVec([i, n - 2])));
            }
        }
    }
    assert!(checked > 0);
}

/// Whether global cell `g` of `level` and the stencil of the coarse cell it would
/// be interpolated from lie inside the domain (mirror images are not linear).
fn stencil_inside<const D: usize>(f: &Forest<D>, level: u8, g: IVec<D>) -> bool {
    let inside = |lev: u8, c: IVec<D>| {
        let e = f.cells_per_axis(lev);
        (0..D).all(|a| (0..e.0[a]).contains(&c.0[a]))
    };
    if !inside(level, g) {
        return false;
    }
    let n = f.layout().n as i64;
    let key = BlockKey {
        level,
        coords: g.map(|x| x.div_euclid(n)),
    };
    match f.covering(&key) {
        Some(id) if f.key(id).level < level => {
            let m = f.key(id).level;
            let c = g.coarsen((level - m) as u32);
            (0..D).all(|a| inside(m, c + IVec::unit(a, 1)) && inside(m, c + IVec::unit(a, -1)))
        }
        _ => true,
    }
}

#[test]
fn linear_fields_are_reproduced_by_coarse_fine_ghosts() {
    // Cell averages of u = 1 + 0.03 r − 0.02 z are u at the volume centroid, in
    // either geometry; every ghost whose stencil stays in the domain is exact.
    let u = |x: [f64; 2]| 1.0 + 0.03 * x[0] - 0.02 * x[1];
    for (domain, seed) in [
        (axisymmetric(), 1u64),
        (axisymmetric(), 2),
        (cartesian_periodic(), 3),
    ] {
        let geometry = domain.geometry;
        let f = random_forest(domain, [3, 4], 4, 3, 4, seed);
        let mut data = field(&f, 1, |_, _, _, centroid| u(centroid));
        fill_ghosts(&f, &mut data, &[(0, Parity::EVEN)]);
        let n = f.layout().n as i64;
        let mut coarse_fine = 0;
        for id in f.ids() {
            let k = f.key(id);
            let geom = f.geometry(id);
            for off in neighbour_offsets::<2>() {
                for c in ghost_region(f.layout(), off).iter() {
                    let g = k.coords * n + c;
                    if !stencil_inside(&f, k.level, g) {
                        continue;
                    }
                    let expect = u(geometry.centroid(geom.cell_lo(c), geom.cell_hi(c)));
                    let got = data[id.0].get(0, c);
                    assert!(
                        (got - expect).abs() < 1e-12,
                        "{k:?} {c:?}: {got} vs {expect}"
                    );
                    let nb = f.covering(&BlockKey {
                        level: k.level,
                        coords: g.map(|x| x.div_euclid(n)),
                    });
                    if nb.is_none_or(|j| f.key(j).level != k.level) {
                        coarse_fine += 1;
                    }
                }
            }
        }
        assert!(coarse_fine > 0, "the forest has coarse–fine ghosts");
    }
}

/// Every value of every block as bits.
fn bits<const D: usize>(data: &[BlockData<D>]) -> Vec<u64> {
    data.iter()
        .flat_map(|b| b.as_slice().iter().map(|v| v.to_bits()))
        .collect()
}

#[test]
fn ghost_fill_is_identical_for_one_and_two_threads() {
    for (n, max_level) in [(4usize, 2u8), (4, 3), (8, 2), (16, 2)] {
        let f = random_forest(
            axisymmetric(),
            [3, 4],
            n,
            max_level,
            4,
            n as u64 + max_level as u64,
        );
        let base = random_field(&f, 2, 99);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut d = base.clone();
            pool.install(|| {
                fill_ghosts(&f, &mut d, &[(0, Parity::EVEN), (1, Parity::odd_across(0))])
            });
            bits(&d)
        };
        assert_eq!(run(1), run(2), "n = {n}, max level {max_level}");
    }
}

#[test]
fn the_block_fill_equals_cell_by_cell_composite_ghost_values_bitwise() {
    // The fill's same-level copies and memoised reconstructions against one
    // `Composite::ghost_value` call per ghost cell.
    use onsager_runtime::mesh::Composite;
    let f = random_forest(axisymmetric(), [3, 4], 4, 3, 4, 77);
    let mut data = random_field(&f, 2, 78);
    let comps = [(0, Parity::EVEN), (1, Parity::odd_across(0))];
    let plain = data.clone();
    fill_ghosts(&f, &mut data, &comps);
    let composite = Composite::new(&f, &plain);
    let n = f.layout().n as i64;
    for id in f.ids() {
        let k = f.key(id);
        for off in neighbour_offsets::<2>() {
            for c in ghost_region(f.layout(), off).iter() {
                for &(comp, parity) in &comps {
                    let want = composite.ghost_value(comp, parity, k.level, k.coords * n + c);
                    assert_eq!(data[id.0].get(comp, c).to_bits(), want.to_bits());
                }
            }
        }
    }
}

/// One part's fill by [`GhostPlan::for_leaves`] from its own leaves and a halo that
/// holds the listed cells only (every other halo value NaN): the owned blocks after
/// the fill, as the distributed fill sees them.
fn local_fill<const D: usize>(
    f: &Forest<D>,
    plain: &[BlockData<D>],
    owned: std::ops::Range<usize>,
    comps: &[(usize, Parity)],
) -> Vec<BlockData<D>> {
    use onsager_runtime::mesh::GhostPlan;
    let local = GhostPlan::for_leaves(f, owned.clone());
    let mut slots: Vec<BlockData<D>> = plain[owned.clone()].to_vec();
    for (leaf, cells) in &local.halo {
        assert!(!owned.contains(leaf), "a halo leaf is not owned");
        let mut b = plain[*leaf].clone();
        b.as_mut_slice().fill(f64::NAN);
        for &(k, _) in comps {
            for &o in cells {
                b.component_mut(k)[o as usize] = plain[*leaf].component(k)[o as usize];
            }
        }
        slots.push(b);
    }
    for (i, leaf) in owned.clone().enumerate() {
        assert_eq!(local.slot(leaf), Some(i));
    }
    local.plan.fill(&mut slots, comps, &mut Vec::new());
    slots.truncate(owned.len());
    slots
}

#[test]
fn per_part_plans_with_their_halo_cells_fill_as_the_whole_forest_bitwise() {
    // Parts of 1–4 contiguous leaf ranges over random adapted forests (2:1 balanced,
    // axis, walls and periodic sides), and a 3D forest: every value of every owned
    // block after the part's fill equals the serial fill's, ghosts and interior.
    use onsager_runtime::mesh::Partition;
    let comps = [(0, Parity::EVEN), (1, Parity::odd_across(0))];
    let cases_2d = [
        random_forest(axisymmetric(), [3, 4], 4, 3, 4, 31),
        random_forest(cartesian_periodic(), [3, 4], 4, 2, 3, 32),
        Forest::uniform(
            cartesian_periodic(),
            [3, 2],
            onsager_runtime::mesh::BlockLayout::new(4),
            1,
        )
        .unwrap(),
    ];
    for (case, f) in cases_2d.iter().enumerate() {
        let mut plain = random_field(f, 2, 40 + case as u64);
        for b in &mut plain {
            // Ghosts start as a value no fill produces.
            for off in neighbour_offsets::<2>() {
                for c in ghost_region(f.layout(), off).iter() {
                    b.set(0, c, -7.0);
                    b.set(1, c, -7.0);
                }
            }
        }
        let mut serial = plain.clone();
        fill_ghosts(f, &mut serial, &comps);
        for parts in 1..=4 {
            let partition = Partition::by_cells(f, parts);
            for p in 0..parts {
                let owned = partition.range(p);
                let got = local_fill(f, &plain, owned.clone(), &comps);
                for (i, leaf) in owned.clone().enumerate() {
                    assert_eq!(
                        bits(&got[i..i + 1]),
                        bits(&serial[leaf..leaf + 1]),
                        "case {case}, {parts} parts, part {p}, leaf {leaf}"
                    );
                }
            }
        }
    }
    let f = random_forest(cube(), [2, 2, 2], 4, 2, 2, 33);
    let plain = random_field(&f, 2, 34);
    let mut serial = plain.clone();
    fill_ghosts(&f, &mut serial, &comps);
    let partition = Partition::by_cells(&f, 3);
    for p in 0..3 {
        let owned = partition.range(p);
        let got = local_fill(&f, &plain, owned.clone(), &comps);
        assert_eq!(bits(&got), bits(&serial[owned]), "3D part {p}");
    }
}

/// Ghosts of components `comps` set to a value no fill produces.
fn poison_ghosts<const D: usize>(f: &Forest<D>, data: &mut [BlockData<D>], ncomp: usize) {
    for b in data {
        for off in neighbour_offsets::<D>() {
            for c in ghost_region(f.layout(), off).iter() {
                for k in 0..ncomp {
                    b.set(k, c, -7.0);
                }
            }
        }
    }
}

/// [`GhostPlan::fill_each`] on `plan`: the blocks after the fill and, per block,
/// the bits of the block as the per-block computation received it.
fn fused_fill<const D: usize>(
    plan: &onsager_runtime::mesh::GhostPlan<D>,
    data: &[BlockData<D>],
    comps: &[(usize, Parity)],
) -> (Vec<BlockData<D>>, Vec<Vec<u64>>) {
    use rayon::prelude::*;
    let mut d = data.to_vec();
    let mut seen = vec![Vec::new(); d.len()];
    plan.fill_each(&mut d, comps, seen.par_iter_mut(), |block, out| {
        *out = bits(std::slice::from_ref(block));
    });
    (d, seen)
}

#[test]
fn the_fused_fill_equals_the_two_pass_fill_bitwise_and_hands_over_filled_blocks() {
    // Uniform and adapted (coarse–fine ghosts: means of finer cells, sub-cell averages
    // of coarser reconstructions), periodic Cartesian and axisymmetric (axis and
    // walls: mirror images with the parities), 2D and 3D; components in an order
    // that is not their own, scalars and vector components odd across their axis.
    use onsager_runtime::mesh::{fill_ghosts_cellwise, BlockLayout, GhostPlan};
    let comps = [
        (2, Parity::odd_across(1)),
        (0, Parity::EVEN),
        (1, Parity::odd_across(0)),
    ];
    let cases_2d = [
        Forest::uniform(cartesian_periodic(), [3, 2], BlockLayout::new(4), 1).unwrap(),
        Forest::uniform(axisymmetric(), [3, 4], BlockLayout::new(6), 0).unwrap(),
        Forest::uniform(cartesian_periodic(), [1, 1], BlockLayout::new(4), 0).unwrap(),
        random_forest(axisymmetric(), [3, 4], 4, 3, 4, 51),
        random_forest(cartesian_periodic(), [3, 4], 4, 2, 3, 52),
        random_forest(axisymmetric(), [2, 3], 8, 2, 3, 53),
    ];
    for (case, f) in cases_2d.iter().enumerate() {
        let mut plain = random_field(f, 3, 60 + case as u64);
        poison_ghosts(f, &mut plain, 3);
        let plan = GhostPlan::new(f);
        let mut two_pass = plain.clone();
        plan.fill(&mut two_pass, &comps, &mut Vec::new());
        let mut cellwise = plain.clone();
        fill_ghosts_cellwise(f, &mut cellwise, &comps);
        assert_eq!(bits(&two_pass), bits(&cellwise), "case {case}: the twins");
        let levels: std::collections::BTreeSet<u8> = f.leaves().iter().map(|k| k.level).collect();
        assert_eq!(
            levels.len() > 1,
            case >= 3,
            "case {case}: adapted or uniform"
        );
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (fused, seen) = pool.install(|| fused_fill(&plan, &plain, &comps));
            assert_eq!(
                bits(&fused),
                bits(&two_pass),
                "case {case}, {threads} threads: the fused fill"
            );
            for (i, s) in seen.iter().enumerate() {
                assert_eq!(
                    *s,
                    bits(&two_pass[i..i + 1]),
                    "case {case}, {threads} threads: block {i} handed over unfilled"
                );
            }
        }
    }
    let f = random_forest(cube(), [2, 2, 2], 4, 2, 2, 54);
    let mut plain = random_field(&f, 3, 70);
    poison_ghosts(&f, &mut plain, 3);
    let plan = GhostPlan::new(&f);
    let mut two_pass = plain.clone();
    plan.fill(&mut two_pass, &comps, &mut Vec::new());
    let (fused, _) = fused_fill(&plan, &plain, &comps);
    assert_eq!(bits(&fused), bits(&two_pass), "3D");
}

#[test]
fn the_fused_fill_of_a_part_equals_its_two_pass_fill_bitwise() {
    // The plan of one part over its slots (owned leaves, then the halo), as the
    // distributed fill runs it.
    use onsager_runtime::mesh::GhostPlan;
    let comps = [(0, Parity::EVEN), (1, Parity::odd_across(0))];
    let f = random_forest(axisymmetric(), [3, 4], 4, 3, 4, 81);
    let plain = random_field(&f, 2, 82);
    for owned in [0..f.len() / 2, f.len() / 3..f.len()] {
        let local = GhostPlan::for_leaves(&f, owned.clone());
        let mut slots: Vec<BlockData<2>> = plain[owned.clone()].to_vec();
        slots.extend(local.halo.iter().map(|(leaf, _)| plain[*leaf].clone()));
        let mut two_pass = slots.clone();
        local.plan.fill(&mut two_pass, &comps, &mut Vec::new());
        let (fused, _) = fused_fill(&local.plan, &slots, &comps);
        assert_eq!(bits(&fused), bits(&two_pass), "owned {owned:?}");
    }
}

/// `data` with, block by block, the cells of `reach(i)` taken from `filled` and the
/// others kept: what a fill restricted to `reach` must leave.
fn expected_restricted<const D: usize>(
    f: &Forest<D>,
    data: &[BlockData<D>],
    filled: &[BlockData<D>],
    reach: &impl Fn(usize) -> onsager_runtime::mesh::GhostReach,
) -> Vec<BlockData<D>> {
    let layout = f.layout();
    let mut out = data.to_vec();
    for (i, (o, full)) in out.iter_mut().zip(filled).enumerate() {
        for c in layout.with_ghosts().iter() {
            if reach(i).contains(layout, c) {
                for k in 0..o.ncomp() {
                    o.set(k, c, full.get(k, c));
                }
            }
        }
    }
    out
}

#[test]
fn restricted_plans_fill_their_reach_as_the_full_plan_and_leave_the_rest_bitwise() {
    // A restricted plan is the full plan's recipes for the ghosts of the reach: on
    // uniform and adapted forests (coarse–fine means and sub-cell averages among
    // the kept ghosts), periodic Cartesian and axisymmetric (mirrors), 2D and 3D,
    // both fills, one and two threads; every ghost outside the reach keeps its
    // poison.
    use onsager_runtime::mesh::{BlockLayout, GhostPlan, GhostReach};
    let reaches = [
        GhostReach::NONE,
        GhostReach {
            width: 1,
            corners: false,
        },
        GhostReach {
            width: 1,
            corners: true,
        },
        GhostReach {
            width: 2,
            corners: false,
        },
        GhostReach::FULL,
    ];
    // Ghost cells of a block of n² in each reach: none, the four sides, with the
    // four corners, two layers of sides, the whole ring.
    let n = 6usize;
    let layout = BlockLayout::<2>::new(n);
    let counts: Vec<usize> = reaches
        .iter()
        .map(|r| {
            layout
                .with_ghosts()
                .iter()
                .filter(|&c| r.contains(layout, c))
                .count()
                - n * n
        })
        .collect();
    assert_eq!(
        counts,
        [0, 4 * n, 4 * n + 4, 8 * n, (n + 4) * (n + 4) - n * n]
    );
    let comps = [
        (2, Parity::odd_across(1)),
        (0, Parity::EVEN),
        (1, Parity::odd_across(0)),
    ];
    fn check<const D: usize>(
        case: &str,
        f: &Forest<D>,
        seed: u64,
        reaches: &[GhostReach],
        comps: &[(usize, Parity)],
    ) {
        let mut plain = random_field(f, 3, seed);
        poison_ghosts(f, &mut plain, 3);
        let plan = GhostPlan::new(f);
        assert_eq!(plan.clone().id(), plan.id(), "a clone is the same plan");
        let mut full = plain.clone();
        plan.fill(&mut full, comps, &mut Vec::new());
        // One reach for every block, then a different one block by block.
        let choices: Vec<Vec<GhostReach>> = reaches
            .iter()
            .map(|&r| vec![r; f.len()])
            .chain(std::iter::once(
                (0..f.len()).map(|i| reaches[i % reaches.len()]).collect(),
            ))
            .collect();
        for (j, choice) in choices.iter().enumerate() {
            let reach = |i: usize| choice[i];
            let restricted = plan.restricted(reach);
            assert_ne!(restricted.id(), plan.id(), "a restricted plan is another");
            let expected = expected_restricted(f, &plain, &full, &reach);
            let mut two_pass = plain.clone();
            restricted.fill(&mut two_pass, comps, &mut Vec::new());
            assert_eq!(
                bits(&two_pass),
                bits(&expected),
                "{case}, choice {j}: two-pass"
            );
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let (fused, seen) = pool.install(|| fused_fill(&restricted, &plain, comps));
                assert_eq!(
                    bits(&fused),
                    bits(&expected),
                    "{case}, choice {j}, {threads} threads: fused"
                );
                for (i, s) in seen.iter().enumerate() {
                    assert_eq!(
                        *s,
                        bits(&expected[i..i + 1]),
                        "{case}, choice {j}, {threads} threads: block {i} handed over"
                    );
                }
            }
        }
    }
    let uniform = |d, b| Forest::uniform(d, b, BlockLayout::new(n), 1).unwrap();
    check(
        "uniform periodic",
        &uniform(cartesian_periodic(), [3, 2]),
        91,
        &reaches,
        &comps,
    );
    check(
        "uniform axisymmetric",
        &uniform(axisymmetric(), [2, 3]),
        92,
        &reaches,
        &comps,
    );
    let adapted = random_forest(axisymmetric(), [3, 4], 4, 3, 4, 93);
    let levels: std::collections::BTreeSet<u8> = adapted.leaves().iter().map(|k| k.level).collect();
    assert!(levels.len() > 1, "an adapted forest");
    check("adapted axisymmetric", &adapted, 94, &reaches, &comps);
    let adapted = random_forest(cartesian_periodic(), [3, 4], 8, 2, 3, 95);
    check("adapted periodic", &adapted, 96, &reaches, &comps);
    let cube_forest = random_forest(cube(), [2, 2, 2], 4, 2, 2, 97);
    check("adapted 3D", &cube_forest, 98, &reaches, &comps);
}

//! The index algebra and the block forest: Morton keys, 2:1 balance, exact tiling,
//! symmetric neighbours equal to a brute-force search, coarse–fine faces.

mod mesh_common;

use mesh_common::{axisymmetric, cartesian_periodic, cube, random_forest, runner};
use onsager_runtime::mesh::index::{morton_decode, morton_encode, neighbour_offsets};
use onsager_runtime::mesh::reference::face_neighbour_reference;
use onsager_runtime::mesh::{
    BlockId, BlockLayout, Domain, Face, Forest, IBox, IVec, Mark, Neighbour, Side,
};
use proptest::prelude::*;

#[test]
fn morton_keys_interleave_bits() {
    assert_eq!(morton_encode([1u32, 0]), 0b01);
    assert_eq!(morton_encode([0u32, 1]), 0b10);
    assert_eq!(morton_encode([2u32, 1]), 0b0110);
    assert_eq!(morton_encode([3u32, 3]), 0b1111);
    assert_eq!(morton_encode([1u32, 1, 1]), 0b111);
    assert_eq!(morton_encode([0u32, 0, 2]), 0b100000);
    for c in IBox::<3>::cube(0, 9).iter() {
        let u = c.0.map(|x| (x * 7919) as u32);
        assert_eq!(morton_decode::<3>(morton_encode(u)), u);
    }
}

#[test]
fn box_iteration_is_axis_zero_fastest_and_matches_linear_index() {
    let b = IBox::new(IVec([-1, 2]), IVec([1, 5]));
    let pts: Vec<_> = b.iter().collect();
    assert_eq!(pts.len(), 6);
    assert_eq!(pts[0], IVec([-1, 2]));
    assert_eq!(pts[1], IVec([0, 2]));
    assert_eq!(pts[2], IVec([-1, 3]));
    for (i, p) in pts.iter().enumerate() {
        assert_eq!(b.linear_index(*p), i);
    }
    assert_eq!(neighbour_offsets::<2>().len(), 8);
    assert_eq!(neighbour_offsets::<3>().len(), 26);
    let c = IVec([5i64, -3]);
    for k in 0..4 {
        assert_eq!(c.child(k).parent(), c);
        assert_eq!(c.child(k).child_index(), k);
    }
}

/// The total volume of the leaves' cells against the domain's closed form.
fn leaf_volume<const D: usize>(f: &Forest<D>) -> f64 {
    f.ids()
        .map(|id| {
            let g = f.geometry(id);
            f.layout()
                .interior()
                .iter()
                .map(|c| g.cell_volume(c))
                .sum::<f64>()
        })
        .sum()
}

fn check_forest<const D: usize>(f: &Forest<D>, exact_volume: f64) -> Result<(), TestCaseError> {
    f.check_invariants().map_err(TestCaseError::fail)?;
    prop_assert!(f.leaves().windows(2).all(|w| w[0] < w[1]), "Morton order");
    let v = leaf_volume(f);
    prop_assert!(
        ((v - exact_volume) / exact_volume).abs() < 1e-13,
        "volume {v} vs {exact_volume}"
    );
    for id in f.ids() {
        for face in Face::all::<D>() {
            let nb = f.face_neighbour(id, face);
            prop_assert_eq!(
                &nb,
                &face_neighbour_reference(f, id, face),
                "leaf {:?} face {:?}",
                f.key(id),
                face
            );
            let back = |j: BlockId| f.face_neighbour(j, face.opposite());
            match nb {
                Neighbour::Boundary(_) => {}
                Neighbour::Same(j) => prop_assert_eq!(back(j), Neighbour::Same(id)),
                Neighbour::Coarser(j) => match back(j) {
                    Neighbour::Finer(ids) => prop_assert!(ids.contains(&id)),
                    other => prop_assert!(false, "coarse side sees {other:?}"),
                },
                Neighbour::Finer(ids) => {
                    prop_assert_eq!(ids.len(), 1 << (D - 1));
                    for j in ids {
                        prop_assert_eq!(back(j), Neighbour::Coarser(id));
                    }
                }
            }
        }
    }
    Ok(())
}

#[test]
fn random_adaptation_keeps_invariants_2d() {
    runner(24)
        .run(
            &(any::<u64>(), 1usize..6, any::<bool>()),
            |(seed, steps, axi)| {
                let (domain, exact): (Domain<2>, f64) = if axi {
                    (axisymmetric(), 0.5 * 60.0 * 60.0 * 80.0)
                } else {
                    (cartesian_periodic(), 60.0 * 80.0)
                };
                let f = random_forest(domain, [3, 4], 4, 4, steps, seed);
                check_forest(&f, exact)
            },
        )
        .unwrap();
}

#[test]
fn random_adaptation_keeps_invariants_3d() {
    runner(8)
        .run(&(any::<u64>(), 1usize..4), |(seed, steps)| {
            let f = random_forest(cube(), [1, 1, 2], 4, 3, steps, seed);
            check_forest(&f, 2.0)
        })
        .unwrap();
}

#[test]
fn refining_everything_then_coarsening_everything_restores_the_forest() {
    let f0 = random_forest(axisymmetric(), [3, 4], 4, 2, 3, 11);
    let f1 = f0.adapt(&vec![Mark::Refine; f0.len()]);
    assert_eq!(f1.len(), 4 * f0.len());
    let f2 = f1.adapt(&vec![Mark::Coarsen; f1.len()]);
    // Coarsening may only undo the refinement: a balanced forest stays balanced and
    // every family of f1 came from a leaf of f0.
    assert_eq!(f2, f0);
}

#[test]
fn balance_refines_neighbours_of_a_deep_refinement() {
    let mut f = Forest::uniform(axisymmetric(), [3, 4], BlockLayout::new(4), 0).unwrap();
    // Refine the leaf at the axis, bottom, three times: the neighbours follow.
    for _ in 0..3 {
        let marks: Vec<Mark> = f
            .leaves()
            .iter()
            .map(|k| {
                if k.coords == IVec([0, 0]) {
                    Mark::Refine
                } else {
                    Mark::Keep
                }
            })
            .collect();
        f = f.adapt(&marks);
        f.check_invariants().unwrap();
    }
    assert_eq!(f.max_level(), 3);
    // The corner neighbour of the deepest leaf is at level ≥ 2.
    let deep = f
        .find(&onsager_runtime::mesh::BlockKey {
            level: 3,
            coords: IVec([0, 0]),
        })
        .unwrap();
    assert_eq!(f.key(deep).level, 3);
    let root_corner = f.covering(&onsager_runtime::mesh::BlockKey {
        level: 3,
        coords: IVec([1, 1]),
    });
    assert!(root_corner.is_some_and(|id| f.key(id).level >= 2));
}

#[test]
fn coarse_fine_faces_tile_each_coarse_face() {
    for (domain, seed) in [(axisymmetric(), 3u64), (cartesian_periodic(), 4)] {
        let f = random_forest(domain, [3, 4], 4, 3, 4, seed);
        let faces = f.coarse_fine_faces();
        assert!(!faces.is_empty());
        for cf in &faces {
            let cg = f.geometry(cf.coarse);
            let a = cf.face.axis;
            let mut c_face_cell = cf.coarse_cell;
            if cf.face.side == Side::Hi {
                c_face_cell.0[a] += 1;
            }
            let coarse_area = cg.face_area(c_face_cell, a);
            assert_eq!(cf.fine.len(), 2);
            let mut fine_area = 0.0;
            for &(fid, cell) in &cf.fine {
                assert_eq!(f.key(fid).level, f.key(cf.coarse).level + 1);
                assert!(f.layout().interior().contains(cell));
                let fg = f.geometry(fid);
                let mut ff = cell;
                if cf.face.side == Side::Lo {
                    ff.0[a] += 1;
                }
                fine_area += fg.face_area(ff, a);
                // The fine cell lies across the coarse face, within its extent
                // (up to a periodic shift along axis 0 of the periodic domain).
                let (clo, chi) = (cg.cell_lo(cf.coarse_cell), cg.cell_hi(cf.coarse_cell));
                let (flo, fhi) = (fg.cell_lo(cell), fg.cell_hi(cell));
                for b in 0..2 {
                    if b != a {
                        assert!(flo[b] >= clo[b] && fhi[b] <= chi[b]);
                    }
                }
                let plane = if cf.face.side == Side::Hi {
                    chi[a]
                } else {
                    clo[a]
                };
                let touching = if cf.face.side == Side::Hi {
                    flo[a]
                } else {
                    fhi[a]
                };
                let period = f.domain().hi[a] - f.domain().lo[a];
                let d = (touching - plane).abs();
                assert!(d < 1e-12 || (d - period).abs() < 1e-12);
            }
            assert!(((fine_area - coarse_area) / coarse_area).abs() < 1e-14);
        }
    }
}

#[test]
fn partition_is_contiguous_and_covers_the_leaves() {
    // Every leaf has the same cells, so the cell-weighted cut is the equal one.
    let f = random_forest(axisymmetric(), [3, 4], 4, 3, 4, 9);
    let partition = onsager_runtime::mesh::Partition::by_cells(&f, 5);
    let parts = partition.ranges();
    assert_eq!(parts[0].start, 0);
    assert_eq!(parts[4].end, f.len());
    for w in parts.windows(2) {
        assert_eq!(w[0].end, w[1].start);
        assert!(w[0].len().abs_diff(w[1].len()) <= 1);
    }
}

#[test]
fn bad_domains_are_rejected_with_a_reason() {
    let mut d = axisymmetric();
    d.boundaries[1][0] = onsager_runtime::mesh::Boundary::Periodic;
    let e = Forest::uniform(d, [3, 4], BlockLayout::new(4), 0).unwrap_err();
    assert_eq!(e.to_string(), "axis 1 is periodic on one side only");
    let mut d = axisymmetric();
    d.lo[0] = 1.0;
    let e = Forest::uniform(d, [3, 4], BlockLayout::new(4), 0).unwrap_err();
    assert!(e.to_string().contains("symmetry axis"));
}

#[test]
fn key_order_equals_root_then_morton_then_level() {
    use onsager_runtime::mesh::BlockKey;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
    let slow = |k: &BlockKey<3>| {
        let r = k.root_coords();
        (r.0[2], r.0[1], r.0[0], k.morton(), k.level)
    };
    for _ in 0..20000 {
        let key = |rng: &mut rand_chacha::ChaCha8Rng| {
            let level = rng.gen_range(0..6u8);
            let coords = IVec([0; 3].map(|_| rng.gen_range(0..(2i64 << level))));
            BlockKey { level, coords }
        };
        let (a, b) = (key(&mut rng), key(&mut rng));
        assert_eq!(a.cmp(&b), slow(&a).cmp(&slow(&b)), "{a:?} vs {b:?}");
    }
}

#[test]
fn every_fine_face_on_a_coarse_neighbour_is_listed_once() {
    // From the fine side: each fine boundary cell whose face neighbour is coarser
    // appears in exactly one coarse–fine face, on the opposite face.
    use std::collections::BTreeMap;
    for (domain, seed) in [(axisymmetric(), 21u64), (cartesian_periodic(), 22)] {
        let f = random_forest(domain, [3, 4], 4, 3, 5, seed);
        let mut listed: BTreeMap<(BlockId, IVec<2>, Face), usize> = BTreeMap::new();
        for cf in f.coarse_fine_faces() {
            for &(fid, cell) in &cf.fine {
                *listed.entry((fid, cell, cf.face.opposite())).or_default() += 1;
            }
        }
        let n = f.layout().n as i64;
        let mut expected = 0;
        for id in f.ids() {
            for face in Face::all::<2>() {
                if let Neighbour::Coarser(_) = f.face_neighbour(id, face) {
                    let mut cells = f.layout().interior();
                    let at = if face.side == Side::Lo { 0 } else { n - 1 };
                    cells.lo.0[face.axis] = at;
                    cells.hi.0[face.axis] = at + 1;
                    for c in cells.iter() {
                        assert_eq!(
                            listed.get(&(id, c, face)),
                            Some(&1),
                            "{:?} {c:?} {face:?}",
                            f.key(id)
                        );
                        expected += 1;
                    }
                }
            }
        }
        assert!(expected > 0);
        assert_eq!(listed.len(), expected);
    }
}

#[test]
fn a_forest_round_trips_through_json_and_bad_leaves_are_rejected() {
    let f = random_forest(axisymmetric(), [3, 4], 8, 3, 4, 13);
    let json = serde_json::to_string(&f).unwrap();
    let back: Forest<2> = serde_json::from_str(&json).unwrap();
    assert_eq!(back, f);
    // Dropping a leaf leaves a hole: rejected with the reason.
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["leaves"].as_array_mut().unwrap().remove(3);
    let err = serde_json::from_value::<Forest<2>>(v)
        .unwrap_err()
        .to_string();
    assert!(err.contains("cover"), "{err}");
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["layout"]["n"] = serde_json::json!(7);
    let err = serde_json::from_value::<Forest<2>>(v)
        .unwrap_err()
        .to_string();
    assert!(err.contains("block size 7"), "{err}");
}

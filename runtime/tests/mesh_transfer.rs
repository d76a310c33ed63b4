//! Conservative transfer and regridding: totals `Σ V u` unchanged to round-off
//! across random regrids (Cartesian and axisymmetric), prolongation then restriction
//! is the identity, bounded fields stay bounded, linear fields are reproduced, the
//! indicators refine the interface band, and regridding is byte-identical for 1 and
//! 2 threads.

mod mesh_common;

use mesh_common::{
    axisymmetric, cartesian_periodic, cube, field, interior_values, random_field, random_forest,
    random_marks, runner,
};
use onsager_runtime::mesh::adapt::{refinement_marks, transfer};
use onsager_runtime::mesh::reference::{total, UniformComposite};
use onsager_runtime::mesh::{
    fill_ghosts, regrid, restrict_conservative, BlockData, BlockLayout, Forest, Geometry,
    LinearReconstruction, Mark, Parity, RefinementCriteria,
};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn parities(ncomp: usize) -> Vec<Parity> {
    (0..ncomp)
        .map(|c| {
            if c == 1 {
                Parity::odd_across(0)
            } else {
                Parity::EVEN
            }
        })
        .collect()
}

/// One regrid by random marks: ghosts, adapt, transfer.
fn random_regrid<const D: usize>(
    f: &Forest<D>,
    data: &mut [BlockData<D>],
    max_level: u8,
    rng: &mut ChaCha8Rng,
) -> (Forest<D>, Vec<BlockData<D>>) {
    let p = parities(data[0].ncomp());
    let comps: Vec<_> = p.iter().copied().enumerate().collect();
    fill_ghosts(f, data, &comps);
    let marks = random_marks(f, max_level, rng);
    let g = f.adapt(&marks);
    let new = transfer(f, data, &g, &p);
    (g, new)
}

#[test]
fn totals_are_conserved_and_bounds_kept_across_random_regrids() {
    // Σ V u over ~10³ cells with values in [0, 1): each regrid changes it by a few
    // ulps per cell; 10 regrids stay below 1e-13 relative.
    runner(12)
        .run(
            &(
                any::<u64>(),
                any::<bool>(),
                prop_oneof![Just(4usize), Just(8)],
            ),
            |(seed, axi, n)| {
                let domain = if axi {
                    axisymmetric()
                } else {
                    cartesian_periodic()
                };
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let mut f = random_forest(domain, [3, 4], n, 3, 2, seed);
                let mut data = random_field(&f, 2, seed);
                let before = [total(&f, &data, 0), total(&f, &data, 1)];
                let mut changed = 0;
                for _ in 0..10 {
                    let (g, d) = random_regrid(&f, &mut data, 3, &mut rng);
                    changed += usize::from(g != f);
                    f = g;
                    data = d;
                    // Component 0 is even (a phase field): it stays in [0, 1). Component 1
                    // is odd across the axis, whose mirror ghosts are negative.
                    for (b, key) in data.iter().zip(f.leaves()) {
                        for c in f.layout().interior().iter() {
                            let v = b.get(0, c);
                            prop_assert!(
                                (0.0..1.0).contains(&v),
                                "value {v} left [0, 1) in {key:?}"
                            );
                        }
                    }
                }
                prop_assert!(changed > 0);
                for (c, before) in before.into_iter().enumerate() {
                    let after = total(&f, &data, c);
                    let rel = ((after - before) / before).abs();
                    prop_assert!(rel < 1e-13, "component {c}: relative drift {rel}");
                    // The reference total over the finest uniform grid agrees.
                    let uni = UniformComposite::new(&f, &data).total(c);
                    prop_assert!(((uni - after) / after).abs() < 1e-13);
                }
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn totals_are_conserved_in_3d() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut f = random_forest(cube(), [1, 1, 2], 4, 2, 2, 3);
    let mut data = random_field(&f, 1, 3);
    let before = total(&f, &data, 0);
    for _ in 0..4 {
        let (g, d) = random_regrid(&f, &mut data, 2, &mut rng);
        f = g;
        data = d;
    }
    let rel = ((total(&f, &data, 0) - before) / before).abs();
    assert!(rel < 1e-13, "relative drift {rel}");
}

#[test]
fn prolongation_then_restriction_is_the_identity() {
    for (domain, seed) in [(axisymmetric(), 1u64), (cartesian_periodic(), 2)] {
        let f = random_forest(domain, [3, 4], 4, 2, 3, seed);
        let mut data = random_field(&f, 2, seed);
        let p = parities(2);
        let comps: Vec<_> = p.iter().copied().enumerate().collect();
        fill_ghosts(&f, &mut data, &comps);
        let fine = f.adapt(&vec![Mark::Refine; f.len()]);
        let mut fine_data = transfer(&f, &data, &fine, &p);
        fill_ghosts(&fine, &mut fine_data, &comps);
        let back = fine.adapt(&vec![Mark::Coarsen; fine.len()]);
        assert_eq!(back, f);
        let back_data = transfer(&fine, &fine_data, &back, &p);
        let (a, b) = (
            interior_values(&f, &data),
            interior_values(&back, &back_data),
        );
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-14, "max |restrict(prolong(u)) − u| = {worst}");
    }
}

#[test]
fn linear_fields_are_reproduced_by_prolongation() {
    // u = 2 − 0.01 r + 0.04 z as centroid values; refined cells whose coarse parent
    // is two cells from the boundary (so the mirror ghosts do not enter) are exact.
    let u = |x: [f64; 2]| 2.0 - 0.01 * x[0] + 0.04 * x[1];
    for (domain, seed) in [(axisymmetric(), 4u64), (cartesian_periodic(), 5)] {
        let f = random_forest(domain, [3, 4], 4, 2, 3, seed);
        let mut data = field(&f, 1, |_, _, _, centroid| u(centroid));
        fill_ghosts(&f, &mut data, &[(0, Parity::EVEN)]);
        let fine = f.adapt(&vec![Mark::Refine; f.len()]);
        let fine_data = transfer(&f, &data, &fine, &[Parity::EVEN]);
        let (hi, dx0) = (f.domain().hi, f.cell_size(0));
        let mut checked = 0;
        for id in fine.ids() {
            let geom = fine.geometry(id);
            for c in fine.layout().interior().iter() {
                let (lo_c, hi_c) = (geom.cell_lo(c), geom.cell_hi(c));
                // Two coarse cells of the coarsest level away from every wall.
                let away =
                    (0..2).all(|a| lo_c[a] >= 2.0 * dx0[a] && hi_c[a] <= hi[a] - 2.0 * dx0[a]);
                if !away {
                    continue;
                }
                let expect = u(geom.cell_centroid(c));
                let got = fine_data[id.0].get(0, c);
                assert!((got - expect).abs() < 1e-12, "{got} vs {expect}");
                checked += 1;
            }
        }
        assert!(checked > 100);
    }
}

#[test]
fn reconstruction_children_average_to_the_parent_in_r_weighted_volumes() {
    // The cell [0, 2] × [0, 1] at the axis and [7, 9] × [0, 1] off it, steep data.
    for (lo, hi) in [([0.0, 0.0], [2.0, 1.0]), ([7.0, 0.0], [9.0, 1.0])] {
        let g = Geometry::Axisymmetric;
        let rec = LinearReconstruction::new(
            g,
            lo,
            hi,
            0.5,
            [(lo[0] - 1.0, 0.1), (-0.5, 0.45)],
            [(hi[0] + 1.0, 0.9), (1.5, 0.55)],
        );
        let mid = [0.5 * (lo[0] + hi[0]), 0.5];
        let kids = (0..4).map(|b: usize| {
            let clo = [
                if b & 1 == 0 { lo[0] } else { mid[0] },
                if b & 2 == 0 { lo[1] } else { mid[1] },
            ];
            let chi = [
                if b & 1 == 0 { mid[0] } else { hi[0] },
                if b & 2 == 0 { mid[1] } else { hi[1] },
            ];
            (g.cell_volume(clo, chi), rec.sub_cell_average(g, clo, chi))
        });
        let kids: Vec<_> = kids.collect();
        assert!(kids.iter().all(|&(_, v)| (0.1..=0.9).contains(&v)));
        let vol: f64 = kids.iter().map(|k| k.0).sum();
        let mean: f64 = kids.iter().map(|k| k.0 * k.1).sum::<f64>() / vol;
        assert!((mean - 0.5).abs() < 1e-15, "children average {mean}");
        assert!((vol - g.cell_volume(lo, hi)).abs() < 1e-14 * vol);
        assert!(rec.slope[0] != 0.0);
    }
    assert_eq!(restrict_conservative([(1.0, 2.0), (3.0, 6.0)]), 5.0);
}

#[test]
fn the_interface_band_is_refined_and_the_bulk_coarsened() {
    // A tanh drop of radius 10 nm, width 1 nm, at the axis on the substrate.
    let phi =
        |x: [f64; 2]| 0.5 * (1.0 - (((x[0] * x[0] + x[1] * x[1]).sqrt() - 10.0) / 1.0).tanh());
    let mut f = Forest::uniform(axisymmetric(), [3, 4], BlockLayout::new(8), 1).unwrap();
    let mut data = field(&f, 1, |_, _, _, c| phi(c));
    let criteria = RefinementCriteria {
        phase_components: vec![0],
        min_level: 0,
        max_level: 3,
        ..RefinementCriteria::default()
    };
    for _ in 0..3 {
        let before = total(&f, &data, 0);
        let (g, d) = regrid(&f, &mut data, &[Parity::EVEN], &criteria);
        let rel = ((total(&g, &d, 0) - before) / before).abs();
        assert!(rel < 1e-14, "regrid drift {rel}");
        f = g;
        // Re-sample the analytic field so the band is sharp on the finer mesh.
        data = field(&f, 1, |_, _, _, c| phi(c));
    }
    f.check_invariants().unwrap();
    assert_eq!(f.max_level(), 3);
    fill_ghosts(&f, &mut data, &[(0, Parity::EVEN)]);
    let marks = refinement_marks(&f, &data, &criteria);
    for (id, key) in f.leaves().iter().enumerate() {
        let geom = f.geometry(onsager_runtime::mesh::BlockId(id));
        let in_band = f.layout().interior().iter().any(|c| {
            let v = data[id].get(0, c);
            v > 0.01 && v < 0.99
        });
        if in_band {
            assert_eq!(
                key.level,
                3,
                "band block {key:?} at {:?} not finest",
                geom.cell_lo(onsager_runtime::mesh::IVec([0, 0]))
            );
            assert_eq!(marks[id], Mark::Keep);
        }
    }
    // Most of the domain is bulk: far fewer cells than the uniform finest grid.
    let cells = f.len() * f.layout().interior_cells();
    let uniform = f.cells_per_axis(3).0.iter().product::<i64>() as usize;
    assert!(cells * 4 < uniform, "{cells} cells vs {uniform} uniform");
}

#[test]
fn regrid_is_identical_for_one_and_two_threads() {
    let phi = |x: [f64; 2]| 0.5 * (1.0 - ((x[0] * x[0] + x[1] * x[1]).sqrt() - 12.0).tanh());
    for n in [4usize, 8] {
        let f0 = Forest::uniform(axisymmetric(), [3, 4], BlockLayout::new(n), 1).unwrap();
        let data0 = field(
            &f0,
            2,
            |c, _, _, x| if c == 0 { phi(x) } else { x[0] * phi(x) },
        );
        let criteria = RefinementCriteria {
            phase_components: vec![0],
            gradient: vec![(1, 0.5)],
            max_level: 3,
            ..RefinementCriteria::default()
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let (mut f, mut d) = (f0.clone(), data0.clone());
                for _ in 0..3 {
                    let (g, e) = regrid(&f, &mut d, &parities(2), &criteria);
                    f = g;
                    d = e;
                }
                let bits: Vec<u64> = d
                    .iter()
                    .flat_map(|b| b.as_slice().iter().map(|v| v.to_bits()))
                    .collect();
                (f, bits)
            })
        };
        let (a, b) = (run(1), run(2));
        assert!(a.0.max_level() >= 2);
        assert_eq!(a, b, "n = {n}");
    }
}

#[test]
fn transfer_across_several_levels_conserves_and_reproduces_linear_fields() {
    // Uniform level 0 → uniform level 2 and back: not a one-level relation, so the
    // composite reconstruction path moves the data.
    let u = |x: [f64; 2]| 0.5 + 0.004 * x[0] + 0.003 * x[1];
    let layout = BlockLayout::new(8);
    let coarse = Forest::uniform(axisymmetric(), [3, 4], layout, 0).unwrap();
    let fine = Forest::uniform(axisymmetric(), [3, 4], layout, 2).unwrap();
    let mut data = field(&coarse, 1, |_, _, _, c| u(c));
    fill_ghosts(&coarse, &mut data, &[(0, Parity::EVEN)]);
    let up = transfer(&coarse, &data, &fine, &[Parity::EVEN]);
    let before = total(&coarse, &data, 0);
    let rel = ((total(&fine, &up, 0) - before) / before).abs();
    assert!(rel < 1e-14, "drift {rel}");
    let dx0 = coarse.cell_size(0);
    let hi = coarse.domain().hi;
    let mut checked = 0;
    for id in fine.ids() {
        let geom = fine.geometry(id);
        for c in layout.interior().iter() {
            let (lo_c, hi_c) = (geom.cell_lo(c), geom.cell_hi(c));
            if (0..2).all(|a| lo_c[a] >= dx0[a] && hi_c[a] <= hi[a] - dx0[a]) {
                let expect = u(geom.cell_centroid(c));
                assert!((up[id.0].get(0, c) - expect).abs() < 1e-12);
                checked += 1;
            }
        }
    }
    assert!(checked > 1000);
    let down = transfer(&fine, &up, &coarse, &[Parity::EVEN]);
    let worst = interior_values(&coarse, &data)
        .iter()
        .zip(interior_values(&coarse, &down))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-14, "restrict(prolong(u)) − u = {worst}");
}

#[test]
fn face_restriction_keeps_every_coarse_cell_net_flux() {
    use onsager_runtime::mesh::{restrict_faces_conservative, BlockKey, FaceData, IVec};
    use rand::Rng;
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    for domain in [axisymmetric(), cartesian_periodic()] {
        let f = Forest::uniform(domain, [3, 4], BlockLayout::new(8), 1).unwrap();
        let layout = f.layout();
        let parent = BlockKey {
            level: 1,
            coords: IVec([0, 1]),
        };
        let cg = f.block_geometry(&parent);
        let mut coarse = FaceData::zeros(layout, 1);
        let mut fine_net = vec![0.0; layout.interior_cells()];
        let mut values = std::collections::BTreeMap::new();
        for child in 0..4usize {
            let ck = parent.child(child);
            let fg = f.block_geometry(&ck);
            let mut fine = FaceData::zeros(layout, 1);
            // One random value per global face, shared by the children that meet.
            for a in 0..2 {
                for i in fine.interior_faces(a).iter() {
                    let g = ck.coords * 8 + i;
                    let v = *values
                        .entry((a, g))
                        .or_insert_with(|| rng.gen_range(-1.0..1.0));
                    fine.set(0, a, i, v);
                }
            }
            restrict_faces_conservative(&fine, &fg, child, &mut coarse, &[0]);
            for c in layout.interior().iter() {
                let mut net = 0.0;
                for a in 0..2 {
                    let e = IVec::unit(a, 1);
                    net += fg.face_area(c + e, a) * fine.get(0, a, c + e)
                        - fg.face_area(c, a) * fine.get(0, a, c);
                }
                let cc = (c + IVec::zero().child(child) * 8).parent();
                fine_net[layout.interior().linear_index(cc)] += net;
            }
        }
        for c in layout.interior().iter() {
            let mut net = 0.0;
            for a in 0..2 {
                let e = IVec::unit(a, 1);
                net += cg.face_area(c + e, a) * coarse.get(0, a, c + e)
                    - cg.face_area(c, a) * coarse.get(0, a, c);
            }
            let want = fine_net[layout.interior().linear_index(c)];
            assert!(
                (net - want).abs() < 1e-12 * cg.cell_volume(c).max(1.0),
                "{net} vs {want}"
            );
        }
    }
}

#[test]
fn face_and_cell_storage_address_every_entry_once() {
    use onsager_runtime::mesh::FaceData;
    let layout = BlockLayout::<3>::new(4);
    let mut faces = FaceData::zeros(layout, 2);
    let mut code = 0.0;
    for comp in 0..2 {
        for a in 0..3 {
            for i in faces.faces(a).iter() {
                code += 1.0;
                faces.set(comp, a, i, code);
            }
        }
    }
    // Every slot written once, in storage order.
    let stored: Vec<f64> = faces.as_slice().to_vec();
    let mut sorted = stored.clone();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    assert_eq!(sorted.len(), stored.len());
    assert_eq!(faces.faces(1).len(), 9 * 8 * 8);
    for a in 0..3 {
        let slice = faces.component(1, a);
        for (k, i) in faces.faces(a).iter().enumerate() {
            assert_eq!(slice[k], faces.get(1, a, i));
        }
    }
    let mut cells = BlockData::zeros(layout, 2);
    for (k, c) in layout.with_ghosts().iter().enumerate() {
        cells.set(1, c, k as f64);
        assert_eq!(layout.offset(c), k);
    }
    assert_eq!(
        cells.component(1)[layout.offset(onsager_runtime::mesh::IVec([1, 2, 3]))],
        cells.get(1, onsager_runtime::mesh::IVec([1, 2, 3]))
    );
}

#[test]
fn random_regrids_in_3d_are_identical_for_one_and_two_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut rng = ChaCha8Rng::seed_from_u64(41);
            let mut f = random_forest(cube(), [1, 1, 2], 4, 2, 2, 41);
            let mut data = random_field(&f, 2, 41);
            for _ in 0..3 {
                let (g, d) = random_regrid(&f, &mut data, 2, &mut rng);
                f = g;
                data = d;
            }
            let bits: Vec<u64> = data
                .iter()
                .flat_map(|b| b.as_slice().iter().map(|v| v.to_bits()))
                .collect();
            (f, bits)
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a.0.max_level() == 2);
    assert_eq!(a, b);
}

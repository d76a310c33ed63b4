//! The block operator against its slow twin: a cell-by-cell evaluation of the same
//! discrete operator straight from the composite field (every neighbour value is
//! the mesh layer's `Composite::ghost_value` at the cell's own level, every face
//! flux is evaluated on its own, a coarse cell face next to finer leaves takes the sum
//! of the fine fluxes through it, walls and the axis carry none), on random adapted
//! forests with random data, Cartesian periodic and axisymmetric, for Cahn–Hilliard
//! (gradient-energy and conserved fluxes, both refluxed) and Allen–Cahn. And the
//! structured diffusion block kernel against the generic path on a periodic forest;
//! the compiled ghost plan against `mesh::fill_ghosts`; and the coarsening check
//! that keeps a family whose parent would be refined straight back.

mod solver_models;

use onsager_runtime::mesh::{BlockData, BlockKey, Composite, Forest, Geometry, IVec, Mark, Parity};
use onsager_runtime::solver::bandwidth::diffusion_block;
use onsager_runtime::solver::operators::{even_components, rates, Workspace};
use onsager_runtime::{Model, Point};
use rand::{Rng, SeedableRng};
use solver_models::{base_forest, unit_square, AllenCahn, CahnHilliard, Diffusion};

/// A forest refined at random twice (balanced by `adapt`).
fn random_forest(geometry: Geometry, rng: &mut impl Rng) -> Forest<2> {
    let mut f = base_forest(
        unit_square(geometry, geometry == Geometry::Cartesian),
        [16, 16],
        4,
    );
    for _ in 0..2 {
        let marks: Vec<Mark> = f
            .ids()
            .map(|_| {
                if rng.gen_bool(0.3) {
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

fn random_data(f: &Forest<2>, rng: &mut impl Rng) -> Vec<BlockData<2>> {
    f.ids()
        .map(|_| {
            let mut b = BlockData::zeros(f.layout(), 1);
            for c in f.layout().interior().iter() {
                b.set(0, c, rng.gen_range(0.2..0.8));
            }
            b
        })
        .collect()
}

/// The slow twin on one forest: values and fluxes addressed by (level, global cell).
struct Twin<'a, M: Model<2>> {
    model: &'a M,
    forest: &'a Forest<2>,
}

impl<M: Model<2>> Twin<'_, M> {
    fn n(&self) -> i64 {
        self.forest.layout().n as i64
    }

    fn value(&self, data: &[BlockData<2>], level: u8, g: IVec<2>) -> f64 {
        Composite::new(self.forest, data).ghost_value(0, Parity::EVEN, level, g)
    }

    fn centre_gradient(&self, data: &[BlockData<2>], level: u8, g: IVec<2>) -> [f64; 2] {
        let dx = self.forest.cell_size(level);
        std::array::from_fn(|a| {
            let e = IVec::unit(a, 1);
            (self.value(data, level, g + e) - self.value(data, level, g - e)) / (2.0 * dx[a])
        })
    }

    /// Whether the domain boundary (not periodic) lies on the low face of `g`.
    fn on_wall(&self, level: u8, g: IVec<2>, axis: usize) -> bool {
        let n = self.forest.cells_per_axis(level).0[axis];
        let x = g.0[axis];
        (x == 0 || x == n)
            && self
                .forest
                .wrap(
                    g - IVec::unit(axis, (x == 0) as i64),
                    self.forest.cells_per_axis(level),
                )
                .is_err()
    }

    /// `A F·n` on the low face of cell `g` of `level` normal to `axis`, evaluated on
    /// that face alone (no reflux). `mu` is `None` for the gradient-energy flux.
    fn face_flux(
        &self,
        u: &[BlockData<2>],
        mu: Option<&[BlockData<2>]>,
        level: u8,
        g: IVec<2>,
        axis: usize,
    ) -> f64 {
        if self.on_wall(level, g, axis) {
            return 0.0;
        }
        let e = IVec::unit(axis, 1);
        let dx = self.forest.cell_size(level);
        let sample = |data: &[BlockData<2>]| {
            let (lo, hi) = (self.value(data, level, g - e), self.value(data, level, g));
            let (gl, gh) = (
                self.centre_gradient(data, level, g - e),
                self.centre_gradient(data, level, g),
            );
            let mut grad = [0.5 * (gl[0] + gh[0]), 0.5 * (gl[1] + gh[1])];
            grad[axis] = (hi - lo) / dx[axis];
            (0.5 * (lo + hi), grad)
        };
        let (v, gv) = sample(u);
        let (p, gp) = match mu {
            Some(m) => sample(m),
            None => (0.0, [0.0; 2]),
        };
        let geom = self.forest.block_geometry(&BlockKey {
            level,
            coords: IVec::zero(),
        });
        let mut x = geom.cell_centroid(g);
        x[axis] = geom.cell_lo(g)[axis];
        let point = Point {
            value: &[v],
            grad: &[gv],
            potential: &[p],
            grad_potential: &[gp],
            coord: x,
        };
        let mut out = [[0.0; 2]];
        match mu {
            None => self.model.gradient_flux(&point, &mut out),
            Some(_) => self.model.conserved_flux(&point, &mut out),
        }
        geom.face_area(g, axis) * out[0][axis]
    }

    /// Whether the cell `g + dir` of `level` (wrapped) is covered by finer leaves.
    fn finer_across(&self, level: u8, g: IVec<2>) -> bool {
        let extent = self.forest.cells_per_axis(level);
        match self.forest.wrap(g, extent) {
            Err(_) => false,
            Ok(w) => self
                .forest
                .covering(&BlockKey {
                    level,
                    coords: w.map(|x| x.div_euclid(self.n())),
                })
                .is_none(),
        }
    }

    /// The flux through face `side` (0 low, 1 high) of cell `g` normal to `axis`,
    /// refluxed: the sum of the fine faces' fluxes where finer leaves lie across.
    fn cell_face_flux(
        &self,
        u: &[BlockData<2>],
        mu: Option<&[BlockData<2>]>,
        level: u8,
        g: IVec<2>,
        axis: usize,
        side: i64,
    ) -> f64 {
        let e = IVec::unit(axis, 1);
        let across = if side == 0 { g - e } else { g + e };
        if !self.finer_across(level, across) {
            let face_cell = if side == 0 { g } else { g + e };
            return self.face_flux(u, mu, level, face_cell, axis);
        }
        // The fine cells on this side of the face: children of g facing it; their
        // faces towards `across`.
        let mut sum = 0.0;
        for b in 0..4usize {
            let bit = ((b >> axis) & 1) as i64;
            if bit != side {
                continue;
            }
            let fc = g.child(b);
            let face_cell = if side == 0 { fc } else { fc + e };
            sum += self.face_flux(u, mu, level + 1, face_cell, axis);
        }
        sum
    }

    /// `(1/V) Σ ±A F·n` at cell `c` of leaf `id`.
    fn divergence(
        &self,
        u: &[BlockData<2>],
        mu: Option<&[BlockData<2>]>,
        id: usize,
        c: IVec<2>,
    ) -> f64 {
        let key = self.forest.leaves()[id];
        let g = key.coords * self.n() + c;
        let mut s = 0.0;
        for axis in 0..2 {
            s += self.cell_face_flux(u, mu, key.level, g, axis, 1)
                - self.cell_face_flux(u, mu, key.level, g, axis, 0);
        }
        s / self
            .forest
            .geometry(onsager_runtime::mesh::BlockId(id))
            .cell_volume(c)
    }

    /// `(μ, ∂ψ/∂t)` of every leaf cell.
    fn rates(&self, u: &[BlockData<2>]) -> (Vec<BlockData<2>>, Vec<BlockData<2>>) {
        let layout = self.forest.layout();
        let info = self.model.info();
        let gradient = info.fields[0].has_gradient_energy;
        let mut mu = vec![BlockData::zeros(layout, 1); self.forest.len()];
        for id in self.forest.ids() {
            let key = self.forest.key(id);
            let geom = self.forest.geometry(id);
            for c in layout.interior().iter() {
                let g = key.coords * self.n() + c;
                let point = Point {
                    value: &[u[id.0].get(0, c)],
                    grad: &[self.centre_gradient(u, key.level, g)],
                    potential: &[0.0],
                    grad_potential: &[[0.0; 2]],
                    coord: geom.cell_centroid(c),
                };
                let mut local = [0.0];
                self.model.local_potential(&point, &mut local);
                let div = if gradient {
                    self.divergence(u, None, id.0, c)
                } else {
                    0.0
                };
                mu[id.0].set(0, c, local[0] - div);
            }
        }
        let mut rate = vec![BlockData::zeros(layout, 1); self.forest.len()];
        for id in self.forest.ids() {
            let key = self.forest.key(id);
            let geom = self.forest.geometry(id);
            for c in layout.interior().iter() {
                let g = key.coords * self.n() + c;
                let m = mu[id.0].get(0, c);
                let point = Point {
                    value: &[u[id.0].get(0, c)],
                    grad: &[self.centre_gradient(u, key.level, g)],
                    potential: &[m],
                    grad_potential: &[self.centre_gradient(&mu, key.level, g)],
                    coord: geom.cell_centroid(c),
                };
                let mut mob = [0.0];
                self.model.allen_cahn_mobility(&point, &mut mob);
                let div = self.divergence(u, Some(&mu), id.0, c);
                rate[id.0].set(0, c, -mob[0] * m - div);
            }
        }
        (mu, rate)
    }
}

/// Largest |a − b| over the interiors relative to the largest |b|.
fn relative_difference(f: &Forest<2>, a: &[BlockData<2>], b: &[BlockData<2>]) -> f64 {
    let (mut d, mut m): (f64, f64) = (0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        for c in f.layout().interior().iter() {
            d = d.max((x.get(0, c) - y.get(0, c)).abs());
            m = m.max(y.get(0, c).abs());
        }
    }
    d / m
}

fn compare<M: Model<2>>(model: &M, geometry: Geometry, seed: u64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let forest = random_forest(geometry, &mut rng);
    assert!(forest.max_level() == 2 && forest.coarse_fine_faces().len() > 50);
    let mut u = random_data(&forest, &mut rng);
    let mut ws = Workspace::new(&forest, 1);
    let mut fast = vec![BlockData::zeros(forest.layout(), 1); forest.len()];
    rates(model, &forest, &mut u, 0.0, None, &mut ws, &mut fast);
    let twin = Twin {
        model,
        forest: &forest,
    };
    let (mu, slow) = twin.rates(&u);
    let dm = relative_difference(&forest, &ws.potential, &mu);
    let dr = relative_difference(&forest, &fast, &slow);
    eprintln!(
        "{} {geometry:?} seed {seed}: {} leaves, relative differences μ {dm:e}, rate {dr:e}",
        model.info().name,
        forest.len()
    );
    assert!(dm <= 1e-12, "potentials differ by {dm:e}");
    assert!(dr <= 1e-12, "rates differ by {dr:e}");
}

#[test]
fn cahn_hilliard_block_operator_matches_the_cell_by_cell_twin() {
    let model = CahnHilliard {
        w: 1.3,
        kappa: 2e-3,
        l: 0.7,
    };
    for (i, g) in [Geometry::Cartesian, Geometry::Axisymmetric]
        .into_iter()
        .enumerate()
    {
        compare(&model, g, 100 + i as u64);
    }
}

#[test]
fn allen_cahn_block_operator_matches_the_cell_by_cell_twin() {
    let model = AllenCahn {
        w: 0.8,
        kappa: 3e-3,
        m: 1.7,
    };
    for (i, g) in [Geometry::Cartesian, Geometry::Axisymmetric]
        .into_iter()
        .enumerate()
    {
        compare(&model, g, 200 + i as u64);
    }
}

#[test]
fn structured_diffusion_kernel_matches_the_generic_path() {
    let forest = base_forest(unit_square(Geometry::Cartesian, true), [32, 32], 8);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut u = random_data(&forest, &mut rng);
    let d = 0.6;
    let mut ws = Workspace::new(&forest, 1);
    let mut generic = vec![BlockData::zeros(forest.layout(), 1); forest.len()];
    rates(
        &Diffusion { d },
        &forest,
        &mut u,
        0.0,
        None,
        &mut ws,
        &mut generic,
    );
    // `rates` filled the ghosts of u (periodic everywhere: no wall).
    onsager_runtime::mesh::fill_ghosts(&forest, &mut u, &even_components(1));
    let mut fast = vec![BlockData::zeros(forest.layout(), 1); forest.len()];
    for (ub, rb) in u.iter().zip(fast.iter_mut()) {
        diffusion_block(
            forest.layout(),
            forest.cell_size(0),
            d,
            ub.component(0),
            rb.component_mut(0),
        );
    }
    let diff = relative_difference(&forest, &fast, &generic);
    eprintln!("structured kernel vs generic: relative difference {diff:e}");
    assert!(diff <= 1e-12, "{diff:e}");
}

#[test]
fn compiled_ghost_plan_equals_the_cellwise_fill_bit_for_bit_for_every_parity() {
    use onsager_runtime::mesh::{fill_ghosts_cellwise, GhostPlan};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for geometry in [Geometry::Cartesian, Geometry::Axisymmetric] {
        let forest = random_forest(geometry, &mut rng);
        let data: Vec<BlockData<2>> = forest
            .ids()
            .map(|_| {
                let mut b = BlockData::zeros(forest.layout(), 3);
                for c in forest.layout().interior().iter() {
                    b.set(0, c, rng.gen_range(0.0..1.0));
                    b.set(1, c, rng.gen_range(-3.0..3.0));
                    b.set(2, c, rng.gen_range(-3.0..3.0));
                }
                b
            })
            .collect();
        let bits = |d: &[BlockData<2>]| -> Vec<u64> {
            d.iter()
                .flat_map(|b| b.as_slice().iter().map(|x| x.to_bits()))
                .collect()
        };
        // Scalars, then a vector's components (odd across their own axis), in an
        // order that is not the components' own.
        let sets = [
            even_components(3),
            vec![
                (2, Parity::odd_across(1)),
                (0, Parity::EVEN),
                (1, Parity::odd_across(0)),
            ],
        ];
        for comps in sets {
            let mut slow = data.clone();
            fill_ghosts_cellwise(&forest, &mut slow, &comps);
            let mut fast = data.clone();
            GhostPlan::new(&forest).fill(&mut fast, &comps, &mut Vec::new());
            assert!(
                bits(&fast) == bits(&slow),
                "{geometry:?} {comps:?}: planned ghost values differ from the cellwise ones"
            );
            let mut via = data.clone();
            onsager_runtime::mesh::fill_ghosts(&forest, &mut via, &comps);
            assert!(
                bits(&via) == bits(&slow),
                "{geometry:?}: fill_ghosts is the plan"
            );
            // An odd component's mirror ghost is minus its image: not the even fill
            // (the axisymmetric forest has the axis and walls, a mirror on every side).
            if geometry == Geometry::Axisymmetric && comps[0].1 != Parity::EVEN {
                let mut even = data.clone();
                fill_ghosts_cellwise(&forest, &mut even, &even_components(3));
                assert!(
                    bits(&even) != bits(&slow),
                    "the parities made no difference"
                );
            }
        }
    }
}

#[test]
fn a_family_whose_parent_would_be_flagged_is_not_coarsened() {
    use onsager_runtime::mesh::adapt::{refinement_marks, stable_coarsening};
    use onsager_runtime::mesh::{fill_ghosts, RefinementCriteria};
    // 4 × 4 root blocks of 4 cells, all refined once (level-1 cells of 1/32); φ = ½
    // on the level-1 column x = 10 only: inside root column 1, three fine cells right
    // of root column 0's family — beyond its children's buffer of 2 fine cells but
    // within its parent's buffer of 2 coarse cells.
    let f0 = base_forest(unit_square(Geometry::Cartesian, false), [16, 16], 4);
    let f = f0.adapt(&vec![Mark::Refine; f0.len()]);
    let n = f.layout().n as i64;
    let mut data: Vec<BlockData<2>> = f
        .ids()
        .map(|id| {
            let key = f.key(id);
            let mut b = BlockData::zeros(f.layout(), 1);
            for c in f.layout().interior().iter() {
                let gx = key.coords.0[0] * n + c.0[0];
                b.set(0, c, if gx == 10 { 0.5 } else { 0.0 });
            }
            b
        })
        .collect();
    fill_ghosts(&f, &mut data, &even_components(1));
    let criteria = RefinementCriteria {
        phase_components: vec![0],
        buffer: 2,
        min_level: 0,
        max_level: 1,
        ..RefinementCriteria::default()
    };
    let mut marks = refinement_marks(&f, &data, &criteria);
    let root_column = |id: usize| f.leaves()[id].coords.0[0] / 2;
    for (id, m) in marks.iter().enumerate() {
        let want = if root_column(id) == 1 {
            Mark::Keep
        } else {
            Mark::Coarsen
        };
        assert_eq!(*m, want, "leaf {:?}", f.leaves()[id]);
    }
    stable_coarsening(&f, &data, &[Parity::EVEN], &criteria, &mut marks);
    for (id, m) in marks.iter().enumerate() {
        let want = if root_column(id) <= 1 {
            Mark::Keep
        } else {
            Mark::Coarsen
        };
        assert_eq!(*m, want, "leaf {:?} after", f.leaves()[id]);
    }
    // Without the check the parent of column 0 would be refined straight back.
    let coarse = f.adapt(&refinement_marks(&f, &data, &criteria));
    let mut cdata = onsager_runtime::mesh::adapt::transfer(&f, &data, &coarse, &[Parity::EVEN]);
    fill_ghosts(&coarse, &mut cdata, &even_components(1));
    let again = refinement_marks(&coarse, &cdata, &criteria);
    assert!(coarse
        .leaves()
        .iter()
        .zip(&again)
        .any(|(k, m)| k.level == 0 && k.coords.0[0] == 0 && *m == Mark::Refine));
}

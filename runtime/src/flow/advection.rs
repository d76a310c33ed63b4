//! Explicit finite-volume advection of cell averages by face velocities on the block
//! forest: for every cell-centred component `ψ`,
//! `dψ_i/dt = −(1/V_i) Σ_f ±A_f u_f ψ_f` (flux form, `∇·(uψ)`), with the face value
//! `ψ_f = ψ_U + ½ φ(r) (ψ_D − ψ_U)`, `r = (ψ_U − ψ_UU)/(ψ_D − ψ_U)`, upwind `U`,
//! far-upwind `UU` and downwind `D` cells along the face normal, and a TVD limiter
//! `φ` (second order where the profile is smooth and monotone, first order at
//! extrema).
//!
//! Metric: `A_f` and `V_i` are the geometry's (Cartesian or r-weighted per radian),
//! so the axisymmetric update is `∂ψ/∂t + (1/r)∂(r u_r ψ)/∂r + ∂(u_z ψ)/∂z = 0`.
//!
//! Faces and conservation: every leaf computes the flux `F_f = A_f u_f ψ_f` of its own
//! faces from its own level's values (interior and ghosts, filled by the caller with
//! [`crate::mesh::fill_ghosts`]). A face shared by two leaves of one level is owned by
//! the leaf below it along the normal (the other one uses the owner's flux), a
//! coarse–fine face by the fine leaves: the coarse cell's flux is the sum of the fine
//! fluxes through it (refluxing, `A_c F_c ← Σ A_f F_f`). Walls and the symmetry axis
//! are impermeable (zero flux whatever the stored velocity). Every flux thus leaves
//! one cell exactly as it enters the other, and `Σ V ψ` is conserved to round-off for
//! any face velocity, solenoidal or not.
//!
//! Boundedness: with `ψ_f − ψ_U = ½φ(r)(ψ_D − ψ_U)`, `0 ≤ φ ≤ 2` and `φ(r)/r ≤ 2`, a
//! forward-Euler step on a discretely divergence-free velocity
//! (`Σ_f ±A_f u_f = 0` in every cell) writes `ψ_i^{n+1} = ψ_i + Σ_k w_k (ψ_k − ψ_i)`
//! over the cells `k` of the stencil with `w_k ≥ 0` and
//! `Σ_k w_k ≤ Δt (1/V_i) Σ_f |A_f u_f|`. So `ψ^{n+1}` stays within the range of `ψ^n`
//! if `Δt (1/V_i) Σ_f |A_f u_f| ≤ 1`, which `Δt ≤ h/(2D max|u|)` guarantees on both
//! metrics (`Σ_f A_f/V_i = 2D/h` for a Cartesian cube and also for an r-weighted ring);
//! SSP Runge–Kutta steps are convex combinations of Euler steps and keep it. On an
//! adapted forest the values entering a leaf's fluxes from across a coarse–fine face
//! are its ghosts (composite averages, or limited reconstructions within the range
//! of the coarse cell and its neighbours), so the global bounds of the field still
//! hold (tested), though the cell-by-cell argument is then no longer exact.
//! Phase fields and species use the same conservative update.
//!
//! Non-solenoidal velocities: [`AdvectionForm::Advective`] discretises `u·∇ψ` as
//! `∇·(uψ) − ψ_i ∇·u` with the same (refluxed) face fluxes, so a constant stays
//! exactly constant whatever `∇·u`; it is not conservative. The default
//! [`AdvectionForm::Conservative`] is the one the projection method wants: its
//! velocity is divergence-free to the pressure solver's tolerance.
//!
//! [`advection_rate_reference`] is the slow twin: a face-by-face evaluation over the
//! composite field, leaf cells enumerated globally and neighbours found by their
//! coordinates on the finest uniform grid, stencil values from
//! [`crate::mesh::reference::UniformComposite`].

use crate::mesh::reference::UniformComposite;
use crate::mesh::{
    BlockData, BlockKey, BlockLayout, Boundary, CoarseFineFace, Face, FaceData, Forest, IBox, IVec,
    Neighbour, Parity, Side,
};
use rayon::prelude::*;
use std::fmt;

/// The flux limiter `φ(r)` of the face value, `r` the ratio of the upwind to the
/// downwind difference. Every one satisfies `0 ≤ φ ≤ 2`, `φ(r)/r ≤ 2` (TVD) and
/// `φ(1) = 1` (second order in smooth monotone regions) except [`Limiter::Upwind`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Limiter {
    /// `φ = 0`: first-order upwind.
    Upwind,
    /// `φ = max(0, min(r, 1))`, the most dissipative TVD limiter.
    Minmod,
    /// `φ = (r + |r|)/(1 + |r|)` (van Leer 1974), smooth in `r`.
    VanLeer,
    /// `φ = max(0, min(2r, (1 + r)/2, 2))` (monotonized central, van Leer 1977).
    MonotonizedCentral,
    /// `φ = max(0, min(2r, (2 + r)/3, 2))` (Koren 1993, whose ratio is our `1/r`):
    /// where unlimited, `ψ_f = ψ_U + Δ_U/6 + Δ_D/3`, the third-order upwind-biased
    /// κ = 1/3 interpolation.
    Koren,
    /// `φ = max(0, min(2r, 1), min(r, 2))` (Roe's superbee), the least dissipative.
    Superbee,
}

impl Limiter {
    /// `φ(r)` as written in each variant's documentation.
    pub fn phi(self, r: f64) -> f64 {
        match self {
            Limiter::Upwind => 0.0,
            Limiter::Minmod => r.clamp(0.0, 1.0),
            Limiter::VanLeer => (r + r.abs()) / (1.0 + r.abs()),
            Limiter::MonotonizedCentral => (2.0 * r).min(0.5 * (1.0 + r)).clamp(0.0, 2.0),
            Limiter::Koren => (2.0 * r).min((2.0 + r) / 3.0).clamp(0.0, 2.0),
            Limiter::Superbee => (2.0 * r).min(1.0).max(r.min(2.0)).max(0.0),
        }
    }

    /// The correction `½ φ(Δ_U/Δ_D) Δ_D` of the face value over the upwind cell
    /// value, with `Δ_U = ψ_U − ψ_UU` and `Δ_D = ψ_D − ψ_U`, written without the
    /// division (zero unless both differences have one sign, when each branch of `φ`
    /// is a multiple of `Δ_U`, `Δ_D` or their sum of that sign), so it is finite and
    /// continuous for every finite input.
    #[inline]
    pub fn increment(self, upwind: f64, downwind: f64) -> f64 {
        let same_sign = (upwind > 0.0 && downwind > 0.0) || (upwind < 0.0 && downwind < 0.0);
        if !same_sign {
            return 0.0;
        }
        let (u, d) = (upwind.abs(), downwind.abs());
        let magnitude = match self {
            Limiter::Upwind => 0.0,
            Limiter::Minmod => 0.5 * u.min(d),
            // r/(1 + r) Δ_D = Δ_U Δ_D/(Δ_U + Δ_D), as a ratio in (0, 1) times Δ_D.
            Limiter::VanLeer => u / (u + d) * d,
            Limiter::MonotonizedCentral => u.min(0.25 * (u + d)).min(d),
            Limiter::Koren => u.min((2.0 * d + u) / 6.0).min(d),
            Limiter::Superbee => (u.min(0.5 * d)).max((0.5 * u).min(d)),
        };
        magnitude.copysign(downwind)
    }

    /// The face value `ψ_f` for the volume flux `q = A_f u_f` through the face
    /// between cells `left = i − e` and `right = i`, with `far_left = i − 2e` and
    /// `far_right = i + e`.
    #[inline]
    pub fn face_value(self, q: f64, far_left: f64, left: f64, right: f64, far_right: f64) -> f64 {
        if q >= 0.0 {
            left + self.increment(left - far_left, right - left)
        } else {
            right + self.increment(right - far_right, left - right)
        }
    }
}

/// Which equation the face fluxes discretise.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum AdvectionForm {
    /// `∂ψ/∂t = −∇·(uψ)`: conservative, bounded for a solenoidal velocity.
    #[default]
    Conservative,
    /// `∂ψ/∂t = −∇·(uψ) + ψ∇·u = −u·∇ψ`: keeps constants constant for any velocity,
    /// not conservative where `∇·u ≠ 0`.
    Advective,
}

/// A non-finite advection rate.
#[derive(Clone, Debug, PartialEq)]
pub struct AdvectionError {
    /// The component (model field index).
    pub component: usize,
    /// The leaf.
    pub block: usize,
    /// The block-local cell.
    pub cell: Vec<i64>,
    /// The cell's centre.
    pub centre: Vec<f64>,
    /// The time of the evaluation.
    pub time: f64,
    /// The offending rate.
    pub rate: f64,
}

impl fmt::Display for AdvectionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "advection rate of field {} is {} in cell {:?} of leaf {} (centre {:?}) at t = {}",
            self.component, self.rate, self.cell, self.block, self.centre, self.time
        )
    }
}

impl std::error::Error for AdvectionError {}

/// What lies across one face of a leaf, for the choice of the flux there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Across {
    /// Impermeable wall or symmetry axis: zero flux.
    Impermeable,
    /// A leaf of the same level (its id).
    Same(usize),
    /// A coarser leaf: this leaf's flux is the truth.
    Coarser,
    /// Finer leaves: the sum of their fluxes replaces this leaf's.
    Finer,
}

/// The advection operator of one forest: limiter, form and the face topology
/// (built once per forest, reused every step until the next regrid).
#[derive(Clone, Debug)]
pub struct Advection<const D: usize> {
    limiter: Limiter,
    form: AdvectionForm,
    layout: BlockLayout<D>,
    leaves: Vec<BlockKey<D>>,
    /// `across[2D · leaf + 2 · axis + side]`.
    across: Vec<Across>,
    /// The coarse–fine faces of each leaf as the coarse one.
    reflux: Vec<Vec<CoarseFineFace<D>>>,
}

fn face_slot(axis: usize, side: Side) -> usize {
    2 * axis + side.index()
}

impl<const D: usize> Advection<D> {
    /// The operator on `forest`.
    pub fn new(forest: &Forest<D>, limiter: Limiter, form: AdvectionForm) -> Self {
        let mut across = Vec::with_capacity(2 * D * forest.len());
        for id in forest.ids() {
            for face in Face::all::<D>() {
                across.push(match forest.face_neighbour(id, face) {
                    Neighbour::Boundary(Boundary::Wall | Boundary::SymmetryAxis) => {
                        Across::Impermeable
                    }
                    Neighbour::Boundary(Boundary::Periodic) => {
                        unreachable!("periodic faces have block neighbours")
                    }
                    Neighbour::Same(nb) => Across::Same(nb.0),
                    Neighbour::Coarser(_) => Across::Coarser,
                    Neighbour::Finer(_) => Across::Finer,
                });
            }
        }
        let mut reflux = vec![Vec::new(); forest.len()];
        for cf in forest.coarse_fine_faces() {
            reflux[cf.coarse.0].push(cf);
        }
        Advection {
            limiter,
            form,
            layout: forest.layout(),
            leaves: forest.leaves().to_vec(),
            across,
            reflux,
        }
    }

    /// The limiter.
    pub fn limiter(&self) -> Limiter {
        self.limiter
    }

    /// The discretised equation.
    pub fn form(&self) -> AdvectionForm {
        self.form
    }

    fn check(&self, forest: &Forest<D>, data: &[BlockData<D>], velocity: &[FaceData<D>]) {
        assert!(
            forest.leaves() == self.leaves.as_slice(),
            "advection operator built for another forest"
        );
        assert_eq!(data.len(), forest.len(), "one BlockData per leaf");
        assert_eq!(velocity.len(), forest.len(), "one FaceData per leaf");
        for (b, u) in data.iter().zip(velocity) {
            assert_eq!(
                b.layout(),
                self.layout,
                "field layout differs from the forest's"
            );
            assert_eq!(
                u.layout(),
                self.layout,
                "velocity layout differs from the forest's"
            );
            assert!(u.ncomp() >= 1, "the velocity has no component");
        }
    }

    /// `F_f = A_f u_f ψ_f` of every component (and the volume flux `A_f u_f` as the
    /// last component) on the interior faces `[0, n]` of leaf `id`, from its own
    /// values and ghosts.
    fn block_fluxes(
        &self,
        forest: &Forest<D>,
        id: usize,
        data: &BlockData<D>,
        velocity: &FaceData<D>,
    ) -> FaceData<D> {
        let layout = self.layout;
        let ncomp = data.ncomp();
        let geom = forest.geometry(crate::mesh::BlockId(id));
        let mut flux = FaceData::zeros(layout, ncomp + 1);
        for axis in 0..D {
            let s = layout.stride(axis);
            for i in flux.interior_faces(axis).iter() {
                let q = geom.face_area(i, axis) * velocity.get(0, axis, i);
                flux.set(ncomp, axis, i, q);
                let k = layout.offset(i);
                for comp in 0..ncomp {
                    let psi = data.component(comp);
                    let value =
                        self.limiter
                            .face_value(q, psi[k - 2 * s], psi[k - s], psi[k], psi[k + s]);
                    flux.set(comp, axis, i, q * value);
                }
            }
        }
        flux
    }

    /// The faces of `axis` on the block's `side` plane.
    fn plane(&self, axis: usize, side: Side) -> IBox<D> {
        let n = self.layout.n as i64;
        let mut b = self.layout.interior();
        let at = match side {
            Side::Lo => 0,
            Side::Hi => n,
        };
        b.lo.0[axis] = at;
        b.hi.0[axis] = at + 1;
        b
    }

    /// Writes the advection rate `dψ/dt` of every component of `data` (ghosts filled)
    /// by the face velocities `velocity` (component 0, one [`FaceData`] per leaf) into
    /// the interior of `out` (ghost entries zero). Parallel over blocks; the result
    /// does not depend on the thread count. `time` only labels the error.
    ///
    /// # Errors
    /// The first non-finite rate in (leaf, cell, component) order.
    ///
    /// # Panics
    /// If the forest is not the one the operator was built for, or the lengths or
    /// layouts disagree.
    pub fn rate(
        &self,
        forest: &Forest<D>,
        data: &[BlockData<D>],
        velocity: &[FaceData<D>],
        time: f64,
        out: &mut [BlockData<D>],
    ) -> Result<(), AdvectionError> {
        self.check(forest, data, velocity);
        assert_eq!(out.len(), forest.len(), "one output BlockData per leaf");
        let fluxes: Vec<FaceData<D>> = (0..forest.len())
            .into_par_iter()
            .map(|id| self.block_fluxes(forest, id, &data[id], &velocity[id]))
            .collect();
        let errors: Vec<Option<AdvectionError>> = out
            .par_iter_mut()
            .enumerate()
            .map(|(id, rate)| self.block_rate(forest, id, &data[id], &fluxes, time, rate))
            .collect();
        match errors.into_iter().flatten().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The rate of leaf `id` from the fluxes of every leaf: its own faces with the
    /// boundary planes replaced by the owner's, the fine sum or zero.
    fn block_rate(
        &self,
        forest: &Forest<D>,
        id: usize,
        data: &BlockData<D>,
        fluxes: &[FaceData<D>],
        time: f64,
        rate: &mut BlockData<D>,
    ) -> Option<AdvectionError> {
        let ncomp = data.ncomp();
        assert_eq!(rate.ncomp(), ncomp, "rate and data components differ");
        assert_eq!(rate.layout(), self.layout, "rate layout differs");
        let n = self.layout.n as i64;
        let mut flux = fluxes[id].clone();
        for axis in 0..D {
            for side in [Side::Lo, Side::Hi] {
                match self.across[2 * D * id + face_slot(axis, side)] {
                    Across::Impermeable => {
                        for i in self.plane(axis, side).iter() {
                            for comp in 0..=ncomp {
                                flux.set(comp, axis, i, 0.0);
                            }
                        }
                    }
                    Across::Same(nb) => {
                        if side == Side::Lo {
                            let shift = IVec::unit(axis, n);
                            for i in self.plane(axis, side).iter() {
                                for comp in 0..=ncomp {
                                    flux.set(comp, axis, i, fluxes[nb].get(comp, axis, i + shift));
                                }
                            }
                        }
                    }
                    Across::Coarser | Across::Finer => {}
                }
            }
        }
        for cf in &self.reflux[id] {
            let axis = cf.face.axis;
            let (coarse_face, fine_offset) = match cf.face.side {
                Side::Lo => (cf.coarse_cell, IVec::unit(axis, 1)),
                Side::Hi => (cf.coarse_cell + IVec::unit(axis, 1), IVec::zero()),
            };
            for comp in 0..=ncomp {
                let sum: f64 = cf
                    .fine
                    .iter()
                    .map(|&(fid, fc)| fluxes[fid.0].get(comp, axis, fc + fine_offset))
                    .sum();
                flux.set(comp, axis, coarse_face, sum);
            }
        }
        let geom = forest.geometry(crate::mesh::BlockId(id));
        for v in rate.as_mut_slice() {
            *v = 0.0;
        }
        let mut error = None;
        for c in self.layout.interior().iter() {
            let volume = geom.cell_volume(c);
            let net = |comp: usize| -> f64 {
                (0..D)
                    .map(|a| flux.get(comp, a, c + IVec::unit(a, 1)) - flux.get(comp, a, c))
                    .sum()
            };
            let divergence = match self.form {
                AdvectionForm::Conservative => 0.0,
                AdvectionForm::Advective => net(ncomp),
            };
            for comp in 0..ncomp {
                let r = -(net(comp) - data.get(comp, c) * divergence) / volume;
                rate.set(comp, c, r);
                if !r.is_finite() && error.is_none() {
                    error = Some((comp, c, r));
                }
            }
        }
        error.map(|(component, c, r)| AdvectionError {
            component,
            block: id,
            cell: c.0.to_vec(),
            centre: geom.cell_centre(c).to_vec(),
            time,
            rate: r,
        })
    }
}

/// The leaf (and its level) covering each cell of the finest uniform grid.
struct LeafMap<const D: usize> {
    finest: u8,
    cells: IBox<D>,
    leaf: Vec<usize>,
}

impl<const D: usize> LeafMap<D> {
    fn new(forest: &Forest<D>) -> Self {
        let finest = forest.max_level();
        let n = forest.layout().n as i64;
        let cells = IBox::new(IVec::zero(), forest.cells_per_axis(finest));
        let mut leaf = vec![usize::MAX; cells.len()];
        for (id, key) in forest.leaves().iter().enumerate() {
            let k = (finest - key.level) as u32;
            let lo = (key.coords * n).refine(k);
            let hi = ((key.coords + IVec::splat(1)) * n).refine(k);
            for f in IBox::new(lo, hi).iter() {
                leaf[cells.linear_index(f)] = id;
            }
        }
        LeafMap {
            finest,
            cells,
            leaf,
        }
    }

    /// The leaf containing global cell `g` of `level` (inside the domain).
    fn leaf_of(&self, level: u8, g: IVec<D>) -> usize {
        self.leaf[self
            .cells
            .linear_index(g.refine((self.finest - level) as u32))]
    }
}

/// The slow twin of [`Advection::rate`]: the same rate computed face by face over
/// the composite field. Leaf cells are enumerated globally; the cells across each
/// face are found by their coordinates on the finest uniform grid; the flux through
/// a face is evaluated at the finer side's level with stencil values
/// [`UniformComposite::ghost_value`] (mirror images with `parities[comp]`, which must
/// be those the ghosts were filled with) and the velocity of the leaf below the face
/// at that level (else above it). Returns one [`BlockData`] of rates per leaf.
pub fn advection_rate_reference<const D: usize>(
    forest: &Forest<D>,
    data: &[BlockData<D>],
    velocity: &[FaceData<D>],
    parities: &[Parity],
    limiter: Limiter,
    form: AdvectionForm,
) -> Vec<BlockData<D>> {
    let uni = UniformComposite::new(forest, data);
    let map = LeafMap::new(forest);
    let layout = forest.layout();
    let n = layout.n as i64;
    let ncomp = parities.len();
    let domain = forest.domain();
    let level_geometry = |level: u8| crate::mesh::BlockGeometry {
        first: IVec::zero(),
        ..forest.block_geometry(&BlockKey {
            level,
            coords: IVec::zero(),
        })
    };
    // Global face `f` of `level` normal to `axis` wrapped into the domain (None if it
    // lies on an impermeable boundary).
    let wrap_face = |level: u8, axis: usize, f: IVec<D>| -> Option<IVec<D>> {
        let extent = forest.cells_per_axis(level).0[axis];
        let x = f.0[axis];
        if x == 0 || x == extent {
            let side = if x == 0 { 0 } else { 1 };
            match domain.boundaries[axis][side] {
                Boundary::Periodic => {}
                Boundary::Wall | Boundary::SymmetryAxis => return None,
            }
        }
        let mut w = f;
        w.0[axis] = x.rem_euclid(extent);
        Some(w)
    };
    // Stored velocity of global face `f` (wrapped) of `level` normal to `axis`.
    let face_velocity = |level: u8, axis: usize, f: IVec<D>| -> f64 {
        let extent = forest.cells_per_axis(level);
        let low = forest
            .wrap(f - IVec::unit(axis, 1), extent)
            .expect("face inside the domain");
        let id = map.leaf_of(level, low);
        let key = forest.key(crate::mesh::BlockId(id));
        if key.level == level {
            return velocity[id].get(0, axis, low - key.coords * n + IVec::unit(axis, 1));
        }
        let id = map.leaf_of(level, f);
        let key = forest.key(crate::mesh::BlockId(id));
        assert_eq!(
            key.level, level,
            "a face flux is evaluated at a leaf's level"
        );
        velocity[id].get(0, axis, f - key.coords * n)
    };
    // (Σ_comp fluxes, volume flux) through global face `f` of `level`.
    let face_fluxes = |level: u8, axis: usize, f: IVec<D>| -> Vec<f64> {
        let Some(w) = wrap_face(level, axis, f) else {
            return vec![0.0; ncomp + 1];
        };
        let e = IVec::unit(axis, 1);
        let q = level_geometry(level).face_area(f, axis) * face_velocity(level, axis, w);
        let mut out: Vec<f64> = (0..ncomp)
            .map(|comp| {
                let v = |g: IVec<D>| uni.ghost_value(comp, parities[comp], level, g);
                q * limiter.face_value(q, v(f - e - e), v(f - e), v(f), v(f + e))
            })
            .collect();
        out.push(q);
        out
    };
    let mut rates: Vec<BlockData<D>> = (0..forest.len())
        .map(|_| BlockData::zeros(layout, ncomp))
        .collect();
    for (id, key) in forest.leaves().iter().enumerate() {
        let level = key.level;
        let geom = level_geometry(level);
        for c in layout.interior().iter() {
            let g = key.coords * n + c;
            let mut net = vec![0.0; ncomp + 1];
            for face in Face::all::<D>() {
                let a = face.axis;
                let sign = face.side.sign() as f64;
                let f = match face.side {
                    Side::Lo => g,
                    Side::Hi => g + IVec::unit(a, 1),
                };
                let across = forest.wrap(g + face.direction(), forest.cells_per_axis(level));
                let finer = match across {
                    Err(_) => false,
                    Ok(h) => {
                        forest
                            .key(crate::mesh::BlockId(map.leaf_of(level, h)))
                            .level
                            > level
                    }
                };
                let parts: Vec<Vec<f64>> = if finer {
                    (0..1usize << D)
                        .filter(|b| (b >> a) & 1 == 0)
                        .map(|b| face_fluxes(level + 1, a, f.child(b)))
                        .collect()
                } else {
                    vec![face_fluxes(level, a, f)]
                };
                for p in parts {
                    for (x, y) in net.iter_mut().zip(p) {
                        *x += sign * y;
                    }
                }
            }
            let divergence = match form {
                AdvectionForm::Conservative => 0.0,
                AdvectionForm::Advective => net[ncomp],
            };
            let volume = geom.cell_volume(g);
            for (comp, net) in net.iter().take(ncomp).enumerate() {
                let psi = data[id].get(comp, c);
                rates[id].set(comp, c, -(net - psi * divergence) / volume);
            }
        }
    }
    rates
}

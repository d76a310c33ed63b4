//! Conservative transfer between levels. Restriction is the volume-weighted mean
//! `u_c = Σ V_f u_f / Σ V_f` over the children; prolongation evaluates the limited
//! linear reconstruction `u(x) = u_c + α s·(x − x̄_c)` at each child's volume
//! centroid, so `Σ V_f u_f = V_c u_c` (because `Σ V_f (x̄_f − x̄_c) = 0` for volume
//! centroids, Cartesian or r-weighted) up to round-off, linear fields are reproduced
//! exactly (the cell average of a linear field is its value at the centroid), and the
//! Barth–Jespersen factor `α ∈ [0, 1]` keeps every child within the range of the
//! coarse cell and its face neighbours.

use super::block::{BlockView, BlockViewMut};
use super::geometry::{BlockGeometry, Geometry};
use super::index::IVec;

/// `v` clamped to `[lo, hi]`; `v` itself where the range is empty (`lo > hi`: every
/// value was NaN, which `f64::min`/`max` skip), so that a non-finite state reaches the
/// solver's finiteness check, which names its field and cell, instead of a panic.
fn clamp_to(v: f64, lo: f64, hi: f64) -> f64 {
    if lo <= hi {
        v.clamp(lo, hi)
    } else {
        v
    }
}

/// The volume-weighted mean of `(volume, value)` pairs, clamped to the values'
/// range so that bounded fields stay bounded despite round-off.
pub fn restrict_conservative(cells: impl IntoIterator<Item = (f64, f64)>) -> f64 {
    let (mut vol, mut sum) = (0.0, 0.0);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (v, u) in cells {
        vol += v;
        sum += v * u;
        lo = lo.min(u);
        hi = hi.max(u);
    }
    clamp_to(sum / vol, lo, hi)
}

/// A limited linear reconstruction `u(x) = mean + slope·(x − centroid)` inside one
/// coarse cell, bounded by `[min, max]` of the cell and its face neighbours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearReconstruction<const D: usize> {
    /// The cell average.
    pub mean: f64,
    /// The cell's volume centroid.
    pub centroid: [f64; D],
    /// The limited slope.
    pub slope: [f64; D],
    /// Lower bound of the reconstruction.
    pub min: f64,
    /// Upper bound of the reconstruction.
    pub max: f64,
}

impl<const D: usize> LinearReconstruction<D> {
    /// The reconstruction in the cell `[lo, hi]` with average `mean` from its face
    /// neighbours `lower[a]`, `upper[a]` = (centroid coordinate along `a`, average).
    ///
    /// The unlimited slope is the centred difference
    /// `(u₊ − u₋)/(x₊ − x₋)` (exact for linear fields on non-uniform centroid
    /// spacing); it is scaled by the largest `α ≤ 1` keeping the reconstruction at the
    /// 2^D child centroids of the cell inside `[min, max]`.
    pub fn new(
        geometry: Geometry,
        lo: [f64; D],
        hi: [f64; D],
        mean: f64,
        lower: [(f64, f64); D],
        upper: [(f64, f64); D],
    ) -> Self {
        let centroid = geometry.centroid(lo, hi);
        let mut slope = [0.0; D];
        let (mut min, mut max) = (mean, mean);
        for a in 0..D {
            let ((xm, um), (xp, up)) = (lower[a], upper[a]);
            slope[a] = (up - um) / (xp - xm);
            min = min.min(um).min(up);
            max = max.max(um).max(up);
        }
        let mut alpha: f64 = 1.0;
        let mid: [f64; D] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
        for b in 0..1usize << D {
            let (clo, chi): ([f64; D], [f64; D]) = (
                std::array::from_fn(|a| if (b >> a) & 1 == 0 { lo[a] } else { mid[a] }),
                std::array::from_fn(|a| if (b >> a) & 1 == 0 { mid[a] } else { hi[a] }),
            );
            let xc = geometry.centroid(clo, chi);
            let delta: f64 = (0..D).map(|a| slope[a] * (xc[a] - centroid[a])).sum();
            if delta > 0.0 {
                alpha = alpha.min((max - mean) / delta);
            } else if delta < 0.0 {
                alpha = alpha.min((min - mean) / delta);
            }
        }
        let alpha = alpha.max(0.0);
        if alpha < 1.0 {
            for s in &mut slope {
                *s *= alpha;
            }
        }
        LinearReconstruction {
            mean,
            centroid,
            slope,
            min,
            max,
        }
    }

    /// The reconstruction at `x`, clamped to `[min, max]` (the clamp only acts at
    /// round-off level, or beyond the child centroids the limiter checked).
    pub fn eval(&self, x: [f64; D]) -> f64 {
        let v = self.mean
            + (0..D)
                .map(|a| self.slope[a] * (x[a] - self.centroid[a]))
                .sum::<f64>();
        clamp_to(v, self.min, self.max)
    }

    /// The average over a sub-cell `[lo, hi]`: the value at its volume centroid.
    pub fn sub_cell_average(&self, geometry: Geometry, lo: [f64; D], hi: [f64; D]) -> f64 {
        self.eval(geometry.centroid(lo, hi))
    }
}

/// The reconstruction in cell `c` of a block whose face neighbours `c ± e_a` hold
/// valid values (interior or filled ghosts).
pub fn block_reconstruction<const D: usize>(
    view: &BlockView<'_, D>,
    geom: &BlockGeometry<D>,
    comp: usize,
    c: IVec<D>,
) -> LinearReconstruction<D> {
    let side = |a: usize, s: i64| {
        let nb = c + IVec::unit(a, s);
        (geom.cell_centroid(nb)[a], view.get(comp, nb))
    };
    LinearReconstruction::new(
        geom.geometry,
        geom.cell_lo(c),
        geom.cell_hi(c),
        view.get(comp, c),
        std::array::from_fn(|a| side(a, -1)),
        std::array::from_fn(|a| side(a, 1)),
    )
}

/// Fills the interior of child `child` (bit `a` = upper half along axis `a`) of a
/// coarse block from the coarse block's values, whose ghosts must be filled:
/// `fine` interior cell `i` lies in coarse cell `(i + n·b) / 2`.
pub fn prolong_conservative<const D: usize>(
    coarse: &BlockView<'_, D>,
    coarse_geom: &BlockGeometry<D>,
    child: usize,
    fine: &mut BlockViewMut<'_, D>,
    fine_geom: &BlockGeometry<D>,
    comps: &[usize],
) {
    let n = coarse.layout().n as i64;
    let offset = IVec::<D>::zero().child(child) * n;
    let half = n / 2;
    for &comp in comps {
        for cc in coarse.layout().interior().iter() {
            // Coarse cells of the child's half-block only.
            let rel = cc - offset.map(|o| o / 2);
            if !(0..D).all(|a| (0..half).contains(&rel.0[a])) {
                continue;
            }
            let rec = block_reconstruction(coarse, coarse_geom, comp, cc);
            for b in 0..1usize << D {
                let fi = rel.child(b);
                let v = rec.sub_cell_average(
                    fine_geom.geometry,
                    fine_geom.cell_lo(fi),
                    fine_geom.cell_hi(fi),
                );
                fine.set(comp, fi, v);
            }
        }
    }
}

/// Fills the part of a coarse block's interior covered by its child `child` with
/// the volume-weighted means of that child's interior cells.
pub fn restrict_block<const D: usize>(
    fine: &BlockView<'_, D>,
    fine_geom: &BlockGeometry<D>,
    child: usize,
    coarse: &mut BlockViewMut<'_, D>,
    comps: &[usize],
) {
    let n = fine.layout().n as i64;
    let offset = IVec::<D>::zero().child(child) * (n / 2);
    for &comp in comps {
        for rel in super::index::IBox::<D>::cube(0, n / 2).iter() {
            let v = restrict_conservative((0..1usize << D).map(|b| {
                let fi = rel.child(b);
                (fine_geom.cell_volume(fi), fine.get(comp, fi))
            }));
            coarse.set(comp, rel + offset, v);
        }
    }
}

/// Fills the interior faces of a coarse block covered by its child `child` from the
/// child's interior faces: each coarse face normal to `a` takes the area-weighted
/// mean `Σ A_f u_f / Σ A_f` of the 2^(D−1) fine faces covering it, so the flux
/// `A u` through every coarse face, and hence the net flux out of every coarse cell,
/// equals the fine one.
pub fn restrict_faces_conservative<const D: usize>(
    fine: &super::block::FaceData<D>,
    fine_geom: &BlockGeometry<D>,
    child: usize,
    coarse: &mut super::block::FaceData<D>,
    comps: &[usize],
) {
    let n = fine.layout().n as i64;
    let offset = IVec::<D>::zero().child(child) * (n / 2);
    for &comp in comps {
        for axis in 0..D {
            let mut rel_faces = super::index::IBox::<D>::cube(0, n / 2);
            rel_faces.hi.0[axis] += 1;
            for rel in rel_faces.iter() {
                let (mut area, mut flux) = (0.0, 0.0);
                for b in 0..1usize << D {
                    if (b >> axis) & 1 == 1 {
                        continue;
                    }
                    let fi = rel.child(b);
                    let a = fine_geom.face_area(fi, axis);
                    area += a;
                    flux += a * fine.get(comp, axis, fi);
                }
                // A face on the axis r = 0 has zero area: there the mean is unweighted
                // (its flux is zero either way).
                let v = if area > 0.0 {
                    flux / area
                } else {
                    (0..1usize << D)
                        .filter(|b| (b >> axis) & 1 == 0)
                        .map(|b| fine.get(comp, axis, rel.child(b)))
                        .sum::<f64>()
                        / (1 << (D - 1)) as f64
                };
                coarse.set(comp, axis, rel + offset, v);
            }
        }
    }
}

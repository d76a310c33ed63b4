//! Finite-volume metric of a cell `[lo, hi]`: its volume, face areas and volume
//! centroid, Cartesian or axisymmetric (r, z) per radian, where
//! `V = (r_hi² − r_lo²)/2 · Δz`, `A_r = r_face Δz`, `A_z = (r_hi² − r_lo²)/2` and the
//! radial centroid is `r̄ = (2/3)(r_hi³ − r_lo³)/(r_hi² − r_lo²)`, so that
//! `∫ u dV = V u(r̄)` for `u` linear.

use super::index::IVec;

/// The metric of the coordinates; serialised (run configurations) as `cartesian` and
/// `axisymmetric`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Geometry {
    /// Cartesian: `V = Π Δx_a`, `A_a = Π_{b≠a} Δx_b`.
    Cartesian,
    /// Axisymmetric about the axis `r = 0`: axis 0 is `r`, the other axes are
    /// Cartesian (`z` in 2D). Volumes and areas are per radian (multiply by 2π for the
    /// full body of revolution). Cells at `r < 0` (mirror ghosts) get the metric of
    /// their mirror image.
    Axisymmetric,
}

impl Geometry {
    /// Volume of the cell `[lo, hi]`.
    pub fn cell_volume<const D: usize>(self, lo: [f64; D], hi: [f64; D]) -> f64 {
        match self {
            Geometry::Cartesian => (0..D).map(|a| hi[a] - lo[a]).product(),
            Geometry::Axisymmetric => {
                // (r_hi² − r_lo²)/2 written as a product to avoid cancellation.
                let radial = 0.5 * (hi[0] - lo[0]) * (hi[0] + lo[0]).abs();
                radial * (1..D).map(|a| hi[a] - lo[a]).product::<f64>()
            }
        }
    }

    /// Area of the face of `[lo, hi]` normal to `axis` at coordinate `at` (`lo[axis]`
    /// or `hi[axis]`).
    pub fn face_area<const D: usize>(
        self,
        lo: [f64; D],
        hi: [f64; D],
        axis: usize,
        at: f64,
    ) -> f64 {
        let transverse = |skip_radial: bool| -> f64 {
            (0..D)
                .filter(|&b| b != axis && !(skip_radial && b == 0))
                .map(|b| hi[b] - lo[b])
                .product()
        };
        match self {
            Geometry::Cartesian => transverse(false),
            Geometry::Axisymmetric => {
                if axis == 0 {
                    at.abs() * transverse(true)
                } else {
                    0.5 * (hi[0] - lo[0]) * (hi[0] + lo[0]).abs() * transverse(true)
                }
            }
        }
    }

    /// Volume centroid of `[lo, hi]`.
    pub fn centroid<const D: usize>(self, lo: [f64; D], hi: [f64; D]) -> [f64; D] {
        let mut c = [0.0; D];
        for a in 0..D {
            c[a] = 0.5 * (lo[a] + hi[a]);
        }
        match self {
            Geometry::Cartesian => {}
            Geometry::Axisymmetric => {
                let (a, b) = (lo[0], hi[0]);
                // (2/3)(b³ − a³)/(b² − a²) = (2/3)(a² + ab + b²)/(a + b).
                if a + b != 0.0 {
                    c[0] = (2.0 / 3.0) * (a * a + a * b + b * b) / (a + b);
                }
            }
        }
        c
    }
}

/// The metric of one block at one level: `n^D` cells of size `dx` whose block-local
/// cell `i` is the level's global cell `first + i`, with corners at
/// `origin + (first + i) · dx`. Computing corners from global indices makes a
/// point shared by two levels bitwise identical (`dx` halves exactly per level).
/// Indices are block-local and may address ghost cells (`−G ≤ i < n + G`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockGeometry<const D: usize> {
    /// Coordinate metric.
    pub geometry: Geometry,
    /// Low corner of the domain.
    pub origin: [f64; D],
    /// Global cell index (at this level) of block-local cell `0`.
    pub first: IVec<D>,
    /// Cell size per axis.
    pub dx: [f64; D],
    /// Cells per axis in the interior.
    pub n: usize,
}

impl<const D: usize> BlockGeometry<D> {
    /// Low corner of cell `i`.
    pub fn cell_lo(&self, i: IVec<D>) -> [f64; D] {
        std::array::from_fn(|a| self.origin[a] + (self.first.0[a] + i.0[a]) as f64 * self.dx[a])
    }

    /// High corner of cell `i`.
    pub fn cell_hi(&self, i: IVec<D>) -> [f64; D] {
        std::array::from_fn(|a| self.origin[a] + (self.first.0[a] + i.0[a] + 1) as f64 * self.dx[a])
    }

    /// Geometric centre of cell `i`.
    pub fn cell_centre(&self, i: IVec<D>) -> [f64; D] {
        let (lo, hi) = (self.cell_lo(i), self.cell_hi(i));
        std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]))
    }

    /// Volume centroid of cell `i`.
    pub fn cell_centroid(&self, i: IVec<D>) -> [f64; D] {
        self.geometry.centroid(self.cell_lo(i), self.cell_hi(i))
    }

    /// Volume of cell `i`.
    pub fn cell_volume(&self, i: IVec<D>) -> f64 {
        self.geometry.cell_volume(self.cell_lo(i), self.cell_hi(i))
    }

    /// Area of the low face of cell `i` normal to `axis` (the face between
    /// `i − e_axis` and `i`).
    pub fn face_area(&self, i: IVec<D>, axis: usize) -> f64 {
        let lo = self.cell_lo(i);
        self.geometry.face_area(lo, self.cell_hi(i), axis, lo[axis])
    }
}

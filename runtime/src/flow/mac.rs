//! The marker-and-cell (staggered) grid of the flow solver on a uniform rectangular
//! block: pressure at cell centres, the velocity component `u_a` at the centres of the
//! faces normal to axis `a` (`u_r`/`u_x` on x-faces, `u_z`/`u_y` on y-faces), with the
//! discrete divergence `(D u)_c = (1/V_c) Σ_f ±A_f u_f` and gradient
//! `(G p)_f = (p₊ − p₋)/h`.
//!
//! Why MAC rather than collocated velocities:
//! - exact adjointness: with the face volumes `W_f = A_f h`, `Σ_c V_c p_c (D u)_c =
//!   −Σ_f W_f (G p)_f u_f` holds to round-off in Cartesian and axisymmetric metric
//!   alike, so the projection `D β G` is the symmetric (negative semi-definite)
//!   operator that the pressure Poisson equation solves and a projected velocity is
//!   divergence-free to the solver's tolerance, not to the truncation error;
//! - no checkerboarding: `D G` is the compact 5-point stencil, whose null space on a
//!   connected grid is the constants only, so no odd–even pressure mode survives;
//! - the face velocities are the face fluxes that the conservative advection of the
//!   model's species needs, with no interpolation;
//! - across a coarse–fine face the coarse face velocity is the area-weighted sum of the
//!   fine ones, the same conservative face restriction the mesh does for fluxes.
//!
//! Boundaries are set per side. On a wall or the axis the normal velocity is zero and
//! is not an unknown; the tangential velocity is either tied to the wall velocity
//! (no-slip, odd mirror about the wall value) or free (free-slip and the axis:
//! zero shear stress, even mirror). The axis `r = 0` of the axisymmetric metric has
//! `u_r = 0` and zero radial gradients of `u_z` and `p`. Periodic sides wrap.

use crate::mesh::geometry::Geometry;

/// Flow boundary condition of one side of the block; serialised (run configurations) as
/// `no_slip`, `free_slip`, `symmetry` and `periodic`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlowBoundary {
    /// Impermeable wall with `u = U_wall` (tangential velocity from
    /// [`MacGrid::wall_velocity`]); `n·∇p = 0` for the pressure.
    NoSlip,
    /// Impermeable wall with zero tangential shear stress.
    FreeSlip,
    /// The symmetry axis `r = 0` (axis 0 of the axisymmetric metric): `u_r = 0`,
    /// `∂_r u_z = 0`, `∂_r p = 0`.
    #[serde(rename = "symmetry")]
    SymmetryAxis,
    /// Wraps to the opposite side (must be set on both sides).
    Periodic,
}

/// Bad grid description.
#[derive(Clone, Debug, PartialEq)]
pub enum MacError {
    /// One side periodic and the other not.
    HalfPeriodic {
        /// The axis.
        axis: usize,
    },
    /// The axis boundary used on an axis other than `r = 0` of the axisymmetric metric.
    MisplacedAxis {
        /// The axis.
        axis: usize,
        /// The side (0 low, 1 high).
        side: usize,
    },
    /// Fewer than two cells along an axis, or a non-positive or non-finite extent.
    BadExtent {
        /// The axis.
        axis: usize,
    },
}

impl std::fmt::Display for MacError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MacError::HalfPeriodic { axis } => {
                write!(f, "axis {axis}: periodic must be set on both sides")
            }
            MacError::MisplacedAxis { axis, side } => write!(
                f,
                "axis {axis} side {side}: the symmetry axis is only the low side r = 0 of axis 0 \
                 in the axisymmetric metric"
            ),
            MacError::BadExtent { axis } => {
                write!(
                    f,
                    "axis {axis}: need at least two cells and a positive finite extent"
                )
            }
        }
    }
}

impl std::error::Error for MacError {}

/// A uniform 2D MAC grid of `n[0] × n[1]` cells on `[lo, hi]`.
#[derive(Clone, Debug, PartialEq)]
pub struct MacGrid {
    /// Cells per axis.
    pub n: [usize; 2],
    /// Low corner.
    pub lo: [f64; 2],
    /// Cell size per axis.
    pub h: [f64; 2],
    /// Cartesian or axisymmetric (axis 0 = r).
    pub geometry: Geometry,
    /// `boundaries[axis][side]`, side 0 low and 1 high.
    pub boundaries: [[FlowBoundary; 2]; 2],
    /// Tangential velocity of a no-slip wall, `wall_velocity[axis][side]` (the wall
    /// normal to `axis`; its tangential component is the other one).
    pub wall_velocity: [[f64; 2]; 2],
}

impl MacGrid {
    /// A grid of `n` cells on `[lo, hi]`, checked.
    pub fn new(
        n: [usize; 2],
        lo: [f64; 2],
        hi: [f64; 2],
        geometry: Geometry,
        boundaries: [[FlowBoundary; 2]; 2],
    ) -> Result<Self, MacError> {
        for a in 0..2 {
            let ext = hi[a] - lo[a];
            if n[a] < 2 || !(ext.is_finite() && ext > 0.0) {
                return Err(MacError::BadExtent { axis: a });
            }
            let per = boundaries[a].map(|b| b == FlowBoundary::Periodic);
            if per[0] != per[1] {
                return Err(MacError::HalfPeriodic { axis: a });
            }
            for (s, &b) in boundaries[a].iter().enumerate() {
                if b == FlowBoundary::SymmetryAxis
                    && !(a == 0 && s == 0 && geometry == Geometry::Axisymmetric && lo[0] == 0.0)
                {
                    return Err(MacError::MisplacedAxis { axis: a, side: s });
                }
            }
        }
        Ok(Self {
            n,
            lo,
            h: [(hi[0] - lo[0]) / n[0] as f64, (hi[1] - lo[1]) / n[1] as f64],
            geometry,
            boundaries,
            wall_velocity: [[0.0; 2]; 2],
        })
    }

    /// The same domain with half the cells per axis, if every count is even and at
    /// least 4.
    pub fn coarsen(&self) -> Option<Self> {
        if self.n.iter().all(|&n| n % 2 == 0 && n >= 4) {
            let mut c = self.clone();
            c.n = [self.n[0] / 2, self.n[1] / 2];
            c.h = [2.0 * self.h[0], 2.0 * self.h[1]];
            Some(c)
        } else {
            None
        }
    }

    /// Whether `axis` is periodic.
    pub fn periodic(&self, axis: usize) -> bool {
        self.boundaries[axis][0] == FlowBoundary::Periodic
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.n[0] * self.n[1]
    }

    /// Linear index of cell `(i, j)`.
    pub fn cell(&self, i: usize, j: usize) -> usize {
        j * self.n[0] + i
    }

    /// Number of velocity unknowns of component `c` along its own axis: the faces that
    /// are not on a wall or the axis.
    pub fn normal_faces(&self, c: usize) -> usize {
        if self.periodic(c) {
            self.n[c]
        } else {
            self.n[c] - 1
        }
    }

    /// Extent of component `c`'s unknowns as `[along axis 0, along axis 1]`.
    pub fn component_shape(&self, c: usize) -> [usize; 2] {
        let mut s = self.n;
        s[c] = self.normal_faces(c);
        s
    }

    /// Number of unknowns of component `c`.
    pub fn component_len(&self, c: usize) -> usize {
        let s = self.component_shape(c);
        s[0] * s[1]
    }

    /// Offset of component `c` in the stacked velocity vector `[u_0; u_1]`.
    pub fn component_offset(&self, c: usize) -> usize {
        if c == 0 {
            0
        } else {
            self.component_len(0)
        }
    }

    /// Total number of velocity unknowns.
    pub fn velocity_len(&self) -> usize {
        self.component_len(0) + self.component_len(1)
    }

    /// Unknown index along axis `c` of the face with face coordinate `f` (`0..=n`,
    /// face `f` at `lo + f h`), or `None` if the face is on a wall or the axis.
    pub fn face_unknown(&self, c: usize, f: i64) -> Option<usize> {
        let n = self.n[c] as i64;
        if self.periodic(c) {
            Some(f.rem_euclid(n) as usize)
        } else if f <= 0 || f >= n {
            None
        } else {
            Some((f - 1) as usize)
        }
    }

    /// Face coordinate of the unknown index `k` along axis `c` (inverse of
    /// [`MacGrid::face_unknown`]).
    pub fn face_coordinate(&self, c: usize, k: usize) -> usize {
        if self.periodic(c) {
            k
        } else {
            k + 1
        }
    }

    /// Index in the stacked velocity vector of component `c` at face coordinate `f`
    /// along `c` and cell coordinate `t` along the other axis (`t` in range).
    pub fn velocity_index(&self, c: usize, f: i64, t: usize) -> Option<usize> {
        let k = self.face_unknown(c, f)?;
        let s = self.component_shape(c);
        let (k0, k1) = if c == 0 { (k, t) } else { (t, k) };
        Some(self.component_offset(c) + k1 * s[0] + k0)
    }

    /// `(component, face coordinate along it, cell coordinate across)` of the stacked
    /// velocity index `idx`.
    pub fn velocity_location(&self, idx: usize) -> (usize, usize, usize) {
        let c = if idx < self.component_len(0) { 0 } else { 1 };
        let local = idx - self.component_offset(c);
        let s = self.component_shape(c);
        let (k0, k1) = (local % s[0], local / s[0]);
        if c == 0 {
            (0, self.face_coordinate(0, k0), k1)
        } else {
            (1, self.face_coordinate(1, k1), k0)
        }
    }

    /// Cell bounds `(lo, hi)` of cell `(i, j)`.
    pub fn cell_bounds(&self, i: usize, j: usize) -> ([f64; 2], [f64; 2]) {
        let lo = [
            self.lo[0] + i as f64 * self.h[0],
            self.lo[1] + j as f64 * self.h[1],
        ];
        (lo, [lo[0] + self.h[0], lo[1] + self.h[1]])
    }

    /// Geometric centre of cell `(i, j)` (the point where the scheme samples smooth
    /// fields).
    pub fn cell_centre(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.lo[0] + (i as f64 + 0.5) * self.h[0],
            self.lo[1] + (j as f64 + 0.5) * self.h[1],
        ]
    }

    /// Volume of cell `(i, j)` (per radian in the axisymmetric metric).
    pub fn cell_volume(&self, i: usize, j: usize) -> f64 {
        let (lo, hi) = self.cell_bounds(i, j);
        self.geometry.cell_volume(lo, hi)
    }

    /// Volumes of every cell in cell order.
    pub fn cell_volumes(&self) -> Vec<f64> {
        (0..self.n[1])
            .flat_map(|j| (0..self.n[0]).map(move |i| (i, j)))
            .map(|(i, j)| self.cell_volume(i, j))
            .collect()
    }

    /// Position of the centre of the face of component `c` at face coordinate `f`
    /// and cell coordinate `t`.
    pub fn face_centre(&self, c: usize, f: usize, t: usize) -> [f64; 2] {
        let o = 1 - c;
        let mut x = [0.0; 2];
        x[c] = self.lo[c] + f as f64 * self.h[c];
        x[o] = self.lo[o] + (t as f64 + 0.5) * self.h[o];
        x
    }

    /// Area of that face (per radian in the axisymmetric metric).
    pub fn face_area(&self, c: usize, f: usize, t: usize) -> f64 {
        let (i, j) = if c == 0 {
            (f.min(self.n[0] - 1), t)
        } else {
            (t, f.min(self.n[1] - 1))
        };
        let (lo, hi) = self.cell_bounds(i, j);
        let at = self.lo[c] + f as f64 * self.h[c];
        self.geometry.face_area(lo, hi, c, at)
    }

    /// Control volume `W_f = A_f h_c` of that face: the weight that makes `D` and `−G`
    /// adjoint.
    pub fn face_volume(&self, c: usize, f: usize, t: usize) -> f64 {
        self.face_area(c, f, t) * self.h[c]
    }

    /// Face control volumes of every velocity unknown, in stacked order.
    pub fn face_volumes(&self) -> Vec<f64> {
        (0..self.velocity_len())
            .map(|k| {
                let (c, f, t) = self.velocity_location(k);
                self.face_volume(c, f, t)
            })
            .collect()
    }

    /// Face centres of every velocity unknown, in stacked order.
    pub fn face_centres(&self) -> Vec<(usize, [f64; 2])> {
        (0..self.velocity_len())
            .map(|k| {
                let (c, f, t) = self.velocity_location(k);
                (c, self.face_centre(c, f, t))
            })
            .collect()
    }

    /// The two cells `(minus, plus)` on either side of the face of component `c` at
    /// face coordinate `f` and cell coordinate `t` (wrapped on periodic axes); `None`
    /// for a side outside the grid.
    pub fn face_cells(&self, c: usize, f: usize, t: usize) -> (Option<usize>, Option<usize>) {
        let n = self.n[c] as i64;
        let pick = |k: i64| -> Option<usize> {
            let k = if self.periodic(c) {
                k.rem_euclid(n)
            } else if k < 0 || k >= n {
                return None;
            } else {
                k
            };
            Some(if c == 0 {
                self.cell(k as usize, t)
            } else {
                self.cell(t, k as usize)
            })
        };
        (pick(f as i64 - 1), pick(f as i64))
    }

    /// Face values `ρ_f = (ρ₋ + ρ₊)/2` of a cell field at every velocity unknown: the
    /// mass of the face control volume, which straddles the two cells in halves.
    pub fn face_mean_arithmetic(&self, cell_values: &[f64]) -> Vec<f64> {
        assert_eq!(cell_values.len(), self.cell_count());
        (0..self.velocity_len())
            .map(|k| {
                let (c, f, t) = self.velocity_location(k);
                match self.face_cells(c, f, t) {
                    (Some(m), Some(p)) => 0.5 * (cell_values[m] + cell_values[p]),
                    (Some(m), None) => cell_values[m],
                    (None, Some(p)) => cell_values[p],
                    (None, None) => unreachable!("a face has at least one cell"),
                }
            })
            .collect()
    }

    /// Discrete divergence `(D u)_c = (1/V_c) Σ_f ±A_f u_f` of a stacked face velocity
    /// (wall and axis faces carry zero normal velocity).
    pub fn divergence(&self, u: &[f64]) -> Vec<f64> {
        assert_eq!(u.len(), self.velocity_len());
        let mut div = vec![0.0; self.cell_count()];
        for (k, &uk) in u.iter().enumerate() {
            let (c, f, t) = self.velocity_location(k);
            let flux = self.face_area(c, f, t) * uk;
            let (m, p) = self.face_cells(c, f, t);
            if let Some(m) = m {
                div[m] += flux;
            }
            if let Some(p) = p {
                div[p] -= flux;
            }
        }
        for j in 0..self.n[1] {
            for i in 0..self.n[0] {
                div[self.cell(i, j)] /= self.cell_volume(i, j);
            }
        }
        div
    }

    /// Discrete gradient `(G p)_f = (p₊ − p₋)/h_c` at every velocity unknown.
    pub fn gradient(&self, p: &[f64]) -> Vec<f64> {
        assert_eq!(p.len(), self.cell_count());
        (0..self.velocity_len())
            .map(|k| {
                let (c, f, t) = self.velocity_location(k);
                match self.face_cells(c, f, t) {
                    (Some(m), Some(pl)) => (p[pl] - p[m]) / self.h[c],
                    _ => unreachable!("velocity unknowns are interior or periodic faces"),
                }
            })
            .collect()
    }
}

//! Momentum advection `∇·(u u_c)` of the face velocities on the forest's composite
//! MAC grid, per unit volume of each unknown's control volume: for the unknown `u_c`
//! on a face of depth `d`, `(1/W) Σ_sides ±A_s (u·n)_s ψ_s` over the four sides of the
//! depth-`d` control volume around the face (cell centres along `c`, corner nodes
//! across), with the advecting normal velocity `(u·n)_s` the mean of the two
//! neighbouring faces of that component and the carried value `ψ_s` of `u_c`
//! upwind-biased and limited ([`Limiter::face_value`]: second order where the
//! limiter is 1, TVD, so forward-Euler stable under the advective CFL limit).
//!
//! Why this form: on a uniform region it is the flux form of the uniform MAC
//! scheme with an upwind-biased carried value instead of the centred one (centred
//! advection with explicit Euler is unstable without viscosity); the mean of two
//! faces as the advecting velocity makes the discrete divergence of the advecting
//! field on each face control volume the mean of the two cells' divergences, zero
//! after a projection, so the flux form equals `(u·∇)u_c` there. Every velocity
//! sample away from the face is [`CompositeGrid::velocity_form`] at depth `d` (the
//! unknown, the area-weighted mean of finer faces, the bilinear interpolation of
//! coarser ones, mirrors across walls), so across a coarse–fine interface the scheme
//! is a consistent finite-difference (not a refluxed, conservative) evaluation: the
//! momentum it exchanges across the interface is conserved only to the truncation
//! error. Samples beyond a wall along the normal are zero (first order there).
//!
//! Measured in `tests/flow_forest_projection.rs` on the Taylor–Green field
//! (`(u·∇)u = −(a/2) sin 2a x_c`, n = 16, 32, 64 uniform periodic): the monotonized
//! central limiter (the default of [`super::forest_projection`]) is second order in
//! L1, L2 and the maximum (orders 2.0–2.2); Koren and van Leer clip the smooth
//! extrema (maximum first order, L2 1.5–1.8); first-order upwind is order 0.9–1.0
//! with 8–20 times the error. Half the domain refined once: L1 order 2.0, L2 1.5,
//! maximum 1.0 (at the coarse–fine faces).
//!
//! The stencil forms are built once per grid and stored as one sparse matrix
//! ([`MomentumAdvection::rate`]); [`rate_reference`] evaluates the same forms
//! directly from the grid (the slow twin).

use super::advection::Limiter;
use super::forest_mac::{CompositeGrid, Form};
use super::sparse::CsrMatrix;
use crate::mesh::Geometry;

/// Samples per unknown: 5 of `u_c` along `c`, 5 of `u_c` across, 2 × 2 of `u_o`.
const SAMPLES: usize = 14;

/// The sampled velocity forms of one unknown, in the order of [`SAMPLES`]: along
/// `c` at offsets `−2…2`, across at offsets `−2…2`, then `u_o` at the low node
/// (`c` offsets `−1, 0`) and the high node.
fn stencil(grid: &CompositeGrid, k: usize) -> [Form; SAMPLES] {
    let f = grid.faces()[k];
    let (c, d, g) = (f.axis, f.depth, f.index);
    let o = 1 - c;
    let at = |axis: usize, shift: [i64; 2]| {
        let mut q = g;
        q[0] += shift[0];
        q[1] += shift[1];
        grid.velocity_form(axis, d, q)
    };
    let e = |a: usize, s: i64| {
        let mut v = [0; 2];
        v[a] = s;
        v
    };
    let mut out: Vec<Form> = Vec::with_capacity(SAMPLES);
    for s in -2..=2 {
        let v = e(c, s);
        out.push(at(c, v));
    }
    for s in -2..=2 {
        let v = e(o, s);
        out.push(at(c, v));
    }
    for node in 0..2 {
        for sc in [-1, 0] {
            let mut v = [0; 2];
            v[c] = sc;
            v[o] = node;
            out.push(at(o, v));
        }
    }
    out.try_into().expect("14 samples")
}

/// The geometry of one unknown's depth-`d` control volume: the side areas
/// `[low c, high c, low node, high node]` and the volume.
fn control_volume(grid: &CompositeGrid, k: usize) -> ([f64; 4], f64) {
    let f = grid.faces()[k];
    let c = f.axis;
    let o = 1 - c;
    let h = grid.cell_size(f.depth);
    let x = f.centre;
    let axisym = grid.geometry == Geometry::Axisymmetric;
    // A side normal to `a` has extent `h[1 − a]`, times its radius when axisymmetric.
    let area = |a: usize, r: f64| if axisym { r * h[1 - a] } else { h[1 - a] };
    let radius_c = |s: f64| if c == 0 { x[0] + s * 0.5 * h[0] } else { x[0] };
    let radius_o = |s: f64| if o == 0 { x[0] + s * 0.5 * h[0] } else { x[0] };
    let areas = [
        area(c, radius_c(-1.0)),
        area(c, radius_c(1.0)),
        area(o, radius_o(-1.0)),
        area(o, radius_o(1.0)),
    ];
    let volume = area(c, x[0]) * h[c];
    (areas, volume)
}

/// `∇·(u u_c)` of one unknown from its samples `v` (see [`stencil`]).
fn flux_divergence(limiter: Limiter, v: &[f64], areas: [f64; 4], volume: f64) -> f64 {
    let along = &v[0..5];
    let across = &v[5..10];
    let normal = &v[10..14];
    let mut net = 0.0;
    // Sides normal to c at the cell centres below and above the face.
    for (side, sign) in [(0usize, -1.0), (1, 1.0)] {
        let l = side + 1;
        let q = 0.5 * (along[l] + along[l + 1]);
        let psi = limiter.face_value(q, along[l - 1], along[l], along[l + 1], along[l + 2]);
        net += sign * areas[side] * q * psi;
    }
    // Sides normal to o at the low and high nodes.
    for (side, sign) in [(0usize, -1.0), (1, 1.0)] {
        let l = side + 1;
        let q = 0.5 * (normal[2 * side] + normal[2 * side + 1]);
        let psi = limiter.face_value(q, across[l - 1], across[l], across[l + 1], across[l + 2]);
        net += sign * areas[2 + side] * q * psi;
    }
    net / volume
}

/// Momentum advection on one composite grid with its stencils assembled.
#[derive(Clone, Debug)]
pub struct MomentumAdvection {
    limiter: Limiter,
    samples: CsrMatrix,
    constants: Vec<f64>,
    areas: Vec<[f64; 4]>,
    volumes: Vec<f64>,
}

impl MomentumAdvection {
    /// Assemble the stencils of every unknown of `grid`.
    pub fn new(grid: &CompositeGrid, limiter: Limiter) -> Self {
        let nu = grid.velocity_len();
        let mut triplets = Vec::new();
        let mut constants = Vec::with_capacity(nu * SAMPLES);
        let mut areas = Vec::with_capacity(nu);
        let mut volumes = Vec::with_capacity(nu);
        for k in 0..nu {
            for (j, form) in stencil(grid, k).iter().enumerate() {
                let row = k * SAMPLES + j;
                triplets.extend(form.terms.iter().map(|&(col, v)| (row, col, v)));
                constants.push(form.constant);
            }
            let (a, v) = control_volume(grid, k);
            areas.push(a);
            volumes.push(v);
        }
        Self {
            limiter,
            samples: CsrMatrix::from_triplets(nu * SAMPLES, nu, triplets),
            constants,
            areas,
            volumes,
        }
    }

    /// The limiter of the carried values.
    pub fn limiter(&self) -> Limiter {
        self.limiter
    }

    /// `∇·(u u_c)` at every unknown, per unit volume.
    pub fn rate(&self, u: &[f64]) -> Vec<f64> {
        let nu = self.volumes.len();
        assert_eq!(u.len(), nu);
        let mut v = vec![0.0; nu * SAMPLES];
        self.samples.mul_vec(u, &mut v);
        v.iter_mut().zip(&self.constants).for_each(|(v, c)| *v += c);
        (0..nu)
            .map(|k| {
                flux_divergence(
                    self.limiter,
                    &v[k * SAMPLES..(k + 1) * SAMPLES],
                    self.areas[k],
                    self.volumes[k],
                )
            })
            .collect()
    }
}

/// The slow twin of [`MomentumAdvection::rate`]: every sample evaluated from the
/// grid's velocity forms on the fly.
pub fn rate_reference(grid: &CompositeGrid, limiter: Limiter, u: &[f64]) -> Vec<f64> {
    (0..grid.velocity_len())
        .map(|k| {
            let v: Vec<f64> = stencil(grid, k).iter().map(|f| f.eval(u)).collect();
            let (areas, volume) = control_volume(grid, k);
            flux_divergence(limiter, &v, areas, volume)
        })
        .collect()
}

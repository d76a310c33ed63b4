//! Diagnostics of a diffuse-interface body (a drop or a bubble, phase indicator `c`,
//! `c = 1` inside) on the composite grid of an adaptive forest: its volume `∫ c dV`,
//! centroid `∫ c x dV / ∫ c dV` and mean velocity `∫ c u dV / ∫ c dV` (axisymmetric:
//! the r-weighted volume per radian, so the z components are the 3D ones); the
//! `c = ½` contour by marching squares on the lattice of the finest cell centres, and
//! from it the circularity `2√(πA)/P` (Hysing et al. 2009), the sphericity
//! `π^{1/3}(6V)^{2/3}/S` of the body of revolution, the extents along the axes and the
//! Fourier / Legendre coefficients of the contour radius; the period of a sampled
//! damped oscillation; the Rayleigh (2D) and Lamb (3D) capillary frequencies; the
//! reference figures of Hysing's test case 1.

use super::forest_mac::{CompositeGrid, Slot};
use super::mac::FlowBoundary;
use crate::mesh::Geometry;

/// `∫ c dV` (per radian in axisymmetric geometry).
pub fn phase_volume(grid: &CompositeGrid, c: &[f64]) -> f64 {
    assert_eq!(c.len(), grid.cell_count(), "one value per cell");
    (0..grid.cell_count())
        .map(|k| c[k] * grid.cell_volume(k))
        .sum()
}

/// The centroid `∫ c x dV / ∫ c dV` (cell-centre quadrature; in axisymmetric
/// geometry the `z` component is the 3D centroid's, the `r` component the mean
/// radius weighted by `r`).
pub fn centroid(grid: &CompositeGrid, c: &[f64]) -> [f64; 2] {
    assert_eq!(c.len(), grid.cell_count(), "one value per cell");
    let (mut m, mut mx) = (0.0, [0.0; 2]);
    for (k, &ck) in c.iter().enumerate() {
        let w = ck * grid.cell_volume(k);
        let x = grid.cell_centre(k);
        m += w;
        mx[0] += w * x[0];
        mx[1] += w * x[1];
    }
    [mx[0] / m, mx[1] / m]
}

/// The quadrupole deformation `∫ c q dV / ∫ c dV` about `centre`, `d = x − centre`:
/// Cartesian `q = d₀² − d₁²` (for `r = R(1 + ε cos 2θ)`, `R²ε + O(ε²)`), axisymmetric
/// `q = 2d_z² − d_r²` (`= 2ρ²P₂(cos θ)`; for `r = R(1 + ε P₂(cos θ))`,
/// `(6/7)R²ε + O(ε²)`). Zero for a circle or a sphere; linear in a small mode-2
/// amplitude, so its oscillation is the mode's.
pub fn quadrupole(grid: &CompositeGrid, c: &[f64], centre: [f64; 2]) -> f64 {
    assert_eq!(c.len(), grid.cell_count(), "one value per cell");
    let (mut m, mut mq) = (0.0, 0.0);
    for (k, &ck) in c.iter().enumerate() {
        let w = ck * grid.cell_volume(k);
        let x = grid.cell_centre(k);
        let d = [x[0] - centre[0], x[1] - centre[1]];
        let q = match grid.geometry {
            Geometry::Cartesian => d[0] * d[0] - d[1] * d[1],
            Geometry::Axisymmetric => 2.0 * d[1] * d[1] - d[0] * d[0],
        };
        m += w;
        mq += w * q;
    }
    mq / m
}

/// The face velocities `u` (in `grid.faces()` order) at the cell centres: per axis
/// the mean of the cell's low-side and high-side normal velocity, a side's value
/// being the area-weighted mean of the faces on it (two fine faces on a coarse–fine
/// side) and zero on a wall or the axis, which carry no unknown.
pub fn cell_velocities(grid: &CompositeGrid, u: &[f64]) -> Vec<[f64; 2]> {
    assert_eq!(u.len(), grid.velocity_len(), "one value per face");
    // sums[k][axis][side] = (Σ A u, Σ A).
    let mut sums = vec![[[(0.0, 0.0); 2]; 2]; grid.cell_count()];
    for (f, &uf) in grid.faces().iter().zip(u) {
        let a = f.axis;
        // A face on the axis has zero area; weight it by one so the side mean is 0.
        let w = if f.area > 0.0 { f.area } else { 1.0 };
        let hi = &mut sums[f.minus][a][1];
        hi.0 += w * uf;
        hi.1 += w;
        let lo = &mut sums[f.plus][a][0];
        lo.0 += w * uf;
        lo.1 += w;
    }
    sums.iter()
        .map(|s| {
            [0, 1].map(|a| {
                let side = |(su, sa): (f64, f64)| if sa > 0.0 { su / sa } else { 0.0 };
                0.5 * (side(s[a][0]) + side(s[a][1]))
            })
        })
        .collect()
}

/// The mean velocity of the body `∫ c u dV / ∫ c dV` from the face velocities `u`
/// averaged to cell centres ([`cell_velocities`]); component 1 is the rise velocity.
pub fn mean_velocity(grid: &CompositeGrid, c: &[f64], u: &[f64]) -> [f64; 2] {
    let uc = cell_velocities(grid, u);
    let (mut m, mut mu) = (0.0, [0.0; 2]);
    for (k, &ck) in c.iter().enumerate() {
        let w = ck * grid.cell_volume(k);
        m += w;
        mu[0] += w * uc[k][0];
        mu[1] += w * uc[k][1];
    }
    [mu[0] / m, mu[1] / m]
}

/// The `c = ½` contour: straight segments, each oriented with `c > ½` on its left
/// (counter-clockwise around the body in the `(x, y)` or `(r, z)` plane). Across a
/// symmetry axis only the half in the domain is kept, so in axisymmetric geometry it
/// is the meridian half-contour from axis to axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Contour {
    /// The segments `[start, end]`.
    pub segments: Vec<[[f64; 2]; 2]>,
    /// The grid's geometry.
    pub geometry: Geometry,
}

/// The level traced by [`half_contour`].
const LEVEL: f64 = 0.5;

/// The value of the composite field at the centres of the finest cells: the leaf
/// value where the leaf is that fine, inside a coarser leaf its value plus its
/// central-difference gradient times the offset from its centre (so the contour is
/// second-order accurate in coarse cells too).
#[derive(Clone, Debug)]
pub(crate) struct Lattice {
    /// Finest cell size.
    pub(crate) h: [f64; 2],
    /// Finest cells per axis.
    pub(crate) n: [i64; 2],
    /// Low corner of the domain.
    pub(crate) lo: [f64; 2],
    /// Whether a side is a symmetry axis (mirrored), `[axis][side]`.
    pub(crate) mirror: [[bool; 2]; 2],
    /// Values at `(i, j)`, `0 ≤ i < n₀`, `0 ≤ j < n₁`, axis 0 fastest.
    pub(crate) values: Vec<f64>,
}

impl Lattice {
    pub(crate) fn new(grid: &CompositeGrid, c: &[f64]) -> Self {
        let depth = grid.max_depth();
        let n = grid.cells_per_axis(depth);
        let h = grid.cell_size(depth);
        let mirror =
            [0, 1].map(|a| [0, 1].map(|s| grid.boundaries[a][s] == FlowBoundary::SymmetryAxis));
        let mut gradients: Vec<Option<[f64; 2]>> = vec![None; grid.cell_count()];
        let mut values = Vec::with_capacity((n[0] * n[1]) as usize);
        for j in 0..n[1] {
            for i in 0..n[0] {
                let v = match grid.slot(depth, [i, j]) {
                    Slot::Same(k) => c[k],
                    Slot::Coarser(k) => {
                        let g = *gradients[k].get_or_insert_with(|| gradient(grid, c, k, &mirror));
                        let xk = grid.cell_centre(k);
                        let x = [
                            grid.lo[0] + (i as f64 + 0.5) * h[0],
                            grid.lo[1] + (j as f64 + 0.5) * h[1],
                        ];
                        c[k] + g[0] * (x[0] - xk[0]) + g[1] * (x[1] - xk[1])
                    }
                    Slot::Outside | Slot::Finer => {
                        unreachable!("a finest-depth slot inside the domain is a leaf or in one")
                    }
                };
                values.push(v);
            }
        }
        Lattice {
            h,
            n,
            lo: grid.lo,
            mirror,
            values,
        }
    }

    /// The value at node `(i, j)`, mirrored across a symmetry axis; `None` beyond
    /// another side.
    fn at(&self, p: [i64; 2]) -> Option<f64> {
        let mut q = p;
        for (a, qa) in q.iter_mut().enumerate() {
            if *qa < 0 {
                if !self.mirror[a][0] {
                    return None;
                }
                *qa = -1 - *qa;
            } else if *qa >= self.n[a] {
                if !self.mirror[a][1] {
                    return None;
                }
                *qa = 2 * self.n[a] - 1 - *qa;
            }
            if !(0..self.n[a]).contains(qa) {
                return None;
            }
        }
        Some(self.values[(q[1] * self.n[0] + q[0]) as usize])
    }

    fn position(&self, p: [i64; 2]) -> [f64; 2] {
        [0, 1].map(|a| self.lo[a] + (p[a] as f64 + 0.5) * self.h[a])
    }
}

/// The central-difference gradient of `c` at cell `k` from its neighbours at its own
/// depth (a coarser neighbour's value at its centre, a finer slot's mean of its four
/// children at the slot centre), one-sided at a wall, mirrored at the axis.
fn gradient(grid: &CompositeGrid, c: &[f64], k: usize, mirror: &[[bool; 2]; 2]) -> [f64; 2] {
    let cell = grid.cells()[k];
    let d = cell.depth;
    let xk = grid.cell_centre(k);
    let h = grid.cell_size(d);
    let neighbour = |a: usize, side: i64| -> Option<(f64, f64)> {
        let mut q = cell.index;
        q[a] += side;
        let slot_centre = |q: [i64; 2]| grid.lo[a] + (q[a] as f64 + 0.5) * h[a];
        match grid.slot(d, q) {
            Slot::Same(id) | Slot::Coarser(id) => Some((c[id], grid.cell_centre(id)[a])),
            Slot::Finer => {
                let (mut sum, mut count) = (0.0, 0.0);
                for b in 0..4 {
                    let child = [2 * q[0] + (b & 1), 2 * q[1] + (b >> 1)];
                    if let Some(id) = grid.find_cell(d + 1, child) {
                        sum += c[id];
                        count += 1.0;
                    }
                }
                (count > 0.0).then(|| (sum / count, slot_centre(q)))
            }
            Slot::Outside => {
                let s = usize::from(side > 0);
                // Across the axis the mirror image of this cell: same value, at −x.
                mirror[a][s].then(|| (c[k], 2.0 * grid.lo[a] - xk[a]))
            }
        }
    };
    [0, 1].map(|a| {
        let lo = neighbour(a, -1);
        let hi = neighbour(a, 1);
        match (lo, hi) {
            (Some((vl, xl)), Some((vh, xh))) => (vh - vl) / (xh - xl),
            (Some((vl, xl)), None) => (c[k] - vl) / (xk[a] - xl),
            (None, Some((vh, xh))) => (vh - c[k]) / (xh - xk[a]),
            (None, None) => 0.0,
        }
    })
}

/// Where `c` crosses the level on the edge from `(pa, va)` to `(pb, vb)`.
fn crossing(pa: [f64; 2], va: f64, pb: [f64; 2], vb: f64) -> [f64; 2] {
    let t = (LEVEL - va) / (vb - va);
    [pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])]
}

/// The part of the segment `[a, b]` with `x[axis] ≥ at` (`keep_above`) or `≤ at`.
fn clip(seg: [[f64; 2]; 2], axis: usize, at: f64, keep_above: bool) -> Option<[[f64; 2]; 2]> {
    let inside = |p: [f64; 2]| {
        if keep_above {
            p[axis] >= at
        } else {
            p[axis] <= at
        }
    };
    let [a, b] = seg;
    match (inside(a), inside(b)) {
        (true, true) => Some(seg),
        (false, false) => None,
        (ia, _) => {
            let t = (at - a[axis]) / (b[axis] - a[axis]);
            let m = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            Some(if ia { [a, m] } else { [m, b] })
        }
    }
}

/// The `c = ½` contour of the composite field `c` (see [`Contour`]): marching squares
/// on the lattice of the finest cell centres, values linear along the lattice edges;
/// a saddle square is split by the value at its centre (the mean of its corners).
/// The lattice spans the centres, so a contour within half a finest cell of a wall or
/// a periodic side is not traced there; across a symmetry axis the lattice is
/// mirrored and the contour clipped at the axis.
pub fn half_contour(grid: &CompositeGrid, c: &[f64]) -> Contour {
    assert_eq!(c.len(), grid.cell_count(), "one value per cell");
    let lat = Lattice::new(grid, c);
    let start = [0, 1].map(|a| if lat.mirror[a][0] { -1 } else { 0 });
    let end = [0, 1].map(|a| {
        if lat.mirror[a][1] {
            lat.n[a]
        } else {
            lat.n[a] - 1
        }
    });
    let mut segments = Vec::new();
    for j in start[1]..end[1] {
        for i in start[0]..end[0] {
            // Corners counter-clockwise: 00, 10, 11, 01.
            let idx = [[i, j], [i + 1, j], [i + 1, j + 1], [i, j + 1]];
            let mut v = [0.0; 4];
            let mut ok = true;
            for (q, p) in idx.iter().enumerate() {
                match lat.at(*p) {
                    Some(x) => v[q] = x,
                    None => ok = false,
                }
            }
            if !ok {
                continue;
            }
            let inside = v.map(|x| x > LEVEL);
            let n_inside = inside.iter().filter(|&&b| b).count();
            if n_inside == 0 || n_inside == 4 {
                continue;
            }
            let pos = idx.map(|p| lat.position(p));
            // Edge e joins corners e and e + 1 (mod 4).
            let edge_point = |e: usize| crossing(pos[e], v[e], pos[(e + 1) % 4], v[(e + 1) % 4]);
            let cuts: Vec<usize> = (0..4)
                .filter(|&e| inside[e] != inside[(e + 1) % 4])
                .collect();
            // Each segment cuts off one corner (between its two edges) or splits the
            // square; orient it with the inside on its left.
            let mut pairs: Vec<(usize, usize)> = Vec::new();
            if cuts.len() == 2 {
                pairs.push((cuts[0], cuts[1]));
            } else {
                let centre_inside = v.iter().sum::<f64>() / 4.0 > LEVEL;
                for (q, &corner_inside) in inside.iter().enumerate() {
                    if corner_inside != centre_inside {
                        // Corner q lies between edges q − 1 and q.
                        pairs.push(((q + 3) % 4, q));
                    }
                }
            }
            for (e0, e1) in pairs {
                let a = edge_point(e0);
                let b = edge_point(e1);
                // Which side of a → b the inside corners lie on.
                let mut side = 0.0;
                for q in 0..4 {
                    let s = (b[0] - a[0]) * (pos[q][1] - a[1]) - (b[1] - a[1]) * (pos[q][0] - a[0]);
                    side += if inside[q] { s } else { -s };
                }
                let mut seg = if side >= 0.0 { [a, b] } else { [b, a] };
                let mut kept = true;
                for ax in 0..2 {
                    for s in 0..2 {
                        if lat.mirror[ax][s] && kept {
                            let at = if s == 0 { grid.lo[ax] } else { grid.hi[ax] };
                            match clip(seg, ax, at, s == 0) {
                                Some(x) => seg = x,
                                None => kept = false,
                            }
                        }
                    }
                }
                if kept && seg[0] != seg[1] {
                    segments.push(seg);
                }
            }
        }
    }
    Contour {
        segments,
        geometry: grid.geometry,
    }
}

fn length(s: &[[f64; 2]; 2]) -> f64 {
    (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1])
}

impl Contour {
    /// Its length `Σ |b − a|` (in the plane; the meridian half in axisymmetric
    /// geometry).
    pub fn length(&self) -> f64 {
        self.segments.iter().map(length).sum()
    }

    /// The plane area it encloses, `½ Σ a × b` (with a symmetry axis at `x₀ = 0`
    /// the half-section closed along the axis, which adds nothing).
    pub fn enclosed_area(&self) -> f64 {
        0.5 * self
            .segments
            .iter()
            .map(|[a, b]| a[0] * b[1] - a[1] * b[0])
            .sum::<f64>()
    }

    /// The volume per radian of the body of revolution it bounds about `r = 0`,
    /// `∬ r dr dz = ∮ (r²/2) dz` (Green), exact for the polygon.
    pub fn revolved_volume(&self) -> f64 {
        self.segments
            .iter()
            .map(|[a, b]| (b[1] - a[1]) * (a[0] * a[0] + a[0] * b[0] + b[0] * b[0]) / 6.0)
            .sum()
    }

    /// The area per radian of the surface of revolution, `Σ r̄ |b − a|` (a frustum's
    /// lateral area is `2π r̄ L`).
    pub fn revolved_area(&self) -> f64 {
        self.segments
            .iter()
            .map(|s| 0.5 * (s[0][0] + s[1][0]).abs() * length(s))
            .sum()
    }

    /// Circularity `P_a / P_b = 2√(πA)/P` of the plane shape (Hysing et al. 2009):
    /// the perimeter of the circle of the same area over the perimeter. In
    /// axisymmetric geometry the meridian section (the half-contour mirrored across
    /// the axis: twice the area and twice the length).
    pub fn circularity(&self) -> f64 {
        let (a, p) = match self.geometry {
            Geometry::Cartesian => (self.enclosed_area(), self.length()),
            Geometry::Axisymmetric => (2.0 * self.enclosed_area(), 2.0 * self.length()),
        };
        2.0 * (std::f64::consts::PI * a).sqrt() / p
    }

    /// Sphericity `π^{1/3}(6V)^{2/3}/S` of the body of revolution (the area of the
    /// sphere of the same volume over the area); `None` in Cartesian geometry.
    pub fn sphericity(&self) -> Option<f64> {
        match self.geometry {
            Geometry::Cartesian => None,
            Geometry::Axisymmetric => {
                let two_pi = 2.0 * std::f64::consts::PI;
                let v = two_pi * self.revolved_volume();
                let s = two_pi * self.revolved_area();
                Some(std::f64::consts::PI.cbrt() * (6.0 * v).powf(2.0 / 3.0) / s)
            }
        }
    }

    /// Where the contour crosses the line `x[1 − axis] = at`: the coordinates along
    /// `axis`, sorted.
    pub fn crossings(&self, axis: usize, at: f64) -> Vec<f64> {
        let o = 1 - axis;
        let mut out: Vec<f64> = self
            .segments
            .iter()
            .filter_map(|[a, b]| {
                // Half-open in the transverse coordinate so a crossing through a
                // segment end is counted once.
                let (lo, hi) = if a[o] <= b[o] { (a, b) } else { (b, a) };
                (lo[o] <= at && at < hi[o]).then(|| {
                    let t = (at - lo[o]) / (hi[o] - lo[o]);
                    lo[axis] + t * (hi[axis] - lo[axis])
                })
            })
            .collect();
        out.sort_by(f64::total_cmp);
        out
    }

    /// The half-extent of the contour along `axis` through `centre`: half the distance
    /// between the outermost crossings of the line through `centre` along `axis`; in
    /// axisymmetric geometry along `r` (axis 0) the outermost crossing's radius (the
    /// mirror image supplies the other side). `None` without a crossing.
    pub fn semi_axis(&self, axis: usize, centre: [f64; 2]) -> Option<f64> {
        let x = self.crossings(axis, centre[1 - axis]);
        let (first, last) = (*x.first()?, *x.last()?);
        match (self.geometry, axis) {
            (Geometry::Axisymmetric, 0) => Some(last),
            (Geometry::Axisymmetric, _) | (Geometry::Cartesian, _) => Some(0.5 * (last - first)),
        }
    }

    /// `∫ r(θ) w(θ) dθ` along the polygon seen from `centre`, `θ` measured from axis
    /// `from`: per segment `p(s) = a + s(b − a)` two-point Gauss in `s` of
    /// `r w(θ) |dθ/ds|`, `dθ/ds = ((p − centre) × (b − a)) / |p − centre|²`.
    fn radial_integral(&self, centre: [f64; 2], from: usize, w: impl Fn(f64) -> f64) -> f64 {
        let g = 0.5 / 3f64.sqrt();
        self.segments
            .iter()
            .map(|&[a, b]| {
                let t = [b[0] - a[0], b[1] - a[1]];
                [0.5 - g, 0.5 + g]
                    .iter()
                    .map(|&s| {
                        let d = [a[0] + s * t[0] - centre[0], a[1] + s * t[1] - centre[1]];
                        let r2 = d[0] * d[0] + d[1] * d[1];
                        let dtheta = (d[0] * t[1] - d[1] * t[0]) / r2;
                        let theta = d[1 - from].atan2(d[from]);
                        0.5 * r2.sqrt() * w(theta) * dtheta.abs()
                    })
                    .sum::<f64>()
            })
            .sum()
    }

    /// The Fourier coefficient `a_n = (1/π) ∮ r(θ) cos(nθ) dθ` of the contour radius
    /// about `centre`, `θ` from axis 0 (`a_0` with `1/(2π)`: the mean radius); for
    /// `r = R(1 + ε cos 2θ)`, `a_2 = εR`. The contour must be star-shaped about
    /// `centre`.
    pub fn fourier_mode(&self, centre: [f64; 2], n: u32) -> f64 {
        let nf = n as f64;
        let scale = if n == 0 { 0.5 } else { 1.0 } / std::f64::consts::PI;
        scale * self.radial_integral(centre, 0, |t| (nf * t).cos())
    }

    /// The Legendre coefficient `b_n = (2n + 1)/2 ∫₀^π r(θ) P_n(cos θ) sin θ dθ` of the
    /// meridian half-contour radius about the point `centre` on the axis, `θ` from the
    /// `z` axis; for `r = R(1 + ε P₂(cos θ))`, `b_2 = εR`.
    pub fn legendre_mode(&self, centre: [f64; 2], n: u32) -> f64 {
        let k = (2 * n + 1) as f64 / 2.0;
        k * self.radial_integral(centre, 1, |t| legendre(n, t.cos()) * t.sin().abs())
    }
}

/// The Legendre polynomial `P_n(x)` (Bonnet's recursion).
pub fn legendre(n: u32, x: f64) -> f64 {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return p0;
    }
    for k in 1..n {
        let kf = k as f64;
        let p2 = ((2.0 * kf + 1.0) * x * p1 - kf * p0) / (kf + 1.0);
        p0 = p1;
        p1 = p2;
    }
    p1
}

/// The circularity of the body `c` ([`half_contour`] then [`Contour::circularity`]).
pub fn circularity(grid: &CompositeGrid, c: &[f64]) -> f64 {
    half_contour(grid, c).circularity()
}

/// A period measured from a sampled oscillation.
#[derive(Clone, Debug, PartialEq)]
pub struct Period {
    /// The period.
    pub period: f64,
    /// The event times it was measured from (extrema or crossings), in order.
    pub events: Vec<f64>,
    /// Half-periods spanned (an even number: a drifting mean shifts alternate events
    /// in opposite directions, which cancels over whole periods).
    pub half_periods: usize,
}

/// The vertex of the parabola through three samples (unequal spacing).
fn parabola_vertex(t: [f64; 3], v: [f64; 3]) -> f64 {
    let f01 = (v[1] - v[0]) / (t[1] - t[0]);
    let f12 = (v[2] - v[1]) / (t[2] - t[1]);
    let f012 = (f12 - f01) / (t[2] - t[0]);
    if f012 == 0.0 {
        return t[1];
    }
    0.5 * (t[0] + t[1]) - f01 / (2.0 * f012)
}

/// The times of the interior extrema of `values(times)`, in order: an extremum is
/// confirmed once the signal has moved `swing` away from it (hysteresis, so sampling
/// noise below `swing` makes no extra extremum), its time refined by the parabola
/// through the three samples around it; an extremum at the first or last sample is
/// left out.
pub fn extremum_times(times: &[f64], values: &[f64], swing: f64) -> Vec<f64> {
    assert_eq!(times.len(), values.len(), "one value per time");
    #[derive(Clone, Copy, PartialEq)]
    enum Seek {
        Either,
        Max,
        Min,
    }
    let mut seek = Seek::Either;
    let (mut imax, mut imin) = (0usize, 0usize);
    let mut found: Vec<usize> = Vec::new();
    for i in 0..values.len() {
        if values[i] > values[imax] {
            imax = i;
        }
        if values[i] < values[imin] {
            imin = i;
        }
        if seek != Seek::Min && values[imax] - values[i] >= swing {
            found.push(imax);
            seek = Seek::Min;
            imin = i;
        } else if seek != Seek::Max && values[i] - values[imin] >= swing {
            found.push(imin);
            seek = Seek::Max;
            imax = i;
        }
    }
    found
        .into_iter()
        .filter(|&i| i > 0 && i + 1 < values.len())
        .map(|i| {
            parabola_vertex(
                [times[i - 1], times[i], times[i + 1]],
                [values[i - 1], values[i], values[i + 1]],
            )
        })
        .collect()
}

/// The period from the spacing of the interior extrema of `values(times)`
/// ([`extremum_times`], [`period_from_events`]). The successive extrema of
/// `m + A e^{−γt} cos(ωt + φ)` are exactly `π/ω` apart. `None` with fewer than three
/// extrema (one period).
pub fn period_from_extrema(times: &[f64], values: &[f64], swing: f64) -> Option<Period> {
    spacing(extremum_times(times, values, swing))
}

/// The period from the crossings of the time-weighted mean (trapezoid rule) of
/// `values(times)`, each crossing time linear between its two samples; `None` with
/// fewer than three crossings.
pub fn period_from_crossings(times: &[f64], values: &[f64]) -> Option<Period> {
    assert_eq!(times.len(), values.len(), "one value per time");
    if times.len() < 2 {
        return None;
    }
    let mut integral = 0.0;
    for i in 1..times.len() {
        integral += 0.5 * (values[i] + values[i - 1]) * (times[i] - times[i - 1]);
    }
    let mean = integral / (times[times.len() - 1] - times[0]);
    let mut events = Vec::new();
    for i in 1..times.len() {
        let (a, b) = (values[i - 1] - mean, values[i] - mean);
        if (a < 0.0 && b >= 0.0) || (a >= 0.0 && b < 0.0) {
            events.push(times[i - 1] + a / (a - b) * (times[i] - times[i - 1]));
        }
    }
    spacing(events)
}

/// The period from successive half-period events (extrema or crossings, in order):
/// twice their mean spacing over an even number of half-periods (the last event
/// dropped if needed); `None` with fewer than three.
pub fn period_from_events(events: Vec<f64>) -> Option<Period> {
    spacing(events)
}

/// Twice the mean spacing of the events over an even number of half-periods.
fn spacing(mut events: Vec<f64>) -> Option<Period> {
    if events.len() < 3 {
        return None;
    }
    if events.len().is_multiple_of(2) {
        events.pop();
    }
    let half_periods = events.len() - 1;
    let period = 2.0 * (events[half_periods] - events[0]) / half_periods as f64;
    Some(Period {
        period,
        events,
        half_periods,
    })
}

/// Rayleigh's angular frequency of mode `n` of a 2D (cylindrical) inviscid drop of
/// radius `radius` and density `rho_inner` in a fluid of density `rho_outer`:
/// `ω² = n(n² − 1)σ / ((ρ_i + ρ_o)R³)`.
pub fn rayleigh_frequency(n: u32, sigma: f64, radius: f64, rho_inner: f64, rho_outer: f64) -> f64 {
    let n = n as f64;
    (n * (n * n - 1.0) * sigma / ((rho_inner + rho_outer) * radius.powi(3))).sqrt()
}

/// Lamb's angular frequency of axisymmetric mode `n` of a spherical inviscid drop in
/// another fluid: `ω² = n(n − 1)(n + 1)(n + 2)σ / (R³[(n + 1)ρ_i + nρ_o])` (with
/// `ρ_o = 0`, Rayleigh's `n(n − 1)(n + 2)σ/(ρR³)`).
pub fn lamb_frequency(n: u32, sigma: f64, radius: f64, rho_inner: f64, rho_outer: f64) -> f64 {
    let n = n as f64;
    let k = n * (n - 1.0) * (n + 1.0) * (n + 2.0);
    (k * sigma / (radius.powi(3) * ((n + 1.0) * rho_inner + n * rho_outer))).sqrt()
}

/// Hysing et al. (2009), "Quantitative benchmark computations of two-dimensional
/// bubble dynamics", Int. J. Numer. Meth. Fluids 60:1259–1288, test case 1. The
/// set-up (domain, bubble, boundary conditions, the ratios 10 and the definitions of
/// circularity, centroid and mean velocity) as on the FeatFlow benchmark pages
/// (featflow.de/en/benchmarks/cfdbenchmarking/bubble, checked); the reference figures
/// are those the project's task brief quotes from the paper (not found in the
/// searchable sources here: re-check against the paper's table).
pub mod hysing {
    /// Density of the liquid `ρ₁`.
    pub const RHO_LIQUID: f64 = 1000.0;
    /// Density of the bubble `ρ₂`.
    pub const RHO_BUBBLE: f64 = 100.0;
    /// Viscosity of the liquid `μ₁`.
    pub const MU_LIQUID: f64 = 10.0;
    /// Viscosity of the bubble `μ₂`.
    pub const MU_BUBBLE: f64 = 1.0;
    /// Gravity `g` (downwards along `y`).
    pub const GRAVITY: f64 = 0.98;
    /// Surface tension `σ`.
    pub const SIGMA: f64 = 24.5;
    /// Domain `[0, 1] × [0, 2]`: low corner.
    pub const LO: [f64; 2] = [0.0, 0.0];
    /// Domain high corner.
    pub const HI: [f64; 2] = [1.0, 2.0];
    /// Initial bubble radius.
    pub const RADIUS: f64 = 0.25;
    /// Initial bubble centre.
    pub const CENTRE: [f64; 2] = [0.5, 0.5];
    /// End time.
    pub const T_END: f64 = 3.0;
    /// Reference maximum rise velocity.
    pub const MAX_RISE_VELOCITY: f64 = 0.2417;
    /// Time of the maximum rise velocity.
    pub const T_MAX_RISE_VELOCITY: f64 = 0.9213;
    /// Reference minimum circularity.
    pub const MIN_CIRCULARITY: f64 = 0.9013;
    /// Time of the minimum circularity.
    pub const T_MIN_CIRCULARITY: f64 = 1.9;
    /// Reference centroid height at `t = 3`.
    pub const FINAL_CENTROID_Y: f64 = 1.0813;
}

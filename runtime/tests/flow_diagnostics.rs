//! Body diagnostics (`flow::diagnostics`) against analytic shapes: diffuse circles,
//! ellipses, spheres and spheroids `c = ½[1 + tanh(φ/(2ℓ))]` (`φ = 0` on the exact
//! curve) on uniform and adapted forests, Cartesian and axisymmetric: volume against
//! the tanh profile's moments, centroid, mean velocity of linear velocity fields,
//! circularity against Ramanujan's ellipse perimeter, sphericity against the
//! spheroid's area, extents, Fourier and Legendre coefficients of the contour radius
//! against quadrature of the exact radius; the period estimators against a sampled
//! damped cosine; the Rayleigh and Lamb frequencies against hand values.

use onsager_runtime::flow::diagnostics::{
    self as diag, centroid, half_contour, lamb_frequency, mean_velocity, period_from_crossings,
    period_from_extrema, phase_volume, quadrupole, rayleigh_frequency,
};
use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::validation::refine_where;
use onsager_runtime::mesh::{BlockLayout, Boundary, Domain, Forest, Geometry};
use std::f64::consts::PI;

/// Interface length of the fields.
const ELL: f64 = 0.01;

/// `[0, 1]²` Cartesian with walls, or `(r, z) ∈ [0, 1] × [0, 2]` about the axis.
fn domain(geometry: Geometry) -> (Domain<2>, [[FlowBoundary; 2]; 2], [usize; 2]) {
    match geometry {
        Geometry::Cartesian => (
            Domain {
                lo: [0.0, 0.0],
                hi: [1.0, 1.0],
                boundaries: [[Boundary::Wall; 2]; 2],
                geometry,
            },
            [[FlowBoundary::FreeSlip; 2]; 2],
            [4, 4],
        ),
        Geometry::Axisymmetric => (
            Domain {
                lo: [0.0, 0.0],
                hi: [1.0, 2.0],
                boundaries: [
                    [Boundary::SymmetryAxis, Boundary::Wall],
                    [Boundary::Wall, Boundary::Wall],
                ],
                geometry,
            },
            [
                [FlowBoundary::SymmetryAxis, FlowBoundary::FreeSlip],
                [FlowBoundary::FreeSlip, FlowBoundary::FreeSlip],
            ],
            [4, 8],
        ),
    }
}

/// An ellipse (semi-axes `a` along x, `b` along y) about `centre`; its level
/// function `φ = m(1 − ρ)`, `ρ = |((x − x₀)/a, (y − y₀)/b)|`, `m = min(a, b)`, is zero on
/// the ellipse and close to the signed distance near it.
#[derive(Clone, Copy)]
struct Ellipse {
    centre: [f64; 2],
    a: f64,
    b: f64,
}

impl Ellipse {
    fn phi(&self, x: [f64; 2]) -> f64 {
        let rho = ((x[0] - self.centre[0]) / self.a).hypot((x[1] - self.centre[1]) / self.b);
        self.a.min(self.b) * (1.0 - rho)
    }

    fn c(&self, x: [f64; 2]) -> f64 {
        0.5 * (1.0 + (self.phi(x) / (2.0 * ELL)).tanh())
    }

    /// Its radius in the direction `θ` from axis 0.
    fn radius(&self, t: f64) -> f64 {
        let (a, b) = (self.a, self.b);
        a * b / ((b * t.cos()).powi(2) + (a * t.sin()).powi(2)).sqrt()
    }
}

/// The forest of 16-cell blocks uniform at `level`, then refined once per entry of
/// `bands`, the blocks (of half-diagonal `δ`) whose centre lies within `band + δ` of
/// the interface and, with `upper`, above the centre.
fn grid(
    geometry: Geometry,
    shape: Ellipse,
    level: u8,
    bands: &[f64],
    upper: bool,
) -> CompositeGrid {
    let (d, flow, roots) = domain(geometry);
    let mut f = Forest::uniform(d, roots, BlockLayout::new(16), level).unwrap();
    for (i, &band) in bands.iter().enumerate() {
        let size = (d.hi[0] - d.lo[0]) / (roots[0] << (level as usize + i)) as f64;
        let reach = band + size / 2f64.sqrt();
        f = refine_where(f, 1, |x| {
            shape.phi(x).abs() < reach && (!upper || x[1] > shape.centre[1])
        });
    }
    CompositeGrid::from_forest(&f, flow).unwrap()
}

fn field(g: &CompositeGrid, shape: Ellipse) -> Vec<f64> {
    (0..g.cell_count())
        .map(|k| shape.c(g.cell_centre(k)))
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// `∫ c dA` of the tanh circle: `πR² + π³ℓ²/3` (the profile's first moment
/// `∫ s g(s) ds = π²ℓ²/6`, `g` its odd deviation from the step).
fn circle_area(r: f64) -> f64 {
    PI * r * r + PI.powi(3) * ELL * ELL / 3.0
}

/// `∫ c dV / (2π)` of the tanh sphere: `(2/3)(R³ + π²ℓ²R)`.
fn sphere_volume_per_radian(r: f64) -> f64 {
    (2.0 / 3.0) * (r.powi(3) + PI * PI * ELL * ELL * r)
}

/// Ramanujan's perimeter of the ellipse (relative error ~ 1e-10 at b/a = 0.8).
fn ramanujan(a: f64, b: f64) -> f64 {
    PI * (3.0 * (a + b) - ((3.0 * a + b) * (a + 3.0 * b)).sqrt())
}

/// `∫ f(θ) dθ` over `[lo, hi]` by the composite midpoint rule on 200 000 points.
fn quadrature(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let n = 200_000;
    let h = (hi - lo) / n as f64;
    (0..n).map(|i| f(lo + (i as f64 + 0.5) * h)).sum::<f64>() * h
}

const CIRCLE: Ellipse = Ellipse {
    centre: [0.43, 0.57],
    a: 0.25,
    b: 0.25,
};
const ELLIPSE: Ellipse = Ellipse {
    centre: [0.52, 0.47],
    a: 0.3,
    b: 0.22,
};

/// Uniform h = 1/128; h = 1/64 adapted twice to h = 1/256 around the interface; and
/// h = 1/128 adapted once around its upper half only, so the lower half is traced
/// through the coarse-cell reconstruction and the contour crosses coarse–fine
/// interfaces.
fn grids(geometry: Geometry, shape: Ellipse) -> Vec<(&'static str, CompositeGrid)> {
    vec![
        ("uniform", grid(geometry, shape, 1, &[], false)),
        ("adapted", grid(geometry, shape, 0, &[0.05, 0.05], false)),
        ("partly adapted", grid(geometry, shape, 1, &[0.05], true)),
    ]
}

#[test]
fn circle_volume_and_centroid() {
    for (name, g) in grids(Geometry::Cartesian, CIRCLE) {
        let c = field(&g, CIRCLE);
        let v = phase_volume(&g, &c);
        // The midpoint rule is super-convergent on a uniform grid (c is constant at
        // the walls); where the cell size changes across the interface it errs by
        // about (h²/24)∫|∂²c| ~ 1e-6 of the area at h = 1/128.
        assert!(rel(v, circle_area(CIRCLE.a)) < 1e-5, "{name}: area {v}");
        let x = centroid(&g, &c);
        for a in 0..2 {
            assert!(
                (x[a] - CIRCLE.centre[a]).abs() < 2e-5,
                "{name}: centroid {x:?}"
            );
        }
    }
}

#[test]
fn sphere_volume_and_centroid_axisymmetric() {
    let sphere = Ellipse {
        centre: [0.0, 0.9],
        a: 0.3,
        b: 0.3,
    };
    for (name, g) in grids(Geometry::Axisymmetric, sphere) {
        let c = field(&g, sphere);
        let v = phase_volume(&g, &c);
        // The value at the centre times the r-weighted volume errs by ∂_r c h²/12 per
        // unit r-width, (h²/12)·2R in all: 1.7e-4 of the volume at h = 1/128.
        assert!(
            rel(v, sphere_volume_per_radian(0.3)) < 2e-4,
            "{name}: volume {v}"
        );
        let z = centroid(&g, &c)[1];
        assert!((z - 0.9).abs() < 2e-5, "{name}: centroid z {z}");
    }
}

#[test]
fn mean_velocity_of_linear_fields_is_the_centroid_value() {
    // u = (0.3 + 0.5y, −0.2 + 0.7x): its face values average exactly to the cell
    // centres, so the c-weighted mean is the value at the centroid, except in the
    // cells at the side walls (no unknown there: 0 instead of the linear value),
    // where c ≤ 1e-7.
    for (name, g) in grids(Geometry::Cartesian, ELLIPSE) {
        let c = field(&g, ELLIPSE);
        let exact = |x: [f64; 2]| [0.3 + 0.5 * x[1], -0.2 + 0.7 * x[0]];
        let u: Vec<f64> = g.faces().iter().map(|f| exact(f.centre)[f.axis]).collect();
        let m = mean_velocity(&g, &c, &u);
        let e = exact(centroid(&g, &c));
        for a in 0..2 {
            assert!((m[a] - e[a]).abs() < 1e-7, "{name}: {m:?} vs {e:?}");
        }
    }
    // Axisymmetric rise at uniform speed: every z face 0.37, the body mean 0.37.
    let sphere = Ellipse {
        centre: [0.0, 0.9],
        a: 0.3,
        b: 0.3,
    };
    for (name, g) in grids(Geometry::Axisymmetric, sphere) {
        let c = field(&g, sphere);
        let u: Vec<f64> = g
            .faces()
            .iter()
            .map(|f| if f.axis == 1 { 0.37 } else { 0.0 })
            .collect();
        let m = mean_velocity(&g, &c, &u);
        assert!(
            (m[1] - 0.37).abs() < 1e-12 && m[0].abs() < 1e-15,
            "{name}: {m:?}"
        );
    }
}

#[test]
fn circularity_of_circle_and_ellipse() {
    for (name, g) in grids(Geometry::Cartesian, CIRCLE) {
        let k = half_contour(&g, &field(&g, CIRCLE));
        assert!(
            rel(k.length(), 2.0 * PI * CIRCLE.a) < 2e-4,
            "{name}: length {}",
            k.length()
        );
        assert!(
            rel(k.enclosed_area(), PI * CIRCLE.a * CIRCLE.a) < 2e-4,
            "{name}"
        );
        assert!(
            (k.circularity() - 1.0).abs() < 2e-4,
            "{name}: {}",
            k.circularity()
        );
    }
    let (a, b) = (ELLIPSE.a, ELLIPSE.b);
    let exact = 2.0 * PI * (a * b).sqrt() / ramanujan(a, b);
    for (name, g) in grids(Geometry::Cartesian, ELLIPSE) {
        let k = half_contour(&g, &field(&g, ELLIPSE));
        assert!(
            rel(k.length(), ramanujan(a, b)) < 2e-4,
            "{name}: length {}",
            k.length()
        );
        assert!(rel(k.enclosed_area(), PI * a * b) < 2e-4, "{name}");
        let circ = diag::circularity(&g, &field(&g, ELLIPSE));
        assert!((circ - exact).abs() < 2e-4, "{name}: {circ} vs {exact}");
    }
}

#[test]
fn ellipse_extents_and_fourier_mode() {
    let t = |th: f64| ELLIPSE.radius(th);
    let a2 = quadrature(0.0, 2.0 * PI, |th| t(th) * (2.0 * th).cos()) / PI;
    let a0 = quadrature(0.0, 2.0 * PI, t) / (2.0 * PI);
    for (name, g) in grids(Geometry::Cartesian, ELLIPSE) {
        let k = half_contour(&g, &field(&g, ELLIPSE));
        let sx = k.semi_axis(0, ELLIPSE.centre).unwrap();
        let sy = k.semi_axis(1, ELLIPSE.centre).unwrap();
        assert!(
            (sx - ELLIPSE.a).abs() < 1e-4 && (sy - ELLIPSE.b).abs() < 1e-4,
            "{name}: {sx} {sy}"
        );
        let m2 = k.fourier_mode(ELLIPSE.centre, 2);
        let m0 = k.fourier_mode(ELLIPSE.centre, 0);
        // Chords and edge interpolation are O(h²): 2e-4 of the radius at h = 1/128.
        assert!((m2 - a2).abs() < 2e-4 * a0, "{name}: a2 {m2} vs {a2}");
        assert!(rel(m0, a0) < 2e-4, "{name}: a0 {m0} vs {a0}");
        // A circle has no mode 2.
        let kc = half_contour(&g, &field(&g, CIRCLE));
        assert!(kc.fourier_mode(CIRCLE.centre, 2).abs() < 1e-5, "{name}");
    }
}

#[test]
fn spheroid_sphericity_extents_and_legendre_mode() {
    // Prolate spheroid, semi-axes a = 0.22 (r), b = 0.3 (z).
    let s = Ellipse {
        centre: [0.0, 0.95],
        a: 0.22,
        b: 0.3,
    };
    let (a, b) = (s.a, s.b);
    let e = (1.0 - a * a / (b * b)).sqrt();
    let area = 2.0 * PI * a * a * (1.0 + b / (a * e) * e.asin());
    let volume = 4.0 / 3.0 * PI * a * a * b;
    let sphericity = PI.cbrt() * (6.0 * volume).powf(2.0 / 3.0) / area;
    // θ from the z axis: radius ab/√((a cos θ)² + (b sin θ)²) (a on r, b on z).
    let radius = |th: f64| a * b / ((a * th.cos()).powi(2) + (b * th.sin()).powi(2)).sqrt();
    let b2 = 2.5
        * quadrature(0.0, PI, |th| {
            radius(th) * diag::legendre(2, th.cos()) * th.sin()
        });
    for (name, g) in grids(Geometry::Axisymmetric, s) {
        let k = half_contour(&g, &field(&g, s));
        assert!(
            rel(k.revolved_volume(), volume / (2.0 * PI)) < 3e-4,
            "{name}: volume"
        );
        assert!(
            rel(k.revolved_area(), area / (2.0 * PI)) < 3e-4,
            "{name}: area"
        );
        let sph = k.sphericity().unwrap();
        assert!(
            (sph - sphericity).abs() < 2e-4,
            "{name}: {sph} vs {sphericity}"
        );
        let sr = k.semi_axis(0, s.centre).unwrap();
        let sz = k.semi_axis(1, s.centre).unwrap();
        assert!(
            (sr - a).abs() < 1e-4 && (sz - b).abs() < 1e-4,
            "{name}: {sr} {sz}"
        );
        let m2 = k.legendre_mode(s.centre, 2);
        assert!((m2 - b2).abs() < 2e-4 * a, "{name}: b2 {m2} vs {b2}");
        // The meridian section of the spheroid is the ellipse: Ramanujan again.
        let circ = 2.0 * PI * (a * b).sqrt() / ramanujan(a, b);
        assert!((k.circularity() - circ).abs() < 2e-4, "{name}: circularity");
    }
}

#[test]
fn period_of_a_sampled_damped_cosine() {
    // y = 0.3 + 0.05 e^{−γt} cos(ωt + 0.4), sampled at uneven steps over 4 periods.
    let (omega, gamma) = (2.0 * PI / 0.7, 0.3);
    let period = 2.0 * PI / omega;
    let mut times = Vec::new();
    let mut t = 0.0;
    let mut i = 0u32;
    while t < 4.0 * period {
        times.push(t);
        // Steps between 0.01 and 0.016 of a period, deterministic.
        t += period * (0.01 + 0.006 * ((i * 7919) % 13) as f64 / 12.0);
        i += 1;
    }
    let y: Vec<f64> = times
        .iter()
        .map(|&t| 0.3 + 0.05 * (-gamma * t).exp() * (omega * t + 0.4).cos())
        .collect();
    let ext = period_from_extrema(&times, &y, 0.01).unwrap();
    assert!(ext.half_periods >= 6, "{:?}", ext.half_periods);
    assert!(
        rel(ext.period, period) < 2e-4,
        "extrema {} vs {period}",
        ext.period
    );
    let cross = period_from_crossings(&times, &y).unwrap();
    assert!(cross.half_periods >= 6);
    assert!(
        rel(cross.period, period) < 2e-3,
        "crossings {} vs {period}",
        cross.period
    );
    // The exact extrema of the damped cosine: ωt + 0.4 + atan(γ/ω) = kπ.
    let shift = (gamma / omega).atan();
    for &te in &ext.events {
        let k = ((omega * te + 0.4 + shift) / PI).round();
        let exact = (k * PI - 0.4 - shift) / omega;
        assert!(
            (te - exact).abs() < 1e-3 * period,
            "extremum {te} vs {exact}"
        );
    }
    // Less than one period: no figure.
    let n = times.iter().position(|&t| t > 0.8 * period).unwrap();
    assert!(period_from_extrema(&times[..n], &y[..n], 0.01).is_none());
    // Determinism: the same samples give the same bits.
    let again = period_from_extrema(&times, &y, 0.01).unwrap();
    assert_eq!(again.period.to_bits(), ext.period.to_bits());
}

#[test]
fn noise_below_the_swing_makes_no_extremum() {
    let period = 1.0;
    let times: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
    let y: Vec<f64> = times
        .iter()
        .enumerate()
        .map(|(i, &t)| (2.0 * PI * t).cos() + if i % 2 == 0 { 1e-3 } else { -1e-3 })
        .collect();
    let p = period_from_extrema(&times, &y, 0.1).unwrap();
    assert_eq!(p.events.len(), 7, "{:?}", p.events);
    assert!(rel(p.period, period) < 1e-2, "{}", p.period);
}

#[test]
fn rayleigh_and_lamb_frequencies_by_hand() {
    // n = 2, σ = 1, R = 1, ρ_i = ρ_o = 1: ω² = 2·3/2 = 3 (2D); 2·1·3·4/(3 + 2) = 24/5 (3D).
    assert!((rayleigh_frequency(2, 1.0, 1.0, 1.0, 1.0) - 3f64.sqrt()).abs() < 1e-15);
    assert!((lamb_frequency(2, 1.0, 1.0, 1.0, 1.0) - (24.0f64 / 5.0).sqrt()).abs() < 1e-15);
    // Lamb with no outer fluid is Rayleigh's free drop n(n − 1)(n + 2)σ/(ρR³).
    let (sigma, r, rho): (f64, f64, f64) = (0.7, 0.3, 2.0);
    let free = (2.0 * 1.0 * 4.0 * sigma / (rho * r.powi(3))).sqrt();
    assert!(rel(lamb_frequency(2, sigma, r, rho, 0.0), free) < 1e-15);
    // Scaling ω ∝ R^{−3/2}.
    let ratio =
        rayleigh_frequency(3, 1.0, 0.5, 1.0, 0.1) / rayleigh_frequency(3, 1.0, 2.0, 1.0, 0.1);
    assert!(rel(ratio, 8.0) < 1e-14);
}

/// The diagnostics of one field are the same bits in a rayon pool of 1, 2 and 4
/// threads (the run's thread count must not reach its outputs).
#[test]
fn diagnostics_do_not_depend_on_the_thread_count() {
    let g = grid(Geometry::Cartesian, ELLIPSE, 0, &[0.05, 0.05], false);
    let c = field(&g, ELLIPSE);
    let figures = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| {
                let contour = half_contour(&g, &c);
                let x = centroid(&g, &c);
                let q = quadrupole(&g, &c, ELLIPSE.centre);
                let figures = [
                    contour.circularity().to_bits(),
                    x[0].to_bits(),
                    x[1].to_bits(),
                    q.to_bits(),
                ];
                (contour, figures)
            })
    };
    let (one, one_bits) = figures(1);
    for threads in [2, 4] {
        let (other, other_bits) = figures(threads);
        assert_eq!(one, other, "{threads} threads: contour");
        assert_eq!(one_bits, other_bits, "{threads} threads");
    }
}

/// `∫₀^∞ ρ^k c dρ` of the tanh step at `ρ = 1` of width `λ` (in `ρ`):
/// `1/(k + 1) + kπ²λ²/6 + O(λ⁴)` (the profile's odd first moment, as above).
fn radial_moment(k: i32, lambda: f64) -> f64 {
    1.0 / (k + 1) as f64 + k as f64 * PI * PI * lambda * lambda / 6.0
}

#[test]
fn quadrupole_of_ellipse_and_spheroid() {
    // In the coordinates x = aρ cos θ, y = bρ sin θ the field is c(ρ) of width
    // λ = ℓ/min(a, b), so ∫ c(x² − y²) / ∫ c = ((a² − b²)/2) ∫cρ³/∫cρ.
    let (a, b) = (ELLIPSE.a, ELLIPSE.b);
    let lambda = ELL / a.min(b);
    let exact = 0.5 * (a * a - b * b) * radial_moment(3, lambda) / radial_moment(1, lambda);
    for (name, g) in grids(Geometry::Cartesian, ELLIPSE) {
        let q = quadrupole(&g, &field(&g, ELLIPSE), ELLIPSE.centre);
        assert!(rel(q, exact) < 2e-3, "{name}: {q} vs {exact}");
        let qc = quadrupole(&g, &field(&g, CIRCLE), CIRCLE.centre);
        assert!(qc.abs() < 2e-3 * exact, "{name}: circle {qc}");
    }
    // Spheroid (a on r, b on z): ⟨2z² − r²⟩ = (2b²/3 − 2a²/3) ∫cρ⁴/∫cρ².
    let s = Ellipse {
        centre: [0.0, 0.95],
        a: 0.22,
        b: 0.3,
    };
    let lambda = ELL / s.a;
    let exact =
        2.0 * (s.b * s.b - s.a * s.a) / 3.0 * radial_moment(4, lambda) / radial_moment(2, lambda);
    for (name, g) in grids(Geometry::Axisymmetric, s) {
        let q = quadrupole(&g, &field(&g, s), s.centre);
        assert!(rel(q, exact) < 2e-3, "{name}: {q} vs {exact}");
    }
}

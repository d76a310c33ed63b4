//! The wetting diagnostics against constructed states with known geometry, on
//! adapted forests (three levels, the interfaces in the finest): straight tanh
//! interfaces meeting at chosen angles, a sphere, a spherical cap on a flat
//! substrate, and a translated planar front.

use std::f64::consts::PI;

use rand::{Rng, SeedableRng};

use super::fields::CellFields;
use super::wetting::{
    frame_diagnostics, phase_change_profile, WettingProbeSpec, WettingScales, WettingTracker,
};
use crate::mesh::{BlockLayout, Boundary, Domain, Forest, Geometry, Mark};

/// Lengths are in units of δ; the tanh width `w` of `½(1 + tanh(d/w))`.
const W: f64 = 0.5;

fn scales() -> WettingScales {
    WettingScales {
        delta: 1.0,
        sigma_lv: 2.0,
        mu_liquid: 4e-3,
    }
}

/// A 16 × 16 domain of 4 × 4 root blocks of 4² cells (h = 1), refined twice
/// (h = ¼) wherever a block comes within 2 of the zero set of `distance`.
fn forest(geometry: Geometry, distance: &dyn Fn([f64; 2]) -> f64) -> Forest<2> {
    let low0 = match geometry {
        Geometry::Cartesian => Boundary::Wall,
        Geometry::Axisymmetric => Boundary::SymmetryAxis,
    };
    let domain = Domain {
        lo: [0.0, 0.0],
        hi: [16.0, 16.0],
        boundaries: [[low0, Boundary::Wall], [Boundary::Wall, Boundary::Wall]],
        geometry,
    };
    let mut f = Forest::uniform(domain, [4, 4], BlockLayout::new(4), 0).unwrap();
    for _ in 0..2 {
        let marks: Vec<Mark> = f
            .ids()
            .map(|id| {
                let g = f.geometry(id);
                let lo = g.cell_lo(crate::mesh::IVec([0, 0]));
                let hi = g.cell_hi(crate::mesh::IVec([3, 3]));
                let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
                let half_diagonal = 0.5 * (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
                if distance(c).abs() <= 2.0 + half_diagonal {
                    Mark::Refine
                } else {
                    Mark::Keep
                }
            })
            .collect();
        f = f.adapt(&marks);
    }
    assert_eq!(f.max_level(), 2, "the test needs an adapted forest");
    assert!(f.leaves().iter().any(|k| k.level < 2), "and coarser blocks");
    f
}

/// Cell values of `fields` at the cell centres, in (leaf, cell) order.
/// A named analytic field.
type NamedField<'a> = (&'a str, &'a dyn Fn([f64; 2]) -> f64);

fn sample(f: &Forest<2>, fields: &[NamedField<'_>]) -> CellFields {
    let layout = f.layout();
    let named = fields
        .iter()
        .map(|(name, phi)| {
            let v = f
                .ids()
                .flat_map(|id| {
                    let g = f.geometry(id);
                    layout.interior().iter().map(move |c| g.cell_centre(c))
                })
                .map(phi)
                .collect();
            (name.to_string(), v)
        })
        .collect();
    CellFields::new(f, named).unwrap()
}

/// Distance from `p` to the ray from `t` at polar angle `a`.
fn ray_distance(p: [f64; 2], t: [f64; 2], a: f64) -> f64 {
    let d = [p[0] - t[0], p[1] - t[1]];
    let along = d[0] * a.cos() + d[1] * a.sin();
    if along <= 0.0 {
        d[0].hypot(d[1])
    } else {
        (d[1] * a.cos() - d[0] * a.sin()).abs()
    }
}

/// Signed distance to the sector from polar angle `a` counter-clockwise by `span`
/// about `t` (positive inside).
fn sector_distance(p: [f64; 2], t: [f64; 2], a: f64, span: f64) -> f64 {
    let w = (p[1] - t[1]).atan2(p[0] - t[0]);
    let inside = (w - a).rem_euclid(2.0 * PI) <= span;
    let d = ray_distance(p, t, a).min(ray_distance(p, t, a + span));
    if inside {
        d
    } else {
        -d
    }
}

/// Three straight interfaces meeting at `t` with the liquid towards −x: LV at
/// polar angle π − θ₁, LS at π + θ₂, SV at −θ₃; `φ_i = g_i/Σg`,
/// `g_i = ½(1 + tanh(d_i/w))` with `d_i` the signed distance to phase i's sector,
/// so `φ_i = φ_j` exactly on each ray, `φ = 1/3` at `t`, and each interface far
/// from `t` is the tanh profile.
struct Wedge {
    t: [f64; 2],
    rays: [f64; 3],
}

impl Wedge {
    fn new(t: [f64; 2], deg: [f64; 3]) -> Self {
        let [t1, t2, t3] = deg.map(f64::to_radians);
        Wedge {
            t,
            rays: [PI - t1, PI + t2, 2.0 * PI - t3],
        }
    }

    /// `[φ_L, φ_S, φ_V]` at `p`.
    fn phi(&self, p: [f64; 2]) -> [f64; 3] {
        let [lv, ls, sv] = self.rays;
        let d = [
            sector_distance(p, self.t, lv, ls - lv),
            sector_distance(p, self.t, ls, sv - ls),
            sector_distance(p, self.t, sv, lv + 2.0 * PI - sv),
        ];
        let g = d.map(|d| 0.5 * (1.0 + (d / W).tanh()));
        let s: f64 = g.iter().sum();
        g.map(|x| x / s)
    }

    fn distance_to_interfaces(&self, p: [f64; 2]) -> f64 {
        self.rays
            .iter()
            .map(|&a| ray_distance(p, self.t, a))
            .fold(f64::INFINITY, f64::min)
    }
}

fn linear_species(p: [f64; 2]) -> [f64; 3] {
    let a = 0.2 + 0.01 * p[1];
    let b = 0.3 - 0.005 * p[0];
    [a, b, 1.0 - a - b]
}

fn wetting_fields(f: &Forest<2>, phi: &dyn Fn([f64; 2]) -> [f64; 3]) -> CellFields {
    sample(
        f,
        &[
            ("phi_L", &|p: [f64; 2]| phi(p)[0]),
            ("phi_S", &|p: [f64; 2]| phi(p)[1]),
            ("phi_V", &|p: [f64; 2]| phi(p)[2]),
            ("x_A", &|p: [f64; 2]| linear_species(p)[0]),
            ("x_B", &|p: [f64; 2]| linear_species(p)[1]),
            ("x_C", &|p: [f64; 2]| linear_species(p)[2]),
        ],
    )
}

#[test]
fn wedge_junction_and_angles_on_adapted_forests() {
    // (geometry, [θ₁, θ₂, θ₃] degrees): the junction at a seeded finest cell centre
    // (a lattice node). The constructed fields have a cone point at t (the sector
    // distances are ∝ ρ), which bilinear interpolation smears over the cells around
    // t when t is inside a cell, displacing the found junction by up to 0.08 δ — an
    // artefact of the construction, not of the search (phase fields are smooth at
    // a junction; the junction's sub-cell accuracy is checked on the smooth cap
    // state below). At a node the nodal values are exact: the junction within
    // 1e-6 δ, the angles within 0.5° on the 2δ and 3δ circles and between 1.5δ and
    // 3δ, the near-junction probe on the liquid wedge's bisector within 0.5° of arc.
    let cases: [(Geometry, [f64; 3]); 6] = [
        (Geometry::Cartesian, [90.0, 0.0, 0.0]),
        (Geometry::Cartesian, [60.0, 20.0, 10.0]),
        (Geometry::Cartesian, [130.0, 25.0, -8.0]),
        (Geometry::Axisymmetric, [75.0, 15.0, 5.0]),
        (Geometry::Axisymmetric, [110.0, 35.0, 12.0]),
        (Geometry::Axisymmetric, [47.0, 5.0, 20.0]),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for (geometry, deg) in cases {
        // A finest cell centre: 8 + ⅛ + ¼ k.
        let t = [0, 1].map(|_| 8.125 + 0.25 * f64::from(rng.gen_range(-2i32..=2)));
        let wedge = Wedge::new(t, deg);
        let f = forest(geometry, &|p| wedge.distance_to_interfaces(p));
        let fields = wetting_fields(&f, &|p| wedge.phi(p));
        let spec = WettingProbeSpec {
            extra_radius_factors: vec![3.0],
            two_circles: Some((1.5, 3.0)),
            ..WettingProbeSpec::default()
        };
        let d = frame_diagnostics(&fields, &spec, &scales(), 0.0, None).unwrap();
        let j = d.junction.expect("a junction");
        let err = (j.position[0] - t[0]).hypot(j.position[1] - t[1]);
        assert!(
            err <= 1e-6,
            "{geometry:?} {deg:?}: junction {:?} off by {err}",
            j.position
        );
        assert!(j.exact, "{geometry:?} {deg:?}: residual {}", j.residual);
        let want = [deg[0], deg[1], deg[2], deg[0] + deg[1]];
        let check = |what: &str, a: super::InterfaceAngles| {
            let got = [a.theta_1, a.theta_2, a.theta_3, a.theta_l].map(|x| x.unwrap().to_degrees());
            for k in 0..4 {
                assert!(
                    (got[k] - want[k]).abs() <= 0.5,
                    "{geometry:?} {deg:?} {what}: angles {got:?}"
                );
            }
        };
        let main = d.main.as_ref().unwrap();
        check("2δ", main.angles);
        check("3δ", d.extra[0].angles);
        check("1.5δ–3δ", d.two_circles.unwrap());
        // The liquid wedge's bisector at polar angle π − θ₁ + θ_L/2.
        let bis =
            (PI - deg[0].to_radians() + 0.5 * (deg[0] + deg[1]).to_radians()).rem_euclid(2.0 * PI);
        let p = d.near_junction.as_ref().unwrap();
        let w = (p.point[1] - j.position[1])
            .atan2(p.point[0] - j.position[0])
            .rem_euclid(2.0 * PI);
        assert!(
            (w - bis).abs() <= 0.5f64.to_radians(),
            "{geometry:?} {deg:?}: probe at {w}"
        );
        let x = linear_species(p.point);
        for (got, want) in p.composition.iter().zip(x) {
            assert!((got - want).abs() <= 1e-12, "probe composition");
        }
    }
}

#[test]
fn sphere_volumes_and_centre_probe() {
    // φ_L = ½(1 − tanh((|x − c| − R)/w)): ∫ φ dV by the Sommerfeld expansion of the
    // Fermi function (kT = w/2, exact up to e^{−2R/w}): disc πR² + π³w²/12, ball
    // (4π/3)(R³ + π²w²R/4). Midpoint-rule bound without cancellation
    // h²/(12 w R) = 2.1e-3 (h = ¼).
    for geometry in [Geometry::Cartesian, Geometry::Axisymmetric] {
        let (c, r) = match geometry {
            Geometry::Cartesian => ([8.0, 8.0], 5.0),
            Geometry::Axisymmetric => ([0.0, 8.0], 5.0),
        };
        let rho = |p: [f64; 2]| (p[0] - c[0]).hypot(p[1] - c[1]);
        let drop = |p: [f64; 2]| 0.5 * (1.0 - ((rho(p) - r) / W).tanh());
        let f = forest(geometry, &|p| rho(p) - r);
        let fields = wetting_fields(&f, &|p| [drop(p), 0.0, 1.0 - drop(p)]);
        let want = match geometry {
            Geometry::Cartesian => PI * r * r + PI.powi(3) * W * W / 12.0,
            Geometry::Axisymmetric => 4.0 * PI / 3.0 * (r.powi(3) + PI * PI * W * W * r / 4.0),
        };
        let got = fields.integral(0);
        assert!(
            (got - want).abs() <= 2.1e-3 * want,
            "{geometry:?}: ∫φ dV {got} against {want}"
        );
        let total = fields.integral(0) + fields.integral(2);
        let domain = match geometry {
            Geometry::Cartesian => 256.0,
            Geometry::Axisymmetric => PI * 256.0 * 16.0,
        };
        assert!(
            (total - domain).abs() <= 1e-12 * domain,
            "Σφ = 1 integrates to the domain"
        );
        if geometry == Geometry::Axisymmetric {
            // The mesh and the drop are symmetric about z = 8: the centre is there.
            let z = super::wetting::drop_centre(&fields, 0).unwrap();
            assert!(
                z[0] == 0.0 && (z[1] - 8.0).abs() <= 1e-3 * W,
                "centre {z:?}"
            );
        }
    }
}

/// A drop of radius `r` about `(0, zc)` on a substrate below `zs`:
/// `φ_S = ½(1 − tanh((z − zs)/w))`, `D = ½(1 − tanh((|x − c| − r)/w))`,
/// `φ_L = D(1 − φ_S)`, `φ_V = (1 − D)(1 − φ_S)`; its junction is at
/// `z_T = zs + w artanh(1/3)` on the sphere.
fn cap_state(p: [f64; 2], zc: f64, r: f64, zs: f64) -> [f64; 3] {
    let s = 0.5 * (1.0 - ((p[1] - zs) / W).tanh());
    let d = 0.5 * (1.0 - ((p[0].hypot(p[1] - zc) - r) / W).tanh());
    [d * (1.0 - s), s, (1.0 - d) * (1.0 - s)]
}

#[test]
fn cap_on_a_flat_substrate() {
    // (geometry), the drop and the substrate at seeded random sub-cell positions.
    // Junction within 0.05 δ of the analytic one; θ₁ within 0.5° of the chord from
    // the junction to the sphere's crossing of the 2δ circle; θ₂, θ₃ within 0.5° of
    // asin((z_T − zs)/2δ) (the junction sits w artanh(1/3) above the LS and SV
    // interfaces, which are at zs to 1e-4 δ on the circle); the fitted cap's angle
    // within 0.5° of acos((z_T − z_c)/R); the centre probe midway between the
    // substrate and the drop's top.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for geometry in [
        Geometry::Axisymmetric,
        Geometry::Cartesian,
        Geometry::Axisymmetric,
        Geometry::Cartesian,
    ] {
        let xc = match geometry {
            Geometry::Axisymmetric => 0.0,
            Geometry::Cartesian => 8.0 + rng.gen_range(-0.25..0.25),
        };
        let r = 6.0;
        let zs = 6.0 + rng.gen_range(0.0..0.25);
        let zc = zs + 2.0 + rng.gen_range(0.0..0.25);
        let zt = zs + W * (1.0f64 / 3.0).atanh();
        let rt = (r * r - (zt - zc).powi(2)).sqrt();
        let f = forest(geometry, &|p| {
            ((p[0] - xc).hypot(p[1] - zc) - r)
                .abs()
                .min((p[1] - zs).abs())
        });
        let fields = wetting_fields(&f, &|p| cap_state([p[0] - xc, p[1]], zc, r, zs));
        let d =
            frame_diagnostics(&fields, &WettingProbeSpec::default(), &scales(), 0.0, None).unwrap();
        let j = d.junction.unwrap();
        let side = if j.position[0] >= xc { 1.0 } else { -1.0 };
        let (tx, tz) = (xc + side * rt, zt);
        let err = (j.position[0] - tx).hypot(j.position[1] - tz);
        assert!(
            err <= 0.05,
            "{geometry:?}: junction {:?} against ({tx}, {tz})",
            j.position
        );
        // The 2δ circle about the analytic junction meets the sphere at P: circles
        // of radii ρ and r with centres T and C.
        let rho = 2.0;
        let dist = (xc - tx).hypot(zc - tz);
        let along = (rho * rho - r * r + dist * dist) / (2.0 * dist);
        let h = (rho * rho - along * along).sqrt();
        let e = [(xc - tx) / dist, (zc - tz) / dist];
        let p = [
            [tx + along * e[0] - h * e[1], tz + along * e[1] + h * e[0]],
            [tx + along * e[0] + h * e[1], tz + along * e[1] - h * e[0]],
        ]
        .into_iter()
        .max_by(|a, b| a[1].total_cmp(&b[1]))
        .unwrap();
        // Inside the liquid is towards the drop's axis, −side.
        let theta_1 = (p[1] - tz).atan2(-side * (p[0] - tx)).to_degrees();
        let a = d.main.as_ref().unwrap().angles;
        let got = [a.theta_1, a.theta_2, a.theta_3].map(|x| x.unwrap().to_degrees());
        assert!(
            (got[0] - theta_1).abs() <= 0.5,
            "{geometry:?}: θ₁ {} against {theta_1}",
            got[0]
        );
        let below = ((zt - zs) / rho).asin().to_degrees();
        assert!(
            (got[1] - below).abs() <= 0.5 && (got[2] - below).abs() <= 0.5,
            "{geometry:?}: θ₂, θ₃ {got:?} against {below}"
        );
        let cap = d.cap.unwrap();
        let want = ((j.position[1] - zc) / r).acos().to_degrees();
        assert!(
            (cap.angle.unwrap().to_degrees() - want).abs() <= 0.5,
            "cap {cap:?}, {want}"
        );
        assert!((cap.radius - r).abs() <= 0.05 && (cap.centre[1] - zc).abs() <= 0.05);
        let centre = d.centre.unwrap();
        let mid = 0.5 * (zs + zc + r);
        assert!(
            (centre.point[1] - mid).abs() <= 0.05,
            "centre {:?} against {mid}",
            centre.point
        );
        let x = linear_species(centre.point);
        assert!((centre.composition[0] - x[0]).abs() <= 1e-12);
        // No junction before contact: the drop lifted 3 above the substrate.
        let lifted = wetting_fields(&f, &|p| cap_state([p[0] - xc, p[1]], zc + 3.0 + r, r, zs));
        let none =
            frame_diagnostics(&lifted, &WettingProbeSpec::default(), &scales(), 0.0, None).unwrap();
        assert!(none.junction.is_none() && none.main.is_none() && none.centre.is_none());
    }
}

#[test]
fn tracker_rates_and_empty_columns() {
    // The wedge moved by Δ = 0.8 in r over Δt = 2: U_CL = 0.4 within the two
    // junction errors (2 × 0.05 / Δt); Ca = μ U / σ; no junction: empty cells.
    let mut tracker = WettingTracker::new(WettingProbeSpec::default(), scales());
    let names = tracker.column_names();
    let t0 = [7.6, 8.1];
    let dist = |p: [f64; 2]| {
        Wedge::new(t0, [70.0, 10.0, 5.0])
            .distance_to_interfaces(p)
            .min(Wedge::new([t0[0] + 0.8, t0[1]], [70.0, 10.0, 5.0]).distance_to_interfaces(p))
    };
    let f = forest(Geometry::Axisymmetric, &dist);
    let mut rows = Vec::new();
    for (k, t) in [0.0, 2.0].iter().enumerate() {
        let w = Wedge::new([t0[0] + 0.8 * k as f64, t0[1]], [70.0, 10.0, 5.0]);
        rows.push(
            tracker
                .frame_columns(&wetting_fields(&f, &|p| w.phi(p)), *t)
                .unwrap(),
        );
    }
    let col = |row: &[Option<f64>], name: &str| row[names.iter().position(|n| n == name).unwrap()];
    assert!(
        col(&rows[0], "contact_line_speed").is_none(),
        "no rate on the first frame"
    );
    let u = col(&rows[1], "contact_line_speed").unwrap();
    assert!((u - 0.4).abs() <= 0.05, "U_CL {u}");
    let ca = col(&rows[1], "capillary_number").unwrap();
    assert!((ca - 4e-3 * u / 2.0).abs() <= 1e-15);
    assert_eq!(col(&rows[1], "base_radius"), col(&rows[1], "tj_r"));
    let lifted = wetting_fields(&f, &|p| cap_state(p, 20.0, 4.0, 4.0));
    let row = tracker.frame_columns(&lifted, 4.0).unwrap();
    for name in [
        "tj_r",
        "theta_1",
        "theta_L",
        "contact_line_speed",
        "x_A_centre",
        "x_B_centre",
    ] {
        assert!(col(&row, name).is_none(), "{name} without a junction");
    }
    // A frame without the spec's phases is refused by name (`columns`, the run
    // loop's entry, turns that into empty cells).
    let single = sample(&f, &[("c", &|p: [f64; 2]| p[0])]);
    assert!(tracker.frame_columns(&single, 6.0).is_err());
}

#[test]
fn phase_change_of_a_translated_front_is_its_speed() {
    // φ_L = ½(1 − tanh((n·x − s₀ − V t)/w)), u = 0: S = V along the whole contour.
    // (normal angle, displacement V Δt, relative tolerance): along x by two finest
    // cells, a lattice translation whose interpolation error pattern moves with the
    // front, to 1e-9; oblique at 30° by 0.3, where the bilinear level positions of
    // the two states differ by up to ±0.0036 h at h = w/2 (measured on this
    // lattice: ±3e-3 of V over 0.3), to 1e-2.
    for (angle, shift, tol) in [(0.0f64, 0.5, 1e-9), (30.0, 0.3, 1e-2)] {
        let n = [angle.to_radians().cos(), angle.to_radians().sin()];
        let (s0, dt) = (10.0, 2.0);
        let v = shift / dt;
        let front = move |p: [f64; 2], t: f64| {
            0.5 * (1.0 - ((n[0] * p[0] + n[1] * p[1] - s0 - v * t) / W).tanh())
        };
        let f = forest(Geometry::Cartesian, &|p| {
            let s = n[0] * p[0] + n[1] * p[1] - s0;
            s.abs().min((s - v * dt).abs())
        });
        let state = |t: f64| {
            wetting_fields(&f, &|p| {
                let l = front(p, t);
                [l, 0.0, 1.0 - l]
            })
        };
        let (a, b) = (state(0.0), state(dt));
        let s = phase_change_profile(&a, &b, dt, &WettingProbeSpec::default(), &scales(), None)
            .unwrap();
        assert!(s.len() > 20, "{} contour points", s.len());
        for p in &s {
            assert!(
                (p.s - v).abs() <= tol * v,
                "{angle}°: S = {} at {:?}",
                p.s,
                p.point
            );
            assert!((p.s_scaled - p.s * 4e-3 / 2.0).abs() <= 1e-15);
        }
        assert!(s.windows(2).all(|w| w[0].arc_length <= w[1].arc_length));
        assert!(
            s.iter().all(|p| p.arc_length >= 0.0),
            "the top is the contour's end"
        );
    }
}

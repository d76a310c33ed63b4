//! The stable step of the coupled flow step against hand-computed limits: the
//! advective CFL per face with its own leaf's cell size, Brackbill's and Galusinski
//! & Vigneaux's capillary limits on the finest cell, the explicit viscous limit only when asked, the model's
//! limits as given, the binding one named, and clear errors.

use onsager_runtime::flow::timestep::{
    stable_step, CapillaryLimit, Limit, StableStep, TimestepError, TimestepOptions, ViscousLimit,
};
use onsager_runtime::mesh::{
    BlockKey, BlockLayout, Boundary, Domain, FaceData, Forest, Geometry, IVec, Mark,
};

fn channel() -> Domain<2> {
    Domain {
        lo: [0.0, 0.0],
        hi: [2.0, 1.0],
        boundaries: [[Boundary::Wall; 2]; 2],
        geometry: Geometry::Cartesian,
    }
}

fn zero_velocity(forest: &Forest<2>) -> Vec<FaceData<2>> {
    forest
        .ids()
        .map(|_| FaceData::zeros(forest.layout(), 1))
        .collect()
}

/// 16 × 8 cells of h = 1/8 with two non-zero faces, 3 (x) and −5 (y).
fn uniform_case() -> (Forest<2>, Vec<FaceData<2>>) {
    let f = Forest::uniform(channel(), [2, 1], BlockLayout::new(4), 1).unwrap();
    let mut u = zero_velocity(&f);
    u[0].set(0, 0, IVec([1, 2]), 3.0);
    u[2].set(0, 1, IVec([3, 1]), -5.0);
    (f, u)
}

#[test]
fn advective_and_capillary_limits_on_a_uniform_forest() {
    let (f, u) = uniform_case();
    let options = TimestepOptions {
        cfl: 0.5,
        rho: [1.0, 1000.0],
        surface_tension: Some(0.07),
        ..TimestepOptions::default()
    };
    let s = stable_step(&f, &u, &options).unwrap();
    // max |u|/h = 5/(1/8) = 40 → 0.5/40.
    assert_eq!(s.limit(Limit::Advective), Some(0.0125));
    // sqrt(500.5 · (1/8)³ / (2π · 0.07)), evaluated by hand (Python).
    let cap = s.limit(Limit::Capillary).unwrap();
    assert!((cap - 1.4908299407774381).abs() < 1e-14, "{cap}");
    assert_eq!(s.limit(Limit::Viscous), None);
    assert_eq!((s.binding, s.dt), (Limit::Advective, 0.0125));
    let shown = s.to_string();
    assert!(
        shown.starts_with("Δt = 1.250000e-2 (advective CFL binds;")
            && shown.contains("capillary 1.490830e0")
            && shown.contains("viscous off")
            && shown.contains("phase field off"),
        "{shown}"
    );
    // A model limit below both binds.
    let s = stable_step(
        &f,
        &u,
        &TimestepOptions {
            phase_field: Some(0.01),
            diffusion: Some(0.02),
            ..options
        },
    )
    .unwrap();
    assert_eq!((s.binding, s.dt), (Limit::PhaseField, 0.01));
    assert_eq!(s.limit(Limit::Diffusion), Some(0.02));
}

#[test]
fn limits_on_an_adapted_anisotropic_forest() {
    // Level-0 root of 4 × 4 cells on [0, 2] × [0, 1]: h = (1/2, 1/4) at level 0,
    // (1/8, 1/16) at the finest level 2.
    let root = Forest::uniform(channel(), [1, 1], BlockLayout::new(4), 0).unwrap();
    let l1 = root.adapt(&[Mark::Refine]);
    let marks: Vec<Mark> = (0..l1.len())
        .map(|i| if i == 0 { Mark::Refine } else { Mark::Keep })
        .collect();
    let f = l1.adapt(&marks);
    assert_eq!(f.max_level(), 2);
    assert_eq!(f.cell_size(2), [0.125, 0.0625]);
    let mut u: Vec<FaceData<2>> = zero_velocity(&f);
    for b in &mut u {
        for axis in 0..2 {
            for i in b.interior_faces(axis).iter() {
                b.set(0, axis, i, 1.0);
            }
        }
    }
    let options = TimestepOptions {
        cfl: 0.25,
        rho: [1.2, 1000.0],
        surface_tension: Some(0.5),
        viscous: Some(ViscousLimit {
            mu_max: 1.8e-5,
            rho_min: 1.2,
        }),
        ..TimestepOptions::default()
    };
    let s = stable_step(&f, &u, &options).unwrap();
    // |u| = 1 everywhere: the finest y-faces bind, 1/(1/16) = 16 → 0.25/16.
    assert_eq!(s.limit(Limit::Advective), Some(0.015625));
    // sqrt(500.6 · (1/16)³ / (2π · 0.5)) by hand (Python).
    let cap = s.limit(Limit::Capillary).unwrap();
    assert!((cap - 0.1972379646595166).abs() < 1e-15, "{cap}");
    // 1.2 / (4 · 1.8e-5 · (64 + 256)) = 52.083….
    let visc = s.limit(Limit::Viscous).unwrap();
    assert!((visc - 52.08333333333333).abs() < 1e-12, "{visc}");
    assert_eq!(s.binding, Limit::Advective);
    // A fast face on a level-1 leaf is measured with that leaf's h: 10/(1/4) along x.
    let coarse = f
        .find(&BlockKey {
            level: 1,
            coords: IVec([1, 1]),
        })
        .expect("a level-1 leaf");
    u[coarse.0].set(0, 0, IVec([2, 1]), -10.0);
    let s = stable_step(&f, &u, &options).unwrap();
    assert_eq!(s.limit(Limit::Advective), Some(0.25 / 40.0));
}

#[test]
fn ties_bind_in_report_order_and_numbers_pass_through() {
    let s = StableStep::from_limits(vec![
        (Limit::Advective, None),
        (Limit::Capillary, Some(2.0)),
        (Limit::PhaseField, Some(1.0)),
        (Limit::Diffusion, Some(1.0)),
    ])
    .unwrap();
    assert_eq!((s.binding, s.dt), (Limit::PhaseField, 1.0));
    assert_eq!(s.limit(Limit::Advective), None);
    assert_eq!(s.limit(Limit::Capillary), Some(2.0));
}

/// Galusinski & Vigneaux's bound is the positive root of
/// `Δt² − C₂ τ_μ Δt − C₁ τ_ρ² = 0`, `τ_μ = μ_min h/σ`, `τ_ρ² = ρ̄ h³/σ`: values by hand
/// (Python) on the uniform case's h = 1/8, the root's residual, and its two limits.
#[test]
fn galusinski_vigneaux_capillary_limit() {
    let (f, u) = uniform_case();
    let options = TimestepOptions {
        cfl: 0.5,
        rho: [1.0, 1000.0],
        surface_tension: Some(0.07),
        capillary: CapillaryLimit::GalusinskiVigneaux,
        ..TimestepOptions::default()
    };
    for (mu, by_hand) in [(1e-3, 0.38273086795409456), (0.1, 1.860763292776142)] {
        let s = stable_step(
            &f,
            &u,
            &TimestepOptions {
                mu_min: Some(mu),
                ..options
            },
        )
        .unwrap();
        let dt = s.limit(Limit::Capillary).unwrap();
        assert!((dt - by_hand).abs() < 1e-14 * by_hand, "μ {mu}: {dt}");
        let (tau_mu, tau_rho_sq) = (mu / 8.0 / 0.07, 500.5 / 512.0 / 0.07);
        let residual =
            dt * dt - CapillaryLimit::GV_C2 * tau_mu * dt - CapillaryLimit::GV_C1 * tau_rho_sq;
        assert!(
            residual.abs() < 1e-14 * dt * dt,
            "μ {mu}: residual {residual}"
        );
    }
    let bound = |mu: f64| CapillaryLimit::GalusinskiVigneaux.bound(0.07, 500.5, mu, 0.125);
    // Inviscid: sqrt(C₁) τ_ρ = 0.1 τ_ρ, a quarter of Brackbill's τ_ρ/sqrt(2π) = 0.399 τ_ρ.
    let inviscid = (CapillaryLimit::GV_C1 * 500.5 / 512.0 / 0.07).sqrt();
    assert!((bound(0.0) - inviscid).abs() < 1e-15 * inviscid);
    let brackbill = CapillaryLimit::Brackbill.bound(0.07, 500.5, 0.0, 0.125);
    assert!((brackbill - 1.4908299407774381).abs() < 1e-14);
    // Viscous: C₂ μ h/σ to first order in τ_ρ²/τ_μ².
    let mu = 1e3;
    let viscous = CapillaryLimit::GV_C2 * mu * 0.125 / 0.07;
    assert!((bound(mu) / viscous - 1.0).abs() < 1e-8);
    // Without the smallest viscosity the criterion cannot be evaluated.
    let e = stable_step(&f, &u, &options).unwrap_err();
    assert!(
        matches!(e, TimestepError::BadParameter { name: "mu_min", .. }),
        "{e}"
    );
}

#[test]
fn bad_values_give_named_errors() {
    let (f, mut u) = uniform_case();
    let ok = TimestepOptions {
        cfl: 0.5,
        ..TimestepOptions::default()
    };
    let e = stable_step(&f, &u, &TimestepOptions { cfl: 0.0, ..ok }).unwrap_err();
    assert!(
        matches!(e, TimestepError::BadParameter { name: "cfl", .. }),
        "{e}"
    );
    let e = stable_step(
        &f,
        &u,
        &TimestepOptions {
            rho: [2.0, 1.0],
            surface_tension: Some(0.1),
            ..ok
        },
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("rho_max = 1 must be at least rho_min"),
        "{e}"
    );
    let e = stable_step(
        &f,
        &u,
        &TimestepOptions {
            phase_field: Some(-1.0),
            ..ok
        },
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("phase field = -1 must be positive"),
        "{e}"
    );
    let e = stable_step(&f, &zero_velocity(&f), &ok).unwrap_err();
    assert_eq!(e, TimestepError::Unbounded);
    u[1].set(0, 1, IVec([0, 4]), f64::INFINITY);
    let e = stable_step(&f, &u, &ok).unwrap_err();
    assert_eq!(
        e,
        TimestepError::NonFiniteVelocity {
            block: 1,
            axis: 1,
            face: vec![0, 4],
            value: f64::INFINITY
        }
    );
    assert!(
        e.to_string().contains("u_1 = inf on face [0, 4] of leaf 1"),
        "{e}"
    );
}

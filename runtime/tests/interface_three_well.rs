//! Three phases A, B, C (`phi_C = 1 − phi_A − phi_B`) without species:
//!
//! ```text
//! f = W Σ_i φ_i²(1−φ_i)² − C φ_A² φ_B² φ_C² + κ/2 Σ_i |φ_i'|²
//! ```
//!
//! On the A–B edge (φ_C = 0) `f = 2W s²(1−s)²` with gradient energy `κ s'²`,
//! so the edge profile is a double-well kink with `κ_e = 2κ`, `W_e = 2W`:
//! `σ_edge = sqrt(2 κ_e W_e)/6 = sqrt(8κW)/6`. By the A ↔ B symmetry the
//! force off the edge vanishes on it, so the edge is an equilibrium; the
//! second variation in φ_C at the kink's centre is `1.5W − C/8`, so for C = 0
//! the edge is stable and the relaxed path returns to it, while for `C = 60 W`
//! it is a saddle and the relaxed path must leave it, with a lower σ.

use onsager_runtime::interface::{
    sigma_study, solve_equilibrium, EquilibriumOptions, ProfileOptions,
};
use onsager_runtime::model::{
    DependentInfo, FieldInfo, FieldKind, Model, ModelDescription, ModelInfo, ParamError, ParamInfo,
    Point,
};

static FIELDS: [FieldInfo; 2] = [
    FieldInfo {
        name: "phi_A",
        kind: FieldKind::Phase,
        has_gradient_energy: true,
    },
    FieldInfo {
        name: "phi_B",
        kind: FieldKind::Phase,
        has_gradient_energy: true,
    },
];
static DEPENDENT: [DependentInfo; 1] = [DependentInfo {
    name: "phi_C",
    kind: FieldKind::Phase,
    constant: 1.0,
    terms: &[(-1.0, 0), (-1.0, 1)],
}];
static INFO: ModelInfo = ModelInfo {
    name: "three_well",
    description: "three-phase multi-well with a three-phase term",
    fields: &FIELDS,
    dependent: &DEPENDENT,
    params: &[] as &[ParamInfo],
    has_flow: false,
    equations: &[],
    stats: &[],
    derive_seconds: 0.0,
};

struct ThreeWell {
    w: f64,
    c: f64,
    kappa: f64,
}

fn g(p: f64) -> f64 {
    p * p * (1.0 - p) * (1.0 - p)
}
fn g_d(p: f64) -> f64 {
    2.0 * p * (1.0 - p) * (1.0 - 2.0 * p)
}

impl ModelDescription for ThreeWell {
    fn info(&self) -> &'static ModelInfo {
        &INFO
    }
    fn param(&self, name: &str) -> Option<f64> {
        match name {
            "W" => Some(self.w),
            "C" => Some(self.c),
            "kappa" => Some(self.kappa),
            _ => None,
        }
    }
    fn set_param(&mut self, name: &str, _value: f64) -> Result<(), ParamError> {
        Err(ParamError::Unknown(name.into()))
    }
}

impl Model<1> for ThreeWell {
    fn bulk_energy(&self, p: &Point<1>) -> f64 {
        let (a, b) = (p.value[0], p.value[1]);
        let c = 1.0 - a - b;
        self.w * (g(a) + g(b) + g(c)) - self.c * a * a * b * b * c * c
    }
    fn energy_density(&self, p: &Point<1>) -> f64 {
        let (ga, gb) = (p.grad[0][0], p.grad[1][0]);
        self.bulk_energy(p) + 0.5 * self.kappa * (ga * ga + gb * gb + (ga + gb) * (ga + gb))
    }
    fn local_potential(&self, p: &Point<1>, out: &mut [f64]) {
        let (a, b) = (p.value[0], p.value[1]);
        let c = 1.0 - a - b;
        out[0] = self.w * (g_d(a) - g_d(c))
            - self.c * (2.0 * a * b * b * c * c - 2.0 * a * a * b * b * c);
        out[1] = self.w * (g_d(b) - g_d(c))
            - self.c * (2.0 * b * a * a * c * c - 2.0 * a * a * b * b * c);
    }
    fn gradient_flux(&self, p: &Point<1>, out: &mut [[f64; 1]]) {
        let (ga, gb) = (p.grad[0][0], p.grad[1][0]);
        out[0] = [self.kappa * (2.0 * ga + gb)];
        out[1] = [self.kappa * (ga + 2.0 * gb)];
    }
    fn allen_cahn_mobility(&self, _p: &Point<1>, out: &mut [f64]) {
        out.copy_from_slice(&[1.0, 1.0]);
    }
    // The interface tool uses none of the kernels below.
    fn conserved_flux(&self, _p: &Point<1>, out: &mut [[f64; 1]]) {
        out.iter_mut().for_each(|o| *o = [0.0]);
    }
    fn onsager_matrix(&self, _p: &Point<1>, out: &mut [f64]) {
        out.iter_mut().for_each(|o| *o = 0.0);
    }
    fn density(&self, _p: &Point<1>) -> f64 {
        0.0
    }
    fn viscosity(&self, _p: &Point<1>) -> f64 {
        0.0
    }
    fn capillary_forcing(&self, _p: &Point<1>, _form: onsager_runtime::ForcingForm) -> [f64; 1] {
        [0.0]
    }
}

const W: f64 = 1.5;
const KAPPA: f64 = 0.8;

fn sigma_edge() -> f64 {
    (8.0 * KAPPA * W).sqrt() / 6.0
}

#[test]
fn hand_model_potentials_are_energy_derivatives() {
    let m = ThreeWell {
        w: W,
        c: 60.0 * W,
        kappa: KAPPA,
    };
    let v = [0.3, 0.45];
    let gr = [[0.7], [-1.1]];
    let z = [0.0; 2];
    let zg = [[0.0]; 2];
    let pt = |v: &[f64; 2], gr: &[[f64; 1]; 2]| -> (f64, f64) {
        let p = Point::new(v, gr, &z, &zg).at([0.0]);
        (m.bulk_energy(&p), m.energy_density(&p))
    };
    let p = Point::new(&v, &gr, &z, &zg).at([0.0]);
    let mut out = [0.0; 2];
    let mut flux = [[0.0]; 2];
    m.local_potential(&p, &mut out);
    m.gradient_flux(&p, &mut flux);
    for k in 0..2 {
        let h = 1e-6;
        let (mut vp, mut vm) = (v, v);
        vp[k] += h;
        vm[k] -= h;
        let fd = (pt(&vp, &gr).0 - pt(&vm, &gr).0) / (2.0 * h);
        assert!((fd - out[k]).abs() < 1e-7, "{k}: {fd} vs {}", out[k]);
        let (mut gp, mut gm) = (gr, gr);
        gp[k][0] += h;
        gm[k][0] -= h;
        let fdg = (pt(&v, &gp).1 - pt(&v, &gm).1) / (2.0 * h);
        assert!((fdg - flux[k][0]).abs() < 1e-7, "flux {k}");
    }
}

#[test]
fn stable_edge_path_returns_to_the_edge_with_the_kink_sigma() {
    let m = ThreeWell {
        w: W,
        c: 0.0,
        kappa: KAPPA,
    };
    let eq = solve_equilibrium(&m, &EquilibriumOptions::default()).unwrap();
    let opts = ProfileOptions {
        perturbation: 1e-2,
        ..Default::default()
    };
    let (study, _) = sigma_study(&m, &eq, "A", "B", &opts).unwrap();
    assert!(study.third_phase_max < 1e-8, "{}", study.third_phase_max);
    let err = (study.sigma - sigma_edge()) / sigma_edge();
    assert!(err.abs() < 1e-6, "σ {} vs {}", study.sigma, sigma_edge());
}

#[test]
fn saddle_edge_is_left_and_lowers_sigma() {
    let m = ThreeWell {
        w: W,
        c: 60.0 * W,
        kappa: KAPPA,
    };
    let eq = solve_equilibrium(&m, &EquilibriumOptions::default()).unwrap();
    // Held on the edge, the profile is the kink.
    let edge = ProfileOptions {
        binary_edge: true,
        ..Default::default()
    };
    let (on_edge, _) = sigma_study(&m, &eq, "A", "B", &edge).unwrap();
    assert!(((on_edge.sigma - sigma_edge()) / sigma_edge()).abs() < 1e-6);
    // Free, the seeded C grows off the saddle.
    let (free, _) = sigma_study(&m, &eq, "A", "B", &ProfileOptions::default()).unwrap();
    eprintln!(
        "free σ {} vs edge {}, C max {}",
        free.sigma,
        sigma_edge(),
        free.third_phase_max
    );
    assert!(free.third_phase_max > 1e-2, "{}", free.third_phase_max);
    assert!(free.sigma < sigma_edge() * (1.0 - 1e-3));
}

/// The seeded perturbation makes the off-edge relaxation reproducible bit for bit.
#[test]
fn seeded_relaxation_is_deterministic() {
    let m = ThreeWell {
        w: W,
        c: 60.0 * W,
        kappa: KAPPA,
    };
    let eq = solve_equilibrium(&m, &EquilibriumOptions::default()).unwrap();
    let run = || {
        let (study, prof) = sigma_study(&m, &eq, "A", "B", &ProfileOptions::default()).unwrap();
        (format!("{study:?}"), prof.phi)
    };
    assert_eq!(run(), run());
}

//! The 1D profile tool on the binary double well `f = W φ²(1−φ)² + κ/2 φ'²`:
//! the relaxed profile against the exact kink and σ against `sqrt(2κW)/6`.
//!
//! The first integral `κ/2 φ'² = W φ²(1−φ)²` gives `φ' = −φ(1−φ)/ℓ` with
//! `ℓ = sqrt(κ/(2W))`, so the profile from φ = 1 (left) to φ = 0 (right) is
//! `φ(z) = ½ (1 − tanh(z / (2ℓ)))`, and
//! `σ = ∫ κ φ'² dz = ∫₀¹ sqrt(2κW) φ(1−φ) dφ = sqrt(2κW)/6`.

use onsager_runtime::interface::{
    pair_profile, sigma_study, solve_equilibrium, EquilibriumOptions, ProfileOptions,
};
use onsager_runtime::model::{
    DependentInfo, FieldInfo, FieldKind, Model, ModelDescription, ModelInfo, ParamError, ParamInfo,
    Point,
};

static FIELDS: [FieldInfo; 1] = [FieldInfo {
    name: "phi_A",
    kind: FieldKind::Phase,
    has_gradient_energy: true,
}];
static DEPENDENT: [DependentInfo; 1] = [DependentInfo {
    name: "phi_B",
    kind: FieldKind::Phase,
    constant: 1.0,
    terms: &[(-1.0, 0)],
}];
static PARAMS: [ParamInfo; 2] = [
    ParamInfo {
        name: "W",
        default: 2.0,
        doc: "barrier",
    },
    ParamInfo {
        name: "kappa",
        default: 0.5,
        doc: "gradient coefficient",
    },
];
static INFO: ModelInfo = ModelInfo {
    name: "double_well",
    description: "binary Allen–Cahn double well",
    fields: &FIELDS,
    dependent: &DEPENDENT,
    params: &PARAMS,
    has_flow: false,
    equations: &[],
    stats: &[],
    derive_seconds: 0.0,
};

struct DoubleWell {
    w: f64,
    kappa: f64,
}

impl ModelDescription for DoubleWell {
    fn info(&self) -> &'static ModelInfo {
        &INFO
    }
    fn param(&self, name: &str) -> Option<f64> {
        match name {
            "W" => Some(self.w),
            "kappa" => Some(self.kappa),
            _ => None,
        }
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        match name {
            "W" => self.w = value,
            "kappa" => self.kappa = value,
            _ => return Err(ParamError::Unknown(name.into())),
        }
        Ok(())
    }
}

impl Model<1> for DoubleWell {
    fn bulk_energy(&self, p: &Point<1>) -> f64 {
        let f = p.value[0];
        self.w * f * f * (1.0 - f) * (1.0 - f)
    }
    fn energy_density(&self, p: &Point<1>) -> f64 {
        self.bulk_energy(p) + 0.5 * self.kappa * p.grad[0][0] * p.grad[0][0]
    }
    fn local_potential(&self, p: &Point<1>, out: &mut [f64]) {
        let f = p.value[0];
        out[0] = 2.0 * self.w * f * (1.0 - f) * (1.0 - 2.0 * f);
    }
    fn gradient_flux(&self, p: &Point<1>, out: &mut [[f64; 1]]) {
        out[0] = [self.kappa * p.grad[0][0]];
    }
    fn allen_cahn_mobility(&self, _p: &Point<1>, out: &mut [f64]) {
        out[0] = 1.0;
    }
    // The interface tool uses none of the kernels below.
    fn conserved_flux(&self, _p: &Point<1>, out: &mut [[f64; 1]]) {
        out[0] = [0.0];
    }
    fn onsager_matrix(&self, _p: &Point<1>, out: &mut [f64]) {
        out[0] = 0.0;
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

const W: f64 = 2.0;
const KAPPA: f64 = 0.5;

fn model() -> DoubleWell {
    DoubleWell { w: W, kappa: KAPPA }
}

#[test]
fn phases_are_the_simplex_vertices() {
    let m = model();
    let eq = solve_equilibrium(&m, &EquilibriumOptions::default()).unwrap();
    assert_eq!(eq.phases, vec!["B".to_string(), "A".to_string()]);
    assert_eq!(eq.vertices, vec![vec![0.0], vec![1.0]]);
    assert_eq!(eq.omega, 0.0);
}

#[test]
fn profile_matches_the_tanh_kink_at_second_order() {
    let m = model();
    let eq = solve_equilibrium(&m, &EquilibriumOptions::default()).unwrap();
    let ell = (KAPPA / (2.0 * W)).sqrt();
    let opts = ProfileOptions::default();
    let mut errors = Vec::new();
    for level in 0..3 {
        let prof = pair_profile(&m, &eq, "A", "B", level, &opts).unwrap();
        assert!(prof.residual <= opts.tolerance);
        let err = prof
            .z
            .iter()
            .zip(&prof.phi)
            .map(|(z, p)| (p[0] - 0.5 * (1.0 - (z / (2.0 * ell)).tanh())).abs())
            .fold(0.0, f64::max);
        errors.push(err);
    }
    // h = ℓ/4, ℓ/8, ℓ/16: the max error falls by 4 per halving (order 2 ± 0.2).
    for k in 0..2 {
        let order = (errors[k] / errors[k + 1]).log2();
        assert!(
            (order - 2.0).abs() < 0.2,
            "errors {errors:?}, order {order}"
        );
    }
    assert!(errors[2] < 2e-3, "errors {errors:?}");
}

#[test]
fn sigma_converges_to_sqrt_2_kappa_w_over_6() {
    let m = model();
    let eq = solve_equilibrium(&m, &EquilibriumOptions::default()).unwrap();
    let (study, _) = sigma_study(&m, &eq, "A", "B", &ProfileOptions::default()).unwrap();
    let exact = (2.0 * KAPPA * W).sqrt() / 6.0;
    assert_eq!(study.pair, "AB");
    assert!(((study.length - (KAPPA / (2.0 * W)).sqrt()) / study.length).abs() < 1e-3);
    let order = study.observed_order.expect("monotone convergence");
    assert!((order - 2.0).abs() < 0.2, "order {order}");
    // The first integral κ/2 φ'² = f makes the two parts of σ equal, at O(h²).
    let defects: Vec<f64> = study
        .levels
        .iter()
        .map(|l| l.equipartition_defect.abs())
        .collect();
    assert!(
        defects[2] < 1e-3 && defects[2] < 0.3 * defects[0],
        "defects {defects:?}"
    );
    let finest = study.levels.last().unwrap().sigma;
    // Richardson removes the h² term: the extrapolated error is far below the finest's.
    let err_fine = ((finest - exact) / exact).abs();
    let err_ext = ((study.sigma - exact) / exact).abs();
    assert!(err_fine < 1e-3, "finest σ {finest} vs {exact}");
    assert!(
        err_ext < 1e-5 && err_ext < 0.05 * err_fine,
        "extrapolated {} vs {exact}",
        study.sigma
    );
}

/// σ does not depend on the domain once it is many interface lengths long.
#[test]
fn sigma_is_independent_of_the_domain_length() {
    let m = model();
    let eq = solve_equilibrium(&m, &EquilibriumOptions::default()).unwrap();
    let sig = |half_length: f64| {
        let opts = ProfileOptions {
            half_length,
            levels: 2,
            ..Default::default()
        };
        sigma_study(&m, &eq, "A", "B", &opts).unwrap().0.sigma
    };
    let (short, long) = (sig(15.0), sig(30.0));
    assert!(((short - long) / long).abs() < 1e-10, "{short} vs {long}");
}

/// Same input, same output, bit for bit (the seeded perturbation included).
#[test]
fn study_is_deterministic() {
    let m = model();
    let eq = solve_equilibrium(&m, &EquilibriumOptions::default()).unwrap();
    let run = || {
        let (study, prof) = sigma_study(&m, &eq, "A", "B", &ProfileOptions::default()).unwrap();
        (format!("{study:?}"), prof.phi)
    };
    assert_eq!(run(), run());
}

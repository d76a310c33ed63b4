//! End to end through `model!`: the kernels the macro generates (derived,
//! simplified, CSE'd, emitted) agree with the interpreter on the unsimplified
//! bundle derived from the same source text, at seeded random states, in 1, 2 and
//! 3 dimensions; parameters round-trip by name and through serde; the domain check
//! names the violated condition.

use onsager::runtime::{ForcingForm, Model, ModelDescription, Point};
use onsager_codegen::bundle::{derive, Bundle};
use onsager_codegen::dsl::lower::{lower_file, lower_str};
use onsager_codegen::interp::{eval, Env};
use onsager_codegen::model::{potential_name, ModelSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

onsager::model! {
    /// Two phases, a ternary substitutional alloy, flow; O(1) parameters.
    pub struct Small;

    /// Thermal energy.
    param RT = 0.7;
    param G0 = -1.5;
    param G1 = -0.5 * G0;
    param W = 2.0;
    param eps2 = 0.3;
    param V = 1.3;
    param M = 0.9;
    param kappa = 0.2;

    phase phi in [0, 1];
    phase psi;
    dependent chi = 1 - phi - psi;
    species x_A in (0, 1);
    species x_B in (0, 1);
    dependent x_C = 1 - x_A - x_B in (0, 1);
    species c in [0, 1];

    fn P(p) = p.powi(3) * (10 - 15 * p + 6 * p.powi(2));
    fn g(ga, gb, gc) = x_A * ga + x_B * gb + x_C * gc
        + RT * (x_A * ln(x_A) + x_B * ln(x_B) + x_C * ln(x_C));
    let G_phi = g(G0, G1, G1);
    let G_psi = g(G1, G0, G1);

    energy bulk = (P(phi) * G_phi + P(psi) * G_psi + (1 - P(phi) - P(psi)) * g(0, 0, 0)
        + W * phi.powi(2) * psi.powi(2) * chi.powi(2)) / V
        + c.powi(2) * (1 - c).powi(2) + sqrt(c) * coord(0);
    energy gradient = eps2 / 2 * (norm_sq(grad(phi)) + norm_sq(grad(psi)) + norm_sq(grad(chi)))
        + kappa / 2 * dot(grad(c), grad(c));

    evolve (phi, psi) = allen_cahn(M * (1 + phi.powi(2)));
    evolve (x_A, x_B) = onsager(substitutional([x_A, x_B, x_C], [M, M * phi + 0.1, 2 * M]), V);
    evolve c = cahn_hilliard(c * (1 - c));

    density = 1 + phi + 0.5 * psi;
    viscosity = if psi <= 0.8 { 1 + chi } else { 1 + tanh(2 * PI * (psi - 0.8) / 0.6) };
}

const FIELDS: [&str; 5] = ["phi", "psi", "x_A", "x_B", "c"];

struct State<const D: usize> {
    value: [f64; 5],
    grad: [[f64; D]; 5],
    potential: [f64; 5],
    grad_potential: [[f64; D]; 5],
    coord: [f64; D],
}

impl<const D: usize> State<D> {
    fn random(rng: &mut ChaCha8Rng) -> Self {
        let (phi, psi) = (rng.gen_range(0.05..0.45), rng.gen_range(0.05..0.45));
        let (xa, xb) = (rng.gen_range(0.05..0.45), rng.gen_range(0.05..0.45));
        let c = rng.gen_range(0.05..0.95);
        let mut v = || [0.0; D].map(|_: f64| rng.gen_range(-1.0..1.0));
        let grad = [v(), v(), v(), v(), v()];
        let grad_potential = [v(), v(), v(), v(), v()];
        let coord = v().map(f64::abs);
        let potential = v();
        let mut pot = [0.0; 5];
        for (k, p) in pot.iter_mut().enumerate() {
            *p = potential[k % D] * (k as f64 + 1.0);
        }
        State {
            value: [phi, psi, xa, xb, c],
            grad,
            potential: pot,
            grad_potential,
            coord,
        }
    }
    fn point(&self) -> Point<'_, D> {
        Point::new(
            &self.value,
            &self.grad,
            &self.potential,
            &self.grad_potential,
        )
        .at(self.coord)
    }
    fn env(&self, spec: &ModelSpec) -> Env {
        let mut env = Env::with_param_defaults(spec);
        for (k, f) in FIELDS.iter().enumerate() {
            env.set_field(f, self.value[k]);
            env.set_field(&potential_name(f), self.potential[k]);
            for a in 0..D {
                env.set_grad(f, a, self.grad[k][a]);
                env.set_grad(&potential_name(f), a, self.grad_potential[k][a]);
            }
        }
        for a in 0..D {
            env.set_coord(a, self.coord[a]);
        }
        env
    }
}

/// |generated − interpreted| ≤ 1e-12 (1 + |interpreted|) componentwise: the two
/// differ only by the simplifier's reassociation of O(1) quantities.
fn check(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let tol = 1e-12 * (1.0 + w.abs());
        assert!(
            (g - w).abs() <= tol,
            "{what}[{i}]: generated {g}, interpreter {w}"
        );
    }
}

fn interpreted(bundle: &Bundle, name: &str, env: &Env) -> Vec<f64> {
    bundle
        .kernel(name)
        .unwrap_or_else(|| panic!("kernel {name}"))
        .outputs
        .iter()
        .map(|e| eval(e, env).expect("every leaf bound"))
        .collect()
}

fn agree<const D: usize>(seed: u64)
where
    Small: Model<D>,
{
    let lowered = lower_str(Small::SOURCE, D).expect("the source lowers");
    let bundle = derive(&lowered.spec).expect("the model derives");
    let m = Small::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..200 {
        let s = State::<D>::random(&mut rng);
        let p = s.point();
        let env = s.env(&lowered.spec);
        let k = |n: &str| interpreted(&bundle, n, &env);
        check("bulk_energy", &[m.bulk_energy(&p)], &k("bulk_energy"));
        check(
            "energy_density",
            &[m.energy_density(&p)],
            &k("energy_density"),
        );
        let mut out = [0.0; 5];
        m.local_potential(&p, &mut out);
        check("local_potential", &out, &k("local_potential"));
        m.allen_cahn_mobility(&p, &mut out);
        check("allen_cahn_mobility", &out, &k("allen_cahn_mobility"));
        let mut flux = [[0.0; D]; 5];
        m.gradient_flux(&p, &mut flux);
        check("gradient_flux", flux.as_flattened(), &k("gradient_flux"));
        m.conserved_flux(&p, &mut flux);
        check("conserved_flux", flux.as_flattened(), &k("conserved_flux"));
        let mut l = [0.0; 25];
        m.onsager_matrix(&p, &mut l);
        check("onsager_matrix", &l, &k("onsager_matrix"));
        check("density", &[m.density(&p)], &k("density"));
        check("viscosity", &[m.viscosity(&p)], &k("viscosity"));
        check(
            "capillary_forcing_phi_grad_mu",
            &m.capillary_forcing(&p, ForcingForm::PhiGradMu),
            &k("capillary_forcing_phi_grad_mu"),
        );
        check(
            "capillary_forcing_mu_grad_phi",
            &m.capillary_forcing(&p, ForcingForm::MuGradPhi),
            &k("capillary_forcing_mu_grad_phi"),
        );
        assert_eq!(Model::<D>::check_domain(&m, &p), Ok(()));
    }
}

#[test]
fn generated_kernels_agree_with_the_interpreter_in_2d() {
    agree::<2>(2);
}

#[test]
fn generated_kernels_agree_with_the_interpreter_in_1d_and_3d() {
    agree::<1>(1);
    agree::<3>(3);
}

#[test]
fn metadata_follows_the_declaration() {
    let m = Small::default();
    let info = m.info();
    assert_eq!(Small::NAME, "Small");
    assert_eq!(info.name, "Small");
    assert_eq!(
        info.description,
        "Two phases, a ternary substitutional alloy, flow; O(1) parameters."
    );
    let names: Vec<&str> = info.fields.iter().map(|f| f.name).collect();
    assert_eq!(names, FIELDS);
    // The mole fractions have no gradient energy; c has κ/2 |∇c|².
    let has: Vec<bool> = info.fields.iter().map(|f| f.has_gradient_energy).collect();
    assert_eq!(has, [true, true, false, false, true]);
    let chi = &info.dependent[0];
    assert_eq!((chi.name, chi.constant), ("chi", 1.0));
    assert_eq!(chi.terms, &[(-1.0, 0), (-1.0, 1)]);
    let xc = &info.dependent[1];
    assert_eq!(xc.terms, &[(-1.0, 2), (-1.0, 3)]);
    assert_eq!(xc.value(&[0.1, 0.2, 0.3, 0.4, 0.5]), 1.0 - 0.3 - 0.4);
    assert!(info.has_flow);
    let p: Vec<(&str, f64)> = info.params.iter().map(|p| (p.name, p.default)).collect();
    assert_eq!(p[0], ("RT", 0.7));
    assert_eq!(p[2], ("G1", 0.75));
    assert_eq!(info.params[0].doc, "Thermal energy.");
    assert_eq!(info.stats.len(), 11);
    assert!(info.equations.iter().any(|e| e.name == "δF/δphi"));
    assert!(info.derive_seconds > 0.0);
}

#[test]
fn parameters_by_name_and_through_serde() {
    let mut m = Small::default();
    assert_eq!(m.param("G1"), Some(0.75));
    assert_eq!(m.param("nope"), None);
    m.set_param("W", 3.5).unwrap();
    assert_eq!(m.params.W, 3.5);
    assert!(m.set_param("W", f64::NAN).is_err());
    assert!(m.set_param("nope", 1.0).is_err());
    assert_eq!(m.params.W, 3.5);
    let json = serde_json::to_string(&m.params).unwrap();
    let back: SmallParams = serde_json::from_str(&json).unwrap();
    assert_eq!(back, m.params);
    // Missing fields take the declared defaults; unknown ones are rejected.
    let partial: SmallParams = serde_json::from_str(r#"{"W": 9.0}"#).unwrap();
    assert_eq!((partial.W, partial.RT), (9.0, 0.7));
    assert!(serde_json::from_str::<SmallParams>(r#"{"Q": 1.0}"#).is_err());
}

#[test]
fn the_domain_check_names_the_violated_condition() {
    let m = Small::default();
    let grad = [[0.0; 2]; 5];
    let point = |value: &[f64; 5]| {
        let p = Point::new(value, &grad, &[0.0; 5], &grad).at([0.5, 0.5]);
        Model::<2>::check_domain(&m, &p).map_err(|e| e.to_string())
    };
    assert_eq!(point(&[0.2, 0.2, 0.3, 0.3, 0.5]), Ok(()));
    assert_eq!(
        point(&[0.2, 0.2, 0.6, 0.5, 0.5]),
        Err(format!(
            "ln(x_C) needs x_C > 0, got x_C = {}",
            1.0 - 0.6 - 0.5
        ))
    );
    assert_eq!(
        point(&[0.2, 0.2, -0.1, 0.3, 0.5]),
        Err("ln(x_A) needs x_A > 0, got x_A = -0.1".to_string())
    );
    assert_eq!(
        point(&[0.2, 0.2, 0.3, 0.3, -0.25]),
        Err("sqrt(c) needs c ≥ 0, got c = -0.25".to_string())
    );
}

#[test]
fn the_reference_model_declares_the_spec_unknowns() {
    let m = onsager_models::DissolutiveWetting::default();
    let info = m.info();
    let names: Vec<&str> = info.fields.iter().map(|f| f.name).collect();
    assert_eq!(names, ["phi_L", "phi_S", "x_A", "x_B"]);
    type Constraint = (&'static str, f64, &'static [(f64, usize)]);
    let dependent: Vec<Constraint> = info
        .dependent
        .iter()
        .map(|d| (d.name, d.constant, d.terms))
        .collect();
    assert_eq!(
        dependent,
        [
            ("phi_V", 1.0, &[(-1.0, 0), (-1.0, 1)][..]),
            ("x_C", 1.0, &[(-1.0, 2), (-1.0, 3)][..])
        ]
    );
    // Spec §5: °G_B^V = −2 °G_A^L = 1e4 J/mol.
    assert_eq!(m.param("G_B_V"), Some(1.0e4));
    assert!(info.has_flow);
    // The expansion's own measure of derive + simplify + CSE time (reported, not asserted).
    eprintln!(
        "DissolutiveWetting: derive_seconds = {:.3}",
        info.derive_seconds
    );
}

/// `SOURCE` is the macro body as written: the text of the models crate's file
/// between `model! {` and its closing brace, less one indentation level.
#[test]
fn source_is_the_macro_body_as_written() {
    let file = include_str!("../../models/src/dissolutive_wetting.rs");
    let open = file.find("model! {").expect("a model! item") + "model! {".len();
    let close = file.rfind('}').expect("its closing brace");
    let body: Vec<&str> = file[open..close]
        .lines()
        .map(|l| l.strip_prefix("    ").unwrap_or(l))
        .collect();
    let source = onsager_models::DissolutiveWetting::SOURCE;
    assert_eq!(source, body.join("\n").trim());
    // It lowers to the declaration the file's macro item lowers to.
    for dim in 1..=3 {
        let from_source = lower_str(source, dim).expect("SOURCE lowers").spec;
        let from_file = lower_file(file, dim).expect("the file lowers").spec;
        assert_eq!(from_source, from_file, "{dim}D");
    }
    // The same for a model of this file.
    assert!(Small::SOURCE.starts_with("/// Two phases, a ternary substitutional alloy"));
    assert!(Small::SOURCE.contains("\nparam G1 = -0.5 * G0;\n"));
}

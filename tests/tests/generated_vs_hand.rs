//! The generated kernels of every built-in model against the hand-written
//! reference kernels of `onsager_tests::hand`, at 1000 seeded random states and
//! random parameter sets per model and dimension.
//!
//! The bound per output is `|gen − hand| ≤ 1e-12·max(|gen|, |hand|) + 64 ε S`
//! where `S` bounds the sum of the absolute values of the terms that make up
//! the output (the model's `scales`): the generated code reassociates and
//! factors sums, and each of its at most a few dozen roundings is at most
//! `ε` times a partial sum, itself at most `S`. Where no cancellation occurs the
//! first term alone, a relative 1e-12, is what binds.

use onsager_models::builtin;
use onsager_runtime::model::{ForcingForm, Model, ModelDescription, Point};
use onsager_tests::hand;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const STATES: usize = 1000;

/// A random state: values, gradients, potentials and potential gradients.
struct State<const D: usize> {
    value: Vec<f64>,
    grad: Vec<[f64; D]>,
    potential: Vec<f64>,
    grad_potential: Vec<[f64; D]>,
}

impl<const D: usize> State<D> {
    fn point(&self) -> Point<'_, D> {
        Point::new(
            &self.value,
            &self.grad,
            &self.potential,
            &self.grad_potential,
        )
        .at([0.5; D])
    }
}

/// The per-kernel bound `S` on the sum of absolute values of the terms.
#[derive(Clone, Copy, Debug)]
struct Scales {
    energy: f64,
    gradient_flux: f64,
    onsager: f64,
    conserved_flux: f64,
    density: f64,
    viscosity: f64,
}

/// One built-in model and how to exercise it.
struct ModelCase {
    /// Registry name.
    name: &'static str,
    hand: Hand,
    /// A random independent state `(value, gradient size, potential size,
    /// potential-gradient size)`.
    sample: Sampler,
    /// The value given to parameters whose default is 0 (so they are exercised).
    zero_default: f64,
    scales: ScaleFn,
    /// A piecewise condition of the model, both sides of which must be sampled.
    branch: Option<fn(&[f64]) -> bool>,
}

/// Draws `(values, gradient size, potential size, potential-gradient size)`.
type Sampler = fn(&mut ChaCha8Rng) -> (Vec<f64>, f64, f64, f64);

/// The scales from the parameters (by name), the values and the sizes.
type ScaleFn = fn(&dyn Fn(&str) -> f64, &[f64], f64, f64) -> Scales;

/// The constructors of a hand model in each dimension.
struct Hand {
    d1: fn() -> Box<dyn Model<1>>,
    d2: fn() -> Box<dyn Model<2>>,
    d3: fn() -> Box<dyn Model<3>>,
}

fn boxed<T: Model<D> + Default + 'static, const D: usize>() -> Box<dyn Model<D>> {
    Box::new(T::default())
}

macro_rules! hand {
    ($t:ty) => {
        Hand {
            d1: boxed::<$t, 1>,
            d2: boxed::<$t, 2>,
            d3: boxed::<$t, 3>,
        }
    };
}

/// A kernel as a list of outputs: (name, evaluation).
type Kernel<const D: usize> = fn(&dyn Model<D>, &Point<D>, usize) -> Vec<f64>;

/// A kernel case: name, evaluation and the bound `S` of its terms.
type KernelCase<const D: usize> = (&'static str, Kernel<D>, fn(&Scales, &State<D>) -> f64);

fn kernels<const D: usize>() -> Vec<KernelCase<D>> {
    vec![
        (
            "bulk_energy",
            |m, p, _| vec![m.bulk_energy(p)],
            |s, _| s.energy,
        ),
        (
            "energy_density",
            |m, p, _| vec![m.energy_density(p)],
            |s, _| s.energy,
        ),
        (
            "local_potential",
            |m, p, n| {
                let mut o = vec![0.0; n];
                m.local_potential(p, &mut o);
                o
            },
            |s, _| s.energy,
        ),
        (
            "gradient_flux",
            |m, p, n| {
                let mut o = vec![[0.0; D]; n];
                m.gradient_flux(p, &mut o);
                o.concat()
            },
            |s, _| s.gradient_flux,
        ),
        (
            "allen_cahn_mobility",
            |m, p, n| {
                let mut o = vec![0.0; n];
                m.allen_cahn_mobility(p, &mut o);
                o
            },
            |_, _| 0.0,
        ),
        (
            "onsager_matrix",
            |m, p, n| {
                let mut o = vec![0.0; n * n];
                m.onsager_matrix(p, &mut o);
                o
            },
            |s, _| s.onsager,
        ),
        (
            "conserved_flux",
            |m, p, n| {
                let mut o = vec![[0.0; D]; n];
                m.conserved_flux(p, &mut o);
                o.concat()
            },
            |s, _| s.conserved_flux,
        ),
        ("density", |m, p, _| vec![m.density(p)], |s, _| s.density),
        (
            "viscosity",
            |m, p, _| vec![m.viscosity(p)],
            |s, _| s.viscosity,
        ),
        (
            "capillary_forcing_phi_grad_mu",
            |m, p, _| m.capillary_forcing(p, ForcingForm::PhiGradMu).to_vec(),
            |_, st| {
                st.value
                    .iter()
                    .zip(&st.grad_potential)
                    .map(|(v, g)| v.abs() * g.iter().map(|x| x.abs()).sum::<f64>())
                    .sum()
            },
        ),
        (
            "capillary_forcing_mu_grad_phi",
            |m, p, _| m.capillary_forcing(p, ForcingForm::MuGradPhi).to_vec(),
            |_, st| {
                st.potential
                    .iter()
                    .zip(&st.grad)
                    .map(|(v, g)| v.abs() * g.iter().map(|x| x.abs()).sum::<f64>())
                    .sum()
            },
        ),
    ]
}

fn uniform(rng: &mut ChaCha8Rng, size: f64) -> f64 {
    if size == 0.0 {
        0.0
    } else {
        rng.gen_range(-size..size)
    }
}

fn cases() -> Vec<ModelCase> {
    vec![
        ModelCase {
            name: "dissolutive-wetting",
            hand: hand!(hand::dissolutive_wetting::HandDissolutiveWetting),
            sample: wetting_sample,
            zero_default: 2.0e5,
            // The viscosity's tanh branch.
            branch: Some(|v| v[1] > 0.8),
            scales: |p, v, g, gm| wetting_scales(p, v, g, gm, [1.0, 1.0]),
        },
        ModelCase {
            name: "dissolutive-wetting-triple-junction",
            hand: hand!(hand::triple_junction_wetting::HandTripleJunctionWetting),
            sample: wetting_sample,
            zero_default: 2.0e5,
            branch: Some(|v| v[1] > 0.8),
            scales: |p, v, g, gm| wetting_scales(p, v, g, gm, [1.0, 1.0]),
        },
        ModelCase {
            name: "dissolutive-wetting-edge-invariant",
            hand: hand!(hand::edge_invariant_wetting::HandEdgeInvariantWetting),
            sample: wetting_sample,
            zero_default: 2.0e5,
            branch: Some(|v| v[1] > 0.8),
            // The weights h_m are degree-6 polynomials (|∂h| ≲ 400 for |φ| ≤ 1.05)
            // and the barriers carry (1 + 4φ_k): 10× the reference's bulk terms.
            // Per pair the gradient energy c/2 (1 + 4φ_k)|φ_i ∇φ_j − φ_j ∇φ_i|² with
            // |∇φ_V| ≤ 2g reaches ~ 5.2 · 3 (3.15 g)² c/2, its flux c (1 + 4φ_k) φ_i A
            // ~ 5.2 · 1.05 · 3.15 g c, twice over the chain rule: 50× the reference's.
            scales: |p, v, g, gm| wetting_scales(p, v, g, gm, [10.0, 50.0]),
        },
        ModelCase {
            name: "cahn-hilliard",
            hand: hand!(hand::cahn_hilliard::HandCahnHilliard),
            sample: |rng| (vec![rng.gen_range(-0.2..1.2)], 3.0, 3.0, 3.0),
            zero_default: 1.0,
            branch: None,
            scales: double_well_scales,
        },
        ModelCase {
            name: "binary-fluid",
            hand: hand!(hand::binary_fluid::HandBinaryFluid),
            sample: |rng| (vec![rng.gen_range(-0.2..1.2)], 3.0, 3.0, 3.0),
            zero_default: 1.0,
            // The clipped density and viscosity: both sides of c = 0 are sampled.
            branch: Some(|v| v[0] >= 0.0),
            scales: binary_fluid_scales,
        },
        ModelCase {
            name: "allen-cahn",
            hand: hand!(hand::allen_cahn::HandAllenCahn),
            sample: |rng| (vec![rng.gen_range(-0.2..1.2)], 3.0, 3.0, 3.0),
            zero_default: 1.0,
            branch: None,
            scales: double_well_scales,
        },
        ModelCase {
            name: "wbm",
            hand: hand!(hand::wbm::HandWbm),
            sample: |rng| {
                (
                    vec![rng.gen_range(-0.1..1.1), rng.gen_range(1e-3..1.0 - 1e-3)],
                    1e8,
                    1e9,
                    1e17,
                )
            },
            zero_default: 1.0,
            branch: None,
            scales: |p, v, g, gm| {
                let c = v[1];
                let latent = p("L_A").abs() + p("L_B").abs();
                let mix = p("R") * p("T") / p("V_m") * (c.ln().abs() + (1.0 - c).ln().abs() + 2.0);
                let d = p("D_L") + p("D_S");
                let m = p("V_m") * d / (p("R") * p("T")) * 4.0;
                Scales {
                    energy: 100.0 * latent * (1.0 + p("T") / p("T_B").min(p("T_A")))
                        + 2.0 * mix
                        + 10.0 * (p("W_A") + p("W_B"))
                        + p("eps2") * g * g,
                    gradient_flux: p("eps2") * g * 2.0,
                    onsager: m,
                    conserved_flux: m * gm,
                    density: 0.0,
                    viscosity: 0.0,
                }
            },
        },
        ModelCase {
            name: "anisotropic",
            hand: hand!(hand::anisotropic::HandAnisotropic),
            sample: |rng| {
                // One state in five with gradients down at the regularisation ξ.
                // (and one in fifty at exactly ∇φ = 0, where only ξ keeps q > 0).
                let g = if rng.gen_bool(0.02) {
                    0.0
                } else if rng.gen_bool(0.2) {
                    1e-2
                } else {
                    3.0
                };
                (vec![rng.gen_range(-0.2..1.2)], g, 3.0, 3.0)
            },
            zero_default: 1.0,
            branch: None,
            scales: |p, _, g, _| {
                let xi = p("xi");
                // |∂c₄/∂g| ≲ 40 |g|³ / q² + 4 |g| · |g|⁴/q³ with q ≥ max(g², ξ²) ~ 44/ξ at worst.
                let a = 1.0 + 6.0 * p("eps4").abs();
                let dc = 44.0 * g.powi(3) / (g * g + xi * xi).powi(2);
                Scales {
                    energy: 10.0 * p("W") + p("kappa") * a * a * g * g * 4.0,
                    gradient_flux: p("kappa") * a * (a + p("eps4").abs() * dc * g) * g * 4.0,
                    onsager: 0.0,
                    conserved_flux: 0.0,
                    density: 0.0,
                    viscosity: 0.0,
                }
            },
        },
    ]
}

/// A random state of the reference model and its variants: a third of the
/// states in the solid's high-viscosity branch, phase fields up to 0.05 outside
/// the simplex, compositions inside theirs.
fn wetting_sample(rng: &mut ChaCha8Rng) -> (Vec<f64>, f64, f64, f64) {
    let phi_s = if rng.gen_bool(0.35) {
        rng.gen_range(0.8..1.0)
    } else {
        rng.gen_range(-0.05..0.8)
    };
    let phi_l = rng.gen_range(-0.05..1.05 - phi_s);
    let w: [f64; 3] = [
        rng.gen_range(1e-3..1.0),
        rng.gen_range(1e-3..1.0),
        rng.gen_range(1e-3..1.0),
    ];
    let sum: f64 = w.iter().sum();
    (vec![phi_l, phi_s, w[0] / sum, w[1] / sum], 1e9, 1e8, 1e17)
}

/// The scales of the reference model's terms; `growth` multiplies those of the
/// phase-field polynomials and of the gradient energy (a variant's larger ones).
fn wetting_scales(p: &dyn Fn(&str) -> f64, v: &[f64], g: f64, gm: f64, growth: [f64; 2]) -> Scales {
    let ln_sum = v[2].ln().abs() + v[3].ln().abs() + (1.0 - v[2] - v[3]).ln().abs();
    let g_max = [
        "G_A_L", "G_A_S", "G_B_L", "G_C_L", "G_C_S", "G_A_V", "G_B_S", "G_B_V", "G_C_V",
    ]
    .iter()
    .map(|n| p(n).abs())
    .fold(0.0, f64::max);
    let w: f64 = ["W_LS", "W_LV", "W_SV", "W_LSV"]
        .iter()
        .map(|n| p(n).abs())
        .sum();
    let eps: f64 = ["eps_L2", "eps_S2", "eps_V2"].iter().map(|n| p(n)).sum();
    let m: f64 = [
        "M_A_L", "M_B_L", "M_C_L", "M_A_S", "M_B_S", "M_C_S", "M_A_V", "M_B_V", "M_C_V",
    ]
    .iter()
    .map(|n| p(n))
    .sum();
    Scales {
        energy: (growth[0] * (100.0 * g_max + 10.0 * w) + p("R") * p("T") * (ln_sum + 3.0))
            / p("V_m")
            + growth[1] * 4.0 * eps * g * g,
        gradient_flux: growth[1] * 4.0 * eps * g,
        onsager: 4.0 * m,
        conserved_flux: 8.0 * p("V_m") * m * gm,
        density: 2.0 * (p("rho_L") + p("rho_S") + p("rho_V")),
        viscosity: 2.0 * (p("eta_L") + p("eta_S") + p("eta_V")),
    }
}

fn double_well_scales(p: &dyn Fn(&str) -> f64, v: &[f64], g: f64, gm: f64) -> Scales {
    let w = p("W").abs() * 10.0 * (1.0 + v[0].abs()).powi(4);
    Scales {
        energy: w + p("kappa").abs() * g * g * 4.0,
        gradient_flux: p("kappa").abs() * g * 4.0,
        onsager: p("M").abs(),
        conserved_flux: p("M").abs() * gm * 4.0,
        density: 0.0,
        viscosity: 0.0,
    }
}

fn binary_fluid_scales(p: &dyn Fn(&str) -> f64, v: &[f64], g: f64, gm: f64) -> Scales {
    let (sigma, ell) = (p("sigma").abs(), p("ell").abs());
    let (w, kappa) = (3.0 * sigma / ell, 6.0 * sigma * ell);
    Scales {
        energy: w * 10.0 * (1.0 + v[0].abs()).powi(4) + kappa * g * g * 4.0,
        gradient_flux: kappa * g * 4.0,
        onsager: p("M").abs(),
        conserved_flux: p("M").abs() * gm * 4.0,
        density: 2.0 * (p("rho_0").abs() + p("rho_1").abs()),
        viscosity: 2.0 * (p("eta_0").abs() + p("eta_1").abs()),
    }
}

/// Compare one generated model with its hand twin in dimension `D`.
fn compare<const D: usize>(
    case: &ModelCase,
    mut generated: Box<dyn Model<D>>,
    mut hand: Box<dyn Model<D>>,
    seed: u64,
) {
    let (gi, hi) = (generated.info(), hand.info());

    // The same fields, constraints and parameter names.
    let names = |i: &onsager_runtime::ModelInfo| {
        i.fields
            .iter()
            .map(|f| (f.name, f.kind, f.has_gradient_energy))
            .collect::<Vec<_>>()
    };
    assert_eq!(names(gi), names(hi), "{}: fields", case.name);
    for (g, h) in gi.dependent.iter().zip(hi.dependent) {
        assert_eq!(
            (g.name, g.kind, g.constant, g.terms),
            (h.name, h.kind, h.constant, h.terms)
        );
    }
    assert_eq!(gi.dependent.len(), hi.dependent.len());
    let gp: Vec<(&str, f64)> = gi.params.iter().map(|p| (p.name, p.default)).collect();
    let hp: Vec<(&str, f64)> = hi.params.iter().map(|p| (p.name, p.default)).collect();
    assert_eq!(gp, hp, "{}: parameter names and defaults", case.name);
    assert_eq!(gi.has_flow, hi.has_flow);

    let n = gi.fields.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let kernels = kernels::<D>();
    let mut worst = vec![0.0f64; kernels.len()];
    let mut sides = [0usize; 2];
    for state_index in 0..STATES {
        // A fresh random parameter set every 50 states.
        if state_index % 50 == 0 {
            for p in gi.params {
                let v = if p.default == 0.0 {
                    case.zero_default * rng.gen_range(0.5..1.5)
                } else {
                    p.default * rng.gen_range(0.5..1.5)
                };
                generated.set_param(p.name, v).unwrap();
                hand.set_param(p.name, v).unwrap();
            }
        }
        let (value, g, mu, gmu) = (case.sample)(&mut rng);
        let state = State::<D> {
            grad: (0..n)
                .map(|_| std::array::from_fn(|_| uniform(&mut rng, g)))
                .collect(),
            potential: (0..n).map(|_| uniform(&mut rng, mu)).collect(),
            grad_potential: (0..n)
                .map(|_| std::array::from_fn(|_| uniform(&mut rng, gmu)))
                .collect(),
            value,
        };
        let point = state.point();
        if let Some(branch) = case.branch {
            sides[branch(&state.value) as usize] += 1;
        }
        assert!(
            generated.check_domain(&point).is_ok(),
            "{}: sampled state outside the domain",
            case.name
        );
        let param = |name: &str| hand.param(name).unwrap();
        let scales = (case.scales)(&param, &state.value, g, gmu);
        for (k, (kernel, eval, scale)) in kernels.iter().enumerate() {
            let a = eval(generated.as_ref(), &point, n);
            let b = eval(hand.as_ref(), &point, n);
            assert_eq!(a.len(), b.len());
            let s = scale(&scales, &state);
            for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                let err = (x - y).abs();
                let bound = 1e-12 * x.abs().max(y.abs()) + 64.0 * f64::EPSILON * s;
                assert!(
                    err <= bound,
                    "{} {D}D {kernel}[{i}] at state {state_index}: generated {x:e}, hand {y:e}, \
                     |diff| {err:e} > bound {bound:e}\n value {:?}",
                    case.name,
                    state.value
                );
                if bound > 0.0 {
                    worst[k] = worst[k].max(err / bound);
                }
            }
        }
    }
    if case.branch.is_some() {
        assert!(
            sides[0] >= 100 && sides[1] >= 100,
            "{}: branches sampled {sides:?}",
            case.name
        );
    }
    eprintln!("{} {D}D worst |diff|/bound per kernel:", case.name);
    for ((kernel, _, _), w) in kernels.iter().zip(&worst) {
        eprintln!("  {kernel:32} {w:.3e}");
    }
}

#[test]
fn generated_kernels_equal_hand_written_ones() {
    let cases = cases();
    // Every built-in model has a hand twin.
    let mut covered: Vec<&str> = cases.iter().map(|c| c.name).collect();
    let mut registered: Vec<&str> = builtin().iter().map(|e| e.name).collect();
    covered.sort_unstable();
    registered.sort_unstable();
    assert_eq!(covered, registered);
    for (seed, case) in cases.iter().enumerate() {
        let entry = onsager_models::find(case.name).unwrap();
        let seed = 1000 * seed as u64;
        compare::<2>(case, (entry.new_2d)(), (case.hand.d2)(), seed + 2);
        if let Some(new_1d) = entry.new_1d {
            compare::<1>(case, new_1d(), (case.hand.d1)(), seed + 1);
        }
        if let Some(new_3d) = entry.new_3d {
            compare::<3>(case, new_3d(), (case.hand.d3)(), seed + 3);
        }
    }
}

/// `check_domain` of the generated models accepts exactly the states where
/// every logarithm's argument is positive (and, for the anisotropy, the
/// regularised denominator non-zero), as the hand derivation says and the hand
/// models' `check_domain` computes; a single violated condition is named the
/// same way by both.
#[test]
fn domain_checks_match_the_logarithms() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let dw = onsager_models::DissolutiveWetting::default();
    let wbm = onsager_models::Wbm::default();
    let ch = onsager_models::CahnHilliard::default();
    let mut aniso = onsager_models::Anisotropic::default();
    aniso.set_param("xi", 0.0).unwrap();
    let hand_dw = hand::dissolutive_wetting::HandDissolutiveWetting::default();
    let hand_wbm = hand::wbm::HandWbm::default();
    let mut hand_aniso = hand::anisotropic::HandAnisotropic::default();
    hand_aniso.params.xi = 0.0;
    let zero = [[0.0; 2]; 4];
    let mut inside = [0usize; 2];
    for _ in 0..1000 {
        let v = [
            rng.gen_range(0.0..1.0),
            rng.gen_range(0.0..1.0),
            rng.gen_range(-0.2..1.1),
            rng.gen_range(-0.2..1.1),
        ];
        let p = Point::<2> {
            value: &v,
            grad: &zero,
            potential: &[0.0; 4],
            grad_potential: &zero,
            coord: [0.0; 2],
        };
        let ok = v[2] > 0.0 && v[3] > 0.0 && 1.0 - v[2] - v[3] > 0.0;
        inside[ok as usize] += 1;
        let got = Model::<2>::check_domain(&dw, &p);
        let want = Model::<2>::check_domain(&hand_dw, &p);
        assert_eq!(got.is_ok(), ok, "x_A = {}, x_B = {}: {got:?}", v[2], v[3]);
        assert_eq!(want.is_ok(), ok);
        let violated = [v[2], v[3], 1.0 - v[2] - v[3]]
            .iter()
            .filter(|&&x| x <= 0.0)
            .count();
        if let (1, Err(g), Err(h)) = (violated, &got, &want) {
            assert_eq!((g.operation, g.argument), (h.operation, h.argument));
            assert_eq!(g.value, h.value);
        }

        let c = [v[0], v[2]];
        let p = Point::<2> {
            value: &c,
            grad: &zero[..2],
            potential: &[0.0; 2],
            grad_potential: &zero[..2],
            coord: [0.0; 2],
        };
        let ok = c[1] > 0.0 && c[1] < 1.0;
        assert_eq!(
            Model::<2>::check_domain(&wbm, &p).is_ok(),
            ok,
            "wbm c = {}",
            c[1]
        );
        assert_eq!(Model::<2>::check_domain(&hand_wbm, &p).is_ok(), ok);
        assert!(Model::<2>::check_domain(&ch, &p).is_ok());
    }
    // Both outcomes were exercised.
    assert!(inside[0] > 100 && inside[1] > 100, "{inside:?}");

    // With ξ = 0 the anisotropy's denominator vanishes at ∇φ = 0 and only there.
    let at = |g: [f64; 2]| {
        let grad = [g];
        let p = Point::<2> {
            value: &[0.5],
            grad: &grad,
            potential: &[0.0],
            grad_potential: &[[0.0; 2]],
            coord: [0.0; 2],
        };
        let ok = Model::<2>::check_domain(&aniso, &p).is_ok();
        assert_eq!(ok, Model::<2>::check_domain(&hand_aniso, &p).is_ok());
        ok
    };
    assert!(!at([0.0, 0.0]));
    assert!(at([1e-3, 0.0]) && at([0.0, -2.0]));
}

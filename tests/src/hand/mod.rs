//! Hand-written reference kernels of the built-in models, derived on paper from
//! each model's free energy and mobilities (never through the IR or the macro),
//! as plain functions and as full [`Model`](onsager_runtime::Model) types so that
//! generated and hand-written kernels can be compared value by value and timed
//! side by side.
//!
//! Each model's parameters carry the same names and defaults as its `model!`
//! declaration in `onsager-models`, so a test can set the same random parameter
//! set on both.

pub mod allen_cahn;
pub mod anisotropic;
pub mod binary_fluid;
pub mod cahn_hilliard;
pub mod dissolutive_wetting;
pub mod edge_invariant_wetting;
pub mod triple_junction_wetting;
pub mod wbm;

/// A named parameter struct with sequential defaults (a default may use the
/// parameters declared before it), lookup and assignment by name.
macro_rules! hand_params {
    (
        $(#[$meta:meta])*
        pub struct $name:ident { $( $(#[$fmeta:meta])* $field:ident = $default:expr; )* }
    ) => {
        $(#[$meta])*
        #[allow(non_snake_case)]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct $name { $( $(#[$fmeta])* #[doc = concat!("The parameter `", stringify!($field), "`.")] pub $field: f64, )* }

        impl Default for $name {
            #[allow(non_snake_case)]
            fn default() -> Self {
                $( let $field: f64 = $default; )*
                Self { $( $field, )* }
            }
        }

        impl $name {
            /// The parameter names, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$( stringify!($field), )*];

            /// The value of a parameter by name.
            pub fn get(&self, name: &str) -> Option<f64> {
                match name {
                    $( stringify!($field) => Some(self.$field), )*
                    _ => None,
                }
            }

            /// Set a parameter by name (non-finite values rejected).
            pub fn set(
                &mut self,
                name: &str,
                value: f64,
            ) -> Result<(), ::onsager_runtime::model::ParamError> {
                if !value.is_finite() {
                    return Err(::onsager_runtime::model::ParamError::NotFinite(name.to_string()));
                }
                match name {
                    $( stringify!($field) => { self.$field = value; Ok(()) } )*
                    _ => Err(::onsager_runtime::model::ParamError::Unknown(name.to_string())),
                }
            }
        }
    };
}
pub(crate) use hand_params;

/// The static parameter list of a hand model's [`ModelInfo`](onsager_runtime::ModelInfo).
macro_rules! param_infos {
    ($params:ty) => {{
        static INFOS: ::std::sync::OnceLock<Vec<::onsager_runtime::model::ParamInfo>> =
            ::std::sync::OnceLock::new();
        INFOS.get_or_init(|| {
            let d = <$params>::default();
            <$params>::NAMES
                .iter()
                .map(|&n| ::onsager_runtime::model::ParamInfo {
                    name: n,
                    default: d.get(n).unwrap(),
                    doc: "",
                })
                .collect()
        })
    }};
}
pub(crate) use param_infos;

/// `Err` naming `ln(arg)` when a logarithm's argument is not positive.
pub fn check_ln(
    operation: &'static str,
    argument: &'static str,
    requirement: &'static str,
    value: f64,
) -> Result<(), onsager_runtime::model::DomainError> {
    if value > 0.0 {
        Ok(())
    } else {
        Err(onsager_runtime::model::DomainError {
            operation,
            requirement,
            argument,
            value,
        })
    }
}

/// `P(p) = p³(10 − 15p + 6p²)`, the interpolation with `P(0) = 0`, `P(1) = 1` and
/// vanishing first and second derivatives at both ends.
#[inline]
pub fn interp_p(p: f64) -> f64 {
    p * p * p * (10.0 - 15.0 * p + 6.0 * p * p)
}

/// `P'(p) = 30 p² (1 − p)²`.
#[inline]
pub fn interp_p_prime(p: f64) -> f64 {
    30.0 * p * p * (1.0 - p) * (1.0 - p)
}

/// The double well `g(p) = p²(1 − p)²`.
#[inline]
pub fn double_well(p: f64) -> f64 {
    p * p * (1.0 - p) * (1.0 - p)
}

/// `g'(p) = 2p(1 − p)(1 − 2p)`.
#[inline]
pub fn double_well_prime(p: f64) -> f64 {
    2.0 * p * (1.0 - p) * (1.0 - 2.0 * p)
}

/// The capillary forcing over the first `n` independent fields of a point:
/// `−Σ ψ ∇μ_ψ` or `Σ μ_ψ ∇ψ`.
pub fn capillary_forcing<const D: usize>(
    p: &onsager_runtime::Point<D>,
    n: usize,
    form: onsager_runtime::ForcingForm,
) -> [f64; D] {
    let mut out = [0.0; D];
    for k in 0..n {
        for (a, o) in out.iter_mut().enumerate() {
            *o += match form {
                onsager_runtime::ForcingForm::PhiGradMu => -p.value[k] * p.grad_potential[k][a],
                onsager_runtime::ForcingForm::MuGradPhi => p.potential[k] * p.grad[k][a],
            };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    //! The hand kernels against finite differences of the hand energies and
    //! against a second form of the Onsager matrix: `∂f/∂ψ` and `∂f/∂∇ψ` by
    //! fourth-order central differences (truncation `O(h⁴)`, rounding
    //! `O(ε f / h)`), compared relative to the size of the terms.

    use super::*;
    use onsager_runtime::{ForcingForm, Model, Point};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `d/dt g(t)` at 0 by the five-point stencil.
    fn derivative(g: impl Fn(f64) -> f64, h: f64) -> f64 {
        (-g(2.0 * h) + 8.0 * g(h) - 8.0 * g(-h) + g(-2.0 * h)) / (12.0 * h)
    }

    struct State2 {
        value: Vec<f64>,
        grad: Vec<[f64; 2]>,
    }

    fn point(s: &State2) -> Point<'_, 2> {
        static ZERO: [f64; 8] = [0.0; 8];
        static ZERO_G: [[f64; 2]; 8] = [[0.0; 2]; 8];
        Point::new(
            &s.value,
            &s.grad,
            &ZERO[..s.value.len()],
            &ZERO_G[..s.value.len()],
        )
    }

    /// Checks `local_potential` and `gradient_flux` of `m` against differences of
    /// `energy_density` at `state` with steps `h_value`, `h_grad`. `energy_scale`
    /// bounds the size of the terms of f, so the rounding error of a difference
    /// is a few `ε·energy_scale/h`; the tolerance allows 1000 of them plus a
    /// relative 1e-7 for truncation.
    fn check_fd(m: &dyn Model<2>, state: &State2, energy_scale: f64, h_value: f64, h_grad: f64) {
        let n = state.value.len();
        let mut mu = vec![0.0; n];
        let mut flux = vec![[0.0; 2]; n];
        m.local_potential(&point(state), &mut mu);
        m.gradient_flux(&point(state), &mut flux);
        let tol = |exact: f64, h: f64| 1e3 * f64::EPSILON * energy_scale / h + 1e-7 * exact.abs();
        let perturbed = |k: usize, a: Option<usize>, t: f64| {
            let mut s = State2 {
                value: state.value.clone(),
                grad: state.grad.clone(),
            };
            match a {
                None => s.value[k] += t,
                Some(a) => s.grad[k][a] += t,
            }
            m.energy_density(&point(&s))
        };
        for k in 0..n {
            let fd = derivative(|t| perturbed(k, None, t), h_value);
            assert!(
                (fd - mu[k]).abs() <= tol(mu[k], h_value),
                "{}: df/dvalue[{k}] = {} but the difference gives {fd}",
                m.info().name,
                mu[k]
            );
            for (a, &exact) in flux[k].iter().enumerate() {
                let fd = derivative(|t| perturbed(k, Some(a), t), h_grad);
                assert!(
                    (fd - exact).abs() <= tol(exact, h_grad),
                    "{}: df/dgrad[{k}][{a}] = {} but the difference gives {fd}",
                    m.info().name,
                    exact
                );
            }
        }
    }

    #[test]
    fn dissolutive_wetting_derivatives_match_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut m = dissolutive_wetting::HandDissolutiveWetting::default();
        m.params.W_LSV = 2.0e5;
        for _ in 0..200 {
            let (l, s) = (rng.gen_range(0.0..1.0), rng.gen_range(0.0..1.0));
            let (xa, xb): (f64, f64) = (rng.gen_range(0.05..0.9), rng.gen_range(0.05..0.9));
            if xa + xb > 0.95 {
                continue;
            }
            let g = 1e9;
            let state = State2 {
                value: vec![l, s, xa, xb],
                grad: (0..4)
                    .map(|_| [rng.gen_range(-g..g), rng.gen_range(-g..g)])
                    .collect(),
            };
            // Terms of G_m/V_m reach ~ (W + 60|°G| + R T |ln x|) / V_m; those of
            // the gradient energy eps²|∇φ|² ~ 2e10.
            let scale = (3.22e5 + 60.0 * 1e4 + 8.31 * 450.0 * 4.0) / 1e-5 + 2e10;
            check_fd(&m, &state, scale, 1e-4, 1e4);
        }
    }

    /// The edge-invariant variant's hand derivatives, whose gradient energy
    /// depends on the phase fields too, against differences of its energy.
    #[test]
    fn edge_invariant_wetting_derivatives_match_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(16);
        let mut m = edge_invariant_wetting::HandEdgeInvariantWetting::default();
        m.params.W_LSV = 2.0e5;
        for _ in 0..200 {
            let (l, s) = (rng.gen_range(-0.05..1.05), rng.gen_range(-0.05..1.05));
            let (xa, xb): (f64, f64) = (rng.gen_range(0.05..0.9), rng.gen_range(0.05..0.9));
            if xa + xb > 0.95 {
                continue;
            }
            let g = 1e9;
            let state = State2 {
                value: vec![l, s, xa, xb],
                grad: (0..4)
                    .map(|_| [rng.gen_range(-g..g), rng.gen_range(-g..g)])
                    .collect(),
            };
            // As for the reference, with the weights' and barriers' polynomials
            // (terms up to ~ 400 |°G| and 30 W) and the gradient energy's
            // (1 + 4φ_k)|φ_i ∇φ_j − φ_j ∇φ_i|² (up to ~ 100 eps² g²).
            let scale = (30.0 * 3.22e5 + 400.0 * 1e4 + 8.31 * 450.0 * 4.0) / 1e-5 + 1e12;
            check_fd(&m, &state, scale, 1e-4, 1e4);
        }
    }

    #[test]
    fn wbm_derivatives_match_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let m = wbm::HandWbm::default();
        for _ in 0..200 {
            let state = State2 {
                value: vec![rng.gen_range(-0.1..1.1), rng.gen_range(0.01..0.99)],
                grad: (0..2)
                    .map(|_| [rng.gen_range(-1e8..1e8), rng.gen_range(-1e8..1e8)])
                    .collect(),
            };
            let scale = 2.35e9 + 8.314 * 1574.0 / 7.42e-6 * 5.0 + 1.11e8;
            check_fd(&m, &state, scale, 1e-4, 1e3);
        }
    }

    #[test]
    fn double_well_models_match_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        // The two-phase fluid at a σ, ℓ away from the defaults, so that W = 3σ/ℓ and
        // κ = 6σℓ are distinct from σ and ℓ.
        let mut fluid = binary_fluid::HandBinaryFluid::default();
        fluid.params.sigma = 0.7;
        fluid.params.ell = 0.05;
        // The bound on the terms of f over c ∈ [−0.5, 1.5], |∇c| ≤ 2√2: the unit double
        // wells stay below 10; the fluid's W c²(1 − c)² reaches 42 · 0.5625 and its
        // κ/2 |∇c|² 0.84.
        let models: [(&dyn Model<2>, f64); 4] = [
            (&cahn_hilliard::HandCahnHilliard::default(), 10.0),
            (&allen_cahn::HandAllenCahn::default(), 10.0),
            (
                &anisotropic::HandAnisotropic {
                    params: anisotropic::Params {
                        eps4: 0.3,
                        xi: 0.05,
                        ..Default::default()
                    },
                },
                10.0,
            ),
            (&fluid, 30.0),
        ];
        for (m, scale) in models {
            for _ in 0..200 {
                let state = State2 {
                    value: vec![rng.gen_range(-0.5..1.5)],
                    grad: vec![[rng.gen_range(-2.0..2.0), rng.gen_range(-2.0..2.0)]],
                };
                check_fd(m, &state, scale, 1e-3, 1e-3);
            }
        }
    }

    #[test]
    fn anisotropy_is_cos_4theta_away_from_the_regularisation() {
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        let p = anisotropic::Params {
            xi: 0.0,
            ..Default::default()
        };
        for _ in 0..100 {
            let g = [rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0)];
            let theta = f64::atan2(g[1], g[0]);
            let a = anisotropic::anisotropy(&p, &g);
            assert!((a - (1.0 + p.eps4 * (4.0 * theta).cos())).abs() <= 1e-13);
        }
    }

    #[test]
    fn onsager_matrix_is_the_substitutional_construction() {
        // L_ij = Σ_k (δ_ik − x_i)(δ_jk − x_j) x_k M_k over k = A, B, C.
        let mut rng = ChaCha8Rng::seed_from_u64(15);
        let mut p = dissolutive_wetting::Params::default();
        for (k, name) in ["M_A_L", "M_B_S", "M_C_V", "M_A_S", "M_B_V"]
            .iter()
            .enumerate()
        {
            p.set(name, 1e-13 * (1.0 + k as f64)).unwrap();
        }
        for _ in 0..200 {
            let s = dissolutive_wetting::State {
                phi_l: rng.gen_range(0.0..0.5),
                phi_s: rng.gen_range(0.0..0.5),
                x_a: rng.gen_range(0.0..0.5),
                x_b: rng.gen_range(0.0..0.5),
            };
            let l = dissolutive_wetting::onsager_matrix(&p, &s);
            let m = dissolutive_wetting::species_mobilities(&p, &s);
            let x = [s.x_a, s.x_b, s.x_c()];
            for i in 0..2 {
                for j in 0..2 {
                    let delta = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
                    let general: f64 = (0..3)
                        .map(|k| (delta(i, k) - x[i]) * (delta(j, k) - x[j]) * x[k] * m[k])
                        .sum();
                    // Terms are ≤ M ~ 1e-13; 1e-14 of that is ~ 50 ulps of the sum.
                    assert!((general - l[i][j]).abs() <= 1e-14 * 1e-13);
                }
            }
        }
    }

    #[test]
    fn forcing_forms_differ_by_a_gradient_for_a_single_field() {
        // For one field, Σ μ∇ψ + Σ ψ∇μ = ∇(ψμ): check the two forms sum to it.
        let p = Point::<2> {
            value: &[0.3],
            grad: &[[2.0, -1.0]],
            potential: &[5.0],
            grad_potential: &[[0.5, 4.0]],
            coord: [0.0; 2],
        };
        let m = allen_cahn::HandAllenCahn::default();
        let a = Model::<2>::capillary_forcing(&m, &p, ForcingForm::MuGradPhi);
        let b = Model::<2>::capillary_forcing(&m, &p, ForcingForm::PhiGradMu);
        let grad_product = [5.0 * 2.0 + 0.3 * 0.5, -5.0 + 0.3 * 4.0];
        for ax in 0..2 {
            assert!((a[ax] - b[ax] - grad_product[ax]).abs() <= 1e-14);
        }
    }
}

//! The emitted kernels, compiled by `build.rs` from the code generator's output,
//! against the interpreter at 1000 seeded random points per suite:
//!
//! - bit for bit against `interp::eval` of the *simplified* expressions (the emitted
//!   code performs the same f64 operations in the same order; no fused
//!   multiply–add, `powi`/`powf`/`min`/`max`/`atan2` are the same `f64` methods);
//! - within a rounding bound against the *derived* expressions, which the e-graph
//!   rewrote by identities of real arithmetic (reassociation, factoring,
//!   reciprocals) that change the last bits. Both are equal over the reals, so their
//!   f64 values differ by at most the sum of their running error bounds
//!   (`rounding::eval_bounded`; first order, the second-order terms are O(u²)
//!   relative; measured: the largest error is 0.49 of its bound). The bound is built from the values each expression
//!   combines, so an output far smaller than the kernel's intermediates (the
//!   wetting Onsager matrix, ~1e-14, beside O(1) fractions) is held to its own
//!   precision, not to the largest intermediate's: every non-zero output's tolerance
//!   is below 1e-8 of its value (measured worst 1.5e-10).
//! - a negative twin: each non-zero output moved by 1e-6 of its value must be
//!   rejected by the same comparison (a wrong simplification cannot pass).
//!
//! Re-running the pipeline here, in another process, must give the same program as
//! the build script did (determinism).

use onsager_codegen::cse::{leaf_value, Leaf};
use onsager_codegen::expr::Var;
use onsager_codegen::interp::Env;
use onsager_codegen::pipeline::compile;
use onsager_codegen::rounding::{eval_bounded, Bounded};
use onsager_codegen::simplify::Limits;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[path = "emitted_suites/mod.rs"]
mod emitted_suites;

mod emitted {
    include!(concat!(env!("OUT_DIR"), "/emitted_kernels.rs"));
}

/// A random physical state of the reference model (and values for the hand
/// suite's leaves): phase fractions and mole fractions inside the simplex,
/// gradients of interface magnitude, potentials and their gradients.
fn random_env(rng: &mut ChaCha8Rng, suite: &str) -> Env {
    let mut env = if suite.starts_with("wetting") {
        Env::with_param_defaults(&emitted_suites::dissolutive_wetting(2))
    } else {
        Env::new()
    };
    let (pl, ps) = loop {
        let (a, b) = (rng.gen_range(0.005..0.99), rng.gen_range(0.005..0.99));
        if a + b < 0.995 {
            break (a, b);
        }
    };
    let (xa, xb) = loop {
        let (a, b) = (rng.gen_range(0.005..0.99), rng.gen_range(0.005..0.99));
        if a + b < 0.995 {
            break (a, b);
        }
    };
    env.set_field("phi_L", pl)
        .set_field("phi_S", ps)
        .set_field("x_A", xa)
        .set_field("x_B", xb)
        .set_field("phi", rng.gen_range(-0.2..1.2))
        .set_field("a", rng.gen_range(-3.0..3.0))
        .set_field("b", rng.gen_range(-3.0..3.0))
        .set_param("k", rng.gen_range(-2.0..2.0))
        .set_param("W", rng.gen_range(0.5..2.0))
        .set_param("kappa", rng.gen_range(0.5..2.0))
        .set_param("M", rng.gen_range(0.5..2.0));
    for f in ["phi_L", "phi_S", "x_A", "x_B", "phi", "a"] {
        let mu = format!("mu_{f}");
        env.set_field(&mu, rng.gen_range(-1e9..1e9));
        for axis in 0..3 {
            env.set_grad(f, axis, rng.gen_range(-1e7..1e7));
            env.set_grad(&mu, axis, rng.gen_range(-1e15..1e15));
        }
    }
    // The hand suite's gradient is of order one.
    env.set_grad("a", 1, rng.gen_range(-2.0..2.0));
    for axis in 0..3 {
        env.set_coord(axis, rng.gen_range(1e-6..1e-3));
    }
    env
}

fn leaf_text(l: &Leaf) -> String {
    match l {
        Var::Field(n) => format!("field {n}"),
        Var::Grad(n, a) => format!("grad {n} {a}"),
        Var::Param(n) => format!("param {n}"),
        Var::Coord(a) => format!("coord {a}"),
    }
}

/// The relative change of the negative twin: an output off by this much of its
/// value is a wrong kernel.
const WRONG_RELATIVE: f64 = 1e-6;

/// Whether an emitted value is within rounding of the derived expression's.
enum Agreement {
    /// `|emitted − derived| ≤ tolerance`.
    Within { error: f64, tolerance: f64 },
    /// No first-order bound (a divisor within its own rounding of zero).
    Unbounded,
    /// The emitted value differs by more than rounding can explain.
    Outside(String),
}

/// `got` (the emitted kernel, bit-identical to `simplified.value`) against the
/// derived expression's value. Both are f64 evaluations of expressions equal over
/// the reals, so they differ by at most the sum of their running error bounds. The
/// tolerance is therefore relative to the output's own magnitude (each bound is at
/// least `u |value|`, the last rounding), and its floor where the output is a
/// cancellation (|value| far below the terms it sums) is the rounding of those terms:
/// `u Σ |terms|`, i.e. `u` times the condition number of the output times |value|,
/// never the scale of the kernel's largest intermediate.
fn agrees_with_derivation(got: f64, simplified: Bounded, derived: Bounded) -> Agreement {
    let tolerance = simplified.bound + derived.bound;
    if tolerance.is_infinite() {
        return Agreement::Unbounded;
    }
    let error = (got - derived.value).abs();
    if error <= tolerance {
        Agreement::Within { error, tolerance }
    } else {
        Agreement::Outside(format!(
            "simplified {got} vs derived {} (error {error:e}, rounding bounds {:e} + {:e})",
            derived.value, simplified.bound, derived.bound
        ))
    }
}

#[test]
fn emitted_kernels_agree_with_the_interpreter() {
    let suites = emitted_suites::suites();
    let mut checked_kernels = 0;
    let mut checked_outputs = 0usize;
    // Largest |simplified − derived| / (sum of rounding bounds) seen.
    let mut worst = 0.0_f64;
    // Outputs whose first-order bound does not exist (a divisor within its own error of 0).
    let mut unbounded = 0usize;
    // Largest tolerance / |value| over the non-zero outputs.
    let mut worst_relative_tolerance = 0.0_f64;
    // Perturbed outputs the comparison rejected.
    let mut caught_wrong = 0usize;
    for (suite, kernels) in &suites {
        let compiled = compile(kernels, &Limits::default()).expect("compiles");
        let mut rng = ChaCha8Rng::seed_from_u64(0x0a5a_9e12 ^ suite.len() as u64);
        for ((name, derived), (_, program)) in kernels.iter().zip(&compiled.programs) {
            let (_, _, kernel, text) = emitted::EMITTED
                .iter()
                .find(|(s, k, _, _)| s == suite && k == name)
                .unwrap_or_else(|| panic!("{suite}/{name} was not emitted"));
            // The same program from this process as from the build script (the
            // emitted tokens are a function of the program).
            assert_eq!(
                &format!("{program:?}"),
                text,
                "{suite}/{name}: programs differ"
            );
            let leaves = program.leaves();

            let simplified: Vec<_> = (0..derived.len()).map(|i| program.output_expr(i)).collect();
            let mut x = vec![0.0; leaves.len()];
            let mut out = vec![f64::NAN; derived.len()];
            for point in 0..1000 {
                let env = random_env(&mut rng, suite);
                for (slot, l) in x.iter_mut().zip(&leaves) {
                    *slot = leaf_value(&env, l)
                        .unwrap_or_else(|_| panic!("{suite}: no value for {}", leaf_text(l)));
                }
                kernel(&x, &mut out);
                for (i, &got) in out.iter().enumerate() {
                    let want = eval_bounded(&simplified[i], &env).unwrap();
                    assert_eq!(
                        got.to_bits(),
                        want.value.to_bits(),
                        "{suite}/{name}[{i}] at point {point}: emitted {got} vs interpreter {}",
                        want.value
                    );
                    let orig = eval_bounded(&derived[i], &env).unwrap();
                    if orig.value.is_infinite() {
                        assert_eq!(got.to_bits(), orig.value.to_bits(), "{suite}/{name}[{i}]");
                        continue;
                    }
                    if orig.value.is_nan() {
                        assert!(got.is_nan(), "{suite}/{name}[{i}]: NaN became {got}");
                        continue;
                    }
                    match agrees_with_derivation(got, want, orig) {
                        Agreement::Within { error, tolerance } => {
                            if error > 0.0 {
                                worst = worst.max(error / tolerance);
                            }
                            if orig.value != 0.0 {
                                let relative = tolerance / orig.value.abs();
                                worst_relative_tolerance = worst_relative_tolerance.max(relative);
                                // The outputs the old largest-intermediate scale could
                                // not hold (Onsager matrix ~1e-14 beside O(1)
                                // fractions, conserved fluxes ~1e-4 beside ∇μ ~1e15):
                                // held to 1e-10 of their own value.
                                if suite.starts_with("wetting")
                                    && matches!(name.as_str(), "onsager_matrix" | "conserved_flux")
                                {
                                    assert!(
                                        relative < 1e-10,
                                        "{suite}/{name}[{i}] at point {point}: tolerance \
                                         {tolerance:e} against the value {}",
                                        orig.value
                                    );
                                }
                            }
                        }
                        Agreement::Unbounded => {
                            unbounded += 1;
                            continue;
                        }
                        Agreement::Outside(why) => {
                            panic!("{suite}/{name}[{i}] at point {point}: {why}")
                        }
                    }
                    // The negative twin: the same kernel with this output moved by
                    // 1e-6 of its value (a wrong simplification far smaller than any
                    // algebraic slip) must be rejected wherever the output is not zero
                    // (and the move representable: not in the subnormal range).
                    let wrong = got * (1.0 + WRONG_RELATIVE);
                    if orig.value != 0.0 && wrong != got {
                        match agrees_with_derivation(wrong, want, orig) {
                            Agreement::Outside(_) => caught_wrong += 1,
                            Agreement::Within { .. } | Agreement::Unbounded => {
                                panic!(
                                    "{suite}/{name}[{i}] at point {point}: an output moved by \
                                     {WRONG_RELATIVE:e} of its value {} passed",
                                    orig.value
                                )
                            }
                        }
                    }
                    checked_outputs += 1;
                }
            }
            checked_kernels += 1;
        }
    }
    assert_eq!(checked_kernels, emitted::EMITTED.len());
    eprintln!(
        "{checked_outputs} outputs: worst error / rounding bound {worst:.3e}; worst tolerance \
         / |value| {worst_relative_tolerance:.3e}; {caught_wrong} outputs moved by \
         {WRONG_RELATIVE:e} rejected; {unbounded} unbounded"
    );
    assert!(caught_wrong > 0);
    // Every non-zero output of every suite is held to within 1e-8 of its own value
    // (measured worst 1.5e-10: at the sampled states no output is a cancellation
    // worse than a condition number of ~1e6), so the negative twin's 1e-6 is caught
    // everywhere with two orders to spare.
    assert!(
        worst_relative_tolerance < 1e-8,
        "a tolerance reached {worst_relative_tolerance:e} of its output"
    );
    assert_eq!(unbounded, 0, "outputs without a first-order rounding bound");
}

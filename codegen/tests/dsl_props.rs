//! The `model!` front end over random input (proptest, deterministic ChaCha seed, no
//! persistence):
//!
//! - random well-formed models (one to three phase or species fields, an optional
//!   dependent phase, bulk energies built from `+ − ×`, `powi`, `tanh sin cos`,
//!   `sqrt(1 + a²)`, `ln(1 + a²)`, `a/(1 + b²)`, convex gradient energies, Allen–Cahn,
//!   diffusion and Cahn–Hilliard laws) expand without panic, and the expansion
//!   parses as a Rust file;
//! - their derived `∂f/∂ψ` and `∂f/∂(∂_a ψ)` (dependent eliminated) match
//!   fourth-order central differences of the derived energy density `f`, and the
//!   simplified programs match the derived expressions within the sum of their
//!   running rounding bounds (the emitted kernels perform the simplified
//!   programs' operations bit for bit, `tests/tests/emitted_vs_interp.rs`);
//! - random mutations of a well-formed model's tokens (deletion, duplication,
//!   replacement by a keyword, punctuation or literal, swap with the next token, at
//!   any depth) give `Ok` or errors with a message, never a panic, and every error
//!   starts on one of the edited model's tokens (a replacement keeps the span of
//!   the token it replaces), never at the call site nor between tokens: with
//!   `proc_macro2`'s `span-locations` (a dev-dependency feature of this crate) spans
//!   parsed from text carry their line and column. That a compiler error then
//!   sits on the offending token, not only on some token, is pinned case by case by
//!   the trybuild cases of `compile-fail/tests/ui`.

use std::cell::Cell;
use std::str::FromStr;

use onsager_codegen::bundle::derive;
use onsager_codegen::dsl::expand::expand;
use onsager_codegen::dsl::lower::lower_str;
use onsager_codegen::interp::{eval, Env};
use onsager_codegen::model::FieldKind;
use onsager_codegen::pipeline::compile;
use onsager_codegen::rounding::eval_bounded;
use onsager_codegen::simplify::Limits;
use proc_macro2::{Delimiter, Group, Ident, Literal, Punct, Spacing, Span, TokenStream, TokenTree};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
}

const PARAMS: [&str; 3] = ["p0", "p1", "p2"];

/// A random bulk-energy expression over `leaves`, in the DSL's syntax: every
/// operation is defined on all of ℝ (arguments of `sqrt`, `ln` and divisors are
/// `1 + a²`), and literals and nesting are small, so values and derivatives stay
/// moderate at states in [−1, 1].
fn bulk_expr(leaves: Vec<String>) -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        4 => proptest::sample::select(leaves),
        1 => proptest::sample::select(PARAMS.to_vec()).prop_map(str::to_string),
        1 => proptest::sample::select(vec!["0.5", "1", "1.5", "2"]).prop_map(str::to_string),
    ];
    leaf.prop_recursive(4, 24, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} + {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
            (inner.clone(), 2i32..4).prop_map(|(a, n)| format!("({a}).powi({n})")),
            inner.clone().prop_map(|a| format!("tanh({a})")),
            inner.clone().prop_map(|a| format!("sin({a})")),
            inner.clone().prop_map(|a| format!("cos({a})")),
            inner
                .clone()
                .prop_map(|a| format!("sqrt(1 + ({a}).powi(2))")),
            inner.clone().prop_map(|a| format!("ln(1 + ({a}).powi(2))")),
            (inner.clone(), inner).prop_map(|(a, b)| format!("({a}) / (1 + ({b}).powi(2))")),
        ]
    })
}

/// A random well-formed model's source: its fields' kinds (true: phase), whether a
/// dependent phase `z = 1 − f0 − f1` is declared (when f0, f1 are phases), the bulk
/// energy, each field's gradient coefficient and law.
fn model_source() -> impl Strategy<Value = String> {
    (
        proptest::collection::vec(any::<bool>(), 1..=3),
        any::<bool>(),
    )
        .prop_flat_map(|(kinds, want_dependent)| {
            let n = kinds.len();
            let dependent = want_dependent && n >= 2 && kinds[0] && kinds[1];
            let mut leaves: Vec<String> = (0..n).map(|k| format!("f{k}")).collect();
            if dependent {
                leaves.push("z".to_string());
            }
            (
                Just(kinds),
                Just(dependent),
                bulk_expr(leaves),
                proptest::collection::vec(0usize..5, n + 1),
                proptest::collection::vec(0usize..3, n),
                proptest::collection::vec(0.5f64..2.0, 3),
            )
        })
        .prop_map(
            |(kinds, dependent, bulk, gradient_coeffs, laws, defaults)| {
                let mut s = String::from("/// A random model.\npub struct Random;\n");
                for (p, v) in PARAMS.iter().zip(&defaults) {
                    s += &format!("param {p} = {v};\n");
                }
                for (k, &phase) in kinds.iter().enumerate() {
                    s += &format!("{} f{k};\n", if phase { "phase" } else { "species" });
                }
                if dependent {
                    s += "dependent z = 1 - f0 - f1;\n";
                }
                s += &format!("energy bulk = {bulk};\n");
                // Convex in ∇ψ: positive coefficients on |∇ψ|² (one of them possibly
                // absent, coefficient index 4).
                let coefficient = ["0.5", "p0", "1.5 * p1", "p2 / 2"];
                let mut terms: Vec<String> = Vec::new();
                let mut grad_fields: Vec<String> =
                    (0..kinds.len()).map(|k| format!("f{k}")).collect();
                if dependent {
                    grad_fields.push("z".to_string());
                }
                for (f, &c) in grad_fields.iter().zip(&gradient_coeffs) {
                    if let Some(c) = coefficient.get(c) {
                        terms.push(format!("{c} / 2 * norm_sq(grad({f}))"));
                    }
                }
                if !terms.is_empty() {
                    s += &format!("energy gradient = {};\n", terms.join(" + "));
                }
                for (k, (&phase, &law)) in kinds.iter().zip(&laws).enumerate() {
                    let rhs = match (phase, law) {
                        (true, 0) => "allen_cahn(p0)".to_string(),
                        (true, _) => format!("allen_cahn(1 + f{k}.powi(2))"),
                        (false, 0) => "cahn_hilliard(p1)".to_string(),
                        (false, 1) => format!("diffusion(1 + f{k}.powi(2))"),
                        (false, _) => "cahn_hilliard(p2, 2)".to_string(),
                    };
                    s += &format!("evolve f{k} = {rhs};\n");
                }
                s
            },
        )
}

/// `d/dt g(t)` at 0 by the five-point stencil (truncation `h⁴ g⁽⁵⁾/30`).
fn derivative(g: impl Fn(f64) -> f64, h: f64) -> f64 {
    (-g(2.0 * h) + 8.0 * g(h) - 8.0 * g(-h) + g(-2.0 * h)) / (12.0 * h)
}

/// Allowed |difference − derivative| relative to `1 + |derivative| + |f|`: the
/// five-point stencil at h = 1e-4 rounds to ~ u |f| / h ≈ 2e-12 |f| and truncates to
/// ~ h⁴ f⁽⁵⁾ / 30, below that for these moderate trees; measured worst 1.2e-12 over
/// the 64 models × 8 states, so 1e-10 is within 100× of it (tried: ∂f/∂ψ scaled by
/// 1 + 1e-5 fails at the first model).
const DIFFERENCE_TOLERANCE: f64 = 1e-10;

/// Expansion, derivation against differences, simplification against derivation.
fn check_well_formed(src: &str, worst: &Cell<f64>) -> Result<(), TestCaseError> {
    let ts = TokenStream::from_str(src).expect("generated source lexes");
    let expanded = expand(ts).map_err(|e| TestCaseError::fail(format!("{src}\n{e}")))?;
    syn::parse2::<syn::File>(expanded)
        .map_err(|e| TestCaseError::fail(format!("{src}\nexpansion does not parse: {e}")))?;

    let lowered = lower_str(src, 2).map_err(|e| TestCaseError::fail(format!("{e}")))?;
    let spec = &lowered.spec;
    let bundle = derive(spec).map_err(|e| TestCaseError::fail(format!("{e:?}")))?;
    let energy = bundle.kernel("energy_density").unwrap().outputs[0].clone();
    let fields: Vec<String> = spec
        .fields
        .iter()
        .filter(|f| !matches!(f.kind, FieldKind::Dependent(_)))
        .map(|f| f.name.to_string())
        .collect();
    let kernels: Vec<(String, Vec<_>)> = bundle
        .kernels
        .iter()
        .map(|k| (k.name.to_string(), k.outputs.clone()))
        .collect();
    let limits = Limits {
        node_limit: 4_000,
        iter_limit: 6,
        ..Limits::default()
    };
    let compiled = compile(&kernels, &limits).map_err(|e| TestCaseError::fail(format!("{e}")))?;

    let mut rng = ChaCha8Rng::seed_from_u64(src.len() as u64);
    for _ in 0..8 {
        let mut env = Env::with_param_defaults(spec);
        let values: Vec<f64> = fields.iter().map(|_| rng.gen_range(-1.0..1.0)).collect();
        let grads: Vec<[f64; 2]> = fields
            .iter()
            .map(|_| [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)])
            .collect();
        for (k, f) in fields.iter().enumerate() {
            env.set_field(f, values[k]);
            env.set_field(&format!("mu_{f}"), rng.gen_range(-1.0..1.0));
            for (a, &g) in grads[k].iter().enumerate() {
                env.set_grad(f, a, g);
                env.set_grad(&format!("mu_{f}"), a, rng.gen_range(-1.0..1.0));
            }
        }
        for a in 0..2 {
            env.set_coord(a, rng.gen_range(0.1..1.0));
        }
        let f0 = eval(&energy, &env).unwrap();
        // Rounding of a difference is ~ u |f| / h per evaluation; the terms of f are
        // at most its magnitude times the few-term cancellation the random trees make,
        // bounded here by 1 + |f|.
        let h = 1e-4;
        let scale = |exact: f64| 1.0 + exact.abs() + f0.abs();
        let tolerance = |exact: f64| DIFFERENCE_TOLERANCE * scale(exact);
        for (k, (ff, name)) in bundle.flux_forms.iter().zip(&fields).enumerate() {
            prop_assert_eq!(&*ff.field, name.as_str());
            let local = eval(&ff.local, &env).unwrap();
            let fd = derivative(
                |t| {
                    let mut e = env.clone();
                    e.set_field(name, values[k] + t);
                    eval(&energy, &e).unwrap()
                },
                h,
            );
            worst.set(worst.get().max((fd - local).abs() / scale(local)));
            prop_assert!(
                (fd - local).abs() <= tolerance(local),
                "{src}\n∂f/∂{name} = {local}, differences {fd}"
            );
            for (a, flux) in ff.flux.iter().enumerate() {
                let exact = eval(flux, &env).unwrap();
                let fd = derivative(
                    |t| {
                        let mut e = env.clone();
                        e.set_grad(name, a, grads[k][a] + t);
                        eval(&energy, &e).unwrap()
                    },
                    h,
                );
                worst.set(worst.get().max((fd - exact).abs() / scale(exact)));
                prop_assert!(
                    (fd - exact).abs() <= tolerance(exact),
                    "{src}\n∂f/∂(∂_{a} {name}) = {exact}, differences {fd}"
                );
            }
        }
        for ((name, derived), (_, program)) in kernels.iter().zip(&compiled.programs) {
            for (i, d) in derived.iter().enumerate() {
                let simplified = eval_bounded(&program.output_expr(i), &env).unwrap();
                let derived = eval_bounded(d, &env).unwrap();
                let tolerance = simplified.bound + derived.bound;
                if !tolerance.is_finite() {
                    continue;
                }
                let error = (simplified.value - derived.value).abs();
                prop_assert!(
                    error <= tolerance,
                    "{src}\n{name}[{i}]: simplified {} vs derived {} (error {error:e}, \
                     rounding bounds {:e} + {:e})",
                    simplified.value,
                    derived.value,
                    simplified.bound,
                    derived.bound
                );
            }
        }
    }
    Ok(())
}

#[test]
fn random_well_formed_models_expand_and_their_derivatives_match_differences() {
    let worst = Cell::new(0.0);
    runner(64)
        .run(&model_source(), |src| check_well_formed(&src, &worst))
        .unwrap();
    eprintln!(
        "worst |difference − derivative| / (1 + |derivative| + |f|): {:.2e}",
        worst.get()
    );
}

/// One edit of a token stream, at the `target`-th token tree in depth-first order.
#[derive(Clone, Copy, Debug)]
enum Edit {
    Delete,
    Duplicate,
    Replace(usize),
    SwapWithNext,
}

/// Tokens a slip of the hand could put anywhere, at the span `s` of the token they
/// replace.
fn replacement(i: usize, s: Span) -> TokenTree {
    let mut tree = match i % 14 {
        0 => TokenTree::Punct(Punct::new(';', Spacing::Alone)),
        1 => TokenTree::Punct(Punct::new('=', Spacing::Alone)),
        2 => TokenTree::Punct(Punct::new(',', Spacing::Alone)),
        3 => TokenTree::Punct(Punct::new('*', Spacing::Alone)),
        4 => TokenTree::Punct(Punct::new('.', Spacing::Alone)),
        5 => TokenTree::Punct(Punct::new('^', Spacing::Alone)),
        6 => TokenTree::Ident(Ident::new("energy", s)),
        7 => TokenTree::Ident(Ident::new("param", s)),
        8 => TokenTree::Ident(Ident::new("evolve", s)),
        9 => TokenTree::Ident(Ident::new("grad", s)),
        10 => TokenTree::Ident(Ident::new("mu_f0", s)),
        11 => TokenTree::Literal(Literal::f64_unsuffixed(0.0)),
        12 => TokenTree::Literal(Literal::string("s")),
        _ => TokenTree::Group(Group::new(Delimiter::Parenthesis, TokenStream::new())),
    };
    tree.set_span(s);
    tree
}

/// `ts` with `edit` applied at the token tree numbered `target` (depth first, groups
/// numbered before their contents); `counter` numbers the trees seen so far.
fn edited(ts: TokenStream, target: usize, edit: Edit, counter: &mut usize) -> TokenStream {
    let trees: Vec<TokenTree> = ts.into_iter().collect();
    let mut out: Vec<TokenTree> = Vec::new();
    let mut i = 0;
    while i < trees.len() {
        let here = *counter;
        *counter += 1;
        let tree = match &trees[i] {
            TokenTree::Group(g) => {
                let mut inner =
                    Group::new(g.delimiter(), edited(g.stream(), target, edit, counter));
                inner.set_span(g.span());
                TokenTree::Group(inner)
            }
            other => other.clone(),
        };
        if here == target {
            match edit {
                Edit::Delete => {}
                Edit::Duplicate => {
                    out.push(tree.clone());
                    out.push(tree);
                }
                Edit::Replace(r) => out.push(replacement(r, tree.span())),
                Edit::SwapWithNext if i + 1 < trees.len() => {
                    out.push(trees[i + 1].clone());
                    out.push(tree);
                    i += 1;
                    *counter += 1;
                }
                Edit::SwapWithNext => out.push(tree),
            }
        } else {
            out.push(tree);
        }
        i += 1;
    }
    out.into_iter().collect()
}

/// Where every token of `ts` starts (a group's two delimiters both), as (line,
/// column).
fn token_starts(ts: TokenStream, starts: &mut Vec<(usize, usize)>) {
    let at = |s: Span| (s.start().line, s.start().column);
    for tree in ts {
        match tree {
            TokenTree::Group(g) => {
                starts.push(at(g.span_open()));
                starts.push(at(g.span_close()));
                token_starts(g.stream(), starts);
            }
            other => starts.push(at(other.span())),
        }
    }
}

fn count_trees(ts: TokenStream) -> usize {
    ts.into_iter()
        .map(|t| match t {
            TokenTree::Group(g) => 1 + count_trees(g.stream()),
            _ => 1,
        })
        .sum()
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        Just(Edit::Delete),
        Just(Edit::Duplicate),
        (0usize..14).prop_map(Edit::Replace),
        Just(Edit::SwapWithNext),
    ]
}

#[test]
fn random_edits_of_a_model_give_an_error_or_a_model_never_a_panic() {
    let strategy = (
        model_source(),
        proptest::collection::vec((any::<prop::sample::Index>(), edit()), 1..=3),
    );
    let errors = Cell::new(0usize);
    let accepted = Cell::new(0usize);
    runner(256)
        .run(&strategy, |(src, edits)| {
            // From the second line: the call site's span starts at line 1, column 0,
            // which then no token of the model shares.
            let mut ts =
                TokenStream::from_str(&format!("\n{src}")).expect("generated source lexes");
            for (at, e) in &edits {
                let n = count_trees(ts.clone());
                ts = edited(ts, at.index(n), *e, &mut 0);
            }
            let text = ts.to_string();
            let mut starts = Vec::new();
            token_starts(ts.clone(), &mut starts);
            match expand(ts) {
                Ok(expanded) => {
                    // An edit can leave a valid model (a duplicated `;` is not one,
                    // but swapping the two sides of a `+` is): then it must expand to
                    // a parseable file like any other.
                    syn::parse2::<syn::File>(expanded).map_err(|e| {
                        TestCaseError::fail(format!("{text}\nexpansion does not parse: {e}"))
                    })?;
                    accepted.set(accepted.get() + 1);
                }
                Err(e) => {
                    for one in e {
                        prop_assert!(!one.to_string().trim().is_empty(), "{text}: empty error");
                        let start = one.span().start();
                        prop_assert!(
                            starts.contains(&(start.line, start.column)),
                            "{text}\nerror `{one}` at {}:{}, on none of the model's tokens",
                            start.line,
                            start.column
                        );
                    }
                    errors.set(errors.get() + 1);
                }
            }
            Ok(())
        })
        .unwrap();
    let (errors, accepted) = (errors.get(), accepted.get());
    eprintln!("edited models: {errors} refused, {accepted} still well formed");
    assert!(errors > 0);
}

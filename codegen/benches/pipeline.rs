//! Derive + simplify + CSE + emit of the reference model's whole bundle: prints the
//! operation counts per kernel (weighted by the cost model) before and after each
//! pass against the hand-written kernels of `hand_wetting.rs`, and the wall time of
//! each pass in one run; then criterion times the whole pipeline.
//!
//! `cargo bench -p onsager-codegen --bench pipeline`

mod hand_wetting;

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use onsager_codegen::bundle::derive;
use onsager_codegen::constraint::eliminate_dependents;
use onsager_codegen::cost::dag_cost;
use onsager_codegen::dsl::lower::lower_file;
use onsager_codegen::emit::emit_program;
use onsager_codegen::expr::Expr;
use onsager_codegen::model::ModelSpec;
use onsager_codegen::pipeline::{compile_bundle_assuming, Compiled};
use onsager_codegen::simplify::{Assumptions, Limits};
use proc_macro2::TokenStream;
use quote::quote;

/// The reference model as declared in the models crate, in `dim` dimensions.
fn dissolutive_wetting(dim: usize) -> ModelSpec {
    let file = include_str!("../../models/src/dissolutive_wetting.rs");
    lower_file(file, dim)
        .expect("the reference model lowers")
        .spec
}

fn emit_all(c: &Compiled) -> Vec<TokenStream> {
    c.programs
        .iter()
        .map(|(_, p)| {
            let leaves = p.leaves();
            let leaf = |l: &onsager_codegen::cse::Leaf| {
                let k = leaves.iter().position(|m| m == l).unwrap();
                quote!(x[#k])
            };
            emit_program(p, &leaf, &|i, v| quote!(out[#i] = #v;))
        })
        .collect()
}

/// The mole fractions are positive inside the open simplex, where the
/// ideal-solution energy is finite: what a hand-written kernel assumes when it
/// writes d(x ln x)/dx = ln x + 1. For this model these are exactly the facts the
/// `model!` macro passes (the `ln` arguments its `check_domain` requires > 0), so
/// these rows are what the macro emits.
fn fractions_positive(dim: usize) -> Assumptions {
    let spec = dissolutive_wetting(dim);
    Assumptions {
        positive: ["x_A", "x_B", "x_C"]
            .iter()
            .map(|x| eliminate_dependents(&Expr::field(x), &spec).unwrap())
            .collect(),
    }
}

fn report(dim: usize, assumptions: &Assumptions, what: &str) {
    let limits = Limits::from_env().expect("limits");
    let t = Instant::now();
    let bundle = derive(&dissolutive_wetting(dim)).unwrap();
    let t_derive = t.elapsed();
    let t = Instant::now();
    let compiled = compile_bundle_assuming(&bundle, &limits, assumptions).unwrap();
    let t_compile = t.elapsed();
    let t = Instant::now();
    let tokens = emit_all(&compiled);
    let t_emit = t.elapsed();
    let hand = hand_wetting::kernels(dim);

    println!("\ndissolutive wetting, {dim}D, {what}: weighted operation counts (cost model)");
    println!(
        "{:<32} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7}",
        "kernel", "derived", "der+CSE", "emitted", "hand", "ratio", "stmts"
    );
    let (mut sum_emitted, mut sum_hand, mut sum_derived_cse) = (0.0, 0.0, 0.0);
    for (s, (_, h)) in compiled.stats.iter().zip(&hand) {
        let hc = dag_cost(h);
        sum_emitted += s.ops_emitted;
        sum_hand += hc;
        sum_derived_cse += s.ops_derived_cse;
        let ratio = if hc > 0.0 {
            format!("{:.2}", s.ops_emitted / hc)
        } else {
            "-".into()
        };
        println!(
            "{:<32} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7}",
            s.name, s.ops_derived, s.ops_derived_cse, s.ops_emitted, hc, ratio, s.count_emitted
        );
    }
    println!(
        "{:<32} {:>9} {:>9} {:>9} {:>9} {:>7.2}",
        "total",
        "",
        sum_derived_cse,
        sum_emitted,
        sum_hand,
        sum_emitted / sum_hand
    );
    println!("e-graph: {:?}", compiled.simplify_report);
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "time (ms): derive {:.1}, simplify {:.1}, cse {:.2}, emit {:.2}, total {:.1}",
        ms(t_derive),
        ms(compiled.timings[0].1),
        ms(compiled.timings[1].1),
        ms(t_emit),
        ms(t_derive + t_compile + t_emit)
    );
    let chars: usize = tokens.iter().map(|t| t.to_string().len()).sum();
    println!("emitted token text: {chars} chars");
}

fn bench(c: &mut Criterion) {
    let none = Assumptions::default();
    report(2, &none, "no assumptions");
    report(3, &none, "no assumptions");
    report(
        2,
        &fractions_positive(2),
        "mole fractions > 0, as the macro",
    );
    report(
        3,
        &fractions_positive(3),
        "mole fractions > 0, as the macro",
    );
    let limits = Limits::from_env().expect("limits");
    let mut group = c.benchmark_group("pipeline");
    group.sample_size(10);
    group.bench_function("derive+simplify+cse+emit wetting 2D", |b| {
        b.iter(|| {
            let bundle = derive(&dissolutive_wetting(2)).unwrap();
            let compiled = compile_bundle_assuming(&bundle, &limits, &none).unwrap();
            emit_all(&compiled)
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

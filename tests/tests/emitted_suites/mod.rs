//! The kernel suites whose emitted code `build.rs` compiles into the tests and
//! `emitted_vs_interp.rs` checks against the interpreter. Shared by both (the build
//! script includes this file by path), so both see the same expressions.

use onsager_codegen::bundle::derive;
use onsager_codegen::dsl::lower::lower_file;
use onsager_codegen::expr::{Cmp, Expr};
use onsager_codegen::model::ModelSpec;

/// The reference dissolutive-wetting model as the models crate declares it
/// (`models/src/dissolutive_wetting.rs`), in `dim` dimensions.
pub fn dissolutive_wetting(dim: usize) -> ModelSpec {
    let file = include_str!("../../../models/src/dissolutive_wetting.rs");
    lower_file(file, dim)
        .expect("the reference model lowers")
        .spec
}

/// Allen–Cahn with a double well as the models crate declares it.
fn allen_cahn(dim: usize) -> ModelSpec {
    let file = include_str!("../../../models/src/allen_cahn.rs");
    lower_file(file, dim)
        .expect("the Allen–Cahn model lowers")
        .spec
}

/// A suite: a name and its kernels, each a name and its outputs.
pub type Suite = (&'static str, Vec<(String, Vec<Expr>)>);

/// Hand-written expressions covering every operation of the IR.
fn every_operation() -> Vec<(String, Vec<Expr>)> {
    let a = Expr::field("a");
    let b = Expr::field("b");
    let g = Expr::grad("a", 1);
    let k = Expr::param("k");
    let r = Expr::coord(0);
    let ops = vec![
        a.clone() + b.clone() * k.clone() - g.clone() / r.clone(),
        -(a.clone() * a.clone()) + a.clone().powi(3) - b.clone().powi(-2),
        a.clone().abs().sqrt() + b.clone().abs().ln() + (a.clone() * 0.1).exp(),
        a.clone().tanh() * b.clone().sin() + g.clone().cos(),
        a.clone().abs().pow(b.clone()) + a.clone().atan2(b.clone()),
        a.clone().min(b.clone()) - a.clone().max(g.clone()),
        Expr::select(
            Cmp::Lt,
            a.clone(),
            b.clone(),
            a.clone() / 3.0,
            b.clone() * 7.0,
        ),
        Expr::select(
            Cmp::Le,
            a.clone(),
            Expr::num(0.8),
            k.clone(),
            r.clone() - 1.0,
        ),
        Expr::select(Cmp::Gt, g.clone(), a.clone(), g.clone().powi(2), -g.clone()),
        Expr::select(
            Cmp::Ge,
            b.clone(),
            r.clone(),
            Expr::num(-0.0),
            b.clone().exp(),
        ),
        (a.clone() - b.clone()) / (a.clone() - b.clone()),
        a.clone().exp() / a.clone().exp() + (k.clone() * 2.0 + k.clone() * 3.0) / 4.0,
        Expr::num(2.5),
        b,
    ];
    vec![("ops".to_string(), ops)]
}

/// Literals that must read back bit for bit from the emitted text: signed zero,
/// non-terminating binary fractions, the extremes, a subnormal and non-finite values.
fn literals() -> Vec<(String, Vec<Expr>)> {
    let values = [
        -0.0,
        0.1,
        1.0 / 3.0,
        -2.0 / 3.0,
        1e-300,
        5e-324,
        f64::MIN_POSITIVE,
        -f64::MAX,
        123_456_789.123_456_79,
        2.5e15,
        std::f64::consts::PI,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ];
    vec![(
        "values".to_string(),
        values.iter().map(|v| Expr::num(*v)).collect(),
    )]
}

/// The kernels of a derived model's bundle.
fn bundle_kernels(spec: &ModelSpec) -> Vec<(String, Vec<Expr>)> {
    let bundle = derive(spec).expect("the example model derives");
    bundle
        .kernels
        .iter()
        .map(|k| (k.name.to_string(), k.outputs.clone()))
        .collect()
}

/// Every suite, in a fixed order.
pub fn suites() -> Vec<Suite> {
    vec![
        ("hand", every_operation()),
        ("literals", literals()),
        ("allen_cahn_2d", bundle_kernels(&allen_cahn(2))),
        ("wetting_2d", bundle_kernels(&dissolutive_wetting(2))),
        ("wetting_3d", bundle_kernels(&dissolutive_wetting(3))),
    ]
}

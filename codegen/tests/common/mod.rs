//! Shared helpers of the symbolic tests: the built-in models as declared in the
//! models crate, seeded random states and finite differences through the reference
//! interpreter.
#![allow(dead_code)]

use onsager_codegen::dsl::lower::lower_file;
use onsager_codegen::expr::{Expr, Var};
use onsager_codegen::interp::{eval, Env};
use onsager_codegen::model::ModelSpec;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The model declared by a models-crate source file, lowered in `dim` dimensions.
fn declared(file: &str, dim: usize) -> ModelSpec {
    lower_file(file, dim).expect("a built-in model lowers").spec
}

/// The reference dissolutive-wetting model (`models/src/dissolutive_wetting.rs`).
pub fn dissolutive_wetting(dim: usize) -> ModelSpec {
    declared(
        include_str!("../../../models/src/dissolutive_wetting.rs"),
        dim,
    )
}

/// Allen–Cahn with a double well (`models/src/allen_cahn.rs`).
pub fn allen_cahn(dim: usize) -> ModelSpec {
    declared(include_str!("../../../models/src/allen_cahn.rs"), dim)
}

/// Cahn–Hilliard with a double well (`models/src/cahn_hilliard.rs`).
pub fn cahn_hilliard(dim: usize) -> ModelSpec {
    declared(include_str!("../../../models/src/cahn_hilliard.rs"), dim)
}

/// A deterministic generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A uniform sample in [lo, hi).
pub fn uniform(r: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    r.gen_range(lo..hi)
}

/// The value of `v` in `env`.
pub fn get_var(env: &Env, v: &Var) -> f64 {
    match v {
        Var::Field(n) => env.field(n),
        Var::Grad(n, a) => env.grad(n, *a),
        Var::Coord(a) => env.coord(*a),
        Var::Param(n) => env.param(n),
    }
    .expect("variable bound")
}

/// Bind `v` to `value` in `env`.
pub fn set_var(env: &mut Env, v: &Var, value: f64) {
    match v {
        Var::Field(n) => env.set_field(n, value),
        Var::Grad(n, a) => env.set_grad(n, *a, value),
        Var::Coord(a) => env.set_coord(*a, value),
        Var::Param(n) => env.set_param(n, value),
    };
}

/// The central difference (f(x+h) − f(x−h)) / 2h along `v`.
pub fn central(e: &Expr, env: &Env, v: &Var, h: f64) -> f64 {
    let x = get_var(env, v);
    let mut p = env.clone();
    set_var(&mut p, v, x + h);
    let fp = eval(e, &p).expect("bound");
    set_var(&mut p, v, x - h);
    let fm = eval(e, &p).expect("bound");
    (fp - fm) / (2.0 * h)
}

/// Richardson-extrapolated central difference, error O(h⁴) from truncation plus
/// about 1.5·ε|f|/h from rounding.
pub fn richardson(e: &Expr, env: &Env, v: &Var, h: f64) -> f64 {
    let d1 = central(e, env, v, h);
    let d2 = central(e, env, v, h / 2.0);
    (4.0 * d2 - d1) / 3.0
}

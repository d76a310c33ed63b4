//! The hand-written reference kernels (the yardstick of the operation-count
//! benchmark, `benches/hand_wetting.rs`) are the derived kernels: equal at 1000
//! seeded random states within a rounding bound relative to the largest
//! intermediate value, so comparing their costs compares equal functions.

mod common;

#[path = "../benches/hand_wetting.rs"]
mod hand_wetting;

use common::dissolutive_wetting;
use onsager_codegen::bundle::derive;
use onsager_codegen::cse::{leaf_value, straight_line};
use onsager_codegen::interp::{eval, Env};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_state(rng: &mut ChaCha8Rng, dim: usize) -> Env {
    let mut env = Env::with_param_defaults(&dissolutive_wetting(dim));
    // A non-zero three-phase term, so its derivatives are exercised.
    env.set_param("W_LSV", 2.0e5);
    let simplex = |rng: &mut ChaCha8Rng| loop {
        let (a, b) = (rng.gen_range(0.005..0.99), rng.gen_range(0.005..0.99));
        if a + b < 0.995 {
            break (a, b);
        }
    };
    let (pl, ps) = simplex(rng);
    let (xa, xb) = simplex(rng);
    env.set_field("phi_L", pl)
        .set_field("phi_S", ps)
        .set_field("x_A", xa)
        .set_field("x_B", xb);
    for f in ["phi_L", "phi_S", "x_A", "x_B"] {
        let mu = format!("mu_{f}");
        env.set_field(&mu, rng.gen_range(-1e9..1e9));
        for a in 0..dim {
            env.set_grad(f, a, rng.gen_range(-1e7..1e7));
            env.set_grad(&mu, a, rng.gen_range(-1e15..1e15));
            env.set_coord(a, rng.gen_range(1e-6..1e-3));
        }
    }
    env
}

#[test]
fn hand_written_kernels_equal_the_derived_ones() {
    for dim in [2, 3] {
        let derived = derive(&dissolutive_wetting(dim)).unwrap();
        let hand = hand_wetting::kernels(dim);
        assert_eq!(derived.kernels.len(), hand.len());
        let mut rng = ChaCha8Rng::seed_from_u64(7 + dim as u64);
        for _ in 0..1000 {
            let env = random_state(&mut rng, dim);
            for (k, (name, outs)) in derived.kernels.iter().zip(&hand) {
                assert_eq!(k.name, name);
                assert_eq!(k.outputs.len(), outs.len(), "{name}");
                let scale = straight_line(&k.outputs)
                    .stmt_values(&|l| leaf_value(&env, l).unwrap())
                    .into_iter()
                    .fold(1e-300_f64, |m, v| m.max(v.abs()));
                for (i, (d, h)) in k.outputs.iter().zip(outs).enumerate() {
                    let (d, h) = (eval(d, &env).unwrap(), eval(h, &env).unwrap());
                    assert!(
                        (d - h).abs() <= 1e-12 * scale,
                        "{name}[{i}] in {dim}D: derived {d} vs hand {h} (scale {scale})"
                    );
                }
            }
        }
    }
}

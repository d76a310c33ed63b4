//! A physical check of the generated conserved dynamics against the diffusion
//! coefficients derived by hand: inside a bulk phase the ideal-solution models
//! reduce to Fick's law with the declared diffusivities.
//!
//! With `μ_j = ∂f/∂x_j` and rate flux `s J_i = −s Σ_j L_ij ∇μ_j`, the
//! diffusion matrix is `D_ik = s Σ_j L_ij H_jk`, `H_jk = ∂μ_j/∂x_k`. For the
//! reference model in a pure phase (phi_i = 1) with equal species mobilities
//! `M` (spec §4): `D = M R T · I`, no cross terms. For WBM in the liquid
//! (φ = 0) and in the solid (φ = 1): `D = D_L`, `D = D_S`. `H` comes from
//! central differences of the generated `local_potential` (step 1e-6, so the
//! truncation is ~1e-12 relative and the tolerance 1e-6 is ample); `L` from the
//! generated `onsager_matrix`.

use onsager_runtime::model::{Model, ModelDescription, Point};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `∂μ_j/∂ψ_k` at `value` by central differences of `local_potential`.
fn hessian(m: &dyn Model<2>, value: &[f64], h: f64) -> Vec<Vec<f64>> {
    let n = value.len();
    let zero = vec![[0.0; 2]; n];
    let mu_at = |v: &[f64]| {
        let no_potential = vec![0.0; n];
        let p = Point::new(v, &zero, &no_potential, &zero);
        let mut mu = vec![0.0; n];
        m.local_potential(&p, &mut mu);
        mu
    };
    let mut hess = vec![vec![0.0; n]; n];
    for k in 0..n {
        let (mut up, mut down) = (value.to_vec(), value.to_vec());
        up[k] += h;
        down[k] -= h;
        let (a, b) = (mu_at(&up), mu_at(&down));
        for j in 0..n {
            hess[j][k] = (a[j] - b[j]) / (2.0 * h);
        }
    }
    hess
}

fn onsager(m: &dyn Model<2>, value: &[f64]) -> Vec<f64> {
    let n = value.len();
    let zero = vec![[0.0; 2]; n];
    let no_potential = vec![0.0; n];
    let p = Point::new(value, &zero, &no_potential, &zero);
    let mut l = vec![0.0; n * n];
    m.onsager_matrix(&p, &mut l);
    l
}

#[test]
fn reference_model_diffuses_as_m_r_t_in_every_pure_phase() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut model = onsager_models::DissolutiveWetting::default();
    // Equal mobilities per phase (Table 1 keeps them so); distinct across phases.
    let per_phase = [("L", 3.0e-13), ("S", 2.0e-16), ("V", 7.0e-13)];
    for (phase, m) in per_phase {
        for j in ["A", "B", "C"] {
            model.set_param(&format!("M_{j}_{phase}"), m).unwrap();
        }
    }
    let rt = 8.31 * 450.0;
    let v_m = 1.0e-5;
    for (phases, (_, m)) in [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]].iter().zip(per_phase) {
        for _ in 0..50 {
            let (xa, xb) = (rng.gen_range(0.02..0.6), rng.gen_range(0.02..0.38));
            let value = [phases[0], phases[1], xa, xb];
            let h = hessian(&model, &value, 1e-6);
            let l = onsager(&model, &value);
            for i in 0..2 {
                for k in 0..2 {
                    let d: f64 = (0..2)
                        .map(|j| v_m * l[(i + 2) * 4 + j + 2] * h[j + 2][k + 2])
                        .sum();
                    let want = if i == k { m * rt } else { 0.0 };
                    assert!(
                        (d - want).abs() <= 1e-6 * m * rt,
                        "phases {phases:?}, x = ({xa}, {xb}): D[{i}][{k}] = {d:e}, want {want:e}"
                    );
                }
            }
        }
    }
}

#[test]
fn wbm_diffuses_with_the_declared_diffusivities_in_each_bulk_phase() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let model = onsager_models::Wbm::default();
    for (phi, d_want) in [(0.0, 1.0e-9), (1.0, 1.0e-13)] {
        for _ in 0..50 {
            let c = rng.gen_range(0.01..0.99);
            let value = [phi, c];
            let h = hessian(&model, &value, 1e-6);
            let l = onsager(&model, &value);
            let d = l[3] * h[1][1];
            assert!(
                (d - d_want).abs() <= 1e-6 * d_want,
                "phi = {phi}, c = {c}: D = {d:e}, want {d_want:e}"
            );
        }
    }
}

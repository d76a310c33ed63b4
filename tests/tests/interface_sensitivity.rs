//! dσ/dp by the envelope theorem (`runtime::interface::sensitivity`, the energy's
//! parameter derivatives from `codegen::sensitivity` through the interpreter,
//! `onsager::sensitivity`) against central finite differences of σ itself, for
//! every parameter of the reference model's energy: the common-tangent
//! equilibrium re-solved and the three pairs' profiles relaxed again at `p ± h`
//! on the same mesh (`ProfileOptions::length` fixed at the unperturbed path's ℓ,
//! so that the difference sees the parameter and not the mesh moving with it).
//! Also dμ/dp of the linearised common tangent against differences of the
//! re-solved equilibrium.

#![allow(clippy::needless_range_loop)]

use onsager::sensitivity::{energy_parameter_names, InterpretedSensitivity};
use onsager_models::DissolutiveWetting;
use onsager_runtime::interface::{
    equilibrium_sensitivity, sigma_sensitivity, sigma_study, solve_equilibrium, EnergySensitivity,
    EquilibriumOptions, ProfileOptions,
};
use onsager_runtime::model::Model;
use onsager_runtime::ModelDescription;

const PAIRS: [(&str, &str); 3] = [("L", "S"), ("L", "V"), ("S", "V")];

/// The FD step of a parameter: 1e-4 of its value; W_LSV (0 in Table 1) by
/// 1e-3 of the pair barriers' scale.
fn step(name: &str, value: f64) -> f64 {
    if value == 0.0 {
        assert_eq!(name, "W_LSV");
        1.0e2
    } else {
        1e-4 * value.abs()
    }
}

fn sigmas(model: &dyn Model<1>, opts: &[ProfileOptions; 3]) -> [f64; 3] {
    let eq = solve_equilibrium(model, &EquilibriumOptions::default()).unwrap();
    let mut out = [0.0; 3];
    for (k, (a, b)) in PAIRS.iter().enumerate() {
        out[k] = sigma_study(model, &eq, a, b, &opts[k]).unwrap().0.sigma;
    }
    out
}

#[test]
fn sigma_sensitivities_match_central_differences_for_every_energy_parameter() {
    let source = DissolutiveWetting::SOURCE;
    let names = energy_parameter_names(source).unwrap();
    assert_eq!(names.len(), 19, "{names:?}");
    let mut model = DissolutiveWetting::default();
    let mut sens = InterpretedSensitivity::new(source, &names).unwrap();
    sens.bind(&model).unwrap();
    let eq = solve_equilibrium(&model, &EquilibriumOptions::default()).unwrap();
    let eq_sens = equilibrium_sensitivity(&model, &eq, &sens).unwrap();
    // The mesh of each pair fixed at its unperturbed straight-path length.
    let mut opts: [ProfileOptions; 3] = Default::default();
    let mut envelope = Vec::new();
    for (k, (a, b)) in PAIRS.iter().enumerate() {
        let free = sigma_study(&model, &eq, a, b, &ProfileOptions::default())
            .unwrap()
            .0;
        opts[k] = ProfileOptions {
            length: Some(free.length),
            ..ProfileOptions::default()
        };
        let s = sigma_sensitivity(&model, &eq, &eq_sens, a, b, &opts[k], &sens).unwrap();
        // The fixed mesh is the free one: the same σ.
        assert_eq!(s.study.sigma, free.sigma);
        envelope.push(s.derivative);
    }
    let mut worst: f64 = 0.0;
    for (i, name) in names.iter().enumerate() {
        let p0 = model.param(name).unwrap();
        let h = step(name, p0);
        model.set_param(name, p0 + h).unwrap();
        let plus = sigmas(&model, &opts);
        let eq_plus = solve_equilibrium(&model, &EquilibriumOptions::default()).unwrap();
        model.set_param(name, p0 - h).unwrap();
        let minus = sigmas(&model, &opts);
        let eq_minus = solve_equilibrium(&model, &EquilibriumOptions::default()).unwrap();
        model.set_param(name, p0).unwrap();
        for j in 0..eq.mu.len() {
            let fd = (eq_plus.mu[j] - eq_minus.mu[j]) / (2.0 * h);
            let lin = eq_sens.potentials[i][j];
            let scale = eq.energy_scale / p0.abs().max(h);
            assert!(
                (fd - lin).abs() <= 1e-6 * fd.abs().max(1e-6 * scale),
                "dμ_{j}/d{name}: linearised {lin:e}, central difference {fd:e}"
            );
        }
        for (k, (a, b)) in PAIRS.iter().enumerate() {
            let fd = (plus[k] - minus[k]) / (2.0 * h);
            let env = envelope[k][i];
            let rel = (env - fd).abs() / fd.abs();
            println!("dσ_{a}{b}/d{name}: envelope {env:.9e}, central difference {fd:.9e}, relative {rel:.2e}");
            worst = worst.max(rel);
            assert!(
                rel <= 1e-5,
                "dσ_{a}{b}/d{name}: envelope {env:e}, central difference {fd:e} (relative {rel:.2e})"
            );
        }
    }
    println!("worst relative difference {worst:.2e}");
}

#[test]
fn barriers_and_gradient_coefficients_leave_the_equilibrium_where_it_is() {
    // W φ_i²φ_j² and eps² |∇φ|² vanish at the vertices: dμ/dp = 0 and dω/dp = 0
    // exactly, whereas the °G move both.
    let source = DissolutiveWetting::SOURCE;
    let names: Vec<String> = ["W_LS", "W_LSV", "eps_S2", "G_A_L", "T"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let model = DissolutiveWetting::default();
    let mut sens = InterpretedSensitivity::new(source, &names).unwrap();
    sens.bind(&model).unwrap();
    let eq = solve_equilibrium(&model, &EquilibriumOptions::default()).unwrap();
    let es = equilibrium_sensitivity(&model, &eq, &sens).unwrap();
    for k in 0..3 {
        assert!(es.potentials[k].iter().all(|v| *v == 0.0), "{}", names[k]);
        assert_eq!(es.grand_potential[k], 0.0, "{}", names[k]);
    }
    for k in 3..5 {
        assert!(
            es.potentials[k].iter().any(|v| v.abs() > 0.0),
            "{}",
            names[k]
        );
    }
}

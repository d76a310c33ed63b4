//! Every built-in model passes its generated verification harness (emitted
//! kernels against the reference twin of the unsimplified derivation, ∂f/∂ψ and
//! ∂f/∂∇ψ against finite differences, the Taylor test of δF/δψ with slopes 2 ± 0.1,
//! the Onsager fluxes against −s L ∇μ, one dissipating step), and the harness
//! fails, naming the kernel, when one emitted kernel output is perturbed through
//! its fault-injection hook.

use onsager_models::verify::verifier;
use onsager_runtime::harness::Fault;

const STATES: usize = 200;
const SEED: u64 = 7;

#[test]
fn every_builtin_model_passes_its_harness() {
    for e in onsager_models::builtin() {
        let report = verifier(e.name).expect("a harness")(STATES, SEED, None);
        println!("{report}");
        report.assert_ok();
        assert_eq!(report.states, STATES);
        let last = report.taylor.slopes.last().expect("a Taylor slope");
        assert!((last - 2.0).abs() <= 0.1, "{}: slope {last}", e.name);
    }
}

#[test]
fn the_reference_model_verifies_in_one_line() {
    onsager_models::DissolutiveWetting::default()
        .verify(50, 11)
        .assert_ok();
}

/// The comparison of a report whose name starts with `prefix`.
fn comparison<'a>(
    r: &'a onsager_runtime::harness::VerifyReport,
    prefix: &str,
) -> &'a onsager_runtime::harness::Comparison {
    r.comparisons
        .iter()
        .find(|c| c.name.starts_with(prefix))
        .unwrap_or_else(|| panic!("no comparison `{prefix}`"))
}

#[test]
fn a_perturbed_kernel_fails_the_harness_with_a_report_naming_it() {
    // (model, kernel, output): a potential, a gradient flux, a conserved flux (x_A along
    // x: field 2, axis 0), a mobility, an energy.
    let cases = [
        ("dissolutive-wetting", "local_potential", 2),
        ("allen-cahn", "gradient_flux", 1),
        ("dissolutive-wetting", "conserved_flux", 4),
        ("wbm", "allen_cahn_mobility", 0),
        ("cahn-hilliard", "energy_density", 0),
    ];
    for (model, kernel, output) in cases {
        let fault = Fault {
            kernel,
            output,
            relative: 1e-6,
        };
        let r = verifier(model).expect("a harness")(STATES, SEED, Some(fault));
        let text = r.to_string();
        assert!(
            !r.passed(),
            "{model}: {kernel}[{output}] perturbed passes:\n{text}"
        );
        let own = comparison(&r, kernel);
        assert!(
            !own.pass,
            "{model}: the twin comparison of {kernel} passes:\n{text}"
        );
        assert!(own.worst_ratio > 1.0 && own.worst_relative >= 0.9e-6);
        assert!(
            text.contains("FAIL") && text.contains("fault injected"),
            "{text}"
        );
        // Without the fault the same model and seed pass.
        assert!(verifier(model).expect("a harness")(STATES, SEED, None).passed());
    }
}

#[test]
fn a_perturbed_potential_breaks_the_taylor_test_and_the_difference_check() {
    // A 1e-3 relative error in ∂f/∂ψ: the remainder of the Taylor test keeps a
    // first-order part (slope → 1) and the finite differences disagree.
    let fault = Fault {
        kernel: "local_potential",
        output: 0,
        relative: 1e-3,
    };
    let r = verifier("cahn-hilliard").expect("a harness")(STATES, SEED, Some(fault));
    assert!(!r.taylor.pass, "{r}");
    assert!(!comparison(&r, "∂f/∂ψ").pass, "{r}");
}

//! The `onsager` binary end to end: `eval --json` of the reference model against
//! the hand-written kernels of `onsager_tests::hand`, the listing and derivation
//! commands, and a non-zero exit with a message (and no output) for every class
//! of bad input.

use std::process::{Command, Output};

use onsager_runtime::ModelDescription;
use onsager_tests::hand::dissolutive_wetting::{self as dw, Params, State};

fn onsager(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(args)
        .output()
        .expect("running the onsager binary")
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("utf-8 output")
}

fn eval_json(state: &str, params: &[&str]) -> serde_json::Value {
    let mut args = vec!["eval", "dissolutive-wetting", "--state", state, "--json"];
    for p in params {
        args.extend(["--param", p]);
    }
    let o = onsager(&args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&stdout(&o)).expect("one JSON object")
}

/// `|a − b| ≤ 1e-12 max(|a|, |b|) + 64 ε S` with S the size of the terms.
fn assert_close(what: &str, got: f64, want: f64, scale: f64) {
    let bound = 1e-12 * got.abs().max(want.abs()) + 64.0 * f64::EPSILON * scale;
    assert!(
        (got - want).abs() <= bound,
        "{what}: binary {got:e}, hand {want:e}"
    );
}

/// A state `(phi_L, phi_S, x_A, x_B)` and parameter overrides.
type EvalCase = ([f64; 4], &'static [(&'static str, f64)]);

#[test]
fn eval_json_matches_the_hand_written_reference_kernels() {
    // (state, parameter overrides): inside the simplex, in the solid's viscous
    // branch, near a corner, and with W_LSV and T set.
    let cases: [EvalCase; 5] = [
        ([0.3, 0.2, 0.5, 0.2], &[]),
        ([0.05, 0.9, 0.1, 0.3], &[]),
        ([0.9, 0.05, 0.98, 0.01], &[]),
        ([0.4, 0.85, 0.2, 0.7], &[("W_LSV", 3.0e5), ("T", 600.0)]),
        (
            [1.0, 0.0, 1e-6, 0.5],
            &[("M_B_S", 7.0e-15), ("eta_S", 12.5)],
        ),
    ];
    for (v, overrides) in cases {
        let state = format!("phi_L={},phi_S={},x_A={},x_B={}", v[0], v[1], v[2], v[3]);
        let params: Vec<String> = overrides.iter().map(|(n, x)| format!("{n}={x}")).collect();
        let params: Vec<&str> = params.iter().map(String::as_str).collect();
        let json = eval_json(&state, &params);

        let mut p = Params::default();
        for (n, x) in overrides {
            p.set(n, *x).unwrap();
        }
        let s = State::from_values(&v);
        let num = |path: &[&str]| -> f64 {
            let mut j = &json;
            for k in path {
                j = &j[*k];
            }
            j.as_f64()
                .unwrap_or_else(|| panic!("{path:?} is not a number: {j}"))
        };
        let energy_scale = (100.0 * 1e4 + p.R * p.T * 40.0 + 1e6) / p.V_m;
        assert_close(
            "bulk",
            num(&["bulk"]),
            dw::bulk_energy(&p, &s),
            energy_scale,
        );
        let d = dw::bulk_derivatives(&p, &s);
        for (k, name) in ["phi_L", "phi_S", "x_A", "x_B"].iter().enumerate() {
            assert_close(name, num(&["d_bulk", name]), d[k], energy_scale);
        }
        let l = dw::onsager_matrix(&p, &s);
        for (i, a) in ["x_A", "x_B"].iter().enumerate() {
            for (j, b) in ["x_A", "x_B"].iter().enumerate() {
                assert_close("L", num(&["onsager", a, b]), l[i][j], 1e-12);
            }
        }
        assert_eq!(
            json["onsager"].as_object().unwrap().len(),
            2,
            "species only"
        );
        assert_close("density", num(&["density"]), dw::density(&p, &s), 3e4);
        assert_close("viscosity", num(&["viscosity"]), dw::viscosity(&p, &s), 1e3);
        assert_close("phi_V", num(&["state", "phi_V"]), s.phi_v(), 1.0);
        assert_close("x_C", num(&["state", "x_C"]), s.x_c(), 1.0);
    }
}

#[test]
fn eval_is_deterministic_and_has_a_table_form() {
    let args = [
        "eval",
        "dissolutive-wetting",
        "--state",
        "phi_L=0.3,phi_S=0.2,x_A=0.5,x_B=0.2",
    ];
    let (a, b) = (onsager(&args), onsager(&args));
    assert!(a.status.success());
    assert_eq!(a.stdout, b.stdout);
    let table = stdout(&a);
    for row in [
        "bulk energy density",
        "d bulk / d x_B",
        "L[x_A][x_B]",
        "viscosity",
    ] {
        assert!(table.contains(row), "missing `{row}` in\n{table}");
    }
    // A model without flow reports no density or viscosity.
    let json = onsager(&["eval", "cahn-hilliard", "--state", "c=0.25", "--json"]);
    let json: serde_json::Value = serde_json::from_str(&stdout(&json)).unwrap();
    assert!(json["density"].is_null() && json["viscosity"].is_null());
    // 2 W c (1 − c)(1 − 2c) at W = 1, c = 1/4.
    assert_close("d_bulk", json["d_bulk"]["c"].as_f64().unwrap(), 0.1875, 1.0);
    assert_close("L", json["onsager"]["c"]["c"].as_f64().unwrap(), 1.0, 1.0);
}

#[test]
fn every_bad_input_exits_non_zero_with_a_message() {
    let ok = "phi_L=0.3,phi_S=0.2,x_A=0.5,x_B=0.2";
    // (arguments after `eval dissolutive-wetting --state`, expected message part)
    let cases: &[(&[&str], &str)] = &[
        (
            &["phi_L=0.3,phi_S=0.2,x_A=0.5,x_Q=0.2"],
            "unknown field `x_Q`",
        ),
        (
            &["phi_L=0.3,phi_S=0.2,x_A=0.5,x_C=0.2"],
            "`x_C` is a dependent field",
        ),
        (
            &["phi_L=0.3,phi_S=0.2,x_A=0.5"],
            "missing state field(s): x_B",
        ),
        (
            &["phi_L=0.3,phi_L=0.2,x_A=0.5,x_B=0.2"],
            "`phi_L` is given twice",
        ),
        (
            &["phi_L=0.3,phi_S=0.2,x_A=abc,x_B=0.2"],
            "`abc` is not a number",
        ),
        (
            &["phi_L=0.3,phi_S=0.2,x_A=NaN,x_B=0.2"],
            "`NaN` is not finite",
        ),
        (
            &["phi_L=inf,phi_S=0.2,x_A=0.5,x_B=0.2"],
            "`inf` is not finite",
        ),
        (
            &["phi_L=0.3,phi_S=0.2,x_A,x_B=0.2"],
            "not of the form NAME=VALUE",
        ),
        (
            &["phi_L=0.3,phi_S=0.2,x_A=0.9,x_B=0.2"],
            "ln(x_C) needs x_C > 0",
        ),
        (
            &["phi_L=0.3,phi_S=0.2,x_A=0,x_B=0.2"],
            "ln(x_A) needs x_A > 0",
        ),
        (
            &["phi_L=0.3,phi_S=0.2,x_A=0.5,x_B=-0.1"],
            "ln(x_B) needs x_B > 0",
        ),
        (&[ok, "--param", "W_XY=1"], "unknown parameter `W_XY`"),
        (&[ok, "--param", "T=inf"], "`inf` is not finite"),
        (&[ok, "--param", "T=warm"], "`warm` is not a number"),
        (&[ok, "--param", "T"], "not of the form NAME=VALUE"),
        // Finite inputs whose result overflows.
        (
            &[ok, "--param", "R=1e300", "--param", "T=1e300"],
            "is not finite",
        ),
    ];
    for (rest, message) in cases {
        let mut args = vec!["eval", "dissolutive-wetting", "--state"];
        args.extend_from_slice(rest);
        args.push("--json");
        let o = onsager(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(o.stdout.is_empty(), "{args:?} printed {}", stdout(&o));
        assert!(
            err.starts_with("error: ") && err.contains(message),
            "{args:?}: stderr `{err}` lacks `{message}`"
        );
    }
    let o = onsager(&["eval", "no-such-model", "--state", "a=1"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown model `no-such-model`"));
    let o = onsager(&["derive", "no-such-model"]);
    assert!(!o.status.success());
}

#[test]
fn models_lists_every_builtin_and_derive_prints_equations_and_stats() {
    let o = onsager(&["models"]);
    assert!(o.status.success());
    let list = stdout(&o);
    let names: Vec<&str> = list
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    let builtin: Vec<&str> = onsager_models::builtin().iter().map(|e| e.name).collect();
    assert_eq!(names, builtin);

    let o = onsager(&["derive", "dissolutive-wetting", "--stats"]);
    assert!(o.status.success());
    let text = stdout(&o);
    let info = onsager_models::DissolutiveWetting::default().info();
    for eq in info.equations {
        assert!(text.contains(eq.text), "missing {}", eq.name);
    }
    for s in info.stats {
        assert!(
            text.lines().any(|l| l.starts_with(s.name)),
            "no stats row {}",
            s.name
        );
    }
    assert!(text.contains("derivation"));
    let o = onsager(&["derive", "anisotropic", "--latex"]);
    let latex = stdout(&o);
    let info = onsager_models::Anisotropic::default().info();
    assert!(info.equations.iter().all(|eq| latex.contains(eq.latex)));
}

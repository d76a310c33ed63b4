//! `onsager verify flow` end to end at test size: the JSON report has exactly the
//! documented structure, every check passes and its pass flag is its criterion
//! applied to its figure (L2 error ≤ 1e-3, order within 2 ± 0.2, Couette error
//! ≤ 1e-8, static-drop pressure jump within 2 % and spurious capillary number ≤ 1e-4,
//! adapted-to-uniform Couette distance ≤ 1e-8 of the wall speed, Poiseuille
//! distance over the coarse discretisation error ≤ 1), `--case` selects a subset once per name, and an unknown case is refused
//! with a message and a non-zero exit.

use std::process::{Command, Output};

fn onsager(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(args)
        .output()
        .expect("running the onsager binary")
}

/// The `cases` array of a successful `--json` run.
fn cases_json(args: &[&str]) -> Vec<serde_json::Value> {
    let o = onsager(args);
    assert!(
        o.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&String::from_utf8(o.stdout).expect("utf-8")).expect("one JSON value");
    let top = v.as_object().expect("a JSON object");
    assert_eq!(top.keys().collect::<Vec<_>>(), ["cases"], "top-level keys");
    top["cases"]
        .as_array()
        .expect("`cases` is an array")
        .clone()
}

#[test]
fn every_flow_case_passes_and_reports_its_figure_and_criterion() {
    // The steady cases; the dynamic ones (drop_oscillation, rising_bubble) are judged
    // at full size and tested for convergence at test size in verify::dynamics.
    let cases = cases_json(&[
        "verify",
        "flow",
        "--size",
        "small",
        "--json",
        "--case",
        "poiseuille",
        "--case",
        "couette",
        "--case",
        "static_drop",
        "--case",
        "adapted_vs_uniform",
    ]);
    let names: Vec<&str> = cases
        .iter()
        .map(|c| c["name"].as_str().expect("name is a string"))
        .collect();
    assert_eq!(
        names,
        [
            "poiseuille_plane_l2",
            "poiseuille_plane_order",
            "poiseuille_pipe_l2",
            "poiseuille_pipe_order",
            "couette",
            "static_drop_2d_jump",
            "static_drop_2d_spurious",
            "static_drop_axisymmetric_jump",
            "static_drop_axisymmetric_spurious",
            "adapted_vs_uniform_couette",
            "adapted_vs_uniform_plane",
            "adapted_vs_uniform_pipe",
            "adapted_vs_uniform_drop_2d",
            "adapted_vs_uniform_drop_axisymmetric"
        ]
    );
    for c in &cases {
        let mut keys: Vec<&String> = c.as_object().expect("an object per case").keys().collect();
        keys.sort();
        assert_eq!(
            keys,
            ["criterion", "figure", "judged", "name", "pass"],
            "{c}"
        );
        assert_eq!(
            c["judged"], true,
            "the steady cases are judged at test size: {c}"
        );
        let name = c["name"].as_str().unwrap();
        let figure = c["figure"].as_f64().expect("figure is a number");
        assert!(!c["criterion"]
            .as_str()
            .expect("criterion is a string")
            .is_empty());
        let pass = c["pass"].as_bool().expect("pass is a bool");
        let meets = if name.ends_with("_order") {
            (figure - 2.0).abs() <= 0.2
        } else if name.starts_with("static_drop") && name.ends_with("_jump") {
            // Relative error of the Laplace pressure jump.
            (0.0..=0.02).contains(&figure)
        } else if name.starts_with("static_drop") && name.ends_with("_spurious") {
            // Spurious capillary number μ max|u| / σ.
            (0.0..=1e-4).contains(&figure)
        } else if name == "adapted_vs_uniform_plane"
            || name == "adapted_vs_uniform_pipe"
            || name.starts_with("adapted_vs_uniform_drop")
        {
            // Distance to the uniform answer over the coarse discretisation error.
            (0.0..=1.0).contains(&figure)
        } else if name == "couette" || name == "adapted_vs_uniform_couette" {
            // Exact in the discrete space up to the solve.
            (0.0..=1e-8).contains(&figure)
        } else {
            (0.0..=1e-3).contains(&figure)
        };
        assert_eq!(pass, meets, "{name}: pass flag against figure {figure:e}");
        assert!(pass, "{name} fails: figure {figure:e}");
    }
}

/// The static drop under Galusinski & Vigneaux's capillary criterion, with either
/// splitting of the coupled step (issue 13's guard: the static and the oscillating
/// drop still pass with them; the oscillating drop, judged at full size only, is
/// measured in the README): the same checks, the Laplace jump within 2 % and the
/// spurious capillary number within 1e-4, and a criterion or splitting the options
/// do not know is refused.
#[test]
fn the_static_drop_passes_under_the_galusinski_vigneaux_criterion() {
    for splitting in ["lie", "second_order"] {
        let cases = cases_json(&[
            "verify",
            "flow",
            "--size",
            "small",
            "--json",
            "--case",
            "static_drop",
            "--capillary-limit",
            "galusinski_vigneaux",
            "--splitting",
            splitting,
        ]);
        assert_eq!(cases.len(), 4);
        for c in &cases {
            let name = c["name"].as_str().unwrap();
            let figure = c["figure"].as_f64().unwrap();
            let bound = if name.ends_with("_jump") { 0.02 } else { 1e-4 };
            assert!(
                c["pass"] == true && (0.0..=bound).contains(&figure),
                "{splitting}: {name}: {figure:e} against {bound:e}"
            );
        }
    }
    let o = onsager(&["verify", "flow", "--capillary-limit", "implicit"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("galusinski_vigneaux"));
    let o = onsager(&["verify", "flow", "--splitting", "strang"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("second_order"));
}

#[test]
fn case_selects_a_subset_once_and_the_text_report_names_the_verdicts() {
    let cases = cases_json(&[
        "verify", "flow", "--size", "small", "--json", "--case", "couette", "--case", "couette",
    ]);
    assert_eq!(cases.len(), 1);
    assert_eq!(cases[0]["name"], "couette");

    let o = onsager(&["verify", "flow", "--size", "small", "--case", "poiseuille"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    for check in [
        "poiseuille_plane_l2",
        "poiseuille_plane_order",
        "poiseuille_pipe_l2",
        "poiseuille_pipe_order",
    ] {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(check))
            .unwrap_or_else(|| panic!("no line for {check} in\n{text}"));
        assert!(line.contains("PASS"), "{line}");
    }
    assert!(!text.contains("couette"), "{text}");
    assert!(text.ends_with("4 of 4 judged checks pass\n"), "{text}");
}

#[test]
fn unknown_case_is_refused_with_the_known_ones() {
    let o = onsager(&[
        "verify",
        "flow",
        "--size",
        "small",
        "--case",
        "static_drops",
    ]);
    assert!(!o.status.success());
    assert!(o.stdout.is_empty());
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("static_drops"), "{err}");
    assert!(
        err.contains("poiseuille") && err.contains("couette") && err.contains("adapted_vs_uniform"),
        "{err}"
    );
}

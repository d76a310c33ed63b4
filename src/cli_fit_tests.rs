//! `onsager interfaces <model> --fit` end to end through the binary: a small fit
//! that converges (σ_LV of the reference model moved by 1 % with W_LV free, and a
//! §7 width with eps_V2 free), its JSON with every model parameter and the plain
//! report's `sigma` keys, the fragment it writes accepted by a run configuration;
//! and every class of bad input refused with a message, a non-zero exit and no
//! fragment written.

use std::path::PathBuf;
use std::process::{Command, Output};

use onsager_runtime::driver::RunConfig;
use onsager_runtime::ModelDescription;

fn onsager(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(args)
        .output()
        .expect("running the onsager binary")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("onsager-fit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_reachable_fit_converges_and_writes_a_fragment_a_run_accepts() {
    let dir = scratch("ok");
    let fragment = dir.join("fit.toml");
    let o = onsager(&[
        "interfaces",
        "dissolutive-wetting",
        "--fit",
        "sigma.LV=1.9,delta.SV=1.1e-9",
        "--free",
        "W_LV,eps_V2",
        "--tolerance",
        "1e-6",
        "--json",
        "--write",
        fragment.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // σ_LV and δ_SV reached; the keys of the plain --json.
    let lv = v["sigma"]["LV"].as_f64().unwrap();
    assert!((lv / 1.9 - 1.0).abs() <= 1e-6, "σ_LV {lv}");
    for pair in ["LS", "LV", "SV"] {
        assert!(v["sigma"][pair].as_f64().is_some(), "{pair}");
        assert!(v["third_phase_max"][pair].as_f64().is_some(), "{pair}");
    }
    // δ_SV = 2 sqrt(V_m (eps_S2 + eps_V2) / W_SV), recomputed from the parameters.
    let p = &v["parameters"];
    let get = |n: &str| p[n].as_f64().unwrap_or_else(|| panic!("parameter {n}"));
    let delta = 2.0 * (get("V_m") * (get("eps_S2") + get("eps_V2")) / get("W_SV")).sqrt();
    assert!((delta / 1.1e-9 - 1.0).abs() <= 1e-6, "δ_SV {delta}");
    // Every parameter of the model, the untouched ones at their defaults.
    let declared = onsager_models::DissolutiveWetting::default()
        .info()
        .params
        .len();
    assert_eq!(p.as_object().unwrap().len(), declared);
    assert_eq!(get("W_LS"), 1.24e5);
    assert_eq!(get("M_phiL"), 5.0);
    let fitted_w = v["fit"]["free"]["W_LV"]["fitted"].as_f64().unwrap();
    assert_eq!(fitted_w, get("W_LV"));
    assert!(v["fit"]["residual"].as_f64().unwrap() <= 1e-6);
    // The fragment: the fitted parameters only, exact, appended to a run
    // configuration without [params].
    let text = std::fs::read_to_string(&fragment).unwrap();
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/dissolutive_wetting_no_flow.toml"
    ))
    .unwrap();
    let config = RunConfig::from_toml_str(&format!("{base}\n{text}")).unwrap();
    assert_eq!(config.params.len(), 2, "{text}");
    assert_eq!(config.params["W_LV"], get("W_LV"));
    assert_eq!(config.params["eps_V2"], get("eps_V2"));
    // The plain summary names the fitted values and every angle.
    let o = onsager(&[
        "interfaces",
        "dissolutive-wetting",
        "--fit",
        "delta.LV=1.2e-9",
        "--free",
        "eps_V2",
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        text.contains("eps_V2 = ")
            && text.contains("delta.LV = ")
            && text.contains("target 1.2e-9"),
        "{text}"
    );
    assert!(text.contains("θ_neumann_L"), "{text}");
}

#[test]
fn the_calibrated_configuration_gives_the_sigma_it_claims() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/dissolutive_wetting_calibrated.toml"
    );
    let config = RunConfig::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut args: Vec<String> = ["interfaces", "dissolutive-wetting", "--json"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for (name, value) in &config.params {
        args.extend(["--param".into(), format!("{name}={value:e}")]);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = onsager(&refs);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The source's σ and widths of 1.1 nm to 0.5 % (issue 12).
    for (pair, target) in [("LS", 2.06), ("LV", 2.16), ("SV", 4.15)] {
        let s = v["sigma"][pair].as_f64().unwrap();
        assert!((s / target - 1.0).abs() <= 5e-3, "σ_{pair} = {s}");
    }
    for pair in ["LS", "LV", "SV"] {
        let d = v["delta_estimate"][pair].as_f64().unwrap();
        assert!((d / 1.1e-9 - 1.0).abs() <= 5e-3, "δ_{pair} = {d}");
    }
}

#[test]
fn bad_fits_exit_non_zero_with_a_message_and_write_nothing() {
    let dir = scratch("bad");
    let fragment = dir.join("fit.toml");
    let f = fragment.to_str().unwrap();
    let cases: [(&[&str], &str); 13] = [
        (
            &["--fit", "sigma.LS=2.0", "--free", "W_XY"],
            "unknown parameter `W_XY`",
        ),
        (
            &["--fit", "width.LS=2.0", "--free", "W_LS"],
            "unknown --fit target `width.LS`",
        ),
        (
            &["--fit", "sigma.LS=abc", "--free", "W_LS"],
            "`abc` is not a number",
        ),
        (&["--fit", "sigma.LS=inf", "--free", "W_LS"], "not finite"),
        (
            &["--fit", "sigma.LS=-1", "--free", "W_LS"],
            "must be positive",
        ),
        (
            &["--fit", "sigma.SL=2.0", "--free", "W_LS"],
            "not a pair of the model's phases",
        ),
        (
            &["--fit", "sigma.LS=2.0", "--free", "M_A_L"],
            "does not enter the energy density",
        ),
        (
            &[
                "--fit",
                "sigma.LS=2.0",
                "--free",
                "W_LS",
                "--bounds",
                "W_XY=1:2",
            ],
            "not a free parameter",
        ),
        // One Levenberg–Marquardt step cannot move σ_LS from 1.70 to 2.06 J/m²
        // (σ ∝ sqrt(W) along the edge, and the third phase moves with W).
        (
            &[
                "--fit",
                "sigma.LS=2.06",
                "--free",
                "W_LS",
                "--max-iterations",
                "1",
            ],
            "did not converge",
        ),
        (&["--fit", "sigma.LS=2.0"], "--fit needs --free"),
        (&["--free", "W_LS"], "belong to a fit"),
        (
            &[
                "--fit",
                "sigma.LS=2.0",
                "--free",
                "W_LS",
                "--bounds",
                "W_LS=1e6:2e6",
            ],
            "outside",
        ),
        (
            &[
                "--fit",
                "sigma.LS=2.06,sigma.LV=2.16,sigma.SV=4.5",
                "--free",
                "W_LS,W_LV,W_SV",
            ],
            "a layer of L between",
        ),
    ];
    for (extra, expect) in cases {
        let mut args = vec!["interfaces", "dissolutive-wetting", "--write", f];
        args.extend_from_slice(extra);
        let o = onsager(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?} succeeded");
        assert!(stderr.contains(expect), "{extra:?}: {stderr}");
        assert!(o.stdout.is_empty(), "{extra:?}");
        assert!(!fragment.exists(), "{extra:?} wrote the fragment");
    }
    // Unreachable with the free parameters: a width that W_SV alone cannot move
    // without moving σ_SV (both from W_SV): the iteration stops and says so.
    let o = onsager(&[
        "interfaces",
        "dissolutive-wetting",
        "--fit",
        "delta.SV=1.0e-9,delta.LV=2.0e-9",
        "--free",
        "eps_V2",
        "--write",
        f,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        stderr.contains("unreachable") && stderr.contains("eps_V2"),
        "{stderr}"
    );
    assert!(!fragment.exists());
}

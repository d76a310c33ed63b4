//! `onsager interfaces` and `onsager run` end to end: the report's keys and
//! consistency, the embedded drop configuration against the interface tool's
//! equilibrium, a short configured run conserving the solutes, and bad
//! configurations refused before anything is written.

use std::path::PathBuf;
use std::process::{Command, Output};

use onsager_runtime::config::RunConfig;

fn onsager(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(args)
        .output()
        .expect("running the onsager binary")
}

fn ok_stdout(args: &[&str]) -> String {
    let o = onsager(args);
    assert!(
        o.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).expect("utf-8")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("onsager-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn interfaces_json() -> serde_json::Value {
    serde_json::from_str(&ok_stdout(&["interfaces", "dissolutive-wetting", "--json"]))
        .expect("one JSON object")
}

#[test]
fn interfaces_report_has_every_key_and_a_consistent_equilibrium() {
    let r = interfaces_json();
    for phase in ["L", "S", "V"] {
        let x = &r["equilibrium"][phase];
        let sum: f64 = ["x_A", "x_B", "x_C"]
            .iter()
            .map(|k| x[k].as_f64().expect("fraction"))
            .sum();
        assert!((sum - 1.0).abs() <= 1e-12, "phase {phase}: Σx = {sum}");
        assert!(r["diffusivity"][phase].as_f64().unwrap() > 0.0);
    }
    for pair in ["LS", "LV", "SV"] {
        for key in ["sigma", "sigma_estimate", "delta_estimate", "k_coeff"] {
            let v = r[key][pair]
                .as_f64()
                .unwrap_or_else(|| panic!("{key}.{pair}"));
            assert!(v.is_finite() && v > 0.0, "{key}.{pair} = {v}");
        }
    }
    for angle in ["young", "neumann_L", "neumann_S", "neumann_V"] {
        let a = &r["angles"][angle];
        assert!(
            a.is_f64() || r["angles"]["reason"][angle].is_string(),
            "{angle}: neither an angle nor a reason"
        );
    }
    // Neumann's three angles close the triangle of tensions around the junction.
    let neumann: f64 = ["neumann_L", "neumann_S", "neumann_V"]
        .iter()
        .map(|k| r["angles"][k].as_f64().expect("finite Neumann angle"))
        .sum();
    assert!((neumann - 360.0).abs() <= 1e-9, "Σθ = {neumann}");
    // t_c = μ_L R0 / σ_LV with the default R0 = 10 nm and μ_L = 4e-3 Pa s.
    let t_c = r["t_c"].as_f64().unwrap();
    let want = 4.0e-3 * 10e-9 / r["sigma"]["LV"].as_f64().unwrap();
    assert!((t_c - want).abs() <= 1e-12 * want, "t_c {t_c} vs {want}");
}

#[test]
fn embedded_drop_puts_solid_and_vapor_at_the_three_phase_equilibrium() {
    let text = ok_stdout(&["run", "--print-default-config"]);
    let config = RunConfig::from_toml_str(&text).expect("the embedded configuration parses");
    let r = interfaces_json();
    // The configuration documents the compositions to five decimals.
    let tol = 5e-6;
    for (kind, phase) in [("half_space", "S"), ("background", "V")] {
        let shape = config
            .initial
            .shapes
            .iter()
            .find(|s| {
                let j = serde_json::to_value(s).unwrap();
                j["kind"] == kind
            })
            .unwrap_or_else(|| panic!("no {kind} shape"));
        let values = serde_json::to_value(shape).unwrap()["values"].clone();
        for x in ["x_A", "x_B"] {
            let got = values[x].as_f64().unwrap();
            let want = r["equilibrium"][phase][x].as_f64().unwrap();
            assert!(
                (got - want).abs() <= tol,
                "{phase} {x}: config {got}, equilibrium {want}"
            );
        }
    }
}

const SHORT_RUN: &str = r#"
[domain]
geometry = "axisymmetric"
hi = [16e-9, 16e-9]
base_cells = [4, 4]

[mesh]
block_cells = 4
max_level = 3
regrid_every = 3

[time]
t_end = 1e-9
max_steps = 12
integrator = "ssp_rk2"

[output]
vtk_frames = 1
csv_every = 1

[initial]
width = 1.1e-9

[[initial.shapes]]
kind = "background"
values = { phi_L = 0.0, phi_S = 0.0, x_A = 0.0347, x_B = 0.034 }

[[initial.shapes]]
kind = "half_space"
below = 5e-9
values = { phi_L = 0.0, phi_S = 1.0, x_A = 0.0677, x_B = 0.6877 }

[[initial.shapes]]
kind = "sphere"
centre = [0.0, 9e-9]
radius = 4e-9
values = { phi_L = 1.0, phi_S = 0.0, x_A = 0.9, x_B = 0.05 }
"#;

#[test]
fn a_short_configured_run_writes_its_files_and_conserves_the_solutes() {
    let dir = scratch("short");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("short.toml");
    std::fs::write(&cfg, SHORT_RUN).unwrap();
    let out = dir.join("out");
    let msg = ok_stdout(&[
        "run",
        "dissolutive-wetting",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(msg.contains("after 12 steps"), "{msg}");
    for f in [
        "series.csv",
        "checkpoint.bin",
        "fields.pvd",
        "fields_00000.vtu",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ia, ib) = (col("total_x_A"), col("total_x_B"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() >= 12, "one row per step");
    // Regridding every 3 steps included: conservative fluxes and transfer.
    for i in [ia, ib] {
        let first = rows[0][i];
        for r in &rows {
            assert!(
                ((r[i] - first) / first).abs() <= 1e-12,
                "{}: {} → {}",
                header[i],
                first,
                r[i]
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_configurations_are_refused_before_anything_is_written() {
    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "unknown key",
            SHORT_RUN.replace("max_level = 3", "max_levels = 3"),
            "max_levels",
        ),
        (
            "negative end time",
            SHORT_RUN.replace("t_end = 1e-9", "t_end = -1e-9"),
            "t_end",
        ),
        (
            "unknown field",
            SHORT_RUN.replace("phi_L = 1.0", "phi_Q = 1.0"),
            "phi_Q",
        ),
        (
            "base cells not a whole number of blocks",
            SHORT_RUN.replace("base_cells = [4, 4]", "base_cells = [4, 6]"),
            "not a whole number of blocks",
        ),
        (
            "wrong type",
            SHORT_RUN.replace("base_cells = [4, 4]", "base_cells = \"4\""),
            "base_cells",
        ),
    ];
    for (what, text, needle) in cases {
        let cfg = dir.join("bad.toml");
        std::fs::write(&cfg, &text).unwrap();
        let out = dir.join("out");
        let o = onsager(&[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{what}: accepted");
        assert!(
            err.contains(needle),
            "{what}: message `{err}` does not name `{needle}`"
        );
        assert!(o.stdout.is_empty(), "{what}: wrote to stdout");
        assert!(!out.exists(), "{what}: created the output directory");
    }
    let o = onsager(&["run", "cahn-hilliard", "--quiet"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--config"));
    std::fs::remove_dir_all(&dir).unwrap();
}

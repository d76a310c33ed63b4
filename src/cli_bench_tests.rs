//! `onsager bench rhs` end to end on small forests: the JSON figures of both paths
//! are present, positive and consistent with their definitions; `--dump` writes the
//! documented state and finite rates, `--param` reaches them; bad values and paths
//! are refused with a message and a non-zero exit. (No timing is asserted: only that
//! the figures are finite and positive.)

use std::process::{Command, Output};

fn onsager(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(args)
        .output()
        .expect("running the onsager binary")
}

#[test]
fn both_paths_report_json_figures() {
    for geometry in ["cartesian", "axisymmetric"] {
        let o = onsager(&[
            "bench",
            "rhs",
            "dissolutive-wetting",
            "--cells",
            "64",
            "--block",
            "16",
            "--geometry",
            geometry,
            "--repeat",
            "1",
            "--json",
        ]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "{out}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let lines: Vec<serde_json::Value> = out
            .lines()
            .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
            .collect();
        assert_eq!(lines.len(), 2, "{out}");
        for (v, path) in lines.iter().zip(["sweep", "point"]) {
            assert_eq!(v["model"], "dissolutive-wetting");
            assert_eq!(v["path"], path);
            assert_eq!(v["geometry"], geometry);
            assert_eq!(v["cells"], 64 * 64);
            // Four fields: 16 B each.
            assert_eq!(v["bytes_per_cell"].as_f64(), Some(64.0));
            assert_eq!(v["model_has_sweeps"], true);
            assert!(v["avx2"].is_boolean(), "{v}");
            if path == "point" {
                assert_eq!(v["avx2"], false, "no sweep ran: {v}");
            }
            for key in ["cells_per_second", "triad_gbs", "fraction_of_triad"] {
                let x = v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"));
                assert!(x.is_finite() && x > 0.0, "{key} = {x}");
            }
        }
    }
}

#[test]
fn no_avx2_runs_the_baseline_sweeps() {
    let o = onsager(&[
        "bench",
        "rhs",
        "allen-cahn",
        "--cells",
        "32",
        "--block",
        "8",
        "--repeat",
        "1",
        "--path",
        "sweep",
        "--no-avx2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).expect("one JSON object");
    assert_eq!(v["avx2"], false, "{v}");
}

#[test]
fn bad_values_are_refused() {
    for args in [
        &["bench", "rhs", "no-such-model"][..],
        &["bench", "rhs", "allen-cahn", "--cells", "0"],
        &[
            "bench",
            "rhs",
            "allen-cahn",
            "--cells",
            "100",
            "--block",
            "32",
        ],
        &["bench", "rhs", "allen-cahn", "--block", "5"],
        &["bench", "rhs", "allen-cahn", "--block", "2"],
        &["bench", "rhs", "allen-cahn", "--repeat", "0"],
        &["bench", "rhs", "allen-cahn", "--threads", "0"],
        &["bench", "rhs", "allen-cahn", "--cells", "65536"],
    ] {
        let o = onsager(args);
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}: no half output");
    }
    // Values clap itself rejects also exit non-zero with a message.
    for args in [
        &["bench", "rhs", "allen-cahn", "--geometry", "spherical"][..],
        &["bench", "rhs", "allen-cahn", "--path", "fast"],
        &["bench", "rhs", "allen-cahn", "--cells", "-4"],
    ] {
        let o = onsager(args);
        assert!(!o.status.success(), "{args:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("error"),
            "{args:?}"
        );
    }
}

/// The `--dump` file of `onsager bench rhs dissolutive-wetting` on 32² cells with
/// `extra` arguments, read back as f64.
fn dump(name: &str, extra: &[&str]) -> Vec<f64> {
    let path =
        std::env::temp_dir().join(format!("onsager_bench_{name}_{}.bin", std::process::id()));
    let p = path.to_str().expect("a UTF-8 temporary path");
    let mut args = vec![
        "bench",
        "rhs",
        "dissolutive-wetting",
        "--cells",
        "32",
        "--block",
        "8",
        "--repeat",
        "1",
        "--path",
        "sweep",
        "--dump",
        p,
    ];
    args.extend_from_slice(extra);
    let o = onsager(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&path).expect("the dump is written");
    std::fs::remove_file(&path).expect("removing the dump");
    assert_eq!(bytes.len() % 8, 0);
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect()
}

#[test]
fn dump_writes_the_state_then_finite_rates_in_the_documented_order() {
    let (side, n) = (32usize, 4usize);
    let cells = side * side;
    let v = dump("order", &[]);
    assert_eq!(v.len(), 2 * n * cells, "state and rates of four fields");
    assert!(v.iter().all(|x| x.is_finite()));
    // The state ψ_k = 0.25 + 0.1 sin(2π(x + k/7)) cos(2π y) at the cell centres, cell
    // (i, j) at k N² + j N + i.
    let tau = std::f64::consts::TAU;
    for k in 0..n {
        for j in 0..side {
            for i in 0..side {
                let (x, y) = ((i as f64 + 0.5) / 32.0, (j as f64 + 0.5) / 32.0);
                let want = 0.25 + 0.1 * (tau * (x + k as f64 / 7.0)).sin() * (tau * y).cos();
                let got = v[k * cells + j * side + i];
                assert!(
                    (got - want).abs() < 1e-15,
                    "ψ_{k}({i}, {j}) = {got}, want {want}"
                );
            }
        }
    }
    // Every field's rate is somewhere non-zero.
    for k in 0..n {
        let r = &v[(n + k) * cells..(n + k + 1) * cells];
        assert!(r.iter().any(|x| *x != 0.0), "rate of field {k}");
    }
    // ∂φ_L/∂t = −M_φL μ_φL: doubling M_φL doubles the first field's rates exactly and
    // leaves the others' bits alone.
    let w = dump("param", &["--param", "M_phiL=10"]);
    for k in 0..n {
        for c in 0..cells {
            let (a, b) = (v[(n + k) * cells + c], w[(n + k) * cells + c]);
            let want = if k == 0 { 2.0 * a } else { a };
            assert_eq!(b.to_bits(), want.to_bits(), "field {k}, cell {c}");
        }
    }
}

#[test]
fn a_bad_dump_path_or_parameter_is_refused() {
    for (args, needle) in [
        (
            &[
                "bench",
                "rhs",
                "allen-cahn",
                "--cells",
                "32",
                "--dump",
                "/nonexistent-dir/rates.bin",
            ][..],
            "--dump /nonexistent-dir/rates.bin",
        ),
        (
            &[
                "bench",
                "rhs",
                "allen-cahn",
                "--cells",
                "32",
                "--param",
                "no_such=1",
            ],
            "--param no_such",
        ),
        (
            &[
                "bench",
                "rhs",
                "allen-cahn",
                "--cells",
                "32",
                "--param",
                "W",
            ],
            "NAME=VALUE",
        ),
    ] {
        let o = onsager(args);
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.starts_with("error: ") && err.contains(needle),
            "{args:?}: {err}"
        );
        assert!(o.stdout.is_empty(), "{args:?}: no half output");
    }
    assert!(!std::path::Path::new("/nonexistent-dir").exists());
}

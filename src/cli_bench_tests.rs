//! `onsager bench rhs` end to end on small forests: the JSON figures of both paths
//! are present, positive and consistent with their definitions; bad values are
//! refused with a message and a non-zero exit. (No timing is asserted: only that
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
            for key in ["cells_per_second", "triad_gbs", "fraction_of_triad"] {
                let x = v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"));
                assert!(x.is_finite() && x > 0.0, "{key} = {x}");
            }
        }
    }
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

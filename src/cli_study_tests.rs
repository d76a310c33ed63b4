//! `onsager study` end to end: a short base study, interrupted and resumed by running
//! it again as its message says, whose figure numbers are the
//! member run's own CSV series (scaled as the axes say), a second invocation that
//! reuses the finished members and rewrites byte-identical figure data, a refusal
//! to mix members of another end time into the same directory, and a non-zero exit
//! with a message (and nothing written) for every class of bad input.

#[path = "cli_test_support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

fn onsager(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(args)
        .output()
        .expect("running the onsager binary")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("onsager-study-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn fails_with(args: &[&str], message: &str, out: &Path) {
    let o = onsager(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded");
    assert!(o.stdout.is_empty(), "{args:?} printed output");
    assert!(err.contains(message), "{args:?}: `{err}` lacks `{message}`");
    assert!(!out.exists(), "{args:?} wrote {}", out.display());
}

/// `(curve, x, y)` rows of a figure's numbers.
fn figure_numbers(path: &Path) -> Vec<(String, f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let (curve, rest) = l.rsplit_once(',').unwrap();
            let (curve, x) = curve.rsplit_once(',').unwrap();
            (
                curve.trim_matches('"').to_string(),
                x.parse().unwrap(),
                rest.parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn bad_input_exits_non_zero_and_writes_nothing() {
    let out = scratch("bad");
    let o = out.to_str().unwrap();
    fails_with(
        &["study", "base", "--jobs", "3", "--out", o],
        "--jobs 3",
        &out,
    );
    fails_with(
        &["study", "base", "--t-end", "-1tc", "--out", o],
        "positive",
        &out,
    );
    fails_with(
        &["study", "base", "--t-end", "soon", "--out", o],
        "not a number",
        &out,
    );
    fails_with(
        &[
            "study",
            "diffusivity",
            "--config",
            "/nonexistent.toml",
            "--out",
            o,
        ],
        "cannot read /nonexistent.toml",
        &out,
    );
    // A run of the reference model without the [wetting] section names no drop,
    // substrate or vapour.
    let default = onsager(&["run", "--print-default-config"]);
    assert!(default.status.success());
    let text = String::from_utf8(default.stdout).unwrap();
    let start = text.find("[wetting]").unwrap();
    let end = start + text[start..].find("[initial]").unwrap();
    let dir = scratch("config");
    std::fs::create_dir_all(&dir).unwrap();
    let no_wetting = dir.join("no_wetting.toml");
    std::fs::write(&no_wetting, format!("{}{}", &text[..start], &text[end..])).unwrap();
    fails_with(
        &[
            "study",
            "base",
            "--config",
            no_wetting.to_str().unwrap(),
            "--out",
            o,
        ],
        "no [wetting] section",
        &out,
    );
    // Without a [flow] section there is no drop spreading under capillarity.
    let start = text.find("[flow]").unwrap();
    let end = start + text[start..].find("[wetting]").unwrap();
    let no_flow = dir.join("no_flow.toml");
    std::fs::write(&no_flow, format!("{}{}", &text[..start], &text[end..])).unwrap();
    fails_with(
        &[
            "study",
            "hydrodynamic",
            "--config",
            no_flow.to_str().unwrap(),
            "--out",
            o,
        ],
        "no [flow]",
        &out,
    );
    // A model without three phases has no embedded drop.
    fails_with(
        &["study", "base", "--model", "allen-cahn", "--out", o],
        "allen-cahn",
        &out,
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_short_base_study_draws_its_runs_own_numbers_and_reuses_finished_members() {
    let out = scratch("base");
    let o = out.to_str().unwrap();
    let args = ["study", "base", "--t-end", "0.1tc", "--out", o, "--quiet"];
    let root = out.join("base");
    // Interrupted while a member runs: the member's checkpoint is written and the
    // message says to rerun the study (which resumes it), not to pass `--resume`,
    // which `onsager study` does not take.
    let csv = root.join("base").join("series.csv");
    let stopped = support::interrupt_once_under_way(
        &args,
        &csv,
        3,
        Duration::from_secs(300),
        "the first member",
    );
    let err = String::from_utf8_lossy(&stopped.stderr);
    assert!(
        !stopped.status.success(),
        "the study finished before the interrupt: {err}"
    );
    assert!(
        err.contains("interrupted at t =")
            && err.contains("run the same `onsager study base` command again to resume it")
            && !err.contains("--resume"),
        "{err}"
    );
    let interrupted = err
        .split("member `")
        .nth(1)
        .and_then(|m| m.split('`').next())
        .expect("the message names the member")
        .to_string();
    assert!(root.join(&interrupted).join("checkpoint.bin").exists());
    // Rerun as the message says: the interrupted member resumes from its checkpoint.
    let first = onsager(&args);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("summary.json")).unwrap()).unwrap();
    let r0 = summary["R0"].as_f64().unwrap();
    let t_c = summary["t_c"].as_f64().unwrap();
    assert!((summary["t_end_over_t_c"].as_f64().unwrap() - 0.1).abs() < 1e-12);
    let members = summary["members"].as_array().unwrap();
    assert_eq!(members.len(), 2, "{members:?}");
    for m in members {
        assert!((m["time"].as_f64().unwrap() / (0.1 * t_c) - 1.0).abs() < 1e-12);
        assert_eq!(m["reused"], false);
        assert_eq!(m["resumed"], m["name"] == interrupted.as_str(), "{m}");
    }
    for f in summary["figures"].as_array().unwrap() {
        let png = std::fs::read(f["png"].as_str().unwrap()).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}");
        assert!(Path::new(f["csv"].as_str().unwrap()).exists());
    }
    // The radius figure's numbers are the member's series, R/R0 against t/t_c.
    let series = std::fs::read_to_string(root.join("base/series.csv")).unwrap();
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    let (kt, kr) = (
        header.iter().position(|&h| h == "time").unwrap(),
        header.iter().position(|&h| h == "base_radius").unwrap(),
    );
    let expected: Vec<(f64, f64)> = series
        .lines()
        .skip(1)
        .filter_map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let r: f64 = c[kr].parse().ok()?;
            Some((c[kt].parse::<f64>().unwrap() / t_c, r / r0))
        })
        .collect();
    let drawn: Vec<(f64, f64)> = figure_numbers(&root.join("radius.csv"))
        .into_iter()
        .map(|(_, x, y)| (x, y))
        .collect();
    assert!(
        expected.len() >= 2,
        "the junction exists from the start: {expected:?}"
    );
    assert_eq!(drawn.len(), expected.len());
    for (d, e) in drawn.iter().zip(&expected) {
        assert!(
            (d.0 - e.0).abs() <= 1e-12 * e.0.abs().max(1.0),
            "{d:?} {e:?}"
        );
        assert!((d.1 - e.1).abs() <= 1e-12 * e.1.abs(), "{d:?} {e:?}");
    }
    let angles_before = std::fs::read(root.join("angles.csv")).unwrap();
    let map_before = std::fs::read(root.join("x_B_late.csv")).unwrap();
    // Again: the members are reused, the figures' numbers are the same bytes.
    let second = onsager(&args);
    assert!(second.status.success());
    let text = String::from_utf8_lossy(&second.stdout);
    assert_eq!(text.matches("(earlier run)").count(), 2, "{text}");
    assert_eq!(
        std::fs::read(root.join("angles.csv")).unwrap(),
        angles_before
    );
    assert_eq!(
        std::fs::read(root.join("x_B_late.csv")).unwrap(),
        map_before
    );
    // Another end time into the same directory is refused, not mixed.
    let other = onsager(&["study", "base", "--t-end", "0.2tc", "--out", o, "--quiet"]);
    assert!(!other.status.success());
    assert!(
        String::from_utf8_lossy(&other.stderr).contains("another configuration"),
        "{}",
        String::from_utf8_lossy(&other.stderr)
    );
    std::fs::remove_dir_all(&out).unwrap();
}

//! This crate's binary — the onsager command line over its own models, through
//! `onsager::cli::main_with` — run as a user runs it: each model a few steps from
//! its seeded-noise configuration, then the physics read back from the CSV series:
//! the Flory–Huggins Cahn–Hilliard conserves its mass to round-off, and both
//! models' free energy never rises (the discrete dynamics dissipate); and
//! `check`, the generated harness, passes on both.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_user-models"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("onsager-user-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The CSV series as (header, rows).
fn series(out: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(out.join("series.csv")).expect("series.csv");
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name || h.starts_with(&format!("{name} ")))
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// Run `model` with its embedded configuration cut to `steps` steps, a row each step.
fn run(model: &str, steps: u64) -> (Vec<String>, Vec<Vec<f64>>) {
    let dir = scratch(model);
    let print = bin()
        .args(["run", model, "--print-default-config"])
        .output()
        .unwrap();
    assert!(print.status.success());
    let mut config = String::from_utf8(print.stdout).unwrap();
    // Every step a row; stop after `steps` steps.
    config = config.replace("csv_every = 10", "csv_every = 1");
    config = config.replace(
        "integrator = \"ssp_rk2\"",
        &format!("integrator = \"ssp_rk2\"\nmax_steps = {steps}"),
    );
    let path = dir.join("run.toml");
    std::fs::write(&path, config).unwrap();
    let out = dir.join("out");
    let o = bin()
        .args(["run", model, "--quiet", "--config"])
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{model}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s = series(&out);
    assert_eq!(
        s.1.len() as u64,
        steps + 1,
        "{model}: a row per step and t = 0"
    );
    let _ = std::fs::remove_dir_all(&dir);
    s
}

/// The free energy of consecutive rows never rises (beyond round-off of its size).
fn assert_dissipates(model: &str, header: &[String], rows: &[Vec<f64>]) {
    let f = column(header, "free_energy");
    let energies: Vec<f64> = rows.iter().map(|r| r[f]).collect();
    for w in energies.windows(2) {
        assert!(
            w[1] <= w[0] + 1e-12 * w[0].abs(),
            "{model}: free energy rose from {:e} to {:e}",
            w[0],
            w[1]
        );
    }
    assert!(
        energies.last().unwrap() < energies.first().unwrap(),
        "{model}: the free energy did not fall: {energies:?}"
    );
}

#[test]
fn flory_huggins_conserves_mass_and_dissipates() {
    let (header, rows) = run("flory-huggins", 20);
    let mass = column(&header, "total_c");
    // ∫ c dV = 0.4 · |Ω| = 0.4 initially (the noise's mean is exact) and forever.
    let m0 = rows[0][mass];
    assert!((m0 - 0.4).abs() <= 1e-14, "initial mass {m0:e}");
    for r in &rows {
        assert!(
            (r[mass] - m0).abs() <= 1e-14 * m0,
            "mass drifted from {m0:e} to {:e}",
            r[mass]
        );
    }
    assert_dissipates("flory-huggins", &header, &rows);
}

#[test]
fn two_grain_dissipates() {
    let (header, rows) = run("two-grain", 20);
    assert!(
        !header.iter().any(|h| h.starts_with("total_")),
        "no conserved field: {header:?}"
    );
    assert_dissipates("two-grain", &header, &rows);
}

#[test]
fn the_generated_harness_passes_on_both_models() {
    for model in ["flory-huggins", "two-grain"] {
        let o = bin()
            .args(["check", model, "--states", "60"])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "{model}: {stdout}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(stdout.contains("every check passed"), "{model}: {stdout}");
    }
}

#[test]
fn the_registry_is_the_whole_command_line() {
    let o = bin().arg("models").output().unwrap();
    assert!(o.status.success());
    let listing = String::from_utf8_lossy(&o.stdout);
    let names: Vec<&str> = listing
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(names, ["flory-huggins", "two-grain"]);
    // What the macro derived: the chemical potential has the logarithms of f.
    let o = bin().args(["derive", "flory-huggins"]).output().unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("ln"));
    // A built-in name is not in this registry.
    let o = bin().args(["derive", "cahn-hilliard"]).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("unknown model `cahn-hilliard`") && err.contains("flory-huggins, two-grain"),
        "{err}"
    );
}

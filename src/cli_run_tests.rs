//! `onsager interfaces` and `onsager run` end to end: the report's keys and
//! consistency, the embedded drop configuration against the interface tool's
//! equilibrium, a short configured run conserving the solutes, and bad
//! configurations refused before anything is written; with flow: a short coupled
//! run (its files, the flow's columns, the solutes conserved by the conservative
//! advection), its restart bit for bit, the same bytes on 1 and 2 threads, every
//! bad `[flow]` value refused, checkpoints with and without flow kept apart (a
//! version-2 file still resuming a run without flow), and the shipped
//! configurations parsing and validating; `onsager interfaces` on every built-in
//! model (σ of Allen–Cahn against its closed form, the estimates a role map allows,
//! a clear error where the tool does not apply).

use std::path::PathBuf;
use std::process::{Command, Output};

use onsager_runtime::driver::RunConfig;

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

const SHORT_RUN: &str = include_str!("../tests/fixtures/short_run.toml");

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

/// A small coupled run of the reference model: an 8 nm drop of radius 3 nm on a
/// substrate, axisymmetric, 16 × 16 nm.
const SHORT_FLOW_RUN: &str = r#"
[domain]
geometry = "axisymmetric"
hi = [16e-9, 16e-9]
base_cells = [8, 8]

[mesh]
block_cells = 4
max_level = 2
regrid_every = 3

[time]
t_end = 1e-9
max_steps = 8
integrator = "ssp_rk2"

[output]
vtk_frames = 1
csv_every = 1

[flow]
boundary = [["symmetry", "free_slip"], ["no_slip", "free_slip"]]
surface_tension = 2.98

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
centre = [0.0, 7.9e-9]
radius = 3e-9
values = { phi_L = 1.0, phi_S = 0.0, x_A = 0.9, x_B = 0.05 }
"#;

/// `onsager run dissolutive-wetting` on `text` written to `dir/name.toml`, out to
/// `dir/name`, with `extra` arguments (not yet run).
fn config_command(dir: &std::path::Path, name: &str, text: &str, extra: &[&str]) -> Command {
    let cfg = dir.join(format!("{name}.toml"));
    std::fs::write(&cfg, text).unwrap();
    let out = dir.join(name);
    let mut command = Command::new(env!("CARGO_BIN_EXE_onsager"));
    command
        .args(["run", "dissolutive-wetting", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .args(extra);
    command
}

fn run_config(dir: &std::path::Path, name: &str, text: &str, extra: &[&str]) -> Output {
    config_command(dir, name, text, extra)
        .output()
        .expect("running the onsager binary")
}

fn csv_table(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let csv = std::fs::read_to_string(path).unwrap();
    let mut lines = csv.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn a_short_coupled_run_writes_velocity_and_pressure_and_conserves_the_solutes() {
    let dir = scratch("flow-short");
    std::fs::create_dir_all(&dir).unwrap();
    let o = run_config(&dir, "run", SHORT_FLOW_RUN, &["--stats"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "coupled run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("after 8 steps"), "{stdout}");
    for needle in ["viscous solve", "pressure solve", "level 2:", "t/t_c = 100"] {
        assert!(
            stdout.contains(needle),
            "--stats lacks `{needle}`: {stdout}"
        );
    }
    let out = dir.join("run");
    for f in [
        "series.csv",
        "checkpoint.bin",
        "fields.pvd",
        "fields_00000.vtu",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let vtu = std::fs::read_to_string(out.join("fields_00000.vtu")).unwrap();
    assert!(
        vtu.contains("Name=\"u\" NumberOfComponents=\"3\""),
        "no velocity"
    );
    assert!(
        vtu.contains("Name=\"p\" NumberOfComponents=\"1\""),
        "no pressure"
    );
    let (header, rows) = csv_table(&out.join("series.csv"));
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    assert_eq!(rows.len(), 9, "the initial row and one per step");
    let (ke, umax, div) = (
        col("kinetic_energy"),
        col("max_velocity"),
        col("divergence"),
    );
    let (vi, pi) = (col("viscous_iterations"), col("pressure_iterations"));
    // The capillary forcing of the unequilibrated drop sets the fluid in motion.
    let last = rows.last().unwrap();
    assert!(last[umax] > 0.0 && last[ke] > 0.0, "no flow: {last:?}");
    for r in &rows[1..] {
        assert!(r[div].is_finite() && r[ke].is_finite());
        assert!(r[vi] >= 1.0 && r[pi] >= 1.0, "no solver iterations: {r:?}");
    }
    // Conservative advection by the face velocities, conservative Onsager fluxes and
    // conservative regridding (every 3 steps): the solute totals stay put.
    for name in ["total_x_A", "total_x_B"] {
        let i = col(name);
        let first = rows[0][i];
        for r in &rows {
            assert!(
                ((r[i] - first) / first).abs() <= 1e-12,
                "{name}: {first} → {}",
                r[i]
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_coupled_run_restarts_bit_for_bit_and_is_the_same_on_one_and_two_threads() {
    let dir = scratch("flow-restart");
    std::fs::create_dir_all(&dir).unwrap();
    let straight = run_config(&dir, "straight", SHORT_FLOW_RUN, &[]);
    assert!(
        straight.status.success(),
        "{}",
        String::from_utf8_lossy(&straight.stderr)
    );
    // Half the steps, then resume for the other half (regridding at steps 3 and 6
    // falls on both sides of the restart; `max_steps` counts from t = 0).
    let half = SHORT_FLOW_RUN.replace("max_steps = 8", "max_steps = 4");
    let first = run_config(&dir, "split", &half, &[]);
    assert!(first.status.success());
    let ckpt = dir.join("split").join("checkpoint.bin");
    let resumed = run_config(
        &dir,
        "split",
        SHORT_FLOW_RUN,
        &["--resume", ckpt.to_str().unwrap()],
    );
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let bytes = |name: &str| std::fs::read(dir.join(name).join("checkpoint.bin")).unwrap();
    let whole = bytes("straight");
    assert!(whole == bytes("split"), "the restarted run differs");
    assert_eq!(
        std::fs::read_to_string(dir.join("straight").join("series.csv")).unwrap(),
        std::fs::read_to_string(dir.join("split").join("series.csv")).unwrap(),
        "the restarted series differs"
    );
    for threads in ["1", "2"] {
        let name = format!("threads{threads}");
        let out = dir.join(&name);
        let o = config_command(&dir, &name, SHORT_FLOW_RUN, &[])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success());
        assert!(
            std::fs::read(out.join("checkpoint.bin")).unwrap() == whole,
            "{threads} thread(s): different bytes"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The largest relative difference `|a − b| / max(|a|, |b|)` over the numeric cells
/// of two CSV series of the same shape (`None` if the shapes or a text cell differ).
fn series_difference(a: &str, b: &str) -> Option<f64> {
    let (a, b): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    if a.len() != b.len() || a.first() != b.first() {
        return None;
    }
    let mut worst = 0.0f64;
    for (ra, rb) in a.iter().zip(&b).skip(1) {
        let (ca, cb): (Vec<&str>, Vec<&str>) = (ra.split(',').collect(), rb.split(',').collect());
        if ca.len() != cb.len() {
            return None;
        }
        for (x, y) in ca.iter().zip(&cb) {
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) if x != y => {
                    worst = worst.max((x - y).abs() / x.abs().max(y.abs()));
                }
                (Ok(_), Ok(_)) => {}
                _ if x == y => {}
                _ => return None,
            }
        }
    }
    Some(worst)
}

/// `flow.smoother = "multicolour"`: the same bytes on one and two threads, and the
/// lexicographic run's series up to the solvers' tolerance (both solve every system to
/// a relative residual of 1e-8, so they differ by the two solves' errors: measured
/// 9.2e-12 of the value at most over these 8 steps; the bound 5e-10 is 54× that). The divergence
/// column is the projected velocity's residual divergence, itself at the solver
/// tolerance, and is left out.
#[test]
fn the_multicolour_smoother_is_thread_independent_and_agrees_with_lexicographic() {
    let dir = scratch("flow-smoother");
    std::fs::create_dir_all(&dir).unwrap();
    let multicolour = SHORT_FLOW_RUN.replace(
        "surface_tension = 2.98",
        "surface_tension = 2.98\nsmoother = \"multicolour\"",
    );
    let lexicographic = SHORT_FLOW_RUN.replace(
        "surface_tension = 2.98",
        "surface_tension = 2.98\nsmoother = \"lexicographic\"",
    );
    assert!(run_config(&dir, "lexicographic", &lexicographic, &[])
        .status
        .success());
    let mut checkpoints = Vec::new();
    for threads in ["1", "2"] {
        let name = format!("multicolour{threads}");
        let out = dir.join(&name);
        let o = config_command(&dir, &name, &multicolour, &[])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        checkpoints.push(std::fs::read(out.join("checkpoint.bin")).unwrap());
    }
    assert!(checkpoints[0] == checkpoints[1], "1 and 2 threads differ");
    let lexicographic = std::fs::read(dir.join("lexicographic").join("checkpoint.bin")).unwrap();
    assert!(
        lexicographic != checkpoints[0],
        "the smoother is not the lexicographic one"
    );
    let without_divergence = |name: &str| {
        let text = std::fs::read_to_string(dir.join(name).join("series.csv")).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let keep: Vec<usize> = (0..header.len())
            .filter(|&k| !header[k].contains("divergence"))
            .collect();
        assert!(keep.len() < header.len(), "a divergence column: {header:?}");
        text.lines()
            .map(|l| {
                let cells: Vec<&str> = l.split(',').collect();
                keep.iter().map(|&k| cells[k]).collect::<Vec<_>>().join(",")
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let difference = series_difference(
        &without_divergence("lexicographic"),
        &without_divergence("multicolour1"),
    )
    .expect("series of the same shape");
    println!("largest relative difference of the series: {difference:e}");
    assert!(difference < 5e-10, "{difference:e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_flow_values_are_refused_before_anything_is_written() {
    let dir = scratch("flow-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let flow = "[flow]\nboundary = [[\"symmetry\", \"free_slip\"], [\"no_slip\", \"free_slip\"]]\nsurface_tension = 2.98\n";
    let with = |line: &str| SHORT_FLOW_RUN.replace(flow, &format!("{flow}{line}\n"));
    assert!(SHORT_FLOW_RUN.contains(flow));
    let cases = [
        (
            "no-slip on the axis",
            SHORT_FLOW_RUN.replace(
                "[[\"symmetry\", \"free_slip\"]",
                "[[\"no_slip\", \"free_slip\"]",
            ),
            "flow.boundary[0][0]",
        ),
        (
            "symmetry on a wall",
            SHORT_FLOW_RUN.replace(
                "[\"no_slip\", \"free_slip\"]]",
                "[\"symmetry\", \"free_slip\"]]",
            ),
            "flow.boundary[1][0]",
        ),
        ("unknown key", with("tolerance = 1e-8"), "tolerance"),
        ("unknown forcing", with("forcing = \"grad_mu\""), "forcing"),
        (
            "non-finite gravity",
            with("gravity = [0.0, nan]"),
            "flow.gravity",
        ),
        (
            "radial gravity",
            with("gravity = [9.8, 0.0]"),
            "flow.gravity[0]",
        ),
        ("zero cfl", with("cfl = 0.0"), "flow.cfl"),
        ("cfl above one", with("cfl = 1.5"), "flow.cfl"),
        (
            "negative viscous tolerance",
            with("viscous_tolerance = -1e-8"),
            "flow.viscous_tolerance",
        ),
        (
            "pressure tolerance of one",
            with("pressure_tolerance = 1.0"),
            "flow.pressure_tolerance",
        ),
        (
            "no iterations",
            with("max_iterations = 0"),
            "flow.max_iterations",
        ),
        (
            "negative surface tension",
            SHORT_FLOW_RUN.replace("surface_tension = 2.98", "surface_tension = -1.0"),
            "flow.surface_tension",
        ),
        (
            "infinite initial velocity",
            with("initial_velocity = [0.0, inf]"),
            "flow.initial_velocity",
        ),
        (
            "radial initial velocity on the axis",
            with("initial_velocity = [1.0, 0.0]"),
            "flow.initial_velocity[0]",
        ),
        ("unknown limiter", with("limiter = \"fancy\""), "limiter"),
        (
            "unknown smoother",
            with("smoother = \"jacobi\""),
            "unknown variant `jacobi`, expected `multicolour` or `lexicographic`",
        ),
    ];
    for (what, text, needle) in cases {
        let o = run_config(&dir, "bad", &text, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{what}: accepted");
        assert!(
            err.contains(needle),
            "{what}: message `{err}` does not name `{needle}`"
        );
        assert!(o.stdout.is_empty(), "{what}: wrote to stdout");
        assert!(
            !dir.join("bad").exists(),
            "{what}: created the output directory"
        );
    }
    // A model without density and viscosity cannot take a [flow] section.
    let cfg = dir.join("ch.toml");
    std::fs::write(
        &cfg,
        "[domain]\nhi = [1.0, 1.0]\nbase_cells = [8, 8]\n[flow]\n[initial]\nwidth = 0.1\n\
         [[initial.shapes]]\nkind = \"background\"\nvalues = { c = 0.5 }\n",
    )
    .unwrap();
    let out = dir.join("ch");
    let o = onsager(&[
        "run",
        "cahn-hilliard",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("declares no density and viscosity"), "{err}");
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The named columns of a run's CSV, an empty cell (no triple junction) as `None`.
fn csv_columns(path: &std::path::Path, names: &[&str]) -> Vec<Vec<Option<f64>>> {
    let csv = std::fs::read_to_string(path).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at: Vec<usize> = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .unwrap_or_else(|| panic!("no column {n}"))
        })
        .collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            at.iter()
                .map(|&k| (!cells[k].is_empty()).then(|| cells[k].parse().unwrap()))
                .collect()
        })
        .collect()
}

/// The accuracy guard of the Galusinski–Vigneaux capillary limit at unit scale
/// (issue 13): the reference drop of `SHORT_FLOW_RUN` (R0 = 3 nm, 0.5 nm cells,
/// t_c = μ_L R0/σ_LV = 6.38e-12 s) to 3 t_c with the wetting diagnostics in every
/// row, under Brackbill's limit (the reference: it binds at 1.8e-13 s) and under
/// Galusinski & Vigneaux's, whose step the model's phase-field limit then binds
/// (6e-13 s), at that step and at half of it (a ceiling of half its mean step).
/// - The larger step is stable: every run's free plus kinetic energy falls from row
///   to row (to round-off), and the criterion takes at most 1/2.5 of the reference's
///   steps (measured 32 against 107).
/// - It converges to the reference: the largest deviations of θ_L and of the base
///   radius from the reference's (linear in time between its rows), over the rows
///   where both have a triple junction, shrink by at least 2^0.8 when the step is
///   halved (first order or better; measured 1.07° → 0.24° and 1.01 % → 0.28 %),
///   and at half the step lie within the guard of the issue, 1° and 1 %. At its
///   full step the deviations (1.07°, 1.01 %) are just above the guard at this scale;
///   the time error, not stability, is what binds there.
/// - The second-order splitting at Galusinski & Vigneaux's step (32 steps) lies
///   within the guard of the time-converged solution (the Richardson extrapolation
///   of Brackbill's runs at its step and at half of it), and closer to it than the Lie
///   splitting at the same step (measured 0.23° and 0.89 % against 1.42° and 1.49 %;
///   Brackbill's run itself 0.37° and 0.49 %).
/// - With model sub-steps as well (18 steps) its energy still falls in every row;
///   its deviation is printed, not judged: at this scale the step then grows to the
///   advective and capillary bounds and the time error is outside the guard
///   (measured 2.78° and 4.45 %; 0.41° and 0.04 % on the paper's set-up to 2 t_c).
#[test]
fn the_galusinski_vigneaux_limit_is_stable_at_larger_steps_and_converges_to_the_reference() {
    let dir = scratch("capillary-limit");
    std::fs::create_dir_all(&dir).unwrap();
    let wetting = "\n[wetting]\nliquid = \"phi_L\"\nsolid = \"phi_S\"\nvapour = \"phi_V\"\n";
    let three_tc = SHORT_FLOW_RUN
        .replace("t_end = 1e-9", "t_end = 1.914e-11")
        .replace("max_steps = 8", "max_steps = 100000")
        + wetting;
    let gv = three_tc.replace(
        "surface_tension = 2.98",
        "surface_tension = 2.98\ncapillary_limit = \"galusinski_vigneaux\"",
    );
    let columns = [
        "time",
        "dt",
        "free_energy",
        "kinetic_energy",
        "theta_L",
        "base_radius",
    ];
    let run = |name: &str, text: &str| {
        let o = run_config(&dir, name, text, &[]);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        csv_columns(&dir.join(name).join("series.csv"), &columns)
    };
    let reference = run("brackbill", &three_tc);
    let full = run("gv", &gv);
    let mean_dt = 1.914e-11 / (full.len() - 1) as f64;
    let half = run(
        "gv-half",
        &gv.replacen(
            "[time]\n",
            &format!("[time]\ndt_max = {:e}\n", 0.5 * mean_dt),
            1,
        ),
    );
    let second = run(
        "gv-second-order",
        &gv.replace(
            "capillary_limit = \"galusinski_vigneaux\"",
            "capillary_limit = \"galusinski_vigneaux\"\nsplitting = \"second_order\"",
        ),
    );
    // With model sub-steps the phase-field limit no longer binds the step, and the
    // second-order splitting alternates advection and model in chunks of at most
    // `INTERLEAVE_COURANT` of a cell.
    let substepped = run(
        "gv-second-order-substeps",
        &gv.replace(
            "capillary_limit = \"galusinski_vigneaux\"",
            "capillary_limit = \"galusinski_vigneaux\"\nsplitting = \"second_order\"\n\
             model_substeps = 1000",
        ),
    );
    for (name, rows) in [
        ("brackbill", &reference),
        ("gv", &full),
        ("gv-half", &half),
        ("gv-second-order", &second),
        ("gv-second-order-substeps", &substepped),
    ] {
        let energy: Vec<f64> = rows.iter().map(|r| r[2].unwrap() + r[3].unwrap()).collect();
        for (k, w) in energy.windows(2).enumerate() {
            assert!(
                w[1] <= w[0] + 1e-12 * energy[0].abs(),
                "{name}: the energy rises from row {k} to {}: {} → {}",
                k + 1,
                w[0],
                w[1]
            );
        }
    }
    // One row per step (csv_every = 1) and the first row at t = 0.
    assert!(
        2.5 * (full.len() - 1) as f64 <= (reference.len() - 1) as f64,
        "{} steps against the reference's {}",
        full.len() - 1,
        reference.len() - 1
    );
    let interpolate = |reference: &[Vec<Option<f64>>], t: f64, column: usize| -> Option<f64> {
        let k = reference.iter().position(|r| r[0].unwrap() >= t)?;
        if k == 0 {
            return reference[0][column];
        }
        let (a, b) = (&reference[k - 1], &reference[k]);
        let (ta, tb) = (a[0].unwrap(), b[0].unwrap());
        let w = (t - ta) / (tb - ta);
        Some(a[column]? * (1.0 - w) + b[column]? * w)
    };
    let deviation = |rows: &[Vec<Option<f64>>], reference: &[Vec<Option<f64>>]| {
        let mut worst = [0.0f64; 2];
        let mut compared = 0;
        for r in rows {
            let t = r[0].unwrap();
            let (Some(theta), Some(radius)) = (r[4], r[5]) else {
                continue;
            };
            let (Some(theta_ref), Some(radius_ref)) =
                (interpolate(reference, t, 4), interpolate(reference, t, 5))
            else {
                continue;
            };
            worst[0] = worst[0].max((theta - theta_ref).abs());
            worst[1] = worst[1].max((radius / radius_ref - 1.0).abs());
            compared += 1;
        }
        assert!(
            compared >= 10,
            "only {compared} rows with a triple junction in both"
        );
        worst
    };
    let (at_full, at_half) = (deviation(&full, &reference), deviation(&half, &reference));
    let shrink = 2f64.powf(0.8);
    assert!(
        at_half[0] * shrink <= at_full[0] && at_half[1] * shrink <= at_full[1],
        "halving the step: θ_L {:.3}° → {:.3}°, R {:.3} % → {:.3} %",
        at_full[0],
        at_half[0],
        100.0 * at_full[1],
        100.0 * at_half[1]
    );
    assert!(
        at_half[0] <= 1.0 && at_half[1] <= 0.01,
        "at half the step: θ_L within {:.3}°, R within {:.3} %",
        at_half[0],
        100.0 * at_half[1]
    );
    // The second-order splitting against the time-converged solution. The Lie
    // reference has a first-order time error of its own (the deviations above shrink
    // as Δt), so the reference here is the Richardson extrapolation of Brackbill's
    // runs at its step and at half of it, `2 q(Δt/2) − q(Δt)`, on the rows of the
    // finer one (both linear in time between rows).
    let reference_half = run(
        "brackbill-half",
        &three_tc.replacen(
            "[time]\n",
            &format!(
                "[time]\ndt_max = {:e}\n",
                0.5 * 1.914e-11 / (reference.len() - 1) as f64
            ),
            1,
        ),
    );
    let richardson: Vec<Vec<Option<f64>>> = reference_half
        .iter()
        .map(|r| {
            let t = r[0].unwrap();
            let mut e = r.clone();
            for c in [4, 5] {
                e[c] = match (r[c], interpolate(&reference, t, c)) {
                    (Some(fine), Some(coarse)) => Some(2.0 * fine - coarse),
                    _ => None,
                };
            }
            e
        })
        .collect();
    let (lie, second_order, with_substeps) = (
        deviation(&full, &richardson),
        deviation(&second, &richardson),
        deviation(&substepped, &richardson),
    );
    let brackbill = deviation(&reference, &richardson);
    println!(
        "from the extrapolated reference: Lie {:.3}° {:.3} %, second order {:.3}° {:.3} % \
         ({} steps), with sub-steps {:.3}° {:.3} % ({} steps), Brackbill {:.3}° {:.3} %",
        lie[0],
        100.0 * lie[1],
        second_order[0],
        100.0 * second_order[1],
        second.len() - 1,
        with_substeps[0],
        100.0 * with_substeps[1],
        substepped.len() - 1,
        brackbill[0],
        100.0 * brackbill[1],
    );
    assert!(
        second_order[0] <= 1.0 && second_order[1] <= 0.01,
        "second order at Galusinski & Vigneaux's step: θ_L within {:.3}°, R within {:.3} %",
        second_order[0],
        100.0 * second_order[1]
    );
    assert!(
        second_order[0] < lie[0] && second_order[1] < lie[1],
        "second order {second_order:?} against Lie {lie:?} at the same step"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// FNV-1a 64, the checkpoints' checksum.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

/// A coupled run's checkpoint of `version` rewritten as the version before wrote it:
/// the flow section's last setting before the face velocities' count removed (from
/// version 7, the smoother's code `u8`; from version 6, the splitting's code `u8`, and
/// the flag byte 0 of no step before at the end of the section; from version 5, the capillary criterion's code `u8` and its
/// smallest viscosity, an optional `f64` as a flag byte and 8 bytes; from version 4,
/// the model sub-step cap, a `u64`), checksum renewed. The flow section then ends
/// with two counted `f64` arrays (velocities, then pressures), found from the end:
/// the count `n` precedes its `8 n` bytes.
fn as_previous_version(file: &[u8], version: u32) -> Vec<u8> {
    let body = &file[..file.len() - 8];
    assert_eq!(
        &body[8..12],
        &version.to_le_bytes(),
        "a version-{version} file"
    );
    // From version 6 the section ends with the flag byte of the step before: 0 here.
    // Version 6 drops it; version 7 keeps it after the arrays.
    let flag: &[u8] = if version >= 6 {
        assert_eq!(
            body.last(),
            Some(&0),
            "a version-{version} file without a step before"
        );
        &body[body.len() - 1..]
    } else {
        &[]
    };
    let body = &body[..body.len() - flag.len()];
    let kept_flag: &[u8] = if version == 7 { flag } else { &[] };
    let u64_at = |at: usize| u64::from_le_bytes(body[at..at + 8].try_into().unwrap());
    let counted_start = |end: usize| {
        (0..end / 8)
            .find(|&n| end >= 8 * n + 8 && u64_at(end - 8 * n - 8) == n as u64)
            .map(|n| end - 8 * n - 8)
            .expect("a counted array")
    };
    let pressure = counted_start(body.len());
    let velocity = counted_start(pressure);
    let removed = match version {
        7 | 6 => 1,
        5 => 1 + 1 + 8,
        4 => 8,
        _ => panic!("no older layout of version {version}"),
    };
    let mut older = [&body[..velocity - removed], &body[velocity..], kept_flag].concat();
    older[8..12].copy_from_slice(&(version - 1).to_le_bytes());
    let sum = fnv1a(&older);
    older.extend_from_slice(&sum.to_le_bytes());
    older
}

#[test]
fn the_sub_step_cap_and_capillary_criterion_survive_a_restart_and_older_checkpoints_resume() {
    let dir = scratch("flow-substeps");
    std::fs::create_dir_all(&dir).unwrap();
    let capped = SHORT_FLOW_RUN.replace(
        "surface_tension = 2.98",
        "surface_tension = 2.98\nmodel_substeps = 50\ncapillary_limit = \"galusinski_vigneaux\"\n\
         splitting = \"second_order\"\nsmoother = \"multicolour\"",
    );
    let half = capped.replace("max_steps = 8", "max_steps = 4");
    assert!(run_config(&dir, "straight", &capped, &[]).status.success());
    assert!(run_config(&dir, "split", &half, &[]).status.success());
    let ckpt = dir.join("split").join("checkpoint.bin");
    let resumed = run_config(
        &dir,
        "split",
        &capped,
        &["--resume", ckpt.to_str().unwrap()],
    );
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let bytes = |name: &str| std::fs::read(dir.join(name).join("checkpoint.bin")).unwrap();
    // The cap, the criterion, the splitting and the smoother are in the final
    // checkpoint's bytes: a restart that dropped them would write 0 there; one that
    // dropped the step before would take a first-order step after the restart.
    assert!(
        bytes("straight") == bytes("split"),
        "the restarted sub-stepped second-order run differs"
    );
    // Version-6, 5, 4 and 3 files of a run without sub-steps (with the Brackbill
    // capillary criterion, the Lie splitting and the lexicographic smoother, which
    // versions before 7 mean) resume as their version-7 twin.
    let plain = SHORT_FLOW_RUN.replace(
        "surface_tension = 2.98",
        "surface_tension = 2.98\nsmoother = \"lexicographic\"",
    );
    assert!(run_config(&dir, "uncapped", &plain, &[]).status.success());
    let half_plain = plain.replace("max_steps = 8", "max_steps = 4");
    assert!(run_config(&dir, "v7", &half_plain, &[]).status.success());
    let v7 = std::fs::read(dir.join("v7").join("checkpoint.bin")).unwrap();
    let v6 = as_previous_version(&v7, 7);
    let v5 = as_previous_version(&v6, 6);
    let v4 = as_previous_version(&v5, 5);
    let v3 = as_previous_version(&v4, 4);
    let mut files = Vec::new();
    for (version, older) in [(6, &v6), (5, &v5), (4, &v4), (3, &v3)] {
        let path = dir.join(format!("v{version}.bin"));
        std::fs::write(&path, older).unwrap();
        files.push((version, path));
    }
    for (version, file) in &files {
        let name = format!("v{version}run");
        assert!(run_config(&dir, &name, &half_plain, &[]).status.success());
        let resumed = run_config(&dir, &name, &plain, &["--resume", file.to_str().unwrap()]);
        assert!(
            resumed.status.success(),
            "{}",
            String::from_utf8_lossy(&resumed.stderr)
        );
        assert!(
            bytes(&name) == bytes("uncapped"),
            "the version-{version} restart differs"
        );
    }
    let bad = SHORT_FLOW_RUN.replace(
        "surface_tension = 2.98",
        "surface_tension = 2.98\nmodel_substeps = 0",
    );
    let o = run_config(&dir, "zero", &bad, &[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("flow.model_substeps must be at least 1"));
    let no_sigma = SHORT_FLOW_RUN.replace(
        "surface_tension = 2.98",
        "capillary_limit = \"galusinski_vigneaux\"",
    );
    let o = run_config(&dir, "no-sigma", &no_sigma, &[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("flow.capillary_limit = \"galusinski_vigneaux\" needs flow.surface_tension"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A current checkpoint of a run without flow with its version set to 2 and the
/// flow flag (0, from version 3 on) removed, checksum renewed: what version 2 wrote
/// for such a run (versions 3 to 7 differ only in the flow section).
fn as_version_2(current: &[u8]) -> Vec<u8> {
    let fnv = fnv1a;
    let body = &current[..current.len() - 8];
    assert_eq!(&body[8..12], &7u32.to_le_bytes(), "a version-7 file");
    assert_eq!(*body.last().unwrap(), 0, "no flow section");
    let mut v2 = body[..body.len() - 1].to_vec();
    v2[8..12].copy_from_slice(&2u32.to_le_bytes());
    let sum = fnv(&v2);
    v2.extend_from_slice(&sum.to_le_bytes());
    v2
}

#[test]
fn checkpoints_with_and_without_flow_are_kept_apart_and_version_2_still_resumes() {
    let dir = scratch("flow-versions");
    std::fs::create_dir_all(&dir).unwrap();
    let no_flow = SHORT_RUN.replace("max_steps = 12", "max_steps = 4");
    // `max_steps` counts from t = 0: the resumed runs go on to step 8.
    let on_to_8 = SHORT_RUN.replace("max_steps = 12", "max_steps = 8");
    assert!(run_config(&dir, "plain", &no_flow, &[]).status.success());
    let plain = dir.join("plain").join("checkpoint.bin");
    let v2 = dir.join("v2.bin");
    std::fs::write(&v2, as_version_2(&std::fs::read(&plain).unwrap())).unwrap();
    // Resuming from the version-2 file continues exactly as from the version-3 one.
    let from_v3 = run_config(
        &dir,
        "plain",
        &on_to_8,
        &["--resume", plain.to_str().unwrap()],
    );
    assert!(from_v3.status.success());
    let after_v3 = std::fs::read(&plain).unwrap();
    assert!(run_config(&dir, "again", &no_flow, &[]).status.success());
    let from_v2 = run_config(&dir, "again", &on_to_8, &["--resume", v2.to_str().unwrap()]);
    assert!(
        from_v2.status.success(),
        "{}",
        String::from_utf8_lossy(&from_v2.stderr)
    );
    assert!(std::fs::read(dir.join("again").join("checkpoint.bin")).unwrap() == after_v3);
    // A coupled run refuses a checkpoint without flow, and the other way round.
    let o = run_config(
        &dir,
        "flow",
        SHORT_FLOW_RUN,
        &["--resume", v2.to_str().unwrap()],
    );
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("written by a run without flow"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let short_flow = SHORT_FLOW_RUN.replace("max_steps = 8", "max_steps = 1");
    assert!(run_config(&dir, "flow", &short_flow, &[]).status.success());
    let flow_ckpt = dir.join("flow").join("checkpoint.bin");
    let o = run_config(
        &dir,
        "plain",
        &no_flow,
        &["--resume", flow_ckpt.to_str().unwrap()],
    );
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("written by a run with flow"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn shipped_configurations_parse_and_validate() {
    let model = (onsager_models::find("dissolutive-wetting").unwrap().new_2d)();
    let info = model.info();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut texts = vec![(
        "embedded default".to_string(),
        ok_stdout(&["run", "--print-default-config"]),
    )];
    for name in [
        "dissolutive_wetting_no_flow.toml",
        "dissolutive_wetting_paper.toml",
    ] {
        let path = root.join("configs").join(name);
        texts.push((
            name.to_string(),
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{name}: {e}")),
        ));
    }
    for (name, text) in &texts {
        let config = RunConfig::from_toml_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        config
            .validate(info, 2)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    let config = |i: usize| RunConfig::from_toml_str(&texts[i].1).unwrap();
    assert!(config(0).flow.is_some(), "the default runs with flow");
    assert!(config(1).flow.is_none(), "the no-flow configuration");
    // The paper's set-up (spec §6): 60 × 80 nm, flow, to t/t_c = 100 with
    // t_c = μ_L R0/σ_LV from the interface tool, and every interface (the thinnest
    // estimate δ, ≈ 1.05 nm) resolved by at least 4 finest cells.
    let paper = config(2);
    assert!(paper.flow.is_some());
    assert_eq!(paper.domain.hi, vec![60e-9, 80e-9]);
    let t_c = interfaces_json()["t_c"].as_f64().unwrap();
    let reached = paper.time.t_end / t_c;
    assert!((reached - 100.0).abs() <= 0.01, "t_end = {reached} t_c");
    let h = 60e-9 / paper.domain.base_cells[0] as f64 / f64::from(1u32 << paper.mesh.max_level);
    let delta = interfaces_json()["delta_estimate"]
        .as_object()
        .unwrap()
        .values()
        .map(|d| d.as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(delta / h >= 4.0, "δ/h = {}", delta / h);
}

/// The values of the `.vtu` array `name` (every component, in file order).
fn vtu_array(vtu: &str, name: &str) -> Vec<f64> {
    let tag = if name == "Points" {
        "<Points>".to_string()
    } else {
        format!("Name=\"{name}\"")
    };
    let start = vtu.find(&tag).unwrap_or_else(|| panic!("no array {name}"));
    let body = &vtu[start + tag.len()..];
    let open = body.find('>').unwrap() + 1;
    let close = body.find("</DataArray>").unwrap();
    body[open..close]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

#[test]
fn the_frames_velocity_gives_the_series_kinetic_energy() {
    // Three or so capillary-limited steps to t_end, where a frame and a row are
    // written together.
    let dir = scratch("flow-energy");
    std::fs::create_dir_all(&dir).unwrap();
    let text = SHORT_FLOW_RUN
        .replace("t_end = 1e-9", "t_end = 5e-13")
        .replace("max_steps = 8", "max_steps = 20")
        // The frame is read as text below.
        .replace("[output]", "[output]\nvtk_format = \"ascii\"");
    let o = run_config(&dir, "run", &text, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("run");
    let vtu = std::fs::read_to_string(out.join("fields_00001.vtu")).unwrap();
    let (header, rows) = csv_table(&out.join("series.csv"));
    let last = rows.last().unwrap();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(last[col("time")], 5e-13);
    // Σ ½ ρ |u|² V from the frame alone: ρ from the phase fields and Table 1's
    // densities (spec eq. 10), the volume per radian ½(r₁² − r₀²)(z₁ − z₀) from the
    // cell corners, u the cell-centred velocity written.
    let (rho_l, rho_v) = (8.9e3, 0.1 * 8.9e3);
    let (phi_l, phi_s, phi_v) = (
        vtu_array(&vtu, "phi_L"),
        vtu_array(&vtu, "phi_S"),
        vtu_array(&vtu, "phi_V"),
    );
    let (u, points) = (vtu_array(&vtu, "u"), vtu_array(&vtu, "Points"));
    let mut energy = 0.0;
    let mut max_u: f64 = 0.0;
    for c in 0..phi_l.len() {
        let rho = rho_l * phi_l[c] + rho_l * phi_s[c] + rho_v * phi_v[c];
        let corner = |k: usize, a: usize| points[12 * c + 3 * k + a];
        let (r0, r1, z0, z1) = (corner(0, 0), corner(2, 0), corner(0, 1), corner(2, 1));
        let volume = 0.5 * (r1 * r1 - r0 * r0) * (z1 - z0);
        let (ur, uz) = (u[3 * c], u[3 * c + 1]);
        assert_eq!(u[3 * c + 2], 0.0);
        energy += 0.5 * rho * (ur * ur + uz * uz) * volume;
        max_u = max_u.max(ur.abs()).max(uz.abs());
    }
    let want = last[col("kinetic_energy")];
    assert!(want > 0.0);
    assert!(
        ((energy - want) / want).abs() <= 1e-9,
        "frame {energy:e} vs series {want:e}"
    );
    // A cell-centred component is the mean of two face values, so it never exceeds
    // the largest face velocity.
    assert!(max_u <= last[col("max_velocity")] * (1.0 + 1e-12));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_initial_velocity_is_projected_onto_the_divergence_free_fields() {
    let dir = scratch("flow-initial");
    std::fs::create_dir_all(&dir).unwrap();
    let first_row = |name: &str, text: &str| {
        let o = run_config(&dir, name, text, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (header, rows) = csv_table(&dir.join(name).join("series.csv"));
        let col = |c: &str| header.iter().position(|h| h == c).unwrap();
        (rows[0][col("max_velocity")], rows[0][col("divergence")])
    };
    let start = |u: &str| {
        SHORT_FLOW_RUN
            .replace("max_steps = 8", "max_steps = 0")
            .replace(
                "surface_tension = 2.98",
                &format!("surface_tension = 2.98\ninitial_velocity = {u}"),
            )
    };
    // Periodic along z: a uniform u_z is divergence-free and stays whole.
    let periodic = start("[0.0, 3.0]")
        .replace("geometry = \"axisymmetric\"", "geometry = \"cartesian\"")
        .replace(
            "base_cells = [8, 8]",
            "base_cells = [8, 8]\nboundary = [[\"wall\", \"wall\"], [\"periodic\", \"periodic\"]]",
        )
        .replace(
            "boundary = [[\"symmetry\", \"free_slip\"], [\"no_slip\", \"free_slip\"]]\n",
            "",
        );
    let (u, div) = first_row("periodic", &periodic);
    assert!((u - 3.0).abs() <= 1e-12 * 3.0, "max |u| = {u}");
    assert!(div <= 1e-12, "divergence {div}");
    // Between impermeable bottom and top, a uniform u_z = ∇z is a discrete gradient
    // on a uniform mesh (on an adapted one the composite gradient's tangential offset
    // at coarse–fine faces breaks that): in a fluid of uniform density (the vapor
    // made as dense as the rest) the projection, orthogonal in the ρ-weighted inner
    // product, removes it to the pressure solver's tolerance.
    let uniform = start("[0.0, 3.0]")
        .replace("max_level = 2", "max_level = 0")
        .replace("[initial]", "[params]\nrho_V = 8.9e3\n\n[initial]");
    let (u, _) = first_row("walls", &uniform);
    assert!(u <= 1e-6 * 3.0, "max |u| = {u} left of a gradient field");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_generic_model_runs_coupled_and_its_heavy_drop_falls_straight_down() {
    // The binary fluid (any model with density and viscosity runs coupled): a drop
    // twice as dense as its surroundings, in a closed box under g = (0, −1).
    let dir = scratch("flow-binary");
    std::fs::create_dir_all(&dir).unwrap();
    let text = r#"
[domain]
hi = [1.0, 1.0]
base_cells = [16, 16]

[time]
t_end = 0.05

[output]
vtk_format = "ascii"            # the frame is read as text below
vtk_frames = 1

[params]
sigma = 0.1
ell = 0.02
M = 1e-3
rho_1 = 2.0

[flow]
gravity = [0.0, -1.0]
forcing = "phi_grad_mu"

[initial]
width = 0.08

[[initial.shapes]]
kind = "background"
values = { c = 0.0 }

[[initial.shapes]]
kind = "sphere"
centre = [0.5, 0.6]
radius = 0.2
values = { c = 1.0 }
"#;
    let cfg = dir.join("bf.toml");
    std::fs::write(&cfg, text).unwrap();
    let out = dir.join("out");
    let o = onsager(&[
        "run",
        "binary-fluid",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let vtu = std::fs::read_to_string(out.join("fields_00001.vtu")).unwrap();
    let (c, u, points) = (
        vtu_array(&vtu, "c"),
        vtu_array(&vtu, "u"),
        vtu_array(&vtu, "Points"),
    );
    // The drop's momentum per unit density, Σ c u V (uniform cells: V drops out).
    assert!(points.len() == 12 * c.len());
    let (mut px, mut pz) = (0.0, 0.0);
    for k in 0..c.len() {
        px += c[k] * u[3 * k];
        pz += c[k] * u[3 * k + 1];
    }
    assert!(pz < 0.0, "the heavy drop rises: Σ c u_z = {pz}");
    // Mirror symmetry about x = ½ (set-up and mesh): no sideways drift.
    assert!(
        px.abs() <= 1e-8 * pz.abs(),
        "Σ c u_x = {px} vs Σ c u_z = {pz}"
    );
    let (header, rows) = csv_table(&out.join("series.csv"));
    let i = header.iter().position(|h| h == "total_c").unwrap();
    let (first, last) = (rows[0][i], rows.last().unwrap()[i]);
    assert!(
        ((last - first) / first).abs() <= 1e-12,
        "Σ c V: {first} → {last}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

fn err_stderr(args: &[&str]) -> String {
    let o = onsager(args);
    assert!(!o.status.success(), "{args:?} succeeded");
    String::from_utf8(o.stderr).expect("utf-8")
}

#[test]
fn interfaces_runs_on_every_model_it_applies_to() {
    // Allen–Cahn, f = W φ²(1 − φ)² + κ/2 |∇φ|²: the 1D profile's σ = √(2κW)/6, with
    // W = κ = 1 by default; no role is mapped, so every estimate is left out, named.
    let r: serde_json::Value =
        serde_json::from_str(&ok_stdout(&["interfaces", "allen-cahn", "--json"])).unwrap();
    let sigma = r["sigma"]["0phi"].as_f64().unwrap();
    let exact = 2f64.sqrt() / 6.0;
    assert!(
        (sigma - exact).abs() <= 1e-6 * exact,
        "σ {sigma} vs {exact}"
    );
    assert!(r["t_c"].is_null() && r["t_d"].is_null());
    let why = r["not_estimated"]["sigma_estimate 0phi"].as_str().unwrap();
    assert!(why.contains("--param-map W.0phi=NAME"), "{why}");
    // The role map from the command line: with W and ε² mapped and V_m = 1 in a
    // parameter, σ_estimate = (1/4)√(W (ε₀² + ε_φ²)/V_m) = (1/4)√(1·2/1).
    let r: serde_json::Value = serde_json::from_str(&ok_stdout(&[
        "interfaces",
        "allen-cahn",
        "--json",
        "--param-map",
        "W.0phi=W",
        "--param-map",
        "eps2.0=kappa",
        "--param-map",
        "eps2.phi=kappa",
        "--param-map",
        "V_m=M",
    ]))
    .unwrap();
    let est = r["sigma_estimate"]["0phi"].as_f64().unwrap();
    assert!((est - 0.25 * 2f64.sqrt()).abs() < 1e-15, "{est}");
    // WBM (a phase field and a species): the two-phase equilibrium and σ.
    let text = ok_stdout(&["interfaces", "wbm"]);
    assert!(
        text.contains("phase 0: c = ") && text.contains("σ_0phi = "),
        "{text}"
    );
    assert!(
        text.contains("not estimated: t_c: the role `mu_L`"),
        "{text}"
    );
    // The reference model declares its roles: nothing is left out.
    let r = interfaces_json();
    assert_eq!(r["not_estimated"], serde_json::json!({}));
    // Its variants: σ, the third phase of every pair's path and the angles (or
    // why there is none); the edge-invariant variant's paths stay on the edges.
    for model in [
        "dissolutive-wetting-triple-junction",
        "dissolutive-wetting-edge-invariant",
    ] {
        let text = ok_stdout(&["interfaces", model]);
        for pair in ["LS", "LV", "SV"] {
            assert!(text.contains(&format!("σ_{pair} = ")), "{model}: {text}");
            assert!(
                text.contains(&format!("third phase in {pair}: max ")),
                "{model}: {text}"
            );
        }
        assert!(text.contains("θ_young"), "{model}: {text}");
    }
    let r: serde_json::Value = serde_json::from_str(&ok_stdout(&[
        "interfaces",
        "dissolutive-wetting-edge-invariant",
        "--json",
    ]))
    .unwrap();
    for (pair, study) in r["convergence"].as_object().unwrap() {
        let third = study["third_phase_max"].as_f64().unwrap();
        assert!(third <= 1e-7, "{pair}: {third}");
    }
}

#[test]
fn interfaces_refuses_what_it_cannot_do_with_a_reason() {
    for (model, why) in [
        ("cahn-hilliard", "species field `c` has gradient energy"),
        ("binary-fluid", "species field `c` has gradient energy"),
        ("anisotropic", "has no 1D form"),
    ] {
        let e = err_stderr(&["interfaces", model]);
        assert!(e.contains(why), "{model}: {e}");
    }
    let e = err_stderr(&["interfaces", "allen-cahn", "--param-map", "Vm=M"]);
    assert!(
        e.contains("unknown role `Vm`") && e.contains("V_m, R, T"),
        "{e}"
    );
    let e = err_stderr(&["interfaces", "allen-cahn", "--param-map", "V_m"]);
    assert!(e.contains("not of the form ROLE=NAME"), "{e}");
    // A role mapped to a parameter the model lacks is named in the report.
    let text = ok_stdout(&["interfaces", "allen-cahn", "--param-map", "mu_L=eta"]);
    assert!(
        text.contains("the model has no parameter `eta` (role `mu_L`"),
        "{text}"
    );
}

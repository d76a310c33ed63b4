//! `onsager run` as a user can trust it (issue 16, part A), end to end through the
//! binary: initial states outside the model's domain, parameters of the wrong
//! physical sign, shapes outside the box, NaN and infinity, and absurd grids all
//! refused before anything is written (no panic, no NaN in a file); SIGINT finishing
//! the step and writing a checkpoint that resumes to the uninterrupted run's bytes;
//! resume rebuilding the `.pvd` from the times written, dropping the rows after the
//! checkpoint, starting a new series in a fresh directory, and refusing a changed
//! mesh; progress lines when stderr is not a terminal.

#[path = "cli_test_support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("onsager-robust-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The small reference-model run without flow (shared with `cli_run_tests.rs` and
/// the driver fuzz): a 16 × 16 nm axisymmetric box, a 4 nm drop on a substrate.
const SHORT_RUN: &str = include_str!("../tests/fixtures/short_run.toml");

/// The same with flow.
fn with_flow(text: &str) -> String {
    text.replace(
        "[initial]",
        "[flow]\nboundary = [[\"symmetry\", \"free_slip\"], [\"no_slip\", \"free_slip\"]]\n\
         surface_tension = 2.98\n\n[initial]",
    )
}

fn run_in(dir: &Path, name: &str, text: &str, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let cfg = dir.join(format!("{name}.toml"));
    std::fs::write(&cfg, text).unwrap();
    let out = dir.join(name);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_onsager"));
    cmd.args([
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ])
    .args(extra)
    .env_remove("RUST_BACKTRACE");
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("running the onsager binary")
}

fn assert_refused(dir: &Path, what: &str, text: &str, needles: &[&str], env: &[(&str, &str)]) {
    let o = run_in(dir, "case", text, &[], env);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{what}: exit {:?}: {err}",
        o.status
    );
    assert!(!err.contains("panicked"), "{what}: panicked: {err}");
    for n in needles {
        assert!(err.contains(n), "{what}: message `{err}` lacks `{n}`");
    }
    assert!(o.stdout.is_empty(), "{what}: wrote to stdout");
    assert!(
        !dir.join("case").exists(),
        "{what}: created the output directory"
    );
}

#[test]
fn initial_states_outside_the_domain_and_unphysical_parameters_are_refused_before_writing() {
    let dir = scratch("initial");
    let drop_xa = |v: &str| SHORT_RUN.replace("x_A = 0.9,", &format!("x_A = {v},"));
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            // Was: "pressure balance solve did not converge (… residual NaN)".
            "with flow, x_A = 1.2 in the drop",
            with_flow(&drop_xa("1.2")),
            vec!["initial.shapes[2] (sphere)", "outside the domain of model"],
        ),
        (
            // Was: frame 0 and a CSV row with free_energy = NaN.
            "without flow, x_A = 1.2 in the drop",
            drop_xa("1.2"),
            vec!["initial.shapes[2] (sphere)", "outside the domain of model"],
        ),
        (
            // Was: a panic in restrict_conservative (exit 101).
            "x_A = -0.1 in the drop",
            drop_xa("-0.1"),
            vec![
                "initial.shapes[2] (sphere)",
                "outside the domain of model",
                "x_A",
            ],
        ),
        (
            // Was: ran to the end.
            "params.T = -5",
            SHORT_RUN.replace("[initial]", "[params]\nT = -5\n\n[initial]"),
            vec!["params.T = -5", "must be positive", "Temperature"],
        ),
        (
            "a negative mobility",
            SHORT_RUN.replace("[initial]", "[params]\nM_phiL = -1\n\n[initial]"),
            vec!["params.M_phiL = -1", "non-negative"],
        ),
        (
            // Was: ran without a drop and without a word.
            "a drop outside the domain",
            SHORT_RUN.replace("centre = [0.0, 9e-9]", "centre = [0.0, 40e-9]"),
            vec!["initial.shapes[2]", "entirely outside the domain"],
        ),
        (
            "a substrate below the domain",
            SHORT_RUN.replace("below = 5e-9", "below = -1e-9"),
            vec!["initial.shapes[1]", "entirely outside the domain"],
        ),
        (
            "NaN in a shape's values",
            SHORT_RUN.replace("x_B = 0.05", "x_B = nan"),
            vec!["initial.shapes[2].values.x_B = NaN"],
        ),
        (
            "infinity in the refinement band",
            SHORT_RUN.replace("regrid_every = 3", "regrid_every = 3\nband = [0.01, inf]"),
            vec!["mesh.band[1] = inf", "must be finite"],
        ),
        (
            "NaN as a sphere's centre",
            SHORT_RUN.replace("centre = [0.0, 9e-9]", "centre = [0.0, nan]"),
            vec!["initial.shapes[2].centre[1] = NaN"],
        ),
    ];
    for (what, text, needles) in &cases {
        assert_refused(&dir, what, text, needles, &[]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every numeric section of a run configuration, each with a NaN or an infinity
/// where a number goes (`[flow]` has its own table in `cli_run_tests.rs`): refused
/// with the key's path, exit 1, nothing written.
#[test]
fn non_finite_numbers_in_every_section_are_refused_before_writing() {
    let dir = scratch("non-finite");
    let after = |line: &str, added: &str| SHORT_RUN.replace(line, &format!("{line}\n{added}"));
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "domain.hi",
            SHORT_RUN.replace("hi = [16e-9, 16e-9]", "hi = [16e-9, inf]"),
            vec!["domain.hi[1] = inf", "must be finite"],
        ),
        (
            "domain.lo",
            after("geometry = \"axisymmetric\"", "lo = [nan, 0.0]"),
            vec!["domain.lo[0] = NaN", "must be finite"],
        ),
        (
            "mesh.gradient_threshold",
            after("regrid_every = 3", "gradient_threshold = nan"),
            vec!["mesh.gradient_threshold = NaN", "must be finite"],
        ),
        (
            "mesh.memory_limit_gib",
            after("regrid_every = 3", "memory_limit_gib = inf"),
            vec!["mesh.memory_limit_gib = inf", "must be finite"],
        ),
        (
            "time.t_end",
            SHORT_RUN.replace("t_end = 1e-9", "t_end = inf"),
            vec!["time.t_end = inf", "must be finite"],
        ),
        (
            "time.cfl",
            after("max_steps = 12", "cfl = nan"),
            vec!["time.cfl = NaN", "must be finite"],
        ),
        (
            "time.dt_max",
            after("max_steps = 12", "dt_max = inf"),
            vec!["time.dt_max = inf", "must be finite"],
        ),
        (
            "time.dt_fixed",
            after("max_steps = 12", "dt_fixed = -inf"),
            vec!["time.dt_fixed = -inf", "must be finite"],
        ),
        (
            "output.vtk_frames (an integer key)",
            SHORT_RUN.replace("vtk_frames = 1", "vtk_frames = nan"),
            vec!["vtk_frames = nan", "floating point `NaN`, expected u64"],
        ),
        (
            "output.csv_every (an integer key)",
            SHORT_RUN.replace("csv_every = 1", "csv_every = inf"),
            vec!["csv_every = inf", "floating point `inf`, expected u64"],
        ),
        (
            "params.T",
            SHORT_RUN.replace("[initial]", "[params]\nT = nan\n\n[initial]"),
            vec!["params.T = NaN", "must be finite"],
        ),
        (
            "initial.width",
            SHORT_RUN.replace("width = 1.1e-9", "width = inf"),
            vec!["initial.width = inf", "must be finite"],
        ),
        (
            "initial.shapes[].radius",
            SHORT_RUN.replace("radius = 4e-9", "radius = nan"),
            vec!["initial.shapes[2].radius = NaN", "must be finite"],
        ),
        (
            "initial.shapes[].below",
            SHORT_RUN.replace("below = 5e-9", "below = -inf"),
            vec!["initial.shapes[1].below = -inf", "must be finite"],
        ),
        (
            "wetting.radius_factor",
            SHORT_RUN.replace("[initial]", "[wetting]\nradius_factor = nan\n\n[initial]"),
            vec!["wetting.radius_factor = NaN", "must be finite"],
        ),
        (
            "wetting.delta",
            SHORT_RUN.replace("[initial]", "[wetting]\ndelta = inf\n\n[initial]"),
            vec!["wetting.delta = inf", "must be finite"],
        ),
    ];
    for (what, text, needles) in &cases {
        assert_refused(&dir, what, text, needles, &[]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn grids_that_cannot_fit_are_refused_with_the_estimate_and_the_limit() {
    let dir = scratch("memory");
    // Was: SIGABRT on allocation.
    assert_refused(
        &dir,
        "base_cells = [30000, 40000]",
        &SHORT_RUN.replace("base_cells = [4, 4]", "base_cells = [30000, 40000]"),
        &[
            "domain.base_cells",
            "1.200e9 leaf cells",
            "GiB",
            "of physical memory",
        ],
        &[],
    );
    // Was: accepted, then out of memory.
    assert_refused(
        &dir,
        "max_level = 20",
        &SHORT_RUN.replace("max_level = 3", "max_level = 20"),
        &["mesh.max_level = 20", "refined to level", "above the limit"],
        &[],
    );
    // The limit set by the configuration and by the environment.
    assert_refused(
        &dir,
        "mesh.memory_limit_gib",
        &SHORT_RUN.replace("max_level = 3", "max_level = 3\nmemory_limit_gib = 1e-6"),
        &["above the limit of 0.000 GiB (mesh.memory_limit_gib)"],
        &[],
    );
    assert_refused(
        &dir,
        "ONSAGER_MEMORY_LIMIT_GIB",
        SHORT_RUN,
        &["ONSAGER_MEMORY_LIMIT_GIB=1e-6"],
        &[("ONSAGER_MEMORY_LIMIT_GIB", "1e-6")],
    );
    assert_refused(
        &dir,
        "a bad ONSAGER_MEMORY_LIMIT_GIB",
        SHORT_RUN,
        &["ONSAGER_MEMORY_LIMIT_GIB=lots", "positive number of GiB"],
        &[("ONSAGER_MEMORY_LIMIT_GIB", "lots")],
    );
    // Within the limit the same run goes through.
    let o = run_in(
        &dir,
        "fits",
        SHORT_RUN,
        &[],
        &[("ONSAGER_MEMORY_LIMIT_GIB", "1")],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn csv_rows(path: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect()
}

/// Times strictly increasing and steps unique: no row is duplicated.
fn assert_one_row_per_step(path: &Path) {
    let rows = csv_rows(path);
    for w in rows.windows(2) {
        assert!(w[1][0] > w[0][0], "time runs backwards or repeats: {w:?}");
        assert!(w[1][1] > w[0][1], "step repeats: {w:?}");
    }
}

/// A run of a few hundred steps (a second or two unoptimised) with frames, a row per
/// step and periodic checkpoints.
fn long_run() -> String {
    SHORT_RUN
        .replace("max_steps = 12\n", "")
        .replace("t_end = 1e-9", "t_end = 6e-11")
        .replace("vtk_frames = 1", "vtk_frames = 4\ncheckpoint_every = 7")
}

#[test]
fn sigint_checkpoints_and_the_resumed_run_matches_the_uninterrupted_one_byte_for_byte() {
    let dir = scratch("sigint");
    let text = long_run();
    let straight = run_in(&dir, "straight", &text, &[], &[]);
    assert!(
        straight.status.success(),
        "{}",
        String::from_utf8_lossy(&straight.stderr)
    );
    let cfg = dir.join("split.toml");
    std::fs::write(&cfg, &text).unwrap();
    let out = dir.join("split");
    // Interrupt once the run is under way (a few rows written).
    let csv = out.join("series.csv");
    let o = support::interrupt_once_under_way(
        &[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
        &csv,
        12,
        Duration::from_secs(120),
        "the run",
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "the run finished before the interrupt: {err}"
    );
    let ckpt = out.join("checkpoint.bin");
    assert!(
        err.contains("interrupted at t =") && err.contains(&format!("--resume {}", ckpt.display())),
        "{err}"
    );
    let rows_at_interrupt = csv_rows(&csv).len();
    let straight_rows = csv_rows(&dir.join("straight").join("series.csv")).len();
    assert!(rows_at_interrupt < straight_rows, "interrupted at the end");
    let resumed = run_in(
        &dir,
        "split",
        &text,
        &["--resume", ckpt.to_str().unwrap()],
        &[],
    );
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    for file in ["series.csv", "checkpoint.bin", "fields.pvd"] {
        assert!(
            std::fs::read(dir.join("straight").join(file)).unwrap()
                == std::fs::read(out.join(file)).unwrap(),
            "{file} differs from the uninterrupted run's"
        );
    }
    assert_one_row_per_step(&csv);
    std::fs::remove_dir_all(&dir).unwrap();
}

fn pvd_entries(path: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| l.starts_with("<DataSet"))
        .map(|l| {
            let attr = |k: &str| {
                let s = l.find(&format!("{k}=\"")).unwrap() + k.len() + 2;
                l[s..s + l[s..].find('"').unwrap()].to_string()
            };
            (attr("timestep").parse().unwrap(), attr("file"))
        })
        .collect()
}

/// The TIME field of a frame.
fn vtu_time(path: &Path) -> f64 {
    let text = std::fs::read_to_string(path).unwrap();
    let at = text.find("Name=\"TIME\"").unwrap();
    let s = at + text[at..].find('>').unwrap() + 1;
    text[s..s + text[s..].find('<').unwrap()]
        .trim()
        .parse()
        .unwrap()
}

#[test]
fn a_resume_with_a_new_end_time_lists_true_frame_times_and_overwrites_no_frame() {
    let dir = scratch("pvd");
    let first = SHORT_RUN
        .replace("max_steps = 12\n", "")
        .replace("t_end = 1e-9", "t_end = 2e-11")
        .replace("vtk_frames = 1", "vtk_frames = 2");
    let o = run_in(&dir, "run", &first, &[], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("run");
    let before = pvd_entries(&out.join("fields.pvd"));
    assert_eq!(before.len(), 3);
    let frame1 = std::fs::read(out.join("fields_00001.vtu")).unwrap();
    // Twice the end time with 3 frames: the next frame times are 2/3·4e-11 and 4e-11.
    let second = first
        .replace("t_end = 2e-11", "t_end = 4e-11")
        .replace("vtk_frames = 2", "vtk_frames = 3");
    let ckpt = out.join("checkpoint.bin");
    let o = run_in(
        &dir,
        "run",
        &second,
        &["--resume", ckpt.to_str().unwrap()],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let after = pvd_entries(&out.join("fields.pvd"));
    assert_eq!(
        &after[..3],
        &before[..],
        "the frames written before are kept"
    );
    assert_eq!(after.len(), 5, "{after:?}");
    let names: std::collections::BTreeSet<_> = after.iter().map(|(_, f)| f.clone()).collect();
    assert_eq!(
        names.len(),
        after.len(),
        "a frame name listed twice: {after:?}"
    );
    for w in after.windows(2) {
        assert!(w[1].0 > w[0].0, "times not increasing: {after:?}");
    }
    for (t, f) in &after {
        assert_eq!(vtu_time(&out.join(f)), *t, "{f} is not at its listed time");
    }
    assert!((after[3].0 - 2.0 / 3.0 * 4e-11).abs() <= 1e-12 * 4e-11);
    assert_eq!(after[4].0, 4e-11);
    assert!(std::fs::read(out.join("fields_00001.vtu")).unwrap() == frame1);
    assert_one_row_per_step(&out.join("series.csv"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_resume_after_a_crash_drops_the_rows_after_the_checkpoint() {
    let dir = scratch("crash");
    let upto = |n: u32| SHORT_RUN.replace("max_steps = 12", &format!("max_steps = {n}"));
    let o = run_in(&dir, "straight", &upto(14), &[], &[]);
    assert!(o.status.success());
    // A run checkpointed at step 10 that went on to step 14 and then "crashed": its
    // series holds rows 11..14 after the checkpoint it is resumed from.
    assert!(run_in(&dir, "crashed", &upto(10), &[], &[])
        .status
        .success());
    let out = dir.join("crashed");
    let at10 = dir.join("at10.bin");
    std::fs::copy(out.join("checkpoint.bin"), &at10).unwrap();
    let r = run_in(
        &dir,
        "crashed",
        &upto(14),
        &["--resume", at10.to_str().unwrap()],
        &[],
    );
    assert!(r.status.success());
    assert_eq!(csv_rows(&out.join("series.csv")).len(), 15);
    let r = run_in(
        &dir,
        "crashed",
        &upto(14),
        &["--resume", at10.to_str().unwrap()],
        &[],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_one_row_per_step(&out.join("series.csv"));
    for file in ["series.csv", "checkpoint.bin"] {
        assert!(
            std::fs::read(dir.join("straight").join(file)).unwrap()
                == std::fs::read(out.join(file)).unwrap(),
            "{file} differs from the uninterrupted run's"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_resume_into_a_fresh_directory_starts_a_new_series_at_the_checkpoint_time() {
    let dir = scratch("fresh");
    let upto = |n: u32| SHORT_RUN.replace("max_steps = 12", &format!("max_steps = {n}"));
    assert!(run_in(&dir, "first", &upto(6), &[], &[]).status.success());
    let ckpt = dir.join("first").join("checkpoint.bin");
    // Was: refused for the missing series.csv.
    let o = run_in(
        &dir,
        "second",
        &upto(12),
        &["--resume", ckpt.to_str().unwrap()],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fresh = csv_rows(&dir.join("second").join("series.csv"));
    let first = csv_rows(&dir.join("first").join("series.csv"));
    assert_eq!(
        &fresh[0],
        first.last().unwrap(),
        "starts at the checkpoint's state"
    );
    assert_eq!(fresh.len(), 7, "the checkpoint's row and steps 7..12");
    assert_one_row_per_step(&dir.join("second").join("series.csv"));
    let pvd = pvd_entries(&dir.join("second").join("fields.pvd"));
    assert_eq!(pvd[0], (fresh[0][0], "fields_00000.vtu".to_string()));
    // The same final state as the run that went straight through.
    assert!(run_in(&dir, "straight", &upto(12), &[], &[])
        .status
        .success());
    assert!(
        std::fs::read(dir.join("straight").join("checkpoint.bin")).unwrap()
            == std::fs::read(dir.join("second").join("checkpoint.bin")).unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_resume_with_a_changed_mesh_is_refused_naming_the_checkpoint_once() {
    let dir = scratch("mesh");
    assert!(run_in(&dir, "run", SHORT_RUN, &[], &[]).status.success());
    let ckpt = dir.join("run").join("checkpoint.bin");
    let before = std::fs::read(dir.join("run").join("series.csv")).unwrap();
    for flow in [false, true] {
        let text = SHORT_RUN.replace("max_level = 3", "max_level = 2");
        let text = if flow { with_flow(&text) } else { text };
        let o = run_in(
            &dir,
            "run",
            &text,
            &["--resume", ckpt.to_str().unwrap()],
            &[],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        let path = ckpt.display().to_string();
        if !flow {
            assert!(
                err.contains("mesh.max_level is 2 but the checkpoint was written with 3"),
                "{err}"
            );
            assert_eq!(err.matches(&path).count(), 1, "{err}");
        }
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(std::fs::read(dir.join("run").join("series.csv")).unwrap() == before);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn progress_goes_to_stderr_as_lines_with_an_eta_when_it_is_not_a_terminal() {
    let dir = scratch("progress");
    let cfg = dir.join("run.toml");
    std::fs::write(&cfg, SHORT_RUN).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(["run", "--config", cfg.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("progress:")).collect();
    assert!(!lines.is_empty(), "no progress lines: {err}");
    for l in &lines {
        assert!(
            l.contains("ETA") && l.contains("step") && l.contains('%'),
            "{l}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_step_that_blows_up_stops_naming_the_cell_instead_of_panicking() {
    let dir = scratch("blowup");
    // Was: a panic in the ghost fill's conservative restriction of an all-NaN stage.
    let text = SHORT_RUN.replace(
        "integrator = \"ssp_rk2\"",
        "integrator = \"ssp_rk3\"\ndt_fixed = 1e-9",
    );
    let o = run_in(&dir, "run", &text, &[], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("non-finite value") || err.contains("outside the model's domain"),
        "{err}"
    );
    assert!(err.contains("in cell level"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn series_json_describes_every_csv_column_with_its_unit_wetting_and_flow_included() {
    let dir = scratch("units");
    let text = with_flow(&SHORT_RUN.replace("max_steps = 12", "max_steps = 2")).replace(
        "[initial]",
        "[wetting]\nliquid = \"phi_L\"\nsolid = \"phi_S\"\nvapour = \"phi_V\"\n\n[initial]",
    );
    let o = run_in(&dir, "run", &text, &[], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("run");
    let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("series.json")).unwrap()).unwrap();
    let columns = json["columns"].as_array().unwrap();
    let names: Vec<&str> = columns
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names, header,
        "series.json lists the CSV's columns in order"
    );
    for c in columns {
        assert!(!c["unit"].as_str().unwrap().is_empty(), "no unit: {c}");
        assert!(
            !c["description"].as_str().unwrap().is_empty(),
            "no description: {c}"
        );
    }
    let unit = |name: &str| {
        columns.iter().find(|c| c["name"] == name).unwrap()["unit"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert_eq!(unit("time"), "s");
    assert_eq!(unit("max_velocity"), "m/s");
    assert_eq!(unit("kinetic_energy"), "J/rad");
    assert_eq!(unit("theta_1"), "degree");
    assert_eq!(unit("contact_line_speed"), "m/s");
    assert_eq!(unit("volume_liquid"), "m³");
    assert_eq!(unit("x_A_centre"), "[x_A]");
    std::fs::remove_dir_all(&dir).unwrap();
}

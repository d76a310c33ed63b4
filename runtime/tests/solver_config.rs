//! Run configuration: TOML parsing with unknown keys rejected, validation messages for
//! bad values and unknown names, the tanh shape indicators and their override order,
//! a whole configured run (frames, CSV, checkpoint) that resumes bit for bit, and an
//! extra CSV column provider plugged into the run.

#[path = "solver_models/mod.rs"]
mod solver_models;

use onsager_runtime::driver::{run, run_with, Columns, FieldState, RunConfig, Shape};
use onsager_runtime::io::checkpoint;
use onsager_runtime::io::csv::Value;
use onsager_runtime::ModelDescription;
use solver_models::AllenCahn;

const DROP: &str = r#"
[domain]
geometry = "axisymmetric"
hi = [1.0, 1.0]
base_cells = [8, 8]

[mesh]
max_level = 2
regrid_every = 4

[time]
t_end = 0.02
integrator = "ssp_rk2"

[output]
vtk_frames = 4
csv_every = 5
checkpoint_every = 0

[initial]
width = 0.04
[[initial.shapes]]
kind = "background"
values = { phi = 0.0 }
[[initial.shapes]]
kind = "half_space"
below = 0.3
values = { phi = 1.0 }
[[initial.shapes]]
kind = "sphere"
centre = [0.0, 0.55]
radius = 0.2
values = { phi = 0.0 }
"#;

fn model() -> AllenCahn {
    AllenCahn {
        w: 1.0,
        kappa: 1e-3,
        m: 1.0,
    }
}

fn info() -> &'static onsager_runtime::ModelInfo {
    model().info()
}

#[test]
fn parses_and_validates() {
    let cfg = RunConfig::from_toml_str(DROP).unwrap();
    cfg.validate(info(), 2).unwrap();
    let d = cfg.domain::<2>().unwrap();
    assert_eq!(
        d.boundaries[0][0],
        onsager_runtime::mesh::Boundary::SymmetryAxis
    );
    assert_eq!(cfg.mesh.block_cells, 8);
    let f = cfg.forest::<2>().unwrap();
    assert_eq!((f.roots(), f.layout().n, f.len()), ([1, 1], 8, 1));
    assert_eq!(cfg.time.cfl, 0.9);
    assert_eq!(cfg.mesh.band, [0.01, 0.99]);
}

#[test]
fn unknown_keys_are_rejected() {
    let bad = DROP.replace("max_level = 2", "max_level = 2\nmax_levle = 3");
    let err = RunConfig::from_toml_str(&bad).unwrap_err().to_string();
    assert!(err.contains("max_levle"), "{err}");
    let bad = DROP.replace("kind = \"sphere\"", "kind = \"cube\"");
    assert!(RunConfig::from_toml_str(&bad).is_err());
}

#[test]
fn bad_values_are_all_reported() {
    let bad = DROP
        .replace("hi = [1.0, 1.0]", "hi = [-1.0, 1.0]")
        .replace("base_cells = [8, 8]", "base_cells = [0, 8]")
        .replace("t_end = 0.02", "t_end = -1.0")
        .replace("width = 0.04", "width = 0.0")
        .replace("values = { phi = 1.0 }", "values = { psi = 1.0 }")
        .replace("radius = 0.2", "radius = -0.2");
    let cfg = RunConfig::from_toml_str(&bad).unwrap();
    let err = cfg.validate(info(), 2).unwrap_err();
    let text = err.to_string();
    eprintln!("{text}");
    for part in [
        "axis 0 has size -1",
        "base_cells[0] is 0",
        "time.t_end -1",
        "initial.width 0",
        "no field `psi` (fields: phi)",
        "radius -0.2",
    ] {
        assert!(text.contains(part), "`{part}` missing from:\n{text}");
    }
    assert_eq!(err.0.len(), 6);
    let mut cfg = RunConfig::from_toml_str(DROP).unwrap();
    cfg.params.insert("mobility".into(), 2.0);
    let text = cfg.validate(info(), 2).unwrap_err().to_string();
    assert!(text.contains("params.mobility"), "{text}");
    let cfg = RunConfig::from_toml_str(DROP).unwrap();
    assert!(
        cfg.validate(info(), 3).is_err(),
        "axisymmetric needs 2 dimensions"
    );
}

#[test]
fn block_size_is_validated() {
    let with = |block: &str, base: &str| {
        let text = DROP
            .replace(
                "max_level = 2",
                &format!("max_level = 2\nblock_cells = {block}"),
            )
            .replace("base_cells = [8, 8]", base);
        RunConfig::from_toml_str(&text).unwrap()
    };
    let ok = with("4", "base_cells = [12, 8]");
    ok.validate(info(), 2).unwrap();
    assert_eq!(ok.forest::<2>().unwrap().roots(), [3, 2]);
    let odd = with("5", "base_cells = [10, 10]")
        .validate(info(), 2)
        .unwrap_err();
    assert!(
        odd.to_string().contains("mesh.block_cells 5 must be even"),
        "{odd}"
    );
    let small = with("2", "base_cells = [8, 8]")
        .validate(info(), 2)
        .unwrap_err();
    assert!(small.to_string().contains("at least 4"), "{small}");
    let partial = with("4", "base_cells = [8, 10]")
        .validate(info(), 2)
        .unwrap_err();
    assert!(
        partial
            .to_string()
            .contains("domain.base_cells[1] = 10 is not a whole number of blocks"),
        "{partial}"
    );
    assert_eq!(partial.0.len(), 1);
    let mut buffered = RunConfig::from_toml_str(DROP).unwrap();
    buffered.mesh.buffer = 3;
    let err = buffered.validate(info(), 2).unwrap_err();
    assert!(err.to_string().contains("mesh.buffer 3"), "{err}");
}

#[test]
fn shapes_are_tanh_smoothed_and_later_ones_override() {
    let cfg = RunConfig::from_toml_str(DROP).unwrap();
    let w = cfg.initial.width;
    let half = &cfg.initial.shapes[1];
    // χ = ½(1 − tanh(2d/W)): 0.5 on the surface, ½(1 ∓ tanh 1) at d = ±W/2.
    assert!((half.indicator(&[0.5, 0.3], w) - 0.5).abs() < 1e-15);
    let inside = half.indicator(&[0.5, 0.3 - w / 2.0], w);
    assert!((inside - 0.5 * (1.0 + 1f64.tanh())).abs() < 1e-15);
    let mut out = [0.0];
    // Deep in the substrate: φ = 1; inside the sphere: overridden to 0.
    cfg.initial_value(info(), &[0.8, 0.0], &mut out);
    assert!((out[0] - 1.0).abs() < 1e-12);
    cfg.initial_value(info(), &[0.0, 0.55], &mut out);
    assert!(out[0].abs() < 1e-12);
    // On the sphere's surface above the substrate: the blend ½·(value before) = ½·χ_half.
    let x = [0.0, 0.75];
    cfg.initial_value(info(), &x, &mut out);
    let before = half.indicator(&x, w);
    assert!((out[0] - 0.5 * before).abs() < 1e-15);
    assert!(matches!(cfg.initial.shapes[0], Shape::Background { .. }));
}

#[test]
fn configured_run_writes_outputs_and_resumes_bit_for_bit() {
    let cfg = RunConfig::from_toml_str(DROP).unwrap();
    let base = std::env::temp_dir().join(format!("onsager-run-{}", std::process::id()));
    let full = base.join("full");
    let summary = run::<2, _>(model(), &cfg, &full, None, |_| {}).unwrap();
    assert_eq!(summary.time, 0.02);
    assert_eq!(summary.vtk_files.len(), 5);
    let csv = std::fs::read_to_string(&summary.csv).unwrap();
    assert!(csv.lines().count() >= 6);
    assert!(
        std::fs::read_to_string(full.join("fields.pvd"))
            .unwrap()
            .matches("<DataSet")
            .count()
            == 5
    );

    // Half the run, then resume from its checkpoint.
    let mut first = cfg.clone();
    first.time.t_end = 0.01;
    first.output.vtk_frames = 2;
    let part = base.join("part");
    run::<2, _>(model(), &first, &part, None, |_| {}).unwrap();
    let ckpt = part.join("checkpoint.bin");
    let resumed = run::<2, _>(model(), &cfg, &part, Some(&ckpt), |_| {}).unwrap();
    assert_eq!(resumed.time, 0.02);
    let a = std::fs::read(full.join("checkpoint.bin")).unwrap();
    let b = std::fs::read(part.join("checkpoint.bin")).unwrap();
    let sa = checkpoint::from_bytes::<2, _>(model(), &a).unwrap();
    let sb = checkpoint::from_bytes::<2, _>(model(), &b).unwrap();
    assert_eq!(sa.step_count(), sb.step_count());
    assert!(a == b, "resumed run differs from the straight one");
    std::fs::remove_dir_all(&base).unwrap();
}

/// A column provider reporting the state it is handed: its step and time must be
/// the row's own `step` and `time`.
struct StateEcho;

impl<const D: usize> Columns<D> for StateEcho {
    fn names(&self, _info: &onsager_runtime::ModelInfo) -> Vec<String> {
        vec!["echo_step".into(), "echo_time".into()]
    }
    fn values(&mut self, state: &FieldState<'_, D>) -> Vec<Value> {
        vec![Value::Count(state.step), Value::Real(state.time)]
    }
}

#[test]
fn extra_column_providers_see_the_state_of_their_row() {
    let cfg = RunConfig::from_toml_str(DROP).unwrap();
    let dir = std::env::temp_dir().join(format!("onsager-columns-{}", std::process::id()));
    let mut echo = StateEcho;
    run_with::<2, _>(model(), &cfg, &dir, None, |_| {}, &mut [&mut echo]).unwrap();
    let csv = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    assert_eq!(
        header.len(),
        col("echo_time") + 1,
        "the provider's columns come last"
    );
    let mut rows = 0;
    for line in lines {
        let row: Vec<&str> = line.split(',').collect();
        assert_eq!(row.len(), header.len());
        assert_eq!(row[col("echo_step")], row[col("step")], "{line}");
        assert_eq!(row[col("echo_time")], row[col("time")], "{line}");
        rows += 1;
    }
    assert!(
        rows >= 5,
        "{rows} rows: the initial one and one per frame at least"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

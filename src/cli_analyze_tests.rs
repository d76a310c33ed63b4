//! `onsager analyze` and `onsager theory` end to end: the binary on frames written
//! by the runtime's VTU writer from a constructed drop on a substrate with an
//! analytic triple junction, Cox and Huh–Scriven against the library and their
//! hand-checkable cases, and a non-zero exit with a message (and no output) for
//! every class of bad input.

use std::path::Path;
use std::process::{Command, Output};

use onsager_runtime::analysis::theory::{cox_g, cox_theta_d};
use onsager_runtime::io::vtk::write_vtu;
use onsager_runtime::mesh::{
    BlockData, BlockLayout, Boundary, Domain, Forest, Geometry, IVec, Mark,
};
use onsager_runtime::model::{DependentInfo, FieldInfo, FieldKind, ModelInfo};

fn onsager(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onsager"))
        .args(args)
        .output()
        .expect("running the onsager binary")
}

fn json_of(args: &[&str]) -> serde_json::Value {
    let o = onsager(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

fn fails_with(args: &[&str], message: &str) {
    let o = onsager(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded");
    assert!(o.stdout.is_empty(), "{args:?} printed output");
    assert!(err.contains(message), "{args:?}: `{err}` lacks `{message}`");
}

static FIELDS: [FieldInfo; 4] = [
    FieldInfo {
        name: "phi_L",
        kind: FieldKind::Phase,
        has_gradient_energy: true,
    },
    FieldInfo {
        name: "phi_S",
        kind: FieldKind::Phase,
        has_gradient_energy: true,
    },
    FieldInfo {
        name: "x_A",
        kind: FieldKind::Species,
        has_gradient_energy: false,
    },
    FieldInfo {
        name: "x_B",
        kind: FieldKind::Species,
        has_gradient_energy: false,
    },
];
static FIELDS_SPECIES: [FieldInfo; 2] = [
    FieldInfo {
        name: "x_A",
        kind: FieldKind::Species,
        has_gradient_energy: false,
    },
    FieldInfo {
        name: "x_B",
        kind: FieldKind::Species,
        has_gradient_energy: false,
    },
];
static DEPENDENT: [DependentInfo; 2] = [
    DependentInfo {
        name: "phi_V",
        kind: FieldKind::Phase,
        constant: 1.0,
        terms: &[(-1.0, 0), (-1.0, 1)],
    },
    DependentInfo {
        name: "x_C",
        kind: FieldKind::Species,
        constant: 1.0,
        terms: &[(-1.0, 2), (-1.0, 3)],
    },
];
static DEPENDENT_C: [DependentInfo; 1] = [DependentInfo {
    name: "x_C",
    kind: FieldKind::Species,
    constant: 1.0,
    terms: &[(-1.0, 0), (-1.0, 1)],
}];

/// Nanometres.
const NM: f64 = 1e-9;
/// tanh width of the constructed state.
const W: f64 = 0.5 * NM;

/// The drop of radius 8 nm about (0, 14 nm) on a substrate below 10 nm (see
/// `cap_state` of the runtime's analysis tests): `φ_S = ½(1 − tanh((z − zs)/w))`,
/// `D = ½(1 − tanh((|x − c| − R)/w))`, `φ_L = D(1 − φ_S)`; its junction is at
/// `z_T = zs + w artanh(1/3)` on the sphere. `lift` raises the drop.
fn phases(p: [f64; 2], lift: f64) -> [f64; 2] {
    let (zc, r, zs) = (14.0 * NM + lift, 8.0 * NM, 10.0 * NM);
    let s = 0.5 * (1.0 - ((p[1] - zs) / W).tanh());
    let d = 0.5 * (1.0 - ((p[0].hypot(p[1] - zc) - r) / W).tanh());
    [d * (1.0 - s), s]
}

/// A 32 × 32 nm axisymmetric forest (2 × 2 roots of 8² cells), refined three times
/// (0.5 nm) within 3 nm of the interfaces.
fn forest() -> Forest<2> {
    let domain = Domain {
        lo: [0.0, 0.0],
        hi: [32.0 * NM, 32.0 * NM],
        boundaries: [
            [Boundary::SymmetryAxis, Boundary::Wall],
            [Boundary::Wall, Boundary::Wall],
        ],
        geometry: Geometry::Axisymmetric,
    };
    let mut f = Forest::uniform(domain, [2, 2], BlockLayout::new(8), 0).unwrap();
    for _ in 0..3 {
        let marks: Vec<Mark> = f
            .ids()
            .map(|id| {
                let g = f.geometry(id);
                let (lo, hi) = (g.cell_lo(IVec([0, 0])), g.cell_hi(IVec([7, 7])));
                let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
                let reach = 3.0 * NM + 0.5 * (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
                let near = (c[0].hypot(c[1] - 14.0 * NM) - 8.0 * NM).abs() <= reach
                    || (c[1] - 10.0 * NM).abs() <= reach;
                if near {
                    Mark::Refine
                } else {
                    Mark::Keep
                }
            })
            .collect();
        f = f.adapt(&marks);
    }
    f
}

/// Write frames of the phases and a uniform composition (`x_A` = 0.8, `x_B` =
/// 0.1), or with `species` of a model with `x_A`, `x_B` only, at `(time, lift)`.
fn write_frames(dir: &Path, lifts: &[(f64, f64)], species: bool) {
    std::fs::create_dir_all(dir).unwrap();
    let f = forest();
    let layout = f.layout();
    let leak = |info: ModelInfo| -> &'static ModelInfo { Box::leak(Box::new(info)) };
    let info = leak(ModelInfo {
        name: "three-phase",
        description: "",
        fields: if species { &FIELDS_SPECIES } else { &FIELDS },
        dependent: if species { &DEPENDENT_C } else { &DEPENDENT },
        params: &[],
        has_flow: false,
        equations: &[],
        stats: &[],
        derive_seconds: 0.0,
    });
    for (k, &(time, lift)) in lifts.iter().enumerate() {
        let blocks: Vec<BlockData<2>> = f
            .ids()
            .map(|id| {
                let g = f.geometry(id);
                let mut b = BlockData::zeros(layout, info.fields.len());
                for c in layout.interior().iter() {
                    let v = phases(g.cell_centre(c), lift);
                    b.set(0, c, v[0]);
                    b.set(1, c, v[1]);
                    if !species {
                        b.set(2, c, 0.8);
                        b.set(3, c, 0.1);
                    }
                }
                b
            })
            .collect();
        write_vtu(
            &dir.join(format!("fields_{k:05}.vtu")),
            &f,
            &blocks,
            info,
            time,
        )
        .unwrap();
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("onsager_analyze_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn analyze_finds_the_analytic_junction_in_written_frames() {
    // Two frames of the same drop (t = 0 and 1e-11 s) and one lifted off the
    // substrate: junction within 0.05 δ of (√(R² − (z_T − z_c)²), z_T), θ₂ within
    // 0.5° of the angle down to the substrate plane, zero
    // contact-line speed between identical frames, null without contact.
    let dir = temp_dir("cap");
    write_frames(&dir, &[(0.0, 0.0), (1e-11, 0.0), (2e-11, 6.0 * NM)], false);
    let v = json_of(&[
        "analyze",
        dir.to_str().unwrap(),
        "--json",
        "--delta",
        "1e-9",
    ]);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 3);
    let zt = 10.0 * NM + W * (1.0f64 / 3.0).atanh();
    let rt = ((8.0 * NM).powi(2) - (zt - 14.0 * NM).powi(2)).sqrt();
    for f in &frames[..2] {
        let tj = f["tj"].as_array().unwrap();
        let (r, z) = (tj[0].as_f64().unwrap(), tj[1].as_f64().unwrap());
        assert!(
            (r - rt).hypot(z - zt) <= 0.05e-9,
            "tj ({r:e}, {z:e}) against ({rt:e}, {zt:e})"
        );
        assert_eq!(f["base_radius"].as_f64().unwrap(), r);
        // The junction sits w artanh(1/3) above the flat LS interface: θ₂ is the
        // angle down to it from 2δ away.
        let below = ((zt - 10.0 * NM) / 2e-9).asin().to_degrees();
        let theta_2 = f["theta_2"].as_f64().unwrap();
        assert!(
            (theta_2 - below).abs() <= 0.5,
            "θ₂ {theta_2} against {below}"
        );
    }
    assert_eq!(frames[1]["contact_line_speed"].as_f64().unwrap(), 0.0);
    assert!(frames[0]["contact_line_speed"].is_null());
    for key in [
        "tj",
        "theta_1",
        "theta_L",
        "base_radius",
        "x_centre",
        "contact_line_speed",
    ] {
        assert!(
            frames[2][key].is_null(),
            "{key} before contact: {}",
            frames[2][key]
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn analyze_refuses_bad_input() {
    let empty = temp_dir("empty");
    std::fs::create_dir_all(&empty).unwrap();
    fails_with(&["analyze", empty.to_str().unwrap()], "no .vtu frames");
    fails_with(
        &["analyze", "/nonexistent/onsager/out"],
        "cannot read the output directory",
    );
    // Frames without three phases (a species-only model).
    let two = temp_dir("species");
    write_frames(&two, &[(0.0, 0.0)], true);
    fails_with(&["analyze", two.to_str().unwrap()], "no field `phi_L`");
    // A circle of 1000 δ about the junction leaves the 32 nm domain.
    let cap = temp_dir("radius");
    write_frames(&cap, &[(0.0, 0.0)], false);
    fails_with(
        &["analyze", cap.to_str().unwrap(), "--radius-factor", "1000"],
        "leaves the domain",
    );
    fails_with(
        &["analyze", cap.to_str().unwrap(), "--radius-factor", "-1"],
        "must be > 0",
    );
    // Without frames a `.bin` is read as a checkpoint, and refused if it is none.
    let junk = temp_dir("junk");
    std::fs::create_dir_all(&junk).unwrap();
    std::fs::write(junk.join("checkpoint.bin"), b"not a checkpoint at all").unwrap();
    fails_with(
        &["analyze", junk.to_str().unwrap()],
        "not an onsager checkpoint",
    );
    for d in [empty, two, cap, junk] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn theory_cox_prints_the_library_values() {
    let v = json_of(&[
        "theory",
        "cox",
        "--lambda",
        "1",
        "--theta",
        "30,90,150",
        "--theta-e",
        "47",
        "--xi",
        "0.01",
        "--ca",
        "0.01,-100",
        "--json",
    ]);
    assert_eq!(v["lambda"], 1.0);
    for (k, deg) in [30.0f64, 90.0, 150.0].iter().enumerate() {
        let want = cox_g(deg.to_radians(), 1.0).unwrap();
        assert_eq!(v["g"][k].as_f64().unwrap(), want);
    }
    let want = cox_theta_d(0.01, 47f64.to_radians(), 1.0, 0.01)
        .unwrap()
        .to_degrees();
    assert_eq!(v["theta_d"][0].as_f64().unwrap(), want);
    assert!(v["theta_d"][1].is_null(), "no receding angle at Ca = −100");
    fails_with(
        &["theory", "cox", "--lambda", "1", "--theta", "190"],
        "[0, 180]",
    );
    fails_with(&["theory", "cox", "--lambda", "-1", "--theta", "90"], "λ");
    fails_with(
        &[
            "theory", "cox", "--lambda", "1", "--theta", "90", "--xi", "0.1",
        ],
        "go together",
    );
}

#[test]
fn theory_huh_scriven_symmetric_wedges_do_not_move_the_interface() {
    // Equal viscosities and right angles: the reflection across the interface maps
    // the flow to minus itself, so the interface's radial speed is zero, and the
    // moving-frame sign change at β = 0 is at 90°.
    let v = json_of(&[
        "theory",
        "huh-scriven",
        "--alpha1",
        "90",
        "--alpha2",
        "90",
        "--beta",
        "0",
        "--lambda",
        "1",
        "--json",
    ]);
    assert!(v["interface_speed"]["moving"].as_f64().unwrap().abs() < 1e-14);
    let roots = v["sign_change_alpha1"]["moving"].as_array().unwrap();
    assert!(
        roots
            .iter()
            .any(|r| (r.as_f64().unwrap() - 90.0).abs() < 1e-9),
        "{roots:?}"
    );
    fails_with(
        &[
            "theory",
            "huh-scriven",
            "--alpha1",
            "190",
            "--alpha2",
            "90",
            "--beta",
            "0",
            "--lambda",
            "1",
        ],
        "α₁",
    );
}

/// The CSV row of `time` in a run's `series.csv` (rows at every frame).
fn csv_row(csv: &str, time: f64) -> std::collections::BTreeMap<String, String> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect::<std::collections::BTreeMap<_, _>>()
        })
        .find(|row| row["time"].parse::<f64>().unwrap() == time)
        .unwrap_or_else(|| panic!("no CSV row at t = {time:e}"))
}

/// The embedded default run (the reference drop, with flow and a `[wetting]`
/// section), cut to 2 frames over 0.1 t_c: every CSV row carries the wetting
/// columns, and `onsager analyze` on the run's frames gives the same junction,
/// angles and centre composition as the CSV row at each frame's time (both from the
/// same state; the VTU values round-trip). The rates are left out: the run's
/// tracker differences consecutive rows, `analyze` consecutive frames. The run's
/// final checkpoint, alone in a directory, is analysed as the final frame is, bit for
/// bit: the same f64 field values (the frame's binary arrays hold the state's bits,
/// the checkpoint too), and the frame's domain, rebuilt from its points, comes out
/// as the checkpoint's to the last bit for this domain; only the rates, which need a
/// previous frame, and the tracking flag differ.
#[test]
fn analyze_agrees_with_the_runs_csv_columns_on_its_frames() {
    let dir = temp_dir("run");
    std::fs::create_dir_all(&dir).unwrap();
    let o = onsager(&["run", "--print-default-config"]);
    assert!(o.status.success());
    let config: String = String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("t_end") {
                "t_end = 2.127e-12".to_string()
            } else if l.starts_with("vtk_frames") {
                "vtk_frames = 2".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let config_path = dir.join("run.toml");
    std::fs::write(&config_path, config).unwrap();
    let out = dir.join("out");
    let o = onsager(&[
        "run",
        "--config",
        config_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for column in [
        "tj_r",
        "tj_z",
        "theta_1",
        "theta_2",
        "theta_3",
        "theta_L",
        "base_radius",
        "contact_line_speed",
        "capillary_number",
        "x_A_centre",
        "x_B_centre",
        "x_C_centre",
    ] {
        assert!(
            header.split(',').any(|h| h == column),
            "{column} not in {header}"
        );
    }
    let v = json_of(&["analyze", out.to_str().unwrap(), "--json"]);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 3);
    for f in frames {
        let time = f["time"].as_f64().unwrap();
        let row = csv_row(&csv, time);
        let csv_value = |k: &str| row[k].parse::<f64>().unwrap_or_else(|_| panic!("{k}"));
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        let tj = f["tj"].as_array().expect("a junction at every frame");
        for (k, got) in [("tj_r", &tj[0]), ("tj_z", &tj[1])]
            .into_iter()
            .chain(["theta_1", "theta_2", "theta_3", "theta_L", "base_radius"].map(|k| (k, &f[k])))
            .chain(["x_A", "x_B", "x_C"].map(|s| (s, &f["x_centre"][s])))
        {
            let column = if k.starts_with("x_") {
                format!("{k}_centre")
            } else {
                k.to_string()
            };
            let (a, b) = (got.as_f64().unwrap(), csv_value(&column));
            assert!(
                close(a, b),
                "t = {time:e} {column}: analyze {a:e}, CSV {b:e}"
            );
        }
    }
    let only = dir.join("checkpoint_only");
    std::fs::create_dir_all(&only).unwrap();
    std::fs::copy(out.join("checkpoint.bin"), only.join("checkpoint.bin")).unwrap();
    let c = json_of(&["analyze", only.to_str().unwrap(), "--json"]);
    assert_eq!(c["source"], "checkpoints");
    assert_eq!(v["source"], "frames");
    let checkpoints = c["frames"].as_array().unwrap();
    assert_eq!(checkpoints.len(), 1);
    let (from_checkpoint, last) = (&checkpoints[0], &frames[2]);
    assert_eq!(from_checkpoint["time"], last["time"]);
    assert_eq!(from_checkpoint["tj_exact"], last["tj_exact"]);
    let number = |x: &serde_json::Value, k: &str| {
        x.as_f64()
            .unwrap_or_else(|| panic!("{k} undefined in {from_checkpoint}"))
    };
    let mut compared = 0;
    for (k, a, b) in [
        ("tj_r", &from_checkpoint["tj"][0], &last["tj"][0]),
        ("tj_z", &from_checkpoint["tj"][1], &last["tj"][1]),
        (
            "tj_residual",
            &from_checkpoint["tj_residual"],
            &last["tj_residual"],
        ),
    ]
    .into_iter()
    .chain(
        [
            "theta_1",
            "theta_2",
            "theta_3",
            "theta_L",
            "base_radius",
            "theta_apparent",
        ]
        .map(|k| (k, &from_checkpoint[k], &last[k])),
    )
    .chain(
        ["x_A", "x_B", "x_C"].map(|s| (s, &from_checkpoint["x_centre"][s], &last["x_centre"][s])),
    )
    .chain(
        ["x_A", "x_B", "x_C"].map(|s| (s, &from_checkpoint["x_near_tj"][s], &last["x_near_tj"][s])),
    )
    .chain(
        ["liquid", "solid", "vapour"]
            .map(|p| (p, &from_checkpoint["volumes"][p], &last["volumes"][p])),
    ) {
        let (a, b) = (number(a, k), number(b, k));
        assert_eq!(a, b, "{k}: checkpoint {a:e}, final frame {b:e}");
        compared += 1;
    }
    assert_eq!(compared, 18);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `[wetting]` section naming a field the model lacks, or a non-positive circle,
/// is refused before the run starts, every error at once.
#[test]
fn a_bad_wetting_section_is_refused() {
    let dir = temp_dir("bad_wetting");
    std::fs::create_dir_all(&dir).unwrap();
    let o = onsager(&["run", "--print-default-config"]);
    let config = String::from_utf8(o.stdout)
        .unwrap()
        .replace("vapour = \"phi_V\"", "vapour = \"phi_X\"")
        .replace("radius_factor = 2.0", "radius_factor = -1.0");
    let path = dir.join("bad.toml");
    std::fs::write(&path, config).unwrap();
    let out = dir.join("out");
    let args = [
        "run",
        "--config",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    fails_with(&args, "wetting.vapour: the model has no field `phi_X`");
    fails_with(&args, "wetting.radius_factor: -1 must be positive");
    assert!(!out.join("series.csv").exists(), "a CSV was written");
    let _ = std::fs::remove_dir_all(&dir);
}

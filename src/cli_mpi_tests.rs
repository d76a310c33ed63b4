//! `mpirun -n N onsager run` (feature `mpi`, Open MPI's `mpirun` on the PATH) against
//! the serial run of the same configuration, file by file: the CSV series, its
//! column descriptions and the checkpoint byte for byte, every frame (a `.pvtu` and
//! one piece per rank) read back to the serial `.vtu`'s cells and values, and
//! `onsager analyze` of both directories alike, on 2 and 3 ranks (oversubscribed on
//! a 2-core machine), for the reference model without flow (2D axisymmetric,
//! regridding every 5 steps, the wetting diagnostics in every row) and a 3D periodic
//! Cahn–Hilliard run; a checkpoint written on 2 ranks resumed on 1 and on 3 gives
//! the serial continuation. The embedded main job (with flow, its flow solves split
//! over the ranks, regridding every 5 steps) writes the serial run's files on 2 and
//! 3 ranks, and its 2-rank checkpoint resumes on 1 and on 3 as the serial run does.
//! A run with flow and the lexicographic smoother (configured, or kept by the
//! checkpoint it resumes from), and a bad configuration, are refused with one
//! message and a non-zero exit.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A scratch directory of this test (emptied first).
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("onsager_cli_mpi_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The binary with `args`, on `ranks` processes under `mpirun` (0: without it).
fn onsager(ranks: usize, args: &[&str]) -> Output {
    let bin = env!("CARGO_BIN_EXE_onsager");
    let mut cmd = if ranks == 0 {
        Command::new(bin)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["--oversubscribe", "-n", &ranks.to_string(), bin]);
        c
    };
    // Open MPI refuses to start as root (CI containers) unless told twice.
    cmd.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot start {bin} (mpirun on the PATH?): {e}"))
}

/// `onsager run` of `config` into `out` on `ranks` processes (0: serial), which
/// must succeed.
fn run(ranks: usize, model: &str, config: &Path, out: &Path, resume: Option<&Path>) {
    let mut args = vec![
        "run",
        model,
        "--config",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    if let Some(r) = resume {
        args.extend(["--resume", r.to_str().unwrap()]);
    }
    let o = onsager(ranks, &args);
    assert!(
        o.status.success(),
        "{ranks} ranks: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The file names in `dir`, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The `(time, file)` entries of the `.pvd` in `dir` (none without one).
fn pvd(dir: &Path) -> Vec<(f64, String)> {
    let path = dir.join("fields.pvd");
    if !path.exists() {
        return Vec::new();
    }
    onsager::runtime::io::vtk::read_pvd(&path).unwrap()
}

/// The pieces a `.pvtu` names.
fn pieces(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .split("<Piece Source=\"")
        .skip(1)
        .map(|s| s[..s.find('"').unwrap()].to_string())
        .collect()
}

/// `got` holds the output of the serial run in `want`: the series, its description
/// and the checkpoint byte for byte; every frame `fields_k.vtu` of `want` as the
/// same file, or, where a split run wrote it, as `fields_k.pvtu` with one piece
/// `fields_k_r.vtu` per rank whose cells, corners and values read back (`onsager
/// analyze`'s reader) equal the serial frame's; the `.pvd` listing them at the same
/// times; nothing else.
fn same_output(what: &str, want: &Path, got: &Path) {
    for n in ["series.csv", "series.json", "checkpoint.bin"] {
        let (a, b) = (
            std::fs::read(want.join(n)).unwrap(),
            std::fs::read(got.join(n)).unwrap_or_default(),
        );
        if let Some(at) = a.iter().zip(&b).position(|(x, y)| x != y) {
            panic!("{what}: {n} differs from the serial run's at byte {at}");
        }
        assert_eq!(a.len(), b.len(), "{what}: {n} has another length");
    }
    let (serial, split) = (pvd(want), pvd(got));
    assert_eq!(serial.len(), split.len(), "{what}: the frames listed");
    let mut expected = vec!["checkpoint.bin", "series.csv", "series.json"]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    if want.join("fields.pvd").exists() {
        expected.push("fields.pvd".into());
    }
    for ((t, vtu), (t_split, name)) in serial.iter().zip(&split) {
        assert_eq!(t.to_bits(), t_split.to_bits(), "{what}: the time of {name}");
        let stem = vtu.strip_suffix(".vtu").unwrap();
        expected.push(name.clone());
        if name == vtu {
            assert_eq!(
                std::fs::read(want.join(vtu)).unwrap(),
                std::fs::read(got.join(name)).unwrap(),
                "{what}: {name}"
            );
            continue;
        }
        assert_eq!(name, &format!("{stem}.pvtu"), "{what}: frame {vtu}");
        let named = pieces(&got.join(name));
        let ranks = named.len();
        assert!(ranks > 1, "{what}: {name} names {ranks} pieces");
        let per_rank: Vec<String> = (0..ranks).map(|r| format!("{stem}_{r}.vtu")).collect();
        assert_eq!(named, per_rank, "{what}: the pieces of {name}");
        expected.extend(named);
        let read = onsager::runtime::analysis::vtu_read::read_vtu;
        assert!(
            read(&want.join(vtu)).unwrap() == read(&got.join(name)).unwrap(),
            "{what}: {name} does not read back as the serial {vtu}"
        );
    }
    expected.sort();
    assert_eq!(files(got), expected, "{what}: the files written");
}

/// The reference model without flow, `steps` steps to a shortened end with frames
/// and rows on the way.
fn wetting_config(dir: &Path, steps: u64) -> PathBuf {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/dissolutive_wetting_no_flow.toml"),
    )
    .unwrap();
    let text = text
        .replace("t_end = 6.4e-11", "t_end = 1.2e-11")
        .replace(
            "dt_every = 10",
            &format!("dt_every = 10\nmax_steps = {steps}"),
        )
        .replace("vtk_frames = 6", "vtk_frames = 3")
        .replace("csv_every = 20", "csv_every = 7");
    assert!(text.contains("max_steps") && text.contains("t_end = 1.2e-11"));
    let path = dir.join(format!("wetting_{steps}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The embedded main job (the reference model with flow, axisymmetric, regridding
/// every 5 steps, the wetting diagnostics in every row) cut to `steps` steps, a row
/// every 4 and its first frame; `extra` is added to its `[flow]` section.
fn main_job_config(dir: &Path, steps: u64, extra: &str) -> PathBuf {
    let text = onsager::cli::DISSOLUTIVE_WETTING_DEFAULT
        .replace(
            "t_end = 6.38064e-11",
            &format!("max_steps = {steps}\nt_end = 6.38064e-11"),
        )
        .replace("vtk_frames = 6", "vtk_frames = 2")
        .replace("csv_every = 10", "csv_every = 4")
        .replace(
            "surface_tension = 2.98",
            &format!("surface_tension = 2.98\n{extra}"),
        );
    assert!(text.contains("max_steps") && text.contains("csv_every = 4"));
    let path = dir.join(format!("main_{steps}_{}.toml", extra.len()));
    std::fs::write(&path, text).unwrap();
    path
}

/// A spinodal Cahn–Hilliard mixture in a periodic cube (rank boundaries on every
/// face of the 2 × 2 × 2 root blocks); no frames (`onsager analyze`'s reader is
/// 2D: the 3D pieces are read back in `runtime/tests/io_vtu.rs`).
fn cahn_hilliard_3d(dir: &Path) -> PathBuf {
    let path = dir.join("ch3.toml");
    std::fs::write(
        &path,
        r#"[domain]
hi = [1.0, 1.0, 1.0]
base_cells = [16, 16, 16]
boundary = [["periodic", "periodic"], ["periodic", "periodic"], ["periodic", "periodic"]]

[mesh]
block_cells = 8

[time]
t_end = 1.0
max_steps = 8
integrator = "ssp_rk3"

[output]
vtk_frames = 0
csv_every = 2

[initial]
width = 0.05

[[initial.shapes]]
kind = "noise"
values = { c = 0.45 }
amplitude = 0.05
seed = 7
"#,
    )
    .unwrap();
    path
}

#[test]
fn split_runs_write_the_serial_runs_files() {
    let dir = scratch("split");
    for (model, config) in [
        ("dissolutive-wetting", wetting_config(&dir, 60)),
        ("cahn-hilliard", cahn_hilliard_3d(&dir)),
    ] {
        let serial = dir.join(format!("{model}_serial"));
        run(0, model, &config, &serial, None);
        for ranks in [2, 3] {
            let split = dir.join(format!("{model}_{ranks}"));
            run(ranks, model, &config, &split, None);
            same_output(&format!("{model} on {ranks} ranks"), &serial, &split);
            for (_, frame) in pvd(&split) {
                assert_eq!(pieces(&split.join(&frame)).len(), ranks, "{frame}");
            }
            if model == "dissolutive-wetting" {
                // `onsager analyze` reads the split frames as the serial ones.
                let analyze = |d: &Path| {
                    let o = onsager(0, &["analyze", d.to_str().unwrap(), "--json"]);
                    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
                    o.stdout
                };
                let serial_json = String::from_utf8(analyze(&serial)).unwrap();
                assert_eq!(
                    serial_json.matches("\"theta_L\"").count(),
                    pvd(&serial).len(),
                    "a record per frame: {serial_json}"
                );
                assert_eq!(
                    String::from_utf8(analyze(&split)).unwrap(),
                    serial_json,
                    "{ranks} ranks: onsager analyze"
                );
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run stopped at the end of `first` on 2 ranks and resumed to the end of `whole`
/// on 1 and on 3 ranks (each into a copy of the 2-rank directory under `dir`) gives
/// the serial run stopped and resumed in place: the 2-rank checkpoint is the serial
/// one byte for byte, and every resumed run writes the serial run's files (the
/// frames up to the checkpoint are the 2-rank run's).
fn restarts_across_rank_counts(what: &str, model: &str, first: &Path, whole: &Path, dir: &Path) {
    let serial = dir.join("serial_restarted");
    run(0, model, first, &serial, None);
    let checkpoint = serial.join("checkpoint.bin");
    let serial_halfway = std::fs::read(&checkpoint).unwrap();
    run(0, model, whole, &serial, Some(&checkpoint));
    let halfway = dir.join("two_ranks");
    run(2, model, first, &halfway, None);
    assert_eq!(
        std::fs::read(halfway.join("checkpoint.bin")).unwrap(),
        serial_halfway,
        "{what}: the 2-rank checkpoint is the serial one"
    );
    for ranks in [0, 3] {
        let resumed = dir.join(format!("resumed_{ranks}"));
        std::fs::create_dir_all(&resumed).unwrap();
        for n in files(&halfway) {
            std::fs::copy(halfway.join(&n), resumed.join(&n)).unwrap();
        }
        run(
            ranks,
            model,
            whole,
            &resumed,
            Some(&halfway.join("checkpoint.bin")),
        );
        same_output(
            &format!("{what} resumed on {} ranks", ranks.max(1)),
            &serial,
            &resumed,
        );
    }
}

#[test]
fn a_checkpoint_of_two_ranks_resumes_on_one_and_three() {
    let dir = scratch("resume");
    let (first, whole) = (wetting_config(&dir, 25), wetting_config(&dir, 60));
    restarts_across_rank_counts("without flow", "dissolutive-wetting", &first, &whole, &dir);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The flow solves split over 2 and 3 ranks give the serial solves' bits, so the
/// split runs of the main job write the serial run's files, across its regrids and
/// restarts on another number of ranks.
#[test]
fn coupled_runs_with_split_solves_write_the_serial_runs_files() {
    let dir = scratch("coupled");
    let model = "dissolutive-wetting";
    let (first, whole) = (main_job_config(&dir, 12, ""), main_job_config(&dir, 24, ""));
    let serial = dir.join("serial");
    run(0, model, &whole, &serial, None);
    for ranks in [2, 3] {
        let split = dir.join(format!("split_{ranks}"));
        run(ranks, model, &whole, &split, None);
        same_output(&format!("the main job on {ranks} ranks"), &serial, &split);
    }
    restarts_across_rank_counts("the main job", model, &first, &whole, &dir);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn split_runs_refuse_a_lexicographic_flow_run_and_bad_input_once() {
    let dir = scratch("refuse");
    let out = dir.join("flow");
    let lexicographic = main_job_config(&dir, 4, "smoother = \"lexicographic\"");
    // A lexicographic run's checkpoint keeps its smoother whatever the configuration
    // it resumes with says.
    let serial = dir.join("serial");
    run(0, "dissolutive-wetting", &lexicographic, &serial, None);
    let checkpoint = serial.join("checkpoint.bin");
    let default = main_job_config(&dir, 8, "");
    for (what, config, resume) in [
        ("a lexicographic flow run", &lexicographic, None),
        ("a lexicographic checkpoint", &default, Some(&checkpoint)),
    ] {
        let mut args = vec![
            "run",
            "dissolutive-wetting",
            "--config",
            config.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ];
        if let Some(r) = resume {
            args.extend(["--resume", r.to_str().unwrap()]);
        }
        let o = onsager(2, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{what} on 2 ranks started");
        assert!(
            err.contains("flow.smoother = \"lexicographic\"")
                && err.contains("equal the serial multicolour solves only")
                && err.contains("keeps its checkpoint's smoother"),
            "{what}: {err}"
        );
        assert_eq!(
            err.matches("error:").count(),
            1,
            "{what}: one message: {err}"
        );
        assert!(!out.exists(), "{what}: created the output directory");
    }
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[domain]\nhi = [1.0, 1.0]\nbogus = 3\n").unwrap();
    let o = onsager(
        3,
        &[
            "run",
            "cahn-hilliard",
            "--config",
            bad.to_str().unwrap(),
            "--out",
            dir.join("bad").to_str().unwrap(),
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a bad configuration ran");
    assert!(err.contains("unknown field `bogus`"), "{err}");
    assert_eq!(err.matches("error:").count(), 1, "one message: {err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

//! The seeded `noise` initial condition of spinodal problems: ξ uniform on
//! [−1, 1) (its first two moments), a field that depends only on the seed and the
//! cell (the same at a cell whichever level-0 block visits it, a different field
//! for another seed), the volume mean exactly the configured one after the
//! correction (Cartesian and axisymmetric, refined mesh), and a whole configured
//! run whose files are byte-identical on one and two threads.

#[path = "solver_models/mod.rs"]
mod solver_models;

use onsager_runtime::driver::initial::noise_value;
use onsager_runtime::driver::{run, RunConfig};
use onsager_runtime::solver::Simulation;
use onsager_runtime::ModelDescription;
use solver_models::CahnHilliard;

fn config(geometry: &str, max_level: u8, seed: u64) -> RunConfig {
    RunConfig::from_toml_str(&format!(
        r#"
[domain]
geometry = "{geometry}"
lo = [0.0, 0.0]
hi = [1.0, 0.5]
base_cells = [16, 8]

[mesh]
max_level = {max_level}
block_cells = 8
band = [0.3, 0.7]

[time]
t_end = 1e-6
max_steps = 6

[output]
vtk_frames = 2
csv_every = 2

[initial]
width = 0.05
[[initial.shapes]]
kind = "noise"
values = {{ c = 0.45 }}
amplitude = 0.05
seed = {seed}
"#
    ))
    .expect("a valid configuration")
}

fn model() -> CahnHilliard {
    CahnHilliard {
        w: 1.0,
        kappa: 1e-4,
        l: 1.0,
    }
}

fn initial(config: &RunConfig) -> Simulation<2, CahnHilliard> {
    let m = model();
    let info = m.info();
    config.validate(info, 2).expect("valid");
    let mut sim = Simulation::with_initial(
        m,
        config.forest::<2>().unwrap(),
        config.regrid_policy(),
        |x, out| config.initial_value(info, &x, out),
    )
    .unwrap();
    let forest = sim.forest().clone();
    config.correct_noise_means(info, &forest, sim.blocks_mut());
    sim
}

#[test]
fn xi_is_uniform_on_minus_one_to_one() {
    let n = 200_000;
    let xs: Vec<f64> = (0..n)
        .map(|i| noise_value(3, 0, &[i as i64 % 500, i as i64 / 500]))
        .collect();
    assert!(xs.iter().all(|x| (-1.0..1.0).contains(x)));
    let mean = xs.iter().sum::<f64>() / n as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
    // Uniform on [−1, 1): mean 0 ± 3σ/√n, variance 1/3 (σ of the estimate ≈ 0.3/√n).
    let sigma = (1.0f64 / 3.0).sqrt() / (n as f64).sqrt();
    assert!(mean.abs() < 3.0 * sigma, "mean {mean}");
    assert!(
        (var - 1.0 / 3.0).abs() < 3.0 * 0.3 / (n as f64).sqrt(),
        "variance {var}"
    );
    // Seed, field and every index word change the value.
    let base = noise_value(3, 0, &[7, 9]);
    for other in [
        noise_value(4, 0, &[7, 9]),
        noise_value(3, 1, &[7, 9]),
        noise_value(3, 0, &[8, 9]),
        noise_value(3, 0, &[7, 10]),
        noise_value(3, 0, &[9, 7]),
    ] {
        assert_ne!(base, other);
    }
}

#[test]
fn the_field_is_a_function_of_seed_and_cell_and_its_mean_is_exact() {
    for geometry in ["cartesian", "axisymmetric"] {
        for max_level in [0, 1] {
            let c = config(geometry, max_level, 11);
            let sim = initial(&c);
            // The configured mean, to round-off: Σ V c / Σ V = 0.45.
            let totals = sim.totals();
            let volume = onsager_runtime::solver::operators::volume_sum(sim.forest(), |_, _| 1.0);
            let mean = totals.species[0].1 / volume;
            assert!(
                (mean - 0.45).abs() <= 4.0 * f64::EPSILON * 0.45,
                "{geometry} level {max_level}: mean {mean:e}"
            );
            // The noise is there: values spread over ±amplitude around the mean.
            let values: Vec<f64> = sim
                .blocks()
                .iter()
                .flat_map(|b| {
                    sim.forest()
                        .layout()
                        .interior()
                        .iter()
                        .map(move |i| b.get(0, i))
                })
                .collect();
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            // ±a about the mean, moved by the correction, |shift| ≲ a/√(3 N) (N ≥ 128).
            let shift = 4.0 * 0.05 / (3.0f64 * 128.0).sqrt();
            assert!(
                lo >= 0.4 - shift && hi < 0.5 + shift,
                "{geometry}: [{lo}, {hi}]"
            );
            // The correction is one constant: the spread is that of ξ, nearly 2a.
            assert!(
                hi - lo < 0.1 && hi - lo > 0.095,
                "{geometry}: spread {}",
                hi - lo
            );
        }
    }
    // Same seed, same field; another seed, another field.
    let a = initial(&config("cartesian", 0, 11));
    let b = initial(&config("cartesian", 0, 11));
    let c = initial(&config("cartesian", 0, 12));
    assert_eq!(a.blocks(), b.blocks());
    assert_ne!(a.blocks(), c.blocks());
}

#[test]
fn a_noisy_run_is_byte_identical_on_one_and_two_threads() {
    let base = std::env::temp_dir().join(format!("onsager-noise-{}", std::process::id()));
    let files = |threads: usize| {
        let dir = base.join(format!("t{threads}"));
        let _ = std::fs::remove_dir_all(&dir);
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run::<2, _>(model(), &config("cartesian", 1, 5), &dir, None, |_| {}))
            .expect("the run");
        let mut names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        names.sort();
        names
            .into_iter()
            .map(|p| {
                (
                    p.file_name().unwrap().to_owned(),
                    std::fs::read(&p).unwrap(),
                )
            })
            .collect::<Vec<_>>()
    };
    let one = files(1);
    let two = files(2);
    assert!(one.len() >= 4, "frames, series, checkpoint: {}", one.len());
    assert_eq!(one, two);
    let _ = std::fs::remove_dir_all(&base);
}

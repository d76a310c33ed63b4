//! Restart and determinism: a run checkpointed halfway and restored continues bit for
//! bit (identical checkpoint bytes at the end, regridding included), and the same run
//! on 1, 2 and 4 threads gives identical bytes.

mod solver_models;

use onsager_runtime::io::checkpoint;
use onsager_runtime::mesh::Geometry;
use onsager_runtime::solver::{Integrator, RegridPolicy, Simulation, StepOptions};
use solver_models::{base_forest, unit_square, Diffusion};

const MODEL: Diffusion = Diffusion { d: 1.0 };

fn simulation() -> Simulation<2, Diffusion> {
    let base = base_forest(unit_square(Geometry::Axisymmetric, false), [16, 16], 8);
    let policy = RegridPolicy {
        max_level: 2,
        band: [0.01, 0.99],
        gradient_threshold: Some(0.02),
        buffer: 1,
    };
    let mut sim = Simulation::with_initial(MODEL, base, Some(policy), |x, out| {
        let r = (x[0] * x[0] + (x[1] - 0.4).powi(2)).sqrt();
        out[0] = 1.0 + 0.5 * (1.0 - ((r - 0.3) / 0.02).tanh());
    })
    .unwrap();
    sim.options = StepOptions {
        integrator: Integrator::SspRk3,
        cfl: 0.9,
        regrid_every: 3,
        dt_every: 4,
        ..StepOptions::default()
    };
    assert!(
        sim.forest().len() > 8,
        "several parallel tasks: {} blocks",
        sim.forest().len()
    );
    sim
}

fn advance(sim: &mut Simulation<2, Diffusion>, steps: usize) {
    for _ in 0..steps {
        sim.advance(f64::INFINITY).unwrap();
    }
}

#[test]
fn restart_continues_bit_for_bit() {
    let mut straight = simulation();
    let initial = straight.forest().leaves().to_vec();
    advance(&mut straight, 60);
    assert_ne!(
        initial.as_slice(),
        straight.forest().leaves(),
        "the run must regrid"
    );

    let mut first = simulation();
    advance(&mut first, 30);
    let dir = std::env::temp_dir().join(format!("onsager-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("half.ckpt");
    checkpoint::write(&path, &first).unwrap();
    drop(first);
    let mut resumed = checkpoint::read::<2, _>(MODEL, &path).unwrap();
    assert_eq!(resumed.step_count(), 30);
    advance(&mut resumed, 30);
    std::fs::remove_dir_all(&dir).unwrap();

    assert_eq!(straight.forest(), resumed.forest());
    assert_eq!(straight.time().to_bits(), resumed.time().to_bits());
    let interior = straight.forest().layout().interior();
    assert!(straight
        .blocks()
        .iter()
        .zip(resumed.blocks())
        .all(|(a, b)| interior
            .iter()
            .all(|c| a.get(0, c).to_bits() == b.get(0, c).to_bits())));
    assert_eq!(
        checkpoint::to_bytes(&straight),
        checkpoint::to_bytes(&resumed)
    );
}

#[test]
fn corrupt_checkpoint_is_rejected() {
    let sim = simulation();
    let mut bytes = checkpoint::to_bytes(&sim);
    let i = bytes.len() / 2;
    bytes[i] ^= 1;
    let err = checkpoint::from_bytes::<2, _>(MODEL, &bytes).err().unwrap();
    assert!(err.to_string().contains("checksum"), "{err}");
    let short = &checkpoint::to_bytes(&sim)[..100];
    assert!(checkpoint::from_bytes::<2, _>(MODEL, short).is_err());
}

#[test]
fn identical_bytes_on_one_two_and_four_threads() {
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut sim = simulation();
                advance(&mut sim, 40);
                let t = sim.totals();
                (checkpoint::to_bytes(&sim), t.free_energy.to_bits())
            })
    };
    let (one, e1) = run(1);
    for threads in [2, 4] {
        let (other, e) = run(threads);
        assert_eq!(e1, e, "energy differs between 1 and {threads} threads");
        assert!(
            one == other,
            "checkpoint bytes differ between 1 and {threads} threads"
        );
    }
}

#[test]
fn a_clipped_step_does_not_shrink_later_ones() {
    let mut sim = simulation();
    sim.options.regrid_every = 0;
    let full = sim.next_dt().unwrap();
    let clipped = sim.advance(full * 1e-3).unwrap();
    assert_eq!(clipped, full * 1e-3);
    let next = sim.advance(f64::INFINITY).unwrap();
    assert_eq!(
        next.to_bits(),
        full.to_bits(),
        "cached Δt reused, not the clipped one"
    );
}

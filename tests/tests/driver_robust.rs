//! The run configuration's path up to the first output, against any input: a seeded,
//! bounded proptest fuzz of the TOML loader, the validation and the initial state of
//! the reference model (structured values from a pool of hostile numbers, and random
//! edits of a valid configuration's text) must return a value or an error, never
//! panic, a state that passes is finite and inside the model's domain, and its
//! first steps (fixed Δt from the same pool) end in a state or an error; the
//! memory-budgeted initial forest ([`initial_state`]) against
//! `Simulation::with_initial`, its slow twin, cell for cell; the parameters' physical
//! signs read from the models' docs.

use onsager_runtime::driver::estimate::MemoryLimit;
use onsager_runtime::driver::initial::initial_state;
use onsager_runtime::driver::validate::{physical_sign, Sign};
use onsager_runtime::driver::{initial_run_state, RunConfig};
use onsager_runtime::solver::Simulation;
use onsager_runtime::Model;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

const SHORT_RUN: &str = include_str!("../fixtures/short_run.toml");

fn model() -> Box<dyn Model<2>> {
    (onsager_models::find("dissolutive-wetting").unwrap().new_2d)()
}

/// Numbers a user (or a typo) can write: NaN, infinities, signs, zero, huge, tiny,
/// fractions outside [0, 1], ordinary values.
fn hostile() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0.0".to_string()),
        Just("-1.0".to_string()),
        Just("1e300".to_string()),
        Just("-1e-300".to_string()),
        Just("1.2".to_string()),
        (-2.0f64..2.0).prop_map(|v| format!("{v:e}")),
        (1e-10f64..4e-8).prop_map(|v| format!("{v:e}")),
    ]
}

fn count() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_string()),
        Just("3".to_string()),
        Just("4".to_string()),
        Just("8".to_string()),
        Just("1000000".to_string()),
        Just("-4".to_string()),
        (0u32..40).prop_map(|v| v.to_string()),
    ]
}

/// SHORT_RUN with each of its numbers possibly replaced from the pools.
fn structured() -> impl Strategy<Value = String> {
    let numbers = [
        "16e-9, 16e-9",
        "1.1e-9",
        "5e-9",
        "0.0, 9e-9",
        "4e-9",
        "0.9",
        "0.05",
        "0.0347",
        "0.6877",
        "1e-9",
    ];
    let counts = [
        "base_cells = [4, 4]",
        "block_cells = 4",
        "max_level = 3",
        "regrid_every = 3",
    ];
    (
        proptest::collection::vec(proptest::option::weighted(0.15, hostile()), numbers.len()),
        proptest::collection::vec(proptest::option::weighted(0.15, count()), counts.len()),
        proptest::option::weighted(0.15, hostile()),
        prop_oneof![Just("forward_euler"), Just("ssp_rk2"), Just("ssp_rk3")],
        proptest::option::weighted(0.3, hostile()),
    )
        .prop_map(move |(nums, cnts, temperature, integrator, dt_fixed)| {
            let mut text = SHORT_RUN.to_string();
            for (slot, v) in numbers.iter().zip(&nums) {
                if let Some(v) = v {
                    // Two-number slots keep their shape.
                    let with = if slot.contains(',') {
                        format!("{v}, {v}")
                    } else {
                        v.clone()
                    };
                    text = text.replacen(slot, &with, 1);
                }
            }
            for (slot, v) in counts.iter().zip(&cnts) {
                if let Some(v) = v {
                    let key = slot.split(" = ").next().unwrap();
                    let with = if key == "base_cells" {
                        format!("{key} = [{v}, {v}]")
                    } else {
                        format!("{key} = {v}")
                    };
                    text = text.replacen(slot, &with, 1);
                }
            }
            let time = match dt_fixed {
                Some(dt) => format!("integrator = \"{integrator}\"\ndt_fixed = {dt}"),
                None => format!("integrator = \"{integrator}\""),
            };
            text = text.replace("integrator = \"ssp_rk2\"", &time);
            if let Some(t) = temperature {
                text = text.replace("[initial]", &format!("[params]\nT = {t}\n\n[initial]"));
            }
            text
        })
}

/// SHORT_RUN with a few random edits of its text: a range deleted or random
/// characters inserted.
fn mutated() -> impl Strategy<Value = String> {
    proptest::collection::vec((0usize..SHORT_RUN.len(), 0usize..8, "[ -~\n]{0,6}"), 1..4).prop_map(
        |edits| {
            let mut text: Vec<char> = SHORT_RUN.chars().collect();
            for (at, del, ins) in edits {
                let at = at.min(text.len());
                let end = (at + del).min(text.len());
                text.splice(at..end, ins.chars());
            }
            text.into_iter().collect()
        },
    )
}

/// The path `onsager run` takes up to its first output; `Ok` states are checked and
/// then stepped three times (a step may fail, with an error, never a panic).
fn prepare(text: &str) -> Result<(), String> {
    let config = RunConfig::from_toml_str(text).map_err(|e| e.to_string())?;
    let mut sim = initial_run_state::<2, _>(model(), &config).map_err(|e| e.to_string())?;
    sim.check_finite()
        .expect("an accepted initial state is finite");
    sim.check_domain()
        .expect("an accepted initial state is inside the domain");
    for _ in 0..3 {
        if sim.advance(config.time.t_end).is_err() {
            break;
        }
    }
    Ok(())
}

fn fuzz(strategy: impl Strategy<Value = String>, seed: u8) -> (usize, usize) {
    // Grids the fuzz makes big are refused against a small budget, quickly.
    std::env::set_var("ONSAGER_MEMORY_LIMIT_GIB", "0.05");
    let config = Config {
        cases: 96,
        failure_persistence: None,
        ..Config::default()
    };
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let accepted = std::cell::Cell::new(0);
    let refused = std::cell::Cell::new(0);
    runner
        .run(&strategy, |text| {
            match std::panic::catch_unwind(|| prepare(&text)) {
                Ok(Ok(())) => accepted.set(accepted.get() + 1),
                Ok(Err(msg)) => {
                    prop_assert!(!msg.is_empty());
                    refused.set(refused.get() + 1);
                }
                Err(_) => prop_assert!(false, "panicked on\n{text}"),
            }
            Ok(())
        })
        .unwrap();
    (accepted.get(), refused.get())
}

#[test]
fn hostile_values_in_every_slot_give_a_state_or_an_error_never_a_panic() {
    let (accepted, refused) = fuzz(structured(), 16);
    // The pools are hostile but not always: both outcomes occur.
    assert!(
        accepted > 0 && refused > 0,
        "accepted {accepted}, refused {refused}"
    );
}

#[test]
fn random_edits_of_the_text_give_a_state_or_an_error_never_a_panic() {
    let (accepted, refused) = fuzz(mutated(), 61);
    assert!(refused > 0, "accepted {accepted}, refused {refused}");
}

#[test]
fn the_budgeted_initial_forest_is_simulation_with_initial_cell_for_cell() {
    for max_level in [0u8, 1, 3] {
        let text = SHORT_RUN.replace("max_level = 3", &format!("max_level = {max_level}"));
        let config = RunConfig::from_toml_str(&text).unwrap();
        let m = model();
        let info = m.info();
        let limit = MemoryLimit {
            bytes: 1e9,
            source: "test".into(),
        };
        let initial = |x: [f64; 2], out: &mut [f64]| config.initial_value(info, &x, out);
        let (forest, blocks) = initial_state(
            info,
            config.forest::<2>().unwrap(),
            config.regrid_policy(),
            &limit,
            initial,
        )
        .unwrap();
        let twin = Simulation::with_initial(
            model(),
            config.forest::<2>().unwrap(),
            config.regrid_policy(),
            initial,
        )
        .unwrap();
        assert!(
            forest == *twin.forest(),
            "max_level {max_level}: forests differ"
        );
        assert!(forest.len() > 1 || max_level == 0);
        let interior = forest.layout().interior();
        for (a, b) in blocks.iter().zip(twin.blocks()) {
            for k in 0..info.fields.len() {
                for c in interior.iter() {
                    assert_eq!(a.get(k, c).to_bits(), b.get(k, c).to_bits());
                }
            }
        }
    }
}

#[test]
fn the_signs_physics_fixes_are_read_from_the_parameter_docs() {
    let info = model().info();
    let sign = |name: &str| physical_sign(info.params.iter().find(|p| p.name == name).unwrap());
    assert_eq!(sign("T"), Some(Sign::Positive));
    assert_eq!(sign("V_m"), Some(Sign::Positive));
    assert_eq!(sign("rho_V"), Some(Sign::Positive));
    assert_eq!(sign("eta_S"), Some(Sign::Positive));
    assert_eq!(sign("M_A_S"), Some(Sign::NonNegative));
    assert_eq!(sign("M_phiL"), Some(Sign::NonNegative));
    // Gibbs energies and barrier heights take either sign.
    assert_eq!(sign("G_A_L"), None);
    assert_eq!(sign("W_LSV"), None);
    assert_eq!(sign("eps_L2"), None);
    // Every built-in model's mobilities and viscosities are recognised.
    for entry in onsager_models::builtin() {
        let m = (entry.new_2d)();
        for p in m.info().params {
            let doc = p.doc.to_lowercase();
            if doc.contains("mobility") {
                assert_eq!(
                    physical_sign(p),
                    Some(Sign::NonNegative),
                    "{}: {}",
                    entry.name,
                    p.name
                );
            }
            if doc.contains("viscosity") {
                assert_eq!(
                    physical_sign(p),
                    Some(Sign::Positive),
                    "{}: {}",
                    entry.name,
                    p.name
                );
            }
        }
    }
}

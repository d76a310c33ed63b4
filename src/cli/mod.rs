//! The `onsager` command line over a registry of models: [`main_with`] is the
//! whole CLI (`models`, `derive`, `eval`, `interfaces`, `run`, `study`, `analyze`, `check`,
//! `theory`, `verify`, `bench`) for any list of [`ModelEntry`]s; the `onsager` binary is
//! `main_with(&builtin_models())`, and a downstream crate's binary is
//! `main_with(&[MyModel::ENTRY.named("my-model"), …])`. Each subcommand returns its
//! whole output as a string (printed only on success, so an error never leaves half
//! an output) or a [`CliError`].

pub mod analyze;
pub mod bench;
pub mod check;
pub mod derive;
pub mod eval;
pub mod fit;
pub mod interfaces;
pub mod models;
pub mod run;
pub mod study;
pub mod theory;
pub mod verdict;
pub mod verify;

use std::ffi::OsString;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::runtime::registry::ModelEntry;

/// Phase-field models from a free energy: derivation, generated kernels, runs.
#[derive(Parser, Debug)]
#[command(name = "onsager", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the models.
    Models,
    /// Print every equation derived for a model (text or LaTeX) and, with
    /// `--stats`, the operation counts of its generated kernels.
    Derive(derive::DeriveArgs),
    /// Evaluate a model's bulk energy, its derivatives, the Onsager matrix,
    /// density and viscosity at one state (gradients zero).
    Eval(eval::EvalArgs),
    /// The common-tangent equilibrium of the phases, σ of every pair from 1D
    /// equilibrium profiles, and the estimates, angles and time scales.
    Interfaces(interfaces::InterfacesArgs),
    /// Run a model on the adaptive mesh, coupled to incompressible flow when the
    /// configuration has a `[flow]` section (embedded default: the reference drop
    /// spreading on a dissolving substrate, axisymmetric, with flow).
    Run(run::RunArgs),
    /// The wetting diagnostics (triple junction, angles, base radius, contact-line
    /// speed, compositions, volumes) recomputed from a run's VTU frames.
    Analyze(analyze::AnalyzeArgs),
    /// Sharp-interface theories: Cox's dynamic angle, Huh–Scriven creeping flow.
    Theory(theory::TheoryArgs),
    /// Run validation cases against analytic solutions (`onsager verify flow`): each
    /// check's figure, criterion and pass/fail; non-zero exit if any check fails.
    Verify(verify::VerifyArgs),
    /// The studies of the reference application (spec §10): base, diffusivity,
    /// hydrodynamic, flow-near-tj; each runs its members (resumable), then writes
    /// PNG figures with their numbers as CSV and `summary.json`.
    Study(study::StudyArgs),
    /// Run a model's generated verification harness: emitted kernels against the
    /// reference twin, finite differences, the Taylor test, the Onsager fluxes
    /// and one dissipating step; non-zero exit if any check fails.
    Check(check::CheckArgs),
    /// Throughput of a model's right-hand side (`onsager bench rhs MODEL`): cells
    /// per second and the fraction of a STREAM triad measured in the same run, for
    /// the generated block sweeps and the point kernels.
    Bench(bench::BenchArgs),
}

/// The embedded default run of the reference model (spec §6, with flow).
pub const DISSOLUTIVE_WETTING_DEFAULT: &str = include_str!("dissolutive_wetting_flow.toml");

/// The built-in models (`onsager_models::builtin`), the reference model with its
/// embedded default run.
pub fn builtin_models() -> Vec<ModelEntry> {
    onsager_models::builtin()
        .iter()
        .map(|e| match e.name {
            "dissolutive-wetting" => e.with_default_config(DISSOLUTIVE_WETTING_DEFAULT),
            _ => *e,
        })
        .collect()
}

/// The whole command line over `models`, arguments from the process.
pub fn main_with(models: &[ModelEntry]) -> ExitCode {
    main_with_args(models, std::env::args_os())
}

/// [`main_with`] with the arguments given (the first is the program name): the
/// output printed on success, `error: …` on stderr and a non-zero exit otherwise.
pub fn main_with_args(
    models: &[ModelEntry],
    args: impl IntoIterator<Item = impl Into<OsString> + Clone>,
) -> ExitCode {
    let cli = Cli::parse_from(args);
    let result = match validate_registry(models) {
        Err(e) => Err(e),
        Ok(()) => match cli.command {
            Command::Models => models::run(models),
            Command::Derive(args) => derive::run(models, &args),
            Command::Eval(args) => eval::run(models, &args),
            Command::Interfaces(args) => interfaces::run(models, &args),
            Command::Run(args) => run::run(models, &args),
            Command::Study(args) => study::run(models, &args),
            Command::Analyze(args) => analyze::run(models, &args),
            Command::Theory(args) => theory::run(&args),
            Command::Verify(args) => return verdict::print_report(verify::run(&args)),
            Command::Check(args) => return verdict::print_report(check::run(models, &args)),
            Command::Bench(args) => bench::run(models, &args),
        },
    };
    match result {
        Ok(output) => {
            print!("{output}");
            ExitCode::SUCCESS
        }
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}

/// A registry whose names are unique and non-empty.
fn validate_registry(models: &[ModelEntry]) -> Result<(), CliError> {
    for (i, e) in models.iter().enumerate() {
        if e.name.is_empty() || e.name.starts_with('-') || e.name.contains(char::is_whitespace) {
            return Err(cli_error!(
                "registry: model name `{}` must be non-empty, without whitespace, not starting with `-`",
                e.name
            ));
        }
        if models[..i].iter().any(|o| o.name == e.name) {
            return Err(cli_error!(
                "registry: model name `{}` appears twice",
                e.name
            ));
        }
    }
    Ok(())
}

/// A command-line error, printed as `error: …` with a non-zero exit.
#[derive(Debug, Clone, PartialEq)]
pub struct CliError(pub String);

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CliError {}

/// Build a [`CliError`] from a format string.
macro_rules! cli_error {
    ($($arg:tt)*) => { $crate::cli::CliError(format!($($arg)*)) };
}
pub(crate) use cli_error;

/// The model of a name in `models`, or an error listing the known ones; without a
/// name, the registry's first model.
pub fn find_model<'a>(
    models: &'a [ModelEntry],
    name: Option<&str>,
) -> Result<&'a ModelEntry, CliError> {
    let known = || {
        let names: Vec<&str> = models.iter().map(|e| e.name).collect();
        if names.is_empty() {
            "(none)".to_string()
        } else {
            names.join(", ")
        }
    };
    match name {
        None => models
            .first()
            .ok_or_else(|| cli_error!("the registry has no models")),
        Some(name) => models
            .iter()
            .find(|e| e.name == name)
            .ok_or_else(|| cli_error!("unknown model `{name}`; the models are: {}", known())),
    }
}

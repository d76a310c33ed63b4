//! The `onsager` command line: list the built-in models, print what was derived
//! for one, evaluate its pointwise kernels at a state, compute its interface
//! equilibria, run it on the adaptive mesh, verify the solvers against analytic
//! solutions.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;
mod verify;

/// Phase-field models from a free energy: derivation, generated kernels, runs.
#[derive(Parser, Debug)]
#[command(name = "onsager", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the built-in models.
    Models,
    /// Print every equation derived for a model (text or LaTeX) and, with
    /// `--stats`, the operation counts of its generated kernels.
    Derive(cli::derive::DeriveArgs),
    /// Evaluate a model's bulk energy, its derivatives, the Onsager matrix,
    /// density and viscosity at one state (gradients zero).
    Eval(cli::eval::EvalArgs),
    /// The common-tangent equilibrium of the phases, σ of every pair from 1D
    /// equilibrium profiles, and the estimates, angles and time scales.
    Interfaces(cli::interfaces::InterfacesArgs),
    /// Run a model on the adaptive mesh, coupled to incompressible flow when the
    /// configuration has a `[flow]` section (embedded default: the reference drop
    /// spreading on a dissolving substrate, axisymmetric, with flow).
    Run(cli::run::RunArgs),
    /// The wetting diagnostics (triple junction, angles, base radius, contact-line
    /// speed, compositions, volumes) recomputed from a run's VTU frames.
    Analyze(cli::analyze::AnalyzeArgs),
    /// Sharp-interface theories: Cox's dynamic angle, Huh–Scriven creeping flow.
    Theory(cli::theory::TheoryArgs),
    /// Run validation cases against analytic solutions (`onsager verify flow`): each
    /// check's figure, criterion and pass/fail; non-zero exit if any check fails.
    Verify(cli::verify::VerifyArgs),
    /// Run a model's generated verification harness: emitted kernels against the
    /// reference twin, finite differences, the Taylor test, the Onsager fluxes
    /// and one dissipating step; non-zero exit if any check fails.
    Check(cli::check::CheckArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Models => cli::models::run(),
        Command::Derive(args) => cli::derive::run(&args),
        Command::Eval(args) => cli::eval::run(&args),
        Command::Interfaces(args) => cli::interfaces::run(&args),
        Command::Run(args) => cli::run::run(&args),
        Command::Analyze(args) => cli::analyze::run(&args),
        Command::Theory(args) => cli::theory::run(&args),
        Command::Verify(args) => return cli::verdict::print_report(cli::verify::run(&args)),
        Command::Check(args) => return cli::verdict::print_report(cli::check::run(&args)),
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

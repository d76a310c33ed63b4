//! The `onsager` command line: list the built-in models, print what was derived
//! for one, evaluate its pointwise kernels at a state.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Models => cli::models::run(),
        Command::Derive(args) => cli::derive::run(&args),
        Command::Eval(args) => cli::eval::run(&args),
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

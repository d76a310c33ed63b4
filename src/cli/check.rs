//! `onsager check <model> [--states N] [--seed S] [--json]`: the model's generated
//! verification harness — every emitted kernel against the reference twin of its
//! derivation, ∂f/∂ψ and ∂f/∂∇ψ against finite differences, the Taylor test of
//! δF/δψ, the fluxes against −s L ∇μ and one dissipating step — as a report or,
//! with `--json`, the report as one JSON object with its `pass` flag; the exit
//! status is non-zero when any check fails.

use clap::Args;
use onsager_runtime::harness::{Fault, KERNELS};

use super::verdict::Verdict;
use super::{cli_error, find_model, CliError};
use crate::runtime::registry::ModelEntry;

/// Arguments of `onsager check`.
#[derive(Args, Debug)]
pub struct CheckArgs {
    /// The model (`onsager models` lists them).
    pub model: String,
    /// Seeded states of the model's declared domain to compare at.
    #[arg(long, default_value_t = 200)]
    pub states: usize,
    /// Seed of the states and of the Taylor test's field.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Print the report as one JSON object (`{"pass", "model", "comparisons", "taylor", "dissipation", …}`).
    #[arg(long)]
    pub json: bool,
    /// Test hook: multiply one emitted kernel output by (1 + RELATIVE), to show
    /// that the harness fails on a wrong kernel.
    #[arg(long, hide = true, value_name = "KERNEL:INDEX:RELATIVE")]
    pub inject_fault: Option<String>,
}

/// `KERNEL:INDEX:RELATIVE`, the kernel one of the `Model` kernel names.
fn parse_fault(s: &str) -> Result<Fault, CliError> {
    let parts: Vec<&str> = s.split(':').collect();
    let [kernel, output, relative] = parts[..] else {
        return Err(cli_error!(
            "--inject-fault takes KERNEL:INDEX:RELATIVE, got `{s}`"
        ));
    };
    let kernel = KERNELS.iter().find(|k| **k == kernel).ok_or_else(|| {
        cli_error!(
            "--inject-fault: unknown kernel `{kernel}`; the kernels are {}",
            KERNELS.join(", ")
        )
    })?;
    let output = output
        .parse::<usize>()
        .map_err(|e| cli_error!("--inject-fault: output index `{output}`: {e}"))?;
    let relative = relative
        .parse::<f64>()
        .ok()
        .filter(|r| r.is_finite())
        .ok_or_else(|| cli_error!("--inject-fault: `{relative}` is not a finite number"))?;
    Ok(Fault {
        kernel,
        output,
        relative,
    })
}

/// The report of the harness of one model of the registry.
pub fn run(models: &[ModelEntry], args: &CheckArgs) -> Result<Verdict, CliError> {
    let entry = find_model(models, Some(&args.model))?;
    if args.states == 0 {
        return Err(cli_error!("--states must be at least 1"));
    }
    let fault = args.inject_fault.as_deref().map(parse_fault).transpose()?;
    let report = (entry.verify)(args.states, args.seed, fault);
    let pass = report.passed();
    let output = if args.json {
        let mut v =
            serde_json::to_value(&report).map_err(|e| cli_error!("serialising the report: {e}"))?;
        if let Some(o) = v.as_object_mut() {
            o.insert("pass".into(), serde_json::Value::Bool(pass));
        }
        // Non-finite figures (a NaN from a broken kernel) serialise as null.
        format!(
            "{}\n",
            serde_json::to_string_pretty(&v).map_err(|e| cli_error!("{e}"))?
        )
    } else {
        format!(
            "{report}\n{}\n",
            if pass {
                "every check passed"
            } else {
                "CHECK FAILED"
            }
        )
    };
    Ok(Verdict { output, pass })
}

//! `onsager verify flow`: runs the registered flow validation cases and prints each
//! check's figure against its criterion with pass or fail (or, with `--json`,
//! `{"cases": [{"name", "figure", "criterion", "pass"}, …]}`); the exit status is
//! non-zero when any check fails.

use std::fmt::Write;
use std::process::ExitCode;

use clap::builder::{PossibleValue, PossibleValuesParser};
use clap::{Args, Subcommand};

use super::{cli_error, CliError};
use crate::verify::{flow, Case, Check, Size};

/// Arguments of `onsager verify`.
#[derive(Args, Debug)]
pub struct VerifyArgs {
    /// The suite to run.
    #[command(subcommand)]
    pub suite: Suite,
}

/// The validation suites.
#[derive(Subcommand, Debug)]
pub enum Suite {
    /// The flow solver against analytic solutions.
    Flow(SuiteArgs),
}

/// Options of one suite.
#[derive(Args, Debug)]
pub struct SuiteArgs {
    /// Print `{"cases": [{"name", "figure", "criterion", "pass"}, …]}`, one entry per
    /// check, instead of a report.
    #[arg(long)]
    pub json: bool,
    /// Run only this case (repeatable); every case by default.
    #[arg(long = "case", value_name = "NAME", value_parser = flow_case_names())]
    pub cases: Vec<String>,
    /// Resolutions: the tests' (small) or finer sequences (full).
    #[arg(long, value_enum, default_value_t = Size::Full)]
    pub size: Size,
}

/// The registered flow cases as the values `--case` accepts, with their summaries.
fn flow_case_names() -> PossibleValuesParser {
    PossibleValuesParser::new(
        flow::CASES
            .iter()
            .map(|c| PossibleValue::new(c.name).help(c.summary)),
    )
}

/// The text or JSON report of the selected cases and whether every check passed.
pub struct Verdict {
    /// The whole output.
    pub output: String,
    /// Whether every check passed.
    pub pass: bool,
}

/// Run a suite and print its report; non-zero exit if a check fails or a case errs.
pub fn main(args: &VerifyArgs) -> ExitCode {
    match run(args) {
        Ok(v) => {
            print!("{}", v.output);
            if v.pass {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}

/// The report of a suite.
pub fn run(args: &VerifyArgs) -> Result<Verdict, CliError> {
    match &args.suite {
        Suite::Flow(a) => run_suite(flow::CASES, a),
    }
}

fn run_suite(registry: &[Case], args: &SuiteArgs) -> Result<Verdict, CliError> {
    // Registry order, each case once, whatever the order and repetition of `--case`
    // (whose parser admits registered names only).
    let selected: Vec<&Case> = registry
        .iter()
        .filter(|c| args.cases.is_empty() || args.cases.iter().any(|n| n == c.name))
        .collect();
    let mut text = String::new();
    let mut checks: Vec<Check> = Vec::new();
    for case in selected {
        let report = (case.run)(args.size).map_err(|e| cli_error!("case `{}`: {e}", case.name))?;
        if let Some(bad) = report.checks.iter().find(|c| !c.figure.is_finite()) {
            return Err(cli_error!(
                "case `{}`: check `{}` has a non-finite figure {}",
                case.name,
                bad.name,
                bad.figure
            ));
        }
        writeln!(text, "{}: {}", case.name, case.summary).unwrap();
        for line in &report.details {
            writeln!(text, "  {line}").unwrap();
        }
        for c in &report.checks {
            writeln!(
                text,
                "  {:<24} {:>12.4e}  {}  [{}]",
                c.name,
                c.figure,
                if c.pass { "PASS" } else { "FAIL" },
                c.criterion
            )
            .unwrap();
        }
        checks.extend(report.checks);
    }
    let failed = checks.iter().filter(|c| !c.pass).count();
    let output = if args.json {
        #[derive(serde::Serialize)]
        struct Cases<'a> {
            cases: &'a [Check],
        }
        let json = serde_json::to_string_pretty(&Cases { cases: &checks })
            .map_err(|e| cli_error!("{e}"))?;
        format!("{json}\n")
    } else {
        writeln!(
            text,
            "{} of {} checks pass{}",
            checks.len() - failed,
            checks.len(),
            if failed == 0 { "" } else { "; FAILED" }
        )
        .unwrap();
        text
    };
    Ok(Verdict {
        output,
        pass: failed == 0,
    })
}

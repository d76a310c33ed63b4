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
pub fn print_report(args: &VerifyArgs) -> ExitCode {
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

#[cfg(test)]
mod tests {
    //! The verdict of a suite against registries of cases with known outcomes.

    use super::*;
    use crate::verify::CaseReport;

    fn check(name: &str, figure: f64, pass: bool) -> Check {
        Check {
            name: name.to_string(),
            figure,
            criterion: "figure ≤ 1e-3".to_string(),
            pass,
        }
    }

    fn one_fails(_: Size) -> Result<CaseReport, String> {
        Ok(CaseReport {
            checks: vec![check("met", 1e-4, true), check("missed", 2e-3, false)],
            details: vec!["n = 8: 2e-3".to_string()],
        })
    }

    fn all_pass(_: Size) -> Result<CaseReport, String> {
        Ok(CaseReport {
            checks: vec![check("met", 1e-4, true)],
            details: Vec::new(),
        })
    }

    fn errs(_: Size) -> Result<CaseReport, String> {
        Err("the solve did not converge".to_string())
    }

    fn not_finite(_: Size) -> Result<CaseReport, String> {
        Ok(CaseReport {
            checks: vec![check("nan", f64::NAN, false)],
            details: Vec::new(),
        })
    }

    const fn case(name: &'static str, run: fn(Size) -> Result<CaseReport, String>) -> Case {
        Case {
            name,
            summary: "a case with a known outcome",
            run,
        }
    }

    fn args(json: bool, cases: &[&str]) -> SuiteArgs {
        SuiteArgs {
            json,
            cases: cases.iter().map(|c| c.to_string()).collect(),
            size: Size::Small,
        }
    }

    #[test]
    fn a_failed_check_fails_the_verdict_and_is_still_reported() {
        let registry = [case("good", all_pass), case("bad", one_fails)];
        let v = run_suite(&registry, &args(true, &[])).unwrap();
        assert!(!v.pass);
        let json: serde_json::Value = serde_json::from_str(&v.output).unwrap();
        let passes: Vec<(&str, bool)> = json["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| (c["name"].as_str().unwrap(), c["pass"].as_bool().unwrap()))
            .collect();
        assert_eq!(passes, [("met", true), ("met", true), ("missed", false)]);

        let v = run_suite(&registry, &args(false, &[])).unwrap();
        assert!(!v.pass);
        assert!(v.output.contains("FAIL  [figure ≤ 1e-3]"), "{}", v.output);
        assert!(
            v.output.ends_with("2 of 3 checks pass; FAILED\n"),
            "{}",
            v.output
        );

        let v = run_suite(&registry, &args(false, &["good"])).unwrap();
        assert!(v.pass);
        assert!(v.output.ends_with("1 of 1 checks pass\n"), "{}", v.output);
    }

    #[test]
    fn a_case_error_or_a_non_finite_figure_is_an_error_naming_the_case() {
        let registry = [case("good", all_pass), case("diverged", errs)];
        let e = run_suite(&registry, &args(true, &[])).err().unwrap();
        assert_eq!(e.0, "case `diverged`: the solve did not converge");
        let registry = [case("blown", not_finite)];
        let e = run_suite(&registry, &args(true, &[])).err().unwrap();
        assert!(e
            .0
            .starts_with("case `blown`: check `nan` has a non-finite figure"));
    }
}

//! `onsager verify flow`: runs the registered flow validation cases and prints each
//! check's figure against its criterion with pass or fail (or, with `--json`,
//! `{"cases": [{"name", "figure", "criterion", "pass", "judged"}, …]}`); the exit
//! status is non-zero when any judged check fails. At `--size small` the cases judged
//! at full size only (the dynamic benchmarks) run and report their figures labelled
//! not judged, and do not decide the exit status. The selected cases run side by side
//! on rayon's pool and are reported in registry order.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Args, Subcommand};
use rayon::prelude::*;
use std::fmt::Write;

use super::verdict::Verdict;
use super::{cli_error, CliError};
use crate::verify::{flow, Case, CaseReport, Check, Options, Size};
use onsager_runtime::flow::coupled::Splitting;
use onsager_runtime::flow::timestep::CapillaryLimit;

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
    /// The capillary criterion of the step of the cases with surface tension:
    /// `brackbill` (the published bands' runs) or `galusinski_vigneaux`.
    #[arg(long, value_name = "CRITERION", default_value = "brackbill",
          value_parser = capillary_limits())]
    pub capillary_limit: CapillaryLimit,
    /// The coupled step's splitting in the cases with surface tension: `lie` (the
    /// published bands' runs) or `second_order`.
    #[arg(long, value_name = "SPLITTING", default_value = "lie",
          value_parser = splittings())]
    pub splitting: Splitting,
}

/// The splittings by their configuration names.
fn splittings() -> impl TypedValueParser<Value = Splitting> {
    PossibleValuesParser::new(Splitting::ALL.map(Splitting::name)).map(|name| {
        *Splitting::ALL
            .iter()
            .find(|s| s.name() == name)
            .expect("the parser admits the splittings' names only")
    })
}

/// The capillary criteria by their configuration names.
fn capillary_limits() -> impl TypedValueParser<Value = CapillaryLimit> {
    PossibleValuesParser::new(CapillaryLimit::ALL.map(CapillaryLimit::name)).map(|name| {
        *CapillaryLimit::ALL
            .iter()
            .find(|c| c.name() == name)
            .expect("the parser admits the criteria's names only")
    })
}

impl SuiteArgs {
    /// The cases' options.
    fn options(&self) -> Options {
        Options {
            size: self.size,
            capillary: self.capillary_limit,
            splitting: self.splitting,
        }
    }
}

/// The registered flow cases as the values `--case` accepts, with their summaries.
fn flow_case_names() -> PossibleValuesParser {
    PossibleValuesParser::new(
        flow::CASES
            .iter()
            .map(|c| PossibleValue::new(c.name).help(c.summary)),
    )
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
    // The cases side by side on the pool's threads (each is mostly serial; their
    // figures do not depend on the thread count), reported in registry order.
    let reports: Vec<Result<CaseReport, String>> = selected
        .par_iter()
        .map(|case| (case.run)(args.options()))
        .collect();
    let mut text = String::new();
    // Every check with whether it is judged at this size.
    let mut checks: Vec<(Check, bool)> = Vec::new();
    let mut unjudged_cases = Vec::new();
    for (case, report) in selected.into_iter().zip(reports) {
        let report = report.map_err(|e| cli_error!("case `{}`: {e}", case.name))?;
        if let Some(bad) = report.checks.iter().find(|c| !c.figure.is_finite()) {
            return Err(cli_error!(
                "case `{}`: check `{}` has a non-finite figure {}",
                case.name,
                bad.name,
                bad.figure
            ));
        }
        let judged = case.judged_at(args.size);
        if judged {
            writeln!(text, "{}: {}", case.name, case.summary).unwrap();
        } else {
            unjudged_cases.push(case.name);
            writeln!(
                text,
                "{}: {} (judged at --size full only: its figures at this size are reported, \
                 not judged)",
                case.name, case.summary
            )
            .unwrap();
        }
        for line in &report.details {
            writeln!(text, "  {line}").unwrap();
        }
        for c in &report.checks {
            let verdict = match (judged, c.pass) {
                (true, true) => "PASS",
                (true, false) => "FAIL",
                (false, true) => "pass (not judged)",
                (false, false) => "fail (not judged)",
            };
            writeln!(
                text,
                "  {:<24} {:>12.4e}  {verdict}  [{}]",
                c.name, c.figure, c.criterion
            )
            .unwrap();
        }
        checks.extend(report.checks.into_iter().map(|c| (c, judged)));
    }
    let judged = checks.iter().filter(|(_, j)| *j).count();
    let failed = checks.iter().filter(|(c, j)| *j && !c.pass).count();
    let output = if args.json {
        #[derive(serde::Serialize)]
        struct Entry<'a> {
            #[serde(flatten)]
            check: &'a Check,
            judged: bool,
        }
        #[derive(serde::Serialize)]
        struct Cases<'a> {
            cases: Vec<Entry<'a>>,
        }
        let cases = checks
            .iter()
            .map(|(check, judged)| Entry {
                check,
                judged: *judged,
            })
            .collect();
        let json = serde_json::to_string_pretty(&Cases { cases }).map_err(|e| cli_error!("{e}"))?;
        format!("{json}\n")
    } else {
        write!(
            text,
            "{} of {judged} judged checks pass{}",
            judged - failed,
            if failed == 0 { "" } else { "; FAILED" }
        )
        .unwrap();
        if !unjudged_cases.is_empty() {
            write!(
                text,
                " ({} checks of {} not judged at this size: run --size full to judge them)",
                checks.len() - judged,
                unjudged_cases.join(", ")
            )
            .unwrap();
        }
        text.push('\n');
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

    fn check(name: &str, figure: f64, pass: bool) -> Check {
        Check {
            name: name.to_string(),
            figure,
            criterion: "figure ≤ 1e-3".to_string(),
            pass,
        }
    }

    fn one_fails(_: Options) -> Result<CaseReport, String> {
        Ok(CaseReport {
            checks: vec![check("met", 1e-4, true), check("missed", 2e-3, false)],
            details: vec!["n = 8: 2e-3".to_string()],
        })
    }

    fn all_pass(_: Options) -> Result<CaseReport, String> {
        Ok(CaseReport {
            checks: vec![check("met", 1e-4, true)],
            details: Vec::new(),
        })
    }

    fn errs(_: Options) -> Result<CaseReport, String> {
        Err("the solve did not converge".to_string())
    }

    fn not_finite(_: Options) -> Result<CaseReport, String> {
        Ok(CaseReport {
            checks: vec![check("nan", f64::NAN, false)],
            details: Vec::new(),
        })
    }

    const fn case(name: &'static str, run: fn(Options) -> Result<CaseReport, String>) -> Case {
        Case {
            name,
            summary: "a case with a known outcome",
            run,
            judged_small: true,
        }
    }

    fn args(json: bool, cases: &[&str]) -> SuiteArgs {
        SuiteArgs {
            json,
            cases: cases.iter().map(|c| c.to_string()).collect(),
            size: Size::Small,
            capillary_limit: CapillaryLimit::Brackbill,
            splitting: Splitting::Lie,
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
            v.output.ends_with("2 of 3 judged checks pass; FAILED\n"),
            "{}",
            v.output
        );

        let v = run_suite(&registry, &args(false, &["good"])).unwrap();
        assert!(v.pass);
        assert!(
            v.output.ends_with("1 of 1 judged checks pass\n"),
            "{}",
            v.output
        );
    }

    #[test]
    fn a_case_judged_at_full_size_only_is_labelled_and_does_not_decide_at_small_size() {
        let full_only = Case {
            judged_small: false,
            ..case("dynamic", one_fails)
        };
        let registry = [case("good", all_pass), full_only];
        let v = run_suite(&registry, &args(false, &[])).unwrap();
        assert!(v.pass, "{}", v.output);
        assert!(v
            .output
            .contains("dynamic: a case with a known outcome (judged at --size full only"));
        assert!(v.output.contains("fail (not judged)"), "{}", v.output);
        assert!(
            v.output.ends_with(
                "1 of 1 judged checks pass (2 checks of dynamic not judged at this size: run \
                 --size full to judge them)\n"
            ),
            "{}",
            v.output
        );
        let v = run_suite(&registry, &args(true, &[])).unwrap();
        let json: serde_json::Value = serde_json::from_str(&v.output).unwrap();
        let judged: Vec<bool> = json["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["judged"].as_bool().unwrap())
            .collect();
        assert_eq!(judged, [true, false, false]);
        // At full size the same case decides.
        let full = SuiteArgs {
            size: Size::Full,
            ..args(false, &[])
        };
        assert!(!run_suite(&registry, &full).unwrap().pass);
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

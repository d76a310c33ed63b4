//! The report and exit status of the commands that judge something (`onsager verify`,
//! `onsager check`): the whole report printed on stdout, exit 0 when every judged
//! check passed and non-zero otherwise; an error (a case or harness that could not
//! run) printed as `error: …` on stderr with a non-zero exit and no report.

use std::process::ExitCode;

use super::CliError;

/// A report and whether every judged check passed.
pub struct Verdict {
    /// The whole output.
    pub output: String,
    /// Whether every judged check passed.
    pub pass: bool,
}

/// Print the report of `result` and give its exit status.
pub fn print_report(result: Result<Verdict, CliError>) -> ExitCode {
    match result {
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

#[cfg(test)]
mod tests {
    //! The exit status of a verdict: what `.ci/run` relies on to fail on a failing
    //! `onsager verify flow` case (the verdict of a registry with a failing case is
    //! tested in `verify`).

    use super::*;

    fn verdict(pass: bool) -> Result<Verdict, CliError> {
        Ok(Verdict {
            output: String::new(),
            pass,
        })
    }

    #[test]
    fn a_failed_check_or_an_error_exits_non_zero() {
        assert_eq!(print_report(verdict(true)), ExitCode::SUCCESS);
        assert_eq!(print_report(verdict(false)), ExitCode::FAILURE);
        assert_eq!(
            print_report(Err(CliError("the solve did not converge".to_string()))),
            ExitCode::FAILURE
        );
    }
}

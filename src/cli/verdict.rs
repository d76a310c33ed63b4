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

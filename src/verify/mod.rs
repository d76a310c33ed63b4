//! Validation cases: problems with a known answer solved by the runtime, each
//! reported as figures (an error or an observed order of convergence) against the
//! criteria of the validation issue, at test size or at full size.
//!
//! A case is registered in its suite's `CASES` list (e.g. [`flow::CASES`]) with a
//! name, a one-line summary and a function from the [`Size`] to its [`CaseReport`];
//! the command line lists, selects and runs exactly the registered cases. A case
//! whose criteria hold only at its reference resolution is judged at full size only
//! ([`Case::judged_small`]).

pub mod dynamics;
pub mod flow;
pub mod two_phase;

use onsager_runtime::flow::coupled::Splitting;
use onsager_runtime::flow::timestep::CapillaryLimit;

/// How large the resolutions of a case are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Size {
    /// The sizes of the tests (seconds per case).
    Small,
    /// Finer sequences of resolutions (up to a minute or two per case).
    Full,
}

/// How the cases run: their resolutions, and the capillary criterion of the step and
/// the splitting of the coupled step of those with surface tension (`static_drop`,
/// `adapted_vs_uniform`'s drop, `drop_oscillation`, `rising_bubble`), Brackbill's and
/// Lie's unless asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// The resolutions.
    pub size: Size,
    /// The capillary criterion.
    pub capillary: CapillaryLimit,
    /// The coupled step's splitting.
    pub splitting: Splitting,
}

/// One figure against its criterion.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Check {
    /// What is checked, e.g. `poiseuille_pipe_order`.
    pub name: String,
    /// The measured figure.
    pub figure: f64,
    /// The criterion the figure must meet, in words and numbers.
    pub criterion: String,
    /// Whether the figure meets the criterion.
    pub pass: bool,
}

/// What one case found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CaseReport {
    /// Its checks, in a fixed order.
    pub checks: Vec<Check>,
    /// The intermediate figures (per resolution), one line each, for the text report.
    pub details: Vec<String>,
}

/// A registered validation case.
#[derive(Clone, Copy, Debug)]
pub struct Case {
    /// Its name on the command line.
    pub name: &'static str,
    /// What it solves and against what, in one line.
    pub summary: &'static str,
    /// Solve it at a size; an error when a solve fails (e.g. the Krylov solver does
    /// not reach its tolerance), which is not a figure.
    pub run: fn(Options) -> Result<CaseReport, String>,
    /// Whether its criteria are judged at [`Size::Small`] too; a case judged at
    /// [`Size::Full`] only (a dynamic benchmark whose criteria hold at its reference
    /// resolution) still runs and reports its figures at the small size, labelled
    /// not judged, and does not decide the verdict there.
    pub judged_small: bool,
}

impl Case {
    /// Whether its checks decide the verdict at `size`.
    pub fn judged_at(&self, size: Size) -> bool {
        match size {
            Size::Small => self.judged_small,
            Size::Full => true,
        }
    }
}

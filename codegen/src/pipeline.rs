//! The compile pipeline: a model's kernels, as lists of output expressions, through
//! one shared e-graph, extraction, and per-kernel common-subexpression elimination
//! into straight-line programs whose quotients by a common divisor share one
//! reciprocal, negated products with a common factor one negation, and whose
//! sums and products regroup onto values computed anyway, and whose statements that
//! do not wait on a library call come first, with operation counts and pass timings.

use std::fmt;
use std::time::{Duration, Instant};

use crate::bundle::Bundle;
use crate::cost::{dag_cost, op_count, tree_cost};
use crate::cse::{straight_line, Program};
use crate::expr::Expr;
use crate::negation::share_negations;
use crate::reassociate::reassociate_onto_shared;
use crate::reciprocal::share_reciprocals;
use crate::schedule::library_calls_last;
use crate::simplify::{simplify_assuming, Assumptions, Limits, SimplifyError, SimplifyReport};

/// Operation counts of one kernel through the passes. Weighted counts use the cost
/// model ([`crate::cost`]); `ops_derived` and `ops_simplified` count every use of a
/// subterm (tree cost), `ops_emitted` counts each statement of the program once.
#[derive(Clone, Debug, PartialEq)]
pub struct KernelStats {
    /// Kernel name.
    pub name: String,
    /// Weighted cost of the derived expressions as trees.
    pub ops_derived: f64,
    /// Weighted cost of the derived expressions with shared subterms once (what CSE
    /// alone, without simplification, would emit).
    pub ops_derived_cse: f64,
    /// Weighted cost after simplification, as trees.
    pub ops_simplified: f64,
    /// Weighted cost of the emitted straight-line program.
    pub ops_emitted: f64,
    /// Unweighted operation count of the derived trees.
    pub count_derived: usize,
    /// Unweighted operation count of the emitted program (its statements).
    pub count_emitted: usize,
}

/// A compiled bundle.
#[derive(Clone, Debug)]
pub struct Compiled {
    /// One program per kernel, in input order.
    pub programs: Vec<(String, Program)>,
    /// Operation counts per kernel, in input order.
    pub stats: Vec<KernelStats>,
    /// Wall time of each pass (`simplify`, `cse`).
    pub timings: Vec<(String, Duration)>,
    /// What the e-graph run did.
    pub simplify_report: SimplifyReport,
}

/// Why compilation failed.
#[derive(Clone, Debug, PartialEq)]
pub enum PipelineError {
    /// The simplifier failed.
    Simplify(SimplifyError),
}

impl fmt::Display for PipelineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PipelineError::Simplify(e) => write!(f, "simplification: {e}"),
        }
    }
}

impl std::error::Error for PipelineError {}

impl From<SimplifyError> for PipelineError {
    fn from(e: SimplifyError) -> Self {
        PipelineError::Simplify(e)
    }
}

/// Simplify all kernels in one e-graph (so subterms shared between kernels are
/// simplified once and extracted alike), then eliminate common subexpressions
/// within each kernel.
pub fn compile(
    kernels: &[(String, Vec<Expr>)],
    limits: &Limits,
) -> Result<Compiled, PipelineError> {
    compile_assuming(kernels, limits, &Assumptions::default())
}

/// [`compile`] with facts the caller guarantees (see [`Assumptions`]).
pub fn compile_assuming(
    kernels: &[(String, Vec<Expr>)],
    limits: &Limits,
    assumptions: &Assumptions,
) -> Result<Compiled, PipelineError> {
    let roots: Vec<Expr> = kernels
        .iter()
        .flat_map(|(_, outs)| outs.iter().cloned())
        .collect();

    let t = Instant::now();
    let simplified = simplify_assuming(&roots, limits, assumptions)?;
    let t_simplify = t.elapsed();

    let t = Instant::now();
    let mut programs = Vec::with_capacity(kernels.len());
    let mut offset = 0;
    for (name, outs) in kernels {
        let exprs = &simplified.exprs[offset..offset + outs.len()];
        offset += outs.len();
        let program = share_negations(&share_reciprocals(&straight_line(exprs)));
        let program = reassociate_onto_shared(&program);
        programs.push((name.clone(), library_calls_last(&program)));
    }
    let t_cse = t.elapsed();

    let mut stats = Vec::with_capacity(kernels.len());
    let mut offset = 0;
    for ((name, outs), (_, program)) in kernels.iter().zip(&programs) {
        let simp = &simplified.exprs[offset..offset + outs.len()];
        offset += outs.len();
        stats.push(KernelStats {
            name: name.clone(),
            ops_derived: outs.iter().map(tree_cost).sum(),
            ops_derived_cse: dag_cost(outs),
            ops_simplified: simp.iter().map(tree_cost).sum(),
            ops_emitted: program.cost(),
            count_derived: outs.iter().map(op_count).sum(),
            count_emitted: program.op_count(),
        });
    }

    Ok(Compiled {
        programs,
        stats,
        timings: vec![("simplify".into(), t_simplify), ("cse".into(), t_cse)],
        simplify_report: simplified.report,
    })
}

/// [`compile`] over a derived bundle's kernels, in bundle order.
pub fn compile_bundle(bundle: &Bundle, limits: &Limits) -> Result<Compiled, PipelineError> {
    compile_bundle_assuming(bundle, limits, &Assumptions::default())
}

/// [`compile_bundle`] with facts the caller guarantees (see [`Assumptions`]).
pub fn compile_bundle_assuming(
    bundle: &Bundle,
    limits: &Limits,
    assumptions: &Assumptions,
) -> Result<Compiled, PipelineError> {
    let kernels: Vec<(String, Vec<Expr>)> = bundle
        .kernels
        .iter()
        .map(|k| (k.name.to_string(), k.outputs.clone()))
        .collect();
    compile_assuming(&kernels, limits, assumptions)
}

//! The domain of a model's partial operations: every `ln` argument and
//! real-power base must be > 0, every `√` argument ≥ 0 and every divisor ≠ 0
//! (under the `if` guards that select them). From these conditions come the
//! facts the simplifier may assume (the unguarded positivity conditions, in the
//! independent fields) and the body of the generated `check_domain`.

use proc_macro2::TokenStream;
use quote::quote;

use super::expand::{cmp_tokens, tree_tokens, Leaves};
use crate::constraint::eliminate_dependents;
use crate::expr::Expr;
use crate::model::ModelSpec;
use crate::print;
use crate::simplify::Assumptions;
use crate::soundness::{checked_expressions, conditions, Need};

/// What `check_domain` requires everywhere, as facts for the simplifier: every
/// `ln` argument and real-power base outside any `if` is > 0, written in the
/// independent fields as the kernels are. The kernels are specified only inside
/// that domain: outside it the derived kernels are NaN or ±∞ wherever they
/// evaluate the `ln` or power, while a kernel simplified with these facts (e.g.
/// `x · (1/x) → 1`) may be finite there, so a state outside the domain is
/// `check_domain`'s to report.
pub(crate) fn domain_assumptions(spec: &ModelSpec) -> Assumptions {
    let mut all = Vec::new();
    for (e, _) in checked_expressions(spec) {
        conditions(&e, &[], &mut all);
    }
    let mut positive: Vec<Expr> = Vec::new();
    for c in all {
        let unguarded_positive = c.guards.is_empty()
            && match c.need {
                Need::Positive => true,
                Need::NonNegative | Need::NonZero => false,
            };
        if !unguarded_positive {
            continue;
        }
        // A dependent field the constraints cannot express is left to the
        // derivation, which reports it; it simply gives no fact here.
        if let Ok(arg) = eliminate_dependents(&c.arg, spec) {
            if !positive.contains(&arg) {
                positive.push(arg);
            }
        }
    }
    Assumptions { positive }
}

/// The body of `check_domain`: every condition, each once, in order.
pub(super) fn domain_check(spec: &ModelSpec) -> TokenStream {
    let leaves = Leaves::new(spec);
    let mut all = Vec::new();
    for (e, _) in checked_expressions(spec) {
        conditions(&e, &[], &mut all);
    }
    let mut seen: Vec<String> = Vec::new();
    let mut body = TokenStream::new();
    for c in all {
        let arg_text = print::text(&c.arg);
        let guard_text: Vec<String> = c
            .guards
            .iter()
            .map(|(cmp, l, r, h)| format!("{h}:{cmp:?}:{}:{}", print::text(l), print::text(r)))
            .collect();
        let key = format!("{:?}|{}|{arg_text}", guard_text, c.operation);
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        let (requirement, ok) = match c.need {
            Need::Positive => (format!("{arg_text} > 0"), quote!(v > 0.0)),
            Need::NonNegative => (format!("{arg_text} ≥ 0"), quote!(v >= 0.0)),
            Need::NonZero => (format!("{arg_text} ≠ 0"), quote!(v != 0.0)),
        };
        let operation = &c.operation;
        let arg = tree_tokens(&c.arg, &leaves);
        let mut check = quote! {
            let v: f64 = #arg;
            if !(#ok) {
                return ::core::result::Result::Err(::onsager::__private::DomainError {
                    operation: #operation,
                    requirement: #requirement,
                    argument: #arg_text,
                    value: v,
                });
            }
        };
        for (cmp, l, r, holds) in c.guards.iter().rev() {
            let cond = cmp_tokens(*cmp, tree_tokens(l, &leaves), tree_tokens(r, &leaves));
            check = if *holds {
                quote!(if #cond { #check })
            } else {
                quote!(if !(#cond) { #check })
            };
        }
        body.extend(quote!({ #check }));
    }
    body
}

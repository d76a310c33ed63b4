//! Lowering of a parsed `model!` body to a [`ModelSpec`] in `dim` dimensions:
//! names resolved to parameters and fields, helpers inlined, vectors expanded into
//! their components (∇ψ of a dependent field through its constraint,
//! ∇ψ_dep = Σ c_k ∇ψ_k), and every malformed construct reported as a
//! `syn::Error` on the user's token, all errors of a model at once. The
//! expressions are lowered in `lower/expression.rs`, the items in
//! `lower/items.rs` and the evolution laws in `lower/laws.rs`; this file holds
//! their shared state and the entry points.

use std::collections::HashMap;

use proc_macro2::Span;
use syn::spanned::Spanned;
use syn::{BinOp, Expr as SynExpr, Ident, Lit, UnOp, Visibility};

use super::syntax::{EnergyPart, FieldItemKind, FlowPart, ItemKind, ModelAst};
use crate::expr::{name, BinaryOp, Cmp, Expr, Node, UnaryOp};
use crate::interp::{apply_binary, apply_unary};
use crate::model::{
    Evolution, FieldDecl, FieldKind, Flow, LinearConstraint, Mobility, ModelSpec, ParamDecl,
};
use crate::soundness::{Domain, FieldDomain, Interval};

/// A model lowered in one dimension, with what the expansion needs besides the spec.
#[derive(Clone)]
pub struct Lowered {
    /// The symbolic declaration the passes consume.
    pub spec: ModelSpec,
    /// Visibility of the generated type.
    pub vis: Visibility,
    /// The generated type's name.
    pub ident: Ident,
    /// The doc comment of the `struct` item.
    pub description: String,
    /// Where each part of the model was written, for errors found after lowering.
    pub sites: Sites,
    /// The declared domain of the fields (those declared with `in …`).
    pub domain: Domain,
    /// The user's tokens of partial operations (`ln`, `sqrt`, `pow`, the divisor
    /// of `/`) and of mobilities and rate factors, keyed by the expression they
    /// lowered to, so that the soundness checks report on them.
    pub anchors: Vec<(Expr, Span)>,
}

/// The tokens naming each part of a model (errors of the later passes go there).
#[derive(Clone)]
pub struct Sites {
    /// `bulk` of `energy bulk`.
    pub bulk: Span,
    /// `gradient` of `energy gradient`, if declared.
    pub gradient: Option<Span>,
    /// The `density` keyword, if declared.
    pub density: Option<Span>,
    /// The `viscosity` keyword, if declared.
    pub viscosity: Option<Span>,
    /// The `evolve` keyword of the law of each field.
    pub evolve: Vec<(String, Span)>,
    /// The declaration of each field and parameter.
    pub decls: Vec<(String, Span)>,
}

/// A lowered value: a scalar or the components of a vector.
#[derive(Clone, Debug)]
enum Val {
    Scalar(Expr),
    Vector(Vec<Expr>),
}

/// One-argument built-in functions (also accepted as methods `x.ln()`).
const UNARY_BUILTINS: [(&str, UnaryOp); 7] = [
    ("ln", UnaryOp::Ln),
    ("exp", UnaryOp::Exp),
    ("sqrt", UnaryOp::Sqrt),
    ("tanh", UnaryOp::Tanh),
    ("abs", UnaryOp::Abs),
    ("sin", UnaryOp::Sin),
    ("cos", UnaryOp::Cos),
];

/// Every built-in function name with its arity.
const BUILTINS: [(&str, usize); 17] = [
    ("ln", 1),
    ("exp", 1),
    ("sqrt", 1),
    ("tanh", 1),
    ("abs", 1),
    ("sin", 1),
    ("cos", 1),
    ("min", 2),
    ("max", 2),
    ("pow", 2),
    ("atan2", 2),
    ("powi", 2),
    ("grad", 1),
    ("dot", 2),
    ("norm_sq", 1),
    ("coord", 1),
    ("powf", 2),
];

/// Names of evolution laws and mobility constructions (only valid in `evolve`).
const LAWS: [&str; 5] = [
    "allen_cahn",
    "onsager",
    "diffusion",
    "cahn_hilliard",
    "substitutional",
];

/// The prefix of the potentials' names, reserved by the passes.
const RESERVED_PREFIX: &str = "mu_";

/// What a global (order-independent) name denotes.
#[derive(Clone)]
enum Global {
    Param,
    Field(FieldItemKind),
    Dependent,
}

/// A helper function, inlined at every call.
#[derive(Clone)]
struct HelperFn {
    args: Vec<String>,
    body: SynExpr,
    /// Number of locals (lets and fns) visible in its body.
    visible: usize,
}

/// A `let` binding or a helper, visible to the items after it.
#[derive(Clone)]
enum Local {
    Let(Option<Val>),
    /// Boxed: a helper's body is far larger than a binding.
    Fn(Box<HelperFn>),
}

/// The scope an expression is lowered in.
#[derive(Clone, Copy)]
struct Scope<'s> {
    /// Helper arguments bound at an inlined call.
    args: &'s [(String, Val)],
    /// How many locals, in declaration order, are visible.
    visible: usize,
    /// Inside a parameter default: only earlier parameters and constants.
    const_params: Option<usize>,
}

struct Lowerer {
    dim: usize,
    errors: Vec<syn::Error>,
    /// While > 0, errors are dropped (a helper body already checked at its declaration).
    mute: usize,
    globals: HashMap<String, Global>,
    /// Parameters in declaration order with their evaluated defaults.
    param_order: Vec<String>,
    param_values: HashMap<String, f64>,
    /// Dependent fields' constraints over independent fields.
    constraints: HashMap<String, LinearConstraint>,
    /// Lets and helpers in declaration order.
    local_names: Vec<String>,
    locals: Vec<Local>,
    /// Every let and helper of the model, for "used before its declaration".
    all_locals: Vec<String>,
    /// See [`Lowered::anchors`].
    anchors: Vec<(Expr, Span)>,
}

fn err(span: Span, msg: impl std::fmt::Display) -> syn::Error {
    syn::Error::new(span, msg)
}

/// Strip parentheses and invisible groups.
fn strip(e: &SynExpr) -> &SynExpr {
    match e {
        SynExpr::Paren(p) => strip(&p.expr),
        SynExpr::Group(g) => strip(&g.expr),
        other => other,
    }
}

/// The single identifier of a path expression, if it is one.
fn path_ident(e: &SynExpr) -> Option<&Ident> {
    match strip(e) {
        SynExpr::Path(p) if p.qself.is_none() && p.attrs.is_empty() => p.path.get_ident(),
        _ => None,
    }
}

/// A numeric literal's value (integers become f64).
fn lit_value(lit: &Lit) -> syn::Result<f64> {
    match lit {
        Lit::Int(i) => i
            .base10_digits()
            .parse::<f64>()
            .map_err(|e| err(i.span(), e)),
        Lit::Float(f) => f
            .base10_digits()
            .parse::<f64>()
            .map_err(|e| err(f.span(), e)),
        other => Err(err(other.span(), "expected a number")),
    }
}

/// A literal number, possibly negated, such as `-2` or `0.5`.
fn literal_number(e: &SynExpr) -> Option<f64> {
    match strip(e) {
        SynExpr::Lit(l) => lit_value(&l.lit).ok(),
        SynExpr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => literal_number(&u.expr).map(|v| -v),
        _ => None,
    }
}

/// A literal integer, possibly negated.
fn literal_int(e: &SynExpr) -> Option<i64> {
    match strip(e) {
        SynExpr::Lit(syn::ExprLit {
            lit: Lit::Int(i), ..
        }) => i.base10_parse::<i64>().ok(),
        SynExpr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => literal_int(&u.expr).map(|v| -v),
        _ => None,
    }
}

/// Evaluate an expression of literals and parameters (a parameter default).
fn const_eval(e: &Expr, params: &HashMap<String, f64>) -> Option<f64> {
    Some(match e.node() {
        Node::Num(v) => *v,
        Node::Param(n) => *params.get(&**n)?,
        Node::Field(_) | Node::Grad(..) | Node::Coord(_) => return None,
        Node::Unary(op, a) => apply_unary(*op, const_eval(a, params)?),
        Node::Binary(op, a, b) => apply_binary(*op, const_eval(a, params)?, const_eval(b, params)?),
        Node::Powi(a, n) => const_eval(a, params)?.powi(*n),
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => {
            if cmp.holds(const_eval(lhs, params)?, const_eval(rhs, params)?) {
                const_eval(then, params)?
            } else {
                const_eval(otherwise, params)?
            }
        }
    })
}

mod expression;
mod items;
mod laws;

pub use items::lower;

/// Parse and lower model source text (the body of a `model!` invocation).
pub fn lower_str(src: &str, dim: usize) -> syn::Result<Lowered> {
    let ast: ModelAst = syn::parse_str(src)?;
    lower(&ast, dim)
}

/// The body of the one `model! { … }` item of a Rust source file, such as a file of
/// the models crate read with `include_str!`: the shared way for code that cannot
/// depend on the models crate to see a model exactly as it is declared there.
pub fn model_body_in_file(file: &str) -> syn::Result<proc_macro2::TokenStream> {
    let parsed = syn::parse_file(file)?;
    let mut bodies = parsed.items.iter().filter_map(|item| match item {
        syn::Item::Macro(m)
            if m.mac
                .path
                .segments
                .last()
                .is_some_and(|s| s.ident == "model") =>
        {
            Some(m.mac.tokens.clone())
        }
        _ => None,
    });
    match (bodies.next(), bodies.next()) {
        (Some(body), None) => Ok(body),
        (None, _) => Err(err(Span::call_site(), "no `model! { … }` item in the file")),
        (Some(_), Some(_)) => Err(err(
            Span::call_site(),
            "more than one `model! { … }` item in the file",
        )),
    }
}

/// Parse and lower the one `model!` body of a Rust source file (see
/// [`model_body_in_file`]).
pub fn lower_file(file: &str, dim: usize) -> syn::Result<Lowered> {
    let ast: ModelAst = syn::parse2(model_body_in_file(file)?)?;
    lower(&ast, dim)
}

//! Lowering of a parsed `model!` body to a [`ModelSpec`] in `dim` dimensions:
//! names resolved to parameters and fields, helpers inlined, vectors expanded into
//! their components (∇ψ of a dependent field through its constraint,
//! ∇ψ_dep = Σ c_k ∇ψ_k), and every malformed construct reported as a
//! `syn::Error` on the user's token, all errors of a model at once.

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
    Fn(HelperFn),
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

impl Lowerer {
    fn error(&mut self, e: syn::Error) {
        if self.mute == 0 {
            self.errors.push(e);
        }
    }

    fn describe_constraint(&self, dep: &str) -> String {
        match self.constraints.get(dep) {
            Some(c) => {
                let mut s = format!("{dep} = {}", c.constant);
                for (k, f) in &c.terms {
                    let sign = if *k < 0.0 { "-" } else { "+" };
                    if k.abs() == 1.0 {
                        s += &format!(" {sign} {f}");
                    } else {
                        s += &format!(" {sign} {}*{f}", k.abs());
                    }
                }
                s
            }
            None => dep.to_string(),
        }
    }

    /// Look up a name used as a value.
    fn resolve_value(&mut self, ident: &Ident, scope: Scope) -> Option<Val> {
        let n = ident.to_string();
        if let Some((_, v)) = scope.args.iter().rev().find(|(a, _)| *a == n) {
            return Some(v.clone());
        }
        if let Some(limit) = scope.const_params {
            if n == "PI" {
                return Some(Val::Scalar(Expr::num(std::f64::consts::PI)));
            }
            return match self.globals.get(&n) {
                Some(Global::Param) => {
                    if self.param_order[..limit].contains(&n) {
                        Some(Val::Scalar(Expr::param(&n)))
                    } else {
                        self.error(err(
                            ident.span(),
                            format!(
                                "parameter `{n}` is declared later: a default may only use \
                                 earlier parameters"
                            ),
                        ));
                        None
                    }
                }
                Some(_) | None => {
                    self.error(err(
                        ident.span(),
                        format!(
                            "`{n}` is not an earlier parameter: a parameter default must be a \
                             constant expression of literals, `PI` and earlier parameters"
                        ),
                    ));
                    None
                }
            };
        }
        if let Some(i) = self.local_names[..scope.visible]
            .iter()
            .rposition(|l| *l == n)
        {
            return match &self.locals[i] {
                Local::Let(v) => v.clone(),
                Local::Fn(f) => {
                    let arity = f.args.len();
                    self.error(err(
                        ident.span(),
                        format!("`{n}` is a helper function of {arity} argument(s): call it"),
                    ));
                    None
                }
            };
        }
        match self.globals.get(&n) {
            Some(Global::Param) => return Some(Val::Scalar(Expr::param(&n))),
            Some(Global::Field(_)) | Some(Global::Dependent) => {
                return Some(Val::Scalar(Expr::field(&n)))
            }
            None => {}
        }
        if n == "PI" {
            return Some(Val::Scalar(Expr::num(std::f64::consts::PI)));
        }
        let msg = if self.all_locals.contains(&n) {
            format!("`{n}` is used before its declaration")
        } else if BUILTINS.iter().any(|(b, _)| *b == n) {
            format!("`{n}` is a built-in function: call it")
        } else {
            format!(
                "unknown name `{n}`: not a declared parameter, field, `let` binding or helper \
                 argument"
            )
        };
        self.error(err(ident.span(), msg));
        None
    }

    /// [`Self::scalar`], remembering the user's tokens of the result.
    fn anchored_scalar(&mut self, e: &SynExpr, scope: Scope, what: &str) -> Option<Expr> {
        let v = self.scalar(e, scope, what)?;
        self.anchors.push((v.clone(), e.span()));
        Some(v)
    }

    fn scalar(&mut self, e: &SynExpr, scope: Scope, what: &str) -> Option<Expr> {
        match self.lower(e, scope)? {
            Val::Scalar(s) => Some(s),
            Val::Vector(v) => {
                self.error(err(
                    e.span(),
                    format!(
                        "{what} must be a scalar, but this is a vector of {} components",
                        v.len()
                    ),
                ));
                None
            }
        }
    }

    fn vector(&mut self, e: &SynExpr, scope: Scope, what: &str) -> Option<Vec<Expr>> {
        match self.lower(e, scope)? {
            Val::Vector(v) => Some(v),
            Val::Scalar(_) => {
                self.error(err(
                    e.span(),
                    format!("{what} must be a vector, but this is a scalar"),
                ));
                None
            }
        }
    }

    /// ∇ψ in components: a field's own gradient, or through a dependent's constraint.
    fn grad_of(&mut self, arg: &SynExpr) -> Option<Val> {
        let Some(ident) = path_ident(arg) else {
            self.error(err(
                arg.span(),
                "`grad` takes the name of a field (phase, species or dependent)",
            ));
            return None;
        };
        let n = ident.to_string();
        match self.globals.get(&n) {
            Some(Global::Field(_)) => Some(Val::Vector(
                (0..self.dim).map(|a| Expr::grad(&n, a)).collect(),
            )),
            Some(Global::Dependent) => {
                let c = self.constraints.get(&n)?.clone();
                Some(Val::Vector(
                    (0..self.dim)
                        .map(|a| {
                            Expr::sum(c.terms.iter().map(|(k, f)| {
                                if *k == 1.0 {
                                    Expr::grad(f, a)
                                } else if *k == -1.0 {
                                    -Expr::grad(f, a)
                                } else {
                                    Expr::num(*k) * Expr::grad(f, a)
                                }
                            }))
                        })
                        .collect(),
                ))
            }
            Some(Global::Param) => {
                self.error(err(
                    ident.span(),
                    format!("`{n}` is a parameter, not a field: `grad` takes a field"),
                ));
                None
            }
            None => {
                self.error(err(
                    ident.span(),
                    format!("unknown field `{n}`: `grad` takes a declared field"),
                ));
                None
            }
        }
    }

    fn powi_exponent(&mut self, e: &SynExpr) -> Option<i32> {
        match literal_int(e).and_then(|n| i32::try_from(n).ok()) {
            Some(n) => Some(n),
            None => {
                self.error(err(
                    e.span(),
                    "the exponent of `powi` must be an integer literal (use `powf`/`pow` for a \
                     real exponent)",
                ));
                None
            }
        }
    }

    /// A built-in or helper call `name(args)`.
    fn call(&mut self, func: &Ident, args: &[&SynExpr], span: Span, scope: Scope) -> Option<Val> {
        let n = func.to_string();
        // Helpers first: a visible helper shadows nothing (names are unique), so order is moot.
        if scope.const_params.is_none() {
            if let Some(i) = self.local_names[..scope.visible]
                .iter()
                .rposition(|l| *l == n)
            {
                let Local::Fn(f) = self.locals[i].clone() else {
                    self.error(err(
                        func.span(),
                        format!("`{n}` is a `let` binding, not a function"),
                    ));
                    return None;
                };
                if f.args.len() != args.len() {
                    self.error(err(
                        func.span(),
                        format!(
                            "helper `{n}` takes {} argument(s) but {} were given",
                            f.args.len(),
                            args.len()
                        ),
                    ));
                    return None;
                }
                let mut bound = Vec::with_capacity(args.len());
                let mut ok = true;
                for (a, e) in f.args.iter().zip(args) {
                    match self.scalar(e, scope, &format!("argument `{a}` of `{n}`")) {
                        Some(v) => bound.push((a.clone(), Val::Scalar(v))),
                        None => ok = false,
                    }
                }
                if !ok {
                    return None;
                }
                // The body was checked at its declaration with scalar arguments.
                self.mute += 1;
                let inner = Scope {
                    args: &bound,
                    visible: f.visible,
                    const_params: None,
                };
                let out = self.lower(&f.body, inner);
                self.mute -= 1;
                return out;
            }
        }
        let Some(&(_, arity)) = BUILTINS.iter().find(|(b, _)| *b == n) else {
            let msg = if LAWS.contains(&n.as_str()) {
                format!("`{n}` is an evolution law: it belongs in `evolve FIELD = {n}(…);`")
            } else if self.all_locals.contains(&n) {
                format!("helper `{n}` is used before its declaration")
            } else {
                format!(
                    "unknown function `{n}`: built-ins are ln, exp, sqrt, tanh, abs, sin, cos, \
                     min, max, pow, powi, atan2, grad, dot, norm_sq, coord"
                )
            };
            self.error(err(func.span(), msg));
            return None;
        };
        if args.len() != arity {
            self.error(err(
                func.span(),
                format!(
                    "`{n}` takes {arity} argument(s) but {} were given",
                    args.len()
                ),
            ));
            return None;
        }
        if let Some(&(_, op)) = UNARY_BUILTINS.iter().find(|(b, _)| *b == n) {
            let a = self.scalar(args[0], scope, &format!("the argument of `{n}`"))?;
            let v = Expr::new(Node::Unary(op, a));
            self.anchors.push((v.clone(), func.span()));
            return Some(Val::Scalar(v));
        }
        match n.as_str() {
            "grad" => {
                if scope.const_params.is_some() {
                    self.error(err(span, "a parameter default cannot depend on the fields"));
                    return None;
                }
                self.grad_of(args[0])
            }
            "coord" => {
                if scope.const_params.is_some() {
                    self.error(err(span, "a parameter default cannot depend on position"));
                    return None;
                }
                match literal_int(args[0]) {
                    Some(a) if a >= 0 && (a as usize) < self.dim => {
                        Some(Val::Scalar(Expr::coord(a as usize)))
                    }
                    Some(a) => {
                        self.error(err(
                            args[0].span(),
                            format!("coord({a}) does not exist in {} dimension(s)", self.dim),
                        ));
                        None
                    }
                    None => {
                        self.error(err(
                            args[0].span(),
                            "the axis of `coord` must be an integer literal",
                        ));
                        None
                    }
                }
            }
            "dot" => {
                let u = self.vector(args[0], scope, "the first argument of `dot`");
                let v = self.vector(args[1], scope, "the second argument of `dot`");
                let (u, v) = (u?, v?);
                if u.len() != v.len() {
                    self.error(err(
                        span,
                        format!("`dot` of vectors of {} and {} components", u.len(), v.len()),
                    ));
                    return None;
                }
                Some(Val::Scalar(crate::expr::vector::dot(&u, &v)))
            }
            "norm_sq" => {
                let v = self.vector(args[0], scope, "the argument of `norm_sq`")?;
                Some(Val::Scalar(crate::expr::vector::norm_sq(&v)))
            }
            "powi" => {
                let a = self.scalar(args[0], scope, "the base of `powi`");
                let k = self.powi_exponent(args[1]);
                Some(Val::Scalar(a?.powi(k?)))
            }
            "min" | "max" | "pow" | "powf" | "atan2" => {
                let a = self.scalar(args[0], scope, &format!("the arguments of `{n}`"));
                let b = self.scalar(args[1], scope, &format!("the arguments of `{n}`"));
                let (a, b) = (a?, b?);
                let v = match n.as_str() {
                    "min" => a.min(b),
                    "max" => a.max(b),
                    "atan2" => a.atan2(b),
                    _ => a.pow(b),
                };
                self.anchors.push((v.clone(), func.span()));
                Some(Val::Scalar(v))
            }
            _ => unreachable!("every built-in is handled above"),
        }
    }

    fn method(&mut self, m: &syn::ExprMethodCall, scope: Scope) -> Option<Val> {
        let n = m.method.to_string();
        if m.turbofish.is_some() {
            self.error(err(
                m.method.span(),
                "type arguments are not supported here",
            ));
            return None;
        }
        let arity = match n.as_str() {
            "ln" | "exp" | "sqrt" | "tanh" | "abs" | "sin" | "cos" => 0,
            "powi" | "powf" | "min" | "max" | "atan2" => 1,
            _ => {
                self.error(err(
                    m.method.span(),
                    format!(
                        "unknown method `{n}`: methods are ln, exp, sqrt, tanh, abs, sin, cos \
                         (no argument) and powi, powf, min, max, atan2 (one argument)"
                    ),
                ));
                return None;
            }
        };
        if m.args.len() != arity {
            self.error(err(
                m.method.span(),
                format!(
                    "`.{n}()` takes {arity} argument(s) but {} were given",
                    m.args.len()
                ),
            ));
            return None;
        }
        let recv = self.scalar(&m.receiver, scope, &format!("the receiver of `.{n}()`"));
        if let Some(&(_, op)) = UNARY_BUILTINS.iter().find(|(b, _)| *b == n) {
            let v = Expr::new(Node::Unary(op, recv?));
            self.anchors.push((v.clone(), m.method.span()));
            return Some(Val::Scalar(v));
        }
        let arg = &m.args[0];
        if n == "powi" {
            let k = self.powi_exponent(arg);
            return Some(Val::Scalar(recv?.powi(k?)));
        }
        let b = self.scalar(arg, scope, &format!("the argument of `.{n}()`"));
        let (a, b) = (recv?, b?);
        let v = match n.as_str() {
            "powf" => a.pow(b),
            "min" => a.min(b),
            "max" => a.max(b),
            _ => a.atan2(b),
        };
        self.anchors.push((v.clone(), m.method.span()));
        Some(Val::Scalar(v))
    }

    fn binary(&mut self, b: &syn::ExprBinary, scope: Scope) -> Option<Val> {
        let op = match b.op {
            BinOp::Add(_) => Ok(BinaryOp::Add),
            BinOp::Sub(_) => Ok(BinaryOp::Sub),
            BinOp::Mul(_) => Ok(BinaryOp::Mul),
            BinOp::Div(_) => Ok(BinaryOp::Div),
            BinOp::BitXor(_) => Err(syn::Error::new_spanned(
                b.op,
                "`^` is Rust's bitwise xor, not a power: use .powi(n) or pow(a, b)",
            )),
            BinOp::Lt(_) | BinOp::Le(_) | BinOp::Gt(_) | BinOp::Ge(_) => {
                Err(syn::Error::new_spanned(
                    b.op,
                    "a comparison is only allowed as the condition of an `if … { … } else { … }`",
                ))
            }
            _ => Err(syn::Error::new_spanned(
                b.op,
                "unsupported operator: expressions use + - * /",
            )),
        };
        let op = match op {
            Ok(op) => op,
            Err(e) => {
                // Still report what is wrong inside the operands, in source order.
                self.lower(&b.left, scope);
                self.error(e);
                self.lower(&b.right, scope);
                return None;
            }
        };
        if op == BinaryOp::Div && literal_number(&b.right) == Some(0.0) {
            self.error(err(b.right.span(), "division by a literal zero"));
        }
        let l = self.lower(&b.left, scope);
        let r = self.lower(&b.right, scope);
        let (l, r) = (l?, r?);
        let bin = |x: Expr, y: Expr| Expr::new(Node::Binary(op, x, y));
        let divisor = b.right.span();
        let mut anchor = |v: Expr| {
            if op == BinaryOp::Div {
                self.anchors.push((v.clone(), divisor));
            }
            v
        };
        match (op, l, r) {
            (_, Val::Scalar(x), Val::Scalar(y)) => Some(Val::Scalar(anchor(bin(x, y)))),
            (BinaryOp::Add | BinaryOp::Sub, Val::Vector(x), Val::Vector(y)) => {
                if x.len() != y.len() {
                    self.error(err(
                        b.span(),
                        format!("vectors of {} and {} components", x.len(), y.len()),
                    ));
                    return None;
                }
                Some(Val::Vector(
                    x.into_iter().zip(y).map(|(x, y)| bin(x, y)).collect(),
                ))
            }
            (BinaryOp::Mul, Val::Scalar(s), Val::Vector(v)) => Some(Val::Vector(
                v.into_iter().map(|x| bin(s.clone(), x)).collect(),
            )),
            (BinaryOp::Mul | BinaryOp::Div, Val::Vector(v), Val::Scalar(s)) => Some(Val::Vector(
                v.into_iter().map(|x| anchor(bin(x, s.clone()))).collect(),
            )),
            (BinaryOp::Mul, Val::Vector(_), Val::Vector(_)) => {
                self.error(syn::Error::new_spanned(
                    b.op,
                    "cannot multiply two vectors: use dot(u, v)",
                ));
                None
            }
            (_, l, r) => {
                let kind = |v: &Val| match v {
                    Val::Scalar(_) => "a scalar",
                    Val::Vector(_) => "a vector",
                };
                let msg = format!(
                    "cannot apply `{}` to {} and {}",
                    quote::ToTokens::to_token_stream(&b.op),
                    kind(&l),
                    kind(&r)
                );
                self.error(syn::Error::new_spanned(b.op, msg));
                None
            }
        }
    }

    fn if_expr(&mut self, e: &syn::ExprIf, scope: Scope) -> Option<Val> {
        let cond = strip(&e.cond);
        let parts = match cond {
            SynExpr::Binary(b) => match b.op {
                BinOp::Lt(_) => Some((Cmp::Lt, b)),
                BinOp::Le(_) => Some((Cmp::Le, b)),
                BinOp::Gt(_) => Some((Cmp::Gt, b)),
                BinOp::Ge(_) => Some((Cmp::Ge, b)),
                _ => None,
            },
            _ => None,
        };
        let Some((cmp, b)) = parts else {
            self.error(err(
                e.cond.span(),
                "an `if` condition must compare two scalars with <, <=, > or >=",
            ));
            return None;
        };
        let lhs = self.scalar(&b.left, scope, "each side of a comparison");
        let rhs = self.scalar(&b.right, scope, "each side of a comparison");
        let then = self.block(&e.then_branch, scope);
        let otherwise = match &e.else_branch {
            Some((_, other)) => self.lower(other, scope),
            None => {
                self.error(err(
                    e.if_token.span,
                    "an `if` needs an `else`: the expression must have a value everywhere",
                ));
                None
            }
        };
        let (lhs, rhs, then, otherwise) = (lhs?, rhs?, then?, otherwise?);
        match (then, otherwise) {
            (Val::Scalar(t), Val::Scalar(o)) => {
                Some(Val::Scalar(Expr::select(cmp, lhs, rhs, t, o)))
            }
            (Val::Vector(t), Val::Vector(o)) if t.len() == o.len() => Some(Val::Vector(
                t.into_iter()
                    .zip(o)
                    .map(|(t, o)| Expr::select(cmp, lhs.clone(), rhs.clone(), t, o))
                    .collect(),
            )),
            _ => {
                self.error(err(
                    e.if_token.span,
                    "the branches of this `if` have different shapes",
                ));
                None
            }
        }
    }

    fn block(&mut self, b: &syn::Block, scope: Scope) -> Option<Val> {
        match b.stmts.as_slice() {
            [syn::Stmt::Expr(e, None)] => self.lower(e, scope),
            _ => {
                self.error(err(
                    b.brace_token.span.join(),
                    "a branch must be a single expression, without `;`",
                ));
                None
            }
        }
    }

    /// Lower an expression to a scalar or a vector.
    fn lower(&mut self, e: &SynExpr, scope: Scope) -> Option<Val> {
        match e {
            SynExpr::Lit(l) => match lit_value(&l.lit) {
                Ok(v) => Some(Val::Scalar(Expr::num(v))),
                Err(x) => {
                    self.error(x);
                    None
                }
            },
            SynExpr::Paren(p) => self.lower(&p.expr, scope),
            SynExpr::Group(g) => self.lower(&g.expr, scope),
            SynExpr::Path(_) => match path_ident(e) {
                Some(ident) => self.resolve_value(ident, scope),
                None => {
                    self.error(err(e.span(), "expected a plain name"));
                    None
                }
            },
            SynExpr::Unary(u) => match u.op {
                UnOp::Neg(_) => match self.lower(&u.expr, scope)? {
                    Val::Scalar(s) => Some(Val::Scalar(-s)),
                    Val::Vector(v) => Some(Val::Vector(v.into_iter().map(|x| -x).collect())),
                },
                _ => {
                    self.error(syn::Error::new_spanned(
                        u.op,
                        "unsupported operator: only unary `-` is allowed",
                    ));
                    None
                }
            },
            SynExpr::Binary(b) => self.binary(b, scope),
            SynExpr::Call(c) => {
                let Some(func) = path_ident(&c.func) else {
                    self.error(err(c.func.span(), "expected a function name"));
                    return None;
                };
                let args: Vec<&SynExpr> = c.args.iter().collect();
                self.call(func, &args, c.span(), scope)
            }
            SynExpr::MethodCall(m) => self.method(m, scope),
            SynExpr::If(i) => self.if_expr(i, scope),
            SynExpr::Block(b) if b.label.is_none() => self.block(&b.block, scope),
            SynExpr::Index(ix) => {
                let v = self.vector(&ix.expr, scope, "an indexed value");
                let Some(i) = literal_int(&ix.index) else {
                    self.error(err(ix.index.span(), "an index must be an integer literal"));
                    return None;
                };
                let v = v?;
                if i < 0 || i as usize >= v.len() {
                    self.error(err(
                        ix.index.span(),
                        format!(
                            "index {i} is out of range for a vector of {} components",
                            v.len()
                        ),
                    ));
                    return None;
                }
                Some(Val::Scalar(v[i as usize].clone()))
            }
            SynExpr::Array(a) => {
                let mut out = Vec::new();
                let mut ok = true;
                for el in &a.elems {
                    match self.scalar(el, scope, "a vector component") {
                        Some(s) => out.push(s),
                        None => ok = false,
                    }
                }
                ok.then_some(Val::Vector(out))
            }
            other => {
                self.error(err(
                    other.span(),
                    "unsupported expression: use numbers, names, + - * /, calls, methods, \
                     `if … else …`, vectors and indexing",
                ));
                None
            }
        }
    }

    /// `ψ = c + Σ k_i ψ_i` from `1 - a - 2 * b`, or the sub-expression that is not a sum.
    fn linear(&self, e: &SynExpr, sign: f64, acc: &mut LinearConstraint) -> Result<(), syn::Error> {
        let not_sum = |s: Span| {
            err(
                s,
                "a dependent field must be a constant plus a sum of independent fields with \
                 literal coefficients, e.g. `1 - a - 2 * b`",
            )
        };
        let e = strip(e);
        if let Some(v) = literal_number(e) {
            acc.constant += sign * v;
            return Ok(());
        }
        match e {
            SynExpr::Path(_) => {
                let ident = path_ident(e).ok_or_else(|| not_sum(e.span()))?;
                let n = ident.to_string();
                match self.globals.get(&n) {
                    Some(Global::Field(_)) => {
                        acc.terms.push((sign, name(&n)));
                        Ok(())
                    }
                    Some(Global::Dependent) => Err(err(
                        ident.span(),
                        format!("`{n}` is itself dependent: a constraint sums independent fields"),
                    )),
                    Some(Global::Param) => Err(err(
                        ident.span(),
                        format!(
                            "`{n}` is a parameter: a constraint's constant and coefficients \
                             must be literals"
                        ),
                    )),
                    None => Err(err(ident.span(), format!("unknown field `{n}`"))),
                }
            }
            SynExpr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => self.linear(&u.expr, -sign, acc),
            SynExpr::Binary(b) => match b.op {
                BinOp::Add(_) => {
                    self.linear(&b.left, sign, acc)?;
                    self.linear(&b.right, sign, acc)
                }
                BinOp::Sub(_) => {
                    self.linear(&b.left, sign, acc)?;
                    self.linear(&b.right, -sign, acc)
                }
                BinOp::Mul(_) => {
                    if let Some(k) = literal_number(&b.left) {
                        self.linear(&b.right, sign * k, acc)
                    } else if let Some(k) = literal_number(&b.right) {
                        self.linear(&b.left, sign * k, acc)
                    } else {
                        Err(not_sum(e.span()))
                    }
                }
                BinOp::Div(_) => match literal_number(&b.right) {
                    Some(k) if k != 0.0 => self.linear(&b.left, sign / k, acc),
                    Some(_) => Err(err(b.right.span(), "division by a literal zero")),
                    None => Err(not_sum(e.span())),
                },
                _ => Err(not_sum(e.span())),
            },
            _ => Err(not_sum(e.span())),
        }
    }

    fn constraint(&self, dep: &Ident, e: &SynExpr) -> syn::Result<(LinearConstraint, FieldKind)> {
        let mut acc = LinearConstraint {
            constant: 0.0,
            terms: Vec::new(),
        };
        self.linear(e, 1.0, &mut acc)?;
        // Merge repeated fields, keeping first-appearance order, and drop zero terms.
        let mut merged: Vec<(f64, crate::expr::Name)> = Vec::new();
        for (k, f) in acc.terms {
            match merged.iter_mut().find(|(_, g)| *g == f) {
                Some(t) => t.0 += k,
                None => merged.push((k, f)),
            }
        }
        merged.retain(|(k, _)| *k != 0.0);
        if merged.is_empty() {
            return Err(err(
                e.span(),
                format!("`{dep}` does not depend on any field: declare it as a parameter"),
            ));
        }
        let kinds: Vec<FieldItemKind> = merged
            .iter()
            .map(|(_, f)| match self.globals.get(&**f) {
                Some(Global::Field(k)) => *k,
                _ => unreachable!("linear() only accepts independent fields"),
            })
            .collect();
        if kinds.iter().any(|k| *k != kinds[0]) {
            return Err(err(
                e.span(),
                format!("`{dep}` mixes phase fields and species: a constraint relates one kind"),
            ));
        }
        let kind = match kinds[0] {
            FieldItemKind::Phase => FieldKind::Phase,
            FieldItemKind::Species => FieldKind::Species,
        };
        Ok((
            LinearConstraint {
                constant: acc.constant,
                terms: merged,
            },
            kind,
        ))
    }
}

/// The fields a law evolves, checked against their kinds.
struct EvolveTarget {
    names: Vec<String>,
    ok: bool,
}

/// Parse and lower model source text (the body of a `model!` invocation).
pub fn lower_str(src: &str, dim: usize) -> syn::Result<Lowered> {
    let ast: ModelAst = syn::parse_str(src)?;
    lower(&ast, dim)
}

/// Lower a parsed model in `dim` dimensions, collecting every error.
pub fn lower(ast: &ModelAst, dim: usize) -> syn::Result<Lowered> {
    let mut lw = Lowerer {
        dim,
        errors: Vec::new(),
        mute: 0,
        globals: HashMap::new(),
        param_order: Vec::new(),
        param_values: HashMap::new(),
        constraints: HashMap::new(),
        local_names: Vec::new(),
        locals: Vec::new(),
        all_locals: Vec::new(),
        anchors: Vec::new(),
    };

    // Pass 1: declared names (parameters and fields are visible everywhere).
    let mut declared: HashMap<String, Span> = HashMap::new();
    let mut head: Option<(Visibility, Ident, String)> = None;
    let mut field_decls: Vec<(Ident, FieldItemKind, String)> = Vec::new();
    for item in &ast.items {
        let ident = match &item.kind {
            ItemKind::Struct { vis, ident } => {
                if head.is_some() {
                    lw.error(err(
                        ident.span(),
                        "a model declares exactly one `struct`: this is a second one",
                    ));
                } else {
                    head = Some((vis.clone(), ident.clone(), item.doc.clone()));
                }
                continue;
            }
            ItemKind::Param { ident, .. }
            | ItemKind::Field { ident, .. }
            | ItemKind::Dependent { ident, .. }
            | ItemKind::Fn { ident, .. }
            | ItemKind::Let { ident, .. } => ident,
            ItemKind::Energy { .. } | ItemKind::Evolve { .. } | ItemKind::Flow { .. } => continue,
        };
        let n = ident.to_string();
        if n.starts_with(RESERVED_PREFIX) {
            lw.error(err(
                ident.span(),
                format!(
                    "names starting with `{RESERVED_PREFIX}` are reserved for the derived \
                     potentials μ_ψ"
                ),
            ));
        } else if BUILTINS.iter().any(|(b, _)| *b == n) || LAWS.contains(&n.as_str()) {
            lw.error(err(
                ident.span(),
                format!("`{n}` is a built-in name of the model language"),
            ));
        } else if n == "PI" {
            lw.error(err(ident.span(), "`PI` is the built-in constant π"));
        } else if declared.contains_key(&n) {
            lw.error(err(ident.span(), format!("`{n}` is declared twice")));
            continue;
        }
        declared.insert(n.clone(), ident.span());
        match &item.kind {
            ItemKind::Param { .. } => {
                lw.globals.insert(n.clone(), Global::Param);
                lw.param_order.push(n);
            }
            ItemKind::Field { kind, .. } => {
                lw.globals.insert(n, Global::Field(*kind));
                field_decls.push((ident.clone(), *kind, item.doc.clone()));
            }
            ItemKind::Dependent { .. } => {
                lw.globals.insert(n, Global::Dependent);
            }
            ItemKind::Fn { .. } | ItemKind::Let { .. } => lw.all_locals.push(n),
            _ => {}
        }
    }

    // Constraints of dependent fields, before any expression uses ∇ of them.
    let mut fields: Vec<FieldDecl> = Vec::new();
    let mut domain = Domain::default();
    for item in &ast.items {
        let declared_interval = match &item.kind {
            ItemKind::Field {
                ident,
                interval: Some(i),
                ..
            }
            | ItemKind::Dependent {
                ident,
                interval: Some(i),
                ..
            } => Some((ident, i)),
            _ => None,
        };
        if let Some((ident, i)) = declared_interval {
            match interval(i) {
                Ok(interval) => domain.fields.push(FieldDomain {
                    field: name(&ident.to_string()),
                    interval,
                }),
                Err(e) => lw.error(e),
            }
        }
        match &item.kind {
            ItemKind::Field { kind, ident, .. } => fields.push(FieldDecl {
                name: name(&ident.to_string()),
                kind: match kind {
                    FieldItemKind::Phase => FieldKind::Phase,
                    FieldItemKind::Species => FieldKind::Species,
                },
                doc: item.doc.clone(),
            }),
            ItemKind::Dependent {
                ident, constraint, ..
            } => match lw.constraint(ident, constraint) {
                Ok((c, _kind)) => {
                    lw.constraints.insert(ident.to_string(), c.clone());
                    fields.push(FieldDecl {
                        name: name(&ident.to_string()),
                        kind: FieldKind::Dependent(c),
                        doc: item.doc.clone(),
                    });
                }
                Err(e) => lw.error(e),
            },
            _ => {}
        }
    }

    // Pass 2: values in source order.
    let mut params: Vec<ParamDecl> = Vec::new();
    let mut bulk: Option<Expr> = None;
    let mut gradient: Option<Expr> = None;
    let mut density: Option<(Expr, Span)> = None;
    let mut viscosity: Option<(Expr, Span)> = None;
    let mut evolution: Vec<Evolution> = Vec::new();
    let mut evolved: HashMap<String, Span> = HashMap::new();
    let mut energy_seen: [Option<Span>; 2] = [None, None];
    let mut flow_seen: [Option<Span>; 2] = [None, None];
    let mut evolve_sites: Vec<(String, Span)> = Vec::new();
    for item in &ast.items {
        let top = Scope {
            args: &[],
            visible: lw.locals.len(),
            const_params: None,
        };
        match &item.kind {
            ItemKind::Struct { .. } | ItemKind::Field { .. } | ItemKind::Dependent { .. } => {}
            ItemKind::Param { ident, default } => {
                let n = ident.to_string();
                let index = lw.param_order.iter().position(|p| *p == n);
                let Some(index) = index else { continue };
                if params.iter().any(|p| *p.name == *n) {
                    continue;
                }
                let scope = Scope {
                    const_params: Some(index),
                    ..top
                };
                let Some(e) = lw.scalar(default, scope, "a parameter default") else {
                    continue;
                };
                match const_eval(&e, &lw.param_values) {
                    Some(v) if v.is_finite() => {
                        lw.param_values.insert(n.clone(), v);
                        params.push(ParamDecl {
                            name: name(&n),
                            default: v,
                            doc: item.doc.clone(),
                        });
                    }
                    Some(v) => lw.error(err(
                        default.span(),
                        format!("the default of `{n}` evaluates to {v}, which is not finite"),
                    )),
                    // An earlier parameter's default failed; that error is reported.
                    None => {}
                }
            }
            ItemKind::Fn { ident, args, body } => {
                let mut seen: Vec<String> = Vec::new();
                for a in args {
                    let s = a.to_string();
                    if seen.contains(&s) {
                        lw.error(err(a.span(), format!("argument `{s}` is declared twice")));
                    }
                    seen.push(s);
                }
                // Check the body once with symbolic scalar arguments.
                let dummy: Vec<(String, Val)> = seen
                    .iter()
                    .map(|a| (a.clone(), Val::Scalar(Expr::field(a))))
                    .collect();
                let scope = Scope {
                    args: &dummy,
                    ..top
                };
                lw.lower(body, scope);
                lw.local_names.push(ident.to_string());
                lw.locals.push(Local::Fn(HelperFn {
                    args: seen,
                    body: body.clone(),
                    visible: top.visible,
                }));
            }
            ItemKind::Let { ident, value } => {
                let v = lw.lower(value, top);
                lw.local_names.push(ident.to_string());
                lw.locals.push(Local::Let(v));
            }
            ItemKind::Energy {
                part,
                part_ident,
                value,
            } => {
                let slot = match part {
                    EnergyPart::Bulk => 0,
                    EnergyPart::Gradient => 1,
                };
                if energy_seen[slot].is_some() {
                    lw.error(err(
                        part_ident.span(),
                        format!("`energy {part_ident}` is declared twice"),
                    ));
                    continue;
                }
                energy_seen[slot] = Some(part_ident.span());
                let what = format!("the {part_ident} energy density");
                let e = lw.scalar(value, top, &what);
                match part {
                    EnergyPart::Bulk => bulk = e,
                    EnergyPart::Gradient => gradient = e,
                }
            }
            ItemKind::Flow {
                part,
                part_ident,
                value,
            } => {
                let slot = match part {
                    FlowPart::Density => 0,
                    FlowPart::Viscosity => 1,
                };
                if flow_seen[slot].is_some() {
                    lw.error(err(
                        part_ident.span(),
                        format!("`{part_ident}` is declared twice"),
                    ));
                    continue;
                }
                flow_seen[slot] = Some(part_ident.span());
                let e = lw
                    .scalar(value, top, &format!("the {part_ident}"))
                    .map(|e| (e, part_ident.span()));
                match part {
                    FlowPart::Density => density = e,
                    FlowPart::Viscosity => viscosity = e,
                }
            }
            ItemKind::Evolve {
                keyword,
                fields: targets,
                law,
            } => {
                for t in targets {
                    evolve_sites.push((t.to_string(), keyword.span()));
                }
                lower_evolve(
                    &mut lw,
                    keyword,
                    targets,
                    law,
                    top,
                    &mut evolved,
                    &mut evolution,
                );
            }
        }
    }

    let Some((vis, ident, description)) = head else {
        lw.error(err(
            Span::call_site(),
            "a model needs a `pub struct Name;` item naming the generated type",
        ));
        return Err(combine(lw.errors));
    };
    if energy_seen[0].is_none() {
        lw.error(err(
            ident.span(),
            "the model has no bulk free energy: add `energy bulk = …;`",
        ));
    }
    for (f, _, _) in &field_decls {
        if !evolved.contains_key(&f.to_string()) {
            lw.error(err(
                f.span(),
                format!("field `{f}` has no evolution law: add `evolve {f} = …;`"),
            ));
        }
    }
    match (flow_seen[0], flow_seen[1]) {
        (Some(s), None) => lw.error(err(
            s,
            "`density` without `viscosity`: flow coupling declares both or neither",
        )),
        (None, Some(s)) => lw.error(err(
            s,
            "`viscosity` without `density`: flow coupling declares both or neither",
        )),
        _ => {}
    }
    if !lw.errors.is_empty() {
        return Err(combine(lw.errors));
    }
    let flow = match (density, viscosity) {
        (Some((density, _)), Some((viscosity, _))) => Some(Flow { density, viscosity }),
        _ => None,
    };
    // Laws in the order of the independent fields they evolve.
    let order = |ev: &Evolution| -> usize {
        let first = match ev {
            Evolution::AllenCahn { field, .. } => field.clone(),
            Evolution::Conserved { fields, .. } => fields[0].clone(),
        };
        fields
            .iter()
            .position(|f| f.name == first)
            .unwrap_or(usize::MAX)
    };
    evolution.sort_by_key(order);
    Ok(Lowered {
        spec: ModelSpec {
            name: ident.to_string(),
            dim,
            fields,
            params,
            bulk: bulk.expect("checked above"),
            gradient: gradient.unwrap_or_else(|| Expr::num(0.0)),
            evolution,
            flow,
        },
        vis,
        ident,
        description,
        sites: Sites {
            bulk: energy_seen[0].expect("checked above"),
            gradient: energy_seen[1],
            density: flow_seen[0],
            viscosity: flow_seen[1],
            evolve: evolve_sites,
            decls: declared.into_iter().collect(),
        },
        domain,
        anchors: lw.anchors,
    })
}

/// A declared domain `(lo, hi)` (open) or `[lo, hi]` (closed) of literal numbers.
fn interval(e: &SynExpr) -> syn::Result<Interval> {
    const HELP: &str = "expected the field's domain as `(lo, hi)` (open) or `[lo, hi]` (closed) \
                        of literal numbers";
    let (bounds, open): (Vec<&SynExpr>, bool) = match strip(e) {
        SynExpr::Tuple(t) => (t.elems.iter().collect(), true),
        SynExpr::Array(a) => (a.elems.iter().collect(), false),
        _ => return Err(err(e.span(), HELP)),
    };
    if bounds.len() != 2 {
        return Err(err(e.span(), HELP));
    }
    let (Some(lo), Some(hi)) = (literal_number(bounds[0]), literal_number(bounds[1])) else {
        return Err(err(e.span(), HELP));
    };
    if lo >= hi {
        return Err(err(
            e.span(),
            format!("an empty domain: the lower bound {lo} is not below the upper bound {hi}"),
        ));
    }
    Ok(Interval {
        lo,
        hi,
        lo_open: open,
        hi_open: open,
    })
}

fn combine(errors: Vec<syn::Error>) -> syn::Error {
    let mut it = errors.into_iter();
    let mut first = it.next().expect("at least one error");
    for e in it {
        first.combine(e);
    }
    first
}

/// Check the targets of an `evolve` item: declared, independent, evolved once, of `kind`.
fn evolve_targets(
    lw: &mut Lowerer,
    targets: &[Ident],
    law: &str,
    want: FieldItemKind,
    evolved: &mut HashMap<String, Span>,
) -> EvolveTarget {
    let mut ok = true;
    let mut names = Vec::new();
    for t in targets {
        let n = t.to_string();
        match lw.globals.get(&n).cloned() {
            Some(Global::Field(kind)) => {
                if kind != want {
                    // The field has a (wrong) law: do not also report it as missing one.
                    evolved.insert(n.clone(), t.span());
                    let msg = match kind {
                        FieldItemKind::Species => format!(
                            "`{n}` is a conserved species: `{law}` is for phase fields; use \
                             diffusion, cahn_hilliard or onsager"
                        ),
                        FieldItemKind::Phase => format!(
                            "`{n}` is a non-conserved phase field: `{law}` is for species; use \
                             allen_cahn"
                        ),
                    };
                    lw.error(err(t.span(), msg));
                    ok = false;
                } else if evolved.contains_key(&n) {
                    lw.error(err(t.span(), format!("`{n}` already has an evolution law")));
                    ok = false;
                } else {
                    evolved.insert(n.clone(), t.span());
                }
            }
            Some(Global::Dependent) => {
                let c = lw.describe_constraint(&n);
                lw.error(err(
                    t.span(),
                    format!(
                        "`{n}` is a dependent field ({c}): it has no evolution law of its own; \
                         evolve the independent fields"
                    ),
                ));
                ok = false;
            }
            Some(Global::Param) => {
                lw.error(err(t.span(), format!("`{n}` is a parameter, not a field")));
                ok = false;
            }
            None => {
                lw.error(err(
                    t.span(),
                    format!("unknown field `{n}`: declare it with `phase` or `species`"),
                ));
                ok = false;
            }
        }
        if names.contains(&n) {
            lw.error(err(t.span(), format!("`{n}` is listed twice")));
            ok = false;
        }
        names.push(n);
    }
    EvolveTarget { names, ok }
}

fn lower_evolve(
    lw: &mut Lowerer,
    keyword: &Ident,
    targets: &[Ident],
    law: &SynExpr,
    scope: Scope,
    evolved: &mut HashMap<String, Span>,
    evolution: &mut Vec<Evolution>,
) {
    const LAW_HELP: &str = "expected an evolution law: allen_cahn(M), diffusion(M), \
                            cahn_hilliard(M) or onsager(MOBILITY, SCALE)";
    let call = match strip(law) {
        SynExpr::Call(c) => c,
        other => {
            lw.error(err(other.span(), LAW_HELP));
            return;
        }
    };
    let Some(func) = path_ident(&call.func) else {
        lw.error(err(call.func.span(), LAW_HELP));
        return;
    };
    let args: Vec<&SynExpr> = call.args.iter().collect();
    let fname = func.to_string();
    let arity_ok = |lw: &mut Lowerer, lo: usize, hi: usize| {
        if args.len() < lo || args.len() > hi {
            let want = if lo == hi {
                format!("{lo}")
            } else {
                format!("{lo} or {hi}")
            };
            lw.error(err(
                func.span(),
                format!(
                    "`{fname}` takes {want} argument(s) but {} were given",
                    args.len()
                ),
            ));
            false
        } else {
            true
        }
    };
    match fname.as_str() {
        "allen_cahn" => {
            let t = evolve_targets(lw, targets, &fname, FieldItemKind::Phase, evolved);
            if !arity_ok(lw, 1, 1) {
                return;
            }
            let m = lw.anchored_scalar(args[0], scope, "an Allen–Cahn mobility");
            if let (true, Some(m)) = (t.ok, m) {
                for f in t.names {
                    evolution.push(Evolution::AllenCahn {
                        field: name(&f),
                        mobility: m.clone(),
                    });
                }
            }
        }
        "diffusion" | "cahn_hilliard" => {
            let t = evolve_targets(lw, targets, &fname, FieldItemKind::Species, evolved);
            if targets.len() != 1 {
                lw.error(err(
                    keyword.span(),
                    format!(
                        "`{fname}` evolves one field; for a coupled group use \
                         onsager([[…]], SCALE)"
                    ),
                ));
                return;
            }
            if !arity_ok(lw, 1, 2) {
                return;
            }
            let m = lw.anchored_scalar(args[0], scope, "a mobility");
            let s = match args.get(1) {
                Some(s) => lw.anchored_scalar(s, scope, "the rate factor"),
                None => Some(Expr::num(1.0)),
            };
            if let (true, Some(m), Some(s)) = (t.ok, m, s) {
                evolution.push(Evolution::Conserved {
                    fields: t.names.iter().map(|f| name(f)).collect(),
                    mobility: Mobility::Scalar(m),
                    scale: s,
                });
            }
        }
        "onsager" => {
            let t = evolve_targets(lw, targets, &fname, FieldItemKind::Species, evolved);
            if !arity_ok(lw, 1, 2) {
                return;
            }
            let n = targets.len();
            let mobility = onsager_mobility(lw, args[0], &t.names, scope);
            let s = match args.get(1) {
                Some(s) => lw.anchored_scalar(s, scope, "the rate factor"),
                None => Some(Expr::num(1.0)),
            };
            if let (true, Some(mobility), Some(s)) = (t.ok && n > 0, mobility, s) {
                evolution.push(Evolution::Conserved {
                    fields: t.names.iter().map(|f| name(f)).collect(),
                    mobility,
                    scale: s,
                });
            }
        }
        _ => lw.error(err(
            func.span(),
            format!("unknown evolution law `{fname}`: {LAW_HELP}"),
        )),
    }
}

/// The mobility of an `onsager` law: an explicit matrix or `substitutional(x, M)`.
fn onsager_mobility(
    lw: &mut Lowerer,
    e: &SynExpr,
    group: &[String],
    scope: Scope,
) -> Option<Mobility> {
    let n = group.len();
    match strip(e) {
        SynExpr::Array(rows) => {
            if rows.elems.len() != n {
                lw.error(err(
                    e.span(),
                    format!(
                        "the Onsager matrix of {n} field(s) needs {n} rows, got {}",
                        rows.elems.len()
                    ),
                ));
                return None;
            }
            let mut m = Vec::new();
            let mut ok = true;
            for row in &rows.elems {
                let SynExpr::Array(cols) = strip(row) else {
                    lw.error(err(row.span(), "expected a row `[L_i1, …, L_in]`"));
                    ok = false;
                    continue;
                };
                if cols.elems.len() != n {
                    lw.error(err(
                        row.span(),
                        format!("this row needs {n} entries, got {}", cols.elems.len()),
                    ));
                    ok = false;
                    continue;
                }
                let mut r = Vec::new();
                for c in &cols.elems {
                    match lw.anchored_scalar(c, scope, "an Onsager coefficient") {
                        Some(v) => r.push(v),
                        None => ok = false,
                    }
                }
                m.push(r);
            }
            ok.then_some(Mobility::Matrix(m))
        }
        SynExpr::Call(c) if path_ident(&c.func).is_some_and(|f| f == "substitutional") => {
            let func = path_ident(&c.func).expect("checked");
            if c.args.len() != 2 {
                lw.error(err(
                    func.span(),
                    format!(
                        "`substitutional` takes 2 arguments ([fractions], [mobilities]) but {} \
                         were given",
                        c.args.len()
                    ),
                ));
                return None;
            }
            let fracs = &c.args[0];
            let mobs = &c.args[1];
            let want = format!(
                "[{}, DEPENDENT]",
                group
                    .iter()
                    .map(String::as_str)
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            let SynExpr::Array(fa) = strip(fracs) else {
                lw.error(err(
                    fracs.span(),
                    format!("expected the mole fractions as a list {want}"),
                ));
                return None;
            };
            let names: Vec<Option<&Ident>> = fa.elems.iter().map(path_ident).collect();
            let mut ok = fa.elems.len() == n + 1 && names.iter().all(Option::is_some);
            if ok {
                for (i, g) in group.iter().enumerate() {
                    if names[i].expect("checked") != g {
                        ok = false;
                    }
                }
            }
            if !ok {
                lw.error(err(
                    fracs.span(),
                    format!(
                        "the fractions of a substitutional mobility are the group's fields in \
                         order, then the dependent one: {want}"
                    ),
                ));
                return None;
            }
            let last = names[n].expect("checked");
            let last_name = last.to_string();
            let closes = match lw.constraints.get(&last_name) {
                Some(cst) => {
                    cst.constant == 1.0
                        && cst.terms.len() == n
                        && cst
                            .terms
                            .iter()
                            .all(|(k, f)| *k == -1.0 && group.iter().any(|g| **g == **f))
                }
                None => false,
            };
            if !closes {
                let detail = if lw.constraints.contains_key(&last_name) {
                    lw.describe_constraint(&last_name)
                } else {
                    format!("`{last_name}` is not a dependent field")
                };
                lw.error(err(
                    last.span(),
                    format!(
                        "the last fraction must be `1 - {}` ({detail})",
                        group.join(" - ")
                    ),
                ));
                return None;
            }
            let SynExpr::Array(ma) = strip(mobs) else {
                lw.error(err(
                    mobs.span(),
                    format!("expected {} species mobilities as a list [M_1, …]", n + 1),
                ));
                return None;
            };
            if ma.elems.len() != n + 1 {
                lw.error(err(
                    mobs.span(),
                    format!(
                        "{} fractions need {} mobilities, got {}",
                        n + 1,
                        n + 1,
                        ma.elems.len()
                    ),
                ));
                return None;
            }
            let mut mobilities = Vec::new();
            let mut good = true;
            for m in &ma.elems {
                match lw.anchored_scalar(m, scope, "a species mobility") {
                    Some(v) => mobilities.push(v),
                    None => good = false,
                }
            }
            let fractions = names
                .iter()
                .map(|i| Expr::field(&i.expect("checked").to_string()))
                .collect();
            good.then_some(Mobility::Substitutional {
                fractions,
                mobilities,
            })
        }
        other => {
            if n == 1 {
                // A single conserved field with a scalar mobility.
                return lw
                    .anchored_scalar(other, scope, "a mobility")
                    .map(Mobility::Scalar);
            }
            lw.error(err(
                other.span(),
                format!(
                    "expected an Onsager mobility for {n} fields: a matrix [[…], …] or \
                     substitutional([fractions], [mobilities])"
                ),
            ));
            None
        }
    }
}

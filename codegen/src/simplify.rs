//! Simplification by equality saturation: every kernel expression of a model goes
//! into one e-graph, rewrite rules that are valid for finite floating-point values
//! grow the classes of equal terms, and the cheapest term of each root under the
//! cost model ([`crate::cost`]) is extracted.
//!
//! # Floating-point assumptions
//!
//! The rules are identities of real arithmetic. Applied to `f64` they can change the
//! last bits of a result (reassociation, factoring, a reciprocal instead of a
//! division) and they assume the *states are finite and the kernels' intermediates
//! neither overflow nor underflow*: e.g. `x − x → 0` is false for `x = ∞`, and
//! `exp(a)/exp(a) → 1` is false where `exp(a)` underflows to 0. Each rule's comment
//! says which assumption it uses; "exact" marks rules that preserve every bit for
//! every finite input (up to the sign of a zero result).
//!
//! `x/x → 1` and its relatives fire only with a proof, carried by the e-class
//! analysis, that `x ≠ 0` (a non-zero literal, `exp(·)`, a product of non-zeros, …).
//!
//! # Determinism
//!
//! egg's tables use a fixed (Fx) hasher, so a run is a deterministic function of its
//! input *as long as the node and iteration limits decide when it stops*. The time
//! limit is a generous safety net only (it would make the stopping point depend on
//! the machine's speed). Extraction costs carry a structural hash of the extracted
//! term as the final tiebreak, so among equally cheap terms the choice depends on
//! the terms themselves, not on e-class ids or hash order. Leaves are numbered in
//! order of first appearance in the roots.

use std::collections::HashMap;
use std::fmt;
use std::str::FromStr;
use std::time::Duration;

use egg::{
    define_language, rewrite, Analysis, Applier, BackoffScheduler, CostFunction, DidMerge, EGraph,
    Extractor, Id, Language, PatternAst, RecExpr, Rewrite, Runner, StopReason, Subst, Symbol,
};

use crate::cost::{binary_cost, dag_cost, powi_cost, tree_cost, unary_cost, SELECT};
use crate::expr::{BinaryOp, Cmp, Expr, Node, UnaryOp, Var};
use crate::interp::{apply_binary, apply_unary};
use crate::polynomial::{factored, polynomial, PolynomialMemo};

/// A literal in the e-graph: an `f64` compared, ordered and hashed by its bits, so
/// the order is total and `0.0`, `-0.0` stay distinct.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Lit(u64);

impl Lit {
    /// Wrap a value.
    pub fn new(v: f64) -> Self {
        Lit(v.to_bits())
    }
    /// The value.
    pub fn value(self) -> f64 {
        f64::from_bits(self.0)
    }
}

impl fmt::Debug for Lit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.value(), f)
    }
}

impl fmt::Display for Lit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Rust prints the shortest string that reads back as the same f64.
        fmt::Display::fmt(&self.value(), f)
    }
}

impl FromStr for Lit {
    type Err = std::num::ParseFloatError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        s.parse::<f64>().map(Lit::new)
    }
}

/// A leaf (parameter, field, gradient component, coordinate) by its index in the
/// run's leaf table; printed `v<index>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct LeafId(u32);

impl fmt::Display for LeafId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "v{}", self.0)
    }
}

impl FromStr for LeafId {
    type Err = ();
    fn from_str(s: &str) -> Result<Self, ()> {
        s.strip_prefix('v')
            .and_then(|d| d.parse::<u32>().ok())
            .map(LeafId)
            .ok_or(())
    }
}

define_language! {
    /// The IR as an e-graph language. `powi`'s second child is the class of an
    /// integer literal; selects take `(lhs rhs then otherwise)`. Variants are
    /// the IR's operations of the same names.
    #[allow(missing_docs)]
    pub enum Math {
        "+" = Add([Id; 2]),
        "-" = Sub([Id; 2]),
        "*" = Mul([Id; 2]),
        "/" = Div([Id; 2]),
        "pow" = Pow([Id; 2]),
        "min" = Min([Id; 2]),
        "max" = Max([Id; 2]),
        "atan2" = Atan2([Id; 2]),
        "neg" = Neg([Id; 1]),
        "sqrt" = Sqrt([Id; 1]),
        "ln" = Ln([Id; 1]),
        "exp" = Exp([Id; 1]),
        "tanh" = Tanh([Id; 1]),
        "abs" = Abs([Id; 1]),
        "sin" = Sin([Id; 1]),
        "cos" = Cos([Id; 1]),
        "powi" = Powi([Id; 2]),
        "lt" = Lt([Id; 4]),
        "le" = Le([Id; 4]),
        "gt" = Gt([Id; 4]),
        "ge" = Ge([Id; 4]),
        Num(Lit),
        Leaf(LeafId),
    }
}

/// What the analysis knows about every value of an e-class.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facts {
    /// The class's value, if it is a constant (always finite).
    pub constant: Option<Lit>,
    /// Proven ≠ 0 (under the no-underflow assumption).
    pub nonzero: bool,
    /// Proven > 0 (under the no-underflow assumption); implies `nonzero`.
    pub positive: bool,
}

/// Constant folding and sign facts.
#[derive(Default)]
pub struct Folding;

type Graph = EGraph<Math, Folding>;

fn finite(v: f64) -> Option<Lit> {
    v.is_finite().then(|| Lit::new(v))
}

/// The integer exponent of a `powi` node's exponent class.
fn int_exponent(eg: &Graph, id: Id) -> Option<i32> {
    let v = eg[id].data.constant?.value();
    (v.fract() == 0.0 && (f64::from(i32::MIN)..=f64::from(i32::MAX)).contains(&v))
        .then_some(v as i32)
}

fn select_cmp(node: &Math) -> Option<Cmp> {
    match node {
        Math::Lt(_) => Some(Cmp::Lt),
        Math::Le(_) => Some(Cmp::Le),
        Math::Gt(_) => Some(Cmp::Gt),
        Math::Ge(_) => Some(Cmp::Ge),
        Math::Add(_)
        | Math::Sub(_)
        | Math::Mul(_)
        | Math::Div(_)
        | Math::Pow(_)
        | Math::Min(_)
        | Math::Max(_)
        | Math::Atan2(_)
        | Math::Neg(_)
        | Math::Sqrt(_)
        | Math::Ln(_)
        | Math::Exp(_)
        | Math::Tanh(_)
        | Math::Abs(_)
        | Math::Sin(_)
        | Math::Cos(_)
        | Math::Powi(_)
        | Math::Num(_)
        | Math::Leaf(_) => None,
    }
}

impl Analysis<Math> for Folding {
    type Data = Facts;

    fn make(eg: &mut Graph, n: &Math) -> Facts {
        let d = |i: &Id| eg[*i].data;
        let c = |i: &Id| eg[*i].data.constant.map(Lit::value);
        let un = |op: UnaryOp, a: &Id| c(a).and_then(|a| finite(apply_unary(op, a)));
        let bin = |op: BinaryOp, [a, b]: &[Id; 2]| match (c(a), c(b)) {
            (Some(a), Some(b)) => finite(apply_binary(op, a, b)),
            _ => None,
        };
        let (constant, nonzero, positive) = match n {
            Math::Num(l) => {
                let v = l.value();
                (finite(v), v != 0.0 && !v.is_nan(), v > 0.0)
            }
            Math::Leaf(_) => (None, false, false),
            Math::Add(ab) => {
                let p = d(&ab[0]).positive && d(&ab[1]).positive;
                (bin(BinaryOp::Add, ab), p, p)
            }
            Math::Sub(ab) => (bin(BinaryOp::Sub, ab), false, false),
            Math::Mul(ab) => (
                bin(BinaryOp::Mul, ab),
                d(&ab[0]).nonzero && d(&ab[1]).nonzero,
                d(&ab[0]).positive && d(&ab[1]).positive,
            ),
            Math::Div(ab) => (
                bin(BinaryOp::Div, ab),
                d(&ab[0]).nonzero && d(&ab[1]).nonzero,
                d(&ab[0]).positive && d(&ab[1]).positive,
            ),
            Math::Pow(ab) => {
                let p = d(&ab[0]).positive;
                (bin(BinaryOp::Pow, ab), p, p)
            }
            Math::Min(ab) => {
                let p = d(&ab[0]).positive && d(&ab[1]).positive;
                (bin(BinaryOp::Min, ab), p, p)
            }
            Math::Max(ab) => {
                let p = d(&ab[0]).positive || d(&ab[1]).positive;
                (bin(BinaryOp::Max, ab), p, p)
            }
            Math::Atan2(ab) => (bin(BinaryOp::Atan2, ab), false, false),
            Math::Neg([a]) => (un(UnaryOp::Neg, a), d(a).nonzero, false),
            Math::Sqrt([a]) => (un(UnaryOp::Sqrt, a), d(a).positive, d(a).positive),
            Math::Ln([a]) => (un(UnaryOp::Ln, a), false, false),
            // exp(a) > 0 for every a that does not underflow.
            Math::Exp([a]) => (un(UnaryOp::Exp, a), true, true),
            Math::Tanh([a]) => (un(UnaryOp::Tanh, a), d(a).nonzero, d(a).positive),
            Math::Abs([a]) => (un(UnaryOp::Abs, a), d(a).nonzero, d(a).nonzero),
            Math::Sin([a]) => (un(UnaryOp::Sin, a), false, false),
            Math::Cos([a]) => (un(UnaryOp::Cos, a), false, false),
            Math::Powi([a, n]) => {
                let k = int_exponent(eg, *n);
                let constant = match (c(a), k) {
                    (Some(a), Some(k)) => finite(a.powi(k)),
                    _ => None,
                };
                let even = k.is_some_and(|k| k % 2 == 0);
                let positive = d(a).positive || (even && d(a).nonzero);
                (constant, d(a).nonzero, positive)
            }
            Math::Lt(ch) | Math::Le(ch) | Math::Gt(ch) | Math::Ge(ch) => {
                let cmp = select_cmp(n).expect("a select node");
                let constant = match (c(&ch[0]), c(&ch[1])) {
                    (Some(l), Some(r)) => {
                        if cmp.holds(l, r) {
                            d(&ch[2]).constant
                        } else {
                            d(&ch[3]).constant
                        }
                    }
                    _ => None,
                };
                (
                    constant,
                    d(&ch[2]).nonzero && d(&ch[3]).nonzero,
                    d(&ch[2]).positive && d(&ch[3]).positive,
                )
            }
        };
        let constant_positive = constant.is_some_and(|l| l.value() > 0.0);
        let constant_nonzero = constant.is_some_and(|l| l.value() != 0.0);
        Facts {
            constant,
            nonzero: nonzero || positive || constant_nonzero,
            positive: positive || constant_positive,
        }
    }

    fn merge(&mut self, to: &mut Facts, from: Facts) -> DidMerge {
        let mut to_changed = false;
        let mut from_changed = false;
        match (to.constant, from.constant) {
            (None, Some(c)) => {
                to.constant = Some(c);
                to_changed = true;
            }
            (Some(_), None) => from_changed = true,
            // Two folds of the same value by different roundings: keep the one
            // already there (a deterministic choice).
            (Some(a), Some(b)) => from_changed = a != b,
            (None, None) => {}
        }
        for (t, f) in [
            (&mut to.nonzero, from.nonzero),
            (&mut to.positive, from.positive),
        ] {
            if f && !*t {
                *t = true;
                to_changed = true;
            }
            if *t && !f {
                from_changed = true;
            }
        }
        DidMerge(to_changed, from_changed)
    }

    fn modify(eg: &mut Graph, id: Id) {
        if let Some(c) = eg[id].data.constant {
            let lit = eg.add(Math::Num(c));
            eg.union(id, lit);
            // A constant class is its literal: nothing else in it can be cheaper,
            // and dropping the rest keeps rules from searching dead terms.
            eg[id].nodes.retain(|n| n.is_leaf());
        }
    }
}

/// `c · x` in place of `x / c` for a literal `c` whose reciprocal is a normal
/// number. Rounds twice instead of once: the result differs from the division by at
/// most 1 ulp in practice (bounded by 2 ulp: `RN(x·RN(1/c))` vs `RN(x/c)`), and is
/// exact when `c` is a power of two.
struct MulByReciprocal {
    x: egg::Var,
    c: egg::Var,
}

impl Applier<Math, Folding> for MulByReciprocal {
    fn apply_one(
        &self,
        eg: &mut Graph,
        eclass: Id,
        subst: &Subst,
        _ast: Option<&PatternAst<Math>>,
        _rule: Symbol,
    ) -> Vec<Id> {
        let Some(c) = eg[subst[self.c]].data.constant else {
            return vec![];
        };
        let r = 1.0 / c.value();
        if !r.is_normal() {
            return vec![];
        }
        let rid = eg.add(Math::Num(Lit::new(r)));
        let m = eg.add(Math::Mul([subst[self.x], rid]));
        if eg.union(eclass, m) {
            vec![eclass]
        } else {
            vec![]
        }
    }
}

fn var(s: &str) -> egg::Var {
    s.parse().expect("a pattern variable")
}

fn nonzero(v: &str) -> impl Fn(&mut Graph, Id, &Subst) -> bool {
    let v = var(v);
    move |eg, _, s| eg[s[v]].data.nonzero
}

fn positive(v: &str) -> impl Fn(&mut Graph, Id, &Subst) -> bool {
    let v = var(v);
    move |eg, _, s| eg[s[v]].data.positive
}

/// Largest |n| a merged `powi` exponent may reach (beyond, binary exponentiation
/// stops paying and overflow becomes likely).
const MAX_MERGED_EXPONENT: i32 = 32;

/// `?a` and `?b` are integer exponents whose combination by `f` stays small.
fn small_exponents(
    a: &str,
    b: &str,
    f: fn(i32, i32) -> Option<i32>,
) -> impl Fn(&mut Graph, Id, &Subst) -> bool {
    let (a, b) = (var(a), var(b));
    move |eg, _, s| match (int_exponent(eg, s[a]), int_exponent(eg, s[b])) {
        (Some(x), Some(y)) => f(x, y).is_some_and(|n| n.abs() <= MAX_MERGED_EXPONENT),
        _ => false,
    }
}

/// Neither `?a` nor `?b` is a leaf or literal. For weights that are leaves, the
/// (1 − p − q) of a three-way mixture is one value every mixture by the same
/// weights shares (mobilities, densities), which a tree's cost does not see; the
/// three-way interpolation rule is kept to computed weights such as P(φ).
fn computed(a: &str, b: &str) -> impl Fn(&mut Graph, Id, &Subst) -> bool {
    let (a, b) = (var(a), var(b));
    move |eg, _, s| {
        let is_value = |id: Id| eg[id].nodes.iter().all(|n| !n.is_leaf());
        is_value(s[a]) && is_value(s[b])
    }
}

fn constants(a: &str, b: &str) -> impl Fn(&mut Graph, Id, &Subst) -> bool {
    let (a, b) = (var(a), var(b));
    move |eg, _, s| eg[s[a]].data.constant.is_some() && eg[s[b]].data.constant.is_some()
}

fn small_integer(c: &str) -> impl Fn(&mut Graph, Id, &Subst) -> bool {
    let c = var(c);
    move |eg, _, s| {
        eg[s[c]].data.constant.is_some_and(|l| {
            let v = l.value();
            v.fract() == 0.0 && v.abs() <= f64::from(MAX_MERGED_EXPONENT)
        })
    }
}

/// The comparison of a select holds (`Some(true)`), fails, or is not constant.
fn select_decided(cmp: Cmp, want: bool) -> impl Fn(&mut Graph, Id, &Subst) -> bool {
    let (l, r) = (var("?l"), var("?r"));
    move |eg, _, s| match (eg[s[l]].data.constant, eg[s[r]].data.constant) {
        (Some(a), Some(b)) => cmp.holds(a.value(), b.value()) == want,
        _ => false,
    }
}

/// Names of the associativity and commutativity rules, which run only in the
/// second phase.
pub const AC_RULES: [&str; 7] = [
    "comm-add",
    "comm-mul",
    "assoc-add",
    "assoc-add-rev",
    "assoc-mul",
    "assoc-mul-rev",
    "sub-as-add",
];

/// Names of the rules that run only in the first phase: deep patterns whose
/// search cost grows with the sums and products associativity adds (run in both
/// phases they doubled the reference bundle's simplification time), and which
/// match the terms as derived.
pub const FIRST_PHASE_ONLY_RULES: [&str; 5] = [
    "lerp",
    "lerp2",
    "factor-square-add",
    "factor-square-sub",
    "factor-sub-square",
];

/// The rules, each with its floating-point assumption.
pub fn rules() -> Vec<Rewrite<Math, Folding>> {
    let mut rs: Vec<Rewrite<Math, Folding>> = vec![
        // --- Identities.
        // exact (x + 0 = x except −0 + 0 = +0: only the sign of a zero changes).
        rewrite!("add-0"; "(+ ?a 0)" => "?a"),
        // exact.
        rewrite!("sub-0"; "(- ?a 0)" => "?a"),
        // exact up to the sign of a zero result.
        rewrite!("0-sub"; "(- 0 ?a)" => "(neg ?a)"),
        // finite a: a − a = 0 (false for ±∞, NaN).
        rewrite!("sub-self"; "(- ?a ?a)" => "0"),
        // exact.
        rewrite!("mul-1"; "(* ?a 1)" => "?a"),
        // finite a: a · 0 = ±0.
        rewrite!("mul-0"; "(* ?a 0)" => "0"),
        // exact.
        rewrite!("mul-neg1"; "(* ?a -1)" => "(neg ?a)"),
        // exact.
        rewrite!("div-1"; "(/ ?a 1)" => "?a"),
        // finite a, proven a ≠ 0.
        rewrite!("div-self"; "(/ ?a ?a)" => "1" if nonzero("?a")),
        // proven b ≠ 0.
        rewrite!("0-div"; "(/ 0 ?b)" => "0" if nonzero("?b")),
        // proven b ≠ 0, no overflow of a·b.
        rewrite!("mul-div-cancel"; "(/ (* ?a ?b) ?b)" => "?a" if nonzero("?b")),
        // exact: x⁰ = 1 for every x (f64::powi agrees).
        rewrite!("powi-0"; "(powi ?a 0)" => "1"),
        // exact.
        rewrite!("powi-1"; "(powi ?a 1)" => "?a"),
        // exact.
        rewrite!("min-self"; "(min ?a ?a)" => "?a"),
        // exact.
        rewrite!("max-self"; "(max ?a ?a)" => "?a"),
        // --- Negation. All exact (negation only flips the sign bit).
        rewrite!("neg-neg"; "(neg (neg ?a))" => "?a"),
        rewrite!("add-neg"; "(+ ?a (neg ?b))" => "(- ?a ?b)"),
        rewrite!("sub-neg"; "(- ?a (neg ?b))" => "(+ ?a ?b)"),
        rewrite!("neg-add-neg"; "(+ (neg ?a) ?b)" => "(- ?b ?a)"),
        rewrite!("mul-neg"; "(* (neg ?a) ?b)" => "(neg (* ?a ?b))"),
        rewrite!("div-neg-num"; "(/ (neg ?a) ?b)" => "(neg (/ ?a ?b))"),
        rewrite!("div-neg-den"; "(/ ?a (neg ?b))" => "(neg (/ ?a ?b))"),
        rewrite!("abs-neg"; "(abs (neg ?a))" => "(abs ?a)"),
        // exact up to the sign of a zero result.
        rewrite!("neg-sub"; "(neg (- ?a ?b))" => "(- ?b ?a)"),
        // --- Powers.
        // exact: f64::powi(a, 2) is a·a.
        rewrite!("square"; "(* ?a ?a)" => "(powi ?a 2)"),
        // exact: a + a = 2a.
        rewrite!("double"; "(+ ?a ?a)" => "(* 2 ?a)"),
        // rounding: xᵃ·xᵇ = xᵃ⁺ᵇ (binary exponentiation rounds differently).
        rewrite!("powi-mul"; "(* (powi ?x ?a) (powi ?x ?b))" => "(powi ?x (+ ?a ?b))"
            if small_exponents("?a", "?b", i32::checked_add)),
        rewrite!("powi-mul-x"; "(* ?x (powi ?x ?a))" => "(powi ?x (+ ?a 1))"
            if small_exponents("?a", "?a", |a, _| a.checked_add(1))),
        rewrite!("powi-powi"; "(powi (powi ?x ?a) ?b)" => "(powi ?x (* ?a ?b))"
            if small_exponents("?a", "?b", i32::checked_mul)),
        // rounding: powf with an integral exponent is the integer power (glibc's
        // powf is correctly rounded to < 1 ulp; powi rounds per product).
        rewrite!("pow-int"; "(pow ?x ?c)" => "(powi ?x ?c)" if small_integer("?c")),
        // rounding (< 1 ulp): x^0.5 = √x for finite x ≥ 0.
        rewrite!("pow-half"; "(pow ?x 0.5)" => "(sqrt ?x)"),
        // --- Factoring and division (rounding; no overflow).
        rewrite!("factor-add"; "(+ (* ?a ?b) (* ?a ?c))" => "(* ?a (+ ?b ?c))"),
        rewrite!("factor-sub"; "(- (* ?a ?b) (* ?a ?c))" => "(* ?a (- ?b ?c))"),
        rewrite!("factor-add-1"; "(+ ?a (* ?a ?c))" => "(* ?a (+ 1 ?c))"),
        // A common factor x of a square and a first power, as the product rule
        // leaves it in d(u²v²) = 2u u′ v² + 2u² v v′.
        rewrite!("factor-square-add"; "(+ (* ?a (powi ?x 2)) (* ?b ?x))"
            => "(* ?x (+ (* ?a ?x) ?b))"),
        rewrite!("factor-square-sub"; "(- (* ?a (powi ?x 2)) (* ?b ?x))"
            => "(* ?x (- (* ?a ?x) ?b))"),
        rewrite!("factor-sub-square"; "(- (* ?b ?x) (* ?a (powi ?x 2)))"
            => "(* ?x (- ?b (* ?a ?x)))"),
        // An interpolation by weights summing to 1: (1 − p)·a + p·b = a + p(b − a).
        rewrite!("lerp"; "(+ (* (- 1 ?p) ?a) (* ?p ?b))" => "(+ ?a (* ?p (- ?b ?a)))"),
        rewrite!("lerp2"; "(+ (+ (* (- (- 1 ?p) ?q) ?a) (* ?p ?b)) (* ?q ?c))"
            => "(+ (+ ?a (* ?p (- ?b ?a))) (* ?q (- ?c ?a)))" if computed("?p", "?q")),
        rewrite!("div-div"; "(/ (/ ?a ?b) ?c)" => "(/ ?a (* ?b ?c))"),
        rewrite!("div-mul"; "(* (/ ?a ?b) ?c)" => "(/ (* ?a ?c) ?b)"),
        rewrite!("mul-recip"; "(* ?a (/ 1 ?b))" => "(/ ?a ?b)"),
        rewrite!("div-add"; "(+ (/ ?a ?c) (/ ?b ?c))" => "(/ (+ ?a ?b) ?c)"),
        rewrite!("div-sub"; "(- (/ ?a ?c) (/ ?b ?c))" => "(/ (- ?a ?b) ?c)"),
        rewrite!("div-const"; "(/ ?x ?c)" => { MulByReciprocal { x: var("?x"), c: var("?c") } }),
        // exact: −a − b = −(a + b) (rounding is symmetric in sign).
        rewrite!("neg-sub-neg"; "(- (neg ?a) ?b)" => "(neg (+ ?a ?b))"),
        // rounding: a common last term cancels, (a + c) − (b + c) = a − b.
        rewrite!("cancel-add"; "(- (+ ?a ?c) (+ ?b ?c))" => "(- ?a ?b)"),
        rewrite!("cancel-add-left"; "(- (+ ?c ?a) (+ ?c ?b))" => "(- ?a ?b)"),
        rewrite!("cancel-add-self"; "(- (+ ?a ?c) ?c)" => "?a"),
        rewrite!("cancel-add-self-left"; "(- (+ ?c ?a) ?c)" => "?a"),
        // --- Constants gathered (guarded associativity: it fires only when two
        // literals meet, so it cannot blow up). Rounding.
        rewrite!("mul-const-const"; "(* ?a (* ?b ?x))" => "(* (* ?a ?b) ?x)"
            if constants("?a", "?b")),
        rewrite!("mul-const-const-r"; "(* ?a (* ?x ?b))" => "(* (* ?a ?b) ?x)"
            if constants("?a", "?b")),
        rewrite!("mul-const-const-l"; "(* (* ?a ?x) ?b)" => "(* (* ?a ?b) ?x)"
            if constants("?a", "?b")),
        rewrite!("mul-const-const-lr"; "(* (* ?x ?a) ?b)" => "(* (* ?a ?b) ?x)"
            if constants("?a", "?b")),
        rewrite!("add-const-const"; "(+ ?a (+ ?b ?x))" => "(+ (+ ?a ?b) ?x)"
            if constants("?a", "?b")),
        rewrite!("add-const-const-r"; "(+ ?a (+ ?x ?b))" => "(+ (+ ?a ?b) ?x)"
            if constants("?a", "?b")),
        // exact: a literal absorbs a negation.
        rewrite!("neg-mul-const"; "(neg (* ?c ?x))" => "(* (neg ?c) ?x)" if constants("?c", "?c")),
        // exact: a literal's sign moves into the literal.
        rewrite!("mul-const-neg"; "(* ?c (neg ?x))" => "(* (neg ?c) ?x)" if constants("?c", "?c")),
        // --- Elementary functions.
        // no overflow of exp a.
        rewrite!("ln-exp"; "(ln (exp ?a))" => "?a"),
        // proven a > 0.
        rewrite!("exp-ln"; "(exp (ln ?a))" => "?a" if positive("?a")),
        // rounding, no overflow: eᵃ·eᵇ = eᵃ⁺ᵇ.
        rewrite!("exp-mul"; "(* (exp ?a) (exp ?b))" => "(exp (+ ?a ?b))"),
        // --- Associativity and commutativity (rounding for associativity). These
        // are what blows an e-graph up; the backoff scheduler bans a rule for a
        // while after it matches too often, and the node limit ends the run.
        rewrite!("comm-add"; "(+ ?a ?b)" => "(+ ?b ?a)"),
        rewrite!("comm-mul"; "(* ?a ?b)" => "(* ?b ?a)"),
        rewrite!("assoc-add"; "(+ ?a (+ ?b ?c))" => "(+ (+ ?a ?b) ?c)"),
        rewrite!("assoc-add-rev"; "(+ (+ ?a ?b) ?c)" => "(+ ?a (+ ?b ?c))"),
        rewrite!("assoc-mul"; "(* ?a (* ?b ?c))" => "(* (* ?a ?b) ?c)"),
        rewrite!("assoc-mul-rev"; "(* (* ?a ?b) ?c)" => "(* ?a (* ?b ?c))"),
        // exact: a − b = a + (−b); with add-neg it lets terms move across a minus.
        rewrite!("sub-as-add"; "(- ?a ?b)" => "(+ ?a (neg ?b))"),
    ];
    // exact: a select whose comparison is between constants is its branch.
    for (name, cmp) in [
        ("lt", Cmp::Lt),
        ("le", Cmp::Le),
        ("gt", Cmp::Gt),
        ("ge", Cmp::Ge),
    ] {
        // exact: both branches equal.
        let same: egg::Pattern<Math> = format!("({name} ?l ?r ?t ?t)").parse().expect("pattern");
        let t: egg::Pattern<Math> = "?t".parse().expect("pattern");
        rs.push(Rewrite::new(format!("{name}-same"), same, t).expect("rule"));
        let pat: egg::Pattern<Math> = format!("({name} ?l ?r ?t ?e)").parse().expect("pattern");
        let then: egg::Pattern<Math> = "?t".parse().expect("pattern");
        let other: egg::Pattern<Math> = "?e".parse().expect("pattern");
        rs.push(
            Rewrite::new(
                format!("{name}-true"),
                pat.clone(),
                egg::ConditionalApplier {
                    condition: select_decided(cmp, true),
                    applier: then,
                },
            )
            .expect("rule"),
        );
        rs.push(
            Rewrite::new(
                format!("{name}-false"),
                pat,
                egg::ConditionalApplier {
                    condition: select_decided(cmp, false),
                    applier: other,
                },
            )
            .expect("rule"),
        );
    }
    rs
}

/// Limits of one equality-saturation run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Stop once the e-graph holds this many e-nodes (`ONSAGER_EGG_NODE_LIMIT`).
    pub node_limit: usize,
    /// Stop each of the two phases after this many iterations
    /// (`ONSAGER_EGG_ITER_LIMIT`).
    pub iter_limit: usize,
    /// Safety net: stop each phase after this wall time
    /// (`ONSAGER_EGG_TIME_LIMIT_MS`). The
    /// default is far above what the node and iteration limits allow, so the
    /// result never depends on the machine's speed.
    pub time_limit: Duration,
}

/// 20 000 e-nodes and 8 iterations per phase: the reference model's whole bundle
/// stops on the iteration limit at about 13 000 nodes in a few hundred milliseconds
/// unoptimised; more iterations or nodes bought no cheaper kernels there (measured
/// with the `pipeline` bench). 60 s of wall time is never reached by such runs, so
/// the output never depends on the machine's speed.
impl Default for Limits {
    fn default() -> Self {
        Limits {
            node_limit: 20_000,
            iter_limit: 8,
            time_limit: Duration::from_secs(60),
        }
    }
}

impl Limits {
    /// The defaults, each overridden by its environment variable when set.
    pub fn from_env() -> Result<Limits, SimplifyError> {
        let mut l = Limits::default();
        let read = |key: &'static str| -> Result<Option<u64>, SimplifyError> {
            match std::env::var(key) {
                Ok(v) => v
                    .trim()
                    .parse::<u64>()
                    .map(Some)
                    .map_err(|_| SimplifyError::BadLimit { var: key, value: v }),
                Err(std::env::VarError::NotPresent) => Ok(None),
                Err(std::env::VarError::NotUnicode(_)) => Err(SimplifyError::BadLimit {
                    var: key,
                    value: "<not unicode>".into(),
                }),
            }
        };
        if let Some(n) = read("ONSAGER_EGG_NODE_LIMIT")? {
            l.node_limit = n as usize;
        }
        if let Some(n) = read("ONSAGER_EGG_ITER_LIMIT")? {
            l.iter_limit = n as usize;
        }
        if let Some(ms) = read("ONSAGER_EGG_TIME_LIMIT_MS")? {
            l.time_limit = Duration::from_millis(ms);
        }
        Ok(l)
    }
}

/// Why simplification failed.
#[derive(Clone, Debug, PartialEq)]
pub enum SimplifyError {
    /// An environment variable holds something other than a non-negative integer.
    BadLimit {
        /// The variable.
        var: &'static str,
        /// Its value.
        value: String,
    },
    /// Extraction produced a `powi` whose exponent is not an integer literal.
    NonIntegerExponent(String),
}

impl fmt::Display for SimplifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimplifyError::BadLimit { var, value } => {
                write!(f, "{var} must be a non-negative integer, got `{value}`")
            }
            SimplifyError::NonIntegerExponent(s) => {
                write!(f, "extracted powi with a non-integer exponent `{s}`")
            }
        }
    }
}

impl std::error::Error for SimplifyError {}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct SimplifyReport {
    /// Iterations of rule application, both phases.
    pub iterations: usize,
    /// E-nodes in the final e-graph.
    pub egraph_nodes: usize,
    /// E-classes in the final e-graph.
    pub classes: usize,
    /// Why each phase stopped, as `local: <reason>; all: <reason>` with reasons
    /// `Saturated`, `NodeLimit(n)`, `IterationLimit(n)`, `TimeLimit(s)`.
    pub stop_reason: String,
    /// DAG cost of the input roots ([`dag_cost`]).
    pub cost_before: f64,
    /// DAG cost of the returned roots.
    pub cost_after: f64,
    /// Roots for which the input was kept because extraction was not cheaper.
    pub kept_input: usize,
}

/// The simplified roots, in input order, and the report.
#[derive(Clone, Debug)]
pub struct Simplified {
    /// One expression per input root.
    pub exprs: Vec<Expr>,
    /// What the run did.
    pub report: SimplifyReport,
}

/// Adds expressions to the e-graph, numbering leaves in order of first appearance.
/// Every polynomial subterm of degree ≥ 2 in one field ([`crate::polynomial`]) gets
/// its factored Horner form in its class: factoring a polynomial of higher degree
/// than its terms show is out of reach of local rewrites.
struct Loader {
    leaves: Vec<Var>,
    leaf_index: HashMap<Var, u32>,
    memo: HashMap<usize, Id>,
    polynomials: PolynomialMemo,
    /// The factored forms added, kept alive so no address in `memo` is reused.
    offered: Vec<Expr>,
    /// Adding a factored form, whose own subterms get none.
    offering: bool,
}

impl Loader {
    fn leaf(&mut self, eg: &mut Graph, v: Var) -> Id {
        let next = self.leaves.len() as u32;
        let i = *self.leaf_index.entry(v.clone()).or_insert_with(|| {
            self.leaves.push(v);
            next
        });
        eg.add(Math::Leaf(LeafId(i)))
    }

    fn add(&mut self, eg: &mut Graph, e: &Expr) -> Id {
        let key = crate::cost::addr(e);
        if let Some(&id) = self.memo.get(&key) {
            return id;
        }
        let id = match e.node() {
            Node::Num(v) => eg.add(Math::Num(Lit::new(*v))),
            Node::Param(n) => self.leaf(eg, Var::Param(n.clone())),
            Node::Field(n) => self.leaf(eg, Var::Field(n.clone())),
            Node::Grad(n, a) => self.leaf(eg, Var::Grad(n.clone(), *a)),
            Node::Coord(a) => self.leaf(eg, Var::Coord(*a)),
            Node::Unary(op, a) => {
                let a = self.add(eg, a);
                eg.add(match op {
                    UnaryOp::Neg => Math::Neg([a]),
                    UnaryOp::Sqrt => Math::Sqrt([a]),
                    UnaryOp::Ln => Math::Ln([a]),
                    UnaryOp::Exp => Math::Exp([a]),
                    UnaryOp::Tanh => Math::Tanh([a]),
                    UnaryOp::Abs => Math::Abs([a]),
                    UnaryOp::Sin => Math::Sin([a]),
                    UnaryOp::Cos => Math::Cos([a]),
                })
            }
            Node::Binary(op, a, b) => {
                let a = self.add(eg, a);
                let b = self.add(eg, b);
                let ab = [a, b];
                eg.add(match op {
                    BinaryOp::Add => Math::Add(ab),
                    BinaryOp::Sub => Math::Sub(ab),
                    BinaryOp::Mul => Math::Mul(ab),
                    BinaryOp::Div => Math::Div(ab),
                    BinaryOp::Pow => Math::Pow(ab),
                    BinaryOp::Min => Math::Min(ab),
                    BinaryOp::Max => Math::Max(ab),
                    BinaryOp::Atan2 => Math::Atan2(ab),
                })
            }
            Node::Powi(a, n) => {
                let a = self.add(eg, a);
                let n = eg.add(Math::Num(Lit::new(f64::from(*n))));
                eg.add(Math::Powi([a, n]))
            }
            Node::Select {
                cmp,
                lhs,
                rhs,
                then,
                otherwise,
            } => {
                let ch = [
                    self.add(eg, lhs),
                    self.add(eg, rhs),
                    self.add(eg, then),
                    self.add(eg, otherwise),
                ];
                eg.add(match cmp {
                    Cmp::Lt => Math::Lt(ch),
                    Cmp::Le => Math::Le(ch),
                    Cmp::Gt => Math::Gt(ch),
                    Cmp::Ge => Math::Ge(ch),
                })
            }
        };
        let id = if self.offering {
            id
        } else {
            self.offer_factored(eg, e, id)
        };
        self.memo.insert(key, id);
        id
    }

    /// Union `e`'s class `id` with `e`'s factored form if `e` is a polynomial.
    fn offer_factored(&mut self, eg: &mut Graph, e: &Expr, id: Id) -> Id {
        let is_polynomial_op = match e.node() {
            Node::Binary(BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul, _, _)
            | Node::Unary(UnaryOp::Neg, _)
            | Node::Powi(..) => true,
            Node::Num(_)
            | Node::Param(_)
            | Node::Field(_)
            | Node::Grad(..)
            | Node::Coord(_)
            | Node::Unary(
                UnaryOp::Sqrt
                | UnaryOp::Ln
                | UnaryOp::Exp
                | UnaryOp::Tanh
                | UnaryOp::Abs
                | UnaryOp::Sin
                | UnaryOp::Cos,
                _,
            )
            | Node::Binary(
                BinaryOp::Div | BinaryOp::Pow | BinaryOp::Min | BinaryOp::Max | BinaryOp::Atan2,
                _,
                _,
            )
            | Node::Select { .. } => false,
        };
        if !is_polynomial_op {
            return id;
        }
        let Some(f) = polynomial(e, &mut self.polynomials).and_then(|p| factored(&p)) else {
            return id;
        };
        if f == *e {
            return id;
        }
        self.offering = true;
        let fid = self.add(eg, &f);
        self.offering = false;
        self.offered.push(f);
        eg.union(id, fid);
        eg.find(id)
    }
}

/// Extraction cost: the cost model's weight, then the term size, then a structural
/// hash of the term, compared in that order. The hash makes ties between distinct
/// equally cheap terms break the same way whatever the e-class ids.
#[derive(Clone, Debug, PartialEq, PartialOrd)]
pub struct TermCost {
    /// Weight in the cost model (tree cost).
    pub weight: f64,
    /// Number of nodes.
    pub size: u64,
    /// Structural hash.
    pub tiebreak: u64,
}

struct KernelCost<'a> {
    eg: &'a Graph,
}

/// 64-bit mixing (splitmix64's finaliser): a fixed function, not a seeded hasher.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn op_tag(n: &Math) -> u64 {
    match n {
        Math::Add(_) => 1,
        Math::Sub(_) => 2,
        Math::Mul(_) => 3,
        Math::Div(_) => 4,
        Math::Pow(_) => 5,
        Math::Min(_) => 6,
        Math::Max(_) => 7,
        Math::Atan2(_) => 8,
        Math::Neg(_) => 9,
        Math::Sqrt(_) => 10,
        Math::Ln(_) => 11,
        Math::Exp(_) => 12,
        Math::Tanh(_) => 13,
        Math::Abs(_) => 14,
        Math::Sin(_) => 15,
        Math::Cos(_) => 16,
        Math::Powi(_) => 17,
        Math::Lt(_) => 18,
        Math::Le(_) => 19,
        Math::Gt(_) => 20,
        Math::Ge(_) => 21,
        Math::Num(l) => mix(22 ^ l.0),
        Math::Leaf(LeafId(i)) => mix(23 ^ (u64::from(*i) << 8)),
    }
}

impl CostFunction<Math> for KernelCost<'_> {
    type Cost = TermCost;
    fn cost<C>(&mut self, n: &Math, mut costs: C) -> TermCost
    where
        C: FnMut(Id) -> TermCost,
    {
        let own = match n {
            Math::Num(_) | Math::Leaf(_) => 0.0,
            Math::Add(_) | Math::Sub(_) | Math::Mul(_) | Math::Min(_) | Math::Max(_) => {
                binary_cost(BinaryOp::Add)
            }
            Math::Div(_) => binary_cost(BinaryOp::Div),
            Math::Pow(_) | Math::Atan2(_) => binary_cost(BinaryOp::Pow),
            Math::Neg(_) | Math::Abs(_) => unary_cost(UnaryOp::Neg),
            Math::Sqrt(_) => unary_cost(UnaryOp::Sqrt),
            Math::Ln(_) | Math::Exp(_) => unary_cost(UnaryOp::Ln),
            Math::Tanh(_) | Math::Sin(_) | Math::Cos(_) => unary_cost(UnaryOp::Tanh),
            Math::Powi([_, k]) => match int_exponent(self.eg, *k) {
                Some(k) => powi_cost(k),
                None => f64::INFINITY,
            },
            Math::Lt(_) | Math::Le(_) | Math::Gt(_) | Math::Ge(_) => SELECT,
        };
        let mut c = TermCost {
            weight: own,
            size: 1,
            tiebreak: op_tag(n),
        };
        for (k, &ch) in n.children().iter().enumerate() {
            let cc = costs(ch);
            // The exponent literal of a powi is an immediate, not a value to compute.
            if !(matches!(n, Math::Powi(_)) && k == 1) {
                c.weight += cc.weight;
            }
            c.size = c.size.saturating_add(cc.size);
            c.tiebreak = mix(c.tiebreak.rotate_left(5) ^ cc.tiebreak);
        }
        c
    }
}

fn to_expr(rec: &RecExpr<Math>, leaves: &[Var]) -> Result<Expr, SimplifyError> {
    let nodes = rec.as_ref();
    let mut built: Vec<Expr> = Vec::with_capacity(nodes.len());
    for n in nodes {
        let get = |i: &Id| built[usize::from(*i)].clone();
        let un = |op: UnaryOp, [a]: &[Id; 1]| Expr::new(Node::Unary(op, get(a)));
        let bin = |op: BinaryOp, [a, b]: &[Id; 2]| Expr::new(Node::Binary(op, get(a), get(b)));
        let sel = |cmp: Cmp, ch: &[Id; 4]| {
            Expr::select(cmp, get(&ch[0]), get(&ch[1]), get(&ch[2]), get(&ch[3]))
        };
        let e = match n {
            Math::Num(l) => Expr::num(l.value()),
            Math::Leaf(LeafId(i)) => leaves[*i as usize].expr(),
            Math::Add(ab) => bin(BinaryOp::Add, ab),
            Math::Sub(ab) => bin(BinaryOp::Sub, ab),
            Math::Mul(ab) => bin(BinaryOp::Mul, ab),
            Math::Div(ab) => bin(BinaryOp::Div, ab),
            Math::Pow(ab) => bin(BinaryOp::Pow, ab),
            Math::Min(ab) => bin(BinaryOp::Min, ab),
            Math::Max(ab) => bin(BinaryOp::Max, ab),
            Math::Atan2(ab) => bin(BinaryOp::Atan2, ab),
            Math::Neg(a) => un(UnaryOp::Neg, a),
            Math::Sqrt(a) => un(UnaryOp::Sqrt, a),
            Math::Ln(a) => un(UnaryOp::Ln, a),
            Math::Exp(a) => un(UnaryOp::Exp, a),
            Math::Tanh(a) => un(UnaryOp::Tanh, a),
            Math::Abs(a) => un(UnaryOp::Abs, a),
            Math::Sin(a) => un(UnaryOp::Sin, a),
            Math::Cos(a) => un(UnaryOp::Cos, a),
            Math::Powi([a, k]) => {
                let k = match &nodes[usize::from(*k)] {
                    Math::Num(l)
                        if l.value().fract() == 0.0
                            && (f64::from(i32::MIN)..=f64::from(i32::MAX)).contains(&l.value()) =>
                    {
                        l.value() as i32
                    }
                    other => return Err(SimplifyError::NonIntegerExponent(other.to_string())),
                };
                Expr::new(Node::Powi(get(a), k))
            }
            Math::Lt(ch) => sel(Cmp::Lt, ch),
            Math::Le(ch) => sel(Cmp::Le, ch),
            Math::Gt(ch) => sel(Cmp::Gt, ch),
            Math::Ge(ch) => sel(Cmp::Ge, ch),
        };
        built.push(e);
    }
    Ok(built.pop().expect("a non-empty extracted term"))
}

fn stop_reason(r: &Option<StopReason>) -> String {
    match r {
        None => "none".into(),
        Some(StopReason::Saturated) => "Saturated".into(),
        Some(StopReason::IterationLimit(n)) => format!("IterationLimit({n})"),
        Some(StopReason::NodeLimit(n)) => format!("NodeLimit({n})"),
        Some(StopReason::TimeLimit(s)) => format!("TimeLimit({s}s)"),
        Some(StopReason::Other(s)) => format!("Other({s})"),
    }
}

/// Facts the caller guarantees at every state the kernels are evaluated at, which
/// the e-graph may use as proofs (e.g. that mole fractions are positive inside the
/// open simplex where the ideal-solution energy `x ln x` is finite, so
/// `x · (1/x) → 1`).
#[derive(Clone, Debug, Default)]
pub struct Assumptions {
    /// Expressions known to be > 0 (hence ≠ 0).
    pub positive: Vec<Expr>,
}

/// [`simplify_assuming`] with no assumptions: every proof comes from the
/// expressions themselves.
pub fn simplify(roots: &[Expr], limits: &Limits) -> Result<Simplified, SimplifyError> {
    simplify_assuming(roots, limits, &Assumptions::default())
}

/// Simplify all `roots` in one e-graph and extract each root's cheapest term,
/// using `assumptions` as facts.
///
/// Never costlier than the input: a root whose extracted term has a higher tree
/// cost than the input keeps the input; then, root by root, the input form is
/// restored wherever that lowers the DAG cost of all roots (shared subterms once,
/// as CSE will emit them); and if the result's DAG cost still exceeds the input's,
/// the input is returned whole.
pub fn simplify_assuming(
    roots: &[Expr],
    limits: &Limits,
    assumptions: &Assumptions,
) -> Result<Simplified, SimplifyError> {
    let mut eg = Graph::default();
    let mut loader = Loader {
        leaves: Vec::new(),
        leaf_index: HashMap::new(),
        memo: HashMap::new(),
        polynomials: PolynomialMemo::new(),
        offered: Vec::new(),
        offering: false,
    };
    let ids: Vec<Id> = roots.iter().map(|e| loader.add(&mut eg, e)).collect();
    for e in &assumptions.positive {
        let id = loader.add(&mut eg, e);
        let mut facts = eg[id].data;
        facts.positive = true;
        facts.nonzero = true;
        eg.set_analysis_data(id, facts);
    }
    eg.rebuild();

    // Phase 1: every rule but associativity and commutativity, so folding,
    // cancellation and factoring of the terms as derived run without competing
    // for the node budget. Phase 2: everything but the first-phase-only rules,
    // on the phase-1 e-graph.
    let all: Vec<Rewrite<Math, Folding>> = rules()
        .into_iter()
        .filter(|r| !FIRST_PHASE_ONLY_RULES.contains(&r.name.as_str()))
        .collect();
    let local: Vec<Rewrite<Math, Folding>> = rules()
        .into_iter()
        .filter(|r| !AC_RULES.contains(&r.name.as_str()))
        .collect();
    let run = |eg: Graph, rules: &[Rewrite<Math, Folding>]| {
        Runner::default()
            .with_egraph(eg)
            .with_node_limit(limits.node_limit)
            .with_iter_limit(limits.iter_limit)
            .with_time_limit(limits.time_limit)
            .with_scheduler(BackoffScheduler::default())
            .run(rules)
    };
    let first = run(eg, &local);
    let first_stop = stop_reason(&first.stop_reason);
    let first_iterations = first.iterations.len();
    let runner = run(first.egraph, &all);

    let eg = &runner.egraph;
    let extractor = Extractor::new(eg, KernelCost { eg });
    let mut exprs = Vec::with_capacity(roots.len());
    let mut from_input = Vec::with_capacity(roots.len());
    for (root, &id) in roots.iter().zip(&ids) {
        let (_, best) = extractor.find_best(id);
        let candidate = to_expr(&best, &loader.leaves)?;
        if tree_cost(&candidate) <= tree_cost(root) {
            exprs.push(candidate);
            from_input.push(false);
        } else {
            exprs.push(root.clone());
            from_input.push(true);
        }
    }
    // Extraction weighs each root as a tree; the emitted code shares subterms.
    // Greedily, in root order, return a root to its input form wherever that
    // lowers the bundle's DAG cost (the input may reuse values other roots need).
    let cost_before = dag_cost(roots);
    let mut cost_after = dag_cost(&exprs);
    for i in 0..roots.len() {
        if from_input[i] {
            continue;
        }
        let saved = std::mem::replace(&mut exprs[i], roots[i].clone());
        let c = dag_cost(&exprs);
        if c < cost_after {
            cost_after = c;
            from_input[i] = true;
        } else {
            exprs[i] = saved;
        }
    }
    if cost_after > cost_before {
        exprs = roots.to_vec();
        from_input.iter_mut().for_each(|k| *k = true);
        cost_after = cost_before;
    }
    let kept_input = from_input.iter().filter(|k| **k).count();
    Ok(Simplified {
        exprs,
        report: SimplifyReport {
            iterations: first_iterations + runner.iterations.len(),
            egraph_nodes: eg.total_number_of_nodes(),
            classes: eg.number_of_classes(),
            stop_reason: format!(
                "local: {first_stop}; all: {}",
                stop_reason(&runner.stop_reason)
            ),
            cost_before,
            cost_after,
            kept_input,
        },
    })
}

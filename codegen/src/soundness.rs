//! Thermodynamic soundness of a model over its declared domain D (the interval of
//! each field declared with `in …`, dependents included): on D every `ln` argument
//! and real-power base is > 0, every `sqrt` argument ≥ 0 and every divisor ≠ 0;
//! the Allen–Cahn and scalar mobilities and the rate factors are ≥ 0; the Onsager
//! matrix L is symmetric and positive semi-definite; the gradient energy is convex
//! in ∇ψ (its Hessian in the gradient components is positive semi-definite, so
//! every gradient coefficient is ≥ 0); and every species evolves by a law whose
//! rate is a divergence.
//!
//! Each claim is proven where the structure allows — interval arithmetic over D
//! (boxes subdivided up to a budget), L = Σ_k x_k M_k (e_k − x)(e_k − x)ᵀ positive
//! semi-definite when every x_k M_k ≥ 0, a constant Hessian's eigenvalues — and
//! otherwise decided at seeded states of D (parameters at their declared
//! defaults): a state that violates it is an error naming the state. A claim
//! neither proven nor refuted is accepted and recorded as sampled in the model's
//! `SOUNDNESS` list (stable proc-macros have no warning API, and a deprecation
//! trick would warn on every model whose mobility is not polynomial-provable).
//! Conservation is structural: a species can only be given `diffusion`,
//! `cahn_hilliard` or `onsager`, whose rate `−∇·(s J)` the runtime assembles as a
//! divergence (lowering rejects `allen_cahn` on a species).

use crate::bundle::Site;
use crate::constraint::eliminate_dependents;
use crate::diff::derivative;
use crate::expr::{BinaryOp, Cmp, Expr, Name, Node, UnaryOp, Var};
use crate::interp::{eval, Env};
use crate::model::{Evolution, FieldKind, Mobility, ModelSpec};
use crate::onsager::substitutional_matrix;
use crate::print;
use crate::simplify::{simplify, Limits};

/// A real interval; each end may be excluded and may be infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Whether `lo` is excluded.
    pub lo_open: bool,
    /// Whether `hi` is excluded.
    pub hi_open: bool,
}

/// The declared domain of one field.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDomain {
    /// The field (independent or dependent).
    pub field: Name,
    /// Its values.
    pub interval: Interval,
}

/// The declared domain of a model: the fields declared with `in …`; the others
/// range over ℝ.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Domain {
    /// Every declared interval.
    pub fields: Vec<FieldDomain>,
}

impl Domain {
    /// The declared interval of a field.
    pub fn of(&self, field: &str) -> Option<Interval> {
        self.fields
            .iter()
            .find(|d| &*d.field == field)
            .map(|d| d.interval)
    }
}

impl Interval {
    /// The single value `v`.
    pub fn point(v: f64) -> Self {
        Interval {
            lo: v,
            hi: v,
            lo_open: false,
            hi_open: false,
        }
    }
    /// ℝ.
    pub fn real() -> Self {
        Interval {
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
            lo_open: true,
            hi_open: true,
        }
    }
    /// Whether `v` is a value of the interval.
    pub fn attains(&self, v: f64) -> bool {
        (self.lo < v || (self.lo == v && !self.lo_open))
            && (v < self.hi || (v == self.hi && !self.hi_open))
    }
    /// Every value is > 0.
    pub fn positive(&self) -> bool {
        self.lo > 0.0 || (self.lo == 0.0 && self.lo_open)
    }
    /// Every value is ≥ 0.
    pub fn non_negative(&self) -> bool {
        self.lo >= 0.0
    }
    /// Every value is ≠ 0.
    pub fn non_zero(&self) -> bool {
        self.positive() || self.hi < 0.0 || (self.hi == 0.0 && self.hi_open)
    }
    fn checked(self) -> Self {
        if self.lo.is_nan() || self.hi.is_nan() {
            Interval::real()
        } else {
            self
        }
    }
    fn neg(self) -> Self {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
            lo_open: self.hi_open,
            hi_open: self.lo_open,
        }
    }
    fn add(self, b: Self) -> Self {
        Interval {
            lo: self.lo + b.lo,
            hi: self.hi + b.hi,
            lo_open: self.lo_open || b.lo_open,
            hi_open: self.hi_open || b.hi_open,
        }
        .checked()
    }
    fn mul(self, b: Self) -> Self {
        if self == Interval::point(0.0) || b == Interval::point(0.0) {
            return Interval::point(0.0);
        }
        // The extremes of a bilinear form over a box are at its corners; a corner
        // value is excluded when a factor's end is (a zero product is kept closed).
        let mut corners = Vec::with_capacity(4);
        for (x, xo) in [(self.lo, self.lo_open), (self.hi, self.hi_open)] {
            for (y, yo) in [(b.lo, b.lo_open), (b.hi, b.hi_open)] {
                let p = x * y;
                if p.is_nan() {
                    return Interval::real();
                }
                // A zero product is attained unless neither factor attains 0.
                let excluded = if p == 0.0 {
                    !self.attains(0.0) && !b.attains(0.0)
                } else {
                    xo || yo
                };
                corners.push((p, excluded));
            }
        }
        hull(&corners)
    }
    fn recip(self) -> Self {
        if self.non_zero() {
            Interval {
                lo: 1.0 / self.hi,
                hi: 1.0 / self.lo,
                lo_open: self.hi_open || self.hi.is_infinite(),
                hi_open: self.lo_open || self.lo == 0.0,
            }
            .checked()
        } else {
            Interval::real()
        }
    }
    fn increasing(self, f: fn(f64) -> f64, floor: f64) -> Self {
        let lo = if self.lo > floor {
            f(self.lo)
        } else {
            f(floor)
        };
        Interval {
            lo,
            hi: f(self.hi.max(floor)),
            lo_open: self.lo_open || self.lo < floor,
            hi_open: self.hi_open,
        }
        .checked()
    }
    fn powi(self, n: i32) -> Self {
        if n == 0 {
            return Interval::point(1.0);
        }
        if n < 0 {
            return self.powi(-n).recip();
        }
        let p = |v: f64| v.powi(n);
        if n % 2 == 1 || self.lo >= 0.0 {
            Interval {
                lo: p(self.lo),
                hi: p(self.hi),
                ..self
            }
        } else if self.hi <= 0.0 {
            Interval {
                lo: p(self.hi),
                hi: p(self.lo),
                lo_open: self.hi_open,
                hi_open: self.lo_open,
            }
        } else {
            hull(&[
                (0.0, false),
                (p(self.lo), self.lo_open),
                (p(self.hi), self.hi_open),
            ])
        }
    }
    fn abs(self) -> Self {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            self.neg()
        } else {
            hull(&[
                (0.0, false),
                (-self.lo, self.lo_open),
                (self.hi, self.hi_open),
            ])
        }
    }
    fn union(self, b: Self) -> Self {
        hull(&[
            (self.lo, self.lo_open),
            (self.hi, self.hi_open),
            (b.lo, b.lo_open),
            (b.hi, b.hi_open),
        ])
    }
    fn intersect(self, b: Self) -> Self {
        let (lo, lo_open) = if self.lo > b.lo {
            (self.lo, self.lo_open)
        } else if b.lo > self.lo {
            (b.lo, b.lo_open)
        } else {
            (self.lo, self.lo_open || b.lo_open)
        };
        let (hi, hi_open) = if self.hi < b.hi {
            (self.hi, self.hi_open)
        } else if b.hi < self.hi {
            (b.hi, b.hi_open)
        } else {
            (self.hi, self.hi_open || b.hi_open)
        };
        Interval {
            lo,
            hi,
            lo_open,
            hi_open,
        }
    }
}

/// The smallest interval holding every `(value, excluded)` candidate; an end is
/// excluded only if every candidate at it is.
fn hull(values: &[(f64, bool)]) -> Interval {
    let lo = values.iter().map(|v| v.0).fold(f64::INFINITY, f64::min);
    let hi = values.iter().map(|v| v.0).fold(f64::NEG_INFINITY, f64::max);
    Interval {
        lo,
        hi,
        lo_open: values.iter().filter(|v| v.0 == lo).all(|v| v.1),
        hi_open: values.iter().filter(|v| v.0 == hi).all(|v| v.1),
    }
    .checked()
}

/// A box of D: the interval of every field that has one (others are ℝ).
type Boxed = Vec<(Name, Interval)>;

/// An enclosure of the values of `e` over the box, parameters at their defaults.
fn enclose(e: &Expr, spec: &ModelSpec, cell: &Boxed) -> Interval {
    let field = |n: &Name| -> Interval {
        let declared = cell
            .iter()
            .find(|(f, _)| f == n)
            .map(|(_, i)| *i)
            .unwrap_or_else(Interval::real);
        match spec.field(n).map(|f| &f.kind) {
            Some(FieldKind::Dependent(c)) => {
                let mut through = Interval::point(c.constant);
                for (k, f) in &c.terms {
                    let fi = cell
                        .iter()
                        .find(|(g, _)| g == f)
                        .map(|(_, i)| *i)
                        .unwrap_or_else(Interval::real);
                    through = through.add(Interval::point(*k).mul(fi));
                }
                declared.intersect(through)
            }
            Some(FieldKind::Phase) | Some(FieldKind::Species) | None => declared,
        }
    };
    match e.node() {
        Node::Num(v) => Interval::point(*v),
        Node::Param(p) => spec
            .param_default(p)
            .map(Interval::point)
            .unwrap_or_else(Interval::real),
        Node::Field(n) => field(n),
        Node::Grad(..) | Node::Coord(_) => Interval::real(),
        Node::Unary(op, a) => {
            let a = enclose(a, spec, cell);
            match op {
                UnaryOp::Neg => a.neg(),
                UnaryOp::Sqrt => a.increasing(f64::sqrt, 0.0),
                UnaryOp::Ln => a.increasing(f64::ln, 0.0),
                UnaryOp::Exp => a.increasing(f64::exp, f64::NEG_INFINITY),
                UnaryOp::Tanh => a.increasing(f64::tanh, f64::NEG_INFINITY),
                UnaryOp::Abs => a.abs(),
                UnaryOp::Sin | UnaryOp::Cos => hull(&[(-1.0, false), (1.0, false)]),
            }
        }
        Node::Binary(op, a, b) => {
            let (a, b) = (enclose(a, spec, cell), enclose(b, spec, cell));
            match op {
                BinaryOp::Add => a.add(b),
                BinaryOp::Sub => a.add(b.neg()),
                BinaryOp::Mul => a.mul(b),
                BinaryOp::Div => a.mul(b.recip()),
                // aᵇ = exp(b ln a) for a > 0.
                BinaryOp::Pow if a.positive() => b
                    .mul(a.increasing(f64::ln, 0.0))
                    .increasing(f64::exp, f64::NEG_INFINITY),
                BinaryOp::Pow => Interval::real(),
                BinaryOp::Min => Interval {
                    lo: a.lo.min(b.lo),
                    hi: a.hi.min(b.hi),
                    lo_open: false,
                    hi_open: false,
                },
                BinaryOp::Max => Interval {
                    lo: a.lo.max(b.lo),
                    hi: a.hi.max(b.hi),
                    lo_open: false,
                    hi_open: false,
                },
                BinaryOp::Atan2 => hull(&[
                    (-std::f64::consts::PI, false),
                    (std::f64::consts::PI, false),
                ]),
            }
        }
        Node::Powi(a, n) => enclose(a, spec, cell).powi(*n),
        Node::Select {
            then, otherwise, ..
        } => enclose(then, spec, cell).union(enclose(otherwise, spec, cell)),
    }
}

/// Boxes enclosed before giving up a proof.
const BOX_BUDGET: usize = 512;

/// Whether `holds` is true of the enclosure of `e` on every box of a subdivision
/// of D (halving the widest declared interval of a field `e` reads).
fn proven(e: &Expr, spec: &ModelSpec, domain: &Domain, holds: fn(&Interval) -> bool) -> bool {
    let mut reads: Vec<Name> = Vec::new();
    crate::diff::visit_nodes(e, &mut |x| {
        if let Node::Field(n) = x.node() {
            let mut add = |n: &Name| {
                if domain.of(n).is_some() && !reads.contains(n) {
                    reads.push(n.clone());
                }
            };
            add(n);
            if let Some(FieldKind::Dependent(c)) = spec.field(n).map(|f| &f.kind) {
                for (_, f) in &c.terms {
                    add(f);
                }
            }
        }
    });
    let root: Boxed = domain
        .fields
        .iter()
        .map(|d| (d.field.clone(), d.interval))
        .collect();
    let mut queue = vec![root];
    let mut enclosed = 0;
    while let Some(cell) = queue.pop() {
        enclosed += 1;
        if enclosed > BOX_BUDGET {
            return false;
        }
        if holds(&enclose(e, spec, &cell)) {
            continue;
        }
        // Split the widest interval among the fields `e` reads (dependents are
        // not split: their enclosure follows from the independent ones).
        let widest = cell
            .iter()
            .enumerate()
            .filter(|(_, (n, _))| {
                reads.contains(n)
                    && !matches!(
                        spec.field(n).map(|f| &f.kind),
                        Some(FieldKind::Dependent(_))
                    )
            })
            .max_by(|a, b| (a.1 .1.hi - a.1 .1.lo).total_cmp(&(b.1 .1.hi - b.1 .1.lo)))
            .map(|(i, _)| i);
        let Some(i) = widest else { return false };
        let iv = cell[i].1;
        let mid = 0.5 * (iv.lo + iv.hi);
        if !mid.is_finite() {
            return false;
        }
        let mut left = cell.clone();
        left[i].1 = Interval {
            hi: mid,
            hi_open: false,
            ..iv
        };
        let mut right = cell;
        right[i].1 = Interval {
            lo: mid,
            lo_open: false,
            ..iv
        };
        queue.push(left);
        queue.push(right);
    }
    true
}

/// What an operation needs of its argument.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Need {
    /// > 0
    Positive,
    /// ≥ 0
    NonNegative,
    /// ≠ 0
    NonZero,
}

/// A need's symbol, its proof over an interval and its test at a sampled value.
type NeedTests = (&'static str, fn(&Interval) -> bool, fn(f64) -> bool);

/// One condition of the domain: under `guards` (branches of `if`s taken, with
/// their polarity), `arg` must satisfy `need` for the operation `node` (written
/// `operation`) to be defined.
#[derive(Clone, Debug)]
pub(crate) struct Condition {
    pub guards: Vec<(Cmp, Expr, Expr, bool)>,
    pub operation: String,
    pub need: Need,
    pub arg: Expr,
    pub node: Expr,
}

/// Conditions of every partial operation in `e`, inner ones first.
pub(crate) fn conditions(e: &Expr, guards: &[(Cmp, Expr, Expr, bool)], out: &mut Vec<Condition>) {
    let condition = |operation: String, need: Need, arg: &Expr| Condition {
        guards: guards.to_vec(),
        operation,
        need,
        arg: arg.clone(),
        node: e.clone(),
    };
    match e.node() {
        Node::Num(_) | Node::Param(_) | Node::Field(_) | Node::Grad(..) | Node::Coord(_) => {}
        Node::Unary(op, a) => {
            conditions(a, guards, out);
            match op {
                UnaryOp::Ln => out.push(condition(print::text(e), Need::Positive, a)),
                UnaryOp::Sqrt => out.push(condition(print::text(e), Need::NonNegative, a)),
                UnaryOp::Neg
                | UnaryOp::Exp
                | UnaryOp::Tanh
                | UnaryOp::Abs
                | UnaryOp::Sin
                | UnaryOp::Cos => {}
            }
        }
        Node::Binary(op, a, b) => {
            conditions(a, guards, out);
            conditions(b, guards, out);
            match op {
                BinaryOp::Div => out.push(condition(
                    format!("division by {}", print::text(b)),
                    Need::NonZero,
                    b,
                )),
                BinaryOp::Pow => out.push(condition(
                    format!("the real power of {}", print::text(a)),
                    Need::Positive,
                    a,
                )),
                BinaryOp::Add
                | BinaryOp::Sub
                | BinaryOp::Mul
                | BinaryOp::Min
                | BinaryOp::Max
                | BinaryOp::Atan2 => {}
            }
        }
        Node::Powi(a, n) => {
            conditions(a, guards, out);
            if *n < 0 {
                out.push(condition(
                    format!("{}^{n}", print::text(a)),
                    Need::NonZero,
                    a,
                ));
            }
        }
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => {
            conditions(lhs, guards, out);
            conditions(rhs, guards, out);
            for (branch, holds) in [(then, true), (otherwise, false)] {
                let mut g = guards.to_vec();
                g.push((*cmp, lhs.clone(), rhs.clone(), holds));
                conditions(branch, &g, out);
            }
        }
    }
}

/// The user's expressions whose partial operations the domain check covers, each
/// with the part of the model it is.
pub(crate) fn checked_expressions(spec: &ModelSpec) -> Vec<(Expr, Site)> {
    let mut es = vec![
        (spec.bulk.clone(), Site::Bulk),
        (spec.gradient.clone(), Site::Gradient),
    ];
    for law in &spec.evolution {
        match law {
            Evolution::AllenCahn { mobility, field } => {
                es.push((mobility.clone(), Site::AllenCahnMobility(field.clone())))
            }
            Evolution::Conserved {
                mobility,
                scale,
                fields,
            } => {
                let first = fields
                    .first()
                    .cloned()
                    .unwrap_or_else(|| crate::expr::name(""));
                es.push((scale.clone(), Site::ConservedScale(first.clone())));
                let site = Site::ConservedMobility(first);
                match mobility {
                    Mobility::Scalar(m) => es.push((m.clone(), site)),
                    Mobility::Matrix(rows) => {
                        es.extend(rows.iter().flatten().map(|e| (e.clone(), site.clone())))
                    }
                    Mobility::Substitutional {
                        fractions,
                        mobilities,
                    } => es.extend(
                        fractions
                            .iter()
                            .chain(mobilities)
                            .map(|e| (e.clone(), site.clone())),
                    ),
                }
            }
        }
    }
    if let Some(flow) = &spec.flow {
        es.push((flow.density.clone(), Site::Density));
        es.push((flow.viscosity.clone(), Site::Viscosity));
    }
    es
}

/// How a claim was settled.
#[derive(Clone, Debug, PartialEq)]
pub enum How {
    /// Proven for every state of the domain (the reason).
    Proven(String),
    /// True by the construction of the law (the reason).
    ByConstruction(String),
    /// Not proven; no counterexample among this many seeded states.
    Sampled(usize),
}

impl std::fmt::Display for How {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            How::Proven(r) => write!(f, "proven: {r}"),
            How::ByConstruction(r) => write!(f, "by construction: {r}"),
            How::Sampled(n) => write!(
                f,
                "not proven symbolically; no counterexample at {n} seeded states of the domain"
            ),
        }
    }
}

/// A settled claim.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim {
    /// What is claimed, in the model's terms.
    pub claim: String,
    /// How it was settled.
    pub how: How,
}

/// A claim refuted (or a condition unprovable) on the domain.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// The user's expression it is about, if it has one.
    pub anchor: Option<Expr>,
    /// The part of the model it is about.
    pub site: Site,
    /// What is wrong, with the offending state.
    pub message: String,
}

/// The outcome of the soundness checks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Soundness {
    /// Every violation, in the order of the model's parts.
    pub violations: Vec<Violation>,
    /// Every claim that holds, with how.
    pub claims: Vec<Claim>,
}

/// Seeded states sampled per claim.
pub const SAMPLES: usize = 256;

/// splitmix64: the seeded stream of the sampled states.
struct Stream(u64);

impl Stream {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in the open interval (0, 1).
    fn unit(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

/// Half-width of the sampled range of a field without a declared interval, and
/// of every gradient component.
const UNBOUNDED_HALF_WIDTH: f64 = 2.0;

/// One seeded state of D: parameters at their defaults, every field (dependents
/// from their constraints) and gradient component, coordinates in (0, 1). A closed
/// end of an interval is drawn with probability 1/8.
struct State {
    env: Env,
    text: String,
}

fn sample_states(spec: &ModelSpec, domain: &Domain, n: usize, seed: u64) -> Vec<State> {
    let mut rng = Stream(seed);
    let mut out = Vec::with_capacity(n);
    let mut attempts = 0;
    while out.len() < n && attempts < 64 * n {
        attempts += 1;
        let mut env = Env::with_param_defaults(spec);
        let mut values: Vec<(Name, f64)> = Vec::new();
        for f in spec.independent() {
            let v = match domain.of(&f.name) {
                Some(iv) => {
                    let r = rng.unit();
                    if r < 1.0 / 16.0 && !iv.lo_open {
                        iv.lo
                    } else if r > 15.0 / 16.0 && !iv.hi_open {
                        iv.hi
                    } else {
                        iv.lo + (iv.hi - iv.lo) * rng.unit()
                    }
                }
                None => UNBOUNDED_HALF_WIDTH * (2.0 * rng.unit() - 1.0),
            };
            values.push((f.name.clone(), v));
        }
        let mut inside = true;
        for f in &spec.fields {
            if let FieldKind::Dependent(c) = &f.kind {
                let v = c.terms.iter().fold(c.constant, |acc, (k, g)| {
                    acc + k * values
                        .iter()
                        .find(|(n, _)| n == g)
                        .map(|(_, v)| *v)
                        .unwrap_or(0.0)
                });
                if let Some(iv) = domain.of(&f.name) {
                    let above = v > iv.lo || (v == iv.lo && !iv.lo_open);
                    let below = v < iv.hi || (v == iv.hi && !iv.hi_open);
                    inside &= above && below;
                }
                values.push((f.name.clone(), v));
            }
        }
        if !inside {
            continue;
        }
        let text = values
            .iter()
            .map(|(n, v)| format!("{n} = {v:.6}"))
            .collect::<Vec<_>>()
            .join(", ");
        for (n, v) in &values {
            env.set_field(n, *v);
        }
        for f in &spec.fields {
            for a in 0..spec.dim {
                env.set_grad(&f.name, a, UNBOUNDED_HALF_WIDTH * (2.0 * rng.unit() - 1.0));
            }
        }
        for a in 0..spec.dim {
            env.set_coord(a, rng.unit());
        }
        out.push(State { env, text });
    }
    out
}

/// The eigenvalues of the symmetric part `(A + Aᵀ)/2` of the n×n row-major
/// matrix `a`, ascending (nalgebra's `SymmetricEigen`: Householder
/// tridiagonalisation and implicit QR); all NaN when an entry is not finite or
/// the iteration does not converge.
pub fn symmetric_eigenvalues(a: &[f64], n: usize) -> Vec<f64> {
    if a[..n * n].iter().any(|v| !v.is_finite()) {
        return vec![f64::NAN; n];
    }
    let sym = nalgebra::DMatrix::from_fn(n, n, |i, j| 0.5 * (a[i * n + j] + a[j * n + i]));
    match nalgebra::SymmetricEigen::try_new(sym, f64::EPSILON, 10_000) {
        Some(eigen) => {
            let mut values: Vec<f64> = eigen.eigenvalues.iter().copied().collect();
            values.sort_by(f64::total_cmp);
            values
        }
        None => vec![f64::NAN; n],
    }
}

/// Relative size below which a negative eigenvalue is rounding of a zero one.
const EIGEN_RTOL: f64 = 1e-10;

/// Whether the eigenvalues show a matrix that is not positive semi-definite.
fn indefinite(eigen: &[f64]) -> Option<f64> {
    let scale = eigen.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let min = eigen.iter().copied().fold(f64::INFINITY, f64::min);
    (min < -EIGEN_RTOL * scale).then_some(min)
}

const AT_DEFAULTS: &str = "parameters at their declared defaults";

/// Check every claim of the module documentation on `spec` over `domain`.
pub fn check(spec: &ModelSpec, domain: &Domain) -> Soundness {
    let mut out = Soundness::default();
    let states = sample_states(spec, domain, SAMPLES, 0x5eed_0017);
    let value = |e: &Expr, s: &State| eval(e, &s.env).unwrap_or(f64::NAN);
    let no_domain_hint = |e: &Expr| -> String {
        let mut free: Vec<String> = Vec::new();
        crate::diff::visit_nodes(e, &mut |x| {
            if let Node::Field(n) = x.node() {
                if domain.of(n).is_none() && !free.contains(&n.to_string()) {
                    free.push(n.to_string());
                }
            }
        });
        if free.is_empty() {
            String::new()
        } else {
            format!(
                "; {} range(s) over ℝ: declare a domain, e.g. `species {} in (0, 1);`",
                free.iter()
                    .map(|f| format!("`{f}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
                free[0]
            )
        }
    };

    // Partial operations are defined on D.
    let mut seen: Vec<(String, Expr)> = Vec::new();
    for (e, site) in checked_expressions(spec) {
        let mut all = Vec::new();
        conditions(&e, &[], &mut all);
        for c in all {
            if seen.iter().any(|(op, a)| *op == c.operation && *a == c.arg) {
                continue;
            }
            seen.push((c.operation.clone(), c.arg.clone()));
            let (need_text, holds, ok): NeedTests = match c.need {
                Need::Positive => (">", Interval::positive, |v| v > 0.0),
                Need::NonNegative => ("≥", Interval::non_negative, |v| v >= 0.0),
                Need::NonZero => ("≠", Interval::non_zero, |v| v != 0.0),
            };
            let arg = print::text(&c.arg);
            let claim = format!("{} is defined: {arg} {need_text} 0", c.operation);
            if proven(&c.arg, spec, domain, holds) {
                out.claims.push(Claim {
                    claim,
                    how: How::Proven("interval enclosure over the declared domain".into()),
                });
                continue;
            }
            let guarded = |s: &State| {
                c.guards
                    .iter()
                    .all(|(cmp, l, r, h)| cmp.holds(value(l, s), value(r, s)) == *h)
            };
            let bad = states.iter().find(|s| guarded(s) && !ok(value(&c.arg, s)));
            match bad {
                Some(s) => out.violations.push(Violation {
                    anchor: Some(c.node.clone()),
                    site: site.clone(),
                    message: format!(
                        "{} needs {arg} {need_text} 0 on the declared domain, but {arg} = {} at \
                         {} ({AT_DEFAULTS}){}",
                        c.operation,
                        value(&c.arg, s),
                        s.text,
                        no_domain_hint(&c.arg)
                    ),
                }),
                None => out.claims.push(Claim {
                    claim,
                    how: How::Sampled(states.len()),
                }),
            }
        }
    }

    // Non-negative scalar coefficients: Allen–Cahn and scalar mobilities, rate factors.
    let non_negative = |what: String, e: &Expr, site: Site, out: &mut Soundness| {
        let claim = format!("{what} ≥ 0");
        if proven(e, spec, domain, Interval::non_negative) {
            out.claims.push(Claim {
                claim,
                how: How::Proven("interval enclosure over the declared domain".into()),
            });
            return;
        }
        match states.iter().find(|s| value(e, s) < 0.0) {
            Some(s) => out.violations.push(Violation {
                anchor: Some(e.clone()),
                site,
                message: format!(
                    "{what} must be ≥ 0 on the declared domain (a negative mobility makes the \
                     free energy rise), but it is {} at {} ({AT_DEFAULTS}){}",
                    value(e, s),
                    s.text,
                    no_domain_hint(e)
                ),
            }),
            None => out.claims.push(Claim {
                claim,
                how: How::Sampled(states.len()),
            }),
        }
    };
    for law in &spec.evolution {
        match law {
            Evolution::AllenCahn { field, mobility } => non_negative(
                format!("the Allen–Cahn mobility of `{field}`"),
                mobility,
                Site::AllenCahnMobility(field.clone()),
                &mut out,
            ),
            Evolution::Conserved {
                fields,
                mobility,
                scale,
            } => {
                let Some(first) = fields.first() else {
                    continue;
                };
                let group = fields
                    .iter()
                    .map(|f| format!("`{f}`"))
                    .collect::<Vec<_>>()
                    .join(", ");
                out.claims.push(Claim {
                    claim: format!("{group} conserved: ∂ψ/∂t = −∇·(s J)"),
                    how: How::ByConstruction(
                        "a conserved law's rate is the divergence of its face flux".into(),
                    ),
                });
                non_negative(
                    format!("the rate factor of {group}"),
                    scale,
                    Site::ConservedScale(first.clone()),
                    &mut out,
                );
                let site = Site::ConservedMobility(first.clone());
                match mobility {
                    Mobility::Scalar(m) => {
                        non_negative(format!("the mobility of {group}"), m, site, &mut out)
                    }
                    Mobility::Matrix(rows) => {
                        matrix_claims(spec, domain, fields, rows, &states, &mut out)
                    }
                    Mobility::Substitutional {
                        fractions,
                        mobilities,
                    } => substitutional_claims(
                        spec, domain, &group, site, fractions, mobilities, &states, &mut out,
                    ),
                }
            }
        }
    }

    gradient_claims(spec, &states, &mut out);
    out
}

/// Symmetry and positive semi-definiteness of a user-written Onsager matrix.
fn matrix_claims(
    spec: &ModelSpec,
    domain: &Domain,
    fields: &[Name],
    rows: &[Vec<Expr>],
    states: &[State],
    out: &mut Soundness,
) {
    let n = rows.len();
    let first = fields[0].clone();
    let value = |e: &Expr, s: &State| eval(e, &s.env).unwrap_or(f64::NAN);
    let mut symmetric = true;
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (&rows[i][j], &rows[j][i]);
            let claim = format!(
                "L[{}, {}] = L[{}, {}]",
                fields[i], fields[j], fields[j], fields[i]
            );
            if a == b {
                out.claims.push(Claim {
                    claim,
                    how: How::Proven("the same expression".into()),
                });
                continue;
            }
            let difference = match (eliminate_dependents(a, spec), eliminate_dependents(b, spec)) {
                (Ok(a), Ok(b)) => simplify(&[a - b], &Limits::default())
                    .ok()
                    .and_then(|s| s.exprs[0].as_num()),
                _ => None,
            };
            if difference == Some(0.0) {
                out.claims.push(Claim {
                    claim,
                    how: How::Proven("L_ij − L_ji simplifies to 0".into()),
                });
                continue;
            }
            let bad = states.iter().find(|s| {
                let (x, y) = (value(a, s), value(b, s));
                (x - y).abs() > 1e-12 * (x.abs() + y.abs()) || x.is_nan() != y.is_nan()
            });
            match bad {
                Some(s) => {
                    symmetric = false;
                    out.violations.push(Violation {
                        anchor: Some(a.clone()),
                        site: Site::ConservedMobility(first.clone()),
                        message: format!(
                            "the Onsager matrix must be symmetric (Onsager reciprocity), but \
                             L[{fi}, {fj}] = {} ≠ L[{fj}, {fi}] = {} at {} ({AT_DEFAULTS}); \
                             L[{fi}, {fj}] − L[{fj}, {fi}] does not simplify to 0",
                            value(a, s),
                            value(b, s),
                            s.text,
                            fi = fields[i],
                            fj = fields[j],
                        ),
                    })
                }
                None => out.claims.push(Claim {
                    claim,
                    how: How::Sampled(states.len()),
                }),
            }
        }
    }
    if !symmetric {
        return;
    }
    let claim = format!("the Onsager matrix of `{first}` is positive semi-definite");
    let diagonal = (0..n).all(|i| (0..n).all(|j| i == j || rows[i][j].as_num() == Some(0.0)));
    if diagonal && (0..n).all(|i| proven(&rows[i][i], spec, domain, Interval::non_negative)) {
        out.claims.push(Claim {
            claim,
            how: How::Proven("diagonal with entries ≥ 0 by interval enclosure".into()),
        });
        return;
    }
    for s in states {
        let m: Vec<f64> = rows.iter().flatten().map(|e| value(e, s)).collect();
        if let Some(min) = indefinite(&symmetric_eigenvalues(&m, n)) {
            out.violations.push(Violation {
                anchor: None,
                site: Site::ConservedMobility(first.clone()),
                message: format!(
                    "the Onsager matrix must be positive semi-definite on the declared domain \
                     (dF/dt ≤ 0), but it has the eigenvalue {min} at {} ({AT_DEFAULTS})",
                    s.text
                ),
            });
            return;
        }
    }
    out.claims.push(Claim {
        claim,
        how: How::Sampled(states.len()),
    });
}

/// The substitutional matrix is symmetric by construction and positive
/// semi-definite when every x_k M_k ≥ 0.
#[allow(clippy::too_many_arguments)]
fn substitutional_claims(
    spec: &ModelSpec,
    domain: &Domain,
    group: &str,
    site: Site,
    fractions: &[Expr],
    mobilities: &[Expr],
    states: &[State],
    out: &mut Soundness,
) {
    let value = |e: &Expr, s: &State| eval(e, &s.env).unwrap_or(f64::NAN);
    out.claims.push(Claim {
        claim: format!("the Onsager matrix of {group} is symmetric"),
        how: How::ByConstruction("L_ij = Σ_k (δ_ik − x_i)(δ_jk − x_j) x_k M_k".into()),
    });
    let claim = format!("the Onsager matrix of {group} is positive semi-definite");
    let weights: Vec<Expr> = fractions
        .iter()
        .zip(mobilities)
        .map(|(x, m)| x * m)
        .collect();
    if weights
        .iter()
        .all(|w| proven(w, spec, domain, Interval::non_negative))
    {
        out.claims.push(Claim {
            claim,
            how: How::Proven(
                "L = Σ_k x_k M_k (e_k − x)(e_k − x)ᵀ with every x_k M_k ≥ 0 by interval enclosure"
                    .into(),
            ),
        });
        return;
    }
    let Ok(l) = substitutional_matrix(fractions, mobilities) else {
        return;
    };
    let n = l.len();
    for s in states {
        let m: Vec<f64> = l.iter().flatten().map(|e| value(e, s)).collect();
        if let Some(min) = indefinite(&symmetric_eigenvalues(&m, n)) {
            // Point at the species whose weight x_k M_k is most negative.
            let k = (0..weights.len())
                .min_by(|&a, &b| value(&weights[a], s).total_cmp(&value(&weights[b], s)));
            let worst = k.map(|k| {
                format!(
                    "; x_k M_k = {} for {} (M_k = {})",
                    value(&weights[k], s),
                    print::text(&fractions[k]),
                    value(&mobilities[k], s)
                )
            });
            out.violations.push(Violation {
                anchor: k.map(|k| mobilities[k].clone()),
                site,
                message: format!(
                    "the substitutional Onsager matrix of {group} must be positive \
                     semi-definite on the declared domain (dF/dt ≤ 0), but it has the \
                     eigenvalue {min} at {} ({AT_DEFAULTS}){}",
                    s.text,
                    worst.unwrap_or_default()
                ),
            });
            return;
        }
    }
    out.claims.push(Claim {
        claim,
        how: How::Sampled(states.len()),
    });
}

/// Convexity of the gradient energy in the gradient components (dependents
/// eliminated): its Hessian is positive semi-definite.
fn gradient_claims(spec: &ModelSpec, states: &[State], out: &mut Soundness) {
    let Ok(g) = eliminate_dependents(&spec.gradient, spec) else {
        return;
    };
    let vars: Vec<Var> = spec
        .independent()
        .flat_map(|f| (0..spec.dim).map(move |a| Var::Grad(f.name.clone(), a)))
        .collect();
    let n = vars.len();
    let mut hessian: Vec<Expr> = Vec::with_capacity(n * n);
    for u in &vars {
        let Ok(du) = derivative(&g, u) else { return };
        for v in &vars {
            let Ok(duv) = derivative(&du, v) else { return };
            hessian.push(duv);
        }
    }
    let claim = "the gradient energy is convex in ∇ψ (gradient coefficients ≥ 0)".to_string();
    let report = |min: f64, at: &str, out: &mut Soundness| {
        out.violations.push(Violation {
            anchor: None,
            site: Site::Gradient,
            message: format!(
                "the gradient energy must be convex in ∇ψ (every gradient coefficient ≥ 0), but \
                 its Hessian in the gradient components has the eigenvalue {min} {at} \
                 ({AT_DEFAULTS})"
            ),
        })
    };
    let constant: Option<Vec<f64>> = hessian
        .iter()
        .map(|e| {
            let mut reads_state = false;
            crate::diff::visit_nodes(e, &mut |x| {
                reads_state |= matches!(x.node(), Node::Field(_) | Node::Grad(..) | Node::Coord(_));
            });
            if reads_state {
                None
            } else {
                eval(e, &Env::with_param_defaults(spec)).ok()
            }
        })
        .collect();
    if let Some(h) = constant {
        match indefinite(&symmetric_eigenvalues(&h, n)) {
            Some(min) => report(min, "for every state", out),
            None => out.claims.push(Claim {
                claim,
                how: How::Proven("constant Hessian with eigenvalues ≥ 0".into()),
            }),
        }
        return;
    }
    for s in states {
        let h: Vec<f64> = hessian
            .iter()
            .map(|e| eval(e, &s.env).unwrap_or(f64::NAN))
            .collect();
        if let Some(min) = indefinite(&symmetric_eigenvalues(&h, n)) {
            let grads = spec
                .independent()
                .map(|f| {
                    let c: Vec<String> = (0..spec.dim)
                        .map(|a| format!("{:.4}", s.env.grad(&f.name, a).unwrap_or(f64::NAN)))
                        .collect();
                    format!("∇{} = ({})", f.name, c.join(", "))
                })
                .collect::<Vec<_>>()
                .join(", ");
            report(min, &format!("at {}, {grads}", s.text), out);
            return;
        }
    }
    out.claims.push(Claim {
        claim,
        how: How::Sampled(states.len()),
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open(lo: f64, hi: f64) -> Interval {
        Interval {
            lo,
            hi,
            lo_open: true,
            hi_open: true,
        }
    }

    #[test]
    fn enclosures_keep_open_ends_where_the_value_is_not_attained() {
        let x = open(0.0, 1.0);
        assert!(Interval::point(1.0).add(x.neg()).positive());
        assert!(x.mul(Interval::point(2.0)).positive());
        assert!(!x.add(Interval::point(-0.5)).positive());
        assert!(x.mul(open(-1.0, 1.0)).lo == -1.0);
        assert!(Interval::real().powi(2).non_negative());
        assert!(Interval::real()
            .powi(2)
            .add(Interval::point(1e-6))
            .non_zero());
        assert!(!Interval::real().powi(2).non_zero());
        assert_eq!(open(0.5, 2.0).recip().lo, 0.5);
    }

    #[test]
    fn eigenvalues_of_a_symmetric_matrix() {
        let mut e = symmetric_eigenvalues(&[2.0, 1.0, 1.0, 2.0], 2);
        e.sort_by(f64::total_cmp);
        assert!((e[0] - 1.0).abs() < 1e-14 && (e[1] - 3.0).abs() < 1e-14);
        let mut e = symmetric_eigenvalues(&[1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 5.0], 3);
        e.sort_by(f64::total_cmp);
        for (a, b) in e.iter().zip([-1.0, 3.0, 5.0]) {
            assert!((a - b).abs() < 1e-13, "{a} vs {b}");
        }
    }
}

//! Readable forms of an expression: plain text with the fewest parentheses that
//! keep the tree (operators are left-associative, `^` binds tightest, unary minus
//! binds tighter than `*` and `/`), and LaTeX with physics notation (`phi_L` →
//! `\phi_{L}`, ∂_a ψ → `\partial_{x} \psi`, piecewise as `cases`). Both are
//! deterministic: the same tree always gives the same string.

use crate::expr::{Axis, BinaryOp, Cmp, Expr, Node, UnaryOp};

/// Binding strength: a child is parenthesised when it binds more loosely than its
/// position needs.
const SUM: u8 = 1;
const PRODUCT: u8 = 2;
const PREFIX: u8 = 3;
const APPLY: u8 = 4;
const ATOM: u8 = 5;

/// The coordinate's letter: x, y, z (r and z in axisymmetric geometry are axes 0 and 1).
fn axis_letter(a: Axis) -> String {
    match a {
        0 => "x".to_string(),
        1 => "y".to_string(),
        2 => "z".to_string(),
        _ => format!("x{a}"),
    }
}

fn cmp_text(c: Cmp) -> &'static str {
    match c {
        Cmp::Lt => "<",
        Cmp::Le => "<=",
        Cmp::Gt => ">",
        Cmp::Ge => ">=",
    }
}

fn cmp_latex(c: Cmp) -> &'static str {
    match c {
        Cmp::Lt => "<",
        Cmp::Le => "\\le",
        Cmp::Gt => ">",
        Cmp::Ge => "\\ge",
    }
}

/// A literal: integers without a fraction, very small or large magnitudes in
/// exponent notation, otherwise the shortest decimal that round-trips.
fn number_text(v: f64) -> String {
    let a = v.abs();
    if v.fract() == 0.0 && a < 1e15 {
        format!("{v}")
    } else if a != 0.0 && !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn number_latex(v: f64) -> String {
    let t = number_text(v);
    match t.split_once('e') {
        Some(("1", exp)) => format!("10^{{{exp}}}"),
        Some(("-1", exp)) => format!("-10^{{{exp}}}"),
        Some((mantissa, exp)) => format!("{mantissa} \\times 10^{{{exp}}}"),
        None => t,
    }
}

fn number_prec(v: f64) -> u8 {
    if v.is_sign_negative() {
        PREFIX
    } else {
        ATOM
    }
}

/// Plain text of `e`.
pub fn text(e: &Expr) -> String {
    text_prec(e).0
}

fn paren_text(e: &Expr, min: u8) -> String {
    let (s, p) = text_prec(e);
    if p < min {
        format!("({s})")
    } else {
        s
    }
}

fn text_prec(e: &Expr) -> (String, u8) {
    match e.node() {
        Node::Num(v) => (number_text(*v), number_prec(*v)),
        Node::Param(n) | Node::Field(n) => (n.to_string(), ATOM),
        Node::Grad(n, a) => (format!("∂_{}({n})", axis_letter(*a)), ATOM),
        Node::Coord(a) => (axis_letter(*a), ATOM),
        Node::Unary(op, a) => {
            let f = match op {
                UnaryOp::Neg => return (format!("-{}", paren_text(a, PREFIX)), PREFIX),
                UnaryOp::Abs => return (format!("|{}|", text(a)), ATOM),
                UnaryOp::Sqrt => "sqrt",
                UnaryOp::Ln => "ln",
                UnaryOp::Exp => "exp",
                UnaryOp::Tanh => "tanh",
                UnaryOp::Sin => "sin",
                UnaryOp::Cos => "cos",
            };
            (format!("{f}({})", text(a)), ATOM)
        }
        Node::Binary(op, a, b) => {
            let infix = |sym: &str, p: u8| {
                (
                    format!("{} {sym} {}", paren_text(a, p), paren_text(b, p + 1)),
                    p,
                )
            };
            let call = |f: &str| (format!("{f}({}, {})", text(a), text(b)), ATOM);
            match op {
                BinaryOp::Add => infix("+", SUM),
                BinaryOp::Sub => infix("-", SUM),
                BinaryOp::Mul => infix("*", PRODUCT),
                BinaryOp::Div => infix("/", PRODUCT),
                BinaryOp::Pow => (
                    format!("{}^{}", paren_text(a, ATOM), paren_text(b, ATOM)),
                    APPLY,
                ),
                BinaryOp::Min => call("min"),
                BinaryOp::Max => call("max"),
                BinaryOp::Atan2 => call("atan2"),
            }
        }
        Node::Powi(a, n) => {
            let exp = if *n < 0 {
                format!("({n})")
            } else {
                n.to_string()
            };
            (format!("{}^{exp}", paren_text(a, ATOM)), APPLY)
        }
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => (
            format!(
                "({} {} {} ? {} : {})",
                text(lhs),
                cmp_text(*cmp),
                text(rhs),
                text(then),
                text(otherwise)
            ),
            ATOM,
        ),
    }
}

/// The LaTeX command of a Greek letter written as a word, if it is one.
fn greek(word: &str) -> Option<&'static str> {
    const LETTERS: [(&str, &str); 25] = [
        ("alpha", "\\alpha"),
        ("beta", "\\beta"),
        ("gamma", "\\gamma"),
        ("delta", "\\delta"),
        ("epsilon", "\\epsilon"),
        ("eps", "\\epsilon"),
        ("zeta", "\\zeta"),
        ("eta", "\\eta"),
        ("theta", "\\theta"),
        ("iota", "\\iota"),
        ("kappa", "\\kappa"),
        ("lambda", "\\lambda"),
        ("mu", "\\mu"),
        ("nu", "\\nu"),
        ("xi", "\\xi"),
        ("pi", "\\pi"),
        ("rho", "\\rho"),
        ("sigma", "\\sigma"),
        ("tau", "\\tau"),
        ("upsilon", "\\upsilon"),
        ("phi", "\\phi"),
        ("chi", "\\chi"),
        ("psi", "\\psi"),
        ("omega", "\\omega"),
        ("Omega", "\\Omega"),
    ];
    LETTERS.iter().find(|(w, _)| *w == word).map(|(_, l)| *l)
}

fn name_part_latex(part: &str) -> String {
    if let Some(g) = greek(part) {
        g.to_string()
    } else if part.chars().count() <= 1 || part.chars().all(|c| c.is_ascii_uppercase()) {
        part.to_string()
    } else {
        format!("\\mathrm{{{part}}}")
    }
}

/// A name in LaTeX: `head_rest` is `head_{rest}` with `rest` written the same way,
/// Greek words become letters (`mu_phi_L` → `\mu_{\phi_{L}}`).
pub fn name_latex(name: &str) -> String {
    match name.split_once('_') {
        Some((head, rest)) if !head.is_empty() && !rest.is_empty() => {
            format!("{}_{{{}}}", name_part_latex(head), name_latex(rest))
        }
        Some(_) | None => {
            if let Some(g) = greek(name) {
                g.to_string()
            } else if name.chars().count() <= 1 {
                name.to_string()
            } else {
                // Upper-case subscripts such as LS, LSV read as letters.
                if name.chars().all(|c| c.is_ascii_alphanumeric())
                    && name.chars().any(|c| c.is_ascii_uppercase())
                    && name.chars().all(|c| !c.is_ascii_lowercase())
                {
                    name.to_string()
                } else {
                    format!("\\mathrm{{{}}}", name.replace('_', "\\_"))
                }
            }
        }
    }
}

/// LaTeX of `e`.
pub fn latex(e: &Expr) -> String {
    latex_prec(e).0
}

fn paren_latex(e: &Expr, min: u8) -> String {
    let (s, p) = latex_prec(e);
    if p < min {
        format!("\\left({s}\\right)")
    } else {
        s
    }
}

fn latex_prec(e: &Expr) -> (String, u8) {
    match e.node() {
        Node::Num(v) => (number_latex(*v), number_prec(*v)),
        Node::Param(n) | Node::Field(n) => (name_latex(n), ATOM),
        Node::Grad(n, a) => (
            format!("\\partial_{{{}}} {}", axis_letter(*a), name_latex(n)),
            APPLY,
        ),
        Node::Coord(a) => (axis_letter(*a), ATOM),
        Node::Unary(op, a) => {
            let f = match op {
                UnaryOp::Neg => return (format!("-{}", paren_latex(a, PREFIX)), PREFIX),
                UnaryOp::Abs => return (format!("\\left|{}\\right|", latex(a)), ATOM),
                UnaryOp::Sqrt => return (format!("\\sqrt{{{}}}", latex(a)), ATOM),
                UnaryOp::Ln => "\\ln",
                UnaryOp::Exp => "\\exp",
                UnaryOp::Tanh => "\\tanh",
                UnaryOp::Sin => "\\sin",
                UnaryOp::Cos => "\\cos",
            };
            (format!("{f}\\left({}\\right)", latex(a)), APPLY)
        }
        Node::Binary(op, a, b) => match op {
            BinaryOp::Add => (
                format!("{} + {}", paren_latex(a, SUM), paren_latex(b, SUM + 1)),
                SUM,
            ),
            BinaryOp::Sub => (
                format!("{} - {}", paren_latex(a, SUM), paren_latex(b, SUM + 1)),
                SUM,
            ),
            BinaryOp::Mul => {
                let right = paren_latex(b, PRODUCT + 1);
                // Juxtaposition, except where it would fuse two numbers or hide a sign.
                let sep = if right.starts_with(|c: char| c.is_ascii_digit() || c == '-') {
                    " \\cdot "
                } else {
                    " "
                };
                (format!("{}{sep}{right}", paren_latex(a, PRODUCT)), PRODUCT)
            }
            BinaryOp::Div => (format!("\\frac{{{}}}{{{}}}", latex(a), latex(b)), ATOM),
            BinaryOp::Pow => (
                format!("{}^{{{}}}", paren_latex(a, ATOM), latex(b)),
                APPLY,
            ),
            BinaryOp::Min => (
                format!("\\min\\left({}, {}\\right)", latex(a), latex(b)),
                APPLY,
            ),
            BinaryOp::Max => (
                format!("\\max\\left({}, {}\\right)", latex(a), latex(b)),
                APPLY,
            ),
            BinaryOp::Atan2 => (
                format!("\\operatorname{{atan2}}\\left({}, {}\\right)", latex(a), latex(b)),
                APPLY,
            ),
        },
        Node::Powi(a, n) => (format!("{}^{{{n}}}", paren_latex(a, ATOM)), APPLY),
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => (
            format!(
                "\\begin{{cases}} {} & \\text{{if }} {} {} {} \\\\ {} & \\text{{otherwise}} \\end{{cases}}",
                latex(then),
                latex(lhs),
                cmp_latex(*cmp),
                latex(rhs),
                latex(otherwise)
            ),
            ATOM,
        ),
    }
}

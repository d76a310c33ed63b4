//! Emission: a straight-line program as Rust tokens, one `let` per statement over
//! `f64` locals, with absolute paths to the primitive's methods so the code means
//! the same wherever it is pasted, and each output handed to a caller's sink.
//!
//! Every operation maps to the `f64` method whose semantics the interpreter uses
//! (`powi`, `powf`, `min`, `max`, `atan2`, …), so the emitted kernel and the
//! interpreter agree bit for bit on the same expressions.

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

use crate::cse::{Leaf, Operand, Program, Stmt};
use crate::expr::{BinaryOp, Cmp, UnaryOp};

fn stmt_ident(i: usize) -> Ident {
    Ident::new(&format!("t{i}"), Span::call_site())
}

fn leaf_ident(i: usize) -> Ident {
    Ident::new(&format!("l{i}"), Span::call_site())
}

/// An `f64` literal that reads back as exactly `v` (sign and non-finite included).
///
/// Finite values are written in Rust's shortest round-trip form, in scientific
/// notation for very small or large magnitudes (`1e-300f64`, not 300 zeros).
pub fn f64_literal(v: f64) -> TokenStream {
    if v.is_nan() {
        quote!(::core::primitive::f64::NAN)
    } else if v == f64::INFINITY {
        quote!(::core::primitive::f64::INFINITY)
    } else if v == f64::NEG_INFINITY {
        quote!(::core::primitive::f64::NEG_INFINITY)
    } else {
        // `{:?}` is the shortest string that parses back to the same f64, with an
        // exponent outside 1e-5..1e16; negation of a literal is exact, so `-0f64`
        // is −0.0.
        let lit: Literal = format!("{:?}f64", v.abs())
            .parse()
            .expect("a float literal");
        if v.is_sign_negative() {
            quote!(-#lit)
        } else {
            quote!(#lit)
        }
    }
}

fn unary_tokens(op: UnaryOp, a: TokenStream) -> TokenStream {
    match op {
        UnaryOp::Neg => quote!(-#a),
        UnaryOp::Sqrt => quote!(::core::primitive::f64::sqrt(#a)),
        UnaryOp::Ln => quote!(::core::primitive::f64::ln(#a)),
        UnaryOp::Exp => quote!(::core::primitive::f64::exp(#a)),
        UnaryOp::Tanh => quote!(::core::primitive::f64::tanh(#a)),
        UnaryOp::Abs => quote!(::core::primitive::f64::abs(#a)),
        UnaryOp::Sin => quote!(::core::primitive::f64::sin(#a)),
        UnaryOp::Cos => quote!(::core::primitive::f64::cos(#a)),
    }
}

fn binary_tokens(op: BinaryOp, a: TokenStream, b: TokenStream) -> TokenStream {
    match op {
        BinaryOp::Add => quote!(#a + #b),
        BinaryOp::Sub => quote!(#a - #b),
        BinaryOp::Mul => quote!(#a * #b),
        BinaryOp::Div => quote!(#a / #b),
        BinaryOp::Pow => quote!(::core::primitive::f64::powf(#a, #b)),
        BinaryOp::Min => quote!(::core::primitive::f64::min(#a, #b)),
        BinaryOp::Max => quote!(::core::primitive::f64::max(#a, #b)),
        BinaryOp::Atan2 => quote!(::core::primitive::f64::atan2(#a, #b)),
    }
}

fn cmp_tokens(cmp: Cmp, a: TokenStream, b: TokenStream) -> TokenStream {
    match cmp {
        Cmp::Lt => quote!(#a < #b),
        Cmp::Le => quote!(#a <= #b),
        Cmp::Gt => quote!(#a > #b),
        Cmp::Ge => quote!(#a >= #b),
    }
}

/// The program as a block of statements: each leaf read once into `let lK: f64`
/// (in order of first use), each statement as `let tI: f64 = …;`, then
/// `output(i, value)` for every output in order.
///
/// `leaf` says how a leaf reads (e.g. `p.value[2]`, `self.params.V_m`); `output`
/// says how output `i` is written (e.g. `out[i] = value;`). The result allocates
/// nothing and uses `f64` only.
pub fn emit_program(
    p: &Program,
    leaf: &dyn Fn(&Leaf) -> TokenStream,
    output: &dyn Fn(usize, TokenStream) -> TokenStream,
) -> TokenStream {
    let leaves = p.leaves();
    let mut body = TokenStream::new();
    for (k, l) in leaves.iter().enumerate() {
        let id = leaf_ident(k);
        let read = leaf(l);
        body.extend(quote!(let #id: f64 = #read;));
    }
    let operand = |o: &Operand| -> TokenStream {
        match o {
            Operand::Stmt(i) => {
                let id = stmt_ident(*i);
                quote!(#id)
            }
            Operand::Leaf(l) => {
                let k = leaves
                    .iter()
                    .position(|m| m == l)
                    .expect("every leaf of the program was bound");
                let id = leaf_ident(k);
                quote!(#id)
            }
            Operand::Num(v) => f64_literal(*v),
        }
    };
    for (i, s) in p.stmts.iter().enumerate() {
        let value = match s {
            Stmt::Unary(op, a) => unary_tokens(*op, operand(a)),
            Stmt::Binary(op, a, b) => binary_tokens(*op, operand(a), operand(b)),
            Stmt::Powi(a, n) => {
                let a = operand(a);
                let m = Literal::i32_suffixed(n.saturating_abs());
                if *n < 0 {
                    quote!(::core::primitive::f64::powi(#a, -#m))
                } else {
                    quote!(::core::primitive::f64::powi(#a, #m))
                }
            }
            Stmt::Select {
                cmp,
                lhs,
                rhs,
                then,
                otherwise,
            } => {
                let c = cmp_tokens(*cmp, operand(lhs), operand(rhs));
                let t = operand(then);
                let e = operand(otherwise);
                quote!(if #c { #t } else { #e })
            }
        };
        let id = stmt_ident(i);
        body.extend(quote!(let #id: f64 = #value;));
    }
    for (i, o) in p.outputs.iter().enumerate() {
        body.extend(output(i, operand(o)));
    }
    body
}

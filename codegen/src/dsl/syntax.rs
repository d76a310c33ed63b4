//! The abstract syntax of a `model!` body: a sequence of `;`-terminated items
//! (the generated type, parameters, fields, helpers, energies, evolution laws and
//! flow properties), each carrying its doc comment; expressions stay `syn::Expr`
//! until lowering gives them meaning.

use proc_macro2::Span;
use syn::parse::{Parse, ParseStream};
use syn::punctuated::Punctuated;
use syn::{Attribute, Expr, Ident, Token, Visibility};

/// The whole body of a `model!` invocation, items in source order.
#[derive(Clone)]
pub struct ModelAst {
    /// Every item, in order.
    pub items: Vec<Item>,
}

/// One item with its doc comment.
#[derive(Clone)]
pub struct Item {
    /// The `///` lines, joined with newlines, leading space stripped.
    pub doc: String,
    /// What the item declares.
    pub kind: ItemKind,
}

/// Which part of the energy an `energy` item defines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnergyPart {
    /// `energy bulk = …;`
    Bulk,
    /// `energy gradient = …;`
    Gradient,
}

/// Which flow property a `density`/`viscosity` item defines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlowPart {
    /// `density = …;`
    Density,
    /// `viscosity = …;`
    Viscosity,
}

/// The kind of a declared field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldItemKind {
    /// `phase NAME;`
    Phase,
    /// `species NAME;`
    Species,
}

/// The items of the language.
#[derive(Clone)]
pub enum ItemKind {
    /// `VIS struct NAME;`
    Struct {
        /// Visibility of the generated type.
        vis: Visibility,
        /// Its name.
        ident: Ident,
    },
    /// `param NAME = DEFAULT;`
    Param {
        /// The parameter.
        ident: Ident,
        /// Its default (a constant expression of earlier parameters).
        default: Expr,
    },
    /// `phase NAME;` or `species NAME;`, optionally `… NAME in (lo, hi);`
    Field {
        /// Phase or species.
        kind: FieldItemKind,
        /// The field.
        ident: Ident,
        /// The declared domain of its values, if any.
        interval: Option<Expr>,
    },
    /// `dependent NAME = CONSTRAINT;`, optionally `… = CONSTRAINT in [lo, hi];`
    Dependent {
        /// The dependent field.
        ident: Ident,
        /// Its linear constraint (boxed: an `Expr` is the size of the largest
        /// variant, and with span locations this one would double the enum).
        constraint: Box<Expr>,
        /// The declared domain of its values, if any.
        interval: Option<Expr>,
    },
    /// `fn NAME(a, b) = BODY;`
    Fn {
        /// The helper.
        ident: Ident,
        /// Its scalar parameters.
        args: Vec<Ident>,
        /// Its body.
        body: Expr,
    },
    /// `let NAME = VALUE;`
    Let {
        /// The binding.
        ident: Ident,
        /// Its value.
        value: Expr,
    },
    /// `energy bulk = …;` / `energy gradient = …;`
    Energy {
        /// Which part.
        part: EnergyPart,
        /// The `bulk`/`gradient` token.
        part_ident: Ident,
        /// The density.
        value: Expr,
    },
    /// `evolve NAME = LAW;` or `evolve (A, B) = LAW;`
    Evolve {
        /// The `evolve` keyword.
        keyword: Ident,
        /// The fields the law evolves.
        fields: Vec<Ident>,
        /// The law, e.g. `allen_cahn(M)`.
        law: Expr,
    },
    /// `density = …;` / `viscosity = …;`
    Flow {
        /// Which property.
        part: FlowPart,
        /// The keyword token.
        part_ident: Ident,
        /// Its value.
        value: Expr,
    },
}

impl ItemKind {
    /// The token an error about the item as a whole is reported on.
    pub fn span(&self) -> Span {
        match self {
            ItemKind::Struct { ident, .. }
            | ItemKind::Param { ident, .. }
            | ItemKind::Field { ident, .. }
            | ItemKind::Dependent { ident, .. }
            | ItemKind::Fn { ident, .. }
            | ItemKind::Let { ident, .. } => ident.span(),
            ItemKind::Energy { part_ident, .. } | ItemKind::Flow { part_ident, .. } => {
                part_ident.span()
            }
            ItemKind::Evolve { keyword, .. } => keyword.span(),
        }
    }
}

/// The doc text of `#[doc = "…"]` attributes (what `///` desugars to).
fn doc_text(attrs: &[Attribute]) -> syn::Result<String> {
    let mut lines = Vec::new();
    for attr in attrs {
        if !attr.path().is_ident("doc") {
            return Err(syn::Error::new_spanned(
                attr,
                "only doc comments (`///`) may precede a model item",
            ));
        }
        let nv = attr.meta.require_name_value()?;
        match &nv.value {
            Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Str(s),
                ..
            }) => {
                let v = s.value();
                lines.push(v.strip_prefix(' ').unwrap_or(&v).to_string());
            }
            other => {
                return Err(syn::Error::new_spanned(
                    other,
                    "expected a doc string literal",
                ))
            }
        }
    }
    Ok(lines.join("\n"))
}

/// Parse an optional `in (lo, hi)` (open) or `in [lo, hi]` (closed) before `;`.
fn interval_semi(input: ParseStream) -> syn::Result<Option<Expr>> {
    let interval = if input.peek(Token![in]) {
        input.parse::<Token![in]>()?;
        Some(input.parse::<Expr>()?)
    } else {
        None
    };
    input.parse::<Token![;]>()?;
    Ok(interval)
}

/// Parse `= EXPR ;`.
fn eq_expr_semi(input: ParseStream) -> syn::Result<Expr> {
    input.parse::<Token![=]>()?;
    let e: Expr = input.parse()?;
    input.parse::<Token![;]>()?;
    Ok(e)
}

const KEYWORDS: &str = "`struct`, `param`, `phase`, `species`, `dependent`, `fn`, `let`, \
                        `energy`, `evolve`, `density` or `viscosity`";

impl Parse for Item {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        let doc = doc_text(&attrs)?;
        let kind = if input.peek(Token![pub]) || input.peek(Token![struct]) {
            let vis: Visibility = input.parse()?;
            input.parse::<Token![struct]>()?;
            let ident: Ident = input.parse()?;
            input.parse::<Token![;]>()?;
            ItemKind::Struct { vis, ident }
        } else if input.peek(Token![fn]) {
            input.parse::<Token![fn]>()?;
            let ident: Ident = input.parse()?;
            let content;
            syn::parenthesized!(content in input);
            let args: Punctuated<Ident, Token![,]> = Punctuated::parse_terminated(&content)?;
            let body = eq_expr_semi(input)?;
            ItemKind::Fn {
                ident,
                args: args.into_iter().collect(),
                body,
            }
        } else if input.peek(Token![let]) {
            input.parse::<Token![let]>()?;
            let ident: Ident = input.parse()?;
            let value = eq_expr_semi(input)?;
            ItemKind::Let { ident, value }
        } else {
            let keyword: Ident = input.parse().map_err(|e| {
                syn::Error::new(e.span(), format!("expected a model item: {KEYWORDS}"))
            })?;
            match keyword.to_string().as_str() {
                "param" => {
                    let ident: Ident = input.parse()?;
                    let default = eq_expr_semi(input)?;
                    ItemKind::Param { ident, default }
                }
                "phase" | "species" => {
                    let kind = if keyword == "phase" {
                        FieldItemKind::Phase
                    } else {
                        FieldItemKind::Species
                    };
                    let ident: Ident = input.parse()?;
                    let interval = interval_semi(input)?;
                    ItemKind::Field {
                        kind,
                        ident,
                        interval,
                    }
                }
                "dependent" => {
                    let ident: Ident = input.parse()?;
                    input.parse::<Token![=]>()?;
                    let constraint: Expr = input.parse()?;
                    let interval = interval_semi(input)?;
                    ItemKind::Dependent {
                        ident,
                        constraint: Box::new(constraint),
                        interval,
                    }
                }
                "energy" => {
                    let part_ident: Ident = input.parse()?;
                    let part = match part_ident.to_string().as_str() {
                        "bulk" => EnergyPart::Bulk,
                        "gradient" => EnergyPart::Gradient,
                        _ => {
                            return Err(syn::Error::new(
                                part_ident.span(),
                                "expected `bulk` or `gradient` after `energy`",
                            ))
                        }
                    };
                    let value = eq_expr_semi(input)?;
                    ItemKind::Energy {
                        part,
                        part_ident,
                        value,
                    }
                }
                "evolve" => {
                    let fields = if input.peek(syn::token::Paren) {
                        let content;
                        syn::parenthesized!(content in input);
                        let list: Punctuated<Ident, Token![,]> =
                            Punctuated::parse_terminated(&content)?;
                        list.into_iter().collect()
                    } else {
                        vec![input.parse::<Ident>()?]
                    };
                    let law = eq_expr_semi(input)?;
                    ItemKind::Evolve {
                        keyword,
                        fields,
                        law,
                    }
                }
                "density" | "viscosity" => {
                    let part = if keyword == "density" {
                        FlowPart::Density
                    } else {
                        FlowPart::Viscosity
                    };
                    let value = eq_expr_semi(input)?;
                    ItemKind::Flow {
                        part,
                        part_ident: keyword,
                        value,
                    }
                }
                _ => {
                    return Err(syn::Error::new(
                        keyword.span(),
                        format!("unknown model item `{keyword}`: expected {KEYWORDS}"),
                    ))
                }
            }
        };
        Ok(Item { doc, kind })
    }
}

impl Parse for ModelAst {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        // An item cut short by the end of the input (`evolve c = law` without its
        // `;`) is reported on the model's last token, where the missing token
        // belongs, not on the whole macro call (syn's span at the end of a stream).
        let start = input.cursor();
        let last_token = || {
            let (mut last, mut cursor) = (None, start);
            while let Some((tree, next)) = cursor.token_tree() {
                last = Some(match &tree {
                    proc_macro2::TokenTree::Group(g) => g.span_close(),
                    other => other.span(),
                });
                cursor = next;
            }
            last
        };
        let mut items = Vec::new();
        while !input.is_empty() {
            match input.parse() {
                Ok(item) => items.push(item),
                Err(e) => {
                    let at_end = input.is_empty();
                    return Err(match last_token() {
                        Some(span) if at_end => syn::Error::new(
                            span,
                            format!("{e} after this token: the model ends in an unfinished item"),
                        ),
                        _ => e,
                    });
                }
            }
        }
        Ok(ModelAst { items })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(src: &str) -> ModelAst {
        syn::parse_str(src).expect("parses")
    }

    #[test]
    fn items_and_docs_are_parsed_in_order() {
        let ast = parse(
            "/// A model.\n/// Second line.\npub struct M; \
             /// Gas constant.\nparam R = 8.31; phase p; species c; dependent d = 1 - c; \
             fn P(a, b) = a * b; let g = P(p, c); energy bulk = g; energy gradient = 0; \
             evolve p = allen_cahn(1); evolve (c) = diffusion(2); density = 1; viscosity = 2;",
        );
        let kinds: Vec<&str> = ast
            .items
            .iter()
            .map(|i| match &i.kind {
                ItemKind::Struct { .. } => "struct",
                ItemKind::Param { .. } => "param",
                ItemKind::Field {
                    kind: FieldItemKind::Phase,
                    ..
                } => "phase",
                ItemKind::Field {
                    kind: FieldItemKind::Species,
                    ..
                } => "species",
                ItemKind::Dependent { .. } => "dependent",
                ItemKind::Fn { .. } => "fn",
                ItemKind::Let { .. } => "let",
                ItemKind::Energy {
                    part: EnergyPart::Bulk,
                    ..
                } => "bulk",
                ItemKind::Energy {
                    part: EnergyPart::Gradient,
                    ..
                } => "gradient",
                ItemKind::Evolve { .. } => "evolve",
                ItemKind::Flow {
                    part: FlowPart::Density,
                    ..
                } => "density",
                ItemKind::Flow {
                    part: FlowPart::Viscosity,
                    ..
                } => "viscosity",
            })
            .collect();
        assert_eq!(
            kinds,
            [
                "struct",
                "param",
                "phase",
                "species",
                "dependent",
                "fn",
                "let",
                "bulk",
                "gradient",
                "evolve",
                "evolve",
                "density",
                "viscosity"
            ]
        );
        assert_eq!(ast.items[0].doc, "A model.\nSecond line.");
        assert_eq!(ast.items[1].doc, "Gas constant.");
        match &ast.items[5].kind {
            ItemKind::Fn { args, .. } => assert_eq!(args.len(), 2),
            _ => unreachable!(),
        }
    }

    #[test]
    fn unknown_item_keyword_is_an_error() {
        let err = syn::parse_str::<ModelAst>("pub struct M; parameter R = 1;")
            .err()
            .expect("rejected");
        assert!(err.to_string().contains("unknown model item `parameter`"));
    }
}

//! The `model!` macro: a thin shell over `onsager-codegen`, which parses, checks,
//! derives and emits (see `onsager_codegen::dsl`).
#![warn(missing_docs)]

use proc_macro::TokenStream;

/// Declare a phase-field model: its parameters, fields, free energy, evolution laws
/// and optional flow coupling; expands to a model type with `Name::SOURCE` (the body
/// as written), implementing the runtime's `ModelDescription` and `Model<D>` for
/// D = 2 (and 1 and 3 where the model's expressions exist there).
///
/// The full syntax, with a compiled example, is documented on the facade's
/// re-export `onsager::model!`.
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    let source = source_text(&input);
    onsager_codegen::dsl::expand_with_source(input.into(), source.as_deref())
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}

/// The macro input as the user wrote it: every top-level token's source text placed
/// at its line and column, the common indentation removed. A doc comment is one
/// source span carried by both tokens of its `#[doc = …]` desugaring, so a token
/// starting before the end of the text so far is skipped. `None` when a token has no
/// source text (input built by another macro from synthesised tokens); the expansion
/// then falls back to the tokens' own rendering.
fn source_text(input: &TokenStream) -> Option<String> {
    let mut text = String::new();
    // (line, column) where the text written so far ends.
    let mut end: Option<(usize, usize)> = None;
    for tt in input.clone() {
        let span = tt.span();
        let piece = span.source_text()?;
        let start = (span.start().line(), span.start().column());
        match end {
            None => text.push_str(&" ".repeat(start.1.saturating_sub(1))),
            Some(e) if start < e => continue,
            Some((line, _)) if start.0 > line => {
                text.push_str(&"\n".repeat(start.0 - line));
                text.push_str(&" ".repeat(start.1.saturating_sub(1)));
            }
            Some((_, column)) => text.push_str(&" ".repeat(start.1 - column)),
        }
        text.push_str(&piece);
        end = Some((span.end().line(), span.end().column()));
    }
    let indent = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.len() - l.trim_start().len())
        .min()
        .unwrap_or(0);
    let lines: Vec<&str> = text
        .lines()
        .map(|l| {
            if l.trim().is_empty() {
                ""
            } else {
                &l[indent..]
            }
        })
        .collect();
    Some(lines.join("\n"))
}

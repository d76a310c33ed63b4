//! The `model!` macro: a thin shell over `onsager-codegen`, which parses, checks,
//! derives and emits (see `onsager_codegen::dsl`).
#![warn(missing_docs)]

use proc_macro::TokenStream;

/// Declare a phase-field model: its parameters, fields, free energy, evolution laws
/// and optional flow coupling; expands to a model type implementing the runtime's
/// `Model<D>` for D = 2 (and 1 and 3 where the model's expressions exist there).
///
/// The full syntax, with a compiled example, is documented on the facade's
/// re-export `onsager::model!`.
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    onsager_codegen::dsl::expand(input.into())
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}

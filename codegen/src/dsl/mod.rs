//! The `model!` language: parsing a model body ([`syntax`]), giving it meaning as a
//! [`ModelSpec`](crate::model::ModelSpec) with every error spanned ([`lower`]), and
//! the domain of its partial operations ([`domain`]) and the tokens of the generated
//! model type ([`expand`](mod@expand)).

pub mod domain;
pub mod expand;
pub mod lower;
pub mod syntax;

#[cfg(test)]
mod tests;

pub use expand::{expand, expand_with_source};

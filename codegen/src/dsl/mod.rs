//! The `model!` language: parsing a model body ([`syntax`]), giving it meaning as a
//! [`ModelSpec`](crate::model::ModelSpec) with every error spanned ([`lower`]), and
//! the tokens of the generated model type ([`expand`](mod@expand)).

pub mod expand;
pub mod lower;
pub mod syntax;

#[cfg(test)]
mod tests;

pub use expand::expand;

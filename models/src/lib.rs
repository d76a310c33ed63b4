//! Built-in models.
#![warn(missing_docs)]

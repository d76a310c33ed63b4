//! Nothing to link: this crate holds the compile-fail cases of `onsager::model!`
//! (`tests/ui/`, one malformed model per file with the diagnostics it must give,
//! checked by `tests/ui.rs`), apart from the workspace's heavier crates so that
//! trybuild builds only the macro for them.
#![warn(missing_docs)]

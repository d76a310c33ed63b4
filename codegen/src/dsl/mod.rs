//! (under construction: owned by the DSL work)

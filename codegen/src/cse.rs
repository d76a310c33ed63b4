//! (pass under construction: owned by the simplification work)

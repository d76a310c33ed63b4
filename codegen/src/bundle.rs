//! (pass under construction: owned by the symbolic-passes work)

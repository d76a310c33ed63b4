//! Malformed models are compile errors on the offending token (one file per error,
//! the expected diagnostics pinned in the `.stderr` beside it).

#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}

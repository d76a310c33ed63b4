//! Emits the kernels of `tests/emitted_suites` through onsager-codegen's pipeline
//! (one e-graph per suite, CSE, Rust emission) into `$OUT_DIR/emitted_kernels.rs`,
//! which `tests/emitted_vs_interp.rs` includes, so the emitted code is compiled and
//! run against the interpreter.
//!
//! Each kernel becomes `pub fn <suite>__<kernel>(x: &[f64], out: &mut [f64])`, with
//! `x[k]` the k-th leaf of the program in order of first use
//! (`Program::leaves`), plus the program's Debug text, so the test can check that
//! compiling again in another process gives the same program.

use std::path::PathBuf;

use onsager_codegen::emit::emit_program;
use onsager_codegen::pipeline::compile;
use onsager_codegen::simplify::Limits;
use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

#[path = "tests/emitted_suites/mod.rs"]
mod emitted_suites;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=tests/emitted_suites/mod.rs");
    println!("cargo:rerun-if-changed=../models/src/dissolutive_wetting.rs");
    println!("cargo:rerun-if-changed=../models/src/allen_cahn.rs");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let mut code = TokenStream::new();
    let mut entries = TokenStream::new();
    for (suite, kernels) in emitted_suites::suites() {
        let compiled = compile(&kernels, &Limits::default()).expect("the suite compiles");
        for (name, program) in &compiled.programs {
            let leaves = program.leaves();
            let leaf = |l: &onsager_codegen::cse::Leaf| {
                let k = leaves
                    .iter()
                    .position(|m| m == l)
                    .expect("a leaf of the program");
                quote!(x[#k])
            };
            let body = emit_program(program, &leaf, &|i, v| quote!(out[#i] = #v;));
            let text = format!("{program:?}");
            let f = Ident::new(&format!("{suite}__{name}"), Span::call_site());
            code.extend(quote! {
                #[allow(non_snake_case, unused_variables, clippy::all)]
                pub fn #f(x: &[f64], out: &mut [f64]) { #body }
            });
            entries.extend(quote!((#suite, #name, #f as EmittedKernel, #text),));
        }
    }
    code.extend(quote! {
        /// An emitted kernel: leaves in, outputs out.
        pub type EmittedKernel = fn(&[f64], &mut [f64]);
        /// `(suite, kernel, emitted function, program as Debug text)`.
        pub type Entry = (&'static str, &'static str, EmittedKernel, &'static str);
        /// Every emitted kernel.
        pub const EMITTED: &[Entry] = &[#entries];
    });
    std::fs::write(out_dir.join("emitted_kernels.rs"), code.to_string())
        .expect("write the emitted kernels");
}

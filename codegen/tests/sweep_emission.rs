//! The emitted block sweeps of the reference ternary model evaluate each logarithm
//! of a mole fraction once per cell: `ln x_A`, `ln x_B`, `ln x_C` in the potential
//! sweep's cell loop, shared by the four potentials (the species' `RT(ln x_i − ln x_C)`
//! and the phases' `P′(φ) G^m(x)`), none in its face loops (the gradient-energy flux
//! is `ε² ∇φ`) and none in the rate sweep (the Onsager mobilities are polynomial).

use onsager_codegen::dsl::lower::model_body_in_file;

/// The text of the body of the emitted function `name`, its braces matched.
fn function_body<'a>(all: &'a str, name: &str) -> &'a str {
    let start = all
        .find(&format!("fn {name}"))
        .unwrap_or_else(|| panic!("no emitted `{name}`"));
    let open = start + all[start..].find('{').expect("a body");
    let mut depth = 0usize;
    for (i, c) in all[open..].char_indices() {
        match c {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return &all[open..open + i + 1];
                }
            }
            _ => {}
        }
    }
    panic!("unbalanced braces in `{name}`")
}

#[test]
fn the_ternary_sweeps_take_each_logarithm_once_per_cell() {
    let source = include_str!("../../models/src/dissolutive_wetting.rs");
    let body = model_body_in_file(source).expect("the model parses");
    let expanded = onsager_codegen::expand(body)
        .expect("the model expands")
        .to_string();
    let logs = |text: &str| text.matches("f64 :: ln (").count();
    let potentials = function_body(&expanded, "__onsager_sweep_potentials");
    let rates = function_body(&expanded, "__onsager_sweep_rates");
    assert_eq!(logs(potentials), 3, "ln x_A, ln x_B, ln x_C once each");
    assert_eq!(logs(rates), 0, "the rate sweep takes no logarithm");
    // The point kernel of the local potential takes the same three.
    assert!(logs(&expanded) >= 3);
}

//! The reference model's whole bundle through the pipeline in one e-graph: no
//! kernel gets costlier, the run is stopped by its node or iteration limits (never
//! the clock), and two runs give the same programs.

mod common;

use common::dissolutive_wetting;
use onsager_codegen::bundle::derive;
use onsager_codegen::cost::{dag_cost, tree_cost};
use onsager_codegen::pipeline::compile_bundle;
use onsager_codegen::simplify::Limits;

#[test]
fn reference_bundle_is_never_costlier_and_deterministic() {
    for dim in [2, 3] {
        let bundle = derive(&dissolutive_wetting(dim)).expect("derives");
        let one = compile_bundle(&bundle, &Limits::default()).expect("compiles");
        let r = &one.simplify_report;
        assert!(!r.stop_reason.contains("TimeLimit"), "{r:?}");
        assert!(r.cost_after <= r.cost_before, "{r:?}");
        for ((k, (name, program)), s) in bundle.kernels.iter().zip(&one.programs).zip(&one.stats) {
            assert_eq!(k.name, name);
            assert_eq!(program.outputs.len(), k.outputs.len());
            // Per output, the simplified tree is no costlier than the derived one.
            for (i, d) in k.outputs.iter().enumerate() {
                assert!(
                    tree_cost(&program.output_expr(i)) <= tree_cost(d),
                    "{name}[{i}] got costlier"
                );
            }
            assert_eq!(s.ops_derived_cse, dag_cost(&k.outputs));
            assert_eq!(s.ops_emitted, program.cost());
        }
        let two = compile_bundle(&bundle, &Limits::default()).expect("compiles");
        assert_eq!(one.programs, two.programs);
        assert_eq!(one.stats, two.stats);
    }
}

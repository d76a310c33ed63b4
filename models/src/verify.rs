//! Each built-in model's generated verification harness by its command-line
//! name: the emitted 2D kernels against the model's reference twin, finite
//! differences, the Taylor test and one dissipating step
//! (`onsager::__private::harness`), as the registry entry carries it.

pub use onsager::registry::Verifier;

/// The harness of the built-in model of a command-line name.
pub fn verifier(name: &str) -> Option<Verifier> {
    crate::find(name).map(|e| e.verify)
}

#[cfg(test)]
mod tests {
    use super::*;
    use onsager::__private::harness::Fault;

    #[test]
    fn every_builtin_model_has_its_own_harness() {
        for e in crate::builtin() {
            let report = verifier(e.name).expect("a built-in model")(3, 1, None::<Fault>);
            assert_eq!(report.model, (e.new_2d)().info().name, "{}", e.name);
        }
        assert!(verifier("no-such-model").is_none());
    }
}

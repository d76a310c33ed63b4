//! Each built-in model's generated verification harness by its command-line
//! name: the emitted 2D kernels against the model's reference twin, finite
//! differences, the Taylor test and one dissipating step
//! (`onsager::__private::harness`).

use onsager::__private::harness::{Fault, VerifyReport};

use crate::{AllenCahn, Anisotropic, BinaryFluid, CahnHilliard, DissolutiveWetting, Wbm};

/// The harness of one model at its default parameters, optionally with a fault
/// injected into one emitted kernel output.
pub type Verifier = fn(states: usize, seed: u64, fault: Option<Fault>) -> VerifyReport;

static VERIFIERS: [(&str, Verifier); 6] = [
    ("dissolutive-wetting", |n, s, f| {
        DissolutiveWetting::default().verify_with_fault(n, s, f)
    }),
    ("cahn-hilliard", |n, s, f| {
        CahnHilliard::default().verify_with_fault(n, s, f)
    }),
    ("allen-cahn", |n, s, f| {
        AllenCahn::default().verify_with_fault(n, s, f)
    }),
    ("wbm", |n, s, f| Wbm::default().verify_with_fault(n, s, f)),
    ("anisotropic", |n, s, f| {
        Anisotropic::default().verify_with_fault(n, s, f)
    }),
    ("binary-fluid", |n, s, f| {
        BinaryFluid::default().verify_with_fault(n, s, f)
    }),
];

/// The harness of the built-in model of a command-line name.
pub fn verifier(name: &str) -> Option<Verifier> {
    VERIFIERS.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_model_has_its_harness() {
        for e in crate::builtin() {
            assert!(verifier(e.name).is_some(), "{} has no verifier", e.name);
        }
        assert_eq!(VERIFIERS.len(), crate::builtin().len());
    }
}

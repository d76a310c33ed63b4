//! The built-in onsager models, each written in the `model!` DSL, and a registry
//! of them by the names the command line uses.
#![warn(missing_docs)]

pub mod allen_cahn;
pub mod anisotropic;
pub mod binary_fluid;
pub mod cahn_hilliard;
pub mod dissolutive_wetting;
pub mod edge_invariant_wetting;
pub mod triple_junction_wetting;
pub mod verify;
pub mod wbm;

pub use allen_cahn::AllenCahn;
pub use anisotropic::Anisotropic;
pub use binary_fluid::BinaryFluid;
pub use cahn_hilliard::CahnHilliard;
pub use dissolutive_wetting::DissolutiveWetting;
pub use edge_invariant_wetting::EdgeInvariantWetting;
pub use triple_junction_wetting::TripleJunctionWetting;
pub use wbm::Wbm;

/// A built-in model: its command-line name, constructors of its default instance
/// in each dimension it lowers in, and its harness (each model's generated
/// [`Registered::ENTRY`], renamed).
pub use onsager::registry::ModelEntry;
use onsager::registry::Registered;

/// Every built-in model, in a fixed order.
pub fn builtin() -> &'static [ModelEntry] {
    &BUILTIN
}

/// The built-in model of a command-line name.
pub fn find(name: &str) -> Option<&'static ModelEntry> {
    builtin().iter().find(|e| e.name == name)
}

// The dimensions and harness of each entry are those the macro generated (the
// anisotropy needs the angle of (∂_x φ, ∂_y φ): no 1D form). The two variants
// of the reference model share its parameter names, hence its roles.
static BUILTIN: [ModelEntry; 8] = [
    DissolutiveWetting::ENTRY
        .named("dissolutive-wetting")
        .with_roles(dissolutive_wetting::INTERFACE_ROLES),
    TripleJunctionWetting::ENTRY
        .named("dissolutive-wetting-triple-junction")
        .with_roles(dissolutive_wetting::INTERFACE_ROLES),
    EdgeInvariantWetting::ENTRY
        .named("dissolutive-wetting-edge-invariant")
        .with_roles(dissolutive_wetting::INTERFACE_ROLES),
    CahnHilliard::ENTRY.named("cahn-hilliard"),
    AllenCahn::ENTRY.named("allen-cahn"),
    Wbm::ENTRY.named("wbm"),
    Anisotropic::ENTRY.named("anisotropic"),
    BinaryFluid::ENTRY.named("binary-fluid"),
];

#[cfg(test)]
mod tests {
    use super::*;
    use onsager::ModelDescription;

    #[test]
    fn registry_names_are_unique_and_found() {
        for (i, e) in builtin().iter().enumerate() {
            assert_eq!(find(e.name).map(|f| f.name), Some(e.name));
            assert!(builtin()[..i].iter().all(|o| o.name != e.name));
            assert!(!e.description().is_empty());
        }
        // What the macro found to lower in each dimension.
        let dims: Vec<(&str, Vec<usize>)> =
            builtin().iter().map(|e| (e.name, e.dimensions())).collect();
        let all = vec![1, 2, 3];
        assert_eq!(
            dims,
            [
                ("dissolutive-wetting", all.clone()),
                ("dissolutive-wetting-triple-junction", all.clone()),
                ("dissolutive-wetting-edge-invariant", all.clone()),
                ("cahn-hilliard", all.clone()),
                ("allen-cahn", all.clone()),
                ("wbm", all.clone()),
                ("anisotropic", vec![2, 3]),
                ("binary-fluid", all),
            ]
        );
        assert!(find("no-such-model").is_none());
        // The macro declares V_m of a substitutional `onsager(…, V_m)` law, the
        // reference model's and its variants'.
        for roles in [
            DissolutiveWetting::ENTRY.roles,
            TripleJunctionWetting::ENTRY.roles,
            EdgeInvariantWetting::ENTRY.roles,
        ] {
            assert_eq!(roles, &[("V_m", "V_m")]);
        }
        for e in [
            CahnHilliard::ENTRY,
            AllenCahn::ENTRY,
            Wbm::ENTRY,
            BinaryFluid::ENTRY,
        ] {
            assert!(e.roles.is_empty(), "{}", e.name);
        }
        for name in [
            "dissolutive-wetting",
            "dissolutive-wetting-triple-junction",
            "dissolutive-wetting-edge-invariant",
        ] {
            assert_eq!(
                find(name).unwrap().roles,
                dissolutive_wetting::INTERFACE_ROLES
            );
        }
    }

    #[test]
    fn parameters_load_from_json_over_the_defaults() {
        let p: dissolutive_wetting::DissolutiveWettingParams =
            serde_json::from_str(r#"{"T": 500.0, "W_LSV": 1e5}"#).unwrap();
        let d = dissolutive_wetting::DissolutiveWettingParams::default();
        assert_eq!((p.T, p.W_LSV), (500.0, 1e5));
        assert_eq!((p.G_B_S, p.eta_S, p.M_C_S), (d.G_B_S, d.eta_S, d.M_C_S));
        let unknown = serde_json::from_str::<wbm::WbmParams>(r#"{"T_C": 1.0}"#);
        assert!(unknown.unwrap_err().to_string().contains("T_C"));
        // A parameter set by name is the struct field.
        let mut m = Wbm::default();
        m.set_param("D_S", 3e-14).unwrap();
        assert_eq!(m.params.D_S, 3e-14);
        assert!(m.set_param("D_S", f64::NAN).is_err());
        assert!(m.set_param("nope", 1.0).is_err());
    }

    /// The variants change terms of the free energy, not the parameter set: the
    /// same names and defaults as the reference, but W_LSV for the
    /// triple-junction variant, which chooses it.
    #[test]
    fn variants_share_the_reference_parameters() {
        let reference = DissolutiveWetting::default();
        let defaults = |m: &dyn ModelDescription| -> Vec<(&'static str, f64)> {
            m.info()
                .params
                .iter()
                .map(|p| (p.name, p.default))
                .collect()
        };
        let mut want = defaults(&reference);
        assert_eq!(defaults(&EdgeInvariantWetting::default()), want);
        for (name, v) in want.iter_mut() {
            if *name == "W_LSV" {
                *v = 9.0e6;
            }
        }
        assert_eq!(defaults(&TripleJunctionWetting::default()), want);
    }

    #[test]
    fn reference_defaults_are_table_1() {
        let m = DissolutiveWetting::default();
        let p = &m.params;
        let g = -5.0e3;
        assert_eq!(
            [p.G_A_L, p.G_A_S, p.G_B_L, p.G_C_L, p.G_C_S, p.G_A_V, p.G_B_S, p.G_B_V, p.G_C_V],
            [
                g,
                -g / 2.0,
                -g / 2.0,
                -g / 2.0,
                -g / 2.0,
                -g,
                g / 4.0,
                -2.0 * g,
                g / 2.0
            ]
        );
        assert_eq!([p.T, p.R, p.V_m], [450.0, 8.31, 1.0e-5]);
        assert_eq!(
            [p.W_LS, p.W_LV, p.W_SV, p.W_LSV],
            [1.24e5, 1.54e5, 3.22e5, 0.0]
        );
        assert_eq!([p.eps_L2, p.eps_S2, p.eps_V2], [7.38e-11, 4.32e-9, 4.54e-9]);
        let ml = 2.67e-13;
        assert_eq!(
            [p.M_A_L, p.M_B_L, p.M_C_L, p.M_A_V, p.M_B_V, p.M_C_V],
            [ml; 6]
        );
        assert_eq!([p.M_A_S, p.M_B_S, p.M_C_S], [1e-3 * ml; 3]);
        assert_eq!([p.M_phiL, p.M_phiS], [5.0, 5.0]);
        assert_eq!([p.eta_L, p.eta_V, p.eta_S], [4.0e-3, 4.0e-3, 1e5 * 4.0e-3]);
        assert_eq!([p.rho_L, p.rho_S, p.rho_V], [8.9e3, 8.9e3, 0.1 * 8.9e3]);
    }
}

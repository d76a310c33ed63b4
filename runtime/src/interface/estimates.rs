//! The derived quantities of spec §7 from the inputs and from the 1D profiles:
//!
//! ```text
//! σ_ij ≈ (1/4) sqrt(W_ij (eps_i² + eps_j²) / V_m)     δ_ij ≈ 2 sqrt(V_m (eps_i² + eps_j²) / W_ij)
//! D_i = M_x^i R T                                     k_coeff = V_m / (3 R M_phi δ)
//! θ_YE = acos((σ_SV − σ_LS) / σ_LV)
//! θ_L = acos((σ_SV² − σ_LS² − σ_LV²) / (2 σ_LS σ_LV))   (and cyclically θ_S, θ_V)
//! t_c = μ_L R0 / σ_LV    t_d = R0² / D_L    Pe_phi = δ_LV / (μ_L M_phi R0)
//! Pe_x = σ_LV R0 / (μ_L M_x R T)
//! ```
//!
//! An angle whose cosine falls outside [−1, 1] is reported as absent with the
//! reason (complete wetting or a split interface), never clamped. The model's
//! parameters are read through `Model::param` by the names of a
//! [`ParameterMap`] that the caller fills (from the model's declared roles and the
//! command line, [`ParameterMap::from_roles`]), so the tool stays generic: the
//! equilibrium and the σ of the profiles need no parameter, and an estimate whose
//! parameters or phases are not mapped is left out with the reason
//! ([`InterfaceReport::not_estimated`]).

use std::collections::BTreeMap;

use super::equilibrium::{solve_equilibrium, EquilibriumOptions};
use super::profile::{sigma_study, ProfileOptions, SigmaStudy};
use super::InterfaceError;
use crate::model::Model;

/// Which model parameter plays which role in the estimates; an empty name is a
/// role not mapped.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterMap {
    /// Name of the spreading liquid phase.
    pub liquid: String,
    /// Name of the solid substrate phase.
    pub solid: String,
    /// Name of the vapor phase.
    pub vapor: String,
    /// Molar volume `V_m` (m³/mol).
    pub molar_volume: String,
    /// Gas constant `R` (J/(mol K)).
    pub gas_constant: String,
    /// Temperature `T` (K).
    pub temperature: String,
    /// Phase name → parameter holding `eps_i²` (J/m).
    pub gradient_coefficients: Vec<(String, String)>,
    /// Pair name (alphabetical, e.g. `LS`) → barrier height `W_ij` (J/mol).
    pub barriers: Vec<(String, String)>,
    /// Phase name → species mobility `M_x^i` (mol m²/(J s)).
    pub species_mobilities: Vec<(String, String)>,
    /// Phase-field mobility `M_phi` (m³/(J s)).
    pub phase_mobility: String,
    /// Viscosity of the liquid `μ_L` (Pa s).
    pub liquid_viscosity: String,
}

/// The roles [`ParameterMap::from_roles`] takes, with what each is.
pub const ROLES: [(&str, &str); 11] = [
    ("liquid", "the liquid phase's name"),
    ("solid", "the solid phase's name"),
    ("vapor", "the vapor phase's name"),
    ("V_m", "molar volume V_m (m³/mol)"),
    ("R", "gas constant R (J/(mol K))"),
    ("T", "temperature T (K)"),
    ("M_phi", "phase-field mobility M_phi (m³/(J s))"),
    ("mu_L", "liquid viscosity μ_L (Pa s)"),
    ("eps2.P", "eps² of phase P (J/m)"),
    (
        "W.PQ",
        "barrier height W of the pair PQ, alphabetical (J/mol)",
    ),
    ("M_x.P", "species mobility M_x of phase P (mol m²/(J s))"),
];

impl ParameterMap {
    /// No role mapped.
    pub fn unmapped() -> Self {
        ParameterMap {
            liquid: String::new(),
            solid: String::new(),
            vapor: String::new(),
            molar_volume: String::new(),
            gas_constant: String::new(),
            temperature: String::new(),
            gradient_coefficients: Vec::new(),
            barriers: Vec::new(),
            species_mobilities: Vec::new(),
            phase_mobility: String::new(),
            liquid_viscosity: String::new(),
        }
    }

    /// Set one role ([`ROLES`]: `V_m`, `liquid`, `eps2.L`, `W.LV`, `M_x.S`, …) to a
    /// parameter (or, for `liquid`, `solid`, `vapor`, a phase) name.
    pub fn set(&mut self, role: &str, name: &str) -> Result<(), String> {
        let keyed = |table: &mut Vec<(String, String)>, key: &str| {
            table.retain(|(k, _)| k != key);
            table.push((key.to_string(), name.to_string()));
        };
        let name_s = name.to_string();
        match role.split_once('.') {
            Some(("eps2", p)) if !p.is_empty() => keyed(&mut self.gradient_coefficients, p),
            Some(("W", pair)) if !pair.is_empty() => keyed(&mut self.barriers, pair),
            Some(("M_x", p)) if !p.is_empty() => keyed(&mut self.species_mobilities, p),
            Some(_) => return Err(unknown_role(role)),
            None => match role {
                "liquid" => self.liquid = name_s,
                "solid" => self.solid = name_s,
                "vapor" => self.vapor = name_s,
                "V_m" => self.molar_volume = name_s,
                "R" => self.gas_constant = name_s,
                "T" => self.temperature = name_s,
                "M_phi" => self.phase_mobility = name_s,
                "mu_L" => self.liquid_viscosity = name_s,
                _ => return Err(unknown_role(role)),
            },
        }
        Ok(())
    }

    /// The map of `roles` (`(role, name)`, later ones overriding), nothing else
    /// mapped.
    pub fn from_roles<'a>(
        roles: impl IntoIterator<Item = (&'a str, &'a str)>,
    ) -> Result<Self, String> {
        let mut map = ParameterMap::unmapped();
        for (role, name) in roles {
            map.set(role, name)?;
        }
        Ok(map)
    }
}

fn unknown_role(role: &str) -> String {
    format!(
        "unknown role `{role}`; the roles are {}",
        ROLES.iter().map(|(r, _)| *r).collect::<Vec<_>>().join(", ")
    )
}

impl Default for ParameterMap {
    /// The names of the reference model (`models::dissolutive_wetting`), which the
    /// wetting diagnostics of its runs read.
    fn default() -> Self {
        let s = |v: &str| v.to_string();
        let pairs = |v: &[(&str, &str)]| v.iter().map(|(a, b)| (s(a), s(b))).collect();
        ParameterMap {
            liquid: s("L"),
            solid: s("S"),
            vapor: s("V"),
            molar_volume: s("V_m"),
            gas_constant: s("R"),
            temperature: s("T"),
            gradient_coefficients: pairs(&[("L", "eps_L2"), ("S", "eps_S2"), ("V", "eps_V2")]),
            barriers: pairs(&[("LS", "W_LS"), ("LV", "W_LV"), ("SV", "W_SV")]),
            // All mobilities of one phase are equal (spec §5): M_x^i is M_A^i.
            species_mobilities: pairs(&[("L", "M_A_L"), ("S", "M_A_S"), ("V", "M_A_V")]),
            phase_mobility: s("M_phiL"),
            // The reference model names viscosities `eta_*` (`mu_` is for potentials).
            liquid_viscosity: s("eta_L"),
        }
    }
}

/// Options of [`interfaces_report`].
#[derive(Clone, Debug, PartialEq)]
pub struct InterfaceOptions {
    /// The common-tangent solve.
    pub equilibrium: EquilibriumOptions,
    /// The profiles and the convergence study.
    pub profile: ProfileOptions,
    /// Parameter names.
    pub params: ParameterMap,
    /// Initial drop radius `R0` (m) for the time scales and Péclet numbers.
    pub drop_radius: f64,
}

impl Default for InterfaceOptions {
    fn default() -> Self {
        InterfaceOptions {
            equilibrium: EquilibriumOptions::default(),
            profile: ProfileOptions::default(),
            params: ParameterMap::default(),
            drop_radius: 10e-9,
        }
    }
}

/// The Young and Neumann angles: degrees, or `null` with the reason.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[allow(non_snake_case)]
pub struct Angles {
    /// Young's angle on a rigid flat substrate.
    pub young: Option<f64>,
    /// Neumann's angle of the liquid.
    pub neumann_L: Option<f64>,
    /// Neumann's angle of the solid.
    pub neumann_S: Option<f64>,
    /// Neumann's angle of the vapor.
    pub neumann_V: Option<f64>,
    /// The cosine of every angle (the acos argument), where σ was available.
    pub cosine: BTreeMap<String, f64>,
    /// Why an angle is absent.
    pub reason: BTreeMap<String, String>,
}

/// One angle from its cosine.
#[derive(Clone, Debug, PartialEq)]
pub enum Angle {
    /// A finite angle in degrees.
    Degrees(f64),
    /// No finite angle: the cosine and why.
    None {
        /// The acos argument.
        cosine: f64,
        /// Why there is no angle.
        reason: String,
    },
}

impl Angle {
    /// `acos(c)` in degrees for `c ∈ [−1, 1]`, else no angle with `meaning_low`
    /// (c < −1) or `meaning_high` (c > 1) as the reason.
    pub fn from_cosine(c: f64, meaning_low: &str, meaning_high: &str) -> Angle {
        if !c.is_finite() {
            Angle::None {
                cosine: c,
                reason: "the cosine is not finite".into(),
            }
        } else if c > 1.0 {
            Angle::None {
                cosine: c,
                reason: format!("cosine {c:.6} > 1: {meaning_high}"),
            }
        } else if c < -1.0 {
            Angle::None {
                cosine: c,
                reason: format!("cosine {c:.6} < −1: {meaning_low}"),
            }
        } else {
            Angle::Degrees(c.acos().to_degrees())
        }
    }
}

/// Nominal Péclet numbers.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PecletNumbers {
    /// `Pe_phi = δ_LV / (μ_L M_phi R0)`, null where an input is missing.
    pub pe_phi: Option<f64>,
    /// `Pe_x = σ_LV R0 / (μ_L M_x^i R T)` per phase i.
    pub pe_x: BTreeMap<String, f64>,
}

/// Everything `onsager interfaces <model> --json` prints.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct InterfaceReport {
    /// The model's name.
    pub model: String,
    /// Phase → species → mole fraction at the common tangent plane.
    pub equilibrium: BTreeMap<String, BTreeMap<String, f64>>,
    /// Diffusion potentials `μ_j = ∂f/∂x_j` (J/m³ for the reference model).
    pub diffusion_potential: BTreeMap<String, f64>,
    /// Grand-potential density at equilibrium.
    pub grand_potential: f64,
    /// Pair → σ (J/m²) from the 1D profiles (Richardson-extrapolated).
    pub sigma: BTreeMap<String, f64>,
    /// Pair → why its profile failed, for pairs missing from `sigma`.
    pub sigma_failure: BTreeMap<String, String>,
    /// Pair → `(1/4) sqrt(W (eps_i² + eps_j²) / V_m)` (J/m²).
    pub sigma_estimate: BTreeMap<String, f64>,
    /// Pair → `2 sqrt(V_m (eps_i² + eps_j²) / W)` (m).
    pub delta_estimate: BTreeMap<String, f64>,
    /// Phase → `M_x R T` (m²/s).
    pub diffusivity: BTreeMap<String, f64>,
    /// Pair → `V_m / (3 R M_phi δ)` (s K/m).
    pub k_coeff: BTreeMap<String, f64>,
    /// Young and Neumann angles.
    pub angles: Angles,
    /// Capillary time `μ_L R0 / σ_LV` (s), null without σ_LV.
    pub t_c: Option<f64>,
    /// Diffusive time `R0² / D_L` (s), null without D_L.
    pub t_d: Option<f64>,
    /// The drop radius used (m).
    pub drop_radius: f64,
    /// Nominal Péclet numbers.
    pub peclet: PecletNumbers,
    /// Pair → σ convergence study.
    pub convergence: BTreeMap<String, SigmaStudy>,
    /// Estimate → why it was left out (a role not mapped, a parameter the model
    /// does not have, a phase it does not have).
    pub not_estimated: BTreeMap<String, String>,
}

/// The value of the parameter playing `role` (mapped to `name`), or why not.
fn param(model: &dyn Model<1>, role: &str, key: &str, name: &str) -> Result<f64, String> {
    if name.is_empty() {
        return Err(format!(
            "the role `{key}` ({role}) is not mapped; declare it in the model's registry entry \
             or give --param-map {key}=NAME"
        ));
    }
    model
        .param(name)
        .ok_or_else(|| format!("the model has no parameter `{name}` (role `{key}`, {role})"))
}

fn lookup<'a>(table: &'a [(String, String)], key: &str) -> &'a str {
    table
        .iter()
        .find(|(k, _)| k == key)
        .map_or("", |(_, v)| v.as_str())
}

/// Record that `what` was not estimated and why (the first reason stays).
fn skip(not_estimated: &mut BTreeMap<String, String>, what: String, why: &str) {
    not_estimated.entry(what).or_insert_with(|| why.to_string());
}

fn pair_name(a: &str, b: &str) -> String {
    let mut v = [a, b];
    v.sort_unstable();
    v.concat()
}

/// The equilibrium, the σ of every pair from converged 1D profiles, and the
/// estimates, angles, time scales and Péclet numbers of spec §7 that the mapped
/// parameters allow (the others in [`InterfaceReport::not_estimated`]).
pub fn interfaces_report(
    model: &dyn Model<1>,
    opts: &InterfaceOptions,
) -> Result<InterfaceReport, InterfaceError> {
    let pm = &opts.params;
    if !(opts.drop_radius.is_finite() && opts.drop_radius > 0.0) {
        return Err(InterfaceError::BadOption(format!(
            "the drop radius must be positive, got {}",
            opts.drop_radius
        )));
    }
    let v_m = param(model, "molar volume V_m", "V_m", &pm.molar_volume);
    let r_gas = param(model, "gas constant R", "R", &pm.gas_constant);
    let temp = param(model, "temperature T", "T", &pm.temperature);
    let m_phi = param(
        model,
        "phase-field mobility M_phi",
        "M_phi",
        &pm.phase_mobility,
    );
    let mu_l = param(model, "liquid viscosity μ_L", "mu_L", &pm.liquid_viscosity);
    let eq = solve_equilibrium(model, &opts.equilibrium)?;
    let mut not_estimated: BTreeMap<String, String> = BTreeMap::new();
    let eps2: BTreeMap<String, Result<f64, String>> = eq
        .phases
        .iter()
        .map(|p| {
            let key = format!("eps2.{p}");
            let role = format!("eps² of phase {p}");
            let v = param(model, &role, &key, lookup(&pm.gradient_coefficients, p));
            (p.clone(), v)
        })
        .collect();
    let mob: BTreeMap<String, Result<f64, String>> = eq
        .phases
        .iter()
        .map(|p| {
            let key = format!("M_x.{p}");
            let role = format!("species mobility of phase {p}");
            let v = param(model, &role, &key, lookup(&pm.species_mobilities, p));
            (p.clone(), v)
        })
        .collect();
    let mut pairs = Vec::new();
    for i in 0..eq.phases.len() {
        for j in i + 1..eq.phases.len() {
            let mut v = [eq.phases[i].clone(), eq.phases[j].clone()];
            v.sort();
            pairs.push(v);
        }
    }
    let mut sigma_estimate = BTreeMap::new();
    let mut delta_estimate = BTreeMap::new();
    let mut k_coeff = BTreeMap::new();
    for [a, b] in &pairs {
        let name = pair_name(a, b);
        let w = param(
            model,
            &format!("barrier W of pair {name}"),
            &format!("W.{name}"),
            lookup(&pm.barriers, &name),
        );
        let inputs =
            (|| Ok::<_, String>((w?, eps2[a].clone()? + eps2[b].clone()?, v_m.clone()?)))();
        match inputs {
            Ok((w, e, v_m)) => {
                let delta = 2.0 * (v_m * e / w).sqrt();
                sigma_estimate.insert(name.clone(), 0.25 * (w * e / v_m).sqrt());
                delta_estimate.insert(name.clone(), delta);
                match (r_gas.clone(), m_phi.clone()) {
                    (Ok(r), Ok(m)) => {
                        k_coeff.insert(name, v_m / (3.0 * r * m * delta));
                    }
                    (Err(why), _) | (_, Err(why)) => {
                        skip(&mut not_estimated, format!("k_coeff {name}"), &why)
                    }
                }
            }
            Err(why) => {
                skip(&mut not_estimated, format!("sigma_estimate {name}"), &why);
                skip(&mut not_estimated, format!("delta_estimate {name}"), &why);
                skip(&mut not_estimated, format!("k_coeff {name}"), &why);
            }
        }
    }
    let mut diffusivity = BTreeMap::new();
    for (k, m) in &mob {
        match (m, &r_gas, &temp) {
            (Ok(m), Ok(r), Ok(t)) => {
                diffusivity.insert(k.clone(), m * r * t);
            }
            (Err(why), _, _) | (_, Err(why), _) | (_, _, Err(why)) => {
                skip(&mut not_estimated, format!("diffusivity {k}"), why)
            }
        }
    }

    let mut sigma = BTreeMap::new();
    let mut sigma_failure = BTreeMap::new();
    let mut convergence = BTreeMap::new();
    for [a, b] in &pairs {
        let name = pair_name(a, b);
        match sigma_study(model, &eq, a, b, &opts.profile) {
            Ok((study, _)) => {
                sigma.insert(name.clone(), study.sigma);
                convergence.insert(name, study);
            }
            Err(e) => {
                sigma_failure.insert(name, e.to_string());
            }
        }
    }

    // The liquid, solid and vapor roles, each a phase of the model, or why not.
    let role_phase = |role: &str, name: &str| -> Result<String, String> {
        if name.is_empty() {
            Err(format!(
                "the {role} phase is not mapped; declare it in the model's registry entry or \
                 give --param-map {role}=PHASE (phases: {})",
                eq.phases.join(", ")
            ))
        } else if eq.phases.iter().any(|p| p == name) {
            Ok(name.to_string())
        } else {
            Err(format!(
                "the {role} phase `{name}` is not a phase of the model (phases: {})",
                eq.phases.join(", ")
            ))
        }
    };
    let (l, s, v) = (
        role_phase("liquid", &pm.liquid),
        role_phase("solid", &pm.solid),
        role_phase("vapor", &pm.vapor),
    );
    let get = |a: &Result<String, String>, b: &Result<String, String>| match (a, b) {
        (Ok(a), Ok(b)) => sigma.get(&pair_name(a, b)).copied().ok_or_else(|| {
            format!(
                "no σ_{}: {:?}",
                pair_name(a, b),
                sigma_failure.get(&pair_name(a, b))
            )
        }),
        (Err(why), _) | (_, Err(why)) => Err(why.clone()),
    };
    let (s_ls, s_lv, s_sv) = (get(&l, &s), get(&l, &v), get(&s, &v));
    let mut angles = Angles {
        young: None,
        neumann_L: None,
        neumann_S: None,
        neumann_V: None,
        cosine: BTreeMap::new(),
        reason: BTreeMap::new(),
    };
    match (&s_ls, &s_lv, &s_sv) {
        (Ok(ls), Ok(lv), Ok(sv)) => {
            let (ls, lv, sv) = (*ls, *lv, *sv);
            let cases = [
                (
                    "young",
                    (sv - ls) / lv,
                    "the liquid does not wet the substrate at all (σ_LS − σ_SV > σ_LV)",
                    "complete wetting (σ_SV − σ_LS > σ_LV)",
                ),
                (
                    "neumann_L",
                    (sv * sv - ls * ls - lv * lv) / (2.0 * ls * lv),
                    "no Neumann triangle: σ_SV < |σ_LS − σ_LV|",
                    "no Neumann triangle: σ_SV > σ_LS + σ_LV, the liquid splits the SV interface",
                ),
                (
                    "neumann_S",
                    (lv * lv - ls * ls - sv * sv) / (2.0 * ls * sv),
                    "no Neumann triangle: σ_LV < |σ_LS − σ_SV|",
                    "no Neumann triangle: σ_LV > σ_LS + σ_SV, the solid splits the LV interface",
                ),
                (
                    "neumann_V",
                    (ls * ls - lv * lv - sv * sv) / (2.0 * lv * sv),
                    "no Neumann triangle: σ_LS < |σ_LV − σ_SV|",
                    "no Neumann triangle: σ_LS > σ_LV + σ_SV, the vapor splits the LS interface",
                ),
            ];
            for (key, c, low, high) in cases {
                angles.cosine.insert(key.to_string(), c);
                let value = match Angle::from_cosine(c, low, high) {
                    Angle::Degrees(d) => Some(d),
                    Angle::None { reason, .. } => {
                        angles.reason.insert(key.to_string(), reason);
                        None
                    }
                };
                match key {
                    "young" => angles.young = value,
                    "neumann_L" => angles.neumann_L = value,
                    "neumann_S" => angles.neumann_S = value,
                    _ => angles.neumann_V = value,
                }
            }
        }
        (Err(why), _, _) | (_, Err(why), _) | (_, _, Err(why)) => {
            for key in ["young", "neumann_L", "neumann_S", "neumann_V"] {
                angles.reason.insert(key.to_string(), why.clone());
            }
        }
    }
    let r0 = opts.drop_radius;
    let t_c = match (&mu_l, &s_lv) {
        (Ok(mu), Ok(lv)) => Some(mu * r0 / lv),
        (Err(why), _) | (_, Err(why)) => {
            skip(&mut not_estimated, "t_c".into(), why);
            None
        }
    };
    let d_l = l.clone().and_then(|l| {
        diffusivity.get(&l).copied().ok_or_else(|| {
            not_estimated
                .get(&format!("diffusivity {l}"))
                .cloned()
                .unwrap_or_default()
        })
    });
    let t_d = match &d_l {
        Ok(d) => Some(r0 * r0 / d),
        Err(why) => {
            skip(&mut not_estimated, "t_d".into(), why);
            None
        }
    };
    let delta_lv = match (&l, &v) {
        (Ok(l), Ok(v)) => delta_estimate
            .get(&pair_name(l, v))
            .copied()
            .ok_or_else(|| {
                not_estimated
                    .get(&format!("delta_estimate {}", pair_name(l, v)))
                    .cloned()
                    .unwrap_or_default()
            }),
        (Err(why), _) | (_, Err(why)) => Err(why.clone()),
    };
    let pe_phi = match (&delta_lv, &mu_l, &m_phi) {
        (Ok(d), Ok(mu), Ok(m)) => Some(d / (mu * m * r0)),
        (Err(why), _, _) | (_, Err(why), _) | (_, _, Err(why)) => {
            skip(&mut not_estimated, "peclet pe_phi".into(), why);
            None
        }
    };
    let mut pe_x = BTreeMap::new();
    for (k, m) in &mob {
        match (&s_lv, &mu_l, m, &r_gas, &temp) {
            (Ok(lv), Ok(mu), Ok(m), Ok(r), Ok(t)) => {
                pe_x.insert(k.clone(), lv * r0 / (mu * m * r * t));
            }
            (Err(why), _, _, _, _)
            | (_, Err(why), _, _, _)
            | (_, _, Err(why), _, _)
            | (_, _, _, Err(why), _)
            | (_, _, _, _, Err(why)) => skip(&mut not_estimated, format!("peclet pe_x {k}"), why),
        }
    }
    Ok(InterfaceReport {
        model: model.info().name.to_string(),
        equilibrium: eq
            .phases
            .iter()
            .zip(&eq.species)
            .map(|(p, sp)| (p.clone(), sp.iter().cloned().collect()))
            .collect(),
        diffusion_potential: model_species(model, &eq.mu),
        grand_potential: eq.omega,
        sigma,
        sigma_failure,
        sigma_estimate,
        delta_estimate,
        diffusivity,
        k_coeff,
        angles,
        t_c,
        t_d,
        drop_radius: r0,
        peclet: PecletNumbers { pe_phi, pe_x },
        convergence,
        not_estimated,
    })
}

fn model_species(model: &dyn Model<1>, mu: &[f64]) -> BTreeMap<String, f64> {
    use crate::model::FieldKind;
    model
        .info()
        .fields
        .iter()
        .filter(|f| f.kind == FieldKind::Species)
        .map(|f| f.name.to_string())
        .zip(mu.iter().copied())
        .collect()
}

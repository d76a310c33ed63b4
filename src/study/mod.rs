//! The studies of the reference application (spec §10): each a set of member runs of
//! the dissolutive-wetting drop that differ in one physical parameter — the base set,
//! the solute diffusivity `D_L = M_x^L R T` with every species mobility scaled
//! together (the phase ratios `M_x^S/M_x^L`, `M_x^V/M_x^L` fixed), the phase-field
//! mobility `M_φ` (the hydrodynamic limit), and the flow near the junction at a late
//! time — planned here as run configurations (the base configuration's TOML with the
//! member's `[params]`, `time.t_end` and frame count), run by `onsager study` and
//! drawn by [`figures`].
//!
//! Which parameters a study sweeps is the reference application's configuration
//! ([`SweptParameters::DISSOLUTIVE_WETTING`]), not a code path keyed on names.

pub mod figures;
pub mod plot;
pub mod series;

use std::collections::BTreeMap;

/// One of the four studies of spec §10.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StudyKind {
    /// The base set (Table 1): angles, radius, compositions and the phase-change
    /// indicator over time.
    Base,
    /// `D_L = 1e-10 … 1e-5 m²/s`, all species mobilities scaled together.
    Diffusivity,
    /// `M_φ = 0.25` against `5 m³/(J s)`: θ₁ against Ca beside Cox's law.
    Hydrodynamic,
    /// The velocity near the junction at a late time against the modified
    /// Huh–Scriven creeping flow with the measured θ₁ and θ₂.
    FlowNearTj,
}

impl StudyKind {
    /// The name on the command line and of the output directory.
    pub fn name(self) -> &'static str {
        match self {
            StudyKind::Base => "base",
            StudyKind::Diffusivity => "diffusivity",
            StudyKind::Hydrodynamic => "hydrodynamic",
            StudyKind::FlowNearTj => "flow-near-tj",
        }
    }
}

/// The mesh of a study's members.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Resolution {
    /// The embedded default: 0.5 nm at the interfaces (`onsager run`'s configuration).
    Default,
    /// The spec's 0.25 nm (`configs/dissolutive_wetting_paper.toml`).
    Paper,
}

/// The paper's set-up (0.25 nm at the interfaces, 100 t_c).
pub const PAPER_CONFIG: &str = include_str!("../../configs/dissolutive_wetting_paper.toml");

/// The parameters a study sweeps, by their names in the model.
#[derive(Clone, Copy, Debug)]
pub struct SweptParameters {
    /// The gas constant (`D = M_x R T`).
    pub gas_constant: &'static str,
    /// The temperature.
    pub temperature: &'static str,
    /// Every species mobility of the liquid phase (all equal, spec §5).
    pub liquid_mobilities: &'static [&'static str],
    /// Every other phase's species mobilities, each scaled with the liquid's at its
    /// ratio in the base set.
    pub other_mobilities: &'static [(&'static str, &'static str)],
    /// The phase-field mobilities set together.
    pub phase_mobilities: &'static [&'static str],
    /// The liquid's viscosity (Cox's and Huh–Scriven's `λ = μ_V/μ_L`).
    pub liquid_viscosity: &'static str,
    /// The vapour's viscosity.
    pub vapour_viscosity: &'static str,
}

impl SweptParameters {
    /// The reference model's (`models/src/dissolutive_wetting.rs`): each other
    /// phase's mobility paired with the liquid mobility of its species.
    pub const DISSOLUTIVE_WETTING: SweptParameters = SweptParameters {
        gas_constant: "R",
        temperature: "T",
        liquid_mobilities: &["M_A_L", "M_B_L", "M_C_L"],
        other_mobilities: &[
            ("M_A_S", "M_A_L"),
            ("M_B_S", "M_B_L"),
            ("M_C_S", "M_C_L"),
            ("M_A_V", "M_A_L"),
            ("M_B_V", "M_B_L"),
            ("M_C_V", "M_C_L"),
        ],
        phase_mobilities: &["M_phiL", "M_phiS"],
        liquid_viscosity: "eta_L",
        vapour_viscosity: "eta_V",
    };
}

/// The solute diffusivities of the diffusivity study (m²/s, spec §10.2).
pub const DIFFUSIVITIES: [f64; 6] = [1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5];
/// The phase-field mobilities of the hydrodynamic study (m³/(J s), spec §10.3).
pub const PHASE_MOBILITIES: [f64; 2] = [0.25, 5.0];

/// One member run of a study.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Member {
    /// Directory name under the study's output (`D_L=1e-9`, `base`, …).
    pub name: String,
    /// Legend label.
    pub label: String,
    /// The parameters set over the base configuration's.
    pub params: BTreeMap<String, f64>,
    /// The swept value (`D_L` in m²/s, `M_φ` in m³/(J s)); `None` for a single run.
    pub value: Option<f64>,
    /// `flow.model_substeps` of the member's run (`None`: the base configuration's).
    pub model_substeps: Option<u32>,
}

/// The model sub-step cap of the diffusivity members: the explicit solute-diffusion
/// limit `Δt ≲ h²/(4 D_L)` falls below the capillary limit `√(ρ̄h³/(2πσ))` for
/// `D_L ≳ 1e-6 m²/s` at 0.5 nm (about 40 sub-steps per flow step at 1e-5), so every
/// member integrates the model by sub-steps within the flow's step, the same way for
/// all six.
pub const DIFFUSIVITY_SUBSTEPS: u32 = 1000;

/// Why a study cannot be planned.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanError(pub String);

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PlanError {}

/// The members of `kind`, with `param` the model's value of a parameter after the
/// base configuration's `[params]` (for `R`, `T` and the base mobility ratios).
pub fn members(
    kind: StudyKind,
    swept: &SweptParameters,
    param: &dyn Fn(&str) -> Option<f64>,
) -> Result<Vec<Member>, PlanError> {
    let get = |name: &str| {
        param(name).ok_or_else(|| {
            PlanError(format!(
                "the model has no parameter `{name}` that the {} study sweeps",
                kind.name()
            ))
        })
    };
    let single = || Member {
        name: "base".into(),
        label: "base set".into(),
        params: BTreeMap::new(),
        value: None,
        model_substeps: None,
    };
    match kind {
        StudyKind::Base | StudyKind::FlowNearTj => Ok(vec![single()]),
        StudyKind::Diffusivity => {
            // D_L = M_x^L R T (spec §7); the other phases keep their base ratio to
            // the liquid mobility of the same species.
            let rt = get(swept.gas_constant)? * get(swept.temperature)?;
            let mut ratios = Vec::new();
            for &(other, liquid) in swept.other_mobilities {
                let l = get(liquid)?;
                if l == 0.0 {
                    return Err(PlanError(format!(
                        "`{liquid}` is 0, so the ratio {other}/{liquid} is undefined"
                    )));
                }
                ratios.push((other, liquid, get(other)? / l));
            }
            for &l in swept.liquid_mobilities {
                get(l)?;
            }
            Ok(DIFFUSIVITIES
                .iter()
                .map(|&d| {
                    let m = d / rt;
                    let mut params: BTreeMap<String, f64> = swept
                        .liquid_mobilities
                        .iter()
                        .map(|&n| (n.to_string(), m))
                        .collect();
                    for &(other, _, ratio) in &ratios {
                        params.insert(other.to_string(), ratio * m);
                    }
                    Member {
                        name: format!("D_L={d:e}"),
                        label: format!("D_L = {d:.0e} m²/s"),
                        params,
                        value: Some(d),
                        model_substeps: Some(DIFFUSIVITY_SUBSTEPS),
                    }
                })
                .collect())
        }
        StudyKind::Hydrodynamic => {
            for &n in swept.phase_mobilities {
                get(n)?;
            }
            Ok(PHASE_MOBILITIES
                .iter()
                .map(|&m| Member {
                    name: format!("M_phi={m}"),
                    label: format!("M_φ = {m} m³/(J s)"),
                    params: swept
                        .phase_mobilities
                        .iter()
                        .map(|&n| (n.to_string(), m))
                        .collect(),
                    value: Some(m),
                    model_substeps: None,
                })
                .collect())
        }
    }
}

/// The end time `--t-end`: `30tc` (capillary times) or seconds (`6.4e-10`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EndTime {
    /// In units of `t_c`.
    CapillaryTimes(f64),
    /// In seconds.
    Seconds(f64),
}

impl EndTime {
    /// Parse `30tc`, `30 tc` or `6.4e-10`; positive and finite.
    pub fn parse(text: &str) -> Result<Self, String> {
        let t = text.trim();
        let (number, tc) = match t.strip_suffix("tc") {
            Some(n) => (n.trim(), true),
            None => (t, false),
        };
        let v: f64 = number.parse().map_err(|_| {
            format!("--t-end `{text}`: not a number of seconds or of capillary times (`30tc`)")
        })?;
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("--t-end `{text}`: must be positive and finite"));
        }
        Ok(if tc {
            EndTime::CapillaryTimes(v)
        } else {
            EndTime::Seconds(v)
        })
    }

    /// In seconds, with `t_c` the capillary time.
    pub fn seconds(self, t_c: f64) -> f64 {
        match self {
            EndTime::CapillaryTimes(n) => n * t_c,
            EndTime::Seconds(s) => s,
        }
    }
}

/// The default end time of a study in capillary times: at the default resolution
/// short enough that the whole study finishes within an hour on a 2-core machine
/// (the figures say so), at the paper's the paper's 100 t_c.
pub fn default_capillary_times(kind: StudyKind, resolution: Resolution) -> f64 {
    match (resolution, kind) {
        (Resolution::Paper, _) => 100.0,
        // The flow study draws the base study's member: the same end time.
        (Resolution::Default, StudyKind::Base | StudyKind::FlowNearTj) => 100.0,
        (Resolution::Default, StudyKind::Hydrodynamic) => 30.0,
        (Resolution::Default, StudyKind::Diffusivity) => 10.0,
    }
}

/// The number of VTU frames of a member run to `t_end`: one per capillary time
/// (at least 10, at most 100), so that the frames at t/t_c = 1 and the late ones
/// exist for the field figures.
pub fn frame_count(t_end: f64, t_c: f64) -> u64 {
    ((t_end / t_c).round() as u64).clamp(10, 100)
}

/// The member's run configuration: `base` (TOML) with the member's parameters set
/// in `[params]`, `time.t_end` and `output.vtk_frames`; the text `onsager run
/// --config` reads back.
pub fn member_config(
    base: &str,
    member: &Member,
    t_end: f64,
    frames: u64,
) -> Result<String, PlanError> {
    let mut doc: toml::Table = base
        .parse()
        .map_err(|e| PlanError(format!("the base configuration: {e}")))?;
    let section = |doc: &mut toml::Table, name: &str| -> Result<toml::Table, PlanError> {
        match doc.remove(name) {
            None => Ok(toml::Table::new()),
            Some(toml::Value::Table(t)) => Ok(t),
            Some(_) => Err(PlanError(format!(
                "the base configuration's `{name}` is not a table"
            ))),
        }
    };
    let mut params = section(&mut doc, "params")?;
    for (name, value) in &member.params {
        params.insert(name.clone(), toml::Value::Float(*value));
    }
    doc.insert("params".into(), toml::Value::Table(params));
    let mut time = section(&mut doc, "time")?;
    time.insert("t_end".into(), toml::Value::Float(t_end));
    doc.insert("time".into(), toml::Value::Table(time));
    let mut output = section(&mut doc, "output")?;
    output.insert("vtk_frames".into(), toml::Value::Integer(frames as i64));
    doc.insert("output".into(), toml::Value::Table(output));
    if let Some(n) = member.model_substeps {
        let mut flow = section(&mut doc, "flow")?;
        flow.insert("model_substeps".into(), toml::Value::Integer(n.into()));
        doc.insert("flow".into(), toml::Value::Table(flow));
    }
    let text = toml::to_string(&doc).map_err(|e| PlanError(format!("{e}")))?;
    Ok(format!(
        "# onsager study member `{}` ({}): the base configuration with these [params], \
         t_end and frame count.\n{text}",
        member.name, member.label
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table1(name: &str) -> Option<f64> {
        match name {
            "R" => Some(8.31),
            "T" => Some(450.0),
            n if n.ends_with("_L") || n.ends_with("_V") => Some(2.67e-13),
            n if n.ends_with("_S") => Some(2.67e-16),
            "M_phiL" | "M_phiS" => Some(5.0),
            _ => None,
        }
    }

    #[test]
    fn diffusivity_members_keep_the_phase_ratios_and_give_d_equal_m_r_t() {
        let m = members(
            StudyKind::Diffusivity,
            &SweptParameters::DISSOLUTIVE_WETTING,
            &table1,
        )
        .unwrap();
        assert_eq!(m.len(), 6);
        for member in &m {
            let d = member.value.unwrap();
            let l = member.params["M_B_L"];
            assert!((l * 8.31 * 450.0 / d - 1.0).abs() < 1e-14, "{member:?}");
            assert!((member.params["M_C_S"] / l - 1e-3).abs() < 1e-15);
            assert_eq!(member.params["M_A_V"], l);
            assert_eq!(member.params.len(), 9);
        }
        // D_L = 1e-9 is the base set: M_x^L = 2.67e-13 to the 3 digits of Table 1.
        assert!((m[1].params["M_A_L"] / 2.67e-13 - 1.0).abs() < 2e-3);
    }

    #[test]
    fn a_missing_parameter_is_named() {
        let none = |_: &str| None;
        let e = members(
            StudyKind::Hydrodynamic,
            &SweptParameters::DISSOLUTIVE_WETTING,
            &none,
        )
        .unwrap_err();
        assert!(e.0.contains("`M_phiL`"), "{e}");
    }

    #[test]
    fn end_times_parse_or_say_why() {
        assert_eq!(EndTime::parse("30tc"), Ok(EndTime::CapillaryTimes(30.0)));
        assert_eq!(EndTime::parse(" 2.5 tc"), Ok(EndTime::CapillaryTimes(2.5)));
        assert_eq!(EndTime::parse("6.4e-10"), Ok(EndTime::Seconds(6.4e-10)));
        for bad in ["", "tc", "-1tc", "nan", "inf", "0", "3 t_c"] {
            assert!(EndTime::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(EndTime::CapillaryTimes(3.0).seconds(2.0), 6.0);
    }

    #[test]
    fn a_member_configuration_sets_params_time_and_frames_and_keeps_the_rest() {
        let base = "[time]\nt_end = 1.0\ncfl = 0.9\n[params]\nT = 400.0\n[flow]\ncfl = 0.25\n";
        let member = Member {
            name: "m".into(),
            label: "m".into(),
            params: [("M_phiL".to_string(), 0.25)].into_iter().collect(),
            value: Some(0.25),
            model_substeps: Some(7),
        };
        let text = member_config(base, &member, 2.0e-9, 40).unwrap();
        let doc: toml::Table = text.parse().unwrap();
        assert_eq!(doc["time"]["t_end"].as_float(), Some(2.0e-9));
        assert_eq!(doc["time"]["cfl"].as_float(), Some(0.9));
        assert_eq!(doc["params"]["T"].as_float(), Some(400.0));
        assert_eq!(doc["params"]["M_phiL"].as_float(), Some(0.25));
        assert_eq!(doc["output"]["vtk_frames"].as_integer(), Some(40));
        assert_eq!(doc["flow"]["cfl"].as_float(), Some(0.25));
        assert_eq!(doc["flow"]["model_substeps"].as_integer(), Some(7));
    }
}

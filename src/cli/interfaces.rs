//! `onsager interfaces <model>`: the all-phase common-tangent equilibrium, σ of
//! every pair of phases from relaxed 1D equilibrium profiles (eq. 25) with its
//! convergence study, and the estimates, angles and time scales of spec §7 that
//! the parameter roles allow. The roles (`V_m`, `liquid`, `eps2.L`, …) come from the
//! model's registry entry (the macro declares `V_m` of a substitutional law; a
//! registration adds the others) and `--param-map ROLE=NAME`, which overrides; an
//! estimate whose roles are not mapped is listed as not estimated, with the reason.

use std::fmt::Write;

use clap::Args;
use onsager_runtime::interface::{
    interfaces_report, InterfaceOptions, InterfaceReport, ParameterMap,
};

use super::eval::parse_assignment;
use super::{cli_error, find_model, CliError};
use crate::runtime::registry::ModelEntry;

/// Arguments of `onsager interfaces`.
#[derive(Args, Debug)]
pub struct InterfacesArgs {
    /// Model name (see `onsager models`); it needs a 1D form and a phase field.
    pub model: String,
    /// Override a model parameter (repeatable): `--param NAME=VALUE`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// The parameter (or, for `liquid`, `solid`, `vapor`, the phase) playing a role
    /// in the estimates (repeatable): `--param-map ROLE=NAME`; roles `V_m`, `R`, `T`,
    /// `M_phi`, `mu_L`, `liquid`, `solid`, `vapor`, `eps2.P`, `W.PQ`, `M_x.P`.
    #[arg(long = "param-map", value_name = "ROLE=NAME")]
    pub param_map: Vec<String>,
    /// Initial drop radius R0 for t_c, t_d and the Péclet numbers, m.
    #[arg(long, default_value_t = 10e-9)]
    pub drop_radius: f64,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Relaxation tolerance of the 1D profiles, relative to the bulk curvature
    /// (a fit uses at least 1e-9: near a wetting transition the relaxation's
    /// round-off floor was measured at 1e-10 to 4e-10).
    #[arg(long, default_value_t = 1e-10)]
    pub profile_tolerance: f64,
    /// Fit parameters to targets: `sigma.PQ=VALUE` (σ of the pair PQ, J/m²) and
    /// `delta.PQ=VALUE` (the §7 width estimate, m), comma-separated.
    #[arg(long, value_name = "TARGET=VALUE,...")]
    pub fit: Option<String>,
    /// The parameters the fit may change, comma-separated (with `--fit`).
    #[arg(long, value_name = "NAME,...")]
    pub free: Option<String>,
    /// Bounds of free parameters, `NAME=LOW:HIGH` (repeatable or comma-separated);
    /// by default a free parameter keeps its sign.
    #[arg(long, value_name = "NAME=LOW:HIGH")]
    pub bounds: Vec<String>,
    /// The fit converges when every target is met to this relative tolerance.
    #[arg(long, default_value_t = 1e-4)]
    pub tolerance: f64,
    /// Maximum accepted Levenberg–Marquardt steps of the fit.
    #[arg(long, default_value_t = 40)]
    pub max_iterations: usize,
    /// Write the fitted parameters (those differing from the model's defaults)
    /// as a `[params]` table to this file, only if the fit converged.
    #[arg(long, value_name = "FRAGMENT.toml")]
    pub write: Option<std::path::PathBuf>,
}

/// The interface report of a model.
pub fn run(models: &[ModelEntry], args: &InterfacesArgs) -> Result<String, CliError> {
    let entry = find_model(models, Some(&args.model))?;
    let new_1d = entry
        .new_1d
        .ok_or_else(|| cli_error!("model `{}` has no 1D form", entry.name))?;
    let mut model = new_1d();
    for p in &args.params {
        let (name, v) = parse_assignment(p, "--param")?;
        model
            .set_param(&name, v)
            .map_err(|e| cli_error!("--param {name}: {e}"))?;
    }
    if !(args.profile_tolerance > 0.0 && args.profile_tolerance < 1.0) {
        return Err(cli_error!(
            "--profile-tolerance must be in (0, 1), got {}",
            args.profile_tolerance
        ));
    }
    let mut opts = InterfaceOptions {
        drop_radius: args.drop_radius,
        params: parameter_map(entry, &args.param_map)?,
        ..InterfaceOptions::default()
    };
    opts.profile.tolerance = args.profile_tolerance;
    match (&args.fit, &args.free) {
        (Some(targets), Some(free)) => {
            let mut command = format!(
                "onsager interfaces {} --fit {targets} --free {free}",
                entry.name
            );
            for b in &args.bounds {
                command.push_str(&format!(" --bounds {b}"));
            }
            for p in &args.params {
                command.push_str(&format!(" --param {p}"));
            }
            let req = super::fit::FitRequest {
                targets,
                free,
                bounds: &args.bounds,
                tolerance: args.tolerance,
                max_iterations: args.max_iterations,
                write: args.write.as_deref(),
                json: args.json,
                command,
            };
            return super::fit::run_fit(entry, model, opts, &req);
        }
        (Some(_), None) => {
            return Err(cli_error!(
                "--fit needs --free NAME,NAME,… (the parameters to fit)"
            ))
        }
        (None, _) if args.free.is_some() || !args.bounds.is_empty() || args.write.is_some() => {
            return Err(cli_error!(
                "--free, --bounds and --write belong to a fit: give --fit TARGET=VALUE,…"
            ))
        }
        (None, _) => {}
    }
    let report = interfaces_report(model.as_ref(), &opts).map_err(|e| cli_error!("{e}"))?;
    if let Some(bad) = first_non_finite(&report) {
        return Err(cli_error!("the interface report has a non-finite {bad}"));
    }
    if args.json {
        let json = serde_json::to_string_pretty(&report).map_err(|e| cli_error!("{e}"))?;
        return Ok(format!("{json}\n"));
    }
    let mut out = String::new();
    let w = &mut out;
    writeln!(w, "# interfaces of {}", entry.name).unwrap();
    for (phase, x) in &report.equilibrium {
        let comp: Vec<String> = x.iter().map(|(k, v)| format!("{k} = {v:.6}")).collect();
        writeln!(w, "phase {phase}: {}", comp.join(", ")).unwrap();
    }
    for (pair, s) in &report.sigma {
        match report.sigma_estimate.get(pair) {
            Some(est) => writeln!(w, "σ_{pair} = {s:.6e} J/m² (estimate {est:.6e})").unwrap(),
            None => writeln!(w, "σ_{pair} = {s:.6e} J/m²").unwrap(),
        }
    }
    for (pair, why) in &report.sigma_failure {
        writeln!(w, "σ_{pair}: {why}").unwrap();
    }
    // How far each relaxed path leaves its binary edge: max over the finest
    // profile of the phases other than the pair (0 on the edge).
    for (pair, study) in &report.convergence {
        writeln!(
            w,
            "third phase in {pair}: max {:.3e}",
            study.third_phase_max
        )
        .unwrap();
    }
    write_angles(w, &report.angles);
    if let Some(tc) = report.t_c {
        writeln!(w, "t_c = {tc:.6e} s").unwrap();
    }
    if let Some(td) = report.t_d {
        writeln!(w, "t_d = {td:.6e} s").unwrap();
    }
    for (what, why) in &report.not_estimated {
        writeln!(w, "not estimated: {what}: {why}").unwrap();
    }
    Ok(out)
}

/// The roles of `entry`, then each `ROLE=NAME` of `flags` over them.
pub fn parameter_map(entry: &ModelEntry, flags: &[String]) -> Result<ParameterMap, CliError> {
    let mut map = ParameterMap::from_roles(entry.roles.iter().copied())
        .map_err(|e| cli_error!("model `{}`: its declared roles: {e}", entry.name))?;
    for flag in flags {
        let (role, name) = flag
            .split_once('=')
            .map(|(r, n)| (r.trim(), n.trim()))
            .filter(|(r, n)| !r.is_empty() && !n.is_empty())
            .ok_or_else(|| cli_error!("--param-map `{flag}` is not of the form ROLE=NAME"))?;
        map.set(role, name)
            .map_err(|e| cli_error!("--param-map {flag}: {e}"))?;
    }
    Ok(map)
}

/// The first non-finite number of the report (serde_json would print it as
/// `null`, indistinguishable from an absent angle).
pub(crate) fn first_non_finite(r: &InterfaceReport) -> Option<String> {
    let maps = [
        ("diffusion potential", &r.diffusion_potential),
        ("sigma", &r.sigma),
        ("sigma estimate", &r.sigma_estimate),
        ("delta estimate", &r.delta_estimate),
        ("diffusivity", &r.diffusivity),
        ("k_coeff", &r.k_coeff),
    ];
    let scalars = [
        ("grand potential", Some(r.grand_potential)),
        ("t_c", r.t_c),
        ("t_d", r.t_d),
    ];
    r.equilibrium
        .iter()
        .flat_map(|(phase, x)| {
            x.iter()
                .map(move |(k, v)| (format!("equilibrium {phase}.{k}"), *v))
        })
        .chain(
            maps.iter()
                .flat_map(|(what, m)| m.iter().map(move |(k, v)| (format!("{what} {k}"), *v))),
        )
        .chain(
            scalars
                .iter()
                .filter_map(|(what, v)| v.map(|v| (what.to_string(), v))),
        )
        .find(|(_, v)| !v.is_finite())
        .map(|(what, v)| format!("{what} = {v}"))
}

/// The Young and Neumann angles of a report, one line each, or why an angle is
/// undefined (shared by the plain report and the fit's).
pub(crate) fn write_angles(w: &mut String, a: &onsager_runtime::interface::Angles) {
    for (name, v) in [
        ("young", a.young),
        ("neumann_L", a.neumann_L),
        ("neumann_S", a.neumann_S),
        ("neumann_V", a.neumann_V),
    ] {
        match v {
            Some(deg) => writeln!(w, "θ_{name} = {deg:.3}°").unwrap(),
            None => writeln!(
                w,
                "θ_{name}: none ({})",
                a.reason
                    .get(name)
                    .map(String::as_str)
                    .unwrap_or("σ missing")
            )
            .unwrap(),
        }
    }
}

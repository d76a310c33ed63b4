//! `onsager interfaces <model> --fit TARGETS --free NAMES [--bounds …] [--write
//! FILE.toml]`: the model's parameters fitted to target interface energies
//! (`sigma.PQ`) and §7 widths (`delta.PQ`) by Levenberg–Marquardt on the
//! envelope-theorem sensitivities (`runtime::interface::fit`, the derivatives of
//! the energy from the model's `model!` body through `crate::sensitivity`),
//! then the whole interface report at the fitted parameters. The fitted set is
//! written, only after the fit converged, as a `[params]` table that a run
//! configuration without one accepts when appended (`onsager run --config`).

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

use onsager_runtime::interface::{
    fit, interfaces_report, FitOptions, FitResult, InterfaceOptions, InterfaceReport, Quantity,
    Target,
};
use onsager_runtime::Model;

use super::eval::parse_assignment;
use super::{cli_error, CliError};
use crate::runtime::registry::ModelEntry;
use crate::sensitivity::{energy_parameter_names, InterpretedSensitivity};

/// What `--fit … --json` prints: the interface report at the fitted parameters
/// (the keys of the plain `--json`), every model parameter, and the fit.
#[derive(serde::Serialize)]
pub struct FitOutput {
    /// The interface report at the fitted parameters.
    #[serde(flatten)]
    pub report: InterfaceReport,
    /// Every parameter of the model after the fit, by name.
    pub parameters: BTreeMap<String, f64>,
    /// Pair → max of the third phases along its finest profile.
    pub third_phase_max: BTreeMap<String, f64>,
    /// The fit itself.
    pub fit: FitSummary,
}

/// One free parameter of a fit.
#[derive(serde::Serialize)]
pub struct FreeParameter {
    /// Its value before the fit.
    pub initial: f64,
    /// Its fitted value.
    pub fitted: f64,
    /// Lower bound (`null`: none).
    pub low: Option<f64>,
    /// Upper bound (`null`: none).
    pub high: Option<f64>,
}

/// One target of a fit.
#[derive(serde::Serialize)]
pub struct TargetOutcome {
    /// The value asked for.
    pub target: f64,
    /// The value reached.
    pub achieved: f64,
    /// `(achieved − target)/target`.
    pub relative_residual: f64,
}

/// The fit's parameters, targets and iteration counts.
#[derive(serde::Serialize)]
pub struct FitSummary {
    /// Free parameter → values.
    pub free: BTreeMap<String, FreeParameter>,
    /// Target (`sigma.LS`, `delta.LV`) → values.
    pub targets: BTreeMap<String, TargetOutcome>,
    /// Largest |relative residual|.
    pub residual: f64,
    /// The tolerance it was held to.
    pub tolerance: f64,
    /// The relaxation tolerance of its profiles.
    pub profile_tolerance: f64,
    /// Accepted Levenberg–Marquardt steps.
    pub iterations: usize,
    /// Evaluations of σ and its sensitivities.
    pub evaluations: usize,
}

/// The relaxation tolerance of a fit's profiles (relative to the bulk curvature).
pub const PROFILE_TOLERANCE: f64 = 1e-9;

/// `sigma.LS=2.06,delta.LV=1.1e-9` → targets.
pub fn parse_targets(text: &str) -> Result<Vec<Target>, CliError> {
    let mut targets: Vec<Target> = Vec::new();
    for item in text.split(',').filter(|s| !s.trim().is_empty()) {
        let (key, value) = parse_assignment(item, "--fit target")?;
        let (quantity, pair) = match key.split_once('.') {
            Some(("sigma", pair)) if !pair.is_empty() => (Quantity::Sigma, pair),
            Some(("delta", pair)) if !pair.is_empty() => (Quantity::Delta, pair),
            Some(_) | None => {
                return Err(cli_error!(
                    "unknown --fit target `{key}`; the targets are sigma.PQ (σ of the pair PQ from its \
                     1D profiles) and delta.PQ (the width estimate 2 sqrt(V_m (eps_P² + eps_Q²) / W_PQ)), \
                     PQ two phase names in alphabetical order"
                ))
            }
        };
        let t = Target {
            quantity,
            pair: pair.to_string(),
            value,
        };
        if targets.iter().any(|o| o.key() == t.key()) {
            return Err(cli_error!("--fit target `{key}` is given twice"));
        }
        if value <= 0.0 {
            return Err(cli_error!(
                "--fit target `{key}` must be positive, got {value}"
            ));
        }
        targets.push(t);
    }
    if targets.is_empty() {
        return Err(cli_error!("--fit needs at least one target NAME=VALUE"));
    }
    Ok(targets)
}

/// The free parameters with their bounds: `--bounds NAME=LO:HI` where given,
/// else the parameter keeps its sign (at least 1e-6 of its initial magnitude:
/// barriers and gradient coefficients stay positive) or, at 0, is unbounded.
pub fn free_parameters(
    model: &dyn Model<1>,
    source: &str,
    free: &str,
    bounds: &[String],
) -> Result<Vec<(String, f64, f64)>, CliError> {
    let info = model.info();
    let all: Vec<&str> = info.params.iter().map(|p| p.name).collect();
    let energy = energy_parameter_names(source).map_err(|e| cli_error!("{e}"))?;
    let mut out: Vec<(String, f64, f64)> = Vec::new();
    for name in free.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let v = model.param(name).ok_or_else(|| {
            cli_error!(
                "--free: unknown parameter `{name}`; the model's parameters are {}",
                all.join(", ")
            )
        })?;
        if !energy.iter().any(|e| e == name) {
            return Err(cli_error!(
                "--free: `{name}` does not enter the energy density, so σ does not depend on it; \
                 the energy's parameters are {}",
                energy.join(", ")
            ));
        }
        if out.iter().any(|(n, _, _)| n == name) {
            return Err(cli_error!("--free: `{name}` is given twice"));
        }
        let (lo, hi) = if v > 0.0 {
            (1e-6 * v, f64::INFINITY)
        } else if v < 0.0 {
            (f64::NEG_INFINITY, 1e-6 * v)
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        };
        out.push((name.to_string(), lo, hi));
    }
    if out.is_empty() {
        return Err(cli_error!(
            "--fit needs --free NAME,NAME,… (the parameters to fit)"
        ));
    }
    for b in bounds
        .iter()
        .flat_map(|b| b.split(','))
        .filter(|s| !s.trim().is_empty())
    {
        let (name, range) = b
            .split_once('=')
            .map(|(n, r)| (n.trim(), r.trim()))
            .ok_or_else(|| cli_error!("--bounds `{b}` is not of the form NAME=LOW:HIGH"))?;
        let (lo, hi) = range
            .split_once(':')
            .ok_or_else(|| cli_error!("--bounds `{b}` is not of the form NAME=LOW:HIGH"))?;
        let number = |s: &str| -> Result<f64, CliError> {
            let v: f64 = s
                .trim()
                .parse()
                .map_err(|_| cli_error!("--bounds `{name}`: `{}` is not a number", s.trim()))?;
            if v.is_nan() {
                return Err(cli_error!("--bounds `{name}`: NaN is not a bound"));
            }
            Ok(v)
        };
        let (lo, hi) = (number(lo)?, number(hi)?);
        if lo > hi {
            return Err(cli_error!(
                "--bounds `{name}`: the low bound {lo} exceeds the high bound {hi}"
            ));
        }
        let slot = out.iter_mut().find(|(n, _, _)| n == name).ok_or_else(|| {
            cli_error!("--bounds `{name}`: not a free parameter (give it in --free)")
        })?;
        let v = model.param(name).expect("a free parameter");
        if !(v >= lo && v <= hi) {
            return Err(cli_error!(
                "--bounds `{name}`: its value {v:e} is outside [{lo:e}, {hi:e}]"
            ));
        }
        slot.1 = lo;
        slot.2 = hi;
    }
    Ok(out)
}

/// The arguments of a fit, parsed by `interfaces`.
pub struct FitRequest<'a> {
    /// `--fit`.
    pub targets: &'a str,
    /// `--free`.
    pub free: &'a str,
    /// `--bounds`.
    pub bounds: &'a [String],
    /// `--tolerance`.
    pub tolerance: f64,
    /// `--max-iterations`.
    pub max_iterations: usize,
    /// `--write`.
    pub write: Option<&'a Path>,
    /// `--json`.
    pub json: bool,
    /// The command line, for the fragment's header.
    pub command: String,
}

/// Fit, report, and (after success only) write the fragment.
pub fn run_fit(
    entry: &ModelEntry,
    mut model: Box<dyn Model<1>>,
    opts: InterfaceOptions,
    req: &FitRequest,
) -> Result<String, CliError> {
    // The profiles of a fit relax to at least 1e-9 of the bulk curvature instead
    // of the plain command's default 1e-10: at the barriers a fit visits (W_LSV
    // ~ 4e6 J/mol) the implicit relaxation was measured stagnating at 1.0e-10 to
    // 4.3e-10, its round-off floor there; σ, stationary in φ, moves by
    // O(residual²).
    let mut opts = opts;
    opts.profile.tolerance = opts.profile.tolerance.max(PROFILE_TOLERANCE);
    let targets = parse_targets(req.targets)?;
    let free = free_parameters(model.as_ref(), entry.source, req.free, req.bounds)?;
    let names: Vec<String> = free.iter().map(|f| f.0.clone()).collect();
    let mut sens =
        InterpretedSensitivity::new(entry.source, &names).map_err(|e| cli_error!("{e}"))?;
    let defaults: BTreeMap<String, f64> = model
        .info()
        .params
        .iter()
        .map(|p| (p.name.to_string(), p.default))
        .collect();
    let fit_opts = FitOptions {
        targets: targets.clone(),
        free: free.clone(),
        tolerance: req.tolerance,
        max_iterations: req.max_iterations,
        interface: opts.clone(),
        progress: Some(log_step),
    };
    let result: FitResult =
        fit(model.as_mut(), &mut sens, &fit_opts).map_err(|e| cli_error!("{e}"))?;
    let report = interfaces_report(model.as_ref(), &opts).map_err(|e| cli_error!("{e}"))?;
    let parameters: BTreeMap<String, f64> = model
        .info()
        .params
        .iter()
        .map(|p| (p.name.to_string(), model.param(p.name).expect("declared")))
        .collect();
    let summary = FitSummary {
        free: result
            .parameters
            .iter()
            .zip(&free)
            .map(|((n, a, b), (_, lo, hi))| {
                (
                    n.clone(),
                    FreeParameter {
                        initial: *a,
                        fitted: *b,
                        low: lo.is_finite().then_some(*lo),
                        high: hi.is_finite().then_some(*hi),
                    },
                )
            })
            .collect(),
        targets: targets
            .iter()
            .zip(&result.achieved)
            .zip(&result.relative_residual)
            .map(|((t, a), r)| {
                (
                    t.key(),
                    TargetOutcome {
                        target: t.value,
                        achieved: *a,
                        relative_residual: *r,
                    },
                )
            })
            .collect(),
        residual: result
            .relative_residual
            .iter()
            .fold(0.0_f64, |m, v| m.max(v.abs())),
        tolerance: req.tolerance,
        profile_tolerance: opts.profile.tolerance,
        iterations: result.iterations,
        evaluations: result.evaluations,
    };
    let third_phase_max = report
        .convergence
        .iter()
        .map(|(k, s)| (k.clone(), s.third_phase_max))
        .collect();
    let out = FitOutput {
        report,
        parameters,
        third_phase_max,
        fit: summary,
    };
    if let Some(bad) = super::interfaces::first_non_finite(&out.report) {
        return Err(cli_error!(
            "the interface report at the fitted parameters has a non-finite {bad}"
        ));
    }
    let text = if req.json {
        let json = serde_json::to_string_pretty(&out).map_err(|e| cli_error!("{e}"))?;
        format!("{json}\n")
    } else {
        summary_text(entry, &out)
    };
    if let Some(path) = req.write {
        let changed: Vec<(&String, f64)> = out
            .parameters
            .iter()
            .filter(|(n, v)| defaults.get(*n) != Some(*v))
            .map(|(n, v)| (n, *v))
            .collect();
        write_fragment(path, &req.command, &out.fit, &changed)?;
    }
    Ok(text)
}

/// One line on stderr per evaluation of the fit.
fn log_step(evaluation: usize, p: &[f64], r: &[f64], accepted: bool) {
    let p: Vec<String> = p.iter().map(|v| format!("{v:.6e}")).collect();
    let r: Vec<String> = r.iter().map(|v| format!("{v:+.2e}")).collect();
    let verdict = match (r.is_empty(), accepted) {
        (true, _) => "failed",
        (false, true) => "accepted",
        (false, false) => "refused",
    };
    eprintln!(
        "fit: evaluation {evaluation}: parameters [{}], relative residuals [{}], {verdict}",
        p.join(", "),
        r.join(", ")
    );
}

fn summary_text(entry: &ModelEntry, out: &FitOutput) -> String {
    let mut s = String::new();
    let w = &mut s;
    let f = &out.fit;
    writeln!(
        w,
        "# fit of {}: {} steps, {} evaluations, largest relative residual {:.3e} (tolerance {:e})",
        entry.name, f.iterations, f.evaluations, f.residual, f.tolerance
    )
    .unwrap();
    for (n, p) in &f.free {
        writeln!(w, "{n} = {:.9e} (from {:.6e})", p.fitted, p.initial).unwrap();
    }
    for (k, t) in &f.targets {
        writeln!(
            w,
            "{k} = {:.6e} (target {:e}, relative {:+.2e})",
            t.achieved, t.target, t.relative_residual
        )
        .unwrap();
    }
    let r = &out.report;
    for (pair, sigma) in &r.sigma {
        let third = out.third_phase_max.get(pair).copied().unwrap_or(f64::NAN);
        let delta = r
            .delta_estimate
            .get(pair)
            .map_or("–".to_string(), |d| format!("{d:.4e} m"));
        writeln!(
            w,
            "σ_{pair} = {sigma:.6e} J/m², width estimate {delta}, third phase max {third:.4}"
        )
        .unwrap();
    }
    super::interfaces::write_angles(w, &r.angles);
    s
}

/// The `[params]` table of the fitted set, through a temporary file renamed into
/// place.
fn write_fragment(
    path: &Path,
    command: &str,
    fit: &FitSummary,
    params: &[(&String, f64)],
) -> Result<(), CliError> {
    let mut s = String::new();
    writeln!(s, "# Fitted by `{command}`.").unwrap();
    for (k, t) in &fit.targets {
        writeln!(
            s,
            "# {k}: target {:e}, achieved {:.6e} (relative {:+.2e})",
            t.target, t.achieved, t.relative_residual
        )
        .unwrap();
    }
    writeln!(
        s,
        "# Append to a run configuration without a [params] table (onsager run --config)."
    )
    .unwrap();
    writeln!(s, "[params]").unwrap();
    for (n, v) in params {
        writeln!(s, "{n} = {v:e}").unwrap();
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| cli_error!("--write `{}` names no file", path.display()))?;
    let tmp = dir.join(format!(".{}.tmp", name.to_string_lossy()));
    std::fs::write(&tmp, s).map_err(|e| cli_error!("--write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        cli_error!("--write {}: {e}", path.display())
    })
}

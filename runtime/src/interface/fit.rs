//! Model parameters fitted to target interface energies and widths by
//! Levenberg–Marquardt on the envelope-theorem sensitivities: with relative
//! residuals `r_i = (y_i(p) − t_i)/t_i` and `J_ik = (∂y_i/∂p_k)/t_i`, each step
//! solves
//!
//! ```text
//! (JᵀJ + λ diag(JᵀJ)) δp = −Jᵀ r
//! ```
//!
//! (Marquardt's scaling, invariant under rescaling a parameter), projects
//! `p + δp` on the bounds, and is accepted when `½|r|²` falls (λ ÷ 3) or refused
//! (λ × 4). The quantities are σ of a pair from its relaxed 1D profiles
//! (Richardson-extrapolated, as `onsager interfaces` reports it; its derivative
//! from [`super::sensitivity`]) and the width estimate of spec §7,
//! `δ_ij = 2 sqrt(V_m (eps_i² + eps_j²) / W_ij)`, differentiated in closed form.
//!
//! A target set a free third phase cannot reach is refused before iterating:
//! a layer of phase k between i and j costs `σ_ik + σ_kj`, so the minimal path
//! never has `σ_ij > σ_ik + σ_kj`. A fit that stops short of the tolerance is an
//! error naming the residual, never a silent best effort.

use std::fmt;

use super::equilibrium::solve_equilibrium;
use super::estimates::InterfaceOptions;
use super::sensitivity::{equilibrium_sensitivity, sigma_sensitivity, EnergySensitivity};
use super::InterfaceError;
use crate::model::Model;

/// What a target fixes.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Quantity {
    /// σ of the pair from its relaxed profiles (J/m² for the reference model).
    Sigma,
    /// The §7 width estimate `2 sqrt(V_m (eps_i² + eps_j²) / W_ij)` (m).
    Delta,
}

/// One target: a quantity of a pair and its value.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// The quantity.
    pub quantity: Quantity,
    /// The pair, its two phase names in alphabetical order (`LS`).
    pub pair: String,
    /// The value to reach (non-zero).
    pub value: f64,
}

impl Target {
    /// `sigma.LS`, `delta.LV`.
    pub fn key(&self) -> String {
        match self.quantity {
            Quantity::Sigma => format!("sigma.{}", self.pair),
            Quantity::Delta => format!("delta.{}", self.pair),
        }
    }
}

/// A progress log: the evaluation count, the trial parameters, the relative
/// residuals (empty if the evaluation failed) and whether the step was accepted.
pub type FitProgress = fn(usize, &[f64], &[f64], bool);

/// Options of [`fit`].
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// The targets.
    pub targets: Vec<Target>,
    /// The free parameters with their bounds `(name, low, high)`.
    pub free: Vec<(String, f64, f64)>,
    /// Converged when every |relative residual| is at most this.
    pub tolerance: f64,
    /// Maximum accepted steps.
    pub max_iterations: usize,
    /// The equilibrium, profile and parameter-role options of every evaluation.
    pub interface: InterfaceOptions,
    /// Called after every evaluation with the evaluation count, the trial
    /// parameters, the relative residuals (empty if the evaluation failed) and
    /// whether the step was accepted (a progress log).
    pub progress: Option<FitProgress>,
}

/// A converged fit.
#[derive(Clone, Debug, PartialEq)]
pub struct FitResult {
    /// `(name, initial, fitted)` of every free parameter.
    pub parameters: Vec<(String, f64, f64)>,
    /// The achieved value of every target, in target order.
    pub achieved: Vec<f64>,
    /// `(achieved − target)/target`, in target order.
    pub relative_residual: Vec<f64>,
    /// Accepted steps.
    pub iterations: usize,
    /// Evaluations of the quantities (accepted and refused trial points).
    pub evaluations: usize,
}

/// Why a fit gave no parameter set.
#[derive(Clone, Debug, PartialEq)]
pub enum FitError {
    /// A target, free parameter or bound is malformed.
    BadInput(String),
    /// No parameter set reaches the targets (why).
    Unreachable(String),
    /// The iteration did not converge (why).
    Diverged(String),
    /// The interface tool failed at the starting parameters.
    Interface(InterfaceError),
}

impl fmt::Display for FitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitError::BadInput(m) => write!(f, "{m}"),
            FitError::Unreachable(m) => write!(f, "the targets are unreachable: {m}"),
            FitError::Diverged(m) => write!(f, "the fit did not converge: {m}"),
            FitError::Interface(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for FitError {}

/// The target values' contradiction with the triangle bound of a free third
/// phase, if any: `σ_ij ≤ σ_ik + σ_kj` for every phase k other than i and j.
pub fn triangle_violation(targets: &[Target], phases: &[String]) -> Option<String> {
    let sigma = |a: &str, b: &str| {
        let pair = pair_name(a, b);
        targets
            .iter()
            .find(|t| t.quantity == Quantity::Sigma && t.pair == pair)
            .map(|t| t.value)
    };
    for (i, a) in phases.iter().enumerate() {
        for b in &phases[i + 1..] {
            for k in phases.iter().filter(|k| *k != a && *k != b) {
                if let (Some(ab), Some(ak), Some(kb)) = (sigma(a, b), sigma(a, k), sigma(k, b)) {
                    if ab > ak + kb {
                        return Some(format!(
                            "σ_{} = {ab} > σ_{} + σ_{} = {}: a layer of {k} between {a} and {b} costs \
                             σ_{} + σ_{}, so with {k} free in the {} interface no parameter set gives a larger σ_{}",
                            pair_name(a, b), pair_name(a, k), pair_name(k, b), ak + kb,
                            pair_name(a, k), pair_name(k, b), pair_name(a, b), pair_name(a, b)
                        ));
                    }
                }
            }
        }
    }
    None
}

fn pair_name(a: &str, b: &str) -> String {
    let mut v = [a, b];
    v.sort_unstable();
    v.concat()
}

/// The targets' values and their derivatives with respect to the free
/// parameters at the model's current parameters.
struct Evaluation {
    values: Vec<f64>,
    jacobian: Vec<Vec<f64>>,
}

fn lookup<'a>(table: &'a [(String, String)], key: &str) -> Option<&'a str> {
    table
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.as_str())
}

/// The parameter names of `δ_ij`: `(V_m, eps_i², eps_j², W_ij)`.
fn delta_roles(
    opts: &InterfaceOptions,
    pair: &str,
    a: &str,
    b: &str,
) -> Result<[String; 4], FitError> {
    let pm = &opts.params;
    let need = |v: Option<&str>, role: String| {
        v.filter(|s| !s.is_empty())
            .map(str::to_string)
            .ok_or_else(|| {
                FitError::BadInput(format!(
                    "delta.{pair} needs the role `{role}` mapped (--param-map {role}=NAME)"
                ))
            })
    };
    Ok([
        need(Some(pm.molar_volume.as_str()), "V_m".into())?,
        need(lookup(&pm.gradient_coefficients, a), format!("eps2.{a}"))?,
        need(lookup(&pm.gradient_coefficients, b), format!("eps2.{b}"))?,
        need(lookup(&pm.barriers, pair), format!("W.{pair}"))?,
    ])
}

fn evaluate(
    model: &dyn Model<1>,
    sens: &mut dyn EnergySensitivity,
    targets: &[Target],
    pairs: &[(String, String, String)],
    opts: &InterfaceOptions,
) -> Result<Evaluation, FitError> {
    sens.bind(model).map_err(FitError::Interface)?;
    let free: Vec<String> = sens.parameters().to_vec();
    let eq = solve_equilibrium(model, &opts.equilibrium).map_err(FitError::Interface)?;
    let needs_sigma = targets.iter().any(|t| t.quantity == Quantity::Sigma);
    let eq_sens = if needs_sigma {
        Some(equilibrium_sensitivity(model, &eq, sens).map_err(FitError::Interface)?)
    } else {
        None
    };
    let mut values = Vec::with_capacity(targets.len());
    let mut jacobian = Vec::with_capacity(targets.len());
    for t in targets {
        let (_, a, b) = pairs
            .iter()
            .find(|(p, _, _)| *p == t.pair)
            .expect("every target's pair was resolved");
        match t.quantity {
            Quantity::Sigma => {
                let s = sigma_sensitivity(
                    model,
                    &eq,
                    eq_sens.as_ref().expect("σ targets"),
                    a,
                    b,
                    &opts.profile,
                    sens,
                )
                .map_err(FitError::Interface)?;
                values.push(s.study.sigma);
                jacobian.push(s.derivative);
            }
            Quantity::Delta => {
                let [vm, ea, eb, w] = delta_roles(opts, &t.pair, a, b)?;
                let get = |n: &str| {
                    model.param(n).ok_or_else(|| {
                        FitError::BadInput(format!(
                            "the model has no parameter `{n}` (delta.{})",
                            t.pair
                        ))
                    })
                };
                let (v_m, e, w_v) = (get(&vm)?, get(&ea)? + get(&eb)?, get(&w)?);
                let delta = 2.0 * (v_m * e / w_v).sqrt();
                let row = free
                    .iter()
                    .map(|p| {
                        let mut d = 0.0;
                        if *p == vm {
                            d += delta / (2.0 * v_m);
                        }
                        if *p == ea {
                            d += delta / (2.0 * e);
                        }
                        if *p == eb {
                            d += delta / (2.0 * e);
                        }
                        if *p == w {
                            d -= delta / (2.0 * w_v);
                        }
                        d
                    })
                    .collect();
                values.push(delta);
                jacobian.push(row);
            }
        }
    }
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(FitError::Diverged(format!(
            "a target quantity is not finite ({v})"
        )));
    }
    Ok(Evaluation { values, jacobian })
}

fn set_all(model: &mut dyn Model<1>, names: &[String], p: &[f64]) -> Result<(), FitError> {
    for (n, &v) in names.iter().zip(p) {
        model
            .set_param(n, v)
            .map_err(|e| FitError::Diverged(format!("parameter `{n}` = {v:e}: {e}")))?;
    }
    Ok(())
}

/// Fit the free parameters of `opts` so that every target is met to
/// `opts.tolerance` (relative). `sens` must list exactly the free parameters,
/// in order. On success the model holds the fitted values; on failure it holds
/// the initial ones.
pub fn fit(
    model: &mut dyn Model<1>,
    sens: &mut dyn EnergySensitivity,
    opts: &FitOptions,
) -> Result<FitResult, FitError> {
    let names: Vec<String> = opts.free.iter().map(|f| f.0.clone()).collect();
    if names.is_empty() || opts.targets.is_empty() {
        return Err(FitError::BadInput(
            "a fit needs at least one target and one free parameter".into(),
        ));
    }
    if sens.parameters() != names.as_slice() {
        return Err(FitError::BadInput(
            "the sensitivities are not those of the free parameters".into(),
        ));
    }
    if !(opts.tolerance > 0.0 && opts.tolerance.is_finite()) {
        return Err(FitError::BadInput(format!(
            "the tolerance must be positive, got {}",
            opts.tolerance
        )));
    }
    let phases: Vec<String> = super::Layout::of(&*model)
        .map_err(FitError::Interface)?
        .phases
        .iter()
        .map(|p| p.name.clone())
        .collect();
    // Resolve every pair to two phases of the model.
    let mut pairs: Vec<(String, String, String)> = Vec::new();
    for t in &opts.targets {
        if !(t.value.is_finite() && t.value > 0.0) {
            return Err(FitError::BadInput(format!(
                "target {} must be a positive number, got {}",
                t.key(),
                t.value
            )));
        }
        let found = phases.iter().enumerate().find_map(|(i, a)| {
            phases[i + 1..]
                .iter()
                .find(|b| pair_name(a, b) == t.pair)
                .map(|b| (t.pair.clone(), a.clone(), b.clone()))
        });
        match found {
            Some(p) => pairs.push(p),
            None => {
                return Err(FitError::BadInput(format!(
                    "target {}: `{}` is not a pair of the model's phases ({}), written in alphabetical order",
                    t.key(),
                    t.pair,
                    phases.join(", ")
                )))
            }
        }
    }
    if let Some(why) = triangle_violation(&opts.targets, &phases) {
        return Err(FitError::Unreachable(why));
    }
    let mut p0 = Vec::with_capacity(names.len());
    for (n, lo, hi) in &opts.free {
        let v = model
            .param(n)
            .ok_or_else(|| FitError::BadInput(format!("the model has no parameter `{n}`")))?;
        let inside = lo <= hi && v >= *lo && v <= *hi;
        if !inside {
            return Err(FitError::BadInput(format!(
                "parameter `{n}` = {v:e} is outside its bounds [{lo:e}, {hi:e}]"
            )));
        }
        p0.push(v);
    }
    let t: Vec<f64> = opts.targets.iter().map(|t| t.value).collect();
    let residual = |e: &Evaluation| -> Vec<f64> {
        e.values.iter().zip(&t).map(|(y, t)| (y - t) / t).collect()
    };
    let cost = |r: &[f64]| 0.5 * r.iter().map(|v| v * v).sum::<f64>();
    let max_abs = |r: &[f64]| r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let restore = |model: &mut dyn Model<1>| {
        let _ = set_all(model, &names, &p0);
    };

    let mut p = p0.clone();
    let mut current = evaluate(&*model, sens, &opts.targets, &pairs, &opts.interface)?;
    let mut r = residual(&current);
    let mut evaluations = 1;
    let mut iterations = 0;
    let mut lambda = 1e-3;
    let nfree = names.len();
    loop {
        if max_abs(&r) <= opts.tolerance {
            return Ok(FitResult {
                parameters: names
                    .iter()
                    .zip(&p0)
                    .zip(&p)
                    .map(|((n, a), b)| (n.clone(), *a, *b))
                    .collect(),
                achieved: current.values,
                relative_residual: r,
                iterations,
                evaluations,
            });
        }
        if iterations >= opts.max_iterations {
            restore(model);
            return Err(FitError::Diverged(format!(
                "{iterations} steps without reaching the tolerance {:e}: largest relative residual {:.3e}",
                opts.tolerance,
                max_abs(&r)
            )));
        }
        // J scaled by the targets; normal equations.
        let j: Vec<Vec<f64>> = current
            .jacobian
            .iter()
            .zip(&t)
            .map(|(row, t)| row.iter().map(|d| d / t).collect())
            .collect();
        let mut a = vec![0.0; nfree * nfree];
        let mut g = vec![0.0; nfree];
        for (row, ri) in j.iter().zip(&r) {
            for k in 0..nfree {
                g[k] += row[k] * ri;
                for l in 0..nfree {
                    a[k * nfree + l] += row[k] * row[l];
                }
            }
        }
        let c0 = cost(&r);
        let mut accepted = false;
        let mut stalled = false;
        let mut last_failure = String::new();
        while lambda <= 1e6 {
            let mut m = a.clone();
            for k in 0..nfree {
                let d = a[k * nfree + k];
                m[k * nfree + k] += lambda * if d > 0.0 { d } else { 1.0 };
            }
            let mut step: Vec<f64> = g.iter().map(|v| -v).collect();
            if !super::solve_dense(&mut m, &mut step, nfree) {
                lambda *= 4.0;
                continue;
            }
            let trial: Vec<f64> = p
                .iter()
                .zip(&step)
                .zip(&opts.free)
                .map(|((v, s), (_, lo, hi))| (v + s).clamp(*lo, *hi))
                .collect();
            if trial == p {
                break;
            }
            evaluations += 1;
            let outcome = set_all(model, &names, &trial)
                .and_then(|()| evaluate(&*model, sens, &opts.targets, &pairs, &opts.interface));
            match outcome {
                Ok(e) => {
                    let rt = residual(&e);
                    if let Some(log) = opts.progress {
                        log(evaluations, &trial, &rt, cost(&rt) < c0);
                    }
                    if cost(&rt) < c0 {
                        // A step that no longer lowers the cost measurably: a
                        // least-squares minimum, at a residual above the tolerance
                        // unless the loop's test below finds it met.
                        stalled = c0 - cost(&rt) <= 1e-9 * c0;
                        p = trial;
                        current = e;
                        r = rt;
                        lambda = (lambda / 3.0).max(1e-12);
                        accepted = true;
                        break;
                    }
                    lambda *= 4.0;
                }
                Err(e) => {
                    if let Some(log) = opts.progress {
                        log(evaluations, &trial, &[], false);
                    }
                    last_failure = format!(" (last refused trial point: {e})");
                    lambda *= 4.0;
                }
            }
        }
        if stalled && max_abs(&r) > opts.tolerance {
            accepted = false;
        }
        if !accepted {
            set_all(model, &names, &p)?;
            let at_bounds: Vec<&str> = opts
                .free
                .iter()
                .zip(&p)
                .filter(|((_, lo, hi), v)| **v == *lo || **v == *hi)
                .map(|((n, _, _), _)| n.as_str())
                .collect();
            let achieved: Vec<String> = opts
                .targets
                .iter()
                .zip(&current.values)
                .map(|(t, v)| format!("{} = {v:.6e} (target {:e})", t.key(), t.value))
                .collect();
            let bounds = if at_bounds.is_empty() {
                String::new()
            } else {
                format!("; at their bounds: {}", at_bounds.join(", "))
            };
            restore(model);
            return Err(FitError::Unreachable(format!(
                "with the free parameters {} the least-squares iteration stops at largest relative residual \
                 {:.3e} > tolerance {:e}: {}{bounds}{last_failure}",
                names.join(", "),
                max_abs(&r),
                opts.tolerance,
                achieved.join(", ")
            )));
        }
        iterations += 1;
    }
}

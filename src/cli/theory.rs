//! `onsager theory`: the sharp-interface theories of spec §9 — Cox's `g(ψ, λ)`,
//! its inverse `θ_d(Ca; θ_e, λ, ξ)` with the Hoffman–Voinov–Tanner limit, and the
//! Huh–Scriven creeping flow on a substrate depressed by β (coefficients, interface
//! speeds, and where the interface's radial speed changes sign). Angles are degrees
//! at this interface, radians inside.

use std::fmt::Write;

use clap::{Args, Subcommand};
use onsager_runtime::analysis::theory::{
    cox_g, cox_theta_d, hvt_theta_d, sign_change_alpha1, Frame, HuhScriven,
};
use serde_json::{json, Value};

use super::{cli_error, CliError};

/// Arguments of `onsager theory`.
#[derive(Args, Debug)]
pub struct TheoryArgs {
    /// Which theory.
    #[command(subcommand)]
    pub theory: Theory,
}

/// The theories.
#[derive(Subcommand, Debug)]
pub enum Theory {
    /// Cox (1986): g(ψ, λ) and, with --theta-e --xi --ca, θ_d per Ca.
    Cox(CoxArgs),
    /// Huh–Scriven creeping flow in two wedges on a substrate depressed by β.
    HuhScriven(HuhScrivenArgs),
}

/// Arguments of `onsager theory cox`.
#[derive(Args, Debug)]
pub struct CoxArgs {
    /// Viscosity ratio λ = μ₂/μ₁ (outer over spreading fluid), ≥ 0.
    #[arg(long, allow_negative_numbers = true)]
    pub lambda: f64,
    /// Angles ψ for g(ψ, λ), degrees, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        allow_negative_numbers = true
    )]
    pub theta: Vec<f64>,
    /// Static angle θ_e, degrees (with --xi and --ca).
    #[arg(long, allow_negative_numbers = true)]
    pub theta_e: Option<f64>,
    /// Length-scale ratio ξ in (0, 1) (with --theta-e and --ca).
    #[arg(long, allow_negative_numbers = true)]
    pub xi: Option<f64>,
    /// Capillary numbers, comma-separated (with --theta-e and --xi).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub ca: Vec<f64>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `onsager theory huh-scriven`.
#[derive(Args, Debug)]
pub struct HuhScrivenArgs {
    /// Angle of fluid 1 from the interface to the horizontal, degrees.
    #[arg(long, allow_negative_numbers = true)]
    pub alpha1: f64,
    /// Angle of fluid 2 from the interface to the flat substrate, degrees.
    #[arg(long, allow_negative_numbers = true)]
    pub alpha2: f64,
    /// Depression of the substrate under fluid 1, degrees.
    #[arg(long, allow_negative_numbers = true)]
    pub beta: f64,
    /// Viscosity ratio λ = μ₂/μ₁.
    #[arg(long, allow_negative_numbers = true)]
    pub lambda: f64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Run `onsager theory`.
pub fn run(args: &TheoryArgs) -> Result<String, CliError> {
    match &args.theory {
        Theory::Cox(a) => cox(a),
        Theory::HuhScriven(a) => huh_scriven(a),
    }
}

fn render(json: bool, value: Value, text: String) -> Result<String, CliError> {
    if json {
        let s = serde_json::to_string_pretty(&value).map_err(|e| cli_error!("{e}"))?;
        Ok(format!("{s}\n"))
    } else {
        Ok(text)
    }
}

fn cox(a: &CoxArgs) -> Result<String, CliError> {
    let mut g = Vec::with_capacity(a.theta.len());
    for &deg in &a.theta {
        if !(0.0..=180.0).contains(&deg) {
            return Err(cli_error!(
                "--theta {deg}: an angle must lie in [0, 180] degrees"
            ));
        }
        let v = cox_g(deg.to_radians(), a.lambda).map_err(|e| cli_error!("{e}"))?;
        g.push(v);
    }
    let mut value = json!({ "lambda": a.lambda, "theta": a.theta, "g": g });
    let mut text = String::new();
    writeln!(text, "# Cox g(ψ, λ = {})", a.lambda).unwrap();
    for (d, v) in a.theta.iter().zip(&g) {
        writeln!(text, "ψ = {d}°: g = {v:.12e}").unwrap();
    }
    let group = (a.theta_e, a.xi, !a.ca.is_empty());
    match group {
        (None, None, false) => {}
        (Some(te), Some(xi), true) => {
            if !(0.0..=180.0).contains(&te) {
                return Err(cli_error!(
                    "--theta-e {te}: an angle must lie in [0, 180] degrees"
                ));
            }
            if !(xi > 0.0 && xi < 1.0) {
                return Err(cli_error!("--xi {xi}: ξ must lie in (0, 1)"));
            }
            let mut theta_d: Vec<Option<f64>> = Vec::new();
            let mut hvt: Vec<Option<f64>> = Vec::new();
            let mut reasons: Vec<Option<String>> = Vec::new();
            writeln!(text, "# θ_d(Ca; θ_e = {te}°, λ = {}, ξ = {xi})", a.lambda).unwrap();
            for &ca in &a.ca {
                let h = hvt_theta_d(ca, te.to_radians(), xi).map(f64::to_degrees);
                match cox_theta_d(ca, te.to_radians(), a.lambda, xi) {
                    Ok(t) => {
                        writeln!(text, "Ca = {ca:e}: θ_d = {:.9}°", t.to_degrees()).unwrap();
                        theta_d.push(Some(t.to_degrees()));
                        reasons.push(None);
                    }
                    Err(e) => {
                        writeln!(text, "Ca = {ca:e}: no θ_d ({e})").unwrap();
                        theta_d.push(None);
                        reasons.push(Some(e.to_string()));
                    }
                }
                hvt.push(h);
            }
            let obj = value.as_object_mut().expect("an object");
            obj.insert("theta_e".into(), json!(te));
            obj.insert("xi".into(), json!(xi));
            obj.insert("ca".into(), json!(a.ca));
            obj.insert("theta_d".into(), json!(theta_d));
            obj.insert("theta_d_reason".into(), json!(reasons));
            obj.insert("theta_d_hvt".into(), json!(hvt));
        }
        _ => {
            return Err(cli_error!(
                "--theta-e, --xi and --ca go together: give all three or none"
            ))
        }
    }
    render(a.json, value, text)
}

fn huh_scriven(a: &HuhScrivenArgs) -> Result<String, CliError> {
    let h = HuhScriven::solve(
        a.alpha1.to_radians(),
        a.alpha2.to_radians(),
        a.beta.to_radians(),
        a.lambda,
    )
    .map_err(|e| cli_error!("{e}"))?;
    let coef = |c: [f64; 4]| json!({ "a": c[0], "b": c[1], "c": c[2], "d": c[3] });
    let degrees = |v: Vec<f64>| v.into_iter().map(f64::to_degrees).collect::<Vec<_>>();
    let here = [Frame::Moving, Frame::Lab]
        .map(|f| degrees(sign_change_alpha1(a.beta.to_radians(), a.lambda, f)));
    // The curve over β = 0 … 60° in 5° steps.
    let curve = [Frame::Moving, Frame::Lab].map(|f| {
        (0..=12)
            .map(|k| {
                let beta = 5.0 * k as f64;
                json!([
                    beta,
                    degrees(sign_change_alpha1(beta.to_radians(), a.lambda, f))
                ])
            })
            .collect::<Vec<_>>()
    });
    let (s_moving, s_lab) = (
        h.interface_speed(Frame::Moving),
        h.interface_speed(Frame::Lab),
    );
    let value = json!({
        "alpha1": a.alpha1,
        "alpha2": a.alpha2,
        "beta": a.beta,
        "lambda": a.lambda,
        "coefficients": { "fluid_1": coef(h.coefficients[0]), "fluid_2": coef(h.coefficients[1]) },
        "interface_speed": { "moving": s_moving, "lab": s_lab },
        "sign_change_alpha1": { "moving": here[0], "lab": here[1] },
        "sign_change_curve": { "moving": curve[0], "lab": curve[1] },
    });
    let mut text = String::new();
    writeln!(
        text,
        "# Huh–Scriven, α₁ = {}°, α₂ = {}°, β = {}°, λ = {}",
        a.alpha1, a.alpha2, a.beta, a.lambda
    )
    .unwrap();
    for (name, c) in ["fluid 1", "fluid 2"].iter().zip(h.coefficients) {
        writeln!(
            text,
            "{name}: a = {:.12e}, b = {:.12e}, c = {:.12e}, d = {:.12e}",
            c[0], c[1], c[2], c[3]
        )
        .unwrap();
    }
    writeln!(
        text,
        "interface radial speed / U: moving {s_moving:.12e}, lab {s_lab:.12e}"
    )
    .unwrap();
    writeln!(
        text,
        "sign change at α₁ (α₂ = 180° − α₁, this β): moving {:?}°, lab {:?}°",
        here[0], here[1]
    )
    .unwrap();
    render(a.json, value, text)
}

//! `onsager analyze <OUT_DIR>`: the wetting diagnostics of spec §8 (triple junction,
//! angles on the `k δ` circle, base radius, contact-line speed and capillary number
//! by backward differences over consecutive frames, compositions at the drop's
//! centre and near the junction, the fitted cap's apparent angle, phase volumes)
//! recomputed from the `.vtu` frames a run wrote, one record per frame, in the
//! order of their file names — or, in a directory without frames, from its
//! checkpoints (`.bin`), one record per checkpoint in the order of their times. δ, σ_LV and μ_L are the §7 estimates from the
//! model's parameters unless given.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use onsager_runtime::analysis::vtu_read::{pvtu_pieces, read_vtu};
use onsager_runtime::analysis::{
    read_checkpoint, AnalysisError, CellFields, FrameDiagnostics, FrameRates, WettingProbeSpec,
    WettingScales, WettingTracker,
};
use onsager_runtime::mesh::Geometry;
use serde_json::{json, Value};

use super::{cli_error, find_model, CliError};
use crate::runtime::registry::ModelEntry;

/// The coordinate metric of the frames (a `.vtu` file does not record it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum GeometryArg {
    /// (r, z) about the axis r = 0 (the reference application).
    Axisymmetric,
    /// Plane (x, y).
    Cartesian,
}

/// Arguments of `onsager analyze`.
#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// A run's output directory (its `.vtu` frames, or without frames its checkpoints).
    pub out_dir: PathBuf,
    /// Print one JSON object (SI units, angles in degrees, null where undefined).
    #[arg(long)]
    pub json: bool,
    /// Probe circle radius in units of δ.
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub radius_factor: f64,
    /// δ in m (default: the §7 LV width estimate from the model's parameters).
    #[arg(long, allow_negative_numbers = true)]
    pub delta: Option<f64>,
    /// σ_LV in J/m² for Ca (default: the §7 estimate).
    #[arg(long, allow_negative_numbers = true)]
    pub sigma_lv: Option<f64>,
    /// The model whose parameters give the scales (default: the registry's first,
    /// `dissolutive-wetting` for the built-in one).
    #[arg(long)]
    pub model: Option<String>,
    /// The frames' geometry (a `.vtu` file does not record it; a checkpoint does, and
    /// is read in its own).
    #[arg(long, value_enum, default_value_t = GeometryArg::Axisymmetric)]
    pub geometry: GeometryArg,
}

/// What a run's directory holds to analyse: its `.vtu` frames and a split run's
/// `.pvtu` frames (sorted by name; a `.pvtu`'s pieces are part of it), or, with
/// none, its checkpoints (`.bin`, e.g. the run's `checkpoint.bin` and copies).
enum Sources {
    Frames(Vec<PathBuf>),
    Checkpoints(Vec<PathBuf>),
}

/// The frames of `dir`, else its checkpoints.
fn sources(dir: &Path) -> Result<Sources, CliError> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| cli_error!("cannot read the output directory {}: {e}", dir.display()))?;
    let paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    let with = |ext: &str| {
        let mut out: Vec<PathBuf> = paths
            .iter()
            .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == ext))
            .cloned()
            .collect();
        out.sort();
        out
    };
    // A split run's frame is a `.pvtu` and its pieces: the `.pvtu` is the frame.
    let indexed = with("pvtu");
    let mut pieces = std::collections::BTreeSet::new();
    for p in &indexed {
        pieces.extend(pvtu_pieces(p).map_err(|e| analysis_error(p, e))?);
    }
    let mut frames: Vec<PathBuf> = with("vtu")
        .into_iter()
        .filter(|p| !pieces.contains(p))
        .chain(indexed)
        .collect();
    frames.sort();
    if !frames.is_empty() {
        return Ok(Sources::Frames(frames));
    }
    let checkpoints = with("bin");
    if !checkpoints.is_empty() {
        return Ok(Sources::Checkpoints(checkpoints));
    }
    Err(cli_error!(
        "{} holds no .vtu frames (a run writes fields_NNNNN.vtu there) and no checkpoint \
         (.bin)",
        dir.display()
    ))
}

/// The time and fields of one source.
fn read_source(
    entry: &ModelEntry,
    path: &Path,
    checkpoint: bool,
    geometry: Geometry,
) -> Result<(f64, CellFields), CliError> {
    if checkpoint {
        let c = read_checkpoint((entry.new_2d)(), path).map_err(|e| {
            cli_error!("{e} (read with model `{}`; another is --model)", entry.name)
        })?;
        return Ok((c.time, c.fields));
    }
    let frame = read_vtu(path).map_err(|e| analysis_error(path, e))?;
    let fields = frame
        .cell_fields(geometry, path)
        .map_err(|e| analysis_error(path, e))?;
    Ok((frame.time, fields))
}

fn analysis_error(path: &Path, e: AnalysisError) -> CliError {
    cli_error!("{}: {e}", path.display())
}

/// One frame's JSON record.
fn record(spec: &WettingProbeSpec, d: &FrameDiagnostics, rates: &FrameRates) -> Value {
    let deg = |x: Option<f64>| x.map(f64::to_degrees);
    let angles = d.main.as_ref().map(|m| m.angles).unwrap_or_default();
    let composition = |p: &Option<onsager_runtime::analysis::wetting::CompositionProbe>| {
        p.as_ref().map(|p| {
            let m: serde_json::Map<String, Value> = spec
                .species
                .iter()
                .zip(&p.composition)
                .map(|(s, v)| (s.clone(), json!(v)))
                .collect();
            Value::Object(m)
        })
    };
    let j = d.junction;
    json!({
        "time": d.time,
        "tj": j.map(|j| j.position),
        "tj_residual": j.map(|j| j.residual),
        "tj_exact": j.map(|j| j.exact),
        "tj_tracked": j.map(|j| j.tracked),
        "tj_velocity": rates.junction_velocity,
        "theta_1": deg(angles.theta_1),
        "theta_2": deg(angles.theta_2),
        "theta_3": deg(angles.theta_3),
        "theta_L": deg(angles.theta_l),
        "base_radius": j.map(|j| j.position[0]),
        "contact_line_speed": rates.contact_line_speed,
        "capillary_number": rates.capillary_number,
        "x_centre": composition(&d.centre),
        "x_near_tj": composition(&d.near_junction),
        "theta_apparent": d.cap.and_then(|c| c.angle).map(f64::to_degrees),
        "volumes": { "liquid": d.volumes[0], "solid": d.volumes[1], "vapour": d.volumes[2] },
        "volume_rates": rates.volume_rates.map(|r| json!({ "liquid": r[0], "solid": r[1], "vapour": r[2] })),
    })
}

/// Run `onsager analyze`.
pub fn run(models: &[ModelEntry], args: &AnalyzeArgs) -> Result<String, CliError> {
    if !(args.radius_factor.is_finite() && args.radius_factor > 0.0) {
        return Err(cli_error!(
            "--radius-factor {}: must be > 0",
            args.radius_factor
        ));
    }
    if let Some(d) = args.delta.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(cli_error!("--delta {d}: must be > 0 (m)"));
    }
    let sources = sources(&args.out_dir)?;
    let entry = find_model(models, args.model.as_deref())?;
    let model = (entry.new_2d)();
    let spec = WettingProbeSpec {
        radius_factor: args.radius_factor,
        delta: args.delta,
        ..WettingProbeSpec::default()
    };
    let roles = super::interfaces::parameter_map(entry, &[])?;
    let mut scales = WettingScales::estimate(&|n| model.param(n), &roles, &spec)
        .map_err(|e| cli_error!("model `{}`: {e}", entry.name))?;
    if let Some(s) = args.sigma_lv {
        scales.sigma_lv = s;
    }
    let geometry = match args.geometry {
        GeometryArg::Axisymmetric => Geometry::Axisymmetric,
        GeometryArg::Cartesian => Geometry::Cartesian,
    };
    // Frames in the order of their names (a run numbers them in time); checkpoints
    // in the order of the times they hold (their names need not say it), read once
    // for the time and again in turn, so that one source's fields are held at a time.
    let (checkpoints, paths) = match sources {
        Sources::Frames(paths) => (false, paths),
        Sources::Checkpoints(paths) => {
            let mut timed = paths
                .into_iter()
                .map(|p| Ok((read_source(entry, &p, true, geometry)?.0, p)))
                .collect::<Result<Vec<_>, CliError>>()?;
            timed.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
            (true, timed.into_iter().map(|(_, p)| p).collect())
        }
    };
    let kind = if checkpoints { "checkpoints" } else { "frames" };
    let mut tracker = WettingTracker::new(spec.clone(), scales);
    let mut records = Vec::with_capacity(paths.len());
    let mut text = String::new();
    writeln!(
        text,
        "# wetting diagnostics of {} ({} {kind}): δ = {:.4e} m, circle {} δ, σ_LV = {:.4} J/m², μ_L = {:.3e} Pa s",
        args.out_dir.display(),
        paths.len(),
        scales.delta,
        args.radius_factor,
        scales.sigma_lv,
        scales.mu_liquid
    )
    .unwrap();
    writeln!(
        text,
        "# time (s), TJ r z (nm), residual, exact, θ1 θ2 θ3 θL (°), U_CL (m/s), Ca, x centre"
    )
    .unwrap();
    for path in &paths {
        let (time, fields) = read_source(entry, path, checkpoints, geometry)?;
        let (d, rates) = tracker
            .frame(&fields, time)
            .map_err(|e| analysis_error(path, e))?;
        let f = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        let e = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3e}"));
        let a = d.main.as_ref().map(|m| m.angles).unwrap_or_default();
        let deg = |x: Option<f64>| f(x.map(f64::to_degrees));
        let j = d.junction;
        writeln!(
            text,
            "{:.4e}  {} {}  {} {}  {} {} {} {}  {} {}  {}",
            d.time,
            f(j.map(|j| j.position[0] * 1e9)),
            f(j.map(|j| j.position[1] * 1e9)),
            e(j.map(|j| j.residual)),
            j.map_or("-", |j| if j.exact { "exact" } else { "inexact" }),
            deg(a.theta_1),
            deg(a.theta_2),
            deg(a.theta_3),
            deg(a.theta_l),
            e(rates.contact_line_speed),
            e(rates.capillary_number),
            d.centre.as_ref().map_or("-".to_string(), |p| {
                p.composition
                    .iter()
                    .map(|v| format!("{v:.4}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            }),
        )
        .unwrap();
        records.push(record(&spec, &d, &rates));
    }
    let value = json!({
        "source": kind,
        "delta": scales.delta,
        "radius": args.radius_factor * scales.delta,
        "sigma_lv": scales.sigma_lv,
        "mu_liquid": scales.mu_liquid,
        "frames": records,
    });
    if args.json {
        let s = serde_json::to_string_pretty(&value).map_err(|e| cli_error!("{e}"))?;
        Ok(format!("{s}\n"))
    } else {
        Ok(text)
    }
}

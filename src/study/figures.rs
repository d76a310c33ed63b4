//! The figures of the four studies (spec §10) from their members' CSV series and VTU
//! frames: angles, base radius and compositions against t/t_c, composition paths on
//! the ternary triangle, the phase-change indicator `S μ_L/σ_LV` against arc length,
//! x_B near the junction with the velocity, θ₁ against Ca beside Cox's law
//! `g(θ_d, λ) = g(θ_e, λ) + Ca ln(1/ξ)`, and the velocity near the junction against
//! the modified Huh–Scriven wedge flow. Each figure's numbers are written beside it
//! as `<figure>.csv` (`curve,x,y`), and every figure says what it shows and at which
//! end time.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use onsager_runtime::analysis::theory::cox::cox_theta_d;
use onsager_runtime::analysis::theory::huh_scriven::{Frame, HuhScriven};
use onsager_runtime::analysis::vtu_read::read_vtu;
use onsager_runtime::analysis::wetting::{frame_diagnostics, phase_change_profile};
use onsager_runtime::analysis::{CellFields, WettingProbeSpec, WettingScales};
use onsager_runtime::io::vtk::read_pvd;
use onsager_runtime::mesh::Geometry;

use super::plot::{field_map, line_chart, ternary_chart, Chart, Curve, FieldMap, Mark};
use super::series::Series;
use super::Member;

/// What every figure of a study needs beside the runs.
#[derive(Clone, Debug)]
pub struct Context {
    /// `t_c = μ_L R0/σ_LV` (s), σ_LV from the 1D profile.
    pub t_c: f64,
    /// The drop's initial radius R0 (m).
    pub r0: f64,
    /// σ_LV (J/m²) from the 1D profile.
    pub sigma_lv: f64,
    /// μ_L (Pa s).
    pub mu_liquid: f64,
    /// δ_LV (m), the §7 estimate: Cox's `ξ = δ_LV/R0`.
    pub delta_lv: f64,
    /// Young's angle θ_YE (°) from the 1D σ, if finite.
    pub young: Option<f64>,
    /// Neumann's θ_L^E (°) from the 1D σ, if finite.
    pub neumann_l: Option<f64>,
    /// `μ_V/μ_L`, Cox's and Huh–Scriven's viscosity ratio λ.
    pub viscosity_ratio: f64,
    /// The probes of the runs' `[wetting]` section.
    pub spec: WettingProbeSpec,
    /// The probes' scales.
    pub scales: WettingScales,
    /// The runs' geometry.
    pub geometry: Geometry,
    /// `0.5 nm at the interfaces, to 30 t_c` and the like, on every figure.
    pub note: String,
}

/// A member's outputs.
#[derive(Clone, Debug)]
pub struct MemberRun {
    /// The member.
    pub member: Member,
    /// Its output directory.
    pub dir: PathBuf,
}

impl MemberRun {
    fn series(&self) -> Result<Series, String> {
        Series::read(&self.dir.join("series.csv"))
    }

    /// `(time, path)` of the frames, in time order.
    fn frames(&self) -> Result<Vec<(f64, PathBuf)>, String> {
        let pvd = self.dir.join("fields.pvd");
        let list = read_pvd(&pvd).map_err(|e| format!("{}: {e}", pvd.display()))?;
        if list.is_empty() {
            return Err(format!("{} lists no frames", pvd.display()));
        }
        Ok(list
            .into_iter()
            .map(|(t, f)| (t, self.dir.join(f)))
            .collect())
    }
}

/// A figure written, with the claim it supports in one line.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Figure {
    /// The PNG.
    pub png: PathBuf,
    /// Its numbers.
    pub csv: PathBuf,
    /// What it shows.
    pub caption: String,
}

fn write_numbers(path: &Path, curves: &[Curve], x: &str, y: &str) -> Result<(), String> {
    let mut s = format!("curve,{x},{y}\n");
    for c in curves {
        for (a, b) in &c.points {
            let _ = writeln!(s, "\"{}\",{a:e},{b:e}", c.label.replace('"', "'"));
        }
    }
    onsager_runtime::io::write_atomic(path, s.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Draw `chart` to `<dir>/<name>.png` with its numbers in `<name>.csv`.
fn chart_figure(dir: &Path, name: &str, chart: Chart, caption: String) -> Result<Figure, String> {
    let png = dir.join(format!("{name}.png"));
    let csv = dir.join(format!("{name}.csv"));
    line_chart(&chart, &png)?;
    let mut all = chart.curves.clone();
    for (label, y) in &chart.reference_lines {
        all.push(Curve {
            label: label.clone(),
            points: vec![(f64::NAN, *y)],
            mark: Mark::Dashed,
        });
    }
    write_numbers(&csv, &all, &chart.x_label, &chart.y_label)?;
    Ok(Figure { png, csv, caption })
}

fn references(ctx: &Context, with_neumann: bool) -> Vec<(String, f64)> {
    let mut r = Vec::new();
    if let Some(y) = ctx.young {
        r.push((format!("θ_YE = {y:.1}° (1D σ)"), y));
    }
    if let (true, Some(n)) = (with_neumann, ctx.neumann_l) {
        r.push((format!("θ_L^E = {n:.1}° (1D σ)"), n));
    }
    r
}

/// Columns against `t/t_c` for one member.
fn against_time(
    s: &Series,
    ctx: &Context,
    columns: &[(&str, &str)],
    scale: f64,
) -> Result<Vec<Curve>, String> {
    columns
        .iter()
        .map(|&(col, label)| {
            Ok(Curve {
                label: label.to_string(),
                points: s.points("time", col, |t| t / ctx.t_c, |v| v * scale)?,
                mark: Mark::Line,
            })
        })
        .collect()
}

/// The frame nearest to `t` (s).
fn nearest(frames: &[(f64, PathBuf)], t: f64) -> &(f64, PathBuf) {
    frames
        .iter()
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        .expect("a non-empty frame list")
}

fn fields_of(path: &Path, geometry: Geometry) -> Result<CellFields, String> {
    let frame = read_vtu(path).map_err(|e| format!("{}: {e}", path.display()))?;
    frame
        .cell_fields(geometry, path)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The base study's figures from its `base` member (to the end time) and its
/// `early` member (frames every t_c/20 to t_c, for `S` at t/t_c = 1).
pub fn base(
    out: &Path,
    base: &MemberRun,
    early: Option<&MemberRun>,
    ctx: &Context,
) -> Result<Vec<Figure>, String> {
    let s = base.series()?;
    let mut figures = Vec::new();
    let angles = against_time(
        &s,
        ctx,
        &[
            ("theta_1", "θ₁ (LV)"),
            ("theta_2", "θ₂ (LS)"),
            ("theta_3", "θ₃ (SV)"),
            ("theta_L", "θ_L = θ₁ + θ₂"),
        ],
        1.0,
    )?;
    figures.push(chart_figure(
        out,
        "angles",
        Chart {
            title: "Dynamic angles on the 2δ circle about the junction".into(),
            x_label: "t/t_c".into(),
            y_label: "angle (°)".into(),
            curves: angles,
            reference_lines: references(ctx, true),
            note: Some(ctx.note.clone()),
        },
        "θ₁, θ₂, θ₃ and θ_L against t/t_c, with the model's own Young and Neumann angles \
         from the 1D interface energies"
            .into(),
    )?);
    figures.push(chart_figure(
        out,
        "radius",
        Chart {
            title: "Base radius".into(),
            x_label: "t/t_c".into(),
            y_label: "R/R0".into(),
            curves: against_time(&s, ctx, &[("base_radius", "R/R0")], 1.0 / ctx.r0)?,
            reference_lines: vec![],
            note: Some(ctx.note.clone()),
        },
        "the junction's r over R0 against t/t_c".into(),
    )?);
    let species: Vec<String> = ctx.spec.species.clone();
    let mut columns: Vec<(String, String)> = Vec::new();
    for sp in &species {
        columns.push((format!("{sp}_centre"), format!("{sp} at the centre")));
        columns.push((format!("{sp}_tj"), format!("{sp} near the junction")));
    }
    let refs: Vec<(&str, &str)> = columns
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    figures.push(chart_figure(
        out,
        "compositions",
        Chart {
            title: "Bulk-liquid composition at the drop's centre and near the junction".into(),
            x_label: "t/t_c".into(),
            y_label: "mole fraction".into(),
            curves: against_time(&s, ctx, &refs, 1.0)?,
            reference_lines: vec![],
            note: Some(ctx.note.clone()),
        },
        "mole fractions at the centre (on the axis midway between the drop's bottom and top) \
         and on the 2δ circle midway between the LV and LS crossings"
            .into(),
    )?);
    let frames = base.frames()?;
    let t_last = frames.last().map_or(0.0, |f| f.0);
    let mut paths = Vec::new();
    for k in [1.0, 3.0, 10.0, 30.0, 100.0] {
        if k * ctx.t_c > t_last * (1.0 + 1e-9) {
            continue;
        }
        let (t, path) = nearest(&frames, k * ctx.t_c);
        let fields = fields_of(path, ctx.geometry)?;
        let d = frame_diagnostics(&fields, &ctx.spec, &ctx.scales, *t, None)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let points: Vec<(f64, f64)> = d
            .composition_path
            .iter()
            .filter(|p| p.2.len() >= 2)
            .map(|p| (p.2[0], p.2[1]))
            .collect();
        paths.push((format!("t/t_c = {:.3}", t / ctx.t_c), points));
    }
    if !paths.is_empty() {
        let png = out.join("composition_paths.png");
        let csv = out.join("composition_paths.csv");
        ternary_chart(
            "Composition along the 2δ circle about the junction",
            &paths,
            Some(&ctx.note),
            &png,
        )?;
        let curves: Vec<Curve> = paths
            .iter()
            .map(|(l, p)| Curve {
                label: l.clone(),
                points: p.clone(),
                mark: Mark::Line,
            })
            .collect();
        write_numbers(&csv, &curves, "x_A", "x_B")?;
        figures.push(Figure {
            png,
            csv,
            caption: "the composition path along the 2δ circle on the ternary triangle".into(),
        });
    }
    let early_t = ctx.t_c;
    let (t0, p0) = nearest(&frames, early_t);
    figures.push(near_junction_map(
        out,
        "x_B_early",
        &junction_frame(p0, *t0, ctx)?,
        ctx,
        None,
    )?);
    let (t1, p1) = frames.last().expect("frames");
    figures.push(near_junction_map(
        out,
        "x_B_late",
        &junction_frame(p1, *t1, ctx)?,
        ctx,
        None,
    )?);
    if let Some(early) = early {
        figures.push(phase_change(out, early, ctx)?);
    }
    Ok(figures)
}

/// `S μ_L/σ_LV` along the φ_L = ½ contour from the last two frames of `early`.
fn phase_change(out: &Path, early: &MemberRun, ctx: &Context) -> Result<Figure, String> {
    let frames = early.frames()?;
    if frames.len() < 2 {
        return Err(format!("{}: fewer than two frames", early.dir.display()));
    }
    let (ta, pa) = &frames[frames.len() - 2];
    let (tb, pb) = &frames[frames.len() - 1];
    let a = fields_of(pa, ctx.geometry)?;
    let b = fields_of(pb, ctx.geometry)?;
    let velocity = b.index("u_0").and(b.index("u_1")).map(|_| ["u_0", "u_1"]);
    let s = phase_change_profile(&a, &b, tb - ta, &ctx.spec, &ctx.scales, velocity)
        .map_err(|e| format!("{}: {e}", pb.display()))?;
    let curve = Curve {
        label: format!("t/t_c = {:.2}", tb / ctx.t_c),
        points: s.iter().map(|p| (p.arc_length * 1e9, p.s_scaled)).collect(),
        mark: Mark::Points,
    };
    chart_figure(
        out,
        "phase_change",
        Chart {
            title: "Phase-change indicator S = V_n − u·n along φ_L = ½".into(),
            x_label: "arc length from the drop's top (nm)".into(),
            y_label: "S μ_L/σ_LV".into(),
            curves: vec![curve],
            reference_lines: vec![("S = 0".into(), 0.0)],
            note: Some(format!(
                "{}; V_n from the frames at t/t_c = {:.3} and {:.3}; S > 0 liquid forms \
                 (dissolution, condensation), S < 0 evaporation",
                ctx.note,
                ta / ctx.t_c,
                tb / ctx.t_c
            )),
        },
        "the phase-change indicator against arc length at t/t_c = 1".into(),
    )
}

/// A sample of the velocity field: the point, the simulated velocity and the
/// theory's (where its wedges cover the point).
type VelocitySample = ([f64; 2], [f64; 2], Option<[f64; 2]>);

/// The half-width of the window about the junction, in units of δ.
const WINDOW_DELTAS: f64 = 6.0;

/// A frame's fields with its triple junction.
struct JunctionFrame {
    fields: CellFields,
    junction: [f64; 2],
    time: f64,
}

/// Read the frame at `path` (time `time`) and find its triple junction.
fn junction_frame(path: &Path, time: f64, ctx: &Context) -> Result<JunctionFrame, String> {
    let fields = fields_of(path, ctx.geometry)?;
    let d = frame_diagnostics(&fields, &ctx.spec, &ctx.scales, time, None)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let junction = d
        .junction
        .ok_or_else(|| format!("{}: no triple junction in the frame", path.display()))?
        .position;
    Ok(JunctionFrame {
        fields,
        junction,
        time,
    })
}

/// x_B about the junction of `frame` with the velocity, and, with `theory` (the
/// solved wedges and U_CL), the Huh–Scriven velocity (red arrows).
fn near_junction_map(
    out: &Path,
    name: &str,
    frame: &JunctionFrame,
    ctx: &Context,
    theory: Option<(&HuhScriven, f64)>,
) -> Result<Figure, String> {
    let JunctionFrame {
        fields,
        junction: tj,
        time,
    } = frame;
    let (tj, time) = (*tj, *time);
    let w = WINDOW_DELTAS * ctx.scales.delta;
    let (lo, hi) = fields.bounds();
    let x0 = (tj[0] - w).max(lo[0]);
    let x1 = (tj[0] + w).min(hi[0]);
    let y0 = (tj[1] - w).max(lo[1]);
    let y1 = (tj[1] + w).min(hi[1]);
    let species = ctx
        .spec
        .species
        .get(1)
        .ok_or("the [wetting] section names fewer than two species")?;
    let k = fields.require(species).map_err(|e| e.to_string())?;
    let n = 150;
    let mut values = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let x = [
                x0 + (i as f64 + 0.5) * (x1 - x0) / n as f64,
                y0 + (j as f64 + 0.5) * (y1 - y0) / n as f64,
            ];
            values.push(fields.value(k, x));
        }
    }
    let nm = 1e9;
    let mut lines = Vec::new();
    for phase in [&ctx.spec.liquid, &ctx.spec.solid] {
        let kp = fields.require(phase).map_err(|e| e.to_string())?;
        for seg in fields.half_contour(kp).segments {
            let inside = |p: [f64; 2]| p[0] >= x0 && p[0] <= x1 && p[1] >= y0 && p[1] <= y1;
            if inside(seg[0]) && inside(seg[1]) {
                lines.push(vec![
                    (seg[0][0] * nm, seg[0][1] * nm),
                    (seg[1][0] * nm, seg[1][1] * nm),
                ]);
            }
        }
    }
    let (mut arrows, mut reference_arrows) = (Vec::new(), Vec::new());
    let mut rows = String::from("r_nm,z_nm,u_r,u_z,huh_scriven_u_r,huh_scriven_u_z\n");
    let mut note = format!("{}; white lines φ_L = ½ and φ_S = ½", ctx.note);
    if let (Some(ku), Some(kv)) = (fields.index("u_0"), fields.index("u_1")) {
        let m = 13;
        let spacing = (x1 - x0).min(y1 - y0) / m as f64;
        let mut samples: Vec<VelocitySample> = Vec::new();
        for j in 0..m {
            for i in 0..m {
                let x = [
                    x0 + (i as f64 + 0.5) * (x1 - x0) / m as f64,
                    y0 + (j as f64 + 0.5) * (y1 - y0) / m as f64,
                ];
                let u = [fields.value(ku, x), fields.value(kv, x)];
                let hs = theory.and_then(|(hs, speed)| {
                    hs.velocity([x[0] - tj[0], x[1] - tj[1]], Frame::Lab)
                        .map(|v| [v[0] * speed, v[1] * speed])
                });
                samples.push((x, u, hs));
            }
        }
        // Each arrow set scaled by its own longest arrow, so that directions compare
        // even where the speeds differ by orders of magnitude (both maxima noted).
        let longest =
            |f: &dyn Fn(&VelocitySample) -> f64| samples.iter().map(f).fold(0.0f64, f64::max);
        let umax = longest(&|s| s.1[0].hypot(s.1[1]));
        let vmax = longest(&|s| s.2.map_or(0.0, |v| v[0].hypot(v[1])));
        let scale = |m: f64| if m > 0.0 { 0.9 * spacing / m * nm } else { 0.0 };
        let (su, sv) = (scale(umax), scale(vmax));
        for (x, u, hs) in &samples {
            let foot = (x[0] * nm, x[1] * nm);
            arrows.push((foot, (u[0] * su, u[1] * su)));
            if let Some(v) = hs {
                reference_arrows.push((foot, (v[0] * sv, v[1] * sv)));
            }
            let hs_text = hs.map_or(",".to_string(), |v| format!("{:e},{:e}", v[0], v[1]));
            let _ = writeln!(
                rows,
                "{:e},{:e},{:e},{:e},{hs_text}",
                x[0] * nm,
                x[1] * nm,
                u[0],
                u[1]
            );
        }
        let _ = write!(
            note,
            "; white arrows ∝ u (lab frame), the longest {umax:.3e} m/s"
        );
        if theory.is_some() {
            let _ = write!(
                note,
                "; red: Huh–Scriven (lab frame, U = U_CL), scaled to its own longest {vmax:.3e} m/s"
            );
        }
    }
    let png = out.join(format!("{name}.png"));
    let csv = out.join(format!("{name}.csv"));
    field_map(
        &FieldMap {
            title: format!(
                "{species} and velocity about the junction, t/t_c = {:.2}",
                time / ctx.t_c
            ),
            x_label: "r (nm)".into(),
            y_label: "z (nm)".into(),
            window: [[x0 * nm, x1 * nm], [y0 * nm, y1 * nm]],
            values,
            nx: n,
            value_label: species.clone(),
            arrows,
            reference_arrows,
            lines,
            note: Some(note),
        },
        &png,
    )?;
    onsager_runtime::io::write_atomic(&csv, rows.as_bytes())
        .map_err(|e| format!("{}: {e}", csv.display()))?;
    Ok(Figure {
        png,
        csv,
        caption: format!(
            "{species} and the velocity within {WINDOW_DELTAS} δ of the junction at t/t_c = {:.2}",
            time / ctx.t_c
        ),
    })
}

/// Cox's θ_d(Ca) (°) for `Ca ∈ [0, ca_max]` with `θ_e` the Young angle, λ and
/// `ξ = δ_LV/R0` of `ctx`.
fn cox_curve(ctx: &Context, ca_max: f64) -> Option<Curve> {
    let theta_e = ctx.young?.to_radians();
    let xi = ctx.delta_lv / ctx.r0;
    let n = 80;
    let points: Vec<(f64, f64)> = (0..=n)
        .filter_map(|i| {
            let ca = ca_max * i as f64 / n as f64;
            cox_theta_d(ca, theta_e, ctx.viscosity_ratio, xi)
                .ok()
                .map(|t| (ca, t.to_degrees()))
        })
        .collect();
    Some(Curve {
        label: format!(
            "Cox: θ_e = θ_YE, λ = {}, ξ = δ_LV/R0 = {xi:.3}",
            ctx.viscosity_ratio
        ),
        points,
        mark: Mark::Line,
    })
}

/// θ₁ against Ca for every member, beside Cox's curve.
fn theta_against_ca(out: &Path, runs: &[MemberRun], ctx: &Context) -> Result<Figure, String> {
    let mut curves = Vec::new();
    let mut ca_max = 0.0f64;
    for run in runs {
        let s = run.series()?;
        // The series' Ca uses the probes' σ_LV (the §7 estimate); the axis the 1D
        // profile's, as t_c and Cox's θ_e do.
        let to_1d = ctx.scales.sigma_lv / ctx.sigma_lv;
        let points = s.points("capillary_number", "theta_1", |c| c * to_1d, |t| t)?;
        ca_max = points.iter().map(|p| p.0).fold(ca_max, f64::max);
        curves.push(Curve {
            label: run.member.label.clone(),
            points,
            mark: Mark::Points,
        });
    }
    if ca_max > 0.0 {
        if let Some(c) = cox_curve(ctx, ca_max) {
            curves.push(c);
        }
    }
    chart_figure(
        out,
        "theta_1_against_ca",
        Chart {
            title: "θ₁ against the capillary number".into(),
            x_label: "Ca = μ_L U_CL/σ_LV (σ_LV of the 1D profile)".into(),
            y_label: "θ₁ (°)".into(),
            curves,
            reference_lines: references(ctx, false),
            note: Some(ctx.note.clone()),
        },
        "θ₁ against Ca for every member beside Cox's leading-order law with θ_e the model's \
         Young angle (the substrate ahead of the junction is flat and rigid in Cox's \
         analysis), λ = μ_V/μ_L and ξ = δ_LV/R0"
            .into(),
    )
}

/// One column of every member against t/t_c: the figure's name, the column, its
/// scale, the title, the axis label and the reference lines.
struct Panel<'a> {
    name: &'a str,
    column: &'a str,
    scale: f64,
    title: &'a str,
    y_label: &'a str,
    references: Vec<(String, f64)>,
}

/// Draw a [`Panel`].
fn members_against_time(
    out: &Path,
    runs: &[MemberRun],
    ctx: &Context,
    panel: Panel<'_>,
) -> Result<Figure, String> {
    let mut curves = Vec::new();
    for run in runs {
        let s = run.series()?;
        curves.push(Curve {
            label: run.member.label.clone(),
            points: s.points("time", panel.column, |t| t / ctx.t_c, |v| v * panel.scale)?,
            mark: Mark::Line,
        });
    }
    chart_figure(
        out,
        panel.name,
        Chart {
            title: panel.title.into(),
            x_label: "t/t_c".into(),
            y_label: panel.y_label.into(),
            curves,
            reference_lines: panel.references,
            note: Some(ctx.note.clone()),
        },
        format!("{} against t/t_c for every member", panel.title),
    )
}

/// R/R0 of every member.
fn radius_panel(ctx: &Context) -> Panel<'static> {
    Panel {
        name: "radius",
        column: "base_radius",
        scale: 1.0 / ctx.r0,
        title: "Base radius R/R0",
        y_label: "R/R0",
        references: vec![],
    }
}

/// θ_L of every member beside the equilibrium angles.
fn theta_l_panel(ctx: &Context) -> Panel<'static> {
    Panel {
        name: "theta_L",
        column: "theta_L",
        scale: 1.0,
        title: "θ_L = θ₁ + θ₂",
        y_label: "θ_L (°)",
        references: references(ctx, true),
    }
}

/// The diffusivity study's figures.
pub fn diffusivity(out: &Path, runs: &[MemberRun], ctx: &Context) -> Result<Vec<Figure>, String> {
    let xb = ctx
        .spec
        .species
        .get(1)
        .ok_or("the [wetting] section names fewer than two species")?
        .clone();
    let centre = format!("{xb}_centre");
    let title = format!("{xb} at the drop's centre");
    let mut figures = vec![members_against_time(
        out,
        runs,
        ctx,
        Panel {
            name: "x_B_centre",
            column: &centre,
            scale: 1.0,
            title: &title,
            y_label: "mole fraction",
            references: vec![],
        },
    )?];
    // Against t/t_d, t_d = R0²/D_L: log₁₀ on the axis (the members span 5 decades).
    let mut curves = Vec::new();
    for run in runs {
        let d = run.member.value.ok_or("a diffusivity member without D_L")?;
        let t_d = ctx.r0 * ctx.r0 / d;
        let s = run.series()?;
        curves.push(Curve {
            label: run.member.label.clone(),
            points: s
                .points("time", &centre, |t| t / t_d, |v| v)?
                .into_iter()
                .filter(|p| p.0 > 0.0)
                .map(|(a, b)| (a.log10(), b))
                .collect(),
            mark: Mark::Line,
        });
    }
    figures.push(chart_figure(
        out,
        "x_B_centre_diffusive_time",
        Chart {
            title: format!("{xb} at the drop's centre against the diffusive time"),
            x_label: "log₁₀(t/t_d), t_d = R0²/D_L".into(),
            y_label: "mole fraction".into(),
            curves,
            reference_lines: vec![],
            note: Some(ctx.note.clone()),
        },
        "the centre composition against t/t_d".into(),
    )?);
    figures.push(members_against_time(out, runs, ctx, radius_panel(ctx))?);
    figures.push(members_against_time(out, runs, ctx, theta_l_panel(ctx))?);
    figures.push(theta_against_ca(out, runs, ctx)?);
    Ok(figures)
}

/// The hydrodynamic study's figures.
pub fn hydrodynamic(out: &Path, runs: &[MemberRun], ctx: &Context) -> Result<Vec<Figure>, String> {
    Ok(vec![
        theta_against_ca(out, runs, ctx)?,
        members_against_time(out, runs, ctx, theta_l_panel(ctx))?,
        members_against_time(out, runs, ctx, radius_panel(ctx))?,
    ])
}

/// The comparison of the simulated velocity near the junction with Huh–Scriven's.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FlowComparison {
    /// Frame time (s).
    pub time: f64,
    /// θ₁, θ₂ (°) measured in the frame (α₁ = θ₁, β = θ₂, α₂ = π − θ₁).
    pub theta_1: f64,
    /// θ₂ (°).
    pub theta_2: f64,
    /// U_CL (m/s) from the series at the frame's time.
    pub contact_line_speed: f64,
    /// Sample points in the annulus `2δ ≤ ρ ≤ 5δ` about the junction.
    pub samples: usize,
    /// Mean cosine of the angle between the simulated and the theoretical velocity.
    pub mean_direction_cosine: f64,
    /// Median of `|u| / |u_HS|`.
    pub median_speed_ratio: f64,
}

/// The flow-near-junction figure and its comparison.
pub fn flow_near_tj(
    out: &Path,
    run: &MemberRun,
    ctx: &Context,
) -> Result<(Vec<Figure>, FlowComparison), String> {
    let frames = run.frames()?;
    let (time, path) = frames.last().expect("frames");
    let s = run.series()?;
    let times = s.column("time")?;
    let speeds = s.column("contact_line_speed")?;
    let t1 = s.column("theta_1")?;
    let t2 = s.column("theta_2")?;
    let row = times
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.map(|t| (i, t)))
        .min_by(|a, b| (a.1 - time).abs().total_cmp(&(b.1 - time).abs()))
        .map(|p| p.0)
        .ok_or("the series has no rows")?;
    let (Some(speed), Some(theta_1), Some(theta_2)) = (speeds[row], t1[row], t2[row]) else {
        return Err(format!(
            "at the last frame (t = {time:e} s) the series has no contact-line speed, θ₁ or θ₂"
        ));
    };
    let (a1, beta) = (theta_1.to_radians(), theta_2.to_radians().max(0.0));
    let a2 = std::f64::consts::PI - a1;
    let hs = HuhScriven::solve(a1, a2, beta, ctx.viscosity_ratio)
        .map_err(|e| format!("Huh–Scriven at θ₁ = {theta_1:.2}°, θ₂ = {theta_2:.2}°: {e}"))?;
    let frame = junction_frame(path, *time, ctx)?;
    let figure = near_junction_map(out, "flow_near_tj", &frame, ctx, Some((&hs, speed)))?;
    // The comparison over an annulus outside the diffuse interfaces.
    let (fields, tj) = (&frame.fields, frame.junction);
    let (ku, kv) = (
        fields.require("u_0").map_err(|e| e.to_string())?,
        fields.require("u_1").map_err(|e| e.to_string())?,
    );
    let (mut cosines, mut ratios) = (Vec::new(), Vec::new());
    for ring in 0..4 {
        let rho = (2.0 + ring as f64) * ctx.scales.delta;
        for k in 0..72 {
            let phi = k as f64 * std::f64::consts::TAU / 72.0;
            let x = [tj[0] + rho * phi.cos(), tj[1] + rho * phi.sin()];
            if !fields.within_centres(x) {
                continue;
            }
            let Some(v) = hs.velocity([x[0] - tj[0], x[1] - tj[1]], Frame::Lab) else {
                continue;
            };
            let v = [v[0] * speed, v[1] * speed];
            let u = [fields.value(ku, x), fields.value(kv, x)];
            let (nu, nv) = (u[0].hypot(u[1]), v[0].hypot(v[1]));
            if nu > 0.0 && nv > 0.0 {
                cosines.push((u[0] * v[0] + u[1] * v[1]) / (nu * nv));
                ratios.push(nu / nv);
            }
        }
    }
    if cosines.is_empty() {
        return Err("no sample of the annulus lies in both wedges and the domain".into());
    }
    ratios.sort_by(f64::total_cmp);
    let comparison = FlowComparison {
        time: *time,
        theta_1,
        theta_2,
        contact_line_speed: speed,
        samples: cosines.len(),
        mean_direction_cosine: cosines.iter().sum::<f64>() / cosines.len() as f64,
        median_speed_ratio: ratios[ratios.len() / 2],
    };
    Ok((vec![figure], comparison))
}

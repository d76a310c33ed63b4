//! The diagnostics of a drop wetting a substrate (spec §8, Appendix A) from one
//! frame of three phase fields: the triple junction `T` ([`find_junction`]), the
//! angles θ₁, θ₂, θ₃, θ_L on circles of radius `k δ` about it
//! ([`super::probe`]), the base radius `R = r_T`, the bulk-liquid composition at
//! the drop's centre and near the junction, the composition path along the circle,
//! the apparent angle of a spherical cap fitted to the liquid–vapour `φ_L = ½`
//! contour away from the junction, and the phase volumes `∫ φ_i dV`; over
//! consecutive frames ([`WettingTracker`]) the junction's velocity, the
//! contact-line speed `U_CL = dR/dt` and `Ca = μ_L U_CL / σ_LV` by backward
//! differences `(R_n − R_{n−1})/(t_n − t_{n−1})`, and the volume rates likewise;
//! from two states the phase-change indicator `S = V_n − u·n̂` along the `φ_L = ½`
//! contour ([`phase_change_profile`]).
//!
//! Which field is the liquid, the substrate and the vapour, and which fields are
//! the composition, is configuration ([`WettingProbeSpec`]), not code keyed on
//! names.

use std::f64::consts::PI;

use super::fields::CellFields;
use super::junction::{find_junction, Junction, JunctionSearch};
use super::probe::{
    angles_between_circles, angles_on_circle, circle_crossings, CircleCrossings, InterfaceAngles,
    Phases,
};
use super::AnalysisError;
use crate::mesh::{BlockData, Forest};
use crate::model::ModelInfo;

fn default_liquid() -> String {
    "phi_L".into()
}
fn default_solid() -> String {
    "phi_S".into()
}
fn default_vapour() -> String {
    "phi_V".into()
}
fn default_species() -> Vec<String> {
    vec!["x_A".into(), "x_B".into(), "x_C".into()]
}
fn default_radius_factor() -> f64 {
    2.0
}
fn default_max_residual() -> f64 {
    0.02
}
fn default_track_factor() -> f64 {
    2.0
}
fn default_cap_exclusion_factor() -> f64 {
    5.0
}

/// Which fields play which role, and the probe sizes, of the wetting diagnostics.
/// Every key has a default (the reference model's names, spec §8's 2δ circle).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WettingProbeSpec {
    /// The spreading liquid's phase field.
    #[serde(default = "default_liquid")]
    pub liquid: String,
    /// The substrate's phase field.
    #[serde(default = "default_solid")]
    pub solid: String,
    /// The vapour's phase field.
    #[serde(default = "default_vapour")]
    pub vapour: String,
    /// The composition fields probed (mole fractions), in column order.
    #[serde(default = "default_species")]
    pub species: Vec<String>,
    /// The probe circle's radius in units of δ (spec: 2).
    #[serde(default = "default_radius_factor")]
    pub radius_factor: f64,
    /// Further radii factors for the angle-against-radius curve.
    #[serde(default)]
    pub extra_radius_factors: Vec<f64>,
    /// The inner and outer circle factors `(k₁, k₂)` of Appendix A's two-circle
    /// angles, if wanted.
    #[serde(default)]
    pub two_circles: Option<(f64, f64)>,
    /// δ (m); `None`: the LV width estimate of spec §7 ([`WettingScales`]).
    #[serde(default)]
    pub delta: Option<f64>,
    /// A junction candidate needs `Σ(φ_i − 1/3)² ≤ max_residual`.
    #[serde(default = "default_max_residual")]
    pub max_residual: f64,
    /// Candidates within `track_factor · δ` of the previous junction are preferred.
    #[serde(default = "default_track_factor")]
    pub track_factor: f64,
    /// The cap is fitted to LV contour points farther than this many δ from the
    /// junction.
    #[serde(default = "default_cap_exclusion_factor")]
    pub cap_exclusion_factor: f64,
}

impl Default for WettingProbeSpec {
    fn default() -> Self {
        WettingProbeSpec {
            liquid: default_liquid(),
            solid: default_solid(),
            vapour: default_vapour(),
            species: default_species(),
            radius_factor: default_radius_factor(),
            extra_radius_factors: Vec::new(),
            two_circles: None,
            delta: None,
            max_residual: default_max_residual(),
            track_factor: default_track_factor(),
            cap_exclusion_factor: default_cap_exclusion_factor(),
        }
    }
}

/// The physical scales of the diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WettingScales {
    /// Interface width δ (m) the probe radii are measured in.
    pub delta: f64,
    /// σ_LV (J/m²) of the capillary number and of the scaled S.
    pub sigma_lv: f64,
    /// μ_L (Pa s).
    pub mu_liquid: f64,
}

impl WettingScales {
    /// The §7 estimates from a model's parameters: `δ_LV = 2√(V_m (ε_L² + ε_V²)/W_LV)`,
    /// `σ_LV = ¼√(W_LV (ε_L² + ε_V²)/V_m)`, `μ_L`, by the names of `map`; the
    /// spec's δ overrides the estimate.
    pub fn estimate(
        param: &dyn Fn(&str) -> Option<f64>,
        map: &crate::interface::ParameterMap,
        spec: &WettingProbeSpec,
    ) -> Result<Self, AnalysisError> {
        let get = |name: &str| {
            param(name).ok_or_else(|| AnalysisError::MissingParameter(name.to_string()))
        };
        let lookup = |list: &[(String, String)], key: &str| {
            list.iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.clone())
                .ok_or_else(|| AnalysisError::MissingParameter(format!("role {key}")))
        };
        let (l, v) = (&map.liquid, &map.vapor);
        let pair = if l <= v {
            format!("{l}{v}")
        } else {
            format!("{v}{l}")
        };
        let eps = get(&lookup(&map.gradient_coefficients, l)?)?
            + get(&lookup(&map.gradient_coefficients, v)?)?;
        let w = get(&lookup(&map.barriers, &pair)?)?;
        let vm = get(&map.molar_volume)?;
        let delta = spec.delta.unwrap_or(2.0 * (vm * eps / w).sqrt());
        Ok(WettingScales {
            delta,
            sigma_lv: 0.25 * (w * eps / vm).sqrt(),
            mu_liquid: get(&map.liquid_viscosity)?,
        })
    }
}

/// A composition probe: the point and the mole fractions there (spec order).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CompositionProbe {
    /// Where.
    pub point: [f64; 2],
    /// One value per [`WettingProbeSpec::species`].
    pub composition: Vec<f64>,
}

/// The angles and crossings on one circle (radians).
#[derive(Clone, Debug, PartialEq)]
pub struct CircleAngles {
    /// The circle's radius (m).
    pub radius: f64,
    /// The crossings.
    pub circle: CircleCrossings,
    /// The angles.
    pub angles: InterfaceAngles,
}

/// A spherical cap (a circle in the plane of the meridian) fitted to the LV contour.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CapFit {
    /// Centre.
    pub centre: [f64; 2],
    /// Radius.
    pub radius: f64,
    /// Apparent contact angle (radians) at the junction's height, `None` if the cap
    /// does not reach it.
    pub angle: Option<f64>,
    /// Contour points fitted.
    pub points: usize,
    /// RMS distance of those points from the circle.
    pub rms: f64,
}

/// The diagnostics of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameDiagnostics {
    /// Time.
    pub time: f64,
    /// The junction (None: no three-phase point).
    pub junction: Option<Junction>,
    /// The main circle (`radius_factor · δ`).
    pub main: Option<CircleAngles>,
    /// The extra circles.
    pub extra: Vec<CircleAngles>,
    /// The inner/outer circle angles.
    pub two_circles: Option<InterfaceAngles>,
    /// Bulk liquid at the drop's centre.
    pub centre: Option<CompositionProbe>,
    /// On the main circle midway between the LV and LS crossings.
    pub near_junction: Option<CompositionProbe>,
    /// `(ω, φ_L, φ_S, φ_V, composition…)` along the main circle.
    pub composition_path: Vec<(f64, [f64; 3], Vec<f64>)>,
    /// The fitted cap.
    pub cap: Option<CapFit>,
    /// `∫ φ dV` of liquid, solid, vapour.
    pub volumes: [f64; 3],
}

/// The three phase indices and the species indices of `spec` in `fields`.
fn resolve(
    spec: &WettingProbeSpec,
    fields: &CellFields,
) -> Result<(Phases, Vec<usize>), AnalysisError> {
    let phases = Phases {
        liquid: fields.require(&spec.liquid)?,
        solid: fields.require(&spec.solid)?,
        vapour: fields.require(&spec.vapour)?,
    };
    let species = spec
        .species
        .iter()
        .map(|s| fields.require(s))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((phases, species))
}

fn composition(fields: &CellFields, species: &[usize], x: [f64; 2]) -> Vec<f64> {
    species.iter().map(|&k| fields.value(k, x)).collect()
}

/// The crossings of `φ = ½` along the line `x_{1−axis} = at`, sampled every quarter
/// of a finest cell and refined by bisection: the coordinates along `axis`.
fn line_crossings(fields: &CellFields, k: usize, axis: usize, at: f64) -> Vec<f64> {
    let (lo, hi) = fields.bounds();
    let h = 0.25 * fields.finest_spacing()[axis];
    let n = ((hi[axis] - lo[axis]) / h).ceil() as usize;
    let point = |s: f64| {
        let mut x = [0.0; 2];
        x[axis] = s;
        x[1 - axis] = at;
        x
    };
    let f = |s: f64| fields.value(k, point(s)) - 0.5;
    let mut out = Vec::new();
    let mut prev = f(lo[axis]);
    for i in 1..=n {
        let s1 = (lo[axis] + i as f64 * h).min(hi[axis]);
        let s0 = lo[axis] + (i - 1) as f64 * h;
        let cur = f(s1);
        if prev.signum() != cur.signum() {
            let (mut a, mut b, mut fa) = (s0, s1, prev);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                let fm = f(m);
                if fm.signum() == fa.signum() {
                    a = m;
                    fa = fm;
                } else {
                    b = m;
                }
            }
            out.push(0.5 * (a + b));
        }
        prev = cur;
    }
    out
}

/// The drop's centre: on the symmetry axis (the low side of axis 0 when it is one,
/// else the vertical through the liquid's centroid), midway between the bottom and
/// top `φ_L = ½` crossings of the longest liquid interval (`φ_L > ½`) on that line.
pub fn drop_centre(fields: &CellFields, liquid: usize) -> Option<[f64; 2]> {
    let r = if fields.mirrored_low(0) {
        fields.bounds().0[0]
    } else {
        fields.centroid(liquid)[0]
    };
    let z = line_crossings(fields, liquid, 1, r);
    let mut best: Option<(f64, f64)> = None;
    for w in z.windows(2) {
        let mid = 0.5 * (w[0] + w[1]);
        if fields.value(liquid, [r, mid]) > 0.5 && best.is_none_or(|(a, b)| w[1] - w[0] > b - a) {
            best = Some((w[0], w[1]));
        }
    }
    best.map(|(a, b)| [r, 0.5 * (a + b)])
}

/// Fit a circle to `points`: with the centre on the axis `x₀ = axis` when given
/// (`x₀² + x₁² = 2 c x₁ + K` linear in `(c, K)`), else free
/// (`x₀² + x₁² = D x₀ + E x₁ + F`), by linear least squares (Kåsa).
pub fn fit_circle(points: &[[f64; 2]], axis: Option<f64>) -> Option<([f64; 2], f64)> {
    use nalgebra::{DMatrix, DVector};
    let n = points.len();
    let shift = axis.unwrap_or(0.0);
    let unknowns = if axis.is_some() { 2 } else { 3 };
    if n < unknowns + 1 {
        return None;
    }
    // Centre the data for conditioning.
    let mean = [
        points.iter().map(|p| p[0]).sum::<f64>() / n as f64,
        points.iter().map(|p| p[1]).sum::<f64>() / n as f64,
    ];
    let origin = [if axis.is_some() { shift } else { mean[0] }, mean[1]];
    let mut a = DMatrix::<f64>::zeros(n, unknowns);
    let mut b = DVector::<f64>::zeros(n);
    for (i, p) in points.iter().enumerate() {
        let (x, y) = (p[0] - origin[0], p[1] - origin[1]);
        b[i] = x * x + y * y;
        if axis.is_some() {
            a[(i, 0)] = 2.0 * y;
            a[(i, 1)] = 1.0;
        } else {
            a[(i, 0)] = 2.0 * x;
            a[(i, 1)] = 2.0 * y;
            a[(i, 2)] = 1.0;
        }
    }
    let sol = a.svd(true, true).solve(&b, 1e-14).ok()?;
    let (cx, cy, k) = if axis.is_some() {
        (0.0, sol[0], sol[1])
    } else {
        (sol[0], sol[1], sol[2])
    };
    let r2 = k + cx * cx + cy * cy;
    (r2 > 0.0).then(|| ([cx + origin[0], cy + origin[1]], r2.sqrt()))
}

/// The spherical cap fitted to the points of the liquid's `φ_L = ½` contour that
/// lie on the LV interface (`φ_V > φ_S` there) farther than `exclusion` from the
/// junction `t`; its apparent angle at the junction's height `z_T`:
/// `θ = acos((z_T − z_c)/R)` (180° for a sphere resting on the substrate).
pub fn fit_cap(fields: &CellFields, phases: Phases, t: [f64; 2], exclusion: f64) -> Option<CapFit> {
    let contour = fields.half_contour(phases.liquid);
    let points: Vec<[f64; 2]> = contour
        .segments
        .iter()
        .map(|[a, b]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])])
        .filter(|p| (p[0] - t[0]).hypot(p[1] - t[1]) > exclusion)
        .filter(|p| fields.value(phases.vapour, *p) > fields.value(phases.solid, *p))
        .collect();
    let axis = fields.mirrored_low(0).then(|| fields.bounds().0[0]);
    let (centre, radius) = fit_circle(&points, axis)?;
    let rms = (points
        .iter()
        .map(|p| ((p[0] - centre[0]).hypot(p[1] - centre[1]) - radius).powi(2))
        .sum::<f64>()
        / points.len() as f64)
        .sqrt();
    let c = (t[1] - centre[1]) / radius;
    Some(CapFit {
        centre,
        radius,
        angle: (-1.0..=1.0).contains(&c).then(|| c.acos()),
        points: points.len(),
        rms,
    })
}

fn circle_angles(
    fields: &CellFields,
    phases: Phases,
    t: [f64; 2],
    radius: f64,
) -> Result<CircleAngles, AnalysisError> {
    let circle = circle_crossings(fields, phases, t, radius)?;
    let angles = angles_on_circle(fields, phases, &circle);
    Ok(CircleAngles {
        radius,
        circle,
        angles,
    })
}

/// The diagnostics of one frame; `previous` is the previous frame's junction to
/// track from. An error for a missing field or a circle that leaves the domain.
pub fn frame_diagnostics(
    fields: &CellFields,
    spec: &WettingProbeSpec,
    scales: &WettingScales,
    time: f64,
    previous: Option<[f64; 2]>,
) -> Result<FrameDiagnostics, AnalysisError> {
    diagnostics(fields, spec, scales, time, previous, true)
}

/// [`frame_diagnostics`]; with `strict` false a circle that leaves the domain
/// leaves the circle's results empty instead of failing.
fn diagnostics(
    fields: &CellFields,
    spec: &WettingProbeSpec,
    scales: &WettingScales,
    time: f64,
    previous: Option<[f64; 2]>,
    strict: bool,
) -> Result<FrameDiagnostics, AnalysisError> {
    let (phases, species) = resolve(spec, fields)?;
    let search = JunctionSearch {
        max_residual: spec.max_residual,
        track_radius: spec.track_factor * scales.delta,
    };
    let junction = find_junction(
        fields,
        [phases.liquid, phases.solid, phases.vapour],
        previous,
        &search,
    );
    let volumes = [phases.liquid, phases.solid, phases.vapour].map(|k| fields.integral(k));
    // The bulk-liquid centre probe is the wetting drop's: only with a junction.
    let centre = junction
        .and_then(|_| drop_centre(fields, phases.liquid))
        .map(|p| CompositionProbe {
            point: p,
            composition: composition(fields, &species, p),
        });
    let mut out = FrameDiagnostics {
        time,
        junction,
        main: None,
        extra: Vec::new(),
        two_circles: None,
        centre,
        near_junction: None,
        composition_path: Vec::new(),
        cap: None,
        volumes,
    };
    let Some(j) = junction else {
        return Ok(out);
    };
    let t = j.position;
    let main = match circle_angles(fields, phases, t, spec.radius_factor * scales.delta) {
        Ok(m) => m,
        Err(AnalysisError::RadiusLeavesDomain { .. }) if !strict => return Ok(out),
        Err(e) => return Err(e),
    };
    let lenient = |r: Result<(), AnalysisError>| match r {
        Err(AnalysisError::RadiusLeavesDomain { .. }) if !strict => Ok(()),
        other => other,
    };
    for &k in &spec.extra_radius_factors {
        lenient(circle_angles(fields, phases, t, k * scales.delta).map(|c| out.extra.push(c)))?;
    }
    if let Some((k1, k2)) = spec.two_circles {
        let pair = circle_crossings(fields, phases, t, k1 * scales.delta).and_then(|inner| {
            circle_crossings(fields, phases, t, k2 * scales.delta).map(|outer| (inner, outer))
        });
        match pair {
            Ok((inner, outer)) => {
                out.two_circles = Some(angles_between_circles(fields, phases, &inner, &outer))
            }
            Err(e) => lenient(Err(e))?,
        }
    }
    out.near_junction = main
        .circle
        .liquid_arc_midpoint(fields, phases)
        .map(|w| main.circle.point(w))
        .map(|p| CompositionProbe {
            point: p,
            composition: composition(fields, &species, p),
        });
    let n = 360;
    out.composition_path = (0..n)
        .map(|s| {
            let w = 2.0 * PI * s as f64 / n as f64;
            let p = main.circle.point(w);
            let phi = [phases.liquid, phases.solid, phases.vapour].map(|k| fields.value(k, p));
            (w, phi, composition(fields, &species, p))
        })
        .collect();
    out.cap = fit_cap(fields, phases, t, spec.cap_exclusion_factor * scales.delta);
    out.main = Some(main);
    Ok(out)
}

/// One point of the phase-change indicator along the `φ_L = ½` contour.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PhaseChangePoint {
    /// Arc length from the drop's top (the contour point of largest `x₁`), m;
    /// signed when the contour passes through the top.
    pub arc_length: f64,
    /// The point.
    pub point: [f64; 2],
    /// `S = V_n − u·n̂` (m/s).
    pub s: f64,
    /// `S μ_L / σ_LV`.
    pub s_scaled: f64,
}

/// The `φ = ½` contour's segments chained into polylines (segment ends within
/// 1e-6 of a finest cell are one point).
fn chain(segments: &[[[f64; 2]; 2]], tol: f64) -> Vec<Vec<[f64; 2]>> {
    let mut used = vec![false; segments.len()];
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol;
    let mut lines = Vec::new();
    for s in 0..segments.len() {
        if used[s] {
            continue;
        }
        used[s] = true;
        let mut line = vec![segments[s][0], segments[s][1]];
        // Extend forwards (end → start) and backwards (start → end).
        loop {
            let end = *line.last().unwrap();
            let Some(k) = (0..segments.len()).find(|&k| !used[k] && close(segments[k][0], end))
            else {
                break;
            };
            used[k] = true;
            line.push(segments[k][1]);
        }
        loop {
            let start = line[0];
            let Some(k) = (0..segments.len()).find(|&k| !used[k] && close(segments[k][1], start))
            else {
                break;
            };
            used[k] = true;
            line.insert(0, segments[k][0]);
        }
        lines.push(line);
    }
    lines
}

/// The phase-change indicator `S = V_n − u·n̂` along the liquid's `φ_L = ½` contour
/// of `current` (the longest chained piece), `n̂` the outward normal of the liquid
/// (`−∇φ_L/|∇φ_L|`, taken perpendicular to the contour's chord through the
/// neighbouring points, which the bilinear gradient's direction is not to 1e-3) and `V_n` the contour's speed along it: the distance `s` with
/// `φ_L^prev(x − s n̂) = ½` over `dt` (exact for a translated profile, whatever
/// `dt`; points whose previous level lies within half a finest cell of a wall,
/// where the interpolant is extrapolated, are left out). So `S = (Dφ_L/Dt)/|∇φ_L|` is positive where liquid forms (condensation,
/// dissolution of the substrate) and negative where it is lost (evaporation), the
/// meanings spec §8 gives; with the inward normal `∇φ_L/|∇φ_L|` that the spec
/// writes, `v_n − u·n` would carry the opposite sign. `velocity` names the two
/// cell-centred velocity components in `current` (`None`: u = 0).
pub fn phase_change_profile(
    previous: &CellFields,
    current: &CellFields,
    dt: f64,
    spec: &WettingProbeSpec,
    scales: &WettingScales,
    velocity: Option<[&str; 2]>,
) -> Result<Vec<PhaseChangePoint>, AnalysisError> {
    let liquid = current.require(&spec.liquid)?;
    let liquid_prev = previous.require(&spec.liquid)?;
    let u = match velocity {
        Some([a, b]) => Some([current.require(a)?, current.require(b)?]),
        None => None,
    };
    let h = current.finest_spacing();
    let contour = current.half_contour(liquid);
    let lines = chain(&contour.segments, 1e-6 * h[0].min(h[1]));
    let Some(mut line) = lines.into_iter().max_by_key(|l| l.len()) else {
        return Ok(Vec::new());
    };
    // Orient from the top (largest x₁): a top at an end starts the line (arc
    // lengths ≥ 0, the meridian of an axisymmetric drop); a top inside it (a closed
    // plane drop) has arc lengths of both signs.
    if line
        .last()
        .zip(line.first())
        .is_some_and(|(l, f)| l[1] > f[1])
        && line.iter().all(|p| p[1] <= line[line.len() - 1][1])
    {
        line.reverse();
    }
    let top = line
        .iter()
        .enumerate()
        .max_by(|a, b| a.1[1].total_cmp(&b.1[1]))
        .map(|(i, _)| i)
        .unwrap_or(0);
    let reach = 4.0 * scales.delta;
    let mut out = Vec::new();
    for (part, dir) in [(&line[top..], 1.0), (&line[..=top], -1.0)] {
        let pts: Vec<[f64; 2]> = if dir > 0.0 {
            part.to_vec()
        } else {
            part.iter().rev().copied().collect()
        };
        let mut s_arc = 0.0;
        for (i, &x) in pts.iter().enumerate() {
            if i > 0 {
                s_arc += (x[0] - pts[i - 1][0]).hypot(x[1] - pts[i - 1][1]);
            }
            if dir < 0.0 && i == 0 {
                continue;
            }
            // The contour's normal (perpendicular to the chord through the
            // neighbouring points), oriented against ∇φ_L.
            let (before, after) = (pts[i.saturating_sub(1)], pts[(i + 1).min(pts.len() - 1)]);
            let chord = [after[0] - before[0], after[1] - before[1]];
            let length = chord[0].hypot(chord[1]);
            let g = current.gradient(liquid, x);
            if length == 0.0 {
                continue;
            }
            let mut n = [chord[1] / length, -chord[0] / length];
            if n[0] * g[0] + n[1] * g[1] > 0.0 {
                n = [-n[0], -n[1]];
            }
            let f = |s: f64| previous.value(liquid_prev, [x[0] - s * n[0], x[1] - s * n[1]]) - 0.5;
            // Bracket the previous level along the normal, then bisect.
            let step = 0.25 * h[0].min(h[1]);
            let f0 = f(0.0);
            let mut bracket = None;
            let mut k = 1.0;
            while k * step <= reach && bracket.is_none() {
                for s in [k * step, -k * step] {
                    let prev_s = s - s.signum() * step;
                    if f(s).signum() != f(prev_s).signum() || f0 == 0.0 {
                        bracket = Some(if f0 == 0.0 { (0.0, 0.0) } else { (prev_s, s) });
                        break;
                    }
                }
                k += 1.0;
            }
            let Some((mut a, mut b)) = bracket else {
                continue;
            };
            let mut fa = f(a);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                let fm = f(m);
                if fm.signum() == fa.signum() {
                    a = m;
                    fa = fm;
                } else {
                    b = m;
                }
            }
            let shift = 0.5 * (a + b);
            // The previous level found where the interpolant extrapolates (within half
            // a cell of a wall) is not the previous front.
            if !current.within_centres([x[0] - shift * n[0], x[1] - shift * n[1]]) {
                continue;
            }
            let v_n = shift / dt;
            let un = u.map_or(0.0, |[ua, ub]| {
                current.value(ua, x) * n[0] + current.value(ub, x) * n[1]
            });
            let s = v_n - un;
            out.push(PhaseChangePoint {
                arc_length: dir * s_arc,
                point: x,
                s,
                s_scaled: s * scales.mu_liquid / scales.sigma_lv,
            });
        }
    }
    out.sort_by(|a, b| a.arc_length.total_cmp(&b.arc_length));
    Ok(out)
}

/// The state a tracker keeps of the previous frame.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Previous {
    time: f64,
    junction: Option<[f64; 2]>,
    volumes: [f64; 3],
}

/// The diagnostics over consecutive frames: junction tracking, the junction's
/// velocity, `U_CL`, Ca and the volume rates by backward differences.
#[derive(Clone, Debug)]
pub struct WettingTracker {
    spec: WettingProbeSpec,
    scales: WettingScales,
    previous: Option<Previous>,
}

/// The rates of one frame against the previous one.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct FrameRates {
    /// `(T_n − T_{n−1})/(t_n − t_{n−1})`.
    pub junction_velocity: Option<[f64; 2]>,
    /// `U_CL = (R_n − R_{n−1})/(t_n − t_{n−1})`, `R = r_T`.
    pub contact_line_speed: Option<f64>,
    /// `μ_L U_CL / σ_LV`.
    pub capillary_number: Option<f64>,
    /// `d/dt ∫ φ dV` of liquid, solid, vapour.
    pub volume_rates: Option<[f64; 3]>,
}

impl WettingTracker {
    /// A tracker with no previous frame.
    pub fn new(spec: WettingProbeSpec, scales: WettingScales) -> Self {
        WettingTracker {
            spec,
            scales,
            previous: None,
        }
    }

    /// The probe configuration.
    pub fn spec(&self) -> &WettingProbeSpec {
        &self.spec
    }

    /// The scales.
    pub fn scales(&self) -> &WettingScales {
        &self.scales
    }

    /// The diagnostics of the next frame (time must increase) and its rates; an
    /// error for a missing field or a circle that leaves the domain.
    pub fn frame(
        &mut self,
        fields: &CellFields,
        time: f64,
    ) -> Result<(FrameDiagnostics, FrameRates), AnalysisError> {
        self.frame_with(fields, time, true)
    }

    fn frame_with(
        &mut self,
        fields: &CellFields,
        time: f64,
        strict: bool,
    ) -> Result<(FrameDiagnostics, FrameRates), AnalysisError> {
        let previous_junction = self.previous.and_then(|p| p.junction);
        let d = diagnostics(
            fields,
            &self.spec,
            &self.scales,
            time,
            previous_junction,
            strict,
        )?;
        let mut rates = FrameRates::default();
        if let Some(p) = self.previous.filter(|p| time > p.time) {
            let dt = time - p.time;
            if let (Some(a), Some(b)) = (p.junction, d.junction) {
                let v = [(b.position[0] - a[0]) / dt, (b.position[1] - a[1]) / dt];
                rates.junction_velocity = Some(v);
                rates.contact_line_speed = Some(v[0]);
                rates.capillary_number = Some(self.scales.mu_liquid * v[0] / self.scales.sigma_lv);
            }
            rates.volume_rates = Some(std::array::from_fn(|i| (d.volumes[i] - p.volumes[i]) / dt));
        }
        self.previous = Some(Previous {
            time,
            junction: d.junction.map(|j| j.position),
            volumes: d.volumes,
        });
        Ok((d, rates))
    }

    /// The names of [`Self::columns`], fixed by the spec.
    pub fn column_names(&self) -> Vec<String> {
        let mut names: Vec<String> = [
            "tj_r",
            "tj_z",
            "tj_residual",
            "tj_exact",
            "theta_1",
            "theta_2",
            "theta_3",
            "theta_L",
            "base_radius",
            "contact_line_speed",
            "capillary_number",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for s in &self.spec.species {
            names.push(format!("{s}_centre"));
        }
        for s in &self.spec.species {
            names.push(format!("{s}_tj"));
        }
        names.extend(
            [
                "theta_apparent",
                "volume_liquid",
                "volume_solid",
                "volume_vapour",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        names
    }

    /// The scalar columns of a run's CSV row at `time` (angles in degrees, the rest
    /// SI; `tj_exact` 1 or 0): the diagnostics of the frame of `forest` and
    /// `blocks` (the model's independent fields, as the solver holds them), every
    /// value `None` (an empty cell) where undefined — no junction, a circle leaving
    /// the domain, the first frame for rates — and all `None` but never an error
    /// for a model without the spec's three phases and species.
    pub fn columns(
        &mut self,
        forest: &Forest<2>,
        blocks: &[BlockData<2>],
        info: &ModelInfo,
        time: f64,
    ) -> Vec<(String, Option<f64>)> {
        let names = self.column_names();
        let values = CellFields::from_blocks(forest, blocks, info, Vec::new())
            .ok()
            .and_then(|f| self.frame_columns(&f, time).ok());
        match values {
            Some(v) => names.into_iter().zip(v).collect(),
            None => names.into_iter().map(|n| (n, None)).collect(),
        }
    }

    /// The values of [`Self::column_names`] for one frame of `fields`; an error for
    /// a missing field. A circle that leaves the domain gives `None` angles.
    pub fn frame_columns(
        &mut self,
        fields: &CellFields,
        time: f64,
    ) -> Result<Vec<Option<f64>>, AnalysisError> {
        let (d, rates) = self.frame_with(fields, time, false)?;
        Ok(self.row(&d, &rates))
    }

    /// The column values of computed diagnostics.
    pub fn row(&self, d: &FrameDiagnostics, rates: &FrameRates) -> Vec<Option<f64>> {
        let deg = |x: Option<f64>| x.map(f64::to_degrees);
        let angles = d.main.as_ref().map(|m| m.angles).unwrap_or_default();
        let j = d.junction;
        let mut row = vec![
            j.map(|j| j.position[0]),
            j.map(|j| j.position[1]),
            j.map(|j| j.residual),
            j.map(|j| if j.exact { 1.0 } else { 0.0 }),
            deg(angles.theta_1),
            deg(angles.theta_2),
            deg(angles.theta_3),
            deg(angles.theta_l),
            j.map(|j| j.position[0]),
            rates.contact_line_speed,
            rates.capillary_number,
        ];
        let n = self.spec.species.len();
        let probe = |p: &Option<CompositionProbe>, i: usize| p.as_ref().map(|p| p.composition[i]);
        for i in 0..n {
            row.push(probe(&d.centre, i));
        }
        for i in 0..n {
            row.push(probe(&d.near_junction, i));
        }
        row.push(d.cap.and_then(|c| c.angle).map(f64::to_degrees));
        row.extend(d.volumes.iter().map(|&v| Some(v)));
        row
    }
}

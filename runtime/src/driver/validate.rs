//! Validation of a [`RunConfig`] for a model and a dimension: every bad value is
//! reported at once, each naming its key, before anything is built or written. Beyond
//! the keys one by one: no NaN or infinity anywhere ([`non_finite_values`]), no shape
//! of the initial conditions entirely outside the domain, and the model's parameters
//! of the signs their physics requires ([`physical_sign`], read from each parameter's
//! declared doc: its meaning and unit).

use super::initial::Shape;
use super::schema::RunConfig;
use crate::flow::mac::FlowBoundary;
use crate::flow::timestep::CapillaryLimit;
use crate::mesh::{self, Boundary, Geometry, GHOSTS};
use crate::model::{Model, ModelInfo, ParamInfo};

/// Every problem found in a configuration, one per line.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError(pub Vec<String>);

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "invalid configuration:")?;
        for e in &self.0 {
            write!(f, "\n  - {e}")?;
        }
        Ok(())
    }
}
impl std::error::Error for ConfigError {}

const SIDE: [&str; 2] = ["low", "high"];

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// The configuration name of a domain side.
pub fn boundary_name(b: Boundary) -> &'static str {
    match b {
        Boundary::Wall => "wall",
        Boundary::SymmetryAxis => "symmetry",
        Boundary::Periodic => "periodic",
    }
}

/// The configuration name of a flow condition.
pub fn flow_boundary_name(b: FlowBoundary) -> &'static str {
    match b {
        FlowBoundary::NoSlip => "no_slip",
        FlowBoundary::FreeSlip => "free_slip",
        FlowBoundary::SymmetryAxis => "symmetry",
        FlowBoundary::Periodic => "periodic",
    }
}

/// Whether flow condition `flow` can sit on a domain side of kind `mesh`: walls take
/// no-slip or free-slip, the axis and periodic sides their own kind.
pub fn fits(flow: FlowBoundary, mesh: Boundary) -> bool {
    match flow {
        FlowBoundary::NoSlip | FlowBoundary::FreeSlip => mesh == Boundary::Wall,
        FlowBoundary::SymmetryAxis => mesh == Boundary::SymmetryAxis,
        FlowBoundary::Periodic => mesh == Boundary::Periodic,
    }
}

/// The sign a physical quantity must have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sign {
    /// `> 0`: an absolute temperature, a molar volume, a density, a viscosity.
    Positive,
    /// `≥ 0`: a kinetic coefficient (mobility), whose sign the second law fixes
    /// (the dissipation `Σ M μ²` or `∇μ · L ∇μ` is never negative).
    NonNegative,
}

/// The sign a parameter's physics requires, read from its declared doc comment
/// (`meaning, unit.`): thermodynamic temperature (unit `K`), molar volume
/// (`m³/mol`), mass density (`kg/m³`, "mass per volume") and dynamic viscosity
/// (`Pa s`, "viscosity") are positive; a mobility ("mobility", or a unit per
/// joule-second `…/(J s)`) is non-negative. `None`: the doc says nothing that fixes a
/// sign (energies, coefficients of either sign).
pub fn physical_sign(param: &ParamInfo) -> Option<Sign> {
    let doc = param.doc.trim().trim_end_matches('.');
    let lower = doc.to_lowercase();
    // The unit: what follows the last comma (`Temperature, K`).
    let unit = doc.rsplit(", ").next().unwrap_or("").trim();
    let unit = unit.split(" (").next().unwrap_or(unit).trim();
    if lower.contains("mobility") || unit.ends_with("/(J s)") {
        return Some(Sign::NonNegative);
    }
    let positive_unit = matches!(unit, "K" | "m³/mol" | "kg/m³" | "Pa s");
    let positive_word = lower.contains("temperature")
        || lower.contains("molar volume")
        || lower.contains("viscosity")
        || lower.contains("mass per volume");
    (positive_unit || positive_word).then_some(Sign::Positive)
}

/// Every parameter of `model` (its current values: the declared defaults with the
/// configuration's `[params]` set) whose sign [`physical_sign`] fixes and which has
/// the wrong one, each naming the parameter, its value, its doc and the key to set.
pub fn check_param_signs<const D: usize, M: Model<D> + ?Sized>(
    model: &M,
) -> Result<(), ConfigError> {
    let info = model.info();
    let mut e = Vec::new();
    for p in info.params {
        let (Some(sign), Some(v)) = (physical_sign(p), model.param(p.name)) else {
            continue;
        };
        let (ok, need) = match sign {
            Sign::Positive => (v > 0.0, "positive"),
            Sign::NonNegative => (v >= 0.0, "non-negative"),
        };
        if !ok {
            e.push(format!(
                "params.{} = {v}: must be {need} ({}) for model `{}`",
                p.name,
                p.doc.trim().trim_end_matches('.'),
                info.name
            ));
        }
    }
    if e.is_empty() {
        Ok(())
    } else {
        Err(ConfigError(e))
    }
}

/// Every NaN or infinite number anywhere in `config`, as `key.path = value`
/// (TOML accepts `nan` and `inf`; no key of a run takes them).
pub fn non_finite_values(config: &RunConfig) -> Vec<String> {
    fn walk(path: &str, v: &toml::Value, out: &mut Vec<String>) {
        match v {
            toml::Value::Float(x) if !x.is_finite() => out.push(format!("{path} = {x}")),
            toml::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    walk(&format!("{path}[{i}]"), x, out);
                }
            }
            toml::Value::Table(t) => {
                for (k, x) in t {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    walk(&p, x, out);
                }
            }
            toml::Value::Float(_)
            | toml::Value::String(_)
            | toml::Value::Integer(_)
            | toml::Value::Boolean(_)
            | toml::Value::Datetime(_) => {}
        }
    }
    let mut out = Vec::new();
    if let Ok(v) = toml::Value::try_from(config) {
        walk("", &v, &mut out);
    }
    out
}

/// Whether shape `s` (its sharp form, `d < 0`) meets the box `[lo, hi]`.
fn meets_box(s: &Shape, lo: &[f64], hi: &[f64]) -> bool {
    match s {
        Shape::Background { .. } | Shape::Noise { .. } => true,
        Shape::HalfSpace {
            axis, below, above, ..
        } => {
            let a = axis.unwrap_or(lo.len().saturating_sub(1));
            match (below, above, lo.get(a), hi.get(a)) {
                (Some(b), _, Some(l), _) => b > l,
                (None, Some(b), _, Some(h)) => b < h,
                _ => true,
            }
        }
        Shape::Sphere { centre, radius, .. } => {
            // The distance from the centre to the nearest point of the box.
            let d2: f64 = centre
                .iter()
                .zip(lo.iter().zip(hi))
                .map(|(&c, (&l, &h))| {
                    let nearest = c.clamp(l.min(h), h.max(l));
                    (c - nearest) * (c - nearest)
                })
                .sum();
            d2.sqrt() < *radius
        }
    }
}

impl RunConfig {
    /// Every problem with this configuration for a `dim`-dimensional run of the
    /// model described by `info`.
    pub fn validate(&self, info: &ModelInfo, dim: usize) -> Result<(), ConfigError> {
        let mut e: Vec<String> = non_finite_values(self)
            .into_iter()
            .map(|k| format!("{k}: every number of a configuration must be finite"))
            .collect();
        let d = &self.domain;
        let lo = d.lo.clone().unwrap_or(vec![0.0; dim]);
        if lo.len() != dim {
            e.push(format!(
                "domain.lo has {} entries, the run is {dim}-dimensional",
                lo.len()
            ));
        }
        if d.hi.len() != dim {
            e.push(format!(
                "domain.hi has {} entries, the run is {dim}-dimensional",
                d.hi.len()
            ));
        }
        if d.base_cells.len() != dim {
            e.push(format!(
                "domain.base_cells has {} entries, the run is {dim}-dimensional",
                d.base_cells.len()
            ));
        }
        for (a, (l, h)) in lo.iter().zip(&d.hi).enumerate() {
            if !(l.is_finite() && h.is_finite() && h > l) {
                e.push(format!(
                    "domain: axis {a} has size {} m (hi {h} − lo {l}); it must be positive",
                    h - l
                ));
            }
        }
        let bc = self.mesh.block_cells;
        let block_ok = bc.is_multiple_of(2) && bc >= 2 * GHOSTS;
        if !block_ok {
            e.push(format!(
                "mesh.block_cells {bc} must be even and at least {}",
                2 * GHOSTS
            ));
        }
        for (a, &n) in d.base_cells.iter().enumerate() {
            if n == 0 {
                e.push(format!("domain.base_cells[{a}] is 0; it must be positive"));
            } else if block_ok && !n.is_multiple_of(bc) {
                e.push(format!(
                    "domain.base_cells[{a}] = {n} is not a whole number of blocks of \
                     mesh.block_cells = {bc}"
                ));
            }
        }
        if let Some(b) = &d.boundary {
            if b.len() != dim {
                e.push(format!(
                    "domain.boundary has {} entries, the run is {dim}-dimensional",
                    b.len()
                ));
            }
        }
        if let Some(b) = &d.boundary {
            for (a, sides) in b.iter().enumerate() {
                let p = sides.map(|s| s == Boundary::Periodic);
                if p[0] != p[1] {
                    e.push(format!(
                        "domain.boundary[{a}]: periodic must be set on both sides"
                    ));
                }
            }
        }
        if d.geometry == Geometry::Axisymmetric {
            if dim != 2 {
                e.push(format!(
                    "domain: axisymmetric geometry needs 2 dimensions (r, z), not {dim}"
                ));
            }
            if lo.first().is_some_and(|&r| r < 0.0) {
                e.push(format!(
                    "domain.lo[0] = {} m: r must be non-negative",
                    lo[0]
                ));
            }
            if d.boundary
                .as_ref()
                .is_some_and(|b| b.first().is_some_and(|s| s[0] == Boundary::Periodic))
            {
                e.push("domain.boundary[0]: the r axis cannot be periodic".into());
            }
        }
        let m = &self.mesh;
        if m.band[0].partial_cmp(&m.band[1]) != Some(std::cmp::Ordering::Less) {
            e.push(format!(
                "mesh.band [{}, {}] must have low < high",
                m.band[0], m.band[1]
            ));
        }
        if let Some(t) = m.gradient_threshold {
            if !positive(t) {
                e.push(format!("mesh.gradient_threshold {t} must be positive"));
            }
        }
        if m.max_level > mesh::MAX_LEVEL {
            e.push(format!(
                "mesh.max_level {} above the supported {}",
                m.max_level,
                mesh::MAX_LEVEL
            ));
        }
        if let Some(g) = m.memory_limit_gib {
            if !positive(g) {
                e.push(format!("mesh.memory_limit_gib {g} must be positive"));
            }
        }
        if m.buffer > GHOSTS {
            e.push(format!(
                "mesh.buffer {} above the ghost width {GHOSTS}",
                m.buffer
            ));
        }
        let t = &self.time;
        if !positive(t.t_end) {
            e.push(format!("time.t_end {} s must be positive", t.t_end));
        }
        if !(t.cfl > 0.0 && t.cfl <= 1.0) {
            e.push(format!("time.cfl {} must lie in (0, 1]", t.cfl));
        }
        for (k, v) in [("time.dt_max", t.dt_max), ("time.dt_fixed", t.dt_fixed)] {
            if let Some(v) = v {
                if !positive(v) {
                    e.push(format!("{k} {v} s must be positive"));
                }
            }
        }
        if t.dt_every == 0 {
            e.push("time.dt_every must be at least 1".into());
        }
        for (name, v) in &self.params {
            if !info.params.iter().any(|p| p.name == name) {
                let known: Vec<_> = info.params.iter().map(|p| p.name).collect();
                e.push(format!(
                    "params.{name}: model `{}` has no such parameter (known: {})",
                    info.name,
                    known.join(", ")
                ));
            } else if !v.is_finite() {
                e.push(format!("params.{name} = {v} must be finite"));
            }
        }
        let ic = &self.initial;
        if !positive(ic.width) {
            e.push(format!("initial.width {} m must be positive", ic.width));
        }
        let known: Vec<&str> = info.fields.iter().map(|f| f.name).collect();
        for (i, s) in ic.shapes.iter().enumerate() {
            for (name, v) in s.values() {
                if !known.contains(&name.as_str()) {
                    let dep = info.dependent.iter().any(|d| d.name == name);
                    e.push(if dep {
                        format!(
                            "initial.shapes[{i}]: `{name}` is a dependent field of `{}`; set the independent ones ({})",
                            info.name,
                            known.join(", ")
                        )
                    } else {
                        format!(
                            "initial.shapes[{i}]: model `{}` has no field `{name}` (fields: {})",
                            info.name,
                            known.join(", ")
                        )
                    });
                }
                if !v.is_finite() {
                    e.push(format!(
                        "initial.shapes[{i}].values.{name} = {v} must be finite"
                    ));
                }
            }
            match s {
                Shape::Background { .. } => {}
                Shape::Noise { amplitude, .. } => {
                    if !(amplitude.is_finite() && *amplitude >= 0.0) {
                        e.push(format!(
                            "initial.shapes[{i}]: noise amplitude {amplitude} must be finite and ≥ 0"
                        ));
                    }
                }
                Shape::HalfSpace {
                    axis,
                    below,
                    above,
                    width,
                    ..
                } => {
                    if axis.is_some_and(|a| a >= dim) {
                        e.push(format!(
                            "initial.shapes[{i}]: axis {} out of range for {dim} dimensions",
                            axis.unwrap()
                        ));
                    }
                    if below.is_some() == above.is_some() {
                        e.push(format!("initial.shapes[{i}]: a half_space needs exactly one of `below`, `above`"));
                    }
                    if width.is_some_and(|w| !positive(w)) {
                        e.push(format!("initial.shapes[{i}]: width must be positive"));
                    }
                }
                Shape::Sphere {
                    centre,
                    radius,
                    width,
                    ..
                } => {
                    if centre.len() != dim {
                        e.push(format!("initial.shapes[{i}]: centre has {} entries, the run is {dim}-dimensional", centre.len()));
                    }
                    if !positive(*radius) {
                        e.push(format!(
                            "initial.shapes[{i}]: radius {radius} m must be positive"
                        ));
                    }
                    if width.is_some_and(|w| !positive(w)) {
                        e.push(format!("initial.shapes[{i}]: width must be positive"));
                    }
                }
            }
        }
        let finite_box =
            lo.len() == dim && d.hi.len() == dim && lo.iter().chain(&d.hi).all(|v| v.is_finite());
        if finite_box {
            for (i, s) in ic.shapes.iter().enumerate() {
                let well_formed = match s {
                    Shape::Background { .. } | Shape::Noise { .. } => true,
                    Shape::HalfSpace { axis, .. } => axis.is_none_or(|a| a < dim),
                    Shape::Sphere { centre, radius, .. } => {
                        centre.len() == dim
                            && positive(*radius)
                            && centre.iter().all(|c| c.is_finite())
                    }
                };
                if well_formed && !meets_box(s, &lo, &d.hi) {
                    e.push(format!(
                        "initial.shapes[{i}]: the {} lies entirely outside the domain \
                         [{lo:?}, {:?}] m, so it would set nothing",
                        s.kind(),
                        d.hi
                    ));
                }
            }
        }
        for f in &known {
            let covered = ic
                .shapes
                .iter()
                .any(|s| matches!(s, Shape::Background { values } | Shape::Noise { values, .. } if values.contains_key(*f)));
            if !covered {
                e.push(format!(
                    "initial: field `{f}` has no value in a `background` or `noise` shape"
                ));
            }
        }
        self.validate_flow(info, dim, &mut e);
        self.validate_wetting(info, dim, &mut e);
        if e.is_empty() {
            Ok(())
        } else {
            Err(ConfigError(e))
        }
    }

    /// The `[wetting]` section: a 2D run, fields of the model in the three roles and
    /// in the probed species, probe factors positive.
    fn validate_wetting(&self, info: &ModelInfo, dim: usize, e: &mut Vec<String>) {
        let Some(w) = &self.wetting else {
            return;
        };
        if dim != 2 {
            // `Coupling::wetting_columns` refuses it too, after validation.
            e.push(format!(
                "wetting: the diagnostics are 2D (Cartesian or axisymmetric), the run is \
                 {dim}-dimensional"
            ));
        }
        let known: Vec<&str> = info
            .fields
            .iter()
            .map(|f| f.name)
            .chain(info.dependent.iter().map(|d| d.name))
            .collect();
        let roles = [
            ("liquid", &w.liquid),
            ("solid", &w.solid),
            ("vapour", &w.vapour),
        ];
        for (role, name) in roles
            .into_iter()
            .chain(w.species.iter().map(|s| ("species", s)))
        {
            if !known.contains(&name.as_str()) {
                e.push(format!(
                    "wetting.{role}: the model has no field `{name}` (its fields: {})",
                    known.join(", ")
                ));
            }
        }
        let factors = std::iter::once(("radius_factor", w.radius_factor))
            .chain(
                w.extra_radius_factors
                    .iter()
                    .map(|&k| ("extra_radius_factors", k)),
            )
            .chain(
                w.two_circles
                    .iter()
                    .flat_map(|&(a, b)| [("two_circles", a), ("two_circles", b)]),
            )
            .chain([
                ("track_factor", w.track_factor),
                ("cap_exclusion_factor", w.cap_exclusion_factor),
                ("max_residual", w.max_residual),
            ])
            .chain(w.delta.map(|d| ("delta", d)));
        for (key, v) in factors {
            if !(v.is_finite() && v > 0.0) {
                e.push(format!("wetting.{key}: {v} must be positive"));
            }
        }
    }

    fn validate_flow(&self, info: &ModelInfo, dim: usize, e: &mut Vec<String>) {
        let Some(f) = &self.flow else {
            return;
        };
        if !info.has_flow {
            e.push(format!(
                "flow: model `{}` declares no density and viscosity, so it cannot be coupled \
                 to the flow; remove the [flow] section",
                info.name
            ));
        }
        if dim != 2 {
            e.push(format!(
                "flow: the coupled flow solver is 2D (Cartesian or axisymmetric), the run is \
                 {dim}-dimensional"
            ));
            return;
        }
        let mesh = self.boundaries(2);
        if let Some(b) = &f.boundary {
            if b.len() != 2 {
                e.push(format!(
                    "flow.boundary has {} entries, the run is 2-dimensional",
                    b.len()
                ));
            } else {
                for (a, sides) in b.iter().enumerate() {
                    for (s, k) in sides.iter().enumerate() {
                        if !fits(*k, mesh[a][s]) {
                            let allowed = match mesh[a][s] {
                                Boundary::Wall => "no_slip or free_slip",
                                Boundary::SymmetryAxis => "symmetry",
                                Boundary::Periodic => "periodic",
                            };
                            e.push(format!(
                                "flow.boundary[{a}][{s}] (axis {a}, {} side) is `{}` but \
                                 domain.boundary there is `{}`; it must be {allowed}",
                                SIDE[s],
                                flow_boundary_name(*k),
                                boundary_name(mesh[a][s])
                            ));
                        }
                    }
                }
            }
        }
        let g = f.gravity;
        if g.iter().any(|v| !v.is_finite()) {
            e.push(format!("flow.gravity {g:?} m/s² must be finite"));
        } else if self.domain.geometry == Geometry::Axisymmetric && g[0] != 0.0 {
            e.push(format!(
                "flow.gravity[0] = {} m/s²: in axisymmetric geometry gravity must lie along \
                 the axis (g_r = 0)",
                g[0]
            ));
        }
        if !(f.cfl > 0.0 && f.cfl <= 1.0) {
            e.push(format!("flow.cfl {} must lie in (0, 1]", f.cfl));
        }
        for (k, v) in [
            ("flow.viscous_tolerance", f.viscous_tolerance),
            ("flow.pressure_tolerance", f.pressure_tolerance),
        ] {
            if !(v > 0.0 && v < 1.0) {
                e.push(format!("{k} {v} must lie in (0, 1)"));
            }
        }
        if f.max_iterations == 0 {
            e.push("flow.max_iterations must be at least 1".into());
        }
        if f.model_substeps == Some(0) {
            e.push("flow.model_substeps must be at least 1 (or absent: no sub-steps)".into());
        }
        if let Some(s) = f.surface_tension {
            if !positive(s) {
                e.push(format!("flow.surface_tension {s} J/m² must be positive"));
            }
        }
        if f.capillary_limit != CapillaryLimit::Brackbill && f.surface_tension.is_none() {
            e.push(format!(
                "flow.capillary_limit = \"{}\" needs flow.surface_tension (the largest σ, J/m²)",
                f.capillary_limit.name()
            ));
        }
        let u = f.initial_velocity;
        if u.iter().any(|v| !v.is_finite()) {
            e.push(format!("flow.initial_velocity {u:?} m/s must be finite"));
        } else if mesh[0][0] == Boundary::SymmetryAxis && u[0] != 0.0 {
            e.push(format!(
                "flow.initial_velocity[0] = {} m/s: a radial velocity is not allowed with a \
                 symmetry axis (u_r = 0 at r = 0)",
                u[0]
            ));
        }
    }
}

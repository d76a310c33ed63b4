//! Initial conditions: a list of shapes, each assigning values to named model fields;
//! later shapes override earlier ones through the smoothed indicator
//! `χ = ½ (1 − tanh(2 d / W))` of the signed distance `d` to the shape (negative
//! inside) and interface width `W`: `ψ ← (1 − χ) ψ + χ v`.
//!
//! A `noise` shape (spinodal problems) sets `ψ = m + a ξ` everywhere (`χ = 1`): `ξ`
//! uniform in `[−1, 1)`, a hash of the seed, the field and the global index of the
//! finest-level cell (`max_level`) holding the point, so the field does not depend
//! on the order cells are visited nor on the thread count; a coarser cell takes the
//! value at its centroid. After sampling, each field a noise shape sets (and no later
//! shape overrides) is shifted by a constant so that its volume mean
//! `Σ V_c ψ_c / Σ V_c` is `m` to round-off.
//!
//! [`initial_state`] samples them on the forest adapted around them, refusing a level
//! whose leaf count would not fit in memory before its data exist
//! ([`super::estimate`]), and [`check_initial_state`] holds the sampled state to what
//! the model and the second law require before anything is written.

use super::estimate::{bytes_per_cell, MemoryLimit};
use super::schema::RunConfig;
use super::validate::ConfigError;
use crate::mesh::{BlockData, Forest};
use crate::model::{Model, ModelInfo, Point};
use crate::solver::operators::volume_sum;
use crate::solver::simulation::adapted_initial;
use crate::solver::RegridPolicy;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Initial conditions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialConfig {
    /// Interface width `W`, m (> 0): the 88 %–12 % distance of the tanh profile.
    pub width: f64,
    /// Shapes in order, later ones overriding earlier ones.
    pub shapes: Vec<Shape>,
}

/// One shape of the initial condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// The whole domain.
    Background {
        /// Field name → value.
        values: BTreeMap<String, f64>,
    },
    /// The half-space `x_axis < below` (or `x_axis > above`).
    HalfSpace {
        /// Axis index; default the last one (z).
        #[serde(default)]
        axis: Option<usize>,
        /// Inside where the coordinate is below this, m.
        #[serde(default)]
        below: Option<f64>,
        /// Inside where the coordinate is above this, m.
        #[serde(default)]
        above: Option<f64>,
        /// Override of the interface width, m.
        #[serde(default)]
        width: Option<f64>,
        /// Field name → value.
        values: BTreeMap<String, f64>,
    },
    /// Seeded noise over the whole domain: `ψ = m + amplitude ξ`, `ξ` uniform in
    /// `[−1, 1)` per finest-level cell, the volume mean exactly `m`.
    Noise {
        /// Field name → its mean `m`.
        values: BTreeMap<String, f64>,
        /// The half-width `a` of the noise (≥ 0).
        amplitude: f64,
        /// The seed of `ξ`.
        #[serde(default)]
        seed: u64,
    },
    /// A sphere (disc in 2D Cartesian, sphere in axisymmetric) of centre and radius.
    Sphere {
        /// Centre, m, one entry per dimension.
        centre: Vec<f64>,
        /// Radius, m (> 0).
        radius: f64,
        /// Override of the interface width, m.
        #[serde(default)]
        width: Option<f64>,
        /// Field name → value.
        values: BTreeMap<String, f64>,
    },
}

impl Shape {
    /// The shape's `kind` as a configuration writes it.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Background { .. } => "background",
            Shape::HalfSpace { .. } => "half_space",
            Shape::Noise { .. } => "noise",
            Shape::Sphere { .. } => "sphere",
        }
    }

    /// Field name → value.
    pub fn values(&self) -> &BTreeMap<String, f64> {
        match self {
            Shape::Background { values }
            | Shape::Noise { values, .. }
            | Shape::HalfSpace { values, .. }
            | Shape::Sphere { values, .. } => values,
        }
    }

    /// The smoothed indicator χ at `x` with default width `w`.
    pub fn indicator(&self, x: &[f64], w: f64) -> f64 {
        let (d, w) = match self {
            Shape::Background { .. } | Shape::Noise { .. } => return 1.0,
            Shape::HalfSpace {
                axis,
                below,
                above,
                width,
                ..
            } => {
                let a = axis.unwrap_or(x.len() - 1);
                let d = match (below, above) {
                    (Some(h), _) => x[a] - h,
                    (None, Some(h)) => h - x[a],
                    (None, None) => f64::INFINITY,
                };
                (d, width.unwrap_or(w))
            }
            Shape::Sphere {
                centre,
                radius,
                width,
                ..
            } => {
                let r2: f64 = x.iter().zip(centre).map(|(x, c)| (x - c) * (x - c)).sum();
                (r2.sqrt() - radius, width.unwrap_or(w))
            }
        };
        0.5 * (1.0 - (2.0 * d / w).tanh())
    }
}

/// `ξ ∈ [−1, 1)` of the seed, the field `k` and the global finest-level cell `cell`:
/// splitmix64 (Steele, Lea & Flood 2014) chained over the words, its top 53 bits
/// as the fraction.
pub fn noise_value(seed: u64, field: usize, cell: &[i64]) -> f64 {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    let mut h = mix(seed);
    h = mix(h ^ field as u64);
    for &i in cell {
        h = mix(h ^ i as u64);
    }
    (h >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

impl RunConfig {
    /// The global index of the finest-level cell (level `mesh.max_level`) holding
    /// `x`: `⌊(x_a − lo_a) / h_a⌋` with `h_a` the level-0 cell size over `2^max_level`.
    fn finest_cell(&self, x: &[f64]) -> Vec<i64> {
        let d = &self.domain;
        let lo = d.lo.clone().unwrap_or(vec![0.0; x.len()]);
        let scale = f64::from(1u32 << self.mesh.max_level.min(30));
        x.iter()
            .enumerate()
            .map(|(a, &xa)| {
                let h = (d.hi[a] - lo[a]) / (d.base_cells[a] as f64 * scale);
                ((xa - lo[a]) / h).floor() as i64
            })
            .collect()
    }

    /// The initial fields at `x` into `out` (independent fields of `info`, in order).
    pub fn initial_value(&self, info: &ModelInfo, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for s in &self.initial.shapes {
            let chi = s.indicator(x, self.initial.width);
            for (name, v) in s.values() {
                if let Some(k) = info.fields.iter().position(|f| f.name == name) {
                    let v = match s {
                        Shape::Noise {
                            amplitude, seed, ..
                        } => v + amplitude * noise_value(*seed, k, &self.finest_cell(x)),
                        Shape::Background { .. }
                        | Shape::HalfSpace { .. }
                        | Shape::Sphere { .. } => *v,
                    };
                    out[k] = (1.0 - chi) * out[k] + chi * v;
                }
            }
        }
    }

    /// The fields whose last setting shape is a `noise` shape, with their means:
    /// `(field index, m)`.
    pub fn noise_means(&self, info: &ModelInfo) -> Vec<(usize, f64)> {
        info.fields
            .iter()
            .enumerate()
            .filter_map(|(k, f)| {
                let last = self
                    .initial
                    .shapes
                    .iter()
                    .rev()
                    .find(|s| s.values().contains_key(f.name))?;
                match last {
                    Shape::Noise { values, .. } => Some((k, values[f.name])),
                    Shape::Background { .. } | Shape::HalfSpace { .. } | Shape::Sphere { .. } => {
                        None
                    }
                }
            })
            .collect()
    }

    /// Shift each field of [`Self::noise_means`] by a constant so that its volume
    /// mean over the leaves of `forest` is its `m` (to round-off).
    pub fn correct_noise_means<const D: usize>(
        &self,
        info: &ModelInfo,
        forest: &Forest<D>,
        blocks: &mut [BlockData<D>],
    ) {
        let means = self.noise_means(info);
        if means.is_empty() {
            return;
        }
        let layout = forest.layout();
        let volume = volume_sum(forest, |_, _| 1.0);
        let shifts: Vec<(usize, f64)> = means
            .into_iter()
            .map(|(k, m)| {
                (
                    k,
                    m - volume_sum(forest, |b, c| blocks[b].get(k, c)) / volume,
                )
            })
            .collect();
        for b in blocks.iter_mut() {
            for c in layout.interior().iter() {
                for &(k, shift) in &shifts {
                    let v = b.get(k, c);
                    b.set(k, c, v + shift);
                }
            }
        }
    }
}

/// The forest adapted around `initial` and its sampled data by the loop of
/// `Simulation::with_initial(model, base, policy, initial)`
/// ([`adapted_initial`]: refine every leaf the policy flags, resample, up to
/// `max_level` times), except that every
/// adapted forest's leaf count, projected to `max_level` (each further level
/// multiplying the cells of the finest one by at least `2^(D−1)`: they line
/// interfaces of fixed physical width), is held to `limit` before its data are
/// sampled.
pub fn initial_state<const D: usize>(
    info: &ModelInfo,
    base: Forest<D>,
    policy: Option<RegridPolicy>,
    limit: &MemoryLimit,
    initial: impl Fn([f64; D], &mut [f64]),
) -> Result<(Forest<D>, Vec<BlockData<D>>), ConfigError> {
    let per_cell = bytes_per_cell(D, info.fields.len(), base.layout().n);
    let per_block = base.layout().interior_cells() as f64;
    let Some(max_level) = policy.map(|p| p.max_level) else {
        return adapted_initial(info, base, policy, initial, |_, _| Ok(()));
    };
    adapted_initial(info, base, policy, initial, |level, next| {
        // Each further level at least doubles (in 2D; ×2^(D−1)) the cells along the
        // interfaces, whose band has a fixed physical width.
        let leaves = next.len() as f64 * per_block;
        let finest = next.leaves().iter().filter(|k| k.level == level).count() as f64 * per_block;
        let growth = 2f64.powi(((D - 1) * usize::from(max_level - level)) as i32);
        limit.check(
            &format!(
                "mesh.max_level = {max_level}: the initial conditions refined to level {level} \
                 have {leaves:.3e} leaf cells, {finest:.3e} of them at level {level}, and \
                 every further level multiplies those by at least {}, so the mesh \
                 needs at least",
                1usize << (D - 1)
            ),
            leaves - finest + finest * growth,
            per_cell,
        )
    })
}

/// The shapes of the initial conditions whose smoothed indicator exceeds 10⁻³ at `x`
/// (the ones whose values the state there blends), as `shapes[i] (kind)`.
fn shapes_at(config: &RunConfig, x: &[f64]) -> Vec<String> {
    config
        .initial
        .shapes
        .iter()
        .enumerate()
        .filter(|(_, s)| s.indicator(x, config.initial.width) > 1e-3)
        .map(|(i, s)| format!("initial.shapes[{i}] ({})", s.kind()))
        .collect()
}

/// Hold the sampled initial state (`forest`, `blocks`: one block per leaf, interiors)
/// to what a run needs before anything is written: every value finite, every cell
/// inside the domain of the model's expressions ([`Model::check_domain`], the check
/// the kernels make after every step), and the model's kinetics consistent with the
/// second law at every cell: Allen–Cahn mobilities `M ≥ 0`, the symmetric part of the
/// Onsager matrix `L` positive semi-definite (its least eigenvalue
/// `≥ −1e-12 max |L|`), and, for a model with flow, density and viscosity positive.
/// The first violation is an error naming the cell's coordinates and the shapes that
/// set the state there.
pub fn check_initial_state<const D: usize, M: Model<D> + ?Sized>(
    model: &M,
    config: &RunConfig,
    forest: &Forest<D>,
    blocks: &[BlockData<D>],
) -> Result<(), ConfigError> {
    let info = model.info();
    let n = info.fields.len();
    let layout = forest.layout();
    let mut value = vec![0.0; n];
    let zeros = vec![0.0; n];
    let zero_grad = vec![[0.0; D]; n];
    let mut mobility = vec![0.0; n];
    let mut onsager = vec![0.0; n * n];
    let refuse = |x: &[f64], what: String| {
        let shapes = shapes_at(config, x);
        let set_by = if shapes.is_empty() {
            String::new()
        } else {
            format!(" (blending {})", shapes.join(", "))
        };
        Err(ConfigError(vec![format!(
            "initial: the state at {x:?} m{set_by} {what}"
        )]))
    };
    for id in forest.ids() {
        let geom = forest.geometry(id);
        let b = &blocks[id.0];
        for c in layout.interior().iter() {
            for (k, v) in value.iter_mut().enumerate() {
                *v = b.get(k, c);
            }
            let x = geom.cell_centroid(c);
            if let Some(k) = value.iter().position(|v| !v.is_finite()) {
                return refuse(
                    &x,
                    format!(
                        "has the non-finite value {} of `{}`",
                        value[k], info.fields[k].name
                    ),
                );
            }
            let p = Point {
                value: &value,
                grad: &zero_grad,
                potential: &zeros,
                grad_potential: &zero_grad,
                coord: x,
            };
            if let Err(e) = model.check_domain(&p) {
                let state: Vec<String> = info
                    .fields
                    .iter()
                    .zip(&value)
                    .map(|(f, v)| format!("{} = {v}", f.name))
                    .collect();
                return refuse(
                    &x,
                    format!(
                        "({}) is outside the domain of model `{}`: {e}",
                        state.join(", "),
                        info.name
                    ),
                );
            }
            model.allen_cahn_mobility(&p, &mut mobility);
            if let Some(k) = mobility.iter().position(|m| m.is_nan() || *m < 0.0) {
                return refuse(
                    &x,
                    format!(
                        "gives the Allen–Cahn mobility {} of `{}`; the second law needs M ≥ 0                          (check the mobility parameters)",
                        mobility[k], info.fields[k].name
                    ),
                );
            }
            model.onsager_matrix(&p, &mut onsager);
            let scale = onsager.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if onsager.iter().any(|v| !v.is_finite()) {
                return refuse(&x, "gives a non-finite Onsager matrix".into());
            }
            if scale > 0.0 {
                let sym = nalgebra::DMatrix::from_fn(n, n, |i, j| {
                    0.5 * (onsager[i * n + j] + onsager[j * n + i])
                });
                let least = sym.symmetric_eigenvalues().min();
                if least < -1e-12 * scale {
                    return refuse(
                        &x,
                        format!(
                            "gives an Onsager matrix with the eigenvalue {least:e} < 0; the \
                             second law needs it positive semi-definite (check the mobility \
                             parameters)"
                        ),
                    );
                }
            }
            if info.has_flow {
                let (rho, eta) = (model.density(&p), model.viscosity(&p));
                if !(rho > 0.0 && rho.is_finite() && eta > 0.0 && eta.is_finite()) {
                    return refuse(
                        &x,
                        format!(
                            "gives density {rho} and viscosity {eta}; the flow needs both \
                             positive (check the density and viscosity parameters)"
                        ),
                    );
                }
            }
        }
    }
    Ok(())
}

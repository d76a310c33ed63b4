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

use super::schema::RunConfig;
use crate::model::{Model, ModelInfo};
use crate::solver::operators::volume_sum;
use crate::solver::Simulation;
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
    /// mean over the leaves of `sim` is its `m` (to round-off).
    pub fn correct_noise_means<const D: usize, M: Model<D>>(
        &self,
        info: &ModelInfo,
        sim: &mut Simulation<D, M>,
    ) {
        let means = self.noise_means(info);
        if means.is_empty() {
            return;
        }
        let forest = sim.forest();
        let layout = forest.layout();
        let volume = volume_sum(forest, |_, _| 1.0);
        let blocks = sim.blocks();
        let shifts: Vec<(usize, f64)> = means
            .into_iter()
            .map(|(k, m)| {
                (
                    k,
                    m - volume_sum(forest, |b, c| blocks[b].get(k, c)) / volume,
                )
            })
            .collect();
        for b in sim.blocks_mut() {
            for c in layout.interior().iter() {
                for &(k, shift) in &shifts {
                    let v = b.get(k, c);
                    b.set(k, c, v + shift);
                }
            }
        }
    }
}

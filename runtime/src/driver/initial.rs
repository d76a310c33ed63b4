//! Initial conditions: a list of shapes, each assigning values to named model fields;
//! later shapes override earlier ones through the smoothed indicator
//! `χ = ½ (1 − tanh(2 d / W))` of the signed distance `d` to the shape (negative
//! inside) and interface width `W`: `ψ ← (1 − χ) ψ + χ v`.

use super::schema::RunConfig;
use crate::model::ModelInfo;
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
            | Shape::HalfSpace { values, .. }
            | Shape::Sphere { values, .. } => values,
        }
    }

    /// The smoothed indicator χ at `x` with default width `w`.
    pub fn indicator(&self, x: &[f64], w: f64) -> f64 {
        let (d, w) = match self {
            Shape::Background { .. } => return 1.0,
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

impl RunConfig {
    /// The initial fields at `x` into `out` (independent fields of `info`, in order).
    pub fn initial_value(&self, info: &ModelInfo, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for s in &self.initial.shapes {
            let chi = s.indicator(x, self.initial.width);
            for (name, v) in s.values() {
                if let Some(k) = info.fields.iter().position(|f| f.name == name) {
                    out[k] = (1.0 - chi) * out[k] + chi * v;
                }
            }
        }
    }
}

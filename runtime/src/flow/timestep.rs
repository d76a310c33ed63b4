//! The stable time step of the coupled flow–phase-field step, `Δt = min_k Δt_k` over
//! the limits that apply, and which one binds:
//! - advective CFL `Δt ≤ C min_f h_f/|u_f|` over every leaf face (`h_f` the cell size
//!   of the face's leaf along its normal, so the finest cells bind where they carry
//!   the fastest flow; a coarse face at a coarse–fine interface holds the mean of the
//!   fine ones and never binds before them);
//! - capillary, one of two criteria for an explicit capillary force ([`CapillaryLimit`]),
//!   `h` the finest cell size, `ρ̄ = (ρ_min + ρ_max)/2`:
//!   - Brackbill, Kothe & Zemach (1992, eq. 61), the inviscid bound of the shortest
//!     capillary wave, `Δt ≤ sqrt(ρ̄ h³/(2π σ))`;
//!   - Galusinski & Vigneaux (2008, J. Comput. Phys. 227, 6140), for an explicit
//!     capillary force with an implicit viscous step, which damps the shortest
//!     capillary waves: `Δt ≤ ½ (C₂ τ_μ + sqrt((C₂ τ_μ)² + 4 C₁ τ_ρ²))` with
//!     `τ_μ = μ_min h/σ`, `τ_ρ = sqrt(ρ̄ h³/σ)` and their constants `C₁ = 0.01`,
//!     `C₂ = 10`. It tends to `sqrt(C₁) τ_ρ` (a quarter of the first) when viscosity
//!     is negligible at the grid scale and to `C₂ μ_min h/σ` when it dominates, the
//!     regime of an Ohnesorge number `μ/sqrt(ρσh)` of order one or more at the cell
//!     size. `μ_min` is the smallest viscosity in the domain: the least damped
//!     interface binds (a mean would credit a fluid–solid viscosity contrast of 1e5
//!     with damping that the fluid–fluid interfaces do not have);
//! - explicit viscous, only when asked (the viscous step is implicit):
//!   `Δt ≤ ρ_min/(4 μ_max Σ_a 1/h_a²)`, the forward-Euler bound `2/λ` with
//!   `λ = 2 (μ/ρ) Σ_a 4/h_a²` bounding the spectrum of the discrete stress operator
//!   `∇·[μ(∇u + ∇uᵀ)]/ρ = (μ/ρ)(∇²u + ∇∇·u)` (each of the two parts is bounded by
//!   `(μ/ρ) Σ_a 4/h_a²`, the largest eigenvalue of the discrete `−∇²`);
//! - the phase-field and diffusion limits, computed by the model solver and passed in
//!   as numbers, and the caller's ceiling.

use crate::mesh::{FaceData, Forest};
use rayon::prelude::*;
use std::fmt;

/// One bound on the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Limit {
    /// `C h/|u|`.
    Advective,
    /// `sqrt(ρ̄ h³/(2π σ))`.
    Capillary,
    /// `ρ_min/(4 μ_max Σ 1/h²)`.
    Viscous,
    /// The model's phase-field (Allen–Cahn / Cahn–Hilliard) limit.
    PhaseField,
    /// The model's diffusion limit.
    Diffusion,
    /// The caller's largest allowed step.
    Ceiling,
}

impl Limit {
    /// Every limit, in report order.
    pub const ALL: [Limit; 6] = [
        Limit::Advective,
        Limit::Capillary,
        Limit::Viscous,
        Limit::PhaseField,
        Limit::Diffusion,
        Limit::Ceiling,
    ];

    /// The limit's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Limit::Advective => "advective CFL",
            Limit::Capillary => "capillary",
            Limit::Viscous => "viscous",
            Limit::PhaseField => "phase field",
            Limit::Diffusion => "diffusion",
            Limit::Ceiling => "ceiling",
        }
    }
}

/// Which criterion bounds the step of the explicit capillary force (see the module
/// documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CapillaryLimit {
    /// `sqrt(ρ̄ h³/(2π σ))` (Brackbill, Kothe & Zemach 1992).
    #[default]
    Brackbill,
    /// `½ (C₂ τ_μ + sqrt((C₂ τ_μ)² + 4 C₁ τ_ρ²))` (Galusinski & Vigneaux 2008).
    GalusinskiVigneaux,
}

impl CapillaryLimit {
    /// Every criterion.
    pub const ALL: [CapillaryLimit; 2] = [
        CapillaryLimit::Brackbill,
        CapillaryLimit::GalusinskiVigneaux,
    ];

    /// Galusinski & Vigneaux's constant of the inertial time `τ_ρ²`.
    pub const GV_C1: f64 = 0.01;
    /// Galusinski & Vigneaux's constant of the viscous time `τ_μ`.
    pub const GV_C2: f64 = 10.0;

    /// The criterion's name in reports and configurations.
    pub fn name(self) -> &'static str {
        match self {
            CapillaryLimit::Brackbill => "brackbill",
            CapillaryLimit::GalusinskiVigneaux => "galusinski_vigneaux",
        }
    }

    /// The bound for surface tension `sigma`, mean density `rho_mean`, smallest
    /// viscosity `mu_min` and cell size `h` (all positive).
    pub fn bound(self, sigma: f64, rho_mean: f64, mu_min: f64, h: f64) -> f64 {
        match self {
            CapillaryLimit::Brackbill => {
                (rho_mean * h.powi(3) / (2.0 * std::f64::consts::PI * sigma)).sqrt()
            }
            CapillaryLimit::GalusinskiVigneaux => {
                let viscous = Self::GV_C2 * mu_min * h / sigma;
                let inertial_sq = rho_mean * h.powi(3) / sigma;
                0.5 * (viscous + (viscous * viscous + 4.0 * Self::GV_C1 * inertial_sq).sqrt())
            }
        }
    }
}

/// The explicit viscous limit's inputs (only when the viscous step is explicit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscousLimit {
    /// Largest dynamic viscosity.
    pub mu_max: f64,
    /// Smallest density.
    pub rho_min: f64,
}

/// What the stable step depends on besides the velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimestepOptions {
    /// Advective Courant number `C` (`≤ 1/(2D)` keeps bounded fields bounded, see
    /// [`crate::flow::advection`]).
    pub cfl: f64,
    /// Smallest and largest density, for the capillary limit.
    pub rho: [f64; 2],
    /// Surface tension `σ` (`None` or `0`: no capillary limit).
    pub surface_tension: Option<f64>,
    /// The capillary criterion.
    pub capillary: CapillaryLimit,
    /// The smallest viscosity in the domain, for [`CapillaryLimit::GalusinskiVigneaux`].
    pub mu_min: Option<f64>,
    /// The explicit viscous limit, if the viscous step is explicit.
    pub viscous: Option<ViscousLimit>,
    /// The model's phase-field limit.
    pub phase_field: Option<f64>,
    /// The model's diffusion limit.
    pub diffusion: Option<f64>,
    /// The largest step the caller allows.
    pub ceiling: Option<f64>,
}

impl Default for TimestepOptions {
    fn default() -> Self {
        TimestepOptions {
            cfl: 0.25,
            rho: [1.0, 1.0],
            surface_tension: None,
            capillary: CapillaryLimit::Brackbill,
            mu_min: None,
            viscous: None,
            phase_field: None,
            diffusion: None,
            ceiling: None,
        }
    }
}

/// Why no step could be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum TimestepError {
    /// A parameter outside its range.
    BadParameter {
        /// Its name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The range it must lie in.
        expected: &'static str,
    },
    /// A non-finite face velocity.
    NonFiniteVelocity {
        /// The leaf.
        block: usize,
        /// The face normal.
        axis: usize,
        /// The block-local face index.
        face: Vec<i64>,
        /// The value.
        value: f64,
    },
    /// No limit applies (zero velocity, no surface tension, no model limit, no
    /// ceiling).
    Unbounded,
}

impl fmt::Display for TimestepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TimestepError::BadParameter {
                name,
                value,
                expected,
            } => write!(f, "time step parameter {name} = {value} must be {expected}"),
            TimestepError::NonFiniteVelocity {
                block,
                axis,
                face,
                value,
            } => write!(
                f,
                "velocity u_{axis} = {value} on face {face:?} of leaf {block} is not finite"
            ),
            TimestepError::Unbounded => write!(
                f,
                "no limit bounds the time step (no flow, no surface tension, no model limit): set a ceiling"
            ),
        }
    }
}

impl std::error::Error for TimestepError {}

/// The stable step, every limit that applies, and the binding one.
#[derive(Clone, Debug, PartialEq)]
pub struct StableStep {
    /// The step, the smallest limit.
    pub dt: f64,
    /// The smallest limit (the first in [`Limit::ALL`] order on a tie).
    pub binding: Limit,
    /// Every limit in [`Limit::ALL`] order, `None` where it does not apply.
    pub limits: Vec<(Limit, Option<f64>)>,
}

impl StableStep {
    /// The value of `limit`, if it applies.
    pub fn limit(&self, limit: Limit) -> Option<f64> {
        self.limits
            .iter()
            .find(|(l, _)| *l == limit)
            .and_then(|(_, v)| *v)
    }

    /// The step from limits given as numbers (`None` where one does not apply).
    ///
    /// # Errors
    /// [`TimestepError::Unbounded`] if none applies; [`TimestepError::BadParameter`]
    /// for a limit that is not positive.
    pub fn from_limits(limits: Vec<(Limit, Option<f64>)>) -> Result<Self, TimestepError> {
        let mut best: Option<(Limit, f64)> = None;
        for &(limit, value) in &limits {
            let Some(v) = value else { continue };
            if v.is_nan() || v <= 0.0 {
                return Err(TimestepError::BadParameter {
                    name: limit.name(),
                    value: v,
                    expected: "positive",
                });
            }
            if best.is_none_or(|(_, b)| v < b) {
                best = Some((limit, v));
            }
        }
        let (binding, dt) = best.ok_or(TimestepError::Unbounded)?;
        Ok(StableStep {
            dt,
            binding,
            limits,
        })
    }
}

impl fmt::Display for StableStep {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Δt = {:.6e} ({} binds;", self.dt, self.binding.name())?;
        for (i, (limit, value)) in self.limits.iter().enumerate() {
            let sep = if i == 0 { " " } else { ", " };
            match value {
                Some(v) => write!(f, "{sep}{} {v:.6e}", limit.name())?,
                None => write!(f, "{sep}{} off", limit.name())?,
            }
        }
        write!(f, ")")
    }
}

/// `max_f |u_f|/h_f` over the interior faces of every leaf (0 for no flow).
///
/// # Errors
/// The first non-finite velocity in (leaf, axis, face) order.
pub fn max_velocity_over_h<const D: usize>(
    forest: &Forest<D>,
    velocity: &[FaceData<D>],
) -> Result<f64, TimestepError> {
    assert_eq!(velocity.len(), forest.len(), "one FaceData per leaf");
    // Max is exact and order-free, so the parallel reduction is deterministic.
    let per_block: Vec<Result<f64, TimestepError>> = forest
        .leaves()
        .par_iter()
        .zip(velocity)
        .enumerate()
        .map(|(id, (key, u))| {
            let h = forest.cell_size(key.level);
            let mut worst: f64 = 0.0;
            for (axis, h) in h.iter().enumerate() {
                for i in u.interior_faces(axis).iter() {
                    let v = u.get(0, axis, i);
                    if !v.is_finite() {
                        return Err(TimestepError::NonFiniteVelocity {
                            block: id,
                            axis,
                            face: i.0.to_vec(),
                            value: v,
                        });
                    }
                    worst = worst.max(v.abs() / h);
                }
            }
            Ok(worst)
        })
        .collect();
    let mut worst: f64 = 0.0;
    for r in per_block {
        worst = worst.max(r?);
    }
    Ok(worst)
}

fn positive(name: &'static str, value: f64) -> Result<f64, TimestepError> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(TimestepError::BadParameter {
            name,
            value,
            expected: "positive and finite",
        })
    }
}

/// The stable step of the coupled step on `forest` with face velocities `velocity`
/// (component 0, one [`FaceData`] per leaf) under `options` (see the module
/// documentation for each limit).
///
/// # Errors
/// A bad option, a non-finite velocity, or no applicable limit.
pub fn stable_step<const D: usize>(
    forest: &Forest<D>,
    velocity: &[FaceData<D>],
    options: &TimestepOptions,
) -> Result<StableStep, TimestepError> {
    let cfl = positive("cfl", options.cfl)?;
    let h_finest = forest.cell_size(forest.max_level());
    let h_min = h_finest.iter().copied().fold(f64::INFINITY, f64::min);
    let rate = max_velocity_over_h(forest, velocity)?;
    let advective = (rate > 0.0).then(|| cfl / rate);
    let capillary = match options.surface_tension {
        None => None,
        Some(0.0) => None,
        Some(sigma) => {
            let sigma = positive("surface tension", sigma)?;
            let rho_min = positive("rho_min", options.rho[0])?;
            let rho_max = positive("rho_max", options.rho[1])?;
            if rho_max < rho_min {
                return Err(TimestepError::BadParameter {
                    name: "rho_max",
                    value: rho_max,
                    expected: "at least rho_min",
                });
            }
            let rho_mean = 0.5 * (rho_min + rho_max);
            let mu_min = match options.capillary {
                CapillaryLimit::Brackbill => 0.0,
                CapillaryLimit::GalusinskiVigneaux => match options.mu_min {
                    Some(mu) => positive("mu_min", mu)?,
                    None => {
                        return Err(TimestepError::BadParameter {
                            name: "mu_min",
                            value: f64::NAN,
                            expected: "given for the Galusinski–Vigneaux capillary limit",
                        })
                    }
                },
            };
            Some(options.capillary.bound(sigma, rho_mean, mu_min, h_min))
        }
    };
    let viscous = match options.viscous {
        None => None,
        Some(v) => {
            let mu = positive("mu_max", v.mu_max)?;
            let rho = positive("viscous rho_min", v.rho_min)?;
            let inv_h2: f64 = h_finest.iter().map(|h| 1.0 / (h * h)).sum();
            Some(rho / (4.0 * mu * inv_h2))
        }
    };
    StableStep::from_limits(vec![
        (Limit::Advective, advective),
        (Limit::Capillary, capillary),
        (Limit::Viscous, viscous),
        (Limit::PhaseField, options.phase_field),
        (Limit::Diffusion, options.diffusion),
        (Limit::Ceiling, options.ceiling),
    ])
}

//! The method of manufactured solutions on block forests: fields
//! `ψ = a + b e^{−t} X(x) cos(qπy)` whose normal derivatives vanish on every wall and
//! on the symmetry axis, with their analytic time derivative, gradient and geometric
//! Laplacian; a fourth-order central-difference divergence of an analytic flux; the
//! run of a model with a source to a fixed time on a uniform or adapted forest; and the
//! observed order of the volume-weighted L2 error over resolutions.

use super::{base_forest, integrate, refine_where, unit_square};
use onsager_runtime::mesh::{BlockData, Forest, Geometry};
use onsager_runtime::solver::operators::Source;
use onsager_runtime::solver::{Integrator, Simulation, StepOptions};
use onsager_runtime::Model;
use std::f64::consts::PI;
use std::sync::Arc;

/// Cells per block side.
pub const BLOCK: usize = 4;

/// First zero of the Bessel function J₁ (and so of J₀′), to f64 precision.
pub const J1_ZERO: f64 = 3.831_705_970_207_512;

/// `J₀(x) = Σ_m (−1)^m (x/2)^{2m} / (m!)²`: the series converges to f64 precision in
/// 30 terms for |x| ≤ 4 (its largest term is ~3.4 there).
pub fn bessel_j0(x: f64) -> f64 {
    let q = -(0.25 * x * x);
    let (mut term, mut sum) = (1.0, 1.0);
    for m in 1..30 {
        term *= q / (m * m) as f64;
        sum += term;
    }
    sum
}

/// `J₁(x) = Σ_m (−1)^m (x/2)^{2m+1} / (m! (m+1)!)`, as [`bessel_j0`].
pub fn bessel_j1(x: f64) -> f64 {
    let q = -(0.25 * x * x);
    let mut term = 0.5 * x;
    let mut sum = term;
    for m in 1..30 {
        term *= q / (m * (m + 1)) as f64;
        sum += term;
    }
    sum
}

/// The profile `X` along the first axis (x, or r in axisymmetric geometry); each has
/// `X′ = 0` at 0 and 1.
#[derive(Clone, Copy, Debug)]
pub enum Profile {
    /// `cos(pπx)`, integer `p`.
    Cos(f64),
    /// `J₀(j₁,₁ r)`: an eigenfunction of the axisymmetric Laplacian,
    /// `(1/r)(r X′)′ = −j₁,₁² X`, so a fourth-order operator applied to it keeps the
    /// walls' zero normal derivatives (`cos(πr)` does not: `∂_r ∇²` of it is −π at r = 1).
    Bessel,
}

impl Profile {
    fn value(self, x: f64) -> f64 {
        match self {
            Profile::Cos(p) => (p * PI * x).cos(),
            Profile::Bessel => bessel_j0(J1_ZERO * x),
        }
    }
    fn slope(self, x: f64) -> f64 {
        match self {
            Profile::Cos(p) => -p * PI * (p * PI * x).sin(),
            Profile::Bessel => -J1_ZERO * bessel_j1(J1_ZERO * x),
        }
    }
    /// `X″`, Cartesian, or `X″ + X′/r`, axisymmetric.
    fn laplacian(self, geometry: Geometry, x: f64) -> f64 {
        let second = match self {
            Profile::Cos(p) => -(p * PI).powi(2) * (p * PI * x).cos(),
            // J₀″(k r) k² = −k² J₀ − k J₀′/r.
            Profile::Bessel => -J1_ZERO * J1_ZERO * self.value(x) - self.slope(x) / x,
        };
        match geometry {
            Geometry::Cartesian => second,
            Geometry::Axisymmetric => second + self.slope(x) / x,
        }
    }
}

/// The manufactured field `a + b e^{−t} X(x) cos(qπy)`.
#[derive(Clone, Copy, Debug)]
pub struct Mode {
    /// Mean.
    pub a: f64,
    /// Amplitude at t = 0.
    pub b: f64,
    /// Profile along x (r).
    pub profile: Profile,
    /// Integer wavenumber along y (z), in units of π.
    pub q: f64,
}

impl Mode {
    /// `a + b cos(πx) cos(πy) e^{−t}`.
    pub fn cos(a: f64, b: f64) -> Self {
        Mode {
            a,
            b,
            profile: Profile::Cos(1.0),
            q: 1.0,
        }
    }
    /// The value at `x`, time `t`.
    pub fn value(&self, x: [f64; 2], t: f64) -> f64 {
        self.a + self.b * (-t).exp() * self.profile.value(x[0]) * (self.q * PI * x[1]).cos()
    }
    /// `∂ψ/∂t = −(ψ − a)`.
    pub fn dt(&self, x: [f64; 2], t: f64) -> f64 {
        -(self.value(x, t) - self.a)
    }
    /// `∇ψ`.
    pub fn grad(&self, x: [f64; 2], t: f64) -> [f64; 2] {
        let g = self.b * (-t).exp();
        let w = self.q * PI;
        [
            g * self.profile.slope(x[0]) * (w * x[1]).cos(),
            -g * self.profile.value(x[0]) * w * (w * x[1]).sin(),
        ]
    }
    /// The geometry's Laplacian: Cartesian `∂²_x + ∂²_y`; axisymmetric
    /// `(1/r) ∂_r(r ∂_r) + ∂²_z`.
    pub fn laplacian(&self, geometry: Geometry, x: [f64; 2], t: f64) -> f64 {
        let g = self.b * (-t).exp();
        let w = self.q * PI;
        g * (w * x[1]).cos()
            * (self.profile.laplacian(geometry, x[0]) - w * w * self.profile.value(x[0]))
    }
}

/// Step of the central differences in [`divergence`]: the four-point stencil's
/// truncation is `δ⁴ F⁽⁵⁾/30` (~1e-14 for the O(1)–O(10²) derivatives here) and its
/// rounding `~3 u |F| / δ` (~1e-11), both far below the discretisation errors measured
/// (≥ 1e-7).
pub const DIFFERENCE_STEP: f64 = 1e-4;

/// The geometry's divergences of `N` analytic fluxes `F_i` at `x` by fourth-order
/// central differences, `(f(−2δ) − 8 f(−δ) + 8 f(δ) − f(2δ)) / 12δ` per axis:
/// Cartesian `∂_x F_x + ∂_y F_y`; axisymmetric `(1/r) ∂_r(r F_r) + ∂_z F_z` (x is a
/// cell centroid, r ≥ h/2 ≫ 2δ).
pub fn divergence<const N: usize>(
    geometry: Geometry,
    x: [f64; 2],
    flux: impl Fn([f64; 2]) -> [[f64; 2]; N],
) -> [f64; N] {
    let d = DIFFERENCE_STEP;
    let radial_weight = |r: f64| match geometry {
        Geometry::Cartesian => 1.0,
        Geometry::Axisymmetric => r,
    };
    let mut div = [0.0; N];
    for axis in 0..2 {
        for (s, w) in [(-2.0, 1.0), (-1.0, -8.0), (1.0, 8.0), (2.0, -1.0)] {
            let mut p = x;
            p[axis] += s * d;
            let weight = if axis == 0 {
                radial_weight(p[0]) / radial_weight(x[0])
            } else {
                1.0
            };
            for (di, fi) in div.iter_mut().zip(flux(p)) {
                *di += w * weight * fi[axis] / (12.0 * d);
            }
        }
    }
    div
}

/// One block per leaf with `f(centroid, out)` in the `components` of every interior
/// cell.
pub fn sample_fields(
    forest: &Forest<2>,
    components: usize,
    f: impl Fn([f64; 2], &mut [f64]),
) -> Vec<BlockData<2>> {
    let mut v = vec![0.0; components];
    forest
        .ids()
        .map(|id| {
            let g = forest.geometry(id);
            let mut b = BlockData::zeros(forest.layout(), components);
            for c in forest.layout().interior().iter() {
                f(g.cell_centroid(c), &mut v);
                for (k, &vk) in v.iter().enumerate() {
                    b.set(k, c, vk);
                }
            }
            b
        })
        .collect()
}

/// The volume-weighted L2 error of each field against `exact(x, out)`.
pub fn l2_errors<M: Model<2>>(
    sim: &Simulation<2, M>,
    components: usize,
    exact: impl Fn([f64; 2], &mut [f64]),
) -> Vec<f64> {
    let f = sim.forest();
    let v = integrate(f, |_, _, _| 1.0);
    (0..components)
        .map(|k| {
            let e2 = integrate(f, |b, c, x| {
                let mut want = vec![0.0; components];
                exact(x, &mut want);
                (sim.blocks()[b].get(k, c) - want[k]).powi(2)
            });
            (e2 / v).sqrt()
        })
        .collect()
}

/// The exact fields `exact(x, t, out)` of a manufactured solution.
pub type ExactFn = Arc<dyn Fn([f64; 2], f64, &mut [f64]) + Send + Sync>;

/// The unit square (r, z) of `n × n` level-0 cells, and if `adapted` the quadrant
/// x < 1/2, y > 1/2 one level finer: its coarse–fine faces at x = 1/2 and y = 1/2
/// cross the steepest part of every profile here (`cos(πx)` at 1/2, `J₀(j₁,₁ r)` at
/// r ≈ 0.48).
pub fn mms_forest(geometry: Geometry, n: usize, adapted: bool) -> Forest<2> {
    let mut forest = base_forest(unit_square(geometry, false), [n, n], BLOCK);
    if adapted {
        forest = refine_where(&forest, |x| x[0] < 0.5 && x[1] > 0.5);
        assert_eq!(forest.max_level(), 1);
        assert!(!forest.coarse_fine_faces().is_empty());
    }
    forest
}

/// Steps between recomputations of the stable Δt: the manufactured states move by a
/// few per cent at most over a run, so the linearised bound barely changes (measured:
/// the Cahn–Hilliard errors agree to 1e-14 relative with recomputation every step),
/// and the recomputation costs as much as a step.
pub const DT_EVERY: u64 = 10;

/// Runs `model` from `exact(·, 0)` to `t_end` with SSP-RK3 at 0.8 of the stable step
/// (Δt recomputed every [`DT_EVERY`] steps) and the source `source`, and returns each field's L2 error against `exact(·, t_end)`.
pub fn run<M: Model<2>>(
    model: M,
    forest: Forest<2>,
    t_end: f64,
    exact: ExactFn,
    source: Arc<Source<2>>,
) -> Vec<f64> {
    let components = model.info().fields.len();
    let state = sample_fields(&forest, components, |x, out| exact(x, 0.0, out));
    let mut sim = Simulation::new(model, forest, state).unwrap();
    sim.options = StepOptions {
        integrator: Integrator::SspRk3,
        cfl: 0.8,
        dt_every: DT_EVERY,
        ..StepOptions::default()
    };
    sim.set_source(source);
    sim.run_until(t_end, u64::MAX).unwrap();
    assert_eq!(sim.time(), t_end);
    l2_errors(&sim, components, |x, out| exact(x, t_end, out))
}

/// The observed orders `log₂(e_h / e_{h/2})` of successive errors, each 2 ± 0.2.
pub fn assert_second_order(name: &str, errors: &[f64]) {
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("{name}: errors {errors:?}, observed orders {orders:?}");
    for p in &orders {
        assert!(
            (p - 2.0).abs() <= 0.2,
            "{name}: observed order {p} (errors {errors:?})"
        );
    }
}

//! Explicit strong-stability-preserving Runge–Kutta steps of `dy/dt = R(t, y)` and the
//! stable Δt of the linearised model on a mesh.
//!
//! Δt: at every cell the kernels are linearised by central finite differences:
//! `H_kj = ∂(∂f/∂ψ_k)/∂ψ_j` (the bulk Hessian), `K_kj = ∂(∂f/∂∇ψ_k)_a/∂(∇ψ_j)_a`
//! (the gradient-energy stiffness κ), `S_kj = −∂(J_k)_a/∂(∇μ_j)_a` (the rate-scaled
//! Onsager matrix s L) and `M_k` (Allen–Cahn mobility). With `Λ = Σ_a 4/h_a²` the
//! largest eigenvalue of the discrete −∇² on the finest cells, the spectral radius of
//! the linearised operator is bounded, row-sum norms `‖·‖∞`, by
//! `λ = ‖M H‖ + ‖M K‖ Λ + ‖S H‖ Λ + ‖S K‖ Λ²`
//! (Allen–Cahn: reaction plus diffusion `M κ`; Cahn–Hilliard: `s L H ∇²` plus
//! `s L κ ∇⁴`), and forward Euler (and SSP-RK2/3, whose real stability interval
//! contains Euler's) is stable for `Δt ≤ 2/λ`. The step is `Δt = cfl · 2/λ_max`.

use crate::mesh::{BlockData, BlockId, Forest, IVec};
use crate::model::{Model, Point};
use rayon::prelude::*;

/// Time integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Forward Euler, first order.
    ForwardEuler,
    /// Two-stage SSP Runge–Kutta (Heun), second order.
    SspRk2,
    /// Three-stage SSP Runge–Kutta (Shu–Osher), third order.
    #[default]
    SspRk3,
}

impl Integrator {
    /// Stable code for checkpoints.
    pub fn code(self) -> u8 {
        match self {
            Integrator::ForwardEuler => 1,
            Integrator::SspRk2 => 2,
            Integrator::SspRk3 => 3,
        }
    }

    /// Inverse of [`Integrator::code`].
    pub fn from_code(c: u8) -> Option<Self> {
        match c {
            1 => Some(Integrator::ForwardEuler),
            2 => Some(Integrator::SspRk2),
            3 => Some(Integrator::SspRk3),
            _ => None,
        }
    }

    /// Formal order of accuracy.
    pub fn order(self) -> u32 {
        match self {
            Integrator::ForwardEuler => 1,
            Integrator::SspRk2 => 2,
            Integrator::SspRk3 => 3,
        }
    }
}

/// Stage buffers of a step, allocated once per mesh.
#[derive(Clone, Debug, Default)]
pub struct Stages<const D: usize> {
    k: Vec<BlockData<D>>,
    y1: Vec<BlockData<D>>,
    y2: Vec<BlockData<D>>,
}

impl<const D: usize> Stages<D> {
    /// Buffers shaped like `y`.
    pub fn like(y: &[BlockData<D>]) -> Self {
        let z: Vec<BlockData<D>> = y
            .iter()
            .map(|b| BlockData::zeros(b.layout(), b.ncomp()))
            .collect();
        Stages {
            k: z.clone(),
            y1: z.clone(),
            y2: z,
        }
    }
}

/// `out = a x + b y + c r` element-wise over every block (ghosts included).
fn axpy_into<const D: usize>(
    out: &mut [BlockData<D>],
    a: f64,
    x: &[BlockData<D>],
    b: f64,
    y: &[BlockData<D>],
    c: f64,
    r: &[BlockData<D>],
) {
    out.par_iter_mut()
        .zip(x.par_iter())
        .zip(y.par_iter())
        .zip(r.par_iter())
        .for_each(|(((o, x), y), r)| {
            let (o, x, y, r) = (o.as_mut_slice(), x.as_slice(), y.as_slice(), r.as_slice());
            for i in 0..o.len() {
                o[i] = a * x[i] + b * y[i] + c * r[i];
            }
        });
}

fn copy_into<const D: usize>(out: &mut [BlockData<D>], x: &[BlockData<D>]) {
    out.par_iter_mut()
        .zip(x.par_iter())
        .for_each(|(o, x)| o.as_mut_slice().copy_from_slice(x.as_slice()));
}

/// Advance `y` from `t` by `dt` with `integrator`; `rate(t, y, out)` writes `R(t, y)`
/// (and may fill `y`'s ghosts). Stage values are combined element-wise, so the result
/// is independent of the thread count. Returns the first error of `rate`.
///
/// # Panics
/// If `stages` is not shaped like `y` (see [`Stages::like`]).
pub fn step<const D: usize, E>(
    integrator: Integrator,
    t: f64,
    dt: f64,
    y: &mut [BlockData<D>],
    stages: &mut Stages<D>,
    mut rate: impl FnMut(f64, &mut [BlockData<D>], &mut [BlockData<D>]) -> Result<(), E>,
) -> Result<(), E> {
    assert_eq!(stages.k.len(), y.len(), "stages shaped like the state");
    let Stages { k, y1, y2 } = stages;
    match integrator {
        Integrator::ForwardEuler => {
            rate(t, y, k)?;
            copy_into(y1, y);
            axpy_into(y, 1.0, y1, 0.0, y1, dt, k);
        }
        Integrator::SspRk2 => {
            rate(t, y, k)?;
            axpy_into(y1, 1.0, y, 0.0, y, dt, k);
            rate(t + dt, y1, k)?;
            copy_into(y2, y);
            axpy_into(y, 0.5, y2, 0.5, y1, 0.5 * dt, k);
        }
        Integrator::SspRk3 => {
            rate(t, y, k)?;
            axpy_into(y1, 1.0, y, 0.0, y, dt, k);
            rate(t + dt, y1, k)?;
            axpy_into(y2, 0.75, y, 0.25, y1, 0.25 * dt, k);
            rate(t + 0.5 * dt, y2, k)?;
            copy_into(y1, y);
            axpy_into(y, 1.0 / 3.0, y1, 2.0 / 3.0, y2, 2.0 / 3.0 * dt, k);
        }
    }
    Ok(())
}

fn row_norm(m: &[f64], n: usize) -> f64 {
    (0..n)
        .map(|i| m[i * n..(i + 1) * n].iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

fn matmul(a: &[f64], b: &[f64], n: usize, out: &mut [f64]) {
    for i in 0..n {
        for j in 0..n {
            out[i * n + j] = (0..n).map(|l| a[i * n + l] * b[l * n + j]).sum();
        }
    }
}

/// Central-difference step for a variable of magnitude `x`.
fn fd_step(x: f64) -> f64 {
    1e-6 * x.abs().max(1e-3)
}

/// The bound `λ` on the spectral radius of the linearised operator at one point, with
/// `lambda2 = Σ_a 4/h_a²` (see the module documentation).
pub fn point_stiffness<const D: usize, M: Model<D>>(
    model: &M,
    value: &[f64],
    grad: &[[f64; D]],
    coord: [f64; D],
    lambda2: f64,
) -> f64 {
    let n = value.len();
    let mut v = value.to_vec();
    let mut g = grad.to_vec();
    let pot = vec![0.0; n];
    let mut gpot = vec![[0.0; D]; n];
    let (mut h, mut kap, mut s) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]);
    let mut m = vec![0.0; n * n];
    let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
    let (mut fplus, mut fminus) = (vec![[0.0; D]; n], vec![[0.0; D]; n]);
    for j in 0..n {
        let e = fd_step(v[j]);
        let x0 = v[j];
        v[j] = x0 + e;
        model.local_potential(&pt(&v, &g, &pot, &gpot, coord), &mut plus);
        v[j] = x0 - e;
        model.local_potential(&pt(&v, &g, &pot, &gpot, coord), &mut minus);
        v[j] = x0;
        for k in 0..n {
            h[k * n + j] = (plus[k] - minus[k]) / (2.0 * e);
        }
        for a in 0..D {
            let e = fd_step(g[j][a]);
            let g0 = g[j][a];
            g[j][a] = g0 + e;
            model.gradient_flux(&pt(&v, &g, &pot, &gpot, coord), &mut fplus);
            g[j][a] = g0 - e;
            model.gradient_flux(&pt(&v, &g, &pot, &gpot, coord), &mut fminus);
            g[j][a] = g0;
            for k in 0..n {
                let d = ((fplus[k][a] - fminus[k][a]) / (2.0 * e)).abs();
                kap[k * n + j] = f64::max(kap[k * n + j], d);
            }
            let e = fd_step(gpot[j][a]);
            let g0 = gpot[j][a];
            gpot[j][a] = g0 + e;
            model.conserved_flux(&pt(&v, &g, &pot, &gpot, coord), &mut fplus);
            gpot[j][a] = g0 - e;
            model.conserved_flux(&pt(&v, &g, &pot, &gpot, coord), &mut fminus);
            gpot[j][a] = g0;
            for k in 0..n {
                let d = ((fplus[k][a] - fminus[k][a]) / (2.0 * e)).abs();
                s[k * n + j] = f64::max(s[k * n + j], d);
            }
        }
    }
    model.allen_cahn_mobility(&pt(&v, &g, &pot, &gpot, coord), &mut plus);
    for k in 0..n {
        m[k * n + k] = plus[k].abs();
    }
    let mut prod = vec![0.0; n * n];
    let mut lam = 0.0;
    matmul(&m, &h, n, &mut prod);
    lam += row_norm(&prod, n);
    matmul(&m, &kap, n, &mut prod);
    lam += row_norm(&prod, n) * lambda2;
    matmul(&s, &h, n, &mut prod);
    lam += row_norm(&prod, n) * lambda2;
    matmul(&s, &kap, n, &mut prod);
    lam += row_norm(&prod, n) * lambda2 * lambda2;
    lam
}

fn pt<'a, const D: usize>(
    v: &'a [f64],
    g: &'a [[f64; D]],
    p: &'a [f64],
    gp: &'a [[f64; D]],
    coord: [f64; D],
) -> Point<'a, D> {
    Point {
        value: v,
        grad: g,
        potential: p,
        grad_potential: gp,
        coord,
    }
}

/// The stable explicit step `cfl · 2/λ_max` of `model` at state `u` (one block per
/// leaf, ghosts filled) over the interior cells, with centre gradients taken from the
/// ghosts; `None` if the linearised operator vanishes (any Δt). The finest cells bound
/// the spectrum everywhere (a coarse cell next to fine faces couples to them over the
/// fine distance).
pub fn stable_dt<const D: usize, M: Model<D>>(
    model: &M,
    forest: &Forest<D>,
    u: &[BlockData<D>],
    cfl: f64,
) -> Option<f64> {
    dt_of_stiffness(max_stiffness(model, forest, u, 0), cfl)
}

/// `cfl · 2/λ` for the bound `λ` of [`max_stiffness`]; `None` unless `λ` is
/// positive and finite.
pub fn dt_of_stiffness(lambda: f64, cfl: f64) -> Option<f64> {
    (lambda > 0.0 && lambda.is_finite()).then(|| cfl * 2.0 / lambda)
}

/// `λ_max`, the largest [`point_stiffness`] over the interior cells of the blocks
/// `u` (ghosts filled) of leaves `first, first + 1, …`, with `Λ` of the forest's
/// finest cells; 0 without blocks. A maximum, exact in any order: the maximum over
/// all leaves is the maximum of the maxima over any split of them.
pub fn max_stiffness<const D: usize, M: Model<D>>(
    model: &M,
    forest: &Forest<D>,
    u: &[BlockData<D>],
    first: usize,
) -> f64 {
    let n = model.info().fields.len();
    let layout = forest.layout();
    let h = forest.cell_size(forest.max_level());
    let lambda2: f64 = h.iter().map(|h| 4.0 / (h * h)).sum();
    let partial: Vec<f64> = u
        .par_iter()
        .enumerate()
        .map(|(b, ub)| {
            let geom = forest.geometry(BlockId(first + b));
            let mut value = vec![0.0; n];
            let mut grad = vec![[0.0; D]; n];
            layout.interior().iter().fold(0.0, |acc: f64, c| {
                for k in 0..n {
                    value[k] = ub.get(k, c);
                    grad[k] = std::array::from_fn(|a| {
                        let e = IVec::unit(a, 1);
                        (ub.get(k, c + e) - ub.get(k, c - e)) / (2.0 * geom.dx[a])
                    });
                }
                let l = point_stiffness(model, &value, &grad, geom.cell_centroid(c), lambda2);
                acc.max(l)
            })
        })
        .collect();
    partial.iter().copied().fold(0.0, f64::max)
}
